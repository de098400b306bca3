//! `voxtrack silhouettes DATASET --out DIR [--json]`: background subtraction for every
//! camera, masks as PNG, and a quality report against the dataset's masks when it has them.

use anyhow::Context;
use clap::Args;
use std::path::PathBuf;
use voxtrack::core::FrameSet;
use voxtrack_capture::{DatasetSource, FrameSource};
use voxtrack_silhouette::quality::QualityAccumulator;
use voxtrack_silhouette::{CleanupConfig, Mixture, MixtureConfig, SilhouetteExtractor};

/// Arguments of `voxtrack silhouettes`.
#[derive(Debug, Args)]
pub struct SilhouettesArgs {
    /// Dataset directory.
    dataset: PathBuf,
    /// Output directory (masks in DIR/masks/camNN/NNNNNN.png).
    #[arg(long)]
    out: PathBuf,
    /// Print the quality report as JSON.
    #[arg(long)]
    json: bool,
    /// Frame rate of the image folders (default: truth.json's, else 30).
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
    let mut source = DatasetSource::open(&args.dataset, args.fps)?;
    let rig = source.rig().clone();
    let models =
        (0..rig.len()).map(|_| Mixture::new(MixtureConfig::default())).collect::<Result<Vec<_>, _>>()?;
    let mut extractor = SilhouetteExtractor::new(models, CleanupConfig::default())?;
    if let Some(plates) = source.plates()? {
        extractor.learn_plates(&plates)?;
    } else {
        eprintln!("no background/ plates: the model learns from the first frames");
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
        let paths = source.frame_paths(index).unwrap_or_default();
        for ((camera, mask), frame_path) in rig.cameras.iter().zip(&masks).zip(paths) {
            let name =
                frame_path.file_name().map(PathBuf::from).unwrap_or_else(|| format!("{index:06}.png").into());
            write_mask_png(
                mask,
                &args.out.join("masks").join(&camera.name).join(name).with_extension("png"),
            )?;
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
