//! A seeded synthetic scene for tests and benchmarks: a body made of capsules, a ring of
//! cameras, ray-cast silhouettes and the voxelized ground truth.
//!
//! This is the crate's own stand-in until `voxtrack-synth` renders real masks.

use nalgebra::{Isometry3, Matrix3, Point2, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use voxtrack_camera::{Camera, CameraRig, Distortion, Intrinsics};
use voxtrack_core::Mask;

use crate::{Occupancy, VoxelGrid};

/// Height of the ring cameras' centres, metres.
pub const RING_CAMERA_HEIGHT_M: f64 = 2.0;
/// The point the ring cameras look at, metres.
pub const RING_LOOK_AT_M: [f64; 3] = [0.0, 0.0, 0.9];
/// Ring radius used by the benchmarks, metres.
pub const BENCH_RING_RADIUS_M: f64 = 3.5;
/// VGA image size and focal length used by the benchmarks.
pub const BENCH_WIDTH_PX: u32 = 640;
/// VGA height.
pub const BENCH_HEIGHT_PX: u32 = 480;
/// Focal length, pixels.
pub const BENCH_FOCAL_PX: f64 = 500.0;
/// Random joint jitter of the synthetic body, metres.
const BODY_JITTER_M: f64 = 0.04;

/// A camera at `centre_m` looking at `target_m`, z up, OpenCV axes, no distortion, principal
/// point at the image centre.
pub fn look_at_camera(
    name: &str,
    centre_m: Point3<f64>,
    target_m: Point3<f64>,
    width: u32,
    height: u32,
    focal_px: f64,
) -> Camera {
    let forward = (target_m - centre_m).normalize();
    let mut right = forward.cross(&Vector3::z());
    if right.norm() < 1e-9 {
        right = Vector3::x();
    }
    let right = right.normalize();
    let down = forward.cross(&right);
    let m = Matrix3::from_rows(&[right.transpose(), down.transpose(), forward.transpose()]);
    let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m));
    let t = -(rotation * centre_m.coords);
    Camera {
        name: name.to_string(),
        width,
        height,
        intrinsics: Intrinsics {
            fx_px: focal_px,
            fy_px: focal_px,
            cx_px: (f64::from(width) - 1.0) / 2.0,
            cy_px: (f64::from(height) - 1.0) / 2.0,
            skew_px: 0.0,
        },
        distortion: Distortion::default(),
        camera_from_world: Isometry3::from_parts(Translation3::from(t), rotation),
    }
}

/// `n` cameras evenly spaced on a horizontal ring of `radius_m` around the z axis, at
/// [`RING_CAMERA_HEIGHT_M`], looking at [`RING_LOOK_AT_M`].
pub fn ring_rig(n: usize, radius_m: f64, width: u32, height: u32, focal_px: f64) -> CameraRig {
    arc_rig(n, radius_m, std::f64::consts::TAU, width, height, focal_px)
}

/// `n` cameras on an arc of `arc_rad` of that ring, `arc_rad / n` apart. With `arc_rad = π`
/// no two cameras face each other: opposite cameras see nearly the same silhouette, so half a
/// ring gives `n` distinct view directions where a full ring gives `n / 2`.
pub fn arc_rig(n: usize, radius_m: f64, arc_rad: f64, width: u32, height: u32, focal_px: f64) -> CameraRig {
    let target = Point3::from(RING_LOOK_AT_M);
    CameraRig::new(
        (0..n)
            .map(|c| {
                let a = arc_rad * c as f64 / n as f64 + 0.3;
                let centre = Point3::new(radius_m * a.cos(), radius_m * a.sin(), RING_CAMERA_HEIGHT_M);
                look_at_camera(&format!("cam{c:02}"), centre, target, width, height, focal_px)
            })
            .collect(),
    )
}

/// A capsule: the points within `radius_m` of the segment `a_m`–`b_m`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Capsule {
    /// One end of the axis, metres.
    pub a_m: Point3<f64>,
    /// The other end, metres.
    pub b_m: Point3<f64>,
    /// Radius, metres.
    pub radius_m: f64,
}

impl Capsule {
    /// Whether a point is inside.
    pub fn contains(&self, p: &Point3<f64>) -> bool {
        let ab = self.b_m - self.a_m;
        let t = ((p - self.a_m).dot(&ab) / ab.norm_squared().max(f64::MIN_POSITIVE)).clamp(0.0, 1.0);
        (self.a_m + ab * t - p).norm() <= self.radius_m
    }

    /// Whether the half-line `origin + s * dir` (s ≥ 0, `dir` unit) passes within the radius.
    pub fn hit_by_ray(&self, origin: &Point3<f64>, dir: &Vector3<f64>) -> bool {
        // Closest points between the ray and the segment (Eberly's segment–segment distance,
        // with the ray as a long segment).
        const RAY_LENGTH_M: f64 = 1e3;
        let d1 = dir * RAY_LENGTH_M;
        let d2 = self.b_m - self.a_m;
        let r = origin - self.a_m;
        let (a, e, f) = (d1.dot(&d1), d2.dot(&d2), d2.dot(&r));
        let c = d1.dot(&r);
        let b = d1.dot(&d2);
        let denom = a * e - b * b;
        let mut s = if denom > 1e-12 { ((b * f - c * e) / denom).clamp(0.0, 1.0) } else { 0.0 };
        let mut t = if e > 1e-12 { (b * s + f) / e } else { 0.0 };
        if t < 0.0 {
            t = 0.0;
            s = (-c / a).clamp(0.0, 1.0);
        } else if t > 1.0 {
            t = 1.0;
            s = ((b - c) / a).clamp(0.0, 1.0);
        }
        let p1 = origin + d1 * s;
        let p2 = self.a_m + d2 * t;
        (p1 - p2).norm() <= self.radius_m
    }
}

/// A standing body about 1.75 m tall made of 16 capsules (torso, neck, head, arms, legs, feet),
/// arms slightly away from the body, its joints jittered by `seed` and turned about z.
pub fn body_capsules(seed: u64) -> Vec<Capsule> {
    let mut rng = SplitMix64(seed);
    let yaw = rng.unit() * std::f64::consts::TAU;
    let turn = Rotation3::from_axis_angle(&Vector3::z_axis(), yaw);
    let mut jitter = |p: [f64; 3]| -> Point3<f64> {
        let j = Vector3::new(rng.signed(), rng.signed(), rng.signed()) * BODY_JITTER_M;
        turn * (Point3::from(p) + j)
    };
    let mut out = Vec::new();
    let mut cap = |a: Point3<f64>, b: Point3<f64>, r: f64| out.push(Capsule { a_m: a, b_m: b, radius_m: r });
    let pelvis = jitter([0.0, 0.0, 0.95]);
    let chest = jitter([0.0, 0.0, 1.38]);
    cap(pelvis, chest, 0.15);
    let neck = jitter([0.0, 0.0, 1.50]);
    cap(chest, neck, 0.05);
    let head = jitter([0.0, 0.0, 1.63]);
    cap(head, head, 0.11);
    for side in [-1.0, 1.0] {
        let shoulder = jitter([0.2 * side, 0.0, 1.40]);
        let elbow = jitter([0.38 * side, 0.05, 1.15]);
        let wrist = jitter([0.50 * side, 0.12, 0.95]);
        cap(chest, shoulder, 0.06);
        cap(shoulder, elbow, 0.05);
        cap(elbow, wrist, 0.04);
        let hip = jitter([0.1 * side, 0.0, 0.92]);
        let knee = jitter([0.13 * side, 0.03, 0.50]);
        let ankle = jitter([0.14 * side, 0.0, 0.09]);
        let toe = jitter([0.14 * side, 0.15, 0.04]);
        cap(hip, knee, 0.075);
        cap(knee, ankle, 0.055);
        cap(ankle, toe, 0.04);
    }
    out
}

/// The ground truth: voxels whose centre is inside a capsule.
pub fn voxelize(grid: &VoxelGrid, capsules: &[Capsule]) -> Occupancy {
    let mut occ = Occupancy::new(grid);
    let [nx, ny, nz] = grid.resolution();
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let c = grid.centre(i, j, k);
                if capsules.iter().any(|cap| cap.contains(&c)) {
                    occ.set(i, j, k, true);
                }
            }
        }
    }
    occ
}

/// Silhouette of the capsules in `camera`: pixels whose centre ray passes through a capsule.
pub fn render_mask(camera: &Camera, capsules: &[Capsule]) -> Mask {
    let (w, h) = (camera.width as usize, camera.height as usize);
    let mut mask = Mask::new(w, h);
    // Only pixels inside the projected bounding box of the capsules' end spheres can be hit.
    let (mut x0, mut x1, mut y0, mut y1) =
        (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for cap in capsules {
        for end in [cap.a_m, cap.b_m] {
            for d in 0..8 {
                let o = Vector3::new(
                    if d & 1 == 0 { -1.0 } else { 1.0 },
                    if d & 2 == 0 { -1.0 } else { 1.0 },
                    if d & 4 == 0 { -1.0 } else { 1.0 },
                ) * cap.radius_m;
                match camera.project(&(end + o)) {
                    Some(p) => {
                        x0 = x0.min(p.x);
                        x1 = x1.max(p.x);
                        y0 = y0.min(p.y);
                        y1 = y1.max(p.y);
                    }
                    None => {
                        (x0, x1, y0, y1) = (0.0, w as f64, 0.0, h as f64);
                    }
                }
            }
        }
    }
    let clamp = |v: f64, n: usize| (v.max(0.0) as usize).min(n);
    let (xa, xb, ya, yb) = (clamp(x0 - 2.0, w), clamp(x1 + 3.0, w), clamp(y0 - 2.0, h), clamp(y1 + 3.0, h));
    let world_from_camera = camera.world_from_camera();
    let origin = camera.centre();
    for y in ya..yb {
        for x in xa..xb {
            let dir = world_from_camera * camera.unproject(&Point2::new(x as f64, y as f64));
            if capsules.iter().any(|cap| cap.hit_by_ray(&origin, &dir)) {
                mask.set(x, y, true);
            }
        }
    }
    mask
}

/// Sets the pixel of every full voxel's centre in `mask`, so that the mask is "exact" for
/// that voxelization: carving it on the same grid keeps every one of those voxels.
pub fn splat_voxel_centres(camera: &Camera, grid: &VoxelGrid, occ: &Occupancy, mask: &mut Mask) {
    for [i, j, k] in occ.iter() {
        if let Some(p) = camera.project(&grid.centre(i, j, k))
            && camera.contains(&p)
        {
            mask.set((p.x + 0.5).floor() as usize, (p.y + 0.5).floor() as usize, true);
        }
    }
}

/// A synthetic scene: rig, grid, one mask per camera and the voxelized body.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The cameras.
    pub rig: CameraRig,
    /// The default workspace at the scene's resolution.
    pub grid: VoxelGrid,
    /// One silhouette per camera: ray-cast capsules, plus the truth's voxel centres (so the
    /// masks are exact for `truth`).
    pub masks: Vec<Mask>,
    /// The body voxelized on `grid`.
    pub truth: Occupancy,
    /// The body.
    pub capsules: Vec<Capsule>,
}

/// The benchmark scene: `cameras` VGA cameras (f = 500 px) on a 3.5 m ring, the default
/// 2.5 × 2.5 × 2.2 m workspace at `resolution`³, the body of [`body_capsules`]`(seed)`.
pub fn scene(cameras: usize, resolution: usize, seed: u64) -> Result<Scene, crate::HullError> {
    scene_on_arc(cameras, resolution, seed, std::f64::consts::TAU)
}

/// As [`scene`], with the cameras on an arc of `arc_rad` (see [`arc_rig`]).
pub fn scene_on_arc(
    cameras: usize,
    resolution: usize,
    seed: u64,
    arc_rad: f64,
) -> Result<Scene, crate::HullError> {
    let rig = arc_rig(cameras, BENCH_RING_RADIUS_M, arc_rad, BENCH_WIDTH_PX, BENCH_HEIGHT_PX, BENCH_FOCAL_PX);
    let grid = VoxelGrid::default_workspace(resolution)?;
    let capsules = body_capsules(seed);
    let truth = voxelize(&grid, &capsules);
    let masks = rig
        .cameras
        .iter()
        .map(|cam| {
            let mut m = render_mask(cam, &capsules);
            splat_voxel_centres(cam, &grid, &truth, &mut m);
            m
        })
        .collect();
    Ok(Scene { rig, grid, masks, truth, capsules })
}

/// A small seeded generator (SplitMix64), so scenes need no extra dependency.
#[derive(Debug, Clone)]
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [−1, 1).
    pub fn signed(&mut self) -> f64 {
        self.unit() * 2.0 - 1.0
    }
}
