//! `voxtrack silhouettes DATASET --out DIR [--json]`: background subtraction for every
//! camera, masks as PNG, and a quality report against the dataset's masks when it has them.

use anyhow::Context;
use clap::Args;
use std::path::PathBuf;
use voxtrack::core::FrameSet;
use voxtrack_capture::PlatesOrigin;
use voxtrack_silhouette::quality::QualityAccumulator;
use voxtrack_silhouette::{CleanupConfig, Mixture, MixtureConfig, SilhouetteExtractor};

/// Arguments of `voxtrack silhouettes`.
#[derive(Debug, Args)]
pub struct SilhouettesArgs {
    /// Dataset directory, or a dataset.toml (or a folder holding one).
    dataset: PathBuf,
    /// Output directory (masks in DIR/masks/camNN/NNNNNN.png).
    #[arg(long)]
    out: PathBuf,
    /// Print the quality report as JSON.
    #[arg(long)]
    json: bool,
    /// Frame rate (default: the manifest's, the videos', truth.json's, else 30).
    #[arg(long)]
    fps: Option<f64>,
}

/// Writes a mask as an 8-bit PNG (0 or 255).
pub fn write_mask_png(mask: &voxtrack::core::Mask, path: &std::path::Path) -> anyhow::Result<()> {
    let mut bytes = vec![0u8; mask.width() * mask.height()];
    for y in 0..mask.height() {
        for x in 0..mask.width() {
            if mask.get(x, y) {
                bytes[y * mask.width() + x] = 255;
            }
        }
    }
    image::save_buffer(path, &bytes, mask.width() as u32, mask.height() as u32, image::ColorType::L8)
        .with_context(|| format!("writing {}", path.display()))
}

/// Runs `voxtrack silhouettes`.
pub fn run(args: &SilhouettesArgs) -> anyhow::Result<()> {
    let mut source = voxtrack_capture::open(&args.dataset, args.fps)
        .with_context(|| format!("opening {}", args.dataset.display()))?;
    let rig = source.rig().clone();
    let models =
        (0..rig.len()).map(|_| Mixture::new(MixtureConfig::default())).collect::<Result<Vec<_>, _>>()?;
    let mut extractor = SilhouetteExtractor::new(models, CleanupConfig::default())?;
    match source.background_frames()? {
        Some(frames) => {
            // Every sampled empty-scene frame trains the model (a video's plate is their median).
            let samples = frames.iter().map(Vec::len).min().unwrap_or(0);
            for s in 0..samples {
                let plates: Vec<_> = frames.iter().map(|f| f[s].clone()).collect();
                extractor.learn_plates(&plates)?;
            }
            if let PlatesOrigin::Recording { samples } = source.plates_origin() {
                eprintln!(
                    "no empty-scene plates: learnt the temporal median of {samples} frames of the recording"
                );
            }
        }
        None => eprintln!("no background plates: the model learns from the first frames"),
    }
    for camera in &rig.cameras {
        let dir = args.out.join("masks").join(&camera.name);
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let mut frames = FrameSet { index: 0, timestamp: Default::default(), images: Vec::new() };
    let mut masks: Vec<voxtrack::core::Mask> =
        rig.cameras.iter().map(|c| voxtrack::core::Mask::new(c.width as usize, c.height as usize)).collect();
    let mut quality = QualityAccumulator::new(rig.len());
    quality.names = rig.cameras.iter().map(|c| c.name.clone()).collect();
    let mut has_truth = false;
    let count = source.frame_count();
    for index in 0..count {
        source.read_into(index, &mut frames)?;
        extractor.process(&frames, &mut masks).with_context(|| format!("frame {index}"))?;
        let name = format!("{}.png", source.frame_name(index));
        for (camera, mask) in rig.cameras.iter().zip(&masks) {
            write_mask_png(mask, &args.out.join("masks").join(&camera.name).join(&name))?;
        }
        if let Some(truth) = source.masks(index)? {
            quality.add(&masks, &truth)?;
            has_truth = true;
        }
        if index % 30 == 0 {
            eprint!("\rsilhouettes {index}/{count}");
        }
    }
    eprintln!("\rsilhouettes {count}/{count}");
    if has_truth {
        let report = quality.report()?;
        if args.json {
            println!("{}", report.to_json());
        } else {
            for c in &report.cameras {
                println!("{:8} precision {:.4} recall {:.4} F {:.4}", c.name, c.precision, c.recall, c.f);
            }
            println!("overall F {:.4}", report.f);
        }
    } else if args.json {
        println!("{{\"cameras\":[],\"f\":null}}");
    } else {
        println!("wrote masks to {} (no truth masks to compare with)", args.out.join("masks").display());
    }
    Ok(())
}
