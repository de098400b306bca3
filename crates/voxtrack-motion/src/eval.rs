//! Cross-validation of supervised recognition: folds, confusion matrix, online latency.

use crate::features::Normalizer;
use crate::model::{LearnConfig, clips_features, learn_codebook, learn_from_raw, tempo_variants};
use crate::online::{latency_frames, recognize};
use crate::vlmm::{Vlmm, VlmmConfig};
use crate::{LabelledClip, MotionError};
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand::seq::SliceRandom;
use std::collections::BTreeMap;
use voxtrack_core::{CanonicalJoint, JointPositions};

/// A joint moving faster than this (m/s, world) marks the start of the movement.
pub const ONSET_SPEED_MPS: f64 = 0.3;

/// Joints watched for the movement's onset.
const ONSET_JOINTS: [CanonicalJoint; 5] = crate::features::FEATURE_JOINTS;

/// How one test clip was recognized.
#[derive(Debug, Clone, PartialEq)]
pub struct ClipOutcome {
    /// Index of the clip in the input.
    pub clip: usize,
    /// True class.
    pub truth: String,
    /// Recognized class (whole clip).
    pub predicted: String,
    /// Frames from the clip start until the online label equals the true class and stays
    /// so; `None` when it is wrong on the last frame.
    pub latency_frames: Option<usize>,
    /// First frame of the movement ([`motion_onset_frame`]).
    pub onset_frame: usize,
    /// Frames in the clip.
    pub frames: usize,
    /// Frames per second.
    pub fps: f64,
}

/// Cross-validation results.
#[derive(Debug, Clone, PartialEq)]
pub struct CrossValReport {
    /// Class labels, sorted (rows and columns of the confusion matrix).
    pub labels: Vec<String>,
    /// `confusion[truth][predicted]` clip counts.
    pub confusion: Vec<Vec<usize>>,
    /// Every test clip, in input order.
    pub outcomes: Vec<ClipOutcome>,
}

impl CrossValReport {
    /// Fraction of test clips recognized correctly.
    pub fn accuracy(&self) -> f64 {
        let correct = self.outcomes.iter().filter(|o| o.truth == o.predicted).count();
        correct as f64 / self.outcomes.len().max(1) as f64
    }

    /// Mean time (s) from the clip start until the online label is right and stays right;
    /// a clip that ends wrong counts its full length.
    pub fn mean_latency_from_start_secs(&self) -> f64 {
        self.mean_secs(|o| o.latency_frames.unwrap_or(o.frames) as f64)
    }

    /// As [`CrossValReport::mean_latency_from_start_secs`], counted from the movement's onset
    /// (0 when the label was right before the onset).
    pub fn mean_latency_from_onset_secs(&self) -> f64 {
        self.mean_secs(|o| o.latency_frames.unwrap_or(o.frames).saturating_sub(o.onset_frame) as f64)
    }

    fn mean_secs(&self, frames: impl Fn(&ClipOutcome) -> f64) -> f64 {
        let sum: f64 = self.outcomes.iter().map(|o| frames(o) / o.fps).sum();
        sum / self.outcomes.len().max(1) as f64
    }

    /// The confusion matrix as a text table (rows: truth, columns: predicted, numbered as
    /// the label list printed above it).
    pub fn confusion_table(&self) -> String {
        let mut s = String::new();
        for (i, l) in self.labels.iter().enumerate() {
            s.push_str(&format!("  {i:>2} {l}\n"));
        }
        s.push_str("truth\\pred");
        for i in 0..self.labels.len() {
            s.push_str(&format!("{i:>4}"));
        }
        s.push('\n');
        for (i, row) in self.confusion.iter().enumerate() {
            s.push_str(&format!("{i:>10}"));
            for v in row {
                s.push_str(&format!("{v:>4}"));
            }
            s.push('\n');
        }
        s
    }
}

/// First frame at which one of the hands, head or feet moves faster than
/// [`ONSET_SPEED_MPS`] (world speed over 0.1 s); the last frame if none does.
pub fn motion_onset_frame(poses: &[JointPositions], fps: f64) -> usize {
    let lag = ((0.1 * fps).round() as usize).max(1);
    for t in lag..poses.len() {
        let dt = lag as f64 / fps;
        let fast = ONSET_JOINTS
            .iter()
            .any(|j| (poses[t].get(*j) - poses[t - lag].get(*j)).norm() / dt > ONSET_SPEED_MPS);
        if fast {
            return t - lag;
        }
    }
    poses.len().saturating_sub(1)
}

/// `k` folds of test indices, each class spread evenly over them (seeded shuffle within
/// each class). `k` ≥ the largest class size gives leave-one-clip-out per class.
pub fn stratified_folds(labels: &[&str], k: usize, seed: u64) -> Vec<Vec<usize>> {
    let k = k.max(1);
    let mut by_class: BTreeMap<&str, Vec<usize>> = BTreeMap::new();
    for (i, l) in labels.iter().enumerate() {
        by_class.entry(l).or_default().push(i);
    }
    let mut rng = StdRng::seed_from_u64(seed);
    let mut folds = vec![Vec::new(); k];
    let mut next = 0;
    for idx in by_class.values_mut() {
        idx.shuffle(&mut rng);
        for i in idx.iter() {
            folds[next % k].push(*i);
            next += 1;
        }
    }
    for f in &mut folds {
        f.sort_unstable();
    }
    folds.retain(|f| !f.is_empty());
    folds
}

/// One fold per distinct group value (e.g. style): hold each group out in turn.
pub fn group_folds(groups: &[&str]) -> Vec<Vec<usize>> {
    let mut by: BTreeMap<&str, Vec<usize>> = BTreeMap::new();
    for (i, g) in groups.iter().enumerate() {
        by.entry(g).or_default().push(i);
    }
    by.into_values().collect()
}

/// Trains on everything outside each fold and recognizes the fold's clips from their poses.
pub fn cross_validate(
    clips: &[LabelledClip],
    folds: &[Vec<usize>],
    config: &LearnConfig,
) -> Result<CrossValReport, MotionError> {
    let raw = clips_features(clips, &config.features)?;
    let variants = tempo_variants(clips, config)?;
    let labels: Vec<String> = {
        let mut l: Vec<String> = clips.iter().map(|c| c.label.clone()).collect();
        l.sort();
        l.dedup();
        l
    };
    let mut confusion = vec![vec![0; labels.len()]; labels.len()];
    let mut outcomes = Vec::new();
    for fold in folds {
        let train: Vec<(&str, &crate::features::FeatureSequence)> = (0..clips.len())
            .filter(|i| !fold.contains(i))
            .flat_map(|i| {
                std::iter::once(&raw[i]).chain(&variants[i]).map(move |s| (clips[i].label.as_str(), s))
            })
            .collect();
        let model = learn_from_raw(&train, config)?;
        for i in fold {
            let clip = &clips[*i];
            let rec = recognize(&model, &clip.poses, clip.fps)?;
            let t = labels.binary_search(&clip.label).unwrap_or(0);
            let p = labels.binary_search(&rec.label).unwrap_or(0);
            confusion[t][p] += 1;
            outcomes.push(ClipOutcome {
                clip: *i,
                truth: clip.label.clone(),
                predicted: rec.label.clone(),
                latency_frames: latency_frames(&rec.frames, &clip.label),
                onset_frame: motion_onset_frame(&clip.poses, clip.fps),
                frames: clip.poses.len(),
                fps: clip.fps,
            });
        }
    }
    outcomes.sort_by_key(|o| o.clip);
    Ok(CrossValReport { labels, confusion, outcomes })
}

/// As [`cross_validate`], with one variable-length Markov model per class ([`crate::vlmm`])
/// over a k-means alphabet of `vlmm.alphabet` symbols learned on each fold's training clips
/// (features, standardisation and seed from `config`).
pub fn cross_validate_vlmm(
    clips: &[LabelledClip],
    folds: &[Vec<usize>],
    config: &LearnConfig,
    vlmm: &VlmmConfig,
) -> Result<CrossValReport, MotionError> {
    let raw: Vec<Vec<Option<Vec<f64>>>> =
        clips_features(clips, &config.features)?.into_iter().map(|s| s.values).collect();
    let labels: Vec<String> = {
        let mut l: Vec<String> = clips.iter().map(|c| c.label.clone()).collect();
        l.sort();
        l.dedup();
        l
    };
    let mut confusion = vec![vec![0; labels.len()]; labels.len()];
    let mut outcomes = Vec::new();
    for fold in folds {
        let train: Vec<usize> = (0..clips.len()).filter(|i| !fold.contains(i)).collect();
        let normalizer =
            Normalizer::fit(train.iter().map(|i| raw[*i].as_slice()), config.features.dimension())?;
        let z: Vec<Vec<Option<Vec<f64>>>> =
            raw.iter().map(|s| normalizer.normalize_sequence(s)).collect::<Result<_, _>>()?;
        let train_z: Vec<Vec<Option<Vec<f64>>>> = train.iter().map(|i| z[*i].clone()).collect();
        let codebook = learn_codebook(&train_z, vlmm.alphabet, config.seed)?;
        let models: Vec<Vlmm> = labels
            .iter()
            .map(|l| {
                let seqs: Vec<Vec<Option<usize>>> = train
                    .iter()
                    .filter(|i| clips[**i].label == *l)
                    .map(|i| codebook.quantize_sequence(&z[*i]))
                    .collect();
                let refs: Vec<&[Option<usize>]> = seqs.iter().map(|s| s.as_slice()).collect();
                Vlmm::fit(&refs, vlmm)
            })
            .collect();
        for i in fold {
            let clip = &clips[*i];
            let symbols = codebook.quantize_sequence(&z[*i]);
            // Online: cumulative log-likelihood of the prefix under each class.
            let mut scores = vec![0.0; labels.len()];
            let mut history: Vec<usize> = Vec::new();
            let mut frames = Vec::with_capacity(symbols.len());
            for s in &symbols {
                if let Some(s) = s
                    && (!vlmm.collapse_repeats || history.last() != Some(s))
                {
                    for (score, m) in scores.iter_mut().zip(&models) {
                        *score += m.probability(&history, *s).ln();
                    }
                    history.push(*s);
                }
                let best = scores.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)).map(|(k, _)| k);
                frames.push(if history.is_empty() { None } else { best.map(|k| labels[k].clone()) });
            }
            let predicted = frames.last().cloned().flatten().unwrap_or_default();
            let t = labels.binary_search(&clip.label).unwrap_or(0);
            let p = labels.binary_search(&predicted).unwrap_or(0);
            confusion[t][p] += 1;
            outcomes.push(ClipOutcome {
                clip: *i,
                truth: clip.label.clone(),
                predicted,
                latency_frames: latency_frames(&frames, &clip.label),
                onset_frame: motion_onset_frame(&clip.poses, clip.fps),
                frames: clip.poses.len(),
                fps: clip.fps,
            });
        }
    }
    outcomes.sort_by_key(|o| o.clip);
    Ok(CrossValReport { labels, confusion, outcomes })
}
