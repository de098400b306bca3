//! A z-buffered triangle rasterizer on the CPU, with a plain per-pixel reference.
//!
//! Vertices are given in distorted pixel coordinates (as [`voxtrack_camera::Camera::project`]
//! returns them) with their inverse camera depth `1/z` and an RGB colour. Edges between
//! projected vertices are drawn straight: the mesh triangles are a few pixels wide, so the
//! curvature that lens distortion would give a long edge is far below a pixel.
//!
//! # Coverage rule
//! Pixel centres are at integer coordinates. Vertex positions are snapped to 1/16 pixel and
//! the edge functions are evaluated in exact integer arithmetic; a pixel is covered when its
//! centre lies inside the triangle or on a top or left edge (the usual top-left rule, so two
//! triangles sharing an edge never both cover a pixel on it). Depth (`1/z`, interpolated
//! linearly in the image) and colour are interpolated from the same integer barycentrics by one
//! shared function, so the fast rasterizer and [`draw_triangles_reference`] agree bit for bit.
//! A pixel keeps the first triangle (in draw order) with the largest `1/z`.

/// Vertex positions are snapped to `1 / SUBPIXEL_STEPS` of a pixel.
pub const SUBPIXEL_STEPS: i64 = 16;
/// Projected coordinates beyond ±this many pixels make a triangle be skipped (keeps the
/// fixed-point products far inside `i64`).
pub const MAX_COORDINATE_PX: f32 = 1.0e5;

/// Id buffer value of pixels no triangle covers (the room background).
pub const ID_BACKGROUND: u8 = 0;
/// Id buffer value of the person.
pub const ID_PERSON: u8 = 1;
/// Id buffer value of the distractor object.
pub const ID_DISTRACTOR: u8 = 2;

/// A vertex after projection into one camera.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ScreenVertex {
    /// Distorted pixel column.
    pub x_px: f32,
    /// Distorted pixel row.
    pub y_px: f32,
    /// `1 / z` in the camera frame (1/metres); larger is nearer.
    pub inv_depth: f32,
    /// Shaded colour, 0–255 per channel.
    pub colour: [f32; 3],
    /// `false` when the vertex is behind the near plane or outside the range where the lens
    /// model is one-to-one; triangles using it are skipped.
    pub valid: bool,
}

/// Which triangles to skip by their winding.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cull {
    /// Draw both sides.
    None,
    /// Skip triangles seen from behind, for meshes whose outside faces are counter-clockwise
    /// seen from outside (the OBJ convention).
    BackFacesOfCcwMesh,
}

/// The buffers one camera's triangles are drawn into.
#[derive(Debug, Clone, PartialEq)]
pub struct RasterTarget {
    width: usize,
    height: usize,
    /// `1/z` of the nearest surface per pixel; 0 where nothing was drawn.
    pub inv_depth: Vec<f32>,
    /// Which object won the depth test per pixel ([`ID_BACKGROUND`] where none).
    pub id: Vec<u8>,
    /// Colour of the nearest surface per pixel (undefined where `id` is [`ID_BACKGROUND`]).
    pub colour: Vec<[u8; 3]>,
    /// Inclusive pixel box (x0, x1, y0, y1) containing every pixel drawn since the last
    /// [`RasterTarget::clear`], or `None`.
    drawn_box: Option<(usize, usize, usize, usize)>,
}

impl RasterTarget {
    /// Empty buffers for a `width × height` image.
    pub fn new(width: usize, height: usize) -> Self {
        let n = width * height;
        Self {
            width,
            height,
            inv_depth: vec![0.0; n],
            id: vec![ID_BACKGROUND; n],
            colour: vec![[0; 3]; n],
            drawn_box: None,
        }
    }

    /// Inclusive pixel box (x0, x1, y0, y1) that contains every pixel drawn since the last
    /// clear (`None` if nothing was drawn).
    pub fn drawn_box(&self) -> Option<(usize, usize, usize, usize)> {
        self.drawn_box
    }

    fn grow_drawn_box(&mut self, s: &Setup) {
        let (x0, x1) = s.x_range;
        let (y0, y1) = s.y_range;
        self.drawn_box = Some(match self.drawn_box {
            None => (x0, x1, y0, y1),
            Some((a, b, c, d)) => (a.min(x0), b.max(x1), c.min(y0), d.max(y1)),
        });
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Resets depth and ids (colours are left: they are only read where an id is set).
    pub fn clear(&mut self) {
        self.inv_depth.fill(0.0);
        self.id.fill(ID_BACKGROUND);
        self.drawn_box = None;
    }
}

/// One triangle prepared for scan conversion: fixed-point vertices ordered so that the
/// doubled signed area is positive, edge biases of the top-left rule, and the pixel box.
#[derive(Debug, Clone, Copy)]
struct Setup {
    x: [i64; 3],
    y: [i64; 3],
    bias: [i64; 3],
    inv_area: f32,
    order: [usize; 3],
    x_range: (usize, usize),
    y_range: (usize, usize),
}

/// Edge function of the directed edge a→b at p: positive on the triangle's inner side.
#[inline]
fn edge(ax: i64, ay: i64, bx: i64, by: i64, px: i64, py: i64) -> i64 {
    (bx - ax) * (py - ay) - (by - ay) * (px - ax)
}

/// 0 for a top or left edge (pixels on it are covered), −1 otherwise.
#[inline]
fn top_left_bias(ax: i64, ay: i64, bx: i64, by: i64) -> i64 {
    let (dx, dy) = (bx - ax, by - ay);
    if dy < 0 || (dy == 0 && dx > 0) { 0 } else { -1 }
}

fn snap(v: f32) -> Option<i64> {
    if v.is_finite() && v.abs() <= MAX_COORDINATE_PX {
        // Round half away from zero, as f32::round, without the libm call.
        let s = v * SUBPIXEL_STEPS as f32;
        Some((s + 0.5f32.copysign(s)) as i64)
    } else {
        None
    }
}

fn setup(v: [&ScreenVertex; 3], cull: Cull, width: usize, height: usize) -> Option<Setup> {
    if width == 0 || height == 0 || !(v[0].valid && v[1].valid && v[2].valid) {
        return None;
    }
    if cull == Cull::BackFacesOfCcwMesh {
        // Cheap early test in floating point; near-zero areas go on to the exact test.
        const CLEARLY_BACK_AREA_PX2: f32 = 1e-3;
        let area = (v[1].x_px - v[0].x_px) * (v[2].y_px - v[0].y_px)
            - (v[1].y_px - v[0].y_px) * (v[2].x_px - v[0].x_px);
        if area > CLEARLY_BACK_AREA_PX2 {
            return None;
        }
    }
    let mut x = [snap(v[0].x_px)?, snap(v[1].x_px)?, snap(v[2].x_px)?];
    let mut y = [snap(v[0].y_px)?, snap(v[1].y_px)?, snap(v[2].y_px)?];
    let mut order = [0, 1, 2];
    let mut area2 = edge(x[0], y[0], x[1], y[1], x[2], y[2]);
    if area2 == 0 {
        return None;
    }
    // In y-down pixel coordinates a counter-clockwise (outside) face seen from the front has
    // a negative area here.
    if area2 > 0 && cull == Cull::BackFacesOfCcwMesh {
        return None;
    }
    if area2 < 0 {
        x.swap(1, 2);
        y.swap(1, 2);
        order.swap(1, 2);
        area2 = -area2;
    }
    let s = SUBPIXEL_STEPS;
    let min_x = x.iter().min().copied().unwrap_or(0);
    let max_x = x.iter().max().copied().unwrap_or(0);
    let min_y = y.iter().min().copied().unwrap_or(0);
    let max_y = y.iter().max().copied().unwrap_or(0);
    // Pixel centres px * s inside [min, max].
    let x0 = (min_x + s - 1).div_euclid(s).max(0);
    let x1 = max_x.div_euclid(s).min(width as i64 - 1);
    let y0 = (min_y + s - 1).div_euclid(s).max(0);
    let y1 = max_y.div_euclid(s).min(height as i64 - 1);
    if x0 > x1 || y0 > y1 {
        return None;
    }
    let bias = [
        top_left_bias(x[1], y[1], x[2], y[2]),
        top_left_bias(x[2], y[2], x[0], y[0]),
        top_left_bias(x[0], y[0], x[1], y[1]),
    ];
    Some(Setup {
        x,
        y,
        bias,
        inv_area: 1.0 / area2 as f32,
        order,
        x_range: (x0 as usize, x1 as usize),
        y_range: (y0 as usize, y1 as usize),
    })
}

impl Setup {
    /// The three edge functions at pixel (px, py), computed directly.
    #[inline]
    fn weights_at(&self, px: usize, py: usize) -> [i64; 3] {
        let (sx, sy) = (px as i64 * SUBPIXEL_STEPS, py as i64 * SUBPIXEL_STEPS);
        let (x, y) = (&self.x, &self.y);
        [
            edge(x[1], y[1], x[2], y[2], sx, sy),
            edge(x[2], y[2], x[0], y[0], sx, sy),
            edge(x[0], y[0], x[1], y[1], sx, sy),
        ]
    }

    #[inline]
    fn covers(&self, w: &[i64; 3]) -> bool {
        w[0] + self.bias[0] >= 0 && w[1] + self.bias[1] >= 0 && w[2] + self.bias[2] >= 0
    }

    /// `1/z` at the barycentrics `w` (shared by both rasterizers so they agree exactly).
    #[inline]
    fn inv_depth(&self, w: &[i64; 3], v: [&ScreenVertex; 3]) -> (f32, f32, f32, f32) {
        let b1 = w[1] as f32 * self.inv_area;
        let b2 = w[2] as f32 * self.inv_area;
        let b0 = 1.0 - b1 - b2;
        let [o0, o1, o2] = self.order;
        (v[o0].inv_depth * b0 + v[o1].inv_depth * b1 + v[o2].inv_depth * b2, b0, b1, b2)
    }
}

#[inline]
fn colour_at(b: (f32, f32, f32), v: [&ScreenVertex; 3], order: [usize; 3]) -> [u8; 3] {
    let [o0, o1, o2] = order;
    let mut out = [0u8; 3];
    for (c, o) in out.iter_mut().enumerate() {
        let value = v[o0].colour[c] * b.0 + v[o1].colour[c] * b.1 + v[o2].colour[c] * b.2;
        *o = value.clamp(0.0, 255.0) as u8;
    }
    out
}

#[inline]
fn triangle<'a>(vertices: &'a [ScreenVertex], tri: &[u32; 3]) -> Option<[&'a ScreenVertex; 3]> {
    Some([vertices.get(tri[0] as usize)?, vertices.get(tri[1] as usize)?, vertices.get(tri[2] as usize)?])
}

/// Draws triangles (indices into `vertices`; out-of-range ones are skipped) with depth test,
/// writing `id` and the interpolated colour where a triangle is nearest.
pub fn draw_triangles(
    target: &mut RasterTarget,
    vertices: &[ScreenVertex],
    triangles: &[[u32; 3]],
    id: u8,
    cull: Cull,
) {
    let (width, height) = (target.width, target.height);
    let step = SUBPIXEL_STEPS;
    for tri in triangles {
        let Some(v) = triangle(vertices, tri) else { continue };
        let Some(s) = setup(v, cull, width, height) else { continue };
        target.grow_drawn_box(&s);
        // d(edge)/d(px) for one pixel step.
        let y = &s.y;
        let dx = [-(y[2] - y[1]) * step, -(y[0] - y[2]) * step, -(y[1] - y[0]) * step];
        for py in s.y_range.0..=s.y_range.1 {
            let mut w = s.weights_at(s.x_range.0, py);
            let row = py * width;
            for px in s.x_range.0..=s.x_range.1 {
                if s.covers(&w) {
                    let i = row + px;
                    let (z, b0, b1, b2) = s.inv_depth(&w, v);
                    if z > target.inv_depth[i] {
                        target.inv_depth[i] = z;
                        target.id[i] = id;
                        target.colour[i] = colour_at((b0, b1, b2), v, s.order);
                    }
                }
                w[0] += dx[0];
                w[1] += dx[1];
                w[2] += dx[2];
            }
        }
    }
}

/// The plain reference for [`draw_triangles`]: every pixel tests every triangle, with edge
/// functions computed directly at the pixel. Slow; for tests.
pub fn draw_triangles_reference(
    target: &mut RasterTarget,
    vertices: &[ScreenVertex],
    triangles: &[[u32; 3]],
    id: u8,
    cull: Cull,
) {
    let (width, height) = (target.width, target.height);
    let setups: Vec<_> = triangles
        .iter()
        .filter_map(|tri| {
            let v = triangle(vertices, tri)?;
            Some((setup(v, cull, width, height)?, v))
        })
        .collect();
    for (s, _) in &setups {
        target.grow_drawn_box(s);
    }
    for py in 0..height {
        for px in 0..width {
            let i = py * width + px;
            for (s, v) in &setups {
                let w = s.weights_at(px, py);
                if !s.covers(&w) {
                    continue;
                }
                let (z, b0, b1, b2) = s.inv_depth(&w, *v);
                if z > target.inv_depth[i] {
                    target.inv_depth[i] = z;
                    target.id[i] = id;
                    target.colour[i] = colour_at((b0, b1, b2), *v, s.order);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use proptest::prelude::*;

    fn vertex(x: f32, y: f32, z: f32) -> ScreenVertex {
        ScreenVertex {
            x_px: x,
            y_px: y,
            inv_depth: 1.0 / z,
            colour: [x * 3.0, y * 3.0, z * 20.0],
            valid: true,
        }
    }

    #[test]
    fn shared_edge_pixels_are_covered_once() {
        // A square split along its diagonal, with vertices on pixel centres.
        let v = [vertex(1.0, 1.0, 2.0), vertex(9.0, 1.0, 2.0), vertex(9.0, 9.0, 2.0), vertex(1.0, 9.0, 2.0)];
        let mut count = vec![0u32; 12 * 12];
        for tri in [[0u32, 1, 2], [0, 2, 3]] {
            let mut t = RasterTarget::new(12, 12);
            draw_triangles(&mut t, &v, &[tri], ID_PERSON, Cull::None);
            for (c, id) in count.iter_mut().zip(&t.id) {
                *c += u32::from(*id == ID_PERSON);
            }
        }
        assert!(count.iter().all(|c| *c <= 1));
        // Top-left rule: the square covers columns 1..9 and rows 1..9 (right and bottom edges excluded).
        assert_eq!(count.iter().filter(|c| **c == 1).count(), 64);
    }

    #[test]
    fn nearer_triangle_wins_and_back_faces_are_culled() {
        let far = [vertex(0.0, 0.0, 5.0), vertex(0.0, 20.0, 5.0), vertex(20.0, 0.0, 5.0)];
        let near = [vertex(0.0, 0.0, 1.0), vertex(0.0, 20.0, 1.0), vertex(20.0, 0.0, 1.0)];
        let mut t = RasterTarget::new(16, 16);
        draw_triangles(&mut t, &near, &[[0, 1, 2]], ID_DISTRACTOR, Cull::None);
        draw_triangles(&mut t, &far, &[[0, 1, 2]], ID_PERSON, Cull::None);
        assert_eq!(t.id[16 + 1], ID_DISTRACTOR);
        // (0,0)-(0,20)-(20,0) is counter-clockwise on a y-down screen: front-facing.
        let mut t = RasterTarget::new(16, 16);
        draw_triangles(&mut t, &near, &[[0, 1, 2]], ID_PERSON, Cull::BackFacesOfCcwMesh);
        assert_eq!(t.id[16 + 1], ID_PERSON);
        let mut t = RasterTarget::new(16, 16);
        draw_triangles(&mut t, &near, &[[0, 2, 1]], ID_PERSON, Cull::BackFacesOfCcwMesh);
        assert!(t.id.iter().all(|id| *id == ID_BACKGROUND));
    }

    #[test]
    fn invalid_and_far_away_vertices_are_skipped() {
        let mut v = [vertex(0.0, 0.0, 1.0), vertex(0.0, 20.0, 1.0), vertex(20.0, 0.0, 1.0)];
        v[1].valid = false;
        let mut t = RasterTarget::new(8, 8);
        draw_triangles(&mut t, &v, &[[0, 1, 2], [0, 1, 7]], ID_PERSON, Cull::None);
        v[1].valid = true;
        v[1].y_px = 1.0e7;
        draw_triangles(&mut t, &v, &[[0, 1, 2]], ID_PERSON, Cull::None);
        assert!(t.id.iter().all(|id| *id == ID_BACKGROUND));
    }

    fn arb_vertex() -> impl Strategy<Value = ScreenVertex> {
        (-8.0f32..40.0, -8.0f32..30.0, 0.5f32..6.0).prop_map(|(x, y, z)| vertex(x, y, z))
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn fast_rasterizer_matches_reference(
            vertices in proptest::collection::vec(arb_vertex(), 3..24),
            raw in proptest::collection::vec((0u32..24, 0u32..24, 0u32..24), 1..16),
            cull in any::<bool>(),
        ) {
            let n = vertices.len() as u32;
            let tris: Vec<[u32; 3]> = raw.iter().map(|(a, b, c)| [a % n, b % n, c % n]).collect();
            let cull = if cull { Cull::BackFacesOfCcwMesh } else { Cull::None };
            let mut fast = RasterTarget::new(32, 24);
            let mut reference = RasterTarget::new(32, 24);
            draw_triangles(&mut fast, &vertices, &tris, ID_PERSON, cull);
            draw_triangles_reference(&mut reference, &vertices, &tris, ID_PERSON, cull);
            prop_assert_eq!(&fast.id, &reference.id);
            prop_assert_eq!(&fast.inv_depth, &reference.inv_depth);
            for i in 0..fast.id.len() {
                if fast.id[i] != ID_BACKGROUND {
                    prop_assert_eq!(fast.colour[i], reference.colour[i]);
                }
            }
        }
    }
}
