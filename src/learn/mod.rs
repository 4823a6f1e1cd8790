//! Model-free learners behind one trait: each reaches a model only through a simulator
//! ([`crate::model::Simulator`] or [`crate::model::ContinuousSimulator`]), spends a budget of
//! simulator calls, and returns a [`Learned`]: a [`Policy`] every evaluator can roll out, its
//! Q-table on its grid when it has one (for the theorem checks of [`crate::theory`]), and its own
//! [`TrainingReport`]. How well it learned is measured elsewhere, by [`crate::eval`], against the
//! certified reference.
//!
//! * [`mfq`]: MFQ (paper §3, Algorithm 1), projected or interpolated target.
//! * [`ddpg`]: DDPG for mean-field control (Algorithm 2) on a continuous-action simulator, with
//!   [`nn`] its network core (the checkpointed training runs of `mfrl ddpg` are
//!   [`crate::app::ddpg`]).
//! * [`robust_mfq`]: robust MFQ (Laurière, Neufeld and Park's Algorithm 1) for the robust
//!   projected problem of [`crate::exact::robust`], through an [`crate::model::OutcomeSimulator`].
//! * [`baselines`]: two floor baselines, the uniformly random feedback and the best constant
//!   feedback found by successive halving.
//! * [`lq`]: policy gradient on the linear-quadratic problem ([`crate::lq`]): exact and natural
//!   gradient descent through the first-order oracle, the model-free zeroth-order estimator
//!   through sampled costs ([`crate::lq::env::LqEnv`]).
//!
//! **Adding an algorithm** is one implementation of [`Learner`] (see `examples/new_learner.rs`).

pub mod baselines;
pub mod ddpg;
pub mod kernels;
pub mod lq;
pub mod mfq;
pub mod nn;
pub mod registry;
pub mod robust_mfq;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::model::{ContinuousSimulator, Policy, Simulator};
use crate::simplex::SimplexGrid;

/// The simulator a learner is handed: finite feedbacks, or continuous actions.
#[derive(Clone, Copy)]
pub enum Env<'a> {
    /// A finite-feedback simulator (ã ∈ Ã by index).
    Finite(&'a dyn Simulator),
    /// A continuous-action simulator (a vector in a box).
    Continuous(&'a dyn ContinuousSimulator),
    /// A linear-quadratic problem's oracles (exact cost and gradient of a linear feedback, sampled
    /// costs), for policy-gradient learners on (K, L).
    Lq(&'a dyn crate::lq::env::LqEnv),
}

/// Which kind of simulator a learner needs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EnvKind {
    /// [`Env::Finite`].
    Finite,
    /// [`Env::Continuous`].
    Continuous,
    /// [`Env::Lq`].
    Lq,
}

impl Env<'_> {
    /// Its kind.
    pub fn kind(&self) -> EnvKind {
        match self {
            Env::Finite(_) => EnvKind::Finite,
            Env::Continuous(_) => EnvKind::Continuous,
            Env::Lq(_) => EnvKind::Lq,
        }
    }
}

/// A learned Q-table on the learner's grid: `values[i·|Ã| + j]` = Q̌_N(μ̌_i, ã_j).
#[derive(Debug, Clone)]
pub struct QTable {
    /// The grid Š_n of the table.
    pub grid: SimplexGrid,
    /// |Ã|.
    pub n_feedbacks: usize,
    /// Row-major |Š| × |Ã|.
    pub values: Vec<f64>,
}

/// One point of a learning curve: simulator calls so far and whatever the learner tracks there.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CurvePoint {
    /// Simulator calls so far.
    pub calls: u64,
    /// The tracked quantity (named by [`TrainingReport::curve_label`]).
    #[serde(deserialize_with = "crate::eval::f64_or_nan")]
    pub value: f64,
}

/// How a training run ended: an outcome, never an error.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TrainingStatus {
    /// It spent its budget (or stopped by its own rule).
    #[default]
    Completed,
    /// It diverged (a NaN or exploding quantity, said in `status_note`): its policy is not
    /// evaluated.
    Diverged,
}

impl TrainingStatus {
    /// Whether it diverged.
    pub fn diverged(&self) -> bool {
        *self == TrainingStatus::Diverged
    }
}

/// What a learner says about its own training (not a measure of quality: see [`crate::eval`]).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TrainingReport {
    /// How it ended: `completed`, or `diverged` (then `status_note` says where and what).
    #[serde(default)]
    pub status: TrainingStatus,
    /// Where and what diverged (e.g. "episode 12: critic loss = NaN"); null otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub status_note: Option<String>,
    /// The learner's name.
    pub learner: String,
    /// Simulator calls spent (≤ the budget).
    pub calls: u64,
    /// Parameter updates (Q-updates, gradient steps).
    pub updates: u64,
    /// Wall-clock seconds of training.
    pub seconds: f64,
    /// What the curve tracks (e.g. "mean |ΔQ| per episode", "episode return").
    pub curve_label: String,
    /// The learning curve.
    pub curve: Vec<CurvePoint>,
    /// Learner-specific details (episodes, covering time, …).
    pub details: serde_json::Value,
}

/// What a learner returns.
pub struct Learned {
    /// The learned policy.
    pub policy: Box<dyn Policy>,
    /// Its Q-table on its grid, for tabular learners.
    pub q_table: Option<QTable>,
    /// Its training report.
    pub report: TrainingReport,
}

/// A model-free learner: validated settings inside, a simulator and a budget of calls in, a
/// [`Learned`] out.
pub trait Learner: Sync {
    /// The name used in reports and on the command line.
    fn name(&self) -> String;
    /// The simulator it needs.
    fn env_kind(&self) -> EnvKind;
    /// The smallest budget it can use on `env` (e.g. one exploring-starts episode), if any.
    fn min_budget(&self, _env: Env<'_>) -> u64 {
        0
    }
    /// The budget its own settings ask for on `env` (MFQ: N_epi·|Š|·|Ã|), used where a run gives
    /// none (`mfrl check`, the sweep); `None` when it has no such setting.
    fn budget(&self, _env: Env<'_>) -> Option<u64> {
        None
    }
    /// Learns through `env` with at most `budget` simulator calls; `seed` drives all its
    /// randomness (same seed, same bits).
    fn learn(&self, env: Env<'_>, budget: u64, seed: u64) -> Result<Learned>;
}

/// The error for a learner handed the wrong kind of simulator (a learner of one of the two
/// simulator kinds: it is told the other; [`wrong_env_for`] names the kind wanted).
pub fn wrong_env(learner: &str, got: EnvKind) -> Error {
    Error::unknown(
        "simulator kind",
        &format!("{got:?} for learner {learner}"),
        match got {
            EnvKind::Finite => "a continuous-action simulator",
            EnvKind::Continuous => "a finite-feedback simulator",
            EnvKind::Lq => "a finite-feedback or continuous-action simulator",
        },
    )
}

/// The error for a learner that needs `wanted` handed `got`.
pub fn wrong_env_for(learner: &str, got: EnvKind, wanted: EnvKind) -> Error {
    Error::unknown(
        "simulator kind",
        &format!("{got:?} for learner {learner}"),
        wanted.describe(),
    )
}

impl EnvKind {
    /// What it applies to, in words.
    pub fn describe(&self) -> &'static str {
        match self {
            EnvKind::Finite => "finite models (a finite-feedback simulator)",
            EnvKind::Continuous => {
                "relaxed finite models, the swarm and the LQ mean-field flow (a continuous-action simulator)"
            }
            EnvKind::Lq => "linear-quadratic models (exact and sampled costs of a linear feedback)",
        }
    }
}

/// The error for a budget below what a learner needs.
pub fn budget_too_small(budget: u64, min: u64, why: &str) -> Error {
    Error::range("budget", budget, format!("≥ {min} simulator calls ({why})"))
}
