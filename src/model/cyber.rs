//! The cyber-security model (paper §4, Example 1; Kolokoltsov & Bensoussan 2016; Carmona & Delarue
//! Vol. I §7.2.3).
//!
//! States in the order (DI, DS, UI, US): defended/undefended × infected/susceptible. Action 1 at a
//! state means "change the protection level", which happens at rate λ. The generator R(μ, ã) has
//! the rates (row = from):
//!
//! | from | to | rate |
//! | --- | --- | --- |
//! | DI | DS | q_rec^D |
//! | DI | UI | λ·ã(DI) |
//! | DS | DI | v_H q_inf^D + β_DD μ(DI) + β_UD μ(UI) |
//! | DS | US | λ·ã(DS) |
//! | UI | US | q_rec^U |
//! | UI | DI | λ·ã(UI) |
//! | US | UI | v_H q_inf^U + β_UU μ(UI) + β_DU μ(DI) |
//! | US | DS | λ·ã(US) |
//!
//! One step of length Δt is the explicit Euler step of the Kolmogorov equation,
//! μ_{t+1} = μ_t + Δt·μ_t R(μ_t, ã) (the paper's eq. (6) with P = I + ΔtR), which is a stochastic
//! matrix only for Δt ≤ 1/max exit rate (checked at construction), or, as an option, the exact
//! exponential μ_{t+1} = μ_t e^{ΔtR(μ_t, ã)} of the generator frozen at μ_t, computed by
//! uniformization (a sum of non-negative terms, stochastic to rounding). The reward of a step is
//! Δt·f̃(μ_t) with f̃(μ) = −[k_D μ(DI, DS) + k_I μ(DI, UI)] at the distribution before the step;
//! the discount per step is γ = discount^Δt (default discount 0.5 per unit of time).
//!
//! The relaxed action ã ∈ \[0,1\]^4 (switching at rate λ·ã(x)) is available through the
//! [`RelaxedModel`] view for continuous-action learners ([`RelaxedCyber`]).

use serde::{Deserialize, Serialize};

use crate::error::{check_nonneg, check_open, check_positive, discount_per_step, Error, Result};
use crate::model::{check_noise, uniformized_step, MeanFieldModel, Relaxed, RelaxedModel};

/// Index of DI.
pub const DI: usize = 0;
/// Index of DS.
pub const DS: usize = 1;
/// Index of UI.
pub const UI: usize = 2;
/// Index of US.
pub const US: usize = 3;

/// Time-stepping scheme of the Kolmogorov equation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Scheme {
    /// One explicit Euler step (default, as in the paper's authors' code).
    #[default]
    Euler,
    /// The exact matrix exponential of Δt·R(μ_t, ã), by uniformization.
    Expm,
}

/// A common noise on v_H: v_H takes `v_h[i]` with probability `prob[i]`, i.i.d. over steps.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CommonNoise {
    /// The values of v_H.
    pub v_h: Vec<f64>,
    /// Their probabilities.
    pub prob: Vec<f64>,
}

/// The parameters of the cyber model, as read from TOML (`[cyber]`); every field has a default
/// (Carmona–Delarue Vol. I §7.2.3, the values used by the paper's authors).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CyberParams {
    /// λ, the rate of a change of protection level (default 0.8).
    pub lambda: f64,
    /// q_rec^D, recovery rate when defended (0.5).
    pub q_rec_d: f64,
    /// q_rec^U, recovery rate when undefended (0.4).
    pub q_rec_u: f64,
    /// v_H, the hacker's attack intensity (0.6); ignored when `common_noise` is given.
    pub v_h: f64,
    /// q_inf^D, infection rate by the hacker when defended (0.4).
    pub q_inf_d: f64,
    /// q_inf^U, infection rate by the hacker when undefended (0.3).
    pub q_inf_u: f64,
    /// β_UU (0.3).
    pub beta_uu: f64,
    /// β_UD (0.4).
    pub beta_ud: f64,
    /// β_DU (0.3).
    pub beta_du: f64,
    /// β_DD (0.4).
    pub beta_dd: f64,
    /// k_D, cost of protection (0.3).
    pub k_d: f64,
    /// k_I, cost of infection (0.5).
    pub k_i: f64,
    /// Δt, the time step (0.2).
    pub dt: f64,
    /// The discount per unit of time (0.5); γ = discount^Δt per step.
    pub discount: f64,
    /// γ per step, overriding `discount` when given.
    pub gamma: Option<f64>,
    /// Time-stepping scheme (euler).
    pub scheme: Scheme,
    /// Optional common noise on v_H.
    pub common_noise: Option<CommonNoise>,
}

impl Default for CyberParams {
    fn default() -> Self {
        CyberParams {
            lambda: 0.8,
            q_rec_d: 0.5,
            q_rec_u: 0.4,
            v_h: 0.6,
            q_inf_d: 0.4,
            q_inf_u: 0.3,
            beta_uu: 0.3,
            beta_ud: 0.4,
            beta_du: 0.3,
            beta_dd: 0.4,
            k_d: 0.3,
            k_i: 0.5,
            dt: 0.2,
            discount: 0.5,
            gamma: None,
            scheme: Scheme::Euler,
            common_noise: None,
        }
    }
}

/// The validated cyber model (see the module docs).
#[derive(Debug, Clone)]
pub struct Cyber {
    p: CyberParams,
    v_h: Vec<f64>,
    prob: Vec<f64>,
    gamma: f64,
}

impl CyberParams {
    /// The largest exit rate of any state over the simplex, every action and every noise outcome:
    /// the Euler step is stochastic iff Δt·max_exit ≤ 1.
    pub fn max_exit_rate(&self) -> f64 {
        let vmax = match &self.common_noise {
            Some(n) => n.v_h.iter().cloned().fold(0.0, f64::max),
            None => self.v_h,
        };
        let di = self.q_rec_d + self.lambda;
        let ds = vmax * self.q_inf_d + self.beta_dd.max(self.beta_ud) + self.lambda;
        let ui = self.q_rec_u + self.lambda;
        let us = vmax * self.q_inf_u + self.beta_uu.max(self.beta_du) + self.lambda;
        di.max(ds).max(ui).max(us)
    }

    /// Checks every parameter and builds the model.
    pub fn build(&self) -> Result<Cyber> {
        let p = self;
        check_positive("cyber.lambda", p.lambda)?;
        for (name, v) in [
            ("cyber.q_rec_d", p.q_rec_d),
            ("cyber.q_rec_u", p.q_rec_u),
            ("cyber.v_h", p.v_h),
            ("cyber.q_inf_d", p.q_inf_d),
            ("cyber.q_inf_u", p.q_inf_u),
            ("cyber.beta_uu", p.beta_uu),
            ("cyber.beta_ud", p.beta_ud),
            ("cyber.beta_du", p.beta_du),
            ("cyber.beta_dd", p.beta_dd),
            ("cyber.k_d", p.k_d),
            ("cyber.k_i", p.k_i),
        ] {
            check_nonneg(name, v)?;
        }
        check_positive("cyber.dt", p.dt)?;
        let gamma = match p.gamma {
            Some(g) => check_open("gamma", g, 0.0, 1.0)?,
            None => discount_per_step(
                "cyber.dt",
                p.dt,
                check_open("cyber.discount", p.discount, 0.0, 1.0)?,
            )?,
        };
        let (v_h, prob) = match &p.common_noise {
            Some(n) => {
                if n.v_h.len() != n.prob.len() {
                    return Err(Error::range(
                        "cyber.common_noise.prob (length)",
                        n.prob.len(),
                        format!("the length of cyber.common_noise.v_h ({})", n.v_h.len()),
                    ));
                }
                check_noise("cyber.common_noise", &n.prob)?;
                for (i, v) in n.v_h.iter().enumerate() {
                    check_nonneg(&format!("cyber.common_noise.v_h[{i}]"), *v)?;
                }
                (n.v_h.clone(), n.prob.clone())
            }
            None => (vec![p.v_h], vec![1.0]),
        };
        if p.scheme == Scheme::Expm && p.dt * p.max_exit_rate() > 1e6 {
            return Err(Error::range(
                "cyber.dt",
                p.dt,
                format!(
                    "(0, {:.6e}] for the exponential scheme (its uniformization takes ⌈qΔt⌉ sub-steps, q = {:.6} the largest exit rate; at most 10⁶)",
                    1e6 / p.max_exit_rate(),
                    p.max_exit_rate()
                ),
            ));
        }
        if p.scheme == Scheme::Euler {
            let dt_max = 1.0 / p.max_exit_rate();
            if p.dt > dt_max {
                return Err(Error::range(
                    "cyber.dt",
                    p.dt,
                    format!(
                        "(0, {dt_max:.6}] for the Euler scheme (1 / the largest exit rate {:.6}; \
                         beyond it I + ΔtR has a negative diagonal), or use scheme = \"expm\"",
                        p.max_exit_rate()
                    ),
                ));
            }
        }
        Ok(Cyber {
            p: p.clone(),
            v_h,
            prob,
            gamma,
        })
    }
}

impl Cyber {
    /// The model with the default parameters and no common noise.
    pub fn default_model() -> Cyber {
        CyberParams::default().build().expect("defaults are valid")
    }

    /// The parameters it was built from.
    pub fn params(&self) -> &CyberParams {
        &self.p
    }

    /// The values of v_H for each noise outcome.
    pub fn v_h_values(&self) -> &[f64] {
        &self.v_h
    }

    /// The per-agent kernel at switching intensities `a` ∈ \[0,1\]^4 and noise outcome `e`: the
    /// generator's Euler or exponential step, as the step of the distribution.
    fn kernel_with(&self, mu: &[f64], a: &[f64], e: usize, out: &mut [f64]) {
        let r = self.generator(mu, a, self.v_h[e]);
        crate::model::kernel_of_generator(
            r.as_flattened(),
            self.p.dt,
            self.p.scheme == Scheme::Expm,
            &mut out[..16],
        );
    }

    /// The generator R(μ, a) for switching intensities `a` ∈ \[0,1\]^4 and v_H = `v_h`, row-major.
    pub fn generator(&self, mu: &[f64], a: &[f64], v_h: f64) -> [[f64; 4]; 4] {
        let p = &self.p;
        let mut r = [[0.0; 4]; 4];
        r[DI][DS] = p.q_rec_d;
        r[DI][UI] = p.lambda * a[DI];
        r[DS][DI] = v_h * p.q_inf_d + p.beta_dd * mu[DI] + p.beta_ud * mu[UI];
        r[DS][US] = p.lambda * a[DS];
        r[UI][US] = p.q_rec_u;
        r[UI][DI] = p.lambda * a[UI];
        r[US][UI] = v_h * p.q_inf_u + p.beta_uu * mu[UI] + p.beta_du * mu[DI];
        r[US][DS] = p.lambda * a[US];
        for (i, row) in r.iter_mut().enumerate() {
            let s: f64 = row.iter().sum();
            row[i] = -s;
        }
        r
    }

    /// One step with switching intensities `a` ∈ \[0,1\]^4 (the relaxed action) under noise outcome `e`.
    #[inline]
    pub fn step_relaxed(&self, mu: &[f64], a: &[f64], e: usize, out: &mut [f64]) {
        match self.p.scheme {
            Scheme::Euler => {
                // μ + Δt μR written out flow by flow: for each state the inflows by source state,
                // then the outflows by destination state, in index order (the order of a declared
                // `rates` model, so that models/cyber.toml computes the same bits).
                let p = &self.p;
                let v = self.v_h[e];
                let (di, ds, ui, us) = (mu[DI], mu[DS], mu[UI], mu[US]);
                let inf_d = v * p.q_inf_d + p.beta_dd * di + p.beta_ud * ui;
                let inf_u = v * p.q_inf_u + p.beta_uu * ui + p.beta_du * di;
                let (s0, s1, s2, s3) = (
                    p.lambda * a[DI] * di,
                    p.lambda * a[DS] * ds,
                    p.lambda * a[UI] * ui,
                    p.lambda * a[US] * us,
                );
                let (rd, ru) = (p.q_rec_d * di, p.q_rec_u * ui);
                let (id, iu) = (inf_d * ds, inf_u * us);
                let dt = p.dt;
                out[DI] = di + dt * (id + s2 - rd - s0);
                out[DS] = ds + dt * (rd + s3 - id - s1);
                out[UI] = ui + dt * (s0 + iu - s2 - ru);
                out[US] = us + dt * (s1 + ru - s3 - iu);
            }
            Scheme::Expm => {
                let r = self.generator(mu, a, self.v_h[e]);
                uniformized_step(&mu[..4], r.as_flattened(), self.p.dt, out)
            }
        }
    }

    /// f̃(μ) per unit of time, −[k_D μ(DI, DS) + k_I μ(DI, UI)] (independent of the action).
    pub fn running_reward(&self, mu: &[f64]) -> f64 {
        -(self.p.k_d * (mu[DI] + mu[DS]) + self.p.k_i * (mu[DI] + mu[UI]))
    }
}

impl MeanFieldModel for Cyber {
    fn n_states(&self) -> usize {
        4
    }
    fn n_actions(&self) -> usize {
        2
    }
    fn noise_probs(&self) -> &[f64] {
        &self.prob
    }
    fn gamma(&self) -> f64 {
        self.gamma
    }
    #[inline]
    fn step(&self, mu: &[f64], feedback: usize, e: usize, out: &mut [f64]) {
        let a = [
            ((feedback >> 3) & 1) as f64,
            ((feedback >> 2) & 1) as f64,
            ((feedback >> 1) & 1) as f64,
            (feedback & 1) as f64,
        ];
        self.step_relaxed(mu, &a, e, out);
    }
    #[inline]
    fn reward(&self, mu: &[f64], _feedback: usize) -> f64 {
        self.p.dt * self.running_reward(mu)
    }
    fn agent_kernel(&self, mu: &[f64], feedback: usize, e: usize, out: &mut [f64]) -> bool {
        let a = [
            ((feedback >> 3) & 1) as f64,
            ((feedback >> 2) & 1) as f64,
            ((feedback >> 1) & 1) as f64,
            (feedback & 1) as f64,
        ];
        self.kernel_with(mu, &a, e, out);
        true
    }
    fn reward_bound(&self) -> f64 {
        // f̃ is linear in μ, so |f̃| is largest at a vertex: DI costs k_D + k_I.
        self.p.dt * (self.p.k_d + self.p.k_i).max(self.p.k_d).max(self.p.k_i)
    }
    fn dt(&self) -> f64 {
        self.p.dt
    }
    fn is_quadratic(&self) -> bool {
        // μ + Δt μR(μ) with R affine in μ; the exponential scheme is not polynomial.
        self.p.scheme == Scheme::Euler
    }
    fn state_names(&self) -> Vec<String> {
        ["DI", "DS", "UI", "US"].map(String::from).to_vec()
    }
    fn reward_range(&self) -> (f64, f64) {
        // every cost is ≥ 0 and f̃ is linear in μ: 0 at US, −Δt(k_D + k_I) at DI
        (-self.reward_bound(), 0.0)
    }
    fn standard_starts(&self) -> Vec<Vec<f64>> {
        CYBER_INITS.iter().map(|m| m.to_vec()).collect()
    }
    fn relaxed(&self) -> Option<&dyn RelaxedModel> {
        Some(self)
    }
    fn feedback_params(&self, feedback: usize) -> Vec<(String, f64)> {
        // ã(x) = 1: switch the protection level at rate λ (models/cyber.toml's `<state>.switch`)
        ["DI", "DS", "UI", "US"]
            .iter()
            .enumerate()
            .map(|(x, s)| (format!("{s}.switch"), ((feedback >> (3 - x)) & 1) as f64))
            .collect()
    }
}

/// The three reference initial distributions of the cyber example (paper §4, Figure 2; Carmona &
/// Delarue Vol. I §7.2.3): (¼,¼,¼,¼), (1,0,0,0), (0,0,0,1).
pub const CYBER_INITS: [[f64; 4]; 3] = [
    [0.25, 0.25, 0.25, 0.25],
    [1.0, 0.0, 0.0, 0.0],
    [0.0, 0.0, 0.0, 1.0],
];

impl RelaxedModel for Cyber {
    #[inline]
    fn step_relaxed(&self, mu: &[f64], a: &[f64], e: usize, out: &mut [f64]) {
        Cyber::step_relaxed(self, mu, a, e, out)
    }
    fn reward_relaxed(&self, mu: &[f64], _a: &[f64]) -> f64 {
        self.p.dt * self.running_reward(mu)
    }
    fn agent_kernel_relaxed(&self, mu: &[f64], a: &[f64], e: usize, out: &mut [f64]) -> bool {
        self.kernel_with(mu, a, e, out);
        true
    }
}

/// The relaxed cyber model as a continuous-action simulator (ã ∈ \[0,1\]^4 switches at rate
/// λ·ã(x)): [`Relaxed`] over [`Cyber`].
pub type RelaxedCyber = Relaxed<Cyber>;
