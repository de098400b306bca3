//! The crate's one error type.

use std::path::PathBuf;

/// Errors of the recorder.
#[derive(Debug, thiserror::Error)]
pub enum VizError {
    /// This build has no rerun (the feature `rerun` is off).
    #[error("{what}: voxtrack was built without the rerun feature (rebuild with `--features rerun`)")]
    NotBuilt {
        /// What was asked for.
        what: &'static str,
    },
    /// The `.rrd` file could not be created.
    #[error("creating rerun recording {}: {message}", path.display())]
    File {
        /// The file.
        path: PathBuf,
        /// rerun's message.
        message: String,
    },
    /// No viewer is listening and none could be spawned.
    #[error("no rerun viewer: {message}\n{hint}")]
    ViewerNotFound {
        /// rerun's message.
        message: String,
        /// How to install one.
        hint: &'static str,
    },
    /// Connecting to a viewer failed (bad address, or the viewer refused).
    #[error("connecting to the rerun viewer at {url}: {message}")]
    Connect {
        /// The address.
        url: String,
        /// rerun's message.
        message: String,
    },
    /// Logging an entity failed.
    #[error("logging {entity} (frame {frame:?}): {message}")]
    Log {
        /// Entity path.
        entity: String,
        /// Frame index (`None` for static data).
        frame: Option<usize>,
        /// rerun's message.
        message: String,
    },
    /// An image could not be encoded.
    #[error("encoding the image of camera {camera} (frame {frame}): {message}")]
    Encode {
        /// Camera index (rig order).
        camera: usize,
        /// Frame index.
        frame: usize,
        /// The encoder's message.
        message: String,
    },
    /// Flushing the recording failed.
    #[error("flushing the rerun recording: {message}")]
    Flush {
        /// rerun's message.
        message: String,
    },
}
