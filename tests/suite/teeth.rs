//! Every check fails when an ingredient is wrong: each test feeds a deliberately broken input and
//! asserts that the check reports a failure, beside the same check passing on the correct input
//! (proofs/theorem2.md T7 names each one beside the step it attacks).

use super::common;
use common::{light_sup, quick_reference, tight_reference};

use mfrl::exact::reference::Reference;
use mfrl::learn::mfq::{MfqLearner, MfqSettings};
use mfrl::learn::Learned;
use mfrl::model::cyber::Cyber;
use mfrl::model::MeanFieldModel;
use mfrl::simplex::{uniform_simplex, SimplexGrid};
use mfrl::theory::audit::{admissible_audit, covering_audit, value_bound_audit};
use mfrl::theory::checks::{
    learn_on, theorem2, theorem2_with, CheckSettings, Context, StepId, Verdict,
};
use rand::SeedableRng;

/// The cyber context on Š_16 (where Theorem 2 is informative) and MFQ's table after 1000 episodes.
fn cyber16(m: &Cyber) -> (Context<'_, Cyber>, Learned) {
    let s = CheckSettings {
        n: 16,
        reference: quick_reference(),
        sample_random: 40,
        sup: light_sup(),
        certify_grid_max: 0,
        ..CheckSettings::default()
    };
    let ctx = Context::build(m, &s).unwrap();
    let l = MfqLearner::new(
        16,
        MfqSettings {
            kappa: 0.75,
            episodes: 1000,
            seed: 0,
            visit: Default::default(),
            variant: Default::default(),
        },
    )
    .unwrap();
    let pairs = (ctx.grid.size() * m.n_feedbacks()) as u64;
    let learned = learn_on(m, &l, 1000 * pairs, 0).unwrap();
    (ctx, learned)
}

/// The cyber16 context and table, built once for every test here that uses them (a build takes
/// a few seconds): each test holds the lock, and the guard puts
/// back the constants, Q̌, Q_ref on the grid, the table and step 3's cache when dropped, also when
/// the test fails.
struct Shared {
    guard: std::sync::MutexGuard<'static, (Context<'static, Cyber>, Learned)>,
    constants: mfrl::theory::constants::Constants,
    q_exact: Vec<f64>,
    q_ref_grid: Vec<f64>,
    table: Vec<f64>,
}

fn shared() -> Shared {
    use std::sync::{Mutex, OnceLock};
    static MODEL: OnceLock<Cyber> = OnceLock::new();
    static CTX: OnceLock<Mutex<(Context<'static, Cyber>, Learned)>> = OnceLock::new();
    let m = MODEL.get_or_init(Cyber::default_model);
    let guard = CTX
        .get_or_init(|| Mutex::new(cyber16(m)))
        .lock()
        .unwrap_or_else(|e| e.into_inner());
    Shared {
        constants: guard.0.constants.clone(),
        q_exact: guard.0.q_exact.clone(),
        q_ref_grid: guard.0.q_ref_grid.clone(),
        table: guard.1.q_table.as_ref().unwrap().values.clone(),
        guard,
    }
}

impl Drop for Shared {
    fn drop(&mut self) {
        let (ctx, learned) = &mut *self.guard;
        ctx.constants = self.constants.clone();
        ctx.q_exact.clone_from(&self.q_exact);
        ctx.q_ref_grid.clone_from(&self.q_ref_grid);
        ctx.step3 = std::sync::OnceLock::new();
        learned
            .q_table
            .as_mut()
            .unwrap()
            .values
            .clone_from(&self.table);
    }
}

fn audit<'r>(
    r: &'r mfrl::theory::checks::Theorem2Report,
    name: &str,
) -> &'r mfrl::theory::audit::Audit {
    r.audits.iter().find(|a| a.name == name).unwrap()
}

/// (A1) L_Φ or L_f̃ halved: the Lipschitz audits see ratios above the claim (they reach 99.9% of
/// the true constants near the vertices), so the report's audits fail; with the certified constants
/// they hold.
#[test]
fn halved_lipschitz_constants_fail_their_audits() {
    let mut sh = shared();
    let (ctx, learned) = &mut *sh.guard;
    let r = theorem2(ctx, learned).unwrap();
    assert!(r.audits_hold && r.holds && r.informative);
    ctx.constants.l_phi.value /= 2.0;
    let r = theorem2(ctx, learned).unwrap();
    assert!(
        !audit(&r, "L_Phi").holds && !r.audits_hold,
        "{:?}",
        r.audits
    );
    ctx.constants.l_phi.value *= 2.0;
    ctx.constants.l_f.value /= 2.0;
    let r = theorem2(ctx, learned).unwrap();
    assert!(!audit(&r, "L_f").holds && !r.audits_hold, "{:?}", r.audits);
}

/// (A3) ε_S understated by 10%: the deep holes of Š_16 are exactly ε_S from the grid (brute force
/// over all 969 points), so the covering audit fails; the exact ε_S passes.
#[test]
fn understated_covering_radius_fails_its_audit() {
    let g = SimplexGrid::new(16, 4).unwrap();
    assert!(covering_audit(&g, g.eps_s(), 100, 0).holds);
    let a = covering_audit(&g, 0.9 * g.eps_s(), 100, 0);
    assert!(!a.holds && (a.observed - g.eps_s()).abs() < 1e-12, "{a:?}");
    // and through the theorem check's own audits
    let mut sh = shared();
    let (ctx, learned) = &mut *sh.guard;
    ctx.constants.eps_s.value *= 0.9;
    let r = theorem2(ctx, learned).unwrap();
    assert!(!audit(&r, "eps_S").holds && !r.audits_hold);
}

/// The reference shifted by twice its certified bound ρ: shifted up, its true Bellman residual
/// gives ‖TV − V‖/(1−γ) = 2ρ > ρ; shifted down, the constant feedback (1, 1, 0, 0), which is
/// optimal here, beats it by 2ρ > ρ. Unshifted, both audits hold.
#[test]
fn shifted_reference_fails_its_audits() {
    let m = Cyber::default_model();
    let s = tight_reference();
    let r = Reference::build(&m, &s).unwrap();
    let rho = r.certificate.bound;
    assert!(rho > 0.0 && rho < 1e-9);
    let v = |mu: &[f64]| r.value(mu).0;
    let mut rng = rand_pcg::Pcg64::seed_from_u64(4);
    let pts: Vec<Vec<f64>> = (0..10).map(|_| uniform_simplex(4, &mut rng)).collect();
    assert!(value_bound_audit(&m, v, rho, &s).unwrap().holds);
    assert!(admissible_audit(&m, v, rho, &pts).holds);
    let up = value_bound_audit(&m, |mu: &[f64]| v(mu) + 2.0 * rho, rho, &s).unwrap();
    assert!(!up.holds && up.observed > 1.9 * rho, "{up:?}");
    let down = admissible_audit(&m, |mu: &[f64]| v(mu) - 2.0 * rho, rho, &pts);
    assert!(!down.holds && down.observed > 1.9 * rho, "{down:?}");
}

/// A Q-table perturbed beyond ε: with ε claimed from the unperturbed table (as the rate (11) would
/// give it), adding 2ε' to every entry makes step 1 (‖Q̌_N − Q̌‖∞ ≤ ε) and the theorem fail.
#[test]
fn perturbed_table_fails_step_1_and_the_theorem() {
    let mut sh = shared();
    let (ctx, learned) = &mut *sh.guard;
    let r = theorem2(ctx, learned).unwrap();
    let eps = r.eps;
    let ok = theorem2_with(ctx, learned, Some(eps)).unwrap();
    assert!(ok.holds && ok.step(StepId::Step1).holds);
    let t = learned.q_table.as_mut().unwrap();
    for q in t.values.iter_mut() {
        *q += 2.0 * r.eps_prime;
    }
    let bad = theorem2_with(ctx, learned, Some(eps)).unwrap();
    assert!(!bad.step(StepId::Step1).holds, "{:?}", bad.steps);
    assert!(!bad.holds, "lhs {} vs ε' {}", bad.lhs, bad.eps_prime);
}

/// The entry (i, j) of the grid and the feedbacks where a table T is farthest from Q_ref.
fn farthest(ctx: &Context<'_, Cyber>, t: &[f64]) -> (usize, f64) {
    let mut best = (0, -1.0);
    for (k, (a, b)) in t.iter().zip(&ctx.q_ref_grid).enumerate() {
        if (a - b).abs() > best.1 {
            best = (k, (a - b).abs());
        }
    }
    best
}

/// Theorem 2 against a table wrong by less than the trivial bound (1.236 on cyber): with ε claimed
/// from MFQ's table (as the rate (11) would give it), one entry moved to ε' + 0.01 from Q_ref at
/// its grid point (a change of at most ε' + 0.13 < 1.236; ε' = 0.94) is refuted — its certified
/// lower bound exceeds ε', at that point — while the same entry moved to ε' − step 3's bound − 0.01
/// is not: there the proof's triangle inequality bounds every μ projecting to it by ε'. A check
/// that compared with ε instead of ε', missed a grid point, or dropped ρ_Q would fail one side.
#[test]
fn a_table_wrong_by_less_than_the_trivial_bound_is_refuted() {
    let mut sh = shared();
    let (ctx, learned) = &mut *sh.guard;
    let nj = ctx.model.n_feedbacks();
    let r = theorem2(ctx, learned).unwrap();
    assert!(r.informative && r.verdict != Verdict::Refuted);
    let (eps, eps_prime) = (r.eps, r.eps_prime);
    let s3 = r.step(StepId::Step3).bound;
    let (k, _) = farthest(ctx, &learned.q_table.as_ref().unwrap().values);
    let q = ctx.q_ref_grid[k];
    let old = learned.q_table.as_ref().unwrap().values[k];
    let sign = if old >= q { 1.0 } else { -1.0 };
    let mut set = |v: f64| {
        learned.q_table.as_mut().unwrap().values[k] = v;
        theorem2_with(ctx, learned, Some(eps)).unwrap()
    };
    let bad = set(q + sign * (eps_prime + 0.01));
    assert!((q + sign * (eps_prime + 0.01) - old).abs() < r.trivial_bound);
    assert!(
        !bad.holds && bad.verdict == Verdict::Refuted && !bad.step(StepId::Step1).holds,
        "lhs {} [{:?}] vs ε' {}",
        bad.lhs,
        bad.lhs_lower,
        bad.eps_prime
    );
    assert_eq!(
        bad.witness.as_ref().unwrap().projected,
        ctx.grid.point(k / nj)
    );
    let fine = set(q + sign * (eps_prime - s3 - 0.01));
    assert!(
        fine.holds && fine.verdict != Verdict::Refuted,
        "lhs {} vs ε' {}",
        fine.lhs,
        fine.eps_prime
    );
}

/// Step 2 against a wrong Q̌ (the exact projected table as a buggy solver might return it): one
/// entry moved to step 2's bound γ/(1−γ)·L_V(1+L_Φ)·ε_S (0.78 at n = 16, below the trivial bound)
/// plus 0.01 from Q_ref is refuted by step 2 (an exact max over Š_n × Ã); moved to the bound less
/// 2ρ_Q and 0.01, step 2 is certified.
#[test]
fn a_wrong_projected_table_fails_step_2() {
    let mut sh = shared();
    let (ctx, learned) = &mut *sh.guard;
    let nj = ctx.model.n_feedbacks();
    let r = theorem2(ctx, learned).unwrap();
    let s2 = r.step(StepId::Step2).clone();
    assert!(s2.informative && s2.verdict == Verdict::Certified, "{s2:?}");
    let rho = r.reference_q_bound;
    let (k, _) = farthest(ctx, &ctx.q_exact.clone());
    let q = ctx.q_ref_grid[k];
    ctx.q_exact[k] = q + s2.bound + 0.01;
    let bad = theorem2(ctx, learned).unwrap();
    let b2 = bad.step(StepId::Step2);
    assert!(!b2.holds && b2.verdict == Verdict::Refuted, "{b2:?}");
    assert_eq!(b2.witness.as_ref().unwrap().mu, ctx.grid.point(k / nj));
    ctx.q_exact[k] = q + s2.bound - 2.0 * rho - 0.01;
    let ok = theorem2(ctx, learned).unwrap();
    assert_eq!(ok.step(StepId::Step2).verdict, Verdict::Certified);
}

/// Step 3 against a wrong Q on the grid (the reference evaluated at the wrong point of Š_n): one
/// entry of Q_ref on Š_16 moved by step 3's bound (L_f̃ + γL_V L_Φ)·ε_S = 0.058 plus 0.01 is
/// refuted by step 3, whose sup over μ includes that grid point (where Proj μ = μ), while step 2,
/// with a slack of 0.7, still holds. The step's sup is cached in the context; a new cache is set.
#[test]
fn a_wrong_grid_reference_fails_step_3() {
    let mut sh = shared();
    let (ctx, learned) = &mut *sh.guard;
    let r = theorem2(ctx, learned).unwrap();
    let s3 = r.step(StepId::Step3).clone();
    assert!(s3.informative && s3.holds, "{s3:?}");
    let k = 7 * ctx.model.n_feedbacks() + 5;
    ctx.q_ref_grid[k] += s3.bound + 0.01;
    ctx.step3 = std::sync::OnceLock::new();
    let bad = theorem2(ctx, learned).unwrap();
    let b3 = bad.step(StepId::Step3);
    assert!(!b3.holds && b3.verdict == Verdict::Refuted, "{b3:?}");
    assert!(
        bad.step(StepId::Step2).holds,
        "{:?}",
        bad.step(StepId::Step2)
    );
}
