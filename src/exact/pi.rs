//! Policy iteration with exact evaluation by faer's sparse LU.
//!
//! Evaluation solves (I − γP_π)V = r_π, where P_π is the |Š| × |Š| transition matrix of the
//! projected dynamics under π averaged over the common noise (a sparse matrix with at most K entries
//! a row); improvement takes the greedy feedback ([`crate::bellman::greedy`]) where it beats the
//! current one by more than 1e-13·(1 + |Q|) (which rules out cycling between ties). Stops when the policy is
//! stable: then V = T V up to the LU's rounding.

use std::time::Instant;

use faer::linalg::solvers::Solve;
use faer::sparse::{SparseColMat, Triplet};
use faer::Mat;

use super::{ProjectedMdp, Solution, SolverName, Status};

/// V^π for the policy `policy` (feedback index per grid point) by one sparse LU solve.
pub fn evaluate(mdp: &ProjectedMdp, policy: &[usize]) -> Result<Vec<f64>, String> {
    let n = mdp.n_points();
    let k = mdp.n_noise();
    let mut trips = Vec::with_capacity(n * (k + 1));
    let mut row: Vec<(usize, f64)> = Vec::with_capacity(k + 1);
    for (i, &j) in policy.iter().enumerate() {
        row.clear();
        row.push((i, 1.0));
        let base = (i * mdp.n_feedbacks + j) * k;
        for e in 0..k {
            let c = mdp.next[base + e] as usize;
            let val = -mdp.gamma * mdp.probs[e];
            match row.iter_mut().find(|(cc, _)| *cc == c) {
                Some(entry) => entry.1 += val,
                None => row.push((c, val)),
            }
        }
        trips.extend(row.iter().map(|&(c, v)| Triplet::new(i, c, v)));
    }
    let a = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &trips)
        .map_err(|e| format!("sparse matrix: {e:?}"))?;
    let lu = a.sp_lu().map_err(|e| format!("sparse LU: {e:?}"))?;
    let mut rhs = Mat::<f64>::from_fn(n, 1, |i, _| mdp.reward[i * mdp.n_feedbacks + policy[i]]);
    lu.solve_in_place(rhs.as_mut());
    Ok((0..n).map(|i| rhs[(i, 0)]).collect())
}

/// Policy iteration from the myopic policy (the maximiser of f̃), at most `max_iter` evaluations.
pub fn policy_iteration(mdp: &ProjectedMdp, max_iter: usize) -> Solution {
    let start = Instant::now();
    let n = mdp.n_points();
    let zero = vec![0.0; n];
    let mut policy = mdp.greedy_policy(&zero);
    let mut it = 0;
    let mut values = zero;
    let mut status = Status::MaxIterations;
    let mut message = None;
    while it < max_iter {
        values = match evaluate(mdp, &policy) {
            Ok(v) => v,
            Err(m) => {
                status = Status::Failed;
                message = Some(m);
                break;
            }
        };
        it += 1;
        let mut changed = false;
        for (i, pol) in policy.iter_mut().enumerate() {
            // the greedy feedback replaces the current one only if strictly better by more than
            // 1e-13·(1 + |Q|): LU rounding cannot make two policies alternate
            let current = mdp.q_value(&values, i, *pol);
            let (arg, best) = mdp.greedy_at(&values, i);
            if arg != *pol && best > current + 1e-13 * (1.0 + current.abs()) {
                *pol = arg;
                changed = true;
            }
        }
        if !changed {
            status = Status::Converged;
            break;
        }
    }
    Solution {
        solver: SolverName::Pi,
        values,
        policy,
        iterations: it,
        seconds: start.elapsed().as_secs_f64(),
        status,
        error_bound: None,
        lp: None,
        message,
    }
}
