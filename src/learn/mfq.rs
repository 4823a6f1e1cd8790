//! MFQ, tabular mean-field Q-learning with projection (paper §3, Algorithm 1).
//!
//! The table Q̌ on Š_n × Ã starts at 0. An update of the pair (μ̌, ã) executes ã at μ̌ through the
//! simulator (which samples the common noise), observes μ' = Φ^{ã,e⁰}(μ̌) and f̃, and sets
//! Q̌(μ̌, ã) ← (1 − α)Q̌(μ̌, ã) + α(f̃ + γ max_ã' Q̌(Proj μ', ã')) with α = 1/(1 + n)^κ, n the
//! number of earlier updates of the pair, κ ∈ (½, 1) (assumption (A5)).
//!
//! * **Exploring starts** (Algorithm 1 as printed): each episode updates every pair once, in an
//!   order shuffled by the seeded RNG, with targets taken from the table at the start of the
//!   episode (Q̌_{t+1} ← Q̌_t, then each pair from Q̌_t). The covering time of (A4) is one episode.
//! * **Trajectory**: one sampled path, ε-greedy with respect to the current table, restarted every
//!   `restart` steps at a uniform random grid point; the same number of updates as exploring starts
//!   (episodes × |Š|·|Ã|); updates in place (asynchronous Q-learning). The covering time (the first
//!   step by which every pair has been visited) is measured and reported.
//! * **Interpolated** variant: the target uses barycentric weights on Š instead of the projected
//!   point, Σ_k w_k max_ã' Q̌(μ̌_k, ã') (the kernel idea of Gu, Guo, Wei & Xu, MFC-K-Q), with the
//!   same number of simulator calls.
//!
//! **Tabulated transitions.** MFQ steps only from grid points; where the simulator shows its
//! outcomes (the exact model behind [`crate::model::Sampled`]), each (μ̌, ã, e)'s Φ and f̃ are
//! kept the first time they are computed and read back later, with the simulator's own draw of
//! e, so the bits do not change ([`mfq_with`] turns it off).
//!
//! Same seed, same bits: the only randomness is the [`rand_pcg::Pcg64`] seeded from `seed`.

use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

use super::{
    budget_too_small, wrong_env, CurvePoint, Env, EnvKind, Learned, Learner, QTable, TrainingReport,
};
use crate::bellman::{greedy as argmax, greedy_row};
use crate::error::{check_open, Error, Result};
use crate::model::{Feedback, Policy, Simulator};
use crate::simplex::{SimplexGrid, Weighted, MAX_STATES};

/// How pairs are visited.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum Visit {
    /// Every pair once per episode, shuffled.
    #[default]
    ExploringStarts,
    /// One ε-greedy trajectory, restarted every `restart` steps.
    Trajectory {
        /// Exploration probability.
        epsilon: f64,
        /// Steps between restarts.
        restart: usize,
    },
}

/// Which target MFQ uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Variant {
    /// max_ã' Q̌(Proj μ', ã') (Algorithm 1).
    #[default]
    #[serde(alias = "Projected")]
    Projected,
    /// Σ_k w_k(μ') max_ã' Q̌(μ̌_k, ã').
    #[serde(alias = "Interpolated")]
    Interpolated,
}

impl Variant {
    /// Parses "projected" or "interpolated".
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "projected" => Ok(Variant::Projected),
            "interpolated" => Ok(Variant::Interpolated),
            _ => Err(Error::unknown("variant", s, "projected, interpolated")),
        }
    }
}

/// MFQ's settings, checked by [`MfqSettings::check`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MfqSettings {
    /// κ ∈ (½, 1).
    pub kappa: f64,
    /// N_epi ≥ 1.
    pub episodes: usize,
    /// The seed.
    pub seed: u64,
    /// How pairs are visited.
    pub visit: Visit,
    /// The target.
    pub variant: Variant,
}

impl MfqSettings {
    /// Checks κ ∈ (½, 1) (assumption (A5)), N_epi ≥ 1 and the trajectory's parameters.
    pub fn check(&self) -> Result<()> {
        check_open("kappa", self.kappa, 0.5, 1.0)?;
        if self.episodes == 0 {
            return Err(Error::range("episodes", 0, "≥ 1"));
        }
        if let Visit::Trajectory { epsilon, restart } = self.visit {
            if !(0.0..=1.0).contains(&epsilon) {
                return Err(Error::range("epsilon", epsilon, "[0, 1]"));
            }
            if restart == 0 {
                return Err(Error::range("restart", 0, "≥ 1"));
            }
        }
        Ok(())
    }
}

/// What MFQ returns.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MfqResult {
    /// The learned table Q̌_N, row-major |Š| × |Ã|.
    #[serde(skip)]
    pub q: Vec<f64>,
    /// Episodes run.
    pub episodes: usize,
    /// Q-updates (= samples of the simulator, the budget; [`MfqResult::evaluations`] counts
    /// those computed).
    pub updates: u64,
    /// Seconds.
    pub seconds: f64,
    /// updates / seconds.
    pub updates_per_second: f64,
    /// The covering time of (A4) as measured (updates until every pair was visited), if reached.
    pub covering_time: Option<u64>,
    /// Pairs never visited.
    pub unvisited: usize,
    /// Whether the transitions were tabulated ([`mfq_with`]).
    pub tabulated: bool,
    /// The simulator's evaluations: `updates` without tabulation; with it, the distinct
    /// (μ̌, ã, e) computed (each at most once).
    pub evaluations: u64,
    /// Exploring starts: sup over Š of the change of max_ã Q̌ during each episode (thinned to at
    /// most 256 points); trajectory: the fraction of pairs visited, every |Š|·|Ã| updates.
    #[serde(skip)]
    pub curve: Vec<CurvePoint>,
}

/// The most memory the tabulated transitions may take (beyond it MFQ calls the simulator at every
/// update).
pub const TABULATE_MAX_BYTES: u64 = 256 << 20;

/// Each (μ̌, ã, e)'s next distribution Φ(μ̌, ã, e) and reward f̃(μ̌, ã), kept the first time the
/// simulator computes them. Only for a simulator that shows its outcomes
/// ([`Simulator::outcomes`]): its step at a given outcome is a function of (μ, ã, e), and its
/// draw of e is the draw of [`Simulator::sample_step`], so a tabulated run has the bits of an
/// untabulated one (`tabulated_mfq_has_the_bits_of_the_simulator_run`). The learner still
/// sees one sample per update; it is the same sample, computed once.
struct Tabulated<'a> {
    sim: &'a dyn crate::model::OutcomeSimulator,
    k: usize,
    d: usize,
    known: Vec<bool>,
    next: Vec<f64>,
    reward: Vec<f64>,
    evaluations: u64,
}

impl<'a> Tabulated<'a> {
    /// None (MFQ then calls the simulator at every update) when the table would take more than
    /// [`TABULATE_MAX_BYTES`] or, beside MFQ's own `mfq_bytes`, more than half the memory
    /// available ([`crate::resources::check_memory`]).
    fn new(
        sim: &'a dyn crate::model::OutcomeSimulator,
        pairs: usize,
        d: usize,
        mfq_bytes: u64,
    ) -> Option<Self> {
        let k = sim.nominal_probs().len();
        let cells = pairs.checked_mul(k)?;
        let bytes = (cells as u64).checked_mul((d as u64 + 1) * 8 + 1)?;
        let fits = bytes <= TABULATE_MAX_BYTES
            && crate::resources::check_memory("grid.n", "", bytes + mfq_bytes, "MFQ's tables")
                .is_ok();
        fits.then(|| Tabulated {
            sim,
            k,
            d,
            known: vec![false; cells],
            next: vec![0.0; cells * d],
            reward: vec![0.0; cells],
            evaluations: 0,
        })
    }

    /// The sampled step of pair p = (μ̌, ã_j), μ̌ = `mu`: writes Φ into `out`, returns f̃.
    #[inline]
    fn sample_step(
        &mut self,
        p: usize,
        mu: &[f64],
        j: usize,
        rng: &mut Pcg64,
        out: &mut [f64],
    ) -> f64 {
        let e = self.sim.sample_outcome(rng);
        let c = p * self.k + e;
        let d = self.d;
        let next = &mut self.next[c * d..(c + 1) * d];
        if !self.known[c] {
            self.reward[c] = self.sim.step_at(mu, j, e, next);
            self.known[c] = true;
            self.evaluations += 1;
        }
        out[..d].copy_from_slice(next);
        self.reward[c]
    }
}

/// Runs MFQ on `grid` through the simulator `sim` (the known model is out of reach: MFQ sees
/// samples only, though it may keep them, [`mfq_with`]), with its transitions tabulated where the
/// simulator shows its outcomes.
pub fn mfq<S: Simulator + ?Sized>(
    sim: &S,
    grid: &SimplexGrid,
    s: &MfqSettings,
) -> Result<MfqResult> {
    mfq_with(sim, grid, s, true)
}

/// [`mfq`], with `tabulate` = false calling the simulator at every update (the run a tabulated
/// one is tested against). With `tabulate`, a simulator that shows its outcomes and whose table
/// of |Š|·|Ã|·K transitions fits in [`TABULATE_MAX_BYTES`] is evaluated once per (μ̌, ã, e)
/// ([`MfqResult::evaluations`]); the bits are the same.
pub fn mfq_with<S: Simulator + ?Sized>(
    sim: &S,
    grid: &SimplexGrid,
    s: &MfqSettings,
    tabulate: bool,
) -> Result<MfqResult> {
    s.check()?;
    let d = sim.n_states();
    if grid.dim() != d {
        return Err(Error::range(
            "grid dimension",
            grid.dim(),
            format!("the simulator's number of states ({d})"),
        ));
    }
    let np = grid.size();
    let nj = sim.n_feedbacks();
    let pairs = np * nj;
    let mfq_bytes = pairs as u64 * 12 + np as u64 * (d as u64 + 1) * 8;
    crate::resources::check_memory("grid.n", grid.n(), mfq_bytes, "MFQ's table")?;
    let g = sim.gamma();
    let pts = grid.points_flat();
    let mut rng = Pcg64::seed_from_u64(s.seed);
    let mut q = vec![0.0; pairs];
    let mut vmax = vec![0.0; np];
    let mut out = [0.0; MAX_STATES];
    let mut w: Vec<Weighted> = Vec::with_capacity(d);
    let start = Instant::now();
    let mut updates: u64 = 0;
    let mut tab = if tabulate {
        sim.outcomes()
            .and_then(|o| Tabulated::new(o, pairs, d, mfq_bytes))
    } else {
        None
    };
    let tabulated = tab.is_some();
    let mut sample =
        |p: usize, mu: &[f64], j: usize, rng: &mut Pcg64, out: &mut [f64]| match &mut tab {
            Some(t) => t.sample_step(p, mu, j, rng, out),
            None => sim.sample_step(mu, j, rng, out),
        };
    let target_value = |vm: &[f64], mu: &[f64], w: &mut Vec<Weighted>| -> f64 {
        match s.variant {
            Variant::Projected => vm[grid.project_rank(mu)],
            Variant::Interpolated => {
                grid.interpolate_into(mu, w);
                w.iter().map(|&(r, x)| x * vm[r]).sum()
            }
        }
    };
    let covering_time;
    let unvisited;
    let mut curve = Vec::new();
    let thin = s.episodes.div_ceil(256).max(1);
    let keep = |t: usize| (t + 1) % thin == 0 || t + 1 == s.episodes;
    match s.visit {
        Visit::ExploringStarts => {
            let mut order: Vec<u32> = (0..pairs as u32).collect();
            let bar = crate::progress::bar(s.episodes as u64, "MFQ episodes");
            for t in 0..s.episodes {
                crate::progress::check_cancelled()?;
                bar.inc(1);
                let mut change: f64 = 0.0;
                for i in 0..np {
                    let v = greedy_row(&q[i * nj..(i + 1) * nj]).1;
                    change = change.max((v - vmax[i]).abs());
                    vmax[i] = v;
                }
                if t > 0 && keep(t - 1) {
                    curve.push(CurvePoint {
                        calls: t as u64 * pairs as u64,
                        value: change,
                    });
                }
                // Fisher–Yates with the seeded RNG.
                for k in (1..pairs).rev() {
                    let r = rng.random_range(0..=k);
                    order.swap(k, r);
                }
                let alpha = (1.0 + t as f64).powf(-s.kappa);
                let shift = nj.trailing_zeros();
                let pow2 = nj.is_power_of_two();
                for &p in &order {
                    let p = p as usize;
                    // |Ã| = |A|^|S| is a power of two for binary actions: avoid the division.
                    let (i, j) = if pow2 {
                        (p >> shift, p & (nj - 1))
                    } else {
                        (p / nj, p % nj)
                    };
                    let mu = &pts[i * d..(i + 1) * d];
                    let f = sample(p, mu, j, &mut rng, &mut out[..d]);
                    let target = f + g * target_value(&vmax, &out[..d], &mut w);
                    q[p] = (1.0 - alpha) * q[p] + alpha * target;
                }
                updates += pairs as u64;
            }
            bar.finish_and_clear();
            let change = (0..np)
                .map(|i| (greedy_row(&q[i * nj..(i + 1) * nj]).1 - vmax[i]).abs())
                .fold(0.0, f64::max);
            curve.push(CurvePoint {
                calls: updates,
                value: change,
            });
            covering_time = Some(pairs as u64);
            unvisited = 0;
        }
        Visit::Trajectory { epsilon, restart } => {
            let total = (s.episodes * pairs) as u64;
            let mut visits = vec![0u32; pairs];
            let mut unseen = pairs;
            let mut cover = None;
            let mut i = rng.random_range(0..np);
            for step in 0..total {
                if step > 0 && step % restart as u64 == 0 {
                    crate::progress::check_cancelled()?;
                    i = rng.random_range(0..np);
                }
                let row = &q[i * nj..(i + 1) * nj];
                let j = if rng.random::<f64>() < epsilon {
                    rng.random_range(0..nj)
                } else {
                    greedy_row(row).0
                };
                let p = i * nj + j;
                let mu = &pts[i * d..(i + 1) * d];
                let f = sample(p, mu, j, &mut rng, &mut out[..d]);
                let next = grid.project_rank(&out[..d]);
                let tv = match s.variant {
                    Variant::Projected => greedy_row(&q[next * nj..(next + 1) * nj]).1,
                    Variant::Interpolated => {
                        grid.interpolate_into(&out[..d], &mut w);
                        w.iter()
                            .map(|&(r, x)| x * greedy_row(&q[r * nj..(r + 1) * nj]).1)
                            .sum()
                    }
                };
                let alpha = (1.0 + visits[p] as f64).powf(-s.kappa);
                if visits[p] == 0 {
                    unseen -= 1;
                    if unseen == 0 {
                        cover = Some(step + 1);
                    }
                }
                visits[p] += 1;
                q[p] = (1.0 - alpha) * q[p] + alpha * (f + g * tv);
                updates += 1;
                i = next;
                if updates % pairs as u64 == 0 && keep((updates / pairs as u64) as usize - 1) {
                    curve.push(CurvePoint {
                        calls: updates,
                        value: 1.0 - unseen as f64 / pairs as f64,
                    });
                }
            }
            covering_time = cover;
            unvisited = unseen;
        }
    }
    let seconds = start.elapsed().as_secs_f64();
    let evaluations = tab.as_ref().map_or(updates, |t| t.evaluations);
    Ok(MfqResult {
        q,
        episodes: s.episodes,
        updates,
        seconds,
        updates_per_second: updates as f64 / seconds.max(1e-12),
        covering_time,
        unvisited,
        tabulated,
        evaluations,
        curve,
    })
}

/// The greedy feedback of a table at μ: projected (the row of Proj μ) or interpolated
/// (Σ_k w_k Q̌(μ̌_k, ·)), with the tie rule of [`crate::bellman::greedy`].
pub fn greedy(q: &[f64], nj: usize, grid: &SimplexGrid, variant: Variant, mu: &[f64]) -> usize {
    match variant {
        Variant::Projected => {
            let i = grid.project_rank(mu);
            greedy_row(&q[i * nj..(i + 1) * nj]).0
        }
        Variant::Interpolated => {
            let mut w = Vec::with_capacity(grid.dim());
            grid.interpolate_into(mu, &mut w);
            argmax(nj, |k| {
                w.iter().map(|&(r, x)| x * q[r * nj + k]).sum::<f64>()
            })
            .0
        }
    }
}

/// The greedy policy of a Q-table on its grid (projected or interpolated reading).
pub struct TablePolicy {
    /// The table.
    pub table: QTable,
    /// How the table is read off the grid.
    pub variant: Variant,
}

impl Policy for TablePolicy {
    fn feedback(&self, mu: &[f64]) -> Feedback {
        let t = &self.table;
        Feedback::Index(greedy(&t.values, t.n_feedbacks, &t.grid, self.variant, mu))
    }
}

/// MFQ as a [`Learner`]: the grid resolution and [`MfqSettings`] (whose `episodes` the budget
/// overrides: a budget of B calls runs ⌊B / (|Š|·|Ã|)⌋ episodes).
#[derive(Debug, Clone)]
pub struct MfqLearner {
    /// Grid resolution n.
    pub n: usize,
    /// The settings (checked at construction).
    pub settings: MfqSettings,
}

impl MfqLearner {
    /// Checks the settings.
    pub fn new(n: usize, settings: MfqSettings) -> Result<Self> {
        if n == 0 {
            return Err(Error::range("grid.n", n, "n ≥ 1"));
        }
        settings.check()?;
        Ok(MfqLearner { n, settings })
    }

    fn pairs(&self, sim: &dyn Simulator) -> Result<u64> {
        let grid = SimplexGrid::new(self.n, sim.n_states())?;
        Ok(grid.size() as u64 * sim.n_feedbacks() as u64)
    }
}

impl MfqLearner {
    /// [`Learner::learn`] with MFQ's own figures (episodes, updates per second, covering time;
    /// its table is in the [`Learned`]).
    pub fn learn_with_result(
        &self,
        sim: &dyn Simulator,
        budget: u64,
        seed: u64,
    ) -> Result<(Learned, MfqResult)> {
        let grid = SimplexGrid::new(self.n, sim.n_states())?;
        let pairs = self.pairs(sim)?;
        if budget < pairs {
            return Err(budget_too_small(
                budget,
                pairs,
                "one episode: |Š|·|Ã| Q-updates",
            ));
        }
        let settings = MfqSettings {
            episodes: (budget / pairs) as usize,
            seed,
            ..self.settings.clone()
        };
        let r = mfq(sim, &grid, &settings)?;
        let mut summary = r.clone();
        summary.q = Vec::new();
        let report = TrainingReport {
            status: Default::default(),
            status_note: None,
            learner: self.name(),
            calls: r.updates,
            updates: r.updates,
            seconds: r.seconds,
            curve_label: match self.settings.visit {
                Visit::ExploringStarts => "sup change of max Q per episode".into(),
                Visit::Trajectory { .. } => "fraction of pairs visited".into(),
            },
            curve: r.curve.clone(),
            details: {
                let mut d = serde_json::to_value(&r).expect("reports serialise");
                d["kappa"] = self.settings.kappa.into();
                d["seed"] = seed.into();
                d["grid"] = self.n.into();
                d
            },
        };
        Ok((
            Learned {
                q_table: Some(QTable {
                    grid: grid.clone(),
                    n_feedbacks: sim.n_feedbacks(),
                    values: r.q.clone(),
                }),
                policy: Box::new(TablePolicy {
                    table: QTable {
                        grid,
                        n_feedbacks: sim.n_feedbacks(),
                        values: r.q,
                    },
                    variant: self.settings.variant,
                }),
                report,
            },
            summary,
        ))
    }
}

impl Learner for MfqLearner {
    fn name(&self) -> String {
        let v = match self.settings.variant {
            Variant::Projected => "mfq-projected",
            Variant::Interpolated => "mfq-interpolated",
        };
        match self.settings.visit {
            Visit::ExploringStarts => v.into(),
            Visit::Trajectory { .. } => format!("{v}-trajectory"),
        }
    }
    fn env_kind(&self) -> EnvKind {
        EnvKind::Finite
    }
    fn min_budget(&self, env: Env<'_>) -> u64 {
        match env {
            Env::Finite(sim) => self.pairs(sim).unwrap_or(u64::MAX),
            Env::Continuous(_) | Env::Lq(_) => u64::MAX,
        }
    }
    /// N_epi episodes of |Š|·|Ã| Q-updates each.
    fn budget(&self, env: Env<'_>) -> Option<u64> {
        match env {
            Env::Finite(sim) => self
                .pairs(sim)
                .ok()
                .map(|p| (self.settings.episodes as u64).saturating_mul(p)),
            Env::Continuous(_) | Env::Lq(_) => None,
        }
    }
    fn learn(&self, env: Env<'_>, budget: u64, seed: u64) -> Result<Learned> {
        let Env::Finite(sim) = env else {
            return Err(wrong_env(&self.name(), env.kind()));
        };
        self.learn_with_result(sim, budget, seed).map(|(l, _)| l)
    }
}

/// How pairs are visited, by name (the registry's `visit` setting).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum VisitName {
    /// [`Visit::ExploringStarts`].
    ExploringStarts,
    /// [`Visit::Trajectory`] with the spec's `epsilon` and `restart`.
    Trajectory,
}

/// MFQ's settings as data (its schema in the [`crate::learn::registry`]): the grid n, κ, N_epi
/// (the budget where a run asks the learner for one: N_epi·|Š|·|Ã| calls), how pairs are visited
/// (ε and the restart period of the trajectory) and the target.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MfqSpec {
    /// The grid resolution n.
    pub grid: usize,
    /// κ ∈ (½, 1).
    pub kappa: f64,
    /// N_epi ≥ 1.
    pub episodes: usize,
    /// exploring-starts or trajectory.
    pub visit: VisitName,
    /// ε of the trajectory's ε-greedy exploration.
    pub epsilon: f64,
    /// Steps between restarts of the trajectory.
    pub restart: usize,
    /// projected (Algorithm 1) or interpolated.
    pub variant: Variant,
}

impl MfqSpec {
    /// The defaults of `mfrl mfq` on a grid n.
    pub fn defaults(grid: usize, variant: Variant) -> Self {
        MfqSpec {
            grid,
            kappa: 0.75,
            episodes: 1000,
            visit: VisitName::ExploringStarts,
            epsilon: 0.3,
            restart: 50,
            variant,
        }
    }

    /// The settings `given` over the defaults on a grid n (the registry's one rule).
    pub fn resolve(
        grid: usize,
        given: &serde_json::Map<String, serde_json::Value>,
    ) -> Result<Self> {
        let defaults = match serde_json::to_value(MfqSpec::defaults(grid, Variant::Projected)) {
            Ok(serde_json::Value::Object(m)) => m,
            _ => unreachable!("a struct serialises to an object"),
        };
        let m = crate::learn::registry::resolve_settings("mfq", &defaults, given)?;
        serde_json::from_value(serde_json::Value::Object(m.clone())).map_err(|e| {
            Error::range(
                "settings of learner mfq",
                serde_json::Value::Object(m),
                format!("its settings' types and ranges ({e})"),
            )
        })
    }

    /// The learner (settings checked).
    pub fn learner(&self) -> Result<MfqLearner> {
        self.check()?;
        MfqLearner::new(self.grid, self.settings(0))
    }

    /// Checks ε ∈ [0, 1] and the restart period ≥ 1 whatever the visit: a value out of range is
    /// bad input even where exploring starts ignore it (the other settings are checked by
    /// [`MfqSettings::check`]).
    pub fn check(&self) -> Result<()> {
        if !(0.0..=1.0).contains(&self.epsilon) {
            return Err(Error::range("epsilon", self.epsilon, "[0, 1]"));
        }
        if self.restart == 0 {
            return Err(Error::range("restart", 0, "≥ 1"));
        }
        Ok(())
    }

    /// Its [`MfqSettings`] with a seed.
    pub fn settings(&self, seed: u64) -> MfqSettings {
        MfqSettings {
            kappa: self.kappa,
            episodes: self.episodes,
            seed,
            visit: match self.visit {
                VisitName::ExploringStarts => Visit::ExploringStarts,
                VisitName::Trajectory => Visit::Trajectory {
                    epsilon: self.epsilon,
                    restart: self.restart,
                },
            },
            variant: self.variant,
        }
    }
}

/// MFQ's registry entries: `mfq` (either target, `variant` setting), `mfq-projected` and
/// `mfq-interpolated` (the target fixed by the name).
pub fn entries() -> Vec<crate::learn::registry::LearnerEntry> {
    use crate::learn::registry::LearnerEntry;
    let fixed = |name: &'static str, v: Variant, about: &str| {
        LearnerEntry::new(
            name,
            about,
            EnvKind::Finite,
            true,
            move |ctx| MfqSpec::defaults(ctx.grid, v),
            move |s: MfqSpec, _| {
                if s.variant != v {
                    return Err(Error::unknown(
                        &format!("variant of learner {name}"),
                        &format!("{:?}", s.variant).to_lowercase(),
                        &format!("{:?} (or use the learner mfq)", v).to_lowercase(),
                    ));
                }
                Ok(Box::new(s.learner()?) as Box<dyn Learner>)
            },
        )
    };
    vec![
        LearnerEntry::new(
            "mfq",
            "MFQ (Algorithm 1), the target set by `variant`",
            EnvKind::Finite,
            true,
            |ctx| MfqSpec::defaults(ctx.grid, Variant::Projected),
            |s: MfqSpec, _| Ok(Box::new(s.learner()?) as Box<dyn Learner>),
        )
        .not_in_suites(),
        fixed(
            "mfq-projected",
            Variant::Projected,
            "MFQ (Algorithm 1): target max Q̌(Proj μ', ·)",
        ),
        fixed(
            "mfq-interpolated",
            Variant::Interpolated,
            "MFQ with the interpolated target Σ_k w_k(μ') max Q̌(μ̌_k, ·)",
        ),
    ]
}
