//! A sup over the simplex is a maximisation, not a sample. Every "sup over μ" the crate reports
//! (Theorem 2's left side and its step 3, the reference's Bellman residual) starts from a sample
//! and then climbs from its best points by compass search on the simplex: moves of mass t from one
//! state to another (the directions e_i − e_j, which keep Σμ = 1; a move is shortened where a
//! coordinate would turn negative), the first improving move taken, t halved when none improves,
//! down to `min_step`. The functions maximised are piecewise smooth with jumps where Proj μ changes
//! cell, so the search is derivative-free. The report keeps both values: the maximised one and the
//! sample's, so a reader sees how much the sample missed.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// How hard to climb.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SupSettings {
    /// The number of best sample points to climb from.
    pub starts: usize,
    /// The first step (mass moved between two states).
    pub first_step: f64,
    /// The smallest step.
    pub min_step: f64,
    /// The largest number of evaluations per start.
    pub max_evals: usize,
}

impl Default for SupSettings {
    fn default() -> Self {
        SupSettings {
            starts: 4,
            first_step: 0.05,
            min_step: 1e-9,
            max_evals: 400,
        }
    }
}

/// The result of a maximisation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Supremum {
    /// The largest value found (the sample's or higher).
    pub value: f64,
    /// The largest value on the sample alone.
    pub sampled: f64,
    /// Where `value` is attained.
    pub argmax: Vec<f64>,
    /// Evaluations of the function, the sample's included.
    pub evaluations: usize,
}

fn climb<F: Fn(&[f64]) -> f64>(
    f: &F,
    start: &[f64],
    v0: f64,
    s: &SupSettings,
) -> (f64, Vec<f64>, usize) {
    let d = start.len();
    let mut mu = start.to_vec();
    let mut best = v0;
    let mut t = s.first_step;
    let mut evals = 0;
    let mut trial = vec![0.0; d];
    while t >= s.min_step && evals < s.max_evals {
        let mut improved = false;
        'dirs: for i in 0..d {
            for j in 0..d {
                if i == j || mu[j] <= 0.0 {
                    continue;
                }
                let step = t.min(mu[j]);
                trial.copy_from_slice(&mu);
                trial[i] += step;
                trial[j] -= step;
                if trial[j] < 0.0 {
                    trial[j] = 0.0;
                }
                let v = f(&trial);
                evals += 1;
                if v.is_nan() {
                    return (v, trial, evals);
                }
                if v > best {
                    best = v;
                    mu.copy_from_slice(&trial);
                    improved = true;
                    break 'dirs;
                }
                if evals >= s.max_evals {
                    break 'dirs;
                }
            }
        }
        if !improved {
            t *= 0.5;
        }
    }
    (best, mu, evals)
}

/// The sup of `f` over the simplex: the sample's maximum, then compass search from the
/// `s.starts` best sample points (see the module docs). NaN anywhere gives NaN.
pub fn maximise<F>(f: F, sample: &[Vec<f64>], s: &SupSettings) -> Supremum
where
    F: Fn(&[f64]) -> f64 + Sync,
{
    let bar = crate::progress::bar(sample.len() as u64, "sup over μ: the sample");
    let vals: Vec<f64> = sample
        .par_iter()
        .map(|mu| {
            let v = f(mu);
            bar.inc(1);
            v
        })
        .collect();
    bar.finish_and_clear();
    maximise_from(f, sample, &vals, s)
}

/// [`maximise`] with the sample's values already computed (`vals[k]` = f(`sample[k]`)).
pub fn maximise_from<F>(f: F, sample: &[Vec<f64>], vals: &[f64], s: &SupSettings) -> Supremum
where
    F: Fn(&[f64]) -> f64 + Sync,
{
    let mut order: Vec<usize> = (0..sample.len()).collect();
    if let Some(k) = vals.iter().position(|v| v.is_nan()) {
        return Supremum {
            value: f64::NAN,
            sampled: f64::NAN,
            argmax: sample[k].clone(),
            evaluations: sample.len(),
        };
    }
    order.sort_by(|&a, &b| vals[b].total_cmp(&vals[a]));
    let sampled = order.first().map_or(f64::NEG_INFINITY, |&k| vals[k]);
    let climbs: Vec<(f64, Vec<f64>, usize)> = order
        .iter()
        .take(s.starts)
        .collect::<Vec<_>>()
        .par_iter()
        .map(|&&k| climb(&f, &sample[k], vals[k], s))
        .collect();
    let mut out = Supremum {
        value: sampled,
        sampled,
        argmax: order.first().map_or_else(Vec::new, |&k| sample[k].clone()),
        evaluations: sample.len() + climbs.iter().map(|c| c.2).sum::<usize>(),
    };
    for (v, mu, _) in climbs {
        if v.is_nan() {
            out.value = v;
            out.argmax = mu;
            return out;
        }
        if v > out.value {
            out.value = v;
            out.argmax = mu;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_an_interior_maximum() {
        let c = [0.137, 0.291, 0.402, 0.17];
        let f = |mu: &[f64]| -mu.iter().zip(&c).map(|(a, b)| (a - b).powi(2)).sum::<f64>();
        let g = crate::simplex::SimplexGrid::new(4, 4).unwrap();
        let sample: Vec<Vec<f64>> = (0..g.size()).map(|i| g.point(i)).collect();
        let r = maximise(f, &sample, &SupSettings::default());
        assert!(r.sampled < -1e-3 && r.value > -1e-12, "{r:?}");
        assert!(crate::simplex::dist(&r.argmax, &c) < 1e-6);
    }
}
