//! `voxtrack learn --motions DIR --out MODEL [--tracks DIR] [--unsupervised --classes K]`.
//!
//! Supervised: one HMM per movement class, the class read from each clip's Bandai Namco JSON
//! label (else its file name) without the dataset prefix (`wave-left-hand`). With `--tracks`,
//! the tracker's poses of those clips (`<clip stem>.json`, as `voxtrack suite --save-tracks`
//! writes them) are training sequences too, so the models learn the tracker's errors; a
//! track whose clip is not in `--motions` is left out (held-out clips stay held out). Unsupervised:
//! `K` classes discovered from the clips alone (labels, when the clips have them, are read
//! only afterwards, to print the purity of the clusters).

use anyhow::Context;
use clap::Args;
use std::collections::BTreeMap;
use std::path::PathBuf;
use voxtrack_motion::emission::CovarianceKind;
use voxtrack_motion::{
    LearnConfig, ModelKind, MotionError, Topology, UnsupervisedConfig, learn_supervised_with_tracks,
    learn_unsupervised, load_labelled_dir, load_motion_dir, load_tracked_dir, purity,
};

/// Arguments of `voxtrack learn`.
#[derive(Debug, Args)]
pub struct LearnArgs {
    /// Directory of .bvh clips (with Bandai Namco .json labels, or named
    /// `<dataset>_<class>_<style>_<NNN>.bvh`).
    #[arg(long)]
    motions: PathBuf,
    /// Model file to write (versioned JSON).
    #[arg(long)]
    out: PathBuf,
    /// Also learn from these tracks of the clips in --motions (`<clip stem>.json`, e.g. from
    /// `voxtrack suite --motions DIR --save-tracks TRACKS`); tracks of other clips are ignored.
    #[arg(long, value_name = "DIR", conflicts_with = "unsupervised")]
    tracks: Option<PathBuf>,
    /// With --tracks: learn from the tracks alone, not from the clips' truth.
    #[arg(long, requires = "tracks")]
    tracks_only: bool,
    /// Discover the classes without labels.
    #[arg(long, requires = "classes")]
    unsupervised: bool,
    /// Number of classes to discover (with --unsupervised).
    #[arg(long, requires = "unsupervised")]
    classes: Option<usize>,
    /// States per class HMM (default: the library's, 12 supervised).
    #[arg(long)]
    states: Option<usize>,
    /// Emission model of the class HMMs: full, diagonal (Gaussian) or discrete (k-means
    /// alphabet of --symbols symbols).
    #[arg(long, default_value = "full")]
    kind: String,
    /// Alphabet size with --kind discrete.
    #[arg(long, default_value_t = 64)]
    symbols: usize,
    /// Seed of the random choices.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Ergodic class HMMs instead of left-to-right ones (supervised).
    #[arg(long)]
    ergodic: bool,
    /// Also train on noisy copies of every clip, one per standard deviation (m, comma
    /// separated), so that the models cover tracked poses (e.g. `0.03,0.08`).
    #[arg(long, value_delimiter = ',')]
    tracking_noise: Vec<f64>,
    /// Smooth the joint positions with this time constant (s) before the features (e.g. 0.1
    /// for tracked poses); stored in the model, so recognition smooths the same way.
    #[arg(long)]
    pose_smoothing: Option<f64>,
    /// Project the standardised features onto this many linear discriminants of the
    /// training classes before the HMMs (at most classes − 1). With --tracks the
    /// within-class scatter includes the tracker's errors, so the projection keeps the
    /// directions the tracker disturbs least relative to how far they separate the classes
    /// (through the tracker, 30 held-out clips on each of three splits: 83.3 / 90.0 / 80.0 %
    /// with 9 and `--states 8`, against 70.0 / 80.0 / 76.7 % without; see the voxtrack-motion
    /// docs).
    #[arg(long, value_name = "N")]
    discriminants: Option<usize>,
    /// Prior probability that a frame is a tracking error no movement explains (the
    /// recognizer's outlier term, stored in the model, e.g. 0.01) [default: 0, none].
    #[arg(long, value_name = "W")]
    outlier_weight: Option<f64>,
}

fn model_kind(args: &LearnArgs) -> anyhow::Result<ModelKind> {
    Ok(match args.kind.as_str() {
        "full" => ModelKind::Gaussian { covariance: CovarianceKind::Full },
        "diagonal" => ModelKind::Gaussian { covariance: CovarianceKind::Diagonal },
        "discrete" => ModelKind::Discrete { symbols: args.symbols },
        other => anyhow::bail!("--kind must be full, diagonal or discrete, got {other:?}"),
    })
}

/// Runs `voxtrack learn`.
pub fn run(args: &LearnArgs) -> anyhow::Result<()> {
    if args.unsupervised {
        return run_unsupervised(args);
    }
    let mut config = LearnConfig {
        kind: model_kind(args)?,
        seed: args.seed,
        augment_noise_m: args.tracking_noise.clone(),
        ..LearnConfig::default()
    };
    if let Some(states) = args.states {
        config.states = states;
    }
    if args.ergodic {
        config.topology = Topology::Ergodic;
    }
    if let Some(s) = args.pose_smoothing {
        config.features.pose_smoothing_secs = s;
    }
    if let Some(d) = args.discriminants {
        config.discriminant_dims = d;
    }
    if let Some(w) = args.outlier_weight {
        config.outliers.weight = w;
    }
    let clips = load_labelled_dir(&args.motions)?;
    anyhow::ensure!(!clips.is_empty(), "no .bvh clip in {}", args.motions.display());
    let classes = clips.iter().map(|c| c.label.as_str()).collect::<std::collections::BTreeSet<_>>().len();
    if let Some(d) = args.discriminants {
        anyhow::ensure!(
            (1..classes).contains(&d),
            "--discriminants {d}: must be 1 to the number of classes − 1 ({} here, {classes} classes)",
            classes.saturating_sub(1)
        );
    }
    let stems: std::collections::BTreeSet<String> =
        clips.iter().filter_map(|c| c.path.as_ref()?.file_stem()?.to_str().map(String::from)).collect();
    let tracked = match &args.tracks {
        Some(dir) => load_tracked_dir(dir)?
            .into_iter()
            .filter(|t| {
                t.path.as_ref().and_then(|p| p.file_stem()?.to_str()).is_some_and(|s| stems.contains(s))
            })
            .collect(),
        None => Vec::new(),
    };
    if let Some(dir) = &args.tracks {
        anyhow::ensure!(
            !tracked.is_empty(),
            "no track of a clip in {} under {}",
            args.motions.display(),
            dir.display()
        );
        println!("{} tracks of these clips from {}", tracked.len(), dir.display());
    }
    let start = std::time::Instant::now();
    let truth = if args.tracks_only { &[][..] } else { &clips[..] };
    let model = learn_supervised_with_tracks(truth, &tracked, &config)?;
    model.save(&args.out)?;
    let mut counts: BTreeMap<&str, usize> = BTreeMap::new();
    for c in &clips {
        *counts.entry(c.label.as_str()).or_default() += 1;
    }
    println!(
        "learned {} classes from {} clips in {:.1} s -> {}",
        model.class_count(),
        clips.len(),
        start.elapsed().as_secs_f64(),
        args.out.display()
    );
    for (label, n) in counts {
        println!("  {label:<24} {n:>3} clips");
    }
    Ok(())
}

fn run_unsupervised(args: &LearnArgs) -> anyhow::Result<()> {
    let k = args.classes.context("--unsupervised needs --classes K")?;
    let mut config = UnsupervisedConfig::default();
    config.learn.seed = args.seed;
    if args.kind != "full" || args.states.is_some() {
        config.learn.kind = model_kind(args)?;
    }
    if let Some(states) = args.states {
        config.learn.states = states;
    }
    // Labels, when there are any, are withheld from learning and only score the result.
    let (paths, sequences, labels) = match load_labelled_dir(&args.motions) {
        Ok(clips) => {
            let labels = Some(clips.iter().map(|c| c.label.clone()).collect::<Vec<_>>());
            let paths: Vec<PathBuf> = clips.iter().map(|c| c.path.clone().unwrap_or_default()).collect();
            let sequences: Vec<_> = clips.into_iter().map(|c| (c.poses, c.fps)).collect();
            (paths, sequences, labels)
        }
        Err(MotionError::NoLabel { .. }) => {
            let clips = load_motion_dir(&args.motions)?;
            let paths = clips.iter().map(|c| c.0.clone()).collect();
            (paths, clips.into_iter().map(|(_, p, fps)| (p, fps)).collect(), None)
        }
        Err(e) => return Err(e.into()),
    };
    anyhow::ensure!(!sequences.is_empty(), "no .bvh clip in {}", args.motions.display());
    let start = std::time::Instant::now();
    let result = learn_unsupervised(&sequences, k, &config)?;
    result.model.save(&args.out)?;
    println!(
        "discovered {k} classes from {} clips in {:.1} s ({} refinement rounds) -> {}",
        sequences.len(),
        start.elapsed().as_secs_f64(),
        result.rounds,
        args.out.display()
    );
    let names = result.model.labels();
    for (cluster, name) in names.iter().enumerate() {
        let members: Vec<String> = paths
            .iter()
            .zip(&result.assignments)
            .filter(|(_, a)| **a == cluster)
            .map(|(p, _)| p.file_stem().map_or_else(String::new, |s| s.to_string_lossy().into_owned()))
            .collect();
        println!("  {name} ({} clips): {}", members.len(), members.join(" "));
    }
    if let Some(labels) = labels {
        let refs: Vec<&str> = labels.iter().map(String::as_str).collect();
        println!("purity against the withheld labels: {:.3}", purity(&result.assignments, &refs));
    }
    Ok(())
}
