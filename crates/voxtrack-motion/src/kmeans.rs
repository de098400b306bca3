//! k-means vector quantization (Lloyd iterations, k-means++ seeding), the alphabet of poses
//! of Zhao, Wang and Shum (ZWS02) in thesis §2.6.

use crate::MotionError;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Below this many points the assignment step runs serially (rayon overhead dominates).
const PARALLEL_MIN_POINTS: usize = 4096;

/// k-means settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct KMeansConfig {
    /// Number of clusters (symbols of the alphabet).
    pub k: usize,
    /// Most Lloyd iterations. Default 100.
    pub max_iterations: usize,
    /// Stop when no assignment changes or the inertia improves by less than this fraction.
    /// Default 1e-6.
    pub tolerance: f64,
    /// Seed of the k-means++ draws.
    pub seed: u64,
}

impl KMeansConfig {
    /// `k` clusters with default iterations and seed 0.
    pub fn new(k: usize) -> Self {
        Self { k, max_iterations: 100, tolerance: 1e-6, seed: 0 }
    }
}

/// A codebook of `k` centroids.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct KMeans {
    /// The centroids, each of the data's dimension.
    pub centroids: Vec<Vec<f64>>,
}

/// Result of [`kmeans`]: the codebook, each point's cluster and the fit.
#[derive(Debug, Clone, PartialEq)]
pub struct KMeansFit {
    /// The codebook.
    pub model: KMeans,
    /// Cluster of each input point.
    pub assignments: Vec<usize>,
    /// Sum of squared distances of the points to their centroids.
    pub inertia: f64,
    /// Lloyd iterations run.
    pub iterations: usize,
}

/// Squared Euclidean distance.
pub fn squared_distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

impl KMeans {
    /// Number of symbols.
    pub fn k(&self) -> usize {
        self.centroids.len()
    }

    /// Index and squared distance of the nearest centroid (the lowest index on ties).
    pub fn nearest(&self, x: &[f64]) -> (usize, f64) {
        let mut best = (0, f64::INFINITY);
        for (i, c) in self.centroids.iter().enumerate() {
            let d = squared_distance(x, c);
            if d < best.1 {
                best = (i, d);
            }
        }
        best
    }

    /// The symbol of a feature vector.
    pub fn quantize(&self, x: &[f64]) -> usize {
        self.nearest(x).0
    }

    /// Symbols of a sequence (missing stays missing).
    pub fn quantize_sequence(&self, seq: &[Option<Vec<f64>>]) -> Vec<Option<usize>> {
        seq.iter().map(|x| x.as_ref().map(|x| self.quantize(x))).collect()
    }

    /// Nearest centroid of every point; parallel for large inputs. Same result as mapping
    /// [`KMeans::nearest`] over the points.
    pub fn assign(&self, points: &[&[f64]]) -> Vec<(usize, f64)> {
        if points.len() >= PARALLEL_MIN_POINTS {
            points.par_iter().map(|p| self.nearest(p)).collect()
        } else {
            points.iter().map(|p| self.nearest(p)).collect()
        }
    }
}

/// k-means++ seeding: the first centroid uniformly, each next one with probability
/// proportional to the squared distance to the nearest centroid chosen so far.
fn kmeans_plus_plus(points: &[&[f64]], k: usize, rng: &mut StdRng) -> Vec<Vec<f64>> {
    let n = points.len();
    let mut centroids = vec![points[rng.random_range(0..n)].to_vec()];
    let mut d2: Vec<f64> = points.iter().map(|p| squared_distance(p, &centroids[0])).collect();
    while centroids.len() < k {
        let total: f64 = d2.iter().sum();
        let next = if total > 0.0 {
            let mut target = rng.random::<f64>() * total;
            let mut pick = n - 1;
            for (i, d) in d2.iter().enumerate() {
                if target < *d {
                    pick = i;
                    break;
                }
                target -= d;
            }
            pick
        } else {
            rng.random_range(0..n)
        };
        let c = points[next].to_vec();
        for (d, p) in d2.iter_mut().zip(points) {
            *d = d.min(squared_distance(p, &c));
        }
        centroids.push(c);
    }
    centroids
}

/// Clusters `points` (all of one dimension) into `config.k` clusters.
///
/// An empty cluster is re-seeded at the point farthest from its centroid.
pub fn kmeans(points: &[&[f64]], config: &KMeansConfig) -> Result<KMeansFit, MotionError> {
    if config.k == 0 {
        return Err(MotionError::InvalidParameter { field: "k", value: "0".into(), why: "must be >= 1" });
    }
    if points.len() < config.k {
        return Err(MotionError::NotEnoughData {
            what: "k-means".into(),
            why: format!("{} points for k = {}", points.len(), config.k),
        });
    }
    let dim = points[0].len();
    if let Some(bad) = points.iter().find(|p| p.len() != dim) {
        return Err(MotionError::FeatureDimension { found: bad.len(), expected: dim });
    }
    let mut rng = StdRng::seed_from_u64(config.seed);
    let mut model = KMeans { centroids: kmeans_plus_plus(points, config.k, &mut rng) };
    let mut assigned = model.assign(points);
    let mut inertia: f64 = assigned.iter().map(|a| a.1).sum();
    let mut iterations = 0;
    while iterations < config.max_iterations {
        iterations += 1;
        // Update step.
        let mut sums = vec![vec![0.0; dim]; config.k];
        let mut counts = vec![0usize; config.k];
        for (p, (c, _)) in points.iter().zip(&assigned) {
            counts[*c] += 1;
            for (s, v) in sums[*c].iter_mut().zip(p.iter()) {
                *s += v;
            }
        }
        for c in 0..config.k {
            if counts[c] > 0 {
                model.centroids[c] = sums[c].iter().map(|s| s / counts[c] as f64).collect();
            } else {
                // Re-seed an empty cluster at the worst-fitting point.
                let far =
                    assigned.iter().enumerate().max_by(|a, b| a.1.1.total_cmp(&b.1.1)).map_or(0, |(i, _)| i);
                model.centroids[c] = points[far].to_vec();
                assigned[far] = (c, 0.0);
            }
        }
        let next = model.assign(points);
        let changed = next.iter().zip(&assigned).any(|(a, b)| a.0 != b.0);
        let next_inertia: f64 = next.iter().map(|a| a.1).sum();
        assigned = next;
        let improvement = inertia - next_inertia;
        inertia = next_inertia;
        if !changed || improvement.abs() <= config.tolerance * inertia.max(f64::MIN_POSITIVE) {
            break;
        }
    }
    Ok(KMeansFit { assignments: assigned.iter().map(|a| a.0).collect(), model, inertia, iterations })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::{KMeans, KMeansConfig, PARALLEL_MIN_POINTS, kmeans};
    use proptest::prelude::{ProptestConfig, prop_assert_eq, proptest};
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};

    fn blobs(seed: u64, per: usize) -> (Vec<Vec<f64>>, Vec<usize>) {
        let mut rng = StdRng::seed_from_u64(seed);
        let centres = [[0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [0.0, 10.0, 0.0], [0.0, 0.0, 10.0]];
        let mut pts = Vec::new();
        let mut truth = Vec::new();
        for (c, centre) in centres.iter().enumerate() {
            for _ in 0..per {
                pts.push(centre.iter().map(|v| v + rng.random_range(-1.0..1.0)).collect());
                truth.push(c);
            }
        }
        (pts, truth)
    }

    #[test]
    fn separable_blobs_are_recovered() {
        for seed in 0..5 {
            let (pts, truth) = blobs(seed, 50);
            let refs: Vec<&[f64]> = pts.iter().map(|p| p.as_slice()).collect();
            let fit = kmeans(&refs, &KMeansConfig { seed, ..KMeansConfig::new(4) }).unwrap();
            // Same partition up to relabelling: every true blob maps to one cluster.
            let mut map = [usize::MAX; 4];
            for (t, a) in truth.iter().zip(&fit.assignments) {
                if map[*t] == usize::MAX {
                    map[*t] = *a;
                }
                assert_eq!(map[*t], *a, "seed {seed}");
            }
            let mut used = map.to_vec();
            used.sort_unstable();
            used.dedup();
            assert_eq!(used.len(), 4);
            assert!(fit.inertia < 200.0 * 3.0);
        }
    }

    #[test]
    fn bad_inputs_are_errors() {
        let p = [1.0, 2.0];
        let q = [1.0];
        assert!(kmeans(&[&p], &KMeansConfig::new(0)).is_err());
        assert!(kmeans(&[&p], &KMeansConfig::new(2)).is_err());
        assert!(kmeans(&[&p, &q], &KMeansConfig::new(1)).is_err());
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(16))]
        #[test]
        fn parallel_assignment_matches_serial(seed in 0u64..1000) {
            let mut rng = StdRng::seed_from_u64(seed);
            let pts: Vec<Vec<f64>> =
                (0..PARALLEL_MIN_POINTS + 10).map(|_| (0..3).map(|_| rng.random::<f64>()).collect()).collect();
            let refs: Vec<&[f64]> = pts.iter().map(|p| p.as_slice()).collect();
            let model = KMeans { centroids: (0..5).map(|_| (0..3).map(|_| rng.random::<f64>()).collect()).collect() };
            let serial: Vec<(usize, f64)> = refs.iter().map(|p| model.nearest(p)).collect();
            prop_assert_eq!(model.assign(&refs), serial);
        }
    }
}
