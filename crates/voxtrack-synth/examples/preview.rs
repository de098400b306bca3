//! Renders one frame set of a clip and writes its contact sheet (development aid).
//!
//! `cargo run --release -p voxtrack-synth --example preview -- CLIP.bvh FRAME OUT.png [capsules]`
#![allow(clippy::unwrap_used, clippy::expect_used)]
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let motion = if args[1] == "demo" {
        voxtrack_synth::demo_choreography()
    } else {
        voxtrack_mocap::Motion::from_bvh_file(&args[1]).unwrap()
    };
    let frame: usize = args[2].parse().unwrap();
    let track = voxtrack_synth::clip_track_from_motion(&motion).unwrap();
    let mut config = voxtrack_synth::SynthConfig::default();
    if args.get(4).map(String::as_str) == Some("capsules") {
        config.avatar = voxtrack_synth::AvatarChoice::Capsules;
    }
    if let Ok(n) = std::env::var("FRAMES") {
        config.frames = Some(n.parse().unwrap());
    }
    if std::env::var("DISTRACTOR").is_ok() {
        config.distractor = Some(voxtrack_synth::DistractorSpec::default());
    }
    let mut r = voxtrack_synth::SceneRenderer::new(config, track).unwrap();
    for w in r.warnings() {
        eprintln!("warning: {w}");
    }
    let f = r.render(frame).unwrap();
    if std::env::var("PLAIN").is_ok() {
        voxtrack_synth::contact_sheet(&f).save(&args[3]).unwrap();
    } else {
        voxtrack_synth::contact_sheet_with_joints(&f, Some(r.rig())).save(&args[3]).unwrap();
    }
    // Optional zoom: ZOOM=cam,x,y,w,h writes OUT.zoom.png scaled 3×.
    if let Ok(z) = std::env::var("ZOOM") {
        let v: Vec<usize> = z.split(',').map(|s| s.parse().unwrap()).collect();
        let img = &f.frame_set.images[v[0]];
        let out = image::RgbImage::from_fn((v[3] * 3) as u32, (v[4] * 3) as u32, |x, y| {
            let p = img.get(v[1] + x as usize / 3, v[2] + y as usize / 3).unwrap_or([0, 0, 0]);
            image::Rgb(p)
        });
        out.save(format!("{}.zoom.png", args[3])).unwrap();
    }
}
