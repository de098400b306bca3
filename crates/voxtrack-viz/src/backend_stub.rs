//! The recorder without rerun: it cannot be constructed.

use crate::{FrameLog, RecorderOptions, VizError};
use std::path::Path;
use voxtrack::camera::CameraRig;

/// No value of this type exists: every constructor fails with [`VizError::NotBuilt`].
pub(crate) enum Backend {}

impl Backend {
    pub(crate) fn to_file(_path: &Path, _options: RecorderOptions) -> Result<Self, VizError> {
        Err(VizError::NotBuilt { what: "recording to an .rrd file" })
    }

    pub(crate) fn viewer(_options: RecorderOptions) -> Result<Self, VizError> {
        Err(VizError::NotBuilt { what: "streaming to a rerun viewer" })
    }

    pub(crate) fn connect(_url: &str, _options: RecorderOptions) -> Result<Self, VizError> {
        Err(VizError::NotBuilt { what: "connecting to a rerun viewer" })
    }

    pub(crate) fn log_rig(&mut self, _rig: &CameraRig) -> Result<(), VizError> {
        match *self {}
    }

    pub(crate) fn log_workspace(&mut self, _min_m: [f64; 3], _max_m: [f64; 3]) -> Result<(), VizError> {
        match *self {}
    }

    pub(crate) fn log_frame(&mut self, _frame: &FrameLog<'_>) -> Result<(), VizError> {
        match *self {}
    }

    pub(crate) fn options(&self) -> &RecorderOptions {
        match *self {}
    }

    pub(crate) fn flush(&mut self) -> Result<(), VizError> {
        match *self {}
    }
}
