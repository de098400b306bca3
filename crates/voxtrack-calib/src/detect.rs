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
    /// [`detect_board_corners`] accepts a board spanning the whole grid with at least this
    /// fraction of its corners (the rest washed out by glare); default
    /// [`DEFAULT_MIN_CORNER_FRACTION`]: complete boards only.
    pub min_corner_fraction: f64,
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
/// Default [`DetectorConfig::min_corner_fraction`]: complete boards only.
pub const DEFAULT_MIN_CORNER_FRACTION: f64 = 1.0;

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
            min_corner_fraction: DEFAULT_MIN_CORNER_FRACTION,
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

    /// Finds the corner at grid cell (`row`, `col`) just beyond the grid's side: linearly
    /// extrapolated from the two cells before it on the same column or row (`line`, `prev`)
    /// when both are known, else predicted by a local homography ([`predict_cell`]). `Strong`
    /// when it passes the X-corner test and is linked to `line`'s corner, `Weak` when it only
    /// passes a relaxed X-corner test (a corner dimmed by glare), `None` when neither.
    fn find_cell(
        &self,
        grid: &Grid,
        (row, col): (i64, i64),
        line: Option<Point2<f64>>,
        prev: Option<Point2<f64>>,
        (prev_row, prev_col): (i64, i64),
    ) -> Option<(Point2<f64>, bool)> {
        let (predicted, spacing) = match (line, prev) {
            (Some(l), Some(p)) => (l + (l - p), (l - p).norm()),
            _ => {
                let q = predict_cell(grid, row, col)?;
                let back = line.or_else(|| predict_cell(grid, prev_row, prev_col))?;
                (q, (q - back).norm())
            }
        };
        if spacing < MIN_LINK_PX {
            return None;
        }
        if let Some(q) = line.and_then(|l| self.find_corner(predicted, &l, spacing)) {
            return Some((q, true));
        }
        self.weak_corner(predicted, spacing).map(|q| (q, false))
    }

    /// A corner dimmed by glare: the refined prediction, if it stays within the tolerance and
    /// passes the X-corner test at [`WEAK_CONTRAST_FRACTION`] of the contrast.
    fn weak_corner(&self, predicted: Point2<f64>, spacing_px: f64) -> Option<Point2<f64>> {
        let tol = self.config.prediction_tolerance * spacing_px;
        let q = self.refine(predicted, spacing_px)?;
        ((q - predicted).norm() <= tol
            && is_x_corner(self.image, q, spacing_px, WEAK_CONTRAST_FRACTION * self.config.min_edge_contrast))
        .then_some(q)
    }

    /// Predicts and finds a new line beyond one side of the grid; `None` when too few of its
    /// corners are found (see [`MIN_LINE_STRONG_FRACTION`]).
    fn extend(&self, grid: &Grid, side: Side) -> Option<Vec<Option<Point2<f64>>>> {
        let (rows, cols) = (grid.len() as i64, grid[0].len() as i64);
        let n = match side {
            Side::Top | Side::Bottom => cols,
            Side::Left | Side::Right => rows,
        };
        let at = |r: i64, c: i64| grid[r as usize][c as usize];
        let mut out = Vec::with_capacity(n as usize);
        let mut strong = Vec::with_capacity(n as usize);
        for k in 0..n {
            // (target cell, the cell before it, the one before that)
            let (target, l, p) = match side {
                Side::Bottom => ((rows, k), (rows - 1, k), (rows - 2, k)),
                Side::Top => ((-1, k), (0, k), (1, k)),
                Side::Right => ((k, cols), (k, cols - 1), (k, cols - 2)),
                Side::Left => ((k, -1), (k, 0), (k, 1)),
            };
            match self.find_cell(grid, target, at(l.0, l.1), at(p.0, p.1), l) {
                Some((q, s)) => {
                    out.push(Some(q));
                    strong.push(s);
                }
                None => {
                    out.push(None);
                    strong.push(false);
                }
            }
        }
        let needed = ((MIN_LINE_STRONG_FRACTION * n as f64).ceil() as usize).max(MIN_LINE_STRONG);
        if strong.iter().filter(|s| **s).count() < needed {
            return None;
        }
        // Neighbours along the new line must not coincide, and strong ones must be linked.
        let mut unlinked = 0usize;
        for i in 1..out.len() {
            if let (Some(a), Some(b)) = (out[i - 1], out[i]) {
                if (b - a).norm() < MIN_LINK_PX {
                    return None;
                }
                if strong[i - 1] && strong[i] && !self.linked(&a, &b) {
                    unlinked += 1;
                }
            }
        }
        (unlinked as f64 <= MAX_UNVERIFIED_FRACTION * n as f64).then_some(out)
    }

    /// Grows a seed until no side extends; `None` once it is larger than `max_side`.
    fn grow(&self, mut grid: Grid, max_side: usize) -> Option<Grid> {
        loop {
            let mut grew = false;
            for side in [Side::Bottom, Side::Top, Side::Right, Side::Left] {
                let Some(new) = self.extend(&grid, side) else { continue };
                match side {
                    Side::Bottom => grid.push(new),
                    Side::Top => grid.insert(0, new),
                    Side::Right => grid.iter_mut().zip(new).for_each(|(r, q)| r.push(q)),
                    Side::Left => grid.iter_mut().zip(new).for_each(|(r, q)| r.insert(0, q)),
                }
                grew = true;
            }
            if grid.len().max(grid[0].len()) > max_side {
                return None;
            }
            if !grew {
                return Some(grid);
            }
        }
    }

    /// Tries the grid's missing cells again, predicted from all their neighbours, and keeps
    /// those found as [`GridSearch::weak_corner`]s.
    fn fill_holes(&self, grid: &mut Grid) {
        for r in 0..grid.len() {
            for c in 0..grid[r].len() {
                if grid[r][c].is_some() {
                    continue;
                }
                let (ri, ci) = (r as i64, c as i64);
                let Some(q) = predict_cell(grid, ri, ci) else { continue };
                let spacing = local_spacing(grid, ri, ci, q);
                if spacing.is_finite() {
                    grid[r][c] = self.weak_corner(q, spacing);
                }
            }
        }
    }
}

impl GridSearch<'_> {
    /// Clears the corners of a grown grid that cannot be trusted: two cells on one corner,
    /// a corner far from where its neighbours put it (a weak corner taken on the wrong
    /// junction; the worst first, one at a time), and — when `strict` — every corner that
    /// fails the full X-corner test (a corner dimmed by glare, whose refined position is
    /// biased by the glare's gradient).
    fn verify(&self, grid: &mut Grid, strict: bool) {
        let cells: Vec<(usize, usize)> =
            (0..grid.len()).flat_map(|r| (0..grid[r].len()).map(move |c| (r, c))).collect();
        for (i, &(r, c)) in cells.iter().enumerate() {
            for &(r2, c2) in &cells[i + 1..] {
                if let (Some(a), Some(b)) = (grid[r][c], grid[r2][c2])
                    && (a - b).norm() < MIN_LINK_PX
                {
                    grid[r][c] = None;
                    grid[r2][c2] = None;
                }
            }
        }
        loop {
            let mut worst: Option<(f64, usize, usize)> = None;
            for &(r, c) in &cells {
                let Some(p) = grid[r][c].take() else { continue };
                let (ri, ci) = (r as i64, c as i64);
                if let Some(q) = predict_cell(grid, ri, ci) {
                    let spacing = local_spacing(grid, ri, ci, q);
                    let off = (p - q).norm() / spacing;
                    if off > MAX_NEIGHBOUR_OFFSET_FRACTION && worst.is_none_or(|(w, _, _)| off > w) {
                        worst = Some((off, r, c));
                    }
                }
                grid[r][c] = Some(p);
            }
            match worst {
                Some((_, r, c)) => grid[r][c] = None,
                None => break,
            }
        }
        if strict {
            for &(r, c) in &cells {
                let Some(p) = grid[r][c] else { continue };
                let spacing = local_spacing(grid, r as i64, c as i64, p);
                if !spacing.is_finite() || !self.x_corner(p, spacing) {
                    grid[r][c] = None;
                }
            }
        }
    }
}

impl GridSearch<'_> {
    /// Whether the cells just beyond the grid's `side` alternate dark and bright, as the
    /// squares beyond a board's outermost inner corners do; beyond a false line along the
    /// board's edge (a dark background touching the squares) lies the background or the
    /// white margin.
    fn squares_beyond(&self, grid: &Grid, side: Side) -> bool {
        let (rows, cols) = (grid.len(), grid[0].len());
        if rows < 2 || cols < 2 {
            return false;
        }
        let n = match side {
            Side::Top | Side::Bottom => cols,
            Side::Left | Side::Right => rows,
        };
        let cell = |k: usize| match side {
            Side::Top => (grid[0][k], grid[1][k]),
            Side::Bottom => (grid[rows - 1][k], grid[rows - 2][k]),
            Side::Left => (grid[k][0], grid[k][1]),
            Side::Right => (grid[k][cols - 1], grid[k][cols - 2]),
        };
        let values: Vec<Option<f64>> = (0..n - 1)
            .map(|k| match (cell(k), cell(k + 1)) {
                ((Some(a), Some(ai)), (Some(b), Some(bi))) => {
                    let outward = ((a - ai) + (b - bi)) * 0.5;
                    self.image.sample(Point2::from((a.coords + b.coords) * 0.5) + outward * 0.5)
                }
                _ => None,
            })
            .collect();
        let (mut pairs, mut alternating) = (0usize, 0usize);
        for w in values.windows(2) {
            if let [Some(a), Some(b)] = w {
                pairs += 1;
                if (a - b).abs() >= self.config.min_edge_contrast {
                    alternating += 1;
                }
            }
        }
        pairs >= MIN_BEYOND_PAIRS && alternating as f64 >= MIN_BEYOND_FRACTION * pairs as f64
    }

    /// A grid one line longer than the board along one side: drops the end line beyond
    /// which no squares lie (see [`GridSearch::squares_beyond`]), when exactly one end is
    /// such a line and the new end has squares beyond it. Whether the grid now has the
    /// board's shape.
    fn trim_to_board(&self, grid: &mut Grid, board: &Board) -> bool {
        let shape = |g: &Grid| (g[0].len(), g.len());
        let fits =
            |(w, h): (usize, usize)| (w, h) == (board.cols, board.rows) || (w, h) == (board.rows, board.cols);
        let (w, h) = shape(grid);
        if fits((w, h)) {
            return true;
        }
        let rows_long = fits((w, h - 1));
        let cols_long = fits((w - 1, h));
        let (first, last) = match (rows_long, cols_long) {
            (true, false) => (Side::Top, Side::Bottom),
            (false, true) => (Side::Left, Side::Right),
            _ => return false,
        };
        let drop_side = match (self.squares_beyond(grid, first), self.squares_beyond(grid, last)) {
            (true, false) => last,
            (false, true) => first,
            _ => return false,
        };
        match drop_side {
            Side::Top => {
                grid.remove(0);
            }
            Side::Bottom => {
                grid.pop();
            }
            Side::Left => grid.iter_mut().for_each(|r| {
                r.remove(0);
            }),
            Side::Right => grid.iter_mut().for_each(|r| {
                r.pop();
            }),
        }
        self.squares_beyond(grid, drop_side)
    }
}

/// [`GridSearch::squares_beyond`] needs this many pairs of neighbouring cells sampled …
const MIN_BEYOND_PAIRS: usize = 2;
/// … and this fraction of them differing by the edge contrast.
const MIN_BEYOND_FRACTION: f64 = 0.6;

/// The distance from `q` to the nearest predicted 4-neighbour of cell (`row`, `col`), pixels
/// (infinite when none is predicted).
fn local_spacing(grid: &Grid, row: i64, col: i64, q: Point2<f64>) -> f64 {
    [(row - 1, col), (row + 1, col), (row, col - 1), (row, col + 1)]
        .iter()
        .filter_map(|&(a, b)| predict_cell(grid, a, b))
        .map(|p| (p - q).norm())
        .filter(|d| *d >= MIN_LINK_PX)
        .fold(f64::INFINITY, f64::min)
}

/// [`GridSearch::verify`] clears a corner farther than this fraction of the local spacing
/// from the prediction of its neighbours.
const MAX_NEIGHBOUR_OFFSET_FRACTION: f64 = 0.2;

/// A grid of corners under construction, `grid[row][col]`; `None` where a corner is missing.
pub type Grid = Vec<Vec<Option<Point2<f64>>>>;

/// A side of the grid.
#[derive(Debug, Clone, Copy)]
enum Side {
    Top,
    Bottom,
    Left,
    Right,
}

/// A new line needs at least this fraction of strong corners (linked X-corners) …
const MIN_LINE_STRONG_FRACTION: f64 = 0.3;
/// … and at least this many.
const MIN_LINE_STRONG: usize = 2;
/// A weak corner (dimmed by glare) passes the X-corner test at this fraction of
/// [`DetectorConfig::min_edge_contrast`].
const WEAK_CONTRAST_FRACTION: f64 = 0.4;
/// The local homography of [`predict_cell`] uses the known corners within this many cells …
const PREDICT_WINDOWS: [i64; 3] = [2, 3, 4];
/// … and needs at least this many of them.
const PREDICT_MIN_POINTS: usize = 6;

/// The grid's corner at (`row`, `col`) if known, else its prediction by a homography from
/// grid indices to pixels fitted to the known corners nearby (the smallest window of
/// [`PREDICT_WINDOWS`] with [`PREDICT_MIN_POINTS`] corners over at least two rows and two
/// columns); `row`/`col` may lie outside the grid.
fn predict_cell(grid: &Grid, row: i64, col: i64) -> Option<Point2<f64>> {
    if row >= 0
        && col >= 0
        && let Some(Some(p)) = grid.get(row as usize).and_then(|r| r.get(col as usize))
    {
        return Some(*p);
    }
    for w in PREDICT_WINDOWS {
        let mut from = Vec::new();
        let mut to = Vec::new();
        let (mut rows_seen, mut cols_seen) = (Vec::new(), Vec::new());
        for (r, line) in grid.iter().enumerate() {
            for (c, p) in line.iter().enumerate() {
                let Some(p) = p else { continue };
                if (r as i64 - row).abs() <= w && (c as i64 - col).abs() <= w {
                    from.push(Point2::new(c as f64, r as f64));
                    to.push(*p);
                    if !rows_seen.contains(&r) {
                        rows_seen.push(r);
                    }
                    if !cols_seen.contains(&c) {
                        cols_seen.push(c);
                    }
                }
            }
        }
        // Well supported: three rows and three columns, the target at most one cell beyond.
        let near = |seen: &[usize], i: i64| {
            let lo = seen.iter().min().map_or(i64::MAX, |&v| v as i64);
            let hi = seen.iter().max().map_or(i64::MIN, |&v| v as i64);
            i >= lo - 1 && i <= hi + 1
        };
        if from.len() >= PREDICT_MIN_POINTS
            && rows_seen.len() >= 3
            && cols_seen.len() >= 3
            && near(&rows_seen, row)
            && near(&cols_seen, col)
        {
            let h = crate::geometry::homography_dlt(&from, &to).ok()?;
            let q = crate::geometry::apply_homography(&h, &Point2::new(col as f64, row as f64));
            return (q.x.is_finite() && q.y.is_finite()).then_some(q);
        }
    }
    None
}

/// Orders a grid of image points (`grid[row][col]`, any of its 8 symmetries) into the board's
/// corner order: `cols` corners per row, board z (= x × y) towards the camera, which in the
/// image means x then y turn counter-clockwise (image y points down); of the orders left,
/// the one whose first corner is highest in the image (smallest y, then smallest x). `None`
/// when the grid's shape is not `cols × rows` or `rows × cols`.
///
/// The plain reference of the order [`detect_board_corners`] gives grids with missing corners.
pub fn canonical_order(grid: &[Vec<Point2<f64>>], cols: usize, rows: usize) -> Option<Vec<Point2<f64>>> {
    let t = canonical_symmetry(grid, cols, rows)?;
    Some((0..rows).flat_map(|r| (0..cols).map(move |c| (r, c))).map(|(r, c)| t.get(grid, r, c)).collect())
}

/// One of the 8 symmetries of a grid, as an index map from the board's (row, col) to the grid's.
#[derive(Debug, Clone, Copy)]
struct Symmetry {
    transpose: bool,
    flip_x: bool,
    flip_y: bool,
    /// The board's corners per row and per column.
    cols: usize,
    rows: usize,
}

impl Symmetry {
    /// The grid cell of board corner (`row`, `col`).
    fn cell(&self, row: usize, col: usize) -> (usize, usize) {
        let col = if self.flip_x { self.cols - 1 - col } else { col };
        let row = if self.flip_y { self.rows - 1 - row } else { row };
        if self.transpose { (col, row) } else { (row, col) }
    }

    fn get<T: Copy>(&self, grid: &[Vec<T>], row: usize, col: usize) -> T {
        let (r, c) = self.cell(row, col);
        grid[r][c]
    }
}

/// The symmetry [`canonical_order`] applies.
fn canonical_symmetry(grid: &[Vec<Point2<f64>>], cols: usize, rows: usize) -> Option<Symmetry> {
    let h = grid.len();
    let w = grid.first()?.len();
    if grid.iter().any(|r| r.len() != w) {
        return None;
    }
    let mut best: Option<(Symmetry, Point2<f64>)> = None;
    for transpose in [false, true] {
        let (gw, gh) = if transpose { (h, w) } else { (w, h) };
        if (gw, gh) != (cols, rows) {
            continue;
        }
        for flip_x in [false, true] {
            for flip_y in [false, true] {
                let t = Symmetry { transpose, flip_x, flip_y, cols, rows };
                let o = t.get(grid, 0, 0);
                let dx = t.get(grid, 0, 1) - o;
                let dy = t.get(grid, 1, 0) - o;
                if dx.x * dy.y - dx.y * dy.x >= 0.0 {
                    continue;
                }
                if best.is_none_or(|(_, b)| (o.y, o.x) < (b.y, b.x)) {
                    best = Some((t, o));
                }
            }
        }
    }
    best.map(|(t, _)| t)
}

/// A board found in an image: the corners seen, with their board indices.
#[derive(Debug, Clone, PartialEq)]
pub struct BoardCorners {
    /// Board index (`row * cols + col`, see [`Board`]) of each corner, ascending.
    pub corner_ids: Vec<usize>,
    /// The corners' pixels, in the order of `corner_ids`.
    pub corners_px: Vec<Point2<f64>>,
}

impl BoardCorners {
    /// Whether every corner of `board` was found.
    pub fn is_complete(&self, board: &Board) -> bool {
        self.corners_px.len() == board.corner_count()
    }
}

/// Cell (`row`, `col`) by one homography fitted to every known corner of the grid.
fn predict_global(grid: &Grid, row: usize, col: usize) -> Option<Point2<f64>> {
    let mut from = Vec::new();
    let mut to = Vec::new();
    for (r, line) in grid.iter().enumerate() {
        for (c, p) in line.iter().enumerate() {
            if let Some(p) = p {
                from.push(Point2::new(c as f64, r as f64));
                to.push(*p);
            }
        }
    }
    let h = crate::geometry::homography_dlt(&from, &to).ok()?;
    let q = crate::geometry::apply_homography(&h, &Point2::new(col as f64, row as f64));
    (q.x.is_finite() && q.y.is_finite()).then_some(q)
}

/// Orders a grid with missing corners as [`canonical_order`] does, deciding the order on the
/// grid completed by [`predict_cell`].
fn canonical_partial(grid: &Grid, board: &Board) -> Option<BoardCorners> {
    let mut full = Vec::with_capacity(grid.len());
    for r in 0..grid.len() {
        let line: Option<Vec<Point2<f64>>> = (0..grid[r].len())
            .map(|c| predict_cell(grid, r as i64, c as i64).or_else(|| predict_global(grid, r, c)))
            .collect();
        full.push(line?);
    }
    let t = canonical_symmetry(&full, board.cols, board.rows)?;
    let mut out = BoardCorners { corner_ids: Vec::new(), corners_px: Vec::new() };
    for row in 0..board.rows {
        for col in 0..board.cols {
            if let Some(p) = t.get(grid, row, col) {
                out.corner_ids.push(row * board.cols + col);
                out.corners_px.push(p);
            }
        }
    }
    Some(out)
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
/// ([`UPSAMPLE_FACTORS`]). Ignores [`DetectorConfig::min_corner_fraction`]: see
/// [`detect_board_corners`] for boards partly hidden by glare.
pub fn detect_board(image: &GrayImage, board: &Board, config: &DetectorConfig) -> Option<Vec<Point2<f64>>> {
    let complete = DetectorConfig { min_corner_fraction: 1.0, ..*config };
    detect_board_corners(image, board, &complete).map(|b| b.corners_px)
}

/// Finds the board in a grey image as [`detect_board`] does, and also a board with missing
/// corners (washed out by glare): its grid must span the whole board (so every corner's
/// index is known), with at least [`DetectorConfig::min_corner_fraction`] of the corners.
/// A complete board at any scale is preferred to a partial one.
pub fn detect_board_corners(
    image: &GrayImage,
    board: &Board,
    config: &DetectorConfig,
) -> Option<BoardCorners> {
    let raw = FloatImage::from_gray(image);
    let min_corners = ((config.min_corner_fraction.clamp(0.0, 1.0) * board.corner_count() as f64).ceil()
        as usize)
        .max(MIN_PARTIAL_CORNERS)
        .min(board.corner_count());
    let mut partial = None;
    match detect_in(&raw, board, config, min_corners) {
        Some(found) if found.is_complete(board) => return Some(found),
        found => partial = partial.or(found),
    }
    if let Some(corners_px) = crate::blobs::detect_board_blobs(image, board) {
        return Some(BoardCorners { corner_ids: (0..corners_px.len()).collect(), corners_px });
    }
    if partial.is_some() {
        return partial;
    }
    for &factor in UPSAMPLE_FACTORS {
        let scaled = upsample(&raw, factor);
        if let Some(mut found) = detect_in(&scaled, board, config, min_corners) {
            let s = factor as f64;
            // Pixel centres at integers in both images: x = (x' + 0.5) / s − 0.5.
            for p in &mut found.corners_px {
                *p = Point2::new((p.x + 0.5) / s - 0.5, (p.y + 0.5) / s - 0.5);
            }
            return Some(found);
        }
    }
    None
}

/// A partial board needs at least this many corners whatever
/// [`DetectorConfig::min_corner_fraction`] says (a pose needs well over 4).
pub const MIN_PARTIAL_CORNERS: usize = 8;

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

/// Grows grids from the strongest candidates; the first complete board, else the partial
/// board with the most corners (at least `min_corners`).
fn detect_in(
    raw: &FloatImage,
    board: &Board,
    config: &DetectorConfig,
    min_corners: usize,
) -> Option<BoardCorners> {
    let blurred = gaussian_blur(raw, config.blur_sigma_px);
    let response = saddle_response(&blurred);
    let points = x_candidates(&blurred, &response, config);
    let search = GridSearch { image: &blurred, points: &points, config };
    let max_side = board.cols.max(board.rows);
    let mut best: Option<BoardCorners> = None;
    // Corners of the boards already grown: seeds among them would grow the same board.
    let mut covered: Vec<Point2<f64>> = Vec::new();
    for &seed in points.iter().take(MAX_SEEDS) {
        if covered.iter().any(|q| (q - seed).norm() < SEED_COVERED_PX) {
            continue;
        }
        let Some(grid) = search.seed(seed) else { continue };
        let grid: Grid = grid.into_iter().map(|r| r.into_iter().map(Some).collect()).collect();
        // One line more than the board: a false line along its edge, trimmed below.
        let Some(mut grid) = search.grow(grid, max_side + 1) else { continue };
        if !search.trim_to_board(&mut grid, board) {
            continue;
        }
        search.fill_holes(&mut grid);
        search.verify(&mut grid, STRICT_OUTPUT);
        let Some(found) = canonical_partial(&grid, board) else { continue };
        if found.is_complete(board) {
            return Some(found);
        }
        covered.extend(found.corners_px.iter().copied());
        if found.corners_px.len() >= min_corners
            && best.as_ref().is_none_or(|b| found.corners_px.len() > b.corners_px.len())
        {
            best = Some(found);
        }
    }
    best
}

/// Whether the boards found keep only corners that pass the full X-corner test.
const STRICT_OUTPUT: bool = true;

/// A seed within this distance of a corner of a board already grown is skipped, pixels.
const SEED_COVERED_PX: f64 = 2.0;

/// What the detector saw, for debugging: the candidates and the largest grid grown.
#[doc(hidden)]
pub fn debug_detect(image: &GrayImage, board: &Board, config: &DetectorConfig) -> (Vec<Point2<f64>>, Grid) {
    let raw = FloatImage::from_gray(image);
    let blurred = gaussian_blur(&raw, config.blur_sigma_px);
    let response = saddle_response(&blurred);
    let points = x_candidates(&blurred, &response, config);
    let search = GridSearch { image: &blurred, points: &points, config };
    let mut best: Grid = Vec::new();
    let count = |g: &Grid| g.iter().flatten().filter(|p| p.is_some()).count();
    for &seed in points.iter().take(MAX_SEEDS) {
        let Some(grid) = search.seed(seed) else { continue };
        let grid: Grid = grid.into_iter().map(|r| r.into_iter().map(Some).collect()).collect();
        let Some(mut grid) = search.grow(grid, 2 * board.cols.max(board.rows)) else { continue };
        search.fill_holes(&mut grid);
        if count(&grid) > count(&best) {
            best = grid;
        }
    }
    (points, best)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use proptest::prelude::*;

    /// A `rows × cols` grid of a random homography of the integer lattice.
    fn lattice(h: &[f64], rows: usize, cols: usize) -> Vec<Vec<Point2<f64>>> {
        let m = nalgebra::Matrix3::new(
            30.0 + 10.0 * h[0],
            8.0 * h[1],
            300.0,
            8.0 * h[2],
            30.0 + 10.0 * h[3],
            200.0,
            0.01 * h[4],
            0.01 * h[5],
            1.0,
        );
        (0..rows)
            .map(|r| {
                (0..cols)
                    .map(|c| crate::geometry::apply_homography(&m, &Point2::new(c as f64, r as f64)))
                    .collect()
            })
            .collect()
    }

    /// The grid turned by one of its symmetries (transpose, mirror x, mirror y).
    fn symmetric(grid: &[Vec<Point2<f64>>], s: u8) -> Vec<Vec<Point2<f64>>> {
        let mut g: Vec<Vec<Point2<f64>>> = grid.to_vec();
        if s & 1 != 0 {
            g = (0..g[0].len()).map(|c| g.iter().map(|r| r[c]).collect()).collect();
        }
        if s & 2 != 0 {
            g.iter_mut().for_each(|r| r.reverse());
        }
        if s & 4 != 0 {
            g.reverse();
        }
        g
    }

    proptest! {
        /// On complete grids the order with missing corners allowed (the fast path of
        /// `detect_board_corners`) equals `canonical_order` (the plain reference), whatever
        /// symmetry the grid was grown in.
        #[test]
        fn partial_order_matches_the_reference_on_full_grids(
            h in prop::collection::vec(-1.0f64..1.0, 6),
            s in 0u8..8,
        ) {
            let board = Board::new(8, 6, 0.1).unwrap();
            let grid = symmetric(&lattice(&h, 6, 8), s);
            let reference = canonical_order(&grid, 8, 6).unwrap();
            let full: Grid = grid.iter().map(|r| r.iter().copied().map(Some).collect()).collect();
            let fast = canonical_partial(&full, &board).unwrap();
            prop_assert_eq!(fast.corner_ids, (0..48).collect::<Vec<_>>());
            prop_assert_eq!(fast.corners_px, reference);
        }

        /// With corners missing, every corner left keeps the index it has in the full grid.
        #[test]
        fn missing_corners_keep_their_indices(
            h in prop::collection::vec(-1.0f64..1.0, 6),
            s in 0u8..8,
            holes in prop::collection::vec((0usize..6, 0usize..8), 0..12),
        ) {
            let board = Board::new(8, 6, 0.1).unwrap();
            let lat = lattice(&h, 6, 8);
            let reference = canonical_order(&symmetric(&lat, s), 8, 6).unwrap();
            let mut holed: Vec<Vec<Option<Point2<f64>>>> =
                lat.iter().map(|r| r.iter().copied().map(Some).collect()).collect();
            // Keep the four grid corners so the order is decided on the same points.
            for &(r, c) in &holes {
                if !((r == 0 || r == 5) && (c == 0 || c == 7)) {
                    holed[r][c] = None;
                }
            }
            let grid = symmetric_options(&holed, s);
            let found = canonical_partial(&grid, &board).unwrap();
            for (id, p) in found.corner_ids.iter().zip(&found.corners_px) {
                prop_assert!((reference[*id] - p).norm() < 1e-9);
            }
        }
    }

    fn symmetric_options(grid: &Grid, s: u8) -> Grid {
        let mut g = grid.clone();
        if s & 1 != 0 {
            g = (0..g[0].len()).map(|c| g.iter().map(|r| r[c]).collect()).collect();
        }
        if s & 2 != 0 {
            g.iter_mut().for_each(|r| r.reverse());
        }
        if s & 4 != 0 {
            g.reverse();
        }
        g
    }

    #[test]
    fn predict_cell_interpolates_a_hole_of_a_homography() {
        let h = [0.3, -0.2, 0.1, 0.2, 0.5, -0.4];
        let lat = lattice(&h, 6, 8);
        let mut grid: Grid = lat.iter().map(|r| r.iter().copied().map(Some).collect()).collect();
        grid[2][3] = None;
        let q = predict_cell(&grid, 2, 3).unwrap();
        assert!((q - lat[2][3]).norm() < 1e-6);
        // Beyond the grid by one line, too.
        let q = predict_cell(&grid, 6, 3).unwrap();
        let truth = lattice(&h, 7, 8)[6][3];
        assert!((q - truth).norm() < 1e-6);
    }
}
