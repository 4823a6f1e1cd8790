//! Policy gradient on (K, L), from K = L = 0 (or a given start), each iteration scored exactly:
//!
//! * [`Method::Exact`]: θ ← θ − η ∇C(θ) (Carmona, Laurière, Tan 2019, §3.2; Fazel et al. 2018);
//! * [`Method::Natural`]: K ← K − η ∇_K C · Σ_K⁻¹, L ← L − η ∇_L C · Σ_L⁻¹ (= K − 2η E_K);
//! * [`Method::Adam`]: Adam (β₁ = 0.9, β₂ = 0.999, ε = 10⁻⁸) on the exact gradient, as the
//!   tutorial's `ExactPGSolver`;
//! * [`Method::ModelFree`]: Adam on the zeroth-order estimate of [`zeroth_order_gradient`], as
//!   the tutorial's `ModelFreeMKVSolver` / `ModelFreePopSolver`: m perturbations θ + rU with U
//!   Rademacher on every entry of (K, L), ĝ = (1/(m r)) Σ_j C_H(θ + rU_j) U_j with C_H a sampled
//!   H-step cost (one-point; `two_point` uses (C_H(θ + rU) − C_H(θ − rU))/(2r) U instead).
//!
//! Each run returns its curve: the iteration, the exact cost, the gap C/C* − 1, ‖K − K*‖_F and
//! ‖L − L*‖_F.

use std::time::Instant;

use rand::Rng;
use rand::SeedableRng;
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

use super::linalg::Mat;
use super::model::LqModel;
use super::riccati::{self, Part};
use super::sim::{self, Representative};
use super::{evaluate, solve, Feedback, LqSolution};
use crate::error::{Error, Result};

/// The policy-gradient method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Gradient descent on the exact gradient, fixed step.
    Exact,
    /// The natural gradient ∇C·Σ⁻¹, fixed step.
    Natural,
    /// Adam on the exact gradient.
    Adam,
    /// Adam on the zeroth-order estimate.
    ModelFree,
}

impl Method {
    /// exact, natural, adam, model-free.
    pub fn parse(s: &str) -> Result<Method> {
        match s {
            "exact" => Ok(Method::Exact),
            "natural" => Ok(Method::Natural),
            "adam" => Ok(Method::Adam),
            "model-free" => Ok(Method::ModelFree),
            other => Err(Error::unknown(
                "method",
                other,
                "exact, natural, adam, model-free",
            )),
        }
    }

    /// The name, as parsed.
    pub fn name(&self) -> &'static str {
        match self {
            Method::Exact => "exact",
            Method::Natural => "natural",
            Method::Adam => "adam",
            Method::ModelFree => "model-free",
        }
    }
}

/// Where the model-free estimator's costs come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Oracle {
    /// The representative agent and the sampled mean (the tutorial's `simulator_mkv`).
    MeanField,
    /// N agents with the empirical mean (the tutorial's `simulator_pop`).
    Agents(usize),
}

/// The zeroth-order estimator's settings (defaults: the tutorial's r = 0.1, m = 100, H = 10).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ModelFreeSettings {
    /// The perturbation size r.
    pub radius: f64,
    /// The number m of perturbations per estimate.
    pub samples: usize,
    /// The horizon H of each sampled cost.
    pub horizon: usize,
    /// The cost oracle.
    pub oracle: Oracle,
    /// The two-point variant.
    pub two_point: bool,
}

impl Default for ModelFreeSettings {
    fn default() -> Self {
        ModelFreeSettings {
            radius: 0.1,
            samples: 100,
            horizon: 10,
            oracle: Oracle::MeanField,
            two_point: false,
        }
    }
}

impl ModelFreeSettings {
    /// Checks r > 0, m ≥ 1, H ≥ 1, N ≥ 1.
    pub fn check(&self) -> Result<()> {
        crate::error::check_positive("radius", self.radius)?;
        if self.samples == 0 {
            return Err(Error::range("samples", 0, "≥ 1"));
        }
        if self.horizon == 0 {
            return Err(Error::range("horizon", 0, "≥ 1"));
        }
        if self.oracle == Oracle::Agents(0) {
            return Err(Error::range("agents", 0, "≥ 1"));
        }
        Ok(())
    }
}

/// A policy-gradient run's settings (defaults: the tutorial's 1000 iterations of step 0.01).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct LqSettings {
    /// Iterations.
    pub iterations: usize,
    /// The step η (Adam's learning rate for adam and model-free).
    pub step: f64,
    /// Adam's β₁.
    pub beta1: f64,
    /// Adam's β₂.
    pub beta2: f64,
    /// Adam's ε.
    pub adam_eps: f64,
    /// The model-free estimator.
    pub model_free: ModelFreeSettings,
    /// The start (K, L) (default 0, as the tutorial).
    #[serde(skip)]
    pub start: Option<Feedback>,
}

impl Default for LqSettings {
    fn default() -> Self {
        LqSettings {
            iterations: 1000,
            step: 0.01,
            beta1: 0.9,
            beta2: 0.999,
            adam_eps: 1e-8,
            model_free: ModelFreeSettings::default(),
            start: None,
        }
    }
}

impl LqSettings {
    /// Checks every setting (and, for the model-free method, the estimator's).
    pub fn check(&self, method: Method, model: &LqModel) -> Result<()> {
        if self.iterations == 0 {
            return Err(Error::range("iterations", 0, "≥ 1"));
        }
        crate::error::check_positive("step", self.step)?;
        crate::error::check_open("beta1", self.beta1, -1e-300, 1.0)?;
        crate::error::check_open("beta2", self.beta2, -1e-300, 1.0)?;
        crate::error::check_positive("adam_eps", self.adam_eps)?;
        if method == Method::ModelFree {
            self.model_free.check()?;
        }
        if let Some(s) = &self.start {
            for (name, m) in [("start K", &s.k), ("start L", &s.l)] {
                if (m.rows, m.cols) != (model.k(), model.d()) {
                    return Err(Error::range(
                        name,
                        format!("{} × {}", m.rows, m.cols),
                        format!("a k × d = {} × {} matrix", model.k(), model.d()),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// One point of a curve.
#[derive(Debug, Clone, Serialize)]
pub struct CurvePoint {
    /// The iteration (0 = the start).
    pub iteration: usize,
    /// The exact cost C(K, L) (+∞ for an unstable iterate).
    pub cost: f64,
    /// C(K, L)/C* − 1.
    pub gap: f64,
    /// ‖K − K*‖_F.
    pub k_error: f64,
    /// ‖L − L*‖_F.
    pub l_error: f64,
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RunStatus {
    /// Every iteration ran, the last iterate is stable.
    Completed,
    /// An exact method reached an unstable (K, L) (cost +∞) and stopped there.
    Diverged,
    /// The model-free run ended at an unstable (K, L).
    EndedUnstable,
}

/// A policy-gradient run, scored exactly.
#[derive(Debug, Clone, Serialize)]
pub struct LqRun {
    /// The method.
    pub method: Method,
    /// The settings.
    pub settings: LqSettings,
    /// The seed (used by the model-free method only).
    pub seed: u64,
    /// The curve, one point per iteration from the start.
    pub curve: Vec<CurvePoint>,
    /// The final (K, L).
    pub feedback: Feedback,
    /// (K*, L*).
    pub optimum: Feedback,
    /// C*.
    pub optimal_cost: f64,
    /// C(K, L) at the end.
    pub final_cost: f64,
    /// C/C* − 1 at the end.
    pub final_gap: f64,
    /// ‖K − K*‖_F at the end.
    pub k_error: f64,
    /// ‖L − L*‖_F at the end.
    pub l_error: f64,
    /// How it ended.
    pub status: RunStatus,
    /// Wall time.
    pub seconds: f64,
}

/// The zeroth-order estimate of (∇_K C, ∇_L C) at `fb` (see the module docs), with costs from the
/// settings' oracle.
pub fn zeroth_order_gradient(
    model: &LqModel,
    fb: &Feedback,
    mf: &ModelFreeSettings,
    rng: &mut Pcg64,
) -> (Mat, Mat) {
    let rep = Representative::new(model);
    zeroth_order_gradient_with(
        |f: &Feedback, rng: &mut Pcg64| match mf.oracle {
            Oracle::MeanField => rep.cost(f, mf.horizon, rng),
            Oracle::Agents(n) => sim::n_agent_cost(model, f, n, mf.horizon, rng),
        },
        fb,
        mf,
        rng,
    )
}

/// [`zeroth_order_gradient`] with the sampled H-step cost given as a function (the zeroth-order
/// oracle of [`super::env::LqEnv`]); `mf.oracle` and `mf.horizon` are the caller's to apply.
pub fn zeroth_order_gradient_with(
    mut cost: impl FnMut(&Feedback, &mut Pcg64) -> f64,
    fb: &Feedback,
    mf: &ModelFreeSettings,
    rng: &mut Pcg64,
) -> (Mat, Mat) {
    let (k, d) = (fb.k.rows, fb.k.cols);
    let mut gk = Mat::zeros(k, d);
    let mut gl = Mat::zeros(k, d);
    let r = mf.radius;
    for _ in 0..mf.samples {
        let uk = rademacher(k, d, rng);
        let ul = rademacher(k, d, rng);
        let plus = Feedback {
            k: fb.k.add(&uk.scale(r)),
            l: fb.l.add(&ul.scale(r)),
        };
        let w = if mf.two_point {
            let minus = Feedback {
                k: fb.k.sub(&uk.scale(r)),
                l: fb.l.sub(&ul.scale(r)),
            };
            (cost(&plus, rng) - cost(&minus, rng)) / (2.0 * r)
        } else {
            cost(&plus, rng) / r
        };
        gk = gk.add(&uk.scale(w));
        gl = gl.add(&ul.scale(w));
    }
    let m = mf.samples as f64;
    (gk.scale(1.0 / m), gl.scale(1.0 / m))
}

/// A k × d matrix of independent signs ±1.
fn rademacher(k: usize, d: usize, rng: &mut Pcg64) -> Mat {
    let data = (0..k * d)
        .map(|_| if rng.random::<bool>() { 1.0 } else { -1.0 })
        .collect();
    Mat::from_vec(k, d, data)
}

/// The exact mean E_U of the one-point (or two-point) estimate over the 2^p Rademacher vectors,
/// with the H-step cost replaced by its exact expectation ([`sim::truncated_cost`]; `None` for
/// H = ∞: the exact infinite-horizon cost): the estimator's mean, free of Monte-Carlo error. Its
/// distance to ∇C is the estimator's bias. p = 2kd must be ≤ 20.
pub fn zeroth_order_mean(
    model: &LqModel,
    fb: &Feedback,
    radius: f64,
    horizon: Option<usize>,
    two_point: bool,
) -> (Mat, Mat) {
    let (k, d) = (model.k(), model.d());
    let p = 2 * k * d;
    assert!(p <= 20, "zeroth_order_mean: 2^{p} sign vectors");
    let cost = |f: &Feedback| match horizon {
        Some(h) => sim::truncated_cost(model, f, h),
        None => evaluate(model, f).cost,
    };
    let mut gk = Mat::zeros(k, d);
    let mut gl = Mat::zeros(k, d);
    for bits in 0u32..(1 << p) {
        let sign = |i: usize| if bits >> i & 1 == 1 { 1.0 } else { -1.0 };
        let uk = Mat::from_fn(k, d, |i, j| sign(i * d + j));
        let ul = Mat::from_fn(k, d, |i, j| sign(k * d + i * d + j));
        let plus = Feedback {
            k: fb.k.add(&uk.scale(radius)),
            l: fb.l.add(&ul.scale(radius)),
        };
        let w = if two_point {
            let minus = Feedback {
                k: fb.k.sub(&uk.scale(radius)),
                l: fb.l.sub(&ul.scale(radius)),
            };
            (cost(&plus) - cost(&minus)) / (2.0 * radius)
        } else {
            cost(&plus) / radius
        };
        gk = gk.add(&uk.scale(w));
        gl = gl.add(&ul.scale(w));
    }
    let n = (1u64 << p) as f64;
    (gk.scale(1.0 / n), gl.scale(1.0 / n))
}

/// Adam on a flat parameter vector (the tutorial's `AdamOptimizer`).
pub(crate) struct Adam {
    m: Vec<f64>,
    v: Vec<f64>,
    t: i32,
}

impl Adam {
    pub(crate) fn new(n: usize) -> Self {
        Adam {
            m: vec![0.0; n],
            v: vec![0.0; n],
            t: 0,
        }
    }

    /// One Adam step on θ (the tutorial's `AdamOptimizer.step`).
    pub(crate) fn step(&mut self, theta: &mut [f64], grad: &[f64], s: &LqSettings) {
        self.t += 1;
        let (b1, b2) = (s.beta1, s.beta2);
        for i in 0..theta.len() {
            self.m[i] = b1 * self.m[i] + (1.0 - b1) * grad[i];
            self.v[i] = b2 * self.v[i] + (1.0 - b2) * grad[i] * grad[i];
            let mh = self.m[i] / (1.0 - b1.powi(self.t));
            let vh = self.v[i] / (1.0 - b2.powi(self.t));
            theta[i] -= s.step * mh / (vh.sqrt() + s.adam_eps);
        }
    }
}

fn point(i: usize, model: &LqModel, fb: &Feedback, sol: &LqSolution) -> CurvePoint {
    let cost = evaluate(model, fb).cost;
    let opt = sol.feedback();
    CurvePoint {
        iteration: i,
        cost,
        gap: cost / sol.cost - 1.0,
        k_error: fb.k.sub(&opt.k).norm_fro(),
        l_error: fb.l.sub(&opt.l).norm_fro(),
    }
}

/// Runs `method` on `model` (see the module docs); `seed` seeds the model-free estimator.
pub fn run(model: &LqModel, method: Method, settings: &LqSettings, seed: u64) -> Result<LqRun> {
    settings.check(method, model)?;
    let t0 = Instant::now();
    let sol = solve(model);
    let mut fb = settings
        .start
        .clone()
        .unwrap_or_else(|| Feedback::zero(model));
    let mut rng = Pcg64::seed_from_u64(seed);
    let n = model.k() * model.d();
    let mut adam = Adam::new(2 * n);
    let mut curve = vec![point(0, model, &fb, &sol)];
    let mut status = RunStatus::Completed;
    let bar = crate::progress::bar(settings.iterations as u64, method.name());
    for i in 1..=settings.iterations {
        bar.inc(1);
        let (gk, gl) = if method == Method::ModelFree {
            zeroth_order_gradient(model, &fb, &settings.model_free, &mut rng)
        } else {
            let ev = evaluate(model, &fb);
            if !ev.stable() {
                status = RunStatus::Diverged;
                break;
            }
            let (gk, gl) = (ev.y.grad.expect("stable"), ev.z.grad.expect("stable"));
            if method == Method::Natural {
                let nat = |g: &Mat, s: &Mat| s.t().solve(&g.t()).map(|x| x.t());
                let sk = ev.y.sigma.expect("stable");
                let sl = ev.z.sigma.expect("stable");
                match (nat(&gk, &sk), nat(&gl, &sl)) {
                    (Some(a), Some(b)) => (a, b),
                    _ => {
                        status = RunStatus::Diverged;
                        break;
                    }
                }
            } else {
                (gk, gl)
            }
        };
        match method {
            Method::Exact | Method::Natural => {
                fb.k = fb.k.sub(&gk.scale(settings.step));
                fb.l = fb.l.sub(&gl.scale(settings.step));
            }
            Method::Adam | Method::ModelFree => {
                let mut theta: Vec<f64> = fb.k.data.iter().chain(&fb.l.data).copied().collect();
                let grad: Vec<f64> = gk.data.iter().chain(&gl.data).copied().collect();
                adam.step(&mut theta, &grad, settings);
                fb.k.data.copy_from_slice(&theta[..n]);
                fb.l.data.copy_from_slice(&theta[n..]);
            }
        }
        curve.push(point(i, model, &fb, &sol));
    }
    bar.finish_and_clear();
    let last = curve.last().expect("the start").clone();
    if status == RunStatus::Completed && !last.cost.is_finite() {
        status = if method == Method::ModelFree {
            RunStatus::EndedUnstable
        } else {
            RunStatus::Diverged
        };
    }
    Ok(LqRun {
        method,
        settings: settings.clone(),
        seed,
        curve,
        optimum: sol.feedback(),
        feedback: fb,
        optimal_cost: sol.cost,
        final_cost: last.cost,
        final_gap: last.gap,
        k_error: last.k_error,
        l_error: last.l_error,
        status,
        seconds: t0.elapsed().as_secs_f64(),
    })
}

/// A learner of the LQ problem: a plain struct with `run(&LqModel, &LqSettings, seed)`.
pub trait LqLearner {
    /// Its name (the CLI's `--method`).
    fn name(&self) -> &'static str;
    /// Runs it, scored exactly.
    fn run(&self, model: &LqModel, settings: &LqSettings, seed: u64) -> Result<LqRun>;
}

macro_rules! learner {
    ($(#[$doc:meta])* $name:ident, $method:expr) => {
        $(#[$doc])*
        #[derive(Debug, Clone, Copy, Default)]
        pub struct $name;
        impl LqLearner for $name {
            fn name(&self) -> &'static str {
                $method.name()
            }
            fn run(&self, model: &LqModel, settings: &LqSettings, seed: u64) -> Result<LqRun> {
                run(model, $method, settings, seed)
            }
        }
    };
}

learner!(
    /// Exact gradient descent, fixed step.
    ExactGradient,
    Method::Exact
);
learner!(
    /// The natural gradient, fixed step.
    NaturalGradient,
    Method::Natural
);
learner!(
    /// Adam on the exact gradient (the tutorial's `ExactPGSolver`).
    AdamGradient,
    Method::Adam
);
learner!(
    /// Adam on the zeroth-order estimate (the tutorial's model-free solvers).
    ModelFreeGradient,
    Method::ModelFree
);

/// The rates theory gives for a fixed-step method at the optimum (proofs/lq.md, "Convergence").
#[derive(Debug, Clone, Serialize)]
pub struct RateTheory {
    /// The local contraction factor of ‖K − K*‖ per iteration: max_i |1 − η λ_i| over the
    /// Hessian's eigenvalues (gradient descent) or 2(R + γB'PB)'s (natural gradient).
    pub local_k: f64,
    /// The same for ‖L − L*‖.
    pub local_l: f64,
    /// The local contraction of the cost gap: max(local_k, local_l)².
    pub local_gap: f64,
    /// The global bound on the gap's contraction: gradient descent
    /// 1 − 2η min_parts σ_min(R)μ²/‖Σ*‖ (gradient domination, Fazel et al. Lemma 11, with the
    /// descent lemma; needs η ≤ 1/(the smoothness constant) on the path); natural gradient
    /// 1 − 2η min_parts σ_min(R)μ/‖Σ*‖ (Fazel et al. Theorem 7), μ = σ_min(S_eff).
    pub bound_gap: f64,
    /// The natural gradient's step condition of Fazel et al. Theorem 7,
    /// η ≤ 1/(‖R‖ + γ‖B‖² C(K_0)/μ), minimised over the two parts (gradient descent: the
    /// largest step 2/λ_max(Hessian) with a local contraction).
    pub step_limit: f64,
}

fn part_rates(part: &Part, gamma: f64, method: Method, step: f64, start: &Mat) -> (f64, f64, f64) {
    let sol = riccati::solve_riccati(part, gamma);
    let star = riccati::evaluate(part, gamma, &sol.k);
    let sig = star.sigma.expect("stabilising optimum");
    let mu = part.s_eff(gamma).sym_min_eig();
    let sr = part.r.sym_min_eig();
    let sig_norm = sig.sym_max_eig();
    match method {
        Method::Natural => {
            let ev = riccati::curvature_eigenvalues(part, gamma, &sol);
            let local = ev
                .iter()
                .map(|l| (1.0 - 2.0 * step * l).abs())
                .fold(0.0, f64::max);
            let c0 = riccati::evaluate(part, gamma, start).cost;
            let limit = 1.0 / (part.r.norm_2() + gamma * part.b.norm_2().powi(2) * c0 / mu);
            (local, 1.0 - 2.0 * step * sr * mu / sig_norm, limit)
        }
        _ => {
            let ev = riccati::hessian_eigenvalues(part, gamma, &sol);
            let local = ev
                .iter()
                .map(|l| (1.0 - step * l).abs())
                .fold(0.0, f64::max);
            let lmax = ev.last().copied().unwrap_or(f64::NAN);
            (
                local,
                1.0 - 2.0 * step * sr * mu * mu / sig_norm,
                2.0 / lmax,
            )
        }
    }
}

/// The theory's rates for `method` (exact or natural) with step η from `start`.
pub fn rate_theory(model: &LqModel, method: Method, step: f64, start: &Feedback) -> RateTheory {
    let g = model.gamma();
    let (ky, by, sy) = part_rates(&model.part_y(), g, method, step, &start.k);
    let (kz, bz, sz) = part_rates(&model.part_z(), g, method, step, &start.l);
    RateTheory {
        local_k: ky,
        local_l: kz,
        local_gap: ky.max(kz).powi(2),
        bound_gap: by.max(bz),
        step_limit: sy.min(sz),
    }
}

/// The geometric mean ratio (v_last / v_first)^(1/(n − 1)) of a positive sequence.
pub fn geometric_rate(v: &[f64]) -> f64 {
    match (v.first(), v.last()) {
        (Some(a), Some(b)) if v.len() > 1 => (b / a).powf(1.0 / (v.len() - 1) as f64),
        _ => f64::NAN,
    }
}
