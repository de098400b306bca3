//! Which silhouette pixels of dancer-8view the hull's reprojection misses, and why:
//! `cargo run --release -p voxtrack-hull --example dancer_uncovered -- OUT_DIR [RES…]`
//! (default resolutions 128 256).
//!
//! For every resolution and both carvings (the silhouettes as given, and cleaned by
//! [`GIVEN_SILHOUETTE_CLEANUP`], `voxtrack hull`'s default) it prints per camera the coverage of
//! the given and of the cleaned silhouettes, then sorts the given silhouettes' uncovered pixels:
//! - `speck`: not in the silhouette's largest 8-connected component;
//! - `strand`: in a piece of it that the clean-up removed (8-connected, of what is in the
//!   largest component but not in the cleaned silhouette) reaching more than [`NEAR_PX`] from
//!   the cleaned body (cam 03's door-frame edge on the head, root included);
//! - `border`: within [`NEAR_PX`] of the cleaned body's outline (inside or outside it) and not
//!   in a strand;
//! - `interior`: deeper than [`NEAR_PX`] inside the cleaned body.
//!
//! `cov.body` is the coverage of the given silhouette's body pixels (neither speck nor strand),
//! `bound` the given coverage a hull would reach if it covered every body pixel and nothing else.
//!
//! and, for each class, how far the other views are from confirming the pixel: its
//! refutation distance ([`voxtrack_hull::consistency`]) against the other carved silhouettes,
//! searched in the carved box grown by [`RAY_BOX_GROWTH_M`] (0: a consistent point exists and the
//! pixel is lost to the voxel discretization; a few px: calibration or segmentation error at
//! the outline; ≥ 8 px or unseen: the other views refute it). With `SHIFTS=1` it also measures
//! the silhouette consistency of the calibration itself (every cleaned-silhouette pixel's
//! refutation distance against the other cleaned silhouettes) with all principal points shifted
//! by −1, −0.5, 0, +0.5, +1 px (a 1-based pixel convention would show as a better fit at −1);
//! with `CAMSHIFT=1`, for each camera alone, the principal-point shift in {−1, 0, 1}² px that
//! makes the outline pixels most consistent (one camera off by a pixel would gain clearly);
//! with `ZOOM="CAM:X0,Y0,X1,Y1;…"`, `OUT_DIR/zoom.png`: each region of a camera image, 6 px per
//! pixel, plain and with the given mask's outline in green, one region under the other.
//!
//! Writes `OUT_DIR/uncovered_RES_{raw,cleaned}_camNN.png`: the whole frame with the uncovered
//! pixels by class over the dimmed camera image (magenta speck, yellow strand, orange border
//! with a consistent point on its ray, red border refuted by another view, cyan interior;
//! covered pixels tinted green), then the silhouette's largest component and 40 px around it,
//! 2 px per pixel, scaled to the frame's height: the given mask | the hull's reprojection
//! (green: covered silhouette, red: uncovered, blue: hull outside the silhouette) | the classes; `OUT_DIR/uncovered_RES_{raw,cleaned}_worst2.png` stacks
//! the two cameras with the lowest coverage of the given silhouettes.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};

use nalgebra::{Point3, Vector3};
use rayon::prelude::*;
use voxtrack_camera::CameraRig;
use voxtrack_core::Mask;
use voxtrack_hull::consistency::{SilhouetteConsistency, distance_transform};
use voxtrack_hull::dataset::{
    GIVEN_SILHOUETTE_CLEANUP, clean_masks, fit_workspace, largest_mask_component, load_silhouette_set,
    reprojection_mask,
};
use voxtrack_hull::{Occupancy, OctreeCarver, ViewPolicy, VoxelGrid, largest_component};

/// Pixels from the cleaned body's outline that still count as its border.
const NEAR_PX: f32 = 3.0;
/// The rays are searched in the carved box grown by this much on every side, metres.
const RAY_BOX_GROWTH_M: f64 = 0.3;
/// Step along a ray, metres (≈ 0.5 px at the subject's distance in these cameras).
const RAY_STEP_M: f64 = 0.003;
/// Refutation distances at or above this are reported as "far".
const FAR_PX: f32 = 8.0;

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Class {
    Speck,
    Strand,
    Border,
    Interior,
}
const CLASSES: [Class; 4] = [Class::Speck, Class::Strand, Class::Border, Class::Interior];

/// The refutation distance of pixel `(x, y)` of `cam`, infinite when unseen.
fn refute(cons: &SilhouetteConsistency, cam: usize, x: usize, y: usize) -> f32 {
    cons.refutation(cam, x, y).map_or(f32::INFINITY, |r| r.distance_px)
}

fn consistency<'a>(
    rig: &'a CameraRig,
    masks: &[Mask],
    lo: Point3<f64>,
    hi: Point3<f64>,
) -> SilhouetteConsistency<'a> {
    SilhouetteConsistency::new(rig, masks, lo, hi, RAY_STEP_M).unwrap()
}

/// Pixels of `largest` outside `cleaned` that belong to an 8-connected piece of that
/// difference reaching more than [`NEAR_PX`] from the cleaned body (`to_body`).
fn strands(largest: &Mask, cleaned: &Mask, to_body: &[f32]) -> Mask {
    let (w, h) = (largest.width(), largest.height());
    let removed = Mask::from_fn(w, h, |x, y| largest.get(x, y) && !cleaned.get(x, y));
    let mut seen = Mask::new(w, h);
    let mut out = Mask::new(w, h);
    for y in 0..h {
        for x in 0..w {
            if !removed.get(x, y) || seen.get(x, y) {
                continue;
            }
            let (mut piece, mut stack, mut far) = (Vec::new(), vec![(x, y)], false);
            seen.set(x, y, true);
            while let Some((px, py)) = stack.pop() {
                piece.push((px, py));
                far |= to_body[py * w + px] > NEAR_PX;
                for (nx, ny) in neighbours(px, py, w, h) {
                    if removed.get(nx, ny) && !seen.get(nx, ny) {
                        seen.set(nx, ny, true);
                        stack.push((nx, ny));
                    }
                }
            }
            if far {
                for (px, py) in piece {
                    out.set(px, py, true);
                }
            }
        }
    }
    out
}

fn neighbours(x: usize, y: usize, w: usize, h: usize) -> impl Iterator<Item = (usize, usize)> {
    (-1i64..=1).flat_map(move |dy| (-1i64..=1).map(move |dx| (x as i64 + dx, y as i64 + dy))).filter_map(
        move |(nx, ny)| {
            (nx >= 0 && ny >= 0 && (nx as usize) < w && (ny as usize) < h)
                .then_some((nx as usize, ny as usize))
        },
    )
}

fn classify(
    raw_largest: &Mask,
    strand: &Mask,
    to_body: &[f32],
    to_outside: &[f32],
    w: usize,
    x: usize,
    y: usize,
) -> Class {
    let i = y * w + x;
    if !raw_largest.get(x, y) {
        Class::Speck
    } else if strand.get(x, y) {
        Class::Strand
    } else if to_body[i] > 0.0 || to_outside[i] <= NEAR_PX {
        Class::Border
    } else {
        Class::Interior
    }
}

fn histogram_label(d: f32) -> usize {
    match d {
        0.0 => 0,
        d if d <= 1.5 => 1,
        d if d <= 3.0 => 2,
        d if d < FAR_PX => 3,
        d if d.is_finite() => 4,
        _ => 5,
    }
}
const HIST_LABELS: [&str; 6] = ["0", "≤1.5", "≤3", "<8", "≥8", "unseen by the others"];

fn camera_image(data: &Path, tag: &str) -> Option<image::RgbImage> {
    let dir = data.join("images");
    let mut files: Vec<PathBuf> =
        std::fs::read_dir(&dir).ok()?.filter_map(|e| e.ok().map(|e| e.path())).collect();
    files.sort();
    let f =
        files.into_iter().find(|p| p.file_name().is_some_and(|n| n.to_string_lossy().starts_with(tag)))?;
    Some(image::open(f).ok()?.to_rgb8())
}

/// The carved hull (largest component) on the fitted grid for the masks given.
fn carve(rig: &CameraRig, masks: &[Mask], res: usize) -> (VoxelGrid, Occupancy, usize) {
    let policy = ViewPolicy::default();
    let grid = fit_workspace(rig, masks, res, policy).unwrap();
    let mut occ = Occupancy::new(&grid);
    OctreeCarver::new(&grid, rig, policy).unwrap().carve(masks, &mut occ).unwrap();
    let all = occ.count_ones();
    (grid, largest_component(&occ), all)
}

fn coverage(mask: &Mask, reproj: &Mask) -> f64 {
    let (mut n, mut hit) = (0usize, 0usize);
    for y in 0..mask.height() {
        for x in 0..mask.width() {
            if mask.get(x, y) {
                n += 1;
                hit += usize::from(reproj.get(x, y));
            }
        }
    }
    if n == 0 { 1.0 } else { hit as f64 / n as f64 }
}

fn main() {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/multiview/dancer-8view");
    let out = PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "/tmp/dancer-uncovered".into()));
    std::fs::create_dir_all(&out).unwrap();
    let mut resolutions: Vec<usize> = std::env::args().skip(2).map(|r| r.parse().unwrap()).collect();
    if resolutions.is_empty() {
        resolutions = vec![128, 256];
    }
    let set = load_silhouette_set(&data).unwrap();
    let rig = &set.rig;
    let raw = &set.frames[0].masks;
    let cleaned = clean_masks(raw, &GIVEN_SILHOUETTE_CLEANUP);
    let (w, h) = (raw[0].width(), raw[0].height());
    let raw_largest: Vec<Mask> = raw.iter().map(largest_mask_component).collect();
    let to_body: Vec<Vec<f32>> = cleaned.iter().map(|m| distance_transform(m, true)).collect();
    let to_outside: Vec<Vec<f32>> = cleaned.iter().map(|m| distance_transform(m, false)).collect();
    let strand: Vec<Mask> =
        (0..raw.len()).map(|i| strands(&raw_largest[i], &cleaned[i], &to_body[i])).collect();
    let images: Vec<Option<image::RgbImage>> =
        rig.cameras.iter().map(|c| camera_image(&data, &c.name)).collect();
    for (c, m) in rig.cameras.iter().zip(raw) {
        let n: usize = (0..h).map(|y| (0..w).filter(|&x| m.get(x, y)).count()).sum();
        let d = c.centre().coords.norm();
        println!("{}: {} px in the given silhouette; centre {:.2} m from the origin", c.name, n, d);
    }

    for &res in &resolutions {
        for (label, carved_masks) in [("raw", raw), ("cleaned", &cleaned)] {
            let (grid, occ, all_voxels) = carve(rig, carved_masks, res);
            let mut panels: Vec<(f64, image::RgbImage)> = Vec::new();
            println!(
                "\n== {res} voxels along the longest side, carved from the {label} silhouettes: grid {:?}, \
                 voxel {:.1} mm, {} voxels ({} before keeping the largest component)",
                grid.resolution(),
                grid.voxel_size_m().x * 1000.0,
                occ.count_ones(),
                all_voxels
            );
            let grow = Vector3::repeat(RAY_BOX_GROWTH_M);
            let consistency = consistency(rig, carved_masks, grid.min_m() - grow, grid.max_m() + grow);
            println!(
                "cam   cov.raw cov.clean cov.body bound  uncovered raw px: speck strand border interior | \
                 refutation px [0 ≤1.5 ≤3 <8 ≥8 unseen] by class"
            );
            for (ci, cam) in rig.cameras.iter().enumerate() {
                let reproj = reprojection_mask(&grid, &occ, cam);
                let (cr, cc) = (coverage(&raw[ci], &reproj), coverage(&cleaned[ci], &reproj));
                let uncovered: Vec<(usize, usize)> = (0..h)
                    .flat_map(|y| (0..w).map(move |x| (x, y)))
                    .filter(|&(x, y)| raw[ci].get(x, y) && !reproj.get(x, y))
                    .collect();
                let info: Vec<(Class, f32)> = uncovered
                    .par_iter()
                    .map(|&(x, y)| {
                        let class =
                            classify(&raw_largest[ci], &strand[ci], &to_body[ci], &to_outside[ci], w, x, y);
                        (class, refute(&consistency, ci, x, y))
                    })
                    .collect();
                let mut counts = [0usize; 4];
                let mut hist = [[0usize; 6]; 4];
                for &(class, d) in &info {
                    let k = CLASSES.iter().position(|c| *c == class).unwrap();
                    counts[k] += 1;
                    hist[k][histogram_label(d)] += 1;
                }
                let hist_s: Vec<String> = hist.iter().map(|hh| format!("{hh:?}")).collect();
                // The raw pixels on the body (neither speck nor strand): their coverage, and the
                // best raw coverage any hull of the body could reach (off-body pixels uncovered).
                let total = (0..h).map(|y| (0..w).filter(|&x| raw[ci].get(x, y)).count()).sum::<usize>();
                let off = (0..h)
                    .flat_map(|y| (0..w).map(move |x| (x, y)))
                    .filter(|&(x, y)| {
                        raw[ci].get(x, y) && (!raw_largest[ci].get(x, y) || strand[ci].get(x, y))
                    })
                    .count();
                let body = total - off;
                let body_cov = (body - counts[2] - counts[3]) as f64 / body as f64;
                let bound = body as f64 / total as f64;
                println!(
                    "{}  {cr:.3}   {cc:.3}     {body_cov:.3}   {bound:.3}   {:5} {:5} {:5} {:5}   | \
                     speck {} strand {} border {} interior {}",
                    cam.name,
                    counts[0],
                    counts[1],
                    counts[2],
                    counts[3],
                    hist_s[0],
                    hist_s[1],
                    hist_s[2],
                    hist_s[3]
                );
                let png = out.join(format!("uncovered_{res}_{label}_{}.png", cam.name));
                let panel =
                    render(&raw[ci], &raw_largest[ci], &reproj, &uncovered, &info, images[ci].as_ref());
                panel.save(&png).unwrap();
                panels.push((cr, panel));
            }
            // The two cameras with the lowest coverage of the given silhouettes, one above the other.
            panels.sort_by(|a, b| a.0.total_cmp(&b.0));
            let sheet_w = panels.iter().take(2).map(|p| p.1.width()).max().unwrap_or(1);
            let sheet_h = panels.iter().take(2).map(|p| p.1.height() + 4).sum::<u32>();
            let mut sheet = image::RgbImage::from_pixel(sheet_w, sheet_h, image::Rgb([128, 128, 128]));
            let mut y = 0;
            for (_, p) in panels.iter().take(2) {
                image::imageops::replace(&mut sheet, p, 0, i64::from(y));
                y += p.height() + 4;
            }
            sheet.save(out.join(format!("uncovered_{res}_{label}_worst2.png"))).unwrap();
        }
    }
    println!("refutation histogram columns: {HIST_LABELS:?} px");

    if let Ok(spec) = std::env::var("ZOOM") {
        zoom(&spec, raw, &images, &out.join("zoom.png"));
    }
    if std::env::var("CAMSHIFT").is_ok() {
        camera_shift_search(rig, &cleaned, &to_outside);
    }
    if std::env::var("SHIFTS").is_ok() {
        let policy = ViewPolicy::default();
        let grid = fit_workspace(rig, &cleaned, 128, policy).unwrap();
        let grow = Vector3::repeat(RAY_BOX_GROWTH_M);
        println!("\nSilhouette consistency of the calibration (cleaned silhouettes, every pixel):");
        println!("shift px: fraction of pixels with refutation > 0, > 1.5, > 3 px; mean px");
        for shift in [-1.0, -0.5, 0.0, 0.5, 1.0] {
            let mut shifted = rig.clone();
            for c in &mut shifted.cameras {
                c.intrinsics.cx_px += shift;
                c.intrinsics.cy_px += shift;
            }
            let cons = consistency(&shifted, &cleaned, grid.min_m() - grow, grid.max_m() + grow);
            let mut per_cam = Vec::new();
            let (mut n, mut n0, mut n1, mut n3, mut sum) = (0usize, 0usize, 0usize, 0usize, 0.0f64);
            for (ci, m) in cleaned.iter().enumerate() {
                let px: Vec<(usize, usize)> =
                    (0..h).flat_map(|y| (0..w).map(move |x| (x, y))).filter(|&(x, y)| m.get(x, y)).collect();
                let d: Vec<f32> = px.par_iter().map(|&(x, y)| refute(&cons, ci, x, y)).collect();
                let bad = d.iter().filter(|&&v| v > 1.5).count();
                per_cam.push(bad as f64 / d.len() as f64);
                n += d.len();
                n0 += d.iter().filter(|&&v| v > 0.0).count();
                n1 += bad;
                n3 += d.iter().filter(|&&v| v > 3.0).count();
                sum += d.iter().map(|&v| f64::from(v.min(50.0))).sum::<f64>();
            }
            println!(
                "{shift:+.1}: {:.4} {:.4} {:.4}; mean {:.3}; > 1.5 px per camera {per_cam:.4?}",
                n0 as f64 / n as f64,
                n1 as f64 / n as f64,
                n3 as f64 / n as f64,
                sum / n as f64
            );
        }
    }
}

/// Inconsistency of the boundary pixels (≤ [`NEAR_PX`] deep in the cleaned silhouettes) of every
/// camera: (fraction with refutation > 1.5 px, mean refutation px, per camera fraction).
fn boundary_inconsistency(
    rig: &CameraRig,
    masks: &[Mask],
    boundary: &[Vec<(usize, usize)>],
    lo: Point3<f64>,
    hi: Point3<f64>,
) -> (f64, f64, Vec<f64>) {
    let cons = consistency(rig, masks, lo, hi);
    let (mut n, mut bad, mut sum, mut per) = (0usize, 0usize, 0.0f64, Vec::new());
    for (ci, px) in boundary.iter().enumerate() {
        let d: Vec<f32> = px.par_iter().map(|&(x, y)| refute(&cons, ci, x, y)).collect();
        let b = d.iter().filter(|&&v| v > 1.5).count();
        per.push(b as f64 / d.len().max(1) as f64);
        n += d.len();
        bad += b;
        sum += d.iter().map(|&v| f64::from(v.min(50.0))).sum::<f64>();
    }
    (bad as f64 / n as f64, sum / n as f64, per)
}

/// For each camera alone, the principal-point shift in {−1, 0, 1}² px that makes the boundary
/// pixels most consistent (a calibration off by a pixel in one camera would show as a clear
/// gain there), printed with the gain.
fn camera_shift_search(rig: &CameraRig, cleaned: &[Mask], to_outside: &[Vec<f32>]) {
    let grid = fit_workspace(rig, cleaned, 128, ViewPolicy::default()).unwrap();
    let (lo, hi) = (grid.min_m(), grid.max_m());
    let w = cleaned[0].width();
    let boundary: Vec<Vec<(usize, usize)>> = cleaned
        .iter()
        .zip(to_outside)
        .map(|(m, d)| {
            (0..m.height())
                .flat_map(|y| (0..w).map(move |x| (x, y)))
                .filter(|&(x, y)| m.get(x, y) && d[y * w + x] <= NEAR_PX)
                .collect()
        })
        .collect();
    let (base, base_mean, per) = boundary_inconsistency(rig, cleaned, &boundary, lo, hi);
    println!(
        "\nBoundary pixels ({} in all): fraction with refutation > 1.5 px {base:.4}, mean {base_mean:.3} px; \
         per camera {per:.4?}",
        boundary.iter().map(Vec::len).sum::<usize>()
    );
    println!("one camera's principal point shifted (others as given): best shift, fraction, mean");
    for ci in 0..rig.len() {
        let mut best = ((0.0, 0.0), base, base_mean);
        for dy in [-1.0, 0.0, 1.0] {
            for dx in [-1.0, 0.0, 1.0] {
                if dx == 0.0 && dy == 0.0 {
                    continue;
                }
                let mut shifted = rig.clone();
                shifted.cameras[ci].intrinsics.cx_px += dx;
                shifted.cameras[ci].intrinsics.cy_px += dy;
                let (f, m, _) = boundary_inconsistency(&shifted, cleaned, &boundary, lo, hi);
                if m < best.2 {
                    best = ((dx, dy), f, m);
                }
            }
        }
        println!("{}: {:+?} px: {:.4} {:.3}", rig.cameras[ci].name, best.0, best.1, best.2);
    }
}

/// One camera's picture: the whole frame with the uncovered pixels by class over the dimmed
/// camera image, then three panels of the person's crop (scaled to the frame's height): the
/// given mask, the reprojection, the uncovered classes.
fn render(
    raw: &Mask,
    body: &Mask,
    reproj: &Mask,
    uncovered: &[(usize, usize)],
    info: &[(Class, f32)],
    photo: Option<&image::RgbImage>,
) -> image::RgbImage {
    const SCALE: u32 = 2;
    const MARGIN: usize = 40;
    const GAP: u32 = 4;
    let (w, h) = (raw.width(), raw.height());
    let mut class_at = vec![None; w * h];
    for (&(x, y), &(c, d)) in uncovered.iter().zip(info) {
        class_at[y * w + x] = Some((c, d));
    }
    // The three colours of pixel (x, y): mask, reprojection, classes over the photo.
    let colours = |x: usize, y: usize| -> [[u8; 3]; 3] {
        let (m, r) = (raw.get(x, y), reproj.get(x, y));
        let a = if m { [255, 255, 255] } else { [0, 0, 0] };
        let b = match (m, r) {
            (true, true) => [60, 200, 60],
            (true, false) => [230, 40, 40],
            (false, true) => [60, 90, 230],
            (false, false) => [0, 0, 0],
        };
        let base = photo.map_or([0, 0, 0], |p| {
            let q = p.get_pixel(x as u32, y as u32).0;
            // Dimmed and quantized to 16 levels (the PNG stays small).
            let g = ((u16::from(q[0]) + u16::from(q[1]) + u16::from(q[2])) / 6) & !15;
            [g as u8; 3]
        });
        let c = match class_at[y * w + x] {
            Some((Class::Speck, _)) => [255, 0, 255],
            Some((Class::Strand, _)) => [255, 230, 0],
            Some((Class::Border, 0.0)) => [255, 150, 0],
            Some((Class::Border, _)) => [255, 30, 30],
            Some((Class::Interior, _)) => [0, 230, 255],
            None if m => [base[0] / 2 + 40, base[1] / 2 + 90, base[2] / 2 + 40],
            None => base,
        };
        [a, b, c]
    };
    let (mut x0, mut y0, mut x1, mut y1) = (w, h, 0, 0);
    for y in 0..h {
        for x in 0..w {
            if body.get(x, y) {
                (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
            }
        }
    }
    if x0 > x1 {
        (x0, y0, x1, y1) = (0, 0, w - 1, h - 1);
    }
    let (x0, y0) = (x0.saturating_sub(MARGIN), y0.saturating_sub(MARGIN));
    let (x1, y1) = ((x1 + MARGIN).min(w - 1), (y1 + MARGIN).min(h - 1));
    let (cw, ch) = ((x1 - x0 + 1) as u32, (y1 - y0 + 1) as u32);
    let mut crop =
        image::RgbImage::from_pixel(3 * cw * SCALE + 2 * GAP, ch * SCALE, image::Rgb([128, 128, 128]));
    for yy in 0..ch {
        for xx in 0..cw {
            for (panel, col) in colours(x0 + xx as usize, y0 + yy as usize).into_iter().enumerate() {
                let ox = panel as u32 * (cw * SCALE + GAP);
                for sy in 0..SCALE {
                    for sx in 0..SCALE {
                        crop.put_pixel(ox + xx * SCALE + sx, yy * SCALE + sy, image::Rgb(col));
                    }
                }
            }
        }
    }
    let (fw, fh) = (w as u32, h as u32);
    let crop_w = (u64::from(crop.width()) * u64::from(fh) / u64::from(crop.height())) as u32;
    let crop = image::imageops::resize(&crop, crop_w, fh, image::imageops::FilterType::Nearest);
    let mut img = image::RgbImage::from_pixel(fw + GAP + crop_w, fh, image::Rgb([128, 128, 128]));
    for y in 0..h {
        for x in 0..w {
            img.put_pixel(x as u32, y as u32, image::Rgb(colours(x, y)[2]));
        }
    }
    image::imageops::replace(&mut img, &crop, i64::from(fw + GAP), 0);
    img
}

/// The `ZOOM` picture (module docs): `spec` is `CAM:X0,Y0,X1,Y1` regions separated by `;`.
fn zoom(spec: &str, raw: &[Mask], images: &[Option<image::RgbImage>], path: &Path) {
    const S: u32 = 6;
    const GAP: u32 = 8;
    let mut rows = Vec::new();
    for region in spec.split(';').filter(|r| !r.trim().is_empty()) {
        let (cam, rect) = region.split_once(':').expect("ZOOM region CAM:X0,Y0,X1,Y1");
        let cam: usize = cam.trim().parse().expect("ZOOM camera index");
        let r: Vec<u32> = rect.split(',').map(|v| v.trim().parse().expect("ZOOM coordinate")).collect();
        let m = raw.get(cam).expect("ZOOM camera index in the rig");
        let photo = images[cam].as_ref().expect("ZOOM camera has an image");
        let (x1, y1) = (r[2].min(photo.width()), r[3].min(photo.height()));
        let (x0, y0) = (r[0].min(x1), r[1].min(y1));
        let (w, h) = (x1 - x0, y1 - y0);
        let mut row = image::RgbImage::new(2 * w * S + GAP, h * S);
        let get = |x: i64, y: i64| x >= 0 && y >= 0 && m.get(x as usize, y as usize);
        for y in y0..y1 {
            for x in x0..x1 {
                let p = photo.get_pixel(x, y).0;
                let (xi, yi) = (i64::from(x), i64::from(y));
                let edge = get(xi, yi)
                    && !(get(xi - 1, yi) && get(xi + 1, yi) && get(xi, yi - 1) && get(xi, yi + 1));
                for sy in 0..S {
                    for sx in 0..S {
                        let (ox, oy) = ((x - x0) * S + sx, (y - y0) * S + sy);
                        row.put_pixel(ox, oy, image::Rgb(p));
                        let frame = sx == 0 || sy == 0 || sx == S - 1 || sy == S - 1;
                        let q = if edge && frame { [0, 255, 0] } else { p };
                        row.put_pixel(ox + w * S + GAP, oy, image::Rgb(q));
                    }
                }
            }
        }
        rows.push(row);
    }
    let width = rows.iter().map(image::RgbImage::width).max().unwrap_or(1);
    let height = rows.iter().map(|r| r.height() + GAP).sum::<u32>().max(1);
    let mut sheet = image::RgbImage::new(width, height);
    let mut y = 0;
    for r in &rows {
        image::imageops::replace(&mut sheet, r, 0, i64::from(y));
        y += r.height() + GAP;
    }
    sheet.save(path).unwrap();
}
