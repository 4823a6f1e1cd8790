//! Robust MFQ: asynchronous Q-learning for the robust projected problem of
//! [`crate::exact::robust`] (proofs/robust.md), the algorithm of Laurière, Neufeld and Park's
//! robust Q-learning for mean-field control under Wasserstein uncertainty in the common noise
//! (their Algorithm 1; public code mlauriere/RobustMeanFieldControlQLearning,
//! `engine/robust_solvers.py`, `run_async_qlearning` and `compute_single_robust_target`).
//!
//! The table Q̌ on Š_n × Ã starts at 0, with V̌ = max_ã Q̌ kept per grid point. The pairs (μ̌, ã)
//! are visited in sweeps, each a fresh random permutation of all pairs (after `coverage_passes`
//! warm-up sweeps), until `updates` updates are done (the last sweep may stop part-way). One update
//! of (μ̌, ã):
//!
//! 1. draw one outcome e ~ p̂ of the common noise;
//! 2. J_e' = V̌(Proj Φ(μ̌, ã, e')) for every outcome e';
//! 3. λ* = the maximiser of the dual g(λ) = Σ_e p̂_e min_e' (J_e' + λ c(e, e')) − λ m^q under the
//!    λ rule (exact: at the breakpoints, [`crate::exact::robust::worst_case_dual`]; a grid: the
//!    first maximiser on the sorted grid, as `np.argmax`);
//! 4. target = f̃(μ̌, ã) + γ (min_e' (J_e' + λ* c(e, e')) − λ* m^q), the inner minimum evaluated
//!    at the drawn e (radius 0: f̃ + γ J_e, the nominal sampled target);
//! 5. Q̌(μ̌, ã) += α (target − Q̌(μ̌, ã)), α = (visits + 1)^(−w), then V̌(μ̌) = max_ã Q̌(μ̌, ·) and
//!    visits += 1.
//!
//! Given Q̌, the expectation of the target over e ~ p̂ is f̃ + γ g(λ*) = the robust backup of the
//! λ rule ([`crate::exact::robust::RobustMdp::q_value`]): the update is a Robbins–Monro step
//! towards the robust Q̌ of its own λ rule, with w ∈ (½, 1] (Σα = ∞, Σα² < ∞). Step 2 needs the
//! next state at every outcome, which a plain [`crate::model::Simulator`] does not show: the
//! learner asks for an [`OutcomeSimulator`] (the peer's code reads the same from its precomputed
//! transition table). As they do, the transitions and rewards of every pair are tabulated once
//! (|Š|·|Ã|·K outcome steps, `table_steps` in the report), then each update draws one outcome.
//!
//! Same seed, same bits: the only randomness is the [`rand_pcg::Pcg64`] seeded from `seed`
//! (the permutations by Fisher–Yates, the outcomes by one uniform draw each).

use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

use super::mfq::{TablePolicy, Variant};
use super::{wrong_env, CurvePoint, Env, EnvKind, Learned, Learner, QTable, TrainingReport};
use crate::bellman::greedy_row;
use crate::error::{Error, Result};
use crate::exact::robust::{worst_case_dual, worst_case_on_grid, Ambiguity, LambdaRule};
use crate::model::OutcomeSimulator;
use crate::simplex::{SimplexGrid, MAX_STATES};

/// The sampled robust target of one update (steps 3–4 of the module docs): with the next values
/// `next_values` (one per outcome) and the drawn outcome `e`, λ* maximises the dual under `rule`
/// and the target is `reward` + γ (min_e' (J_e' + λ* c(e, e')) − λ* m^q), `cost` = c row-major
/// and `budget` = m^q > 0 (the peer's `compute_single_robust_target`). Its mean over e ~ p̂ is
/// the robust backup `reward` + γ W_rule(J).
#[allow(clippy::too_many_arguments)]
pub fn robust_target(
    reward: f64,
    gamma: f64,
    next_values: &[f64],
    e: usize,
    probs: &[f64],
    cost: &[f64],
    budget: f64,
    rule: &LambdaRule,
) -> f64 {
    let k = probs.len();
    let lam = match rule {
        LambdaRule::Exact => worst_case_dual(probs, next_values, cost, budget).1,
        LambdaRule::Grid(l) => worst_case_on_grid(probs, next_values, cost, budget, l).1,
    };
    let lc = next_values
        .iter()
        .enumerate()
        .map(|(f, &x)| x + lam * cost[e * k + f])
        .fold(f64::INFINITY, f64::min);
    reward + gamma * (lc - lam * budget)
}

/// What robust MFQ returns.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RobustMfqResult {
    /// The learned table, row-major |Š| × |Ã|.
    #[serde(skip)]
    pub q: Vec<f64>,
    /// Q-updates done (= outcome draws).
    pub updates: u64,
    /// Of which in the warm-up sweeps.
    pub coverage_updates: u64,
    /// Permutation sweeps started after the warm-up (the last may be partial).
    pub permutation_passes: u64,
    /// Outcome steps Φ(μ̌, ã, e) spent on the transition table (|Š|·|Ã|·K).
    pub table_steps: u64,
    /// The fraction of pairs visited at least once.
    pub coverage: f64,
    /// The fewest visits of a pair.
    pub min_visits: u64,
    /// Seconds.
    pub seconds: f64,
    /// The fraction of pairs visited, at most 50 times along the run (the peer's log).
    #[serde(skip)]
    pub curve: Vec<CurvePoint>,
}

/// Robust MFQ's checked settings.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RobustMfqSettings {
    /// The ball (its radius, order, ground metric and λ rule); radius 0 is the nominal target.
    pub ambiguity: Option<Ambiguity>,
    /// The step-size exponent w ∈ (½, 1].
    pub w: f64,
    /// Warm-up sweeps over every pair before the counted updates.
    pub coverage_passes: usize,
    /// Q-updates after the warm-up.
    pub updates: u64,
    /// The projection's rule in exact ties, for the transition table Proj Φ(μ̌, ã, e)
    /// (proofs/robust.md R7: `ties-high` is the peer's KDTree's choice on their SIS grid).
    pub projection: crate::simplex::TieRule,
}

impl RobustMfqSettings {
    /// Checks w ∈ (½, 1].
    pub fn check(&self) -> Result<()> {
        if !(self.w > 0.5 && self.w <= 1.0) {
            return Err(Error::range(
                "w",
                self.w,
                "(1/2, 1] (the step size (visits + 1)^(−w): Σα = ∞, Σα² < ∞)",
            ));
        }
        Ok(())
    }

    fn nominal(&self) -> bool {
        self.ambiguity.as_ref().is_none_or(|a| a.is_nominal())
    }
}

/// Runs robust MFQ on `grid` through `sim` with the seed `seed` (see the module docs).
pub fn robust_mfq(
    sim: &dyn OutcomeSimulator,
    grid: &SimplexGrid,
    s: &RobustMfqSettings,
    seed: u64,
) -> Result<RobustMfqResult> {
    s.check()?;
    let d = sim.n_states();
    if grid.dim() != d {
        return Err(Error::range(
            "grid dimension",
            grid.dim(),
            format!("the simulator's number of states ({d})"),
        ));
    }
    let probs = sim.nominal_probs().to_vec();
    let k = probs.len();
    let nominal = s.nominal();
    let (cost, budget) = match &s.ambiguity {
        Some(a) if !nominal => {
            if a.outcomes != k {
                return Err(Error::range(
                    "metric",
                    a.outcomes,
                    format!("a ground metric on the model's {k} common-noise outcomes"),
                ));
            }
            if k < 2 {
                return Err(Error::range(
                    "radius",
                    a.radius,
                    "0 for a model without common noise (one outcome: no other law to fear)",
                ));
            }
            (a.cost(), a.budget())
        }
        _ => (Vec::new(), 0.0),
    };
    let rule = s
        .ambiguity
        .as_ref()
        .map_or(LambdaRule::Exact, |a| a.lambda.clone());
    let np = grid.size();
    let nj = sim.n_feedbacks();
    let pairs = np * nj;
    crate::resources::check_memory(
        "grid",
        grid.n(),
        pairs as u64 * (24 + 4 * k as u64) + np as u64 * (d as u64 + 1) * 8,
        "robust MFQ's tables",
    )?;
    let g = sim.gamma();
    let start = Instant::now();
    // the transition and reward tables (the peer's precompute_tables)
    let pts = grid.points_flat();
    let mut next = vec![0u32; pairs * k];
    let mut reward = vec![0.0; pairs];
    let mut out = [0.0; MAX_STATES];
    for i in 0..np {
        let mu = &pts[i * d..(i + 1) * d];
        for j in 0..nj {
            let p = i * nj + j;
            for e in 0..k {
                reward[p] = sim.step_at(mu, j, e, &mut out[..d]);
                next[p * k + e] = s.projection.project(grid, &out[..d]) as u32;
            }
        }
    }
    let mut rng = Pcg64::seed_from_u64(seed);
    struct State {
        q: Vec<f64>,
        v: Vec<f64>,
        visits: Vec<u64>,
        jn: Vec<f64>,
    }
    let mut st = State {
        q: vec![0.0; pairs],
        v: vec![0.0; np],
        visits: vec![0u64; pairs],
        jn: vec![0.0; k],
    };
    let update = |p: usize, rng: &mut Pcg64, st: &mut State| {
        let State { q, v, visits, jn } = st;
        let e = sim.sample_outcome(rng);
        let base = p * k;
        for (f, x) in jn.iter_mut().enumerate() {
            *x = v[next[base + f] as usize];
        }
        let target = if nominal {
            reward[p] + g * jn[e]
        } else {
            robust_target(reward[p], g, jn, e, &probs, &cost, budget, &rule)
        };
        let lr = (visits[p] as f64 + 1.0).powf(-s.w);
        q[p] += lr * (target - q[p]);
        let i = p / nj;
        v[i] = greedy_row(&q[i * nj..(i + 1) * nj]).1;
        visits[p] += 1;
    };
    let mut order: Vec<u32> = (0..pairs as u32).collect();
    let shuffle = |order: &mut [u32], rng: &mut Pcg64| {
        for x in (1..order.len()).rev() {
            let r = rng.random_range(0..=x);
            order.swap(x, r);
        }
    };
    let mut coverage_updates = 0u64;
    for _ in 0..s.coverage_passes {
        crate::progress::check_cancelled()?;
        shuffle(&mut order, &mut rng);
        for &p in &order {
            update(p as usize, &mut rng, &mut st);
        }
        coverage_updates += pairs as u64;
    }
    let record = (s.updates / 50).max(1);
    let mut curve = Vec::new();
    let mut done = 0u64;
    let mut passes = 0u64;
    let mut seen = 0usize;
    let bar = crate::progress::bar(s.updates, "robust MFQ updates");
    'outer: while done < s.updates {
        crate::progress::check_cancelled()?;
        shuffle(&mut order, &mut rng);
        passes += 1;
        for &p in &order {
            update(p as usize, &mut rng, &mut st);
            done += 1;
            if done % record == 0 || done == s.updates {
                bar.set_position(done);
                seen = st.visits.iter().filter(|&&x| x > 0).count();
                curve.push(CurvePoint {
                    calls: coverage_updates + done,
                    value: seen as f64 / pairs as f64,
                });
            }
            if done >= s.updates {
                break 'outer;
            }
        }
    }
    bar.finish_and_clear();
    if s.updates == 0 {
        seen = st.visits.iter().filter(|&&x| x > 0).count();
    }
    Ok(RobustMfqResult {
        min_visits: st.visits.iter().copied().min().unwrap_or(0),
        q: st.q,
        updates: coverage_updates + done,
        coverage_updates,
        permutation_passes: passes,
        table_steps: (pairs * k) as u64,
        coverage: seen as f64 / pairs.max(1) as f64,
        seconds: start.elapsed().as_secs_f64(),
        curve,
    })
}

/// Robust MFQ as a [`Learner`]: a grid and [`RobustMfqSettings`], whose `updates` the budget
/// overrides (a budget of B calls is B Q-updates after the warm-up sweeps).
#[derive(Debug, Clone)]
pub struct RobustMfqLearner {
    /// Grid resolution n.
    pub n: usize,
    /// The settings (checked at construction).
    pub settings: RobustMfqSettings,
}

impl RobustMfqLearner {
    /// Checks the settings.
    pub fn new(n: usize, settings: RobustMfqSettings) -> Result<Self> {
        if n == 0 {
            return Err(Error::range("grid", n, "n ≥ 1"));
        }
        settings.check()?;
        Ok(RobustMfqLearner { n, settings })
    }

    /// [`Learner::learn`] with the learner's own figures.
    pub fn learn_with_result(
        &self,
        sim: &dyn OutcomeSimulator,
        budget: u64,
        seed: u64,
    ) -> Result<(Learned, RobustMfqResult)> {
        let grid = SimplexGrid::new(self.n, sim.n_states())?;
        let s = RobustMfqSettings {
            updates: budget,
            ..self.settings.clone()
        };
        let r = robust_mfq(sim, &grid, &s, seed)?;
        let mut details = serde_json::to_value(&r).expect("reports serialise");
        details["seed"] = seed.into();
        details["grid"] = self.n.into();
        details["w"] = self.settings.w.into();
        details["ambiguity"] = serde_json::to_value(&self.settings.ambiguity).expect("serialises");
        details["projection"] = self.settings.projection.name().into();
        let report = TrainingReport {
            status: Default::default(),
            status_note: None,
            learner: self.name(),
            calls: r.updates,
            updates: r.updates,
            seconds: r.seconds,
            curve_label: "fraction of pairs visited".into(),
            curve: r.curve.clone(),
            details,
        };
        let table = QTable {
            grid,
            n_feedbacks: sim.n_feedbacks(),
            values: r.q.clone(),
        };
        Ok((
            Learned {
                q_table: Some(table.clone()),
                policy: Box::new(TablePolicy {
                    table,
                    variant: Variant::Projected,
                }),
                report,
            },
            r,
        ))
    }
}

impl Learner for RobustMfqLearner {
    fn name(&self) -> String {
        "robust-mfq".into()
    }
    fn env_kind(&self) -> EnvKind {
        EnvKind::Finite
    }
    /// The settings' `updates` (after `coverage_passes` warm-up sweeps, not counted here).
    fn budget(&self, _env: Env<'_>) -> Option<u64> {
        Some(self.settings.updates)
    }
    fn learn(&self, env: Env<'_>, budget: u64, seed: u64) -> Result<Learned> {
        let Env::Finite(sim) = env else {
            return Err(wrong_env(&self.name(), env.kind()));
        };
        let Some(os) = sim.outcomes() else {
            return Err(Error::unknown(
                "simulator for learner robust-mfq",
                "one that hides the common noise's outcomes",
                "a simulator that shows them (the known model's sampled view; robust MFQ needs \
                 the next state at every outcome)",
            ));
        };
        self.learn_with_result(os, budget, seed).map(|(l, _)| l)
    }
}

/// Robust MFQ's settings as data (its schema in the registry): the grid n, the ball (radius m,
/// order q, the ground metric row-major K × K, the λ rule), the step-size exponent w, the warm-up
/// sweeps and the Q-updates (the budget where a run asks the learner for one).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobustMfqSpec {
    /// The grid resolution n.
    pub grid: usize,
    /// The radius m ≥ 0 (0: the nominal sampled target).
    pub radius: f64,
    /// The order q ≥ 1.
    pub order: f64,
    /// The ground metric d(e, e') on the K outcomes, row-major (by default the command's, from
    /// the model's noise values; empty: none, allowed only at radius 0).
    pub metric: Vec<f64>,
    /// `exact`, `peer` or a comma-separated list of λ ≥ 0.
    pub lambda_grid: String,
    /// The step-size exponent w ∈ (½, 1].
    pub w: f64,
    /// Warm-up sweeps over every pair.
    pub coverage_passes: usize,
    /// Q-updates after the warm-up.
    pub updates: u64,
    /// The projection's rule in exact ties of the transition table: `nearest` (the crate's
    /// [`crate::simplex::SimplexGrid::project_rank`]) or `ties-high` (the lexicographically
    /// smaller point, the peer's choice on their SIS grid, proofs/robust.md R7). The learned
    /// table is a table on Š_n all the same; an evaluation that follows the peer projects the
    /// same way (`robust-profile --projection ties-high`).
    pub projection: String,
}

impl RobustMfqSpec {
    /// The defaults in a context: its grid and its ball (radius 0 without one), the peer's
    /// w = 0.7, no warm-up and their SIS budget of 10⁶ updates.
    pub fn defaults(ctx: &crate::learn::registry::LearnerContext) -> Self {
        let a = ctx.ambiguity.as_ref();
        RobustMfqSpec {
            grid: ctx.grid,
            radius: a.map_or(0.0, |a| a.radius),
            order: a.map_or(1.0, |a| a.order),
            metric: a.map_or_else(Vec::new, |a| a.metric.clone()),
            lambda_grid: a.map_or_else(|| "exact".into(), |a| a.lambda.spec()),
            w: 0.7,
            coverage_passes: 0,
            updates: 1_000_000,
            projection: "nearest".into(),
        }
    }

    /// The learner (settings checked).
    pub fn learner(&self) -> Result<RobustMfqLearner> {
        let lambda = LambdaRule::parse(&self.lambda_grid)?;
        let projection = crate::simplex::TieRule::parse(&self.projection)?;
        let ambiguity = if self.metric.is_empty() {
            if !(self.radius.is_finite() && self.radius >= 0.0) {
                return Err(Error::range("radius", self.radius, "a finite radius m ≥ 0"));
            }
            if !(self.order.is_finite() && self.order >= 1.0) {
                return Err(Error::range("order", self.order, "a finite order q ≥ 1"));
            }
            if self.radius > 0.0 {
                return Err(Error::range(
                    "metric (a setting of learner robust-mfq)",
                    "[]",
                    "a ground metric on the noise outcomes (row-major K × K) for a radius > 0: \
                     give the model's noise values by the command's --ground, or set metric",
                ));
            }
            None
        } else {
            let k = (self.metric.len() as f64).sqrt().round() as usize;
            let mut a = Ambiguity::from_metric(self.metric.clone(), k, self.radius, self.order)?;
            a.lambda = lambda;
            Some(a)
        };
        RobustMfqLearner::new(
            self.grid,
            RobustMfqSettings {
                ambiguity,
                w: self.w,
                coverage_passes: self.coverage_passes,
                updates: self.updates,
                projection,
            },
        )
    }
}

/// The registry entry `robust-mfq` (not run by default in bench-learners: it needs a model with
/// common noise and a ball to mean anything beyond nominal asynchronous Q-learning).
pub fn entries() -> Vec<crate::learn::registry::LearnerEntry> {
    use crate::learn::registry::LearnerEntry;
    vec![LearnerEntry::new(
        "robust-mfq",
        "robust MFQ (Laurière–Neufeld–Park Algorithm 1): asynchronous sweeps, one noise draw per \
         update, the Wasserstein-robust target",
        EnvKind::Finite,
        true,
        RobustMfqSpec::defaults,
        |s: RobustMfqSpec, _| Ok(Box::new(s.learner()?) as Box<dyn Learner>),
    )
    .not_in_suites()]
}
