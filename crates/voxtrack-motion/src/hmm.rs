//! Hidden Markov models over any emission model: forward (log space and scaled), backward,
//! posteriors, Viterbi, Baum–Welch (Rabiner 1989, "A tutorial on hidden Markov models").
//!
//! Conventions: `N` states; `transition` is row-major `N × N` with
//! `transition[i * N + j] = P(s_{t+1} = j | s_t = i)`; tables over a sequence of length `T`
//! are row-major `T × N` (`table[t * N + i]`). A missing observation (`None`) has emission
//! likelihood 1 in every state, so the chain just propagates through it. Log-likelihoods are
//! natural logarithms; an empty sequence has log-likelihood 0.

use crate::MotionError;
use serde::{Deserialize, Serialize};

/// Tolerance on a probability row summing to one.
const ROW_SUM_TOLERANCE: f64 = 1e-6;

/// An emission model: `log p(obs | state)`.
pub trait Emission {
    /// One observation.
    type Obs;
    /// Number of states.
    fn n_states(&self) -> usize;
    /// Log density (or log probability) of `obs` in `state`.
    fn log_prob(&self, state: usize, obs: &Self::Obs) -> f64;
    /// Checks internal consistency (after loading from a file).
    fn validate(&self) -> Result<(), MotionError>;
}

/// An emission model that Baum–Welch can re-estimate.
pub trait TrainableEmission: Emission {
    /// M step: new parameters from the state posteriors `gammas[seq][t * N + i]`.
    /// States with (almost) no posterior mass keep their parameters.
    fn reestimate(&mut self, sequences: &[&[Option<Self::Obs>]], gammas: &[Vec<f64>]);
}

/// `log(Σ exp(x))`, `-inf` for an empty or all `-inf` input.
pub fn log_sum_exp(values: &[f64]) -> f64 {
    let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if max == f64::NEG_INFINITY {
        return f64::NEG_INFINITY;
    }
    max + values.iter().map(|v| (v - max).exp()).sum::<f64>().ln()
}

/// Which E-step implementation Baum–Welch uses. Both give the same numbers up to rounding.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum Recursion {
    /// Forward–backward on log probabilities with log-sum-exp.
    #[default]
    LogSpace,
    /// Forward–backward on probabilities renormalised at every frame (Rabiner's scaling).
    Scaled,
}

/// Baum–Welch settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BaumWelchConfig {
    /// Most iterations (M steps). Default 30.
    pub max_iterations: usize,
    /// Stop when the total log-likelihood improves by less than this per observed frame.
    /// Default 1e-4.
    pub tolerance_per_frame: f64,
    /// Pseudocount added to every allowed transition (those non-zero in the initial
    /// model) and to every initial-state count: a Dirichlet prior that keeps rare transitions
    /// possible. 0 gives plain maximum likelihood. Default 0.1.
    pub transition_pseudocount: f64,
    /// E-step implementation. Default log space.
    pub recursion: Recursion,
}

impl Default for BaumWelchConfig {
    fn default() -> Self {
        Self {
            max_iterations: 30,
            tolerance_per_frame: 1e-4,
            transition_pseudocount: 0.1,
            recursion: Recursion::LogSpace,
        }
    }
}

/// What Baum–Welch did.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainReport {
    /// Total log-likelihood of the training sequences before each M step, and after the last.
    pub log_likelihoods: Vec<f64>,
    /// M steps run.
    pub iterations: usize,
    /// Whether it stopped on the tolerance rather than the iteration limit.
    pub converged: bool,
}

/// Forward variables in log space.
#[derive(Debug, Clone, PartialEq)]
pub struct LogForward {
    /// `log α_t(i) = log p(o_1..o_t, s_t = i)`, `T × N`.
    pub log_alpha: Vec<f64>,
    /// `log p(o_1..o_T)`.
    pub log_likelihood: f64,
}

/// Scaled forward variables.
#[derive(Debug, Clone, PartialEq)]
pub struct ScaledForward {
    /// `α̂_t(i) = p(s_t = i | o_1..o_t)` (each row sums to one), `T × N`.
    pub alpha_hat: Vec<f64>,
    /// `log c_t` with `c_t = p(o_t | o_1..o_{t−1})`, so the log-likelihood is their sum.
    pub log_scale: Vec<f64>,
    /// `log p(o_1..o_T)`.
    pub log_likelihood: f64,
}

/// State posteriors of a sequence.
#[derive(Debug, Clone, PartialEq)]
pub struct Posteriors {
    /// `γ_t(i) = p(s_t = i | o_1..o_T)`, `T × N`.
    pub gamma: Vec<f64>,
    /// `Σ_t ξ_t(i, j)`, expected transition counts, `N × N`.
    pub transition_counts: Vec<f64>,
    /// `log p(o_1..o_T)`.
    pub log_likelihood: f64,
}

/// The most likely state path.
#[derive(Debug, Clone, PartialEq)]
pub struct ViterbiPath {
    /// State per frame.
    pub states: Vec<usize>,
    /// `log p(states, o_1..o_T)`.
    pub log_prob: f64,
}

/// A hidden Markov model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Hmm<E> {
    initial: Vec<f64>,
    transition: Vec<f64>,
    emission: E,
}

fn ln_vec(p: &[f64]) -> Vec<f64> {
    p.iter().map(|v| v.ln()).collect()
}

impl<E: Emission> Hmm<E> {
    /// Builds and validates a model from probabilities (`initial` of length `N`, row-major
    /// `transition` of `N × N`, rows summing to one).
    pub fn new(initial: Vec<f64>, transition: Vec<f64>, emission: E) -> Result<Self, MotionError> {
        let hmm = Self { initial, transition, emission };
        hmm.validate()?;
        Ok(hmm)
    }

    /// Checks sizes, that probabilities are in [0, 1] and rows sum to one, and the emission.
    pub fn validate(&self) -> Result<(), MotionError> {
        let n = self.emission.n_states();
        let bad = |field: &str, why: String| Err(MotionError::InvalidModel { field: field.into(), why });
        if n == 0 {
            return bad("emission", "no states".into());
        }
        if self.initial.len() != n || self.transition.len() != n * n {
            return bad(
                "hmm",
                format!(
                    "{} states but {} initial and {} transition entries",
                    n,
                    self.initial.len(),
                    self.transition.len()
                ),
            );
        }
        let check_row = |name: String, row: &[f64]| -> Result<(), MotionError> {
            if row.iter().any(|p| !(0.0..=1.0).contains(p)) {
                return bad(&name, format!("probability outside [0, 1]: {row:?}"));
            }
            let sum: f64 = row.iter().sum();
            if (sum - 1.0).abs() > ROW_SUM_TOLERANCE {
                return bad(&name, format!("sums to {sum}"));
            }
            Ok(())
        };
        check_row("initial".into(), &self.initial)?;
        for (i, row) in self.transition.chunks(n).enumerate() {
            check_row(format!("transition row {i}"), row)?;
        }
        self.emission.validate()
    }

    /// Number of states.
    pub fn n_states(&self) -> usize {
        self.initial.len()
    }

    /// Initial state probabilities.
    pub fn initial(&self) -> &[f64] {
        &self.initial
    }

    /// Transition probabilities, row-major `N × N`.
    pub fn transition(&self) -> &[f64] {
        &self.transition
    }

    /// The emission model.
    pub fn emission(&self) -> &E {
        &self.emission
    }

    /// `log` of the initial probabilities.
    pub fn log_initial(&self) -> Vec<f64> {
        ln_vec(&self.initial)
    }

    /// `log` of the transition matrix.
    pub fn log_transition(&self) -> Vec<f64> {
        ln_vec(&self.transition)
    }

    /// `log b_i(o_t)` for every frame and state (`T × N`; 0 for a missing observation).
    pub fn emission_log_table(&self, sequence: &[Option<E::Obs>]) -> Vec<f64> {
        let n = self.n_states();
        let mut table = vec![0.0; sequence.len() * n];
        for (t, obs) in sequence.iter().enumerate() {
            if let Some(o) = obs {
                for i in 0..n {
                    table[t * n + i] = self.emission.log_prob(i, o);
                }
            }
        }
        table
    }

    /// `log p(o_1..o_T)` by the log-space forward algorithm.
    pub fn log_likelihood(&self, sequence: &[Option<E::Obs>]) -> f64 {
        self.forward_log(sequence).log_likelihood
    }

    /// Forward algorithm in log space.
    pub fn forward_log(&self, sequence: &[Option<E::Obs>]) -> LogForward {
        forward_log_table(&self.log_initial(), &self.log_transition(), &self.emission_log_table(sequence))
    }

    /// Backward algorithm in log space: `log β_t(i) = log p(o_{t+1}..o_T | s_t = i)`.
    pub fn backward_log(&self, sequence: &[Option<E::Obs>]) -> Vec<f64> {
        backward_log_table(self.n_states(), &self.log_transition(), &self.emission_log_table(sequence))
    }

    /// Forward algorithm with per-frame scaling.
    pub fn forward_scaled(&self, sequence: &[Option<E::Obs>]) -> ScaledForward {
        forward_scaled_table(&self.initial, &self.transition, &self.emission_log_table(sequence))
    }

    /// State posteriors and expected transition counts (forward–backward).
    pub fn posteriors(&self, sequence: &[Option<E::Obs>], recursion: Recursion) -> Posteriors {
        let log_b = self.emission_log_table(sequence);
        match recursion {
            Recursion::LogSpace => posteriors_log(&self.log_initial(), &self.log_transition(), &log_b),
            Recursion::Scaled => posteriors_scaled(&self.initial, &self.transition, &log_b),
        }
    }

    /// Most likely state path (ties go to the lowest state index).
    pub fn viterbi(&self, sequence: &[Option<E::Obs>]) -> ViterbiPath {
        let n = self.n_states();
        let log_pi = self.log_initial();
        let log_a = self.log_transition();
        let log_b = self.emission_log_table(sequence);
        let t_len = sequence.len();
        if t_len == 0 {
            return ViterbiPath { states: Vec::new(), log_prob: 0.0 };
        }
        let mut delta: Vec<f64> = (0..n).map(|i| log_pi[i] + log_b[i]).collect();
        let mut back = vec![0usize; t_len * n];
        let mut next = vec![0.0; n];
        for t in 1..t_len {
            for j in 0..n {
                let mut best = (0, f64::NEG_INFINITY);
                for (i, d) in delta.iter().enumerate() {
                    let v = d + log_a[i * n + j];
                    if v > best.1 {
                        best = (i, v);
                    }
                }
                back[t * n + j] = best.0;
                next[j] = best.1 + log_b[t * n + j];
            }
            std::mem::swap(&mut delta, &mut next);
        }
        let mut last = (0, f64::NEG_INFINITY);
        for (i, d) in delta.iter().enumerate() {
            if *d > last.1 {
                last = (i, *d);
            }
        }
        let mut states = vec![0; t_len];
        states[t_len - 1] = last.0;
        for t in (1..t_len).rev() {
            states[t - 1] = back[t * n + states[t]];
        }
        ViterbiPath { states, log_prob: last.1 }
    }

    /// Replaces the transition and initial probabilities (validated).
    pub fn set_chain(&mut self, initial: Vec<f64>, transition: Vec<f64>) -> Result<(), MotionError> {
        let old = (
            std::mem::replace(&mut self.initial, initial),
            std::mem::replace(&mut self.transition, transition),
        );
        if let Err(e) = self.validate() {
            (self.initial, self.transition) = old;
            return Err(e);
        }
        Ok(())
    }
}

impl<E: TrainableEmission> Hmm<E> {
    /// Baum–Welch (EM) over several sequences. Transitions that are zero stay zero (topology).
    pub fn baum_welch(&mut self, sequences: &[&[Option<E::Obs>]], config: &BaumWelchConfig) -> TrainReport {
        let n = self.n_states();
        let observed: usize = sequences.iter().map(|s| s.iter().filter(|o| o.is_some()).count()).sum();
        let tolerance = config.tolerance_per_frame * observed.max(1) as f64;
        let allowed: Vec<bool> = self.transition.iter().map(|p| *p > 0.0).collect();
        let mut log_likelihoods = Vec::new();
        let mut iterations = 0;
        let mut converged = false;
        loop {
            let posts: Vec<Posteriors> =
                sequences.iter().map(|s| self.posteriors(s, config.recursion)).collect();
            let total: f64 = posts.iter().map(|p| p.log_likelihood).sum();
            if let Some(prev) = log_likelihoods.last()
                && total - prev < tolerance
            {
                log_likelihoods.push(total);
                converged = true;
                break;
            }
            log_likelihoods.push(total);
            if iterations >= config.max_iterations {
                break;
            }
            iterations += 1;
            // Chain.
            let pc = config.transition_pseudocount;
            let mut initial = vec![pc; n];
            let mut counts: Vec<f64> = allowed.iter().map(|a| if *a { pc } else { 0.0 }).collect();
            for (seq, p) in sequences.iter().zip(&posts) {
                if seq.is_empty() {
                    continue;
                }
                for i in 0..n {
                    initial[i] += p.gamma[i];
                }
                for (c, x) in counts.iter_mut().zip(&p.transition_counts) {
                    *c += x;
                }
            }
            normalize_row(&mut initial);
            for (row, ok) in counts.chunks_mut(n).zip(self.transition.chunks(n)) {
                if row.iter().sum::<f64>() > 0.0 {
                    normalize_row(row);
                } else {
                    row.copy_from_slice(ok);
                }
            }
            for (c, a) in counts.iter_mut().zip(&allowed) {
                if !a {
                    *c = 0.0;
                }
            }
            self.initial = initial;
            self.transition = counts;
            let gammas: Vec<Vec<f64>> = posts.into_iter().map(|p| p.gamma).collect();
            self.emission.reestimate(sequences, &gammas);
        }
        TrainReport { log_likelihoods, iterations, converged }
    }
}

fn normalize_row(row: &mut [f64]) {
    let s: f64 = row.iter().sum();
    if s > 0.0 {
        for v in row.iter_mut() {
            *v /= s;
        }
    } else {
        let u = 1.0 / row.len() as f64;
        row.fill(u);
    }
}

/// Log-space forward over a precomputed emission table.
pub fn forward_log_table(log_pi: &[f64], log_a: &[f64], log_b: &[f64]) -> LogForward {
    let n = log_pi.len();
    let t_len = log_b.len() / n.max(1);
    let mut log_alpha = vec![f64::NEG_INFINITY; t_len * n];
    if t_len == 0 {
        return LogForward { log_alpha, log_likelihood: 0.0 };
    }
    for i in 0..n {
        log_alpha[i] = log_pi[i] + log_b[i];
    }
    let mut terms = vec![0.0; n];
    for t in 1..t_len {
        let (done, rest) = log_alpha.split_at_mut(t * n);
        let prev = &done[(t - 1) * n..];
        for j in 0..n {
            for i in 0..n {
                terms[i] = prev[i] + log_a[i * n + j];
            }
            rest[j] = log_sum_exp(&terms) + log_b[t * n + j];
        }
    }
    let log_likelihood = log_sum_exp(&log_alpha[(t_len - 1) * n..]);
    LogForward { log_alpha, log_likelihood }
}

/// Log-space backward over a precomputed emission table.
pub fn backward_log_table(n: usize, log_a: &[f64], log_b: &[f64]) -> Vec<f64> {
    let t_len = log_b.len() / n.max(1);
    let mut log_beta = vec![0.0; t_len * n];
    let mut terms = vec![0.0; n];
    for t in (0..t_len.saturating_sub(1)).rev() {
        for i in 0..n {
            for j in 0..n {
                terms[j] = log_a[i * n + j] + log_b[(t + 1) * n + j] + log_beta[(t + 1) * n + j];
            }
            log_beta[t * n + i] = log_sum_exp(&terms);
        }
    }
    log_beta
}

/// Emission likelihoods rescaled per frame: `b̃_t(i) = exp(log b_t(i) − m_t)` with
/// `m_t = max_i log b_t(i)`, so that Gaussian densities far below `f64::MIN_POSITIVE` survive.
fn rescaled_emissions(n: usize, log_b: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let t_len = log_b.len() / n.max(1);
    let mut b = vec![0.0; log_b.len()];
    let mut offsets = vec![0.0; t_len];
    for t in 0..t_len {
        let row = &log_b[t * n..(t + 1) * n];
        let m = row.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let m = if m.is_finite() { m } else { 0.0 };
        offsets[t] = m;
        for i in 0..n {
            b[t * n + i] = (row[i] - m).exp();
        }
    }
    (b, offsets)
}

/// Scaled forward over a precomputed emission table (probabilities in, log-likelihood out).
pub fn forward_scaled_table(pi: &[f64], a: &[f64], log_b: &[f64]) -> ScaledForward {
    let n = pi.len();
    let t_len = log_b.len() / n.max(1);
    let (b, offsets) = rescaled_emissions(n, log_b);
    let mut alpha_hat = vec![0.0; t_len * n];
    let mut log_scale = vec![0.0; t_len];
    for t in 0..t_len {
        for j in 0..n {
            let predicted =
                if t == 0 { pi[j] } else { (0..n).map(|i| alpha_hat[(t - 1) * n + i] * a[i * n + j]).sum() };
            alpha_hat[t * n + j] = predicted * b[t * n + j];
        }
        let c: f64 = alpha_hat[t * n..(t + 1) * n].iter().sum();
        if c > 0.0 {
            for v in &mut alpha_hat[t * n..(t + 1) * n] {
                *v /= c;
            }
        }
        log_scale[t] = c.ln() + offsets[t];
    }
    let log_likelihood = log_scale.iter().sum();
    ScaledForward { alpha_hat, log_scale, log_likelihood }
}

fn posteriors_log(log_pi: &[f64], log_a: &[f64], log_b: &[f64]) -> Posteriors {
    let n = log_pi.len();
    let t_len = log_b.len() / n.max(1);
    let fwd = forward_log_table(log_pi, log_a, log_b);
    let log_beta = backward_log_table(n, log_a, log_b);
    let ll = fwd.log_likelihood;
    let mut gamma = vec![0.0; t_len * n];
    for k in 0..t_len * n {
        gamma[k] = (fwd.log_alpha[k] + log_beta[k] - ll).exp();
    }
    let mut transition_counts = vec![0.0; n * n];
    for t in 0..t_len.saturating_sub(1) {
        for i in 0..n {
            let ai = fwd.log_alpha[t * n + i];
            if ai == f64::NEG_INFINITY {
                continue;
            }
            for j in 0..n {
                let v = ai + log_a[i * n + j] + log_b[(t + 1) * n + j] + log_beta[(t + 1) * n + j] - ll;
                transition_counts[i * n + j] += v.exp();
            }
        }
    }
    Posteriors { gamma, transition_counts, log_likelihood: ll }
}

fn posteriors_scaled(pi: &[f64], a: &[f64], log_b: &[f64]) -> Posteriors {
    let n = pi.len();
    let t_len = log_b.len() / n.max(1);
    let fwd = forward_scaled_table(pi, a, log_b);
    let (b, offsets) = rescaled_emissions(n, log_b);
    // Scaled backward: β̂_t = β_t / Π_{s>t} c_s, with c_s the scale of frame s in the same
    // rescaled-emission units as the forward pass.
    let scale: Vec<f64> = (0..t_len).map(|t| (fwd.log_scale[t] - offsets[t]).exp()).collect();
    let mut beta_hat = vec![1.0; t_len * n];
    for t in (0..t_len.saturating_sub(1)).rev() {
        for i in 0..n {
            let s: f64 = (0..n).map(|j| a[i * n + j] * b[(t + 1) * n + j] * beta_hat[(t + 1) * n + j]).sum();
            beta_hat[t * n + i] = s / scale[t + 1];
        }
    }
    let mut gamma = vec![0.0; t_len * n];
    for t in 0..t_len {
        let row: Vec<f64> = (0..n).map(|i| fwd.alpha_hat[t * n + i] * beta_hat[t * n + i]).collect();
        let s: f64 = row.iter().sum();
        for i in 0..n {
            gamma[t * n + i] = if s > 0.0 { row[i] / s } else { 0.0 };
        }
    }
    let mut transition_counts = vec![0.0; n * n];
    for t in 0..t_len.saturating_sub(1) {
        for i in 0..n {
            for j in 0..n {
                transition_counts[i * n + j] +=
                    fwd.alpha_hat[t * n + i] * a[i * n + j] * b[(t + 1) * n + j] * beta_hat[(t + 1) * n + j]
                        / scale[t + 1];
            }
        }
    }
    Posteriors { gamma, transition_counts, log_likelihood: fwd.log_likelihood }
}

/// Plain reference implementations (exponential in the sequence length) for tests.
pub mod reference {
    use super::{Emission, Hmm, log_sum_exp};

    fn for_each_path(n: usize, t_len: usize, mut f: impl FnMut(&[usize])) {
        let mut path = vec![0usize; t_len];
        loop {
            f(&path);
            let mut k = 0;
            loop {
                if k == t_len {
                    return;
                }
                path[k] += 1;
                if path[k] < n {
                    break;
                }
                path[k] = 0;
                k += 1;
            }
        }
    }

    /// `log p(path, o)` for one state path.
    pub fn path_log_prob<E: Emission>(hmm: &Hmm<E>, sequence: &[Option<E::Obs>], path: &[usize]) -> f64 {
        let n = hmm.n_states();
        let mut lp = 0.0;
        for (t, (obs, s)) in sequence.iter().zip(path).enumerate() {
            lp += if t == 0 { hmm.initial()[*s].ln() } else { hmm.transition()[path[t - 1] * n + s].ln() };
            if let Some(o) = obs {
                lp += hmm.emission().log_prob(*s, o);
            }
        }
        lp
    }

    /// `log p(o)` by summing over all `N^T` state paths.
    pub fn brute_force_log_likelihood<E: Emission>(hmm: &Hmm<E>, sequence: &[Option<E::Obs>]) -> f64 {
        if sequence.is_empty() {
            return 0.0;
        }
        let mut terms = Vec::new();
        for_each_path(hmm.n_states(), sequence.len(), |p| terms.push(path_log_prob(hmm, sequence, p)));
        log_sum_exp(&terms)
    }

    /// The best path by trying all `N^T` state paths; returns its log-probability.
    pub fn brute_force_viterbi_log_prob<E: Emission>(hmm: &Hmm<E>, sequence: &[Option<E::Obs>]) -> f64 {
        if sequence.is_empty() {
            return 0.0;
        }
        let mut best = f64::NEG_INFINITY;
        for_each_path(hmm.n_states(), sequence.len(), |p| best = best.max(path_log_prob(hmm, sequence, p)));
        best
    }
}
