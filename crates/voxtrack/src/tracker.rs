//! The tracker: masks → hull → body fit, frame after frame.

use nalgebra::{Point2, Point3, Vector3};
use std::time::Instant;
use voxtrack_body::{
    BodyDimensions, DistanceField, FitConfig, FitReport, InitConfig, ShapeConfig, ShapeDistance, ShapeFrame,
    Skeleton, estimate_shape, fit_levenberg_marquardt, fit_levenberg_marquardt_with_goals, fit_quality,
    fit_score, initialize, subsample_points, worth_collecting,
};
use voxtrack_camera::{Camera, CameraRig};
use voxtrack_core::{FrameSet, RgbImage};
use voxtrack_core::{JointPositions, Mask, Timestamp};
use voxtrack_features::{
    FeatureConfig, FeatureTracker, Features3d, Predicted3d, SkinModel, sample_pixels_in_disc,
};
use voxtrack_hull::{Occupancy, OctreeCarver, ViewPolicy, VoxelGrid, largest_component, surface_voxels};
use voxtrack_silhouette::{CleanupConfig, Mixture, MixtureConfig, SilhouetteError, SilhouetteExtractor};

use crate::health::{CameraCondition, GuardedModel, HealthConfig, HealthMonitor};
use crate::prediction::{FeatureVerdict, PredictionConfig, Predictor, skin_markers};

/// Errors of the tracker.
#[derive(Debug, thiserror::Error)]
pub enum TrackerError {
    /// The silhouette stage refused its input.
    #[error("silhouettes: {0}")]
    Silhouette(#[from] SilhouetteError),
    /// The hull stage refused its input.
    #[error("hull: {0}")]
    Hull(#[from] voxtrack_hull::HullError),
    /// The motion filter refused its input (bad dimensions or a covariance it cannot repair).
    #[error("motion filter at frame {index}: {source}")]
    Filter {
        /// Frame index.
        index: usize,
        /// Why.
        source: voxtrack_filter::FilterError,
    },
    /// A frame set does not match the rig.
    #[error("frame set {index} has {got} images or masks, the rig has {expected} cameras")]
    CameraCount {
        /// Frame index.
        index: usize,
        /// Images or masks given.
        got: usize,
        /// Cameras in the rig.
        expected: usize,
    },
}

/// Options of the tracker, with documented defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackerConfig {
    /// The voxel grid (default: 2.5 × 2.5 × 2.2 m box, 128³).
    pub grid: VoxelGrid,
    /// Which cameras must agree on a voxel.
    pub view_policy: ViewPolicy,
    /// Fitting options for frame-to-frame tracking.
    pub fit: FitConfig,
    /// Initialization options.
    pub init: InitConfig,
    /// Use at most this many surface voxels in a fit (evenly subsampled).
    pub max_fit_points: usize,
    /// Cell size of the distance field for the model→data term (metres).
    pub distance_cell_m: f64,
    /// A fit is lost when fewer voxels than this fraction lie near the model.
    pub min_inlier_fraction: f64,
    /// A fit is lost when the mean inlier distance exceeds this (metres).
    pub max_mean_distance_m: f64,
    /// Motion prediction: the extended Kalman filter of [`crate::prediction`] predicts each
    /// frame's start pose and is corrected by the hands and head found by skin colour and by
    /// the fitted pose. Off (`--no-predict`): the fit starts from the last pose and no
    /// feature is measured (unless [`TrackerConfig::hands`]).
    pub predict: bool,
    /// Options of the motion prediction.
    pub prediction: PredictionConfig,
    /// Track hands by skin colour and pull the model's hands to them (frames only).
    pub hands: bool,
    /// Weight of a hand measurement in the fit, relative to one voxel.
    pub hand_weight: f64,
    /// After an initialization from frames, turn the model round when the skin the views see
    /// around its head puts the face behind it; while tracking, turn it round when they have
    /// done so for a few frames in a row (a model facing backwards fits the voxels as well as
    /// the right one).
    pub face_check: bool,
    /// After each frame's fit, pull out an arm the fit left in the trunk while the person's arm
    /// is out (`rescue_arms`), unless the hull touches a vertical side of the workspace box (a
    /// body cut by the box leaves voxels no capsule explains). On. Measured without that guard
    /// at 43e30b6 (MPJPE mm / lost frames, with prediction | without): dataset-2 wave 2 s 63.4 /
    /// 48 → 60.5 / 20 | 73.7 / 20 → 71.0 / 20, long run 3 min 19 → 0 lost, but CMU 10 s with
    /// prediction 114.7 → 119.6 mm (131_03 108.4 → 122.6). With the guard, at 2cedeca against
    /// the option off, same machine one after the other (`voxtrack suite … --compare`): CMU 10 s
    /// 112.6 / 837 → 112.7 / 837 | 140.8 / 1161 → 133.5 / 1103; dataset-2 wave 2 s 56.8 / 47 →
    /// 54.0 / 19 | 65.5 / 18 → 62.9 / 18; dataset-1 2 s 77.4 / 25 → 75.9 / 25 | 80.1 / 20 →
    /// 77.2 / 20; dataset-2 walk 2 s 66.3 / 35 → 66.3 / 35 | 78.9 / 122 → 78.2 / 109; dataset-2
    /// raise 2 s 49.9 / 0 → 49.2 / 0 | 64.4 / 38 → 59.1 / 0 (over the five sets, 11 474 frames:
    /// 74.9 → 74.0 mm, lost 944 → 916 | 90.8 → 86.7 mm, lost 1359 → 1250).
    pub rescue_arms: bool,
    /// After each frame's fit (and the arm rescue), pull a leg the fit left folded or crossed
    /// over the other onto the voxels of a leg no capsule explains (`rescue_legs`), with the
    /// same guard as `rescue_arms`. On. Measured at 8a0e0dc against the option off, one after
    /// the other (`voxtrack suite … --seconds 2 --compare`; MPJPE mm / lost, with prediction |
    /// without): dataset-1 73.4 / 23 → 70.0 / 23 | 74.7 / 20 → 72.3 / 21; CMU 38.0 / 0 → 38.0 / 0
    /// | 44.7 / 0 → 44.7 / 0; dataset-2 `*_001` 64.3 / 171 → 63.1 / 162 | 76.9 / 193 → 74.9 / 184;
    /// dataset-2 `*_002` 68.2 / 200 → 65.0 / 188 | 73.8 / 195 → 71.3 / 171; the demo unchanged.
    pub rescue_legs: bool,
    /// Every this many frames, run the initialization again and keep its pose when it explains
    /// the voxels better than the tracked one (recovers from drift); `None` (the default):
    /// never, re-initialize only when lost.
    pub reinit_every: Option<usize>,
    /// Background model options (Gaussian mixture with shadow detection).
    pub mixture: MixtureConfig,
    /// Silhouette clean-up options.
    pub cleanup: CleanupConfig,
    /// Camera health: a black, frozen, missing or flooded camera does not carve
    /// ([`crate::health`]).
    pub health: HealthConfig,
    /// Segment lengths (and radii) from the data: after an initialization on a new body, the
    /// tracker collects [`ShapeConfig::frames`] well-fitted frames and refits the lengths and
    /// radii that [`ShapeConfig`] frees to all of them at once
    /// ([`voxtrack_body::estimate_shape`]), then moves the subject onto the new body (the pose
    /// carries over and is refitted); a body kept through a re-initialization is not measured
    /// again. `None` (the default): the body stays as the initialization sized it from the
    /// stature.
    pub shape: Option<ShapeConfig>,
}

/// Margin of the distance field around the person's voxels (metres): as far as a bone can
/// stray outside the hull and still be pulled back.
const DISTANCE_FIELD_MARGIN_M: f64 = 0.3;

/// A fresh initialization replaces the tracked pose when its score is below this fraction of
/// the tracked pose's.
const REINIT_MARGIN: f64 = 0.8;

/// A re-initialization this soon after losing the subject (s) tries the lost subject's body
/// first (see `Tracker::body_for`).
pub const REMEMBER_BODY_S: f64 = 10.0;

/// Default weight of a hand measurement (relative to one voxel residual).
pub const DEFAULT_HAND_WEIGHT: f64 = 150.0;
/// Radius of the head, in metres, used to sample skin colour around its projection.
const SKIN_SAMPLE_RADIUS_M: f64 = 0.08;

/// The hands are swapped when the left one lies this far to the right of the right one,
/// along the model's shoulder axis (arms crossed less than this are left alone).
const HAND_SWAP_MARGIN_M: f64 = 0.15;
/// A head feature further than this from the model's head marker teaches nothing about the
/// head's skin offset.
const HEAD_OFFSET_MAX_M: f64 = 0.2;
/// Weight of a new observation in the running mean of the head's skin offset.
const HEAD_OFFSET_RATE: f64 = 0.05;

/// The face's skin must lie at least this far behind the head centre to turn the model round.
const FACE_BEHIND_MARGIN_M: f64 = 0.01;
/// The test of the views' skin ([`face_behind`]) for a model whose facing they have already
/// put in front by this test since its initialization or its last turn (a confirmed facing):
/// covariance margin 0.02, the face more than 135° round from the facing, and the views' skin
/// fractions spread over at least 0.2 (some view sees hair where another sees the face:
/// brightly lit dark hair passes for skin, and then the views' small differences say nothing;
/// standing still, CMU 131_02 with the model 30° off put the face behind for 15 frames in a
/// row with a spread of 0.05 to 0.12); 5 tracked frames in a row turn the model round.
const FACE_TEST_CONFIRMED: FaceTest =
    FaceTest { margin: 0.02, min_round_rad: 0.75 * std::f64::consts::PI, min_spread: 0.2, frames: 5 };
/// The test for a facing not yet confirmed (a fresh initialization, or a model just turned
/// round): front and back are a coin toss there, so less evidence decides. Measured over the
/// Bandai Namco and CMU clips (2 s and 10 s, 14 047 frames with a view test): a model facing
/// backwards from its initialization (walk-turn-left: the person enters the box with their back
/// to the front cameras) gives covariances of −0.015 to −0.05 with spreads of 0.08 to 0.2 for
/// tens of frames, which the confirmed test leaves undecided; this test, applied only until the
/// confirmed test has put the face in front, turned no correctly facing model in a replay of
/// those frames' measurements.
const FACE_TEST_UNCONFIRMED: FaceTest =
    FaceTest { margin: 0.01, min_round_rad: 2.0 * std::f64::consts::FRAC_PI_3, min_spread: 0.0, frames: 3 };
/// A view whose image of a hand (a disc of this radius, metres, about the model's or the
/// found hand) overlaps the head's sample disc does not count in `Tracker::face_views`.
const FACE_VIEW_HAND_RADIUS_M: f64 = 0.1;
/// Fewest silhouette pixels around the head for a view to count in `Tracker::face_views`.
const FACE_VIEW_MIN_PIXELS: usize = 30;
/// A head leaning further than this from upright (radians; a bow, a look down): the face looks
/// down, the views in front see the crown's hair and those behind the nape's skin, so the face
/// check leaves the model alone.
const FACE_CHECK_MAX_LEAN_RAD: f64 = std::f64::consts::FRAC_PI_6;
/// The DOF whose frame gives the chest's facing (its x axis) to the front/back check.
const CHEST_DOF: &str = "thoracic_bend";
/// Thighs further than this from hanging straight down (radians; seated, crouching): the
/// legs point forward and tell front from back, so the face check leaves the model alone (half
/// a turn would put the legs through the chair's back).
const FACE_CHECK_MAX_THIGH_RAD: f64 = std::f64::consts::FRAC_PI_4;

/// A period of the re-initialization race that worked before the all-round rig (frames), for
/// callers that turn it on ([`TrackerConfig::reinit_every`] is `None` by default).
pub const DEFAULT_REINIT_EVERY: usize = 10;

/// Default cap on fit points.
pub const DEFAULT_MAX_FIT_POINTS: usize = 1500;

impl TrackerConfig {
    /// Defaults with a grid of `resolution`³ over the default workspace.
    pub fn with_resolution(resolution: usize) -> Result<Self, TrackerError> {
        let grid = VoxelGrid::default_workspace(resolution)?;
        let voxel = grid.voxel_size_m();
        let fit =
            FitConfig { surface_offset_m: 0.5 * voxel.x.min(voxel.y).min(voxel.z), ..FitConfig::default() };
        Ok(Self {
            grid,
            view_policy: ViewPolicy::default(),
            fit,
            init: InitConfig::default(),
            max_fit_points: DEFAULT_MAX_FIT_POINTS,
            distance_cell_m: 0.04,
            min_inlier_fraction: 0.8,
            max_mean_distance_m: 0.04,
            predict: true,
            prediction: PredictionConfig::default(),
            // Measured with the all-round rig: the periodic race made things worse (demo 43.4 mm
            // without, 47.5 mm with it every 10 frames; CMU 131_01, 8 s: 111.3 vs 170.8 mm) and
            // cost most of the fit time (each race is a full initialization); off.
            reinit_every: None,
            // Measured on 5 clips with background subtraction: 105.3 mm without, 108.2 mm with
            // (the predicted hands come from a model that has already drifted, so blobs are
            // assigned wrongly); off until the filter's prediction feeds them.
            hands: false,
            hand_weight: DEFAULT_HAND_WEIGHT,
            face_check: true,
            rescue_arms: true,
            rescue_legs: true,
            // A person who keeps still would be absorbed into the background after
            // `absorb_frames`; the tracker keeps the largest component anyway, so a newly
            // static object elsewhere does no harm. Measured on the demo: see the note.
            mixture: MixtureConfig { absorb_frames: 0, ..MixtureConfig::default() },
            cleanup: CleanupConfig::default(),
            health: HealthConfig::default(),
            // Measured with examples/shape_study (trackers in lockstep on the same frames, the
            // default ShapeConfig): demo 25 s 45.2 → 46.4 mm, CMU 131_01..03 2 s 46.0 → 47.4 mm
            // (worse on all three), Bandai Namco wave and raise 3 s 62.6 → 61.2 mm (72 of 84
            // clips better); the hull's best body is not the truth's (see the docs of
            // voxtrack_body::estimate_shape). Off.
            shape: None,
        })
    }
}

/// Milliseconds spent in each stage of one step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StageTimings {
    /// Background subtraction (0 when masks were given).
    pub silhouette_ms: f64,
    /// Carving, component and surface extraction.
    pub hull_ms: f64,
    /// Fitting (and initialization when it ran).
    pub fit_ms: f64,
    /// Skin features (also the front/back check's) and the motion filter.
    pub predict_ms: f64,
}

impl StageTimings {
    /// Sum of the stages.
    pub fn total_ms(&self) -> f64 {
        self.silhouette_ms + self.hull_ms + self.fit_ms + self.predict_ms
    }
}

/// The tracker's output for one frame set.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackState {
    /// Frame index.
    pub index: usize,
    /// When the frame was taken.
    pub timestamp: Timestamp,
    /// Nobody tracked in this frame (no output).
    pub lost: bool,
    /// Whether the model was (re-)initialized in this frame.
    pub initialized: bool,
    /// Canonical joints when tracked.
    pub joints: Option<JointPositions>,
    /// The model's pose vector when tracked.
    pub pose: Option<Vec<f64>>,
    /// Occupied voxels of the person's component.
    pub voxels: usize,
    /// Per-stage timings.
    pub timings: StageTimings,
    /// The filter's predicted pose this frame (before any measurement), when predicting.
    pub predicted_pose: Option<Vec<f64>>,
    /// The hands and head found by skin colour this frame (head, left hand, right hand), and
    /// what the filter made of them.
    pub features: [FeatureVerdict; 3],
    /// Each camera's health this frame (rig order): only [`CameraCondition::Healthy`] ones
    /// carved.
    pub cameras: Vec<CameraCondition>,
}

/// A body: the model and how it was sized.
#[derive(Debug, Clone)]
struct Body {
    skeleton: Skeleton,
    /// The dimensions the model was built from (`None`: a model set from outside).
    dimensions: Option<BodyDimensions>,
    /// Whether its lengths were measured from the data ([`TrackerConfig::shape`]), or the
    /// measurement was given up.
    shaped: bool,
}

/// The tracker's model of the person once found.
#[derive(Debug, Clone)]
struct Subject {
    body: Body,
    q: Vec<f64>,
    /// Frames collected for the shape estimate, and tracked frames since the last one.
    shape_frames: Vec<ShapeFrame<DistanceField>>,
    since_collected: usize,
}

impl Subject {
    fn new(body: Body, q: Vec<f64>) -> Self {
        Self { body, q, shape_frames: Vec::new(), since_collected: 0 }
    }
}

impl From<voxtrack_body::Initialization> for Subject {
    fn from(init: voxtrack_body::Initialization) -> Self {
        let body = Body { skeleton: init.skeleton, dimensions: Some(init.dimensions), shaped: false };
        Self::new(body, init.q)
    }
}

/// The filter's work for the frame being tracked, done before the fit.
#[derive(Debug, Clone, Default)]
struct Prepared {
    /// Frame index it was prepared for.
    index: usize,
    /// The prediction before any measurement.
    predicted: Option<Vec<f64>>,
    /// What the filter made of the features.
    verdicts: [FeatureVerdict; 3],
    /// Milliseconds spent.
    ms: f64,
}

/// Tracks one person from masks (or frames, through the silhouette stage).
pub struct Tracker {
    config: TrackerConfig,
    carver: OctreeCarver,
    occupancy: Occupancy,
    component: Occupancy,
    surface: Occupancy,
    field: DistanceField,
    subject: Option<Subject>,
    points: Vec<Point3<f64>>,
    all_points: Vec<Point3<f64>>,
    silhouettes: SilhouetteExtractor<GuardedModel<Mixture>>,
    health: HealthMonitor,
    masks: Vec<Mask>,
    features: FeatureTracker,
    skin_learned: bool,
    last_features: Option<Features3d>,
    predictor: Option<Predictor>,
    control: Option<Vec<f64>>,
    prepared: Option<Prepared>,
    /// Last frame's features and whether the filter accepted each.
    previous_features: Option<(Features3d, [bool; 3])>,
    /// Where the head's skin sits relative to the model's head marker (head frame, m).
    head_offset_m: Option<Vector3<f64>>,
    /// Race a fresh initialization against the tracked pose in this many of the next frames
    /// (a new model is unverified: [`PredictionConfig::race_after_init_frames`]).
    race_next: usize,
    /// The body of the subject last lost and when (s): a re-initialization within
    /// [`REMEMBER_BODY_S`] tries the fresh pose on it first.
    last_body: Option<(Body, f64)>,
    /// The front/back watch's state (see `Tracker::watch_front`).
    face_watch: FaceWatch,
}

impl Tracker {
    /// A tracker for this rig.
    pub fn new(rig: &CameraRig, config: TrackerConfig) -> Result<Self, TrackerError> {
        let carver = OctreeCarver::new(&config.grid, rig, config.view_policy)?;
        let occupancy = Occupancy::new(&config.grid);
        let min = config.grid.min_m();
        let extent = config.grid.max_m() - min;
        let dims = [0, 1, 2].map(|a| (extent[a] / config.distance_cell_m).ceil().max(1.0) as usize);
        let field = DistanceField::new(min, config.distance_cell_m, dims);
        let sizes: Vec<_> = rig.cameras.iter().map(|c| (c.width as usize, c.height as usize)).collect();
        let health = HealthMonitor::new(&sizes, config.health);
        let models = (0..rig.len()).map(|_| Mixture::new(config.mixture)).collect::<Result<Vec<_>, _>>()?;
        let models = health.guard(models);
        let silhouettes = SilhouetteExtractor::new(models, config.cleanup)?;
        let masks = rig.cameras.iter().map(|c| Mask::new(c.width as usize, c.height as usize)).collect();
        Ok(Self {
            features: FeatureTracker::new(rig.clone(), FeatureConfig::default()),
            skin_learned: false,
            last_features: None,
            predictor: None,
            control: None,
            prepared: None,
            previous_features: None,
            head_offset_m: None,
            race_next: 0,
            last_body: None,
            face_watch: FaceWatch::default(),
            silhouettes,
            health,
            masks,
            component: occupancy.clone(),
            surface: occupancy.clone(),
            occupancy,
            carver,
            field,
            subject: None,
            points: Vec::new(),
            all_points: Vec::new(),
            config,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &TrackerConfig {
        &self.config
    }

    /// The current model, once initialized.
    pub fn skeleton(&self) -> Option<&Skeleton> {
        self.subject.as_ref().map(|s| &s.body.skeleton)
    }

    /// The last carved hull (the person's component).
    pub fn hull(&self) -> &Occupancy {
        &self.component
    }

    /// The dimensions the current model was built from (estimated from the data once
    /// [`TrackerConfig::shape`] has run), once initialized.
    pub fn dimensions(&self) -> Option<&BodyDimensions> {
        self.subject.as_ref().and_then(|s| s.body.dimensions.as_ref())
    }

    /// Whether the current model's lengths were measured from the data ([`TrackerConfig::shape`]).
    pub fn shape_estimated(&self) -> bool {
        self.subject.as_ref().is_some_and(|s| s.body.shaped && s.body.dimensions.is_some())
    }

    /// Sets the model and its pose (for diagnostics: start the fit from a known pose; the
    /// model's lengths are kept as given).
    pub fn set_subject(&mut self, skeleton: Skeleton, q: Vec<f64>) {
        self.subject = Some(Subject::new(Body { skeleton, dimensions: None, shaped: true }, q));
        self.predictor = None;
    }

    /// The current pose, once initialized.
    pub fn pose(&self) -> Option<&[f64]> {
        self.subject.as_ref().map(|s| s.q.as_slice())
    }

    /// Forgets the person (the next step re-initializes).
    pub fn reset(&mut self) {
        self.subject = None;
        self.predictor = None;
        self.last_body = None;
    }

    /// Sets the control input `u` of the motion filter for the next step only (one value per
    /// DOF of the model, meaning [`PredictionConfig::control`]; e.g. a movement recognizer's
    /// expected change of pose). Ignored when its length is not the model's DOF count, when
    /// prediction is off, or before the first initialization.
    pub fn set_control(&mut self, u: Option<Vec<f64>>) {
        self.control = u;
    }

    /// The motion filter's current pose estimate and rates (`[q, q̇]`), when predicting.
    pub fn filter_state(&self) -> Option<(Vec<f64>, Vec<f64>)> {
        let p = self.predictor.as_ref()?;
        Some((p.pose()?, p.rates()?))
    }

    /// The `R` scales the adaptive trust currently gives the head, left and right hand
    /// features (1 = nominal; larger = trusted less).
    pub fn feature_trust(&self) -> Option<[f64; 3]> {
        self.predictor.as_ref().map(Predictor::feature_scales)
    }

    /// Predicts the pose at `timestamp` (the filter's time update) and, with frames, measures
    /// the hands and head and updates the filter with them.
    fn prepare(
        &mut self,
        index: usize,
        timestamp: Timestamp,
        frames: Option<(&FrameSet, &[Mask])>,
    ) -> Result<(), TrackerError> {
        let started = Instant::now();
        let mut prepared = Prepared { index, ..Prepared::default() };
        let filter_err = |source| TrackerError::Filter { index, source };
        let control = self.control.take();
        if self.config.predict
            && let Some(subject) = &self.subject
        {
            if self.predictor.is_none() {
                self.predictor =
                    Some(Predictor::new(&subject.body.skeleton, self.config.prediction).map_err(filter_err)?);
            }
            if let Some(predictor) = self.predictor.as_mut() {
                if !predictor.is_running() {
                    predictor.reset(&subject.q, timestamp.secs).map_err(filter_err)?;
                }
                prepared.predicted =
                    predictor.predict(timestamp.secs, control.as_deref()).map_err(filter_err)?;
            }
        }
        let want_features = self.config.hands || (self.config.predict && self.config.prediction.features);
        self.last_features = None;
        if want_features && let Some((frames, masks)) = frames {
            self.measure_hands(frames, masks, prepared.predicted.as_deref());
            if let (Some(subject), Some(predictor), Some(features)) =
                (&self.subject, self.predictor.as_mut(), &self.last_features)
                && self.config.predict
                && self.config.prediction.features
            {
                let markers = {
                    let mut m = skin_markers(&subject.body.skeleton);
                    if let Some(offset) = self.head_offset_m {
                        m[0].local += offset;
                    }
                    m
                };
                prepared.verdicts = predictor
                    .update_features(&subject.body.skeleton, markers, features)
                    .map_err(filter_err)?;
            }
        }
        prepared.ms = started.elapsed().as_secs_f64() * 1e3;
        self.prepared = Some(prepared);
        Ok(())
    }

    /// Learns the empty scene, one background plate per camera (rig order). Without plates the
    /// background model learns from the first frames.
    pub fn learn_background(&mut self, plates: &[RgbImage]) -> Result<(), TrackerError> {
        self.silhouettes.learn_plates(plates)?;
        Ok(())
    }

    /// The silhouettes of the last [`Tracker::step`].
    pub fn masks(&self) -> &[Mask] {
        &self.masks
    }

    /// Runs the whole pipeline on one frame set: silhouettes → hull → fit.
    pub fn step(&mut self, frames: &FrameSet) -> Result<TrackState, TrackerError> {
        if frames.images.len() != self.masks.len() {
            return Err(TrackerError::CameraCount {
                index: frames.index,
                got: frames.images.len(),
                expected: self.masks.len(),
            });
        }
        let started = Instant::now();
        let patched = self.health.check_images(frames).then(|| self.health.patch(frames));
        let frames = patched.as_ref().unwrap_or(frames);
        let mut masks = std::mem::take(&mut self.masks);
        let result = self.silhouettes.process(frames, &mut masks);
        self.health.check_masks(&masks);
        self.health.clear_inactive(&mut masks);
        let silhouette_ms = started.elapsed().as_secs_f64() * 1e3;
        let state = result.map_err(TrackerError::from).and_then(|()| {
            self.prepare(frames.index, frames.timestamp, Some((frames, &masks)))?;
            self.track_masks(frames.index, frames.timestamp, &masks)
        });
        let mut state = state?;
        let checked = Instant::now();
        if state.initialized && self.config.face_check {
            self.face_watch = FaceWatch::default();
            self.check_front(frames, &masks, &mut state);
        } else if self.config.face_check && !state.lost {
            self.watch_front(frames, &masks, &mut state);
        }
        // Skin measurements: counted with the features.
        state.timings.predict_ms += checked.elapsed().as_secs_f64() * 1e3;
        self.masks = masks;
        state.timings.silhouette_ms = silhouette_ms;
        Ok(state)
    }

    /// Forgets the subject, keeping its body for a re-initialization soon after.
    fn remember_body(&mut self, time_s: f64) {
        if let Some(subject) = self.subject.take() {
            self.last_body = Some((subject.body, time_s));
        }
    }

    /// The subject of a fresh initialization: the fresh pose on the body last lost when that
    /// was recent and the fresh body does not fit clearly better (a body measured from one
    /// frame's height is mis-sized whenever the person crouches, lunges or raises the arms).
    fn body_for(&mut self, init: voxtrack_body::Initialization, time_s: f64) -> Subject {
        let Some((body, when)) = self.last_body.take() else { return init.into() };
        if !(0.0..=REMEMBER_BODY_S).contains(&(time_s - when)) {
            return init.into();
        }
        let mut q = init.q.clone();
        body.skeleton.clamp(&mut q);
        let score = refit_score(&body.skeleton, &mut q, &self.all_points, &self.field, &self.config.fit);
        if init.score < score * REINIT_MARGIN { init.into() } else { Subject::new(body, q) }
    }

    /// Resolves the front/back ambiguity of a fresh initialization (capsules look the same
    /// from both sides): when the views' skin around the head puts the face behind the model
    /// ([`face_behind`] with [`FACE_TEST_UNCONFIRMED`]), or, where the views cannot tell, the
    /// face's skin blob lies behind the head centre, the model is turned by half a turn and
    /// refitted.
    fn check_front(&mut self, frames: &FrameSet, masks: &[Mask], state: &mut TrackState) {
        let test = FACE_TEST_UNCONFIRMED;
        let behind = match self.face_views(frames, masks).and_then(|score| face_behind(score, &test)) {
            Some(behind) => behind,
            None => self.face_side(frames, masks).is_some_and(|b| b < -FACE_BEHIND_MARGIN_M),
        };
        if behind {
            self.turn_round(state);
        }
    }

    /// The same check while tracking: a model that drifted into facing backwards (a walk that
    /// entered the workspace, a fast turn) or that the initialization left facing backwards
    /// fits the voxels as well as the right one, and nothing else notices. Each view sees skin
    /// around the head where it faces the face and hair where it faces the back
    /// ([`Tracker::face_views`]); once the views have put the face behind the model
    /// ([`face_behind`]) in the test's [`FaceTest::frames`] tracked frames in a row, the model
    /// is turned round. The test is [`FACE_TEST_UNCONFIRMED`] until the views have put the
    /// face in front by [`FACE_TEST_CONFIRMED`], then that one.
    fn watch_front(&mut self, frames: &FrameSet, masks: &[Mask], state: &mut TrackState) {
        if let Some(score) = self.face_views(frames, masks)
            && self.face_watch.turns(score)
        {
            self.turn_round(state);
        }
    }

    /// Where the views' skin puts the face against the model's facing ([`facing_axis`]): per
    /// view, the fraction of skin pixels in the silhouette around the model's head, against the
    /// cosine and the sine of the horizontal angle from the facing to the direction of the
    /// camera; returns the covariances of the fraction with the two over the views and the
    /// fractions' spread ([`skin_against_facing`]).
    /// A view where a hand ([`Tracker::hands_now`]) covers the head's disc does not count.
    /// `None` with fewer than three views of the head, when the thighs do not hang (see
    /// [`Tracker::face_side`]) or the head leans ([`head_upright`]).
    fn face_views(&self, frames: &FrameSet, masks: &[Mask]) -> Option<FaceScore> {
        let (head, forward) = self.standing_head()?;
        let forward = Vector3::new(forward.x, forward.y, 0.0).try_normalize(1e-6)?;
        let hands = self.hands_now();
        let mut views: Vec<(f64, f64, f64)> = Vec::new();
        let mut samples = Vec::new();
        let skin = self.features.skin_model();
        for ((camera, image), mask) in self.features.rig().cameras.iter().zip(&frames.images).zip(masks) {
            let Some((centre, radius_px)) = disc_in_view(camera, &head, SKIN_SAMPLE_RADIUS_M) else {
                continue;
            };
            // A hand over the head's disc in this view is skin whichever way the face is.
            let hand_over = |hand: &Point3<f64>| {
                disc_in_view(camera, hand, FACE_VIEW_HAND_RADIUS_M)
                    .is_some_and(|(p, hand_px)| (p - centre).norm() < radius_px + hand_px)
            };
            if hands.iter().any(hand_over) {
                continue;
            }
            samples.clear();
            sample_pixels_in_disc(image, mask, centre, radius_px, 1, &mut samples);
            if samples.len() < FACE_VIEW_MIN_PIXELS {
                continue;
            }
            let fraction =
                samples.iter().filter(|&&rgb| skin.is_skin(rgb)).count() as f64 / samples.len() as f64;
            let to_camera = camera.centre() - head;
            let Some(to_camera) = Vector3::new(to_camera.x, to_camera.y, 0.0).try_normalize(1e-6) else {
                continue;
            };
            views.push((fraction, forward.dot(&to_camera), forward.cross(&to_camera).z));
        }
        skin_against_facing(&views)
    }

    /// The hands as the model has them now and as skin colour found them this frame.
    fn hands_now(&self) -> Vec<Point3<f64>> {
        let mut hands = Vec::with_capacity(4);
        if let Some(subject) = &self.subject {
            let skeleton = &subject.body.skeleton;
            let world = skeleton.forward(&subject.q);
            let [_, left, right] = skin_markers(skeleton);
            hands.extend([left, right].iter().map(|m| skeleton.marker_position(&world, m)));
        }
        if let Some(found) = &self.last_features {
            hands.extend([found.left_hand, found.right_hand].into_iter().flatten().map(|f| f.position));
        }
        hands
    }

    /// How far (m) the face's skin, looked for around the model's head, lies in front of the
    /// head centre along the model's facing ([`facing_axis`]; negative: behind). `None` when
    /// there is no face, no model, the head leans ([`head_upright`]) or the thighs do not hang
    /// (seated, crouching: the legs point forward and tell front from back, and half a turn
    /// would put them through the chair's back).
    fn face_side(&mut self, frames: &FrameSet, masks: &[Mask]) -> Option<f64> {
        let (head, forward) = self.standing_head()?;
        let predicted = Predicted3d { head: Some(head), left_hand: None, right_hand: None };
        let face = self.features.process(frames, masks, Some(&predicted)).ok()?.head?;
        Some((face.position - head).dot(&forward))
    }

    /// The model's head centre and its facing ([`facing_axis`]), when there is a model whose
    /// thighs hang ([`thighs_hang`]) and whose head is upright ([`head_upright`]).
    fn standing_head(&self) -> Option<(Point3<f64>, Vector3<f64>)> {
        let subject = self.subject.as_ref()?;
        let skeleton = &subject.body.skeleton;
        let world = skeleton.forward(&subject.q);
        if !thighs_hang(skeleton, &world) || !head_upright(skeleton, &world) {
            return None;
        }
        let marker = voxtrack_body::head_centre_marker(skeleton)
            .unwrap_or(skeleton.markers()[voxtrack_core::CanonicalJoint::Head.index()]);
        Some((skeleton.marker_position(&world, &marker), facing_axis(skeleton, &world)))
    }

    /// Turns the model by half a turn about the vertical and refits it; the filter starts over.
    fn turn_round(&mut self, state: &mut TrackState) {
        let Some(subject) = self.subject.as_mut() else { return };
        subject.q[3] += std::f64::consts::PI;
        fit_levenberg_marquardt(
            &subject.body.skeleton,
            &mut subject.q,
            &self.points,
            Some(&self.field),
            &self.config.fit,
        );
        if let Some(predictor) = self.predictor.as_mut() {
            predictor.clear();
        }
        self.face_watch = FaceWatch::default();
        self.head_offset_m = None;
        self.previous_features = None;
        state.joints =
            Some(subject.body.skeleton.canonical_positions(&subject.body.skeleton.forward(&subject.q)));
        state.pose = Some(subject.q.clone());
    }

    /// Finds the hands by skin colour, predicted from the current model (nothing before the
    /// first initialization; the skin model is learnt around the model's head once).
    fn measure_hands(&mut self, frames: &FrameSet, masks: &[Mask], predicted: Option<&[f64]>) {
        self.last_features = None;
        let Some(subject) = &self.subject else { return };
        let mut q = predicted.map_or_else(|| subject.q.clone(), <[f64]>::to_vec);
        subject.body.skeleton.clamp(&mut q);
        let world = subject.body.skeleton.forward(&q);
        let [head_marker, left, right] = self.skin_points(&subject.body.skeleton);
        let head = subject.body.skeleton.marker_position(&world, &head_marker);
        if !self.skin_learned {
            let mut samples = Vec::new();
            for ((camera, image), mask) in self.features.rig().cameras.iter().zip(&frames.images).zip(masks) {
                let Some((centre, radius_px)) = disc_in_view(camera, &head, SKIN_SAMPLE_RADIUS_M) else {
                    continue;
                };
                sample_pixels_in_disc(image, mask, centre, radius_px, 1, &mut samples);
            }
            if let Ok(model) = SkinModel::learn(&samples) {
                self.features.set_skin_model(model);
            }
            self.skin_learned = true;
        }
        let mut predicted = Predicted3d {
            head: Some(head),
            left_hand: Some(subject.body.skeleton.marker_position(&world, &left)),
            right_hand: Some(subject.body.skeleton.marker_position(&world, &right)),
        };
        // A feature the filter accepted last frame predicts itself better than the model
        // (identity kept from frame to frame).
        if let Some((previous, accepted)) = &self.previous_features {
            let found = previous.as_array();
            let slots = [&mut predicted.head, &mut predicted.left_hand, &mut predicted.right_hand];
            for (f, slot) in slots.into_iter().enumerate() {
                if accepted[f]
                    && let Some(found) = found[f]
                {
                    *slot = Some(found.position);
                }
            }
        }
        let Ok(mut found) = self.features.process(frames, masks, Some(&predicted)) else { return };
        // Left and right hands clearly on the wrong sides of the body: swap them.
        let markers = subject.body.skeleton.markers();
        let shoulder = |j: voxtrack_core::CanonicalJoint| {
            subject.body.skeleton.marker_position(&world, &markers[j.index()])
        };
        let left_axis = shoulder(voxtrack_core::CanonicalJoint::LShoulder)
            - shoulder(voxtrack_core::CanonicalJoint::RShoulder);
        if let (Some(l), Some(r), Some(axis)) =
            (found.left_hand, found.right_hand, left_axis.try_normalize(1e-9))
            && (l.position - r.position).dot(&axis) < -HAND_SWAP_MARGIN_M
        {
            std::mem::swap(&mut found.left_hand, &mut found.right_hand);
        }
        self.last_features = Some(found);
    }

    /// The model's skin points (head, left hand, right hand), the head's moved by the offset
    /// learnt since the initialization.
    fn skin_points(&self, skeleton: &Skeleton) -> [voxtrack_body::Marker; 3] {
        let mut markers = skin_markers(skeleton);
        if let Some(offset) = self.head_offset_m {
            markers[0].local += offset;
        }
        markers
    }

    /// Learns where the head's skin sits relative to the model's head marker (head frame),
    /// from the fitted pose and this frame's head feature (running mean).
    fn learn_head_offset(&mut self, skeleton: &Skeleton, q: &[f64]) {
        let Some(head) = self.last_features.and_then(|f| f.head) else { return };
        let world = skeleton.forward(q);
        let marker = skin_markers(skeleton)[0];
        let local = world[marker.dof].inverse_transform_point(&head.position).coords - marker.local;
        if local.norm() > HEAD_OFFSET_MAX_M {
            return;
        }
        self.head_offset_m = Some(match self.head_offset_m {
            None => local,
            Some(old) => old + (local - old) * HEAD_OFFSET_RATE,
        });
    }

    /// The hands and head found by skin colour in the last [`Tracker::step`].
    pub fn features(&self) -> Option<&Features3d> {
        self.last_features.as_ref()
    }

    /// Runs hull and fit on given silhouettes (one per camera, rig order); a flooded
    /// silhouette's camera does not carve ([`crate::health`]).
    pub fn step_masks(
        &mut self,
        index: usize,
        timestamp: Timestamp,
        masks: &[Mask],
    ) -> Result<TrackState, TrackerError> {
        self.health.check_masks(masks);
        self.track_masks(index, timestamp, masks)
    }

    /// Hull and fit on silhouettes whose cameras' health is decided.
    fn track_masks(
        &mut self,
        index: usize,
        timestamp: Timestamp,
        masks: &[Mask],
    ) -> Result<TrackState, TrackerError> {
        let mut timings = StageTimings::default();
        if self.prepared.as_ref().is_none_or(|p| p.index != index) {
            self.prepare(index, timestamp, None)?;
        }
        let prepared = self.prepared.take().unwrap_or_default();
        timings.predict_ms = prepared.ms;
        let started = Instant::now();
        self.carver.carve_active(masks, self.health.active(), &mut self.occupancy)?;
        let cameras = self.health.conditions();
        self.component = largest_component(&self.occupancy);
        surface_voxels(&self.component, &mut self.surface)?;
        let grid = &self.config.grid;
        let voxels = self.component.count_ones();
        let surface_count = self.surface.count_ones();
        let stride = surface_count.div_ceil(self.config.max_fit_points.max(1)).max(1);
        self.points.clear();
        self.points.extend(self.surface.iter().step_by(stride).map(|[i, j, k]| grid.centre(i, j, k)));
        timings.hull_ms = started.elapsed().as_secs_f64() * 1e3;

        let started = Instant::now();
        let lost_state = |timings| TrackState {
            index,
            timestamp,
            lost: true,
            initialized: false,
            joints: None,
            pose: None,
            voxels,
            timings,
            predicted_pose: None,
            features: prepared.verdicts,
            cameras: cameras.clone(),
        };
        if voxels < self.config.init.min_points {
            self.remember_body(timestamp.secs);
            self.predictor = None;
            timings.fit_ms = started.elapsed().as_secs_f64() * 1e3;
            return Ok(lost_state(timings));
        }
        // The distance field covers the person's bounding box plus a margin, not the workspace.
        let (mut lo, mut hi) = ([usize::MAX; 3], [0usize; 3]);
        for v in self.surface.iter() {
            for a in 0..3 {
                lo[a] = lo[a].min(v[a]);
                hi[a] = hi[a].max(v[a]);
            }
        }
        let cell = self.config.distance_cell_m;
        let margin = Vector3::repeat(DISTANCE_FIELD_MARGIN_M);
        let low = grid.centre(lo[0], lo[1], lo[2]) - margin;
        let high = grid.centre(hi[0], hi[1], hi[2]) + margin;
        let dims = [0, 1, 2].map(|a| ((high[a] - low[a]) / cell).ceil().max(1.0) as usize);
        self.field.set_region(low, dims);
        self.field.rebuild(self.component.iter().map(|[i, j, k]| grid.centre(i, j, k)));
        let mut initialized = false;
        let race = self.subject.is_some()
            && (self.race_next > 0
                || self.config.reinit_every.is_some_and(|n| n > 0 && index.is_multiple_of(n)));
        self.race_next = self.race_next.saturating_sub(1);
        if self.subject.is_none() || race {
            // Initialization searches many hypotheses: twice the points of a frame-to-frame fit.
            let all_stride = surface_count.div_ceil(2 * self.config.max_fit_points.max(1)).max(1);
            self.all_points.clear();
            self.all_points
                .extend(self.surface.iter().step_by(all_stride).map(|[i, j, k]| grid.centre(i, j, k)));
            let found = initialize(&self.all_points, Some(&self.field), &self.config.fit, &self.config.init);
            match (self.subject.as_mut(), found) {
                (Some(subject), Some(init)) => {
                    // The race: the tracked pose, moved on to this frame, against the fresh one.
                    let mut tracked = subject.q.clone();
                    let tracked_score = refit_score(
                        &subject.body.skeleton,
                        &mut tracked,
                        &self.all_points,
                        &self.field,
                        &self.config.fit,
                    );
                    // The fresh pose on the subject's own body: people do not change size
                    // between frames, and a body measured from this frame's height is wrong
                    // whenever the person crouches, lunges or raises the arms.
                    let mut own = init.q.clone();
                    subject.body.skeleton.clamp(&mut own);
                    let own_score = refit_score(
                        &subject.body.skeleton,
                        &mut own,
                        &self.all_points,
                        &self.field,
                        &self.config.fit,
                    );
                    if init.score < tracked_score.min(own_score) * REINIT_MARGIN {
                        // A different model (new proportions): the filter starts over.
                        *subject = init.into();
                        self.predictor = None;
                        initialized = true;
                    } else if own_score < tracked_score * REINIT_MARGIN {
                        // The same body in a fresh pose: the filter restarts from it.
                        subject.q = own;
                        initialized = true;
                    }
                }
                (None, found) => {
                    self.subject = found.map(|init| self.body_for(init, timestamp.secs));
                    self.predictor = None;
                    initialized = self.subject.is_some();
                }
                (Some(_), None) => {}
            }
        }
        let Some(subject) = self.subject.as_mut() else {
            timings.fit_ms = started.elapsed().as_secs_f64() * 1e3;
            return Ok(lost_state(timings));
        };
        let filter_err = |source| TrackerError::Filter { index, source };
        // The fit's pose and quality: the quality below is the same while the pose is.
        let mut fitted: Option<(Vec<f64>, FitReport)> = None;
        if !initialized {
            let predicting =
                self.config.predict && self.predictor.as_ref().is_some_and(Predictor::is_running);
            if predicting && let Some(start) = self.predictor.as_ref().and_then(Predictor::pose) {
                subject.q = start;
                subject.body.skeleton.clamp(&mut subject.q);
            }
            let mut goals = Vec::new();
            let feature_goals = self.config.hands || (predicting && self.config.prediction.feature_goals);
            if feature_goals && let Some(features) = &self.last_features {
                let mut markers = skin_markers(&subject.body.skeleton);
                if let Some(offset) = self.head_offset_m {
                    markers[0].local += offset;
                }
                let found = features.as_array();
                // Without the filter's verdicts (hands without prediction) every hand is a goal.
                let first = if predicting && self.config.prediction.head_goal { 0 } else { 1 };
                for f in first..3 {
                    let verdict = prepared.verdicts[f];
                    let trusted = !predicting
                        || (verdict.accepted
                            && verdict.nis.is_some_and(|d| d <= self.config.prediction.feature_goal_max_nis));
                    if let Some(found) = found[f]
                        && trusted
                    {
                        goals.push(voxtrack_body::Goal {
                            marker: markers[f],
                            target: found.position,
                            weight: if predicting {
                                self.config.prediction.feature_goal_weight
                            } else {
                                self.config.hand_weight
                            },
                        });
                    }
                }
            }
            let report = fit_levenberg_marquardt_with_goals(
                &subject.body.skeleton,
                &mut subject.q,
                &self.points,
                Some(&self.field),
                &goals,
                &self.config.fit,
            );
            fitted = Some((subject.q.clone(), report));
            // An arm the fit left in the trunk while the person's is out: pulled out before the
            // filter takes the pose.
            if (self.config.rescue_arms || self.config.rescue_legs)
                && !touches_box_side(&self.points, &self.config.grid)
            {
                let limbs = Limbs { arms: self.config.rescue_arms, legs: self.config.rescue_legs };
                rescue_limbs(
                    &subject.body.skeleton,
                    &mut subject.q,
                    &self.points,
                    Some(&self.field),
                    &self.config.fit,
                    limbs,
                );
            }
            if predicting && let Some(predictor) = self.predictor.as_mut() {
                predictor.update_fit(&subject.q).map_err(filter_err)?;
                if self.config.prediction.output_filtered
                    && let Some(mut q) = predictor.pose()
                {
                    subject.body.skeleton.clamp(&mut q);
                    predictor.set_pose(&q).map_err(filter_err)?;
                    subject.q = q;
                }
            }
        } else if self.config.predict {
            // A fresh model: the filter starts at its pose, at rest.
            let predictor = match self.predictor.take() {
                Some(p) => p,
                None => Predictor::new(&subject.body.skeleton, self.config.prediction).map_err(filter_err)?,
            };
            let mut predictor = predictor;
            predictor.reset(&subject.q, timestamp.secs).map_err(filter_err)?;
            self.predictor = Some(predictor);
        }
        let (skeleton, q) = (subject.body.skeleton.clone(), subject.q.clone());
        if initialized {
            self.head_offset_m = None;
            self.previous_features = None;
        }
        self.learn_head_offset(&skeleton, &q);
        if initialized && self.config.predict {
            // A new model is unverified (and the skin features follow it): race it against
            // fresh initializations in the next frames instead of waiting for the periodic race.
            self.race_next = self.config.prediction.race_after_init_frames;
        }
        self.previous_features = self.last_features.map(|f| (f, prepared.verdicts.map(|v| v.accepted)));
        let Some(subject) = self.subject.as_mut() else {
            return Ok(lost_state(timings));
        };
        let mut quality = match &fitted {
            Some((q, report)) if *q == subject.q => FitReport { iterations: 0, ..*report },
            _ => fit_quality(
                &subject.body.skeleton,
                &subject.q,
                &self.points,
                self.config.fit.outlier_distance_m,
            ),
        };
        let lost_fit = lost_test(&self.config, self.health.active());
        let mut lost = lost_fit(&quality);
        if !lost
            && !initialized
            && let Some(shape) = &self.config.shape
            && let Some(refitted) =
                collect_and_shape(subject, &self.points, &self.field, quality, &self.config.fit, shape)
        {
            quality = refitted;
            lost = lost_fit(&quality);
            if let Some(predictor) = self.predictor.as_mut().filter(|p| p.is_running()) {
                predictor.set_pose(&subject.q).map_err(filter_err)?;
            }
        }
        let joints = subject.body.skeleton.canonical_positions(&subject.body.skeleton.forward(&subject.q));
        let pose = subject.q.clone();
        if lost {
            self.remember_body(timestamp.secs);
            self.predictor = None;
            self.previous_features = None;
            self.head_offset_m = None;
        }
        timings.fit_ms = started.elapsed().as_secs_f64() * 1e3;
        Ok(TrackState {
            index,
            timestamp,
            lost,
            initialized,
            joints: (!lost).then_some(joints),
            pose: (!lost).then_some(pose),
            voxels,
            timings,
            predicted_pose: prepared.predicted,
            features: prepared.verdicts,
            cameras,
        })
    }
}

/// Collects this frame for the subject's shape estimate when it fits well and enough tracked
/// frames have passed since the last; with [`ShapeConfig::frames`] collected, estimates the
/// body's lengths and radii, moves the subject onto the new body, refits this frame's pose and
/// returns its quality (`None` when the body is unchanged this frame).
fn collect_and_shape(
    subject: &mut Subject,
    points: &[Point3<f64>],
    field: &DistanceField,
    quality: FitReport,
    fit: &FitConfig,
    config: &ShapeConfig,
) -> Option<FitReport> {
    if subject.body.shaped {
        return None;
    }
    let Some(reference) = subject.body.dimensions else {
        subject.body.shaped = true;
        return None;
    };
    subject.since_collected += 1;
    if subject.since_collected < config.spacing.max(1)
        || !worth_collecting(quality.inlier_fraction, quality.mean_distance_m, config)
    {
        return None;
    }
    subject.since_collected = 0;
    subject.shape_frames.push(ShapeFrame {
        points: subsample_points(points, config.max_points),
        shape: Some(field.clone()),
        q: subject.q.clone(),
    });
    if subject.shape_frames.len() < config.frames.max(1) {
        return None;
    }
    let mut frames = std::mem::take(&mut subject.shape_frames);
    // Measured once per body: a failed estimate keeps the body as it is.
    subject.body.shaped = true;
    let estimate = estimate_shape(&reference, &subject.body.skeleton, &mut frames, fit, config).ok()?;
    subject.body.skeleton = estimate.skeleton;
    subject.body.dimensions = Some(estimate.dimensions);
    subject.body.skeleton.clamp(&mut subject.q);
    fit_levenberg_marquardt(&subject.body.skeleton, &mut subject.q, points, Some(field), fit);
    Some(fit_quality(&subject.body.skeleton, &subject.q, points, fit.outlier_distance_m))
}

/// Voxels further than this from every capsule of the fitted model are unexplained (metres).
const ARM_RESCUE_OUTSIDE_M: f64 = 0.08;
/// Voxels this close to a vertical side of the workspace box: the person is partly outside it.
const BOX_SIDE_MARGIN_M: f64 = 0.05;

/// Whether any of `points` lies within [`BOX_SIDE_MARGIN_M`] of a vertical side of the grid's
/// box (a body cut by the box leaves voxels no capsule explains; the arm rescue leaves it be).
fn touches_box_side(points: &[Point3<f64>], grid: &VoxelGrid) -> bool {
    let (min, max) = (grid.min_m(), grid.max_m());
    points
        .iter()
        .any(|p| (0..2).any(|a| p[a] < min[a] + BOX_SIDE_MARGIN_M || p[a] > max[a] - BOX_SIDE_MARGIN_M))
}

/// An arm is rescued when at least this fraction of the fit's voxels is unexplained within its
/// reach ([`rescue_arms`]).
const ARM_RESCUE_MIN_FRACTION: f64 = 0.03;
/// Weight of the goal that pulls the wrist out to the unexplained voxels.
const ARM_RESCUE_GOAL_WEIGHT: f64 = 200.0;
/// A rescued arm is kept when its pose's [`fit_score`] is below this fraction of the fitted one's.
const ARM_RESCUE_MARGIN: f64 = 0.95;

/// Which limbs [`rescue_limbs`] may move.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Limbs {
    arms: bool,
    legs: bool,
}

/// The arm rescue, then the leg rescue, as `limbs` asks, over one pass of the points that no
/// capsule explains (a second one only when the arm rescue moved the pose).
fn rescue_limbs(
    skeleton: &Skeleton,
    q: &mut [f64],
    points: &[Point3<f64>],
    shape: Option<&dyn ShapeDistance>,
    fit: &FitConfig,
    limbs: Limbs,
) {
    let mut outside = unexplained(skeleton, q, points);
    if limbs.arms && rescue_arms(skeleton, q, points, &outside, shape, fit) {
        outside = unexplained(skeleton, q, points);
    }
    if limbs.legs {
        rescue_legs(skeleton, q, points, &outside, shape, fit);
    }
}

/// An arm the fit left inside the trunk or the head while the person's arm is out (a wave, a
/// raise faster than the fit follows; the fit's pull on the arm from the far voxels is weak
/// once another capsule is nearer to them): when enough of the `outside` voxels (those far from
/// every capsule of `q`) lie within the arm's reach of its shoulder (hand included), on its
/// side and above the hip joints, the wrist is pulled out to the farthest of them by a goal,
/// the pose refitted without it, and kept when it explains the voxels clearly better
/// ([`ARM_RESCUE_MARGIN`]). Returns whether the pose changed.
fn rescue_arms(
    skeleton: &Skeleton,
    q: &mut [f64],
    points: &[Point3<f64>],
    outside: &[Point3<f64>],
    shape: Option<&dyn ShapeDistance>,
    fit: &FitConfig,
) -> bool {
    use voxtrack_core::CanonicalJoint as J;
    let joints = skeleton.canonical_positions(&skeleton.forward(q));
    // The legs' voxels lie below the hip joints: an arm never takes them.
    let hips_z = joints.get(J::LHip).z.max(joints.get(J::RHip).z);
    let min_points = (ARM_RESCUE_MIN_FRACTION * points.len() as f64).ceil() as usize;
    let outside: Vec<&Point3<f64>> = outside.iter().filter(|p| p.z > hips_z).collect();
    if outside.len() < min_points {
        return false;
    }
    let mut changed = false;
    let left_axis = joints.get(J::LShoulder) - joints.get(J::RShoulder);
    let centre = nalgebra::center(&joints.get(J::LShoulder), &joints.get(J::RShoulder));
    let mut score = fit_score(skeleton, q, points, shape, fit);
    for (sign, side, shoulder, elbow, wrist) in
        [(1.0, "l", J::LShoulder, J::LElbow, J::LWrist), (-1.0, "r", J::RShoulder, J::RElbow, J::RWrist)]
    {
        let s = joints.get(shoulder);
        // Shoulder to wrist, and the hand's capsule beyond the wrist.
        let hand = format!("{side}_hand");
        let hand_m =
            skeleton.bones().iter().find(|b| b.name == hand).map_or(0.0, |b| b.end.norm() + b.radius_m);
        let reach = (joints.get(elbow) - s).norm() + (joints.get(wrist) - joints.get(elbow)).norm() + hand_m;
        let mine: Vec<&Point3<f64>> = outside
            .iter()
            .copied()
            .filter(|p| (*p - s).norm() <= reach && sign * (*p - centre).dot(&left_axis) > 0.0)
            .collect();
        if mine.len() < min_points {
            continue;
        }
        let Some(far) = mine.iter().max_by(|a, b| (**a - s).norm().total_cmp(&(**b - s).norm())) else {
            continue;
        };
        let goal = voxtrack_body::Goal {
            marker: skeleton.markers()[wrist.index()],
            target: **far,
            weight: ARM_RESCUE_GOAL_WEIGHT,
        };
        let start = q.to_vec();
        if let Some((candidate, candidate_score)) =
            refit_towards(skeleton, &start, points, shape, fit, goal, score * ARM_RESCUE_MARGIN)
        {
            q.copy_from_slice(&candidate);
            score = candidate_score;
            changed = true;
        }
    }
    changed
}

/// A leg is rescued when at least this fraction of the fit's voxels, below the hip joints, is
/// unexplained within its reach ([`rescue_legs`]).
const LEG_RESCUE_MIN_FRACTION: f64 = 0.03;
/// A rescued leg is kept when its pose's [`fit_score`] is below this fraction of the fitted one's.
const LEG_RESCUE_MARGIN: f64 = 0.95;

/// A leg the fit left folded up or crossed over the other while the person's stands apart (a
/// turn or a stride faster than the fit follows; one leg's capsules then explain both legs'
/// voxels and the other leg's pull is weak): when enough of the `outside` voxels (those far
/// from every capsule of `q`) lie below the hip joints, each leg in turn has its ankle pulled
/// by a goal to the lowest of those within its reach, the pose is refitted without it, and the
/// best is kept when it explains the voxels clearly better ([`LEG_RESCUE_MARGIN`]).
fn rescue_legs(
    skeleton: &Skeleton,
    q: &mut [f64],
    points: &[Point3<f64>],
    outside: &[Point3<f64>],
    shape: Option<&dyn ShapeDistance>,
    fit: &FitConfig,
) {
    use voxtrack_core::CanonicalJoint as J;
    let joints = skeleton.canonical_positions(&skeleton.forward(q));
    let hips_z = joints.get(J::LHip).z.min(joints.get(J::RHip).z);
    let min_points = (LEG_RESCUE_MIN_FRACTION * points.len() as f64).ceil() as usize;
    let outside: Vec<&Point3<f64>> = outside.iter().filter(|p| p.z < hips_z).collect();
    if outside.len() < min_points {
        return;
    }
    let start = q.to_vec();
    let mut score = fit_score(skeleton, q, points, shape, fit);
    for (hip, knee, ankle) in [(J::LHip, J::LKnee, J::LAnkle), (J::RHip, J::RKnee, J::RAnkle)] {
        let h = joints.get(hip);
        let reach = (joints.get(knee) - h).norm() + (joints.get(ankle) - joints.get(knee)).norm();
        let mine: Vec<&Point3<f64>> = outside.iter().copied().filter(|p| (*p - h).norm() <= reach).collect();
        if mine.len() < min_points {
            continue;
        }
        let Some(low) = mine.iter().min_by(|a, b| a.z.total_cmp(&b.z)) else { continue };
        let goal = voxtrack_body::Goal {
            marker: skeleton.markers()[ankle.index()],
            target: **low,
            weight: ARM_RESCUE_GOAL_WEIGHT,
        };
        if let Some((candidate, candidate_score)) =
            refit_towards(skeleton, &start, points, shape, fit, goal, score * LEG_RESCUE_MARGIN)
        {
            q.copy_from_slice(&candidate);
            score = candidate_score;
        }
    }
}

/// The points further than [`ARM_RESCUE_OUTSIDE_M`] from every capsule of the pose `q`.
fn unexplained(skeleton: &Skeleton, q: &[f64], points: &[Point3<f64>]) -> Vec<Point3<f64>> {
    let world = skeleton.forward(q);
    let segments: Vec<_> = skeleton.bones().iter().map(|b| skeleton.bone_segment(&world, b)).collect();
    let capsules = voxtrack_body::Capsules::new(skeleton.bones(), &segments);
    points
        .iter()
        .filter(|p| capsules.nearest(p).is_some_and(|(_, _, d)| d > ARM_RESCUE_OUTSIDE_M))
        .copied()
        .collect()
}

/// A rescue's candidate: `start` fitted with `goal`, then without it; returned with its
/// [`fit_score`] when that is below `better_than`.
fn refit_towards(
    skeleton: &Skeleton,
    start: &[f64],
    points: &[Point3<f64>],
    shape: Option<&dyn ShapeDistance>,
    fit: &FitConfig,
    goal: voxtrack_body::Goal,
    better_than: f64,
) -> Option<(Vec<f64>, f64)> {
    let mut candidate = start.to_vec();
    fit_levenberg_marquardt_with_goals(skeleton, &mut candidate, points, shape, &[goal], fit);
    fit_levenberg_marquardt(skeleton, &mut candidate, points, shape, fit);
    let score = fit_score(skeleton, &candidate, points, shape, fit);
    (score < better_than).then_some((candidate, score))
}

/// The image of a disc of `radius_m` about `point` in `camera`: its centre and its radius in
/// pixels at the point's depth (`None` behind the camera).
fn disc_in_view(camera: &Camera, point: &Point3<f64>, radius_m: f64) -> Option<(Point2<f64>, f64)> {
    let centre = camera.project(point)?;
    let depth = (camera.camera_from_world * point).z.max(0.1);
    Some((centre, camera.intrinsics.fx_px * radius_m / depth))
}

/// The way the model faces, for the front/back check: the x axis of the chest's frame
/// ([`CHEST_DOF`]), not the head's: the head and neck are capsules about their own axes, so
/// nothing in the voxels holds the neck's twist (±70°) and the head's axis wanders, while the
/// chest's is held by the trunk and the shoulders. A model without that DOF: the head's frame.
fn facing_axis(skeleton: &Skeleton, world: &[nalgebra::Isometry3<f64>]) -> Vector3<f64> {
    let head = skeleton.markers()[voxtrack_core::CanonicalJoint::Head.index()].dof;
    world[skeleton.dof_index(CHEST_DOF).unwrap_or(head)].rotation * Vector3::x()
}

/// The skin the views see around the model's head against its facing
/// ([`skin_against_facing`]).
#[derive(Debug, Clone, Copy, PartialEq)]
struct FaceScore {
    /// Covariance over the views of the skin fraction with the cosine of the view's angle from
    /// the facing (positive: the views the model faces see more skin).
    along: f64,
    /// Its covariance with the sine (with `along`, it points at the face).
    across: f64,
    /// The largest skin fraction less the smallest.
    spread: f64,
}

/// How much the views' skin must say to put the face behind or in front of the model
/// ([`face_behind`]), and how many tracked frames in a row behind turn it round.
#[derive(Debug, Clone, Copy, PartialEq)]
struct FaceTest {
    /// [`FaceScore::along`] beyond this (either side) decides.
    margin: f64,
    /// The face is behind only this far round from the facing or further (radians).
    min_round_rad: f64,
    /// Below this [`FaceScore::spread`], no decision.
    min_spread: f64,
    /// Tracked frames in a row with the face behind that turn the model round.
    frames: usize,
}

/// The front/back watch over the tracked frames of one model ([`Tracker::watch_front`]); the
/// default is that of a fresh model (or one just turned round).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct FaceWatch {
    /// Tracked frames in a row whose views put the face behind the model.
    behind: usize,
    /// Whether the views have put the face in front of the model by [`FACE_TEST_CONFIRMED`].
    confirmed: bool,
}

impl FaceWatch {
    /// Takes this frame's score: whether the model is to be turned round now (the watch then
    /// starts over, as for a fresh model). The test is [`FACE_TEST_UNCONFIRMED`] until
    /// [`FACE_TEST_CONFIRMED`] has put the face in front, then that one.
    fn turns(&mut self, score: FaceScore) -> bool {
        let test = if self.confirmed { FACE_TEST_CONFIRMED } else { FACE_TEST_UNCONFIRMED };
        match face_behind(score, &test) {
            Some(true) => self.behind += 1,
            Some(false) => self.behind = 0,
            None => {}
        }
        self.confirmed |= face_behind(score, &FACE_TEST_CONFIRMED) == Some(false);
        let turn = self.behind >= test.frames;
        if turn {
            *self = Self::default();
        }
        turn
    }
}

/// The covariances over `views` (skin fraction, cosine, sine of the view's angle from the
/// model's facing) of the fraction with the cosine and with the sine, and the spread of the
/// fractions; `None` with fewer than three views.
fn skin_against_facing(views: &[(f64, f64, f64)]) -> Option<FaceScore> {
    let (least, most) =
        views.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, m), v| (l.min(v.0), m.max(v.0)));
    if views.len() < 3 {
        return None;
    }
    let n = views.len() as f64;
    let mean = views.iter().fold([0.0; 3], |m, (s, c, i)| [m[0] + s / n, m[1] + c / n, m[2] + i / n]);
    let covariance = |f: fn(&(f64, f64, f64)) -> f64, m: f64| {
        views.iter().map(|v| (v.0 - mean[0]) * (f(v) - m)).sum::<f64>() / n
    };
    Some(FaceScore {
        along: covariance(|v| v.1, mean[1]),
        across: covariance(|v| v.2, mean[2]),
        spread: most - least,
    })
}

/// Whether the views' skin ([`Tracker::face_views`]) puts the face behind the model by `test`:
/// `Some(true)` when it lies at least [`FaceTest::min_round_rad`] round from the facing, by
/// more than [`FaceTest::margin`] along it; `Some(false)` when it lies in front by that margin;
/// `None` in between (a head turned to the side, or too little contrast to tell) and when the
/// fractions spread less than [`FaceTest::min_spread`].
fn face_behind(score: FaceScore, test: &FaceTest) -> Option<bool> {
    if score.spread < test.min_spread {
        None
    } else if score.along < -test.margin && score.across.atan2(score.along).abs() >= test.min_round_rad {
        Some(true)
    } else if score.along > test.margin {
        Some(false)
    } else {
        None
    }
}

/// Whether the head (the neck's frame, which carries the head's capsule) leans less than
/// [`FACE_CHECK_MAX_LEAN_RAD`] from upright.
fn head_upright(skeleton: &Skeleton, world: &[nalgebra::Isometry3<f64>]) -> bool {
    let head = skeleton.markers()[voxtrack_core::CanonicalJoint::Head.index()].dof;
    (world[head].rotation * Vector3::z()).z >= FACE_CHECK_MAX_LEAN_RAD.cos()
}

/// The lost test of a fit ([`TrackerConfig::min_inlier_fraction`],
/// [`TrackerConfig::max_mean_distance_m`]), relaxed by the fraction of cameras carving: the hull
/// of fewer views holds more phantom volume (with one of four all-round cameras out, the sides
/// it watched are unbounded), so fewer of its voxels lie near a right model. Unrelaxed, the
/// demo with its front camera black lost 114 of 120 frames (the test failed on the right pose,
/// and the re-initialization on the phantom-laden hull went wrong); relaxed, none.
fn lost_test(config: &TrackerConfig, carving: &[bool]) -> impl Fn(&FitReport) -> bool + use<> {
    let fraction = carving.iter().filter(|c| **c).count() as f64 / carving.len().max(1) as f64;
    let fraction = fraction.clamp(0.5, 1.0);
    let (min_inliers, max_distance) =
        (config.min_inlier_fraction * fraction, config.max_mean_distance_m / fraction);
    move |quality| quality.inlier_fraction < min_inliers || quality.mean_distance_m > max_distance
}

/// Whether the thighs hang within [`FACE_CHECK_MAX_THIGH_RAD`] of straight down on average
/// (not seated or crouching).
fn thighs_hang(skeleton: &Skeleton, world: &[nalgebra::Isometry3<f64>]) -> bool {
    use voxtrack_core::CanonicalJoint as J;
    let joints = skeleton.canonical_positions(world);
    let thigh_down = |hip, knee| {
        let thigh = joints.get(knee) - joints.get(hip);
        -thigh.z / thigh.norm().max(f64::EPSILON)
    };
    0.5 * (thigh_down(J::LHip, J::LKnee) + thigh_down(J::RHip, J::RKnee)) >= FACE_CHECK_MAX_THIGH_RAD.cos()
}

/// Fits pose `q` of `skeleton` to the initialization's `points` and returns its [`fit_score`]
/// (how the race and the re-initialization compare candidates).
fn refit_score(
    skeleton: &Skeleton,
    q: &mut [f64],
    points: &[Point3<f64>],
    field: &DistanceField,
    config: &FitConfig,
) -> f64 {
    fit_levenberg_marquardt(skeleton, q, points, Some(field), config);
    fit_score(skeleton, q, points, Some(field), config)
}

/// Average proportions for a height, re-exported for callers that build models by hand.
pub fn dimensions_for_height(height_m: f64) -> BodyDimensions {
    BodyDimensions::from_height(height_m)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use voxtrack_body::{human_skeleton, standing_pose};

    fn report(inlier_fraction: f64, mean_distance_m: f64) -> FitReport {
        FitReport { iterations: 1, mean_distance_m, inlier_fraction }
    }

    #[test]
    fn the_lost_test_relaxes_with_the_cameras_out() {
        let config = TrackerConfig::with_resolution(64).unwrap();
        let all = lost_test(&config, &[true; 4]);
        let three = lost_test(&config, &[true, false, true, true]);
        let one = lost_test(&config, &[false, false, true, false]);
        // 0.7 of the voxels near the model: lost with every camera, not with one of four out.
        assert!(all(&report(0.7, 0.02)) && !three(&report(0.7, 0.02)));
        assert!(all(&report(0.9, 0.045)) && !three(&report(0.9, 0.045)));
        // Relaxed by at most half.
        assert!(one(&report(0.39, 0.02)) && !one(&report(0.41, 0.02)));
        assert!(one(&report(0.9, 0.081)) && !one(&report(0.9, 0.079)));
        assert!(!all(&report(0.9, 0.02)));
    }

    /// The facing follows the body's heading and ignores the neck's twist, which the voxels do
    /// not hold (the head's own axis turns with it).
    #[test]
    fn the_facing_ignores_the_necks_twist() {
        let d = BodyDimensions::from_height(1.75);
        let skeleton = human_skeleton(&d).unwrap();
        let heading = 0.7_f64;
        let mut q = standing_pose(&skeleton, &d, 0.3, -0.2, heading);
        let expected = Vector3::new(heading.cos(), heading.sin(), 0.0);
        assert!((facing_axis(&skeleton, &skeleton.forward(&q)) - expected).norm() < 1e-9);
        let twist = skeleton.dof_index("neck_twist").unwrap();
        q[twist] = skeleton.dofs()[twist].clamp(70f64.to_radians());
        let world = skeleton.forward(&q);
        assert!((facing_axis(&skeleton, &world) - expected).norm() < 1e-9);
        let marker = skeleton.markers()[voxtrack_core::CanonicalJoint::Head.index()];
        let head_axis = world[marker.dof].rotation * Vector3::x();
        assert!(head_axis.dot(&expected) < 0.5, "the head's own axis turns with the neck");
    }

    /// The face is behind only well round from the facing: straight behind counts, a face
    /// turned to the side does not, and too little contrast says nothing.
    #[test]
    fn the_face_is_behind_only_well_round() {
        let (strict, loose) = (&FACE_TEST_CONFIRMED, &FACE_TEST_UNCONFIRMED);
        let m = strict.margin;
        let score = |along: f64, across: f64| FaceScore { along, across, spread: 0.5 };
        assert_eq!(face_behind(score(-2.0 * m, 0.0), strict), Some(true));
        assert_eq!(face_behind(score(-2.0 * m, 1.5 * m), strict), Some(true), "143° round");
        assert_eq!(face_behind(score(-2.0 * m, -3.0 * m), strict), None, "124°: a head turned aside");
        assert_eq!(face_behind(score(-2.0 * m, -3.0 * m), loose), Some(true), "124° for a fresh model");
        assert_eq!(face_behind(score(-2.0 * m, -4.0 * m), loose), None, "117°");
        assert_eq!(face_behind(score(-0.4 * m, 0.0), strict), None, "too little contrast");
        assert_eq!(face_behind(score(-0.4 * m, 0.0), loose), None, "too little contrast");
        assert_eq!(face_behind(score(-0.7 * m, 0.0), loose), Some(true));
        assert_eq!(face_behind(score(2.0 * m, 5.0 * m), strict), Some(false));
        let flat = FaceScore { spread: 0.1, ..score(-2.0 * m, 0.0) };
        assert_eq!(face_behind(flat, strict), None, "the views' skin barely differs");
        assert_eq!(face_behind(flat, loose), Some(true));
    }

    /// A fresh model turns on weak evidence in a few frames; once the views have put the face
    /// in front, the same evidence never turns it, strong evidence does in more frames, and
    /// the turned model is fresh again.
    #[test]
    fn the_watch_asks_more_of_a_confirmed_facing() {
        let weak_behind = FaceScore { along: -0.015, across: 0.0, spread: 0.1 };
        let strong_behind = FaceScore { along: -0.05, across: 0.01, spread: 0.3 };
        let ahead = FaceScore { along: 0.05, across: 0.0, spread: 0.3 };
        let mut fresh = FaceWatch::default();
        let turned: Vec<bool> = (0..3).map(|_| fresh.turns(weak_behind)).collect();
        assert_eq!(turned, [false, false, true]);
        assert_eq!(fresh, FaceWatch::default());
        let mut watch = FaceWatch::default();
        assert!(!watch.turns(ahead) && watch.confirmed);
        assert!((0..50).all(|_| !watch.turns(weak_behind)));
        let turned: Vec<bool> = (0..5).map(|_| watch.turns(strong_behind)).collect();
        assert_eq!(turned, [false, false, false, false, true]);
        assert!(!watch.confirmed);
        // A frame in front in between starts the count over.
        let mut watch = FaceWatch::default();
        assert!(!watch.turns(weak_behind) && !watch.turns(weak_behind));
        assert!(!watch.turns(FaceScore { along: 0.012, across: 0.0, spread: 0.1 }));
        assert!(!watch.turns(weak_behind) && !watch.turns(weak_behind) && watch.turns(weak_behind));
    }

    /// Four views round the model: the face's skin behind it, in front of it, and hair taken
    /// for skin everywhere (too little spread to tell).
    #[test]
    fn the_views_skin_against_the_facing() {
        let angles = [0.0_f64, 90.0, 180.0, 270.0].map(f64::to_radians);
        let views = |skin: fn(f64) -> f64| -> Vec<(f64, f64, f64)> {
            angles.iter().map(|&a| (skin(a), a.cos(), a.sin())).collect()
        };
        let strict = &FACE_TEST_CONFIRMED;
        let behind = skin_against_facing(&views(|a| 0.8 - 0.2 * a.cos())).unwrap();
        assert_eq!(face_behind(behind, strict), Some(true), "{behind:?}");
        let ahead = skin_against_facing(&views(|a| 0.8 + 0.2 * a.cos())).unwrap();
        assert_eq!(face_behind(ahead, strict), Some(false), "{ahead:?}");
        let hair = skin_against_facing(&views(|a| 0.85 - 0.04 * a.cos())).unwrap();
        assert!((hair.spread - 0.08).abs() < 1e-9 && (hair.along + 0.02).abs() < 1e-9, "{hair:?}");
        assert_eq!(face_behind(hair, strict), None, "too little spread for a confirmed facing");
        assert_eq!(skin_against_facing(&views(|a| a.cos())[..2]), None, "two views");
    }

    /// Points on the capsules of `q` (a fixed pattern: `rings` rings of 12 per bone).
    fn capsule_points(skeleton: &Skeleton, q: &[f64], rings: usize) -> Vec<Point3<f64>> {
        let world = skeleton.forward(q);
        let mut points = Vec::new();
        for bone in skeleton.bones() {
            let (a, b) = skeleton.bone_segment(&world, bone);
            let axis = (b - a).try_normalize(1e-12).unwrap_or(Vector3::z());
            let helper = if axis.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
            let u = axis.cross(&helper).normalize();
            let v = axis.cross(&u);
            for t in 0..rings {
                for k in 0..12 {
                    let phi = k as f64 * std::f64::consts::TAU / 12.0;
                    let along = (t as f64 + 0.5) / rings as f64;
                    points.push(a + (b - a) * along + (u * phi.cos() + v * phi.sin()) * bone.radius_m);
                }
            }
        }
        points
    }

    const ARMS: Limbs = Limbs { arms: true, legs: false };
    const LEGS: Limbs = Limbs { arms: false, legs: true };

    /// An arm out to the side while the model holds it folded against the chest: the fit alone
    /// leaves it there, the rescue pulls it out onto the arm's points; a model that fits is
    /// left alone.
    #[test]
    fn an_arm_left_in_the_trunk_is_pulled_out() {
        use voxtrack_core::CanonicalJoint as J;
        let d = BodyDimensions::from_height(1.75);
        let skeleton = human_skeleton(&d).unwrap();
        let fit = TrackerConfig::with_resolution(128).unwrap().fit;
        let set = |q: &mut Vec<f64>, name: &str, deg: f64| {
            let i = skeleton.dof_index(name).unwrap();
            q[i] = skeleton.dofs()[i].clamp(deg.to_radians());
        };
        let mut truth = standing_pose(&skeleton, &d, 0.0, 0.0, 0.0);
        set(&mut truth, "l_shoulder_abduct", 90.0);
        let points = capsule_points(&skeleton, &truth, 8);
        let wrist_error = |q: &[f64]| {
            let (a, b) = (skeleton.forward(q), skeleton.forward(&truth));
            (skeleton.canonical_positions(&a).get(J::LWrist)
                - skeleton.canonical_positions(&b).get(J::LWrist))
            .norm()
        };
        let mut q = standing_pose(&skeleton, &d, 0.0, 0.0, 0.0);
        set(&mut q, "l_shoulder_flex", 30.0);
        set(&mut q, "l_elbow_flex", 140.0);
        fit_levenberg_marquardt(&skeleton, &mut q, &points, None, &fit);
        assert!(wrist_error(&q) > 0.3, "the fit alone frees the arm: {:.3} m", wrist_error(&q));
        rescue_limbs(&skeleton, &mut q, &points, None, &fit, ARMS);
        assert!(wrist_error(&q) < 0.05, "left wrist {:.3} m from the truth", wrist_error(&q));
        let mut fitted = truth.clone();
        fit_levenberg_marquardt(&skeleton, &mut fitted, &points, None, &fit);
        let before = fitted.clone();
        rescue_limbs(&skeleton, &mut fitted, &points, None, &fit, ARMS);
        assert_eq!(fitted, before);
    }

    /// A stride while the model holds its left leg folded up behind the right: the fit alone
    /// leaves it there, the rescue puts it on the leg's points; a model that fits is left
    /// alone.
    #[test]
    fn a_folded_leg_is_put_back_on_its_voxels() {
        use voxtrack_core::CanonicalJoint as J;
        let d = BodyDimensions::from_height(1.75);
        let skeleton = human_skeleton(&d).unwrap();
        let fit = TrackerConfig::with_resolution(128).unwrap().fit;
        let set = |q: &mut Vec<f64>, name: &str, deg: f64| {
            let i = skeleton.dof_index(name).unwrap();
            q[i] = skeleton.dofs()[i].clamp(deg.to_radians());
        };
        let mut truth = standing_pose(&skeleton, &d, 0.0, 0.0, 0.0);
        set(&mut truth, "l_hip_flex", 25.0);
        set(&mut truth, "r_hip_flex", -15.0);
        let points = capsule_points(&skeleton, &truth, 8);
        let ankle_error = |q: &[f64]| {
            let (a, b) = (skeleton.forward(q), skeleton.forward(&truth));
            (skeleton.canonical_positions(&a).get(J::LAnkle)
                - skeleton.canonical_positions(&b).get(J::LAnkle))
            .norm()
        };
        let mut q = truth.clone();
        set(&mut q, "l_hip_flex", -20.0);
        set(&mut q, "l_knee_flex", 120.0);
        fit_levenberg_marquardt(&skeleton, &mut q, &points, None, &fit);
        assert!(ankle_error(&q) > 0.25, "the fit alone frees the leg: {:.3} m", ankle_error(&q));
        rescue_limbs(&skeleton, &mut q, &points, None, &fit, LEGS);
        assert!(ankle_error(&q) < 0.05, "left ankle {:.3} m from the truth", ankle_error(&q));
        let mut fitted = truth.clone();
        fit_levenberg_marquardt(&skeleton, &mut fitted, &points, None, &fit);
        let before = fitted.clone();
        rescue_limbs(&skeleton, &mut fitted, &points, None, &fit, LEGS);
        assert_eq!(fitted, before);
    }

    /// A bowed or lowered head shows the crown to the views in front: no face check there.
    #[test]
    fn a_lowered_head_is_not_upright() {
        let d = BodyDimensions::from_height(1.75);
        let skeleton = human_skeleton(&d).unwrap();
        let mut q = standing_pose(&skeleton, &d, 0.0, 0.0, 0.0);
        assert!(head_upright(&skeleton, &skeleton.forward(&q)));
        let flex = skeleton.dof_index("neck_flex").unwrap();
        q[flex] = skeleton.dofs()[flex].clamp(20f64.to_radians());
        assert!(head_upright(&skeleton, &skeleton.forward(&q)), "a nod of 20° is upright");
        let lumbar = skeleton.dof_index("lumbar_flex").unwrap();
        q[lumbar] = skeleton.dofs()[lumbar].clamp(30f64.to_radians());
        assert!(!head_upright(&skeleton, &skeleton.forward(&q)), "a bow of 50° is not");
    }
}
