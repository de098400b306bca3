//! A pure-Rust checkerboard detector: saddle-point response, sub-pixel refinement, grid
//! growth along verified square edges.
//!
//! 1. Gaussian blur (σ = [`DetectorConfig::blur_sigma_px`]), then the saddle response
//!    `Ixy² − Ixx·Iyy` (−det of the Hessian: positive where the image is a saddle, as at an
//!    X-junction of four squares); local maxima above a fraction of the strongest become
//!    candidates.
//! 2. Two candidates are *linked* when the segment between them is a square's edge: pixels
//!    just left of it differ from pixels just right of it, all with the same sign. A diagonal
//!    of a square fails (both sides the same colour), and so do most links to clutter.
//! 3. A 3×3 seed is built around a candidate from two linked, non-collinear neighbours and
//!    their opposites; the grid grows a whole row or column at a time by linear extrapolation,
//!    each new corner linked to the one before. The board is found when the grid has exactly
//!    `cols × rows` (or `rows × cols`) corners and cannot grow further.
//! 4. Corners are refined to sub-pixel by the gradient-orthogonality method OpenCV's
//!    `cornerSubPix` uses (Förstner): the corner q minimizes Σ (∇I(p)ᵀ (p − q))² over a
//!    window, with the window scaled to the local square size.
//! 5. Order: see [`canonical_order`].

use image::GrayImage;
use nalgebra::{Matrix2, Point2, Vector2};

use crate::board::Board;

/// Settings of [`detect_board`], with documented defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DetectorConfig {
    /// Gaussian blur before the saddle response, pixels (default [`DEFAULT_BLUR_SIGMA_PX`]).
    pub blur_sigma_px: f64,
    /// Candidates keep a response of at least this fraction of the strongest (default
    /// [`DEFAULT_RESPONSE_FRACTION`]).
    pub response_fraction: f64,
    /// At most this many candidates, strongest first (default [`DEFAULT_MAX_CANDIDATES`]).
    pub max_candidates: usize,
    /// A link needs this mean grey-level difference across the edge (0–255; default
    /// [`DEFAULT_MIN_EDGE_CONTRAST`]).
    pub min_edge_contrast: f64,
    /// A grid corner must lie within this fraction of the local spacing of its prediction
    /// (default [`DEFAULT_PREDICTION_TOLERANCE`]).
    pub prediction_tolerance: f64,
    /// Sub-pixel refinement iterations (default [`DEFAULT_SUBPIXEL_ITERATIONS`]).
    pub subpixel_iterations: usize,
}

/// Default [`DetectorConfig::blur_sigma_px`].
pub const DEFAULT_BLUR_SIGMA_PX: f64 = 1.2;
/// Default [`DetectorConfig::response_fraction`].
pub const DEFAULT_RESPONSE_FRACTION: f64 = 0.005;
/// Default [`DetectorConfig::max_candidates`].
pub const DEFAULT_MAX_CANDIDATES: usize = 1500;
/// Default [`DetectorConfig::min_edge_contrast`].
pub const DEFAULT_MIN_EDGE_CONTRAST: f64 = 25.0;
/// Default [`DetectorConfig::prediction_tolerance`].
pub const DEFAULT_PREDICTION_TOLERANCE: f64 = 0.35;
/// Default [`DetectorConfig::subpixel_iterations`].
pub const DEFAULT_SUBPIXEL_ITERATIONS: usize = 20;

/// Non-maximum suppression radius of the saddle response, pixels.
const NMS_RADIUS_PX: i64 = 2;
/// Sub-pixel window half-size as a fraction of the shortest link at the corner.
const SUBPIXEL_WINDOW_FRACTION: f64 = 0.3;
/// Sub-pixel window half-size bounds, pixels.
const SUBPIXEL_WINDOW_MIN_PX: f64 = 2.0;
/// See [`SUBPIXEL_WINDOW_MIN_PX`].
const SUBPIXEL_WINDOW_MAX_PX: f64 = 7.0;
/// Sub-pixel refinement stops when the corner moves less than this, pixels.
const SUBPIXEL_EPSILON_PX: f64 = 0.005;
/// A refined corner may not move more than this fraction of its window from its candidate.
const SUBPIXEL_MAX_SHIFT_FRACTION: f64 = 0.7;
/// The edge test samples the segment between these fractions of its length …
const EDGE_SAMPLE_FROM: f64 = 0.25;
/// … see [`EDGE_SAMPLE_FROM`].
const EDGE_SAMPLE_TO: f64 = 0.75;
/// … at this many points …
const EDGE_SAMPLES: usize = 7;
/// … offset sideways by this fraction of the segment's length (clamped to the next two).
const EDGE_OFFSET_FRACTION: f64 = 0.18;
/// See [`EDGE_OFFSET_FRACTION`].
const EDGE_OFFSET_MIN_PX: f64 = 1.0;
/// See [`EDGE_OFFSET_FRACTION`].
const EDGE_OFFSET_MAX_PX: f64 = 4.0;
/// Links shorter than this are refused (two responses of one corner), pixels.
const MIN_LINK_PX: f64 = 4.0;
/// A second seed direction must make |cos| below this with the first.
const SEED_MAX_ABS_COS: f64 = 0.6;
/// A new grid line may hold at most this fraction of corners that fail the X-corner or edge
/// test (glare on the board), placed at their refined prediction.
const MAX_UNVERIFIED_FRACTION: f64 = 0.25;
/// Seeds tried (strongest candidates first) before giving up.
const MAX_SEEDS: usize = 200;

impl Default for DetectorConfig {
    fn default() -> Self {
        Self {
            blur_sigma_px: DEFAULT_BLUR_SIGMA_PX,
            response_fraction: DEFAULT_RESPONSE_FRACTION,
            max_candidates: DEFAULT_MAX_CANDIDATES,
            min_edge_contrast: DEFAULT_MIN_EDGE_CONTRAST,
            prediction_tolerance: DEFAULT_PREDICTION_TOLERANCE,
            subpixel_iterations: DEFAULT_SUBPIXEL_ITERATIONS,
        }
    }
}

/// A float image, row-major.
#[derive(Debug, Clone)]
pub(crate) struct FloatImage {
    pub width: usize,
    pub height: usize,
    pub data: Vec<f32>,
}

impl FloatImage {
    fn from_gray(image: &GrayImage) -> Self {
        Self {
            width: image.width() as usize,
            height: image.height() as usize,
            data: image.as_raw().iter().map(|&v| f32::from(v)).collect(),
        }
    }

    fn at(&self, x: usize, y: usize) -> f32 {
        self.data[y * self.width + x]
    }

    /// Bilinear sample; `None` outside the image.
    fn sample(&self, p: Point2<f64>) -> Option<f64> {
        if !(p.x >= 0.0 && p.y >= 0.0) {
            return None;
        }
        let (x0, y0) = (p.x.floor() as usize, p.y.floor() as usize);
        if x0 + 1 >= self.width || y0 + 1 >= self.height {
            return None;
        }
        let (fx, fy) = (p.x - x0 as f64, p.y - y0 as f64);
        let v = |x, y| f64::from(self.at(x, y));
        Some(
            v(x0, y0) * (1.0 - fx) * (1.0 - fy)
                + v(x0 + 1, y0) * fx * (1.0 - fy)
                + v(x0, y0 + 1) * (1.0 - fx) * fy
                + v(x0 + 1, y0 + 1) * fx * fy,
        )
    }
}

/// Separable Gaussian blur with clamped borders.
pub(crate) fn gaussian_blur(image: &FloatImage, sigma: f64) -> FloatImage {
    if sigma <= 0.0 {
        return image.clone();
    }
    let radius = (3.0 * sigma).ceil() as i64;
    let kernel: Vec<f32> =
        (-radius..=radius).map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp() as f32).collect();
    let sum: f32 = kernel.iter().sum();
    let kernel: Vec<f32> = kernel.iter().map(|k| k / sum).collect();
    let (w, h) = (image.width, image.height);
    let clamp = |v: i64, n: usize| v.clamp(0, n as i64 - 1) as usize;
    let mut tmp = vec![0.0f32; w * h];
    for y in 0..h {
        for x in 0..w {
            let mut acc = 0.0;
            for (k, &kv) in kernel.iter().enumerate() {
                acc += kv * image.data[y * w + clamp(x as i64 + k as i64 - radius, w)];
            }
            tmp[y * w + x] = acc;
        }
    }
    let mut out = vec![0.0f32; w * h];
    for y in 0..h {
        for x in 0..w {
            let mut acc = 0.0;
            for (k, &kv) in kernel.iter().enumerate() {
                acc += kv * tmp[clamp(y as i64 + k as i64 - radius, h) * w + x];
            }
            out[y * w + x] = acc;
        }
    }
    FloatImage { width: w, height: h, data: out }
}

/// The saddle response `Ixy² − Ixx·Iyy` by central differences (zero at the border).
pub(crate) fn saddle_response(image: &FloatImage) -> FloatImage {
    let (w, h) = (image.width, image.height);
    let mut out = vec![0.0f32; w * h];
    for y in 1..h.saturating_sub(1) {
        for x in 1..w.saturating_sub(1) {
            let c = image.at(x, y);
            let ixx = image.at(x + 1, y) - 2.0 * c + image.at(x - 1, y);
            let iyy = image.at(x, y + 1) - 2.0 * c + image.at(x, y - 1);
            let ixy = 0.25
                * (image.at(x + 1, y + 1) - image.at(x - 1, y + 1) - image.at(x + 1, y - 1)
                    + image.at(x - 1, y - 1));
            out[y * w + x] = ixy * ixy - ixx * iyy;
        }
    }
    FloatImage { width: w, height: h, data: out }
}

/// Candidate corners: local maxima of the response, strongest first.
fn candidates(response: &FloatImage, config: &DetectorConfig) -> Vec<Point2<f64>> {
    let (w, h) = (response.width as i64, response.height as i64);
    let max = response.data.iter().copied().fold(0.0f32, f32::max);
    if max <= 0.0 {
        return Vec::new();
    }
    let threshold = max * config.response_fraction as f32;
    let mut found: Vec<(f32, usize, usize)> = Vec::new();
    let r = NMS_RADIUS_PX;
    for y in r..h - r {
        'pixel: for x in r..w - r {
            let v = response.at(x as usize, y as usize);
            if v < threshold {
                continue;
            }
            for dy in -r..=r {
                for dx in -r..=r {
                    if dx == 0 && dy == 0 {
                        continue;
                    }
                    let u = response.at((x + dx) as usize, (y + dy) as usize);
                    // Ties go to the first pixel in raster order.
                    if u > v || (u == v && (dy < 0 || (dy == 0 && dx < 0))) {
                        continue 'pixel;
                    }
                }
            }
            found.push((v, x as usize, y as usize));
        }
    }
    found.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.2.cmp(&b.2)).then(a.1.cmp(&b.1)));
    found.truncate(config.max_candidates);
    found
        .into_iter()
        .map(|(_, x, y)| {
            // Quadratic peak interpolation along x and y.
            let at =
                |dx: i64, dy: i64| f64::from(response.at((x as i64 + dx) as usize, (y as i64 + dy) as usize));
            let offset = |m: f64, c: f64, p: f64| {
                let den = m - 2.0 * c + p;
                if den < 0.0 { (0.5 * (m - p) / den).clamp(-0.5, 0.5) } else { 0.0 }
            };
            let ox = offset(at(-1, 0), at(0, 0), at(1, 0));
            let oy = offset(at(0, -1), at(0, 0), at(0, 1));
            Point2::new(x as f64 + ox, y as f64 + oy)
        })
        .collect()
}

/// Whether the segment a–b runs along a square's edge (see the module docs): the mean
/// difference across it, and whether every sample agrees in sign.
fn edge_contrast(image: &FloatImage, a: &Point2<f64>, b: &Point2<f64>) -> f64 {
    let d = b - a;
    let len = d.norm();
    if len < MIN_LINK_PX {
        return 0.0;
    }
    let normal = Vector2::new(-d.y, d.x) / len;
    let offset = (EDGE_OFFSET_FRACTION * len).clamp(EDGE_OFFSET_MIN_PX, EDGE_OFFSET_MAX_PX);
    let mut sum = 0.0;
    let mut positive = 0usize;
    let mut negative = 0usize;
    for i in 0..EDGE_SAMPLES {
        let t = EDGE_SAMPLE_FROM + (EDGE_SAMPLE_TO - EDGE_SAMPLE_FROM) * i as f64 / (EDGE_SAMPLES - 1) as f64;
        let p = a + d * t;
        let (Some(l), Some(r)) = (image.sample(p + normal * offset), image.sample(p - normal * offset))
        else {
            return 0.0;
        };
        let diff = l - r;
        sum += diff;
        if diff > 0.0 {
            positive += 1;
        } else {
            negative += 1;
        }
    }
    if positive != 0 && negative != 0 {
        return 0.0;
    }
    (sum / EDGE_SAMPLES as f64).abs()
}

/// X-corner test: samples on a circle of this many points …
const X_TEST_SAMPLES: usize = 32;
/// … of radius this fraction of the local spacing (clamped to the next two), pixels.
const X_TEST_RADIUS_FRACTION: f64 = 0.3;
/// See [`X_TEST_RADIUS_FRACTION`].
const X_TEST_RADIUS_MIN_PX: f64 = 2.0;
/// See [`X_TEST_RADIUS_FRACTION`].
const X_TEST_RADIUS_MAX_PX: f64 = 10.0;
/// Mean |I(θ) − I(θ + π)| on the circle may be at most this fraction of the contrast.
const X_TEST_MAX_ASYMMETRY: f64 = 0.25;
/// Each of the four sectors of an X-corner spans at least this many samples.
const X_TEST_MIN_RUN: usize = 3;

/// Whether `p` looks like an X-junction of four squares at spacing `spacing_px`: around a
/// circle the grey level crosses its mid-level exactly four times (an L-corner at the
/// board's border crosses twice), in four runs of similar extent.
fn is_x_corner(image: &FloatImage, p: Point2<f64>, spacing_px: f64, min_contrast: f64) -> bool {
    let r = (X_TEST_RADIUS_FRACTION * spacing_px).clamp(X_TEST_RADIUS_MIN_PX, X_TEST_RADIUS_MAX_PX);
    // Near the image border the circle shrinks to fit.
    let room = p.x.min(p.y).min(image.width as f64 - 2.0 - p.x).min(image.height as f64 - 2.0 - p.y);
    let r = r.min(room);
    if r < X_TEST_RADIUS_MIN_PX {
        return false;
    }
    let mut values = [0.0f64; X_TEST_SAMPLES];
    for (i, v) in values.iter_mut().enumerate() {
        let a = std::f64::consts::TAU * i as f64 / X_TEST_SAMPLES as f64;
        match image.sample(Point2::new(p.x + r * a.cos(), p.y + r * a.sin())) {
            Some(s) => *v = s,
            None => return false,
        }
    }
    let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if hi - lo < min_contrast {
        return false;
    }
    // An affine image of an X-junction is point-symmetric about it; an L-corner at the board's
    // border with something dark beyond is not.
    let half = X_TEST_SAMPLES / 2;
    let asymmetry = (0..half).map(|i| (values[i] - values[i + half]).abs()).sum::<f64>() / half as f64;
    if asymmetry > X_TEST_MAX_ASYMMETRY * (hi - lo) {
        return false;
    }
    let mid = 0.5 * (lo + hi);
    let bright: Vec<bool> = values.iter().map(|v| *v > mid).collect();
    // Rotate so that index 0 starts a run, then measure the runs.
    let Some(start) =
        (0..X_TEST_SAMPLES).find(|&i| bright[i] != bright[(i + X_TEST_SAMPLES - 1) % X_TEST_SAMPLES])
    else {
        return false;
    };
    let mut runs = Vec::new();
    let mut len = 0;
    for k in 0..X_TEST_SAMPLES {
        let i = (start + k) % X_TEST_SAMPLES;
        if k > 0 && bright[i] != bright[(i + X_TEST_SAMPLES - 1) % X_TEST_SAMPLES] {
            runs.push(len);
            len = 0;
        }
        len += 1;
    }
    runs.push(len);
    runs.len() == 4 && runs.iter().all(|&n| n >= X_TEST_MIN_RUN)
}

/// Candidates are screened by the X-corner test on a circle of this radius, pixels.
const CANDIDATE_X_RADIUS_PX: f64 = 3.0;

/// The candidates that pass the X-corner test at [`CANDIDATE_X_RADIUS_PX`].
fn x_candidates(blurred: &FloatImage, response: &FloatImage, config: &DetectorConfig) -> Vec<Point2<f64>> {
    candidates(response, config)
        .into_iter()
        .filter(|p| {
            is_x_corner(blurred, *p, CANDIDATE_X_RADIUS_PX / X_TEST_RADIUS_FRACTION, config.min_edge_contrast)
        })
        .collect()
}

struct GridSearch<'a> {
    image: &'a FloatImage,
    points: &'a [Point2<f64>],
    config: &'a DetectorConfig,
}

impl GridSearch<'_> {
    fn linked(&self, a: &Point2<f64>, b: &Point2<f64>) -> bool {
        edge_contrast(self.image, a, b) >= self.config.min_edge_contrast
    }

    fn x_corner(&self, p: Point2<f64>, spacing_px: f64) -> bool {
        is_x_corner(self.image, p, spacing_px, self.config.min_edge_contrast)
    }

    /// The candidate nearest to `p` within `radius`.
    fn nearest(&self, p: Point2<f64>, radius: f64) -> Option<Point2<f64>> {
        let mut best: Option<(f64, Point2<f64>)> = None;
        for q in self.points {
            let d = (q - p).norm();
            if d <= radius && best.is_none_or(|(bd, _)| d < bd) {
                best = Some((d, *q));
            }
        }
        best.map(|(_, q)| q)
    }

    /// Refines a corner at spacing `spacing_px` to sub-pixel.
    fn refine(&self, p: Point2<f64>, spacing_px: f64) -> Option<Point2<f64>> {
        let half =
            (SUBPIXEL_WINDOW_FRACTION * spacing_px).clamp(SUBPIXEL_WINDOW_MIN_PX, SUBPIXEL_WINDOW_MAX_PX);
        refine_corner(self.image, p, half, self.config.subpixel_iterations)
    }

    /// The corner near `predicted` (a candidate, else the prediction itself), refined,
    /// verified as an X-corner and linked to `from`.
    fn find_corner(
        &self,
        predicted: Point2<f64>,
        from: &Point2<f64>,
        spacing_px: f64,
    ) -> Option<Point2<f64>> {
        let tol = self.config.prediction_tolerance * spacing_px;
        let start = self.nearest(predicted, tol).unwrap_or(predicted);
        let refined = self.refine(start, spacing_px)?;
        ((refined - predicted).norm() <= tol
            && self.x_corner(refined, spacing_px)
            && self.linked(from, &refined))
        .then_some(refined)
    }

    /// Linked X-corner neighbours of `c`, nearest first.
    fn linked_neighbours(&self, c: &Point2<f64>, max_distance: f64) -> Vec<Point2<f64>> {
        let mut near: Vec<(f64, Point2<f64>)> = self
            .points
            .iter()
            .map(|q| ((q - c).norm(), *q))
            .filter(|(d, _)| *d >= MIN_LINK_PX && *d <= max_distance)
            .collect();
        near.sort_by(|a, b| a.0.total_cmp(&b.0));
        near.into_iter().take(12).filter(|(_, q)| self.linked(c, q)).map(|(_, q)| q).collect()
    }

    /// A 3×3 seed around candidate `c`: `grid[row][col]`.
    fn seed(&self, c: Point2<f64>) -> Option<Vec<Vec<Point2<f64>>>> {
        let max_link = (self.image.width.max(self.image.height) as f64) / 3.0;
        let neighbours = self.linked_neighbours(&c, max_link);
        let a0 = *neighbours.first()?;
        let spacing = (a0 - c).norm();
        let pc = self.refine(c, spacing)?;
        if !self.x_corner(pc, spacing) {
            return None;
        }
        let a = self.find_corner(a0, &pc, spacing)?;
        let da = a - pc;
        let b0 = *neighbours.iter().find(|&&n| {
            let db = n - pc;
            (da.dot(&db) / (da.norm() * db.norm())).abs() < SEED_MAX_ABS_COS
        })?;
        let b = self.find_corner(b0, &pc, (b0 - pc).norm())?;
        let db = b - pc;
        let a2 = self.find_corner(pc - da, &pc, da.norm())?;
        let b2 = self.find_corner(pc - db, &pc, db.norm())?;
        // Columns along a, rows along b.
        let mut grid = vec![vec![pc; 3]; 3];
        grid[1][2] = a;
        grid[1][0] = a2;
        grid[2][1] = b;
        grid[0][1] = b2;
        for (row, col) in [(0usize, 0usize), (0, 2), (2, 0), (2, 2)] {
            let side = grid[1][col];
            let vert = grid[row][1];
            let p = side + (vert - pc);
            let spacing = (side - pc).norm().min((vert - pc).norm());
            let q = self.find_corner(p, &side, spacing)?;
            if !self.linked(&q, &vert) {
                return None;
            }
            grid[row][col] = q;
        }
        Some(grid)
    }

    /// Predicts and finds a new line beyond `line` (from `prev`): one corner per element.
    fn extend(&self, line: &[Point2<f64>], prev: &[Point2<f64>]) -> Option<Vec<Point2<f64>>> {
        let mut out = Vec::with_capacity(line.len());
        let mut unverified = 0usize;
        for (l, p) in line.iter().zip(prev) {
            let step = l - p;
            let predicted = l + step;
            match self.find_corner(predicted, l, step.norm()) {
                Some(q) => out.push(q),
                None => {
                    // A corner washed out by glare: keep its refined prediction, if few are.
                    unverified += 1;
                    let tol = self.config.prediction_tolerance * step.norm();
                    let q = self.refine(predicted, step.norm()).filter(|q| (q - predicted).norm() <= tol);
                    out.push(q.unwrap_or(predicted));
                }
            }
        }
        if unverified as f64 > MAX_UNVERIFIED_FRACTION * line.len() as f64 {
            return None;
        }
        // Neighbours along the new line must be linked too, and not coincide.
        let unlinked = out.windows(2).filter(|w| !self.linked(&w[0], &w[1])).count();
        let too_close = out.windows(2).any(|w| (w[1] - w[0]).norm() < MIN_LINK_PX);
        (!too_close && (unlinked + unverified) as f64 <= MAX_UNVERIFIED_FRACTION * line.len() as f64)
            .then_some(out)
    }

    /// Grows a seed until no side extends; `None` once it is larger than `max_side`.
    fn grow(&self, mut grid: Vec<Vec<Point2<f64>>>, max_side: usize) -> Option<Vec<Vec<Point2<f64>>>> {
        loop {
            let mut grew = false;
            for bottom in [true, false] {
                let rows = grid.len();
                let (line, prev) =
                    if bottom { (&grid[rows - 1], &grid[rows - 2]) } else { (&grid[0], &grid[1]) };
                if let Some(new) = self.extend(line, prev) {
                    if bottom {
                        grid.push(new)
                    } else {
                        grid.insert(0, new)
                    }
                    grew = true;
                }
            }
            for right in [true, false] {
                let cols = grid[0].len();
                let (c, p) = if right { (cols - 1, cols - 2) } else { (0, 1) };
                let line: Vec<Point2<f64>> = grid.iter().map(|r| r[c]).collect();
                let prev: Vec<Point2<f64>> = grid.iter().map(|r| r[p]).collect();
                if let Some(new) = self.extend(&line, &prev) {
                    for (r, q) in grid.iter_mut().zip(new) {
                        if right { r.push(q) } else { r.insert(0, q) }
                    }
                    grew = true;
                }
            }
            if grid.len().max(grid[0].len()) > max_side {
                return None;
            }
            if !grew {
                return Some(grid);
            }
        }
    }
}

/// Orders a grid of image points (`grid[row][col]`, any of its 8 symmetries) into the board's
/// corner order: `cols` corners per row, board z (= x × y) towards the camera, which in the
/// image means x then y turn counter-clockwise (image y points down); of the orders left,
/// the one whose first corner is highest in the image (smallest y, then smallest x). `None`
/// when the grid's shape is not `cols × rows` or `rows × cols`.
pub fn canonical_order(grid: &[Vec<Point2<f64>>], cols: usize, rows: usize) -> Option<Vec<Point2<f64>>> {
    let h = grid.len();
    let w = grid.first()?.len();
    if grid.iter().any(|r| r.len() != w) {
        return None;
    }
    // Every symmetry of the grid as an index map (row, col) of the output → input point.
    let mut best: Option<Vec<Point2<f64>>> = None;
    for transpose in [false, true] {
        let (gw, gh) = if transpose { (h, w) } else { (w, h) };
        if (gw, gh) != (cols, rows) {
            continue;
        }
        for flip_x in [false, true] {
            for flip_y in [false, true] {
                let get = |row: usize, col: usize| {
                    let col = if flip_x { gw - 1 - col } else { col };
                    let row = if flip_y { gh - 1 - row } else { row };
                    if transpose { grid[col][row] } else { grid[row][col] }
                };
                let o = get(0, 0);
                let dx = get(0, 1) - o;
                let dy = get(1, 0) - o;
                if dx.x * dy.y - dx.y * dy.x >= 0.0 {
                    continue;
                }
                let points: Vec<Point2<f64>> =
                    (0..rows).flat_map(|r| (0..cols).map(move |c| (r, c))).map(|(r, c)| get(r, c)).collect();
                let better = match &best {
                    None => true,
                    Some(b) => (o.y, o.x) < (b[0].y, b[0].x),
                };
                if better {
                    best = Some(points);
                }
            }
        }
    }
    best
}

/// Refines a corner to sub-pixel (see the module docs), on the blurred image's gradient;
/// `None` when the normal matrix is singular or the corner runs away.
pub(crate) fn refine_corner(
    image: &FloatImage,
    start: Point2<f64>,
    half_window_px: f64,
    iterations: usize,
) -> Option<Point2<f64>> {
    let mut q = start;
    let r = half_window_px.ceil() as i64;
    let sigma2 = (half_window_px * half_window_px).max(1.0);
    for _ in 0..iterations {
        let mut a = Matrix2::<f64>::zeros();
        let mut b = Vector2::<f64>::zeros();
        for dy in -r..=r {
            for dx in -r..=r {
                let p = Point2::new(q.x + dx as f64, q.y + dy as f64);
                let (Some(xp), Some(xm), Some(yp), Some(ym)) = (
                    image.sample(Point2::new(p.x + 1.0, p.y)),
                    image.sample(Point2::new(p.x - 1.0, p.y)),
                    image.sample(Point2::new(p.x, p.y + 1.0)),
                    image.sample(Point2::new(p.x, p.y - 1.0)),
                ) else {
                    continue;
                };
                let g = Vector2::new(0.5 * (xp - xm), 0.5 * (yp - ym));
                let wgt = (-((dx * dx + dy * dy) as f64) / (2.0 * sigma2)).exp();
                let ggt = g * g.transpose() * wgt;
                a += ggt;
                b += ggt * p.coords;
            }
        }
        let next = Point2::from(a.try_inverse()? * b);
        let moved = (next - q).norm();
        q = next;
        if moved < SUBPIXEL_EPSILON_PX {
            break;
        }
    }
    ((q - start).norm() <= SUBPIXEL_MAX_SHIFT_FRACTION * half_window_px.max(1.0) + 1.0).then_some(q)
}

/// Finds the board in a grey image; corners in the board's order ([`canonical_order`]), or
/// `None` when no full board is seen. Small boards (squares of a few pixels, a board on the
/// floor far away) are looked for again by their black squares
/// ([`crate::detect_board_blobs`]), then in the image upsampled ×2 and ×3
/// ([`UPSAMPLE_FACTORS`]).
pub fn detect_board(image: &GrayImage, board: &Board, config: &DetectorConfig) -> Option<Vec<Point2<f64>>> {
    let raw = FloatImage::from_gray(image);
    if let Some(corners) = detect_in(&raw, board, config) {
        return Some(corners);
    }
    if let Some(corners) = crate::blobs::detect_board_blobs(image, board) {
        return Some(corners);
    }
    for &factor in UPSAMPLE_FACTORS {
        let scaled = if factor == 1 { raw.clone() } else { upsample(&raw, factor) };
        if let Some(corners) = detect_in(&scaled, board, config) {
            let s = factor as f64;
            // Pixel centres at integers in both images: x = (x' + 0.5) / s − 0.5.
            return Some(
                corners
                    .into_iter()
                    .map(|p| Point2::new((p.x + 0.5) / s - 0.5, (p.y + 0.5) / s - 0.5))
                    .collect(),
            );
        }
    }
    None
}

/// Upsampling factors [`detect_board`] tries after the image itself, in order.
pub const UPSAMPLE_FACTORS: &[usize] = &[2, 3];

/// Bilinear upsampling by an integer factor (pixel centres at integers).
fn upsample(image: &FloatImage, factor: usize) -> FloatImage {
    let (w, h) = (image.width * factor, image.height * factor);
    let s = factor as f64;
    let mut data = Vec::with_capacity(w * h);
    let max_x = image.width as f64 - 1.0;
    let max_y = image.height as f64 - 1.0;
    for y in 0..h {
        let sy = ((y as f64 + 0.5) / s - 0.5).clamp(0.0, max_y);
        for x in 0..w {
            let sx = ((x as f64 + 0.5) / s - 0.5).clamp(0.0, max_x);
            let (x0, y0) = (sx.floor() as usize, sy.floor() as usize);
            let (x1, y1) = ((x0 + 1).min(image.width - 1), (y0 + 1).min(image.height - 1));
            let (fx, fy) = ((sx - x0 as f64) as f32, (sy - y0 as f64) as f32);
            let v = image.at(x0, y0) * (1.0 - fx) * (1.0 - fy)
                + image.at(x1, y0) * fx * (1.0 - fy)
                + image.at(x0, y1) * (1.0 - fx) * fy
                + image.at(x1, y1) * fx * fy;
            data.push(v);
        }
    }
    FloatImage { width: w, height: h, data }
}

fn detect_in(raw: &FloatImage, board: &Board, config: &DetectorConfig) -> Option<Vec<Point2<f64>>> {
    let blurred = gaussian_blur(raw, config.blur_sigma_px);
    let response = saddle_response(&blurred);
    let points = x_candidates(&blurred, &response, config);
    let search = GridSearch { image: &blurred, points: &points, config };
    let max_side = board.cols.max(board.rows);
    for &seed in points.iter().take(MAX_SEEDS) {
        let Some(grid) = search.seed(seed) else { continue };
        let Some(grid) = search.grow(grid, max_side) else { continue };
        let (h, w) = (grid.len(), grid[0].len());
        if (w, h) == (board.cols, board.rows) || (w, h) == (board.rows, board.cols) {
            return canonical_order(&grid, board.cols, board.rows);
        }
    }
    None
}

/// What the detector saw, for debugging: the candidates and the largest grid grown.
#[doc(hidden)]
pub fn debug_detect(
    image: &GrayImage,
    board: &Board,
    config: &DetectorConfig,
) -> (Vec<Point2<f64>>, Vec<Vec<Point2<f64>>>) {
    let raw = FloatImage::from_gray(image);
    let blurred = gaussian_blur(&raw, config.blur_sigma_px);
    let response = saddle_response(&blurred);
    let points = x_candidates(&blurred, &response, config);
    let search = GridSearch { image: &blurred, points: &points, config };
    let mut best: Vec<Vec<Point2<f64>>> = Vec::new();
    for &seed in points.iter().take(MAX_SEEDS) {
        let Some(grid) = search.seed(seed) else { continue };
        let Some(grid) = search.grow(grid, 2 * board.cols.max(board.rows)) else { continue };
        if grid.len() * grid[0].len() > best.len() * best.first().map_or(0, Vec::len) {
            best = grid;
        }
    }
    (points, best)
}
