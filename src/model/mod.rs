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
//! A learner's result is a [`Policy`]: a map μ ↦ ã that every evaluator can roll out, whether it
//! returns a feedback index ([`Feedback::Index`]) or a relaxed feedback (per-state intensities,
//! [`Feedback::Vector`], for continuous-action learners on a model with a [`RelaxedModel`] view).
//!
//! **Order of Ã.** A feedback map is a per-state action list ã = (ã(0), …, ã(|S|−1)); its index is
//! the base-|A| number with the *first* state as the most significant digit,
//! j = Σ_x ã(x)·|A|^{|S|−1−x}. For the cyber model (|A| = 2, states DI, DS, UI, US) index 0b1010 = 10
//! means "switch in DI and in UI".

pub mod any;
pub mod cyber;
pub mod declared;
pub mod formula;
pub(crate) mod linalg;
pub mod random;
pub mod source;
pub mod swarm;

use serde::{Deserialize, Serialize};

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
    /// Bounds (lo, hi) on f̃ over the simplex and Ã, lo ≤ f̃ ≤ hi: the range behind the trivial
    /// bound (hi − lo)/(1 − γ) on |Q̌_N − Q| for any tables in range (default ±C_f).
    fn reward_range(&self) -> (f64, f64) {
        let c = self.reward_bound();
        (-c, c)
    }
    /// The initial distributions at which reports evaluate policies (default: the centre of the
    /// simplex and its vertices; the cyber model uses the paper's three).
    fn standard_starts(&self) -> Vec<Vec<f64>> {
        let d = self.n_states();
        let mut v = vec![vec![1.0 / d as f64; d]];
        for k in 0..d {
            let mut e = vec![0.0; d];
            e[k] = 1.0;
            v.push(e);
        }
        v
    }
    /// The relaxed view (intensities in \[0,1\]^S), when the model has one.
    fn relaxed(&self) -> Option<&dyn RelaxedModel> {
        None
    }
    /// The per-state action (option index) of feedback `feedback`, into `out` (length |S|).
    /// Default: the base-|A| digits, first state most significant ([`decode_feedback`]); a declared
    /// model with a different number of options per state uses the mixed radix of its counts.
    fn actions_of(&self, feedback: usize, out: &mut [usize]) {
        decode_feedback(feedback, self.n_actions(), out)
    }
    /// The named action parameters that feedback `feedback` sets (declared models: `S.u` = its
    /// value; default: `<state>.action` = the option index).
    fn feedback_params(&self, feedback: usize) -> Vec<(String, f64)> {
        let mut a = vec![0; self.n_states()];
        self.actions_of(feedback, &mut a);
        self.state_names()
            .into_iter()
            .zip(a)
            .map(|(s, k)| (format!("{s}.action"), k as f64))
            .collect()
    }
    /// Lipschitz bounds the model computes itself for a Φ or f̃ that is not quadratic (declared
    /// models: interval arithmetic on the formulas' derivatives, proofs/theorem2.md T9); `None`:
    /// [`crate::theory::constants`] uses its vertex method.
    fn lipschitz_bounds(&self) -> Option<LipschitzBounds> {
        None
    }
    /// The per-agent transition kernel P^{ã,e}(μ) into `out` (row-major |S| × |S|: row x is the
    /// law of the next state of one agent in x) when Φ^{ã,e}(μ) = μP^{ã,e}(μ), the population of
    /// a chain of agents (kernel and rates models, cyber, random models); false for a model whose
    /// Φ is a population-level map, which has no N-agent system.
    fn agent_kernel(&self, _mu: &[f64], _feedback: usize, _e: usize, _out: &mut [f64]) -> bool {
        false
    }
}

/// The kernel of one step of a continuous-time chain with generator `r` (row-major, rows sum
/// to 0) over `dt`: I + dt·R (Euler) or exp(dt·R) row by row by uniformization.
pub fn kernel_of_generator(r: &[f64], dt: f64, expm: bool, out: &mut [f64]) {
    let d = (r.len() as f64).sqrt() as usize;
    if expm {
        let mut e = [0.0; crate::simplex::MAX_STATES];
        for x in 0..d {
            e[..d].fill(0.0);
            e[x] = 1.0;
            uniformized_step(&e[..d], r, dt, &mut out[x * d..(x + 1) * d]);
        }
    } else {
        for x in 0..d {
            for y in 0..d {
                out[x * d + y] = if x == y { 1.0 } else { 0.0 } + dt * r[x * d + y];
            }
        }
    }
}

/// L_Φ and L_f̃ as a model bounds them ([`MeanFieldModel::lipschitz_bounds`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LipschitzBounds {
    /// The bound on L_Φ (max over ã of Σ_e p_e sup_μ ‖DΦ^{ã,e}(μ)|_T‖₂).
    pub phi: f64,
    /// Whether it is a proved upper bound.
    pub phi_certified: bool,
    /// How it was obtained.
    pub phi_how: String,
    /// Per (ã, e), row-major |Ã| × K: the bound on sup_μ ‖DΦ^{ã,e}(μ)|_T‖₂ behind `phi` (which is
    /// max over ã of Σ_e p_e of these, over the outcomes of p_e > 0: an outcome of probability 0
    /// keeps its entry, +∞ where unbounded), when `phi` is a proved bound; `None` otherwise. The robust
    /// L_Φ^B takes the worst law of the ball over these (proofs/robust.md R9 T1).
    pub phi_outcomes: Option<Vec<f64>>,
    /// The bound on L_f̃.
    pub f: f64,
    /// Whether it is a proved upper bound.
    pub f_certified: bool,
    /// How it was obtained.
    pub f_how: String,
}

/// μ e^{ΔtR} for a generator R (row-major d × d, rows summing to 0): uniformization with rate
/// q ≥ max exit rate, split into ⌈qΔt⌉ sub-steps of qΔt ≤ 1 so that the Poisson weights never
/// underflow; the series of each sub-step stops once its tail is at most 1e-17 (or at 200 terms)
/// and the truncated mass is renormalised. All terms are non-negative: stochastic to rounding.
pub fn uniformized_step(mu: &[f64], r: &[f64], dt: f64, out: &mut [f64]) {
    use crate::simplex::MAX_STATES;
    let d = mu.len();
    let q = (0..d).map(|i| -r[i * d + i]).fold(0.0, f64::max);
    let mut cur = [0.0; MAX_STATES];
    cur[..d].copy_from_slice(mu);
    if q > 0.0 {
        let sub = (q * dt).ceil().max(1.0) as usize;
        let h = dt / sub as f64;
        let qh = q * h;
        // P = I + R/q, stochastic.
        let mut pm = [0.0; MAX_STATES * MAX_STATES];
        for i in 0..d {
            for j in 0..d {
                pm[i * d + j] = r[i * d + j] / q + if i == j { 1.0 } else { 0.0 };
            }
        }
        for _ in 0..sub {
            let mut term = cur;
            let mut weight = (-qh).exp();
            let mut acc = [0.0; MAX_STATES];
            let mut tail = 1.0 - weight;
            for (a, t) in acc[..d].iter_mut().zip(&term[..d]) {
                *a = weight * t;
            }
            let mut k = 0usize;
            while tail > 1e-17 && k < 200 {
                k += 1;
                let mut next = [0.0; MAX_STATES];
                for i in 0..d {
                    for j in 0..d {
                        next[j] += term[i] * pm[i * d + j];
                    }
                }
                term = next;
                weight *= qh / k as f64;
                tail -= weight;
                for (a, t) in acc[..d].iter_mut().zip(&term[..d]) {
                    *a += weight * t;
                }
            }
            let s: f64 = acc[..d].iter().sum();
            for a in acc[..d].iter_mut() {
                *a /= s;
            }
            cur = acc;
        }
    }
    out[..d].copy_from_slice(&cur[..d]);
}

/// The known model seen through references and boxes, so that solvers take `&dyn MeanFieldModel`
/// as readily as a concrete model.
macro_rules! forward_model {
    ($($t:ty),*) => {$(
        impl<M: MeanFieldModel + ?Sized> MeanFieldModel for $t {
            fn n_states(&self) -> usize { (**self).n_states() }
            fn n_actions(&self) -> usize { (**self).n_actions() }
            fn n_feedbacks(&self) -> usize { (**self).n_feedbacks() }
            fn noise_probs(&self) -> &[f64] { (**self).noise_probs() }
            fn gamma(&self) -> f64 { (**self).gamma() }
            #[inline]
            fn step(&self, mu: &[f64], feedback: usize, e: usize, out: &mut [f64]) {
                (**self).step(mu, feedback, e, out)
            }
            #[inline]
            fn reward(&self, mu: &[f64], feedback: usize) -> f64 { (**self).reward(mu, feedback) }
            fn reward_bound(&self) -> f64 { (**self).reward_bound() }
            fn reward_range(&self) -> (f64, f64) { (**self).reward_range() }
            fn is_quadratic(&self) -> bool { (**self).is_quadratic() }
            fn dt(&self) -> f64 { (**self).dt() }
            fn state_names(&self) -> Vec<String> { (**self).state_names() }
            fn standard_starts(&self) -> Vec<Vec<f64>> { (**self).standard_starts() }
            fn relaxed(&self) -> Option<&dyn RelaxedModel> { (**self).relaxed() }
            fn actions_of(&self, feedback: usize, out: &mut [usize]) { (**self).actions_of(feedback, out) }
            fn feedback_params(&self, feedback: usize) -> Vec<(String, f64)> { (**self).feedback_params(feedback) }
            fn lipschitz_bounds(&self) -> Option<LipschitzBounds> { (**self).lipschitz_bounds() }
            fn agent_kernel(&self, mu: &[f64], feedback: usize, e: usize, out: &mut [f64]) -> bool {
                (**self).agent_kernel(mu, feedback, e, out)
            }
        }
    )*};
}
forward_model!(&M, Box<M>);

/// The relaxed view of a model with two actions per state: a feedback is a vector a ∈ \[0,1\]^S of
/// intensities of action 1 (for the cyber model, the switching rate λ·a(x)), the action space of
/// continuous-action learners such as DDPG (paper §4, Example 1 with DDPG).
pub trait RelaxedModel: Sync {
    /// Φ^{a,e}(μ) for intensities `a` ∈ \[0,1\]^S and noise outcome `e`, into `out`.
    fn step_relaxed(&self, mu: &[f64], a: &[f64], e: usize, out: &mut [f64]);
    /// f̃(μ, a) of one step for intensities `a`.
    fn reward_relaxed(&self, mu: &[f64], a: &[f64]) -> f64;
    /// The per-agent kernel at intensities `a` (row-major |S| × |S| into `out`), with
    /// μP = `step_relaxed`; false (the default) where the relaxed view has no agents.
    fn agent_kernel_relaxed(&self, _mu: &[f64], _a: &[f64], _e: usize, _out: &mut [f64]) -> bool {
        false
    }
}

/// A feedback chosen by a [`Policy`] at μ.
#[derive(Debug, Clone, PartialEq)]
pub enum Feedback {
    /// A feedback map ã ∈ Ã by its index (see the module docs for the order).
    Index(usize),
    /// A relaxed or continuous feedback: per-state intensities in \[0,1\] for a [`RelaxedModel`],
    /// or a velocity per histogram point for the swarm oracle.
    Vector(Vec<f64>),
}

/// A stationary feedback policy μ ↦ ã: what every learner returns and every evaluator rolls out.
pub trait Policy: Send + Sync {
    /// The feedback at μ.
    fn feedback(&self, mu: &[f64]) -> Feedback;
}

/// The policy that plays one feedback everywhere.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct ConstantPolicy(pub usize);

impl Policy for ConstantPolicy {
    fn feedback(&self, _mu: &[f64]) -> Feedback {
        Feedback::Index(self.0)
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
    /// The same simulator with its common noise's outcomes in view ([`OutcomeSimulator`], whose
    /// contract it must keep), for a learner that needs them (robust MFQ) or tabulates them (MFQ,
    /// [`crate::learn::mfq::mfq_with`]); `None` (the default) hides them. A wrapper that changes
    /// how the inner simulator samples (counts its calls, draws from another law, adds noise)
    /// must not forward the inner one's.
    fn outcomes(&self) -> Option<&dyn OutcomeSimulator> {
        None
    }
}

/// A simulator that also shows the common noise's outcomes: the nominal law p̂ the planner
/// believes, and the transition at a chosen outcome. This is what the robust target of Laurière,
/// Neufeld and Park's robust Q-learning needs (its λ is chosen under p̂ from the next values at
/// every outcome, [`crate::learn::robust_mfq`]); their code reads the same from its precomputed
/// transition table. MFQ uses it to compute each (μ̌, ã, e) once ([`crate::learn::mfq`]).
///
/// **Contract.** [`Simulator::sample_step`]`(μ, ã, rng, out)` is, bit for bit and draw for draw,
/// `step_at(μ, ã, sample_outcome(rng), out)`; `step_at` is a function of its arguments (no state,
/// no draw) and writes all of `out[..d]`; `sample_outcome` draws from `nominal_probs`, which is
/// the law `sample_step` samples. [`Sampled`] keeps it by construction.
pub trait OutcomeSimulator: Simulator {
    /// The nominal law p̂ of the common noise (K probabilities).
    fn nominal_probs(&self) -> &[f64];
    /// Executes feedback `feedback` at μ with the common noise's outcome `e` < K (no draw): writes
    /// Φ(μ, ã, e) into `out` and returns the reward f̃(μ, ã).
    fn step_at(&self, mu: &[f64], feedback: usize, e: usize, out: &mut [f64]) -> f64;
    /// Draws an outcome from p̂ with one uniform draw (the draw of [`Simulator::sample_step`]).
    fn sample_outcome(&self, rng: &mut Pcg64) -> usize {
        sample_outcome(self.nominal_probs(), rng)
    }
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

/// The number of steps of `horizon` units of time, round(T/Δt), after checking T.
pub fn horizon_steps(horizon: f64, dt: f64) -> crate::Result<usize> {
    if !(horizon >= 0.0 && horizon.is_finite()) {
        return Err(crate::Error::range(
            "horizon",
            horizon,
            "[0, ∞), finite (units of time)",
        ));
    }
    let steps = (horizon / dt).round();
    if steps > u32::MAX as f64 {
        return Err(crate::Error::range(
            "horizon",
            horizon,
            format!(
                "at most {} units of time ({} steps of Δt = {dt})",
                u32::MAX as f64 * dt,
                u32::MAX
            ),
        ));
    }
    Ok(steps as usize)
}

/// The one rule of every continuous-action simulator for an action with a non-finite coordinate
/// (a diverged learner's): the distribution stays where it is (`out` = `m`) and the reward is NaN,
/// so the divergence shows in the return while nothing downstream (a multinomial draw, a
/// histogram, the next step) sees a NaN. Returns the reward when the rule applies, `None` for a
/// finite action.
pub fn non_finite_action(m: &[f64], a: &[f64], out: &mut [f64]) -> Option<f64> {
    if a.iter().all(|x| x.is_finite()) {
        return None;
    }
    let n = out.len();
    out.copy_from_slice(&m[..n]);
    Some(f64::NAN)
}

/// The simulator view of a model's relaxed dynamics ([`RelaxedModel`]): actions in \[0,1\]^S (clipped),
/// the common noise sampled, initial distributions uniform on the simplex. The model itself is out
/// of reach of the learner.
pub struct Relaxed<M> {
    model: M,
}

impl<M: MeanFieldModel> Relaxed<M> {
    /// Wraps `model`, which must have a relaxed view.
    pub fn new(model: M) -> crate::Result<Self> {
        if model.relaxed().is_none() {
            return Err(crate::Error::unknown(
                "relaxed model",
                "this model",
                "a model with a relaxed (continuous-action) view, such as cyber",
            ));
        }
        Ok(Relaxed { model })
    }
}

impl<M: MeanFieldModel> ContinuousSimulator for Relaxed<M> {
    fn state_dim(&self) -> usize {
        self.model.n_states()
    }
    fn action_dim(&self) -> usize {
        self.model.n_states()
    }
    fn action_bounds(&self) -> (f64, f64) {
        (0.0, 1.0)
    }
    fn gamma(&self) -> f64 {
        self.model.gamma()
    }
    fn dt(&self) -> f64 {
        self.model.dt()
    }
    fn sample_step(&self, m: &[f64], a: &[f64], rng: &mut Pcg64, out: &mut [f64]) -> f64 {
        if let Some(r) = non_finite_action(m, a, out) {
            return r;
        }
        let d = self.model.n_states();
        let mut ac = [0.0; crate::simplex::MAX_STATES];
        for (c, &x) in ac.iter_mut().zip(a) {
            *c = x.clamp(0.0, 1.0);
        }
        let rel = self.model.relaxed().expect("checked at construction");
        let e = sample_outcome(self.model.noise_probs(), rng);
        let r = rel.reward_relaxed(m, &ac[..d]);
        rel.step_relaxed(m, &ac[..d], e, out);
        r
    }
    fn sample_initial(&self, rng: &mut Pcg64) -> Vec<f64> {
        crate::simplex::uniform_simplex(self.model.n_states(), rng)
    }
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
    fn outcomes(&self) -> Option<&dyn OutcomeSimulator> {
        Some(self)
    }
}

impl<M: MeanFieldModel> OutcomeSimulator for Sampled<M> {
    fn nominal_probs(&self) -> &[f64] {
        self.model.noise_probs()
    }
    #[inline]
    fn step_at(&self, mu: &[f64], feedback: usize, e: usize, out: &mut [f64]) -> f64 {
        self.model.step(mu, feedback, e, out);
        self.model.reward(mu, feedback)
    }
}

/// The seed of an independent random stream named by `parts` (splitmix64 over the parts): the
/// paths of a Monte-Carlo estimate are seeded from (seed, …, path index), so that the estimate has
/// the same bits for any number of threads.
pub fn stream_seed(parts: &[u64]) -> u64 {
    let mut h = 0x9e37_79b9_7f4a_7c15u64;
    for &p in parts {
        h ^= p
            .wrapping_add(0x9e37_79b9_7f4a_7c15)
            .wrapping_add(h << 6)
            .wrapping_add(h >> 2);
        let mut z = h;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        h = z ^ (z >> 31);
    }
    h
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

/// Checks the model-wide part of the [`MeanFieldModel`] contract that the exact solvers' bounds
/// rest on: 1 ≤ |S| ≤ [`crate::simplex::MAX_STATES`], |Ã| ≥ 1, γ in (0, 1) (the contraction of
/// eq. (8), without which ‖TW − W‖∞/(1 − γ) bounds nothing), the common-noise law a distribution,
/// C_f finite and non-negative, and `reward_range` finite and inside [−C_f, C_f]. The built-in and
/// declared models check these when they are built; a model written against the trait is checked
/// here, by the solvers that tabulate it.
pub fn check_contract<M: MeanFieldModel + ?Sized>(model: &M) -> crate::Result<()> {
    use crate::Error;
    let d = model.n_states();
    if d == 0 || d > crate::simplex::MAX_STATES {
        return Err(Error::range(
            "model.n_states",
            d,
            format!("1..={}", crate::simplex::MAX_STATES),
        ));
    }
    if model.n_feedbacks() == 0 {
        return Err(Error::range("model.n_feedbacks", 0, "at least 1"));
    }
    crate::error::check_open("model.gamma", model.gamma(), 0.0, 1.0)?;
    check_noise("model.noise", model.noise_probs())?;
    let c = crate::error::check_nonneg("model.reward_bound", model.reward_bound())?;
    let (lo, hi) = model.reward_range();
    if !(lo.is_finite() && hi.is_finite() && -c <= lo && lo <= hi && hi <= c) {
        return Err(Error::range(
            "model.reward_range",
            format!("({lo}, {hi})"),
            format!("finite, lo ≤ hi, inside [−C_f, C_f] = [{}, {c}]", -c),
        ));
    }
    Ok(())
}

/// Checks one tabulated pair against the contract: the reward f̃(μ, ã) finite and inside
/// `reward_range` (the range behind the trivial bound and C_f behind every tail bound), and the
/// step Φ^{ã,e}(μ) a point of the simplex (within 1e-9, [`crate::error::check_distribution`]).
#[inline]
pub fn check_pair<M: MeanFieldModel + ?Sized>(
    model: &M,
    mu: &[f64],
    feedback: usize,
    reward: f64,
    e: usize,
    next: &[f64],
) -> crate::Result<()> {
    let (lo, hi) = model.reward_range();
    if !(lo..=hi).contains(&reward) {
        return Err(crate::Error::range(
            &format!("model reward f̃(μ, {feedback}) at μ = {mu:?}"),
            reward,
            format!("[{lo}, {hi}], the model's reward_range"),
        ));
    }
    // the message is formatted only on a breach (formatting it every time was 40 times the step)
    let d = model.n_states();
    let (mut s, mut ok) = (0.0, next.len() == d);
    for &x in next {
        s += x;
        // false for a negative entry and for NaN; an infinite one makes the sum fail
        ok &= x >= 0.0;
    }
    if ok && (s - 1.0).abs() <= 1e-9 {
        return Ok(());
    }
    crate::error::check_distribution(
        &format!("model step Φ^({feedback},{e})(μ) at μ = {mu:?}"),
        next,
        d,
    )
}
