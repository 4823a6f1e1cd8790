//! Theorem 2 (paper §3) checked numerically, with each step of its proof (appendix C), on the
//! cyber model and on seeded random finite models (proptest), at grids where the bound is below the
//! trivial bound (so a wrong table could fail it) and with every constant certified. Every
//! quantity must be finite, every bound must hold with the measured quantities, every ingredient
//! audit must hold; the reference's own error is added to each left side (proofs/theorem2.md).

use super::common;
use common::{cases, light_sup, quick_reference};

use mfrl::learn::mfq::{MfqLearner, MfqSettings};
use mfrl::model::cyber::{CommonNoise, CyberParams};
use mfrl::model::random::RandomModel;
use mfrl::model::MeanFieldModel;
use mfrl::theory::checks::{learn_on, theorem2, CheckSettings, Context, Theorem2Report};
use proptest::prelude::*;

/// Theorem 2 for MFQ (κ = 0.75, exploring starts, projected target) after `episodes` episodes.
fn check_mfq<M: MeanFieldModel>(
    m: &M,
    s: &CheckSettings,
    episodes: usize,
    seed: u64,
) -> Theorem2Report {
    let ctx = Context::build(m, s).unwrap();
    let pairs = (ctx.grid.size() * m.n_feedbacks()) as u64;
    let l = MfqLearner::new(
        s.n,
        MfqSettings {
            kappa: 0.75,
            episodes,
            seed,
            visit: Default::default(),
            variant: Default::default(),
        },
    )
    .unwrap();
    let learned = learn_on(m, &l, episodes as u64 * pairs, seed).unwrap();
    theorem2(&ctx, &learned).unwrap()
}

fn assert_report(r: &Theorem2Report, tag: &str) {
    assert!(
        r.lhs.is_finite() && r.eps.is_finite() && r.eps_prime.is_finite(),
        "{tag}: {r:?}"
    );
    for (_, c) in r.constants.all() {
        assert!(c.value.is_finite() && c.value >= 0.0, "{tag}: {c:?}");
    }
    for s in &r.steps {
        assert!(s.lhs.is_finite() && s.bound.is_finite(), "{tag}: {s:?}");
        assert!(s.holds, "{tag}: {} fails: {} > {}", s.name, s.lhs, s.bound);
    }
    assert!(
        r.audits_hold,
        "{tag}: an ingredient audit fails: {:?}",
        r.audits
    );
    assert!(
        r.holds,
        "{tag}: Theorem 2 fails: {} > ε' = {}",
        r.lhs, r.eps_prime
    );
}

/// Asserts the report could have failed: ε' and the bounds of steps 2 and 3 are below the trivial
/// bound (max f̃ − min f̃)/(1−γ) that any two tables in range satisfy, and every constant is
/// certified (none estimated from the reference it bounds).
fn assert_informative(r: &Theorem2Report, tag: &str) {
    assert!(
        r.all_certified,
        "{tag}: an estimated constant: {:?}",
        r.constants
    );
    assert!(
        r.informative,
        "{tag}: ε' = {} ≥ trivial {}",
        r.eps_prime, r.trivial_bound
    );
    for s in r.steps.iter().skip(1) {
        assert!(
            s.informative,
            "{tag}: {} vacuous: {} ≥ {}",
            s.name, s.bound, r.trivial_bound
        );
    }
}

/// On the cyber model ε' − ε = 14.36·ε_S with the certified constants (proofs/theorem2.md T1–T2:
/// L_f̃ = 0.116619, L_Φ = 1.005393, L_V = 0.934789, γ = 0.5^0.2), against the trivial bound
/// 0.16/(1−γ) = 1.236: at n = 4 no table can fail the theorem (vacuous, and reported so); at
/// n = 16 it can (measured: ε' = 0.94 after 1000 episodes, lhs 0.12).
#[test]
fn cyber_without_noise() {
    let m = CyberParams::default().build().unwrap();
    let s = |n| CheckSettings {
        n,
        reference: quick_reference(),
        sample_random: 80,
        sup: light_sup(),
        certify_grid_max: 0,
        ..CheckSettings::default()
    };
    let coarse = check_mfq(&m, &s(4), 300, 0);
    assert!(!coarse.informative && coarse.eps_prime - coarse.eps > coarse.trivial_bound);
    assert!(((coarse.eps_prime - coarse.eps) * 4.0 - 14.36).abs() < 0.01);
    let r = check_mfq(&m, &s(16), 1000, 0);
    assert_report(&r, "cyber n=16");
    assert_informative(&r, "cyber n=16");
}

#[test]
fn cyber_with_common_noise() {
    let p = CyberParams {
        common_noise: Some(CommonNoise {
            v_h: vec![0.3, 0.9],
            prob: vec![0.5, 0.5],
        }),
        ..CyberParams::default()
    };
    let m = p.build().unwrap();
    let s = CheckSettings {
        n: 16,
        reference: quick_reference(),
        sample_random: 40,
        sup: light_sup(),
        certify_grid_max: 0,
        ..CheckSettings::default()
    };
    let r = check_mfq(&m, &s, 1000, 0);
    assert_report(&r, "cyber with noise n=16");
    assert_informative(&r, "cyber with noise n=16");
}

/// ε shrinks with more episodes (the learner converges to the exact projected Q̌).
#[test]
fn eps_decreases_with_episodes() {
    let m = CyberParams::default().build().unwrap();
    let eps = |e| {
        let s = CheckSettings {
            n: 4,
            reference: quick_reference(),
            sample_random: 10,
            sup: light_sup(),
            certify_grid_max: 0,
            ..CheckSettings::default()
        };
        check_mfq(&m, &s, e, 0).eps
    };
    let (a, b) = (eps(100), eps(3000));
    assert!(b < 0.5 * a, "ε(100) = {a}, ε(3000) = {b}");
}

/// The smallest n whose ε_S part of ε' is below half the trivial bound, with the certified
/// constants of the model (so that the check is informative whenever ε is below the other half).
fn informative_n<M: MeanFieldModel>(m: &M) -> usize {
    use mfrl::theory::constants::{lipschitz_f, lipschitz_phi, lipschitz_v};
    let g = m.gamma();
    let (lf, lp) = (lipschitz_f(m), lipschitz_phi(m));
    let lv = lipschitz_v(g, &lf, &lp, || f64::NAN);
    let k = g * (2.0 - g) / (1.0 - g) * lv.value * (1.0 + lp.value) + lf.value;
    let (lo, hi) = m.reward_range();
    let triv = (hi - lo) / (1.0 - g);
    (1..)
        .find(|&n| k * mfrl::simplex::covering_radius(n, m.n_states()) < 0.5 * triv)
        .expect("ε_S → 0")
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(8), ..ProptestConfig::default() })]

    /// Random models: 2–4 states, 2 actions, mean-field interaction, with and without common noise,
    /// at the grid where the check is informative; L_Φ < 1 for these models (proofs/theorem2.md T2),
    /// so every constant is certified, which is asserted.
    #[test]
    fn random_models(seed in 0u64..10_000, d in 2usize..=4, noise in any::<bool>(), gamma in 0.5f64..0.8) {
        let m = RandomModel::new(seed, d, gamma, noise).unwrap();
        let n = informative_n(&m);
        prop_assume!(mfrl::simplex::SimplexGrid::new(n, d).unwrap().size() <= 1000);
        let s = CheckSettings { n, seed, reference: quick_reference(), sample_random: 40, sup: light_sup(), certify_grid_max: 0, ..CheckSettings::default() };
        let r = check_mfq(&m, &s, 300, seed);
        let tag = format!("random seed={seed} d={d} noise={noise} γ={gamma} n={n}");
        assert_report(&r, &tag);
        assert_informative(&r, &tag);
    }
}

/// A projected solve stopped before convergence is a status in the report, not an error: the check
/// still runs and says so.
#[test]
fn unconverged_exact_solve_is_a_status() {
    let m = CyberParams::default().build().unwrap();
    let s = CheckSettings {
        n: 3,
        reference: quick_reference(),
        sample_random: 5,
        exact_max_iter: 1,
        sup: light_sup(),
        certify_grid_max: 0,
        ..CheckSettings::default()
    };
    let r = check_mfq(&m, &s, 20, 0);
    assert_eq!(r.exact_status, mfrl::exact::Status::MaxIterations);
    assert!(r.lhs.is_finite());
}

/// Every sup over μ is a maximisation: on the cyber model at n = 4 the sample finds step 3's left
/// side 0.094 (the sample's point values before the reference error), the climb finds a point with
/// more than 0.11 (measured 0.1297), and the certified upper bound on the whole simplex (a Lipschitz
/// bound on each cell from Q on Š_16, proofs/theorem2.md T8) lies between the maximised value and the
/// bound 0.234, so step 3 is proved, not only measured. For the main left side the certified upper
/// bound is at least the maximised value (a bound below a value found is wrong); Theorem 2 itself is
/// vacuous at n = 4 (ε' above the trivial bound), so its `certified` says nothing and is not asserted.
// About 8 s alone, 19 s beside the other tests: the certified upper bounds are a branch and bound
// over the simplex's cells (the default cell budget), the part of the check this test is about.
#[test]
fn sups_are_maximised() {
    let m = CyberParams::default().build().unwrap();
    let s = CheckSettings {
        n: 4,
        reference: quick_reference(),
        sample_random: 80,
        ..CheckSettings::default()
    };
    let r = check_mfq(&m, &s, 300, 0);
    let s3 = r.step(mfrl::theory::checks::StepId::Step3);
    let rho2 = 2.0 * r.reference_q_bound;
    let (sampled, upper) = (s3.lhs_sampled.unwrap() - rho2, s3.lhs_upper.unwrap() - rho2);
    assert!(
        sampled < 0.1 && s3.lhs - rho2 > 0.11,
        "sampled {sampled}, maximised {}",
        s3.lhs
    );
    assert!(
        s3.lhs <= s3.lhs_upper.unwrap() && upper < s3.bound,
        "{s3:?}"
    );
    assert_eq!(s3.certified, Some(true));
    assert!(s3.informative, "{s3:?}");
    assert!(
        r.lhs <= r.lhs_upper.unwrap(),
        "{} > {:?}",
        r.lhs,
        r.lhs_upper
    );
    assert!(!r.informative);
}
