//! Theorem 2 (paper §3) checked numerically, with each step of its proof (appendix C), on the
//! cyber model at small n and on seeded random finite models (proptest). Every quantity must be
//! finite and every bound must hold with the measured quantities; the reference's own error is
//! added to each left side (proofs/theorem2.md).

use mfrl::exact::reference::ReferenceSettings;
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
        r.holds,
        "{tag}: Theorem 2 fails: {} > ε' = {}",
        r.lhs, r.eps_prime
    );
}

fn quick_reference() -> ReferenceSettings {
    ReferenceSettings {
        fine_grid: 16,
        sample_grid: 4,
        sample_random: 60,
        mc_paths: 8,
        ..ReferenceSettings::default()
    }
}

#[test]
fn cyber_without_noise() {
    let m = CyberParams::default().build().unwrap();
    for n in [3, 4, 6] {
        let s = CheckSettings {
            n,
            reference: quick_reference(),
            sample_random: 80,
            ..CheckSettings::default()
        };
        let r = check_mfq(&m, &s, 300, 0);
        assert_report(&r, &format!("cyber n={n}"));
        assert!(
            r.all_certified,
            "with the defaults γL_Φ < 1, so L_V is certified too"
        );
        // the learner is measured: ε is positive and below the trivial 2·max|Q| bound
        assert!(r.eps > 0.0 && r.eps < 2.0 * 0.16 / (1.0 - r.gamma));
    }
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
        n: 3,
        reference: quick_reference(),
        sample_random: 40,
        ..CheckSettings::default()
    };
    let r = check_mfq(&m, &s, 300, 0);
    assert_report(&r, "cyber with noise n=3");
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
            ..CheckSettings::default()
        };
        check_mfq(&m, &s, e, 0).eps
    };
    let (a, b) = (eps(100), eps(3000));
    assert!(b < 0.5 * a, "ε(100) = {a}, ε(3000) = {b}");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 8, ..ProptestConfig::default() })]

    /// Random models: 2–4 states, 2 actions, mean-field interaction, with and without common noise.
    #[test]
    fn random_models(seed in 0u64..10_000, d in 2usize..=4, noise in any::<bool>(), gamma in 0.5f64..0.9) {
        let m = RandomModel::new(seed, d, gamma, noise).unwrap();
        let n = if d == 4 { 3 } else { 5 };
        let s = CheckSettings { n, seed, reference: quick_reference(), sample_random: 40, ..CheckSettings::default() };
        let r = check_mfq(&m, &s, 200, seed);
        assert_report(&r, &format!("random seed={seed} d={d} noise={noise} γ={gamma}"));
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
        ..CheckSettings::default()
    };
    let r = check_mfq(&m, &s, 20, 0);
    assert_eq!(r.exact_status, mfrl::exact::Status::MaxIterations);
    assert!(r.lhs.is_finite());
}
