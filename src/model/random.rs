//! Seeded random finite mean-field models, for property tests of the theory.
//!
//! d ∈ 2..=4 states, 2 actions. The generator has rates (row = from, i ≠ j)
//! R_ij(μ, ã, e) = s_e·c_ij + ã(i)·u_ij + Σ_k β_ijk μ_k with c, u, β drawn uniformly in [0, 1)
//! (u and β scaled by ½), s_e a common-noise factor ({0.5, 1.5} with probability ½ each, or none);
//! one step is the Euler step μ + Δt μR with Δt = ½ / (the largest exit rate), so the step is
//! stochastic. The reward is f̃(μ, ã) = Σ_x μ_x r(x, ã(x)) − c₂ Σ_x μ_x², r ∈ [−1, 0), c₂ ∈ [0, ½):
//! both Φ and f̃ are quadratic in μ. The relaxed view takes ã(i) ∈ \[0,1\] in the same formulas
//! (the reward interpolates r(x, 0) and r(x, 1)), so DDPG can run on these models too.

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

use crate::error::{check_open, Error, Result};
use crate::model::{MeanFieldModel, RelaxedModel};

/// A random model (see the module docs).
#[derive(Debug, Clone)]
pub struct RandomModel {
    d: usize,
    c: Vec<f64>,
    u: Vec<f64>,
    beta: Vec<f64>,
    r: Vec<f64>,
    c2: f64,
    scales: Vec<f64>,
    probs: Vec<f64>,
    dt: f64,
    gamma: f64,
}

impl RandomModel {
    /// The model drawn from `seed` with `d` states, discount γ and optionally a common noise.
    pub fn new(seed: u64, d: usize, gamma: f64, common_noise: bool) -> Result<Self> {
        Self::build(seed, d, gamma, common_noise.then_some(1.0))
    }

    /// The model drawn from `seed` with the common noise scaled by `s` ∈ \[0, 1\]: the factor
    /// s_e ∈ {1 − s/2, 1 + s/2} with probability ½ each (s = 1 is the noise of [`RandomModel::new`]),
    /// with the time step of s = 1 for every s, so that only the noise's amplitude changes.
    pub fn with_noise_scale(seed: u64, d: usize, gamma: f64, s: f64) -> Result<Self> {
        if !(0.0..=1.0).contains(&s) {
            return Err(Error::range("noise amplitude", s, "[0, 1]"));
        }
        Self::build(seed, d, gamma, Some(s))
    }

    fn build(seed: u64, d: usize, gamma: f64, noise: Option<f64>) -> Result<Self> {
        if !(2..=4).contains(&d) {
            return Err(Error::range("states", d, "2 ≤ d ≤ 4"));
        }
        check_open("gamma", gamma, 0.0, 1.0)?;
        let mut rng = Pcg64::seed_from_u64(seed);
        let c: Vec<f64> = (0..d * d).map(|_| rng.random::<f64>()).collect();
        let u: Vec<f64> = (0..d * d).map(|_| 0.5 * rng.random::<f64>()).collect();
        let beta: Vec<f64> = (0..d * d * d).map(|_| 0.5 * rng.random::<f64>()).collect();
        let r: Vec<f64> = (0..d * 2).map(|_| -rng.random::<f64>()).collect();
        let c2 = 0.5 * rng.random::<f64>();
        let (scales, probs) = match noise {
            Some(s) => (vec![1.0 - 0.5 * s, 1.0 + 0.5 * s], vec![0.5, 0.5]),
            None => (vec![1.0], vec![1.0]),
        };
        // the time step of the full noise (s = 1) whatever its amplitude
        let smax: f64 = if noise.is_some() { 1.5 } else { 1.0 };
        let mut exit: f64 = 0.0;
        for i in 0..d {
            let mut e = 0.0;
            for j in 0..d {
                if i != j {
                    let bmax = (0..d)
                        .map(|k| beta[(i * d + j) * d + k])
                        .fold(0.0, f64::max);
                    e += smax * c[i * d + j] + u[i * d + j] + bmax;
                }
            }
            exit = exit.max(e);
        }
        Ok(RandomModel {
            d,
            c,
            u,
            beta,
            r,
            c2,
            scales,
            probs,
            dt: 0.5 / exit,
            gamma,
        })
    }
}

#[allow(clippy::needless_range_loop)]
impl RandomModel {
    /// The rate from i to j ≠ i at μ with intensities `a` under noise outcome `e`.
    #[inline]
    fn rate(&self, i: usize, j: usize, mu: &[f64], a: &[f64], e: usize) -> f64 {
        let d = self.d;
        let mut rate = self.scales[e] * self.c[i * d + j] + a[i] * self.u[i * d + j];
        for k in 0..d {
            rate += self.beta[(i * d + j) * d + k] * mu[k];
        }
        rate
    }

    /// The Euler step with per-state intensities `a` ∈ \[0,1\]^d of action 1 (a feedback index is
    /// the 0/1 vertex of this cube).
    fn step_with(&self, mu: &[f64], a: &[f64], e: usize, out: &mut [f64]) {
        let d = self.d;
        out[..d].copy_from_slice(&mu[..d]);
        for i in 0..d {
            for j in 0..d {
                if i == j {
                    continue;
                }
                let rate = self.rate(i, j, mu, a, e);
                let flow = self.dt * mu[i] * rate;
                out[i] -= flow;
                out[j] += flow;
            }
        }
    }

    fn reward_with(&self, mu: &[f64], a: &[f64]) -> f64 {
        let mut f = 0.0;
        for x in 0..self.d {
            let r = (1.0 - a[x]) * self.r[x * 2] + a[x] * self.r[x * 2 + 1];
            f += mu[x] * r - self.c2 * mu[x] * mu[x];
        }
        f
    }

    /// The per-agent kernel at intensities `a`: the rates of `step_with` as a generator, whose
    /// Euler step μ(I + Δt·R) is `step_with`.
    fn kernel_with(&self, mu: &[f64], a: &[f64], e: usize, out: &mut [f64]) {
        let d = self.d;
        let mut r = [0.0; 16];
        for i in 0..d {
            let mut exit = 0.0;
            for j in 0..d {
                if i == j {
                    continue;
                }
                let rate = self.rate(i, j, mu, a, e);
                r[i * d + j] = rate;
                exit += rate;
            }
            r[i * d + i] = -exit;
        }
        crate::model::kernel_of_generator(&r[..d * d], self.dt, false, &mut out[..d * d]);
    }

    fn intensities(&self, feedback: usize) -> [f64; 4] {
        let mut a = [0.0; 4];
        for (i, v) in a.iter_mut().enumerate().take(self.d) {
            *v = ((feedback >> (self.d - 1 - i)) & 1) as f64;
        }
        a
    }
}

impl MeanFieldModel for RandomModel {
    fn n_states(&self) -> usize {
        self.d
    }
    fn n_actions(&self) -> usize {
        2
    }
    fn noise_probs(&self) -> &[f64] {
        &self.probs
    }
    fn gamma(&self) -> f64 {
        self.gamma
    }
    fn step(&self, mu: &[f64], feedback: usize, e: usize, out: &mut [f64]) {
        self.step_with(mu, &self.intensities(feedback), e, out)
    }
    fn reward(&self, mu: &[f64], feedback: usize) -> f64 {
        self.reward_with(mu, &self.intensities(feedback))
    }
    fn agent_kernel(&self, mu: &[f64], feedback: usize, e: usize, out: &mut [f64]) -> bool {
        self.kernel_with(mu, &self.intensities(feedback), e, out);
        true
    }
    fn reward_bound(&self) -> f64 {
        1.0 + self.c2
    }
    fn reward_range(&self) -> (f64, f64) {
        // r ∈ [−1, 0) and −c₂Σμ² ∈ [−c₂, 0]
        (-1.0 - self.c2, 0.0)
    }
    fn is_quadratic(&self) -> bool {
        true
    }
    fn relaxed(&self) -> Option<&dyn RelaxedModel> {
        Some(self)
    }
}

impl RelaxedModel for RandomModel {
    fn step_relaxed(&self, mu: &[f64], a: &[f64], e: usize, out: &mut [f64]) {
        self.step_with(mu, a, e, out)
    }
    fn reward_relaxed(&self, mu: &[f64], a: &[f64]) -> f64 {
        self.reward_with(mu, a)
    }
    fn agent_kernel_relaxed(&self, mu: &[f64], a: &[f64], e: usize, out: &mut [f64]) -> bool {
        self.kernel_with(mu, a, e, out);
        true
    }
}
