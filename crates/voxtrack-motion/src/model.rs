//! The model set (one HMM per movement class), supervised learning, and the model file.

use crate::emission::{CovarianceKind, DiscreteEmission, GaussianEmission};
use crate::features::{
    FeatureConfig, FeatureSequence, Normalizer, POSE_DIMS, clip_feature_sequence, sequence_feature_sequence,
    sequence_features,
};
use crate::hmm::{BaumWelchConfig, Emission, Hmm, TrainableEmission};
use crate::kmeans::{KMeans, KMeansConfig, kmeans};
use crate::lda::{Projection, fit_lda};
use crate::{LabelledClip, MotionError, TrackedClip};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;
use voxtrack_core::JointPositions;

/// Version of the model file this build writes and reads.
pub const MODEL_FORMAT_VERSION: u32 = 3;

/// Largest forward jump of the default left-to-right class HMMs.
pub const DEFAULT_MAX_JUMP: usize = 2;

/// At most this many frames feed the k-means of the discrete alphabet (evenly subsampled).
pub const MAX_CODEBOOK_TRAINING_FRAMES: usize = 20_000;

/// Which emission model the class HMMs use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "type")]
pub enum ModelKind {
    /// Gaussian states over the standardised feature vector.
    Gaussian {
        /// Diagonal or full covariance.
        covariance: CovarianceKind,
    },
    /// Discrete states over a k-means alphabet of the standardised features (shared by all
    /// classes).
    Discrete {
        /// Alphabet size.
        symbols: usize,
    },
}

/// Allowed transitions of a class HMM.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "type")]
pub enum Topology {
    /// Every transition allowed; states initialised by k-means over the class's frames.
    Ergodic,
    /// Left-to-right (Bakis): from state `i` to `i..=i + max_jump`; states initialised by
    /// cutting each clip into `N` equal parts.
    LeftRight {
        /// Largest forward jump.
        max_jump: usize,
    },
    /// As left-to-right, and the last state may return to the first (repeated movements).
    Cyclic {
        /// Largest forward jump.
        max_jump: usize,
    },
}

/// The recognizer's allowance for frames that no movement explains (a tracker's error: an arm
/// stuck to the body, a model turned round, a pose fitted to a person half out of the box).
///
/// Every state's emission density becomes `(1 − weight) · b_i(z) + weight · N(z; 0, sigma² I)`
/// over the standardised observation `z`; the second term is the same for every class and
/// state, so a frame far from all of them costs every class about the same and cannot decide
/// the clip alone, while frames a state explains are scored as before. `weight` 0 = plain
/// emissions. Only recognition uses it (Baum–Welch learns the plain emissions). For discrete
/// models the outlier term is uniform over the alphabet.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OutlierModel {
    /// Prior probability that a frame is an outlier, in [0, 1). Default 0 (off).
    pub weight: f64,
    /// Standard deviation of the outlier density (standardised units, > 0). Default 3.
    pub sigma: f64,
}

impl Default for OutlierModel {
    fn default() -> Self {
        Self { weight: 0.0, sigma: 3.0 }
    }
}

impl OutlierModel {
    /// No outlier term: the class HMMs' own emissions.
    pub const NONE: Self = Self { weight: 0.0, sigma: 3.0 };

    /// Checks `weight` in [0, 1) and `sigma` finite and > 0.
    pub fn validate(&self) -> Result<(), MotionError> {
        if !(0.0..1.0).contains(&self.weight) {
            return Err(MotionError::InvalidParameter {
                field: "outlier weight",
                value: self.weight.to_string(),
                why: "must be in [0, 1)",
            });
        }
        if !(self.sigma.is_finite() && self.sigma > 0.0) {
            return Err(MotionError::InvalidParameter {
                field: "outlier sigma",
                value: self.sigma.to_string(),
                why: "must be finite and > 0",
            });
        }
        Ok(())
    }

    /// `ln N(z; 0, sigma² I)`.
    pub fn log_density(&self, z: &[f64]) -> f64 {
        let var = self.sigma * self.sigma;
        let q: f64 = z.iter().map(|v| v * v).sum();
        -0.5 * (z.len() as f64 * (std::f64::consts::TAU * var).ln() + q / var)
    }

    /// Mixes `log_b` (a state's log emission) with the outlier term `log_outlier`:
    /// `ln((1 − w) e^log_b + w e^log_outlier)`; `log_b` unchanged when `weight` is 0.
    pub fn mix(&self, log_b: f64, log_outlier: f64) -> f64 {
        if self.weight <= 0.0 {
            return log_b;
        }
        let a = (1.0 - self.weight).ln() + log_b;
        let b = self.weight.ln() + log_outlier;
        let m = a.max(b);
        if m == f64::NEG_INFINITY { m } else { m + ((a - m).exp() + (b - m).exp()).ln() }
    }
}

/// Learning settings. The defaults are those the crossval figures were measured with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LearnConfig {
    /// Feature extraction.
    pub features: FeatureConfig,
    /// Emission model. Default Gaussian, full covariance.
    pub kind: ModelKind,
    /// States per class HMM. Default 12.
    pub states: usize,
    /// Transition structure. Default left-to-right with jumps of at most 2 states (a wave's
    /// model must then pass through its waving states: style hold-out 97.1 % against 95.7 %
    /// ergodic, whole clips 99.3 % both).
    pub topology: Topology,
    /// Initial self-transition probability. Default 0.9 (a state lasts ≈ 10 frames).
    pub initial_self_transition: f64,
    /// Variance floor of the Gaussian states, in standardised units (for a full covariance:
    /// the ridge added to its diagonal). Default 0.3 (large: it keeps the states broad enough
    /// to generalise to unseen clips and styles).
    pub min_variance: f64,
    /// Laplace pseudocount of the discrete emissions. Default 0.1.
    pub discrete_pseudocount: f64,
    /// Baum–Welch.
    pub baum_welch: BaumWelchConfig,
    /// Seed of every random choice (k-means++ seeding).
    pub seed: u64,
    /// Project the standardised features onto this many linear discriminants of the training
    /// classes before the HMMs ([`crate::lda`]); 0 = no projection. Default 0.
    pub discriminant_dims: usize,
    /// Ridge added to the within-class scatter of the discriminant analysis. Default 0.01.
    pub discriminant_ridge: f64,
    /// Tempo augmentation: for each factor `a`, every training clip is added again played
    /// `a` times as fast ([`resample_tempo`]; styles differ in tempo). Default empty.
    pub augment_tempi: Vec<f64>,
    /// Tracking-noise augmentation: for each `σ` (m), every training clip is added again with
    /// every joint coordinate displaced by a temporally correlated Gaussian noise of standard
    /// deviation `σ` ([`add_tracking_noise`]), so that the models also cover tracked poses.
    /// Default empty.
    pub augment_noise_m: Vec<f64>,
    /// The recognizer's outlier term, stored in the model ([`OutlierModel`]). Default
    /// [`OutlierModel::default`].
    pub outliers: OutlierModel,
}

impl Default for LearnConfig {
    fn default() -> Self {
        Self {
            features: FeatureConfig::default(),
            kind: ModelKind::Gaussian { covariance: CovarianceKind::Full },
            states: 12,
            topology: Topology::LeftRight { max_jump: DEFAULT_MAX_JUMP },
            initial_self_transition: 0.9,
            min_variance: 0.3,
            discrete_pseudocount: 0.1,
            baum_welch: BaumWelchConfig::default(),
            seed: 0,
            discriminant_dims: 0,
            discriminant_ridge: 0.01,
            augment_tempi: Vec::new(),
            augment_noise_m: Vec::new(),
            outliers: OutlierModel::default(),
        }
    }
}

impl LearnConfig {
    fn validate(&self) -> Result<(), MotionError> {
        self.features.validate()?;
        self.outliers.validate()?;
        let bad = |field, value: String, why| Err(MotionError::InvalidParameter { field, value, why });
        if self.states == 0 {
            return bad("states", "0".into(), "must be >= 1");
        }
        if !(self.initial_self_transition > 0.0 && self.initial_self_transition < 1.0) {
            return bad(
                "initial_self_transition",
                self.initial_self_transition.to_string(),
                "must be in (0, 1)",
            );
        }
        if !(self.min_variance.is_finite() && self.min_variance > 0.0) {
            return bad("min_variance", self.min_variance.to_string(), "must be > 0");
        }
        if let Some(a) = self.augment_noise_m.iter().find(|a| !(a.is_finite() && **a >= 0.0)) {
            return bad("augment_noise_m", a.to_string(), "must be >= 0");
        }
        if let Some(a) = self.augment_tempi.iter().find(|a| !(a.is_finite() && **a > 0.0)) {
            return bad("augment_tempi", a.to_string(), "factors must be > 0");
        }
        if let ModelKind::Discrete { symbols } = self.kind
            && symbols == 0
        {
            return bad("symbols", "0".into(), "must be >= 1");
        }
        Ok(())
    }
}

/// One class: its name and HMM.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClassModel<E> {
    /// Movement name (`wave-left-hand`).
    pub label: String,
    /// The class HMM, over standardised features (Gaussian) or alphabet symbols (discrete).
    pub hmm: Hmm<E>,
    /// Number of training sequences.
    pub training_sequences: usize,
    /// Per state, the posterior-weighted mean of the pose vectors
    /// ([`crate::features::FrameFeatures::pose_values`], not standardised) of the training
    /// frames: what [`crate::predict_next`] expects in that state.
    pub state_pose_means: Vec<Vec<f64>>,
}

/// The class HMMs of a model set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "type")]
pub enum ClassModels {
    /// Gaussian HMMs.
    Gaussian {
        /// One per class, sorted by label.
        classes: Vec<ClassModel<GaussianEmission>>,
    },
    /// Discrete HMMs over a shared alphabet.
    Discrete {
        /// The k-means alphabet over standardised features.
        codebook: KMeans,
        /// One per class, sorted by label.
        classes: Vec<ClassModel<DiscreteEmission>>,
    },
}

/// A learned set of movement models: what `voxtrack learn` writes and `voxtrack recognize`
/// reads (JSON, see [`MotionModelSet::save`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MotionModelSet {
    /// [`MODEL_FORMAT_VERSION`] of the file.
    pub format_version: u32,
    /// Feature extraction the models were learned with (recognition must use the same).
    pub features: FeatureConfig,
    /// Standardisation of the features.
    pub normalizer: Normalizer,
    /// Optional discriminant projection applied after standardisation.
    #[serde(default)]
    pub projection: Option<Projection>,
    /// The class models.
    pub models: ClassModels,
    /// The recognizer's outlier term ([`OutlierModel`]).
    pub outliers: OutlierModel,
}

/// Per-class chain tables in log space, for the online forward recursion.
#[derive(Debug, Clone)]
pub(crate) struct ChainTables {
    pub log_initial: Vec<f64>,
    pub log_transition: Vec<f64>,
    pub transition: Vec<f64>,
}

impl MotionModelSet {
    /// Class labels in model order (sorted).
    pub fn labels(&self) -> Vec<&str> {
        match &self.models {
            ClassModels::Gaussian { classes } => classes.iter().map(|c| c.label.as_str()).collect(),
            ClassModels::Discrete { classes, .. } => classes.iter().map(|c| c.label.as_str()).collect(),
        }
    }

    /// Number of classes.
    pub fn class_count(&self) -> usize {
        match &self.models {
            ClassModels::Gaussian { classes } => classes.len(),
            ClassModels::Discrete { classes, .. } => classes.len(),
        }
    }

    pub(crate) fn chain_tables(&self) -> Vec<ChainTables> {
        fn tables<E: Emission>(h: &Hmm<E>) -> ChainTables {
            ChainTables {
                log_initial: h.log_initial(),
                log_transition: h.log_transition(),
                transition: h.transition().to_vec(),
            }
        }
        match &self.models {
            ClassModels::Gaussian { classes } => classes.iter().map(|c| tables(&c.hmm)).collect(),
            ClassModels::Discrete { classes, .. } => classes.iter().map(|c| tables(&c.hmm)).collect(),
        }
    }

    /// `log b_i(z)` per class and state for one standardised feature vector, each mixed with
    /// the model's outlier term ([`OutlierModel`]).
    pub(crate) fn frame_log_emissions(&self, z: &Vec<f64>) -> Vec<Vec<f64>> {
        let o = &self.outliers;
        match &self.models {
            ClassModels::Gaussian { classes } => {
                let log_outlier = o.log_density(z);
                classes
                    .iter()
                    .map(|c| {
                        (0..c.hmm.n_states())
                            .map(|i| o.mix(c.hmm.emission().log_prob(i, z), log_outlier))
                            .collect()
                    })
                    .collect()
            }
            ClassModels::Discrete { codebook, classes } => {
                let s = codebook.quantize(z);
                let log_outlier = -(codebook.k().max(1) as f64).ln();
                classes
                    .iter()
                    .map(|c| {
                        (0..c.hmm.n_states())
                            .map(|i| o.mix(c.hmm.emission().log_prob(i, &s), log_outlier))
                            .collect()
                    })
                    .collect()
            }
        }
    }

    /// Expected pose vector of each state of class `class`.
    pub(crate) fn state_means(&self, class: usize) -> Vec<Vec<f64>> {
        match &self.models {
            ClassModels::Gaussian { classes } => classes[class].state_pose_means.clone(),
            ClassModels::Discrete { classes, .. } => classes[class].state_pose_means.clone(),
        }
    }

    /// Log-likelihood of an observation sequence under each class (model order), with the
    /// class HMMs' plain emissions (without the [`OutlierModel`] term the recognizer adds).
    pub fn class_log_likelihoods(&self, standardised: &[Option<Vec<f64>>]) -> Vec<f64> {
        match &self.models {
            ClassModels::Gaussian { classes } => {
                classes.iter().map(|c| c.hmm.log_likelihood(standardised)).collect()
            }
            ClassModels::Discrete { codebook, classes } => {
                let symbols = codebook.quantize_sequence(standardised);
                classes.iter().map(|c| c.hmm.log_likelihood(&symbols)).collect()
            }
        }
    }

    /// The model's observation for one raw feature vector: standardised, then projected
    /// when the model has a projection.
    pub fn observation(&self, raw: &[f64]) -> Result<Vec<f64>, MotionError> {
        let z = self.normalizer.normalize(raw)?;
        Ok(match &self.projection {
            Some(p) => p.apply(&z),
            None => z,
        })
    }

    /// Dimension of the observations the HMMs see.
    pub fn observation_dimension(&self) -> usize {
        self.projection.as_ref().map_or(self.normalizer.dimension(), Projection::output_dimension)
    }

    /// Observations ([`MotionModelSet::observation`]) of a pose sequence.
    pub fn observations(
        &self,
        poses: &[Option<JointPositions>],
        fps: f64,
    ) -> Result<Vec<Option<Vec<f64>>>, MotionError> {
        sequence_features(poses, fps, &self.features)?
            .iter()
            .map(|x| x.as_ref().map(|x| self.observation(x)).transpose())
            .collect()
    }

    /// Checks version, dimensions and every HMM.
    pub fn validate(&self) -> Result<(), MotionError> {
        let dim = self.features.dimension();
        let bad = |field: String, why: String| Err(MotionError::InvalidModel { field, why });
        if let Err(e) = self.outliers.validate() {
            return bad("outliers".into(), e.to_string());
        }
        if self.normalizer.dimension() != dim || self.normalizer.std.len() != dim {
            return bad(
                "normalizer".into(),
                format!("dimension {} for features of {dim}", self.normalizer.dimension()),
            );
        }
        if self.normalizer.std.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
            return bad("normalizer".into(), "standard deviation not positive".into());
        }
        if self.class_count() == 0 {
            return bad("models".into(), "no class".into());
        }
        if let Some(p) = &self.projection
            && (p.input_dimension() != dim
                || p.output_dimension() == 0
                || p.rows.iter().any(|r| r.len() != dim))
        {
            return bad("projection".into(), format!("must map dimension {dim} to at least 1"));
        }
        let dim = self.observation_dimension();
        let labels = self.labels();
        if labels.windows(2).any(|w| w[0] >= w[1]) {
            return bad("models".into(), "labels not sorted and unique".into());
        }
        match &self.models {
            ClassModels::Gaussian { classes } => {
                for c in classes {
                    c.hmm.validate().map_err(|e| prefix(&c.label, e))?;
                    check_feature_means(&c.label, &c.state_pose_means, c.hmm.n_states(), POSE_DIMS)?;
                    if c.hmm.emission().dimension() != dim {
                        return bad(format!("class {}", c.label), "emission dimension".into());
                    }
                }
            }
            ClassModels::Discrete { codebook, classes } => {
                if codebook.k() == 0 || codebook.centroids.iter().any(|c| c.len() != dim) {
                    return bad("codebook".into(), format!("centroids must have dimension {dim}"));
                }
                for c in classes {
                    c.hmm.validate().map_err(|e| prefix(&c.label, e))?;
                    check_feature_means(&c.label, &c.state_pose_means, c.hmm.n_states(), POSE_DIMS)?;
                    if c.hmm.emission().symbols() != codebook.k() {
                        return bad(format!("class {}", c.label), "alphabet size".into());
                    }
                }
            }
        }
        Ok(())
    }

    /// The model as pretty JSON.
    pub fn to_json_string(&self) -> Result<String, MotionError> {
        serde_json::to_string_pretty(self).map_err(|e| MotionError::Json {
            path: "<memory>".into(),
            what: "model file",
            message: e.to_string(),
        })
    }

    /// Parses and validates a model from JSON text; `path` names it in errors.
    pub fn from_json_str(text: &str, path: &Path) -> Result<Self, MotionError> {
        #[derive(Deserialize)]
        struct VersionOnly {
            format_version: u32,
        }
        let version: VersionOnly = serde_json::from_str(text).map_err(|e| MotionError::Json {
            path: path.into(),
            what: "model file",
            message: e.to_string(),
        })?;
        if version.format_version != MODEL_FORMAT_VERSION {
            return Err(MotionError::ModelVersion {
                path: path.into(),
                found: version.format_version,
                expected: MODEL_FORMAT_VERSION,
            });
        }
        let model: Self = serde_json::from_str(text).map_err(|e| MotionError::Json {
            path: path.into(),
            what: "model file",
            message: e.to_string(),
        })?;
        model.validate()?;
        Ok(model)
    }

    /// Writes the model file (JSON).
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), MotionError> {
        let path = path.as_ref();
        let text = self.to_json_string()?;
        std::fs::write(path, text).map_err(|source| MotionError::Io { path: path.into(), source })
    }

    /// Reads and validates a model file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, MotionError> {
        let path = path.as_ref();
        let text =
            std::fs::read_to_string(path).map_err(|source| MotionError::Io { path: path.into(), source })?;
        Self::from_json_str(&text, path)
    }
}

fn check_feature_means(
    label: &str,
    means: &[Vec<f64>],
    states: usize,
    dim: usize,
) -> Result<(), MotionError> {
    if means.len() != states || means.iter().any(|m| m.len() != dim || m.iter().any(|v| !v.is_finite())) {
        return Err(MotionError::InvalidModel {
            field: format!("class {label}: state_pose_means"),
            why: format!("need {states} finite vectors of dimension {dim}"),
        });
    }
    Ok(())
}

fn prefix(label: &str, e: MotionError) -> MotionError {
    match e {
        MotionError::InvalidModel { field, why } => {
            MotionError::InvalidModel { field: format!("class {label}: {field}"), why }
        }
        other => other,
    }
}

/// Initial chain for a topology: `(initial, transition)`.
pub fn initial_chain(n: usize, topology: Topology, self_transition: f64) -> (Vec<f64>, Vec<f64>) {
    let mut a = vec![0.0; n * n];
    let mut initial = vec![0.0; n];
    match topology {
        Topology::Ergodic => {
            initial.fill(1.0 / n as f64);
            for i in 0..n {
                for j in 0..n {
                    a[i * n + j] = if n == 1 {
                        1.0
                    } else if i == j {
                        self_transition
                    } else {
                        (1.0 - self_transition) / (n - 1) as f64
                    };
                }
            }
        }
        Topology::LeftRight { max_jump } | Topology::Cyclic { max_jump } => {
            initial[0] = 1.0;
            let cyclic = matches!(topology, Topology::Cyclic { .. });
            for i in 0..n {
                let mut targets: Vec<usize> = (i + 1..=(i + max_jump.max(1)).min(n - 1)).collect();
                if cyclic && i == n - 1 && n > 1 {
                    targets.push(0);
                }
                if targets.is_empty() {
                    a[i * n + i] = 1.0;
                } else {
                    a[i * n + i] = self_transition;
                    for j in &targets {
                        a[i * n + j] = (1.0 - self_transition) / targets.len() as f64;
                    }
                }
            }
        }
    }
    (initial, a)
}

/// Hard initial state of every present frame: k-means clusters (ergodic) or equal parts of
/// each sequence (left-right, cyclic). Returned as one-hot `T × N` posteriors.
fn initial_state_posteriors(
    sequences: &[&[Option<Vec<f64>>]],
    n: usize,
    topology: Topology,
    seed: u64,
    what: &str,
) -> Result<Vec<Vec<f64>>, MotionError> {
    let mut gammas: Vec<Vec<f64>> = sequences.iter().map(|s| vec![0.0; s.len() * n]).collect();
    match topology {
        Topology::Ergodic => {
            let mut points: Vec<&[f64]> = Vec::new();
            let mut index = Vec::new();
            for (s, seq) in sequences.iter().enumerate() {
                for (t, x) in seq.iter().enumerate() {
                    if let Some(x) = x {
                        points.push(x);
                        index.push((s, t));
                    }
                }
            }
            if points.len() < n {
                return Err(MotionError::NotEnoughData {
                    what: what.into(),
                    why: format!("{} frames for {n} states", points.len()),
                });
            }
            let fit = kmeans(&points, &KMeansConfig { seed, ..KMeansConfig::new(n) })?;
            for ((s, t), c) in index.into_iter().zip(fit.assignments) {
                gammas[s][t * n + c] = 1.0;
            }
        }
        Topology::LeftRight { .. } | Topology::Cyclic { .. } => {
            for (seq, g) in sequences.iter().zip(gammas.iter_mut()) {
                let present: Vec<usize> = (0..seq.len()).filter(|t| seq[*t].is_some()).collect();
                let len = present.len().max(1);
                for (k, t) in present.into_iter().enumerate() {
                    g[t * n + (k * n / len).min(n - 1)] = 1.0;
                }
            }
        }
    }
    Ok(gammas)
}

/// Trains one Gaussian HMM on standardised feature sequences.
pub fn train_gaussian_hmm(
    sequences: &[&[Option<Vec<f64>>]],
    config: &LearnConfig,
    covariance: CovarianceKind,
    what: &str,
) -> Result<Hmm<GaussianEmission>, MotionError> {
    let n = config.states;
    let dim = sequences
        .iter()
        .flat_map(|s| s.iter().flatten())
        .next()
        .map(|x| x.len())
        .ok_or_else(|| MotionError::NotEnoughData { what: what.into(), why: "no valid frame".into() })?;
    let gammas = initial_state_posteriors(sequences, n, config.topology, config.seed, what)?;
    let cov0 = match covariance {
        CovarianceKind::Diagonal => vec![vec![1.0; dim]; n],
        CovarianceKind::Full => {
            let mut eye = vec![0.0; dim * dim];
            for d in 0..dim {
                eye[d * dim + d] = 1.0;
            }
            vec![eye; n]
        }
    };
    let mut emission = GaussianEmission::new(covariance, vec![vec![0.0; dim]; n], cov0, config.min_variance)?;
    emission.reestimate(sequences, &gammas);
    let (initial, transition) = initial_chain(n, config.topology, config.initial_self_transition);
    let mut hmm = Hmm::new(initial, transition, emission)?;
    hmm.baum_welch(sequences, &config.baum_welch);
    Ok(hmm)
}

/// Trains one discrete HMM on symbol sequences, initialising its states from the
/// standardised features (same initialisation as the Gaussian HMM).
pub fn train_discrete_hmm(
    features: &[&[Option<Vec<f64>>]],
    symbols: &[&[Option<usize>]],
    alphabet: usize,
    config: &LearnConfig,
    what: &str,
) -> Result<Hmm<DiscreteEmission>, MotionError> {
    let n = config.states;
    let gammas = initial_state_posteriors(features, n, config.topology, config.seed, what)?;
    let mut emission = DiscreteEmission::uniform(n, alphabet, config.discrete_pseudocount)?;
    emission.reestimate(symbols, &gammas);
    let (initial, transition) = initial_chain(n, config.topology, config.initial_self_transition);
    let mut hmm = Hmm::new(initial, transition, emission)?;
    hmm.baum_welch(symbols, &config.baum_welch);
    Ok(hmm)
}

/// Learns a codebook over (a subsample of) every present standardised frame.
pub fn learn_codebook(
    sequences: &[Vec<Option<Vec<f64>>>],
    symbols: usize,
    seed: u64,
) -> Result<KMeans, MotionError> {
    let all: Vec<&[f64]> = sequences.iter().flat_map(|s| s.iter().flatten().map(|x| x.as_slice())).collect();
    let stride = all.len().div_ceil(MAX_CODEBOOK_TRAINING_FRAMES).max(1);
    let points: Vec<&[f64]> = all.into_iter().step_by(stride).collect();
    Ok(kmeans(&points, &KMeansConfig { seed, ..KMeansConfig::new(symbols) })?.model)
}

/// Learns a model set from standardised feature sequences grouped by label; `pose_sequences`
/// are the matching pose vectors (for the state means of the prediction).
pub(crate) fn learn_from_features(
    groups: &BTreeMap<String, Vec<usize>>,
    standardised: &[Vec<Option<Vec<f64>>>],
    pose_sequences: &[Vec<Option<Vec<f64>>>],
    normalizer: Normalizer,
    projection: Option<Projection>,
    config: &LearnConfig,
) -> Result<MotionModelSet, MotionError> {
    let entries: Vec<(&String, &Vec<usize>)> = groups.iter().collect();
    let seqs_of = |idx: &[usize]| -> Vec<&[Option<Vec<f64>>]> {
        idx.iter().map(|i| standardised[*i].as_slice()).collect()
    };
    let full_of = |idx: &[usize]| -> Vec<&[Option<Vec<f64>>]> {
        idx.iter().map(|i| pose_sequences[*i].as_slice()).collect()
    };
    let models = match config.kind {
        ModelKind::Gaussian { covariance } => {
            let classes = entries
                .par_iter()
                .map(|(label, idx)| {
                    let seqs = seqs_of(idx);
                    let hmm = train_gaussian_hmm(&seqs, config, covariance, &format!("class {label}"))?;
                    let state_pose_means = feature_means(&hmm, &seqs, &full_of(idx));
                    Ok(ClassModel {
                        label: (*label).clone(),
                        hmm,
                        training_sequences: idx.len(),
                        state_pose_means,
                    })
                })
                .collect::<Result<Vec<_>, MotionError>>()?;
            ClassModels::Gaussian { classes }
        }
        ModelKind::Discrete { symbols } => {
            let codebook = learn_codebook(standardised, symbols, config.seed)?;
            let symbol_seqs: Vec<Vec<Option<usize>>> =
                standardised.iter().map(|s| codebook.quantize_sequence(s)).collect();
            let classes = entries
                .par_iter()
                .map(|(label, idx)| {
                    let sym: Vec<&[Option<usize>]> = idx.iter().map(|i| symbol_seqs[*i].as_slice()).collect();
                    let hmm =
                        train_discrete_hmm(&seqs_of(idx), &sym, symbols, config, &format!("class {label}"))?;
                    let state_pose_means = feature_means(&hmm, &sym, &full_of(idx));
                    Ok(ClassModel {
                        label: (*label).clone(),
                        hmm,
                        training_sequences: idx.len(),
                        state_pose_means,
                    })
                })
                .collect::<Result<Vec<_>, MotionError>>()?;
            ClassModels::Discrete { codebook, classes }
        }
    };
    let set = MotionModelSet {
        format_version: MODEL_FORMAT_VERSION,
        features: config.features.clone(),
        normalizer,
        projection,
        models,
        outliers: config.outliers,
    };
    set.validate()?;
    Ok(set)
}

/// Posterior-weighted mean feature vector of every state (the state's mean for states with
/// no posterior mass: the mean of all frames).
fn feature_means<E: Emission>(
    hmm: &Hmm<E>,
    observations: &[&[Option<E::Obs>]],
    full: &[&[Option<Vec<f64>>]],
) -> Vec<Vec<f64>> {
    let n = hmm.n_states();
    let dim = full.iter().flat_map(|s| s.iter().flatten()).next().map_or(0, Vec::len);
    let mut sums = vec![vec![0.0; dim]; n];
    let mut weights = vec![0.0; n];
    let mut all = vec![0.0; dim];
    let mut count = 0.0;
    for (obs, feats) in observations.iter().zip(full) {
        let post = hmm.posteriors(obs, crate::hmm::Recursion::LogSpace);
        for (t, x) in feats.iter().enumerate() {
            let Some(x) = x else { continue };
            count += 1.0;
            for (a, v) in all.iter_mut().zip(x) {
                *a += v;
            }
            for i in 0..n {
                let g = post.gamma[t * n + i];
                weights[i] += g;
                for (s, v) in sums[i].iter_mut().zip(x) {
                    *s += g * v;
                }
            }
        }
    }
    sums.into_iter()
        .zip(weights)
        .map(|(s, w)| {
            if w > crate::emission::MIN_STATE_WEIGHT {
                s.iter().map(|v| v / w).collect()
            } else {
                all.iter().map(|v| v / f64::max(count, 1.0)).collect()
            }
        })
        .collect()
}

/// A pose sequence played `factor` times as fast, at the same frame rate: output frame `k`
/// is the input at frame `k · factor`, joints interpolated linearly between the two
/// neighbouring frames. `factor` must be > 0 (else the input is returned unchanged).
pub fn resample_tempo(poses: &[JointPositions], factor: f64) -> Vec<JointPositions> {
    if poses.len() < 2 || !(factor.is_finite() && factor > 0.0) {
        return poses.to_vec();
    }
    let last = (poses.len() - 1) as f64;
    let count = (last / factor).floor() as usize + 1;
    (0..count)
        .map(|k| {
            let t = (k as f64 * factor).min(last);
            let i = (t.floor() as usize).min(poses.len() - 2);
            let w = t - i as f64;
            let mut p = poses[i];
            for (a, b) in p.positions.iter_mut().zip(&poses[i + 1].positions) {
                *a += (b - *a) * w;
            }
            p
        })
        .collect()
}

/// Correlation time of [`add_tracking_noise`] (s): a tracker's error drifts rather than
/// jumps from frame to frame.
pub const TRACKING_NOISE_CORRELATION_SECS: f64 = 0.1;

/// A copy of `poses` with every joint coordinate displaced by a first-order autoregressive
/// Gaussian noise of standard deviation `sigma_m` and correlation time
/// [`TRACKING_NOISE_CORRELATION_SECS`] (seeded, so deterministic).
pub fn add_tracking_noise(
    poses: &[JointPositions],
    fps: f64,
    sigma_m: f64,
    seed: u64,
) -> Vec<JointPositions> {
    use rand::{Rng, SeedableRng};
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let rho = if fps > 0.0 { (-1.0 / (fps * TRACKING_NOISE_CORRELATION_SECS)).exp() } else { 0.0 };
    let innovation = sigma_m * (1.0 - rho * rho).sqrt();
    let mut gaussian = move || {
        // Box–Muller from two uniforms in (0, 1].
        let u: f64 = 1.0 - rng.random::<f64>();
        let v: f64 = rng.random::<f64>();
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    };
    let mut offsets = vec![nalgebra::Vector3::<f64>::zeros(); voxtrack_core::CANONICAL_JOINT_COUNT];
    for o in offsets.iter_mut() {
        *o = nalgebra::Vector3::new(gaussian(), gaussian(), gaussian()) * sigma_m;
    }
    poses
        .iter()
        .map(|p| {
            let mut q = *p;
            for (x, o) in q.positions.iter_mut().zip(offsets.iter_mut()) {
                *o = *o * rho + nalgebra::Vector3::new(gaussian(), gaussian(), gaussian()) * innovation;
                *x += *o;
            }
            q
        })
        .collect()
}

/// Feature sequences of every clip's augmented copies ([`LearnConfig::augment_tempi`], then
/// [`LearnConfig::augment_noise_m`]), one list per clip.
pub(crate) fn tempo_variants(
    clips: &[LabelledClip],
    config: &LearnConfig,
) -> Result<Vec<Vec<FeatureSequence>>, MotionError> {
    clips
        .par_iter()
        .enumerate()
        .map(|(i, c)| {
            let tempi = config.augment_tempi.iter().map(|a| resample_tempo(&c.poses, *a));
            let noisy = config.augment_noise_m.iter().enumerate().map(|(k, sigma)| {
                let seed = config.seed ^ ((i as u64) << 16) ^ (k as u64 + 1);
                add_tracking_noise(&c.poses, c.fps, *sigma, seed)
            });
            tempi.chain(noisy).map(|poses| clip_feature_sequence(&poses, c.fps, &config.features)).collect()
        })
        .collect()
}

/// Raw (not standardised) feature and pose vectors of every clip.
pub(crate) fn clips_features(
    clips: &[LabelledClip],
    config: &FeatureConfig,
) -> Result<Vec<FeatureSequence>, MotionError> {
    clips.par_iter().map(|c| clip_feature_sequence(&c.poses, c.fps, config)).collect()
}

/// Learns from raw feature sequences with labels: standardisation, optional discriminant
/// projection, one HMM per label.
pub(crate) fn learn_from_raw(
    labelled: &[(&str, &FeatureSequence)],
    config: &LearnConfig,
) -> Result<MotionModelSet, MotionError> {
    let mut groups: BTreeMap<String, Vec<usize>> = BTreeMap::new();
    for (i, (label, _)) in labelled.iter().enumerate() {
        groups.entry((*label).to_owned()).or_default().push(i);
    }
    let normalizer =
        Normalizer::fit(labelled.iter().map(|(_, s)| s.values.as_slice()), config.features.dimension())?;
    let mut standardised: Vec<Vec<Option<Vec<f64>>>> =
        labelled.iter().map(|(_, s)| normalizer.normalize_sequence(&s.values)).collect::<Result<_, _>>()?;
    let poses: Vec<Vec<Option<Vec<f64>>>> = labelled.iter().map(|(_, s)| s.poses.clone()).collect();
    let projection = if config.discriminant_dims > 0 {
        let mut classes = vec![0; standardised.len()];
        for (c, idx) in groups.values().enumerate() {
            for i in idx {
                classes[*i] = c;
            }
        }
        let refs: Vec<&[Option<Vec<f64>>]> = standardised.iter().map(|s| s.as_slice()).collect();
        let p = fit_lda(&refs, &classes, config.discriminant_dims, config.discriminant_ridge)?;
        standardised =
            standardised.iter().map(|s| s.iter().map(|x| x.as_ref().map(|x| p.apply(x))).collect()).collect();
        Some(p)
    } else {
        None
    };
    learn_from_features(&groups, &standardised, &poses, normalizer, projection, config)
}

/// Supervised learning: one HMM per class label (`voxtrack learn --motions DIR --out MODEL`).
pub fn learn_supervised(clips: &[LabelledClip], config: &LearnConfig) -> Result<MotionModelSet, MotionError> {
    config.validate()?;
    if clips.is_empty() {
        return Err(MotionError::NotEnoughData { what: "supervised learning".into(), why: "no clip".into() });
    }
    let raw = clips_features(clips, &config.features)?;
    let variants = tempo_variants(clips, config)?;
    let mut labelled: Vec<(&str, &FeatureSequence)> =
        clips.iter().zip(&raw).map(|(c, r)| (c.label.as_str(), r)).collect();
    for (c, v) in clips.iter().zip(&variants) {
        labelled.extend(v.iter().map(|s| (c.label.as_str(), s)));
    }
    learn_from_raw(&labelled, config)
}

/// Supervised learning from the truth of labelled clips (with [`LearnConfig`]'s
/// augmentations) and from tracked poses of labelled clips ([`TrackedClip`], lost frames
/// missing): the models then also cover what the tracker makes of each movement
/// (`voxtrack learn --motions DIR --tracks DIR`). Either list may be empty, not both.
pub fn learn_supervised_with_tracks(
    clips: &[LabelledClip],
    tracked: &[TrackedClip],
    config: &LearnConfig,
) -> Result<MotionModelSet, MotionError> {
    config.validate()?;
    if clips.is_empty() && tracked.is_empty() {
        return Err(MotionError::NotEnoughData { what: "supervised learning".into(), why: "no clip".into() });
    }
    let raw = clips_features(clips, &config.features)?;
    let variants = tempo_variants(clips, config)?;
    let tracked_raw = tracked
        .par_iter()
        .map(|t| sequence_feature_sequence(&t.poses, t.fps, &config.features))
        .collect::<Result<Vec<_>, _>>()?;
    let mut labelled: Vec<(&str, &FeatureSequence)> =
        clips.iter().zip(&raw).map(|(c, r)| (c.label.as_str(), r)).collect();
    for (c, v) in clips.iter().zip(&variants) {
        labelled.extend(v.iter().map(|s| (c.label.as_str(), s)));
    }
    labelled.extend(
        tracked
            .iter()
            .zip(&tracked_raw)
            .filter(|(_, s)| s.values.iter().any(Option::is_some))
            .map(|(t, s)| (t.label.as_str(), s)),
    );
    learn_from_raw(&labelled, config)
}

#[cfg(test)]
mod outlier_tests {
    use super::OutlierModel;

    #[test]
    fn outlier_term_bounds_what_one_frame_costs() {
        let o = OutlierModel { weight: 0.01, sigma: 3.0 };
        let z = vec![0.5; 4];
        let log_u = o.log_density(&z);
        // A frame a state explains well keeps about its own score.
        assert!((o.mix(-2.0, log_u) - (-2.0 + 0.99f64.ln())).abs() < 1e-3);
        // A frame no state explains costs at most ln(weight) + the outlier density.
        let floor = 0.01f64.ln() + log_u;
        assert!((o.mix(-1e6, log_u) - floor).abs() < 1e-9);
        assert!((o.mix(f64::NEG_INFINITY, log_u) - floor).abs() < 1e-9);
        assert!(o.mix(-50.0, log_u) >= floor);
        // Weight 0: the plain emission.
        assert_eq!(OutlierModel::NONE.mix(-1e6, log_u), -1e6);
        // ln N(0; 0, σ² I) in 4 dimensions.
        let at_zero = OutlierModel { weight: 0.1, sigma: 2.0 }.log_density(&[0.0; 4]);
        assert!((at_zero + 2.0 * (std::f64::consts::TAU * 4.0).ln()).abs() < 1e-12);
        assert!(OutlierModel { weight: 1.0, sigma: 1.0 }.validate().is_err());
        assert!(OutlierModel { weight: -0.1, sigma: 1.0 }.validate().is_err());
        assert!(OutlierModel { weight: 0.1, sigma: 0.0 }.validate().is_err());
        assert!(OutlierModel { weight: 0.1, sigma: f64::NAN }.validate().is_err());
        assert!(OutlierModel::default().validate().is_ok());
    }
}
