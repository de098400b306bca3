//! Rendering throughput: frame sets per second for 4 VGA views of the demo choreography.
//!
//! `cargo bench -p voxtrack-synth --bench render` (the MakeHuman mesh needs
//! `../shared/data/avatar/makehuman`; without it the capsule case alone runs, and says so).
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use voxtrack_synth::{
    AvatarChoice, SceneRenderer, SynthConfig, clip_track_from_motion, default_makehuman_dir,
    demo_choreography,
};

fn bench_render(c: &mut Criterion) {
    let track = clip_track_from_motion(&demo_choreography()).unwrap();
    let mut group = c.benchmark_group("render_4x_vga");
    group.throughput(Throughput::Elements(1));
    let mut cases = vec![("capsules", AvatarChoice::Capsules)];
    if default_makehuman_dir().join("base.obj").exists() {
        cases.insert(0, ("makehuman", AvatarChoice::Mesh(default_makehuman_dir())));
    } else {
        eprintln!("makehuman case skipped: ../shared/data/avatar/makehuman missing");
    }
    for (name, avatar) in cases {
        let config = SynthConfig { avatar, ..SynthConfig::default() };
        let mut renderer = SceneRenderer::new(config, track.clone()).unwrap();
        let mut frame = renderer.blank_frame();
        let n = renderer.frame_count();
        let mut k = 0;
        group.bench_function(name, |b| {
            b.iter(|| {
                renderer.render_into(k % n, &mut frame).unwrap();
                k += 7;
                black_box(&frame);
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench_render);
criterion_main!(benches);
