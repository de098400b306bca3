//! Silhouette consistency: how far the other views are from confirming a silhouette pixel.
//!
//! For a pixel of camera `i`, its *refutation distance* is the smallest `d` such that some
//! point of the pixel's centre ray, inside a search box, projects within `d` pixels of the
//! silhouette of every other camera that sees the point (a camera sees it when it projects
//! inside its image: [`voxtrack_camera::Camera::project`] and the crate's pixel rule). 0 means
//! a point on the ray lies in every other silhouette that sees it, so a hull fine enough would
//! cover the pixel; a few pixels is calibration or segmentation error at the outline; many
//! pixels means the other views refute the pixel (something seen by one camera only, not the
//! subject). Rays that miss the box, or whose points no other camera sees, have no distance
//! (`None`). Distances are between pixel centres, on the ray's samples.
//!
//! Plain code (a ray is sampled at a fixed step, every sample projected into every camera); a
//! diagnostic for real data sets and calibrations, not a hot path.

use nalgebra::{Point2, Point3};
use voxtrack_camera::CameraRig;
use voxtrack_core::Mask;

use crate::HullError;
use crate::reference::{check_masks, pixel_of};

/// Distance of every pixel to the nearest pixel whose mask value is `value`, pixels (exact
/// Euclidean, Felzenszwalb & Huttenlocher), row-major; infinite when no pixel has that value.
pub fn distance_transform(mask: &Mask, value: bool) -> Vec<f32> {
    let (w, h) = (mask.width(), mask.height());
    let mut g: Vec<f64> = Vec::with_capacity(w * h);
    for y in 0..h {
        for x in 0..w {
            g.push(if mask.get(x, y) == value { 0.0 } else { f64::INFINITY });
        }
    }
    let n = w.max(h);
    let mut line = LineTransform::new(n);
    let mut f = vec![0.0; n];
    for x in 0..w {
        for y in 0..h {
            f[y] = g[y * w + x];
        }
        line.run(&f[..h]);
        for y in 0..h {
            g[y * w + x] = line.d[y];
        }
    }
    for y in 0..h {
        line.run(&g[y * w..(y + 1) * w]);
        g[y * w..(y + 1) * w].copy_from_slice(&line.d[..w]);
    }
    g.iter().map(|&s| s.sqrt() as f32).collect()
}

/// The 1-D squared distance transform (lower envelope of parabolas) with its buffers.
struct LineTransform {
    d: Vec<f64>,
    v: Vec<usize>,
    z: Vec<f64>,
}

impl LineTransform {
    fn new(n: usize) -> Self {
        Self { d: vec![0.0; n], v: vec![0; n], z: vec![0.0; n + 1] }
    }

    /// `d[q] = min_p (q − p)² + f[p]`; infinite `f[p]` are points that are not there.
    fn run(&mut self, f: &[f64]) {
        let mut k: Option<usize> = None;
        for q in 0..f.len() {
            if !f[q].is_finite() {
                continue;
            }
            loop {
                let Some(kk) = k else {
                    k = Some(0);
                    self.v[0] = q;
                    self.z[0] = f64::NEG_INFINITY;
                    self.z[1] = f64::INFINITY;
                    break;
                };
                let p = self.v[kk];
                let s = ((f[q] + (q * q) as f64) - (f[p] + (p * p) as f64)) / (2.0 * (q as f64 - p as f64));
                if s <= self.z[kk] {
                    k = kk.checked_sub(1);
                    continue;
                }
                self.v[kk + 1] = q;
                self.z[kk + 1] = s;
                self.z[kk + 2] = f64::INFINITY;
                k = Some(kk + 1);
                break;
            }
        }
        let Some(_) = k else {
            self.d[..f.len()].fill(f64::INFINITY);
            return;
        };
        let mut j = 0;
        for q in 0..f.len() {
            while self.z[j + 1] < q as f64 {
                j += 1;
            }
            let dq = q as f64 - self.v[j] as f64;
            self.d[q] = dq * dq + f[self.v[j]];
        }
    }
}

/// A pixel's refutation distance (module docs) and the camera that sets it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Refutation {
    /// Pixels; 0 when a point of the ray is inside every other seeing silhouette.
    pub distance_px: f32,
    /// The camera farthest from confirming at the best point, the lowest index among ties
    /// (distances are whole-pixel lengths, so ties are common); `None` when the distance is 0.
    pub camera: Option<usize>,
}

/// The silhouettes of a rig prepared for [`SilhouetteConsistency::refutation`].
#[derive(Debug, Clone)]
pub struct SilhouetteConsistency<'a> {
    rig: &'a CameraRig,
    /// Per camera, each pixel's distance to its silhouette.
    distance: Vec<Vec<f32>>,
    lo: Point3<f64>,
    hi: Point3<f64>,
    step_m: f64,
}

impl<'a> SilhouetteConsistency<'a> {
    /// Rays are searched inside the box `[lo, hi]` (world units) at `step_m` (choose it so that
    /// a step is at most about a pixel in every camera). Errors: wrong number or size of masks,
    /// an empty box or a step that is not positive.
    pub fn new(
        rig: &'a CameraRig,
        masks: &[Mask],
        lo: Point3<f64>,
        hi: Point3<f64>,
        step_m: f64,
    ) -> Result<Self, HullError> {
        check_masks(rig, masks)?;
        for a in 0..3 {
            if lo[a].partial_cmp(&hi[a]) != Some(std::cmp::Ordering::Less) {
                return Err(HullError::InvalidGrid {
                    axis: a,
                    reason: format!("search box {} .. {} is empty", lo[a], hi[a]),
                });
            }
        }
        if !(step_m > 0.0 && step_m.is_finite()) {
            return Err(HullError::InvalidGrid { axis: 0, reason: format!("ray step {step_m} m") });
        }
        let distance = masks.iter().map(|m| distance_transform(m, true)).collect();
        Ok(Self { rig, distance, lo, hi, step_m })
    }

    /// The refutation distance of pixel `(x, y)` (pixel centre) of camera `camera`; `None` when
    /// its ray misses the box or no other camera sees any of its points in it, or `camera` is
    /// not in the rig.
    pub fn refutation(&self, camera: usize, x: usize, y: usize) -> Option<Refutation> {
        let cam = self.rig.cameras.get(camera)?;
        let (origin, dir) = cam.ray_in_world(&Point2::new(x as f64, y as f64));
        let dir = dir.try_normalize(f64::MIN_POSITIVE)?;
        let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
        for a in 0..3 {
            if dir[a] == 0.0 {
                if origin[a] < self.lo[a] || origin[a] > self.hi[a] {
                    return None;
                }
                continue;
            }
            let (ta, tb) = ((self.lo[a] - origin[a]) / dir[a], (self.hi[a] - origin[a]) / dir[a]);
            t0 = t0.max(ta.min(tb));
            t1 = t1.min(ta.max(tb));
        }
        if t0 > t1 {
            return None;
        }
        let mut best: Option<Refutation> = None;
        // Whole steps from t0 (an accumulated `t += step` could stall where step < ulp(t)).
        let steps = ((t1 - t0) / self.step_m).floor() as u64;
        for i in 0..=steps {
            let point = origin + dir * (t0 + i as f64 * self.step_m);
            let mut worst: Option<Refutation> = None;
            for (j, other) in self.rig.cameras.iter().enumerate() {
                if j == camera {
                    continue;
                }
                let Some(px) = other.project(&point) else { continue };
                let (Some(u), Some(v)) =
                    (pixel_of(px.x, f64::from(other.width)), pixel_of(px.y, f64::from(other.height)))
                else {
                    continue;
                };
                let d = self.distance[j][v as usize * other.width as usize + u as usize];
                if worst.is_none_or(|w| d > w.distance_px) {
                    worst = Some(Refutation { distance_px: d, camera: (d > 0.0).then_some(j) });
                }
            }
            if let Some(w) = worst
                && best.is_none_or(|b| w.distance_px < b.distance_px)
            {
                best = Some(w);
                if w.distance_px == 0.0 {
                    break;
                }
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use proptest::prelude::*;

    fn brute(mask: &Mask, value: bool) -> Vec<f32> {
        let (w, h) = (mask.width(), mask.height());
        let mut out = vec![f32::INFINITY; w * h];
        for y in 0..h {
            for x in 0..w {
                for yy in 0..h {
                    for xx in 0..w {
                        if mask.get(xx, yy) == value {
                            let d = (((x as f64 - xx as f64).powi(2) + (y as f64 - yy as f64).powi(2)).sqrt())
                                as f32;
                            out[y * w + x] = out[y * w + x].min(d);
                        }
                    }
                }
            }
        }
        out
    }

    /// Exact masks of one body agree to within a pixel; a pixel set in one view only, far from
    /// the body, is refuted by the others.
    #[test]
    fn exact_masks_are_consistent_and_a_lone_speck_is_refuted() {
        let mut scene = crate::synth::scene(4, 64, 3).unwrap();
        let (lo, hi) = (scene.grid.min_m(), scene.grid.max_m());
        let corner = hi - (hi - lo) * 0.03;
        let p = scene.rig.cameras[0].project(&corner).unwrap();
        let (sx, sy) = ((p.x + 0.5).floor() as usize, (p.y + 0.5).floor() as usize);
        let to_body = distance_transform(&scene.masks[0], true)[sy * scene.masks[0].width() + sx];
        assert!(to_body > 30.0, "speck only {to_body} px from the body");
        let consistency = SilhouetteConsistency::new(&scene.rig, &scene.masks, lo, hi, 0.004).unwrap();
        let (mut n, mut zero, mut worst) = (0usize, 0usize, 0.0f32);
        for (c, mask) in scene.masks.iter().enumerate() {
            for y in (0..mask.height()).step_by(3) {
                for x in (0..mask.width()).step_by(3) {
                    if !mask.get(x, y) {
                        continue;
                    }
                    let r = consistency.refutation(c, x, y).expect("a body pixel's ray is seen");
                    n += 1;
                    zero += usize::from(r.distance_px == 0.0);
                    worst = worst.max(r.distance_px);
                }
            }
        }
        assert!(n > 500, "{n} pixels sampled");
        assert!(worst <= 1.5, "exact masks refuted by {worst} px");
        assert!(zero as f64 >= 0.9 * n as f64, "{zero} of {n} pixels consistent");

        scene.masks[0].set(sx, sy, true);
        let consistency = SilhouetteConsistency::new(&scene.rig, &scene.masks, lo, hi, 0.004).unwrap();
        let r = consistency.refutation(0, sx, sy);
        assert!(r.is_none_or(|r| r.distance_px >= 8.0), "speck refuted by only {r:?}");
        assert!(consistency.refutation(9, sx, sy).is_none());
        assert!(SilhouetteConsistency::new(&scene.rig, &scene.masks[1..], lo, hi, 0.004).is_err());
        assert!(SilhouetteConsistency::new(&scene.rig, &scene.masks, hi, lo, 0.004).is_err());
        assert!(SilhouetteConsistency::new(&scene.rig, &scene.masks, lo, hi, 0.0).is_err());
    }

    proptest! {
        #[test]
        fn distance_transform_is_exact(w in 1usize..24, h in 1usize..24, seed in any::<u64>(), density in 0u64..100) {
            let mut s = seed | 1;
            let mask = Mask::from_fn(w, h, |_, _| {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                s % 100 < density
            });
            for value in [true, false] {
                let fast = distance_transform(&mask, value);
                let slow = brute(&mask, value);
                for (a, b) in fast.iter().zip(&slow) {
                    prop_assert!(a == b || (a - b).abs() < 1e-4, "{a} vs {b}");
                }
            }
        }
    }
}
