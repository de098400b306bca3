//! Unsupervised discovery of movement classes (thesis §5.3) on Bandai Namco dataset 2:
//! the labels are withheld while learning and used only to score the clusters.
//!
//! `cargo run --release -p voxtrack-motion --example unsupervised [-- DIR] [--k K]
//! [--init hmm|summary] [--summary spread|log-spread] [--rounds N] [--states N] [--init-states N]`
//!
//! Prints the cluster purity after the initial partition and after refinement, and the
//! cluster × class table.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;
use voxtrack_motion::{ClusterInit, UnsupervisedConfig, learn_unsupervised, load_labelled_dir, purity};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let mut dir = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/data/mocap/bandai-namco/dataset-2"
    ));
    let mut k = 10;
    let mut config = UnsupervisedConfig::default();
    while let Some(a) = args.next() {
        match a.as_str() {
            "--k" => k = args.next().ok_or("--k K")?.parse()?,
            "--states" => config.learn.states = args.next().ok_or("--states N")?.parse()?,
            "--init-states" => config.init_states = args.next().ok_or("--init-states N")?.parse()?,
            "--min-variance" => config.learn.min_variance = args.next().ok_or("--min-variance V")?.parse()?,
            "--summary" => {
                config.summary = match args.next().ok_or("--summary spread|log-spread")?.as_str() {
                    "spread" => voxtrack_motion::SequenceSummary::SpreadAndMeans,
                    "log-spread" => voxtrack_motion::SequenceSummary::LogSpreadAndMeans,
                    "means" => voxtrack_motion::SequenceSummary::Means,
                    "arms-and-root" => voxtrack_motion::SequenceSummary::ArmsAndRoot,
                    other => return Err(format!("unknown summary {other}").into()),
                }
            }
            "--rounds" => config.max_rounds = args.next().ok_or("--rounds N")?.parse()?,
            "--init" => {
                config.init = match args.next().ok_or("--init hmm|summary")?.as_str() {
                    "hmm" => ClusterInit::HmmDistance,
                    "summary" => ClusterInit::FeatureSummary,
                    other => return Err(format!("unknown init {other}").into()),
                }
            }
            other => dir = PathBuf::from(other),
        }
    }
    if !dir.is_dir() {
        println!("skipped: {} missing", dir.display());
        return Ok(());
    }
    let clips = load_labelled_dir(&dir)?;
    let sequences: Vec<_> = clips.iter().map(|c| (c.poses.clone(), c.fps)).collect();
    let labels: Vec<&str> = clips.iter().map(|c| c.label.as_str()).collect();
    println!(
        "{} clips, K = {k}, init {:?}, summary {:?}, {} states per cluster HMM",
        clips.len(),
        config.init,
        config.summary,
        config.learn.states
    );
    let t = Instant::now();
    let result = learn_unsupervised(&sequences, k, &config)?;
    println!(
        "purity: initial partition {:.3}, after {} refinement rounds {:.3} ({:.1} s)",
        purity(&result.initial_assignments, &labels),
        result.rounds,
        purity(&result.assignments, &labels),
        t.elapsed().as_secs_f64()
    );
    let mut table: BTreeMap<usize, BTreeMap<&str, usize>> = BTreeMap::new();
    for (a, l) in result.assignments.iter().zip(&labels) {
        *table.entry(*a).or_default().entry(l).or_default() += 1;
    }
    for (cluster, counts) in table {
        let total: usize = counts.values().sum();
        let parts: Vec<String> = counts.iter().map(|(l, n)| format!("{l} {n}")).collect();
        println!("  cluster-{cluster:02} ({total:>3}): {}", parts.join(", "));
    }
    Ok(())
}
