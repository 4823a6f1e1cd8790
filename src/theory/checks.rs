//! The checks of Theorem 2 and Corollary 3 (paper §3; proofs in appendix C), each step on its own.
//!
//! For (n, γ, κ, N_epi, seed) a [`Context`] runs MFQ through the simulator, solves the projected
//! problem exactly (policy iteration), builds the certified reference Q ([`crate::exact::reference`])
//! and the constants ([`super::constants`]). Then:
//!
//! * **Theorem 2**: lhs = sup over a sample S of |Q̌_N(Proj μ, ã) − Q(μ, ã)| + ρ_Q, against
//!   ε' = ε + [γ(2−γ)/(1−γ)·L_V(1+L_Φ) + L_f̃]·ε_S, with ε = ‖Q̌_N − Q̌‖∞ measured and ρ_Q the
//!   reference's own error bound on Q (added, never subtracted). S holds every point of Š_n, the
//!   finer grid Š_{2n} (when it has at most 1500 points), up to 200 deep holes of Š_n (where the
//!   projection moves μ by exactly ε_S) and `sample_random` uniform points.
//! * **Step 1**: ‖Q̌_N − Q̌‖∞ ≤ ε. ε is *defined* as the measured left side, so this step holds by
//!   construction; Theorem 2 is a statement about the ε reached after N_epi episodes (11), which the
//!   sweep reports against N_epi.
//! * **Step 2**: max over Š_n × Ã of |Q̌ − Q| + ρ_Q ≤ γ/(1−γ)·L_V(1+L_Φ)·ε_S.
//! * **Step 3**: sup over S of |Q(Proj μ, ã) − Q(μ, ã)| + 2ρ_Q ≤ (L_f̃ + γL_V L_Φ)·ε_S.
//! * **Corollary 3**: for each τ and every μ̌ ∈ Š_n,
//!   ‖softmax_τ(Q̌_N(μ̌, ·)) − argmaxe(Q(μ̌, ·))‖₂ ≤ τε' + 2|Ã|e^{−τK_A}.

use rand::SeedableRng;
use rand_pcg::Pcg64;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::constants::{lipschitz_f, lipschitz_phi, lipschitz_v, Constant, Constants};
use crate::error::{Error, Result};
use crate::exact::reference::{Reference, ReferenceSettings};
use crate::exact::{pi, ProjectedMdp};
use crate::learn::mfq::{mfq, MfqResult, MfqSettings, Variant, Visit};
use crate::metrics::{sup_distance, uniform_simplex};
use crate::model::{MeanFieldModel, Sampled};
use crate::simplex::SimplexGrid;

/// Settings of a theorem check.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CheckSettings {
    /// Grid resolution n.
    pub n: usize,
    /// κ.
    pub kappa: f64,
    /// N_epi.
    pub episodes: usize,
    /// Seed of MFQ and of the sample.
    pub seed: u64,
    /// MFQ's target.
    pub variant: Variant,
    /// MFQ's visits.
    pub visit: Visit,
    /// Uniform random points in the sample S.
    pub sample_random: usize,
    /// The reference's settings.
    pub reference: ReferenceSettings,
}

impl Default for CheckSettings {
    fn default() -> Self {
        CheckSettings {
            n: 4,
            kappa: 0.75,
            episodes: 1000,
            seed: 0,
            variant: Variant::Projected,
            visit: Visit::ExploringStarts,
            sample_random: 200,
            reference: ReferenceSettings {
                fine_grid: 24,
                sample_grid: 6,
                sample_random: 200,
                ..ReferenceSettings::default()
            },
        }
    }
}

/// One step of a proof, checked.
#[derive(Debug, Clone, Serialize)]
pub struct Step {
    /// Its name.
    pub name: String,
    /// The measured left side (reference error added).
    pub lhs: f64,
    /// The bound.
    pub bound: f64,
    /// lhs ≤ bound.
    pub holds: bool,
    /// lhs / bound.
    pub slack: f64,
}

fn step(name: &str, lhs: f64, bound: f64) -> Step {
    Step {
        name: name.into(),
        lhs,
        bound,
        holds: lhs <= bound,
        slack: lhs / bound,
    }
}

/// Everything the checks need, computed once.
pub struct Context<'a, M> {
    /// The model (for the reference; MFQ saw only its simulator).
    pub model: &'a M,
    /// The settings.
    pub settings: CheckSettings,
    /// Š_n.
    pub grid: SimplexGrid,
    /// The exact projected Q̌ (|Š| × |Ã|).
    pub q_exact: Vec<f64>,
    /// MFQ's table and report.
    pub learned: MfqResult,
    /// The reference.
    pub reference: Reference<'a, M>,
    /// Q_ref on Š_n × Ã.
    pub q_ref_grid: Vec<f64>,
    /// The sample S.
    pub sample: Vec<Vec<f64>>,
    /// Q_ref on S × Ã.
    pub q_ref_sample: Vec<f64>,
    /// The constants.
    pub constants: Constants,
    /// ε = ‖Q̌_N − Q̌‖∞.
    pub eps: f64,
    /// ε'.
    pub eps_prime: f64,
}

fn q_rows<M: MeanFieldModel>(r: &Reference<'_, M>, pts: &[Vec<f64>], nj: usize) -> Vec<f64> {
    pts.par_iter()
        .flat_map_iter(|mu| (0..nj).map(move |j| r.q(mu, j)))
        .collect()
}

impl<'a, M: MeanFieldModel> Context<'a, M> {
    /// Runs MFQ (through [`Sampled`]), the exact solver, the reference and the constants.
    pub fn build(model: &'a M, settings: &CheckSettings) -> Result<Self>
    where
        M: Clone,
    {
        let d = model.n_states();
        let nj = model.n_feedbacks();
        let grid = SimplexGrid::new(settings.n, d)?;
        let mfq_settings = MfqSettings {
            kappa: settings.kappa,
            episodes: settings.episodes,
            seed: settings.seed,
            visit: settings.visit,
            variant: settings.variant,
        };
        mfq_settings.check()?;
        let mdp = ProjectedMdp::build(model, grid.clone())?;
        let exact = pi::policy_iteration(&mdp, 10_000);
        if exact.status != crate::exact::Status::Converged {
            return Err(Error::range(
                "policy iteration",
                format!("{:?}", exact.status),
                "converged (raise the iteration limit)",
            ));
        }
        let q_exact = mdp.q_table(&exact.values);
        let learned = mfq(&Sampled::new(model.clone()), &grid, &mfq_settings)?;
        let eps = sup_distance(&learned.q, &q_exact);
        let reference = Reference::build(model, &settings.reference)?;
        let grid_pts: Vec<Vec<f64>> = (0..grid.size()).map(|i| grid.point(i)).collect();
        let q_ref_grid = q_rows(&reference, &grid_pts, nj);
        // The sample S.
        let mut sample = grid_pts.clone();
        let n = settings.n;
        if let Ok(fine) = SimplexGrid::new(2 * n, d) {
            if fine.size() <= 1500 {
                sample.extend((0..fine.size()).map(|i| fine.point(i)));
            }
        }
        let r = n.min(d / 2);
        if n > r {
            let base = SimplexGrid::new(n - r, d)?;
            let stride = base.size().div_ceil(200).max(1);
            let mut k = vec![0u32; d];
            for i in (0..base.size()).step_by(stride) {
                base.unrank_into(i, &mut k);
                let b: Vec<usize> = k.iter().map(|&x| x as usize).collect();
                sample.extend(grid.deep_hole(&b));
            }
        } else {
            sample.extend(grid.deep_hole(&vec![0; d]));
        }
        let mut rng = Pcg64::seed_from_u64(settings.seed ^ 0x5eed);
        for _ in 0..settings.sample_random {
            sample.push(uniform_simplex(d, &mut rng));
        }
        let q_ref_sample = q_rows(&reference, &sample, nj);
        // Constants.
        let g = model.gamma();
        let lf = lipschitz_f(model);
        let lphi = lipschitz_phi(model);
        let lv = lipschitz_v(g, &lf, &lphi, || {
            let mut rng = Pcg64::seed_from_u64(settings.seed ^ 0x1f);
            let delta = 1e-3;
            let basis = super::constants::tangent_basis(d);
            (0..100)
                .map(|_| {
                    // interior points, so that μ + δv stays on the simplex
                    let mu: Vec<f64> = uniform_simplex(d, &mut rng)
                        .iter()
                        .map(|x| 0.9 * x + 0.1 / d as f64)
                        .collect();
                    basis
                        .iter()
                        .map(|b| {
                            let up: Vec<f64> =
                                mu.iter().zip(b).map(|(m, v)| m + delta * v).collect();
                            (reference.value(&up).0 - reference.value(&mu).0).abs() / delta
                        })
                        .fold(0.0, f64::max)
                })
                .fold(0.0, f64::max)
        });
        let eps_s = grid.eps_s();
        let eps_prime =
            eps + (g * (2.0 - g) / (1.0 - g) * lv.value * (1.0 + lphi.value) + lf.value) * eps_s;
        let mut constants = Constants::new();
        constants.insert("L_f".into(), lf);
        constants.insert("L_Phi".into(), lphi);
        constants.insert("L_V".into(), lv);
        constants.insert(
            "eps_S".into(),
            Constant::new(
                eps_s,
                true,
                "√(r(d−r)/d)/n, r = min(n, ⌊d/2⌋) (proofs/projection.md)",
            ),
        );
        constants.insert(
            "gamma".into(),
            Constant::new(g, true, "the model's discount per step"),
        );
        Ok(Context {
            model,
            settings: settings.clone(),
            grid,
            q_exact,
            learned,
            reference,
            q_ref_grid,
            sample,
            q_ref_sample,
            constants,
            eps,
            eps_prime,
        })
    }

    fn c(&self, name: &str) -> f64 {
        self.constants[name].value
    }
}

/// The report of the Theorem 2 check.
#[derive(Debug, Clone, Serialize)]
pub struct Theorem2Report {
    /// sup_S |Q̌_N(Proj μ, ã) − Q(μ, ã)| + ρ_Q.
    pub lhs: f64,
    /// ε = ‖Q̌_N − Q̌‖∞.
    pub eps: f64,
    /// ε'.
    pub eps_prime: f64,
    /// lhs ≤ ε'.
    pub holds: bool,
    /// lhs / ε'.
    pub slack: f64,
    /// The constants with their labels.
    pub constants: Constants,
    /// Steps 1–3 of the proof.
    pub steps: Vec<Step>,
    /// ρ_Q, the reference's bound on Q, added to every left side.
    pub reference_q_bound: f64,
    /// |S|.
    pub sample_size: usize,
    /// n, γ, κ, N_epi, seed.
    pub n: usize,
    /// γ per step.
    pub gamma: f64,
    /// κ.
    pub kappa: f64,
    /// N_epi.
    pub episodes: usize,
    /// The seed.
    pub seed: u64,
    /// MFQ's run.
    pub mfq: MfqResult,
    /// Whether every constant used is certified (else the check is only as good as the estimates).
    pub all_certified: bool,
}

/// Checks Theorem 2 and each step of its proof on a built context.
pub fn theorem2<M: MeanFieldModel>(ctx: &Context<'_, M>) -> Theorem2Report {
    let nj = ctx.model.n_feedbacks();
    let g = ctx.model.gamma();
    let rho = ctx.reference.q_bound();
    let (lf, lphi, lv, es) = (ctx.c("L_f"), ctx.c("L_Phi"), ctx.c("L_V"), ctx.c("eps_S"));
    let mut lhs: f64 = 0.0;
    let mut s3: f64 = 0.0;
    for (k, mu) in ctx.sample.iter().enumerate() {
        let i = ctx.grid.project_rank(mu);
        for j in 0..nj {
            let qref = ctx.q_ref_sample[k * nj + j];
            lhs = lhs.max((ctx.learned.q[i * nj + j] - qref).abs());
            s3 = s3.max((ctx.q_ref_grid[i * nj + j] - qref).abs());
        }
    }
    let s2 = sup_distance(&ctx.q_exact, &ctx.q_ref_grid);
    let lhs = lhs + rho;
    let steps = vec![
        step(
            "step 1: ‖Q̌_N − Q̌‖∞ ≤ ε (ε is this measured value)",
            ctx.eps,
            ctx.eps,
        ),
        step(
            "step 2: ‖Q̌ − Q‖∞ on Š ≤ γ/(1−γ)·L_V(1+L_Φ)·ε_S",
            s2 + rho,
            g / (1.0 - g) * lv * (1.0 + lphi) * es,
        ),
        step(
            "step 3: |Q(Proj μ, ã) − Q(μ, ã)| ≤ (L_f̃ + γL_V L_Φ)·ε_S",
            s3 + 2.0 * rho,
            (lf + g * lv * lphi) * es,
        ),
    ];
    Theorem2Report {
        lhs,
        eps: ctx.eps,
        eps_prime: ctx.eps_prime,
        holds: lhs <= ctx.eps_prime,
        slack: lhs / ctx.eps_prime,
        all_certified: ctx.constants.values().all(|c| c.certified()),
        constants: ctx.constants.clone(),
        steps,
        reference_q_bound: rho,
        sample_size: ctx.sample.len(),
        n: ctx.settings.n,
        gamma: g,
        kappa: ctx.settings.kappa,
        episodes: ctx.settings.episodes,
        seed: ctx.settings.seed,
        mfq: ctx.learned.clone(),
    }
}

/// softmax_τ(x).
pub fn softmax(x: &[f64], tau: f64) -> Vec<f64> {
    let m = x.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let e: Vec<f64> = x.iter().map(|v| (tau * (v - m)).exp()).collect();
    let s: f64 = e.iter().sum();
    e.iter().map(|v| v / s).collect()
}

/// argmaxe(x): the uniform distribution on the maximisers, ties within `tol` of the max.
pub fn argmaxe(x: &[f64], tol: f64) -> Vec<f64> {
    let m = x.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let k = x.iter().filter(|&&v| v >= m - tol).count() as f64;
    x.iter()
        .map(|&v| if v >= m - tol { 1.0 / k } else { 0.0 })
        .collect()
}

/// The action gap of one row: max − (largest value below max − tol); None when all tie.
pub fn row_gap(x: &[f64], tol: f64) -> Option<f64> {
    let m = x.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    x.iter()
        .filter(|&&v| v < m - tol)
        .cloned()
        .fold(None, |acc: Option<f64>, v| {
            Some(acc.map_or(v, |a| a.max(v)))
        })
        .map(|second| m - second)
}

/// One τ of the Corollary 3 check.
#[derive(Debug, Clone, Serialize)]
pub struct TauLine {
    /// τ.
    pub tau: f64,
    /// max over μ̌ of ‖softmax_τ(Q̌_N(μ̌, ·)) − argmaxe(Q(μ̌, ·))‖₂.
    pub lhs: f64,
    /// τε' + 2|Ã|e^{−τK_A}.
    pub bound: f64,
    /// lhs ≤ bound.
    pub holds: bool,
    /// lhs / bound.
    pub slack: f64,
    /// The worst μ̌.
    pub worst_point: Vec<f64>,
}

/// The report of the Corollary 3 check.
#[derive(Debug, Clone, Serialize)]
pub struct Corollary3Report {
    /// One line per τ.
    pub taus: Vec<TauLine>,
    /// K_A: the smallest gap, over μ̌, between the best value and the best strictly smaller one
    /// (ties within `tie_tolerance` count as maximisers, as argmaxe does).
    pub k_a: f64,
    /// Whether (B) holds as the paper states it (no ties: every non-maximiser is ≥ K_A below).
    pub assumption_b_as_stated: bool,
    /// Grid points whose reference Q has tied maximisers.
    pub tied_points: usize,
    /// The tie tolerance.
    pub tie_tolerance: f64,
    /// ε' from Theorem 2.
    pub eps_prime: f64,
    /// What is checked when (B) fails as stated.
    pub note: String,
}

/// Checks Corollary 3 for each τ.
pub fn corollary3<M: MeanFieldModel>(ctx: &Context<'_, M>, taus: &[f64]) -> Corollary3Report {
    let nj = ctx.model.n_feedbacks();
    let tol = 2.0 * ctx.reference.q_bound() + 1e-12;
    let np = ctx.grid.size();
    let mut tied = 0;
    let mut k_a = f64::INFINITY;
    for i in 0..np {
        let row = &ctx.q_ref_grid[i * nj..(i + 1) * nj];
        let am = argmaxe(row, tol);
        if am.iter().filter(|&&p| p > 0.0).count() > 1 {
            tied += 1;
        }
        if let Some(gp) = row_gap(row, tol) {
            k_a = k_a.min(gp);
        }
    }
    let lines = taus
        .iter()
        .map(|&tau| {
            let mut worst = (0.0, 0usize);
            for i in 0..np {
                let s = softmax(&ctx.learned.q[i * nj..(i + 1) * nj], tau);
                let a = argmaxe(&ctx.q_ref_grid[i * nj..(i + 1) * nj], tol);
                let dist = s
                    .iter()
                    .zip(&a)
                    .map(|(x, y)| (x - y).powi(2))
                    .sum::<f64>()
                    .sqrt();
                if dist > worst.0 {
                    worst = (dist, i);
                }
            }
            let bound = tau * ctx.eps_prime + 2.0 * nj as f64 * (-tau * k_a).exp();
            TauLine {
                tau,
                lhs: worst.0,
                bound,
                holds: worst.0 <= bound,
                slack: worst.0 / bound,
                worst_point: ctx.grid.point(worst.1),
            }
        })
        .collect();
    Corollary3Report {
        taus: lines,
        k_a,
        assumption_b_as_stated: tied == 0,
        tied_points: tied,
        tie_tolerance: tol,
        eps_prime: ctx.eps_prime,
        note: if tied == 0 {
            "(B) holds as stated".into()
        } else {
            format!(
                "(B) fails as stated at {tied} grid points (tied maximisers: a state with no mass makes its action irrelevant); \
                 checked instead with K_A = the gap to the best strictly smaller value, which is what the proof's Lemma 7 uses with argmaxe"
            )
        },
    }
}
