//! Corollary 3 (paper §3) checked numerically, and the two facts its proof uses: softmax_τ is
//! τ-Lipschitz from ℓ∞ to ℓ2 (proofs/corollary3.md C1) and Lemma 7 of Guo et al.,
//! ‖softmax_τ(x) − argmaxe(x)‖₂ ≤ 2n e^{−τδ} (C2).

use super::common;
use common::{cases, quick_reference};

use mfrl::learn::mfq::{MfqLearner, MfqSettings};
use mfrl::model::cyber::CyberParams;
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

fn l2(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// The findings of proofs/corollary3.md on the cyber model: (B) fails as stated (exact ties where
/// a state has no mass, C3); the bound is vacuous (≥ √2, the largest distance between two
/// distributions) at every τ (C4); and K_A shrinks like 1/n (C5: the action of a state acts through
/// its mass, which is 1/n at the grid points next to a face), so refining the grid cannot make it
/// informative. The inequality itself is checked where it can fail: Lemma 7 and the Lipschitz
/// property below, on every row.
#[test]
fn cyber_corollary3_findings() {
    let m = CyberParams::default().build().unwrap();
    let r = |n| {
        let s = CheckSettings {
            n,
            reference: quick_reference(),
            sample_random: 20,
            ..CheckSettings::default()
        };
        check_mfq(&m, &s, 500, 0)
    };
    let (r4, r8) = (r(4), r(8));
    assert!(!r4.assumption_b_as_stated && r4.tied_points > 0);
    assert!(r4.k_a > 0.0 && r4.k_a.is_finite());
    assert_eq!(r4.informative, 0);
    for l in &r4.taus {
        assert!(l.bound >= std::f64::consts::SQRT_2 && !l.informative);
        assert!(l.holds && l.lhs <= std::f64::consts::SQRT_2 + 1e-12);
    }
    // K_A·n: measured 0.02854 at n = 4 and 0.02841 at n = 8
    let (k4, k8) = (r4.k_a * 4.0, r8.k_a * 8.0);
    assert!(
        (k4 / k8 - 1.0).abs() < 0.1,
        "K_A·n: {k4} at n = 4, {k8} at n = 8"
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(cases(500)))]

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
