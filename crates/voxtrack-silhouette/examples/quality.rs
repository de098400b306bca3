//! F-measure per condition on `voxtrack-synth` sequences, and single-threaded time per frame.
//!
//! ```text
//! cargo run --release -p voxtrack-silhouette --example quality -- [--frames 300] [--conditions all]
//!     [--models mixture,average] [--json] [--dump DIR --condition NAME]
//! ```
//! Conditions: `clean` (σ = 2 noise only), `drift` (±20 % light, 10 s period), `noise`
//! (σ = 6), `shadow` (cast shadow), `distractor` (a box appears at 3 s and stays), `all`
//! (everything, σ = 4). Every run: 4 cameras, 640×480, the embedded demo choreography,
//! one background plate per camera. Times are the thread's on-CPU time around `apply`. `--dump DIR` also writes the frames, plates and truth
//! masks of the `--condition` as PNGs plus `DIR/ours.json` for `benches/mog2_compare.py`.
//! `MASK_DIR=DIR` writes, every 50th frame and camera, the frame, the truth, the raw and the
//! cleaned mask of each model as PNGs.
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used, clippy::panic, clippy::needless_range_loop)]

use std::path::{Path, PathBuf};
use voxtrack_core::{Mask, RgbImage};
use voxtrack_silhouette::bench::ThreadClock;
use voxtrack_silhouette::{
    BackgroundModel, Cleaner, CleanupConfig, Mixture, MixtureConfig, QualityAccumulator, RunningAverage,
    RunningAverageConfig,
};
use voxtrack_synth::{
    AvatarChoice, DistractorSpec, DriftSpec, RenderedFrame, RigSpec, SceneRenderer, ShadowSpec, SynthConfig,
};

/// Frame sets rendered before the models process them.
const CHUNK_FRAMES: usize = 30;

#[derive(Debug, Clone, Copy)]
struct Condition {
    name: &'static str,
    drift: bool,
    noise_sigma: f64,
    shadow: bool,
    distractor: bool,
}

const CONDITIONS: [Condition; 6] = [
    Condition { name: "clean", drift: false, noise_sigma: 2.0, shadow: false, distractor: false },
    Condition { name: "drift", drift: true, noise_sigma: 2.0, shadow: false, distractor: false },
    Condition { name: "noise", drift: false, noise_sigma: 6.0, shadow: false, distractor: false },
    Condition { name: "shadow", drift: false, noise_sigma: 2.0, shadow: true, distractor: false },
    Condition { name: "distractor", drift: false, noise_sigma: 2.0, shadow: false, distractor: true },
    Condition { name: "all", drift: true, noise_sigma: 4.0, shadow: true, distractor: true },
];

fn synth_config(c: &Condition, cameras: usize) -> SynthConfig {
    SynthConfig {
        rig: RigSpec { camera_count: cameras, width_px: 640, height_px: 480, ..RigSpec::default() },
        avatar: AvatarChoice::default(),
        seed: 7,
        noise_sigma_levels: c.noise_sigma,
        drift: if c.drift {
            DriftSpec::default()
        } else {
            DriftSpec { amplitude: 0.0, ..DriftSpec::default() }
        },
        shadow: c.shadow.then(ShadowSpec::default),
        distractor: c.distractor.then(DistractorSpec::default),
        ..SynthConfig::default()
    }
}

struct Args {
    frames: usize,
    cameras: usize,
    conditions: Vec<Condition>,
    models: Vec<String>,
    json: bool,
    dump: Option<PathBuf>,
}

fn parse_args() -> Args {
    let mut args = Args {
        frames: 300,
        cameras: 4,
        conditions: CONDITIONS.to_vec(),
        models: vec!["mixture".into(), "average".into()],
        json: false,
        dump: None,
    };
    let mut it = std::env::args().skip(1);
    while let Some(a) = it.next() {
        match a.as_str() {
            "--frames" => args.frames = it.next().unwrap().parse().unwrap(),
            "--cameras" => args.cameras = it.next().unwrap().parse().unwrap(),
            "--conditions" | "--condition" => {
                let names = it.next().unwrap();
                args.conditions = if names == "every" {
                    CONDITIONS.to_vec()
                } else {
                    names
                        .split(',')
                        .map(|n| {
                            *CONDITIONS
                                .iter()
                                .find(|c| c.name == n)
                                .unwrap_or_else(|| panic!("unknown condition {n}"))
                        })
                        .collect()
                };
            }
            "--models" => args.models = it.next().unwrap().split(',').map(String::from).collect(),
            "--json" => args.json = true,
            "--dump" => args.dump = Some(PathBuf::from(it.next().unwrap())),
            other => panic!("unknown argument {other}"),
        }
    }
    args
}

/// The mixture settings; `ABSORB_FRAMES` and `ABSORB_STATIC_FRAMES` override the absorption times.
fn mixture_config() -> MixtureConfig {
    let absorb = std::env::var("ABSORB_FRAMES").ok().and_then(|r| r.parse().ok());
    let absorb_static = std::env::var("ABSORB_STATIC_FRAMES").ok().and_then(|r| r.parse().ok());
    let default = MixtureConfig::default();
    MixtureConfig {
        absorb_frames: absorb.unwrap_or(default.absorb_frames),
        absorb_static_frames: absorb_static.unwrap_or(default.absorb_static_frames),
        ..default
    }
}

fn model(name: &str) -> Box<dyn BackgroundModel> {
    match name {
        "mixture" => Box::new(Mixture::new(mixture_config()).unwrap()),
        "average" => Box::new(RunningAverage::new(RunningAverageConfig::default()).unwrap()),
        other => panic!("unknown model {other}"),
    }
}

/// The clean-up settings; `CLOSING_RADIUS` and `KEEP_FRACTION` override the defaults.
fn cleanup_config() -> CleanupConfig {
    let radius = std::env::var("CLOSING_RADIUS").ok().and_then(|r| r.parse().ok());
    let keep = std::env::var("KEEP_FRACTION").ok().and_then(|r| r.parse().ok());
    let default = CleanupConfig::default();
    CleanupConfig {
        closing_radius_px: radius.unwrap_or(default.closing_radius_px),
        keep_fraction_of_largest: keep.unwrap_or(default.keep_fraction_of_largest),
        ..default
    }
}

fn save_rgb(image: &RgbImage, path: &Path) {
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    image::RgbImage::from_raw(image.width() as u32, image.height() as u32, image.as_raw().to_vec())
        .unwrap()
        .save(path)
        .unwrap();
}

fn save_mask(mask: &Mask, path: &Path) {
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    image::GrayImage::from_fn(mask.width() as u32, mask.height() as u32, |x, y| {
        image::Luma([if mask.get(x as usize, y as usize) { 255 } else { 0 }])
    })
    .save(path)
    .unwrap();
}

/// Per model: raw and cleaned scores, apply time.
struct Run {
    name: String,
    models: Vec<Box<dyn BackgroundModel>>,
    cleaners: Vec<Cleaner>,
    raw: QualityAccumulator,
    cleaned: QualityAccumulator,
    apply_secs: f64,
    applies: usize,
    /// Mixture only: pixels off the first fast pass, and run through the plain step.
    slow_pixels: usize,
    plain_pixels: usize,
    int_pixels: usize,
    mixtures: Vec<Mixture>,
}

fn main() {
    let args = parse_args();
    let motion = voxtrack_synth::demo_choreography();
    let track = voxtrack_synth::clip_track_from_motion(&motion).unwrap();
    let mut json_out = Vec::new();
    if !args.json {
        println!(
            "{:<11} {:<8} {:>7} {:>7} {:>7} {:>9} {:>11} {:>7} {:>7} {:>7}",
            "condition", "model", "P", "R", "F", "F raw", "ms/frame", "int%", "slow%", "plain%"
        );
    }
    for condition in &args.conditions {
        let mut renderer = SceneRenderer::new(synth_config(condition, args.cameras), track.clone()).unwrap();
        for w in renderer.warnings() {
            eprintln!("warning: {w}");
        }
        let frames = args.frames.min(renderer.frame_count());
        let plates = renderer.background_plates();
        let mut runs: Vec<Run> = args
            .models
            .iter()
            .map(|m| {
                let mut models: Vec<_> = (0..args.cameras).map(|_| model(m)).collect();
                for (model, plate) in models.iter_mut().zip(&plates) {
                    model.learn(plate).unwrap();
                }
                Run {
                    name: m.clone(),
                    models,
                    cleaners: (0..args.cameras).map(|_| Cleaner::new(cleanup_config()).unwrap()).collect(),
                    raw: QualityAccumulator::new(args.cameras),
                    cleaned: QualityAccumulator::new(args.cameras),
                    apply_secs: 0.0,
                    applies: 0,
                    slow_pixels: 0,
                    plain_pixels: 0,
                    int_pixels: 0,
                    mixtures: Vec::new(),
                }
            })
            .collect();
        for run in &mut runs {
            if run.name == "mixture" {
                run.mixtures = (0..args.cameras).map(|_| Mixture::new(mixture_config()).unwrap()).collect();
                for (m, plate) in run.mixtures.iter_mut().zip(&plates) {
                    m.learn(plate).unwrap();
                }
            }
        }
        let dump = args.dump.as_ref().filter(|_| args.conditions.len() == 1);
        if let Some(dir) = dump {
            for (cam, plate) in plates.iter().enumerate() {
                save_rgb(plate, &dir.join(format!("background/cam{cam:02}.png")));
            }
        }
        // Render a chunk, then process it: the renderer's threads must not share the cores
        // while the models are timed.
        let mut chunk: Vec<RenderedFrame> = (0..CHUNK_FRAMES).map(|_| renderer.blank_frame()).collect();
        let mut raw_masks: Vec<Mask> = chunk[0].masks.clone();
        let mut clean_masks: Vec<Mask> = chunk[0].masks.clone();
        for first in (0..frames).step_by(CHUNK_FRAMES) {
            let n = CHUNK_FRAMES.min(frames - first);
            for (k, frame) in chunk.iter_mut().enumerate().take(n) {
                renderer.render_into(first + k, frame).unwrap();
            }
            std::thread::sleep(std::time::Duration::from_millis(50));
            for (k, frame) in chunk.iter().enumerate().take(n) {
                let index = first + k;
                if let Some(dir) = dump {
                    for cam in 0..args.cameras {
                        save_rgb(
                            &frame.frame_set.images[cam],
                            &dir.join(format!("cam{cam:02}/{index:06}.png")),
                        );
                        save_mask(&frame.masks[cam], &dir.join(format!("masks/cam{cam:02}/{index:06}.png")));
                    }
                }
                for run in &mut runs {
                    for cam in 0..args.cameras {
                        let image = &frame.frame_set.images[cam];
                        let clock = ThreadClock::start();
                        if run.mixtures.is_empty() {
                            run.models[cam].apply(image, &mut raw_masks[cam]).unwrap();
                        } else {
                            run.mixtures[cam].apply(image, &mut raw_masks[cam]).unwrap();
                        }
                        run.apply_secs += clock.elapsed_secs();
                        if let Some(m) = run.mixtures.get(cam) {
                            run.slow_pixels += m.slow_pixels();
                            run.plain_pixels += m.plain_pixels();
                            run.int_pixels += m.int_pixels();
                        }
                        run.applies += 1;
                        for y in 0..raw_masks[cam].height() {
                            clean_masks[cam].row_mut(y).copy_from_slice(raw_masks[cam].row(y));
                        }
                        run.cleaners[cam].clean(&mut clean_masks[cam]);
                    }
                    if let Ok(dir) = std::env::var("MASK_DIR")
                        && index % 50 == 49
                    {
                        let dir = PathBuf::from(dir);
                        for cam in 0..args.cameras {
                            save_mask(
                                &clean_masks[cam],
                                &dir.join(format!(
                                    "{}-{}-cam{cam:02}-{index:06}.png",
                                    condition.name, run.name
                                )),
                            );
                            save_mask(
                                &raw_masks[cam],
                                &dir.join(format!(
                                    "{}-{}-raw-cam{cam:02}-{index:06}.png",
                                    condition.name, run.name
                                )),
                            );
                            save_mask(
                                &frame.masks[cam],
                                &dir.join(format!("{}-truth-cam{cam:02}-{index:06}.png", condition.name)),
                            );
                            save_rgb(
                                &frame.frame_set.images[cam],
                                &dir.join(format!("{}-frame-cam{cam:02}-{index:06}.png", condition.name)),
                            );
                        }
                    }
                    run.raw.add(&raw_masks, &frame.masks).unwrap();
                    run.cleaned.add(&clean_masks, &frame.masks).unwrap();
                }
            }
        }
        for run in &runs {
            let cleaned = run.cleaned.report().unwrap();
            let raw = run.raw.report().unwrap();
            let total =
                run.cleaned.counts.iter().fold(voxtrack_silhouette::QualityCounts::default(), |mut a, c| {
                    a.merge(c);
                    a
                });
            let q = total.quality();
            let ms = run.apply_secs * 1e3 / run.applies.max(1) as f64;
            let pixels = (run.applies.max(1) * 640 * 480) as f64;
            if args.json {
                json_out.push(serde_json::json!({
                    "condition": condition.name,
                    "model": run.name,
                    "frames": frames,
                    "cameras": args.cameras,
                    "ms_per_frame": ms,
                    "raw": serde_json::to_value(&raw).unwrap(),
                    "cleaned": serde_json::to_value(&cleaned).unwrap(),
                }));
            } else {
                println!(
                    "{:<11} {:<8} {:>7.4} {:>7.4} {:>7.4} {:>9.4} {:>11.3} {:>7.2} {:>7.2} {:>7.3}",
                    condition.name,
                    run.name,
                    q.precision,
                    q.recall,
                    cleaned.f,
                    raw.f,
                    ms,
                    100.0 * run.int_pixels as f64 / pixels,
                    100.0 * run.slow_pixels as f64 / pixels,
                    100.0 * run.plain_pixels as f64 / pixels
                );
                for cam in &cleaned.cameras {
                    println!(
                        "{:<11} {:<8}   {}: P {:.4} R {:.4} F {:.4}",
                        "", "", cam.name, cam.precision, cam.recall, cam.f
                    );
                }
            }
            if let Some(dir) = dump
                && run.name == "mixture"
            {
                let ours = serde_json::json!({
                    "condition": condition.name,
                    "frames": frames,
                    "cameras": args.cameras,
                    "ms_per_frame": ms,
                    "f_raw": raw.f,
                    "f_cleaned": cleaned.f,
                    "raw": serde_json::to_value(&raw).unwrap(),
                    "cleaned": serde_json::to_value(&cleaned).unwrap(),
                });
                std::fs::write(dir.join("ours.json"), serde_json::to_string_pretty(&ours).unwrap()).unwrap();
            }
        }
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&json_out).unwrap());
    }
}
