//! Unsupervised discovery of movement classes (thesis §5.3: learning without labels).
//!
//! 1. Initial partition, one of:
//!    - [`ClusterInit::HmmDistance`] (Smyth 1997, "Clustering sequences with hidden Markov
//!      models"): fit a small Gaussian HMM to each sequence alone, take the symmetrised
//!      per-frame log-likelihood distance
//!      `d(i, j) = ½ [(L_j(j) − L_i(j)) / T_j + (L_i(i) − L_j(i)) / T_i]`
//!      (`L_m(s)`: log-likelihood of sequence `s` under the model of `m`), and cut an
//!      average-linkage agglomerative tree into `K` clusters;
//!    - [`ClusterInit::FeatureSummary`] (default): k-means (best of [`KMEANS_RESTARTS`]
//!      seedings) over a per-sequence summary ([`sequence_summary`]: how much each feature
//!      varies, mean velocities and root motion), each summary component standardised.
//! 2. Refinement (k-means with HMMs as centroids): train one HMM per cluster, move every
//!    sequence to the cluster whose HMM gives it the highest likelihood, repeat until no
//!    sequence moves. A cluster left empty takes the sequence its own model explains worst.

use crate::MotionError;
use crate::emission::CovarianceKind;
use crate::features::{FeatureConfig, FeatureSequence, Normalizer, clip_feature_sequence};
use crate::kmeans::{KMeansConfig, kmeans};
use crate::model::{
    LearnConfig, ModelKind, MotionModelSet, Topology, learn_from_features, train_gaussian_hmm,
};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use voxtrack_core::JointPositions;

/// k-means++ seedings tried by [`ClusterInit::FeatureSummary`].
pub const KMEANS_RESTARTS: u64 = 20;

/// Floor added to a standard deviation before its log in [`SequenceSummary::LogSpreadAndMeans`]
/// (standardised units).
pub const SUMMARY_LOG_FLOOR: f64 = 0.05;

/// What [`sequence_summary`] keeps of a sequence.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SequenceSummary {
    /// Standard deviation over time of every feature, and the means of the non-posture ones.
    SpreadAndMeans,
    /// As `SpreadAndMeans` with `ln(sd + SUMMARY_LOG_FLOOR)` for the spreads: a performer
    /// moving twice as far shifts every spread by the same `ln 2`, while a feature that only
    /// one movement moves (a waving hand's oscillation) stands out by orders of magnitude.
    LogSpreadAndMeans,
    /// The means of the non-posture features only (velocities, the wrists' lift and
    /// oscillation, root motion): what the performer does, not how much.
    Means,
    /// Spread and mean of the features after the head's and feet's positions and velocities
    /// only: with [`crate::features::ArmFeatures::Invariant`], the wrists' lift, oscillation
    /// and compressed velocity, and the root motion, the features that vary least with style.
    ArmsAndRoot,
}

/// How the initial partition is made.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ClusterInit {
    /// Agglomerative clustering on HMM likelihood distances.
    HmmDistance,
    /// k-means on per-sequence feature mean and standard deviation.
    FeatureSummary,
}

/// Unsupervised learning settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct UnsupervisedConfig {
    /// Settings of the cluster HMMs (and the features). Default: [`LearnConfig::default`] with
    /// diagonal covariances and ergodic chains (the settings the purity below was measured
    /// with; with the earlier features diagonal beat full covariance, 0.68 against 0.64).
    pub learn: LearnConfig,
    /// Initial partition. Default [`ClusterInit::FeatureSummary`] (with the earlier features
    /// purity 0.68 against 0.42 for [`ClusterInit::HmmDistance`], K = 10).
    pub init: ClusterInit,
    /// Summary of [`ClusterInit::FeatureSummary`]. Default [`SequenceSummary::ArmsAndRoot`]
    /// (Bandai Namco dataset 2, K = 10: purity 0.957 after refinement; before the turn rate
    /// compared headings modulo π 0.879, against 0.679 for `SpreadAndMeans`, 0.657
    /// `LogSpreadAndMeans`, 0.557 `Means`: those split the run clips by style and merge a
    /// hand's raise with its wave).
    pub summary: SequenceSummary,
    /// States of the per-sequence HMMs of [`ClusterInit::HmmDistance`]. Default 4.
    pub init_states: usize,
    /// Most refinement rounds. Default 10.
    pub max_rounds: usize,
}

impl Default for UnsupervisedConfig {
    fn default() -> Self {
        Self {
            learn: LearnConfig {
                kind: ModelKind::Gaussian { covariance: CovarianceKind::Diagonal },
                topology: Topology::Ergodic,
                ..LearnConfig::default()
            },
            init: ClusterInit::FeatureSummary,
            summary: SequenceSummary::ArmsAndRoot,
            init_states: 4,
            max_rounds: 10,
        }
    }
}

/// Result of [`learn_unsupervised`].
#[derive(Debug, Clone, PartialEq)]
pub struct UnsupervisedResult {
    /// One HMM per discovered class, labelled `cluster-00` … (usable as a supervised model).
    pub model: MotionModelSet,
    /// Cluster of each input sequence after refinement.
    pub assignments: Vec<usize>,
    /// Cluster of each input sequence after the initial partition.
    pub initial_assignments: Vec<usize>,
    /// Refinement rounds run.
    pub rounds: usize,
}

/// Label of discovered cluster `k`.
pub fn cluster_label(k: usize) -> String {
    format!("cluster-{k:02}")
}

/// Cluster purity: the fraction of sequences whose cluster's majority label is theirs.
pub fn purity(assignments: &[usize], labels: &[&str]) -> f64 {
    let mut counts: BTreeMap<usize, BTreeMap<&str, usize>> = BTreeMap::new();
    for (a, l) in assignments.iter().zip(labels) {
        *counts.entry(*a).or_default().entry(l).or_default() += 1;
    }
    let majority: usize = counts.values().map(|c| c.values().copied().max().unwrap_or(0)).sum();
    majority as f64 / assignments.len().max(1) as f64
}

/// Average-linkage agglomerative clustering of a symmetric distance matrix into `k` clusters;
/// clusters are numbered by their smallest member.
pub fn agglomerative_average(distance: &[Vec<f64>], k: usize) -> Vec<usize> {
    let n = distance.len();
    let mut clusters: Vec<Vec<usize>> = (0..n).map(|i| vec![i]).collect();
    let link = |a: &[usize], b: &[usize]| -> f64 {
        let s: f64 = a.iter().flat_map(|i| b.iter().map(move |j| distance[*i][*j])).sum();
        s / (a.len() * b.len()) as f64
    };
    while clusters.len() > k.max(1) {
        let mut best = (0, 1, f64::INFINITY);
        for a in 0..clusters.len() {
            for b in a + 1..clusters.len() {
                let d = link(&clusters[a], &clusters[b]);
                if d < best.2 {
                    best = (a, b, d);
                }
            }
        }
        let merged = clusters.swap_remove(best.1);
        clusters[best.0].extend(merged);
    }
    for c in &mut clusters {
        c.sort_unstable();
    }
    clusters.sort();
    let mut out = vec![0; n];
    for (ci, c) in clusters.iter().enumerate() {
        for i in c {
            out[*i] = ci;
        }
    }
    out
}

/// Summary of a standardised feature sequence for [`ClusterInit::FeatureSummary`]: the
/// standard deviation over time of every feature (how much each hand, foot and the head
/// move, and how fast) and the mean of the velocity and root-motion features (direction of
/// travel and turning). Mean positions are left out: they carry the performer's posture,
/// which varies with style more than with the movement.
pub fn sequence_summary(
    sequence: &[Option<Vec<f64>>],
    config: &FeatureConfig,
    summary: SequenceSummary,
) -> Vec<f64> {
    let dimension = config.dimension();
    let frames: Vec<&Vec<f64>> = sequence.iter().flatten().collect();
    let n = frames.len().max(1) as f64;
    let mut mean = vec![0.0; dimension];
    for x in &frames {
        for (m, v) in mean.iter_mut().zip(x.iter()) {
            *m += v / n;
        }
    }
    let mut sd = vec![0.0; dimension];
    for x in &frames {
        for ((s, v), m) in sd.iter_mut().zip(x.iter()).zip(&mean) {
            *s += (v - m) * (v - m) / n;
        }
    }
    if summary == SequenceSummary::ArmsAndRoot {
        let from = (2 * config.position_dimensions()).min(dimension);
        let mut out: Vec<f64> = sd[from..].iter().map(|v| v.sqrt()).collect();
        out.extend_from_slice(&mean[from..]);
        return out;
    }
    let mut out: Vec<f64> = match summary {
        SequenceSummary::SpreadAndMeans => sd.into_iter().map(f64::sqrt).collect(),
        SequenceSummary::LogSpreadAndMeans => {
            sd.into_iter().map(|v| (v.sqrt() + SUMMARY_LOG_FLOOR).ln()).collect()
        }
        SequenceSummary::Means | SequenceSummary::ArmsAndRoot => Vec::new(),
    };
    out.extend_from_slice(&mean[config.position_dimensions().min(dimension)..]);
    out
}

fn groups_of(assignments: &[usize], k: usize) -> BTreeMap<String, Vec<usize>> {
    let mut g = BTreeMap::new();
    for c in 0..k {
        g.insert(cluster_label(c), Vec::new());
    }
    for (i, a) in assignments.iter().enumerate() {
        g.entry(cluster_label(*a)).or_insert_with(Vec::new).push(i);
    }
    g
}

/// Discovers `k` movement classes from unlabelled pose sequences `(poses, fps)`.
pub fn learn_unsupervised(
    sequences: &[(Vec<JointPositions>, f64)],
    k: usize,
    config: &UnsupervisedConfig,
) -> Result<UnsupervisedResult, MotionError> {
    if k == 0 || k > sequences.len() {
        return Err(MotionError::InvalidParameter {
            field: "k",
            value: k.to_string(),
            why: "must be between 1 and the number of sequences",
        });
    }
    let fc = &config.learn.features;
    let both: Vec<FeatureSequence> =
        sequences.par_iter().map(|(p, fps)| clip_feature_sequence(p, *fps, fc)).collect::<Result<_, _>>()?;
    let (raw, poses): (Vec<_>, Vec<_>) = both.into_iter().map(|s| (s.values, s.poses)).unzip();
    let normalizer = Normalizer::fit(raw.iter().map(|s| s.as_slice()), fc.dimension())?;
    let z: Vec<Vec<Option<Vec<f64>>>> =
        raw.iter().map(|s| normalizer.normalize_sequence(s)).collect::<Result<_, _>>()?;
    let lengths: Vec<f64> = z.iter().map(|s| s.iter().flatten().count().max(1) as f64).collect();

    let initial = match config.init {
        ClusterInit::HmmDistance => {
            let small = LearnConfig {
                states: config.init_states.max(1),
                topology: Topology::Ergodic,
                ..config.learn.clone()
            };
            let models = z
                .par_iter()
                .enumerate()
                .map(|(i, s)| {
                    train_gaussian_hmm(
                        &[s.as_slice()],
                        &small,
                        CovarianceKind::Diagonal,
                        &format!("sequence {i}"),
                    )
                })
                .collect::<Result<Vec<_>, _>>()?;
            // ll[m][s]: log-likelihood of sequence s under model m, per frame.
            let ll: Vec<Vec<f64>> = models
                .par_iter()
                .map(|m| z.iter().zip(&lengths).map(|(s, t)| m.log_likelihood(s) / t).collect())
                .collect();
            let n = z.len();
            let mut d = vec![vec![0.0; n]; n];
            for i in 0..n {
                for j in 0..n {
                    d[i][j] = 0.5 * ((ll[j][j] - ll[i][j]) + (ll[i][i] - ll[j][i]));
                }
            }
            agglomerative_average(&d, k)
        }
        ClusterInit::FeatureSummary => {
            let summaries: Vec<Vec<f64>> =
                z.iter().map(|s| sequence_summary(s, fc, config.summary)).collect();
            // Standardise the summary components across sequences.
            let refs_seq: Vec<Option<Vec<f64>>> = summaries.iter().cloned().map(Some).collect();
            let sn = Normalizer::fit([refs_seq.as_slice()], summaries[0].len())?;
            let standardised: Vec<Vec<f64>> =
                summaries.iter().map(|x| sn.normalize(x)).collect::<Result<_, _>>()?;
            let refs: Vec<&[f64]> = standardised.iter().map(|s| s.as_slice()).collect();
            // Best of several k-means++ seedings (lowest inertia).
            let mut best: Option<crate::kmeans::KMeansFit> = None;
            for r in 0..KMEANS_RESTARTS {
                let seed = config.learn.seed.wrapping_add(r);
                let fit = kmeans(&refs, &KMeansConfig { seed, ..KMeansConfig::new(k) })?;
                if best.as_ref().is_none_or(|b| fit.inertia < b.inertia) {
                    best = Some(fit);
                }
            }
            best.map(|b| b.assignments).unwrap_or_default()
        }
    };

    let mut assignments = initial.clone();
    let mut rounds = 0;
    let mut model =
        learn_from_features(&groups_of(&assignments, k), &z, &poses, normalizer.clone(), None, &config.learn);
    while rounds < config.max_rounds {
        let current = model?;
        rounds += 1;
        let scores: Vec<Vec<f64>> = z.par_iter().map(|s| current.class_log_likelihoods(s)).collect();
        let mut next: Vec<usize> = scores
            .iter()
            .map(|s| s.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)).map_or(0, |(c, _)| c))
            .collect();
        // Refill empty clusters with the sequence worst explained by its own cluster.
        for c in 0..k {
            if next.contains(&c) {
                continue;
            }
            let mut counts = vec![0usize; k];
            for a in &next {
                counts[*a] += 1;
            }
            let worst = (0..next.len()).filter(|i| counts[next[*i]] > 1).min_by(|a, b| {
                (scores[*a][next[*a]] / lengths[*a]).total_cmp(&(scores[*b][next[*b]] / lengths[*b]))
            });
            if let Some(w) = worst {
                next[w] = c;
            }
        }
        if next == assignments {
            model = Ok(current);
            break;
        }
        assignments = next;
        model = learn_from_features(
            &groups_of(&assignments, k),
            &z,
            &poses,
            normalizer.clone(),
            None,
            &config.learn,
        );
    }
    Ok(UnsupervisedResult { model: model?, assignments, initial_assignments: initial, rounds })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn purity_and_agglomeration() {
        assert_eq!(purity(&[0, 0, 1, 1], &["a", "a", "b", "b"]), 1.0);
        assert_eq!(purity(&[0, 0, 0, 0], &["a", "a", "b", "b"]), 0.5);
        let pts: [f64; 6] = [0.0, 0.1, 0.2, 5.0, 5.1, 9.0];
        let d: Vec<Vec<f64>> = pts.iter().map(|a| pts.iter().map(|b| (a - b).abs()).collect()).collect();
        assert_eq!(agglomerative_average(&d, 3), vec![0, 0, 0, 1, 1, 2]);
    }
}
