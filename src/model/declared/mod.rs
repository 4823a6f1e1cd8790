//! Finite-state mean-field models declared in a TOML file (models/*.toml): solved, learned and
//! checked by every command like the built-in ones, with no Rust.
//!
//! ```toml
//! name = "sis"
//! states = ["S", "I"]            # the order is the simplex coordinate order
//! gamma = 0.5                    # per step; or discount = … per unit of time, with dynamics.dt
//! [params]                       # named constants usable in every formula
//! keep = 0.7
//! [noise]                        # optional common noise: a finite law over named parameters
//! prob = [0.1, 0.8, 0.1]
//! beta = [0.5, 0.81, 1.8]        # a name in formulas, its value drawn with the outcome
//! [actions]                      # per state, named action parameters, zipped option by option
//! S.u = [0.0, 0.25, 0.5, 0.75, 1.0]
//! [dynamics]
//! kind = "map"                   # "map" | "kernel" | "rates"
//! next.I = "clamp(keep*mu.I + beta*mu.I*mu.S*a.S.u, 0, 1)"
//! next.S = "1 - clamp(keep*mu.I + beta*mu.I*mu.S*a.S.u, 0, 1)"
//! [reward]
//! cost = "mu.I + 0.5*mu.S*(1 - a.S.u)"   # or reward = "…" (cost = −reward)
//! ```
//!
//! **Dynamics** (the paper's eq. (5)–(6)): `map` gives μ' = Φ(μ) formula by formula; `kernel` gives
//! the transition probabilities `P.<from>.<to>` (absent entries 0, rows summing to 1), μ' = μP (eq.
//! (6)); `rates` gives the off-diagonal rates `rate.<from>.<to>` of a continuous-time chain, stepped
//! over `dt` by explicit Euler μ' = μ + Δt·μR (stochastic only for Δt ≤ 1/the largest exit rate,
//! checked) or by `scheme = "expm"`, μ' = μe^{ΔtR} (uniformization), as for the built-in cyber
//! model; the reward formula is then a rate and the step reward is Δt·f̃ at the distribution before
//! the step. Feedback maps: a state's options are the zipped entries of its action lists (a state
//! without actions has one option); Ã is their product, indexed in mixed radix with the first
//! state most significant (for two options everywhere this is the order of the module docs of
//! [`crate::model`]). With a common noise, the step takes the outcome e; a reward that uses noise
//! parameters is replaced by its exact expectation Σ_e p_e f̃_e (the known model's reward has no
//! outcome).
//!
//! **Compiled, not interpreted.** Each formula is parsed once ([`super::formula`]); for every
//! feedback ã and outcome e the parameters, action and noise values are substituted and constants
//! folded, leaving a flat program in μ alone. The sums of a step are taken in a fixed order (for
//! `rates`: inflows by source state, then outflows by destination state), the order of the
//! built-in cyber model, so models/cyber.toml reproduces its bits.
//!
//! **Checked at load, never mid-run.** Names, syntax (with the column), list lengths, the noise
//! law, the option counts (|Ã| ≤ 65 536) and, at every point of a check grid Š_m (m = 8, or less
//! for large models) and every (ã, e): finite values, probabilities and rates ≥ 0, kernel rows
//! and map outputs summing to 1, a finite reward. The Euler step's Δt is checked against an upper
//! bound on the exit rate over the whole simplex by interval arithmetic (proofs/theorem2.md T9).
//! Every error names the file, the key and the reason.
//!
//! **Theorem constants.** [`MeanFieldModel::is_quadratic`] is decided by the polynomial degree of
//! Φ and f̃ in μ (then [`crate::theory::constants`] certifies L_Φ and L_f̃ by its vertex
//! argument); otherwise [`MeanFieldModel::lipschitz_bounds`] bounds them by interval arithmetic on
//! the derivatives over a cover of the simplex by boxes, refined until within 1 % of the sampled
//! value (certified), or labels them estimated, naming the formula that prevents a bound (a
//! comparison on μ, the exponential scheme).
//!
//! ## Layout
//!
//! * `spec`: the TOML text parsed into a spec, one function per section of the file.
//! * `compile`: the spec's formulas specialised under every (ã, e) and compiled to programs; the
//!   step and reward as expressions in μ, their polynomial degree and continuity.
//! * `checks`: the load-time checks on the check grid and the exit-rate and reward enclosures.
//! * `lipschitz`: the interval bounds on L_Φ and L_f̃ by branch and bound over a box cover of
//!   the simplex (the interval arithmetic itself is [`super::formula::Interval`]).

use std::path::Path;
use std::sync::OnceLock;

use serde::Serialize;

use super::cyber::Scheme;
use super::formula::Program;
use super::{uniformized_step, LipschitzBounds, MeanFieldModel};
use crate::error::{Error, Result};
use crate::simplex::MAX_STATES;
use compile::uses_slots;
use spec::{check_probs, Spec};

mod checks;
mod compile;
mod lipschitz;
mod spec;

/// The kind of dynamics.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Kind {
    /// μ' = Φ(μ), one formula per state.
    Map,
    /// μ' = μP(μ).
    Kernel,
    /// A continuous-time chain with rates R(μ), one step of length Δt.
    Rates,
}

/// What the command line may change in a declared model.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DeclaredOverrides {
    /// `--dt` (kind rates, or the time unit of `discount`).
    pub dt: Option<f64>,
    /// `--gamma` (per step).
    pub gamma: Option<f64>,
    /// `--scheme` (kind rates).
    pub scheme: Option<Scheme>,
    /// Other probabilities for the same noise outcomes (`--eval-noise`).
    pub noise_probs: Option<Vec<f64>>,
}

/// A model file's `[robust]` section (proofs/robust.md R8): the Wasserstein-q ball of radius m
/// around the noise law that robust commands use unless `--radius`, `--order`, `--ground` or
/// `--lambda-grid` override it (checked at load: m ≥ 0, q ≥ 1, `ground` a noise parameter,
/// `metric` a metric on the K outcomes; a model without common noise only radius 0).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RobustDecl {
    /// `radius`, m ≥ 0 (default 0: the nominal problem).
    pub radius: f64,
    /// `order`, q ≥ 1 (default 1).
    pub order: f64,
    /// `ground`: the noise parameter whose values x give d(e, e') = |x_e − x_e'|.
    pub ground: Option<String>,
    /// `metric`: an explicit ground metric, row-major K × K.
    pub metric: Option<Vec<f64>>,
    /// `lambda_grid`: the dual's λ rule as [`crate::exact::robust::LambdaRule::parse`] reads it.
    pub lambda_grid: Option<String>,
}

/// The largest |Ã| a model file may declare.
pub const MAX_FEEDBACKS: usize = 65_536;
/// The largest |Ã|·K (feedbacks times noise outcomes).
pub const MAX_FEEDBACK_OUTCOMES: usize = 65_536;
/// The largest number of compiled programs (|Ã|·K times the formulas of the dynamics).
pub const MAX_PROGRAMS: usize = 1 << 21;
/// The check grid's resolution (lowered until its points times |Ã|·K are at most
/// [`CHECK_BUDGET`]).
pub const CHECK_GRID: usize = 8;
/// The most (point, ã, e) evaluations of the load-time checks.
pub const CHECK_BUDGET: u64 = 4_000_000;
// the exit rate's refinement (checks.rs) treats a cover over the simplex grid's own cap as over
// its budget of 4 × CHECK_BUDGET evaluations: true while the cap is at least that
const _: () = assert!(crate::simplex::MAX_POINTS >= 4 * CHECK_BUDGET);
/// A probability or rate below −this at a check point is an error (rounding of `1 − x` forms
/// stays far above it).
pub const NEG_TOL: f64 = 1e-12;
/// A kernel row or map output whose sum is off 1 by more than this is an error.
pub const SUM_TOL: f64 = 1e-9;

/// A declared model, compiled and checked (see the module docs).
#[derive(Debug, Clone)]
pub struct Declared {
    spec: Spec,
    d: usize,
    gamma: f64,
    options: Vec<usize>,
    n_feedbacks: usize,
    n_noise: usize,
    /// Whether the reward uses noise parameters (then it is the expectation over outcomes).
    reward_noisy: bool,
    /// progs[(j·K + e)·F + f]: formula f under (ã_j, e).
    progs: Vec<Program>,
    /// rewards[j·K_r + e]: the reward program under (ã_j, e) (K_r = K if noisy, else 1).
    rewards: Vec<Program>,
    /// Kernel and rates: (from, to) of each formula.
    pairs: Vec<(usize, usize)>,
    /// Rates (Euler): for each state y, the formulas whose flow enters (true) or leaves (false) y,
    /// inflows by source then outflows by destination.
    plan: Vec<Vec<(usize, bool)>>,
    /// The same plan flattened: (flow, inflow) entries, state y's in plan_flat[plan_at[y]..plan_at[y+1]].
    plan_flat: Vec<(usize, f64)>,
    plan_at: Vec<usize>,
    /// Per (ã, e) of an Euler rates model: the flows whose rate is a constant, (flow, rate,
    /// source), evaluated without dispatch; the others through their programs.
    const_flows: Vec<Vec<(usize, f64, usize)>>,
    var_flows: Vec<Vec<usize>>,
    quadratic: bool,
    /// The first formula (key) that is discontinuous in μ, if any.
    discontinuous: Option<String>,
    reward_range: (f64, f64),
    check_grid: usize,
    /// The certified sup of the exit rate (rates), for reports.
    max_exit_rate: Option<f64>,
    lipschitz: OnceLock<LipschitzBounds>,
}

fn merr(origin: &str, key: &str, message: impl Into<String>) -> Error {
    Error::Model {
        path: origin.to_string(),
        key: key.to_string(),
        message: message.into(),
    }
}

impl Declared {
    /// Reads, checks and compiles a model file.
    pub fn load(path: &Path) -> Result<Declared> {
        Self::load_with(path, &DeclaredOverrides::default())
    }

    /// [`Declared::load`] with command-line overrides.
    pub fn load_with(path: &Path, o: &DeclaredOverrides) -> Result<Declared> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io("read", path, e))?;
        Self::from_toml_with(&text, &path.display().to_string(), o)
    }

    /// Parses, checks and compiles model-file text; `origin` names it in errors.
    pub fn from_toml(text: &str, origin: &str) -> Result<Declared> {
        Self::from_toml_with(text, origin, &DeclaredOverrides::default())
    }

    /// [`Declared::from_toml`] with overrides.
    pub fn from_toml_with(text: &str, origin: &str, o: &DeclaredOverrides) -> Result<Declared> {
        let spec = Spec::parse(text, origin)?;
        Self::build(spec, o)
    }

    /// The same model with discount γ per step (the compiled programs, the checks and any
    /// Lipschitz bounds already computed are shared: none depends on γ).
    pub fn with_gamma(&self, gamma: f64) -> Result<Declared> {
        crate::error::check_open("gamma", gamma, 0.0, 1.0)?;
        let mut m = self.clone();
        m.gamma = gamma;
        m.spec.gamma = Some(gamma);
        m.spec.discount = None;
        Ok(m)
    }

    /// The same model under other probabilities of the same noise outcomes (`--eval-noise`).
    pub fn with_noise_probs(&self, probs: &[f64]) -> Result<Declared> {
        Self::build(
            self.spec.clone(),
            &DeclaredOverrides {
                noise_probs: Some(probs.to_vec()),
                ..Default::default()
            },
        )
    }

    fn build(mut spec: Spec, o: &DeclaredOverrides) -> Result<Declared> {
        let origin = spec.origin.clone();
        let o_err = |key: &str, m: String| merr(&origin, key, m);
        if let Some(dt) = o.dt {
            if spec.kind != Kind::Rates && spec.discount.is_none() {
                return Err(Error::range(
                    "dt",
                    dt,
                    "no Δt for this model: its kind is not rates and it gives gamma per step",
                ));
            }
            spec.dt = dt;
            spec.dt_given = true;
        }
        if let Some(s) = o.scheme {
            if spec.kind != Kind::Rates {
                return Err(Error::unknown(
                    "scheme",
                    "for this model",
                    "none: only kind = \"rates\" has a scheme",
                ));
            }
            spec.scheme = s;
        }
        if let Some(p) = &o.noise_probs {
            if p.len() != spec.probs.len() {
                return Err(Error::range(
                    "eval-noise",
                    p.len(),
                    format!(
                        "{} probabilities, one per noise outcome of {}",
                        spec.probs.len(),
                        spec.origin
                    ),
                ));
            }
            check_probs("--eval-noise", "eval-noise", p)?;
            spec.probs = p.clone();
        }
        if !(spec.dt > 0.0 && spec.dt.is_finite()) {
            return Err(o_err(
                "dynamics.dt",
                format!("{} is out of range: allowed (0, ∞), finite", spec.dt),
            ));
        }
        if spec.discount.is_some() && spec.kind != Kind::Rates && !spec.dt_given {
            return Err(o_err(
                "discount",
                "a discount per unit of time needs dynamics.dt (or give gamma per step)".into(),
            ));
        }
        let gamma = match (o.gamma, spec.gamma, spec.discount) {
            (Some(g), _, _) => crate::error::check_open("gamma", g, 0.0, 1.0)?,
            (None, Some(g), _) => {
                if !(g > 0.0 && g < 1.0) {
                    return Err(o_err(
                        "gamma",
                        format!("{g} is out of range: allowed (0, 1)"),
                    ));
                }
                g
            }
            (None, None, Some(r)) => {
                if !(r > 0.0 && r < 1.0) {
                    return Err(o_err(
                        "discount",
                        format!("{r} is out of range: allowed (0, 1) per unit of time"),
                    ));
                }
                let g = r.powf(spec.dt);
                if !(g > 0.0 && g < 1.0) {
                    return Err(o_err(
                        "dynamics.dt",
                        format!(
                            "{} gives γ = {r}^Δt = {g} in f64: allowed a Δt with γ in (0, 1)",
                            spec.dt
                        ),
                    ));
                }
                g
            }
            (None, None, None) => unreachable!("checked at parse"),
        };
        let d = spec.states.len();
        let options: Vec<usize> = spec
            .actions
            .iter()
            .map(|a| a.first().map_or(1, |(_, v)| v.len()))
            .collect();
        let n_feedbacks = options
            .iter()
            .try_fold(1usize, |acc, &k| acc.checked_mul(k).filter(|&n| n <= MAX_FEEDBACKS))
            .ok_or_else(|| {
                o_err("actions", format!("|Ã| = the product of the option counts {options:?} exceeds {MAX_FEEDBACKS}"))
            })?;
        let k = spec.probs.len();
        if n_feedbacks * k > MAX_FEEDBACK_OUTCOMES {
            return Err(o_err(
                "noise",
                format!("|Ã|·K = {n_feedbacks}·{k} exceeds {MAX_FEEDBACK_OUTCOMES}"),
            ));
        }
        let nf = spec.formulas.len();
        if n_feedbacks * k * nf > MAX_PROGRAMS {
            return Err(o_err(
                "dynamics",
                format!(
                    "|Ã|·K·(formulas) = {} exceeds {MAX_PROGRAMS}",
                    n_feedbacks * k * nf
                ),
            ));
        }
        let n_params = spec.params.len();
        let noise_lo = d + n_params;
        let noise_hi = noise_lo + spec.noise.len();
        let reward_noisy = uses_slots(&spec.reward.expr, noise_lo, noise_hi);
        let mut m = Declared {
            d,
            gamma,
            n_feedbacks,
            n_noise: k,
            reward_noisy,
            progs: Vec::new(),
            rewards: Vec::new(),
            pairs: Vec::new(),
            plan: vec![Vec::new(); d],
            plan_flat: Vec::new(),
            plan_at: vec![0],
            const_flows: Vec::new(),
            var_flows: Vec::new(),
            quadratic: false,
            discontinuous: None,
            reward_range: (0.0, 0.0),
            check_grid: CHECK_GRID,
            max_exit_rate: None,
            lipschitz: OnceLock::new(),
            options,
            spec,
        };
        m.compile()?;
        m.analyse();
        m.check()?;
        Ok(m)
    }

    /// The model's name.
    pub fn name(&self) -> &str {
        &self.spec.name
    }

    /// The noise parameters: each name with its value per common-noise outcome (`[noise]`).
    pub fn noise_params(&self) -> &[(String, Vec<f64>)] {
        &self.spec.noise
    }

    /// The `[robust]` section, if the file declares one.
    pub fn robust(&self) -> Option<&RobustDecl> {
        self.spec.robust.as_ref()
    }

    /// The file it was read from.
    pub fn origin(&self) -> &str {
        &self.spec.origin
    }

    /// The kind of dynamics.
    pub fn kind(&self) -> Kind {
        self.spec.kind
    }

    /// The number of options of each state.
    pub fn options(&self) -> &[usize] {
        &self.options
    }

    /// The check grid's resolution m of the load-time checks.
    pub fn check_grid(&self) -> usize {
        self.check_grid
    }

    /// The certified upper bound on the largest exit rate over the simplex (kind rates).
    pub fn max_exit_rate(&self) -> Option<f64> {
        self.max_exit_rate
    }

    /// Whether the file gives a cost (the reward is its negative).
    pub fn is_cost(&self) -> bool {
        self.spec.reward_is_cost
    }

    /// The key of the first formula that is discontinuous in μ (a comparison on μ), if any.
    pub fn discontinuous(&self) -> Option<&str> {
        self.discontinuous.as_deref()
    }

    /// The generator R(μ) of a `rates` model for one (ã, e): the programs' off-diagonal rates,
    /// the diagonal minus their row sums (row-major, the first d² entries).
    fn generator(&self, progs: &[Program], mu: &[f64]) -> [f64; MAX_STATES * MAX_STATES] {
        let d = self.d;
        let mut r = [0.0; MAX_STATES * MAX_STATES];
        for (p, &(x, y)) in progs.iter().zip(&self.pairs) {
            r[x * d + y] = p.eval(mu);
        }
        for x in 0..d {
            let s: f64 = r[x * d..x * d + d].iter().sum();
            r[x * d + x] = -s;
        }
        r
    }
}

impl MeanFieldModel for Declared {
    fn n_states(&self) -> usize {
        self.d
    }
    fn n_actions(&self) -> usize {
        self.options.iter().copied().max().unwrap_or(1)
    }
    fn n_feedbacks(&self) -> usize {
        self.n_feedbacks
    }
    fn noise_probs(&self) -> &[f64] {
        &self.spec.probs
    }
    fn gamma(&self) -> f64 {
        self.gamma
    }
    #[inline]
    fn step(&self, mu: &[f64], feedback: usize, e: usize, out: &mut [f64]) {
        let d = self.d;
        let nf = self.pairs.len();
        let base = (feedback * self.n_noise + e) * nf;
        let progs = &self.progs[base..base + nf];
        match self.spec.kind {
            Kind::Map => {
                for (o, p) in out[..d].iter_mut().zip(progs) {
                    *o = p.eval(mu);
                }
            }
            Kind::Kernel => {
                out[..d].fill(0.0);
                for (p, &(x, y)) in progs.iter().zip(&self.pairs) {
                    out[y] += mu[x] * p.eval(mu);
                }
            }
            Kind::Rates if self.spec.scheme == Scheme::Euler => {
                let mut small = [0.0f64; 16];
                let mut big = Vec::new();
                let flow: &mut [f64] = if nf <= 16 {
                    &mut small[..nf]
                } else {
                    big.resize(nf, 0.0);
                    &mut big
                };
                let je = feedback * self.n_noise + e;
                for &(f, r, x) in &self.const_flows[je] {
                    flow[f] = r * mu[x];
                }
                for &f in &self.var_flows[je] {
                    flow[f] = progs[f].eval(mu) * mu[self.pairs[f].0];
                }
                let dt = self.spec.dt;
                for y in 0..d {
                    // ±flow by a sign factor: −1·x = −x and a + (−x) = a − x exactly, so the
                    // bits are those of the branching sum, without the branches
                    let plan = &self.plan_flat[self.plan_at[y]..self.plan_at[y + 1]];
                    let mut acc = match plan.first() {
                        Some(&(f, sg)) => sg * flow[f],
                        None => 0.0,
                    };
                    for &(f, sg) in &plan[1.min(plan.len())..] {
                        acc += sg * flow[f];
                    }
                    out[y] = mu[y] + dt * acc;
                }
            }
            Kind::Rates => {
                let r = self.generator(progs, mu);
                uniformized_step(&mu[..d], &r[..d * d], self.spec.dt, out);
            }
        }
    }
    #[inline]
    fn reward(&self, mu: &[f64], feedback: usize) -> f64 {
        let one = |p: &Program| {
            let v = p.eval(mu);
            let v = if self.spec.reward_is_cost { -v } else { v };
            if self.spec.kind == Kind::Rates {
                self.spec.dt * v
            } else {
                v
            }
        };
        if !self.reward_noisy {
            return one(&self.rewards[feedback]);
        }
        let k = self.n_noise;
        let mut acc = 0.0;
        for e in 0..k {
            acc += self.spec.probs[e] * one(&self.rewards[feedback * k + e]);
        }
        acc
    }
    fn reward_bound(&self) -> f64 {
        self.reward_range.0.abs().max(self.reward_range.1.abs())
    }
    fn reward_range(&self) -> (f64, f64) {
        self.reward_range
    }
    fn is_quadratic(&self) -> bool {
        self.quadratic
    }
    fn dt(&self) -> f64 {
        self.spec.dt
    }
    fn state_names(&self) -> Vec<String> {
        self.spec.states.clone()
    }
    fn standard_starts(&self) -> Vec<Vec<f64>> {
        if let Some(s) = &self.spec.starts {
            return s.clone();
        }
        let d = self.d;
        let mut v = vec![vec![1.0 / d as f64; d]];
        for k in 0..d {
            let mut e = vec![0.0; d];
            e[k] = 1.0;
            v.push(e);
        }
        v
    }
    fn actions_of(&self, mut feedback: usize, out: &mut [usize]) {
        for (slot, &n) in out.iter_mut().zip(&self.options).rev() {
            *slot = feedback % n;
            feedback /= n;
        }
    }
    fn feedback_params(&self, feedback: usize) -> Vec<(String, f64)> {
        let mut a = vec![0; self.d];
        self.actions_of(feedback, &mut a);
        let mut out = Vec::new();
        for (x, acts) in self.spec.actions.iter().enumerate() {
            for (k, vals) in acts {
                out.push((format!("{}.{k}", self.spec.states[x]), vals[a[x]]));
            }
        }
        out
    }
    fn agent_kernel(&self, mu: &[f64], feedback: usize, e: usize, out: &mut [f64]) -> bool {
        let d = self.d;
        let nf = self.pairs.len();
        let base = (feedback * self.n_noise + e) * nf;
        let progs = &self.progs[base..base + nf];
        match self.spec.kind {
            Kind::Map => false,
            Kind::Kernel => {
                out[..d * d].fill(0.0);
                for (p, &(x, y)) in progs.iter().zip(&self.pairs) {
                    out[x * d + y] = p.eval(mu);
                }
                true
            }
            Kind::Rates => {
                let r = self.generator(progs, mu);
                super::kernel_of_generator(
                    &r[..d * d],
                    self.spec.dt,
                    self.spec.scheme == Scheme::Expm,
                    &mut out[..d * d],
                );
                true
            }
        }
    }
    fn lipschitz_bounds(&self) -> Option<LipschitzBounds> {
        if self.quadratic {
            return None;
        }
        Some(
            self.lipschitz
                .get_or_init(|| self.compute_lipschitz())
                .clone(),
        )
    }
}
