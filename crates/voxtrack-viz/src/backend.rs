//! The recorder with rerun (feature `rerun`).

use crate::convert::{
    bone_segments, image_from_camera_columns, mask_to_classes, pixel_to_rerun, point_f32,
    world_from_camera_parts,
};
use crate::{
    FRAME_TIMELINE, FrameLog, RecorderOptions, TIME_TIMELINE, VIEWER_INSTALL_HINT, VizError, VoxelStyle,
};
use rerun::{EntityPath, EntityPathPart, RecordingStream, RecordingStreamBuilder, RecordingStreamError};
use std::path::Path;
use voxtrack::camera::{Camera, CameraRig};
use voxtrack::core::{CanonicalJoint, JointPositions, RgbImage};

/// Colour of the fitted skeleton (the overlays' tracked colour).
const FIT_RGB: [u8; 3] = voxtrack::overlay::TRACKED_RGB;
/// Colour of the predicted skeleton.
const PREDICTED_RGB: [u8; 3] = [250, 200, 40];
/// Colour of the voxels.
const VOXEL_RGB: [u8; 3] = [90, 160, 255];
/// Colour of the head/hand blobs.
const BLOB_RGB: [u8; 3] = [40, 230, 60];
/// Colour (RGBA) of the person class in the masks.
const MASK_PERSON_RGBA: [u8; 4] = [255, 60, 230, 255];
/// Opacity of the masks drawn over the images.
const MASK_OPACITY: f32 = 0.45;
/// Radius of a voxel point as a fraction of the voxel edge: small enough to see the skeleton
/// through the hull's surface.
const VOXEL_POINT_RADIUS_FRACTION: f32 = 0.3;
/// Radius of a joint (metres).
const JOINT_RADIUS_M: f32 = 0.025;
/// Radius of a bone line (metres).
const BONE_RADIUS_M: f32 = 0.012;
/// Radius of a 3D blob (metres).
const BLOB_RADIUS_M: f32 = 0.04;
/// Radius of a 2D blob (pixels).
const BLOB_RADIUS_PX: f32 = 6.0;
/// Distance of the drawn image plane from the camera centre (metres): the frustum's depth.
const FRUSTUM_DEPTH_M: f32 = 0.4;
/// Class id of the person in the masks.
const PERSON_CLASS: u16 = 1;

/// The recording and what it needs to remember between frames.
pub(crate) struct Backend {
    stream: RecordingStream,
    options: RecorderOptions,
    cameras: Vec<Camera>,
    last_label: Option<String>,
    classes: Vec<u8>,
}

/// `world/cameras/<name>` with the name as one path part (any characters).
fn camera_path(name: &str) -> EntityPath {
    EntityPath::new(vec![
        EntityPathPart::new("world"),
        EntityPathPart::new("cameras"),
        EntityPathPart::new(name),
    ])
}

/// `parent/child` of an entity path.
fn child(parent: &EntityPath, name: &str) -> EntityPath {
    parent.join(&EntityPath::new(vec![EntityPathPart::new(name)]))
}

fn log_error(
    entity: &EntityPath,
    frame: Option<usize>,
) -> impl FnOnce(RecordingStreamError) -> VizError + '_ {
    move |e| VizError::Log { entity: entity.to_string(), frame, message: e.to_string() }
}

impl Backend {
    fn new(stream: RecordingStream, options: RecorderOptions) -> Result<Self, VizError> {
        let mut backend =
            Self { stream, options, cameras: Vec::new(), last_label: None, classes: Vec::new() };
        backend.log_static_setup()?;
        Ok(backend)
    }

    pub(crate) fn to_file(path: &Path, options: RecorderOptions) -> Result<Self, VizError> {
        let stream =
            RecordingStreamBuilder::new(rerun::ApplicationId::new_or_unknown(options.application_id.clone()))
                .save(path)
                .map_err(|e| VizError::File { path: path.to_path_buf(), message: e.to_string() })?;
        Self::new(stream, options)
    }

    pub(crate) fn viewer(options: RecorderOptions) -> Result<Self, VizError> {
        let stream =
            RecordingStreamBuilder::new(rerun::ApplicationId::new_or_unknown(options.application_id.clone()))
                .spawn()
                .map_err(|e| match e {
                    RecordingStreamError::SpawnViewer(inner) => {
                        VizError::ViewerNotFound { message: inner.to_string(), hint: VIEWER_INSTALL_HINT }
                    }
                    other => VizError::Connect {
                        url: rerun::DEFAULT_CONNECT_URL.to_owned(),
                        message: other.to_string(),
                    },
                })?;
        Self::new(stream, options)
    }

    pub(crate) fn connect(url: &str, options: RecorderOptions) -> Result<Self, VizError> {
        let stream =
            RecordingStreamBuilder::new(rerun::ApplicationId::new_or_unknown(options.application_id.clone()))
                .connect_grpc_opts(url)
                .map_err(|e| VizError::Connect { url: url.to_owned(), message: e.to_string() })?;
        Self::new(stream, options)
    }

    pub(crate) fn options(&self) -> &RecorderOptions {
        &self.options
    }

    pub(crate) fn flush(&mut self) -> Result<(), VizError> {
        self.stream.flush_blocking().map_err(|e| VizError::Flush { message: e.to_string() })
    }

    /// World axes (z up) and the mask classes.
    fn log_static_setup(&mut self) -> Result<(), VizError> {
        let world = EntityPath::from("world");
        self.stream
            .log_static(world.clone(), &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())
            .map_err(log_error(&world, None))?;
        let [r, g, b, a] = MASK_PERSON_RGBA;
        self.stream
            .log_static(
                world.clone(),
                &rerun::AnnotationContext::new([
                    (0, "background", rerun::Rgba32::from_unmultiplied_rgba(0, 0, 0, 0)),
                    (PERSON_CLASS, "person", rerun::Rgba32::from_unmultiplied_rgba(r, g, b, a)),
                ]),
            )
            .map_err(log_error(&world, None))
    }

    pub(crate) fn log_rig(&mut self, rig: &CameraRig) -> Result<(), VizError> {
        for camera in &rig.cameras {
            let path = camera_path(&camera.name);
            let (translation, xyzw) = world_from_camera_parts(camera);
            self.stream
                .log_static(
                    path.clone(),
                    &rerun::Transform3D::from_translation_rotation(
                        translation,
                        rerun::Quaternion::from_xyzw(xyzw),
                    ),
                )
                .map_err(log_error(&path, None))?;
            let image = child(&path, "image");
            self.stream
                .log_static(
                    image.clone(),
                    &rerun::Pinhole::new(image_from_camera_columns(camera))
                        .with_resolution([camera.width as f32, camera.height as f32])
                        .with_camera_xyz(rerun::components::ViewCoordinates::RDF)
                        .with_image_plane_distance(FRUSTUM_DEPTH_M),
                )
                .map_err(log_error(&image, None))?;
        }
        self.cameras = rig.cameras.clone();
        Ok(())
    }

    pub(crate) fn log_workspace(&mut self, min_m: [f64; 3], max_m: [f64; 3]) -> Result<(), VizError> {
        let path = EntityPath::from("world/workspace");
        let mins = min_m.map(|v| v as f32);
        let sizes = [0, 1, 2].map(|a| (max_m[a] - min_m[a]) as f32);
        self.stream
            .log_static(
                path.clone(),
                &rerun::Boxes3D::from_mins_and_sizes([mins], [sizes]).with_colors([[128, 128, 128]]),
            )
            .map_err(log_error(&path, None))
    }

    /// Entity of camera `index`: its name once the rig is logged, else `cam<index>`.
    fn camera_entity(&self, index: usize) -> EntityPath {
        match self.cameras.get(index) {
            Some(camera) => camera_path(&camera.name),
            None => camera_path(&format!("cam{index}")),
        }
    }

    pub(crate) fn log_frame(&mut self, frame: &FrameLog<'_>) -> Result<(), VizError> {
        let index = frame.index;
        let at = Some(index);
        self.stream.set_time_sequence(FRAME_TIMELINE, i64::try_from(index).unwrap_or(i64::MAX));
        self.stream.set_duration_secs(TIME_TIMELINE, frame.time_s);

        let every = self.options.image_every;
        if every > 0 && index.is_multiple_of(every) {
            for (camera, image) in frame.images.iter().enumerate() {
                let path = child(&self.camera_entity(camera), "image");
                self.log_image(&path, camera, index, image)?;
            }
        }
        if self.options.masks {
            for (camera, mask) in frame.masks.iter().enumerate() {
                let path = child(&child(&self.camera_entity(camera), "image"), "mask");
                mask_to_classes(mask, &mut self.classes);
                let format = rerun::components::ImageFormat::segmentation(
                    [mask.width() as u32, mask.height() as u32],
                    rerun::ChannelDatatype::U8,
                );
                let image =
                    rerun::SegmentationImage::new(self.classes.clone(), format).with_opacity(MASK_OPACITY);
                self.stream.log(path.clone(), &image).map_err(log_error(&path, at))?;
            }
        }

        let voxels = EntityPath::from("world/voxels");
        let positions = frame.voxels.iter().map(point_f32);
        let edge = frame.voxel_size_m as f32;
        let half = 0.5 * edge;
        match self.options.voxels {
            VoxelStyle::Off => {}
            VoxelStyle::Points => self
                .stream
                .log(
                    voxels.clone(),
                    &rerun::Points3D::new(positions)
                        .with_radii([VOXEL_POINT_RADIUS_FRACTION * edge])
                        .with_colors([VOXEL_RGB]),
                )
                .map_err(log_error(&voxels, at))?,
            VoxelStyle::Boxes => self
                .stream
                .log(
                    voxels.clone(),
                    &rerun::Boxes3D::from_centers_and_half_sizes(positions, [[half; 3]])
                        .with_colors([VOXEL_RGB])
                        .with_fill_mode(rerun::FillMode::Solid),
                )
                .map_err(log_error(&voxels, at))?,
        }

        self.log_skeleton("world/skeleton/fit", frame.joints, FIT_RGB, at)?;
        self.log_skeleton("world/skeleton/predicted", frame.predicted_joints, PREDICTED_RGB, at)?;
        self.log_blobs(frame, at)?;

        if let Some(label) = frame.label
            && self.last_label.as_deref() != Some(label)
        {
            let path = EntityPath::from("movement");
            self.stream
                .log(path.clone(), &rerun::TextLog::new(label).with_level(rerun::TextLogLevel::INFO))
                .map_err(log_error(&path, at))?;
            self.last_label = Some(label.to_owned());
        }
        for event in frame.events {
            let path = EntityPath::from("tracker");
            let text = format!("frame {index}: {event}");
            self.stream.log(path.clone(), &rerun::TextLog::new(text)).map_err(log_error(&path, at))?;
        }
        for (stage, ms) in frame.timings_ms {
            let path = EntityPath::new(vec![
                EntityPathPart::new("timings"),
                EntityPathPart::new(format!("{stage}_ms")),
            ]);
            self.stream.log(path.clone(), &rerun::Scalars::single(*ms)).map_err(log_error(&path, at))?;
        }
        if let Some(count) = frame.voxel_count {
            let path = EntityPath::from("stats/voxels");
            self.stream
                .log(path.clone(), &rerun::Scalars::single(count as f64))
                .map_err(log_error(&path, at))?;
        }
        Ok(())
    }

    fn log_image(
        &mut self,
        path: &EntityPath,
        camera: usize,
        index: usize,
        image: &RgbImage,
    ) -> Result<(), VizError> {
        let (width, height) = (image.width() as u32, image.height() as u32);
        match self.options.jpeg_quality {
            Some(quality) => {
                let mut bytes = Vec::new();
                let encoder = image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, quality);
                image::ImageEncoder::write_image(
                    encoder,
                    image.as_raw(),
                    width,
                    height,
                    image::ExtendedColorType::Rgb8,
                )
                .map_err(|e| VizError::Encode {
                    camera,
                    frame: index,
                    message: e.to_string(),
                })?;
                let encoded =
                    rerun::EncodedImage::from_file_contents(bytes).with_media_type(rerun::MediaType::JPEG);
                self.stream.log(path.clone(), &encoded).map_err(log_error(path, Some(index)))
            }
            None => self
                .stream
                .log(path.clone(), &rerun::Image::from_rgb24(image.as_raw().to_vec(), [width, height]))
                .map_err(log_error(path, Some(index))),
        }
    }

    fn log_skeleton(
        &mut self,
        root: &str,
        joints: Option<&JointPositions>,
        rgb: [u8; 3],
        at: Option<usize>,
    ) -> Result<(), VizError> {
        let root = EntityPath::from(root);
        let Some(joints) = joints else {
            return self.stream.log(root.clone(), &rerun::Clear::recursive()).map_err(log_error(&root, at));
        };
        let path = child(&root, "joints");
        let positions = joints.positions.iter().map(point_f32);
        let labels = CanonicalJoint::ALL.iter().map(|j| j.name());
        self.stream
            .log(
                path.clone(),
                &rerun::Points3D::new(positions)
                    .with_radii([JOINT_RADIUS_M])
                    .with_colors([rgb])
                    .with_labels(labels)
                    .with_show_labels(false),
            )
            .map_err(log_error(&path, at))?;
        let path = child(&root, "bones");
        self.stream
            .log(
                path.clone(),
                &rerun::LineStrips3D::new(bone_segments(joints))
                    .with_radii([BONE_RADIUS_M])
                    .with_colors([rgb]),
            )
            .map_err(log_error(&path, at))
    }

    fn log_blobs(&mut self, frame: &FrameLog<'_>, at: Option<usize>) -> Result<(), VizError> {
        let path = EntityPath::from("world/blobs");
        self.stream
            .log(
                path.clone(),
                &rerun::Points3D::new(frame.blobs.iter().map(|b| point_f32(&b.position_m)))
                    .with_radii([BLOB_RADIUS_M])
                    .with_colors([BLOB_RGB])
                    .with_labels(frame.blobs.iter().map(|b| b.name.as_str())),
            )
            .map_err(log_error(&path, at))?;
        for camera in &self.cameras {
            let (mut points, mut labels) = (Vec::new(), Vec::new());
            for blob in frame.blobs {
                if let Some(pixel) = camera.project(&blob.position_m)
                    && camera.contains(&pixel)
                {
                    points.push(pixel_to_rerun(&pixel));
                    labels.push(blob.name.as_str());
                }
            }
            let path = child(&child(&camera_path(&camera.name), "image"), "blobs");
            self.stream
                .log(
                    path.clone(),
                    &rerun::Points2D::new(points)
                        .with_radii([BLOB_RADIUS_PX])
                        .with_colors([BLOB_RGB])
                        .with_labels(labels),
                )
                .map_err(log_error(&path, at))?;
        }
        Ok(())
    }
}
