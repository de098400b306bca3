//! The 3D error of [`voxtrack_camera::triangulate`] at a given pixel noise, on 4 cameras
//! on a 3.5 m ring (2 m high, looking at (0, 0, 1)), f = 500 px, 640×480, for random points in
//! [-1, 1] × [-1, 1] × [0, 2] m that all four cameras see.
//!
//! `cargo run -p voxtrack-camera --example triangulation_noise -- [NOISE_PX] [POINTS] [SEED]`
//! (defaults 0.5, 2000, 7).

use nalgebra::{Point2, Point3, Vector3};
use rand::{Rng, SeedableRng, rngs::StdRng};
use rand_distr::{Distribution, Normal};
use voxtrack_camera::{Camera, CameraRig, Intrinsics, Observation, triangulate_weighted};
use voxtrack_core::CameraId;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let noise_px: f64 = args.first().map_or(Ok(0.5), |s| s.parse())?;
    let points: usize = args.get(1).map_or(Ok(2000), |s| s.parse())?;
    let seed: u64 = args.get(2).map_or(Ok(7), |s| s.parse())?;

    let k = Intrinsics { fx_px: 500.0, fy_px: 500.0, cx_px: 319.5, cy_px: 239.5, skew_px: 0.0 };
    let target = Point3::new(0.0, 0.0, 1.0);
    let mut cameras = Vec::new();
    for i in 0..4 {
        let a = std::f64::consts::TAU * f64::from(i) / 4.0;
        let eye = Point3::new(3.5 * a.cos(), 3.5 * a.sin(), 2.0);
        cameras.push(
            Camera::look_at(format!("cam{i:02}"), 640, 480, k, &eye, &target, &Vector3::z())
                .ok_or("look_at")?,
        );
    }
    let rig = CameraRig::new(cameras);

    let mut rng = StdRng::seed_from_u64(seed);
    let noise = Normal::new(0.0, noise_px)?;
    let mut errors_m = Vec::with_capacity(points);
    while errors_m.len() < points {
        let point =
            Point3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(0.0..2.0));
        let exact: Vec<(usize, Point2<f64>)> = rig
            .cameras
            .iter()
            .enumerate()
            .filter_map(|(i, c)| c.project(&point).filter(|p| c.contains(p)).map(|p| (i, p)))
            .collect();
        if exact.len() < rig.len() {
            continue;
        }
        let observations: Vec<Observation> = exact
            .iter()
            .map(|(i, p)| {
                let noisy = Point2::new(p.x + noise.sample(&mut rng), p.y + noise.sample(&mut rng));
                Observation::new(CameraId(*i), noisy)
            })
            .collect();
        errors_m.push((triangulate_weighted(&rig, &observations)?.point - point).norm());
    }
    errors_m.sort_by(f64::total_cmp);
    let mean = errors_m.iter().sum::<f64>() / errors_m.len() as f64;
    let p95 = errors_m[(0.95 * (errors_m.len() - 1) as f64).round() as usize];
    println!(
        "noise {noise_px} px, {points} points, seed {seed}: 3D error mean {:.2} mm, 95th percentile {:.2} mm, max {:.2} mm",
        mean * 1e3,
        p95 * 1e3,
        errors_m[errors_m.len() - 1] * 1e3
    );
    Ok(())
}
