//! The static room: a tiled floor, four walls with a door, pictures and a window, a ceiling.
//!
//! Each camera's empty-room image (its *background plate*) is ray-cast once per pixel
//! (2 × 2 supersampled) when a scene is built. Viewing rays come from
//! [`voxtrack_camera::Camera::ray_in_world`] (the exact inverse of `project`) on a grid of
//! every [`RAY_GRID_STEP_PX`] pixels and are interpolated bilinearly in between: the inverse
//! lens map is smooth, and the error is far below a pixel for the mild distortion used here.

use crate::noise::{mix64, unit_from_hash, value_noise};
use nalgebra::{Point2, Point3, Vector3};
use rayon::prelude::*;
use voxtrack_camera::Camera;

/// Spacing of the grid of exactly unprojected rays, pixels.
pub const RAY_GRID_STEP_PX: usize = 8;
/// Grout line half-width between floor tiles, metres.
const GROUT_HALF_WIDTH_M: f64 = 0.006;
/// Width of the grout's soft edge, metres (anti-aliasing).
const GROUT_SOFT_EDGE_M: f64 = 0.005;
/// Height of the skirting board along the walls, metres.
const SKIRTING_HEIGHT_M: f64 = 0.12;

/// The room's size and texture seed. The room is centred on the world origin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoomSpec {
    /// Walls at x = ±half_size_m and y = ±half_size_m, metres.
    pub half_size_m: f64,
    /// Ceiling height, metres.
    pub wall_height_m: f64,
    /// Floor tile side, metres.
    pub tile_size_m: f64,
    /// Seed of the procedural textures (independent of the noise seed).
    pub texture_seed: u64,
}

impl Default for RoomSpec {
    fn default() -> Self {
        Self { half_size_m: 4.5, wall_height_m: 3.0, tile_size_m: 0.5, texture_seed: 0x0000_F100_0A11 }
    }
}

/// One camera's view of the empty room.
#[derive(Debug, Clone, PartialEq)]
pub struct BackgroundPlate {
    width: usize,
    height: usize,
    /// Linear RGB albedo × lighting at t = 0, 0–255, row-major.
    pub colour: Vec<[u8; 3]>,
    /// World (x, y) of the floor seen at each pixel centre, metres; NaN where the pixel sees a
    /// wall or the ceiling (used to draw cast shadows).
    pub floor_xy_m: Vec<[f32; 2]>,
}

impl BackgroundPlate {
    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }
    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Surface {
    Floor,
    /// Wall number 0..4 (x = +R, y = +R, x = −R, y = −R) and the coordinate along it.
    Wall(usize, f64),
    Ceiling,
}

fn intersect(room: &RoomSpec, origin: &Point3<f64>, dir: &Vector3<f64>) -> Option<(Point3<f64>, Surface)> {
    let r = room.half_size_m;
    let mut best: Option<(f64, Surface)> = None;
    let mut consider = |t: f64, s: Surface| {
        if t > 0.0 && t.is_finite() && best.is_none_or(|(bt, _)| t < bt) {
            best = Some((t, s));
        }
    };
    if dir.z < 0.0 {
        consider(-origin.z / dir.z, Surface::Floor);
    } else if dir.z > 0.0 {
        consider((room.wall_height_m - origin.z) / dir.z, Surface::Ceiling);
    }
    if dir.x > 0.0 {
        consider((r - origin.x) / dir.x, Surface::Wall(0, 0.0));
    } else if dir.x < 0.0 {
        consider((-r - origin.x) / dir.x, Surface::Wall(2, 0.0));
    }
    if dir.y > 0.0 {
        consider((r - origin.y) / dir.y, Surface::Wall(1, 0.0));
    } else if dir.y < 0.0 {
        consider((-r - origin.y) / dir.y, Surface::Wall(3, 0.0));
    }
    let (t, surface) = best?;
    let p = origin + dir * t;
    let surface = match surface {
        // Coordinate along the wall, increasing counter-clockwise seen from above.
        Surface::Wall(0, _) => Surface::Wall(0, p.y),
        Surface::Wall(1, _) => Surface::Wall(1, -p.x),
        Surface::Wall(2, _) => Surface::Wall(2, -p.y),
        Surface::Wall(k, _) => Surface::Wall(k, p.x),
        s => s,
    };
    Some((p, surface))
}

fn smoothstep(e0: f64, e1: f64, x: f64) -> f64 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

fn lerp3(a: [f64; 3], b: [f64; 3], t: f64) -> [f64; 3] {
    [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t, a[2] + (b[2] - a[2]) * t]
}

fn scale3(a: [f64; 3], k: f64) -> [f64; 3] {
    [a[0] * k, a[1] * k, a[2] * k]
}

/// Whether (s, z) on a wall is inside the rectangle [s0, s1] × [z0, z1], and how far inside
/// (metres to the nearest side; negative outside).
fn inside_rect(s: f64, z: f64, s0: f64, s1: f64, z0: f64, z1: f64) -> f64 {
    (s - s0).min(s1 - s).min(z - z0).min(z1 - z)
}

fn floor_colour(room: &RoomSpec, x: f64, y: f64) -> [f64; 3] {
    let key = room.texture_seed;
    let tile = room.tile_size_m;
    let (u, v) = (x / tile, y / tile);
    let (iu, iv) = (u.floor(), v.floor());
    let (fu, fv) = (u - iu, v - iv);
    let edge_m = fu.min(1.0 - fu).min(fv).min(1.0 - fv) * tile;
    let tile_hash = mix64(key ^ mix64((iu as i64) as u64 ^ ((iv as i64) as u64).rotate_left(29)));
    let checker = if (iu as i64 + iv as i64).rem_euclid(2) == 0 { 1.0 } else { 0.9 };
    let tile_gain = checker * (0.92 + 0.14 * unit_from_hash(tile_hash));
    let speckle = 0.9 + 0.2 * value_noise(key ^ 1, x * 40.0, y * 40.0);
    let mottle = 0.9 + 0.2 * value_noise(key ^ 2, x * 3.0, y * 3.0);
    let base = [172.0, 160.0, 142.0];
    let tile_rgb = scale3(base, tile_gain * speckle * mottle);
    let grout = [92.0, 88.0, 84.0];
    let g = smoothstep(GROUT_HALF_WIDTH_M, GROUT_HALF_WIDTH_M + GROUT_SOFT_EDGE_M, edge_m);
    // Lamps above the centre: the floor darkens towards the walls.
    let r2 = (x * x + y * y) / (room.half_size_m * room.half_size_m);
    scale3(lerp3(grout, tile_rgb, g), 1.0 - 0.25 * r2.min(1.0))
}

/// A framed rectangle on a wall: along-wall span, height span (metres), frame and inner colour.
type WallFeature = (f64, f64, f64, f64, [f64; 3], [f64; 3]);

fn wall_colour(room: &RoomSpec, wall: usize, s: f64, z: f64) -> [f64; 3] {
    const WALLS: [[f64; 3]; 4] =
        [[170.0, 186.0, 200.0], [206.0, 192.0, 166.0], [176.0, 196.0, 172.0], [204.0, 180.0, 178.0]];
    const WALL_LIGHT: [f64; 4] = [1.0, 0.92, 0.86, 0.95];
    let key = room.texture_seed ^ (wall as u64 + 10);
    let plaster =
        0.93 + 0.1 * value_noise(key, s * 2.0, z * 2.0) + 0.04 * value_noise(key ^ 3, s * 25.0, z * 25.0);
    let mut rgb = scale3(WALLS[wall % 4], plaster);
    let soft = |d: f64| smoothstep(-0.004, 0.004, d);
    // Furniture of the walls: door, pictures, a window, a whiteboard.
    let features: &[WallFeature] = match wall % 4 {
        0 => &[
            (-1.6, -0.4, 1.2, 1.9, [40.0, 40.0, 44.0], [62.0, 96.0, 150.0]),
            (1.0, 2.6, 0.9, 1.9, [210.0, 210.0, 205.0], [238.0, 238.0, 232.0]),
        ],
        1 => &[(1.0, 1.95, 0.0, 2.1, [96.0, 70.0, 48.0], [128.0, 94.0, 62.0])],
        2 => &[
            (-0.6, 0.7, 1.3, 1.85, [30.0, 30.0, 30.0], [160.0, 70.0, 52.0]),
            (1.6, 2.2, 1.2, 2.0, [50.0, 50.0, 50.0], [205.0, 170.0, 70.0]),
        ],
        _ => &[(-2.2, -0.4, 1.0, 2.3, [236.0, 236.0, 236.0], [214.0, 226.0, 238.0])],
    };
    for &(s0, s1, z0, z1, frame, inner) in features {
        let d = inside_rect(s, z, s0, s1, z0, z1);
        if d > -0.01 {
            rgb = lerp3(rgb, frame, soft(d));
            rgb = lerp3(rgb, scale3(inner, plaster), soft(d - 0.05));
        }
    }
    if z < SKIRTING_HEIGHT_M + 0.01 {
        rgb = lerp3(rgb, [84.0, 70.0, 58.0], soft(SKIRTING_HEIGHT_M - z));
    }
    // Light from the ceiling lamps: brighter near the top, dimmer in the corners.
    let along = (s / room.half_size_m).abs().min(1.0);
    scale3(rgb, WALL_LIGHT[wall % 4] * (0.82 + 0.12 * z / room.wall_height_m) * (1.0 - 0.12 * along * along))
}

fn surface_colour(room: &RoomSpec, p: &Point3<f64>, surface: Surface) -> [f64; 3] {
    match surface {
        Surface::Floor => floor_colour(room, p.x, p.y),
        Surface::Wall(k, s) => wall_colour(room, k, s, p.z),
        Surface::Ceiling => {
            let panel = ((p.x + 10.0) % 1.2 < 0.6) ^ ((p.y + 10.0) % 1.2 < 0.6);
            if panel { [228.0, 228.0, 222.0] } else { [212.0, 212.0, 206.0] }
        }
    }
}

/// Exactly unprojected ray directions on a coarse grid, interpolated bilinearly.
struct RayGrid {
    cols: usize,
    rows: usize,
    dirs: Vec<Vector3<f64>>,
}

impl RayGrid {
    fn new(camera: &Camera) -> Self {
        let (w, h) = (camera.width as usize, camera.height as usize);
        let cols = (w.saturating_sub(1)).div_ceil(RAY_GRID_STEP_PX) + 2;
        let rows = (h.saturating_sub(1)).div_ceil(RAY_GRID_STEP_PX) + 2;
        let world_from_camera = camera.world_from_camera();
        let mut dirs = Vec::with_capacity(cols * rows);
        for r in 0..rows {
            for c in 0..cols {
                let pixel = Point2::new((c * RAY_GRID_STEP_PX) as f64, (r * RAY_GRID_STEP_PX) as f64);
                let n = camera.undistorted_normalized(&pixel);
                dirs.push(world_from_camera * Vector3::new(n.x, n.y, 1.0));
            }
        }
        Self { cols, rows, dirs }
    }

    fn at(&self, x: f64, y: f64) -> Vector3<f64> {
        let step = RAY_GRID_STEP_PX as f64;
        let gx = (x / step).clamp(0.0, (self.cols - 1) as f64 - 1e-9);
        let gy = (y / step).clamp(0.0, (self.rows - 1) as f64 - 1e-9);
        let (c, r) = (gx.floor() as usize, gy.floor() as usize);
        let (c1, r1) = ((c + 1).min(self.cols - 1), (r + 1).min(self.rows - 1));
        let (tx, ty) = (gx - c as f64, gy - r as f64);
        let d = |r: usize, c: usize| self.dirs[r * self.cols + c];
        (d(r, c) * (1.0 - tx) + d(r, c1) * tx) * (1.0 - ty) + (d(r1, c) * (1.0 - tx) + d(r1, c1) * tx) * ty
    }
}

/// Ray-casts one camera's view of the empty room.
pub fn render_background(camera: &Camera, room: &RoomSpec) -> BackgroundPlate {
    const SUBSAMPLE_OFFSETS_PX: [(f64, f64); 4] =
        [(-0.25, -0.25), (0.25, -0.25), (-0.25, 0.25), (0.25, 0.25)];
    let (width, height) = (camera.width as usize, camera.height as usize);
    let grid = RayGrid::new(camera);
    let origin = camera.centre();
    let mut colour = vec![[0u8; 3]; width * height];
    let mut floor_xy_m = vec![[f32::NAN; 2]; width * height];
    colour.par_chunks_mut(width.max(1)).zip(floor_xy_m.par_chunks_mut(width.max(1))).enumerate().for_each(
        |(y, (colour_row, floor_row))| {
            for x in 0..width {
                let mut sum = [0.0; 3];
                for (dx, dy) in SUBSAMPLE_OFFSETS_PX {
                    let dir = grid.at(x as f64 + dx, y as f64 + dy);
                    if let Some((p, s)) = intersect(room, &origin, &dir) {
                        let c = surface_colour(room, &p, s);
                        sum = [sum[0] + c[0], sum[1] + c[1], sum[2] + c[2]];
                    }
                }
                colour_row[x] =
                    sum.map(|v| (v / SUBSAMPLE_OFFSETS_PX.len() as f64).round().clamp(0.0, 255.0) as u8);
                if let Some((p, Surface::Floor)) = intersect(room, &origin, &grid.at(x as f64, y as f64)) {
                    floor_row[x] = [p.x as f32, p.y as f32];
                }
            }
        },
    );
    BackgroundPlate { width, height, colour, floor_xy_m }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use crate::rig::RigSpec;

    #[test]
    fn floor_coordinates_agree_with_projection() {
        let rig =
            RigSpec { width_px: 160, height_px: 120, focal_px: 125.0, ..RigSpec::default() }.build().unwrap();
        let camera = &rig.cameras[0];
        let plate = render_background(camera, &RoomSpec::default());
        let mut checked = 0;
        for y in (0..120).step_by(7) {
            for x in (0..160).step_by(7) {
                let [fx, fy] = plate.floor_xy_m[y * 160 + x];
                if fx.is_nan() {
                    continue;
                }
                let p = camera.project(&Point3::new(f64::from(fx), f64::from(fy), 0.0)).unwrap();
                assert!((p.x - x as f64).abs() < 0.05 && (p.y - y as f64).abs() < 0.05, "{p:?} vs {x},{y}");
                checked += 1;
            }
        }
        assert!(checked > 50);
        // The bottom of the image sees the floor, the top sees walls.
        assert!(!plate.floor_xy_m[119 * 160 + 80][0].is_nan());
        assert!(plate.floor_xy_m[80][0].is_nan());
    }
}
