//! Movement recognition and high-level prediction with hidden Markov models
//! (thesis §2.6 and §5.3).
//!
//! A pose sequence (16 canonical joints per frame) becomes a sequence of feature vectors
//! ([`features`]: hands, head and feet in a heading-normalised body frame, their velocities,
//! root motion). One HMM per movement class (Gaussian or discrete over a k-means alphabet)
//! is learned with Baum–Welch; the forward algorithm gives online class posteriors, and the
//! predicted state distribution gives the expected next positions of hands and head, the
//! high-level prediction the Kalman filter takes as its control input (§5.1).
//!
//! # Entry points
//! - [`load_labelled_dir`]: BVH clips with their class (Bandai Namco JSON label or file name);
//!   [`load_motion_file`] / [`load_motion_dir`]: clips without labels.
//! - [`learn_supervised`] → [`MotionModelSet`] ([`MotionModelSet::save`] / [`MotionModelSet::load`],
//!   versioned JSON).
//! - [`recognize`] / [`recognize_with_gaps`] → [`Recognition`] (label, per-class
//!   log-likelihoods, online label per frame, latency).
//! - [`OnlineRecognizer`]: `push_pose(Option<&JointPositions>) -> posteriors`, one frame at a
//!   time; [`predict_next`] / [`predict_ahead`] → [`PredictedFeatures`].
//! - [`learn_unsupervised`]: discovers `K` classes from unlabelled sequences.
//! - [`eval`]: cross-validation folds, confusion matrix, latency.
//! - Building blocks: [`hmm::Hmm`] (forward log-space and scaled, backward, Viterbi,
//!   Baum–Welch), [`emission`] (Gaussian diagonal/full, discrete), [`kmeans`].
//!
//! # Choices (measured with the examples, Bandai Namco dataset 2, truth poses)
//! - Default model ([`LearnConfig::default`]): Gaussian HMMs with full covariance (ridge
//!   0.3 in standardised units), 12 ergodic states per class, velocities smoothed over
//!   0.3 s. Measured alternatives that did worse on whole-clip hold-out: diagonal
//!   covariance, a tighter variance floor (fits held-out clips about as well, generalises much
//!   worse to a held-out style), left-to-right and cyclic topologies, joint angles,
//!   amplitude augmentation, a discriminant projection ([`lda`]), discrete HMMs over a
//!   k-means alphabet, and the variable-length Markov model ([`vlmm`], evaluated by
//!   [`eval::cross_validate_vlmm`], not wired into the recognizer since it does not win).
//!
//! # Measured (Bandai Namco dataset 2: 140 clips, 10 classes, styles normal ×8 / masculine
//! ×3 / feminine ×3 per class; truth poses; 2-core machine)
//! - `cargo run --release -p voxtrack-motion --example crossval`: whole clips held out
//!   (stratified 7-fold) 99.3 % (139/140), mean online latency 0.67 s; whole styles held
//!   out (train on two, test on the third) 81.4 % (114/140; feminine 17/30, masculine 27/30,
//!   normal 70/80), latency 1.93 s. Diagonal covariance (`--kind diagonal`): 97.9 % / 72.9 %;
//!   leave-one-clip-out with it (`--kind diagonal --folds 0 --clips-only`): 99.3 %.
//! - `cargo run --release -p voxtrack-motion --example unsupervised`: purity 0.679 with K = 10
//!   (styles and wave/raise of the same hand are not separated).
//! - `cargo run --release -p voxtrack-motion --example prediction [-- --horizon 4]`: from
//!   truth poses constant-velocity extrapolation beats every HMM prediction of wrists and
//!   head (mean error 1 frame ahead: 5.2 mm against 14.8 mm for the anchored HMM prediction;
//!   4 frames ahead: 46.7 mm against 53.8 mm), except for running 4 frames ahead (182.8 against
//!   144.0 mm).
//! - Learning on all 140 clips: 13.8 s; recognition ≈ 0.1 ms per frame; model file 5.7 MB.
//!
//! # Conventions
//! - Input poses: world metres, right-handed, z up ([`voxtrack_core::JointPositions`]).
//! - Body frame: origin at the pelvis, x forward, y left, z up, lengths in units of the
//!   pelvis→neck length; see [`features`].
//! - Probabilities as `f64`; log-likelihoods are natural logs; time in seconds and frames.
//! - Every result is deterministic for a given seed ([`LearnConfig::seed`]); class lists are
//!   sorted by label.
//!
//! # Example
//! ```
//! use voxtrack_motion::{LabelledClip, LearnConfig, learn_supervised, recognize};
//! # use voxtrack_core::{CanonicalJoint, JointPositions};
//! # use nalgebra::Point3;
//! # fn clip(label: &str, wave: bool, phase: f64) -> LabelledClip {
//! #     let poses = (0..90).map(|t| {
//! #         let mut p = JointPositions::zeros();
//! #         let s = (t as f64 * 0.3 + phase).sin();
//! #         for (j, xyz) in [(CanonicalJoint::Pelvis, [0.0, 0.0, 1.0]), (CanonicalJoint::Neck, [0.0, 0.0, 1.5]),
//! #             (CanonicalJoint::Head, [0.0, 0.0, 1.65]), (CanonicalJoint::LHip, [0.1, 0.0, 0.95]),
//! #             (CanonicalJoint::RHip, [-0.1, 0.0, 0.95]), (CanonicalJoint::LShoulder, [0.2, 0.0, 1.45]),
//! #             (CanonicalJoint::RShoulder, [-0.2, 0.0, 1.45]), (CanonicalJoint::LWrist, [0.25, 0.0, 0.95]),
//! #             (CanonicalJoint::RWrist, [-0.25, 0.0, if wave { 1.7 + 0.1 * s } else { 0.95 }]),
//! #             (CanonicalJoint::LAnkle, [0.1, 0.0, 0.08]), (CanonicalJoint::RAnkle, [-0.1, 0.0, 0.08])] {
//! #             p.set(j, Point3::new(xyz[0] + if wave { 0.0 } else { 0.05 * s }, xyz[1], xyz[2]));
//! #         }
//! #         p
//! #     }).collect();
//! #     LabelledClip { label: label.into(), poses, fps: 30.0, style: None, path: None }
//! # }
//! let clips = vec![clip("wave", true, 0.0), clip("wave", true, 1.0), clip("sway", false, 0.0), clip("sway", false, 2.0)];
//! let config = LearnConfig { states: 3, ..LearnConfig::default() };
//! let model = learn_supervised(&clips, &config)?;
//! let result = recognize(&model, &clip("wave", true, 0.5).poses, 30.0)?;
//! assert_eq!(result.label, "wave");
//! # Ok::<(), voxtrack_motion::MotionError>(())
//! ```

// Index loops over states and frames read like the equations they implement.
#![allow(clippy::needless_range_loop)]

mod data;
pub mod emission;
mod error;
pub mod eval;
pub mod features;
pub mod hmm;
pub mod kmeans;
pub mod lda;
mod model;
mod online;
pub mod unsupervised;
pub mod vlmm;

pub use data::{
    LabelledClip, label_from_file_name, load_labelled_clip, load_labelled_dir, load_motion_dir,
    load_motion_file, strip_dataset_prefix,
};
pub use error::MotionError;
pub use features::{BodyFrame, FeatureConfig, FeatureExtractor, FrameFeatures, Normalizer};
pub use model::{
    ClassModel, ClassModels, LearnConfig, MODEL_FORMAT_VERSION, ModelKind, MotionModelSet, Topology,
    initial_chain, learn_codebook, learn_supervised, train_discrete_hmm, train_gaussian_hmm,
};
pub use online::{
    OnlineConfig, OnlineRecognizer, PredictedFeatures, PredictedJoint, Recognition, last_observation,
    latency_frames, predict_ahead, predict_next, recognize, recognize_with_gaps,
};
pub use unsupervised::{ClusterInit, UnsupervisedConfig, UnsupervisedResult, learn_unsupervised, purity};
