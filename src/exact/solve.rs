//! `mfrl solve`: the projected problem (paper eq. (10)) on Š_n by value iteration, policy iteration
//! and the linear program side by side, each judged by the residual of [`crate::metrics`], with
//! their largest disagreement.

use std::collections::BTreeMap;

use serde::Serialize;

use super::{lp, pi, vi, ProjectedMdp, Solution, SolverName};
use crate::error::{check_distribution, Error, Result};
use crate::metrics::{projected_bellman_residual, sup_distance};
use crate::model::MeanFieldModel;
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
    /// With `--eval-noise`: the value of the same (nominal) greedy policy under the other noise law.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub eval_value: Option<f64>,
}

/// One grid point of `solve --values all`.
#[derive(Debug, Clone, Serialize)]
pub struct TableEntry {
    /// The grid point μ̌ (its coordinates, in the model's state order).
    pub point: Vec<f64>,
    /// V̌(μ̌), in the model's reward sign (Σγᵗf̃ with f̃ = −cost for a model given by a cost).
    pub value: f64,
    /// The greedy feedback: the option index of each state.
    pub action: Vec<usize>,
    /// The action parameters that feedback sets (`S.u` → its value).
    pub params: BTreeMap<String, f64>,
    /// With `--eval-noise`: the nominal greedy policy's value from μ̌ under the other noise law.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub eval_value: Option<f64>,
}

/// What `solve` adds to its report on request.
#[derive(Default)]
pub struct SolveOptions<'a> {
    /// `--values all`: the table of every grid point.
    pub values_all: bool,
    /// `--eval-noise`: the model under another noise law, to evaluate the nominal greedy policy.
    pub eval_model: Option<&'a (dyn MeanFieldModel + 'a)>,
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
    /// The largest sup-norm distance between the values of any two solvers that ran (NaN if
    /// any is); `None` where fewer than two ran, since no distance was computed. JSON writes
    /// both `None` and NaN as null: `checks.max_disagreement` is present (and fails) only in
    /// the second case.
    pub max_disagreement: Option<f64>,
    /// V̌(Proj μ₀) and the greedy feedback there, for the model's standard μ₀.
    pub points: Vec<PointValue>,
    /// The a-posteriori check of each solver that ran: its Bellman residual (metrics, from the
    /// model) against (1 − γ)·10⁻⁹·max(1, ‖V‖∞), i.e. its certified distance to V̌
    /// (residual/(1 − γ)) within nine significant digits of the values.
    pub checks: BTreeMap<String, crate::metrics::Check>,
    /// Whether every check holds.
    pub accurate: bool,
    /// With `--eval-noise`: the other noise law's probabilities.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub eval_noise: Option<Vec<f64>>,
    /// With `--values all`: every grid point (see [`TableEntry`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub table: Option<Vec<TableEntry>>,
}

impl SolveReport {
    /// A warning naming the solvers whose residual fails its check.
    pub fn accuracy_warning(&self) -> Option<String> {
        let bad: Vec<&str> = self
            .checks
            .iter()
            .filter(|(_, c)| !c.ok)
            .map(|(k, _)| k.as_str())
            .collect();
        (!bad.is_empty()).then(|| {
            format!(
                "warning: the projected solution is inaccurate: failed {}",
                bad.join(", ")
            )
        })
    }
}

/// The sweeps value iteration needs from V₀ = 0 to its certified stop γ/(1 − γ)·‖V_k − V_{k−1}‖∞
/// ≤ `tol`, at most: the operator contracts by γ, so ‖V_k − V_{k−1}‖∞ ≤ γ^{k−1}‖V₁ − V₀‖∞ ≤
/// γ^{k−1}F with F = max|f̃|, and the stop is reached once γ^k·F/(1 − γ) ≤ tol, i.e. within ⌈k⌉
/// sweeps of k = ln(tol(1 − γ)/F)/ln γ (at least one). The bound is attained by a constant reward,
/// where ‖V_k − V_{k−1}‖∞ = γ^{k−1}F. It is a bound in exact arithmetic: where tol(1 − γ)/γ is
/// below the spacing of the floats near ‖V‖∞, the stop comes only when the values stop changing.
pub fn vi_sweeps_needed(mdp: &ProjectedMdp, tol: f64) -> f64 {
    let g = mdp.gamma;
    let f = crate::bellman::nan_max(mdp.reward.iter().map(|r| r.abs())).max(1e-300);
    ((tol * (1.0 - g) / f).ln() / g.ln()).max(1.0)
}

/// Runs one solver on the tabulated problem. Value iteration is skipped (status `skipped`, with
/// the reason) when its certified stop needs more than [`VI_MAX_ITER`] sweeps (γ close to 1):
/// policy iteration and the LP do not slow down like 1/(1 − γ).
pub fn run_solver(mdp: &ProjectedMdp, s: SolverName) -> Solution {
    match s {
        SolverName::Vi if vi_sweeps_needed(mdp, VI_TOL) > VI_MAX_ITER as f64 => Solution {
            solver: SolverName::Vi,
            values: vec![f64::NAN; mdp.n_points()],
            policy: vec![0; mdp.n_points()],
            iterations: 0,
            seconds: 0.0,
            status: super::Status::Skipped,
            error_bound: None,
            lp: None,
            message: Some(format!(
                "γ = {}: value iteration needs about {:.1e} sweeps to its certified stop, more than {VI_MAX_ITER}; policy iteration and the LP solve this problem",
                mdp.gamma,
                vi_sweeps_needed(mdp, VI_TOL)
            )),
        },
        SolverName::Vi => vi::value_iteration(mdp, VI_TOL, VI_MAX_ITER),
        SolverName::Pi => pi::policy_iteration(mdp, PI_MAX_ITER),
        SolverName::Lp => lp::linear_program(mdp, LP_TOL),
    }
}

/// The a-posteriori checks of `solve` over the solvers that ran (not skipped), from their values
/// and their residuals (computed apart from the solvers, [`projected_bellman_residual`]): each
/// solver's `bellman_NAME`, residual ≤ (1 − γ)·10⁻⁹·max(1, ‖V‖∞), and with two or more,
/// `max_disagreement`: the largest sup-norm distance between two solvers' values (NaN if any is)
/// against the sum of the two largest certified distances residual/(1 − γ) to V̌, plus rounding
/// at 10⁻¹² of ‖V‖∞. Returns the largest distance (`None` where fewer than two ran: no
/// distance is computed) and the checks.
pub fn solver_checks(
    g: f64,
    out: &BTreeMap<SolverName, SolverEntry>,
) -> (Option<f64>, BTreeMap<String, crate::metrics::Check>) {
    let ran: Vec<&SolverEntry> = out
        .values()
        .filter(|e| e.report.status != super::Status::Skipped)
        .collect();
    let mut max_dis: f64 = 0.0;
    for a in 0..ran.len() {
        for b in a + 1..ran.len() {
            let dis = sup_distance(&ran[a].report.values, &ran[b].report.values);
            max_dis = crate::bellman::nan_max([max_dis, dis]);
        }
    }
    let mut checks: BTreeMap<String, crate::metrics::Check> = out
        .iter()
        .filter(|(_, e)| e.report.status != super::Status::Skipped)
        .map(|(name, e)| {
            let scale = crate::metrics::sup_of(e.report.values.iter().map(|v| v.abs())).max(1.0);
            let tol = (1.0 - g) * 1e-9 * scale;
            (
                format!("bellman_{name}"),
                crate::metrics::Check {
                    value: e.residual,
                    tolerance: tol,
                    ok: e.residual <= tol,
                },
            )
        })
        .collect();
    if ran.len() > 1 {
        // two solvers' values are each within residual/(1 − γ) of V̌ (certified), so they may
        // differ by the sum of the two largest such distances, plus rounding at 1e-12 of ‖V‖∞
        let mut certified: Vec<f64> = ran.iter().map(|e| e.residual / (1.0 - g)).collect();
        certified.sort_by(|a, b| b.total_cmp(a));
        let scale = crate::metrics::sup_of(ran[0].report.values.iter().map(|v| v.abs())).max(1.0);
        let tol = certified[0] + certified[1] + 1e-12 * scale;
        checks.insert(
            "max_disagreement".into(),
            crate::metrics::Check {
                value: max_dis,
                tolerance: tol,
                ok: max_dis <= tol,
            },
        );
    }
    ((ran.len() > 1).then_some(max_dis), checks)
}

/// Per-state actions of feedback index `j`.
pub fn actions_of(j: usize, model: &(impl MeanFieldModel + ?Sized)) -> Vec<usize> {
    let mut a = vec![0; model.n_states()];
    model.actions_of(j, &mut a);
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
    solve_with(model, n, solvers, inits, &SolveOptions::default())
}

/// [`solve`] with the table of every grid point and/or the evaluation of the greedy policy under
/// another noise law (exact policy evaluation on the same grid, [`super::pi::evaluate`]).
pub fn solve_with<M: MeanFieldModel + ?Sized>(
    model: &M,
    n: usize,
    solvers: &[SolverName],
    inits: &[Vec<f64>],
    opts: &SolveOptions<'_>,
) -> Result<SolveReport> {
    solve_tables(model, n, solvers, inits, opts).map(|t| t.report)
}

/// What [`solve_tables`] returns: the report, the tabulated problem, and the values and greedy
/// policy the report's points are read from.
pub struct SolveTables {
    /// The report of [`solve_with`].
    pub report: SolveReport,
    /// The projected problem on Š_n that was solved.
    pub mdp: ProjectedMdp,
    /// V̌ by rank: the first solver that ran, in the order given.
    pub values: Vec<f64>,
    /// Its greedy feedback at each grid point ([`ProjectedMdp::greedy_policy`]).
    pub policy: Vec<usize>,
}

/// [`solve_with`], also returning the tabulated problem and V̌ with its greedy policy, so that a
/// caller can form the whole table Q̌ = `mdp.q_table(&values)` without tabulating twice (the
/// Python bindings' `Model.solve`).
pub fn solve_tables<M: MeanFieldModel + ?Sized>(
    model: &M,
    n: usize,
    solvers: &[SolverName],
    inits: &[Vec<f64>],
    opts: &SolveOptions<'_>,
) -> Result<SolveTables> {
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
    let ran: Vec<&Solution> = sols
        .iter()
        .filter(|s| s.status != super::Status::Skipped)
        .collect();
    let Some(first) = ran.first().copied() else {
        return Err(Error::range(
            "solver",
            "vi",
            format!(
                "pi, lp or all at γ = {}: {}",
                model.gamma(),
                sols[0].message.clone().unwrap_or_default()
            ),
        ));
    };
    let policy = mdp.greedy_policy(&first.values);
    let eval_values: Option<Vec<f64>> = match opts.eval_model {
        None => None,
        Some(em) => {
            if em.n_states() != d || em.n_feedbacks() != model.n_feedbacks() {
                return Err(Error::range(
                    "eval-noise",
                    "another model",
                    "the same model under other noise probabilities",
                ));
            }
            let emdp = ProjectedMdp::build(em, grid.clone())?;
            Some(super::pi::evaluate(&emdp, &policy).map_err(|m| {
                Error::range(
                    "eval-noise",
                    "the policy evaluation",
                    format!("a solvable system ({m})"),
                )
            })?)
        }
    };
    let points = inits
        .iter()
        .map(|mu| {
            let i = grid.project_rank(mu);
            PointValue {
                init: mu.clone(),
                value: first.values[i],
                action: actions_of(policy[i], model),
                eval_value: eval_values.as_ref().map(|v| v[i]),
            }
        })
        .collect();
    let table = opts.values_all.then(|| {
        (0..grid.size())
            .map(|i| TableEntry {
                point: grid.point(i),
                value: first.values[i],
                action: actions_of(policy[i], model),
                params: model.feedback_params(policy[i]).into_iter().collect(),
                eval_value: eval_values.as_ref().map(|v| v[i]),
            })
            .collect()
    });
    let g = model.gamma();
    let values = first.values.clone();
    let (max_dis, checks) = solver_checks(g, &out);
    let report = SolveReport {
        grid: GridInfo::of(&grid),
        gamma: g,
        noise_outcomes: model.noise_probs().len(),
        solvers: out,
        max_disagreement: max_dis,
        points,
        accurate: checks.values().all(|c| c.ok),
        checks,
        eval_noise: opts.eval_model.map(|m| m.noise_probs().to_vec()),
        table,
    };
    Ok(SolveTables {
        report,
        mdp,
        values,
        policy,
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
        match self.max_disagreement {
            Some(d) => writeln!(f, "  max disagreement {d:.2e}")?,
            None => writeln!(f, "  max disagreement: none (one solver ran)")?,
        }
        for p in &self.points {
            write!(
                f,
                "  V̌(Proj {}) = {:.8}, action {:?}",
                fmt_vec(&p.init),
                p.value,
                p.action
            )?;
            match p.eval_value {
                Some(v) => writeln!(f, "; under the other noise law {v:.8}")?,
                None => writeln!(f)?,
            }
        }
        if let Some(t) = &self.table {
            writeln!(f, "  every grid point (point; value; action; params):")?;
            for e in t {
                let params: Vec<String> =
                    e.params.iter().map(|(k, v)| format!("{k} = {v}")).collect();
                write!(
                    f,
                    "    {}; {:.10}; {:?}; {}",
                    fmt_vec(&e.point),
                    e.value,
                    e.action,
                    params.join(", ")
                )?;
                match e.eval_value {
                    Some(v) => writeln!(f, "; eval {v:.10}")?,
                    None => writeln!(f)?,
                }
            }
        }
        Ok(())
    }
}

/// A distribution as "(0.2500, 0.2500, …)".
pub fn fmt_vec(v: &[f64]) -> String {
    let parts: Vec<String> = v.iter().map(|x| format!("{x:.4}")).collect();
    format!("({})", parts.join(", "))
}
