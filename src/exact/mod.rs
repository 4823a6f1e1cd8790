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
//! model instead of reading these tables. [`reference`](mod@reference) builds the reference for the true Q on the
//! continuous simplex.

pub mod ergodic;
pub mod lp;
pub mod pi;
pub mod reference;
pub mod vi;

use rayon::prelude::*;
use serde::Serialize;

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
    /// Tabulates `model` on `grid`.
    pub fn build<M: MeanFieldModel>(model: &M, grid: SimplexGrid) -> Result<Self> {
        let d = model.n_states();
        if grid.dim() != d {
            return Err(Error::range(
                "grid dimension",
                grid.dim(),
                format!("the model's number of states ({d})"),
            ));
        }
        let nj = model.n_feedbacks();
        let probs = model.noise_probs().to_vec();
        let k = probs.len();
        let rows: Vec<(Vec<u32>, Vec<f64>)> = (0..grid.size())
            .into_par_iter()
            .map(|i| {
                let mu = grid.point(i);
                let mut out = [0.0; MAX_STATES];
                let mut next = Vec::with_capacity(nj * k);
                let mut rew = Vec::with_capacity(nj);
                for j in 0..nj {
                    rew.push(model.reward(&mu, j));
                    for e in 0..k {
                        model.step(&mu, j, e, &mut out[..d]);
                        next.push(grid.project_rank(&out[..d]) as u32);
                    }
                }
                (next, rew)
            })
            .collect();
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

    /// Q(i, j) = f̃(μ̌_i, j) + γ Σ_e p_e V(next(i, j, e)).
    #[inline]
    pub fn q_value(&self, v: &[f64], i: usize, j: usize) -> f64 {
        let k = self.probs.len();
        let base = (i * self.n_feedbacks + j) * k;
        let mut ev = 0.0;
        for e in 0..k {
            ev += self.probs[e] * v[self.next[base + e] as usize];
        }
        self.reward[i * self.n_feedbacks + j] + self.gamma * ev
    }

    /// One sweep of the Bellman operator: `out` = T v and `policy` = the greedy feedback (first
    /// maximiser in index order).
    pub fn bellman_sweep(&self, v: &[f64], out: &mut [f64], policy: &mut [usize]) {
        for i in 0..self.n_points() {
            let mut best = f64::NEG_INFINITY;
            let mut arg = 0;
            for j in 0..self.n_feedbacks {
                let q = self.q_value(v, i, j);
                if q > best {
                    best = q;
                    arg = j;
                }
            }
            out[i] = best;
            policy[i] = arg;
        }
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
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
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
}

/// What an exact solver returns: the values and the greedy policy, with the solver's own evidence.
#[derive(Debug, Clone, Serialize)]
pub struct Solution {
    /// "vi", "pi" or "lp".
    pub solver: String,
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
