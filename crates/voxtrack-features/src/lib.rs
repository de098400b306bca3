//! Skin-colour features: 3D positions of the head and both hands, measured independently of
//! the body fit (thesis §2.1, Pfinder, simplified).
//!
//! Pipeline per frame set ([`FeatureTracker::process`]):
//! 1. every `step`-th pixel inside the foreground mask is classified by a Gaussian
//!    [`SkinModel`] in normalized rg chromaticity (brightness-invariant), thresholded on the
//!    squared Mahalanobis distance ([`SkinGrid::classify`]);
//! 2. 8-connected components of skin cells become [`Blob`]s (centroid, cell count, 2×2
//!    covariance; small ones dropped) ([`extract_blobs`]);
//! 3. per view, blobs get identities {head, left hand, right hand} by greedy nearest assignment
//!    to the projected predictions within a gate ([`assign_blobs`]);
//! 4. per feature, the per-view centroids are triangulated robustly over all view subsets
//!    ([`triangulate_robust`]) → [`Feature3d`] (position, covariance, views used).
//!
//! The skin model starts as the documented generic prior ([`SkinModel::generic`]) and should
//! be learned ([`SkinModel::learn`]) from pixels the caller picks, e.g. with
//! [`sample_pixels_in_disc`] around where the initialized body model's head projects.
//!
//! # Conventions
//! - World: metres, z up (as `voxtrack-camera`); pixels: origin top-left, pixel centres at
//!   integer coordinates; grid cell (i, j) is pixel (i·step, j·step).
//! - Feature arrays `[_; 3]` are in [`FeatureKind`] order: head, left hand, right hand.
//! - Geometry `f64`; chromaticity r = R/(R+G+B), g = G/(R+G+B).
//! - A frame loop allocates nothing after the first frame (buffers are kept per view).

mod blobs;
mod error;
mod skin;
mod tracker;
mod triangulate;

pub use blobs::{Blob, BlobScratch, SkinGrid, extract_blobs, extract_blobs_reference};
pub use error::FeaturesError;
pub use skin::{
    DEFAULT_THRESHOLD_MAHALANOBIS2, GENERIC_MEAN_RG, GENERIC_SIGMA_RG, MIN_BRIGHTNESS_SUM, MIN_CHROMA_SIGMA,
    MIN_LEARN_SAMPLES, PRIOR_GATE_MAHALANOBIS2, SkinModel, chromaticity_from_rgb, sample_pixels_in_disc,
};
pub use tracker::{
    FeatureConfig, FeatureKind, FeatureTracker, Features3d, HAND_SKIN_OFFSET_ALONG_FOREARM_M,
    HEAD_SKIN_OFFSET_M, Predicted3d, ViewFeatures, assign_blobs,
};
pub use triangulate::{Feature3d, MAX_EXHAUSTIVE_VIEWS, TriangulationConfig, triangulate_robust};
