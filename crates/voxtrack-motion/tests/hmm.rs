//! HMM algorithms against plain references: brute-force sums and maxima over all state paths,
//! log-space vs scaled recursions, Baum–Welch monotonicity.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use proptest::prelude::*;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use voxtrack_motion::emission::{CovarianceKind, DiscreteEmission, GaussianEmission};
use voxtrack_motion::hmm::reference::{
    brute_force_log_likelihood, brute_force_viterbi_log_prob, path_log_prob,
};
use voxtrack_motion::hmm::{BaumWelchConfig, Hmm, Recursion};

fn random_distribution(rng: &mut StdRng, n: usize, allow_zero: bool) -> Vec<f64> {
    let mut v: Vec<f64> = (0..n)
        .map(|_| if allow_zero && rng.random_bool(0.2) { 0.0 } else { rng.random_range(0.05..1.0) })
        .collect();
    if v.iter().sum::<f64>() == 0.0 {
        v[0] = 1.0;
    }
    let s: f64 = v.iter().sum();
    v.iter_mut().for_each(|x| *x /= s);
    v
}

fn random_chain(rng: &mut StdRng, n: usize) -> (Vec<f64>, Vec<f64>) {
    let initial = random_distribution(rng, n, true);
    let transition = (0..n).flat_map(|_| random_distribution(rng, n, true)).collect();
    (initial, transition)
}

fn random_discrete(seed: u64, n: usize, m: usize) -> Hmm<DiscreteEmission> {
    let mut rng = StdRng::seed_from_u64(seed);
    let (initial, transition) = random_chain(&mut rng, n);
    let probs = (0..n).flat_map(|_| random_distribution(&mut rng, m, false)).collect();
    Hmm::new(initial, transition, DiscreteEmission::new(m, probs, 0.0).unwrap()).unwrap()
}

fn random_gaussian(seed: u64, n: usize, dim: usize, kind: CovarianceKind) -> Hmm<GaussianEmission> {
    let mut rng = StdRng::seed_from_u64(seed);
    let (initial, transition) = random_chain(&mut rng, n);
    let means = (0..n).map(|_| (0..dim).map(|_| rng.random_range(-2.0..2.0)).collect()).collect();
    let covs = (0..n)
        .map(|_| match kind {
            CovarianceKind::Diagonal => (0..dim).map(|_| rng.random_range(0.2..2.0)).collect(),
            CovarianceKind::Full => {
                // A Aᵀ + 0.1 I is positive definite.
                let a: Vec<f64> = (0..dim * dim).map(|_| rng.random_range(-1.0..1.0)).collect();
                let mut c = vec![0.0; dim * dim];
                for r in 0..dim {
                    for col in 0..dim {
                        c[r * dim + col] = (0..dim).map(|k| a[r * dim + k] * a[col * dim + k]).sum::<f64>()
                            + if r == col { 0.1 } else { 0.0 };
                    }
                }
                c
            }
        })
        .collect();
    Hmm::new(initial, transition, GaussianEmission::new(kind, means, covs, 1e-3).unwrap()).unwrap()
}

fn random_symbols(seed: u64, t: usize, m: usize) -> Vec<Option<usize>> {
    let mut rng = StdRng::seed_from_u64(seed ^ 0x5eed);
    (0..t).map(|_| if rng.random_bool(0.15) { None } else { Some(rng.random_range(0..m)) }).collect()
}

fn random_vectors(seed: u64, t: usize, dim: usize) -> Vec<Option<Vec<f64>>> {
    let mut rng = StdRng::seed_from_u64(seed ^ 0xfeed);
    (0..t)
        .map(|_| {
            if rng.random_bool(0.15) {
                None
            } else {
                Some((0..dim).map(|_| rng.random_range(-3.0..3.0)).collect())
            }
        })
        .collect()
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a == b) || (a - b).abs() <= tol * (1.0 + a.abs().max(b.abs()))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn forward_matches_brute_force_discrete(seed in any::<u64>(), n in 1usize..4, m in 1usize..4, t in 0usize..6) {
        let hmm = random_discrete(seed, n, m);
        let obs = random_symbols(seed, t, m);
        let brute = brute_force_log_likelihood(&hmm, &obs);
        let log = hmm.forward_log(&obs).log_likelihood;
        let scaled = hmm.forward_scaled(&obs).log_likelihood;
        prop_assert!(close(log, brute, 1e-9), "log {log} brute {brute}");
        prop_assert!(close(scaled, brute, 1e-9), "scaled {scaled} brute {brute}");
    }

    #[test]
    fn forward_matches_brute_force_gaussian(seed in any::<u64>(), n in 1usize..4, t in 0usize..6, full in any::<bool>()) {
        let kind = if full { CovarianceKind::Full } else { CovarianceKind::Diagonal };
        let hmm = random_gaussian(seed, n, 2, kind);
        let obs = random_vectors(seed, t, 2);
        let brute = brute_force_log_likelihood(&hmm, &obs);
        prop_assert!(close(hmm.log_likelihood(&obs), brute, 1e-9));
        prop_assert!(close(hmm.forward_scaled(&obs).log_likelihood, brute, 1e-9));
    }

    #[test]
    fn viterbi_matches_brute_force(seed in any::<u64>(), n in 1usize..4, m in 1usize..4, t in 0usize..6) {
        let hmm = random_discrete(seed, n, m);
        let obs = random_symbols(seed, t, m);
        let path = hmm.viterbi(&obs);
        let brute = brute_force_viterbi_log_prob(&hmm, &obs);
        prop_assert_eq!(path.states.len(), t);
        prop_assert!(close(path.log_prob, brute, 1e-9), "viterbi {} brute {brute}", path.log_prob);
        if t > 0 {
            prop_assert!(close(path_log_prob(&hmm, &obs, &path.states), path.log_prob, 1e-9));
        }
        let g = random_gaussian(seed, n, 2, CovarianceKind::Diagonal);
        let x = random_vectors(seed, t, 2);
        prop_assert!(close(g.viterbi(&x).log_prob, brute_force_viterbi_log_prob(&g, &x), 1e-9));
    }

    #[test]
    fn log_space_and_scaled_posteriors_agree(seed in any::<u64>(), n in 1usize..5, t in 1usize..40) {
        let hmm = random_gaussian(seed, n, 3, CovarianceKind::Diagonal);
        let obs = random_vectors(seed, t, 3);
        let a = hmm.posteriors(&obs, Recursion::LogSpace);
        let b = hmm.posteriors(&obs, Recursion::Scaled);
        prop_assert!(close(a.log_likelihood, b.log_likelihood, 1e-9));
        for (x, y) in a.gamma.iter().zip(&b.gamma) {
            prop_assert!((x - y).abs() < 1e-9, "gamma {x} vs {y}");
        }
        for (x, y) in a.transition_counts.iter().zip(&b.transition_counts) {
            prop_assert!((x - y).abs() < 1e-8, "xi {x} vs {y}");
        }
        for row in a.gamma.chunks(n) {
            prop_assert!((row.iter().sum::<f64>() - 1.0).abs() < 1e-9);
        }
    }

    #[test]
    fn baum_welch_never_decreases_the_likelihood(seed in any::<u64>(), n in 1usize..4, discrete in any::<bool>()) {
        let config = BaumWelchConfig {
            max_iterations: 15,
            tolerance_per_frame: -1.0, // run every iteration
            transition_pseudocount: 0.0,
            recursion: if seed % 2 == 0 { Recursion::LogSpace } else { Recursion::Scaled },
        };
        let report = if discrete {
            let mut hmm = random_discrete(seed, n, 4);
            let data: Vec<Vec<Option<usize>>> = (0..3).map(|k| random_symbols(seed + k, 30, 4)).collect();
            let refs: Vec<&[Option<usize>]> = data.iter().map(|d| d.as_slice()).collect();
            hmm.baum_welch(&refs, &config)
        } else {
            let mut hmm = random_gaussian(seed, n, 2, CovarianceKind::Diagonal);
            let data: Vec<Vec<Option<Vec<f64>>>> = (0..3).map(|k| random_vectors(seed + k, 30, 2)).collect();
            let refs: Vec<&[Option<Vec<f64>>]> = data.iter().map(|d| d.as_slice()).collect();
            hmm.baum_welch(&refs, &config)
        };
        prop_assert_eq!(report.iterations, 15);
        for w in report.log_likelihoods.windows(2) {
            prop_assert!(w[1] >= w[0] - 1e-7 * w[0].abs().max(1.0), "{:?}", report.log_likelihoods);
        }
    }
}

#[test]
fn log_space_and_scaled_baum_welch_learn_the_same_model() {
    let data: Vec<Vec<Option<Vec<f64>>>> = (0..4).map(|k| random_vectors(k, 50, 2)).collect();
    let refs: Vec<&[Option<Vec<f64>>]> = data.iter().map(|d| d.as_slice()).collect();
    let mut a = random_gaussian(7, 3, 2, CovarianceKind::Full);
    let mut b = a.clone();
    let mut config =
        BaumWelchConfig { max_iterations: 10, tolerance_per_frame: -1.0, ..BaumWelchConfig::default() };
    a.baum_welch(&refs, &config);
    config.recursion = Recursion::Scaled;
    b.baum_welch(&refs, &config);
    for (x, y) in a.transition().iter().zip(b.transition()) {
        assert!((x - y).abs() < 1e-8);
    }
    for (x, y) in a.emission().means().iter().flatten().zip(b.emission().means().iter().flatten()) {
        assert!((x - y).abs() < 1e-8);
    }
}

#[test]
fn baum_welch_recovers_a_two_state_switch() {
    // Frames alternate between long runs near -3 and +3: two states, sticky transitions.
    let mut rng = StdRng::seed_from_u64(1);
    let seq: Vec<Option<Vec<f64>>> = (0..400)
        .map(|t| {
            let centre = if (t / 40) % 2 == 0 { -3.0 } else { 3.0 };
            Some(vec![centre + rng.random_range(-0.5..0.5)])
        })
        .collect();
    let emission = GaussianEmission::new(
        CovarianceKind::Diagonal,
        vec![vec![-1.0], vec![1.0]],
        vec![vec![4.0], vec![4.0]],
        1e-3,
    )
    .unwrap();
    let mut hmm = Hmm::new(vec![0.5, 0.5], vec![0.5, 0.5, 0.5, 0.5], emission).unwrap();
    let report =
        hmm.baum_welch(&[&seq], &BaumWelchConfig { max_iterations: 50, ..BaumWelchConfig::default() });
    assert!(report.converged);
    let mut means: Vec<f64> = hmm.emission().means().iter().map(|m| m[0]).collect();
    means.sort_by(f64::total_cmp);
    assert!((means[0] + 3.0).abs() < 0.1 && (means[1] - 3.0).abs() < 0.1, "{means:?}");
    assert!(hmm.transition()[0] > 0.95 && hmm.transition()[3] > 0.95);
    let path = hmm.viterbi(&seq);
    let switches = path.states.windows(2).filter(|w| w[0] != w[1]).count();
    assert_eq!(switches, 9);
}

#[test]
fn invalid_models_are_rejected() {
    let e = DiscreteEmission::uniform(2, 3, 0.0).unwrap();
    assert!(Hmm::new(vec![0.5, 0.6], vec![0.5, 0.5, 0.5, 0.5], e.clone()).is_err());
    assert!(Hmm::new(vec![0.5, 0.5], vec![0.5, 0.5, 0.5], e.clone()).is_err());
    assert!(Hmm::new(vec![1.0], vec![1.0], e).is_err());
    assert!(
        GaussianEmission::new(CovarianceKind::Diagonal, vec![vec![0.0]], vec![vec![-1.0]], 1e-3).is_err()
    );
    assert!(
        GaussianEmission::new(
            CovarianceKind::Full,
            vec![vec![0.0, 0.0]],
            vec![vec![1.0, 2.0, 2.0, 1.0]],
            1e-3
        )
        .is_err()
    );
    assert!(DiscreteEmission::new(2, vec![0.5, 0.6], 0.0).is_err());
}
