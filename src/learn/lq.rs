//! Policy gradient on the linear-quadratic mean-field problem as registry learners
//! (Carmona, Laurière, Tan 2019, arXiv:1910.04295, §3; the tutorial mlauriere/mfrl-tutorial-code,
//! `lq_mfc_policy_gradient.py`). Each sees the problem only through an [`LqEnv`]
//! ([`crate::learn::Env::Lq`]) and returns its last (K, L) as a [`LinearPolicy`] of the flow view,
//! which the harness scores exactly ([`crate::eval::lq`]):
//!
//! * `lq-exact`: θ ← θ − η∇C(θ) on θ = (K, L), the first-order oracle's exact gradient (the
//!   paper's gradient descent, §3.2);
//! * `lq-natural`: K ← K − η∇_K C·Σ_K⁻¹, L ← L − η∇_L C·Σ_L⁻¹ (the natural gradient; Fazel et al.
//!   2018, Theorem 7);
//! * `lq-model-free`: Adam on the zeroth-order estimate ĝ = (1/(mr))Σ_j C_H(θ + rU_j)U_j, U
//!   Rademacher, C_H one sampled H-step cost (the tutorial's `ModelFreeMKVSolver`, with its
//!   settings as defaults: r = 0.1, m = 100, H = 10, Adam step 0.01, 1000 iterations).
//!
//! **Budget.** One call is one oracle query: an exact cost-and-gradient evaluation for the exact
//! methods, one simulator step of a sampled path for the model-free one (an iteration costs
//! m·H steps, twice that two-point). A budget of B calls runs ⌊B / calls per iteration⌋ iterations
//! (the `iterations` setting is the budget where a run gives none, as DDPG's episodes); the exact
//! methods stop earlier, by their own rule, once ‖∇C‖_F ≤ `grad_tol`, or as diverged at an
//! unstable iterate (C = +∞).
//!
//! Each starts from (K, L) = (`start_k`, `start_l`), zero by default as the tutorial; a problem
//! whose K = 0 is not stabilising (`models/lq-2d.toml`) needs a stabilising start, the standing
//! assumption of policy gradient for LQ (Fazel et al. 2018, §2), given as a setting.

use std::time::Instant;

use rand::SeedableRng;
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

use super::registry::LearnerEntry;
use super::{
    budget_too_small, wrong_env_for, CurvePoint, Env, EnvKind, Learned, Learner, TrainingReport,
    TrainingStatus,
};
use crate::error::{Error, Result};
use crate::lq::env::{LinearPolicy, LqEnv};
use crate::lq::linalg::Mat;
use crate::lq::pg::{
    zeroth_order_gradient_with, Adam, LqSettings, Method, ModelFreeSettings, Oracle,
};
use crate::lq::Feedback;

/// The settings of `lq-exact` and `lq-natural`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExactPgSettings {
    /// The step η.
    pub step: f64,
    /// Iterations where a run gives no budget (one oracle call each).
    pub iterations: usize,
    /// Stop once ‖(∇_K C, ∇_L C)‖_F ≤ this (0: never).
    pub grad_tol: f64,
    /// The start K (k × d rows; null: 0).
    pub start_k: Option<Vec<Vec<f64>>>,
    /// The start L (k × d rows; null: 0).
    pub start_l: Option<Vec<Vec<f64>>>,
}

impl Default for ExactPgSettings {
    fn default() -> Self {
        ExactPgSettings {
            step: 0.01,
            iterations: 1000,
            grad_tol: 1e-10,
            start_k: None,
            start_l: None,
        }
    }
}

/// The settings of `lq-model-free` (defaults: the tutorial's).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelFreePgSettings {
    /// Adam's learning rate.
    pub step: f64,
    /// Iterations where a run gives no budget (samples·horizon calls each).
    pub iterations: usize,
    /// The perturbation size r.
    pub radius: f64,
    /// Perturbations m per estimate.
    pub samples: usize,
    /// The horizon H of each sampled cost.
    pub horizon: usize,
    /// The two-point estimator (C_H(θ + rU) − C_H(θ − rU))/(2r)·U.
    pub two_point: bool,
    /// Adam's β₁.
    pub beta1: f64,
    /// Adam's β₂.
    pub beta2: f64,
    /// Adam's ε.
    pub adam_eps: f64,
    /// The start K (k × d rows; null: 0).
    pub start_k: Option<Vec<Vec<f64>>>,
    /// The start L (k × d rows; null: 0).
    pub start_l: Option<Vec<Vec<f64>>>,
}

impl Default for ModelFreePgSettings {
    fn default() -> Self {
        let t = LqSettings::default();
        let mf = ModelFreeSettings::default();
        ModelFreePgSettings {
            step: t.step,
            iterations: t.iterations,
            radius: mf.radius,
            samples: mf.samples,
            horizon: mf.horizon,
            two_point: mf.two_point,
            beta1: t.beta1,
            beta2: t.beta2,
            adam_eps: t.adam_eps,
            start_k: None,
            start_l: None,
        }
    }
}

/// A policy-gradient learner on (K, L) (see the module docs).
#[derive(Debug, Clone)]
pub struct LqPgLearner {
    name: String,
    method: Method,
    run: LqSettings,
    iterations: usize,
    grad_tol: f64,
    start_k: Option<Vec<Vec<f64>>>,
    start_l: Option<Vec<Vec<f64>>>,
}

impl LqPgLearner {
    /// `lq-exact` or `lq-natural`, settings checked.
    pub fn exact(name: &str, method: Method, s: ExactPgSettings) -> Result<Self> {
        crate::error::check_positive("step", s.step)?;
        if s.iterations == 0 {
            return Err(Error::range("iterations", 0, "≥ 1"));
        }
        if !(s.grad_tol >= 0.0 && s.grad_tol.is_finite()) {
            return Err(Error::range("grad_tol", s.grad_tol, "[0, ∞)"));
        }
        Ok(LqPgLearner {
            name: name.into(),
            method,
            run: LqSettings {
                step: s.step,
                iterations: s.iterations,
                ..LqSettings::default()
            },
            iterations: s.iterations,
            grad_tol: s.grad_tol,
            start_k: s.start_k,
            start_l: s.start_l,
        })
    }

    /// `lq-model-free`, settings checked.
    pub fn model_free(name: &str, s: ModelFreePgSettings) -> Result<Self> {
        let run = LqSettings {
            iterations: s.iterations,
            step: s.step,
            beta1: s.beta1,
            beta2: s.beta2,
            adam_eps: s.adam_eps,
            model_free: ModelFreeSettings {
                radius: s.radius,
                samples: s.samples,
                horizon: s.horizon,
                oracle: Oracle::MeanField,
                two_point: s.two_point,
            },
            start: None,
        };
        if s.iterations == 0 {
            return Err(Error::range("iterations", 0, "≥ 1"));
        }
        crate::error::check_positive("step", s.step)?;
        crate::error::check_open("beta1", s.beta1, -1e-300, 1.0)?;
        crate::error::check_open("beta2", s.beta2, -1e-300, 1.0)?;
        crate::error::check_positive("adam_eps", s.adam_eps)?;
        run.model_free.check()?;
        Ok(LqPgLearner {
            name: name.into(),
            method: Method::ModelFree,
            run,
            iterations: s.iterations,
            grad_tol: 0.0,
            start_k: s.start_k,
            start_l: s.start_l,
        })
    }

    /// Oracle calls per iteration.
    pub fn calls_per_iteration(&self) -> u64 {
        match self.method {
            Method::ModelFree => {
                let mf = &self.run.model_free;
                (mf.samples * mf.horizon) as u64 * if mf.two_point { 2 } else { 1 }
            }
            _ => 1,
        }
    }

    fn run_on(&self, env: &dyn LqEnv, iterations: usize, seed: u64) -> Result<Learned> {
        let t0 = Instant::now();
        let (k, d) = (env.k(), env.d());
        let mut fb = Feedback {
            k: crate::lq::env::matrix_setting("start_k", &self.start_k, k, d)?,
            l: crate::lq::env::matrix_setting("start_l", &self.start_l, k, d)?,
        };
        let n = k * d;
        let mut rng = Pcg64::seed_from_u64(seed);
        let mut adam = Adam::new(2 * n);
        let per = self.calls_per_iteration();
        let every = (iterations / 200).max(1);
        let (mut calls, mut done) = (0u64, 0usize);
        let mut curve = Vec::new();
        let mut status = TrainingStatus::Completed;
        let mut note = None;
        let mut stopped = None;
        for i in 0..iterations {
            crate::progress::check_cancelled()?;
            let (gk, gl, tracked) = if self.method == Method::ModelFree {
                let h = self.run.model_free.horizon;
                let (mut sum, mut cnt) = (0.0, 0usize);
                let (gk, gl) = zeroth_order_gradient_with(
                    |f: &Feedback, rng: &mut Pcg64| {
                        let c = env.sample_cost(f, h, rng);
                        sum += c;
                        cnt += 1;
                        c
                    },
                    &fb,
                    &self.run.model_free,
                    &mut rng,
                );
                (gk, gl, sum / cnt.max(1) as f64)
            } else {
                let fo = env.first_order(&fb);
                calls += 1;
                let (Some(gk), Some(gl), Some(sk), Some(sl)) =
                    (fo.grad_k, fo.grad_l, fo.sigma_k, fo.sigma_l)
                else {
                    status = TrainingStatus::Diverged;
                    note = Some(format!(
                        "iteration {i}: (K, L) is not stabilising (C = +∞); the step η = {} is too large or the start is not stabilising",
                        self.run.step
                    ));
                    break;
                };
                let norm = (gk.norm_fro().powi(2) + gl.norm_fro().powi(2)).sqrt();
                if i % every == 0 {
                    curve.push(CurvePoint {
                        calls,
                        value: fo.cost,
                    });
                }
                if norm <= self.grad_tol {
                    stopped = Some(format!("iteration {i}: ‖∇C‖_F = {norm:e} ≤ grad_tol"));
                    break;
                }
                if self.method == Method::Natural {
                    let nat = |g: &Mat, s: &Mat| s.t().solve(&g.t()).map(|x| x.t());
                    match (nat(&gk, &sk), nat(&gl, &sl)) {
                        (Some(a), Some(b)) => (a, b, fo.cost),
                        _ => {
                            status = TrainingStatus::Diverged;
                            note = Some(format!("iteration {i}: Σ_K or Σ_L is singular"));
                            break;
                        }
                    }
                } else {
                    (gk, gl, fo.cost)
                }
            };
            match self.method {
                Method::Exact | Method::Natural => {
                    fb.k = fb.k.sub(&gk.scale(self.run.step));
                    fb.l = fb.l.sub(&gl.scale(self.run.step));
                }
                Method::Adam | Method::ModelFree => {
                    calls += if self.method == Method::ModelFree {
                        per
                    } else {
                        0
                    };
                    let mut theta: Vec<f64> = fb.k.data.iter().chain(&fb.l.data).copied().collect();
                    let grad: Vec<f64> = gk.data.iter().chain(&gl.data).copied().collect();
                    adam.step(&mut theta, &grad, &self.run);
                    fb.k.data.copy_from_slice(&theta[..n]);
                    fb.l.data.copy_from_slice(&theta[n..]);
                    if self.method == Method::ModelFree && (i % every == 0 || i + 1 == iterations) {
                        curve.push(CurvePoint {
                            calls,
                            value: tracked,
                        });
                    }
                }
            }
            done = i + 1;
        }
        if !fb.k.is_finite() || !fb.l.is_finite() {
            status = TrainingStatus::Diverged;
            note.get_or_insert_with(|| "the iterate (K, L) is not finite".into());
        }
        Ok(Learned {
            policy: Box::new(LinearPolicy { fb: fb.clone() }),
            q_table: None,
            report: TrainingReport {
                status,
                status_note: note,
                learner: self.name.clone(),
                calls,
                updates: done as u64,
                seconds: t0.elapsed().as_secs_f64(),
                curve_label: match self.method {
                    Method::ModelFree => {
                        "mean sampled H-step cost of the iteration's perturbations".into()
                    }
                    _ => "exact cost C(K, L) from the first-order oracle".into(),
                },
                curve,
                details: serde_json::json!({
                    "method": self.method.name(),
                    "iterations": done,
                    "stopped": stopped,
                    "k": fb.k.data,
                    "l": fb.l.data,
                }),
            },
        })
    }
}

impl Learner for LqPgLearner {
    fn name(&self) -> String {
        self.name.clone()
    }
    fn env_kind(&self) -> EnvKind {
        EnvKind::Lq
    }
    fn min_budget(&self, _env: Env<'_>) -> u64 {
        self.calls_per_iteration()
    }
    fn budget(&self, _env: Env<'_>) -> Option<u64> {
        Some(self.iterations as u64 * self.calls_per_iteration())
    }
    fn learn(&self, env: Env<'_>, budget: u64, seed: u64) -> Result<Learned> {
        let Env::Lq(lq) = env else {
            return Err(wrong_env_for(&self.name, env.kind(), EnvKind::Lq));
        };
        let per = self.calls_per_iteration();
        if budget < per {
            return Err(budget_too_small(
                budget,
                per,
                "one iteration: samples × horizon simulator steps (× 2 two-point)",
            ));
        }
        self.run_on(lq, (budget / per) as usize, seed)
    }
}

/// The LQ learners' registry entries.
pub fn entries() -> Vec<LearnerEntry> {
    vec![
        LearnerEntry::new(
            "lq-exact",
            "exact policy gradient on (K, L): gradient descent with the exact gradient (LQ models)",
            EnvKind::Lq,
            false,
            |_| ExactPgSettings::default(),
            |s: ExactPgSettings, _| {
                Ok(Box::new(LqPgLearner::exact("lq-exact", Method::Exact, s)?) as Box<dyn Learner>)
            },
        ),
        LearnerEntry::new(
            "lq-natural",
            "natural policy gradient on (K, L): the exact gradient times Σ⁻¹ (LQ models)",
            EnvKind::Lq,
            false,
            |_| ExactPgSettings::default(),
            |s: ExactPgSettings, _| {
                Ok(Box::new(LqPgLearner::exact("lq-natural", Method::Natural, s)?)
                    as Box<dyn Learner>)
            },
        ),
        LearnerEntry::new(
            "lq-model-free",
            "model-free policy gradient on (K, L): Adam on the zeroth-order estimate from sampled costs (LQ models)",
            EnvKind::Lq,
            false,
            |_| ModelFreePgSettings::default(),
            |s: ModelFreePgSettings, _| {
                Ok(Box::new(LqPgLearner::model_free("lq-model-free", s)?) as Box<dyn Learner>)
            },
        ),
    ]
}
