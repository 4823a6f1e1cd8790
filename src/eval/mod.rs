//! The evaluation harness: the single place where a learner is judged, with one definition of
//! each figure. Evaluation uses the known model and the certified reference, never anything the
//! learner reports about itself.
//!
//! For a finite model (paper §2, eq. (4)–(9)):
//! * `q_error` = sup over Š × Ã of |Q̌_N − Q̌|, on the learner's own grid, where it has a table;
//!   Q̌ is the exact projected Q of eq. (10) (policy iteration); on a robust problem
//!   ([`Harness::with_robust`]) Q̌ is the exact robust Q̌ of the ball's λ rule (robust value
//!   iteration, [`crate::exact::robust`]), and [`RobustScore`] adds the distance to the nominal
//!   Q̌ and the exact cost of the table's greedy policy on its grid under the nominal and the
//!   drifted laws (1 − p)·p̂ + p·δ_worst (the protocol of Laurière, Neufeld and Park);
//! * `policy_gap_abs` = V*(μ₀) − V^π(μ₀), with V^π the value of the learned policy on the *true*
//!   (unprojected) dynamics and V* the certified reference ([`crate::exact::reference`]);
//!   `policy_gap_rel` = that divided by |V*(μ₀)|. Both are reported at the model's standard starts
//!   and averaged over a seeded uniform sample of the simplex; the rows' figures are the sample
//!   averages. The reference's own bound is reported beside each gap (`reference_bound`): a gap
//!   below it is not distinguishable from 0.
//!
//! For the swarm oracle (paper §4, Example 2): the long-run average reward of the learned control
//! against J_h of the ergodic solver (`policy_gap_abs` = J_h − average, `policy_gap_rel` divided
//! by J_h) and the L¹ distance of the late distribution to m_h ([`swarm`]).
//!
//! For a linear-quadratic problem ([`lq`]): the policy's cost C^π against the Riccati optimum C*
//! (`policy_gap_abs` = C^π − C*, i.e. V* − V^π with V = −C; `policy_gap_rel` = C^π/C* − 1), exact
//! for a linear policy and estimated on the exact flow otherwise, with `k_error` = ‖K̂ − K*‖_F and
//! `l_error` = ‖L̂ − L*‖_F of the policy's (fitted) linear feedback.
//!
//! Over seeds: the mean and a 95% Student-t interval ([`stats`]).

pub mod lq;
pub mod rollout;
pub mod swarm;

/// Reads a JSON number, or null (what serde_json writes for NaN and ±∞) as NaN.
pub fn f64_or_nan<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// [`f64_or_nan`] for each entry of a vector (serde_json writes a NaN entry as null).
pub fn vec_f64_or_nan<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> std::result::Result<Vec<f64>, D::Error> {
    Ok(Vec::<Option<f64>>::deserialize(d)?
        .into_iter()
        .map(|x| x.unwrap_or(f64::NAN))
        .collect())
}

/// [`f64_or_nan`] for each entry of a vector of vectors.
pub fn vecvec_f64_or_nan<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> std::result::Result<Vec<Vec<f64>>, D::Error> {
    Ok(Vec::<Vec<Option<f64>>>::deserialize(d)?
        .into_iter()
        .map(|r| r.into_iter().map(|x| x.unwrap_or(f64::NAN)).collect())
        .collect())
}

use std::sync::Mutex;
use std::time::Instant;

use rand::SeedableRng;
use rand_pcg::Pcg64;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::bellman::rollout;
use crate::error::{Error, Result};
use crate::exact::reference::{mean_and_se, truncation_horizon, Reference, ReferenceSettings};
use crate::exact::{pi, ProjectedMdp, Status};
use crate::learn::{Env, EnvKind, Learned, Learner, TrainingReport};
use crate::metrics::sup_distance;
use crate::model::swarm::{Swarm, SwarmSim};
use crate::model::{sample_outcome, Feedback, MeanFieldModel, Policy, Relaxed, Sampled};
use crate::simplex::{uniform_simplex, SimplexGrid};
use crate::stats::{summarise, Summary};

/// How policies are evaluated.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EvalSettings {
    /// The certified reference's settings.
    pub reference: ReferenceSettings,
    /// Uniform μ₀ in the policy-gap sample (seeded).
    pub gap_sample: usize,
    /// Monte-Carlo paths of V^π with common noise, per μ₀ (continuations of the exact part of the
    /// noise tree, [`policy_value`]).
    pub mc_paths: usize,
    /// The largest number of leaves of the noise tree taken exactly per μ₀ ([`NoiseEval`]).
    pub exact_leaves: usize,
    /// Seed of the sample and of the Monte-Carlo paths (`--eval-seed`): the paths of learner seed s
    /// at the k-th μ₀ come from (seed, s, k), a different stream for each learner seed.
    pub seed: u64,
    /// The truncation of V^π's rollouts: γ^H·C_f/(1−γ) below this.
    pub truncation: f64,
    /// The swarm's evaluation horizon in units of time.
    pub swarm_eval_time: f64,
}

impl Default for EvalSettings {
    fn default() -> Self {
        EvalSettings {
            reference: ReferenceSettings::default(),
            gap_sample: 20,
            mc_paths: 128,
            exact_leaves: 64,
            seed: 0,
            truncation: 1e-12,
            swarm_eval_time: 5.0,
        }
    }
}

impl EvalSettings {
    /// Checks the settings.
    pub fn check(&self) -> Result<()> {
        self.reference.check()?;
        if self.mc_paths < 2 {
            return Err(Error::range("eval.mc_paths", self.mc_paths, "≥ 2"));
        }
        if self.exact_leaves == 0 || self.exact_leaves > 1 << 20 {
            return Err(Error::range(
                "eval.exact_leaves",
                self.exact_leaves,
                "1 ..= 1048576",
            ));
        }
        if !(self.truncation > 0.0 && self.truncation < 1.0) {
            return Err(Error::range("eval.truncation", self.truncation, "(0, 1)"));
        }
        crate::error::check_positive("eval.swarm_eval_time", self.swarm_eval_time)?;
        Ok(())
    }
}

/// One step of a finite model under a feedback: index feedbacks through the model, vector
/// feedbacks through its relaxed view (an error if it has none). Returns the reward.
pub fn apply_feedback<M: MeanFieldModel + ?Sized>(
    model: &M,
    mu: &[f64],
    fb: &Feedback,
    e: usize,
    out: &mut [f64],
) -> Result<f64> {
    match fb {
        Feedback::Index(j) => {
            if *j >= model.n_feedbacks() {
                return Err(Error::range(
                    "policy feedback",
                    j,
                    format!("0..{}", model.n_feedbacks()),
                ));
            }
            model.step(mu, *j, e, out);
            Ok(model.reward(mu, *j))
        }
        Feedback::Vector(a) => {
            let rel = model.relaxed().ok_or_else(|| {
                Error::unknown(
                    "policy feedback",
                    "a relaxed (vector) feedback",
                    "feedback indices: this model has no relaxed view",
                )
            })?;
            if a.len() != model.n_states() {
                return Err(Error::range(
                    "policy feedback length",
                    a.len(),
                    format!("{} (one intensity per state)", model.n_states()),
                ));
            }
            let ac: Vec<f64> = a.iter().map(|x| x.clamp(0.0, 1.0)).collect();
            rel.step_relaxed(mu, &ac, e, out);
            Ok(rel.reward_relaxed(mu, &ac))
        }
    }
}

/// How V^π is estimated under common noise: the first levels of the noise tree exactly, the rest
/// by Monte Carlo (see [`policy_value`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct NoiseEval {
    /// Monte-Carlo continuation paths in all (spread over the exact tree's leaves in proportion to
    /// their probabilities, at least two per leaf so that each leaf's variance is measured).
    pub paths: usize,
    /// The largest number of leaves of the exact part of the tree: its depth k is the largest with
    /// |E|^k ≤ this (and the whole truncated tree is taken exactly when |E|^H fits).
    pub exact_leaves: usize,
    /// The seed of the continuation paths (leaf l, path q from (seed, l, q)); in a
    /// [`PolicyGap`]'s `noise`, the evaluation's seed, from which the k-th μ₀ of learner seed s
    /// takes the stream (seed, s, k).
    pub seed: u64,
}

/// V^π(μ₀) with its standard error and how it was computed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ValueEstimate {
    /// The estimate of V^π(μ₀) (exact when `exact`).
    pub value: f64,
    /// Its Monte-Carlo standard error (0 when exact).
    pub std_error: f64,
    /// Levels of the noise tree taken exactly.
    pub exact_levels: usize,
    /// Leaves of the exact part (|E|^k, fewer where an outcome has probability 0).
    pub leaves: usize,
    /// Monte-Carlo continuation paths (0 when exact).
    pub paths: usize,
    /// Whether the whole truncated tree was taken exactly (no Monte-Carlo error).
    pub exact: bool,
}

/// V^π(μ₀) of `policy` on the true dynamics, truncated at `horizon` steps (the truncation's own
/// error is the caller's: γ^H·C_f/(1−γ)). Without common noise the rollout is exact. With it, the
/// expectation over the first k levels of the noise tree is taken exactly (every branch, weighted
/// by its probability), with k the largest such that |E|^k ≤ `noise.exact_leaves` — the whole tree
/// when |E|^H fits — and leaf l is continued by r_l = max(2, ⌈paths·p_l⌉) seeded Monte-Carlo paths
/// (proportional allocation, at least two to measure each leaf's variance): a stratified estimator,
/// V = Σ_l p_l (R_l + γ^k·mean_l), whose variance Σ_l p_l² γ^{2k} s_l²/r_l is estimated leaf by
/// leaf; with proportional allocation it is never above that of plain Monte Carlo with the same
/// number of paths. The same bits for any number of threads.
pub fn policy_value<M: MeanFieldModel + ?Sized>(
    model: &M,
    policy: &dyn Policy,
    mu0: &[f64],
    horizon: usize,
    noise: &NoiseEval,
) -> Result<ValueEstimate> {
    let probs = model.noise_probs();
    let g = model.gamma();
    let d = mu0.len();
    let outcomes: Vec<usize> = (0..probs.len()).filter(|&e| probs[e] > 0.0).collect();
    // the exact part of the tree, level by level: (μ, probability, discounted reward so far)
    let mut level: Vec<(Vec<f64>, f64, f64)> = vec![(mu0.to_vec(), 1.0, 0.0)];
    let mut depth = 0;
    let mut disc = 1.0;
    while depth < horizon {
        let grown = level.len().saturating_mul(outcomes.len());
        let whole = outcomes.len() == 1 || grown <= noise.exact_leaves.max(1);
        if !whole {
            break;
        }
        let mut next = Vec::with_capacity(grown);
        for (mu, p, acc) in &level {
            let fb = policy.feedback(mu);
            for &e in &outcomes {
                let mut out = vec![0.0; d];
                let r = apply_feedback(model, mu, &fb, e, &mut out)?;
                next.push((out, p * probs[e], acc + disc * r));
            }
        }
        level = next;
        disc *= g;
        depth += 1;
    }
    let leaves = level.len();
    if depth == horizon {
        let value = level.iter().map(|(_, p, acc)| p * acc).sum();
        return Ok(ValueEstimate {
            value,
            std_error: 0.0,
            exact_levels: depth,
            leaves,
            paths: 0,
            exact: true,
        });
    }
    let reps = |p: f64| ((noise.paths as f64 * p).ceil() as usize).max(2);
    let rest = horizon - depth;
    let tails: Vec<(f64, f64)> = level
        .par_iter()
        .enumerate()
        .map(|(l, (mu, p, _))| -> Result<(f64, f64)> {
            let vals: Vec<f64> = (0..reps(*p) as u64)
                .map(|q| {
                    let mut rng =
                        Pcg64::seed_from_u64(crate::model::stream_seed(&[noise.seed, l as u64, q]));
                    let mut err = None;
                    let v = rollout(
                        mu,
                        rest,
                        g,
                        |_, mu, out| {
                            if err.is_some() {
                                out.copy_from_slice(mu);
                                return 0.0;
                            }
                            let e = sample_outcome(probs, &mut rng);
                            match apply_feedback(model, mu, &policy.feedback(mu), e, out) {
                                Ok(r) => r,
                                Err(x) => {
                                    err = Some(x);
                                    out.copy_from_slice(mu);
                                    0.0
                                }
                            }
                        },
                        |_, _| {},
                    );
                    err.map_or(Ok(v), Err)
                })
                .collect::<Result<_>>()?;
            let (m, se) = mean_and_se(&vals);
            Ok((m, se))
        })
        .collect::<Result<_>>()?;
    let mut value = 0.0;
    let mut var = 0.0;
    for ((_, p, acc), (m, se)) in level.iter().zip(&tails) {
        value += p * (acc + disc * m);
        var += (p * disc * se).powi(2);
    }
    Ok(ValueEstimate {
        value,
        std_error: var.sqrt(),
        exact_levels: depth,
        leaves,
        paths: level.iter().map(|(_, p, _)| reps(*p)).sum(),
        exact: false,
    })
}

/// The flow μ_0, …, μ_T of `policy` on the true dynamics with noise outcome 0 at every step (the
/// model without common noise), with the feedback used at each step.
pub fn policy_flow<M: MeanFieldModel + ?Sized>(
    model: &M,
    policy: &dyn Policy,
    mu0: &[f64],
    steps: usize,
) -> Result<(Vec<Vec<f64>>, Vec<Feedback>, f64)> {
    let mut flow = Vec::with_capacity(steps + 1);
    let mut fbs = Vec::with_capacity(steps);
    let mut err = None;
    let v = rollout(
        mu0,
        steps,
        model.gamma(),
        |_, mu, out| {
            let fb = policy.feedback(mu);
            let r = match apply_feedback(model, mu, &fb, 0, out) {
                Ok(r) => r,
                Err(x) => {
                    err.get_or_insert(x);
                    out.copy_from_slice(mu);
                    0.0
                }
            };
            fbs.push(fb);
            r
        },
        |_, mu| flow.push(mu.to_vec()),
    );
    match err {
        Some(e) => Err(e),
        None => Ok((flow, fbs, v)),
    }
}

/// One start of the policy gap.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct GapLine {
    /// μ₀.
    pub init: Vec<f64>,
    /// V^π(μ₀) of the learned policy on the true (unprojected) dynamics.
    #[serde(deserialize_with = "f64_or_nan")]
    pub value: f64,
    /// The reference V*(μ₀).
    #[serde(deserialize_with = "f64_or_nan")]
    pub reference: f64,
    /// V*(μ₀) − V^π(μ₀), absolute (≥ 0 up to the reference's bound and the Monte-Carlo error).
    #[serde(deserialize_with = "f64_or_nan")]
    pub gap: f64,
    /// gap / |V*(μ₀)| (NaN where |V*(μ₀)| < 1e-12).
    #[serde(deserialize_with = "f64_or_nan")]
    pub gap_rel: f64,
    /// The Monte-Carlo standard error of V^π, hence of the gap (0 when V^π is exact).
    #[serde(deserialize_with = "f64_or_nan")]
    pub std_error: f64,
    /// Whether V^π is exact (no common noise, or the whole truncated noise tree).
    #[serde(default)]
    pub exact: bool,
}

/// The policy gap of one policy (the harness's one definition).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PolicyGap {
    /// At the model's standard starts.
    pub points: Vec<GapLine>,
    /// The mean absolute gap over `sample_size` uniform μ₀ (seeded).
    #[serde(deserialize_with = "f64_or_nan")]
    pub mean_sample_gap: f64,
    /// The Monte-Carlo standard error of `mean_sample_gap`: √(Σ SE_k²)/K over the K sample points,
    /// whose paths are independent streams (0 when every V^π is exact).
    #[serde(default, deserialize_with = "f64_or_nan")]
    pub mean_sample_gap_std_error: f64,
    /// The largest absolute gap over the sample.
    #[serde(deserialize_with = "f64_or_nan")]
    pub max_sample_gap: f64,
    /// The mean relative gap over the sample.
    #[serde(deserialize_with = "f64_or_nan")]
    pub mean_sample_gap_rel: f64,
    /// Its Monte-Carlo standard error.
    #[serde(default, deserialize_with = "f64_or_nan")]
    pub mean_sample_gap_rel_std_error: f64,
    /// The sample size.
    pub sample_size: usize,
    /// The reference's bound on V* (a gap below it is not distinguishable from 0).
    #[serde(deserialize_with = "f64_or_nan")]
    pub reference_bound: f64,
    /// The largest Monte-Carlo standard error of V^π over the points (0 without common noise).
    #[serde(deserialize_with = "f64_or_nan")]
    pub max_std_error: f64,
    /// How V^π was estimated: paths per μ₀, exact leaves, and the stream's seed.
    #[serde(default)]
    pub noise: Option<NoiseEval>,
    /// The verdict on the mean sample gap ([`gap_verdict`]).
    #[serde(default)]
    pub verdict: Option<GapVerdict>,
}

fn rel_gap(gap: f64, reference: f64) -> f64 {
    if reference.abs() < 1e-12 {
        f64::NAN
    } else {
        gap / reference.abs()
    }
}

/// What a policy gap says, given the reference's bound b and the gap's standard error SE.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GapVerdict {
    /// gap > b + 2·SE: the policy is measurably worse than the optimum.
    Positive,
    /// |gap| ≤ b + 2·SE with SE ≤ b: the gap cannot be told from 0 at the reference's resolution.
    IndistinguishableFromZero,
    /// |gap| ≤ b + 2·SE but SE > b, or −(b + 3·SE) ≤ gap < −(b + 2·SE): the Monte-Carlo error is too
    /// large to decide.
    NotDecided,
    /// gap < −(b + 3·SE): the policy "beats" the certified optimum, which is a defect of the
    /// reference (or of its bound), never a finding about the policy.
    ReferenceDefect,
}

impl GapVerdict {
    /// The verdict in words, for reports.
    pub fn words(&self) -> &'static str {
        match self {
            GapVerdict::Positive => "positive",
            GapVerdict::IndistinguishableFromZero => "indistinguishable from 0",
            GapVerdict::NotDecided => "not decided (Monte-Carlo error above the reference's bound)",
            GapVerdict::ReferenceDefect => "below the optimum: a defect of the reference",
        }
    }
}

/// The one rule for a gap against the reference's bound `bound` with standard error `se` (the
/// Monte-Carlo error and, over seeds, their spread): see [`GapVerdict`].
pub fn gap_verdict(gap: f64, bound: f64, se: f64) -> Option<GapVerdict> {
    if !(gap.is_finite() && bound.is_finite() && se.is_finite()) {
        return None;
    }
    Some(if gap > bound + 2.0 * se {
        GapVerdict::Positive
    } else if gap < -(bound + 3.0 * se) {
        GapVerdict::ReferenceDefect
    } else if gap >= -(bound + 2.0 * se) && se <= bound {
        GapVerdict::IndistinguishableFromZero
    } else {
        GapVerdict::NotDecided
    })
}

/// The Monte-Carlo stream of learner seed `seed` at the `k`-th μ₀ of an evaluation.
fn eval_stream(settings: &EvalSettings, seed: u64, k: u64) -> u64 {
    crate::model::stream_seed(&[settings.seed, seed, k])
}

/// The policy gap of `policy` against `reference` at `starts` and over `sample_size` uniform μ₀
/// drawn from `settings.seed`, V^π estimated by [`policy_value`] with the Monte-Carlo stream of
/// learner seed `stream` (one independent stream per μ₀).
pub fn policy_gap<M: MeanFieldModel + ?Sized>(
    reference: &Reference<'_, M>,
    policy: &dyn Policy,
    starts: &[Vec<f64>],
    settings: &EvalSettings,
    stream: u64,
) -> Result<PolicyGap> {
    let model = reference.model();
    let h = truncation_horizon(model.gamma(), model.reward_bound(), settings.truncation);
    let line = |k: u64, mu: &Vec<f64>| -> Result<GapLine> {
        let noise = NoiseEval {
            paths: settings.mc_paths,
            exact_leaves: settings.exact_leaves,
            seed: eval_stream(settings, stream, k),
        };
        let v = policy_value(model, policy, mu, h, &noise)?;
        let (rv, _) = reference.value(mu);
        Ok(GapLine {
            init: mu.clone(),
            value: v.value,
            reference: rv,
            gap: rv - v.value,
            gap_rel: rel_gap(rv - v.value, rv),
            std_error: v.std_error,
            exact: v.exact,
        })
    };
    let points: Vec<GapLine> = starts
        .par_iter()
        .enumerate()
        .map(|(k, mu)| line(k as u64, mu))
        .collect::<Result<_>>()?;
    let mut rng = Pcg64::seed_from_u64(settings.seed ^ 0x6a9);
    let d = model.n_states();
    let sample: Vec<Vec<f64>> = (0..settings.gap_sample)
        .map(|_| uniform_simplex(d, &mut rng))
        .collect();
    let bar = crate::progress::bar(sample.len() as u64, "policy gap: V^π on the sample");
    let offset = starts.len() as u64;
    let lines: Vec<GapLine> = sample
        .par_iter()
        .enumerate()
        .map(|(k, mu)| {
            crate::progress::check_cancelled()?;
            let l = line(offset + k as u64, mu);
            bar.inc(1);
            l
        })
        .collect::<Result<_>>()?;
    bar.finish_and_clear();
    let n = lines.len().max(1) as f64;
    let rels: Vec<&GapLine> = lines.iter().filter(|l| !l.gap_rel.is_nan()).collect();
    let nr = rels.len().max(1) as f64;
    let mean_sample_gap = lines.iter().map(|l| l.gap).sum::<f64>() / n;
    let mean_sample_gap_std_error = lines
        .iter()
        .map(|l| l.std_error.powi(2))
        .sum::<f64>()
        .sqrt()
        / n;
    let reference_bound = reference.certificate.bound;
    Ok(PolicyGap {
        mean_sample_gap,
        mean_sample_gap_std_error,
        max_sample_gap: lines.iter().map(|l| l.gap).fold(0.0, f64::max),
        mean_sample_gap_rel: rels.iter().map(|l| l.gap_rel).sum::<f64>() / nr,
        mean_sample_gap_rel_std_error: rels
            .iter()
            .map(|l| (l.std_error / l.reference.abs()).powi(2))
            .sum::<f64>()
            .sqrt()
            / nr,
        sample_size: lines.len(),
        reference_bound,
        max_std_error: points
            .iter()
            .chain(&lines)
            .map(|l| l.std_error)
            .fold(0.0, f64::max),
        noise: (model.noise_probs().len() > 1).then_some(NoiseEval {
            paths: settings.mc_paths,
            exact_leaves: settings.exact_leaves,
            seed: settings.seed,
        }),
        verdict: gap_verdict(mean_sample_gap, reference_bound, mean_sample_gap_std_error),
        points,
    })
}

/// A problem the harness can score learners on.
pub enum Problem<'a> {
    /// A finite-state model (its simulator, and its relaxed simulator when it has one).
    Finite {
        /// The name in reports.
        name: String,
        /// The known model (for evaluation only).
        model: &'a (dyn MeanFieldModel + 'a),
    },
    /// The swarm oracle (continuous learners only).
    Swarm {
        /// The name in reports.
        name: String,
        /// The oracle.
        oracle: Swarm,
    },
    /// A linear-quadratic model: LQ learners through its oracles ([`crate::lq::env::LqOracle`]),
    /// continuous learners through its mean-field flow ([`crate::lq::env::LqFlowSim`]).
    Lq {
        /// The name in reports.
        name: String,
        /// The model (for evaluation; learners see only its oracles or its flow).
        model: &'a crate::lq::LqModel,
        /// The flow view's action box and the evaluation's paths.
        flow: crate::lq::env::LqFlowSettings,
    },
}

impl Problem<'_> {
    /// Its name.
    pub fn name(&self) -> &str {
        match self {
            Problem::Finite { name, .. }
            | Problem::Swarm { name, .. }
            | Problem::Lq { name, .. } => name,
        }
    }
}

/// The measurement of one learner on one problem with one seed.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SeedResult {
    /// The problem.
    pub model: String,
    /// The learner.
    pub learner: String,
    /// The budget of simulator calls it was given.
    pub budget: u64,
    /// The seed.
    pub seed: u64,
    /// Trained on N agents (the N-agent system or the swarm's N particles) instead of the mean
    /// field; scored on the mean field either way.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub agents: Option<u64>,
    /// Simulator calls spent.
    pub calls: u64,
    /// Training seconds (the learner's own clock).
    pub seconds: f64,
    /// Seconds of evaluation.
    pub eval_seconds: f64,
    /// sup |Q̌_N − Q̌| on the learner's grid (None without a table).
    pub q_error: Option<f64>,
    /// The absolute gap (sample mean for finite models; J_h − average reward for the swarm;
    /// C^π − C* for an LQ model). Null (read as NaN) when not finite.
    #[serde(deserialize_with = "f64_or_nan")]
    pub policy_gap_abs: f64,
    /// The relative gap (LQ: C^π/C* − 1).
    #[serde(deserialize_with = "f64_or_nan")]
    pub policy_gap_rel: f64,
    /// The Monte-Carlo standard error of `policy_gap_abs` (0 when V^π is exact: no common noise,
    /// the whole noise tree, or the swarm's deterministic oracle).
    #[serde(default, deserialize_with = "f64_or_nan")]
    pub policy_gap_std_error: f64,
    /// The Monte-Carlo standard error of `policy_gap_rel`.
    #[serde(default, deserialize_with = "f64_or_nan")]
    pub policy_gap_rel_std_error: f64,
    /// The evaluation's seed (`--eval-seed`); this seed's paths are the stream (eval_seed, seed).
    #[serde(default)]
    pub eval_seed: u64,
    /// The hash of the settings of the journal that holds the row ([`crate::journal`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub settings_hash: Option<String>,
    /// The reference's own bound (finite: the certificate's bound on V*; swarm: the ergodic
    /// solver's duality gap; LQ: the two routes to C*, [`crate::lq::env::LqReference`]).
    #[serde(deserialize_with = "f64_or_nan")]
    pub reference_bound: f64,
    /// LQ models: ‖K̂ − K*‖_F of the policy's (fitted) linear feedback; null elsewhere.
    #[serde(default)]
    pub k_error: Option<f64>,
    /// LQ models: ‖L̂ − L*‖_F; null elsewhere.
    #[serde(default)]
    pub l_error: Option<f64>,
    /// LQ models: the whole score ([`lq::LqScore`]); null elsewhere.
    #[serde(default)]
    pub lq: Option<lq::LqScore>,
    /// Finite models: the gap at the standard starts and over the sample.
    pub policy_gap: Option<PolicyGap>,
    /// The swarm: the evaluation of the learned control.
    pub swarm: Option<swarm::SwarmEvaluation>,
    /// The learner's own report.
    pub training: TrainingReport,
    /// How training ended (`diverged`: nothing is evaluated, the gaps are null).
    #[serde(default)]
    pub status: crate::learn::TrainingStatus,
    /// The status of the exact solver behind `q_error` (policy iteration on the learner's grid;
    /// `q_error` is certified only when `converged`); null without a table.
    #[serde(default)]
    pub q_reference_status: Option<Status>,
    /// On a robust problem: the robust figures of a table ([`RobustScore`]); null otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robust: Option<RobustScore>,
}

/// A robust problem for the harness: the ball whose exact robust Q̌ `q_error` is measured
/// against, the outcome the drifted laws move towards and the drifts.
#[derive(Debug, Clone)]
pub struct RobustScoring {
    /// The ball (its λ rule gives the robust Q̌ that tables are compared with).
    pub ambiguity: crate::exact::robust::Ambiguity,
    /// The index of the outcome of δ_worst.
    pub worst: usize,
    /// The drifts p ∈ [0, 1] of the laws (1 − p)·p̂ + p·δ_worst (0: the nominal law).
    pub drifts: Vec<f64>,
}

/// The value of a policy under one drifted law.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct DriftValue {
    /// p.
    pub drift: f64,
    /// The mean over the grid points of the policy's reward-to-go on the projected chain under
    /// (1 − p)·p̂ + p·δ_worst (exact: one sparse LU solve; the cost is its negative).
    pub mean_value: f64,
}

/// A table's figures on a robust problem.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RobustScore {
    /// The ball's radius m.
    pub radius: f64,
    /// Its order q.
    pub order: f64,
    /// Its λ rule (`exact`, `peer` or the list).
    pub lambda_grid: String,
    /// sup |Q̌_N − Q̌_robust| on the learner's grid (= the row's `q_error`).
    pub q_error: f64,
    /// sup |Q̌_N − Q̌_nominal| on the learner's grid (null where not computed).
    pub q_error_nominal: Option<f64>,
    /// Robust value iteration's status behind `q_error`.
    pub reference_status: Status,
    /// The outcome of δ_worst.
    pub worst: usize,
    /// The table's greedy policy (row by row) under each drifted law.
    pub values: Vec<DriftValue>,
}

/// The exact robust Q̌ of the ball `a` (its λ rule) on `grid`: robust value iteration to its
/// certified stop, with its status.
pub fn exact_robust_q(
    model: &dyn MeanFieldModel,
    grid: &SimplexGrid,
    a: &crate::exact::robust::Ambiguity,
) -> Result<(Vec<f64>, Status)> {
    exact_robust_q_on(&ProjectedMdp::build(model, grid.clone())?, a)
}

/// [`exact_robust_q`] on a projected problem already built (e.g. with another tie rule).
pub fn exact_robust_q_on(
    mdp: &ProjectedMdp,
    a: &crate::exact::robust::Ambiguity,
) -> Result<(Vec<f64>, Status)> {
    let rmdp = crate::exact::robust::RobustMdp::new(mdp, a.clone())?;
    let sol = crate::exact::robust::robust_value_iteration(
        &rmdp,
        crate::exact::solve::VI_TOL,
        crate::exact::solve::VI_MAX_ITER,
    );
    Ok((rmdp.q_table(&sol.values), sol.status))
}

/// The robust figures of a table `t` ([`RobustScore`]): its distance to the exact robust Q̌ `rq`
/// (from [`exact_robust_q`] on the table's grid) and to the nominal Q̌ where given, and the exact
/// mean value of its greedy policy (row by row) on its grid under each drifted law.
pub fn robust_figures(
    model: &dyn MeanFieldModel,
    t: &crate::learn::QTable,
    r: &RobustScoring,
    rq: &(Vec<f64>, Status),
    nominal_q: Option<&[f64]>,
) -> Result<RobustScore> {
    robust_figures_on(
        &ProjectedMdp::build(model, t.grid.clone())?,
        t,
        r,
        rq,
        nominal_q,
    )
}

/// [`robust_figures`] on the projected problem `mdp` of the table's grid (built with the tie
/// rule the evaluation follows).
pub fn robust_figures_on(
    mdp: &ProjectedMdp,
    t: &crate::learn::QTable,
    r: &RobustScoring,
    rq: &(Vec<f64>, Status),
    nominal_q: Option<&[f64]>,
) -> Result<RobustScore> {
    use crate::exact::robust::{drifted_law, greedy_of_table, mean_value_under};
    if mdp.grid.n() != t.grid.n() || mdp.n_feedbacks != t.n_feedbacks {
        return Err(Error::range(
            "grid",
            t.grid.n(),
            format!("the evaluation's grid Š_{}", mdp.grid.n()),
        ));
    }
    let policy = greedy_of_table(&t.values, t.n_feedbacks);
    let mut values = Vec::with_capacity(r.drifts.len());
    for &p in &r.drifts {
        let law = drifted_law(&mdp.probs, p, r.worst)?;
        values.push(DriftValue {
            drift: p,
            mean_value: mean_value_under(mdp, &policy, &law)?,
        });
    }
    Ok(RobustScore {
        radius: r.ambiguity.radius,
        order: r.ambiguity.order,
        lambda_grid: r.ambiguity.lambda.spec(),
        q_error: sup_distance(&t.values, &rq.0),
        q_error_nominal: nominal_q.map(|q| sup_distance(&t.values, q)),
        reference_status: rq.1,
        worst: r.worst,
        values,
    })
}

/// The summary of one learner on one problem over seeds.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct LearnerReport {
    /// The problem.
    pub model: String,
    /// The learner.
    pub learner: String,
    /// The budget of simulator calls.
    pub budget: u64,
    /// Trained on N agents (None: on the mean field).
    #[serde(default)]
    pub agents: Option<u64>,
    /// Seeds measured.
    pub seeds: usize,
    /// Mean simulator calls.
    pub calls: f64,
    /// Mean training seconds.
    pub seconds: f64,
    /// Mean q_error (None without a table).
    pub q_error: Option<f64>,
    /// Its 95% interval over seeds.
    pub q_error_ci95: Option<[f64; 2]>,
    /// Mean absolute policy gap.
    pub policy_gap_abs: f64,
    /// Its 95% interval: the spread over seeds and the Monte-Carlo error combined
    /// ([`combined_interval`]).
    pub policy_gap_abs_ci95: Option<[f64; 2]>,
    /// The standard error of the mean gap: √(s²/k + SE_mc²), s the spread over the k seeds and
    /// SE_mc = √(Σ SE_s²)/k their Monte-Carlo errors.
    #[serde(default)]
    pub policy_gap_abs_std_error: f64,
    /// Mean relative policy gap.
    pub policy_gap_rel: f64,
    /// Its 95% interval (as `policy_gap_abs_ci95`).
    pub policy_gap_rel_ci95: Option<[f64; 2]>,
    /// The reference's own bound.
    pub reference_bound: f64,
    /// LQ models: the mean ‖K̂ − K*‖_F over seeds (null elsewhere).
    #[serde(default)]
    pub k_error: Option<f64>,
    /// Its 95% interval over seeds.
    #[serde(default)]
    pub k_error_ci95: Option<[f64; 2]>,
    /// LQ models: the mean ‖L̂ − L*‖_F over seeds (null elsewhere).
    #[serde(default)]
    pub l_error: Option<f64>,
    /// Its 95% interval over seeds.
    #[serde(default)]
    pub l_error_ci95: Option<[f64; 2]>,
    /// LQ models: the seeds whose policy is linear (its cost exact); null elsewhere.
    #[serde(default)]
    pub lq_linear_seeds: Option<usize>,
    /// The verdict on the mean gap ([`gap_verdict`] with `policy_gap_abs_std_error`).
    #[serde(default)]
    pub verdict: Option<GapVerdict>,
    /// Seeds whose training diverged (left out of the means and intervals, which are over the
    /// other seeds; all diverged: the figures are null).
    #[serde(default)]
    pub diverged: usize,
    /// The exact solver's status behind `q_error` (the worst over seeds: converged only if every
    /// seed's was); null without a table.
    #[serde(default)]
    pub q_reference_status: Option<Status>,
    /// Each seed.
    pub per_seed: Vec<SeedResult>,
}

/// The 95% interval of the mean of per-seed estimates `x` whose Monte-Carlo standard errors are
/// `se`, with every source of error: half-width √(h_seeds² + (1.96·SE_mc)²), h_seeds the Student-t
/// half-width over seeds (0 for one seed) and SE_mc = √(Σ se²)/k. When the seeds' Monte-Carlo
/// streams differ their spread already holds the Monte-Carlo error, so this is conservative; it
/// stays valid with one seed and when the streams coincide. Returns the interval (None without a
/// finite value) and the combined standard error √(s²/k + SE_mc²).
pub fn combined_interval(x: &[f64], se: &[f64]) -> (Option<[f64; 2]>, f64) {
    let k = x.len();
    if k == 0 || x.iter().any(|v| !v.is_finite()) {
        return (None, f64::NAN);
    }
    let s = summarise(x);
    let se_mc = se.iter().map(|v| v * v).sum::<f64>().sqrt() / k as f64;
    let h_seeds = s.ci95.map_or(0.0, |[lo, hi]| 0.5 * (hi - lo));
    let spread = if k > 1 {
        let var = x.iter().map(|v| (v - s.mean).powi(2)).sum::<f64>() / (k - 1) as f64;
        var / k as f64
    } else {
        0.0
    };
    let half = (h_seeds.powi(2) + (1.96 * se_mc).powi(2)).sqrt();
    let interval = if k > 1 || se_mc > 0.0 {
        Some([s.mean - half, s.mean + half])
    } else {
        None
    };
    (interval, (spread + se_mc * se_mc).sqrt())
}

/// Aggregates seed results of one (problem, learner, budget).
pub fn aggregate(all: &[SeedResult]) -> Option<LearnerReport> {
    let first = all.first()?;
    // a diverged seed has no figures: it is counted, and the summary is over the others
    let done: Vec<SeedResult> = all
        .iter()
        .filter(|r| !r.status.diverged())
        .cloned()
        .collect();
    let results: &[SeedResult] = &done;
    let col = |f: &dyn Fn(&SeedResult) -> f64| -> Summary {
        summarise(&results.iter().map(f).collect::<Vec<_>>())
    };
    let q = results.iter().all(|r| r.q_error.is_some());
    let qs = col(&|r| r.q_error.unwrap_or(f64::NAN));
    let ga = col(&|r| r.policy_gap_abs);
    let gr = col(&|r| r.policy_gap_rel);
    let abs_se: Vec<f64> = results.iter().map(|r| r.policy_gap_std_error).collect();
    let rel_se: Vec<f64> = results.iter().map(|r| r.policy_gap_rel_std_error).collect();
    let (ga_ci, ga_se) = combined_interval(
        &results.iter().map(|r| r.policy_gap_abs).collect::<Vec<_>>(),
        &abs_se,
    );
    let (gr_ci, _) = combined_interval(
        &results.iter().map(|r| r.policy_gap_rel).collect::<Vec<_>>(),
        &rel_se,
    );
    let reference_bound = results
        .iter()
        .map(|r| r.reference_bound)
        .fold(0.0, f64::max);
    let lq_col = |f: &dyn Fn(&SeedResult) -> Option<f64>| -> (Option<f64>, Option<[f64; 2]>) {
        let v: Option<Vec<f64>> = results.iter().map(f).collect();
        match v {
            Some(v) if !v.is_empty() => {
                let s = summarise(&v);
                (Some(s.mean), s.ci95)
            }
            _ => (None, None),
        }
    };
    let (k_error, k_error_ci95) = lq_col(&|r| r.k_error);
    let (l_error, l_error_ci95) = lq_col(&|r| r.l_error);
    let lq_linear_seeds = results.iter().any(|r| r.lq.is_some()).then(|| {
        results
            .iter()
            .filter(|r| r.lq.as_ref().is_some_and(|s| s.linear))
            .count()
    });
    Some(LearnerReport {
        model: first.model.clone(),
        learner: first.learner.clone(),
        budget: first.budget,
        agents: first.agents,
        seeds: all.len(),
        calls: col(&|r| r.calls as f64).mean,
        seconds: col(&|r| r.seconds).mean,
        q_error: q.then_some(qs.mean),
        q_error_ci95: if q { qs.ci95 } else { None },
        policy_gap_abs: ga.mean,
        policy_gap_abs_ci95: ga_ci,
        policy_gap_abs_std_error: ga_se,
        policy_gap_rel: gr.mean,
        policy_gap_rel_ci95: gr_ci,
        reference_bound,
        k_error,
        k_error_ci95,
        l_error,
        l_error_ci95,
        lq_linear_seeds,
        verdict: gap_verdict(ga.mean, reference_bound, ga_se),
        diverged: all.len() - done.len(),
        q_reference_status: results
            .iter()
            .filter_map(|r| r.q_reference_status)
            .find(|s| *s != Status::Converged)
            .or_else(|| results.iter().find_map(|r| r.q_reference_status)),
        per_seed: all.to_vec(),
    })
}

/// The harness for one problem: it builds the reference once and caches the exact Q̌ per grid.
pub struct Harness<'a> {
    problem: Problem<'a>,
    settings: EvalSettings,
    reference: Option<Reference<'a, dyn MeanFieldModel + 'a>>,
    ergodic: Option<crate::exact::ergodic::ErgodicReport>,
    lq_reference: Option<crate::lq::env::LqReference>,
    exact_q: Mutex<Vec<(usize, Vec<f64>, Status)>>,
    robust: Option<RobustScoring>,
    robust_q: Mutex<Vec<(usize, Vec<f64>, Status)>>,
}

impl<'a> Harness<'a> {
    /// Builds the reference (finite) or the ergodic solution (swarm) for `problem`.
    pub fn new(problem: Problem<'a>, settings: &EvalSettings) -> Result<Self> {
        settings.check()?;
        let lq_reference = match &problem {
            Problem::Lq { model, flow, .. } => {
                flow.check()?;
                Some(crate::lq::env::LqReference::new(model))
            }
            _ => None,
        };
        let (reference, ergodic) = match &problem {
            Problem::Finite { model, .. } => {
                (Some(Reference::build(*model, &settings.reference)?), None)
            }
            Problem::Swarm { oracle, .. } => (
                None,
                Some(crate::exact::ergodic::solve_ergodic(
                    oracle.n_p(),
                    oracle.params().sigma,
                    crate::exact::ergodic::ErgodicScheme::Centred,
                )?),
            ),
            Problem::Lq { .. } => (None, None),
        };
        Ok(Harness {
            problem,
            settings: settings.clone(),
            reference,
            ergodic,
            lq_reference,
            exact_q: Mutex::new(Vec::new()),
            robust: None,
            robust_q: Mutex::new(Vec::new()),
        })
    }

    /// The same harness on the robust problem of `r` (finite problems only): `q_error` is then
    /// measured against the exact robust Q̌ and each row gets a [`RobustScore`].
    pub fn with_robust(mut self, r: RobustScoring) -> Result<Self> {
        let Problem::Finite { model, .. } = &self.problem else {
            return Err(Error::range(
                "radius",
                r.ambiguity.radius,
                "0 for the swarm (it has no finite common noise)",
            ));
        };
        let probs = model.noise_probs();
        if r.ambiguity.outcomes != probs.len() {
            return Err(Error::range(
                "robust.metric",
                r.ambiguity.outcomes,
                format!("the model's {} common-noise outcomes", probs.len()),
            ));
        }
        for &p in &r.drifts {
            crate::exact::robust::drifted_law(probs, p, r.worst)?;
        }
        self.robust = Some(r);
        Ok(self)
    }

    /// The exact robust Q̌ on `grid` (cached per grid), with robust VI's status.
    fn robust_q(
        &self,
        model: &dyn MeanFieldModel,
        grid: &SimplexGrid,
        r: &RobustScoring,
    ) -> Result<(Vec<f64>, Status)> {
        if let Some((_, q, s)) = self
            .robust_q
            .lock()
            .expect("no panics while held")
            .iter()
            .find(|(n, _, _)| *n == grid.n())
        {
            return Ok((q.clone(), *s));
        }
        let (q, status) = exact_robust_q(model, grid, &r.ambiguity)?;
        self.robust_q
            .lock()
            .expect("no panics while held")
            .push((grid.n(), q.clone(), status));
        Ok((q, status))
    }

    /// The robust figures of a table.
    fn robust_score(
        &self,
        model: &dyn MeanFieldModel,
        t: &crate::learn::QTable,
        nominal_q: &[f64],
        r: &RobustScoring,
    ) -> Result<RobustScore> {
        let rq = self.robust_q(model, &t.grid, r)?;
        robust_figures(model, t, r, &rq, Some(nominal_q))
    }

    /// The problem.
    pub fn problem(&self) -> &Problem<'a> {
        &self.problem
    }

    /// The certified reference (finite problems).
    pub fn reference(&self) -> Option<&Reference<'a, dyn MeanFieldModel + 'a>> {
        self.reference.as_ref()
    }

    /// The Monte-Carlo paths of an LQ problem's evaluation (0 for other problems).
    pub fn problem_lq_paths(&self) -> usize {
        match &self.problem {
            Problem::Lq { flow, .. } => flow.eval_paths,
            _ => 0,
        }
    }

    /// The LQ reference (LQ problems).
    pub fn lq_reference(&self) -> Option<&crate::lq::env::LqReference> {
        self.lq_reference.as_ref()
    }

    /// Whether `learner` applies to this problem (a continuous learner on a finite model needs a
    /// relaxed view; tabular learners do not apply to the swarm; LQ learners only to LQ models,
    /// where continuous learners see the mean-field flow).
    pub fn supports(&self, learner: &dyn Learner) -> bool {
        match (&self.problem, learner.env_kind()) {
            (Problem::Finite { .. }, EnvKind::Finite) => true,
            (Problem::Finite { model, .. }, EnvKind::Continuous) => model.relaxed().is_some(),
            (Problem::Swarm { .. }, EnvKind::Continuous) => true,
            (Problem::Lq { .. }, EnvKind::Lq | EnvKind::Continuous) => true,
            (Problem::Swarm { .. } | Problem::Lq { .. }, EnvKind::Finite) => false,
            (Problem::Finite { .. } | Problem::Swarm { .. }, EnvKind::Lq) => false,
        }
    }

    /// The exact projected Q̌ on Š_n (policy iteration), cached.
    fn exact_q(
        &self,
        model: &dyn MeanFieldModel,
        grid: &SimplexGrid,
    ) -> Result<(Vec<f64>, Status)> {
        if let Some((_, q, s)) = self
            .exact_q
            .lock()
            .expect("no panics while held")
            .iter()
            .find(|(n, _, _)| *n == grid.n())
        {
            return Ok((q.clone(), *s));
        }
        let mdp = ProjectedMdp::build(model, grid.clone())?;
        let sol = pi::policy_iteration(&mdp, 10_000);
        let q = mdp.q_table(&sol.values);
        self.exact_q
            .lock()
            .expect("no panics while held")
            .push((grid.n(), q.clone(), sol.status));
        Ok((q, sol.status))
    }

    /// Runs `learner` with `budget` calls and `seed` and measures what it learned.
    pub fn measure_seed(
        &self,
        learner: &dyn Learner,
        budget: u64,
        seed: u64,
    ) -> Result<SeedResult> {
        self.measure_seed_on(learner, budget, seed, None)
    }

    /// Whether `learner` can train on N agents here: tabular learners on a finite model of
    /// agents (kernel or rates), continuous learners on a finite model whose relaxed view has
    /// agents (cyber, the random models) and on the swarm's particles.
    pub fn supports_agents(&self, learner: &dyn Learner) -> bool {
        match (&self.problem, learner.env_kind()) {
            (Problem::Finite { model, .. }, EnvKind::Finite) => {
                crate::population::Population::new(*model, 1).is_ok()
            }
            (Problem::Finite { model, .. }, EnvKind::Continuous) => {
                crate::population::RelaxedPopulationSimulator::new(*model, 1).is_ok()
            }
            (Problem::Swarm { .. }, EnvKind::Continuous) => true,
            (Problem::Lq { .. }, EnvKind::Lq) => true,
            (Problem::Swarm { .. }, EnvKind::Finite) => false,
            (Problem::Lq { .. }, EnvKind::Finite | EnvKind::Continuous) => false,
            (Problem::Finite { .. } | Problem::Swarm { .. }, EnvKind::Lq) => false,
        }
    }

    /// [`Harness::measure_seed`], the learner trained on `agents` = N agents when given (the
    /// N-agent system [`crate::population::PopulationSimulator`], its relaxed view
    /// [`crate::population::RelaxedPopulationSimulator`] for a continuous learner, or for the swarm
    /// the particles
    /// [`crate::population::particles::ParticleSimulator`]) and scored on the mean field as
    /// always: how the policy gap depends on N.
    pub fn measure_seed_on(
        &self,
        learner: &dyn Learner,
        budget: u64,
        seed: u64,
        agents: Option<u64>,
    ) -> Result<SeedResult> {
        if let Some(n) = agents {
            if !self.supports_agents(learner) {
                return Err(Error::unknown(
                    "learner",
                    &learner.name(),
                    "a tabular learner on a finite model of agents, a continuous learner on a relaxed model of agents or on the swarm, an LQ learner on an LQ model (training on N agents)",
                ));
            }
            let learned = match &self.problem {
                Problem::Finite { model, .. } => match learner.env_kind() {
                    EnvKind::Finite => learner.learn(
                        Env::Finite(&crate::population::PopulationSimulator::new(*model, n)?),
                        budget,
                        seed,
                    )?,
                    EnvKind::Continuous => learner.learn(
                        Env::Continuous(&crate::population::RelaxedPopulationSimulator::new(
                            *model, n,
                        )?),
                        budget,
                        seed,
                    )?,
                    EnvKind::Lq => unreachable!("supports_agents is false"),
                },
                Problem::Lq { model, .. } => {
                    let agents = usize::try_from(n)
                        .map_err(|_| Error::range("population", n, "1..=usize::MAX"))?;
                    learner.learn(
                        Env::Lq(&crate::lq::env::LqOracle::new(model, Some(agents))?),
                        budget,
                        seed,
                    )?
                }
                Problem::Swarm { oracle, .. } => learner.learn(
                    Env::Continuous(&crate::population::particles::ParticleSimulator::new(
                        oracle, n,
                    )?),
                    budget,
                    seed,
                )?,
            };
            let mut r = self.score_as(learner.name(), learner.env_kind(), budget, seed, learned)?;
            r.agents = Some(n);
            return Ok(r);
        }
        let lq_side =
            matches!(self.problem, Problem::Lq { .. }) || learner.env_kind() == EnvKind::Lq;
        if lq_side && !self.supports(learner) {
            return Err(Error::unknown(
                "learner",
                &learner.name(),
                &format!(
                    "a learner for {} (this one applies to {})",
                    self.problem.name(),
                    learner.env_kind().describe()
                ),
            ));
        }
        let learned = match &self.problem {
            Problem::Finite { model, .. } => match learner.env_kind() {
                EnvKind::Finite => learner.learn(Env::Finite(&Sampled::new(*model)), budget, seed)?,
                EnvKind::Continuous => {
                    learner.learn(Env::Continuous(&Relaxed::new(*model)?), budget, seed)?
                }
                EnvKind::Lq => unreachable!("supports is false"),
            },
            Problem::Lq { model, flow, .. } => match learner.env_kind() {
                EnvKind::Lq => learner.learn(
                    Env::Lq(&crate::lq::env::LqOracle::new(model, None)?),
                    budget,
                    seed,
                )?,
                EnvKind::Continuous => learner.learn(
                    Env::Continuous(&crate::lq::env::LqFlowSim::new(model, flow)?),
                    budget,
                    seed,
                )?,
                EnvKind::Finite => unreachable!("supports is false"),
            },
            Problem::Swarm { oracle, .. } => match learner.env_kind() {
                EnvKind::Continuous => learner.learn(
                    Env::Continuous(&SwarmSim::new(oracle.clone())),
                    budget,
                    seed,
                )?,
                EnvKind::Finite | EnvKind::Lq => {
                    return Err(Error::unknown(
                        "learner",
                        &learner.name(),
                        "a continuous-action learner for the swarm (tabular learners need a finite model)",
                    ))
                }
            },
        };
        self.score_as(learner.name(), learner.env_kind(), budget, seed, learned)
    }

    /// Scores an already learned result (the figures of the module docs).
    pub fn score(
        &self,
        learner: String,
        budget: u64,
        seed: u64,
        learned: Learned,
    ) -> Result<SeedResult> {
        self.score_as(learner, EnvKind::Lq, budget, seed, learned)
    }

    /// [`Harness::score`] of a learner of kind `learner_kind`: on an LQ problem a continuous
    /// learner's policy acts in the flow's action box ((K − K₀, v), [`crate::lq::env::LqFlowSim`]),
    /// any other's gives the feedback (K, v) itself ([`crate::lq::env::LinearPolicy`]).
    pub fn score_as(
        &self,
        learner: String,
        learner_kind: EnvKind,
        budget: u64,
        seed: u64,
        learned: Learned,
    ) -> Result<SeedResult> {
        let start = Instant::now();
        let mut out = SeedResult {
            model: self.problem.name().to_string(),
            learner,
            budget,
            seed,
            agents: None,
            calls: learned.report.calls,
            seconds: learned.report.seconds,
            eval_seconds: 0.0,
            q_error: None,
            policy_gap_abs: f64::NAN,
            policy_gap_rel: f64::NAN,
            policy_gap_std_error: 0.0,
            policy_gap_rel_std_error: 0.0,
            eval_seed: self.settings.seed,
            settings_hash: None,
            reference_bound: f64::NAN,
            k_error: None,
            l_error: None,
            lq: None,
            policy_gap: None,
            swarm: None,
            training: learned.report.clone(),
            status: learned.report.status,
            q_reference_status: None,
            robust: None,
        };
        if out.status.diverged() {
            // an outcome, not an error: the row says so and the report goes on
            return Ok(out);
        }
        match &self.problem {
            Problem::Finite { model, .. } => {
                let r = self.reference.as_ref().expect("built for finite problems");
                if let Some(t) = &learned.q_table {
                    let (q, status) = self.exact_q(*model, &t.grid)?;
                    out.q_error = Some(sup_distance(&t.values, &q));
                    out.q_reference_status = Some(status);
                    if let Some(r) = &self.robust {
                        let rs = self.robust_score(*model, t, &q, r)?;
                        out.q_error = Some(rs.q_error);
                        out.q_reference_status = Some(rs.reference_status);
                        out.robust = Some(rs);
                    }
                }
                let gap = policy_gap(
                    r,
                    learned.policy.as_ref(),
                    &model.standard_starts(),
                    &self.settings,
                    seed,
                )?;
                out.policy_gap_abs = gap.mean_sample_gap;
                out.policy_gap_rel = gap.mean_sample_gap_rel;
                out.policy_gap_std_error = gap.mean_sample_gap_std_error;
                out.policy_gap_rel_std_error = gap.mean_sample_gap_rel_std_error;
                out.reference_bound = gap.reference_bound;
                out.policy_gap = Some(gap);
            }
            Problem::Swarm { oracle, .. } => {
                let erg = self.ergodic.as_ref().expect("built for the swarm");
                let ev = swarm::evaluate(
                    oracle,
                    erg,
                    learned.policy.as_ref(),
                    self.settings.swarm_eval_time,
                )?;
                let avg = ev.final_values.iter().sum::<f64>() / ev.final_values.len().max(1) as f64;
                out.policy_gap_abs = erg.value - avg;
                out.policy_gap_rel = (erg.value - avg) / erg.value.abs();
                out.reference_bound = erg.duality_gap;
                out.swarm = Some(ev);
            }
            Problem::Lq { model, flow, .. } => {
                let r = self.lq_reference.as_ref().expect("built for LQ problems");
                // a continuous learner's actions are the flow's (K − K₀, v) in its box
                let flow_policy;
                let policy: &dyn crate::model::Policy = if learner_kind == EnvKind::Continuous {
                    flow_policy = crate::lq::env::FlowFeedbackPolicy {
                        inner: learned.policy.as_ref(),
                        base_k: crate::lq::env::base_k(model, flow)?,
                        bound: flow.action_bound,
                    };
                    &flow_policy
                } else {
                    learned.policy.as_ref()
                };
                let sc = lq::score(
                    model,
                    r,
                    policy,
                    flow.eval_paths,
                    eval_stream(&self.settings, seed, 0),
                )?;
                let c = sc.cost.unwrap_or(f64::INFINITY);
                out.policy_gap_abs = c - sc.optimal_cost;
                out.policy_gap_rel = c / sc.optimal_cost - 1.0;
                out.policy_gap_std_error = sc.cost_std_error;
                out.policy_gap_rel_std_error = sc.cost_std_error / sc.optimal_cost;
                out.reference_bound = r.bound;
                out.k_error = Some(sc.k_error);
                out.l_error = Some(sc.l_error);
                out.lq = Some(sc);
            }
        }
        out.eval_seconds = start.elapsed().as_secs_f64();
        Ok(out)
    }

    /// Runs and measures `learner` for each seed, and summarises.
    pub fn measure(
        &self,
        learner: &dyn Learner,
        budget: u64,
        seeds: &[u64],
    ) -> Result<LearnerReport> {
        let results: Vec<SeedResult> = seeds
            .iter()
            .map(|&s| self.measure_seed(learner, budget, s))
            .collect::<Result<_>>()?;
        aggregate(&results).ok_or_else(|| Error::range("seeds", 0, "at least one seed"))
    }
}

/// `measure(model, learner, budget, seeds)`: builds a harness for `problem` and measures.
pub fn measure(
    problem: Problem<'_>,
    learner: &dyn Learner,
    budget: u64,
    seeds: &[u64],
    settings: &EvalSettings,
) -> Result<LearnerReport> {
    Harness::new(problem, settings)?.measure(learner, budget, seeds)
}
