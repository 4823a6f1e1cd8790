//! Every check fails when an ingredient is wrong: each test feeds a deliberately broken input and
//! asserts that the check reports a failure, beside the same check passing on the correct input
//! (proofs/theorem2.md T7 names each one beside the step it attacks).

use super::common;
use common::{light_sup, quick_reference};

use mfrl::exact::reference::Reference;
use mfrl::learn::mfq::{MfqLearner, MfqSettings};
use mfrl::learn::Learned;
use mfrl::model::cyber::Cyber;
use mfrl::model::MeanFieldModel;
use mfrl::simplex::{uniform_simplex, SimplexGrid};
use mfrl::theory::audit::{admissible_audit, covering_audit, value_bound_audit};
use mfrl::theory::checks::{learn_on, theorem2, theorem2_with, CheckSettings, Context, StepId};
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
    let m = Cyber::default_model();
    let (mut ctx, learned) = cyber16(&m);
    let r = theorem2(&ctx, &learned).unwrap();
    assert!(r.audits_hold && r.holds && r.informative);
    ctx.constants.l_phi.value /= 2.0;
    let r = theorem2(&ctx, &learned).unwrap();
    assert!(
        !audit(&r, "L_Phi").holds && !r.audits_hold,
        "{:?}",
        r.audits
    );
    ctx.constants.l_phi.value *= 2.0;
    ctx.constants.l_f.value /= 2.0;
    let r = theorem2(&ctx, &learned).unwrap();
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
    let m = Cyber::default_model();
    let (mut ctx, learned) = cyber16(&m);
    ctx.constants.eps_s.value *= 0.9;
    let r = theorem2(&ctx, &learned).unwrap();
    assert!(!audit(&r, "eps_S").holds && !r.audits_hold);
}

/// The reference shifted by twice its certified bound ρ: shifted up, its true Bellman residual
/// gives ‖TV − V‖/(1−γ) = 2ρ > ρ; shifted down, the constant feedback (1, 1, 0, 0), which is
/// optimal here, beats it by 2ρ > ρ. Unshifted, both audits hold.
#[test]
fn shifted_reference_fails_its_audits() {
    let m = Cyber::default_model();
    let s = quick_reference();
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
    let m = Cyber::default_model();
    let (ctx, mut learned) = cyber16(&m);
    let r = theorem2(&ctx, &learned).unwrap();
    let eps = r.eps;
    let ok = theorem2_with(&ctx, &learned, Some(eps)).unwrap();
    assert!(ok.holds && ok.step(StepId::Step1).holds);
    let t = learned.q_table.as_mut().unwrap();
    for q in t.values.iter_mut() {
        *q += 2.0 * r.eps_prime;
    }
    let bad = theorem2_with(&ctx, &learned, Some(eps)).unwrap();
    assert!(!bad.step(StepId::Step1).holds, "{:?}", bad.steps);
    assert!(!bad.holds, "lhs {} vs ε' {}", bad.lhs, bad.eps_prime);
}
