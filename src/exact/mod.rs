//! Exact solvers of the projected problem (paper eq. (10)) and the reference for the true Q.
//!
//! The projected MFC problem replaces Φ by Φ̌ = Proj_Š ∘ Φ, so that the planner's state stays on the
//! grid Š_n: a finite MDP with |Š_n| states, |Ã| actions and the finite common noise. Its value V̌
//! solves V̌(μ̌) = max_ã { f̃(μ̌, ã) + γ E V̌(Proj Φ^{ã,e⁰}(μ̌)) }. [`ProjectedMdp`] tabulates it once;
//! three independent solvers compute V̌:
//!
//! * [`vi::value_iteration`]: V_{k+1} = T V_k with the certified stop
//!   ‖V_k − V̌‖∞ ≤ γ/(1−γ)·‖V_k − V_{k−1}‖∞ (Bertsekas, *Dynamic Programming* Vol. II, Prop. 1.2.4);
//! * [`pi::policy_iteration`]: evaluation by solving (I − γP_π)V = r_π with faer's sparse LU,
//!   greedy improvement, stop when the policy is stable;
//! * [`lp::linear_program`]: min Σ_μ̌ V(μ̌) subject to V(μ̌) ≥ f̃(μ̌, ã) + γ E V(Φ̌^ã(μ̌)) for all
//!   (μ̌, ã), solved by clarabel (its status and duality gap go in the report).
//!
//! Their Bellman residuals are computed by [`crate::metrics`], which rebuilds the transitions from the
//! model instead of reading these tables. [`solve`] runs them side by side and reports their
//! disagreement; [`reference`](mod@reference) builds the reference for the true Q on the continuous
//! simplex; [`ergodic`] solves the swarm example's ergodic problem.

pub mod ergodic;
pub mod ergodic_newton;
pub mod lp;
pub mod pi;
pub mod reference;
pub mod robust;
pub mod solve;
pub mod vi;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::bellman::{backup, greedy};
use crate::error::{Error, Result};
use crate::model::MeanFieldModel;
use crate::simplex::{SimplexGrid, MAX_STATES};

/// The projected problem tabulated on Š_n × Ã × E⁰.
#[derive(Debug, Clone)]
pub struct ProjectedMdp {
    /// The grid.
    pub grid: SimplexGrid,
    /// |Ã|.
    pub n_feedbacks: usize,
    /// The common-noise probabilities.
    pub probs: Vec<f64>,
    /// γ per step.
    pub gamma: f64,
    /// next[(i·|Ã| + j)·K + e] = rank of Proj Φ^{j,e}(μ̌_i).
    pub next: Vec<u32>,
    /// reward[i·|Ã| + j] = f̃(μ̌_i, j).
    pub reward: Vec<f64>,
}

impl ProjectedMdp {
    /// Tabulates `model` on `grid`, checking the model against its contract as it goes
    /// ([`crate::model::check_contract`], and [`crate::model::check_pair`] at every pair): a model
    /// outside it is refused by name, since every bound computed from the tables would rest on it.
    pub fn build<M: MeanFieldModel + ?Sized>(model: &M, grid: SimplexGrid) -> Result<Self> {
        Self::build_with_projection(model, grid, |g, mu| g.project_rank(mu))
    }

    /// Tabulates `model` on `grid` with another projection `project(grid, μ)` → rank (the checks
    /// of the tables use it to show they catch a wrong projection; [`ProjectedMdp::build`] uses
    /// [`SimplexGrid::project_rank`]).
    pub fn build_with_projection<M, P>(model: &M, grid: SimplexGrid, project: P) -> Result<Self>
    where
        M: MeanFieldModel + ?Sized,
        P: Fn(&SimplexGrid, &[f64]) -> usize + Sync,
    {
        let d = model.n_states();
        if grid.dim() != d {
            return Err(Error::range(
                "grid dimension",
                grid.dim(),
                format!("the model's number of states ({d})"),
            ));
        }
        crate::model::check_contract(model)?;
        let nj = model.n_feedbacks();
        let probs = model.noise_probs().to_vec();
        let k = probs.len();
        crate::resources::check_memory(
            "grid.n",
            grid.n(),
            grid.size() as u64 * nj as u64 * (4 * k as u64 + 8) * 2,
            "the projected tables (|Š|·|Ã| rows of K successors and a reward)",
        )?;
        let rows: Vec<(Vec<u32>, Vec<f64>)> = (0..grid.size())
            .into_par_iter()
            .map(|i| {
                let mu = grid.point(i);
                let mut out = [0.0; MAX_STATES];
                let mut next = Vec::with_capacity(nj * k);
                let mut rew = Vec::with_capacity(nj);
                for j in 0..nj {
                    let r = model.reward(&mu, j);
                    rew.push(r);
                    for e in 0..k {
                        model.step(&mu, j, e, &mut out[..d]);
                        crate::model::check_pair(model, &mu, j, r, e, &out[..d])?;
                        next.push(project(&grid, &out[..d]) as u32);
                    }
                }
                Ok((next, rew))
            })
            .collect::<Vec<Result<_>>>()
            // the first breach in the grid's order, whichever thread found it (the same message
            // every run)
            .into_iter()
            .collect::<Result<_>>()?;
        let mut next = Vec::with_capacity(grid.size() * nj * k);
        let mut reward = Vec::with_capacity(grid.size() * nj);
        for (n, r) in rows {
            next.extend(n);
            reward.extend(r);
        }
        Ok(ProjectedMdp {
            grid,
            n_feedbacks: nj,
            probs,
            gamma: model.gamma(),
            next,
            reward,
        })
    }

    /// |Š_n|.
    pub fn n_points(&self) -> usize {
        self.grid.size()
    }

    /// The number of common-noise outcomes K.
    pub fn n_noise(&self) -> usize {
        self.probs.len()
    }

    /// Q(i, j) = f̃(μ̌_i, j) + γ Σ_e p_e V(next(i, j, e)): [`backup`] on the table.
    #[inline]
    pub fn q_value(&self, v: &[f64], i: usize, j: usize) -> f64 {
        let k = self.probs.len();
        let base = (i * self.n_feedbacks + j) * k;
        backup(
            self.reward[i * self.n_feedbacks + j],
            self.gamma,
            &self.probs,
            |e| v[self.next[base + e] as usize],
        )
    }

    /// The greedy feedback of `v` at grid point `i` and its value ([`greedy`]'s tie rule).
    #[inline]
    pub fn greedy_at(&self, v: &[f64], i: usize) -> (usize, f64) {
        greedy(self.n_feedbacks, |j| self.q_value(v, i, j))
    }

    /// One sweep of the Bellman operator: `out` = T v and `policy` = the greedy feedback.
    pub fn bellman_sweep(&self, v: &[f64], out: &mut [f64], policy: &mut [usize]) {
        for i in 0..self.n_points() {
            let (arg, best) = self.greedy_at(v, i);
            out[i] = best;
            policy[i] = arg;
        }
    }

    /// The greedy policy of `v` at every grid point.
    pub fn greedy_policy(&self, v: &[f64]) -> Vec<usize> {
        (0..self.n_points())
            .map(|i| self.greedy_at(v, i).0)
            .collect()
    }

    /// The table Q(i, j) for all i, j (row-major, |Š| × |Ã|) for a value vector v.
    pub fn q_table(&self, v: &[f64]) -> Vec<f64> {
        let mut q = Vec::with_capacity(self.n_points() * self.n_feedbacks);
        for i in 0..self.n_points() {
            for j in 0..self.n_feedbacks {
                q.push(self.q_value(v, i, j));
            }
        }
        q
    }
}

/// Whether a solver reached its stopping rule.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// The stopping rule was met.
    Converged,
    /// The iteration limit was reached first.
    MaxIterations,
    /// An inner solver failed (see `message`).
    Failed,
    /// The solver stopped with reduced accuracy (clarabel's AlmostSolved).
    ReducedAccuracy,
    /// Not run: its iteration budget could not be enough (see the solution's `message`).
    Skipped,
}

/// The exact solvers of the projected problem.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SolverName {
    /// Value iteration.
    Vi,
    /// Policy iteration.
    Pi,
    /// The linear program.
    Lp,
}

impl SolverName {
    /// Every solver, in report order.
    pub const ALL: [SolverName; 3] = [SolverName::Vi, SolverName::Pi, SolverName::Lp];

    /// Its name in configs, flags and reports.
    pub fn as_str(self) -> &'static str {
        match self {
            SolverName::Vi => "vi",
            SolverName::Pi => "pi",
            SolverName::Lp => "lp",
        }
    }

    /// Parses "vi", "pi", "lp" or "all" into a list of solvers.
    pub fn parse_list(s: &str) -> Result<Vec<SolverName>> {
        match s {
            "vi" => Ok(vec![SolverName::Vi]),
            "pi" => Ok(vec![SolverName::Pi]),
            "lp" => Ok(vec![SolverName::Lp]),
            "all" => Ok(SolverName::ALL.to_vec()),
            _ => Err(Error::unknown("solver", s, "vi, pi, lp, all")),
        }
    }
}

impl std::fmt::Display for SolverName {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// What an exact solver returns: the values and the greedy policy, with the solver's own evidence.
#[derive(Debug, Clone, Serialize)]
pub struct Solution {
    /// Which solver.
    pub solver: SolverName,
    /// V̌ on the grid, by rank.
    #[serde(skip)]
    pub values: Vec<f64>,
    /// The greedy feedback index at each grid point.
    #[serde(skip)]
    pub policy: Vec<usize>,
    /// Iterations (VI sweeps, PI evaluations, clarabel iterations).
    pub iterations: usize,
    /// Wall-clock seconds.
    pub seconds: f64,
    /// Whether it converged.
    pub status: Status,
    /// For VI, the certified bound γ/(1−γ)‖V_k − V_{k−1}‖∞ on ‖V_k − V̌‖∞.
    pub error_bound: Option<f64>,
    /// For the LP, clarabel's status, objectives and duality gap.
    pub lp: Option<lp::LpEvidence>,
    /// A message when something failed.
    pub message: Option<String>,
}
