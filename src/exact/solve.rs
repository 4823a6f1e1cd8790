//! `mfrl solve`: the projected problem (paper eq. (10)) on Š_n by value iteration, policy iteration
//! and the linear program side by side, each judged by the residual of [`crate::metrics`], with
//! their largest disagreement.

use std::collections::BTreeMap;

use serde::Serialize;

use super::{lp, pi, vi, ProjectedMdp, Solution, SolverName};
use crate::error::{check_distribution, Error, Result};
use crate::metrics::{projected_bellman_residual, sup_distance};
use crate::model::{decode_feedback, MeanFieldModel};
use crate::simplex::SimplexGrid;

/// Tolerance of value iteration's certified stop in `solve`.
pub const VI_TOL: f64 = 1e-12;
/// Tolerance (absolute gap and feasibility) passed to clarabel for the LP.
pub const LP_TOL: f64 = 1e-10;
/// Iteration limit of value iteration in `solve`.
pub const VI_MAX_ITER: usize = 1_000_000;
/// Evaluation limit of policy iteration in `solve`.
pub const PI_MAX_ITER: usize = 10_000;

/// `grid` in the solve report.
#[derive(Debug, Clone, Serialize)]
pub struct GridInfo {
    /// The resolution n.
    pub n: usize,
    /// |Š_n|.
    pub size: usize,
    /// The covering radius ε_S.
    pub eps_s: f64,
}

impl GridInfo {
    /// The grid's summary.
    pub fn of(grid: &SimplexGrid) -> Self {
        GridInfo {
            n: grid.n(),
            size: grid.size(),
            eps_s: grid.eps_s(),
        }
    }
}

/// One solver's entry in the solve report.
#[derive(Debug, Clone, Serialize)]
pub struct SolverEntry {
    /// Iterations.
    pub iterations: usize,
    /// ‖T̂V − V‖∞ by [`crate::metrics::projected_bellman_residual`].
    pub residual: f64,
    /// Seconds.
    pub seconds: f64,
    /// The solver's own report (status, certified bound, clarabel's evidence).
    pub report: Solution,
}

/// A reference distribution's line in a report.
#[derive(Debug, Clone, Serialize)]
pub struct PointValue {
    /// μ₀.
    pub init: Vec<f64>,
    /// The value.
    pub value: f64,
    /// The greedy feedback as per-state actions.
    pub action: Vec<usize>,
}

/// `mfrl solve`.
#[derive(Debug, Clone, Serialize)]
pub struct SolveReport {
    /// The grid.
    pub grid: GridInfo,
    /// γ per step.
    pub gamma: f64,
    /// Number of common-noise outcomes.
    pub noise_outcomes: usize,
    /// Each solver run.
    pub solvers: BTreeMap<SolverName, SolverEntry>,
    /// The largest sup-norm distance between the values of any two solvers.
    pub max_disagreement: f64,
    /// V̌(Proj μ₀) and the greedy feedback there, for the model's standard μ₀.
    pub points: Vec<PointValue>,
}

/// Runs one solver on the tabulated problem.
pub fn run_solver(mdp: &ProjectedMdp, s: SolverName) -> Solution {
    match s {
        SolverName::Vi => vi::value_iteration(mdp, VI_TOL, VI_MAX_ITER),
        SolverName::Pi => pi::policy_iteration(mdp, PI_MAX_ITER),
        SolverName::Lp => lp::linear_program(mdp, LP_TOL),
    }
}

/// Per-state actions of feedback index `j`.
pub fn actions_of(j: usize, model: &(impl MeanFieldModel + ?Sized)) -> Vec<usize> {
    let mut a = vec![0; model.n_states()];
    decode_feedback(j, model.n_actions(), &mut a);
    a
}

/// Solves the projected problem on Š_n with the chosen solvers (at least one) and reports V̌ at
/// `inits`.
pub fn solve<M: MeanFieldModel + ?Sized>(
    model: &M,
    n: usize,
    solvers: &[SolverName],
    inits: &[Vec<f64>],
) -> Result<SolveReport> {
    if solvers.is_empty() {
        return Err(Error::range("solver", "none", "at least one of vi, pi, lp"));
    }
    let d = model.n_states();
    for (i, mu) in inits.iter().enumerate() {
        check_distribution(&format!("init[{i}]"), mu, d)?;
    }
    let grid = SimplexGrid::new(n, d)?;
    let mdp = ProjectedMdp::build(model, grid.clone())?;
    let mut out = BTreeMap::new();
    let mut sols: Vec<Solution> = Vec::new();
    for &s in solvers {
        let sol = run_solver(&mdp, s);
        let residual = projected_bellman_residual(model, &grid, &sol.values);
        out.insert(
            s,
            SolverEntry {
                iterations: sol.iterations,
                residual,
                seconds: sol.seconds,
                report: sol.clone(),
            },
        );
        sols.push(sol);
    }
    let mut max_dis: f64 = 0.0;
    for a in 0..sols.len() {
        for b in a + 1..sols.len() {
            let dis = sup_distance(&sols[a].values, &sols[b].values);
            max_dis = if dis.is_nan() { dis } else { max_dis.max(dis) };
        }
    }
    let first = &sols[0];
    let points = inits
        .iter()
        .map(|mu| {
            let i = grid.project_rank(mu);
            PointValue {
                init: mu.clone(),
                value: first.values[i],
                action: actions_of(mdp.greedy_at(&first.values, i).0, model),
            }
        })
        .collect();
    Ok(SolveReport {
        grid: GridInfo::of(&grid),
        gamma: model.gamma(),
        noise_outcomes: model.noise_probs().len(),
        solvers: out,
        max_disagreement: max_dis,
        points,
    })
}

impl std::fmt::Display for SolveReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "projected problem on Š_{} ({} points, ε_S = {:.4}), γ = {:.6}",
            self.grid.n, self.grid.size, self.grid.eps_s, self.gamma
        )?;
        for (name, e) in &self.solvers {
            writeln!(
                f,
                "  {name}: {:?}, {} iterations, residual {:.2e}, {:.3} s",
                e.report.status, e.iterations, e.residual, e.seconds
            )?;
        }
        writeln!(f, "  max disagreement {:.2e}", self.max_disagreement)?;
        for p in &self.points {
            writeln!(
                f,
                "  V̌(Proj {}) = {:.8}, action {:?}",
                fmt_vec(&p.init),
                p.value,
                p.action
            )?;
        }
        Ok(())
    }
}

/// A distribution as "(0.2500, 0.2500, …)".
pub fn fmt_vec(v: &[f64]) -> String {
    let parts: Vec<String> = v.iter().map(|x| format!("{x:.4}")).collect();
    format!("({})", parts.join(", "))
}
