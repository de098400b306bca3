//! A fallback detector for boards whose squares are only a few pixels across (a board on the
//! floor seen from across a room), where blur washes out the X-junctions the main detector
//! looks for. Works on boards with an odd number of squares both ways (both inner-corner
//! counts even, like 8×6), whose four corner squares are black.
//!
//! 1. At a few grey thresholds, dark 4-connected components that are holes of one bright
//!    8-connected component (the white board) are the black squares; a bright component with
//!    about as many holes as the board has black squares is a candidate board. When no
//!    threshold gives a board, each hole is split into its basins (flooded from its darkest
//!    pixels, see `split_basins`): blur joins neighbouring black squares at the X-junction
//!    they share, and on a board seen along its diagonal (utrecht cam1 and cam4) that
//!    junction takes the black squares' colour, so no threshold separates them all.
//! 2. The four corner squares are the corners of the holes' convex hull (largest quadrilateral
//!    of its vertices); the number of squares along each side tells the long sides from the
//!    short ones.
//! 3. A homography from the four corners predicts every black square; all must match a hole.
//! 4. Each inner corner is mapped through a homography fitted to the six nearest black
//!    squares' centroids (local, so lens distortion across the board matters little), after
//!    each centroid is corrected for perspective (the image of a square's centre is not the
//!    centroid of its image; the offset comes from the same local homography).
//!
//! The black squares of an oblique board lie much closer along one diagonal than along the
//! other, so clustering links each square by its own neighbour distances. The corners are
//! not refined further: Förstner's refinement with windows small enough for squares 5 px
//! across made them worse on rendered oblique boards (mean error 0.12 → 0.20–0.27 px).

use image::GrayImage;
use nalgebra::Point2;

use crate::board::Board;
use crate::detect::canonical_order;
use crate::geometry::{apply_homography, homography_dlt};

/// Grey thresholds tried, in order (0–255).
const THRESHOLDS: &[u8] = &[150, 130, 170, 190, 110, 90, 70];
/// Two dark regions of a hole are two squares ([`split_basins`]) when both lie this fraction
/// of their contrast to the threshold below the level where they meet.
const MIN_BASIN_DEPTH_FRACTION: f64 = 0.2;
/// Smallest black square, pixels.
const MIN_HOLE_AREA_PX: usize = 2;
/// Holes may differ in area from their median by at most this factor.
const MAX_AREA_RATIO: f64 = 8.0;
/// A hole counts as lying on a hull side within this fraction of the median neighbour
/// distance.
const SIDE_DISTANCE_FRACTION: f64 = 0.3;
/// A predicted square matches a hole within this fraction of the median neighbour distance.
const MATCH_FRACTION: f64 = 0.4;
/// A bright component is a candidate board with this fraction of the board's black squares
/// as holes …
const MIN_HOLE_FRACTION: f64 = 0.8;
/// … up to this fraction (squares split in pieces by noise are merged again).
const MAX_HOLE_FRACTION: f64 = 1.6;
/// Holes closer than this fraction of the median neighbour distance are pieces of one square.
const MERGE_FRACTION: f64 = 0.45;
/// At least this fraction of the black squares must be matched (corner squares always).
const MIN_MATCHED_FRACTION: f64 = 0.9;
/// Boards whose black squares lie further apart than this (pixels) are left to the main
/// detector, which is more accurate where it works.
const MAX_SPACING_PX: f64 = 20.0;
/// A hole farther than this multiple of the distance to its [`LINK_NEIGHBOURS`]-th nearest
/// from every other hole is dropped (with those linked to it).
const MAX_ISOLATION: f64 = 2.0;
/// See [`MAX_ISOLATION`].
const LINK_NEIGHBOURS: usize = 4;
/// Black squares used for each inner corner's local homography.
const LOCAL_SQUARES: usize = 6;

struct Hole {
    centroid: Point2<f64>,
    area: usize,
}

/// Labels connected components of `mask` (8- or 4-connected); returns labels (usize::MAX
/// where the mask is false) and the component count.
fn label(mask: &[bool], width: usize, height: usize, eight: bool) -> (Vec<usize>, usize) {
    let mut labels = vec![usize::MAX; mask.len()];
    let mut count = 0;
    let mut stack = Vec::new();
    for start in 0..mask.len() {
        if !mask[start] || labels[start] != usize::MAX {
            continue;
        }
        labels[start] = count;
        stack.push(start);
        while let Some(i) = stack.pop() {
            let (x, y) = ((i % width) as i64, (i / width) as i64);
            for dy in -1i64..=1 {
                for dx in -1i64..=1 {
                    if (dx == 0 && dy == 0) || (!eight && dx != 0 && dy != 0) {
                        continue;
                    }
                    let (nx, ny) = (x + dx, y + dy);
                    if nx < 0 || ny < 0 || nx >= width as i64 || ny >= height as i64 {
                        continue;
                    }
                    let j = ny as usize * width + nx as usize;
                    if mask[j] && labels[j] == usize::MAX {
                        labels[j] = count;
                        stack.push(j);
                    }
                }
            }
        }
        count += 1;
    }
    (labels, count)
}

/// Groups of holes, one group per bright component with about `wanted` holes: the board's
/// white is a bright component at `threshold`, its holes the black squares. With `split`,
/// each hole is split into its basins ([`split_basins`]): where blur joins neighbouring
/// squares at the X-junction they share (on an oblique board the junction takes the colour
/// of the two squares that meet there at an obtuse angle), one hole holds several squares.
fn hole_groups(image: &GrayImage, threshold: u8, split: bool, wanted: usize) -> Vec<Vec<Hole>> {
    let (w, h) = (image.width() as usize, image.height() as usize);
    let raw = image.as_raw();
    let bright: Vec<bool> = raw.iter().map(|&v| v >= threshold).collect();
    let dark: Vec<bool> = bright.iter().map(|b| !b).collect();
    let (bright_labels, _) = label(&bright, w, h, true);
    let (dark_labels, dark_count) = label(&dark, w, h, false);
    // Per dark component: its pixels, touching the border, the bright labels around it.
    let mut pixels: Vec<Vec<usize>> = vec![Vec::new(); dark_count];
    let mut border = vec![false; dark_count];
    let mut around: Vec<Option<usize>> = vec![None; dark_count];
    let mut mixed = vec![false; dark_count];
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            let d = dark_labels[i];
            if d == usize::MAX {
                continue;
            }
            pixels[d].push(i);
            if x == 0 || y == 0 || x + 1 == w || y + 1 == h {
                border[d] = true;
                continue;
            }
            for j in [i - 1, i + 1, i - w, i + w] {
                let b = bright_labels[j];
                if b != usize::MAX {
                    match around[d] {
                        None => around[d] = Some(b),
                        Some(a) if a != b => mixed[d] = true,
                        Some(_) => {}
                    }
                }
            }
        }
    }
    let mut by_bright: std::collections::BTreeMap<usize, Vec<Hole>> = std::collections::BTreeMap::new();
    for d in 0..dark_count {
        if border[d] || mixed[d] {
            continue;
        }
        let Some(b) = around[d] else { continue };
        let holes =
            if split { split_basins(raw, w, &pixels[d], threshold) } else { vec![hole_of(&pixels[d], w)] };
        by_bright.entry(b).or_default().extend(holes.into_iter().filter(|h| h.area >= MIN_HOLE_AREA_PX));
    }
    let (low, high) =
        ((wanted as f64 * MIN_HOLE_FRACTION) as usize, (wanted as f64 * MAX_HOLE_FRACTION) as usize);
    by_bright.into_values().filter(|holes| (low..=high).contains(&holes.len())).collect()
}

/// The hole made of `pixels` (indices into an image `width` wide).
fn hole_of(pixels: &[usize], width: usize) -> Hole {
    let n = pixels.len().max(1) as f64;
    let (sx, sy) =
        pixels.iter().fold((0.0, 0.0), |(sx, sy), &i| (sx + (i % width) as f64, sy + (i / width) as f64));
    Hole { centroid: Point2::new(sx / n, sy / n), area: pixels.len() }
}

/// Splits one hole (`pixels`, all darker than `threshold`) into basins by flooding it from
/// its darkest pixel up (4-connected): where two regions meet and both lie at least
/// [`MIN_BASIN_DEPTH_FRACTION`] of their contrast to `threshold` below the meeting level,
/// they are two squares, each kept as it was just before they met (its core below the
/// junction); shallower regions (noise) merge into their neighbour.
fn split_basins(raw: &[u8], width: usize, pixels: &[usize], threshold: u8) -> Vec<Hole> {
    let mut order: Vec<usize> = pixels.to_vec();
    order.sort_by_key(|&i| (raw[i], i));
    let index: std::collections::HashMap<usize, usize> =
        order.iter().enumerate().map(|(k, &i)| (i, k)).collect();
    // Union-find over positions in `order`; per root: min level, pixel sums, frozen.
    let n = order.len();
    let mut parent: Vec<usize> = (0..n).collect();
    let mut min_level = vec![0u8; n];
    let mut sums = vec![(0.0f64, 0.0f64, 0usize); n];
    let mut frozen = vec![false; n];
    let mut done = vec![false; n];
    let mut squares = Vec::new();
    fn find(parent: &mut [usize], mut k: usize) -> usize {
        while parent[k] != k {
            parent[k] = parent[parent[k]];
            k = parent[k];
        }
        k
    }
    let deep = |min: u8, level: u8| {
        f64::from(level) - f64::from(min)
            >= MIN_BASIN_DEPTH_FRACTION * (f64::from(threshold) - f64::from(min))
    };
    for k in 0..n {
        let i = order[k];
        let level = raw[i];
        done[k] = true;
        min_level[k] = level;
        sums[k] = ((i % width) as f64, (i / width) as f64, 1);
        let (x, y) = (i % width, i / width);
        let neighbours = [
            (x > 0).then(|| i - 1),
            Some(i + 1).filter(|_| x + 1 < width),
            (y > 0).then(|| i - width),
            Some(i + width),
        ];
        for j in neighbours.into_iter().flatten() {
            let Some(&kj) = index.get(&j) else { continue };
            if !done[kj] {
                continue;
            }
            let (ra, rb) = (find(&mut parent, k), find(&mut parent, kj));
            if ra == rb {
                continue;
            }
            let (deep_a, deep_b) = (deep(min_level[ra], level), deep(min_level[rb], level));
            if deep_a && deep_b || frozen[ra] || frozen[rb] {
                // Two squares meet: keep each (once) as it stands, and the merged region frozen.
                for r in [ra, rb] {
                    if !frozen[r] && deep(min_level[r], level) {
                        let (sx, sy, c) = sums[r];
                        squares.push(Hole { centroid: Point2::new(sx / c as f64, sy / c as f64), area: c });
                    }
                }
                parent[rb] = ra;
                frozen[ra] = true;
            } else {
                parent[rb] = ra;
                min_level[ra] = min_level[ra].min(min_level[rb]);
                let (b0, b1, b2) = sums[rb];
                sums[ra].0 += b0;
                sums[ra].1 += b1;
                sums[ra].2 += b2;
            }
        }
    }
    // Regions that never met another square: whole.
    for k in 0..n {
        if find(&mut parent, k) == k && !frozen[k] {
            let (sx, sy, c) = sums[k];
            squares.push(Hole { centroid: Point2::new(sx / c as f64, sy / c as f64), area: c });
        }
    }
    squares
}

fn cross(o: &Point2<f64>, a: &Point2<f64>, b: &Point2<f64>) -> f64 {
    (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x)
}

/// Convex hull (Andrew's monotone chain), counter-clockwise in a y-up sense, strict.
fn convex_hull(points: &[Point2<f64>]) -> Vec<Point2<f64>> {
    let mut p = points.to_vec();
    p.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    if p.len() < 3 {
        return p;
    }
    let mut hull: Vec<Point2<f64>> = Vec::new();
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &Point2<f64>>> =
            if pass == 0 { Box::new(p.iter()) } else { Box::new(p.iter().rev()) };
        for q in iter {
            while hull.len() >= start + 2 && cross(&hull[hull.len() - 2], &hull[hull.len() - 1], q) <= 0.0 {
                hull.pop();
            }
            hull.push(*q);
        }
        hull.pop();
    }
    hull
}

fn quad_area(q: [&Point2<f64>; 4]) -> f64 {
    0.5 * (cross(q[0], q[1], q[2]) + cross(q[0], q[2], q[3])).abs()
}

fn distance_to_segment(p: &Point2<f64>, a: &Point2<f64>, b: &Point2<f64>) -> f64 {
    let ab = b - a;
    let t = ((p - a).dot(&ab) / ab.norm_squared().max(f64::MIN_POSITIVE)).clamp(0.0, 1.0);
    (p - (a + ab * t)).norm()
}

/// Finds a small board from its black squares; corners in [`canonical_order`], or `None`.
pub fn detect_board_blobs(image: &GrayImage, board: &Board) -> Option<Vec<Point2<f64>>> {
    // Squares per side, and black squares (corners black) per side and in all.
    let (sx, sy) = (board.cols + 1, board.rows + 1);
    if sx % 2 == 0 || sy % 2 == 0 {
        return None;
    }
    let black_total = sx.div_ceil(2) * sy.div_ceil(2) + (sx / 2) * (sy / 2);
    // Squares joined at their shared corners by blur are split in the second pass.
    for split in [false, true] {
        for &t in THRESHOLDS {
            for holes in hole_groups(image, t, split, black_total) {
                if let Some(c) = fit_lattice(&holes, board) {
                    return Some(c);
                }
            }
        }
    }
    None
}

fn median_neighbour_distance(pts: &[Point2<f64>]) -> f64 {
    let mut nn: Vec<f64> = pts
        .iter()
        .enumerate()
        .map(|(i, p)| {
            pts.iter()
                .enumerate()
                .filter(|(j, _)| *j != i)
                .map(|(_, q)| (q - p).norm())
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    nn.sort_by(f64::total_cmp);
    nn[nn.len() / 2]
}

/// Merges holes closer than [`MERGE_FRACTION`] of the spacing (area-weighted centroids).
fn merge_pieces(holes: &[Hole]) -> Vec<Hole> {
    let mut holes: Vec<Hole> = holes.iter().map(|h| Hole { centroid: h.centroid, area: h.area }).collect();
    loop {
        if holes.len() < 2 {
            return holes;
        }
        // The spacing of whole squares: the largest holes' neighbour distance.
        let pts: Vec<Point2<f64>> = holes.iter().map(|h| h.centroid).collect();
        let spacing = median_neighbour_distance(&pts);
        let mut pair = None;
        'search: for i in 0..holes.len() {
            for j in i + 1..holes.len() {
                if (holes[i].centroid - holes[j].centroid).norm() < MERGE_FRACTION * spacing {
                    pair = Some((i, j));
                    break 'search;
                }
            }
        }
        let Some((i, j)) = pair else { return holes };
        let (a, b) = (&holes[i], &holes[j]);
        let area = a.area + b.area;
        let w = a.area as f64 / area as f64;
        let centroid = Point2::from(a.centroid.coords * w + b.centroid.coords * (1.0 - w));
        holes[i] = Hole { centroid, area };
        holes.swap_remove(j);
    }
}

fn fit_lattice(holes: &[Hole], board: &Board) -> Option<Vec<Point2<f64>>> {
    let (sx, sy) = (board.cols + 1, board.rows + 1);
    let holes = merge_pieces(holes);
    if std::env::var_os("BLOBDBG").is_some() {
        eprintln!("  merged {}", holes.len());
    }
    if holes.len() < 4 {
        return None;
    }
    let mut areas: Vec<f64> = holes.iter().map(|h| h.area as f64).collect();
    areas.sort_by(f64::total_cmp);
    let median_area = areas[areas.len() / 2];
    let holes: Vec<Hole> = holes
        .into_iter()
        .filter(|h| {
            (h.area as f64) <= MAX_AREA_RATIO * median_area && (h.area as f64) * MAX_AREA_RATIO >= median_area
        })
        .collect();
    if holes.len() < 4 {
        return None;
    }
    let mut pts: Vec<Point2<f64>> = holes.iter().map(|h| h.centroid).collect();
    // Keep the largest cluster of holes linked within MAX_ISOLATION times their distance to
    // their LINK_NEIGHBOURS-th nearest hole (dark spots elsewhere on the same bright surface
    // are dropped). Per hole, as the black squares of an oblique board lie much closer along
    // one diagonal than along the other.
    {
        let reach: Vec<f64> = pts
            .iter()
            .map(|p| {
                let mut d: Vec<f64> = pts.iter().map(|q| (q - p).norm()).filter(|d| *d > 0.0).collect();
                d.sort_by(f64::total_cmp);
                MAX_ISOLATION * d.get(LINK_NEIGHBOURS - 1).or(d.last()).copied().unwrap_or(0.0)
            })
            .collect();
        let mut cluster = vec![usize::MAX; pts.len()];
        let mut sizes = Vec::new();
        for start in 0..pts.len() {
            if cluster[start] != usize::MAX {
                continue;
            }
            let id = sizes.len();
            cluster[start] = id;
            let mut stack = vec![start];
            let mut size = 0;
            while let Some(i) = stack.pop() {
                size += 1;
                for j in 0..pts.len() {
                    if cluster[j] == usize::MAX && (pts[j] - pts[i]).norm() <= reach[i].min(reach[j]) {
                        cluster[j] = id;
                        stack.push(j);
                    }
                }
            }
            sizes.push(size);
        }
        let biggest = (0..sizes.len()).max_by_key(|&c| sizes[c]).unwrap_or(0);
        pts = pts.iter().zip(&cluster).filter(|(_, c)| **c == biggest).map(|(p, _)| *p).collect();
        if pts.len() < 4 {
            return None;
        }
    }
    let spacing = median_neighbour_distance(&pts);
    if spacing > MAX_SPACING_PX {
        return None;
    }
    let hull = convex_hull(&pts);
    if hull.len() < 4 {
        return None;
    }
    let n = hull.len();
    let mut best: Option<(f64, [usize; 4])> = None;
    for a in 0..n {
        for b in a + 1..n {
            for c in b + 1..n {
                for d in c + 1..n {
                    let area = quad_area([&hull[a], &hull[b], &hull[c], &hull[d]]);
                    if best.is_none_or(|(ba, _)| area > ba) {
                        best = Some((area, [a, b, c, d]));
                    }
                }
            }
        }
    }
    let (_, idx) = best?;
    let quad = idx.map(|i| hull[i]);
    let side_count = |k: usize| {
        let (a, b) = (&quad[k], &quad[(k + 1) % 4]);
        pts.iter().filter(|p| distance_to_segment(p, a, b) < SIDE_DISTANCE_FRACTION * spacing).count()
    };
    let counts = [side_count(0), side_count(1), side_count(2), side_count(3)];
    if std::env::var_os("BLOBDBG").is_some() {
        eprintln!("  P {:?}", pts.iter().map(|p| (p.x.round(), p.y.round())).collect::<Vec<_>>());
        eprintln!("  Q {:?}", quad.iter().map(|p| (p.x.round(), p.y.round())).collect::<Vec<_>>());
        eprintln!("  pts {} spacing {spacing:.1} hull {} counts {counts:?}", pts.len(), hull.len());
    }
    let (long, short) = (sx.div_ceil(2), sy.div_ceil(2));
    // Rotate so that side 0 (quad[0] → quad[1]) runs along x (the long-count side, `sx` squares).
    let start = if counts == [long, short, long, short] {
        0
    } else if counts == [short, long, short, long] {
        1
    } else {
        return None;
    };
    let q: Vec<Point2<f64>> = (0..4).map(|k| quad[(start + k) % 4]).collect();
    // Square centres in board units (squares), corner squares at (0,0) … (sx−1, sy−1).
    let square = |i: usize, j: usize| Point2::new(i as f64, j as f64);
    let corners_sq = [square(0, 0), square(sx - 1, 0), square(sx - 1, sy - 1), square(0, sy - 1)];
    let h = homography_dlt(&corners_sq, &q).ok()?;
    let mut centres: Vec<(Point2<f64>, Point2<f64>)> = Vec::new();
    let mut used = vec![false; pts.len()];
    for j in 0..sy {
        for i in 0..sx {
            if (i + j) % 2 != 0 {
                continue;
            }
            let predicted = apply_homography(&h, &square(i, j));
            let Some((k, d)) = pts
                .iter()
                .enumerate()
                .filter(|(k, _)| !used[*k])
                .map(|(k, p)| (k, (p - predicted).norm()))
                .min_by(|a, b| a.1.total_cmp(&b.1))
            else {
                continue;
            };
            if d > MATCH_FRACTION * spacing {
                continue;
            }
            used[k] = true;
            centres.push((square(i, j), pts[k]));
        }
    }
    let black_total = sx.div_ceil(2) * sy.div_ceil(2) + (sx / 2) * (sy / 2);
    if std::env::var_os("BLOBDBG").is_some() {
        eprintln!("  matched {}", centres.len());
    }
    if (centres.len() as f64) < MIN_MATCHED_FRACTION * black_total as f64 {
        return None;
    }
    // A square's centroid in the image is not the image of its centre: perspective makes its
    // nearer half larger. The offset, from the local homography, is taken off (once).
    let corrected: Vec<(Point2<f64>, Point2<f64>)> = centres
        .iter()
        .map(|(sq, p)| {
            let local = local_homography(&centres, sq)?;
            let quad = [(-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)]
                .map(|(dx, dy)| apply_homography(&local, &Point2::new(sq.x + dx, sq.y + dy)));
            let offset = polygon_centroid(&quad) - apply_homography(&local, sq);
            Some((*sq, p - offset))
        })
        .collect::<Option<_>>()?;
    // Inner corner (c, r) lies at square coordinates (c + 0.5, r + 0.5).
    let mut grid = Vec::with_capacity(board.rows);
    for r in 0..board.rows {
        let mut row = Vec::with_capacity(board.cols);
        for c in 0..board.cols {
            let at = Point2::new(c as f64 + 0.5, r as f64 + 0.5);
            row.push(apply_homography(&local_homography(&corrected, &at)?, &at));
        }
        grid.push(row);
    }
    canonical_order(&grid, board.cols, board.rows)
}

/// The homography from square coordinates to pixels fitted to the [`LOCAL_SQUARES`] black
/// squares nearest to `at` (`centres`: square coordinates, pixel).
fn local_homography(
    centres: &[(Point2<f64>, Point2<f64>)],
    at: &Point2<f64>,
) -> Option<nalgebra::Matrix3<f64>> {
    let mut near: Vec<&(Point2<f64>, Point2<f64>)> = centres.iter().collect();
    near.sort_by(|a, b| (a.0 - at).norm().total_cmp(&(b.0 - at).norm()));
    let (from, to): (Vec<Point2<f64>>, Vec<Point2<f64>>) =
        near.iter().take(LOCAL_SQUARES).map(|(s, p)| (*s, *p)).unzip();
    homography_dlt(&from, &to).ok()
}

/// The area centroid of a simple polygon (shoelace formula).
fn polygon_centroid(points: &[Point2<f64>]) -> Point2<f64> {
    let (mut area, mut cx, mut cy) = (0.0, 0.0, 0.0);
    for (i, a) in points.iter().enumerate() {
        let b = &points[(i + 1) % points.len()];
        let cross = a.x * b.y - b.x * a.y;
        area += cross;
        cx += (a.x + b.x) * cross;
        cy += (a.y + b.y) * cross;
    }
    Point2::new(cx / (3.0 * area), cy / (3.0 * area))
}
