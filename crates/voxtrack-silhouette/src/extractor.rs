//! All cameras of a frame set in parallel: one background model and one cleaner per camera.

use crate::SilhouetteError;
use crate::cleanup::{Cleaner, CleanupConfig};
use crate::model::BackgroundModel;
use rayon::prelude::*;
use voxtrack_core::{FrameSet, Mask, RgbImage};

/// One camera's model and clean-up buffers.
#[derive(Debug, Clone)]
struct CameraStage<M> {
    model: M,
    cleaner: Cleaner,
}

/// Silhouettes for every camera of a rig: `process(&frame_set, &mut masks)`.
///
/// Cameras run in parallel (rayon), each single-threaded. After the first frame (which
/// sizes the scratch buffers) a call allocates nothing of its own.
#[derive(Debug, Clone)]
pub struct SilhouetteExtractor<M> {
    cameras: Vec<CameraStage<M>>,
}

impl<M: BackgroundModel> SilhouetteExtractor<M> {
    /// An extractor with one model per camera, in rig order.
    pub fn new(models: Vec<M>, cleanup: CleanupConfig) -> Result<Self, SilhouetteError> {
        let cameras = models
            .into_iter()
            .map(|model| Ok(CameraStage { model, cleaner: Cleaner::new(cleanup)? }))
            .collect::<Result<_, SilhouetteError>>()?;
        Ok(Self { cameras })
    }

    /// Number of cameras.
    pub fn camera_count(&self) -> usize {
        self.cameras.len()
    }

    /// The model of camera `camera`.
    pub fn model(&self, camera: usize) -> Option<&M> {
        self.cameras.get(camera).map(|c| &c.model)
    }

    /// Learns one background plate per camera (`plates[i]` for camera `i`).
    pub fn learn_plates(&mut self, plates: &[RgbImage]) -> Result<(), SilhouetteError> {
        if plates.len() != self.cameras.len() {
            return Err(SilhouetteError::CameraCount {
                what: "plates",
                expected: self.cameras.len(),
                actual: plates.len(),
            });
        }
        self.cameras.par_iter_mut().zip(plates.par_iter()).enumerate().try_for_each(
            |(camera, (stage, plate))| {
                stage.model.learn(plate).map_err(|e| SilhouetteError::Camera {
                    camera,
                    frame: 0,
                    source: Box::new(e),
                })
            },
        )
    }

    /// Empty masks of the right sizes for `frames` (allocate once, reuse every frame).
    pub fn allocate_masks(frames: &FrameSet) -> Vec<Mask> {
        frames.images.iter().map(|im| Mask::new(im.width(), im.height())).collect()
    }

    /// Extracts and cleans one silhouette per camera into `masks` (pre-allocated, one per
    /// camera, each of its image's size).
    pub fn process(&mut self, frames: &FrameSet, masks: &mut [Mask]) -> Result<(), SilhouetteError> {
        let expected = self.cameras.len();
        if frames.images.len() != expected {
            return Err(SilhouetteError::CameraCount {
                what: "images",
                expected,
                actual: frames.images.len(),
            });
        }
        if masks.len() != expected {
            return Err(SilhouetteError::CameraCount { what: "masks", expected, actual: masks.len() });
        }
        let frame = frames.index;
        self.cameras
            .par_iter_mut()
            .zip(frames.images.par_iter())
            .zip(masks.par_iter_mut())
            .enumerate()
            .try_for_each(|(camera, ((stage, image), mask))| {
                stage.model.apply(image, mask).map_err(|e| SilhouetteError::Camera {
                    camera,
                    frame,
                    source: Box::new(e),
                })?;
                stage.cleaner.clean(mask);
                Ok(())
            })
    }

    /// Resets every camera's model (after a size change, for instance).
    pub fn reset(&mut self) {
        for stage in &mut self.cameras {
            stage.model.reset();
        }
    }
}
