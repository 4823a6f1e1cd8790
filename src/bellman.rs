//! The three primitives every solver, reference and evaluator shares, each written once: the
//! Bellman backup, the greedy choice with its tie rule, and the rollout.
//!
//! * [`backup`]: Q = f̃ + γ Σ_e p_e v_e, the right side of the Bellman equations (8) and (10) for one
//!   (μ, ã), given the value after each common-noise outcome e. [`model_q`] applies it to the known
//!   model and any function V of μ; the projected tables apply it to their own transitions.
//! * [`greedy`]: the maximiser of Q over Ã. **Tie rule:** the first maximiser in index order (the
//!   lowest feedback index among equal values wins). **NaN:** a NaN value is returned at once with
//!   its index, so a poisoned table cannot hide behind a finite maximum.
//! * [`rollout`]: Σ_{t<T} γ^t r_t along μ_{t+1} = step(μ_t), streaming (nothing is stored; a
//!   caller that wants the flow keeps what it needs in `visit`).

use crate::model::MeanFieldModel;
use crate::simplex::MAX_STATES;

/// f̃ + γ Σ_e p_e v_e with v_e = `next_value(e)` (paper eq. (8)–(10) for one pair (μ, ã)).
#[inline]
pub fn backup(
    reward: f64,
    gamma: f64,
    probs: &[f64],
    mut next_value: impl FnMut(usize) -> f64,
) -> f64 {
    let mut ev = 0.0;
    for (e, &p) in probs.iter().enumerate() {
        ev += p * next_value(e);
    }
    reward + gamma * ev
}

/// The first maximiser of `q(j)` over j = 0..n and its value (see the module docs for the tie
/// rule and NaN). `n = 0` gives (0, −∞).
#[inline]
pub fn greedy(n: usize, mut q: impl FnMut(usize) -> f64) -> (usize, f64) {
    let mut best = f64::NEG_INFINITY;
    let mut arg = 0;
    for j in 0..n {
        let v = q(j);
        if v.is_nan() {
            return (j, v);
        }
        if v > best {
            best = v;
            arg = j;
        }
    }
    (arg, best)
}

/// The greedy feedback of one row of a Q-table (the same rule as [`greedy`]).
#[inline]
pub fn greedy_row(row: &[f64]) -> (usize, f64) {
    greedy(row.len(), |j| row[j])
}

/// Q(μ, ã) = f̃(μ, ã) + γ Σ_e p_e V(Φ^{ã,e}(μ)) from the known model, for any function V of μ
/// (eq. (8) with the expectation over the common noise taken exactly).
#[inline]
pub fn model_q<M: MeanFieldModel + ?Sized>(
    model: &M,
    mu: &[f64],
    feedback: usize,
    mut v: impl FnMut(&[f64]) -> f64,
) -> f64 {
    let d = model.n_states();
    let mut out = [0.0; MAX_STATES];
    backup(
        model.reward(mu, feedback),
        model.gamma(),
        model.noise_probs(),
        |e| {
            model.step(mu, feedback, e, &mut out[..d]);
            v(&out[..d])
        },
    )
}

/// (T V)(μ) and its greedy feedback: [`greedy`] over [`model_q`].
#[inline]
pub fn model_greedy<M: MeanFieldModel + ?Sized>(
    model: &M,
    mu: &[f64],
    mut v: impl FnMut(&[f64]) -> f64,
) -> (usize, f64) {
    greedy(model.n_feedbacks(), |j| model_q(model, mu, j, &mut v))
}

/// Σ_{t<steps} γ^t r_t where `step(t, μ_t, μ_{t+1}) = r_t` writes the next distribution; `visit(t,
/// μ_t)` sees every distribution of the flow, t = 0..=steps. Nothing is stored.
pub fn rollout(
    mu0: &[f64],
    steps: usize,
    gamma: f64,
    mut step: impl FnMut(usize, &[f64], &mut [f64]) -> f64,
    mut visit: impl FnMut(usize, &[f64]),
) -> f64 {
    let mut cur = mu0.to_vec();
    let mut next = vec![0.0; mu0.len()];
    let (mut acc, mut disc) = (0.0, 1.0);
    visit(0, &cur);
    for t in 0..steps {
        acc += disc * step(t, &cur, &mut next);
        disc *= gamma;
        std::mem::swap(&mut cur, &mut next);
        visit(t + 1, &cur);
    }
    acc
}

/// The largest of `values`, NaN if any is NaN (`f64::max` would drop it): the reduction every
/// residual and sup distance uses, so that a NaN is reported, not hidden.
pub fn nan_max(values: impl IntoIterator<Item = f64>) -> f64 {
    let mut m = f64::NEG_INFINITY;
    for v in values {
        if v.is_nan() {
            return f64::NAN;
        }
        if v > m {
            m = v;
        }
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn greedy_takes_the_first_maximiser_and_reports_nan() {
        assert_eq!(greedy_row(&[1.0, 3.0, 3.0, 2.0]), (1, 3.0));
        let (j, v) = greedy_row(&[1.0, f64::NAN, 5.0]);
        assert_eq!(j, 1);
        assert!(v.is_nan());
        // exact: with no actions the maximum is the empty max, −∞ itself
        assert_eq!(greedy(0, |_| 0.0).1.to_bits(), f64::NEG_INFINITY.to_bits());
    }

    #[test]
    fn backup_is_reward_plus_discounted_expectation() {
        let q = backup(1.0, 0.5, &[0.25, 0.75], |e| [4.0, 8.0][e]);
        assert!((q - (1.0 + 0.5 * (1.0 + 6.0))).abs() < 1e-15);
    }

    #[test]
    fn rollout_discounts_and_visits_every_state() {
        let mut seen = Vec::new();
        let v = rollout(
            &[1.0],
            3,
            0.5,
            |_, mu, out| {
                out[0] = mu[0] + 1.0;
                mu[0]
            },
            |t, mu| seen.push((t, mu[0])),
        );
        // rewards 1, 2, 3 discounted by 1, 0.5, 0.25
        assert!((v - (1.0 + 1.0 + 0.75)).abs() < 1e-15);
        assert_eq!(seen, vec![(0, 1.0), (1, 2.0), (2, 3.0), (3, 4.0)]);
        assert!(nan_max([1.0, f64::NAN, 2.0]).is_nan());
        // exact: the maximum is one of the inputs, not a computed value
        assert_eq!(nan_max([1.0, 3.0, 2.0]).to_bits(), 3.0f64.to_bits());
    }
}
