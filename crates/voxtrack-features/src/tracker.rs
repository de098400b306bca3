//! The per-frame pipeline: skin cells → blobs → identities per view → robust triangulation.

use nalgebra::{Point2, Point3};
use rayon::prelude::*;
use voxtrack_camera::{CameraRig, Observation};
use voxtrack_core::{CameraId, FrameSet, Mask};

use crate::FeaturesError;
use crate::blobs::{Blob, BlobScratch, SkinGrid, extract_blobs};
use crate::skin::SkinModel;
use crate::triangulate::{Feature3d, TriangulationConfig, triangulate_robust};

/// The tracked features, in the order of the `[_; 3]` arrays of this crate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FeatureKind {
    /// The head (face and neck skin).
    Head,
    /// The left hand.
    LeftHand,
    /// The right hand.
    RightHand,
}

impl FeatureKind {
    /// All features, in index order.
    pub const ALL: [FeatureKind; 3] = [Self::Head, Self::LeftHand, Self::RightHand];

    /// Index into `[_; 3]` arrays.
    pub fn index(self) -> usize {
        self as usize
    }
}

/// Where the head feature (the centroid of the head's visible skin: face and neck) sits on
/// the synthetic avatar (MakeHuman, long sleeves, hair on crown and back), relative to the
/// head joint (midpoint of the head bone), in the head frame (forward, left, up; up = neck →
/// head), metres. Measured by `examples/accuracy.rs` on the demo choreography (mean offset);
/// a measurement model h(pose) should predict this point, not the head joint. It does not
/// transfer between skeletons, whose head joints sit differently in the head: on CMU 131_01
/// the mean offset is (+36, +22, +27) mm, on Bandai Namco dataset-2 (−1, −3, +39) mm; a
/// filter should estimate it at initialization. (The hand offset transfers: 36 ± 6 mm on all
/// three.)
pub const HEAD_SKIN_OFFSET_M: [f64; 3] = [0.037, 0.0, -0.085];
/// Where the hand feature (centroid of the visible hand skin) sits beyond the wrist along
/// elbow → wrist on the synthetic avatar, metres (measured like [`HEAD_SKIN_OFFSET_M`]).
pub const HAND_SKIN_OFFSET_ALONG_FOREARM_M: f64 = 0.036;

/// Predicted 3D positions (from the body model or the previous frame), world metres.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Predicted3d {
    /// Head centre.
    pub head: Option<Point3<f64>>,
    /// Left hand centre.
    pub left_hand: Option<Point3<f64>>,
    /// Right hand centre.
    pub right_hand: Option<Point3<f64>>,
}

impl Predicted3d {
    /// As an array in [`FeatureKind`] order.
    pub fn as_array(&self) -> [Option<Point3<f64>>; 3] {
        [self.head, self.left_hand, self.right_hand]
    }
}

/// The 3D features of one frame set.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Features3d {
    /// Head.
    pub head: Option<Feature3d>,
    /// Left hand.
    pub left_hand: Option<Feature3d>,
    /// Right hand.
    pub right_hand: Option<Feature3d>,
}

impl Features3d {
    /// As an array in [`FeatureKind`] order.
    pub fn as_array(&self) -> [Option<Feature3d>; 3] {
        [self.head, self.left_hand, self.right_hand]
    }

    /// These features as predictions for the next frame (positions only).
    pub fn as_predicted(&self) -> Predicted3d {
        Predicted3d {
            head: self.head.map(|f| f.position),
            left_hand: self.left_hand.map(|f| f.position),
            right_hand: self.right_hand.map(|f| f.position),
        }
    }
}

/// Tuning of [`FeatureTracker`], with documented defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeatureConfig {
    /// Pixels between classified pixels, both axes (2: a quarter of the pixels).
    pub step_px: usize,
    /// Blobs with fewer grid cells are dropped (noise, mask-edge fringes).
    pub min_blob_cells: usize,
    /// A blob is assigned to a predicted feature only within this distance, pixels.
    pub gate_px: f64,
    /// Without a head prediction, only blobs with at least this fraction of the largest
    /// blob's cells can be the head (the topmost of them is taken).
    pub head_min_fraction: f64,
    /// Robust triangulation thresholds.
    pub triangulation: TriangulationConfig,
    /// Recovery of a lost feature (see [`FeatureTracker::process`]): the recovered point must
    /// be within this distance of the feature's 3D prediction, metres.
    pub recovery_gate_m: f64,
    /// Recovery needs this many consistent views (2-view points from wrong blob pairs are
    /// too often consistent by chance).
    pub recovery_min_views: usize,
}

impl Default for FeatureConfig {
    fn default() -> Self {
        Self {
            step_px: 2,
            min_blob_cells: 6,
            gate_px: 60.0,
            head_min_fraction: 0.3,
            triangulation: TriangulationConfig::default(),
            recovery_gate_m: 0.6,
            recovery_min_views: 3,
        }
    }
}

/// One view's intermediate results (for inspection and drawing).
#[derive(Debug, Clone, Default)]
pub struct ViewFeatures {
    /// Skin cells of the last frame.
    pub grid: SkinGrid,
    /// Its blobs, sorted by size.
    pub blobs: Vec<Blob>,
    /// Index into `blobs` assigned to each feature ([`FeatureKind`] order).
    pub assigned: [Option<usize>; 3],
    /// The predictions projected into this view.
    pub predicted_px: [Option<Point2<f64>>; 3],
    scratch: BlobScratch,
    candidates: Vec<(f64, usize, usize)>,
}

/// Skin-colour head and hand features over time (thesis §2.1).
#[derive(Debug, Clone)]
pub struct FeatureTracker {
    rig: CameraRig,
    config: FeatureConfig,
    skin: SkinModel,
    views: Vec<ViewFeatures>,
    observations: Vec<Observation>,
}

/// Assigns blobs to features in one view: greedy nearest (predicted position, blob centroid)
/// pairs within `gate_px`, each blob and feature used once; then, when the head has no
/// prediction, the topmost large unassigned blob is the head. Hands without a prediction stay
/// unassigned (left and right cannot be told apart in one view).
pub fn assign_blobs(
    blobs: &[Blob],
    predicted_px: &[Option<Point2<f64>>; 3],
    config: &FeatureConfig,
    candidates: &mut Vec<(f64, usize, usize)>,
) -> [Option<usize>; 3] {
    let mut assigned = [None; 3];
    let mut used = [false; 64];
    candidates.clear();
    for (f, p) in predicted_px.iter().enumerate() {
        let Some(p) = p else { continue };
        for (b, blob) in blobs.iter().enumerate().take(used.len()) {
            let d = (blob.centroid_px - p).norm();
            if d <= config.gate_px {
                candidates.push((d, f, b));
            }
        }
    }
    candidates.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    for &(_, f, b) in candidates.iter() {
        if assigned[f].is_none() && !used[b] {
            assigned[f] = Some(b);
            used[b] = true;
        }
    }
    let head = FeatureKind::Head.index();
    if predicted_px[head].is_none()
        && let Some(largest) = blobs.first()
    {
        let min_cells = config.head_min_fraction * largest.cells as f64;
        assigned[head] = blobs
            .iter()
            .enumerate()
            .take(used.len())
            .filter(|(b, blob)| !used[*b] && blob.cells as f64 >= min_cells)
            .min_by(|a, b| a.1.centroid_px.y.total_cmp(&b.1.centroid_px.y))
            .map(|(b, _)| b);
    }
    assigned
}

impl FeatureTracker {
    /// A tracker for `rig` using the generic skin prior until [`FeatureTracker::set_skin_model`].
    pub fn new(rig: CameraRig, config: FeatureConfig) -> Self {
        let views = vec![ViewFeatures::default(); rig.len()];
        Self { rig, config, skin: SkinModel::generic(), views, observations: Vec::new() }
    }

    /// Replaces the skin model (e.g. one from [`SkinModel::learn`]).
    pub fn set_skin_model(&mut self, skin: SkinModel) {
        self.skin = skin;
    }

    /// The skin model in use.
    pub fn skin_model(&self) -> &SkinModel {
        &self.skin
    }

    /// The configuration.
    pub fn config(&self) -> &FeatureConfig {
        &self.config
    }

    /// The rig.
    pub fn rig(&self) -> &CameraRig {
        &self.rig
    }

    /// Per-view results of the last [`FeatureTracker::process`].
    pub fn views(&self) -> &[ViewFeatures] {
        &self.views
    }

    /// Whether blob `b` of view `c` is taken by a feature.
    fn taken(&self, c: usize, b: usize) -> bool {
        self.views[c].assigned.contains(&Some(b))
    }

    /// The 3D recovery of a lost feature `f` near `predicted` (see [`FeatureTracker::process`]);
    /// marks the blobs it uses as assigned to `f`. Only runs when a feature is lost, so its
    /// small allocations do not touch the steady-state loop.
    fn recover(&mut self, f: usize, predicted: &Point3<f64>) -> Option<Feature3d> {
        let config = self.config;
        let n = self.views.len();
        // (views, distance to the prediction m, (camera, blob) pairs used, feature) so far.
        type Candidate = (usize, f64, Vec<(usize, usize)>, Feature3d);
        let mut best: Option<Candidate> = None;
        let mut used: Vec<(usize, usize)> = Vec::new();
        let mut observations: Vec<Observation> = Vec::new();
        for c1 in 0..n {
            for c2 in c1 + 1..n {
                for b1 in 0..self.views[c1].blobs.len() {
                    for b2 in 0..self.views[c2].blobs.len() {
                        if self.taken(c1, b1) || self.taken(c2, b2) {
                            continue;
                        }
                        observations.clear();
                        observations
                            .push(Observation::new(CameraId(c1), self.views[c1].blobs[b1].centroid_px));
                        observations
                            .push(Observation::new(CameraId(c2), self.views[c2].blobs[b2].centroid_px));
                        let Some(pair) = triangulate_robust(&self.rig, &observations, &config.triangulation)
                        else {
                            continue;
                        };
                        if (pair.position - predicted).norm() > config.recovery_gate_m {
                            continue;
                        }
                        used.clear();
                        used.extend([(c1, b1), (c2, b2)]);
                        for c3 in (0..n).filter(|&c| c != c1 && c != c2) {
                            let Some(px) = self.rig.cameras[c3].project_checked(&pair.position) else {
                                continue;
                            };
                            let nearest = (0..self.views[c3].blobs.len())
                                .filter(|&b| !self.taken(c3, b))
                                .map(|b| (b, (self.views[c3].blobs[b].centroid_px - px).norm()))
                                .filter(|(_, d)| *d <= config.triangulation.max_reprojection_px)
                                .min_by(|a, b| a.1.total_cmp(&b.1));
                            if let Some((b, _)) = nearest {
                                observations.push(Observation::new(
                                    CameraId(c3),
                                    self.views[c3].blobs[b].centroid_px,
                                ));
                                used.push((c3, b));
                            }
                        }
                        if used.len() < config.recovery_min_views.max(2) {
                            continue;
                        }
                        let Some(all) = triangulate_robust(&self.rig, &observations, &config.triangulation)
                        else {
                            continue;
                        };
                        let distance = (all.position - predicted).norm();
                        if all.views < config.recovery_min_views.max(2) || distance > config.recovery_gate_m {
                            continue;
                        }
                        let better = best
                            .as_ref()
                            .is_none_or(|(v, d, _, _)| all.views > *v || (all.views == *v && distance < *d));
                        if better {
                            let kept =
                                used.iter().copied().filter(|(c, _)| all.view_bits >> c & 1 == 1).collect();
                            best = Some((all.views, distance, kept, all));
                        }
                    }
                }
            }
        }
        let (_, _, kept, feature) = best?;
        for (c, b) in kept {
            self.views[c].assigned[f] = Some(b);
        }
        Some(feature)
    }

    /// Finds head and hands in one frame set. `masks` are the foreground masks (one per
    /// camera; only pixels inside are considered); `predicted` positions pick blob identities
    /// (see [`assign_blobs`]). A feature with a prediction that finds no two consistent views
    /// that way (e.g. its 2D prediction went stale while it was lost) is recovered in 3D from
    /// the blobs no feature took: the point seen consistently by the most views (at least
    /// [`FeatureConfig::recovery_min_views`]) within [`FeatureConfig::recovery_gate_m`] of
    /// the prediction, nearest first.
    pub fn process(
        &mut self,
        frames: &FrameSet,
        masks: &[Mask],
        predicted: Option<&Predicted3d>,
    ) -> Result<Features3d, FeaturesError> {
        let cameras = self.rig.len();
        if frames.images.len() != cameras {
            return Err(FeaturesError::ViewCount { what: "images", given: frames.images.len(), cameras });
        }
        if masks.len() != cameras {
            return Err(FeaturesError::ViewCount { what: "masks", given: masks.len(), cameras });
        }
        for (c, camera) in self.rig.cameras.iter().enumerate() {
            let (ew, eh) = (camera.width as usize, camera.height as usize);
            for (what, w, h) in [
                ("image", frames.images[c].width(), frames.images[c].height()),
                ("mask", masks[c].width(), masks[c].height()),
            ] {
                if (w, h) != (ew, eh) {
                    return Err(FeaturesError::ViewSize {
                        camera: c,
                        what,
                        width: w,
                        height: h,
                        expected_width: ew,
                        expected_height: eh,
                    });
                }
            }
        }
        let predicted = predicted.map(Predicted3d::as_array).unwrap_or([None; 3]);
        let (skin, config, rig) = (&self.skin, &self.config, &self.rig);
        self.views.par_iter_mut().enumerate().for_each(|(c, view)| {
            let camera = &rig.cameras[c];
            view.grid.classify(&frames.images[c], &masks[c], skin, config.step_px);
            extract_blobs(&view.grid, config.min_blob_cells, &mut view.scratch, &mut view.blobs);
            for (f, p) in predicted.iter().enumerate() {
                view.predicted_px[f] = p.and_then(|p| camera.project_checked(&p));
            }
            view.assigned = assign_blobs(&view.blobs, &view.predicted_px, config, &mut view.candidates);
        });
        let mut out = [None; 3];
        for (f, slot) in out.iter_mut().enumerate() {
            self.observations.clear();
            for (c, view) in self.views.iter().enumerate() {
                if let Some(b) = view.assigned[f] {
                    self.observations.push(Observation::new(CameraId(c), view.blobs[b].centroid_px));
                }
            }
            *slot = triangulate_robust(&self.rig, &self.observations, &self.config.triangulation);
        }
        for (f, slot) in out.iter_mut().enumerate() {
            if slot.is_none()
                && let Some(p) = predicted[f]
            {
                *slot = self.recover(f, &p);
            }
        }
        Ok(Features3d { head: out[0], left_hand: out[1], right_hand: out[2] })
    }
}
