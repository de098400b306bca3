//! Supervised and unsupervised learning, recognition, the model file and prediction, on
//! synthetic movements (and a few real clips when ../shared/data is there).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::{Point3, Rotation3, Vector3};
use std::path::PathBuf;
use voxtrack_core::{CanonicalJoint as J, JointPositions};
use voxtrack_motion::emission::CovarianceKind;
use voxtrack_motion::{
    LabelledClip, LearnConfig, ModelKind, MotionModelSet, OnlineRecognizer, UnsupervisedConfig,
    learn_supervised, learn_supervised_with_tracks, learn_unsupervised, load_labelled_dir, load_tracked_dir,
    predict_ahead, predict_next, purity, recognize, recognize_with_gaps,
};

const FPS: f64 = 30.0;

/// A synthetic performer: `kind` 0 waves the right hand above the head, 1 walks forward
/// swinging the arms; `phase` and `amplitude` vary the take, `heading` and `origin` place it.
fn pose(
    kind: usize,
    t: f64,
    phase: f64,
    amplitude: f64,
    heading: f64,
    origin: Vector3<f64>,
) -> JointPositions {
    let s = (2.0 * std::f64::consts::PI * 1.5 * t + phase).sin();
    let c = (2.0 * std::f64::consts::PI * 1.5 * t + phase).cos();
    // Body frame: x forward, y left, z up.
    let mut local = vec![
        (J::Pelvis, [0.0, 0.0, 1.0]),
        (J::Spine, [0.0, 0.0, 1.2]),
        (J::Neck, [0.0, 0.0, 1.5]),
        (J::Head, [0.0, 0.0, 1.65]),
        (J::LShoulder, [0.0, 0.2, 1.45]),
        (J::RShoulder, [0.0, -0.2, 1.45]),
        (J::LHip, [0.0, 0.1, 0.95]),
        (J::RHip, [0.0, -0.1, 0.95]),
        (J::LKnee, [0.0, 0.1, 0.5]),
        (J::RKnee, [0.0, -0.1, 0.5]),
    ];
    let mut forward = 0.0;
    match kind {
        0 => {
            local.extend([
                (J::LElbow, [0.0, 0.25, 1.2]),
                (J::LWrist, [0.05, 0.25, 0.95]),
                (J::RElbow, [0.05, -0.35, 1.5]),
                (J::RWrist, [0.1, -0.35 + 0.15 * amplitude * s, 1.8 + 0.03 * c]),
                (J::LAnkle, [0.0, 0.1, 0.08]),
                (J::RAnkle, [0.0, -0.1, 0.08]),
            ]);
        }
        _ => {
            forward = 1.2 * amplitude * t;
            local.extend([
                (J::LElbow, [-0.1 * s, 0.25, 1.2]),
                (J::LWrist, [-0.2 * amplitude * s, 0.25, 0.95]),
                (J::RElbow, [0.1 * s, -0.25, 1.2]),
                (J::RWrist, [0.2 * amplitude * s, -0.25, 0.95]),
                (J::LAnkle, [0.3 * amplitude * s, 0.1, 0.08 + 0.05 * c.max(0.0)]),
                (J::RAnkle, [-0.3 * amplitude * s, -0.1, 0.08 + 0.05 * (-c).max(0.0)]),
            ]);
        }
    }
    let r = Rotation3::from_axis_angle(&Vector3::z_axis(), heading);
    let mut p = JointPositions::zeros();
    for (j, xyz) in local {
        let v = Vector3::new(xyz[0] + forward, xyz[1], xyz[2]);
        p.set(j, Point3::from(r * v + origin));
    }
    p
}

fn clip(kind: usize, take: u64) -> LabelledClip {
    let phase = take as f64 * 0.7;
    let amplitude = 0.8 + 0.1 * (take % 4) as f64;
    let heading = take as f64 * 1.3;
    let origin = Vector3::new(0.1 * take as f64, -0.2 * take as f64, 0.0);
    let frames = 75 + 5 * (take % 3) as usize;
    let poses = (0..frames).map(|f| pose(kind, f as f64 / FPS, phase, amplitude, heading, origin)).collect();
    let label = ["wave-right-hand", "walk"][kind].to_string();
    LabelledClip { label, poses, fps: FPS, style: None, path: None }
}

fn small_config() -> LearnConfig {
    LearnConfig { states: 4, ..LearnConfig::default() }
}

#[test]
fn learns_and_recognizes_a_two_class_problem() {
    let train: Vec<LabelledClip> = (0..4).flat_map(|k| [clip(0, k), clip(1, k)]).collect();
    for kind in [
        ModelKind::Gaussian { covariance: CovarianceKind::Diagonal },
        ModelKind::Gaussian { covariance: CovarianceKind::Full },
        ModelKind::Discrete { symbols: 8 },
    ] {
        let model = learn_supervised(&train, &LearnConfig { kind, ..small_config() }).unwrap();
        assert_eq!(model.labels(), vec!["walk", "wave-right-hand"]);
        for take in 10..13 {
            for class in 0..2 {
                let test = clip(class, take);
                let r = recognize(&model, &test.poses, FPS).unwrap();
                assert_eq!(r.label, test.label, "{kind:?} take {take}");
                assert_eq!(r.frames.len(), test.poses.len());
                assert_eq!(r.scores.len(), 2);
                assert!(
                    r.scores[&test.label] >= r.scores.values().copied().fold(f64::NEG_INFINITY, f64::max)
                );
                assert!(r.latency_frames < test.poses.len());
                assert_eq!(
                    r.frames[r.latency_frames..].iter().flatten().count(),
                    test.poses.len() - r.latency_frames
                );
            }
        }
    }
}

#[test]
fn online_posteriors_are_a_distribution_and_handle_lost_frames() {
    let train: Vec<LabelledClip> = (0..4).flat_map(|k| [clip(0, k), clip(1, k)]).collect();
    let model = learn_supervised(&train, &small_config()).unwrap();
    let test = clip(0, 9);
    let mut rec = OnlineRecognizer::new(&model, FPS).unwrap();
    assert_eq!(rec.current_label(), None);
    assert!(predict_next(&rec).is_none());
    let mut with_gaps = Vec::new();
    for (t, p) in test.poses.iter().enumerate() {
        let lost = (20..30).contains(&t);
        let post = rec.push_pose(if lost { None } else { Some(p) });
        assert!((post.iter().sum::<f64>() - 1.0).abs() < 1e-9);
        with_gaps.push(if lost { None } else { Some(*p) });
    }
    assert_eq!(rec.current_label(), Some("wave-right-hand"));
    assert_eq!(rec.frames(), (test.poses.len(), test.poses.len() - 10));
    let r = recognize_with_gaps(&model, &with_gaps, FPS).unwrap();
    assert_eq!(r.label, "wave-right-hand");
    // Nothing usable at all is an error, not a panic.
    assert!(recognize_with_gaps(&model, &[None, None], FPS).is_err());
    assert!(recognize(&model, &[], FPS).is_err());
}

/// The incremental recognizer's per-class log-likelihoods equal the batch forward algorithm's.
#[test]
fn online_forward_matches_batch_forward() {
    let train: Vec<LabelledClip> = (0..4).flat_map(|k| [clip(0, k), clip(1, k)]).collect();
    for kind in
        [ModelKind::Gaussian { covariance: CovarianceKind::Diagonal }, ModelKind::Discrete { symbols: 8 }]
    {
        let model = learn_supervised(&train, &LearnConfig { kind, ..small_config() }).unwrap();
        let test = clip(1, 8);
        let poses: Vec<Option<JointPositions>> =
            test.poses.iter().enumerate().map(|(t, p)| if t % 7 == 3 { None } else { Some(*p) }).collect();
        let mut rec = OnlineRecognizer::new(&model, FPS).unwrap();
        for p in &poses {
            rec.push_pose(p.as_ref());
        }
        let batch = model.class_log_likelihoods(&model.observations(&poses, FPS).unwrap());
        for (a, b) in rec.log_likelihoods().iter().zip(&batch) {
            assert!((a - b).abs() < 1e-9 * (1.0 + b.abs()), "{a} vs {b}");
        }
    }
}

#[test]
fn prediction_follows_the_recognized_movement() {
    let train: Vec<LabelledClip> = (0..4).flat_map(|k| [clip(0, k), clip(1, k)]).collect();
    let model = learn_supervised(&train, &small_config()).unwrap();
    let test = clip(0, 7);
    let mut rec = OnlineRecognizer::new(&model, FPS).unwrap();
    let mut err_hmm = 0.0;
    let mut n = 0.0;
    for t in 0..test.poses.len() - 1 {
        rec.push_pose(Some(&test.poses[t]));
        let p = predict_next(&rec).unwrap();
        assert_eq!(p.horizon_frames, 1);
        assert_eq!(p.joints.len(), 5);
        let next = test.poses[t + 1];
        if t > 30 {
            // The waving wrist is predicted above the head, near where it will be.
            let predicted = p.position_world_m(J::RWrist).unwrap();
            err_hmm += (predicted - next.get(J::RWrist)).norm();
            let anchored = p.joints[1].anchored_position_world_m;
            assert_eq!(p.joints[1].joint, J::RWrist);
            assert!((anchored - next.get(J::RWrist)).norm() < 0.1, "anchored {anchored}");
            n += 1.0;
            let head = p.position_world_m(J::Head).unwrap();
            assert!((head - next.get(J::Head)).norm() < 0.05, "head {head} vs {}", next.get(J::Head));
        }
    }
    assert!(err_hmm / n < 0.15, "mean wrist error {} m", err_hmm / n);
    let far = predict_ahead(&rec, 4).unwrap();
    assert_eq!(far.horizon_frames, 4);
    assert!((far.class_posteriors.iter().sum::<f64>() - 1.0).abs() < 1e-9);
}

#[test]
fn predicted_pose_is_whole_and_follows_the_body() {
    let train: Vec<LabelledClip> = (0..4).flat_map(|k| [clip(0, k), clip(1, k)]).collect();
    let model = learn_supervised(&train, &small_config()).unwrap();
    let mut rec = OnlineRecognizer::new(&model, FPS).unwrap();
    assert!(rec.predict_pose(1).is_none());
    let test = clip(1, 6);
    let (mut err_pose, mut err_hold, mut n) = (0.0, 0.0, 0.0);
    for t in 0..test.poses.len() - 4 {
        rec.push_pose(Some(&test.poses[t]));
        let pose = rec.predict_pose(4).unwrap();
        assert_eq!(pose.horizon_frames, 4);
        assert!(pose.joints.is_finite());
        if t > 30 {
            assert_eq!(pose.label.as_deref(), Some("walk"));
            assert!(pose.confidence > 0.5 && pose.confidence <= 1.0);
            // The walker's trunk is carried forward with the pelvis velocity.
            for j in [J::Pelvis, J::Neck, J::LShoulder] {
                err_pose += (pose.joints.get(j) - test.poses[t + 4].get(j)).norm();
                err_hold += (test.poses[t].get(j) - test.poses[t + 4].get(j)).norm();
                n += 1.0;
            }
        }
    }
    assert!(err_pose < 0.3 * err_hold, "predicted {} m, held {} m", err_pose / n, err_hold / n);
    // After a lost frame the prediction still comes, from the last usable pose.
    rec.push_pose(None);
    assert!(rec.predict_pose(1).is_some());
}

#[test]
fn model_file_round_trip() {
    let train: Vec<LabelledClip> = (0..3).flat_map(|k| [clip(0, k), clip(1, k)]).collect();
    let dir = std::env::temp_dir().join(format!("voxtrack-motion-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (i, kind) in [
        ModelKind::Gaussian { covariance: CovarianceKind::Diagonal },
        ModelKind::Gaussian { covariance: CovarianceKind::Full },
        ModelKind::Discrete { symbols: 6 },
    ]
    .into_iter()
    .enumerate()
    {
        let model = learn_supervised(&train, &LearnConfig { kind, ..small_config() }).unwrap();
        let path = dir.join(format!("model{i}.json"));
        model.save(&path).unwrap();
        let back = MotionModelSet::load(&path).unwrap();
        assert_eq!(back, model);
        let test = clip(1, 5);
        assert_eq!(recognize(&back, &test.poses, FPS).unwrap(), recognize(&model, &test.poses, FPS).unwrap());
    }
    // Wrong version, broken JSON, and an invalid model are errors naming the file.
    let model = learn_supervised(&train, &small_config()).unwrap();
    let text = model.to_json_string().unwrap();
    let current = format!("\"format_version\": {}", voxtrack_motion::MODEL_FORMAT_VERSION);
    assert!(text.contains(&current));
    let bumped = text.replacen(&current, "\"format_version\": 99", 1);
    let err = MotionModelSet::from_json_str(&bumped, &dir.join("x.json")).unwrap_err().to_string();
    assert!(err.contains("x.json") && err.contains("99"), "{err}");
    assert!(MotionModelSet::from_json_str(&text[..text.len() / 2], &dir.join("y.json")).is_err());
    let mut broken = model.clone();
    broken.normalizer.std.pop();
    assert!(MotionModelSet::from_json_str(&broken.to_json_string().unwrap(), &dir.join("z.json")).is_err());
    assert!(MotionModelSet::load(dir.join("missing.json")).is_err());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn unsupervised_learning_separates_two_movements() {
    let clips: Vec<LabelledClip> = (0..5).flat_map(|k| [clip(0, k), clip(1, k)]).collect();
    let sequences: Vec<(Vec<JointPositions>, f64)> = clips.iter().map(|c| (c.poses.clone(), c.fps)).collect();
    let labels: Vec<&str> = clips.iter().map(|c| c.label.as_str()).collect();
    for init in [voxtrack_motion::ClusterInit::HmmDistance, voxtrack_motion::ClusterInit::FeatureSummary] {
        let config = UnsupervisedConfig { learn: small_config(), init, ..UnsupervisedConfig::default() };
        let result = learn_unsupervised(&sequences, 2, &config).unwrap();
        assert_eq!(purity(&result.assignments, &labels), 1.0, "{init:?}");
        assert_eq!(result.model.labels(), vec!["cluster-00", "cluster-01"]);
    }
    assert!(learn_unsupervised(&sequences, 0, &UnsupervisedConfig::default()).is_err());
}

#[test]
fn bad_inputs_are_errors() {
    let train = vec![clip(0, 0)];
    assert!(learn_supervised(&[], &small_config()).is_err());
    assert!(learn_supervised(&train, &LearnConfig { states: 0, ..small_config() }).is_err());
    let model = learn_supervised(&train, &small_config()).unwrap();
    assert!(OnlineRecognizer::new(&model, 0.0).is_err());
    assert!(recognize(&model, &train[0].poses, f64::NAN).is_err());
    let mut rec = OnlineRecognizer::new(&model, FPS).unwrap();
    assert!(rec.push_features(Some(&[1.0, 2.0])).is_err());
}

/// A few real clips: two normal-style takes of three classes learned, a third recognized.
#[test]
fn real_clips_when_available() {
    let dir =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/mocap/bandai-namco/dataset-2");
    if !dir.is_dir() {
        eprintln!("skipped: ../shared/data missing ({})", dir.display());
        return;
    }
    let all = load_labelled_dir(&dir).unwrap();
    assert_eq!(all.len(), 140);
    assert!(all.iter().all(|c| !c.label.starts_with("dataset")));
    let unlabelled = voxtrack_motion::load_motion_dir(&dir).unwrap();
    assert_eq!(unlabelled.len(), all.len());
    assert!(unlabelled.iter().zip(&all).all(|(u, c)| u.1 == c.poses && Some(&u.0) == c.path.as_ref()));
    let pick = |label: &str, n: usize| -> Vec<LabelledClip> {
        all.iter()
            .filter(|c| c.label == label && c.style.as_deref() == Some("normal"))
            .take(n)
            .cloned()
            .collect()
    };
    let classes = ["walk", "wave-left-hand", "raise-up-both-hands"];
    let mut train = Vec::new();
    let mut test = Vec::new();
    for c in classes {
        let mut clips = pick(c, 3);
        test.push(clips.pop().unwrap());
        train.extend(clips);
    }
    let model = learn_supervised(&train, &LearnConfig { states: 6, ..LearnConfig::default() }).unwrap();
    for t in &test {
        let r = recognize(&model, &t.poses, t.fps).unwrap();
        assert_eq!(r.label, t.label);
    }
}

#[test]
fn tempo_resampling() {
    let poses = clip(1, 2).poses;
    assert_eq!(voxtrack_motion::resample_tempo(&poses, 1.0), poses);
    let fast = voxtrack_motion::resample_tempo(&poses, 2.0);
    assert_eq!(fast.len(), (poses.len() - 1) / 2 + 1);
    assert_eq!(fast[3], poses[6]);
    let slow = voxtrack_motion::resample_tempo(&poses, 0.5);
    assert_eq!(slow.len(), 2 * (poses.len() - 1) + 1);
    let mid = slow[5].get(J::RWrist);
    let expected = nalgebra::center(&poses[2].get(J::RWrist), &poses[3].get(J::RWrist));
    assert!((mid - expected).norm() < 1e-12);
    // Learning with tempo variants works and counts them as training sequences.
    let train: Vec<LabelledClip> = (0..3).flat_map(|k| [clip(0, k), clip(1, k)]).collect();
    let config = LearnConfig { augment_tempi: vec![0.8, 1.25], ..small_config() };
    let model = learn_supervised(&train, &config).unwrap();
    let test = clip(0, 9);
    assert_eq!(recognize(&model, &test.poses, FPS).unwrap().label, test.label);
    assert!(learn_supervised(&train, &LearnConfig { augment_tempi: vec![0.0], ..small_config() }).is_err());
}

#[test]
fn tracking_noise_is_seeded_and_of_the_asked_size() {
    let poses: Vec<JointPositions> = (0..400).map(|_| clip(0, 1).poses[0]).collect();
    let a = voxtrack_motion::add_tracking_noise(&poses, FPS, 0.05, 7);
    assert_eq!(a, voxtrack_motion::add_tracking_noise(&poses, FPS, 0.05, 7));
    assert_ne!(a, voxtrack_motion::add_tracking_noise(&poses, FPS, 0.05, 8));
    let mut sum_sq = 0.0;
    let mut n = 0.0;
    for (p, q) in poses.iter().zip(&a) {
        for (x, y) in p.positions.iter().zip(&q.positions) {
            sum_sq += (y - x).norm_squared();
            n += 3.0;
        }
    }
    let rms = (sum_sq / n).sqrt();
    assert!((rms - 0.05).abs() < 0.01, "rms {rms}");
    let noisy = LearnConfig { augment_noise_m: vec![0.03], ..small_config() };
    let train: Vec<LabelledClip> = (0..3).flat_map(|k| [clip(0, k), clip(1, k)]).collect();
    let model = learn_supervised(&train, &noisy).unwrap();
    assert_eq!(recognize(&model, &clip(1, 9).poses, FPS).unwrap().label, "walk");
}

/// Issue #9: models learned from tracked poses (track files with lost frames), the held-out
/// clips' tracks left out by name.
#[test]
fn learns_from_track_files_with_lost_frames() {
    use voxtrack_mocap::{Track, TrackFrame};
    let dir = tempfile::tempdir().unwrap();
    let names = ["dataset-2_wave-right-hand_normal_00", "dataset-2_walk_normal_00"];
    for take in 0..4u64 {
        for (kind, name) in names.iter().enumerate() {
            let c = clip(kind, take);
            let noisy = voxtrack_motion::add_tracking_noise(&c.poses, FPS, 0.03, take);
            let frames = noisy
                .iter()
                .enumerate()
                .map(|(index, p)| {
                    let lost = index % 4 == 3;
                    TrackFrame { index, time_s: index as f64 / FPS, lost, positions: (!lost).then_some(*p) }
                })
                .collect();
            let track = Track { fps: FPS, tracker_fps: None, source: None, frames };
            track.write(dir.path().join(format!("{name}{take}.json"))).unwrap();
        }
    }
    std::fs::write(dir.path().join("notes.json"), "{}").unwrap();
    let tracked = load_tracked_dir(dir.path()).unwrap();
    assert_eq!(tracked.len(), 8, "files whose names hold no class are skipped");
    assert!(tracked.iter().all(|t| t.poses.len() >= 75 && t.poses[3].is_none() && t.poses[4].is_some()));
    assert_eq!(tracked[0].label, "walk");
    assert_eq!(tracked[0].style.as_deref(), Some("normal"));
    let model = learn_supervised_with_tracks(&[], &tracked, &small_config()).unwrap();
    assert_eq!(model.labels(), vec!["walk", "wave-right-hand"]);
    for take in 10..12 {
        for kind in 0..2 {
            let test = clip(kind, take);
            let gaps: Vec<Option<JointPositions>> =
                test.poses.iter().enumerate().map(|(i, p)| (i % 4 != 3).then_some(*p)).collect();
            assert_eq!(recognize_with_gaps(&model, &gaps, FPS).unwrap().label, test.label);
        }
    }
    // Truth and tracks together; nothing at all is an error.
    let truth: Vec<LabelledClip> = (0..2).flat_map(|k| [clip(0, k), clip(1, k)]).collect();
    assert!(learn_supervised_with_tracks(&truth, &tracked, &small_config()).is_ok());
    assert!(learn_supervised_with_tracks(&[], &[], &small_config()).is_err());
}
