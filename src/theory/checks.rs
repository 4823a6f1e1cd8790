//! The checks of Theorem 2 and Corollary 3 (paper §3; proofs in appendix C), each step on its own,
//! for the Q-table of any tabular learner ([`crate::learn::Learned`] with a [`QTable`]).
//!
//! A [`Context`] holds what does not depend on the learner: the exact projected Q̌ (policy
//! iteration), the certified reference Q ([`crate::exact::reference`]) on Š_n and on a sample S, and
//! the constants ([`super::constants`]). Then, for a learned table Q̌_N:
//!
//! * **Theorem 2**: lhs = sup over S of |Q̌_N(Proj μ, ã) − Q(μ, ã)| + ρ_Q, against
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
//!
//! **Informative.** Any two tables with values in [min f̃, max f̃]/(1−γ) differ by at most the
//! *trivial bound* (max f̃ − min f̃)/(1−γ) (for Corollary 3: √2, the largest ℓ2 distance between two
//! distributions). A bound at or above it holds whatever the code computes, so every check reports
//! `informative` = bound < trivial bound; a pass that is not informative says nothing.

use rand::SeedableRng;
use rand_pcg::Pcg64;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::constants::{lipschitz_f, lipschitz_phi, lipschitz_v, Constant, Constants};
use crate::error::{Error, Result};
use crate::exact::reference::{Reference, ReferenceSettings};
use crate::exact::{pi, ProjectedMdp, Status};
use crate::learn::{Env, Learned, Learner, QTable, TrainingReport};
use crate::metrics::sup_distance;
use crate::model::{MeanFieldModel, Sampled};
use crate::simplex::{uniform_simplex, SimplexGrid};

/// Settings of a theorem check (what does not depend on the learner).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CheckSettings {
    /// Grid resolution n (the learner's table must be on Š_n).
    pub n: usize,
    /// Seed of the sample S and of the L_V estimate.
    pub seed: u64,
    /// Uniform random points in the sample S.
    pub sample_random: usize,
    /// The reference's settings.
    pub reference: ReferenceSettings,
    /// Policy iteration's evaluation limit for the exact Q̌ (reaching it is `exact_status`).
    pub exact_max_iter: usize,
    /// The local maximisation of every sup over μ ([`crate::supremum`]).
    pub sup: crate::supremum::SupSettings,
    /// The certified upper bounds on the sups (branch-and-bound, [`crate::supremum::branch_and_bound`])
    /// are computed when Š_n has at most this many points; 0 turns them off (their fields are then
    /// null, with the reason in `upper_note`).
    pub certify_grid_max: usize,
    /// How far the branch-and-bound refines each upper bound.
    pub bound: crate::supremum::BoundSettings,
}

impl Default for CheckSettings {
    fn default() -> Self {
        CheckSettings {
            n: 4,
            seed: 0,
            sample_random: 200,
            exact_max_iter: 10_000,
            // two climbs of 120 evaluations: the branch-and-bound's cells add their own values
            // and bracket the sup from above
            sup: crate::supremum::SupSettings {
                starts: 2,
                max_evals: 120,
                ..crate::supremum::SupSettings::default()
            },
            certify_grid_max: 100_000,
            bound: crate::supremum::BoundSettings::default(),
            reference: ReferenceSettings {
                fine_grid: 24,
                sample_grid: 6,
                sample_random: 200,
                ..ReferenceSettings::default()
            },
        }
    }
}

/// The steps of the proof of Theorem 2 (appendix C).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StepId {
    /// ‖Q̌_N − Q̌‖∞ ≤ ε.
    Step1,
    /// ‖Q̌ − Q‖∞ on Š ≤ γ/(1−γ)·L_V(1+L_Φ)·ε_S.
    Step2,
    /// |Q(Proj μ, ã) − Q(μ, ã)| ≤ (L_f̃ + γL_V L_Φ)·ε_S.
    Step3,
}

/// One step of a proof, checked.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Step {
    /// Which step.
    pub id: StepId,
    /// Its statement.
    pub name: String,
    /// The measured left side (reference error added).
    pub lhs: f64,
    /// The bound.
    pub bound: f64,
    /// lhs ≤ bound.
    pub holds: bool,
    /// lhs / bound.
    pub slack: f64,
    /// bound < the trivial bound (see the module docs): the step could have failed.
    pub informative: bool,
    /// For a sup over μ: the sample's value (`lhs` is the maximised one, ≥ it).
    pub lhs_sampled: Option<f64>,
    /// For a sup over μ: a certified upper bound (see [`Theorem2Report::lhs_upper`]).
    pub lhs_upper: Option<f64>,
    /// lhs_upper ≤ bound: the step is proved, not only measured (None without an upper bound).
    pub certified: Option<bool>,
    /// The verdict is `undecided` ([`verdict`]): neither certified nor refuted with this reference
    /// and these bounds (a failure of `holds` is then not a finding).
    #[serde(default)]
    pub inconclusive: bool,
    /// A certified lower bound on the true left side: the measured value at the witness minus the
    /// reference's error in it (the true value there is at least this).
    #[serde(default)]
    pub lhs_lower: Option<f64>,
    /// Where the left side is attained (for a max or a sup), so anyone can recompute it.
    #[serde(default)]
    pub witness: Option<Witness>,
    /// certified (lhs_upper ≤ bound), refuted (lhs_lower > bound) or undecided.
    #[serde(default)]
    pub verdict: Verdict,
    /// How `lhs_upper` was obtained, or why it is null.
    #[serde(default)]
    pub upper_note: Option<String>,
}

/// A check's verdict, from a certified lower and upper bound on its left side.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Verdict {
    /// The certified upper bound is at most the bound: the inequality is proved.
    Certified,
    /// The certified lower bound exceeds the bound: the inequality is false (at the witness).
    Refuted,
    /// Neither (both numbers are in the report).
    #[default]
    Undecided,
}

/// The one rule for a check's verdict (steps, Theorem 2, the report): certified when `upper` ≤
/// `bound`, refuted when `lower` > `bound`, else undecided — and undecided whenever the bound or
/// either end is NaN.
pub fn verdict(lower: Option<f64>, upper: Option<f64>, bound: f64) -> Verdict {
    if bound.is_nan() || lower.is_some_and(f64::is_nan) || upper.is_some_and(f64::is_nan) {
        return Verdict::Undecided;
    }
    if upper.is_some_and(|u| u <= bound) {
        Verdict::Certified
    } else if lower.is_some_and(|l| l > bound) {
        Verdict::Refuted
    } else {
        Verdict::Undecided
    }
}

/// Where a sup or a max is attained: μ, the feedback, and the value measured there (without the
/// reference's error).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Witness {
    /// The distribution μ.
    pub mu: Vec<f64>,
    /// The feedback index ã.
    pub feedback: usize,
    /// Proj μ on Š_n.
    pub projected: Vec<f64>,
    /// The measured value there (e.g. |Q̌_N(Proj μ, ã) − Q_ref(μ, ã)|).
    pub value: f64,
}

fn step(id: StepId, name: &str, lhs: f64, bound: f64, trivial: f64) -> Step {
    Step {
        id,
        name: name.into(),
        lhs,
        bound,
        holds: lhs <= bound,
        slack: lhs / bound,
        informative: bound < trivial,
        lhs_sampled: None,
        lhs_upper: None,
        certified: None,
        inconclusive: false,
        lhs_lower: None,
        witness: None,
        verdict: Verdict::Undecided,
        upper_note: None,
    }
}

impl Step {
    /// Sets the certified bounds on the left side and the verdict they give.
    fn with_bounds(mut self, lower: Option<f64>, upper: Option<f64>, note: Option<String>) -> Self {
        self.lhs_lower = lower;
        self.lhs_upper = upper;
        self.certified = upper.map(|u| u <= self.bound);
        self.verdict = verdict(lower, upper, self.bound);
        self.inconclusive = self.verdict == Verdict::Undecided;
        self.upper_note = note;
        self
    }

    fn with_sampled(mut self, sampled: f64) -> Self {
        self.lhs_sampled = Some(sampled);
        self
    }

    fn with_witness(mut self, w: Witness) -> Self {
        self.witness = Some(w);
        self
    }
}

/// The robust Theorem 2 check (proofs/robust.md R9): the ball, and what differs from the nominal
/// check. Q̌_R is robust value iteration's (no policy iteration, R1), so it carries its certified
/// stop into every step that uses it.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RobustCheck {
    /// The radius m > 0 of the Wasserstein ball around the noise law.
    pub radius: f64,
    /// Its order q.
    pub order: f64,
    /// The λ rule of the robust operator (exact, peer, or a list).
    pub lambda_grid: String,
    /// The nominal L_Φ (the expectation under p̂), beside the robust L_Φ^B the bounds use.
    pub l_phi_nominal: f64,
    /// The certified bound γ·(γ/(1−γ)‖V_k − V_{k−1}‖∞) of robust value iteration's Q̌_R: its
    /// distance to the robust projected Q̌; added to step 1's and step 2's intervals and to ε.
    pub exact_q_error: f64,
    /// Robust value iteration's sweeps on Š_n.
    pub exact_iterations: usize,
}

/// Everything the checks need that does not depend on the learner, computed once.
pub struct Context<'a, M: ?Sized> {
    /// The model (for the exact solution and the reference; a learner sees only its simulator).
    pub model: &'a M,
    /// The settings.
    pub settings: CheckSettings,
    /// Š_n.
    pub grid: SimplexGrid,
    /// The exact projected Q̌ (|Š| × |Ã|).
    pub q_exact: Vec<f64>,
    /// Whether policy iteration converged (the checks are reported either way, with this status).
    pub exact_status: Status,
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
    /// The robust problem's ball and what it changes (`None`: the nominal check).
    pub robust: Option<RobustCheck>,
    /// The trivial bound (max f̃ − min f̃)/(1 − γ) on any difference of two Q-tables in range.
    pub trivial_bound: f64,
    /// Step 3's sup (it does not depend on the learner), computed once: (sampled, best, witness,
    /// certified lower bound, certified upper bound, how).
    #[allow(clippy::type_complexity)] // one tuple, filled once in `theorem2_with`
    pub step3: std::sync::OnceLock<(f64, f64, Witness, f64, Option<f64>, Option<String>)>,
}

fn q_rows<M: MeanFieldModel + ?Sized>(
    r: &Reference<'_, M>,
    pts: &[Vec<f64>],
    nj: usize,
) -> Vec<f64> {
    pts.par_iter()
        .flat_map_iter(|mu| (0..nj).map(move |j| r.q(mu, j)))
        .collect()
}

/// The sample S of the module docs for Š_n on d states.
pub fn theorem2_sample(
    grid: &SimplexGrid,
    seed: u64,
    sample_random: usize,
) -> Result<Vec<Vec<f64>>> {
    let (n, d) = (grid.n(), grid.dim());
    let mut sample: Vec<Vec<f64>> = (0..grid.size()).map(|i| grid.point(i)).collect();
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
    let mut rng = Pcg64::seed_from_u64(seed ^ 0x5eed);
    for _ in 0..sample_random {
        sample.push(uniform_simplex(d, &mut rng));
    }
    Ok(sample)
}

/// An estimate of L_V from the reference V*: max |V(μ+δv) − V(μ)|/δ over 100 random interior μ
/// (seeded by `seed`) and the unit tangent basis v, δ = 1e-3 (a searched max: a lower estimate of
/// the Lipschitz constant of the reference's V).
pub fn empirical_l_v<M: MeanFieldModel + ?Sized>(
    reference: &Reference<'_, M>,
    d: usize,
    seed: u64,
) -> f64 {
    let mut rng = Pcg64::seed_from_u64(seed ^ 0x1f);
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
                    let up: Vec<f64> = mu.iter().zip(b).map(|(m, v)| m + delta * v).collect();
                    (reference.value(&up).0 - reference.value(&mu).0).abs() / delta
                })
                .fold(0.0, f64::max)
        })
        .fold(0.0, f64::max)
}

impl<'a, M: MeanFieldModel + ?Sized> Context<'a, M> {
    /// Solves the projected problem exactly, builds the reference, the sample and the constants.
    pub fn build(model: &'a M, settings: &CheckSettings) -> Result<Self> {
        Self::build_with(model, settings, None)
    }

    /// [`Context::build`] for the robust problem of a ball around the noise law (proofs/robust.md
    /// R9), or the nominal check for `None` or radius 0 (bit for bit): Q̌_R by robust value
    /// iteration to a certified stop, the robust reference ([`Reference::build_with`]), and the
    /// robust constants L_Φ^B ([`super::constants::lipschitz_phi_robust`]) and L_V^B = L_f̃/(1 −
    /// γL_Φ^B) (R9 T1–T2). ε' and the steps' bounds keep the paper's form with these constants
    /// (R9 T4–T6).
    pub fn build_with(
        model: &'a M,
        settings: &CheckSettings,
        ball: Option<&crate::exact::robust::Ambiguity>,
    ) -> Result<Self> {
        let ball = ball.filter(|b| !b.is_nominal());
        let d = model.n_states();
        let nj = model.n_feedbacks();
        let grid = SimplexGrid::new(settings.n, d)?;
        let mdp = ProjectedMdp::build(model, grid.clone())?;
        let (q_exact, exact_status, robust) = match ball {
            None => {
                let exact = pi::policy_iteration(&mdp, settings.exact_max_iter);
                (mdp.q_table(&exact.values), exact.status, None)
            }
            Some(b) => {
                use crate::exact::robust::{robust_value_iteration, RobustMdp};
                let rmdp = RobustMdp::new(&mdp, b.clone())?;
                let g = model.gamma();
                let tol = 1e-12 * (1.0 + model.reward_bound() / (1.0 - g));
                let sol =
                    robust_value_iteration(&rmdp, tol, crate::exact::reference::ROBUST_MAX_SWEEPS);
                let bound = sol.error_bound.unwrap_or(f64::INFINITY);
                let info = RobustCheck {
                    radius: b.radius,
                    order: b.order,
                    lambda_grid: b.lambda.spec(),
                    l_phi_nominal: lipschitz_phi(model).value,
                    exact_q_error: g * bound,
                    exact_iterations: sol.iterations,
                };
                (rmdp.q_table(&sol.values), sol.status, Some(info))
            }
        };
        let reference = Reference::build_with(model, &settings.reference, ball)?;
        let grid_pts: Vec<Vec<f64>> = (0..grid.size()).map(|i| grid.point(i)).collect();
        let q_ref_grid = q_rows(&reference, &grid_pts, nj);
        let sample = theorem2_sample(&grid, settings.seed, settings.sample_random)?;
        let q_ref_sample = q_rows(&reference, &sample, nj);
        let g = model.gamma();
        let lf = lipschitz_f(model);
        let lphi = match ball {
            Some(b) => super::constants::lipschitz_phi_robust(model, b),
            None => lipschitz_phi(model),
        };
        let lv = lipschitz_v(g, &lf, &lphi, || {
            empirical_l_v(&reference, d, settings.seed)
        });
        let eps_s = grid.eps_s();
        let (lo, hi) = model.reward_range();
        Ok(Context {
            model,
            settings: settings.clone(),
            grid,
            q_exact,
            exact_status,
            robust,
            reference,
            q_ref_grid,
            sample,
            q_ref_sample,
            constants: Constants {
                l_f: lf,
                l_phi: lphi,
                l_v: lv,
                eps_s: Constant::new(
                    eps_s,
                    true,
                    "√(r(d−r)/d)/n, r = min(n, ⌊d/2⌋) (proofs/projection.md)",
                ),
                gamma: Constant::new(g, true, "the model's discount per step"),
            },
            trivial_bound: (hi - lo) / (1.0 - g),
            step3: std::sync::OnceLock::new(),
        })
    }

    /// ε' − ε = [γ(2−γ)/(1−γ)·L_V(1+L_Φ) + L_f̃]·ε_S.
    pub fn eps_s_part(&self) -> f64 {
        let c = &self.constants;
        let g = c.gamma.value;
        (g * (2.0 - g) / (1.0 - g) * c.l_v.value * (1.0 + c.l_phi.value) + c.l_f.value)
            * c.eps_s.value
    }

    /// The learner's table, checked against this context's grid.
    fn table<'l>(&self, learned: &'l Learned) -> Result<&'l QTable> {
        let t = learned.q_table.as_ref().ok_or_else(|| {
            Error::unknown(
                "learner",
                &learned.report.learner,
                "a tabular learner (the theorem checks need a Q-table)",
            )
        })?;
        if t.grid.n() != self.grid.n() || t.grid.dim() != self.grid.dim() {
            return Err(Error::range(
                "learner grid",
                t.grid.n(),
                format!("the check's grid n = {}", self.grid.n()),
            ));
        }
        Ok(t)
    }
}

/// The report of the Theorem 2 check.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Theorem2Report {
    /// sup over μ of max_ã |Q̌_N(Proj μ, ã) − Q(μ, ã)| + ρ_Q: the sample's maximum, then climbed
    /// ([`crate::supremum`]).
    pub lhs: f64,
    /// The same over the sample S alone.
    pub lhs_sampled: f64,
    /// A certified upper bound on the sup over the whole simplex (every constant certified):
    /// branch-and-bound over cells, each bounded through the true Q's Lipschitz constant
    /// L_Q = L_f̃ + γL_V L_Φ (see `sup_upper`, proofs/theorem2.md T8); null with the reason in
    /// `upper_note` otherwise.
    pub lhs_upper: Option<f64>,
    /// Where the maximised left side is attained.
    pub argmax: Vec<f64>,
    /// ε = ‖Q̌_N − Q̌‖∞.
    pub eps: f64,
    /// ε'.
    pub eps_prime: f64,
    /// lhs ≤ ε'.
    pub holds: bool,
    /// lhs / ε'.
    pub slack: f64,
    /// ε' < the trivial bound: the theorem could have failed here.
    pub informative: bool,
    /// lhs_upper ≤ ε': the inequality is proved on the whole simplex, not only measured (None
    /// without an upper bound).
    pub certified: Option<bool>,
    /// The verdict is `undecided`: neither certified nor refuted (the one definition of "not
    /// decided", [`verdict`]).
    pub inconclusive: bool,
    /// A certified lower bound on the true sup: the measured value at the witness less ρ_Q.
    #[serde(default)]
    pub lhs_lower: Option<f64>,
    /// Where the left side is attained (μ, the feedback, Proj μ and the measured value).
    #[serde(default)]
    pub witness: Option<Witness>,
    /// How `lhs_upper` was obtained (cells, seconds, why it stopped), or why it is null.
    #[serde(default)]
    pub upper_note: Option<String>,
    /// certified (lhs_upper ≤ ε'), refuted (lhs_lower > ε') or undecided ([`verdict`]).
    #[serde(default)]
    pub verdict: Verdict,
    /// The trivial bound (max f̃ − min f̃)/(1 − γ).
    pub trivial_bound: f64,
    /// The constants with their labels.
    pub constants: Constants,
    /// Steps 1–3 of the proof (in order; see [`Theorem2Report::step`]).
    pub steps: Vec<Step>,
    /// ρ_Q, the reference's bound on Q, added to every left side.
    pub reference_q_bound: f64,
    /// |S|.
    pub sample_size: usize,
    /// n.
    pub n: usize,
    /// γ per step.
    pub gamma: f64,
    /// κ (MFQ learners).
    pub kappa: Option<f64>,
    /// N_epi (MFQ learners).
    pub episodes: Option<usize>,
    /// The learner's seed.
    pub seed: Option<u64>,
    /// The learner.
    pub learner: String,
    /// MFQ's run (its training details; for other learners, theirs).
    pub mfq: serde_json::Value,
    /// The learner's training report.
    pub training: TrainingReport,
    /// Whether every constant used is certified (else the check is only as good as the estimates).
    pub all_certified: bool,
    /// Whether the exact projected solve converged.
    pub exact_status: Status,
    /// The audits of the ingredients (L_Φ, L_f̃, ε_S) against independent measurements.
    pub audits: Vec<super::audit::Audit>,
    /// Whether every audit holds (if not, `holds` rests on a wrong ingredient).
    pub audits_hold: bool,
    /// The robust check's ball and what it changes (null: the nominal check; proofs/robust.md R9).
    #[serde(default)]
    pub robust: Option<RobustCheck>,
}

impl Theorem2Report {
    /// The step `id`.
    pub fn step(&self, id: StepId) -> &Step {
        self.steps
            .iter()
            .find(|s| s.id == id)
            .expect("every report has the three steps")
    }
}

fn detail<T: serde::de::DeserializeOwned>(r: &TrainingReport, key: &str) -> Option<T> {
    r.details
        .get(key)
        .and_then(|v| serde_json::from_value(v.clone()).ok())
}

/// Checks Theorem 2 and each step of its proof for the learner's table, with ε the measured
/// ‖Q̌_N − Q̌‖∞ (see [`theorem2_with`]).
pub fn theorem2<M: MeanFieldModel + ?Sized>(
    ctx: &Context<'_, M>,
    learned: &Learned,
) -> Result<Theorem2Report> {
    theorem2_with(ctx, learned, None)
}

/// The ranks of the points of Š_n within `radius` of `c` (Euclidean), by enumerating the lattice
/// coordinate by coordinate with the partial distance pruned.
pub fn grid_points_near(grid: &SimplexGrid, c: &[f64], radius: f64) -> Vec<usize> {
    let (n, d) = (grid.n(), grid.dim());
    let nf = n as f64;
    let r2 = radius * radius;
    let mut out = Vec::new();
    // depth-first over the coordinates: (coordinate, mass left, partial squared distance)
    let mut k = vec![0u32; d];
    let mut stack: Vec<(usize, usize, f64, usize)> = Vec::new(); // (i, left, acc, next value)
    let range = |i: usize, left: usize| {
        let lo = ((c[i] - radius) * nf).ceil().max(0.0) as usize;
        let hi = (((c[i] + radius) * nf).floor().max(0.0) as usize).min(left);
        (lo, hi)
    };
    stack.push((0, n, 0.0, range(0, n).0));
    while let Some((i, left, acc, v)) = stack.pop() {
        if i + 1 == d {
            let x = left as f64 / nf - c[i];
            if acc + x * x <= r2 {
                k[i] = left as u32;
                out.push(grid.rank(&k));
            }
            continue;
        }
        let (_, hi) = range(i, left);
        if v > hi {
            continue;
        }
        // come back for the next value of this coordinate, then go deeper with this one
        stack.push((i, left, acc, v + 1));
        let x = v as f64 / nf - c[i];
        let a = acc + x * x;
        if a <= r2 {
            k[i] = v as u32;
            stack.push((i + 1, left - v, a, range(i + 1, left - v).0));
        }
    }
    out
}

/// A certified upper bound on sup over μ of max_ã |T(Proj μ, ã) − Q(μ, ã)| for a table T on Š_n
/// (the learner's, or Q_ref on the grid for step 3), by [`crate::supremum::branch_and_bound`]: on a
/// cell in the ball of centre c and radius r, every μ projects to a grid point μ̌ within
/// |Proj c − c| + 2r of c (|Proj μ − μ| ≤ |Proj c − μ|), and |Q(μ) − Q_ref(c)| ≤ L_Q·r + ρ_Q with
/// L_Q = L_f̃ + γL_V L_Φ the true Q's Lipschitz constant, so the sup over the cell is at most
/// max over those μ̌ and ã of |T(μ̌, ã) − Q_ref(c, ã)| + L_Q·r + `extra` (`extra` = ρ_Q, or 2ρ_Q
/// when T is itself Q_ref, within ρ_Q of Q). It stops once the upper bound is at most `bound` or
/// the best value less `lower_err` exceeds it. Err(reason) when a constant is estimated, the
/// bounds are turned off, or the grid is too large.
fn sup_upper<M: MeanFieldModel + ?Sized>(
    ctx: &Context<'_, M>,
    table: &[f64],
    extra: f64,
    bound: f64,
    lower_err: f64,
) -> std::result::Result<crate::supremum::Bounded, String> {
    let c = &ctx.constants;
    if !c.all_certified() {
        return Err("a Lipschitz constant is estimated, not certified".into());
    }
    if ctx.grid.size() > ctx.settings.certify_grid_max {
        return Err(format!(
            "|Š_n| = {} exceeds certify_grid_max = {}",
            ctx.grid.size(),
            ctx.settings.certify_grid_max
        ));
    }
    let nj = ctx.model.n_feedbacks();
    let l_q = c.l_f.value + c.gamma.value * c.l_v.value * c.l_phi.value;
    let grid = &ctx.grid;
    let cell = |x: &[f64], r: f64| {
        let pc = grid.project_rank(x);
        let d0 = crate::simplex::dist(&grid.point(pc), x);
        let q: Vec<f64> = (0..nj).map(|j| ctx.reference.q(x, j)).collect();
        let (mut value, mut tag) = (f64::NEG_INFINITY, 0);
        for (j, qj) in q.iter().enumerate() {
            let v = (table[pc * nj + j] - qj).abs();
            if v.is_nan() || v > value {
                (value, tag) = (v, j);
                if v.is_nan() {
                    break;
                }
            }
        }
        // μ̌ is Proj μ for some μ of the ball only if the ball meets the half-space of points
        // nearer to μ̌ than to Proj c: (|c − μ̌|² − |c − Proj c|²)/(2|μ̌ − Proj c|) ≤ r
        let p0 = grid.point(pc);
        let near: Vec<usize> = grid_points_near(grid, x, d0 + 2.0 * r + 1e-12)
            .into_iter()
            .filter(|&i| {
                let m = grid.point(i);
                let dc = crate::simplex::dist(&m, x);
                i == pc || dc * dc - d0 * d0 <= 2.0 * r * crate::simplex::dist(&m, &p0) + 1e-12
            })
            .collect();
        let ub = crate::bellman::nan_max(near.iter().flat_map(|&i| {
            q.iter()
                .enumerate()
                .map(move |(j, qj)| (table[i * nj + j] - qj).abs())
        }));
        crate::supremum::CellBound {
            value,
            tag,
            upper: crate::bellman::nan_max([ub, value]) + l_q * r + extra,
        }
    };
    Ok(crate::supremum::branch_and_bound(
        grid.dim(),
        cell,
        |u, best| u <= bound || best - lower_err > bound,
        &ctx.settings.bound,
    ))
}

/// The witness of a sup of |T(Proj μ, ã) − Q_ref(μ, ã)| at μ: the feedback where it is attained.
fn witness_at<M: MeanFieldModel + ?Sized>(
    ctx: &Context<'_, M>,
    table: &[f64],
    mu: &[f64],
) -> Witness {
    let nj = ctx.model.n_feedbacks();
    let i = ctx.grid.project_rank(mu);
    let (mut value, mut feedback) = (f64::NEG_INFINITY, 0);
    for j in 0..nj {
        let v = (table[i * nj + j] - ctx.reference.q(mu, j)).abs();
        if v > value || v.is_nan() {
            (value, feedback) = (v, j);
        }
    }
    Witness {
        mu: mu.to_vec(),
        feedback,
        projected: ctx.grid.point(i),
        value,
    }
}

/// The audits of the context's constants (see [`super::audit`]).
pub fn ingredient_audits<M: MeanFieldModel + ?Sized>(
    ctx: &Context<'_, M>,
) -> Vec<super::audit::Audit> {
    use super::audit::{covering_audit, lipschitz_f_audit, lipschitz_phi_audit};
    let c = &ctx.constants;
    vec![
        lipschitz_phi_audit(ctx.model, c.l_phi.value, 2000, ctx.settings.seed ^ 0xa1),
        lipschitz_f_audit(ctx.model, c.l_f.value, 2000, ctx.settings.seed ^ 0xa2),
        covering_audit(&ctx.grid, c.eps_s.value, 200, ctx.settings.seed ^ 0xa3),
    ]
}

/// Theorem 2 with a claimed ε (e.g. from the rate (11)): step 1 checks the measured
/// ‖Q̌_N − Q̌‖∞ against it and ε' is built from it. With `None`, ε is the measured value and step 1
/// holds by construction.
pub fn theorem2_with<M: MeanFieldModel + ?Sized>(
    ctx: &Context<'_, M>,
    learned: &Learned,
    claimed_eps: Option<f64>,
) -> Result<Theorem2Report> {
    let t = ctx.table(learned)?;
    let nj = ctx.model.n_feedbacks();
    let g = ctx.model.gamma();
    let rho = ctx.reference.q_bound();
    let c = &ctx.constants;
    let (lf, lphi, lv, es) = (c.l_f.value, c.l_phi.value, c.l_v.value, c.eps_s.value);
    let measured = sup_distance(&t.values, &ctx.q_exact);
    // the robust Q̌_R is value iteration's, within δ of the robust projected Q̌ (0: policy
    // iteration's nominal Q̌, exact): the true ‖Q̌_N − Q̌‖∞ is in [measured − δ, measured + δ]
    let delta = ctx.robust.as_ref().map_or(0.0, |r| r.exact_q_error);
    let eps = match (claimed_eps, &ctx.robust) {
        (Some(e), _) => e,
        (None, None) => measured,
        (None, Some(_)) => measured + delta,
    };
    let eps_prime = eps + ctx.eps_s_part();
    // the two sups over μ: on the sample (with the precomputed Q_ref), then climbed
    let sampled = |table: &[f64]| -> Vec<f64> {
        (0..ctx.sample.len())
            .map(|k| {
                let i = ctx.grid.project_rank(&ctx.sample[k]);
                crate::bellman::nan_max(
                    (0..nj).map(|j| (table[i * nj + j] - ctx.q_ref_sample[k * nj + j]).abs()),
                )
            })
            .collect()
    };
    let sup_of_table = |table: &[f64]| {
        let f = |mu: &[f64]| {
            let i = ctx.grid.project_rank(mu);
            crate::bellman::nan_max(
                (0..nj).map(|j| (table[i * nj + j] - ctx.reference.q(mu, j)).abs()),
            )
        };
        crate::supremum::maximise_from(f, &ctx.sample, &sampled(table), &ctx.settings.sup)
    };
    let step3_bound = (lf + g * lv * lphi) * es;
    // a sup: the best value of the climb and of the branch-and-bound's cells, its witness, the
    // certified lower bound (best − the reference's error `k·ρ_Q`) and the certified upper bound
    let bounded = |table: &[f64], k: f64, bound: f64| {
        let climb = sup_of_table(table);
        let bb = sup_upper(ctx, table, k * rho, bound, k * rho);
        let (best, at) = match &bb {
            Ok(b) if b.best > climb.value => (b.best, b.witness.clone()),
            _ => (climb.value, climb.argmax.clone()),
        };
        let w = witness_at(ctx, table, &at);
        let (upper, note) = match &bb {
            Ok(b) => (
                Some(b.upper),
                Some(format!(
                    "branch-and-bound over the simplex: {} cells, {:.2} s, stopped: {}",
                    b.cells, b.seconds, b.stop
                )),
            ),
            Err(why) => (None, Some(why.clone())),
        };
        (climb.sampled, best, w, best - k * rho, upper, note)
    };
    let (main_sampled, main_best, main_w, main_lower, upper_main, main_note) =
        bounded(&t.values, 1.0, eps_prime);
    let (s3_sampled, s3_best, s3_w, s3_lower, upper_s3, s3_note) = ctx
        .step3
        .get_or_init(|| bounded(&ctx.q_ref_grid, 2.0, step3_bound))
        .clone();
    // step 2: a max over the grid, exact given the reference: |Q̌ − Q| ∈ [s2 − ρ_Q, s2 + ρ_Q]
    let (mut s2, mut s2_at) = (0.0f64, (0usize, 0usize));
    for i in 0..ctx.grid.size() {
        for j in 0..nj {
            let v = (ctx.q_exact[i * nj + j] - ctx.q_ref_grid[i * nj + j]).abs();
            if v > s2 || v.is_nan() {
                (s2, s2_at) = (v, (i, j));
            }
        }
    }
    let lhs = main_best + rho;
    let triv = ctx.trivial_bound;
    let step1 = step(
        StepId::Step1,
        if claimed_eps.is_some() {
            "step 1: ‖Q̌_N − Q̌‖∞ ≤ ε (ε claimed)"
        } else {
            "step 1: ‖Q̌_N − Q̌‖∞ ≤ ε (ε is this measured value)"
        },
        measured,
        eps,
        triv,
    );
    // step 1 is a max over a finite table, computed exactly (robust: up to VI's stop δ)
    let step1 = match &ctx.robust {
        None => step1.with_bounds(
            Some(measured),
            Some(measured),
            Some("a max over Š_n × Ã, computed exactly".into()),
        ),
        Some(_) => step1.with_bounds(
            Some((measured - delta).max(0.0)),
            Some(measured + delta),
            Some(format!(
                "a max over Š_n × Ã against robust value iteration's Q̌_R, within δ = {delta:.3e} of the robust Q̌ (its certified stop)"
            )),
        ),
    };
    let p2 = ctx.grid.point(s2_at.0);
    let steps = vec![
        step1,
        step(
            StepId::Step2,
            "step 2: ‖Q̌ − Q‖∞ on Š ≤ γ/(1−γ)·L_V(1+L_Φ)·ε_S",
            s2 + rho,
            g / (1.0 - g) * lv * (1.0 + lphi) * es,
            triv,
        )
        .with_bounds(
            Some(s2 - rho - delta),
            Some(s2 + rho + delta),
            Some(if ctx.robust.is_some() {
                "a max over Š_n × Ã, exact given the reference's bound ρ_Q and robust value iteration's stop δ".into()
            } else {
                "a max over Š_n × Ã, exact given the reference's bound ρ_Q".into()
            }),
        )
        .with_witness(Witness {
            mu: p2.clone(),
            feedback: s2_at.1,
            projected: p2,
            value: s2,
        }),
        step(
            StepId::Step3,
            "step 3: |Q(Proj μ, ã) − Q(μ, ã)| ≤ (L_f̃ + γL_V L_Φ)·ε_S",
            s3_best + 2.0 * rho,
            step3_bound,
            triv,
        )
        .with_sampled(s3_sampled + 2.0 * rho)
        .with_bounds(Some(s3_lower), upper_s3, s3_note)
        .with_witness(s3_w),
    ];
    // a bound built from an estimated constant proves and refutes nothing; nor does a step that
    // uses Q̌ when policy iteration did not converge
    let mut steps = steps;
    let estimated = !c.all_certified();
    let unconverged = ctx.exact_status != Status::Converged;
    for st in steps.iter_mut() {
        let why = match st.id {
            StepId::Step1 | StepId::Step2 if unconverged => Some(format!(
                "undecided: the exact Q̌ is not converged ({:?})",
                ctx.exact_status
            )),
            StepId::Step2 | StepId::Step3 if estimated => {
                Some("undecided: the bound uses an estimated constant (L_V)".to_string())
            }
            _ => None,
        };
        if let Some(w) = why {
            st.verdict = Verdict::Undecided;
            st.inconclusive = true;
            st.certified = None;
            st.upper_note = Some(match &st.upper_note {
                Some(n) => format!("{w}; {n}"),
                None => w,
            });
        }
    }
    let r = &learned.report;
    let audits = ingredient_audits(ctx);
    let v = if estimated || unconverged {
        Verdict::Undecided
    } else {
        verdict(Some(main_lower), upper_main, eps_prime)
    };
    let main_note = match (estimated, unconverged) {
        (true, _) => Some(format!(
            "undecided: ε' uses an estimated constant (L_V); {}",
            main_note.unwrap_or_default()
        )),
        (false, true) => Some(format!(
            "undecided: the exact Q̌ behind ε is not converged; {}",
            main_note.unwrap_or_default()
        )),
        _ => main_note,
    };
    Ok(Theorem2Report {
        audits_hold: audits.iter().all(|a| a.holds),
        audits,
        lhs,
        lhs_sampled: main_sampled + rho,
        lhs_upper: upper_main,
        lhs_lower: Some(main_lower),
        argmax: main_w.mu.clone(),
        witness: Some(main_w),
        upper_note: main_note,
        verdict: v,
        certified: (!estimated && !unconverged)
            .then_some(upper_main.map(|u| u <= eps_prime))
            .flatten(),
        inconclusive: v == Verdict::Undecided,
        eps,
        eps_prime,
        holds: lhs <= eps_prime,
        slack: lhs / eps_prime,
        informative: eps_prime < triv,
        trivial_bound: triv,
        all_certified: c.all_certified(),
        constants: c.clone(),
        steps,
        reference_q_bound: rho,
        sample_size: ctx.sample.len(),
        n: ctx.settings.n,
        gamma: g,
        kappa: detail(r, "kappa"),
        episodes: detail(r, "episodes"),
        seed: detail(r, "seed"),
        learner: r.learner.clone(),
        mfq: r.details.clone(),
        training: r.clone(),
        exact_status: ctx.exact_status,
        robust: ctx.robust.clone(),
    })
}

/// Runs `learner` through the simulator of `model` with `budget` calls and `seed`.
pub fn learn_on<M: MeanFieldModel + ?Sized>(
    model: &M,
    learner: &dyn Learner,
    budget: u64,
    seed: u64,
) -> Result<Learned> {
    learner.learn(Env::Finite(&Sampled::new(model)), budget, seed)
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
#[derive(Debug, Clone, Serialize, Deserialize)]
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
    /// bound < √2 (the largest ℓ2 distance between two distributions): it could have failed.
    pub informative: bool,
    /// The worst μ̌.
    pub worst_point: Vec<f64>,
}

/// The report of the Corollary 3 check.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Corollary3Report {
    /// One line per τ.
    pub taus: Vec<TauLine>,
    /// K_A: the smallest gap, over μ̌, between the best value and the best strictly smaller one
    /// (ties within `tie_tolerance` count as maximisers, as argmaxe does); +∞ (null in JSON) when
    /// no grid point has a strictly smaller value.
    pub k_a: f64,
    /// Whether (B) holds as the paper states it (no ties: every non-maximiser is ≥ K_A below).
    pub assumption_b_as_stated: bool,
    /// Grid points whose reference Q has tied maximisers.
    pub tied_points: usize,
    /// The tie tolerance.
    pub tie_tolerance: f64,
    /// ε' from Theorem 2.
    pub eps_prime: f64,
    /// The number of τ whose bound is informative.
    pub informative: usize,
    /// What is checked when (B) fails as stated.
    pub note: String,
}

/// Checks Corollary 3 for each τ with the learner's table.
pub fn corollary3<M: MeanFieldModel + ?Sized>(
    ctx: &Context<'_, M>,
    learned: &Learned,
    taus: &[f64],
) -> Result<Corollary3Report> {
    let t = ctx.table(learned)?;
    let nj = ctx.model.n_feedbacks();
    let tol = 2.0 * ctx.reference.q_bound() + 1e-12;
    let np = ctx.grid.size();
    // robust: ε against value iteration's Q̌_R, plus its certified stop δ (as in Theorem 2)
    let eps = match &ctx.robust {
        None => sup_distance(&t.values, &ctx.q_exact),
        Some(r) => sup_distance(&t.values, &ctx.q_exact) + r.exact_q_error,
    };
    let eps_prime = eps + ctx.eps_s_part();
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
    let lines: Vec<TauLine> = taus
        .iter()
        .map(|&tau| {
            let mut worst = (0.0, 0usize);
            for i in 0..np {
                let s = softmax(&t.values[i * nj..(i + 1) * nj], tau);
                let a = argmaxe(&ctx.q_ref_grid[i * nj..(i + 1) * nj], tol);
                let dist = s
                    .iter()
                    .zip(&a)
                    .map(|(x, y)| (x - y).powi(2))
                    .sum::<f64>()
                    .sqrt();
                if dist > worst.0 || dist.is_nan() {
                    worst = (dist, i);
                }
            }
            let bound = tau * eps_prime + 2.0 * nj as f64 * (-tau * k_a).exp();
            TauLine {
                tau,
                lhs: worst.0,
                bound,
                holds: worst.0 <= bound,
                slack: worst.0 / bound,
                informative: bound < std::f64::consts::SQRT_2,
                worst_point: ctx.grid.point(worst.1),
            }
        })
        .collect();
    Ok(Corollary3Report {
        informative: lines.iter().filter(|l| l.informative).count(),
        taus: lines,
        k_a,
        assumption_b_as_stated: tied == 0,
        tied_points: tied,
        tie_tolerance: tol,
        eps_prime,
        note: if tied == 0 {
            "(B) holds as stated".into()
        } else {
            format!(
                "(B) fails as stated at {tied} grid points (tied maximisers: a state with no mass makes its action irrelevant); \
                 checked instead with K_A = the gap to the best strictly smaller value, which is what the proof's Lemma 7 uses with argmaxe"
            )
        },
    })
}

impl std::fmt::Display for Theorem2Report {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "Theorem 2 on Š_{} (γ = {}, learner {}): lhs {:.4e} [certified range {}, {}] vs ε' = {:.4e}: {}{} (slack {:.3})",
            self.n,
            self.gamma,
            self.learner,
            self.lhs,
            self.lhs_lower.map_or("—".into(), |v| format!("{v:.4e}")),
            self.lhs_upper.map_or("— (no upper bound)".into(), |v| format!("{v:.4e}")),
            self.eps_prime,
            match (self.verdict, self.holds) {
                (Verdict::Certified, _) => "certified",
                (Verdict::Refuted, _) => "REFUTED",
                (Verdict::Undecided, true) => "holds where measured, not certified",
                (Verdict::Undecided, false) =>
                    "undecided (the measured side exceeds ε', the certified lower bound does not)",
            },
            if self.informative {
                ""
            } else {
                ", vacuous here (ε' ≥ the trivial bound)"
            },
            self.slack
        )?;
        writeln!(
            f,
            "  ε = {:.4e}, trivial bound {:.4e}",
            self.eps, self.trivial_bound
        )?;
        if let Some(r) = &self.robust {
            writeln!(
                f,
                "  robust: Wasserstein-{} ball of radius {} (λ rule {}); Q̌_R by robust value iteration ({} sweeps, within {:.2e}); L_Φ^B = {:.6} against the nominal L_Φ = {:.6} (proofs/robust.md R9)",
                r.order,
                r.radius,
                r.lambda_grid,
                r.exact_iterations,
                r.exact_q_error,
                self.constants.l_phi.value,
                r.l_phi_nominal
            )?;
        }
        for (k, c) in self.constants.all() {
            writeln!(f, "  {k} = {:.6} ({:?})", c.value, c.label)?;
        }
        for st in &self.steps {
            writeln!(
                f,
                "  {}: {:.4e} [{}, {}] ≤ {:.4e}: {}{}",
                st.name,
                st.lhs,
                st.lhs_lower.map_or("—".into(), |v| format!("{v:.4e}")),
                st.lhs_upper.map_or("—".into(), |v| format!("{v:.4e}")),
                st.bound,
                match (st.verdict, st.holds) {
                    (Verdict::Certified, _) => "certified",
                    (Verdict::Refuted, _) => "REFUTED",
                    (Verdict::Undecided, true) => "holds where measured, not certified",
                    (Verdict::Undecided, false) => "undecided",
                },
                if st.informative { "" } else { " (vacuous)" }
            )?;
        }
        Ok(())
    }
}

impl std::fmt::Display for Corollary3Report {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "Corollary 3: K_A = {:.4e}, ε' = {:.4e}; {}",
            self.k_a, self.eps_prime, self.note
        )?;
        for l in &self.taus {
            writeln!(
                f,
                "  τ = {}: {:.4e} ≤ {:.4e}: {}{}",
                l.tau,
                l.lhs,
                l.bound,
                l.holds,
                if l.informative {
                    ""
                } else {
                    " (vacuous: bound ≥ √2)"
                }
            )?;
        }
        Ok(())
    }
}
