//! Fit benchmarks on a voxelized body of our own capsules (2 cm voxels, a frame of the
//! tracker's size: its surface subsampled to 1500 points, the distance field at 4 cm over the
//! body's box plus 0.3 m): distance field (fast and reference), nearest capsules of every point
//! (fast and reference), normal equations (fast and reference) and a whole Levenberg–Marquardt
//! fit from a perturbed pose, on the rayon pool of the machine.
//!
//! Wall-clock: on a loaded machine compare the variants of one run, not runs;
//! `RAYON_NUM_THREADS=1` gives the work of each.
//!
//! `cargo bench -p voxtrack-body --bench fit`
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Point3, Vector3};
use voxtrack_body::{
    BodyDimensions, Capsules, DistanceField, FitConfig, Skeleton, closest_on_segment,
    fit_levenberg_marquardt, human_skeleton, nearest_capsule, normal_equations, normal_equations_reference,
    standing_pose,
};

const CELL_M: f64 = 0.02;

const FIELD_CELL_M: f64 = 0.04;
const MARGIN_M: f64 = 0.3;
const FIT_POINTS: usize = 1500;

/// Cells of the voxelized body and whether each is on its surface (an empty 6-neighbour).
fn voxelize(skeleton: &Skeleton, q: &[f64]) -> (Vec<Point3<f64>>, Vec<Point3<f64>>) {
    let frames = skeleton.forward(q);
    let segments: Vec<_> =
        skeleton.bones().iter().map(|b| (skeleton.bone_segment(&frames, b), b.radius_m)).collect();
    let (nx, ny, nz) = (120i64, 120i64, 100i64);
    let centre = |ix: i64, iy: i64, iz: i64| {
        Point3::new((ix - nx / 2) as f64 + 0.5, (iy - ny / 2) as f64 + 0.5, iz as f64 + 0.5) * CELL_M
    };
    let inside =
        |p: &Point3<f64>| segments.iter().any(|((a, b), r)| (p - closest_on_segment(p, a, b).0).norm() <= *r);
    let mut full = vec![false; (nx * ny * nz) as usize];
    let at = |ix: i64, iy: i64, iz: i64| ((iz * ny + iy) * nx + ix) as usize;
    for iz in 0..nz {
        for iy in 0..ny {
            for ix in 0..nx {
                full[at(ix, iy, iz)] = inside(&centre(ix, iy, iz));
            }
        }
    }
    let (mut volume, mut surface) = (Vec::new(), Vec::new());
    for iz in 0..nz {
        for iy in 0..ny {
            for ix in 0..nx {
                if !full[at(ix, iy, iz)] {
                    continue;
                }
                volume.push(centre(ix, iy, iz));
                let empty = |dx: i64, dy: i64, dz: i64| {
                    let (x, y, z) = (ix + dx, iy + dy, iz + dz);
                    !(0..nx).contains(&x)
                        || !(0..ny).contains(&y)
                        || !(0..nz).contains(&z)
                        || !full[at(x, y, z)]
                };
                if [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)]
                    .iter()
                    .any(|&(dx, dy, dz)| empty(dx, dy, dz))
                {
                    surface.push(centre(ix, iy, iz));
                }
            }
        }
    }
    (volume, surface)
}

fn fit(c: &mut Criterion) {
    let d = BodyDimensions::from_height(1.75);
    let skeleton = human_skeleton(&d).unwrap();
    let mut truth = standing_pose(&skeleton, &d, 0.0, 0.0, 0.4);
    for (name, deg) in [
        ("l_shoulder_abduct", 60.0),
        ("r_shoulder_flex", 45.0),
        ("r_elbow_flex", 60.0),
        ("l_knee_flex", 30.0),
    ] {
        truth[skeleton.dof_index(name).unwrap()] = f64::to_radians(deg);
    }
    let (volume, surface) = voxelize(&skeleton, &truth);
    let stride = surface.len().div_ceil(FIT_POINTS).max(1);
    let points: Vec<Point3<f64>> = surface.iter().step_by(stride).copied().collect();
    let (mut lo, mut hi) = (Point3::from(Vector3::repeat(f64::MAX)), Point3::from(Vector3::repeat(f64::MIN)));
    for p in &surface {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    let low = lo - Vector3::repeat(MARGIN_M);
    let high = hi + Vector3::repeat(MARGIN_M);
    let dims = [0, 1, 2].map(|a| ((high[a] - low[a]) / FIELD_CELL_M).ceil() as usize);
    let mut field = DistanceField::new(low, FIELD_CELL_M, dims);
    field.rebuild(volume.iter().copied());
    let mut start = truth.clone();
    start[0] += 0.03;
    for name in ["l_shoulder_abduct", "r_shoulder_flex", "l_knee_flex"] {
        start[skeleton.dof_index(name).unwrap()] += 0.15;
    }
    skeleton.clamp(&mut start);
    println!(
        "{} voxels, {} surface, {} fit points, field {dims:?}",
        volume.len(),
        surface.len(),
        points.len()
    );

    let mut group = c.benchmark_group("fit");
    group.warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(3));
    let mut scratch = field.clone();
    group.bench_function("distance_field", |b| b.iter(|| scratch.rebuild(volume.iter().copied())));
    group.bench_function("distance_field_reference", |b| {
        b.iter(|| scratch.rebuild_reference(volume.iter().copied()))
    });
    let frames = skeleton.forward(&start);
    let segments: Vec<_> = skeleton.bones().iter().map(|b| skeleton.bone_segment(&frames, b)).collect();
    let capsules = Capsules::new(skeleton.bones(), &segments);
    group.bench_function("nearest_capsules", |b| {
        b.iter(|| points.iter().filter_map(|p| capsules.nearest(p)).map(|n| n.2).sum::<f64>())
    });
    group.bench_function("nearest_capsules_reference", |b| {
        b.iter(|| {
            points
                .iter()
                .filter_map(|p| nearest_capsule(skeleton.bones(), &segments, p))
                .map(|n| n.2)
                .sum::<f64>()
        })
    });
    let config = FitConfig::default();
    group.bench_function("normal_equations", |b| {
        b.iter(|| normal_equations(&skeleton, &frames, &start, &start, &points, Some(&field), &config))
    });
    group.bench_function("normal_equations_reference", |b| {
        b.iter(|| {
            normal_equations_reference(&skeleton, &frames, &start, &start, &points, Some(&field), &config)
        })
    });
    group.bench_function("levenberg_marquardt", |b| {
        b.iter(|| {
            let mut q = start.clone();
            black_box(fit_levenberg_marquardt(&skeleton, &mut q, &points, Some(&field), &config))
        })
    });
    // The initialization's hypotheses: 400 points, 8 iterations.
    let few: Vec<Point3<f64>> = surface.iter().step_by(surface.len().div_ceil(400)).copied().collect();
    let quick = FitConfig { max_iterations: 8, prior_weight: 0.0, ..config };
    group.bench_function("levenberg_marquardt_400", |b| {
        b.iter(|| {
            let mut q = start.clone();
            black_box(fit_levenberg_marquardt(&skeleton, &mut q, &few, Some(&field), &quick))
        })
    });
    group.finish();
}

criterion_group!(benches, fit);
criterion_main!(benches);
