//! Cross-validated recognition on Bandai Namco dataset 2, from truth poses.
//!
//! `cargo run --release -p voxtrack-motion --example crossval [-- DIR] [--folds K] [--kind full|diagonal|discrete|vlmm]
//! [--states N] [--topology ergodic|left-right|cyclic] [--symbols M] [--angles] [--outlier-weight W]`
//!
//! Prints accuracy, the confusion matrix and the online latency for (1) k-fold hold-out of
//! whole clips (stratified; `--folds 0` = leave-one-clip-out) and (2) hold-out of whole
//! styles (train on two styles, test on the third).

use std::path::PathBuf;
use std::time::Instant;
use voxtrack_motion::emission::CovarianceKind;
use voxtrack_motion::eval::{
    CrossValReport, cross_validate, cross_validate_vlmm, group_folds, stratified_folds,
};
use voxtrack_motion::vlmm::VlmmConfig;
use voxtrack_motion::{LearnConfig, ModelKind, Topology, load_labelled_dir};

fn print_report(title: &str, report: &CrossValReport) {
    let correct = report.outcomes.iter().filter(|o| o.truth == o.predicted).count();
    println!("== {title}");
    println!(
        "accuracy {:.1} % ({correct}/{}); online latency mean {:.2} s from clip start, {:.2} s from movement onset",
        100.0 * report.accuracy(),
        report.outcomes.len(),
        report.mean_latency_from_start_secs(),
        report.mean_latency_from_onset_secs()
    );
    print!("{}", report.confusion_table());
    for o in report.outcomes.iter().filter(|o| o.truth != o.predicted) {
        println!("  wrong: clip {} {} -> {}", o.clip, o.truth, o.predicted);
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let mut dir = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/data/mocap/bandai-namco/dataset-2"
    ));
    let mut config = LearnConfig::default();
    let mut folds = 7usize;
    let mut symbols = 64;
    let mut kind = "full".to_string();
    let mut styles_only = false;
    let mut clips_only = false;
    let mut max_order = 3;
    while let Some(a) = args.next() {
        match a.as_str() {
            "--folds" => folds = args.next().ok_or("--folds N")?.parse()?,
            "--states" => config.states = args.next().ok_or("--states N")?.parse()?,
            "--symbols" => symbols = args.next().ok_or("--symbols M")?.parse()?,
            "--kind" => kind = args.next().ok_or("--kind K")?,
            "--min-variance" => config.min_variance = args.next().ok_or("--min-variance V")?.parse()?,
            "--noise" => {
                config.augment_noise_m =
                    args.next().ok_or("--noise A,B")?.split(',').map(str::parse).collect::<Result<_, _>>()?
            }
            "--pose-smoothing" => {
                config.features.pose_smoothing_secs = args.next().ok_or("--pose-smoothing S")?.parse()?
            }
            "--tempi" => {
                config.augment_tempi =
                    args.next().ok_or("--tempi A,B")?.split(',').map(str::parse).collect::<Result<_, _>>()?
            }
            "--turn-window" => {
                config.features.turn_window_secs = args.next().ok_or("--turn-window S")?.parse()?
            }
            "--arm-positions" => config.features.arms = voxtrack_motion::features::ArmFeatures::Positions,
            "--lda" => config.discriminant_dims = args.next().ok_or("--lda P")?.parse()?,
            "--outlier-weight" => {
                config.outliers.weight = args.next().ok_or("--outlier-weight W")?.parse()?
            }
            "--ridge" => config.discriminant_ridge = args.next().ok_or("--ridge R")?.parse()?,
            "--smoothing" => {
                config.features.velocity_smoothing_secs = args.next().ok_or("--smoothing S")?.parse()?
            }
            "--window" => config.features.velocity_window_secs = args.next().ok_or("--window S")?.parse()?,
            "--self" => config.initial_self_transition = args.next().ok_or("--self P")?.parse()?,
            "--order" => max_order = args.next().ok_or("--order D")?.parse()?,
            "--clips-only" => clips_only = true,
            "--styles-only" => styles_only = true,
            "--angles" => config.features.joint_angles = true,
            "--no-root" => config.features.root_motion = false,
            "--topology" => {
                config.topology = match args.next().ok_or("--topology T")?.as_str() {
                    "ergodic" => Topology::Ergodic,
                    "left-right" => Topology::LeftRight { max_jump: 2 },
                    "cyclic" => Topology::Cyclic { max_jump: 2 },
                    other => return Err(format!("unknown topology {other}").into()),
                }
            }
            other => dir = PathBuf::from(other),
        }
    }
    config.kind = match kind.as_str() {
        "diagonal" => ModelKind::Gaussian { covariance: CovarianceKind::Diagonal },
        "full" => ModelKind::Gaussian { covariance: CovarianceKind::Full },
        "discrete" | "vlmm" => ModelKind::Discrete { symbols },
        other => return Err(format!("unknown kind {other}").into()),
    };
    if !dir.is_dir() {
        println!("skipped: {} missing", dir.display());
        return Ok(());
    }
    let vlmm = (kind == "vlmm").then(|| VlmmConfig { max_order, ..VlmmConfig::new(symbols) });
    let run =
        |clips: &[voxtrack_motion::LabelledClip], folds: &[Vec<usize>], config: &LearnConfig| match &vlmm {
            Some(v) => cross_validate_vlmm(clips, folds, config, v),
            None => cross_validate(clips, folds, config),
        };
    let start = Instant::now();
    let clips = load_labelled_dir(&dir)?;
    println!(
        "{} clips from {} in {:.1} s; config {:?}",
        clips.len(),
        dir.display(),
        start.elapsed().as_secs_f64(),
        config
    );

    let labels: Vec<&str> = clips.iter().map(|c| c.label.as_str()).collect();
    let k = if folds == 0 { clips.len() } else { folds };
    if !styles_only {
        let t = Instant::now();
        let report = run(&clips, &stratified_folds(&labels, k, 0), &config)?;
        let title = if folds == 0 {
            "leave-one-clip-out".to_string()
        } else {
            format!("{folds}-fold, whole clips held out")
        };
        print_report(&title, &report);
        println!("({:.1} s)", t.elapsed().as_secs_f64());
    }

    if clips_only {
        return Ok(());
    }
    let styles: Vec<&str> = clips.iter().map(|c| c.style.as_deref().unwrap_or("?")).collect();
    let style_folds = group_folds(&styles);
    let t = Instant::now();
    let report = run(&clips, &style_folds, &config)?;
    print_report("whole styles held out (train on two, test on the third)", &report);
    let mut by_style = std::collections::BTreeMap::<&str, (usize, usize)>::new();
    for o in &report.outcomes {
        let e = by_style.entry(styles[o.clip]).or_default();
        e.1 += 1;
        if o.truth == o.predicted {
            e.0 += 1;
        }
    }
    for (s, (c, n)) in by_style {
        println!("  held-out style {s}: {c}/{n}");
    }
    println!("({:.1} s)", t.elapsed().as_secs_f64());
    Ok(())
}
