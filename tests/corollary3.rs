//! Corollary 3 (paper §3) checked numerically, and the two facts its proof uses: softmax_τ is
//! τ-Lipschitz from ℓ∞ to ℓ2 (proofs/corollary3.md C1) and Lemma 7 of Guo et al.,
//! ‖softmax_τ(x) − argmaxe(x)‖₂ ≤ 2n e^{−τδ} (C2).

use mfrl::exact::reference::ReferenceSettings;
use mfrl::learn::mfq::{MfqLearner, MfqSettings};
use mfrl::model::cyber::CyberParams;
use mfrl::model::random::RandomModel;
use mfrl::model::MeanFieldModel;
use mfrl::theory::checks::{
    argmaxe, corollary3, learn_on, row_gap, softmax, CheckSettings, Context, Corollary3Report,
};

/// Corollary 3 for MFQ (κ = 0.75, exploring starts, projected target) after `episodes` episodes.
fn check_mfq<M: MeanFieldModel>(
    m: &M,
    s: &CheckSettings,
    episodes: usize,
    seed: u64,
) -> Corollary3Report {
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
    corollary3(&ctx, &learned, &TAUS).unwrap()
}
use proptest::prelude::*;

const TAUS: [f64; 5] = [0.1, 1.0, 10.0, 100.0, 1000.0];

fn quick_reference() -> ReferenceSettings {
    ReferenceSettings {
        fine_grid: 16,
        sample_grid: 4,
        sample_random: 60,
        mc_paths: 8,
        ..ReferenceSettings::default()
    }
}

fn l2(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

#[test]
fn cyber_corollary3() {
    let m = CyberParams::default().build().unwrap();
    let s = CheckSettings {
        n: 4,
        reference: quick_reference(),
        sample_random: 20,
        ..CheckSettings::default()
    };
    let r = check_mfq(&m, &s, 500, 0);
    // Faces of the simplex carry states with no mass, whose action is irrelevant: exact ties, so
    // (B) fails as stated (proofs/corollary3.md C3).
    assert!(!r.assumption_b_as_stated && r.tied_points > 0);
    assert!(r.k_a > 0.0 && r.k_a.is_finite());
    for l in &r.taus {
        assert!(l.lhs.is_finite() && l.bound.is_finite());
        assert!(l.holds, "τ = {}: {} > {}", l.tau, l.lhs, l.bound);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 6, ..ProptestConfig::default() })]

    #[test]
    fn random_models(seed in 0u64..10_000, d in 2usize..=3, noise in any::<bool>()) {
        let m = RandomModel::new(seed, d, 0.8, noise).unwrap();
        let s = CheckSettings { n: 4, seed, reference: quick_reference(), sample_random: 10, ..CheckSettings::default() };
        let r = check_mfq(&m, &s, 200, seed);
        for l in &r.taus {
            prop_assert!(l.lhs.is_finite() && l.bound.is_finite());
            prop_assert!(l.holds, "τ = {}: {} > {}", l.tau, l.lhs, l.bound);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(500))]

    /// C1: ‖softmax_τ(x) − softmax_τ(y)‖₂ ≤ τ‖x − y‖∞.
    #[test]
    fn softmax_is_tau_lipschitz_linf_to_l2(x in prop::collection::vec(-5.0f64..5.0, 1..20), tau in 0.01f64..50.0, seed in any::<u64>()) {
        let mut rng = <rand_pcg::Pcg64 as rand::SeedableRng>::seed_from_u64(seed);
        let y: Vec<f64> = x.iter().map(|v| v + rand::Rng::random_range(&mut rng, -0.5..0.5)).collect();
        let linf = x.iter().zip(&y).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        prop_assert!(l2(&softmax(&x, tau), &softmax(&y, tau)) <= tau * linf * (1.0 + 1e-9) + 1e-15);
    }

    /// C2: ‖softmax_τ(x) − argmaxe(x)‖₂ ≤ 2n e^{−τδ}, δ the gap to the best smaller value.
    #[test]
    fn lemma7(x in prop::collection::vec(-5.0f64..5.0, 2..20), tau in 0.01f64..50.0) {
        let dist = l2(&softmax(&x, tau), &argmaxe(&x, 0.0));
        match row_gap(&x, 0.0) {
            Some(delta) => prop_assert!(dist <= 2.0 * x.len() as f64 * (-tau * delta).exp() + 1e-12),
            None => prop_assert!(dist < 1e-12),
        }
    }
}
