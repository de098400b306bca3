//! Recognition from *tracked* poses, against the truth of the same frames and the truth of
//! the frames the tracker has a pose for.
//!
//! `cargo run --release -p voxtrack-motion --example tracked -- --train DIR --tracks DIR --clips DIR
//! [--train-tracks DIR [--tracks-only]] [--seconds S] [--save-model FILE] [--pose-smoothing S]
//! [--states N] [--ergodic] [--min-variance V] [--kind-diagonal] [--noise A,B] [--discriminants N]
//! [--outlier-weight W] [--outlier-sigma S] [--facing-from-travel] [--oscillation-amplitude A]
//! [--path-turn] [--no-heading-turn] [--no-root-motion] [--turn-window S]`
//!
//! Learns from the truth of the clips in `--train` (and, with `--train-tracks`, from the
//! tracks there of those same training clips, `<clip stem>.json`; tracks of other clips are
//! ignored, so held-out clips stay held out; `--tracks-only`: from those tracks alone), then
//! recognizes every track in `--tracks` (its first `--seconds`)
//! (`<clip stem>.json`, written by `voxtrack recognize --through-tracker --save-track`) and,
//! for comparison, the truth of the same frames (`--clips DIR/<stem>.bvh`) and that truth
//! with the tracker's lost frames removed ("truth where tracked": what the tracked frames
//! could tell at best, so what is lost with the frames rather than by tracking error).
//! Prints the accuracy and confusion matrix of the three, the online latency, and the mean
//! absolute value of every feature from each (which features tracking disturbs).

use std::collections::BTreeMap;
use std::path::PathBuf;
use voxtrack_core::JointPositions;
use voxtrack_motion::features::{feature_names, sequence_features};
use voxtrack_motion::{
    LearnConfig, label_from_file_name, latency_frames, learn_supervised_with_tracks, load_labelled_dir,
    load_motion_file, load_tracked_dir, recognize_with_gaps,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let (mut train, mut tracks, mut clips) = (None, None, None);
    let (mut train_tracks, mut tracks_only, mut seconds, mut save_model) = (None, false, f64::INFINITY, None);
    let mut config = LearnConfig::default();
    while let Some(a) = args.next() {
        match a.as_str() {
            "--train" => train = args.next().map(PathBuf::from),
            "--tracks" => tracks = args.next().map(PathBuf::from),
            "--clips" => clips = args.next().map(PathBuf::from),
            "--train-tracks" => train_tracks = args.next().map(PathBuf::from),
            "--tracks-only" => tracks_only = true,
            "--path-turn" => config.features.path_turn = true,
            "--no-heading-turn" => config.features.heading_turn = false,
            "--no-root-motion" => config.features.root_motion = false,
            "--turn-window" => {
                config.features.turn_window_secs = args.next().ok_or("--turn-window S")?.parse()?
            }
            "--seconds" => seconds = args.next().ok_or("--seconds S")?.parse()?,
            "--save-model" => save_model = args.next().map(PathBuf::from),
            "--states" => config.states = args.next().ok_or("--states N")?.parse()?,
            "--ergodic" => config.topology = voxtrack_motion::Topology::Ergodic,
            "--min-variance" => config.min_variance = args.next().ok_or("--min-variance V")?.parse()?,
            "--kind-diagonal" => {
                config.kind = voxtrack_motion::ModelKind::Gaussian {
                    covariance: voxtrack_motion::emission::CovarianceKind::Diagonal,
                }
            }
            "--noise" => {
                config.augment_noise_m =
                    args.next().ok_or("--noise A,B")?.split(',').map(str::parse).collect::<Result<_, _>>()?
            }
            "--oscillation-amplitude" => {
                config.features.oscillation_amplitude =
                    args.next().ok_or("--oscillation-amplitude A")?.parse()?
            }
            "--facing-from-travel" => config.features.facing_from_travel = true,
            "--discriminants" => {
                config.discriminant_dims = args.next().ok_or("--discriminants N")?.parse()?
            }
            "--outlier-weight" => {
                config.outliers.weight = args.next().ok_or("--outlier-weight W")?.parse()?
            }
            "--outlier-sigma" => config.outliers.sigma = args.next().ok_or("--outlier-sigma S")?.parse()?,
            "--pose-smoothing" => {
                config.features.pose_smoothing_secs = args.next().ok_or("--pose-smoothing S")?.parse()?
            }
            other => return Err(format!("unknown argument {other}").into()),
        }
    }
    let (Some(train), Some(tracks), Some(clips)) = (train, tracks, clips) else {
        return Err("--train DIR --tracks DIR --clips DIR".into());
    };
    let train_clips = load_labelled_dir(&train)?;
    let train_stems: std::collections::BTreeSet<String> =
        train_clips.iter().filter_map(|c| c.path.as_ref()?.file_stem()?.to_str().map(String::from)).collect();
    let train_tracked = match &train_tracks {
        Some(dir) => load_tracked_dir(dir)?
            .into_iter()
            .filter(|t| {
                t.path.as_ref().and_then(|p| p.file_stem()?.to_str()).is_some_and(|s| train_stems.contains(s))
            })
            .collect(),
        None => Vec::new(),
    };
    println!(
        "training: {} truth clips, {} tracked clips",
        if tracks_only { 0 } else { train_clips.len() },
        train_tracked.len()
    );
    let truth_train = if tracks_only { &[][..] } else { &train_clips[..] };
    let model = learn_supervised_with_tracks(truth_train, &train_tracked, &config)?;
    if let Some(path) = &save_model {
        model.save(path)?;
    }
    let labels: Vec<String> = model.labels().into_iter().map(String::from).collect();
    let names = feature_names(&config.features);
    let mut paths: Vec<PathBuf> = std::fs::read_dir(&tracks)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    paths.sort();
    let mut confusion: [Vec<Vec<usize>>; 3] =
        std::array::from_fn(|_| vec![vec![0; labels.len() + 1]; labels.len()]);
    let mut latency_secs = [0.0; 3];
    let mut feature_abs: [Vec<f64>; 3] = std::array::from_fn(|_| vec![0.0; names.len()]);
    let mut feature_n = [0.0f64; 3];
    let mut by_style: BTreeMap<String, [usize; 4]> = BTreeMap::new();
    for path in &paths {
        let stem = path.file_stem().and_then(|s| s.to_str()).ok_or("name")?.to_string();
        let (truth_label, style) = label_from_file_name(&stem).ok_or("label from name")?;
        let track = voxtrack_mocap::Track::read(path)?;
        let (mut truth, fps) = load_motion_file(clips.join(format!("{stem}.bvh")))?;
        let keep = if seconds.is_finite() { (seconds * fps).round() as usize } else { usize::MAX };
        let tracked: Vec<Option<JointPositions>> =
            track.frames.iter().take(keep).map(|f| if f.lost { None } else { f.positions }).collect();
        truth.truncate(tracked.len());
        // The truth where the tracker has a pose (what the tracked frames could tell at best).
        let masked: Vec<Option<JointPositions>> =
            truth.iter().zip(&tracked).map(|(t, k)| k.as_ref().map(|_| *t)).collect();
        let truth: Vec<Option<JointPositions>> = truth.into_iter().map(Some).collect();
        let mut line = format!("{stem:<45}");
        for (k, poses) in [&truth, &tracked, &masked].into_iter().enumerate() {
            let t = labels.binary_search(&truth_label).map_err(|_| "unknown class")?;
            let e = by_style.entry(style.clone()).or_default();
            if k == 0 {
                e[3] += 1;
            }
            // A track without one usable pose is recognized as nothing: counted wrong, in the
            // matrix's last column.
            let Ok(r) = recognize_with_gaps(&model, poses, fps) else {
                confusion[k][t][labels.len()] += 1;
                latency_secs[k] += poses.len() as f64 / fps;
                line.push_str(&format!(" {:>22}", "(no pose)"));
                continue;
            };
            let p = labels.binary_search(&r.label).map_err(|_| "unknown class")?;
            confusion[k][t][p] += 1;
            let lat = latency_frames(&r.frames, &truth_label).unwrap_or(r.frames.len());
            latency_secs[k] += lat as f64 / fps;
            e[k] += usize::from(t == p);
            line.push_str(&format!(" {:>22}", r.label));
            for x in sequence_features(poses, fps, &config.features)?.iter().flatten() {
                for (a, v) in feature_abs[k].iter_mut().zip(x) {
                    *a += v.abs();
                }
                feature_n[k] += 1.0;
            }
        }
        println!("{line}");
    }
    let n = paths.len().max(1);
    for (k, name) in ["truth (same frames)", "tracked", "truth where tracked"].iter().enumerate() {
        let correct: usize = (0..labels.len()).map(|i| confusion[k][i][i]).sum();
        println!(
            "== {name}: {:.1} % ({correct}/{}), online latency {:.2} s from clip start",
            100.0 * correct as f64 / n as f64,
            paths.len(),
            latency_secs[k] / n as f64
        );
        for (i, l) in labels.iter().enumerate() {
            println!("  {i:>2} {l}");
        }
        print!("truth\\pred");
        for i in 0..labels.len() {
            print!("{i:>4}");
        }
        println!("  none");
        for (i, row) in confusion[k].iter().enumerate() {
            print!("{i:>10}");
            for v in row {
                print!("{v:>4}");
            }
            println!();
        }
    }
    for (style, [t, k, m, n]) in by_style {
        println!("  style {style}: truth {t}/{n}, tracked {k}/{n}, truth where tracked {m}/{n}");
    }
    println!("mean |feature|: truth, tracked, truth where tracked");
    for (i, name) in names.iter().enumerate() {
        println!(
            "  {name:<20} {:>8.3} {:>8.3} {:>8.3}",
            feature_abs[0][i] / feature_n[0].max(1.0),
            feature_abs[1][i] / feature_n[1].max(1.0),
            feature_abs[2][i] / feature_n[2].max(1.0)
        );
    }
    Ok(())
}
