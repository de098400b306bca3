//! Renders the dancer-8view hull mesh (marching tetrahedra) front-on with Lambert shading,
//! to check the mesh by eye: `cargo run --release -p voxtrack-hull --example mesh_view -- OUT.png`.
#![allow(clippy::unwrap_used, clippy::expect_used)]
use std::path::Path;
use voxtrack_hull::Mesh;
use voxtrack_hull::dataset::{HullConfig, carve_frame, load_silhouette_set};

fn main() -> Result<(), voxtrack_hull::HullError> {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/multiview/dancer-8view");
    let out = std::env::args().nth(1).unwrap_or_else(|| "/tmp/dancer-mesh.png".into());
    let set = load_silhouette_set(&data)?;
    let (grid, occ) = carve_frame(&set.rig, &set.frames[0].masks, &HullConfig::default())?;
    let mesh = Mesh::from_occupancy(&grid, &occ);
    println!("{} vertices, {} triangles", mesh.vertices_m.len(), mesh.triangles.len());
    // Orthographic view along +y (x right, z up), 2 mm per pixel.
    let (lo, hi) = (grid.min_m(), grid.max_m());
    let px_m = 0.004;
    let (w, h) = (((hi.x - lo.x) / px_m) as usize, ((hi.z - lo.z) / px_m) as usize);
    let mut depth = vec![f64::INFINITY; w * h];
    let mut front = vec![false; w * h];
    let mut img = image::RgbImage::from_pixel(w as u32, h as u32, image::Rgb([30, 30, 40]));
    let light = nalgebra::Vector3::new(-0.4, -0.8, 0.45).normalize();
    for t in &mesh.triangles {
        let v = t.map(|i| nalgebra::Vector3::from(mesh.vertices_m[i as usize].map(f64::from)));
        let n = (v[1] - v[0]).cross(&(v[2] - v[0])).normalize();
        // No culling: with outward normals the nearest surface faces the camera (n.y < 0).
        let shade = (n.dot(&light).max(0.0) * 0.8 + 0.2) * 255.0;
        let facing = n.y < 0.0;
        let p = v.map(|q| ((q.x - lo.x) / px_m, (hi.z - q.z) / px_m, q.y));
        let (x0, x1) = (
            p.iter().map(|q| q.0).fold(f64::INFINITY, f64::min),
            p.iter().map(|q| q.0).fold(f64::NEG_INFINITY, f64::max),
        );
        let (y0, y1) = (
            p.iter().map(|q| q.1).fold(f64::INFINITY, f64::min),
            p.iter().map(|q| q.1).fold(f64::NEG_INFINITY, f64::max),
        );
        let area = (p[1].0 - p[0].0) * (p[2].1 - p[0].1) - (p[2].0 - p[0].0) * (p[1].1 - p[0].1);
        if area.abs() < 1e-12 {
            continue;
        }
        for y in (y0.max(0.0) as usize)..=(y1.min(h as f64 - 1.0) as usize) {
            for x in (x0.max(0.0) as usize)..=(x1.min(w as f64 - 1.0) as usize) {
                let (fx, fy) = (x as f64 + 0.5, y as f64 + 0.5);
                let e = |a: (f64, f64, f64), b: (f64, f64, f64)| {
                    (b.0 - a.0) * (fy - a.1) - (fx - a.0) * (b.1 - a.1)
                };
                let (w0, w1, w2) = (e(p[1], p[2]) / area, e(p[2], p[0]) / area, e(p[0], p[1]) / area);
                if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                    continue;
                }
                let d = w0 * p[0].2 + w1 * p[1].2 + w2 * p[2].2;
                if d < depth[y * w + x] {
                    depth[y * w + x] = d;
                    front[y * w + x] = facing;
                    img.put_pixel(
                        x as u32,
                        y as u32,
                        image::Rgb([shade as u8, (shade * 0.9) as u8, (shade * 0.75) as u8]),
                    );
                }
            }
        }
    }
    let covered = depth.iter().filter(|d| d.is_finite()).count();
    let facing = front.iter().filter(|f| **f).count();
    println!("nearest surface faces the camera at {:.4} of {covered} pixels", facing as f64 / covered as f64);
    img.save(&out).unwrap();
    println!("wrote {out}");
    Ok(())
}
