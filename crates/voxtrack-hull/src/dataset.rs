//! Multi-view silhouette datasets and the `voxtrack hull` outputs.
//!
//! Two layouts are read:
//! - **voxtrack** (`DESIGN.md`, written by `voxtrack-synth`): `calibration.toml` (the camera
//!   crate's native rig) and `masks/camNN/NNNNNN.png` (8-bit grey, > 127 = person). The hull is
//!   carved in the default workspace (2.5 × 2.5 × 2.2 m, floor at z = 0) at `resolution`³.
//! - **silhouette set** (`../shared/data/multiview/dancer-8view`): `calibration/camNN.xml`
//!   holding a 3×4 projection matrix (read with `voxtrack_camera::load_many`; the image size
//!   is taken from the silhouettes) and `silhouettes/*camNN*.pbm`, one PBM per camera per
//!   frame, white (PBM 0) on black; files with the same name once `camNN` is removed form one
//!   frame. The workspace is unknown, so it is fitted to the subject ([`fit_workspace`]).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use nalgebra::{Point2, Point3, Vector3};
use voxtrack_camera::{Camera, CameraRig, ImageSize, ImportOptions};
use voxtrack_core::Mask;

use crate::{
    HullError, MaskCleanup, Mesh, Occupancy, OctreeCarver, PbmForeground, ViewPolicy, VoxelGrid, clean_mask,
    largest_component, read_pbm_mask, write_preview_png,
};

/// Default voxels along the longest side of the fitted workspace for `voxtrack hull`.
pub const DEFAULT_RESOLUTION: usize = 128;
/// Voxels along the longest side of the search box used to find the subject.
const SEARCH_RESOLUTION: usize = 96;
/// The search box is the cameras' bounding box grown by this fraction of its longest side on
/// every face (the subject can be below the cameras).
const SEARCH_BOX_GROWTH: f64 = 0.5;
/// The second search box grows the first find by this fraction of its size on every face.
const REFIT_GROWTH_FRACTION: f64 = 0.3;
/// Margin around the subject's bounding box in the fitted workspace, fraction of its size.
const FIT_MARGIN_FRACTION: f64 = 0.08;
/// While searching, a voxel must fall inside this fraction of the silhouettes (so that regions
/// seen by only two cameras do not pass for the subject).
const SEARCH_MIN_VIEW_FRACTION: f64 = 0.75;
/// The clean-up of given silhouettes before carving (thesis §4.1: "filters to remove the
/// isolated pixels and to fill the small gaps"), [`HullConfig`]'s default: isolated pixels
/// removed, an opening by the 5 × 5 square (cuts strands thinner than 5 px off the person, such
/// as the door frame's edge joined to the head in dancer-8view's cam 03), a 3 × 3 closing, and
/// only components of at least 64 px and a tenth of the largest kept (drops specks).
pub const GIVEN_SILHOUETTE_CLEANUP: MaskCleanup = MaskCleanup {
    remove_isolated: true,
    opening_radius_px: 2,
    closing_radius_px: 1,
    min_component_area_px: 64,
    keep_fraction_of_largest: 0.1,
};

/// Preview pixels per voxel.
const PREVIEW_SCALE: u32 = 2;

/// One time instant: one mask per camera, rig order.
#[derive(Debug, Clone)]
pub struct SilhouetteFrame {
    /// The frame's name (the silhouette file name without its camera part and extension).
    pub name: String,
    /// One mask per camera.
    pub masks: Vec<Mask>,
}

/// A calibrated rig and its silhouette frames.
#[derive(Debug, Clone)]
pub struct SilhouetteSet {
    /// The cameras (`cam00`, `cam01`, … in name order).
    pub rig: CameraRig,
    /// The frames, sorted by name.
    pub frames: Vec<SilhouetteFrame>,
}

fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> HullError + '_ {
    move |source| HullError::Io { path: path.to_path_buf(), source }
}

/// The camera tag (`cam00`) in a file name, if any.
fn camera_tag(name: &str) -> Option<String> {
    let at = name.find("cam")?;
    let digits: String = name[at + 3..].chars().take_while(char::is_ascii_digit).collect();
    (!digits.is_empty()).then(|| format!("cam{digits}"))
}

/// Which layout a dataset folder has (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DatasetLayout {
    /// `calibration.toml` + `masks/camNN/NNNNNN.png`.
    Voxtrack,
    /// `calibration/camNN.xml` (projection matrices) + `silhouettes/*camNN*.pbm`.
    SilhouetteSet,
}

/// The layout of `dir`, if it is one of the two.
pub fn detect_layout(dir: &Path) -> Option<DatasetLayout> {
    if dir.join("calibration.toml").is_file() && dir.join("masks").is_dir() {
        Some(DatasetLayout::Voxtrack)
    } else if dir.join("calibration").is_dir() && dir.join("silhouettes").is_dir() {
        Some(DatasetLayout::SilhouetteSet)
    } else {
        None
    }
}

/// Loads a dataset of either layout.
pub fn load_dataset(dir: &Path) -> Result<(DatasetLayout, SilhouetteSet), HullError> {
    match detect_layout(dir) {
        Some(DatasetLayout::Voxtrack) => Ok((DatasetLayout::Voxtrack, load_voxtrack_dataset(dir)?)),
        Some(DatasetLayout::SilhouetteSet) => Ok((DatasetLayout::SilhouetteSet, load_silhouette_set(dir)?)),
        None => Err(HullError::Dataset {
            path: dir.to_path_buf(),
            reason: "neither calibration.toml + masks/ nor calibration/ + silhouettes/".into(),
        }),
    }
}

/// Reads an 8-bit mask PNG (grey or colour; a pixel is set when its first channel is > 127).
pub fn read_png_mask(path: &Path) -> Result<Mask, HullError> {
    let img = image::open(path)
        .map_err(|e| HullError::Image { path: path.to_path_buf(), reason: e.to_string() })?;
    let grey = img.to_luma8();
    Ok(Mask::from_fn(grey.width() as usize, grey.height() as usize, |x, y| {
        grey.get_pixel(x as u32, y as u32).0[0] > MASK_PNG_THRESHOLD
    }))
}

/// A mask PNG pixel above this is the person.
const MASK_PNG_THRESHOLD: u8 = 127;

/// Loads the voxtrack layout: `calibration.toml` and `masks/<camera name>/*.png`.
pub fn load_voxtrack_dataset(dir: &Path) -> Result<SilhouetteSet, HullError> {
    let calib = dir.join("calibration.toml");
    let rig = voxtrack_camera::read_rig(&calib)
        .map_err(|e| HullError::Calibration { path: calib.clone(), reason: e.to_string() })?;
    let mut names: Option<Vec<String>> = None;
    let mut per_camera = Vec::with_capacity(rig.len());
    for cam in &rig.cameras {
        let folder = dir.join("masks").join(&cam.name);
        let mut files: Vec<PathBuf> = std::fs::read_dir(&folder)
            .map_err(io_error(&folder))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("png")))
            .collect();
        files.sort();
        let stems: Vec<String> =
            files.iter().filter_map(|p| p.file_stem().map(|s| s.to_string_lossy().into_owned())).collect();
        match &names {
            None => names = Some(stems),
            Some(n) if *n != stems => {
                return Err(HullError::Dataset {
                    path: folder,
                    reason: "mask files differ from the first camera's".into(),
                });
            }
            Some(_) => {}
        }
        per_camera.push(files);
    }
    let names = names.unwrap_or_default();
    let mut frames = Vec::with_capacity(names.len());
    for (f, name) in names.into_iter().enumerate() {
        let masks = per_camera.iter().map(|files| read_png_mask(&files[f])).collect::<Result<Vec<_>, _>>()?;
        frames.push(SilhouetteFrame { name, masks });
    }
    Ok(SilhouetteSet { rig, frames })
}

/// Loads the silhouette-set layout described in the module docs.
pub fn load_silhouette_set(dir: &Path) -> Result<SilhouetteSet, HullError> {
    let missing = |what: &str, path: PathBuf| HullError::Dataset { path, reason: format!("no {what}") };
    let calib_dir = dir.join("calibration");
    let silh_dir = dir.join("silhouettes");
    if !calib_dir.is_dir() {
        return Err(missing("calibration/ folder", dir.to_path_buf()));
    }
    if !silh_dir.is_dir() {
        return Err(missing("silhouettes/ folder", dir.to_path_buf()));
    }
    let list = |d: &Path, ext: &str| -> Result<Vec<PathBuf>, HullError> {
        let mut v: Vec<PathBuf> = std::fs::read_dir(d)
            .map_err(io_error(d))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case(ext)))
            .collect();
        v.sort();
        Ok(v)
    };
    let calibrations: BTreeMap<String, PathBuf> = list(&calib_dir, "xml")?
        .into_iter()
        .filter_map(|p| Some((camera_tag(&p.file_name()?.to_string_lossy())?, p)))
        .collect();
    if calibrations.is_empty() {
        return Err(missing("calibration/camNN.xml files", calib_dir));
    }
    // frame name → camera tag → mask file
    let mut frames: BTreeMap<String, BTreeMap<String, PathBuf>> = BTreeMap::new();
    for p in list(&silh_dir, "pbm")? {
        let Some(stem) = p.file_stem().map(|s| s.to_string_lossy().into_owned()) else { continue };
        let Some(tag) = camera_tag(&stem) else { continue };
        let frame =
            stem.replacen(&tag, "", 1).replace("__", "_").trim_matches(|c| c == '_' || c == '-').to_string();
        frames.entry(frame).or_default().insert(tag, p);
    }
    if frames.is_empty() {
        return Err(missing("silhouettes/*camNN*.pbm files", silh_dir));
    }
    let mut cameras: Vec<Camera> = Vec::new();
    let mut out_frames = Vec::new();
    for (name, files) in frames {
        let mut masks = Vec::with_capacity(calibrations.len());
        for tag in calibrations.keys() {
            let file = files.get(tag).ok_or_else(|| HullError::Dataset {
                path: silh_dir.clone(),
                reason: format!("frame {name:?} has no silhouette for {tag}"),
            })?;
            masks.push(read_pbm_mask(file, PbmForeground::White)?);
        }
        if cameras.is_empty() {
            for ((tag, path), mask) in calibrations.iter().zip(&masks) {
                let options = ImportOptions {
                    image_size: Some(ImageSize {
                        width_px: mask.width() as u32,
                        height_px: mask.height() as u32,
                    }),
                    camera_name: Some(tag.clone()),
                    ..ImportOptions::default()
                };
                let rig = voxtrack_camera::load_many(&[path], &options)
                    .map_err(|e| HullError::Calibration { path: path.clone(), reason: e.to_string() })?;
                cameras.extend(rig.cameras);
            }
        }
        out_frames.push(SilhouetteFrame { name, masks });
    }
    Ok(SilhouetteSet { rig: CameraRig::new(cameras), frames: out_frames })
}

/// The world axis (0 = x, 1 = y, 2 = z) closest to the cameras' mean "up" direction (their
/// −y image axis), with its sign (+1 or −1).
pub fn up_axis(rig: &CameraRig) -> (usize, f64) {
    let mut up = Vector3::zeros();
    for cam in &rig.cameras {
        up -= cam.world_from_camera().rotation * Vector3::y();
    }
    let axis = (0..3).max_by(|&a, &b| up[a].abs().total_cmp(&up[b].abs())).unwrap_or(2);
    (axis, if up[axis] < 0.0 { -1.0 } else { 1.0 })
}

/// Finds the subject: carves a coarse grid over a box around the cameras with a strict policy,
/// keeps the largest component, carves again around it with `final_policy`, and returns a grid
/// over that component's bounding box plus a margin, with cubic voxels and `resolution` voxels
/// along the longest side.
pub fn fit_workspace(
    rig: &CameraRig,
    masks: &[Mask],
    resolution: usize,
    final_policy: ViewPolicy,
) -> Result<VoxelGrid, HullError> {
    let mut lo = Point3::from(Vector3::repeat(f64::INFINITY));
    let mut hi = Point3::from(Vector3::repeat(f64::NEG_INFINITY));
    for cam in &rig.cameras {
        let c = cam.centre();
        lo = lo.inf(&c);
        hi = hi.sup(&c);
    }
    let grow = (hi - lo).max() * SEARCH_BOX_GROWTH;
    let search = cubic_grid(lo - Vector3::repeat(grow), hi + Vector3::repeat(grow), SEARCH_RESOLUTION)?;
    let policy = ViewPolicy {
        min_views: ((rig.len() as f64 * SEARCH_MIN_VIEW_FRACTION).ceil() as usize).max(2),
        max_misses: 0,
    };
    let mut occ = Occupancy::new(&search);
    OctreeCarver::new(&search, rig, policy)?.carve(masks, &mut occ)?;
    let body = largest_component(&occ);
    let Some((blo, bhi)) = bounds(&search, &body) else {
        return Err(HullError::NoSubject { cameras: rig.len(), min_views: policy.min_views });
    };
    // The strict search policy can clip limbs that some silhouettes miss: carve again with the
    // caller's policy over a generous box around what was found, then fit to that.
    let grow = (bhi - blo) * REFIT_GROWTH_FRACTION + search.voxel_size_m() * 2.0;
    let refit = cubic_grid(blo - grow, bhi + grow, SEARCH_RESOLUTION)?;
    let mut occ = Occupancy::new(&refit);
    OctreeCarver::new(&refit, rig, final_policy)?.carve(masks, &mut occ)?;
    let (blo, bhi) = bounds(&refit, &largest_component(&occ)).unwrap_or((blo, bhi));
    let margin = (bhi - blo) * FIT_MARGIN_FRACTION + refit.voxel_size_m();
    cubic_grid(blo - margin, bhi + margin, resolution)
}

/// A grid over at least `[lo, hi]` with cubic voxels, `resolution` along the longest side.
fn cubic_grid(lo: Point3<f64>, hi: Point3<f64>, resolution: usize) -> Result<VoxelGrid, HullError> {
    let edge = (hi - lo).max() / resolution.max(1) as f64;
    let n = (hi - lo).map(|e| ((e / edge).ceil() as usize).max(1));
    let hi = lo + Vector3::new(n.x as f64, n.y as f64, n.z as f64) * edge;
    VoxelGrid::new(lo, hi, [n.x, n.y, n.z])
}

/// World bounding box (voxel boundaries) of the full voxels, if any.
pub fn bounds(grid: &VoxelGrid, occ: &Occupancy) -> Option<(Point3<f64>, Point3<f64>)> {
    let mut lo = [usize::MAX; 3];
    let mut hi = [0usize; 3];
    for v in occ.iter() {
        for a in 0..3 {
            lo[a] = lo[a].min(v[a]);
            hi[a] = hi[a].max(v[a] + 1);
        }
    }
    if lo[0] == usize::MAX {
        return None;
    }
    let s = grid.voxel_size_m();
    let at =
        |v: [usize; 3]| grid.min_m() + Vector3::new(v[0] as f64 * s.x, v[1] as f64 * s.y, v[2] as f64 * s.z);
    Some((at(lo), at(hi)))
}

/// The hull's reprojection into `camera`: pixel `(x, y)` is set when the ray through its centre
/// passes through a full voxel (3D DDA, Amanatides & Woo).
pub fn reprojection_mask(grid: &VoxelGrid, occ: &Occupancy, camera: &Camera) -> Mask {
    let world_from_camera = camera.world_from_camera();
    let origin = camera.centre();
    Mask::from_fn(camera.width as usize, camera.height as usize, |x, y| {
        let dir = world_from_camera * camera.unproject(&Point2::new(x as f64, y as f64));
        ray_hits(grid, occ, &origin, &dir)
    })
}

/// Fraction of the silhouette's pixels whose centre ray passes through a full voxel (3D DDA,
/// Amanatides & Woo). 1 when the silhouette is empty.
pub fn reprojection_coverage(grid: &VoxelGrid, occ: &Occupancy, camera: &Camera, mask: &Mask) -> f64 {
    let (mut covered, mut total) = (0usize, 0usize);
    let world_from_camera = camera.world_from_camera();
    let origin = camera.centre();
    for y in 0..mask.height() {
        for x in 0..mask.width() {
            if !mask.get(x, y) {
                continue;
            }
            total += 1;
            let dir = world_from_camera * camera.unproject(&Point2::new(x as f64, y as f64));
            if ray_hits(grid, occ, &origin, &dir) {
                covered += 1;
            }
        }
    }
    if total == 0 { 1.0 } else { covered as f64 / total as f64 }
}

/// The largest 8-connected component of a mask's set pixels.
pub fn largest_mask_component(mask: &Mask) -> Mask {
    let (w, h) = (mask.width(), mask.height());
    let mut seen = Mask::new(w, h);
    let mut best: Vec<(usize, usize)> = Vec::new();
    let mut stack = Vec::new();
    for y in 0..h {
        for x in 0..w {
            if !mask.get(x, y) || seen.get(x, y) {
                continue;
            }
            let mut component = Vec::new();
            seen.set(x, y, true);
            stack.push((x, y));
            while let Some((px, py)) = stack.pop() {
                component.push((px, py));
                for dy in -1i64..=1 {
                    for dx in -1i64..=1 {
                        let (nx, ny) = (px as i64 + dx, py as i64 + dy);
                        if nx < 0 || ny < 0 {
                            continue;
                        }
                        let (nx, ny) = (nx as usize, ny as usize);
                        if mask.get(nx, ny) && !seen.get(nx, ny) {
                            seen.set(nx, ny, true);
                            stack.push((nx, ny));
                        }
                    }
                }
            }
            if component.len() > best.len() {
                best = component;
            }
        }
    }
    let mut out = Mask::new(w, h);
    for (x, y) in best {
        out.set(x, y, true);
    }
    out
}

/// A picture of [`reprojection_coverage`]: silhouette pixels whose ray hits the hull in green,
/// silhouette pixels it misses in red, hull-only pixels in blue, background black.
pub fn coverage_image(grid: &VoxelGrid, occ: &Occupancy, camera: &Camera, mask: &Mask) -> image::RgbImage {
    let reprojection = reprojection_mask(grid, occ, camera);
    image::RgbImage::from_fn(mask.width() as u32, mask.height() as u32, |x, y| {
        let (x, y) = (x as usize, y as usize);
        let hit = x < reprojection.width() && y < reprojection.height() && reprojection.get(x, y);
        match (mask.get(x, y), hit) {
            (true, true) => image::Rgb([60, 200, 60]),
            (true, false) => image::Rgb([230, 40, 40]),
            (false, true) => image::Rgb([60, 90, 230]),
            (false, false) => image::Rgb([0, 0, 0]),
        }
    })
}

/// Whether the ray `origin + s·dir`, s ≥ 0, passes through a full voxel.
fn ray_hits(grid: &VoxelGrid, occ: &Occupancy, origin: &Point3<f64>, dir: &Vector3<f64>) -> bool {
    let (lo, hi, size) = (grid.min_m(), grid.max_m(), grid.voxel_size_m());
    // Slab test for the entry and exit parameters.
    let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
    for a in 0..3 {
        if dir[a].abs() < 1e-15 {
            if origin[a] < lo[a] || origin[a] > hi[a] {
                return false;
            }
            continue;
        }
        let (ta, tb) = ((lo[a] - origin[a]) / dir[a], (hi[a] - origin[a]) / dir[a]);
        t0 = t0.max(ta.min(tb));
        t1 = t1.min(ta.max(tb));
    }
    if t0 > t1 {
        return false;
    }
    let res = grid.resolution();
    let entry = origin + dir * (t0 + 1e-12);
    let mut v = [0i64; 3];
    let mut step = [0i64; 3];
    let mut t_max = [f64::INFINITY; 3];
    let mut t_delta = [f64::INFINITY; 3];
    for a in 0..3 {
        let f = ((entry[a] - lo[a]) / size[a]).floor() as i64;
        v[a] = f.clamp(0, res[a] as i64 - 1);
        if dir[a] > 0.0 {
            step[a] = 1;
            t_max[a] = (lo[a] + (v[a] + 1) as f64 * size[a] - origin[a]) / dir[a];
            t_delta[a] = size[a] / dir[a];
        } else if dir[a] < 0.0 {
            step[a] = -1;
            t_max[a] = (lo[a] + v[a] as f64 * size[a] - origin[a]) / dir[a];
            t_delta[a] = -size[a] / dir[a];
        }
    }
    loop {
        if occ.get(v[0] as usize, v[1] as usize, v[2] as usize) {
            return true;
        }
        let a = if t_max[0] < t_max[1] {
            if t_max[0] < t_max[2] { 0 } else { 2 }
        } else if t_max[1] < t_max[2] {
            1
        } else {
            2
        };
        if t_max[a] > t1 {
            return false;
        }
        v[a] += step[a];
        if v[a] < 0 || v[a] >= res[a] as i64 {
            return false;
        }
        t_max[a] += t_delta[a];
    }
}

/// What `voxtrack hull` found for one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameHull {
    /// Frame name.
    pub name: String,
    /// The grid fitted to the subject.
    pub grid: VoxelGrid,
    /// Full voxels (largest component).
    pub voxels: usize,
    /// Extent of the hull along the up axis, world units (metres).
    pub height_m: f64,
    /// Per camera: fraction of silhouette pixels covered by the hull's reprojection.
    pub coverage: Vec<f64>,
    /// Per camera: the same over the silhouette's largest 8-connected component only (the
    /// person without detached specks; a strand joined to the person, such as the door frame's
    /// edge on the head in dancer-8view's cam 03, stays in it).
    pub body_coverage: Vec<f64>,
    /// Per camera: the same over the silhouettes actually carved (after
    /// [`HullConfig::cleanup`]; equal to `coverage` without clean-up).
    pub cleaned_coverage: Vec<f64>,
    /// Written mesh.
    pub ply: PathBuf,
    /// Written preview.
    pub png: PathBuf,
}

/// Settings of [`hull_dataset`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HullConfig {
    /// Voxels along the longest side of the fitted workspace.
    pub resolution: usize,
    /// The carving rule.
    pub policy: ViewPolicy,
    /// Clean-up of the given silhouettes before carving (`None`: carve them as given).
    /// Default [`GIVEN_SILHOUETTE_CLEANUP`].
    pub cleanup: Option<MaskCleanup>,
}

impl Default for HullConfig {
    fn default() -> Self {
        Self {
            resolution: DEFAULT_RESOLUTION,
            policy: ViewPolicy::default(),
            cleanup: Some(GIVEN_SILHOUETTE_CLEANUP),
        }
    }
}

/// The silhouettes cleaned by `config` ([`clean_mask`]), one per input.
pub fn clean_masks(masks: &[Mask], config: &MaskCleanup) -> Vec<Mask> {
    masks.iter().map(|m| clean_mask(m, config)).collect()
}

/// The masks to carve: cleaned when `config.cleanup` says so, else a copy.
fn carving_masks(masks: &[Mask], config: &HullConfig) -> Result<Vec<Mask>, HullError> {
    match &config.cleanup {
        Some(c) => Ok(clean_masks(masks, c)),
        None => Ok(masks.to_vec()),
    }
}

/// Carves one frame: cleans the silhouettes ([`HullConfig::cleanup`]), fits the workspace,
/// carves, keeps the largest component.
pub fn carve_frame(
    rig: &CameraRig,
    masks: &[Mask],
    config: &HullConfig,
) -> Result<(VoxelGrid, Occupancy), HullError> {
    let masks = &carving_masks(masks, config)?;
    let grid = fit_workspace(rig, masks, config.resolution, config.policy)?;
    let mut occ = Occupancy::new(&grid);
    OctreeCarver::new(&grid, rig, config.policy)?.carve(masks, &mut occ)?;
    Ok((grid, largest_component(&occ)))
}

/// `voxtrack hull DATASET --out DIR [--resolution R]`: for every frame writes `DIR/NAME.ply`
/// (marching-tetrahedra mesh of the hull's largest component, binary PLY, world units) and
/// `DIR/NAME.png` (front / side / top depth views), and returns what it measured. Either
/// layout of the module docs.
pub fn hull_dataset(
    dataset: &Path,
    out_dir: &Path,
    config: &HullConfig,
) -> Result<Vec<FrameHull>, HullError> {
    let (layout, set) = load_dataset(dataset)?;
    std::fs::create_dir_all(out_dir).map_err(io_error(out_dir))?;
    let (up, _) = up_axis(&set.rig);
    let mut report = Vec::new();
    // The voxtrack layout has a known workspace: one carver for every frame.
    let mut fixed = match layout {
        DatasetLayout::Voxtrack => {
            let grid = VoxelGrid::default_workspace(config.resolution)?;
            Some((grid, OctreeCarver::new(&grid, &set.rig, config.policy)?, Occupancy::new(&grid)))
        }
        DatasetLayout::SilhouetteSet => None,
    };
    for frame in &set.frames {
        let cleaned = carving_masks(&frame.masks, config)?;
        let (grid, occ) = match &mut fixed {
            Some((grid, carver, occ)) => {
                carver.carve(&cleaned, occ)?;
                (*grid, largest_component(occ))
            }
            None => carve_frame(&set.rig, &cleaned, &HullConfig { cleanup: None, ..*config })?,
        };
        let name = if frame.name.is_empty() { "frame".to_string() } else { frame.name.clone() };
        let ply = out_dir.join(format!("{name}.ply"));
        Mesh::from_occupancy(&grid, &occ).write_ply(&ply)?;
        let png = out_dir.join(format!("{name}.png"));
        write_preview_png(&occ, PREVIEW_SCALE, &png)?;
        let height_m = bounds(&grid, &occ).map_or(0.0, |(lo, hi)| hi[up] - lo[up]);
        let coverage = set
            .rig
            .cameras
            .iter()
            .zip(&frame.masks)
            .map(|(c, m)| reprojection_coverage(&grid, &occ, c, m))
            .collect();
        let body_coverage = set
            .rig
            .cameras
            .iter()
            .zip(&frame.masks)
            .map(|(c, m)| reprojection_coverage(&grid, &occ, c, &largest_mask_component(m)))
            .collect();
        let cleaned_coverage = set
            .rig
            .cameras
            .iter()
            .zip(&cleaned)
            .map(|(c, m)| reprojection_coverage(&grid, &occ, c, m))
            .collect();
        report.push(FrameHull {
            name,
            grid,
            voxels: occ.count_ones(),
            height_m,
            coverage,
            body_coverage,
            cleaned_coverage,
            ply,
            png,
        });
    }
    Ok(report)
}
