//! A variable-length Markov model over alphabet symbols (Ron, Singer and Tishby 1996, as
//! used by Galata, Johnson and Hogg in thesis §2.6), for comparison with the HMMs.
//!
//! The next symbol's probability conditions on the longest recent context seen in training,
//! interpolated with shorter ones (Witten–Bell): `p_k(s) = (c_k(s) + u_k · p_{k−1}(s)) /
//! (n_k + u_k)` where `c_k(s)` counts `s` after the last `k` symbols, `n_k` is their total and
//! `u_k` the number of distinct symbols seen after that context; `p_{−1}` is uniform. A
//! context never seen backs off to the shorter one. Optionally runs of a repeated symbol
//! are collapsed to one (30 fps symbol streams repeat a lot; the model then learns the order
//! of the prototypes, not their durations).

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// VLMM settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VlmmConfig {
    /// Alphabet size.
    pub alphabet: usize,
    /// Longest context. Default 3.
    pub max_order: usize,
    /// Collapse runs of one symbol. Default true.
    pub collapse_repeats: bool,
}

impl VlmmConfig {
    /// Defaults for an alphabet of `alphabet` symbols.
    pub fn new(alphabet: usize) -> Self {
        Self { alphabet, max_order: 3, collapse_repeats: true }
    }
}

/// A trained VLMM.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Vlmm {
    config: VlmmConfig,
    /// Context (oldest first) → counts of the next symbol.
    counts: BTreeMap<Vec<usize>, Vec<f64>>,
}

fn symbols(sequence: &[Option<usize>], collapse: bool, alphabet: usize) -> Vec<usize> {
    let mut out: Vec<usize> = Vec::with_capacity(sequence.len());
    for s in sequence.iter().flatten().filter(|s| **s < alphabet) {
        if collapse && out.last() == Some(s) {
            continue;
        }
        out.push(*s);
    }
    out
}

impl Vlmm {
    /// Counts every context of length `0..=max_order` in the training sequences.
    pub fn fit(sequences: &[&[Option<usize>]], config: &VlmmConfig) -> Self {
        let mut counts: BTreeMap<Vec<usize>, Vec<f64>> = BTreeMap::new();
        for seq in sequences {
            let s = symbols(seq, config.collapse_repeats, config.alphabet);
            for t in 0..s.len() {
                for k in 0..=config.max_order.min(t) {
                    let row =
                        counts.entry(s[t - k..t].to_vec()).or_insert_with(|| vec![0.0; config.alphabet]);
                    row[s[t]] += 1.0;
                }
            }
        }
        Self { config: config.clone(), counts }
    }

    /// `p(next | history)` with `history` oldest first (only its last `max_order` count).
    pub fn probability(&self, history: &[usize], next: usize) -> f64 {
        let m = self.config.alphabet.max(1);
        if next >= m {
            return 0.0;
        }
        let mut p = 1.0 / m as f64;
        let longest = self.config.max_order.min(history.len());
        for k in 0..=longest {
            let ctx = &history[history.len() - k..];
            let Some(row) = self.counts.get(ctx) else { break };
            let n: f64 = row.iter().sum();
            let distinct = row.iter().filter(|c| **c > 0.0).count() as f64;
            if n > 0.0 {
                p = (row[next] + distinct * p) / (n + distinct);
            }
        }
        p
    }

    /// `log p(sequence)` (after collapsing repeats when configured).
    pub fn log_likelihood(&self, sequence: &[Option<usize>]) -> f64 {
        let s = symbols(sequence, self.config.collapse_repeats, self.config.alphabet);
        (0..s.len()).map(|t| self.probability(&s[..t], s[t]).ln()).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn probabilities_sum_to_one_and_learn_the_order() {
        let seq: Vec<Option<usize>> = [0, 1, 2, 0, 1, 2, 0, 1, 2, 0, 1].iter().map(|s| Some(*s)).collect();
        let v = Vlmm::fit(&[&seq], &VlmmConfig::new(4));
        for history in [vec![], vec![0], vec![2, 0], vec![1, 2, 0], vec![3, 3]] {
            let total: f64 = (0..4).map(|s| v.probability(&history, s)).sum();
            assert!((total - 1.0).abs() < 1e-12, "{history:?}: {total}");
        }
        assert!(v.probability(&[2, 0], 1) > 0.8);
        let other: Vec<Option<usize>> = [0, 2, 1, 0, 2, 1].iter().map(|s| Some(*s)).collect();
        let same: Vec<Option<usize>> = [0, 1, 2, 0, 1, 2].iter().map(|s| Some(*s)).collect();
        assert!(v.log_likelihood(&same) > v.log_likelihood(&other));
        // Repeats collapse.
        let slow: Vec<Option<usize>> = [0, 0, 0, 1, 1, 2, 2, 2].iter().map(|s| Some(*s)).collect();
        let fast: Vec<Option<usize>> = [0, 1, 2].iter().map(|s| Some(*s)).collect();
        assert!((v.log_likelihood(&slow) - v.log_likelihood(&fast)).abs() < 1e-12);
    }
}
