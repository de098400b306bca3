//! Labelled clips: loading a directory of BVH files with Bandai Namco JSON labels.

use crate::MotionError;
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use voxtrack_core::JointPositions;
use voxtrack_mocap::Motion;

/// A pose sequence with its movement class.
#[derive(Debug, Clone, PartialEq)]
pub struct LabelledClip {
    /// Movement class, without a dataset prefix (`wave-left-hand`).
    pub label: String,
    /// Canonical joints per frame (world metres, z up).
    pub poses: Vec<JointPositions>,
    /// Frames per second.
    pub fps: f64,
    /// Style when known (`normal`, `feminine`), without a dataset prefix.
    pub style: Option<String>,
    /// File the clip came from, when it came from one.
    pub path: Option<PathBuf>,
}

/// Strips a `dataset-N_` prefix from a label (`dataset-2_walk-turn-left` → `walk-turn-left`).
pub fn strip_dataset_prefix(label: &str) -> &str {
    match label.split_once('_') {
        Some((prefix, rest)) if prefix.starts_with("dataset") && !rest.is_empty() => rest,
        _ => label,
    }
}

/// `(class, style)` from a file stem `<dataset>_<class>_<style>_<NNN>`, if it has that form.
pub fn label_from_file_name(stem: &str) -> Option<(String, String)> {
    let parts: Vec<&str> = stem.split('_').collect();
    if parts.len() < 4 || !parts[0].starts_with("dataset") {
        return None;
    }
    let n = parts.len();
    if parts[n - 1].is_empty() || !parts[n - 1].chars().all(|c| c.is_ascii_digit()) {
        return None;
    }
    Some((parts[1..n - 2].join("_"), parts[n - 2].to_owned()))
}

fn read_label_list(path: &Path) -> Result<Option<Vec<String>>, MotionError> {
    if !path.is_file() {
        return Ok(None);
    }
    let text =
        std::fs::read_to_string(path).map_err(|source| MotionError::Io { path: path.into(), source })?;
    Ok(Some(text.lines().map(str::trim).filter(|l| !l.is_empty()).map(String::from).collect()))
}

fn label_index(json: &serde_json::Value, field: &str) -> Option<u64> {
    json.get(field).and_then(serde_json::Value::as_u64)
}

/// Reads every `*.bvh` in `dir` (sorted by name) with its class.
///
/// The class comes from the clip's JSON label (`<stem>.json`, field `content`, a 0-based
/// index into `content_label.txt` in the same directory) when both exist, else from the
/// file name `<dataset>_<class>_<style>_<NNN>.bvh`; a `dataset-N_` prefix is removed.
/// The style is read the same way (`style`, `style_label.txt`).
pub fn load_labelled_dir(dir: impl AsRef<Path>) -> Result<Vec<LabelledClip>, MotionError> {
    let dir = dir.as_ref();
    let paths = paths_of(dir)?;
    let contents = read_label_list(&dir.join("content_label.txt"))?;
    let styles = read_label_list(&dir.join("style_label.txt"))?;
    paths.par_iter().map(|p| load_labelled_clip(p, contents.as_deref(), styles.as_deref())).collect()
}

/// Reads one clip and its class (see [`load_labelled_dir`]); `contents` / `styles` are the
/// label lists the JSON indices point into.
pub fn load_labelled_clip(
    path: &Path,
    contents: Option<&[String]>,
    styles: Option<&[String]>,
) -> Result<LabelledClip, MotionError> {
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or_default();
    let from_name = label_from_file_name(stem);
    let json_path = path.with_extension("json");
    let mut label = None;
    let mut style = None;
    if json_path.is_file() {
        let text = std::fs::read_to_string(&json_path)
            .map_err(|source| MotionError::Io { path: json_path.clone(), source })?;
        let json: serde_json::Value = serde_json::from_str(&text).map_err(|e| MotionError::Json {
            path: json_path.clone(),
            what: "label file",
            message: e.to_string(),
        })?;
        let lookup =
            |field: &str, list: Option<&[String]>, list_name: &str| -> Result<Option<String>, MotionError> {
                match (label_index(&json, field), list) {
                    (Some(i), Some(list)) => list
                        .get(i as usize)
                        .map(|l| Some(strip_dataset_prefix(l).to_owned()))
                        .ok_or_else(|| MotionError::LabelIndex {
                            path: json_path.clone(),
                            index: i,
                            labels: path.with_file_name(list_name),
                            count: list.len(),
                        }),
                    _ => Ok(None),
                }
            };
        label = lookup("content", contents, "content_label.txt")?;
        style = lookup("style", styles, "style_label.txt")?;
    }
    let label = match (label, &from_name) {
        (Some(l), _) => l,
        (None, Some((l, _))) => l.clone(),
        (None, None) => return Err(MotionError::NoLabel { path: path.into() }),
    };
    let style = style.or(from_name.map(|(_, s)| s));
    let (poses, fps) = load_motion_file(path)?;
    Ok(LabelledClip { label, poses, fps, style, path: Some(path.into()) })
}

/// A tracked pose sequence with its movement class: a tracker's output for a labelled clip
/// (frames it lost are `None`). Training on these teaches the models the tracker's errors
/// ([`crate::learn_supervised_with_tracks`]).
#[derive(Debug, Clone, PartialEq)]
pub struct TrackedClip {
    /// Movement class, without a dataset prefix.
    pub label: String,
    /// Tracked canonical joints per frame (world metres, z up); `None` where lost.
    pub poses: Vec<Option<JointPositions>>,
    /// Frames per second of the sequence (frames not tracked, e.g. with `--every K`, are
    /// `None` entries, so this is the clip's rate).
    pub fps: f64,
    /// Style when known.
    pub style: Option<String>,
    /// Track file it came from.
    pub path: Option<PathBuf>,
}

/// Poses of a track file (`voxtrack-track` JSON, as `voxtrack track`, `voxtrack suite
/// --save-tracks` and `voxtrack recognize --save-track` write it) at the track's frame rate:
/// entry `i` is frame `i` of the sequence (`None` when lost or not tracked), up to the last
/// frame in the file.
pub fn load_track_poses(path: impl AsRef<Path>) -> Result<(Vec<Option<JointPositions>>, f64), MotionError> {
    let path = path.as_ref();
    let track = voxtrack_mocap::Track::read(path)
        .map_err(|e| MotionError::Mocap { path: path.into(), source: Box::new(e) })?;
    let len = track.frames.iter().map(|f| f.index + 1).max().unwrap_or(0);
    let mut poses = vec![None; len];
    for f in &track.frames {
        if !f.lost {
            poses[f.index] = f.positions;
        }
    }
    Ok((poses, track.fps))
}

/// Reads every `*.json` track in `dir` (sorted by name) whose file stem names its class
/// (`<dataset>_<class>_<style>_<NNN>.json`, the stem of the clip it tracks); other JSON
/// files are skipped.
pub fn load_tracked_dir(dir: impl AsRef<Path>) -> Result<Vec<TrackedClip>, MotionError> {
    let dir = dir.as_ref();
    let entries = std::fs::read_dir(dir).map_err(|source| MotionError::Io { path: dir.into(), source })?;
    let mut paths = Vec::new();
    for entry in entries {
        let path = entry.map_err(|source| MotionError::Io { path: dir.into(), source })?.path();
        if path.extension().and_then(|e| e.to_str()).is_some_and(|e| e.eq_ignore_ascii_case("json")) {
            paths.push(path);
        }
    }
    paths.sort();
    paths
        .par_iter()
        .filter_map(|p| {
            let stem = p.file_stem().and_then(|s| s.to_str())?;
            let (label, style) = label_from_file_name(stem)?;
            Some(load_track_poses(p).map(|(poses, fps)| TrackedClip {
                label,
                poses,
                fps,
                style: Some(style),
                path: Some(p.clone()),
            }))
        })
        .collect()
}

/// Reads one BVH clip: canonical joints per frame and frames per second.
pub fn load_motion_file(path: impl AsRef<Path>) -> Result<(Vec<JointPositions>, f64), MotionError> {
    let path = path.as_ref();
    let mocap = |e| MotionError::Mocap { path: path.into(), source: Box::new(e) };
    let motion = Motion::from_bvh_file(path).map_err(mocap)?;
    let poses = motion.canonical_track().map_err(mocap)?;
    Ok((poses, motion.fps()))
}

/// Reads every `*.bvh` in `dir` (sorted by name), without labels: `(path, poses, fps)`.
/// The input of unsupervised learning ([`crate::learn_unsupervised`]).
pub fn load_motion_dir(
    dir: impl AsRef<Path>,
) -> Result<Vec<(PathBuf, Vec<JointPositions>, f64)>, MotionError> {
    paths_of(dir.as_ref())?
        .par_iter()
        .map(|p| load_motion_file(p).map(|(poses, fps)| (p.clone(), poses, fps)))
        .collect()
}

fn paths_of(dir: &Path) -> Result<Vec<PathBuf>, MotionError> {
    let entries = std::fs::read_dir(dir).map_err(|source| MotionError::Io { path: dir.into(), source })?;
    let mut paths = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|source| MotionError::Io { path: dir.into(), source })?;
        let path = entry.path();
        if path.extension().and_then(|e| e.to_str()).is_some_and(|e| e.eq_ignore_ascii_case("bvh")) {
            paths.push(path);
        }
    }
    paths.sort();
    Ok(paths)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names() {
        assert_eq!(strip_dataset_prefix("dataset-2_walk-turn-left"), "walk-turn-left");
        assert_eq!(strip_dataset_prefix("walk"), "walk");
        assert_eq!(
            label_from_file_name("dataset-2_wave-left-hand_feminine_003"),
            Some(("wave-left-hand".into(), "feminine".into()))
        );
        assert_eq!(
            label_from_file_name("dataset-1_walk-back_normal_001").map(|l| l.0),
            Some("walk-back".into())
        );
        assert_eq!(label_from_file_name("131_01"), None);
        assert_eq!(label_from_file_name("dataset-2_walk_normal_x"), None);
    }
}
