//! The swarm-motion model (paper §4, Example 2; Almulla, Ferreira & Gomes 2017) as a black-box
//! oracle on a histogram, as in the paper's "adaptation to continuous spaces" (§3).
//!
//! The unit torus [0,1) carries N_p points x_i = i·h, h = 1/N_p; the distribution is a density
//! M ∈ ℝ^{N_p} with h·ΣM_i = 1 and M ≥ 0; the action is a velocity ã ∈ ℝ^{N_p} on the same points.
//! One step of Δt solves the Kolmogorov–Fokker–Planck equation ∂_t m = (σ²/2)m'' − (am)' by finite
//! differences: centred second differences for the diffusion and the upwind flux
//! F_{i+½} = a_{i+½}⁺ m_i + a_{i+½}⁻ m_{i+1} with the face velocity a_{i+½} = (a_i + a_{i+1})/2
//! (a⁺ = max(a,0), a⁻ = min(a,0)) for the drift, so that
//! L m = (σ²/2)D₂m − (F_{i+½} − F_{i−½})/h has columns summing to 0 (mass conserved to rounding)
//! and non-negative off-diagonal entries:
//!
//! * **explicit**: m' = m + Δt·L m, non-negative when Δt ≤ 1/(σ²/h² + 2a_max/h) (the diagonal
//!   1 − Δt(σ²/h² + (a_{i+½}⁺ − a_{i−½}⁻)/h) of I + ΔtL stays ≥ 0), checked at construction with
//!   the action bound `a_max`;
//! * **implicit** (default): (I − ΔtL) m' = m, an M-matrix with inverse ≥ 0, so m' ≥ 0 for any Δt,
//!   solved as a cyclic tridiagonal system (Thomas algorithm with Sherman–Morrison), O(N_p).
//!
//! (Velocities taken at the nodes, F_{i+½} = a_i⁺m_i + a_{i+1}⁻m_{i+1}, would be inconsistent where
//! a changes sign from + to −: the flux is then counted from both sides and the divergence is twice
//! (am)'; `tests/suite/swarm.rs::explicit_pair_is_stationary_up_to_order_h` caught it.)
//!
//! **Default drift: centred.** With the upwind drift the oracle's stationary density under the
//! centred solver's control a_h is at L¹ distance 4.3e-2 from m_h at N_p = 64, and because |φ| and
//! a²/2 reach 20 the long-run reward drops from J_h = 0.813 to −0.18 (measured,
//! `jobs::discounted_vs_ergodic`); the upwind solver's own J_h is 0.33. A learner on the upwind
//! oracle could not approach the reference. The centred drift (positive here since
//! a_max = 10 ≤ σ²/h = 64) makes (m_h, a_h) exactly stationary, so the oracle and the reference
//! solver describe the same discrete problem. `drift = "upwind"` stays available.
//!
//! Actions are clipped to [−a_max, a_max]. The reward of a step is
//! Δt·h·Σ_i [M_i(−½ã_i² + φ(x_i)) − M_i ln M_i] (0 ln 0 = 0), φ(x) = −2π²[−sin(2πx) + cos²(2πx)] +
//! 2 sin(2πx), at the distribution before the step. The explicit ergodic solution, for σ = 1, is
//! a(x) = 2π cos(2πx), μ(x) = e^{2 sin(2πx)}/I₀(2) with J* = ln I₀(2) (proofs/swarm_ergodic.md).

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use crate::error::{check_open, check_positive, discount_per_step, Error, Result};

/// The largest N_p: the particle kernel computes its cell and table indices as `i32`
/// (src/population/particles.rs), and no solver of this crate reaches it (the oracle's arrays alone
/// would take 16 GiB each).
pub const MAX_N_P: usize = i32::MAX as usize;

/// I₀(2), the normalising constant of the ergodic density (Abramowitz & Stegun 9.6.10, summed).
pub const I0_2: f64 = 2.279_585_302_336_067;
/// J* = ln I₀(2), the optimal long-run average reward (proofs/swarm_ergodic.md).
pub const J_STAR: f64 = 0.823_993_541_482_956_1;

/// The time scheme of the oracle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum FpScheme {
    /// Explicit Euler with its stability bound.
    Explicit,
    /// Implicit Euler (default), unconditionally positive.
    #[default]
    Implicit,
}

/// The discretisation of the drift term of the oracle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Drift {
    /// Upwind with face velocities (monotone for any a, first order).
    Upwind,
    /// Centred at the nodes, (a_{i+1}m_{i+1} − a_{i−1}m_{i−1})/(2h) (default): second order, the
    /// same discrete operator as the centred ergodic solver, positive while a_max ≤ σ²/h.
    #[default]
    Centred,
}

/// The swarm parameters (TOML `[swarm]`), every field with a default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SwarmParams {
    /// N_p, the number of points (default 64).
    pub n_p: usize,
    /// σ (default 1, the value for which the explicit solution holds).
    pub sigma: f64,
    /// Δt (default 0.01; the explicit scheme at N_p = 64 needs Δt ≤ 1.9e-4 for a_max = 10).
    pub dt: f64,
    /// The action bound a_max (default 10 > 2π).
    pub a_max: f64,
    /// The discount per unit of time (default 0.5); γ = discount^Δt per step.
    pub discount: f64,
    /// γ per step, overriding `discount`.
    pub gamma: Option<f64>,
    /// The scheme (default implicit).
    pub scheme: FpScheme,
    /// The drift discretisation (default centred; see the module docs for why).
    pub drift: Drift,
}

impl Default for SwarmParams {
    fn default() -> Self {
        SwarmParams {
            n_p: 64,
            sigma: 1.0,
            dt: 0.01,
            a_max: 10.0,
            discount: 0.5,
            gamma: None,
            scheme: FpScheme::Implicit,
            drift: Drift::Centred,
        }
    }
}

/// The validated oracle.
#[derive(Debug, Clone)]
pub struct Swarm {
    p: SwarmParams,
    h: f64,
    gamma: f64,
    phi: Vec<f64>,
}

/// φ(x) = −2π²[−sin(2πx) + cos²(2πx)] + 2 sin(2πx).
pub fn phi(x: f64) -> f64 {
    let (s, c) = (2.0 * PI * x).sin_cos();
    -2.0 * PI * PI * (-s + c * c) + 2.0 * s
}

/// The explicit ergodic density μ(x) = e^{2 sin(2πx)}/I₀(2).
pub fn ergodic_density(x: f64) -> f64 {
    (2.0 * (2.0 * PI * x).sin()).exp() / I0_2
}

/// The explicit ergodic control a(x) = 2π cos(2πx).
pub fn ergodic_control(x: f64) -> f64 {
    2.0 * PI * (2.0 * PI * x).cos()
}

impl SwarmParams {
    /// The largest Δt of the explicit scheme: 1/(σ²/h² + 2a_max/h).
    pub fn explicit_dt_max(&self) -> f64 {
        let h = 1.0 / self.n_p as f64;
        1.0 / (self.sigma * self.sigma / (h * h) + 2.0 * self.a_max / h)
    }

    /// Checks the parameters and builds the oracle.
    pub fn build(&self) -> Result<Swarm> {
        if !(3..=MAX_N_P).contains(&self.n_p) {
            return Err(Error::range(
                "swarm.n_p",
                self.n_p,
                format!("3 ≤ N_p ≤ 2³¹ − 1 = {MAX_N_P}"),
            ));
        }
        check_positive("swarm.sigma", self.sigma)?;
        check_positive("swarm.dt", self.dt)?;
        check_positive("swarm.a_max", self.a_max)?;
        let gamma = match self.gamma {
            Some(g) => check_open("gamma", g, 0.0, 1.0)?,
            None => discount_per_step(
                "swarm.dt",
                self.dt,
                check_open("swarm.discount", self.discount, 0.0, 1.0)?,
            )?,
        };
        if self.scheme == FpScheme::Explicit && self.dt > self.explicit_dt_max() {
            return Err(Error::range(
                "swarm.dt",
                self.dt,
                format!(
                    "(0, {:.6e}] for the explicit scheme at N_p = {} (1/(σ²/h² + 2a_max/h)), or use scheme = \"implicit\"",
                    self.explicit_dt_max(),
                    self.n_p
                ),
            ));
        }
        let h = 1.0 / self.n_p as f64;
        if self.drift == Drift::Centred && self.a_max > self.sigma * self.sigma / h {
            return Err(Error::range(
                "swarm.a_max",
                self.a_max,
                format!(
                    "(0, σ²/h = {}] for the centred drift (beyond it the scheme loses positivity), or use drift = \"upwind\"",
                    self.sigma * self.sigma / h
                ),
            ));
        }
        Ok(Swarm {
            p: self.clone(),
            h,
            gamma,
            phi: (0..self.n_p).map(|i| phi(i as f64 * h)).collect(),
        })
    }
}

impl Swarm {
    /// The parameters.
    pub fn params(&self) -> &SwarmParams {
        &self.p
    }
    /// N_p.
    pub fn n_p(&self) -> usize {
        self.p.n_p
    }
    /// h = 1/N_p.
    pub fn h(&self) -> f64 {
        self.h
    }
    /// Δt.
    pub fn dt(&self) -> f64 {
        self.p.dt
    }
    /// γ per step.
    pub fn gamma(&self) -> f64 {
        self.gamma
    }
    /// The grid points x_i = i·h.
    pub fn points(&self) -> Vec<f64> {
        (0..self.p.n_p).map(|i| i as f64 * self.h).collect()
    }

    /// Checks a density: N_p finite, non-negative entries with h·ΣM = 1 (tolerance 1e-9).
    pub fn check_density(&self, param: &str, m: &[f64]) -> Result<()> {
        let err = |why: String| Error::NotOnSimplex {
            param: param.into(),
            dim: self.p.n_p,
            why,
        };
        if m.len() != self.p.n_p {
            return Err(err(format!("it has {} entries", m.len())));
        }
        if let Some((i, v)) = m
            .iter()
            .enumerate()
            .find(|(_, v)| !v.is_finite() || **v < 0.0)
        {
            return Err(err(format!("entry {i} is {v} (must be finite and ≥ 0)")));
        }
        let mass = self.h * m.iter().sum::<f64>();
        if (mass - 1.0).abs() > 1e-9 {
            return Err(err(format!(
                "its mass h·ΣM is {mass}, not 1 (tolerance 1e-9)"
            )));
        }
        Ok(())
    }

    /// The wrapped Gaussian density with the given mean and standard deviation, normalised to
    /// h·ΣM = 1.
    pub fn gaussian(&self, mean: f64, std: f64) -> Result<Vec<f64>> {
        if !mean.is_finite() {
            return Err(Error::range("gaussian mean", mean, "finite"));
        }
        check_positive("gaussian std", std)?;
        let mut m: Vec<f64> = self
            .points()
            .iter()
            .map(|&x| {
                (-6..=6)
                    .map(|k| {
                        let z = (x - mean + k as f64) / std;
                        (-0.5 * z * z).exp()
                    })
                    .sum()
            })
            .collect();
        let mass = self.h * m.iter().sum::<f64>();
        for v in m.iter_mut() {
            *v /= mass;
        }
        Ok(m)
    }

    /// The explicit ergodic density sampled on the grid and normalised to h·ΣM = 1.
    pub fn ergodic_histogram(&self) -> Vec<f64> {
        let mut m: Vec<f64> = self.points().iter().map(|&x| ergodic_density(x)).collect();
        let mass = self.h * m.iter().sum::<f64>();
        for v in m.iter_mut() {
            *v /= mass;
        }
        m
    }

    /// The reward of one step, Δt·h·Σ[M(−½a² + φ) − M ln M] (a clipped to ±a_max).
    pub fn reward(&self, m: &[f64], a: &[f64]) -> f64 {
        let mut acc = 0.0;
        for i in 0..self.p.n_p {
            let ai = a[i].clamp(-self.p.a_max, self.p.a_max);
            let ent = if m[i] > 0.0 { m[i] * m[i].ln() } else { 0.0 };
            acc += m[i] * (-0.5 * ai * ai + self.phi[i]) - ent;
        }
        self.p.dt * self.h * acc
    }

    /// The operator L applied to m: (σ²/2)D₂m − upwind divergence of a·m.
    fn apply_l(&self, m: &[f64], a: &[f64], out: &mut [f64]) {
        let n = self.p.n_p;
        let h = self.h;
        let diff = 0.5 * self.p.sigma * self.p.sigma / (h * h);
        let centred = self.p.drift == Drift::Centred;
        let flux = |i: usize| {
            let j = (i + 1) % n;
            if centred {
                return 0.5 * (a[i] * m[i] + a[j] * m[j]);
            }
            let af = 0.5 * (a[i] + a[j]);
            af.max(0.0) * m[i] + af.min(0.0) * m[j]
        };
        for i in 0..n {
            let ip = (i + 1) % n;
            let im = (i + n - 1) % n;
            out[i] = diff * (m[ip] - 2.0 * m[i] + m[im]) - (flux(i) - flux(im)) / h;
        }
    }

    /// One step of Δt from `m` under the velocity `a`, into `out`.
    pub fn step(&self, m: &[f64], a: &[f64], out: &mut [f64]) {
        let n = self.p.n_p;
        let am = self.p.a_max;
        let a: Vec<f64> = a.iter().map(|x| x.clamp(-am, am)).collect();
        match self.p.scheme {
            FpScheme::Explicit => {
                self.apply_l(m, &a, out);
                for i in 0..n {
                    out[i] = m[i] + self.p.dt * out[i];
                }
            }
            FpScheme::Implicit => {
                // (I − ΔtL) m' = m. Row i of L: m'_{i−1}·(d + a⁺_{i−½}/h)
                // + m'_i·(−2d − (a⁺_{i+½} − a⁻_{i−½})/h) + m'_{i+1}·(d − a⁻_{i+½}/h), d = σ²/(2h²).
                let h = self.h;
                let d = 0.5 * self.p.sigma * self.p.sigma / (h * h);
                let dt = self.p.dt;
                let mut lower = vec![0.0; n];
                let mut diag = vec![0.0; n];
                let mut upper = vec![0.0; n];
                for i in 0..n {
                    let im = (i + n - 1) % n;
                    let ip = (i + 1) % n;
                    if self.p.drift == Drift::Centred {
                        lower[i] = -dt * (d + a[im] / (2.0 * h));
                        diag[i] = 1.0 + dt * 2.0 * d;
                        upper[i] = -dt * (d - a[ip] / (2.0 * h));
                        continue;
                    }
                    let (al, ar) = (0.5 * (a[im] + a[i]), 0.5 * (a[i] + a[ip]));
                    lower[i] = -dt * (d + al.max(0.0) / h);
                    diag[i] = 1.0 + dt * (2.0 * d + (ar.max(0.0) - al.min(0.0)) / h);
                    upper[i] = -dt * (d - ar.min(0.0) / h);
                }
                cyclic_tridiagonal(&lower, &diag, &upper, m, out);
                // Rounding only: renormalise the mass, which the exact solve conserves.
                let mass: f64 = out.iter().sum::<f64>() / m.iter().sum::<f64>();
                for v in out.iter_mut() {
                    *v /= mass;
                }
            }
        }
    }
}

/// Solves the cyclic tridiagonal system lower\[i\]·x\[i−1\] + diag\[i\]·x\[i\] + upper\[i\]·x\[i+1\] = rhs\[i\]
/// (indices mod n) by the Thomas algorithm with the Sherman–Morrison correction. Needs a
/// diagonally dominant matrix (true for I − ΔtL).
pub fn cyclic_tridiagonal(lower: &[f64], diag: &[f64], upper: &[f64], rhs: &[f64], x: &mut [f64]) {
    let n = diag.len();
    let alpha = upper[n - 1]; // entry (n−1, 0)
    let beta = lower[0]; // entry (0, n−1)
    let gamma = -diag[0];
    let mut bb = diag.to_vec();
    bb[0] -= gamma;
    bb[n - 1] -= alpha * beta / gamma;
    let solve = |r: &[f64], out: &mut [f64]| {
        let mut c = vec![0.0; n];
        let mut dd = vec![0.0; n];
        c[0] = upper[0] / bb[0];
        dd[0] = r[0] / bb[0];
        for i in 1..n {
            let m = bb[i] - lower[i] * c[i - 1];
            c[i] = if i < n - 1 { upper[i] / m } else { 0.0 };
            dd[i] = (r[i] - lower[i] * dd[i - 1]) / m;
        }
        out[n - 1] = dd[n - 1];
        for i in (0..n - 1).rev() {
            out[i] = dd[i] - c[i] * out[i + 1];
        }
    };
    let mut y = vec![0.0; n];
    solve(rhs, &mut y);
    let mut u = vec![0.0; n];
    u[0] = gamma;
    u[n - 1] = alpha;
    let mut z = vec![0.0; n];
    solve(&u, &mut z);
    let fact = (y[0] + beta * y[n - 1] / gamma) / (1.0 + z[0] + beta * z[n - 1] / gamma);
    for i in 0..n {
        x[i] = y[i] - fact * z[i];
    }
}

/// The swarm oracle as a continuous-action simulator (the paper's black box): initial distributions
/// are wrapped Gaussians with mean ~ U[0,1) and standard deviation ~ U[0.05, 0.2).
pub struct SwarmSim {
    model: Swarm,
}

impl SwarmSim {
    /// Wraps the oracle.
    pub fn new(model: Swarm) -> Self {
        SwarmSim { model }
    }
}

impl crate::model::ContinuousSimulator for SwarmSim {
    fn state_dim(&self) -> usize {
        self.model.p.n_p
    }
    fn action_dim(&self) -> usize {
        self.model.p.n_p
    }
    fn action_bounds(&self) -> (f64, f64) {
        (-self.model.p.a_max, self.model.p.a_max)
    }
    fn gamma(&self) -> f64 {
        self.model.gamma
    }
    fn dt(&self) -> f64 {
        self.model.p.dt
    }
    fn sample_step(
        &self,
        m: &[f64],
        a: &[f64],
        _rng: &mut rand_pcg::Pcg64,
        out: &mut [f64],
    ) -> f64 {
        if let Some(r) = crate::model::non_finite_action(m, a, out) {
            return r;
        }
        let r = self.model.reward(m, a);
        self.model.step(m, a, out);
        r
    }
    fn sample_initial(&self, rng: &mut rand_pcg::Pcg64) -> Vec<f64> {
        use rand::Rng;
        let mean: f64 = rng.random();
        let std = 0.05 + 0.15 * rng.random::<f64>();
        self.model.gaussian(mean, std).expect("std > 0")
    }
}
