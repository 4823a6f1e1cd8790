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
//! Same seed, same bits: the only randomness is the [`rand_pcg::Pcg64`] seeded from `seed`.

use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

use crate::error::{check_open, Error, Result};
use crate::model::Simulator;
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
    Projected,
    /// Σ_k w_k(μ') max_ã' Q̌(μ̌_k, ã').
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
#[derive(Debug, Clone, Serialize)]
pub struct MfqResult {
    /// The learned table Q̌_N, row-major |Š| × |Ã|.
    #[serde(skip)]
    pub q: Vec<f64>,
    /// Episodes run.
    pub episodes: usize,
    /// Q-updates (= simulator calls).
    pub updates: u64,
    /// Seconds.
    pub seconds: f64,
    /// updates / seconds.
    pub updates_per_second: f64,
    /// The covering time of (A4) as measured (updates until every pair was visited), if reached.
    pub covering_time: Option<u64>,
    /// Pairs never visited.
    pub unvisited: usize,
}

/// Runs MFQ on `grid` through the simulator `sim` (the known model is out of reach).
pub fn mfq<S: Simulator>(sim: &S, grid: &SimplexGrid, s: &MfqSettings) -> Result<MfqResult> {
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
    let g = sim.gamma();
    let pts = grid.points_flat();
    let mut rng = Pcg64::seed_from_u64(s.seed);
    let mut q = vec![0.0; pairs];
    let mut vmax = vec![0.0; np];
    let mut out = [0.0; MAX_STATES];
    let mut w: Vec<Weighted> = Vec::with_capacity(d);
    let start = Instant::now();
    let mut updates: u64 = 0;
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
    match s.visit {
        Visit::ExploringStarts => {
            let mut order: Vec<u32> = (0..pairs as u32).collect();
            for t in 0..s.episodes {
                for i in 0..np {
                    vmax[i] = q[i * nj..(i + 1) * nj]
                        .iter()
                        .cloned()
                        .fold(f64::NEG_INFINITY, f64::max);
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
                    let f = sim.sample_step(mu, j, &mut rng, &mut out[..d]);
                    let target = f + g * target_value(&vmax, &out[..d], &mut w);
                    q[p] = (1.0 - alpha) * q[p] + alpha * target;
                }
                updates += pairs as u64;
            }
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
                    i = rng.random_range(0..np);
                }
                let row = &q[i * nj..(i + 1) * nj];
                let j = if rng.random::<f64>() < epsilon {
                    rng.random_range(0..nj)
                } else {
                    (0..nj).fold(0, |b, k| if row[k] > row[b] { k } else { b })
                };
                let p = i * nj + j;
                let mu = &pts[i * d..(i + 1) * d];
                let f = sim.sample_step(mu, j, &mut rng, &mut out[..d]);
                let next = grid.project_rank(&out[..d]);
                let tv = match s.variant {
                    Variant::Projected => q[next * nj..(next + 1) * nj]
                        .iter()
                        .cloned()
                        .fold(f64::NEG_INFINITY, f64::max),
                    Variant::Interpolated => {
                        grid.interpolate_into(&out[..d], &mut w);
                        w.iter()
                            .map(|&(r, x)| {
                                x * q[r * nj..(r + 1) * nj]
                                    .iter()
                                    .cloned()
                                    .fold(f64::NEG_INFINITY, f64::max)
                            })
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
            }
            covering_time = cover;
            unvisited = unseen;
        }
    }
    let seconds = start.elapsed().as_secs_f64();
    Ok(MfqResult {
        q,
        episodes: s.episodes,
        updates,
        seconds,
        updates_per_second: updates as f64 / seconds.max(1e-12),
        covering_time,
        unvisited,
    })
}

/// The greedy feedback of a table at μ: projected (the row of Proj μ) or interpolated
/// (Σ_k w_k Q̌(μ̌_k, ·)); first maximiser.
pub fn greedy(q: &[f64], nj: usize, grid: &SimplexGrid, variant: Variant, mu: &[f64]) -> usize {
    match variant {
        Variant::Projected => {
            let i = grid.project_rank(mu);
            let row = &q[i * nj..(i + 1) * nj];
            (0..nj).fold(0, |b, k| if row[k] > row[b] { k } else { b })
        }
        Variant::Interpolated => {
            let mut w = Vec::with_capacity(grid.dim());
            grid.interpolate_into(mu, &mut w);
            let val = |k: usize| w.iter().map(|&(r, x)| x * q[r * nj + k]).sum::<f64>();
            (0..nj).fold(0, |b, k| if val(k) > val(b) { k } else { b })
        }
    }
}
