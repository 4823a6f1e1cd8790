//! The finite population the mean field approximates: N agents, each in a state of S, under one
//! feedback ã chosen by the planner from the *empirical* distribution μ^N_t (paper §2: the
//! mean-field MDP is the N → ∞ limit of this system). At each step the common noise e is drawn once
//! and shared; an agent in x moves by row x of the per-agent kernel P^{ã,e}(μ^N_t)
//! ([`MeanFieldModel::agent_kernel`]); the reward is f̃(μ^N_t, ã).
//!
//! Agents in one state share one row, so the next counts are, per state x, a multinomial of the
//! c_x agents there over the row: drawn exactly as a chain of binomials (rand_distr's BTPE
//! binomial), O(|S|²) per step whatever N. `tests/suite/population.rs` checks the law of the counts
//! against a literal per-agent simulation and against the exact law.
//!
//! [`evaluate`] compares the N-agent value J^N with the mean-field value J of the same policy,
//! path by path with common random numbers (the same noise outcomes drive both systems), for a
//! list of N: the error J^N − J and its 95% interval, sup_t E‖μ^N_t − μ_t‖₁, and the fitted
//! log–log slopes of the bias |J^N − J| and of the spread of J^N in N (expected −1 and −½ for
//! smooth dynamics; proofs/population.md).
//!
//! Learners train on agents through [`PopulationSimulator`] (a `Simulator`: tabular learners) and
//! [`RelaxedPopulationSimulator`] (a `ContinuousSimulator` over the relaxed view: DDPG); the
//! swarm's particle system is [`particles`].

pub mod normal;
pub mod particles;

/// `mfrl population`'s default number of paths per N (finite models).
pub const DEFAULT_PATHS: usize = 200;
/// `mfrl population`'s default horizon, in units of time (finite models).
pub const DEFAULT_HORIZON: f64 = 10.0;

use rand::SeedableRng;
use rand_distr::{Binomial, Distribution};
use rand_pcg::Pcg64;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{check_distribution, Error, Result};
use crate::model::{sample_outcome, Feedback, MeanFieldModel, Policy};
use crate::simplex::MAX_STATES;
use crate::stats::{summarise, t975};

/// The largest population: counts stay exact in f64 (2⁵³) and the binomial's n in u64.
pub const MAX_AGENTS: u64 = 1 << 50;

/// The counts of N agents nearest to N·μ (largest remainders; they sum to N).
pub fn counts_of(mu: &[f64], agents: u64) -> Vec<u64> {
    let n = agents as f64;
    // μ on the simplex to the input check's tolerance: normalised, so the floors cannot exceed N
    let total: f64 = mu.iter().map(|m| m.max(0.0)).sum();
    let mu: Vec<f64> = mu.iter().map(|m| m.max(0.0) / total).collect();
    let mut c: Vec<u64> = mu.iter().map(|m| (m * n).floor().max(0.0) as u64).collect();
    // rounding of m·N can still put the floors one over: take it from the largest count
    while c.iter().sum::<u64>() > agents {
        let i = (0..c.len()).max_by_key(|&i| c[i]).expect("d ≥ 2");
        c[i] -= 1;
    }
    let mut left = agents.saturating_sub(c.iter().sum());
    let mut rem: Vec<(f64, usize)> = mu
        .iter()
        .enumerate()
        .map(|(i, m)| (m * n - (m * n).floor(), i))
        .collect();
    // largest remainder first, lower index on ties
    rem.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    for &(_, i) in rem.iter().cycle() {
        if left == 0 {
            break;
        }
        c[i] += 1;
        left -= 1;
    }
    c
}

/// The N-agent system of a model: checked once, then stepped by [`Population::step`].
pub struct Population<'a, M: ?Sized> {
    model: &'a M,
    agents: u64,
}

impl<'a, M: MeanFieldModel + ?Sized> Population<'a, M> {
    /// N = `agents` agents of `model`; an error for N outside 1..=[`MAX_AGENTS`] or a model
    /// without per-agent dynamics (a `map` model).
    pub fn new(model: &'a M, agents: u64) -> Result<Self> {
        if agents == 0 || agents > MAX_AGENTS {
            return Err(Error::range(
                "agents",
                agents,
                format!("1 ≤ N ≤ 2⁵⁰ = {MAX_AGENTS} (counts exact in floating point)"),
            ));
        }
        let d = model.n_states();
        let mut k = [0.0; MAX_STATES * MAX_STATES];
        let centre = vec![1.0 / d as f64; d];
        if !model.agent_kernel(&centre, 0, 0, &mut k[..d * d]) {
            return Err(Error::unknown(
                "model",
                "a population-level map",
                "a model of agents (kind kernel or rates, cyber, random): a `map` model gives the \
                 next distribution of the population, not the moves of its agents, so it has no \
                 N-agent system",
            ));
        }
        Ok(Population { model, agents })
    }

    /// N.
    pub fn agents(&self) -> u64 {
        self.agents
    }

    /// One step from `counts` under feedback `feedback` and noise outcome `e`: the next counts
    /// into `out`; returns the reward f̃(μ^N, ã) at the counts before the step.
    pub fn step(
        &self,
        counts: &[u64],
        feedback: usize,
        e: usize,
        rng: &mut Pcg64,
        out: &mut [u64],
    ) -> f64 {
        let d = self.model.n_states();
        let n = self.agents as f64;
        let mut mu = [0.0; MAX_STATES];
        for (m, &c) in mu.iter_mut().zip(counts) {
            *m = c as f64 / n;
        }
        let mut k = [0.0; MAX_STATES * MAX_STATES];
        self.model
            .agent_kernel(&mu[..d], feedback, e, &mut k[..d * d]);
        move_agents(&counts[..d], &k[..d * d], rng, &mut out[..d]);
        self.model.reward(&mu[..d], feedback)
    }
}

/// The next counts into `out` (zeroed first): the `counts[x]` agents in x move by row x of the
/// row-major kernel `k`, one multinomial per state.
fn move_agents(counts: &[u64], k: &[f64], rng: &mut Pcg64, out: &mut [u64]) {
    let d = counts.len();
    out.fill(0);
    for x in 0..d {
        multinomial_into(counts[x], &k[x * d..(x + 1) * d], rng, out);
    }
}

/// Adds a multinomial draw of `n` trials over the probabilities `row` to `out` (a chain of
/// binomials: the count in y given the counts before it is Binomial(left, p_y / mass left)).
/// Entries are clamped to [0, 1]: an Euler row may carry rounding of order 1e-17 below 0.
pub fn multinomial_into(n: u64, row: &[f64], rng: &mut Pcg64, out: &mut [u64]) {
    let mut left = n;
    let mut mass = 1.0f64;
    let last = row.len() - 1;
    for (y, &p) in row.iter().enumerate() {
        if left == 0 {
            return;
        }
        if y == last {
            out[y] += left;
            return;
        }
        let p = p.clamp(0.0, 1.0);
        let q = if mass > 0.0 {
            (p / mass).clamp(0.0, 1.0)
        } else {
            1.0
        };
        let k = if q >= 1.0 {
            left
        } else if q <= 0.0 {
            0
        } else {
            Binomial::new(left, q).expect("q in (0, 1)").sample(rng)
        };
        out[y] += k;
        left -= k;
        mass -= p;
    }
}

/// Settings of [`evaluate`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PopulationSettings {
    /// The population sizes N.
    pub agents: Vec<u64>,
    /// Paths per N.
    pub paths: usize,
    /// The horizon in units of time (round(T/Δt) steps).
    pub horizon: f64,
    /// The seed: path p of size N is seeded from (seed, N, p), the noise of path p from (seed, p).
    pub seed: u64,
}

/// A slope with its 95% interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Slope {
    /// The least-squares slope of log y against log N.
    pub value: f64,
    /// The 95% interval (for [`fit_slope`] value ± t_{0.975, k−2}·(its standard error)); an end is
    /// null where the interval is unbounded on that side (for [`fit_power`]: it reaches the end of
    /// the searched range of exponents, which is no interval end); None with fewer than three N.
    pub ci95: Option<[Option<f64>; 2]>,
}

impl Slope {
    /// The interval when both of its ends are finite.
    pub fn interval(&self) -> Option<[f64; 2]> {
        match self.ci95 {
            Some([Some(a), Some(b)]) => Some([a, b]),
            _ => None,
        }
    }

    /// "value [lo, hi]", an unbounded end as −∞ or +∞.
    pub fn text(&self) -> String {
        match self.ci95 {
            None => format!("{:.3}", self.value),
            Some([a, b]) => format!(
                "{:.3} [{}, {}]",
                self.value,
                a.map_or("−∞".into(), |x| format!("{x:.3}")),
                b.map_or("+∞".into(), |x| format!("{x:.3}"))
            ),
        }
    }
}

/// One population size.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PopulationRow {
    /// N.
    pub agents: u64,
    /// J^N: the mean over paths of the discounted reward of the N-agent system.
    pub value: f64,
    /// Its standard error.
    pub std_error: f64,
    /// Its 95% interval.
    pub ci95: [f64; 2],
    /// J^N − J (the paired mean over paths).
    pub error: f64,
    /// The 95% interval of the error.
    pub error_ci95: [f64; 2],
    /// The spread: the standard deviation over paths of J^N − J (the N agents' fluctuation
    /// around the mean field under the same noise; without common noise, that of J^N).
    pub spread: f64,
    /// sup_t E‖μ^N_t − μ_t‖₁.
    pub flow_l1: f64,
    /// Paths.
    pub paths: usize,
    /// Seconds.
    pub seconds: f64,
    /// The swarm: the L¹ distance to m_h of the histogram averaged over the second half and over
    /// the paths (the particle law's own distance, sampling noise averaged out).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub average_l1: Option<f64>,
    /// The swarm: the Miller–Madow prediction −(N_p − 1)/(2N) of the histogram entropy's bias in
    /// the average reward (particles independent under a control that does not depend on M).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub entropy_bias: Option<f64>,
}

impl PopulationRow {
    /// The standard error of `error`, from its 95% interval.
    pub fn std_error_of_error(&self) -> f64 {
        let h = 0.5 * (self.error_ci95[1] - self.error_ci95[0]);
        h / t975(self.paths.saturating_sub(1).max(1))
    }
}

/// What [`evaluate`] measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PopulationReport {
    /// J = V^π(μ₀) on the mean-field flow over the same horizon (the mean over the noise paths).
    pub mean_field_value: f64,
    /// The Monte-Carlo standard error of `mean_field_value` over the noise paths (0 without common
    /// noise, where every path is the same flow; 0 for the swarm's J_h, a deterministic solve).
    #[serde(default)]
    pub mean_field_std_error: f64,
    /// One row per N.
    pub rows: Vec<PopulationRow>,
    /// The slope of |J^N − J| in N (expected about −1 for smooth dynamics): the power law
    /// c·N^b fitted to the errors weighted by their standard errors ([`fit_power`]).
    pub bias_slope: Option<Slope>,
    /// The unweighted least-squares slope of log|J^N − J| on log N ([`fit_slope`]; a point whose
    /// error is near 0 by chance pulls it).
    #[serde(default)]
    pub bias_slope_loglog: Option<Slope>,
    /// The slope of the spread (of J^N − J) in N (expected −½).
    pub spread_slope: Option<Slope>,
    /// Steps of the horizon.
    pub steps: usize,
    /// The initial distribution.
    pub init: Vec<f64>,
    /// The swarm's particle system: how it was run (then `mean_field_value` is J_h).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub particles: Option<particles::ParticleInfo>,
}

pub(crate) fn seed_of(parts: &[u64]) -> u64 {
    crate::model::stream_seed(parts)
}

fn index_of(fb: Feedback, what: &str) -> Result<usize> {
    match fb {
        Feedback::Index(j) => Ok(j),
        Feedback::Vector(_) => Err(Error::unknown(
            "policy",
            what,
            "a policy of feedback indices (a finite model)",
        )),
    }
}

/// One path: (J^N, J, ‖μ^N_t − μ_t‖₁ for t = 0..steps).
fn path<M: MeanFieldModel + ?Sized>(
    pop: &Population<'_, M>,
    policy: &dyn Policy,
    init: &[f64],
    steps: usize,
    seed: u64,
    p: u64,
) -> Result<(f64, f64, Vec<f64>)> {
    let m = pop.model;
    let d = m.n_states();
    let g = m.gamma();
    let mut noise = Pcg64::seed_from_u64(seed_of(&[seed, p]));
    let mut agents = Pcg64::seed_from_u64(seed_of(&[seed, pop.agents, p]));
    let mut c = counts_of(init, pop.agents);
    let mut c2 = vec![0u64; d];
    let mut mu = init.to_vec();
    let mut mu2 = vec![0.0; d];
    let (mut jn, mut j, mut disc) = (0.0, 0.0, 1.0);
    let mut l1 = Vec::with_capacity(steps + 1);
    let n = pop.agents as f64;
    let l1_of = |c: &[u64], mu: &[f64]| -> f64 {
        c.iter()
            .zip(mu)
            .map(|(&ci, &m)| (ci as f64 / n - m).abs())
            .sum()
    };
    for _ in 0..steps {
        l1.push(l1_of(&c, &mu));
        let e = sample_outcome(m.noise_probs(), &mut noise);
        let emp: Vec<f64> = c.iter().map(|&ci| ci as f64 / n).collect();
        let a_n = index_of(policy.feedback(&emp), "a vector feedback")?;
        let a = index_of(policy.feedback(&mu), "a vector feedback")?;
        jn += disc * pop.step(&c, a_n, e, &mut agents, &mut c2);
        j += disc * m.reward(&mu, a);
        m.step(&mu, a, e, &mut mu2);
        std::mem::swap(&mut c, &mut c2);
        std::mem::swap(&mut mu, &mut mu2);
        disc *= g;
    }
    l1.push(l1_of(&c, &mu));
    Ok((jn, j, l1))
}

/// J on noise path p alone (the same noise draws as [`path`]).
fn mean_field_path<M: MeanFieldModel + ?Sized>(
    m: &M,
    policy: &dyn Policy,
    init: &[f64],
    steps: usize,
    seed: u64,
    p: u64,
) -> Result<f64> {
    let mut noise = Pcg64::seed_from_u64(seed_of(&[seed, p]));
    let mut mu = init.to_vec();
    let mut mu2 = vec![0.0; mu.len()];
    let (mut j, mut disc) = (0.0, 1.0);
    for _ in 0..steps {
        let e = sample_outcome(m.noise_probs(), &mut noise);
        let a = index_of(policy.feedback(&mu), "a vector feedback")?;
        j += disc * m.reward(&mu, a);
        m.step(&mu, a, e, &mut mu2);
        std::mem::swap(&mut mu, &mut mu2);
        disc *= m.gamma();
    }
    Ok(j)
}

/// The least-squares slope of log y on log x with its t-interval.
pub fn fit_slope(points: &[(f64, f64)]) -> Option<Slope> {
    let pts: Vec<(f64, f64)> = points
        .iter()
        .filter(|(x, y)| *x > 0.0 && *y > 0.0 && y.is_finite())
        .map(|(x, y)| (x.ln(), y.ln()))
        .collect();
    let k = pts.len();
    if k < 2 {
        return None;
    }
    let kf = k as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / kf;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / kf;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let b = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>() / sxx;
    let ci95 = (k >= 3).then(|| {
        let a = my - b * mx;
        let sse: f64 = pts.iter().map(|p| (p.1 - a - b * p.0).powi(2)).sum();
        let se = (sse / (kf - 2.0) / sxx).sqrt();
        let h = t975(k - 2) * se;
        [Some(b - h), Some(b + h)]
    });
    Some(Slope { value: b, ci95 })
}

/// The power law e = c·N^b fitted to signed errors e_i with standard errors se_i (weighted least
/// squares, the Monte-Carlo error being additive on e, not on log|e|): for each b the best c is
/// linear, so χ²(b) = min_c Σ((e_i − c·N_i^b)/se_i)² is profiled over b ∈ [−4, 2] (a grid of 0.001,
/// then refined). The interval is {b : χ²(b) ≤ χ²_min + 3.84·s²}, s² = max(1, χ²_min/(k − 2))
/// (the profile-likelihood 95% interval, widened when the points scatter more than their errors
/// say); an interval end at −4 or 2 means unbounded on that side. Unlike a log–log fit of |e|, a point whose error is within its noise of 0 cannot pull
/// the slope. None with fewer than three points or a zero standard error.
pub fn fit_power(points: &[(f64, f64, f64)]) -> Option<Slope> {
    let pts: Vec<(f64, f64, f64)> = points
        .iter()
        .copied()
        .filter(|(n, e, se)| *n > 0.0 && e.is_finite() && se.is_finite() && *se > 0.0)
        .collect();
    if pts.len() < 3 || pts.len() < points.len() {
        return None;
    }
    let chi2 = |b: f64| {
        let (mut num, mut den) = (0.0, 0.0);
        for &(n, e, se) in &pts {
            let x = n.powf(b) / se;
            num += x * e / se;
            den += x * x;
        }
        let c = num / den;
        pts.iter()
            .map(|&(n, e, se)| ((e - c * n.powf(b)) / se).powi(2))
            .sum::<f64>()
    };
    let grid: Vec<f64> = (0..=6000).map(|i| -4.0 + i as f64 * 1e-3).collect();
    let vals: Vec<f64> = grid.iter().map(|&b| chi2(b)).collect();
    let (imin, &min) = vals.iter().enumerate().min_by(|a, b| a.1.total_cmp(b.1))?;
    // golden-section refinement inside the neighbouring grid cells
    let (mut lo, mut hi) = (
        grid[imin.saturating_sub(1)],
        grid[(imin + 1).min(grid.len() - 1)],
    );
    let g = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..60 {
        let (x1, x2) = (hi - g * (hi - lo), lo + g * (hi - lo));
        if chi2(x1) < chi2(x2) {
            hi = x2;
        } else {
            lo = x1;
        }
    }
    let b = 0.5 * (lo + hi);
    let min = chi2(b).min(min);
    let s2 = (min / (pts.len() - 2) as f64).max(1.0);
    let cut = min + 3.84 * s2;
    // the connected set around the minimum where χ² ≤ cut; an end that reaches the end of the
    // searched range [−4, 2] is unbounded on that side (null), not an interval end
    let (mut lo_i, mut hi_i) = (imin, imin);
    while lo_i > 0 && vals[lo_i - 1] <= cut {
        lo_i -= 1;
    }
    while hi_i + 1 < vals.len() && vals[hi_i + 1] <= cut {
        hi_i += 1;
    }
    let ci95 = Some([
        (lo_i > 0).then_some(grid[lo_i]),
        (hi_i + 1 < vals.len()).then_some(grid[hi_i]),
    ]);
    Some(Slope { value: b, ci95 })
}

/// Checks the settings (before any work).
pub fn check_settings<M: MeanFieldModel + ?Sized>(
    model: &M,
    init: &[f64],
    s: &PopulationSettings,
) -> Result<usize> {
    check_distribution("init", init, model.n_states())?;
    if s.agents.is_empty() {
        return Err(Error::range("agents", "[]", "a non-empty list of N ≥ 1"));
    }
    for &n in &s.agents {
        Population::new(model, n)?;
    }
    if s.paths == 0 {
        return Err(Error::range("paths", 0, "≥ 1"));
    }
    let steps = crate::model::horizon_steps(s.horizon, model.dt())?;
    crate::resources::check_memory(
        "horizon",
        s.horizon,
        (steps as u64 + 1) * 8 * s.paths.min(1 << 20) as u64,
        "the flow distances of every path",
    )?;
    Ok(steps)
}

/// J^N against J for each N of `s` (paths in parallel; the same bits for any number of threads).
/// `done` receives each row as it finishes (for a resumable `--out`); rows already in `have` are
/// reused, not recomputed.
pub fn evaluate<M: MeanFieldModel + ?Sized>(
    model: &M,
    policy: &dyn Policy,
    init: &[f64],
    s: &PopulationSettings,
    have: &[PopulationRow],
    done: &mut dyn FnMut(&PopulationRow) -> Result<()>,
) -> Result<PopulationReport> {
    let steps = check_settings(model, init, s)?;
    // the mean-field value over the same noise paths (the flow does not depend on N)
    let mf: Vec<f64> = (0..s.paths as u64)
        .into_par_iter()
        .map(|p| mean_field_path(model, policy, init, steps, s.seed, p))
        .collect::<Result<_>>()?;
    let mean_field_value = summarise(&mf).mean;
    // without common noise every path is the same flow: no Monte-Carlo error
    let mean_field_std_error = if model.noise_probs().len() > 1 {
        std_dev(&mf, mean_field_value) / (mf.len() as f64).sqrt()
    } else {
        0.0
    };
    let bar = pending_bar(&s.agents, s.paths, have, "population paths");
    let mut rows = Vec::new();
    for &n in &s.agents {
        if let Some(r) = have.iter().find(|r| r.agents == n && r.paths == s.paths) {
            rows.push(r.clone());
            continue;
        }
        let t = std::time::Instant::now();
        let pop = Population::new(model, n)?;
        let res: Vec<(f64, f64, Vec<f64>)> = (0..s.paths as u64)
            .into_par_iter()
            .map(|p| {
                let r = path(&pop, policy, init, steps, s.seed, p);
                bar.inc(1);
                r
            })
            .collect::<Result<_>>()?;
        let vals: Vec<f64> = res.iter().map(|r| r.0).collect();
        let errs: Vec<f64> = res.iter().map(|r| r.0 - r.1).collect();
        let sv = summarise(&vals);
        let se_ = summarise(&errs);
        let sd = std_dev(&vals, sv.mean);
        // the fluctuation of the N agents around the mean field driven by the same noise: with
        // common noise J^N's own spread tends to that of J, this one to 0 like N^(−½)
        let spread = std_dev(&errs, se_.mean);
        let flow_l1 = (0..=steps)
            .map(|t| res.iter().map(|r| r.2[t]).sum::<f64>() / res.len() as f64)
            .fold(0.0, f64::max);
        let row = PopulationRow {
            agents: n,
            value: sv.mean,
            std_error: sd / (vals.len() as f64).sqrt(),
            ci95: sv.ci95.unwrap_or([sv.mean, sv.mean]),
            error: se_.mean,
            error_ci95: se_.ci95.unwrap_or([se_.mean, se_.mean]),
            spread,
            flow_l1,
            paths: s.paths,
            seconds: t.elapsed().as_secs_f64(),
            average_l1: None,
            entropy_bias: None,
        };
        done(&row)?;
        rows.push(row);
    }
    bar.finish_and_clear();
    let mut rep = report_of(mean_field_value, rows, steps, init.to_vec());
    rep.mean_field_std_error = mean_field_std_error;
    Ok(rep)
}

/// A progress bar over the paths still to run (the sizes not already in `have`).
pub(crate) fn pending_bar(
    agents: &[u64],
    paths: usize,
    have: &[PopulationRow],
    what: &str,
) -> indicatif::ProgressBar {
    let left = agents
        .iter()
        .filter(|n| !have.iter().any(|r| r.agents == **n && r.paths == paths))
        .count() as u64;
    crate::progress::bar(left * paths as u64, what)
}

/// The sample standard deviation (0 for one value).
pub(crate) fn std_dev(v: &[f64], mean: f64) -> f64 {
    if v.len() > 1 {
        (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
    } else {
        0.0
    }
}

/// The report of finished rows: the slopes fitted over them.
pub(crate) fn report_of(
    mean_field_value: f64,
    rows: Vec<PopulationRow>,
    steps: usize,
    init: Vec<f64>,
) -> PopulationReport {
    let bias: Vec<(f64, f64)> = rows
        .iter()
        .map(|r| (r.agents as f64, r.error.abs()))
        .collect();
    let spread: Vec<(f64, f64)> = rows.iter().map(|r| (r.agents as f64, r.spread)).collect();
    let weighted: Vec<(f64, f64, f64)> = rows
        .iter()
        .map(|r| (r.agents as f64, r.error, r.std_error_of_error()))
        .collect();
    PopulationReport {
        mean_field_value,
        mean_field_std_error: 0.0,
        bias_slope: fit_power(&weighted),
        bias_slope_loglog: fit_slope(&bias),
        spread_slope: fit_slope(&spread),
        rows,
        steps,
        init,
        particles: None,
    }
}

impl std::fmt::Display for PopulationReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if let Some(p) = &self.particles {
            return p.fmt_report(self, f);
        }
        writeln!(
            f,
            "mean-field value J = {:.10} (± {:.1e}, its Monte-Carlo standard error) over {} steps from {:?}",
            self.mean_field_value, self.mean_field_std_error, self.steps, self.init
        )?;
        writeln!(
            f,
            "{:>10} {:>14} {:>10} {:>12} {:>24} {:>10}",
            "N", "J^N", "std err", "J^N − J", "95% interval", "flow L¹"
        )?;
        for r in &self.rows {
            writeln!(
                f,
                "{:>10} {:>14.8} {:>10.2e} {:>12.3e} [{:>10.3e}, {:>10.3e}] {:>10.3e}",
                r.agents,
                r.value,
                r.std_error,
                r.error,
                r.error_ci95[0],
                r.error_ci95[1],
                r.flow_l1
            )?;
        }
        let sl = |s: &Option<Slope>| s.as_ref().map_or("—".into(), Slope::text);
        writeln!(
            f,
            "slope of |J^N − J| in N: {} (expected ≈ −1); of the spread: {} (expected −½)",
            sl(&self.bias_slope),
            sl(&self.spread_slope)
        )
    }
}

/// [`evaluate`] into a folder: `rows.jsonl` (a line per N as it finishes), `population.csv`,
/// `population.svg` (|J^N − J| and the spread against N, log–log), through the one resumable
/// journal ([`crate::journal`]): the settings, `init`, the model's fingerprint and `identity` (what
/// the caller knows that changes a row: the policy, its grid, the reference, the model file's hash)
/// key the folder; a rerun may add sizes N, and with any other difference it is refused.
pub fn run_to<M: MeanFieldModel + ?Sized>(
    dir: &std::path::Path,
    model: &M,
    policy: &dyn Policy,
    init: &[f64],
    s: &PopulationSettings,
    identity: serde_json::Value,
) -> Result<PopulationReport> {
    let settings = journal_settings(
        serde_json::to_value(s).expect("settings serialise"),
        init,
        serde_json::json!({ "model": crate::journal::fingerprint(model), "run": identity }),
    );
    resumable(dir, settings, &s.agents, &mut |have, done| {
        evaluate(model, policy, init, s, have, done)
    })
}

/// The journal settings of a population run: `settings` without its `agents` (the axis), `init`
/// and `identity`.
pub fn journal_settings(
    settings: serde_json::Value,
    init: &[f64],
    identity: serde_json::Value,
) -> serde_json::Value {
    let mut s = settings;
    if let Some(o) = s.as_object_mut() {
        o.remove("agents");
    }
    serde_json::json!({ "population": s, "init": init, "identity": identity })
}

/// The rows of a population evaluation: what it has already and what it calls with each new row.
pub type RowRun<'a> = dyn FnMut(
        &[PopulationRow],
        &mut dyn FnMut(&PopulationRow) -> Result<()>,
    ) -> Result<PopulationReport>
    + 'a;

/// Checks that `dir` may be resumed with `settings` ([`journal_settings`]) and `agents` (nothing is
/// written): what the CLI calls before it writes `run.json`.
pub fn check_resumable(
    dir: &std::path::Path,
    settings: &serde_json::Value,
    agents: &[u64],
) -> Result<()> {
    crate::journal::Journal::check(
        dir,
        "rows.jsonl",
        "population",
        settings,
        &crate::journal::axes([("agents", serde_json::json!(agents))]),
    )
}

/// A resumable population evaluation into `dir` (see [`run_to`]): `settings`
/// ([`journal_settings`]) key the folder, and the list of N may grow between runs; `run` gets the
/// rows already there and a callback that appends each new row to `rows.jsonl`.
pub fn resumable(
    dir: &std::path::Path,
    settings: serde_json::Value,
    agents: &[u64],
    run: &mut RowRun<'_>,
) -> Result<PopulationReport> {
    let (journal, have) = crate::journal::Journal::open::<PopulationRow>(
        dir,
        "rows.jsonl",
        "population",
        settings,
        crate::journal::axes([("agents", serde_json::json!(agents))]),
    )?;
    let rep = run(&have, &mut |r| journal.append(r))?;
    let opt = |x: Option<f64>| x.map_or(String::new(), |v| v.to_string());
    let mut csv = String::from("agents,value,std_error,ci95_lo,ci95_hi,error,error_ci95_lo,error_ci95_hi,spread,flow_l1,paths,seconds,average_l1,entropy_bias\n");
    for r in &rep.rows {
        csv += &format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            r.agents,
            r.value,
            r.std_error,
            r.ci95[0],
            r.ci95[1],
            r.error,
            r.error_ci95[0],
            r.error_ci95[1],
            r.spread,
            r.flow_l1,
            r.paths,
            r.seconds,
            opt(r.average_l1),
            opt(r.entropy_bias)
        );
    }
    let cp = dir.join("population.csv");
    std::fs::write(&cp, csv).map_err(|e| Error::io("write", &cp, e))?;
    use crate::plot::{draw, Figure, Series};
    let bias = Series {
        name: "|J^N − J| (95% interval of J^N − J)".into(),
        points: rep
            .rows
            .iter()
            .map(|r| (r.agents as f64, r.error.abs()))
            .collect(),
        intervals: rep
            .rows
            .iter()
            .map(|r| {
                let (a, b) = (r.error_ci95[0].abs(), r.error_ci95[1].abs());
                let lo = if r.error_ci95[0] <= 0.0 && r.error_ci95[1] >= 0.0 {
                    0.0
                } else {
                    a.min(b)
                };
                (r.agents as f64, lo, a.max(b))
            })
            .collect(),
        markers: true,
        dashed: false,
        colour: None,
    };
    let spread = Series::data(
        "spread of J^N − J over paths",
        rep.rows
            .iter()
            .map(|r| (r.agents as f64, r.spread))
            .collect(),
    );
    let l1 = Series::data(
        "sup_t E‖μ^N_t − μ_t‖₁",
        rep.rows
            .iter()
            .map(|r| (r.agents as f64, r.flow_l1))
            .collect(),
    );
    let mut series = vec![bias, spread, l1];
    let swarm = rep.rows.iter().any(|r| r.entropy_bias.is_some());
    if swarm {
        series[2].name = "E‖M^N_T − m_h‖₁ (final histogram)".into();
        let mut mm = Series::data(
            "Miller–Madow |bias| (N_p − 1)/(2N)",
            rep.rows
                .iter()
                .filter_map(|r| r.entropy_bias.map(|b| (r.agents as f64, b.abs())))
                .collect(),
        );
        mm.dashed = true;
        mm.markers = false;
        series.push(mm);
    }
    draw(
        &dir.join("population.svg"),
        &Figure {
            title: if swarm {
                "N particles against the ergodic solution: the error of J^N, its spread and the histogram's distance against N".into()
            } else {
                "N agents against the mean field: the error of J^N, its spread and the flow distance against N".into()
            },
            x_label: if swarm { "particles N" } else { "agents N" }.into(),
            y_label: "units of reward (flow: L¹ distance)".into(),
            x_log: true,
            y_log: true,
            series,
        },
    )?;
    Ok(rep)
}

/// The N-agent system as a [`Simulator`](crate::model::Simulator): at μ (which a learner passes
/// as the empirical distribution it observed) the population is the N·μ agents nearest to it
/// ([`counts_of`]); one call draws the common noise and the agents' moves and returns the next
/// empirical distribution and f̃(μ^N, ã). A learner trained on it sees agents, not the mean field.
pub struct PopulationSimulator<'a, M: ?Sized> {
    pop: Population<'a, M>,
}

impl<'a, M: MeanFieldModel + ?Sized> PopulationSimulator<'a, M> {
    /// The simulator of N = `agents` agents of `model`.
    pub fn new(model: &'a M, agents: u64) -> Result<Self> {
        Ok(PopulationSimulator {
            pop: Population::new(model, agents)?,
        })
    }
}

impl<M: MeanFieldModel + ?Sized> crate::model::Simulator for PopulationSimulator<'_, M> {
    fn n_states(&self) -> usize {
        self.pop.model.n_states()
    }
    fn n_actions(&self) -> usize {
        self.pop.model.n_actions()
    }
    fn n_feedbacks(&self) -> usize {
        self.pop.model.n_feedbacks()
    }
    fn gamma(&self) -> f64 {
        self.pop.model.gamma()
    }
    fn sample_step(&self, mu: &[f64], feedback: usize, rng: &mut Pcg64, out: &mut [f64]) -> f64 {
        let d = self.n_states();
        let c = counts_of(&mu[..d], self.pop.agents);
        let e = sample_outcome(self.pop.model.noise_probs(), rng);
        let mut next = [0u64; MAX_STATES];
        let r = self.pop.step(&c, feedback, e, rng, &mut next[..d]);
        let n = self.pop.agents as f64;
        for (o, &k) in out[..d].iter_mut().zip(&next[..d]) {
            *o = k as f64 / n;
        }
        r
    }
}

/// The N-agent system of a model's relaxed view as a
/// [`ContinuousSimulator`](crate::model::ContinuousSimulator) (for DDPG): the action is a vector
/// of per-state intensities in \[0,1\] (clipped), each agent in x moves by row x of the relaxed
/// per-agent kernel ([`crate::model::RelaxedModel::agent_kernel_relaxed`]) at the empirical
/// distribution, and the reward is the relaxed reward there. Initial distributions: uniform on the
/// simplex, rounded to N agents.
pub struct RelaxedPopulationSimulator<'a, M: ?Sized> {
    model: &'a M,
    agents: u64,
}

impl<'a, M: MeanFieldModel + ?Sized> RelaxedPopulationSimulator<'a, M> {
    /// N = `agents` agents of `model`'s relaxed view; an error if it has none or no agents.
    pub fn new(model: &'a M, agents: u64) -> Result<Self> {
        Population::new(model, agents)?;
        let d = model.n_states();
        let mut k = [0.0; MAX_STATES * MAX_STATES];
        let ok = model.relaxed().is_some_and(|r| {
            r.agent_kernel_relaxed(&vec![1.0 / d as f64; d], &vec![0.5; d], 0, &mut k[..d * d])
        });
        if !ok {
            return Err(Error::unknown(
                "model",
                "a model without a relaxed N-agent system",
                "a model whose relaxed view has per-agent kernels (cyber, the random models)",
            ));
        }
        Ok(RelaxedPopulationSimulator { model, agents })
    }
}

impl<M: MeanFieldModel + ?Sized> crate::model::ContinuousSimulator
    for RelaxedPopulationSimulator<'_, M>
{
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
        if let Some(r) = crate::model::non_finite_action(m, a, out) {
            return r;
        }
        let d = self.model.n_states();
        let rel = self.model.relaxed().expect("checked at construction");
        let mut ac = [0.0; MAX_STATES];
        for (c, &x) in ac.iter_mut().zip(a) {
            *c = x.clamp(0.0, 1.0);
        }
        let c = counts_of(&m[..d], self.agents);
        let n = self.agents as f64;
        let mut emp = [0.0; MAX_STATES];
        for (e, &k) in emp.iter_mut().zip(&c) {
            *e = k as f64 / n;
        }
        let e = sample_outcome(self.model.noise_probs(), rng);
        let mut k = [0.0; MAX_STATES * MAX_STATES];
        rel.agent_kernel_relaxed(&emp[..d], &ac[..d], e, &mut k[..d * d]);
        let mut next = [0u64; MAX_STATES];
        move_agents(&c, &k[..d * d], rng, &mut next[..d]);
        for (o, &k) in out[..d].iter_mut().zip(&next[..d]) {
            *o = k as f64 / n;
        }
        rel.reward_relaxed(&emp[..d], &ac[..d])
    }
    fn sample_initial(&self, rng: &mut Pcg64) -> Vec<f64> {
        let d = self.model.n_states();
        let m = crate::simplex::uniform_simplex(d, rng);
        counts_of(&m, self.agents)
            .iter()
            .map(|&k| k as f64 / self.agents as f64)
            .collect()
    }
}
