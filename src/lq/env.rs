//! The LQ problem as learners see it, in two views that keep the known model out of their reach:
//!
//! * [`LqEnv`], the policy-gradient view (what [`crate::learn::Env::Lq`] hands a learner): the
//!   dimensions, γ, a *first-order oracle* (the exact cost C(K, L), ∇_K C, ∇_L C and the
//!   discounted second moments Σ_K, Σ_L of paper §3, what exact and natural policy gradient use)
//!   and a *zeroth-order oracle* (one sampled H-step cost of a feedback from the representative
//!   agent or from N agents: the model-free estimator's only access). [`LqOracle`] implements it
//!   over an [`LqModel`], whose matrices it does not expose.
//! * [`LqFlowSim`], the continuous-simulator view for DDPG (paper Algorithm 2): the planner's state
//!   is the population's distribution μ_t, represented by its sufficient statistics for this
//!   problem — the mean z_t = x̄_t and the deviation's covariance S_t = Cov(x_t − x̄_t) — and its
//!   action is an affine feedback x ↦ u = −K_t(x − x̄_t) + v_t, coded as (K_t, v_t). One step:
//!   z' = (A + Ā)z + (B + B̄)v + ε⁰ (ε⁰ sampled), S' = (A − BK)S(A − BK)' + W (exact), reward
//!   −[tr((Q + K'RK)S) + z'(Q + Q̄)z + v'(R + R̄)v] (proofs/lq.md §8 says why this is the mean-field
//!   MDP of the paper restricted without loss to affine feedbacks).
//!
//! A linear feedback (K, L) is the stationary policy (z, S) ↦ (K, −Lz) of the flow view
//! ([`LinearPolicy`]); every LQ learner returns its policy in that form, so that the harness
//! ([`crate::eval::lq`]) judges all of them, DDPG's actor included, by one rule.

use rand::Rng;
use rand_distr::StandardNormal;
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

use super::linalg::Mat;
use super::model::{InitLaw, LqModel};
use super::sim::Representative;
use super::{Feedback, LqSolution};
use crate::error::{Error, Result};
use crate::model::{ContinuousSimulator, Policy};

/// What the first-order oracle returns at (K, L).
#[derive(Debug, Clone)]
pub struct FirstOrder {
    /// C(K, L) (+∞ when either part is unstable; then the rest is absent).
    pub cost: f64,
    /// ∇_K C.
    pub grad_k: Option<Mat>,
    /// ∇_L C.
    pub grad_l: Option<Mat>,
    /// Σ_K (the deviation's discounted second moment; the natural gradient's metric).
    pub sigma_k: Option<Mat>,
    /// Σ_L (the mean's).
    pub sigma_l: Option<Mat>,
}

/// The LQ problem as a policy-gradient learner sees it (see the module docs).
pub trait LqEnv: Sync {
    /// The state dimension d.
    fn d(&self) -> usize;
    /// The control dimension k.
    fn k(&self) -> usize;
    /// γ.
    fn gamma(&self) -> f64;
    /// The exact cost and gradients of (K, L): one oracle call.
    fn first_order(&self, fb: &Feedback) -> FirstOrder;
    /// One sampled H-step social cost of (K, L) (H simulator steps).
    fn sample_cost(&self, fb: &Feedback, horizon: usize, rng: &mut Pcg64) -> f64;
}

/// [`LqEnv`] over a model: the mean field (the representative agent and the sampled mean, the
/// tutorial's `simulator_mkv`) or N agents (the empirical mean, `simulator_pop`; the first-order
/// oracle is then the N-agent social cost's, [`super::cost_n_agents`]).
pub struct LqOracle<'m> {
    model: &'m LqModel,
    agents: Option<usize>,
    rep: Representative<'m>,
}

impl<'m> LqOracle<'m> {
    /// The mean-field oracle (`agents = None`) or N agents' (N ≥ 1).
    pub fn new(model: &'m LqModel, agents: Option<usize>) -> Result<Self> {
        if agents == Some(0) {
            return Err(Error::range("agents", 0, "≥ 1"));
        }
        Ok(LqOracle {
            model,
            agents,
            rep: Representative::new(model),
        })
    }
}

impl LqEnv for LqOracle<'_> {
    fn d(&self) -> usize {
        self.model.d()
    }
    fn k(&self) -> usize {
        self.model.k()
    }
    fn gamma(&self) -> f64 {
        self.model.gamma()
    }
    fn first_order(&self, fb: &Feedback) -> FirstOrder {
        let g = self.model.gamma();
        let (py, pz) = match self.agents {
            None => (self.model.part_y(), self.model.part_z()),
            Some(n) => self.model.parts_n_agents(n),
        };
        let y = super::riccati::evaluate(&py, g, &fb.k);
        let z = super::riccati::evaluate(&pz, g, &fb.l);
        FirstOrder {
            cost: y.cost + z.cost,
            grad_k: y.grad,
            grad_l: z.grad,
            sigma_k: y.sigma,
            sigma_l: z.sigma,
        }
    }
    fn sample_cost(&self, fb: &Feedback, horizon: usize, rng: &mut Pcg64) -> f64 {
        match self.agents {
            None => self.rep.cost(fb, horizon, rng),
            Some(n) => super::sim::n_agent_cost(self.model, fb, n, horizon, rng),
        }
    }
}

/// The flow view's settings (a suite's `lq = { … }` table).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LqFlowSettings {
    /// The box [−b, b] of every action coordinate (the entries of K − K₀ and v).
    pub action_bound: f64,
    /// The centre K₀ of the action box's K (k × d rows; null: 0): the planner plays
    /// K = K₀ + the action's first kd entries. A stabilising K₀ is the flow's analogue of policy
    /// gradient's stabilising start (`models/lq-2d.toml`, where K = 0 is not stabilising).
    pub base_k: Option<Vec<Vec<f64>>>,
    /// Common-noise paths of the policy's Monte-Carlo cost in the harness.
    pub eval_paths: usize,
}

impl Default for LqFlowSettings {
    fn default() -> Self {
        LqFlowSettings {
            action_bound: 1.0,
            base_k: None,
            eval_paths: 200,
        }
    }
}

impl LqFlowSettings {
    /// b > 0 finite, paths ≥ 2.
    pub fn check(&self) -> Result<()> {
        crate::error::check_positive("lq.action_bound", self.action_bound)?;
        if self.eval_paths < 2 {
            return Err(Error::range("lq.eval_paths", self.eval_paths, "≥ 2"));
        }
        Ok(())
    }
}

/// The number of entries of vech(S): d(d + 1)/2.
pub fn vech_len(d: usize) -> usize {
    d * (d + 1) / 2
}

/// The flow state (z, vech S) as one vector: z, then S's upper triangle row by row.
pub fn pack_state(z: &[f64], s: &Mat) -> Vec<f64> {
    let d = z.len();
    let mut out = Vec::with_capacity(d + vech_len(d));
    out.extend_from_slice(z);
    for i in 0..d {
        for j in i..d {
            out.push(s.at(i, j));
        }
    }
    out
}

/// The inverse of [`pack_state`].
pub fn unpack_state(m: &[f64], d: usize) -> (Vec<f64>, Mat) {
    let z = m[..d].to_vec();
    let mut s = Mat::zeros(d, d);
    let mut p = d;
    for i in 0..d {
        for j in i..d {
            s.data[i * d + j] = m[p];
            s.data[j * d + i] = m[p];
            p += 1;
        }
    }
    (z, s)
}

/// The action (K, v) of an affine feedback as one vector: K row by row (k × d), then v (k).
pub fn unpack_action(a: &[f64], k: usize, d: usize) -> (Mat, Vec<f64>) {
    (
        Mat::from_vec(k, d, a[..k * d].to_vec()),
        a[k * d..k * d + k].to_vec(),
    )
}

/// The model's matrices for one flow step.
#[derive(Debug, Clone)]
pub struct FlowStep {
    d: usize,
    k: usize,
    a: Mat,
    b: Mat,
    a_z: Mat,
    b_z: Mat,
    q: Mat,
    r: Mat,
    q_z: Mat,
    r_z: Mat,
    w: Mat,
    f_w0: Mat,
}

impl FlowStep {
    /// For `model`.
    pub fn new(model: &LqModel) -> Self {
        FlowStep {
            d: model.d(),
            k: model.k(),
            a: model.a().clone(),
            b: model.b().clone(),
            a_z: model.a().add(model.a_bar()),
            b_z: model.b().add(model.b_bar()),
            q: model.q().clone(),
            r: model.r().clone(),
            q_z: model.q().add(model.q_bar()),
            r_z: model.r().add(model.r_bar()),
            w: model.noise_cov().clone(),
            f_w0: model.common_noise_cov().psd_sqrt(),
        }
    }

    /// The stage cost tr((Q + K'RK)S) + z'(Q + Q̄)z + v'(R + R̄)v of the affine feedback (K, v) at
    /// (z, S).
    pub fn stage_cost(&self, z: &[f64], s: &Mat, kk: &Mat, v: &[f64]) -> f64 {
        let x = self.q.add(&kk.t().mul(&self.r).mul(kk));
        let zv = Mat::from_vec(self.d, 1, z.to_vec());
        let vv = Mat::from_vec(self.k, 1, v.to_vec());
        x.dot(s) + zv.t().mul(&self.q_z).mul(&zv).at(0, 0) + vv.t().mul(&self.r_z).mul(&vv).at(0, 0)
    }

    /// One step of the flow with the common noise `e0` (a d-vector, already of covariance W⁰):
    /// returns (z', S').
    pub fn step(&self, z: &[f64], s: &Mat, kk: &Mat, v: &[f64], e0: &[f64]) -> (Vec<f64>, Mat) {
        let zv = Mat::from_vec(self.d, 1, z.to_vec());
        let vv = Mat::from_vec(self.k, 1, v.to_vec());
        let zn = self.a_z.mul(&zv).add(&self.b_z.mul(&vv));
        let m = self.a.sub(&self.b.mul(kk));
        let sn = m.mul(s).mul(&m.t()).add(&self.w).sym();
        ((0..self.d).map(|i| zn.at(i, 0) + e0[i]).collect(), sn)
    }

    /// A draw of ε⁰ (Gaussian, covariance W⁰).
    pub fn draw_common_noise(&self, rng: &mut Pcg64) -> Vec<f64> {
        let xi: Vec<f64> = (0..self.d).map(|_| rng.sample(StandardNormal)).collect();
        (0..self.d)
            .map(|i| (0..self.d).map(|j| self.f_w0.at(i, j) * xi[j]).sum())
            .collect()
    }
}

/// A draw of the common initial part z_0 = m + F⁰ξ (the model's law of x̄_0).
pub fn draw_initial_mean(model: &LqModel, f_z0: &Mat, rng: &mut Pcg64) -> Vec<f64> {
    let d = model.d();
    let xi: Vec<f64> = (0..d)
        .map(|_| match model.init_law() {
            InitLaw::Gaussian => rng.sample(StandardNormal),
            InitLaw::Uniform => 3f64.sqrt() * (2.0 * rng.random::<f64>() - 1.0),
        })
        .collect();
    (0..d)
        .map(|i| model.init_mean()[i] + (0..d).map(|j| f_z0.at(i, j) * xi[j]).sum::<f64>())
        .collect()
}

/// The LQ mean-field flow as a [`ContinuousSimulator`] (see the module docs): state (z, vech S),
/// action (K − K₀, v) in [−b, b]^{kd + k}, Δt = 1, each episode from z_0 drawn from the model's
/// law of x̄_0 and S_0 = Cov(y_0) (the model's initial distributions, a different one each
/// episode).
pub struct LqFlowSim<'m> {
    model: &'m LqModel,
    step: FlowStep,
    f_z0: Mat,
    bound: f64,
    base_k: Mat,
}

/// The settings' K₀, checked against the model (k × d, finite).
pub fn base_k(model: &LqModel, settings: &LqFlowSettings) -> Result<Mat> {
    matrix_setting("lq.base_k", &settings.base_k, model.k(), model.d())
}

/// A k × d matrix given as rows (null: zero), checked: the shape, and finite entries; an error
/// names the setting `name`.
pub fn matrix_setting(name: &str, rows: &Option<Vec<Vec<f64>>>, k: usize, d: usize) -> Result<Mat> {
    let Some(rows) = rows else {
        return Ok(Mat::zeros(k, d));
    };
    if rows.len() != k || rows.iter().any(|r| r.len() != d) {
        return Err(Error::range(
            name,
            format!(
                "{} rows of lengths {:?}",
                rows.len(),
                rows.iter().map(Vec::len).collect::<Vec<_>>()
            ),
            format!("a k × d = {k} × {d} matrix (rows), or null for 0"),
        ));
    }
    if let Some(v) = rows.iter().flatten().find(|v| !v.is_finite()) {
        return Err(Error::range(name, v, "finite entries"));
    }
    Ok(Mat::from_fn(k, d, |i, j| rows[i][j]))
}

impl<'m> LqFlowSim<'m> {
    /// For `model` with the settings' action box.
    pub fn new(model: &'m LqModel, settings: &LqFlowSettings) -> Result<Self> {
        settings.check()?;
        Ok(LqFlowSim {
            model,
            step: FlowStep::new(model),
            f_z0: model.init_common_cov().psd_sqrt(),
            bound: settings.action_bound,
            base_k: base_k(model, settings)?,
        })
    }

    /// The planner's feedback (K, v) = (K₀ + a_K, a_v) of an action.
    pub fn feedback_of(&self, a: &[f64]) -> (Mat, Vec<f64>) {
        let (d, k) = (self.model.d(), self.model.k());
        let ac: Vec<f64> = a.iter().map(|x| x.clamp(-self.bound, self.bound)).collect();
        let (dk, v) = unpack_action(&ac, k, d);
        (self.base_k.add(&dk), v)
    }
}

/// A policy of the flow's actions (K − K₀, v) as a policy of feedbacks (K, v): what the harness
/// scores (the action box's clamp included).
pub struct FlowFeedbackPolicy<'a> {
    /// The learned policy (actions in the flow's box).
    pub inner: &'a dyn Policy,
    /// K₀.
    pub base_k: Mat,
    /// b.
    pub bound: f64,
}

impl Policy for FlowFeedbackPolicy<'_> {
    fn feedback(&self, m: &[f64]) -> crate::model::Feedback {
        match self.inner.feedback(m) {
            crate::model::Feedback::Vector(a) => {
                let kd = self.base_k.data.len();
                crate::model::Feedback::Vector(
                    a.iter()
                        .enumerate()
                        .map(|(i, x)| {
                            let c = x.clamp(-self.bound, self.bound);
                            if i < kd {
                                self.base_k.data[i] + c
                            } else {
                                c
                            }
                        })
                        .collect(),
                )
            }
            other => other,
        }
    }
}

impl ContinuousSimulator for LqFlowSim<'_> {
    fn state_dim(&self) -> usize {
        let d = self.model.d();
        d + vech_len(d)
    }
    fn action_dim(&self) -> usize {
        self.model.k() * (self.model.d() + 1)
    }
    fn action_bounds(&self) -> (f64, f64) {
        (-self.bound, self.bound)
    }
    fn gamma(&self) -> f64 {
        self.model.gamma()
    }
    fn dt(&self) -> f64 {
        1.0
    }
    fn sample_step(&self, m: &[f64], a: &[f64], rng: &mut Pcg64, out: &mut [f64]) -> f64 {
        if let Some(r) = crate::model::non_finite_action(m, a, out) {
            return r;
        }
        let (z, s) = unpack_state(m, self.model.d());
        let (kk, v) = self.feedback_of(a);
        let r = -self.step.stage_cost(&z, &s, &kk, &v);
        let e0 = self.step.draw_common_noise(rng);
        let (zn, sn) = self.step.step(&z, &s, &kk, &v, &e0);
        out.copy_from_slice(&pack_state(&zn, &sn));
        r
    }
    fn sample_initial(&self, rng: &mut Pcg64) -> Vec<f64> {
        let z = draw_initial_mean(self.model, &self.f_z0, rng);
        pack_state(&z, self.model.init_cov())
    }
}

/// A linear feedback u = −K(x − x̄) − Lx̄ as a policy of the flow view: (z, S) ↦ (K, −Lz).
#[derive(Debug, Clone)]
pub struct LinearPolicy {
    /// The feedback.
    pub fb: Feedback,
}

impl Policy for LinearPolicy {
    fn feedback(&self, m: &[f64]) -> crate::model::Feedback {
        let (k, d) = (self.fb.k.rows, self.fb.k.cols);
        let mut out = self.fb.k.data.clone();
        for i in 0..k {
            out.push(-(0..d).map(|j| self.fb.l.at(i, j) * m[j]).sum::<f64>());
        }
        crate::model::Feedback::Vector(out)
    }
}

/// The exact reference of an LQ problem for the harness: the Riccati solution, and C(0, 0).
#[derive(Debug, Clone, Serialize)]
pub struct LqReference {
    /// The solution (K*, L*, C*, residuals).
    pub solution: LqSolution,
    /// The bound on C* used for verdicts: |C*_Riccati − C*_Lyapunov| (two routes to C*), at
    /// least 64 ε·C* (the evaluation's round-off).
    pub bound: f64,
}

impl LqReference {
    /// Solves `model`.
    pub fn new(model: &LqModel) -> Self {
        let solution = super::solve(model);
        let bound = (solution.cost - solution.cost_lyapunov)
            .abs()
            .max(64.0 * f64::EPSILON * solution.cost.abs());
        LqReference { solution, bound }
    }
}
