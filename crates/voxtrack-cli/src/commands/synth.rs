//! `voxtrack synth --motion CLIP.bvh --out DIR [...]`: renders a dataset directory.

use anyhow::Context;
use clap::Args;
use std::path::PathBuf;
use voxtrack::mocap::Motion;
use voxtrack::synth::{
    DistractorSpec, RigSpec, SceneRenderer, SynthConfig, clip_track_from_motion, contact_sheet, write_dataset,
};

/// Arguments of `voxtrack synth`.
#[derive(Debug, Args)]
pub struct SynthArgs {
    /// The motion clip (BVH); `demo` renders the embedded choreography.
    #[arg(long)]
    motion: String,
    /// Output dataset directory.
    #[arg(long)]
    out: PathBuf,
    /// Cameras in the ring.
    #[arg(long, default_value_t = 4)]
    cameras: usize,
    /// Image width (pixels).
    #[arg(long, default_value_t = 640)]
    width: u32,
    /// Image height (pixels).
    #[arg(long, default_value_t = 480)]
    height: u32,
    /// Frame sets to render (default: the whole clip).
    #[arg(long)]
    frames: Option<usize>,
    /// Sensor-noise seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Sensor noise, standard deviation in 8-bit levels.
    #[arg(long, default_value_t = 2.0)]
    noise: f64,
    /// Illumination drift amplitude (0.2 = ±20 %).
    #[arg(long, default_value_t = 0.2)]
    drift: f64,
    /// No cast shadow.
    #[arg(long)]
    no_shadow: bool,
    /// Add a box that appears after 3 s and stays.
    #[arg(long)]
    distractor: bool,
    /// Draw capsules instead of the MakeHuman mesh.
    #[arg(long)]
    capsules: bool,
    /// Also write DIR/preview.png: every view and mask of the middle frame set.
    #[arg(long)]
    preview: bool,
}

/// Loads `--motion`: a BVH file, or the embedded choreography for `demo`.
pub fn load_motion(motion: &str) -> anyhow::Result<Motion> {
    if motion == "demo" {
        return Ok(voxtrack::synth::demo_choreography());
    }
    Motion::from_bvh_file(motion).with_context(|| format!("reading the motion {motion}"))
}

/// Runs `voxtrack synth`.
pub fn run(args: &SynthArgs) -> anyhow::Result<()> {
    anyhow::ensure!(args.cameras >= 1, "--cameras must be at least 1");
    anyhow::ensure!(args.width >= 16 && args.height >= 16, "--width and --height must be at least 16 pixels");
    anyhow::ensure!(args.noise.is_finite() && args.noise >= 0.0, "--noise must be ≥ 0, got {}", args.noise);
    let motion = load_motion(&args.motion)?;
    let mut config = SynthConfig {
        rig: RigSpec {
            camera_count: args.cameras,
            width_px: args.width,
            height_px: args.height,
            ..RigSpec::default()
        },
        frames: args.frames,
        seed: args.seed,
        noise_sigma_levels: args.noise,
        distractor: args.distractor.then(DistractorSpec::default),
        ..SynthConfig::default()
    };
    config.drift.amplitude = args.drift;
    if args.no_shadow {
        config.shadow = None;
    }
    if args.capsules {
        config.avatar = voxtrack::synth::AvatarChoice::Capsules;
    }
    let mut last_percent = usize::MAX;
    let summary = write_dataset(&config, &motion, &args.out, &mut |done, total| {
        let percent = done * 100 / total.max(1);
        if percent / 10 != last_percent / 10 {
            eprint!("\rrendering {done}/{total}");
            last_percent = percent;
        }
    })
    .with_context(|| format!("writing the dataset {}", args.out.display()))?;
    eprintln!();
    for warning in &summary.warnings {
        eprintln!("warning: {warning}");
    }
    println!(
        "wrote {}: {} frame sets × {} cameras at {:.1} fps ({} avatar)",
        summary.out_dir.display(),
        summary.frames,
        summary.cameras,
        summary.fps,
        summary.avatar
    );
    if args.preview {
        let mut renderer = SceneRenderer::new(config, clip_track_from_motion(&motion)?)?;
        let frame = renderer.render(renderer.frame_count() / 2)?;
        let path = args.out.join("preview.png");
        contact_sheet(&frame).save(&path).with_context(|| format!("writing {}", path.display()))?;
        println!("wrote {}", path.display());
    }
    Ok(())
}
