//! Two floor baselines, the bottom rows of every learner table, that show the [`Learner`] trait is
//! generic:
//!
//! * [`RandomFeedback`]: a feedback drawn uniformly from Ã, independently for each cell of the grid
//!   Š_n (the policy plays the draw of the cell of Proj μ). No simulator calls.
//! * [`BestConstant`]: the best *constant* feedback, found from the simulator alone by successive
//!   halving (Karnin, Koren & Somekh 2013): ⌈log₂|Ã|⌉ rounds share the budget; in each round every
//!   surviving feedback is rolled out from the same uniform random starts with the same noise
//!   draws (common random numbers) for L steps, γ^L ≤ 10⁻², and the better half survives.

use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};
use serde_json::json;

use super::{
    budget_too_small, wrong_env, CurvePoint, Env, EnvKind, Learned, Learner, TrainingReport,
};
use crate::error::{Error, Result};
use crate::model::{ConstantPolicy, Feedback, Policy, Simulator};
use crate::simplex::{uniform_simplex, SimplexGrid};

/// A uniformly random feedback per cell of Š_n.
#[derive(Debug, Clone, Copy)]
pub struct RandomFeedback {
    /// The grid resolution n.
    pub n: usize,
}

/// The policy of [`RandomFeedback`].
pub struct RandomTablePolicy {
    grid: SimplexGrid,
    table: Vec<usize>,
}

impl Policy for RandomTablePolicy {
    fn feedback(&self, mu: &[f64]) -> Feedback {
        Feedback::Index(self.table[self.grid.project_rank(mu)])
    }
}

impl Learner for RandomFeedback {
    fn name(&self) -> String {
        "random".into()
    }
    fn env_kind(&self) -> EnvKind {
        EnvKind::Finite
    }
    fn learn(&self, env: Env<'_>, _budget: u64, seed: u64) -> Result<Learned> {
        let Env::Finite(sim) = env else {
            return Err(wrong_env(&self.name(), env.kind()));
        };
        let grid = SimplexGrid::new(self.n, sim.n_states())?;
        let mut rng = Pcg64::seed_from_u64(seed);
        let nj = sim.n_feedbacks();
        let table = (0..grid.size()).map(|_| rng.random_range(0..nj)).collect();
        Ok(Learned {
            policy: Box::new(RandomTablePolicy { grid, table }),
            q_table: None,
            report: TrainingReport {
                status: Default::default(),
                status_note: None,
                learner: self.name(),
                calls: 0,
                updates: 0,
                seconds: 0.0,
                curve_label: "none".into(),
                curve: vec![],
                details: json!({"grid": self.n}),
            },
        })
    }
}

/// The best constant feedback by successive halving.
#[derive(Debug, Clone, Copy, Default)]
pub struct BestConstant;

impl BestConstant {
    /// The rollout length L: the least L with γ^L ≤ 10⁻².
    fn horizon(gamma: f64) -> u64 {
        ((0.01f64).ln() / gamma.ln()).ceil().max(1.0) as u64
    }

    /// The rounds' arm counts: |Ã|, ⌈|Ã|/2⌉, … down to 2 (one round for a single feedback).
    fn rounds(nj: usize) -> Vec<usize> {
        let mut v = vec![nj];
        while *v.last().expect("non-empty") > 2 {
            let k = v.last().expect("non-empty").div_ceil(2);
            v.push(k);
        }
        v
    }
}

/// The discounted return of the constant feedback `j` from μ₀ over `steps` simulator calls.
fn one_return(sim: &dyn Simulator, j: usize, mu0: &[f64], steps: u64, rng: &mut Pcg64) -> f64 {
    crate::bellman::rollout(
        mu0,
        steps as usize,
        sim.gamma(),
        |_, mu, out| sim.sample_step(mu, j, rng, out),
        |_, _| {},
    )
}

impl Learner for BestConstant {
    fn name(&self) -> String {
        "best-constant".into()
    }
    fn env_kind(&self) -> EnvKind {
        EnvKind::Finite
    }
    fn min_budget(&self, env: Env<'_>) -> u64 {
        match env {
            Env::Finite(sim) => {
                let l = Self::horizon(sim.gamma());
                Self::rounds(sim.n_feedbacks())
                    .iter()
                    .map(|&k| k as u64 * l)
                    .sum()
            }
            Env::Continuous(_) | Env::Lq(_) => u64::MAX,
        }
    }
    fn learn(&self, env: Env<'_>, budget: u64, seed: u64) -> Result<Learned> {
        let Env::Finite(sim) = env else {
            return Err(wrong_env(&self.name(), env.kind()));
        };
        let min = self.min_budget(env);
        if budget < min {
            return Err(budget_too_small(
                budget,
                min,
                "one rollout of each feedback in each successive-halving round",
            ));
        }
        let start = Instant::now();
        let l = Self::horizon(sim.gamma());
        let rounds = Self::rounds(sim.n_feedbacks());
        let mut remaining = budget;
        let mut rng = Pcg64::seed_from_u64(seed);
        let mut arms: Vec<usize> = (0..sim.n_feedbacks()).collect();
        let mut calls = 0u64;
        let mut curve = Vec::new();
        let mut best = (0usize, f64::NEG_INFINITY);
        for r in 0..rounds.len() {
            // an equal share of what is left, keeping enough for one trial per arm later
            let cost = arms.len() as u64 * l;
            let min_future: u64 = rounds[r + 1..].iter().map(|&k| k as u64 * l).sum();
            let share = remaining / (rounds.len() - r) as u64;
            let trials = (share / cost).clamp(1, ((remaining - min_future) / cost).max(1));
            remaining -= trials * cost;
            let starts: Vec<(Vec<f64>, u64)> = (0..trials)
                .map(|_| (uniform_simplex(sim.n_states(), &mut rng), rng.random()))
                .collect();
            let mut scored: Vec<(usize, f64)> = arms
                .iter()
                .map(|&j| {
                    let mean = starts
                        .iter()
                        .map(|(mu, s)| one_return(sim, j, mu, l, &mut Pcg64::seed_from_u64(*s)))
                        .sum::<f64>()
                        / trials as f64;
                    (j, mean)
                })
                .collect();
            calls += trials * l * arms.len() as u64;
            // best first; equal means keep the lower index first
            scored.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
            best = scored[0];
            curve.push(CurvePoint {
                calls,
                value: best.1,
            });
            let keep = if r + 1 == rounds.len() {
                1
            } else {
                arms.len().div_ceil(2)
            };
            arms = scored.iter().take(keep).map(|&(j, _)| j).collect();
        }
        if !best.1.is_finite() {
            return Err(Error::range(
                "best-constant return",
                best.1,
                "finite (the simulator returned a non-finite reward)",
            ));
        }
        Ok(Learned {
            policy: Box::new(ConstantPolicy(best.0)),
            q_table: None,
            report: TrainingReport {
                status: Default::default(),
                status_note: None,
                learner: self.name(),
                calls,
                updates: rounds.len() as u64,
                seconds: start.elapsed().as_secs_f64(),
                curve_label: "estimated return of the round's best feedback".into(),
                curve,
                details: json!({"feedback": best.0, "rollout_length": l, "rounds": rounds.len()}),
            },
        })
    }
}

/// [`RandomFeedback`]'s settings: the grid.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomSpec {
    /// The grid resolution n.
    pub grid: usize,
}

/// The baselines' registry entries: `random` and `best-constant`.
pub fn entries() -> Vec<crate::learn::registry::LearnerEntry> {
    use crate::learn::registry::LearnerEntry;
    vec![
        LearnerEntry::new(
            "random",
            "a uniformly random feedback per cell of Š_n (a floor)",
            EnvKind::Finite,
            false,
            |ctx| RandomSpec { grid: ctx.grid },
            |s: RandomSpec, _| {
                if s.grid == 0 {
                    return Err(Error::range("grid", 0, "n ≥ 1"));
                }
                Ok(Box::new(RandomFeedback { n: s.grid }) as Box<dyn Learner>)
            },
        ),
        LearnerEntry::new(
            "best-constant",
            "the best constant feedback by successive halving on the simulator (a floor)",
            EnvKind::Finite,
            false,
            |_| serde_json::Map::new(),
            |_: serde_json::Map<String, serde_json::Value>, _| {
                Ok(Box::new(BestConstant) as Box<dyn Learner>)
            },
        ),
    ]
}
