//! The tracker: masks → hull → body fit, frame after frame.

use nalgebra::{Point3, Vector3};
use std::time::Instant;
use voxtrack_body::{
    BodyDimensions, DistanceField, FitConfig, InitConfig, Skeleton, fit_levenberg_marquardt,
    fit_levenberg_marquardt_with_goals, fit_quality, fit_score, initialize,
};
use voxtrack_camera::CameraRig;
use voxtrack_core::{FrameSet, RgbImage};
use voxtrack_core::{JointPositions, Mask, Timestamp};
use voxtrack_features::{
    FeatureConfig, FeatureTracker, Features3d, Predicted3d, SkinModel, sample_pixels_in_disc,
};
use voxtrack_hull::{Occupancy, OctreeCarver, ViewPolicy, VoxelGrid, largest_component, surface_voxels};
use voxtrack_silhouette::{CleanupConfig, Mixture, MixtureConfig, SilhouetteError, SilhouetteExtractor};

/// Errors of the tracker.
#[derive(Debug, thiserror::Error)]
pub enum TrackerError {
    /// The silhouette stage refused its input.
    #[error("silhouettes: {0}")]
    Silhouette(#[from] SilhouetteError),
    /// The hull stage refused its input.
    #[error("hull: {0}")]
    Hull(#[from] voxtrack_hull::HullError),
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
    /// Predict the next pose (constant velocity) instead of starting from the last one.
    pub predict: bool,
    /// Track hands by skin colour and pull the model's hands to them (frames only).
    pub hands: bool,
    /// Weight of a hand measurement in the fit, relative to one voxel.
    pub hand_weight: f64,
    /// After an initialization from frames, turn the model round when the face's skin is
    /// behind its head.
    pub face_check: bool,
    /// Every this many frames, run the initialization again and keep its pose when it explains
    /// the voxels better than the tracked one (recovers from drift); `None`: never.
    pub reinit_every: Option<usize>,
    /// Background model options (Gaussian mixture with shadow detection).
    pub mixture: MixtureConfig,
    /// Silhouette clean-up options.
    pub cleanup: CleanupConfig,
}

/// Margin of the distance field around the person's voxels (metres): as far as a bone can
/// stray outside the hull and still be pulled back.
const DISTANCE_FIELD_MARGIN_M: f64 = 0.3;

/// A fresh initialization replaces the tracked pose when its score is below this fraction of
/// the tracked pose's.
const REINIT_MARGIN: f64 = 0.8;

/// Default weight of a hand measurement (relative to one voxel residual).
pub const DEFAULT_HAND_WEIGHT: f64 = 150.0;
/// The centroid of a hand's visible skin lies this far beyond the wrist along the forearm
/// (measured on three skeletons by voxtrack-features' accuracy example).
pub const HAND_SKIN_BEYOND_WRIST_M: f64 = 0.036;
/// Radius of the head, in metres, used to sample skin colour around its projection.
const SKIN_SAMPLE_RADIUS_M: f64 = 0.08;

/// The face's skin must lie at least this far behind the head centre to turn the model round.
const FACE_BEHIND_MARGIN_M: f64 = 0.01;

/// Default period of the re-initialization race (frames).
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
            reinit_every: Some(DEFAULT_REINIT_EVERY),
            // Measured on 5 clips with background subtraction: 105.3 mm without, 108.2 mm with
            // (the predicted hands come from a model that has already drifted, so blobs are
            // assigned wrongly); off until the filter's prediction feeds them.
            hands: false,
            hand_weight: DEFAULT_HAND_WEIGHT,
            face_check: true,
            // A person who keeps still would be absorbed into the background after
            // `absorb_frames`; the tracker keeps the largest component anyway, so a newly
            // static object elsewhere does no harm. Measured on the demo: see the note.
            mixture: MixtureConfig { absorb_frames: 0, ..MixtureConfig::default() },
            cleanup: CleanupConfig::default(),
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
}

impl StageTimings {
    /// Sum of the stages.
    pub fn total_ms(&self) -> f64 {
        self.silhouette_ms + self.hull_ms + self.fit_ms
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
}

/// The tracker's model of the person once found.
#[derive(Debug, Clone)]
struct Subject {
    skeleton: Skeleton,
    q: Vec<f64>,
    previous_q: Option<Vec<f64>>,
}

impl From<voxtrack_body::Initialization> for Subject {
    fn from(init: voxtrack_body::Initialization) -> Self {
        Self { skeleton: init.skeleton, q: init.q, previous_q: None }
    }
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
    silhouettes: SilhouetteExtractor<Mixture>,
    masks: Vec<Mask>,
    features: FeatureTracker,
    skin_learned: bool,
    last_features: Option<Features3d>,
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
        let models = (0..rig.len()).map(|_| Mixture::new(config.mixture)).collect::<Result<Vec<_>, _>>()?;
        let silhouettes = SilhouetteExtractor::new(models, config.cleanup)?;
        let masks = rig.cameras.iter().map(|c| Mask::new(c.width as usize, c.height as usize)).collect();
        Ok(Self {
            features: FeatureTracker::new(rig.clone(), FeatureConfig::default()),
            skin_learned: false,
            last_features: None,
            silhouettes,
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
        self.subject.as_ref().map(|s| &s.skeleton)
    }

    /// The last carved hull (the person's component).
    pub fn hull(&self) -> &Occupancy {
        &self.component
    }

    /// Sets the model and its pose (for diagnostics: start the fit from a known pose).
    pub fn set_subject(&mut self, skeleton: Skeleton, q: Vec<f64>) {
        self.subject = Some(Subject { skeleton, q, previous_q: None });
    }

    /// The current pose, once initialized.
    pub fn pose(&self) -> Option<&[f64]> {
        self.subject.as_ref().map(|s| s.q.as_slice())
    }

    /// Forgets the person (the next step re-initializes).
    pub fn reset(&mut self) {
        self.subject = None;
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
        let mut masks = std::mem::take(&mut self.masks);
        let result = self.silhouettes.process(frames, &mut masks);
        let silhouette_ms = started.elapsed().as_secs_f64() * 1e3;
        let state = result.map_err(TrackerError::from).and_then(|()| {
            if self.config.hands {
                self.measure_hands(frames, &masks);
            }
            self.step_masks(frames.index, frames.timestamp, &masks)
        });
        let mut state = state?;
        if state.initialized && self.config.face_check {
            self.check_front(frames, &masks, &mut state);
        }
        self.masks = masks;
        state.timings.silhouette_ms = silhouette_ms;
        Ok(state)
    }

    /// Resolves the front/back ambiguity of a fresh initialization (capsules look the same
    /// from both sides): the face's skin lies in front of the head centre, so when the skin
    /// found around the head lies behind it, the model is turned by half a turn and refitted.
    fn check_front(&mut self, frames: &FrameSet, masks: &[Mask], state: &mut TrackState) {
        let Some(subject) = self.subject.as_mut() else { return };
        let world = subject.skeleton.forward(&subject.q);
        let marker = subject.skeleton.markers()[voxtrack_core::CanonicalJoint::Head.index()];
        let head = subject.skeleton.marker_position(&world, &marker);
        let forward = world[marker.dof].rotation * Vector3::x();
        let predicted = Predicted3d { head: Some(head), left_hand: None, right_hand: None };
        let Ok(found) = self.features.process(frames, masks, Some(&predicted)) else { return };
        let Some(face) = found.head else { return };
        if (face.position - head).dot(&forward) >= -FACE_BEHIND_MARGIN_M {
            return;
        }
        subject.q[3] += std::f64::consts::PI;
        fit_levenberg_marquardt(
            &subject.skeleton,
            &mut subject.q,
            &self.points,
            Some(&self.field),
            &self.config.fit,
        );
        subject.previous_q = None;
        state.joints = Some(subject.skeleton.canonical_positions(&subject.skeleton.forward(&subject.q)));
        state.pose = Some(subject.q.clone());
    }

    /// The hands' skin points on the model: the wrist markers moved along the forearm.
    fn hand_markers(skeleton: &Skeleton) -> [voxtrack_body::Marker; 2] {
        let markers = skeleton.markers();
        [voxtrack_core::CanonicalJoint::LWrist, voxtrack_core::CanonicalJoint::RWrist].map(|j| {
            let m = markers[j.index()];
            // The forearm runs along −z of the wrist frame in the human model.
            voxtrack_body::Marker {
                dof: m.dof,
                local: m.local + Vector3::new(0.0, 0.0, -HAND_SKIN_BEYOND_WRIST_M),
            }
        })
    }

    /// Finds the hands by skin colour, predicted from the current model (nothing before the
    /// first initialization; the skin model is learnt around the model's head once).
    fn measure_hands(&mut self, frames: &FrameSet, masks: &[Mask]) {
        self.last_features = None;
        let Some(subject) = &self.subject else { return };
        let world = subject.skeleton.forward(&subject.q);
        let [left, right] = Self::hand_markers(&subject.skeleton);
        let head = subject.skeleton.marker_position(
            &world,
            &subject.skeleton.markers()[voxtrack_core::CanonicalJoint::Head.index()],
        );
        if !self.skin_learned {
            let mut samples = Vec::new();
            for ((camera, image), mask) in self.features.rig().cameras.iter().zip(&frames.images).zip(masks) {
                let Some(centre) = camera.project(&head) else { continue };
                let depth = (camera.camera_from_world * head).z.max(0.1);
                let radius_px = camera.intrinsics.fx_px * SKIN_SAMPLE_RADIUS_M / depth;
                sample_pixels_in_disc(image, mask, centre, radius_px, 1, &mut samples);
            }
            if let Ok(model) = SkinModel::learn(&samples) {
                self.features.set_skin_model(model);
            }
            self.skin_learned = true;
        }
        let predicted = Predicted3d {
            head: Some(head),
            left_hand: Some(subject.skeleton.marker_position(&world, &left)),
            right_hand: Some(subject.skeleton.marker_position(&world, &right)),
        };
        let result = self.features.process(frames, masks, Some(&predicted));
        self.last_features = result.ok();
    }

    /// The hands and head found by skin colour in the last [`Tracker::step`].
    pub fn features(&self) -> Option<&Features3d> {
        self.last_features.as_ref()
    }

    /// Runs hull and fit on given silhouettes (one per camera, rig order).
    pub fn step_masks(
        &mut self,
        index: usize,
        timestamp: Timestamp,
        masks: &[Mask],
    ) -> Result<TrackState, TrackerError> {
        let mut timings = StageTimings::default();
        let started = Instant::now();
        self.carver.carve(masks, &mut self.occupancy)?;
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
        };
        if voxels < self.config.init.min_points {
            self.subject = None;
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
            && self.config.reinit_every.is_some_and(|n| n > 0 && index.is_multiple_of(n));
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
                    fit_levenberg_marquardt(
                        &subject.skeleton,
                        &mut tracked,
                        &self.all_points,
                        Some(&self.field),
                        &self.config.fit,
                    );
                    let tracked_score = fit_score(
                        &subject.skeleton,
                        &tracked,
                        &self.all_points,
                        Some(&self.field),
                        &self.config.fit,
                    );
                    if init.score < tracked_score * REINIT_MARGIN {
                        *subject = init.into();
                        initialized = true;
                    }
                }
                (None, found) => {
                    self.subject = found.map(Subject::from);
                    initialized = self.subject.is_some();
                }
                (Some(_), None) => {}
            }
        }
        let Some(subject) = self.subject.as_mut() else {
            timings.fit_ms = started.elapsed().as_secs_f64() * 1e3;
            return Ok(lost_state(timings));
        };
        if !initialized {
            let last = subject.q.clone();
            if self.config.predict
                && let Some(previous) = &subject.previous_q
            {
                for ((q, last), previous) in subject.q.iter_mut().zip(&last).zip(previous) {
                    *q = last + (last - previous);
                }
                subject.skeleton.clamp(&mut subject.q);
            }
            let mut goals = Vec::new();
            if let Some(features) = &self.last_features {
                let [left, right] = Self::hand_markers(&subject.skeleton);
                for (marker, found) in [(left, features.left_hand), (right, features.right_hand)] {
                    if let Some(found) = found {
                        goals.push(voxtrack_body::Goal {
                            marker,
                            target: found.position,
                            weight: self.config.hand_weight,
                        });
                    }
                }
            }
            fit_levenberg_marquardt_with_goals(
                &subject.skeleton,
                &mut subject.q,
                &self.points,
                Some(&self.field),
                &goals,
                &self.config.fit,
            );
            subject.previous_q = Some(last);
        }
        let quality =
            fit_quality(&subject.skeleton, &subject.q, &self.points, self.config.fit.outlier_distance_m);
        let lost = quality.inlier_fraction < self.config.min_inlier_fraction
            || quality.mean_distance_m > self.config.max_mean_distance_m;
        let joints = subject.skeleton.canonical_positions(&subject.skeleton.forward(&subject.q));
        let pose = subject.q.clone();
        if lost {
            self.subject = None;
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
        })
    }
}

/// Average proportions for a height, re-exported for callers that build models by hand.
pub fn dimensions_for_height(height_m: f64) -> BodyDimensions {
    BodyDimensions::from_height(height_m)
}
