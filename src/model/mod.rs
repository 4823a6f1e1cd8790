//! Finite-state mean-field models: the MDP on the simplex of paper §2, eq. (4)–(6) and (9).
//!
//! The planner's state is the distribution μ ∈ 𝕊 (a point of the simplex on |S| states); its action
//! is a feedback map ã ∈ Ã = A^S applied to every agent; the distribution moves by
//! μ_{t+1} = Φ^{ã, e⁰_t}(μ_t) (eq. (5)) where e⁰_t is an i.i.d. common noise with finitely many
//! outcomes; the reward is f̃(μ, ã) = E_{x∼μ} f(x, μ, ã(x)).
//!
//! Two views keep learners honest:
//! * [`MeanFieldModel`] is the **known model**: the transition for every noise outcome and the
//!   outcome probabilities, so an exact solver can take the expectation over e⁰.
//! * [`Simulator`] is the **simulator**: one sampled transition and its reward. The only
//!   implementation over a known model is [`Sampled`], whose field is private: a learner generic over
//!   `S: Simulator` cannot reach the known model.
//!
//! **Order of Ã.** A feedback map is a per-state action list ã = (ã(0), …, ã(|S|−1)); its index is
//! the base-|A| number with the *first* state as the most significant digit,
//! j = Σ_x ã(x)·|A|^{|S|−1−x}. For the cyber model (|A| = 2, states DI, DS, UI, US) index 0b1010 = 10
//! means "switch in DI and in UI".

pub mod cyber;
pub mod random;
pub mod swarm;

use rand::Rng;
use rand_pcg::Pcg64;

/// The number of feedback maps |Ã| = |A|^|S|, or `None` on overflow.
pub fn n_feedbacks(n_states: usize, n_actions: usize) -> Option<usize> {
    n_actions.checked_pow(n_states as u32)
}

/// Decodes feedback index `j` into per-state actions (first state most significant).
#[inline]
pub fn decode_feedback(mut j: usize, n_actions: usize, out: &mut [usize]) {
    for slot in out.iter_mut().rev() {
        *slot = j % n_actions;
        j /= n_actions;
    }
}

/// Encodes per-state actions into the feedback index (first state most significant).
#[inline]
pub fn encode_feedback(actions: &[usize], n_actions: usize) -> usize {
    actions.iter().fold(0, |acc, &a| acc * n_actions + a)
}

/// The known model of a finite-state mean-field MDP (paper eq. (5), (6)).
///
/// Implementations check their parameters at construction, so these methods cannot fail; `mu` is
/// assumed to be on the simplex and `feedback` in `0..|Ã|`.
pub trait MeanFieldModel: Sync {
    /// |S|.
    fn n_states(&self) -> usize;
    /// |A|.
    fn n_actions(&self) -> usize;
    /// |Ã| = |A|^|S|.
    fn n_feedbacks(&self) -> usize {
        n_feedbacks(self.n_states(), self.n_actions()).expect("checked at construction")
    }
    /// The probabilities of the common-noise outcomes (one outcome with probability 1: no common noise).
    fn noise_probs(&self) -> &[f64];
    /// The discount factor γ per step.
    fn gamma(&self) -> f64;
    /// Φ^{ã, e}(μ) for feedback index `feedback` and noise outcome `e`, written into `out`.
    fn step(&self, mu: &[f64], feedback: usize, e: usize, out: &mut [f64]);
    /// The reward of one step f̃(μ, ã) (for a time-discretised model, already multiplied by Δt).
    fn reward(&self, mu: &[f64], feedback: usize) -> f64;
    /// An upper bound on |f̃| over the simplex and Ã (the C_f of appendix A).
    fn reward_bound(&self) -> f64;
    /// Whether Φ^{ã,e} and f̃(·, ã) are polynomials of degree ≤ 2 in μ (then their Jacobians are
    /// affine and the Lipschitz constants of [`crate::theory::constants`] are certified).
    fn is_quadratic(&self) -> bool {
        false
    }
    /// The length of one step in units of time (1 for a model in discrete time).
    fn dt(&self) -> f64 {
        1.0
    }
    /// Human-readable names of the states, for reports.
    fn state_names(&self) -> Vec<String> {
        (0..self.n_states()).map(|i| format!("s{i}")).collect()
    }
}

/// One sampled transition of the mean-field MDP: what a model-free learner may see.
pub trait Simulator: Sync {
    /// |S|.
    fn n_states(&self) -> usize;
    /// |A|.
    fn n_actions(&self) -> usize;
    /// |Ã|.
    fn n_feedbacks(&self) -> usize;
    /// γ per step (the learner's discount, part of the problem statement).
    fn gamma(&self) -> f64;
    /// Executes feedback `feedback` at μ: samples the common noise with `rng`, writes the next
    /// distribution into `out` and returns the reward f̃(μ, ã).
    fn sample_step(&self, mu: &[f64], feedback: usize, rng: &mut Pcg64, out: &mut [f64]) -> f64;
}

/// A simulator with continuous actions (a vector in a box), for DDPG: the relaxed cyber model and the
/// swarm oracle. It also draws the random initial distributions of each episode (paper §4, "random
/// initial states at each episode").
pub trait ContinuousSimulator: Sync {
    /// The dimension of the distribution's representation (|S| or N_p).
    fn state_dim(&self) -> usize;
    /// The dimension of the action.
    fn action_dim(&self) -> usize;
    /// The box of each action coordinate.
    fn action_bounds(&self) -> (f64, f64);
    /// γ per step.
    fn gamma(&self) -> f64;
    /// Δt in units of time.
    fn dt(&self) -> f64;
    /// One sampled step: writes the next distribution into `out`, returns the reward.
    fn sample_step(&self, m: &[f64], a: &[f64], rng: &mut Pcg64, out: &mut [f64]) -> f64;
    /// A random initial distribution.
    fn sample_initial(&self, rng: &mut Pcg64) -> Vec<f64>;
}

/// The simulator view of a known model: samples the common noise, hides the model.
pub struct Sampled<M> {
    model: M,
}

impl<M: MeanFieldModel> Sampled<M> {
    /// Wraps `model`; from here on only [`Simulator`] is reachable.
    pub fn new(model: M) -> Self {
        Sampled { model }
    }
}

impl<M: MeanFieldModel> Simulator for Sampled<M> {
    fn n_states(&self) -> usize {
        self.model.n_states()
    }
    fn n_actions(&self) -> usize {
        self.model.n_actions()
    }
    fn n_feedbacks(&self) -> usize {
        self.model.n_feedbacks()
    }
    fn gamma(&self) -> f64 {
        self.model.gamma()
    }
    #[inline]
    fn sample_step(&self, mu: &[f64], feedback: usize, rng: &mut Pcg64, out: &mut [f64]) -> f64 {
        let e = sample_outcome(self.model.noise_probs(), rng);
        self.model.step(mu, feedback, e, out);
        self.model.reward(mu, feedback)
    }
}

/// Draws a common-noise outcome with probabilities `probs` (one uniform draw; 0 without a draw when
/// there is a single outcome, so a noise-free model consumes no randomness).
#[inline]
pub fn sample_outcome(probs: &[f64], rng: &mut Pcg64) -> usize {
    if probs.len() == 1 {
        return 0;
    }
    let u: f64 = rng.random();
    let mut c = 0.0;
    for (i, p) in probs.iter().enumerate() {
        c += p;
        if u < c {
            return i;
        }
    }
    probs.len() - 1
}

/// Checks a finite common-noise distribution: values and probabilities of the same length ≥ 1,
/// probabilities in [0, 1] summing to 1 within 1e-9.
pub fn check_noise(param: &str, probs: &[f64]) -> crate::Result<()> {
    use crate::Error;
    if probs.is_empty() {
        return Err(Error::range(
            &format!("{param}.prob"),
            "[]",
            "at least one outcome",
        ));
    }
    for (i, p) in probs.iter().enumerate() {
        if !(0.0..=1.0).contains(p) {
            return Err(Error::range(&format!("{param}.prob[{i}]"), p, "[0, 1]"));
        }
    }
    let s: f64 = probs.iter().sum();
    if (s - 1.0).abs() > 1e-9 {
        return Err(Error::range(
            &format!("{param}.prob (sum)"),
            s,
            "probabilities summing to 1 (tolerance 1e-9)",
        ));
    }
    Ok(())
}
