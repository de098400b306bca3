//! The scene: configuration, the per-frame renderer and its outputs.

use crate::SynthError;
use crate::avatar::{
    Avatar, AvatarFit, CapsuleAvatar, DriveFrame, MeshAvatar, PosedMesh, SHIRT_RGB, SKIN_RGB,
    default_makehuman_dir,
};
use crate::noise::{NOISE_FIELD_SIZE, NoiseField, stream_key};
use crate::raster::{
    Cull, ID_BACKGROUND, ID_DISTRACTOR, ID_PERSON, RasterTarget, ScreenVertex, draw_triangles,
};
use crate::rig::RigSpec;
use crate::room::{BackgroundPlate, RoomSpec, render_background};
use nalgebra::{Point3, Vector2, Vector3};
use rayon::prelude::*;
use std::path::PathBuf;
use voxtrack_camera::{Camera, CameraRig};
use voxtrack_core::{FrameSet, JointPositions, Mask, RgbImage, Timestamp};

/// Vertices nearer than this to a camera (along its axis, metres) are not drawn.
pub const NEAR_PLANE_M: f64 = 0.05;
/// Largest undistorted normalized radius ever accepted for a vertex (≈ 72° off axis).
const MAX_NORMALIZED_RADIUS: f64 = 3.0;
/// Floor shadow map cell, metres.
const SHADOW_CELL_M: f64 = 0.015;
/// Largest shadow map side, cells (the cell grows if a shadow is larger).
const SHADOW_MAX_CELLS: usize = 512;
/// Noise stream of the frames.
const STREAM_FRAMES: u64 = 1;
/// Noise stream of the background plates.
const STREAM_PLATES: u64 = 2;

/// Which body to draw.
#[derive(Debug, Clone, PartialEq)]
pub enum AvatarChoice {
    /// The skinned MakeHuman mesh from this folder; if it cannot be loaded the capsule avatar
    /// is used and [`SceneRenderer::warnings`] says why.
    MeshOrCapsules(PathBuf),
    /// The skinned MakeHuman mesh from this folder; failing to load it is an error.
    Mesh(PathBuf),
    /// Capsules between the canonical joints (fast; close to a tracker's own body model).
    Capsules,
}

impl Default for AvatarChoice {
    fn default() -> Self {
        AvatarChoice::MeshOrCapsules(default_makehuman_dir())
    }
}

/// Slow global illumination drift: gain(t) = 1 + amplitude · sin(2π t / period).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriftSpec {
    /// Relative amplitude (0.2 = ±20 %).
    pub amplitude: f64,
    /// Period, seconds.
    pub period_secs: f64,
}

impl Default for DriftSpec {
    fn default() -> Self {
        Self { amplitude: 0.2, period_secs: 10.0 }
    }
}

impl DriftSpec {
    /// The gain at time `t_secs`.
    pub fn gain(&self, t_secs: f64) -> f64 {
        if self.period_secs > 0.0 && self.period_secs.is_finite() {
            1.0 + self.amplitude * (std::f64::consts::TAU * t_secs / self.period_secs).sin()
        } else {
            1.0
        }
    }
}

/// The (directional) light shading the person and casting the floor shadow.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LightSpec {
    /// Direction towards the light (world; need not be unit; must point upwards).
    pub direction_to_light: Vector3<f64>,
    /// Ambient fraction of the albedo.
    pub ambient: f64,
    /// Diffuse (Lambert) fraction of the albedo.
    pub diffuse: f64,
}

impl Default for LightSpec {
    fn default() -> Self {
        Self { direction_to_light: Vector3::new(0.35, 0.25, 1.0), ambient: 0.5, diffuse: 0.55 }
    }
}

/// The person's cast shadow on the floor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShadowSpec {
    /// Fraction of the floor's light removed in full shadow (0–1).
    pub strength: f64,
}

impl Default for ShadowSpec {
    fn default() -> Self {
        Self { strength: 0.4 }
    }
}

/// A box that appears at a moment and stays (a bag put down, a chair moved in).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DistractorSpec {
    /// Centre of the box's footprint on the floor, metres.
    pub centre_m: Vector2<f64>,
    /// Size along x, y, z, metres.
    pub size_m: Vector3<f64>,
    /// Rotation about the vertical, radians.
    pub yaw_rad: f64,
    /// When it appears, seconds from the first frame.
    pub appear_at_secs: f64,
    /// Albedo (0–255).
    pub albedo: [f32; 3],
}

impl Default for DistractorSpec {
    fn default() -> Self {
        Self {
            centre_m: Vector2::new(1.1, -1.2),
            size_m: Vector3::new(0.5, 0.4, 0.6),
            yaw_rad: 0.4,
            appear_at_secs: 3.0,
            albedo: [168.0, 74.0, 44.0],
        }
    }
}

/// Everything that defines a synthetic scene besides the motion.
#[derive(Debug, Clone, PartialEq)]
pub struct SynthConfig {
    /// The cameras.
    pub rig: RigSpec,
    /// The room.
    pub room: RoomSpec,
    /// The body drawn.
    pub avatar: AvatarChoice,
    /// Number of frame sets (`None`: the whole clip).
    pub frames: Option<usize>,
    /// Output frame rate (`None`: the clip's own, snapped to a whole number when within
    /// 0.01 % of one); clip frames are sampled nearest in time.
    pub fps: Option<f64>,
    /// First clip frame used.
    pub start_frame: usize,
    /// Seed of the sensor noise.
    pub seed: u64,
    /// Sensor noise standard deviation, 8-bit levels, per channel and pixel.
    pub noise_sigma_levels: f64,
    /// Illumination drift.
    pub drift: DriftSpec,
    /// Light.
    pub light: LightSpec,
    /// Cast shadow (`None`: no shadow).
    pub shadow: Option<ShadowSpec>,
    /// Distractor box (`None`: none).
    pub distractor: Option<DistractorSpec>,
    /// Move the clip horizontally so that the centre of its pelvis path (bounding box over the
    /// frames rendered) is at the workspace centre (world x = y = 0). The truth moves with it.
    pub recentre: bool,
    /// Move the clip vertically so that the avatar's soles touch the floor: the 10th
    /// percentile, over (up to 100 evenly spread) frames rendered, of the per-frame lowest
    /// avatar vertex goes to z = 0. Skeletons put their ankle joints at different heights,
    /// so without this the mesh floats or sinks by a few centimetres. The truth moves with it.
    pub place_on_floor: bool,
    /// Test option: in frame sets `start..end` the hands' skin is drawn in the sleeves'
    /// colour (gloves), so no skin-colour feature finds them while the silhouettes are
    /// unchanged (`None`: never). A skin vertex belongs to a hand when a wrist joint is
    /// nearer to it than the head joint.
    pub hide_hand_skin_frames: Option<(usize, usize)>,
}

impl Default for SynthConfig {
    fn default() -> Self {
        Self {
            rig: RigSpec::default(),
            room: RoomSpec::default(),
            avatar: AvatarChoice::default(),
            frames: None,
            fps: None,
            start_frame: 0,
            seed: 0,
            noise_sigma_levels: 2.0,
            drift: DriftSpec::default(),
            light: LightSpec::default(),
            shadow: Some(ShadowSpec::default()),
            distractor: None,
            recentre: true,
            place_on_floor: true,
            hide_hand_skin_frames: None,
        }
    }
}

/// The per-frame drive of a clip: what the renderer needs from a motion, precomputed.
#[derive(Debug, Clone, PartialEq)]
pub struct ClipTrack {
    /// The clip's name (for messages).
    pub name: String,
    /// Seconds between clip frames.
    pub frame_time_secs: f64,
    /// One drive frame per clip frame.
    pub frames: Vec<DriveFrame>,
}

/// One rendered frame set with its ground truth.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderedFrame {
    /// The images, one per camera, with index and timestamp.
    pub frame_set: FrameSet,
    /// Exact person masks, one per camera: pixels whose nearest surface is the person
    /// (not the shadow, not the distractor).
    pub masks: Vec<Mask>,
    /// The canonical joints at this instant (world metres).
    pub truth: JointPositions,
    /// The clip frame drawn.
    pub clip_frame: usize,
}

/// Per-camera constants and scratch buffers.
#[derive(Debug, Clone)]
struct CameraContext {
    camera: Camera,
    /// camera_from_world as a 3 × 4 row-major matrix (faster than the isometry per vertex).
    matrix: [[f64; 4]; 3],
    max_r2: f64,
    plate: BackgroundPlate,
    target: RasterTarget,
    screen: Vec<ScreenVertex>,
    box_screen: Vec<ScreenVertex>,
}

/// The largest r² (undistorted normalized radius squared) accepted: below the lens model's
/// fold ([`voxtrack_camera::Distortion::fold_radius2`], where `Camera::project` also stops),
/// so a vertex far outside the view cannot fold back into the image.
fn monotonic_radius2(camera: &Camera) -> f64 {
    camera.distortion.fold_radius2().min(MAX_NORMALIZED_RADIUS * MAX_NORMALIZED_RADIUS)
}

impl CameraContext {
    /// Projects like [`Camera::project`] (same formula), also returning `1/z`;
    /// `None` behind the near plane or outside the one-to-one range of the lens model.
    #[inline]
    fn project(&self, p: &Point3<f32>) -> Option<(f64, f64, f64)> {
        let m = &self.matrix;
        let (x, y, z) = (f64::from(p.x), f64::from(p.y), f64::from(p.z));
        let cx = m[0][0] * x + m[0][1] * y + m[0][2] * z + m[0][3];
        let cy = m[1][0] * x + m[1][1] * y + m[1][2] * z + m[1][3];
        let cz = m[2][0] * x + m[2][1] * y + m[2][2] * z + m[2][3];
        if cz <= NEAR_PLANE_M {
            return None;
        }
        let n = Vector2::new(cx / cz, cy / cz);
        if n.norm_squared() >= self.max_r2 {
            return None;
        }
        let px = self.camera.pixel_from_normalized(self.camera.distortion.distort(n));
        Some((px.x, px.y, 1.0 / cz))
    }

    fn project_all(&self, positions: &[Point3<f32>], colours: &[[f32; 3]], out: &mut Vec<ScreenVertex>) {
        out.clear();
        out.extend(positions.iter().zip(colours).map(|(p, c)| match self.project(p) {
            Some((x, y, iz)) => {
                ScreenVertex { x_px: x as f32, y_px: y as f32, inv_depth: iz as f32, colour: *c, valid: true }
            }
            None => ScreenVertex::default(),
        }));
    }
}

/// The floor shadow of the person for one frame: coverage on a floor grid.
#[derive(Debug, Clone, Default)]
struct ShadowMap {
    origin: [f64; 2],
    cell_m: f64,
    cols: usize,
    rows: usize,
    hits: Vec<u8>,
    coverage: Vec<u8>,
}

impl ShadowMap {
    /// Rasterizes the light-facing triangles of `mesh`, flattened onto z = 0 along the light.
    fn build(&mut self, mesh: &PosedMesh, to_light: &Vector3<f64>) {
        self.cols = 0;
        self.rows = 0;
        let l = to_light.cast::<f32>();
        if l.z <= 1e-3 || mesh.positions.is_empty() {
            return;
        }
        let flat = |p: &Point3<f32>| {
            let h = p.z.max(0.0);
            [p.x - l.x * h / l.z, p.y - l.y * h / l.z]
        };
        let (mut lo, mut hi) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
        for p in &mesh.positions {
            let q = flat(p);
            for k in 0..2 {
                lo[k] = lo[k].min(q[k]);
                hi[k] = hi[k].max(q[k]);
            }
        }
        if !(lo[0].is_finite() && lo[1].is_finite() && hi[0].is_finite() && hi[1].is_finite()) {
            return;
        }
        let span = f64::from((hi[0] - lo[0]).max(hi[1] - lo[1]));
        self.cell_m = SHADOW_CELL_M.max(span / (SHADOW_MAX_CELLS - 4) as f64);
        self.origin = [f64::from(lo[0]) - 2.0 * self.cell_m, f64::from(lo[1]) - 2.0 * self.cell_m];
        self.cols = ((f64::from(hi[0] - lo[0]) / self.cell_m) as usize + 5).min(SHADOW_MAX_CELLS);
        self.rows = ((f64::from(hi[1] - lo[1]) / self.cell_m) as usize + 5).min(SHADOW_MAX_CELLS);
        self.hits.clear();
        self.hits.resize(self.cols * self.rows, 0);
        let inv = 1.0 / self.cell_m as f32;
        let (ox, oy) = (self.origin[0] as f32, self.origin[1] as f32);
        for t in &mesh.triangles {
            let [a, b, c] = t.map(|i| i as usize);
            let (Some(pa), Some(pb), Some(pc)) =
                (mesh.positions.get(a), mesh.positions.get(b), mesh.positions.get(c))
            else {
                continue;
            };
            if (pb - pa).cross(&(pc - pa)).dot(&l) <= 0.0 {
                continue; // faces away from the light: the front faces already cover its shadow
            }
            let v =
                [flat(pa), flat(pb), flat(pc)].map(|q| [(q[0] - ox) * inv - 0.5, (q[1] - oy) * inv - 0.5]);
            let area = (v[1][0] - v[0][0]) * (v[2][1] - v[0][1]) - (v[1][1] - v[0][1]) * (v[2][0] - v[0][0]);
            if area.abs() < 1e-9 {
                continue;
            }
            let x0 = v.iter().map(|q| q[0]).fold(f32::INFINITY, f32::min).ceil().max(0.0) as usize;
            let x1 = (v.iter().map(|q| q[0]).fold(f32::NEG_INFINITY, f32::max).floor().max(0.0) as usize)
                .min(self.cols - 1);
            let y0 = v.iter().map(|q| q[1]).fold(f32::INFINITY, f32::min).ceil().max(0.0) as usize;
            let y1 = (v.iter().map(|q| q[1]).fold(f32::NEG_INFINITY, f32::max).floor().max(0.0) as usize)
                .min(self.rows - 1);
            let e = |a: [f32; 2], b: [f32; 2], x: f32, y: f32| {
                ((b[0] - a[0]) * (y - a[1]) - (b[1] - a[1]) * (x - a[0])) * area.signum()
            };
            for y in y0..=y1 {
                for x in x0..=x1 {
                    let (fx, fy) = (x as f32, y as f32);
                    if e(v[1], v[2], fx, fy) >= 0.0
                        && e(v[2], v[0], fx, fy) >= 0.0
                        && e(v[0], v[1], fx, fy) >= 0.0
                    {
                        self.hits[y * self.cols + x] = 1;
                    }
                }
            }
        }
        // 3 × 3 box filter: a soft penumbra one cell wide.
        self.coverage.clear();
        self.coverage.resize(self.cols * self.rows, 0);
        for y in 1..self.rows.saturating_sub(1) {
            for x in 1..self.cols.saturating_sub(1) {
                let mut n = 0u32;
                for dy in 0..3 {
                    let row = (y + dy - 1) * self.cols;
                    n += u32::from(self.hits[row + x - 1])
                        + u32::from(self.hits[row + x])
                        + u32::from(self.hits[row + x + 1]);
                }
                self.coverage[y * self.cols + x] = (n * 255 / 9) as u8;
            }
        }
    }

    #[inline]
    fn coverage_at(&self, xy: [f32; 2]) -> u8 {
        if self.cols == 0 || xy[0].is_nan() {
            return 0;
        }
        let gx = (f64::from(xy[0]) - self.origin[0]) / self.cell_m;
        let gy = (f64::from(xy[1]) - self.origin[1]) / self.cell_m;
        if gx < 0.0 || gy < 0.0 {
            return 0;
        }
        let (x, y) = (gx as usize, gy as usize);
        if x >= self.cols || y >= self.rows { 0 } else { self.coverage[y * self.cols + x] }
    }
}

/// Inclusive pixel box (x0, x1, y0, y1) of a camera's image that can see the shadow map's
/// floor rectangle (its corners and edge midpoints projected, plus a margin); the whole
/// image if a point does not project.
fn shadow_pixel_box(map: &ShadowMap, ctx: &CameraContext) -> (usize, usize, usize, usize) {
    const MARGIN_PX: f64 = 3.0;
    let (w, h) = (ctx.target.width(), ctx.target.height());
    let full = (0, w.saturating_sub(1), 0, h.saturating_sub(1));
    if map.cols == 0 || w == 0 || h == 0 {
        return (1, 0, 1, 0); // empty
    }
    let (sx, sy) = (map.cols as f64 * map.cell_m, map.rows as f64 * map.cell_m);
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for (u, v) in
        [(0.0, 0.0), (0.5, 0.0), (1.0, 0.0), (1.0, 0.5), (1.0, 1.0), (0.5, 1.0), (0.0, 1.0), (0.0, 0.5)]
    {
        let p = Point3::new((map.origin[0] + u * sx) as f32, (map.origin[1] + v * sy) as f32, 0.0);
        let Some((x, y, _)) = ctx.project(&p) else { return full };
        lo = [lo[0].min(x), lo[1].min(y)];
        hi = [hi[0].max(x), hi[1].max(y)];
    }
    let clamp = |v: f64, max: usize| v.clamp(0.0, max as f64) as usize;
    if hi[0] < -MARGIN_PX
        || hi[1] < -MARGIN_PX
        || lo[0] > (w as f64) + MARGIN_PX
        || lo[1] > (h as f64) + MARGIN_PX
    {
        return (1, 0, 1, 0);
    }
    (
        clamp(lo[0] - MARGIN_PX, w - 1),
        clamp(hi[0] + MARGIN_PX, w - 1),
        clamp(lo[1] - MARGIN_PX, h - 1),
        clamp(hi[1] + MARGIN_PX, h - 1),
    )
}

/// `out = clamp(round(src · gain) + noise)` over equal-length byte runs (auto-vectorized).
#[inline]
fn gain_and_noise(out: &mut [u8], src: &[u8], noise: &[i8], gain_q8: i32) {
    for ((o, s), n) in out.iter_mut().zip(src).zip(noise) {
        *o = (((i32::from(*s) * gain_q8 + 128) >> 8) + i32::from(*n)).clamp(0, 255) as u8;
    }
}

/// Writes the final image of one camera: background (shadowed) or drawn surfaces, times the
/// illumination gain, plus sensor noise. Three passes: the whole plate (a vectorized loop),
/// then the drawn pixels inside the raster target's drawn box, then the shadowed background
/// pixels inside the shadow's pixel box.
fn composite(
    ctx: &CameraContext,
    gain: f64,
    noise: &NoiseField,
    noise_key: u64,
    shadow: Option<(&ShadowMap, f64)>,
    out: &mut [u8],
) {
    const GAIN_ONE: f64 = 256.0;
    const WRAP: usize = NOISE_FIELD_SIZE - 1;
    let gain_q8 = (gain * GAIN_ONE).round().clamp(0.0, 16.0 * GAIN_ONE) as i32;
    let target = &ctx.target;
    let width = target.width().max(1);
    let offset = NoiseField::offset(noise_key);
    let plate = ctx.plate.colour.as_flattened();
    for (y, (out_row, plate_row)) in
        out.chunks_exact_mut(3 * width).zip(plate.chunks_exact(3 * width)).enumerate()
    {
        let texels = noise.row(y, offset).as_flattened();
        let start = 3 * offset.0;
        let first = (texels.len() - start).min(3 * width);
        gain_and_noise(&mut out_row[..first], &plate_row[..first], &texels[start..start + first], gain_q8);
        let mut done = first;
        while done < 3 * width {
            let n = (3 * width - done).min(texels.len());
            gain_and_noise(&mut out_row[done..done + n], &plate_row[done..done + n], &texels[..n], gain_q8);
            done += n;
        }
    }
    let mut put = |x: usize, y: usize, rgb: [u8; 3]| {
        let n = noise.row(y, offset)[(x + offset.0) & WRAP];
        let i = 3 * (y * width + x);
        gain_and_noise(&mut out[i..i + 3], &rgb, &n, gain_q8);
    };
    if let Some((x0, x1, y0, y1)) = target.drawn_box() {
        for y in y0..=y1 {
            for x in x0..=x1 {
                let i = y * width + x;
                if target.id[i] != ID_BACKGROUND {
                    put(x, y, target.colour[i]);
                }
            }
        }
    }
    if let Some((map, strength)) = shadow {
        let (x0, x1, y0, y1) = shadow_pixel_box(map, ctx);
        for y in y0..=y1 {
            for x in x0..=x1 {
                let i = y * width + x;
                if target.id[i] != ID_BACKGROUND {
                    continue;
                }
                let c = map.coverage_at(ctx.plate.floor_xy_m[i]);
                if c > 0 {
                    let keep = 1.0 - strength * f64::from(c) / 255.0;
                    put(x, y, ctx.plate.colour[i].map(|v| (f64::from(v) * keep) as u8));
                }
            }
        }
    }
}

/// The plain per-pixel reference for [`composite`] (for tests): each pixel's surface chosen
/// directly, shadow looked up everywhere on the floor.
#[cfg(test)]
fn composite_reference(
    ctx: &CameraContext,
    gain: f64,
    noise: &NoiseField,
    noise_key: u64,
    shadow: Option<(&ShadowMap, f64)>,
    out: &mut [u8],
) {
    let gain_q8 = (gain * 256.0).round().clamp(0.0, 16.0 * 256.0) as i32;
    let offset = NoiseField::offset(noise_key);
    let width = ctx.target.width();
    for (i, px) in out.chunks_exact_mut(3).enumerate() {
        let (x, y) = (i % width, i / width);
        let surface = if ctx.target.id[i] != ID_BACKGROUND {
            ctx.target.colour[i]
        } else {
            let bg = ctx.plate.colour[i];
            match shadow.map(|(map, strength)| (map.coverage_at(ctx.plate.floor_xy_m[i]), strength)) {
                Some((c, strength)) if c > 0 => {
                    let keep = 1.0 - strength * f64::from(c) / 255.0;
                    bg.map(|v| (f64::from(v) * keep) as u8)
                }
                _ => bg,
            }
        };
        let n = noise.row(y, offset)[(x + offset.0) % NOISE_FIELD_SIZE];
        for k in 0..3 {
            px[k] = (((i32::from(surface[k]) * gain_q8 + 128) >> 8) + i32::from(n[k])).clamp(0, 255) as u8;
        }
    }
}

fn mask_from_ids(ids: &[u8], width: usize, mask: &mut Mask) {
    for (y, row) in ids.chunks_exact(width.max(1)).enumerate() {
        let words = mask.row_mut(y);
        words.fill(0);
        for (x, id) in row.iter().enumerate() {
            if *id == ID_PERSON {
                words[x / 64] |= 1u64 << (x % 64);
            }
        }
    }
}

/// The distractor box as 24 vertices (4 per face, flat-shaded) and 12 outward triangles.
/// A flat-shaded box: positions, per-vertex normals or colours, triangles.
type BoxMesh<A> = (Vec<Point3<f32>>, Vec<A>, Vec<[u32; 3]>);

fn box_mesh(spec: &DistractorSpec) -> BoxMesh<Vector3<f32>> {
    let (c, s) = (spec.yaw_rad.cos(), spec.yaw_rad.sin());
    let h = spec.size_m / 2.0;
    let corner = |x: f64, y: f64, z: f64| {
        let (lx, ly) = (x * h.x, y * h.y);
        Point3::new(
            (spec.centre_m.x + c * lx - s * ly) as f32,
            (spec.centre_m.y + s * lx + c * ly) as f32,
            ((z + 1.0) * h.z) as f32,
        )
    };
    // Faces as (outward normal in box axes, 4 corners counter-clockwise seen from outside).
    let faces: [([f64; 3], [[f64; 3]; 4]); 6] = [
        ([1.0, 0.0, 0.0], [[1.0, -1.0, -1.0], [1.0, 1.0, -1.0], [1.0, 1.0, 1.0], [1.0, -1.0, 1.0]]),
        ([-1.0, 0.0, 0.0], [[-1.0, 1.0, -1.0], [-1.0, -1.0, -1.0], [-1.0, -1.0, 1.0], [-1.0, 1.0, 1.0]]),
        ([0.0, 1.0, 0.0], [[1.0, 1.0, -1.0], [-1.0, 1.0, -1.0], [-1.0, 1.0, 1.0], [1.0, 1.0, 1.0]]),
        ([0.0, -1.0, 0.0], [[-1.0, -1.0, -1.0], [1.0, -1.0, -1.0], [1.0, -1.0, 1.0], [-1.0, -1.0, 1.0]]),
        ([0.0, 0.0, 1.0], [[-1.0, -1.0, 1.0], [1.0, -1.0, 1.0], [1.0, 1.0, 1.0], [-1.0, 1.0, 1.0]]),
        ([0.0, 0.0, -1.0], [[-1.0, 1.0, -1.0], [1.0, 1.0, -1.0], [1.0, -1.0, -1.0], [-1.0, -1.0, -1.0]]),
    ];
    let mut positions = Vec::with_capacity(24);
    let mut normals = Vec::with_capacity(24);
    let mut triangles = Vec::with_capacity(12);
    for (n, quad) in faces {
        let base = positions.len() as u32;
        let normal = Vector3::new((c * n[0] - s * n[1]) as f32, (s * n[0] + c * n[1]) as f32, n[2] as f32);
        for q in quad {
            positions.push(corner(q[0], q[1], q[2]));
            normals.push(normal);
        }
        triangles.push([base, base + 1, base + 2]);
        triangles.push([base, base + 2, base + 3]);
    }
    (positions, normals, triangles)
}

fn shade(albedo: &[f32; 3], normal: &Vector3<f32>, to_light: &Vector3<f32>, light: &LightSpec) -> [f32; 3] {
    let k = (light.ambient + light.diffuse * f64::from(normal.dot(to_light).max(0.0))) as f32;
    albedo.map(|a| a * k)
}

/// The clip frame shown at output frame `index`: the same index at the clip's own rate,
/// else the nearest in time.
fn clip_frame_at(index: usize, native: bool, fps: f64, start: usize, track: &ClipTrack) -> usize {
    let offset = if native { index } else { (index as f64 / fps / track.frame_time_secs).round() as usize };
    (start + offset).min(track.frames.len().saturating_sub(1))
}

/// The height of the avatar's soles over the rendered frames: the 10th percentile of the
/// per-frame lowest vertex, over up to 100 evenly spread frames.
fn sole_height_m(avatar: &Avatar, fit: &AvatarFit, track: &ClipTrack, frames: &[usize]) -> f64 {
    const SAMPLES: usize = 100;
    const PERCENTILE: f64 = 0.1;
    let stride = frames.len().div_ceil(SAMPLES).max(1);
    let mut mesh = PosedMesh::default();
    let mut lows: Vec<f64> = frames
        .iter()
        .step_by(stride)
        .map(|&f| {
            avatar.pose(&track.frames[f], fit, &mut mesh);
            mesh.positions.iter().map(|p| f64::from(p.z)).fold(f64::INFINITY, f64::min)
        })
        .filter(|z| z.is_finite())
        .collect();
    if lows.is_empty() {
        return 0.0;
    }
    lows.sort_by(f64::total_cmp);
    lows[((lows.len() - 1) as f64 * PERCENTILE).round() as usize]
}

/// Shifts a track horizontally so that the bounding box of its pelvis path over `frames` is
/// centred on the origin.
fn recentre(track: &mut ClipTrack, frames: &[usize]) -> Vector3<f64> {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for &f in frames {
        let p = track.frames[f].joints.get(voxtrack_core::CanonicalJoint::Pelvis);
        lo = [lo[0].min(p.x), lo[1].min(p.y)];
        hi = [hi[0].max(p.x), hi[1].max(p.y)];
    }
    if !(lo[0].is_finite() && hi[0].is_finite() && lo[1].is_finite() && hi[1].is_finite()) {
        return Vector3::zeros();
    }
    let shift = Vector3::new(-(lo[0] + hi[0]) / 2.0, -(lo[1] + hi[1]) / 2.0, 0.0);
    for d in &mut track.frames {
        for p in &mut d.joints.positions {
            *p += shift;
        }
        for toe in [&mut d.left_toe, &mut d.right_toe].into_iter().flatten() {
            *toe += shift;
        }
    }
    shift
}

/// Renders a clip into frame sets with ground truth. Build it once; render frames in any order.
#[derive(Debug)]
pub struct SceneRenderer {
    config: SynthConfig,
    rig: CameraRig,
    avatar: Avatar,
    track: ClipTrack,
    fit: AvatarFit,
    clip_shift_m: Vector3<f64>,
    frame_count: usize,
    fps: f64,
    noise: NoiseField,
    contexts: Vec<CameraContext>,
    posed: PosedMesh,
    colours: Vec<[f32; 3]>,
    shadow: ShadowMap,
    box_mesh: Option<BoxMesh<[f32; 3]>>,
    warnings: Vec<String>,
}

impl SceneRenderer {
    /// Builds the scene: rig, room plates (ray-cast here, the slow part), avatar.
    pub fn new(config: SynthConfig, mut track: ClipTrack) -> Result<Self, SynthError> {
        if track.frames.is_empty() {
            return Err(SynthError::Config {
                field: "motion",
                value: track.name.clone(),
                reason: "the clip has no frames",
            });
        }
        if !(track.frame_time_secs.is_finite() && track.frame_time_secs > 0.0) {
            return Err(SynthError::Config {
                field: "frame_time_secs",
                value: track.frame_time_secs.to_string(),
                reason: "must be positive",
            });
        }
        if config.start_frame >= track.frames.len() {
            return Err(SynthError::FrameOutOfRange { frame: config.start_frame, count: track.frames.len() });
        }
        // BVH frame times are printed rounded (`.0083333`): snap a rate within 0.01 % of a
        // whole number to it, so a 120 fps clip gives a 120 fps dataset.
        let clip_fps = {
            let raw = 1.0 / track.frame_time_secs;
            if (raw - raw.round()).abs() < 1e-4 * raw { raw.round() } else { raw }
        };
        let fps = match config.fps {
            Some(f) if f.is_finite() && f > 0.0 => f,
            Some(f) => {
                return Err(SynthError::Config {
                    field: "fps",
                    value: f.to_string(),
                    reason: "must be positive",
                });
            }
            None => clip_fps,
        };
        let clip_secs = (track.frames.len() - 1 - config.start_frame) as f64 * track.frame_time_secs;
        // At the clip's own rate every clip frame is used; otherwise as many as fit, with a
        // hundredth of a frame of slack for rounded frame times.
        const FRAME_SLACK: f64 = 0.01;
        let available = match config.fps {
            None => track.frames.len() - config.start_frame,
            Some(_) => (clip_secs * fps + FRAME_SLACK).floor() as usize + 1,
        };
        let frame_count = config.frames.map_or(available, |n| n.min(available));
        if frame_count == 0 {
            return Err(SynthError::Config {
                field: "frames",
                value: "0".into(),
                reason: "need at least one frame",
            });
        }
        let rig = config.rig.build()?;
        let renderer_frames: Vec<usize> = (0..frame_count)
            .map(|k| clip_frame_at(k, config.fps.is_none(), fps, config.start_frame, &track))
            .collect();
        let mut clip_shift_m = Vector3::zeros();
        if config.recentre {
            clip_shift_m = recentre(&mut track, &renderer_frames);
        }
        let mut warnings = Vec::new();
        let avatar = match &config.avatar {
            AvatarChoice::Capsules => Avatar::Capsule(CapsuleAvatar::default()),
            AvatarChoice::Mesh(dir) => Avatar::Mesh(Box::new(MeshAvatar::load(dir)?)),
            AvatarChoice::MeshOrCapsules(dir) => match MeshAvatar::load(dir) {
                Ok(m) => Avatar::Mesh(Box::new(m)),
                Err(e) => {
                    warnings.push(format!(
                        "MakeHuman avatar not loaded ({e}); drawing the capsule avatar instead. \
                         The mesh lives in ../shared/data/avatar/makehuman next to the repository."
                    ));
                    Avatar::Capsule(CapsuleAvatar::default())
                }
            },
        };
        let fit = avatar.fit(&track.frames[config.start_frame..]);
        if config.place_on_floor {
            let floor_shift_m = -sole_height_m(&avatar, &fit, &track, &renderer_frames);
            clip_shift_m.z = floor_shift_m;
            for d in &mut track.frames {
                for p in &mut d.joints.positions {
                    p.z += floor_shift_m;
                }
                for toe in [&mut d.left_toe, &mut d.right_toe].into_iter().flatten() {
                    toe.z += floor_shift_m;
                }
            }
        }
        let contexts = rig
            .cameras
            .par_iter()
            .map(|camera| {
                let m = camera.camera_from_world.to_homogeneous();
                let matrix = [0, 1, 2].map(|r| [m[(r, 0)], m[(r, 1)], m[(r, 2)], m[(r, 3)]]);
                CameraContext {
                    camera: camera.clone(),
                    matrix,
                    max_r2: monotonic_radius2(camera),
                    plate: render_background(camera, &config.room),
                    target: RasterTarget::new(camera.width as usize, camera.height as usize),
                    screen: Vec::new(),
                    box_screen: Vec::new(),
                }
            })
            .collect();
        let to_light =
            config.light.direction_to_light.try_normalize(1e-9).unwrap_or(Vector3::z()).cast::<f32>();
        let box_mesh = config.distractor.as_ref().map(|d| {
            let (p, n, t) = box_mesh(d);
            let colours = n.iter().map(|n| shade(&d.albedo, n, &to_light, &config.light)).collect();
            (p, colours, t)
        });
        Ok(Self {
            noise: NoiseField::new(config.noise_sigma_levels, config.seed),
            config,
            rig,
            avatar,
            track,
            fit,
            clip_shift_m,
            frame_count,
            fps,
            contexts,
            posed: PosedMesh::default(),
            colours: Vec::new(),
            shadow: ShadowMap::default(),
            box_mesh,
            warnings,
        })
    }

    /// The camera rig.
    pub fn rig(&self) -> &CameraRig {
        &self.rig
    }

    /// The configuration.
    pub fn config(&self) -> &SynthConfig {
        &self.config
    }

    /// Number of frame sets.
    pub fn frame_count(&self) -> usize {
        self.frame_count
    }

    /// Output frame rate, frames per second.
    pub fn fps(&self) -> f64 {
        self.fps
    }

    /// Which avatar is drawn.
    pub fn avatar(&self) -> &Avatar {
        &self.avatar
    }

    /// How the avatar was fitted to the clip (body scale, neutral head direction).
    pub fn avatar_fit(&self) -> &AvatarFit {
        &self.fit
    }

    /// The translation applied to the clip (and its truth) by [`SynthConfig::recentre`]
    /// (x, y) and [`SynthConfig::place_on_floor`] (z), metres: truth = clip joints + this.
    pub fn clip_shift_m(&self) -> Vector3<f64> {
        self.clip_shift_m
    }

    /// Messages for the user (e.g. the mesh avatar fell back to capsules).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// Timestamp of frame set `index`.
    pub fn timestamp(&self, index: usize) -> Timestamp {
        Timestamp::from_secs(index as f64 / self.fps)
    }

    /// The clip frame shown at frame set `index` (nearest in time).
    pub fn clip_frame(&self, index: usize) -> usize {
        clip_frame_at(index, self.config.fps.is_none(), self.fps, self.config.start_frame, &self.track)
    }

    /// Ground truth of frame set `index`.
    pub fn truth(&self, index: usize) -> Result<JointPositions, SynthError> {
        self.check(index)?;
        Ok(self.track.frames[self.clip_frame(index)].joints)
    }

    fn check(&self, index: usize) -> Result<(), SynthError> {
        if index >= self.frame_count {
            return Err(SynthError::FrameOutOfRange { frame: index, count: self.frame_count });
        }
        Ok(())
    }

    /// A frame with buffers of the right sizes, to pass to [`Self::render_into`].
    pub fn blank_frame(&self) -> RenderedFrame {
        RenderedFrame {
            frame_set: FrameSet {
                index: 0,
                timestamp: Timestamp::default(),
                images: self
                    .rig
                    .cameras
                    .iter()
                    .map(|c| RgbImage::new(c.width as usize, c.height as usize))
                    .collect(),
            },
            masks: self.rig.cameras.iter().map(|c| Mask::new(c.width as usize, c.height as usize)).collect(),
            truth: JointPositions::zeros(),
            clip_frame: 0,
        }
    }

    /// Renders frame set `index` into a new frame.
    pub fn render(&mut self, index: usize) -> Result<RenderedFrame, SynthError> {
        let mut frame = self.blank_frame();
        self.render_into(index, &mut frame)?;
        Ok(frame)
    }

    /// Renders frame set `index` into `frame`, reusing its buffers (see [`Self::blank_frame`]).
    pub fn render_into(&mut self, index: usize, frame: &mut RenderedFrame) -> Result<(), SynthError> {
        self.check(index)?;
        let clip_frame = self.clip_frame(index);
        let t_secs = index as f64 / self.fps;
        let drive = self.track.frames[clip_frame];
        self.avatar.pose(&drive, &self.fit, &mut self.posed);
        let light = self.config.light;
        let to_light = light.direction_to_light.try_normalize(1e-9).unwrap_or(Vector3::z());
        let l32 = to_light.cast::<f32>();
        self.colours.clear();
        self.colours.extend(
            self.posed.albedo.iter().zip(&self.posed.normals).map(|(a, n)| shade(a, n, &l32, &light)),
        );
        if self.config.hide_hand_skin_frames.is_some_and(|(start, end)| (start..end).contains(&index)) {
            use voxtrack_core::CanonicalJoint as CJ;
            let joint = |j: CJ| drive.joints.get(j).cast::<f32>();
            let (head, left, right) = (joint(CJ::Head), joint(CJ::LWrist), joint(CJ::RWrist));
            for ((albedo, p), (colour, n)) in self
                .posed
                .albedo
                .iter()
                .zip(&self.posed.positions)
                .zip(self.colours.iter_mut().zip(&self.posed.normals))
            {
                let to_head = (p - head).norm_squared();
                if *albedo == SKIN_RGB && (p - left).norm_squared().min((p - right).norm_squared()) < to_head
                {
                    *colour = shade(&SHIRT_RGB, n, &l32, &light);
                }
            }
        }
        let shadow_strength = self.config.shadow.map(|spec| spec.strength.clamp(0.0, 1.0));
        let distractor = match (&self.box_mesh, &self.config.distractor) {
            (Some(m), Some(d)) if t_secs >= d.appear_at_secs => Some(m),
            _ => None,
        };
        let gain = self.config.drift.gain(t_secs);
        let cull = self.avatar.cull();
        self.ensure_frame_shape(frame);
        let (posed, colours, noise, seed) = (&self.posed, &self.colours, &self.noise, self.config.seed);
        let (contexts, shadow_map) = (&mut self.contexts, &mut self.shadow);
        // Phase 1: the floor shadow (one task) alongside projection and rasterization (one
        // task per camera).
        rayon::join(
            || {
                if shadow_strength.is_some() {
                    shadow_map.build(posed, &to_light);
                }
            },
            || {
                contexts.par_iter_mut().for_each(|ctx| {
                    let mut screen = std::mem::take(&mut ctx.screen);
                    ctx.project_all(&posed.positions, colours, &mut screen);
                    ctx.target.clear();
                    draw_triangles(&mut ctx.target, &screen, &posed.triangles, ID_PERSON, cull);
                    ctx.screen = screen;
                    if let Some((positions, box_colours, triangles)) = distractor {
                        let mut screen = std::mem::take(&mut ctx.box_screen);
                        ctx.project_all(positions, box_colours, &mut screen);
                        draw_triangles(
                            &mut ctx.target,
                            &screen,
                            triangles,
                            ID_DISTRACTOR,
                            Cull::BackFacesOfCcwMesh,
                        );
                        ctx.box_screen = screen;
                    }
                })
            },
        );
        // Phase 2: compose the images and pack the masks.
        let shadow = shadow_strength.map(|strength| (&*shadow_map, strength));
        contexts
            .par_iter_mut()
            .zip(frame.frame_set.images.par_iter_mut().zip(frame.masks.par_iter_mut()))
            .enumerate()
            .for_each(|(cam, (ctx, (image, mask)))| {
                let key = stream_key(seed, STREAM_FRAMES, index as u64, cam as u64);
                composite(ctx, gain, noise, key, shadow, image.as_raw_mut());
                mask_from_ids(&ctx.target.id, ctx.target.width(), mask);
            });
        frame.frame_set.index = index;
        frame.frame_set.timestamp = self.timestamp(index);
        frame.truth = drive.joints;
        frame.clip_frame = clip_frame;
        Ok(())
    }

    fn ensure_frame_shape(&self, frame: &mut RenderedFrame) {
        let ok = frame.frame_set.images.len() == self.rig.len()
            && frame.masks.len() == self.rig.len()
            && self.rig.cameras.iter().zip(&frame.frame_set.images).zip(&frame.masks).all(|((c, i), m)| {
                i.width() == c.width as usize
                    && i.height() == c.height as usize
                    && m.width() == c.width as usize
                    && m.height() == c.height as usize
            });
        if !ok {
            *frame = self.blank_frame();
        }
    }

    /// The empty-room plates, one per camera: the same lighting (gain at t = 0) and noise
    /// model as the frames, with their own noise draw, no person, shadow or distractor.
    pub fn background_plates(&mut self) -> Vec<RgbImage> {
        let gain = self.config.drift.gain(0.0);
        let (noise, seed) = (&self.noise, self.config.seed);
        self.contexts
            .par_iter_mut()
            .enumerate()
            .map(|(cam, ctx)| {
                ctx.target.clear();
                let mut image = RgbImage::new(ctx.target.width(), ctx.target.height());
                composite(
                    ctx,
                    gain,
                    noise,
                    stream_key(seed, STREAM_PLATES, 0, cam as u64),
                    None,
                    image.as_raw_mut(),
                );
                image
            })
            .collect()
    }

    /// Iterates over all frame sets in order (each a fresh [`RenderedFrame`]).
    pub fn frames(&mut self) -> impl Iterator<Item = Result<RenderedFrame, SynthError>> + '_ {
        (0..self.frame_count).map(move |k| self.render(k))
    }

    /// The raw depth / id buffers of the last rendered frame for camera `cam` (for tests and
    /// debugging).
    pub fn raster_target(&self, cam: usize) -> Option<&RasterTarget> {
        self.contexts.get(cam).map(|c| &c.target)
    }

    /// The last posed avatar mesh (world metres).
    pub fn posed_mesh(&self) -> &PosedMesh {
        &self.posed
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use proptest::prelude::*;

    fn context() -> CameraContext {
        let rig = RigSpec::default().build().unwrap();
        let camera = rig.cameras[1].clone();
        let m = camera.camera_from_world.to_homogeneous();
        CameraContext {
            matrix: [0, 1, 2].map(|r| [m[(r, 0)], m[(r, 1)], m[(r, 2)], m[(r, 3)]]),
            max_r2: monotonic_radius2(&camera),
            plate: render_background(
                &RigSpec { width_px: 4, height_px: 3, ..RigSpec::default() }.build().unwrap().cameras[0],
                &RoomSpec::default(),
            ),
            target: RasterTarget::new(4, 3),
            screen: Vec::new(),
            box_screen: Vec::new(),
            camera,
        }
    }

    proptest! {
        /// Mesh vertices are projected exactly as `Camera::project` does (distortion included).
        #[test]
        fn vertex_projection_is_camera_project(x in -2.0f32..2.0, y in -2.0f32..2.0, z in 0.0f32..2.2) {
            let ctx = context();
            let p = Point3::new(x, y, z);
            let reference = ctx.camera.project(&p.cast::<f64>());
            match (ctx.project(&p), reference) {
                (Some((px, py, inv_z)), Some(r)) => {
                    prop_assert!((px - r.x).abs() < 1e-9 && (py - r.y).abs() < 1e-9);
                    let depth = (ctx.camera.camera_from_world * p.cast::<f64>()).z;
                    prop_assert!((inv_z * depth - 1.0).abs() < 1e-12);
                }
                (None, _) => {} // nearer than the near plane or past the lens fold
                (Some(_), None) => prop_assert!(false, "projected a point Camera::project refuses"),
            }
        }
    }

    /// The three-pass composite equals the plain per-pixel formula, with the person, the
    /// distractor and the shadow in view, at several gains and noise offsets.
    #[test]
    fn composite_matches_reference() {
        let config = SynthConfig {
            rig: RigSpec::default().with_image_size(160, 120),
            avatar: AvatarChoice::Capsules,
            distractor: Some(DistractorSpec { appear_at_secs: 0.0, ..DistractorSpec::default() }),
            ..SynthConfig::default()
        };
        let track = crate::clip_track_from_motion(&crate::demo_choreography()).unwrap();
        let mut r = SceneRenderer::new(config, track).unwrap();
        for (k, gain) in [(0, 1.0), (150, 0.83), (400, 1.19)] {
            r.render(k).unwrap();
            let shadow = Some((&r.shadow, 0.4));
            for (cam, ctx) in r.contexts.iter().enumerate() {
                assert!(ctx.target.id.contains(&ID_PERSON));
                let key = stream_key(3, STREAM_FRAMES, k as u64, cam as u64);
                let mut fast = vec![0u8; 160 * 120 * 3];
                let mut reference = fast.clone();
                composite(ctx, gain, &r.noise, key, shadow, &mut fast);
                composite_reference(ctx, gain, &r.noise, key, shadow, &mut reference);
                assert!(fast == reference, "frame {k} camera {cam}");
            }
        }
    }

    #[test]
    fn every_clip_frame_is_used_at_the_native_rate() {
        let mut track = crate::clip_track_from_motion(&crate::demo_choreography()).unwrap();
        track.frames.truncate(10);
        track.frame_time_secs = 0.0083333; // as CMU files print 1/120 s
        let config = SynthConfig {
            rig: RigSpec::default().with_image_size(8, 6),
            avatar: AvatarChoice::Capsules,
            ..SynthConfig::default()
        };
        let r = SceneRenderer::new(config.clone(), track.clone()).unwrap();
        assert_eq!((r.frame_count(), r.fps(), r.clip_frame(9)), (10, 120.0, 9));
        let r = SceneRenderer::new(SynthConfig { fps: Some(40.0), ..config }, track).unwrap();
        assert_eq!((r.frame_count(), r.clip_frame(1), r.clip_frame(3)), (4, 3, 9));
    }

    #[test]
    fn drift_has_the_configured_amplitude_and_period() {
        let d = DriftSpec::default();
        assert!((d.gain(0.0) - 1.0).abs() < 1e-12);
        assert!((d.gain(2.5) - 1.2).abs() < 1e-12);
        assert!((d.gain(7.5) - 0.8).abs() < 1e-12);
        assert!((d.gain(10.0) - 1.0).abs() < 1e-9);
    }
}
