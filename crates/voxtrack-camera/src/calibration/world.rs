//! Re-expressing a rig in a z-up world.

use nalgebra::{Isometry3, Matrix3, Rotation3, UnitQuaternion};

use crate::camera::CameraRig;

/// Which axis of a file's world points up.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum UpAxis {
    /// +x up.
    PosX,
    /// −x up.
    NegX,
    /// +y up (OpenSim, Pose2Sim's TRC files, many graphics tools).
    PosY,
    /// −y up.
    NegY,
    /// +z up (voxtrack's own convention: nothing to do).
    PosZ,
    /// −z up (the utrecht-4cam checkerboard world).
    NegZ,
}

impl std::str::FromStr for UpAxis {
    type Err = String;

    /// Parses `"x"`, `"+x"`, `"-x"`, ... `"-z"` (case-insensitive).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "x" | "+x" => Ok(Self::PosX),
            "-x" => Ok(Self::NegX),
            "y" | "+y" => Ok(Self::PosY),
            "-y" => Ok(Self::NegY),
            "z" | "+z" => Ok(Self::PosZ),
            "-z" => Ok(Self::NegZ),
            other => Err(format!("up axis must be one of x, -x, y, -y, z, -z; got {other:?}")),
        }
    }
}

/// The proper rotation taking a world whose up is `up` to a z-up world (a quarter or half turn
/// about x or y; the origin stays).
///
/// | up | new (x, y, z) from old |
/// |---|---|
/// | +x | (−z, y, x) |
/// | −x | (z, y, −x) |
/// | +y | (x, −z, y) |
/// | −y | (x, z, −y) |
/// | +z | (x, y, z) |
/// | −z | (x, −y, −z) |
pub fn world_new_from_world_old(up: UpAxis) -> Isometry3<f64> {
    #[rustfmt::skip]
    let m = match up {
        UpAxis::PosX => Matrix3::new(0.0, 0.0, -1.0,  0.0, 1.0, 0.0,  1.0, 0.0, 0.0),
        UpAxis::NegX => Matrix3::new(0.0, 0.0, 1.0,  0.0, 1.0, 0.0,  -1.0, 0.0, 0.0),
        UpAxis::PosY => Matrix3::new(1.0, 0.0, 0.0,  0.0, 0.0, -1.0,  0.0, 1.0, 0.0),
        UpAxis::NegY => Matrix3::new(1.0, 0.0, 0.0,  0.0, 0.0, 1.0,  0.0, -1.0, 0.0),
        UpAxis::PosZ => Matrix3::identity(),
        UpAxis::NegZ => Matrix3::new(1.0, 0.0, 0.0,  0.0, -1.0, 0.0,  0.0, 0.0, -1.0),
    };
    let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m));
    Isometry3::from_parts(nalgebra::Translation3::identity(), rotation)
}

/// The same rig with its world turned so that `up` becomes +z (camera images unchanged):
/// `camera_from_new = camera_from_old · old_from_new`.
pub fn convert_world_up(rig: &CameraRig, up: UpAxis) -> CameraRig {
    let old_from_new = world_new_from_world_old(up).inverse();
    let mut rig = rig.clone();
    for camera in &mut rig.cameras {
        camera.camera_from_world *= old_from_new;
    }
    rig
}
