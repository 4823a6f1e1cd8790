//! The linear program of the projected MDP, solved by clarabel.
//!
//! V̌ is the smallest V with V ≥ T V, so it solves
//! min Σ_μ̌ V(μ̌) subject to V(μ̌) − γ Σ_e p_e V(Φ̌^{ã,e}(μ̌)) ≥ f̃(μ̌, ã) for all (μ̌, ã)
//! (Puterman, *Markov Decision Processes*, §6.9). In clarabel's form A x + s = b, s ∈ ℝ₊: each
//! (μ̌, ã) is a row −V(μ̌) + γ Σ_e p_e V(Φ̌^{ã,e}(μ̌)) + s = −f̃(μ̌, ã). The greedy policy is read off
//! the returned V.

use std::time::Instant;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use serde::Serialize;

use super::{ProjectedMdp, Solution, SolverName, Status};

/// What clarabel reports about its solve.
#[derive(Debug, Clone, Serialize)]
pub struct LpEvidence {
    /// clarabel's status, as it names it.
    pub clarabel_status: String,
    /// The primal objective Σ V.
    pub primal_objective: f64,
    /// The dual objective.
    pub dual_objective: f64,
    /// The absolute duality gap |primal − dual|.
    pub duality_gap: f64,
    /// The primal residual.
    pub primal_residual: f64,
    /// The dual residual.
    pub dual_residual: f64,
}

/// Solves the LP with clarabel at tolerance `tol` (absolute gap and feasibility).
pub fn linear_program(mdp: &ProjectedMdp, tol: f64) -> Solution {
    let start = Instant::now();
    let n = mdp.n_points();
    let nj = mdp.n_feedbacks;
    let k = mdp.n_noise();
    let m = n * nj;
    let (mut ri, mut ci, mut vi) = (Vec::new(), Vec::new(), Vec::new());
    let mut b = Vec::with_capacity(m);
    let mut row: Vec<(usize, f64)> = Vec::with_capacity(k + 1);
    for i in 0..n {
        for j in 0..nj {
            let r = i * nj + j;
            row.clear();
            row.push((i, -1.0));
            for e in 0..k {
                let c = mdp.next[r * k + e] as usize;
                let val = mdp.gamma * mdp.probs[e];
                match row.iter_mut().find(|(cc, _)| *cc == c) {
                    Some(entry) => entry.1 += val,
                    None => row.push((c, val)),
                }
            }
            for &(c, v) in &row {
                if v != 0.0 {
                    ri.push(r);
                    ci.push(c);
                    vi.push(v);
                }
            }
            b.push(-mdp.reward[r]);
        }
    }
    let a = CscMatrix::new_from_triplets(m, n, ri, ci, vi);
    let p = CscMatrix::<f64>::zeros((n, n));
    let q = vec![1.0; n];
    let cones = [SupportedConeT::NonnegativeConeT(m)];
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(200)
        .tol_gap_abs(tol)
        .tol_gap_rel(1e-14)
        .tol_feas(tol)
        .build()
        .expect("static settings are valid");
    let mut solver = match DefaultSolver::new(&p, &q, &a, &b, &cones, settings) {
        Ok(s) => s,
        Err(e) => {
            return Solution {
                solver: SolverName::Lp,
                values: vec![f64::NAN; n],
                policy: vec![0; n],
                iterations: 0,
                seconds: start.elapsed().as_secs_f64(),
                status: Status::Failed,
                error_bound: None,
                lp: None,
                message: Some(format!("clarabel setup: {e:?}")),
            }
        }
    };
    solver.solve();
    let sol = &solver.solution;
    let status = status_of(sol.status);
    let values = sol.x.clone();
    let policy = mdp.greedy_policy(&values);
    Solution {
        solver: SolverName::Lp,
        policy,
        iterations: sol.iterations as usize,
        seconds: start.elapsed().as_secs_f64(),
        status,
        error_bound: None,
        lp: Some(LpEvidence {
            clarabel_status: format!("{:?}", sol.status),
            primal_objective: sol.obj_val,
            dual_objective: sol.obj_val_dual,
            duality_gap: (sol.obj_val - sol.obj_val_dual).abs(),
            primal_residual: sol.r_prim,
            dual_residual: sol.r_dual,
        }),
        message: None,
        values,
    }
}

/// The status a clarabel outcome is reported as: `Solved` is converged, `AlmostSolved` (solved
/// to clarabel's reduced tolerances only) is reduced accuracy, a limit on iterations or time is
/// `MaxIterations`, and anything else (infeasible, numerical error, …) has failed.
pub fn status_of(s: SolverStatus) -> Status {
    match s {
        SolverStatus::Solved => Status::Converged,
        SolverStatus::AlmostSolved => Status::ReducedAccuracy,
        SolverStatus::MaxIterations | SolverStatus::MaxTime => Status::MaxIterations,
        _ => Status::Failed,
    }
}
