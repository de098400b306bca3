//! Every BVH clip under `../shared/data/mocap`: parses, header matches, plausible
//! height, floor, constant bones, left is left. Prints per-dataset figures
//! (`cargo test -p voxtrack-mocap --test dataset -- --nocapture`).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use voxtrack_mocap::{ClipStats, Motion, SkeletonKind};

/// Standing height bounds, metres. Runners lean forward for the whole clip, so running
/// clips ([`FLIGHT_CLIPS`]) never reach their standing height: they get a lower bound.
const MIN_HEIGHT_M: f64 = 1.4;
const MIN_HEIGHT_RUNNING_M: f64 = 1.3;
const MAX_HEIGHT_M: f64 = 2.0;
const FLOOR_TOLERANCE_M: f64 = 0.1;
const BONE_TOLERANCE_M: f64 = 1e-9;
/// Clips with flight phases (both feet off the floor): runs, the dash, CMU 131_03 (hop).
const FLIGHT_CLIPS: [&str; 3] = ["_run_", "_dash_", "131_03"];
/// FK checks on every frame (the whole test takes about a second).
const FK_SAMPLES: usize = usize::MAX;

fn mocap_dir() -> Option<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/mocap");
    dir.is_dir().then_some(dir)
}

fn bvh_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            bvh_files(&p, out);
        } else if p.extension().is_some_and(|x| x.eq_ignore_ascii_case("bvh")) {
            out.push(p);
        }
    }
}

/// `Frames:` and `Frame Time:` read independently of the parser.
fn header(path: &Path) -> (usize, f64) {
    let text = std::fs::read_to_string(path).unwrap();
    let value = |key: &str| {
        text.lines()
            .find_map(|l| l.trim().strip_prefix(key))
            .unwrap_or_else(|| panic!("{}: no {key}", path.display()))
            .trim()
            .to_string()
    };
    (value("Frames:").parse().unwrap(), value("Frame Time:").parse().unwrap())
}

struct Clip {
    path: PathBuf,
    dataset: String,
    kind: SkeletonKind,
    joints: usize,
    stats: ClipStats,
    /// Frames whose lowest foot joint is more than FLOOR_TOLERANCE_M from the floor.
    frames_off_floor: usize,
}

fn dataset_of(dir: &Path, path: &Path) -> String {
    let rel = path.strip_prefix(dir).unwrap();
    let parts: Vec<_> = rel.iter().map(|p| p.to_string_lossy().into_owned()).collect();
    parts[..parts.len() - 1].join("/")
}

#[test]
fn every_clip_parses_and_is_plausible() {
    let Some(dir) = mocap_dir() else {
        eprintln!("skipped: ../shared/data missing");
        return;
    };
    let mut files = Vec::new();
    bvh_files(&dir, &mut files);
    files.sort();
    assert!(files.len() >= 150, "expected ~158 clips, found {}", files.len());

    // Parse in parallel: the machine has few cores, so a handful of threads.
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get()).min(8);
    let chunks: Vec<Vec<PathBuf>> =
        (0..threads).map(|t| files.iter().skip(t).step_by(threads).cloned().collect()).collect();
    let clips: Vec<Clip> = std::thread::scope(|s| {
        let handles: Vec<_> = chunks
            .iter()
            .map(|chunk| {
                let dir = &dir;
                s.spawn(move || {
                    chunk
                        .iter()
                        .map(|path| {
                            let motion = Motion::from_bvh_file(path)
                                .unwrap_or_else(|e| panic!("{} does not parse: {e}", path.display()));
                            let (frames, frame_time) = header(path);
                            assert_eq!(motion.frame_count(), frames, "{}", path.display());
                            assert_eq!(motion.frame_time_secs(), frame_time, "{}", path.display());
                            let stats = motion.clip_stats(FK_SAMPLES).unwrap();
                            // Canonical track exists and is finite.
                            let track = motion.canonical_track().unwrap();
                            assert_eq!(track.len(), frames);
                            assert!(track.iter().all(|p| p.is_finite()));
                            let frames_off_floor = motion
                                .lowest_foot_z_per_frame_m()
                                .iter()
                                .filter(|z| z.abs() > FLOOR_TOLERANCE_M)
                                .count();
                            Clip {
                                frames_off_floor,
                                path: path.clone(),
                                dataset: dataset_of(dir, path),
                                kind: motion.skeleton_kind(),
                                joints: motion.joints().len(),
                                stats,
                            }
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles.into_iter().flat_map(|h| h.join().unwrap()).collect()
    });
    assert_eq!(clips.len(), files.len());

    let mut by_dataset: BTreeMap<&str, Vec<&Clip>> = BTreeMap::new();
    for c in &clips {
        by_dataset.entry(&c.dataset).or_default().push(c);
    }
    println!(
        "dataset clips | height_m min/median/max | lowest foot over clip min/max | \
         median per-frame lowest foot max | per-frame lowest foot max (airborne) | \
         bone err | translated bone change | translated vs offset | left margin min | \
         frames with lowest foot beyond ±0.1 m / frames (clips)"
    );
    for (dataset, cs) in &by_dataset {
        let mut heights: Vec<f64> = cs.iter().map(|c| c.stats.standing_height_m).collect();
        heights.sort_by(f64::total_cmp);
        let fold = |f: &dyn Fn(&ClipStats) -> f64, max: bool| {
            cs.iter().map(|c| f(&c.stats)).fold(
                if max { f64::NEG_INFINITY } else { f64::INFINITY },
                |a, b| {
                    if max { a.max(b) } else { a.min(b) }
                },
            )
        };
        let argmax = |f: &dyn Fn(&ClipStats) -> f64| {
            cs.iter()
                .max_by(|a, b| f(&a.stats).total_cmp(&f(&b.stats)))
                .map(|c| c.path.file_name().unwrap().to_string_lossy().into_owned())
                .unwrap()
        };
        println!(
            "{dataset} {} | {:.3}/{:.3}/{:.3} | {:+.4}/{:+.4} | {:+.4} | {:+.4} ({}) | {:.1e} | {:.1e} | {:.1e} | {:+.3} | {}/{} ({})",
            cs.len(),
            heights[0],
            heights[heights.len() / 2],
            heights[heights.len() - 1],
            fold(&|s| s.lowest_foot_min_m, false),
            fold(&|s| s.lowest_foot_min_m, true),
            fold(&|s| s.lowest_foot_median_m, true),
            fold(&|s| s.lowest_foot_max_m, true),
            argmax(&|s| s.lowest_foot_max_m),
            fold(&|s| s.max_bone_error_m, true),
            fold(&|s| s.max_translated_bone_change_m, true),
            fold(&|s| s.max_translated_bone_vs_offset_m, true),
            fold(&|s| s.left_hip_margin_median_m.unwrap_or(f64::NAN), false),
            cs.iter().map(|c| c.frames_off_floor).sum::<usize>(),
            cs.iter().map(|c| c.stats.frames).sum::<usize>(),
            cs.iter().filter(|c| c.frames_off_floor > 0).count(),
        );
        assert!(
            (MIN_HEIGHT_M..=MAX_HEIGHT_M).contains(&heights[heights.len() / 2]),
            "{dataset}: median standing height {}",
            heights[heights.len() / 2]
        );
    }

    for c in &clips {
        let s = &c.stats;
        let name = c.path.display();
        match c.kind {
            SkeletonKind::Cmu => assert_eq!(c.joints, 31 + 7, "{name}: 31 joints + 7 End Sites"),
            SkeletonKind::BandaiNamco => {
                assert_eq!(c.joints, 22 + 5, "{name}: 22 joints + 5 End Sites")
            }
            SkeletonKind::Unknown => panic!("{name}: skeleton not recognised"),
        }
        let file = c.path.file_name().unwrap().to_string_lossy();
        let flight = FLIGHT_CLIPS.iter().any(|k| file.contains(k));
        let min_height_m = if flight { MIN_HEIGHT_RUNNING_M } else { MIN_HEIGHT_M };
        assert!(
            (min_height_m..=MAX_HEIGHT_M).contains(&s.standing_height_m),
            "{name}: standing height {} m",
            s.standing_height_m
        );
        assert!(
            s.lowest_foot_min_m.abs() <= FLOOR_TOLERANCE_M,
            "{name}: lowest foot over the clip at {} m",
            s.lowest_foot_min_m
        );
        assert!(
            s.lowest_foot_median_m.abs() <= FLOOR_TOLERANCE_M,
            "{name}: median per-frame lowest foot at {} m",
            s.lowest_foot_median_m
        );
        // Per frame, the lowest foot stays near the floor except in the flight phases of
        // running and hopping clips (both feet up), and then for under half the clip.
        if c.frames_off_floor > 0 {
            assert!(
                flight && 2 * c.frames_off_floor < s.frames,
                "{name}: lowest foot beyond ±{FLOOR_TOLERANCE_M} m in {} of {} frames",
                c.frames_off_floor,
                s.frames
            );
        }
        assert!(s.max_bone_error_m <= BONE_TOLERANCE_M, "{name}: bone error {}", s.max_bone_error_m);
        assert!(
            s.max_translated_bone_change_m <= BONE_TOLERANCE_M,
            "{name}: translated bone length changes by {}",
            s.max_translated_bone_change_m
        );
        let margin = s.left_hip_margin_median_m.expect("a planted foot");
        assert!(margin > 0.0, "{name}: l_hip is not on the performer's left ({margin})");
    }
}
