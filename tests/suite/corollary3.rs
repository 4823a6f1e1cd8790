//! Corollary 3 (paper §3) checked numerically, and the two facts its proof uses: softmax_τ is
//! τ-Lipschitz from ℓ∞ to ℓ2 (proofs/corollary3.md C1) and Lemma 7 of Guo et al.,
//! ‖softmax_τ(x) − argmaxe(x)‖₂ ≤ 2n e^{−τδ} (C2).

use super::common;
use common::{cases, quick_reference, tight_reference};

use mfrl::learn::mfq::{MfqLearner, MfqSettings};
use mfrl::learn::Learned;
use mfrl::model::cyber::CyberParams;
use mfrl::model::MeanFieldModel;
use mfrl::theory::checks::{
    argmaxe, corollary3, learn_on, row_gap, softmax, CheckSettings, Context,
};

/// MFQ's table (κ = 0.75, exploring starts, projected target) after `episodes` episodes.
fn mfq_table<M: MeanFieldModel>(
    m: &M,
    ctx: &Context<'_, M>,
    episodes: usize,
    seed: u64,
) -> Learned {
    let pairs = (ctx.grid.size() * m.n_feedbacks()) as u64;
    let l = MfqLearner::new(
        ctx.grid.n(),
        MfqSettings {
            kappa: 0.75,
            episodes,
            seed,
            visit: Default::default(),
            variant: Default::default(),
        },
    )
    .unwrap();
    learn_on(m, &l, episodes as u64 * pairs, seed).unwrap()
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

/// The softmax_τ of a row and the uniform law on its maximisers within `tol`, written here apart
/// from the library's (for the recomputations below).
fn softmax_here(x: &[f64], tau: f64) -> Vec<f64> {
    let m = x.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let e: Vec<f64> = x.iter().map(|v| (tau * (v - m)).exp()).collect();
    let s: f64 = e.iter().sum();
    e.into_iter().map(|v| v / s).collect()
}

fn argmaxe_here(x: &[f64], tol: f64) -> Vec<f64> {
    let m = x.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let k = x.iter().filter(|&&v| v >= m - tol).count() as f64;
    x.iter()
        .map(|&v| if v >= m - tol { 1.0 / k } else { 0.0 })
        .collect()
}

/// The left side of Corollary 3 for a table, recomputed: max over the grid rows of
/// ‖softmax_τ(T row) − argmaxe(Q_ref row)‖₂.
fn lhs_here<M: MeanFieldModel>(ctx: &Context<'_, M>, t: &[f64], tau: f64, tol: f64) -> f64 {
    let nj = ctx.model.n_feedbacks();
    mfrl::metrics::sup_of((0..ctx.grid.size()).map(|i| {
        l2(
            &softmax_here(&t[i * nj..(i + 1) * nj], tau),
            &argmaxe_here(&ctx.q_ref_grid[i * nj..(i + 1) * nj], tol),
        )
    }))
}

/// The findings of proofs/corollary3.md on the cyber model: (B) fails as stated (exact ties where
/// a state has no mass, C3); the bound is vacuous (≥ √2, the largest distance between two
/// distributions) at every τ (C4); and K_A shrinks like 1/n (C5: the action of a state acts through
/// its mass, which is 1/n at the grid points next to a face), so refining the grid cannot make it
/// informative. Where the bound is vacuous its `holds` cannot fail, so the report's numbers are
/// recomputed instead: K_A, the tied points and each τ's left side from the tables (a wrong row,
/// max or tie rule fails here). The inequality itself is checked where it can fail: Lemma 7 and
/// the Lipschitz property below, on every row, and the fixed-cost model further down.
#[test]
fn cyber_corollary3_findings() {
    let m = CyberParams::default().build().unwrap();
    let r = |n| {
        let s = CheckSettings {
            n,
            // the default truncation: K_A's tie tolerance is 2ρ_Q + 1e-12, which the quick
            // reference (ρ_Q ≈ 1.05e-5 on cyber) would make 0.6 % of K_A at n = 8
            reference: tight_reference(),
            sample_random: 20,
            ..CheckSettings::default()
        };
        let ctx = Context::build(&m, &s).unwrap();
        let learned = mfq_table(&m, &ctx, 500, 0);
        let rep = corollary3(&ctx, &learned, &TAUS).unwrap();
        (ctx, learned, rep)
    };
    let (ctx4, learned4, r4) = r(4);
    let (_, _, r8) = r(8);
    assert!(!r4.assumption_b_as_stated && r4.tied_points > 0);
    assert!(r4.k_a > 0.0 && r4.k_a.is_finite());
    assert_eq!(r4.informative, 0);
    let nj = m.n_feedbacks();
    let tol = r4.tie_tolerance;
    let (mut tied, mut k_a) = (0, f64::INFINITY);
    for i in 0..ctx4.grid.size() {
        let row = &ctx4.q_ref_grid[i * nj..(i + 1) * nj];
        let best = row.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        if row.iter().filter(|&&v| v >= best - tol).count() > 1 {
            tied += 1;
        }
        if let Some(second) = row
            .iter()
            .cloned()
            .filter(|&v| v < best - tol)
            .reduce(f64::max)
        {
            k_a = k_a.min(best - second);
        }
    }
    assert_eq!(r4.tied_points, tied);
    assert!((r4.k_a - k_a).abs() < 1e-15, "K_A {} vs {k_a}", r4.k_a);
    let t = &learned4.q_table.as_ref().unwrap().values;
    for l in &r4.taus {
        assert!(l.bound >= std::f64::consts::SQRT_2 && !l.informative);
        let want = lhs_here(&ctx4, t, l.tau, tol);
        assert!(
            (l.lhs - want).abs() < 1e-12,
            "τ = {}: {} vs {want}",
            l.tau,
            l.lhs
        );
    }
    // K_A·n: measured 0.02854 at n = 4 and 0.02841 at n = 8, a ratio 1.0046 (both from exact
    // tables and a reference within 1e-11, so deterministic); 1% is twice what is measured
    let (k4, k8) = (r4.k_a * 4.0, r8.k_a * 8.0);
    assert!(
        (k4 / k8 - 1.0).abs() < 0.01,
        "K_A·n: {k4} at n = 4, {k8} at n = 8"
    );
}

/// A two-state epidemic whose distancing has a fixed cost `c` (paid whatever the mass of S: a
/// lockdown's running cost), unlike cyber's action, which acts through the mass of its state. Its
/// action gap therefore does not shrink like 1/n (C5) while ε' does, so Corollary 3 becomes
/// informative on a fine grid: u = 0 is optimal everywhere, since distancing saves at most
/// γ·0.4·μ(I)μ(S)·L ≤ 0.5·0.1·2 < c of infection cost (L ≤ 1/(1−γ) per unit of infected mass).
const FIXED_COST: &str = r#"
name = "fixed-cost"
states = ["S", "I"]
gamma = 0.5
[params]
c = 0.5
[actions]
S.u = [0.0, 1.0]
[dynamics]
kind = "kernel"
P.S.I = "0.8*mu.I*(1 - 0.5*a.S.u)"
P.S.S = "1 - 0.8*mu.I*(1 - 0.5*a.S.u)"
P.I.S = "0.3"
P.I.I = "0.7"
[reward]
cost = "mu.I + c*a.S.u"
"#;

/// The fixed-cost model's context on Š_n and MFQ's table after `episodes` episodes.
fn fixed_cost(
    m: &mfrl::model::declared::Declared,
    n: usize,
    episodes: usize,
) -> (Context<'_, mfrl::model::declared::Declared>, Learned) {
    let s = CheckSettings {
        n,
        reference: quick_reference(),
        sample_random: 20,
        certify_grid_max: 0,
        ..CheckSettings::default()
    };
    let ctx = Context::build(m, &s).unwrap();
    let learned = mfq_table(m, &ctx, episodes, 0);
    (ctx, learned)
}

/// Corollary 3 where it can fail: on the fixed-cost model at n = 100 the bound τε' + 2|Ã|e^{−τK_A}
/// is below √2 (the largest distance between two distributions) for τ = 5 and 10, with every
/// constant certified, and MFQ's softmax policy meets it. K_A and the left side are recomputed
/// here from the tables (the gap of each row of Q_ref on Š_n; the largest ℓ2 distance of the
/// softmax of each row of Q̌_N to the argmax of Q_ref's), so a wrong row, sign or max in the check
/// fails this test, not only a NaN.
#[test]
fn fixed_cost_corollary3_is_informative_and_holds() {
    let m = mfrl::model::declared::Declared::from_toml(FIXED_COST, "fixed-cost").unwrap();
    let (ctx, learned) = fixed_cost(&m, 100, 300);
    let taus = [1.0, 5.0, 10.0, 20.0, 100.0];
    let r = corollary3(&ctx, &learned, &taus).unwrap();
    assert!(ctx.constants.all_certified(), "{:?}", ctx.constants);
    assert!(r.assumption_b_as_stated && r.tied_points == 0, "{r}");
    // K_A, recomputed: the gap between the two feedbacks' values at each grid point
    let nj = m.n_feedbacks();
    assert_eq!(nj, 2);
    let np = ctx.grid.size();
    let rows = |t: &[f64], i: usize| (t[i * nj], t[i * nj + 1]);
    let k_a = (0..np)
        .map(|i| {
            let (q0, q1) = rows(&ctx.q_ref_grid, i);
            (q0 - q1).abs()
        })
        .fold(f64::INFINITY, f64::min);
    assert!((r.k_a - k_a).abs() < 1e-12, "K_A {} vs {k_a}", r.k_a);
    // u = 0 is optimal at every grid point, by at least the fixed cost less the benefit bound
    for i in 0..np {
        let (q0, q1) = rows(&ctx.q_ref_grid, i);
        assert!(q0 - q1 > 0.5 - 0.1, "{i}: {q0} vs {q1}");
    }
    for l in &r.taus {
        // the left side recomputed: argmaxe of a two-entry row with a gap is a vertex
        let lhs = (0..np)
            .map(|i| {
                let (a, b) = rows(&learned.q_table.as_ref().unwrap().values, i);
                let p1 = 1.0 / (1.0 + (l.tau * (a - b)).exp());
                (2.0f64).sqrt() * p1
            })
            .fold(0.0, f64::max);
        assert!(
            (l.lhs - lhs).abs() < 1e-12,
            "τ = {}: {} vs {lhs}",
            l.tau,
            l.lhs
        );
        let bound = l.tau * r.eps_prime + 4.0 * (-l.tau * k_a).exp();
        assert!((l.bound - bound).abs() < 1e-12 * bound, "{l:?}");
        assert!(l.holds, "τ = {}: {} > {}", l.tau, l.lhs, l.bound);
    }
    let informative: Vec<f64> = r
        .taus
        .iter()
        .filter(|l| l.informative)
        .map(|l| l.tau)
        .collect();
    // measured: K_A = 0.422 and ε' = 0.080 (ε = 0.001 and the ε_S part 0.079)
    assert_eq!(informative, vec![5.0, 10.0], "{r}");
}

/// The same check catches a wrong table at an informative τ: MFQ's table with the two values
/// swapped at one grid point (its argmax flipped) and an exact Q̌ wrong the same way (a solver
/// that agrees with the learner, so ε stays 0 where they agree) is refuted against the reference at
/// that point, for τ = 5 and 10. With the true Q̌, ε grows by at least the gap (ε' sees it) and the
/// bound becomes vacuous: the corollary cannot blame a table its ε already accounts for.
#[test]
fn fixed_cost_corollary3_catches_a_flipped_argmax() {
    let m = mfrl::model::declared::Declared::from_toml(FIXED_COST, "fixed-cost").unwrap();
    let (mut ctx, mut learned) = fixed_cost(&m, 100, 300);
    let taus = [5.0, 10.0];
    let at = 17;
    let t = learned.q_table.as_mut().unwrap();
    t.values.swap(2 * at, 2 * at + 1);
    let honest = corollary3(&ctx, &learned, &taus).unwrap();
    assert!(
        honest.eps_prime > 0.4 && honest.informative == 0,
        "{honest}"
    );
    ctx.q_exact = learned.q_table.as_ref().unwrap().values.clone();
    let r = corollary3(&ctx, &learned, &taus).unwrap();
    for l in &r.taus {
        assert!(l.informative && !l.holds, "{r}");
        assert_eq!(l.worst_point, ctx.grid.point(at));
    }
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
