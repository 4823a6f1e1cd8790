//! Value iteration with a certified stop.
//!
//! V_{k+1} = T V_k from V_0 = 0. T is a γ-contraction in sup norm, so
//! ‖V_{k+1} − V̌‖∞ ≤ γ/(1−γ)·‖V_{k+1} − V_k‖∞; the iteration stops when that bound is below `tol`.

use std::time::Instant;

use super::{ProjectedMdp, Solution, SolverName, Status};

/// Value iteration on the projected problem, stopping when the certified bound is ≤ `tol` or after
/// `max_iter` sweeps.
pub fn value_iteration(mdp: &ProjectedMdp, tol: f64, max_iter: usize) -> Solution {
    iterate(
        mdp.n_points(),
        mdp.gamma,
        tol,
        max_iter,
        |v, out, policy| mdp.bellman_sweep(v, out, policy),
    )
}

/// Value iteration from V = 0 for any γ-contraction given by its `sweep(v, out, policy)` (out = T v
/// and its greedy feedback), with the certified stop γ/(1−γ)‖V_{k+1} − V_k‖∞ ≤ `tol`: the nominal
/// operator here, the robust one in [`super::robust`].
pub fn iterate(
    n: usize,
    gamma: f64,
    tol: f64,
    max_iter: usize,
    mut sweep: impl FnMut(&[f64], &mut [f64], &mut [usize]),
) -> Solution {
    let start = Instant::now();
    let mut v = vec![0.0; n];
    let mut next = vec![0.0; n];
    let mut policy = vec![0usize; n];
    let factor = gamma / (1.0 - gamma);
    let mut bound = f64::INFINITY;
    let mut it = 0;
    let mut status = Status::MaxIterations;
    let bar = crate::progress::bar(max_iter as u64, "value iteration: sweeps (of the limit)");
    while it < max_iter {
        if it % 1000 == 999 {
            bar.inc(1000);
        }
        sweep(&v, &mut next, &mut policy);
        it += 1;
        let diff = crate::bellman::nan_max(v.iter().zip(&next).map(|(a, b)| (a - b).abs()));
        std::mem::swap(&mut v, &mut next);
        bound = factor * diff;
        if bound <= tol {
            status = Status::Converged;
            break;
        }
        if bound.is_nan() {
            status = Status::Failed;
            break;
        }
    }
    bar.finish_and_clear();
    Solution {
        solver: SolverName::Vi,
        values: v,
        policy,
        iterations: it,
        seconds: start.elapsed().as_secs_f64(),
        status,
        error_bound: Some(bound),
        lp: None,
        message: None,
    }
}
