//! Robust control under a Wasserstein ball on the common-noise law (src/exact/robust.rs,
//! proofs/robust.md): the exact dual at its breakpoints against the primal transport LP
//! (clarabel) and against the closed form on two outcomes; the peer's λ grid as a lower bound;
//! radius 0 as the nominal problem bit for bit; robust value iteration's certificate checked by a
//! residual computed with the LP; bad input refused by name.

use mfrl::exact::robust::{
    robust_residual_lp, robust_value_iteration, worst_case_dual, worst_case_lp, worst_case_on_grid,
    Ambiguity, LambdaRule, RobustMdp,
};
use mfrl::exact::{vi, ProjectedMdp, Status};
use mfrl::model::cyber::{CommonNoise, CyberParams};
use mfrl::model::MeanFieldModel;
use mfrl::simplex::SimplexGrid;
use proptest::prelude::*;
use rand::{Rng, SeedableRng};

fn instance(seed: u64, k: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let probs = mfrl::simplex::uniform_simplex(k, &mut rng);
    let v: Vec<f64> = (0..k).map(|_| rng.random_range(-3.0..1.0)).collect();
    let mut x: Vec<f64> = (0..k).map(|_| rng.random_range(0.0..2.0)).collect();
    x.sort_by(f64::total_cmp);
    (probs, v, x)
}

/// How far the transport LP at clarabel's tolerance 1e-13 may be from the exact W: 2e-12 of v's
/// spread and 8 ulps of |W| (the LP's value moved back from [0, 1], and the dual's own rounding
/// at |W|). Measured by `cargo run --release --example transport_lp_accuracy` over 4000 random
/// instances at five sizes: at most 0.57 of this allowance (1.13e-12 of the spread; 4.0 ε|W|
/// where the spread is tiny against |W|).
fn lp_allowance(v: &[f64], w: f64) -> f64 {
    let spread =
        mfrl::metrics::sup_of(v.iter().copied()) - v.iter().copied().fold(f64::INFINITY, f64::min);
    2e-12 * spread + 8.0 * f64::EPSILON * w.abs()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(super::common::cases(200)))]

    /// The dual at its breakpoints equals the primal transport LP, and the sup over any λ grid is
    /// below it (a sup over fewer λ). The LP is solved for v moved to [0, 1], so its error scales
    /// with v's spread (`lp_allowance`). An LP clarabel leaves short of Solved (1 in 4000 in
    /// `cargo run --release --example transport_lp_accuracy`; none of this test's cases at the
    /// suite's seed) is an error naming its status, and the case is skipped: its accuracy is not
    /// this test's subject. Dropping the breakpoints of all but the first outcome's envelope fails
    /// this test (checked).
    #[test]
    fn dual_equals_the_transport_lp(seed in any::<u64>(), k in 2usize..=11, radius in 0.001f64..1.5, q in prop::sample::select(vec![1.0, 2.0])) {
        let (p, v, x) = instance(seed, k);
        let a = Ambiguity::from_values(&x, radius, q).unwrap();
        let (c, b) = (a.cost(), a.budget());
        let (w, lam) = worst_case_dual(&p, &v, &c, b);
        let lp = match worst_case_lp(&p, &v, &c, b, 1e-13) {
            Ok(lp) => lp,
            Err(mfrl::Error::NotSolved { status, .. }) => {
                prop_assert_ne!(status, "Solved");
                prop_assume!(false);
                unreachable!()
            }
            Err(e) => panic!("{e}"),
        };
        prop_assert!((w - lp.value).abs() <= lp_allowance(&v, w), "dual {w} (λ = {lam}) vs LP {}", lp.value);
        // W lies between the worst outcome and the nominal expectation
        let nominal: f64 = p.iter().zip(&v).map(|(a, b)| a * b).sum();
        let vmin = v.iter().cloned().fold(f64::INFINITY, f64::min);
        prop_assert!(w <= nominal + 1e-12 && w >= vmin - 1e-12);
        let LambdaRule::Grid(g) = LambdaRule::peer() else { unreachable!() };
        let (wg, _) = worst_case_on_grid(&p, &v, &c, b, &g);
        prop_assert!(wg <= w + 1e-12, "grid {wg} above the exact sup {w}");
        // the grid is exact when it contains the maximising λ
        let (wl, _) = worst_case_on_grid(&p, &v, &c, b, &[lam]);
        prop_assert!((wl - w).abs() <= 1e-14 * (1.0 + w.abs()));
    }
}

/// Two outcomes in closed form: the adversary moves mass t = min(p̂_good, m^q/d^q) from the better
/// outcome to the worse, so W = Σ p̂ v − t·(v_good − v_bad).
#[test]
fn two_outcomes_in_closed_form() {
    let (p, v) = ([0.3, 0.7], [1.0, -0.5]);
    for (radius, q) in [(0.1, 1.0), (0.5, 1.0), (0.3, 2.0), (2.0, 1.0), (0.9, 2.0)] {
        let a = Ambiguity::from_values(&[0.2, 1.0], radius, q).unwrap();
        let d: f64 = 0.8;
        let t = (a.budget() / d.powf(q)).min(p[0]);
        let want = p[0] * v[0] + p[1] * v[1] - t * (v[0] - v[1]);
        let (w, _) = worst_case_dual(&p, &v, &a.cost(), a.budget());
        assert!(
            (w - want).abs() < 1e-15,
            "m = {radius}, q = {q}: {w} vs {want}"
        );
    }
}

pub(super) fn noisy_cyber() -> mfrl::model::cyber::Cyber {
    CyberParams {
        common_noise: Some(CommonNoise {
            v_h: vec![0.3, 0.6, 0.9],
            prob: vec![0.25, 0.5, 0.25],
        }),
        ..CyberParams::default()
    }
    .build()
    .unwrap()
}

/// Radius 0 is the nominal problem, bit for bit; robust VI's values fall as the radius grows
/// (a bigger ball holds worse laws) and its certified bound is confirmed by the Bellman residual
/// of the robust operator computed with the primal LP: ‖V − V*‖∞ ≤ residual/(1−γ).
#[test]
fn robust_value_iteration_is_certified() {
    let m = noisy_cyber();
    let mdp = ProjectedMdp::build(&m, SimplexGrid::new(6, 4).unwrap()).unwrap();
    let nominal = vi::value_iteration(&mdp, 1e-11, 100_000);
    let a0 = Ambiguity::from_values(&[0.3, 0.6, 0.9], 0.0, 1.0).unwrap();
    let r0 = robust_value_iteration(&RobustMdp::new(&mdp, a0).unwrap(), 1e-11, 100_000);
    assert_eq!(
        r0.values.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
        nominal
            .values
            .iter()
            .map(|x| x.to_bits())
            .collect::<Vec<_>>()
    );
    let mut prev = nominal.values.clone();
    for radius in [0.05, 0.2, 0.6] {
        let a = Ambiguity::from_values(&[0.3, 0.6, 0.9], radius, 1.0).unwrap();
        let r = RobustMdp::new(&mdp, a).unwrap();
        let s = robust_value_iteration(&r, 1e-11, 100_000);
        assert_eq!(s.status, Status::Converged);
        let res = robust_residual_lp(&r, &s.values, 1e-13).unwrap().residual;
        let g = m.gamma();
        // |T̂V − V| ≤ (1 + γ)·(VI's certified distance to V*), plus the LP's own tolerance
        assert!(
            res <= (1.0 + g) * s.error_bound.unwrap() + 1e-11,
            "m = {radius}: residual {res}, bound {:?}",
            s.error_bound
        );
        // and a wrong operator is seen by the residual: the nominal values are not robust-optimal
        let wrong = robust_residual_lp(&r, &nominal.values, 1e-13)
            .unwrap()
            .residual;
        assert!(
            wrong > 1e-4,
            "m = {radius}: nominal values pass as robust ({wrong})"
        );
        assert!(
            s.values.iter().zip(&prev).all(|(a, b)| *a <= *b + 1e-12),
            "m = {radius}: a bigger ball gave a larger value"
        );
        prev = s.values.clone();
    }
}

/// Evenly spaced outcomes with values affine in the noise: three lines of an envelope meet at one
/// λ, where a rounding test on "attained" could drop the maximiser; the dual must still equal the
/// closed form. With x = (0, 1, 2), v = (2, 1, 0), q = 1, the adversary moves mass rightwards at a
/// cost of 1 per unit of value lost, so W = Σ p̂ v − min(budget, mass it can move·distance).
#[test]
fn three_lines_meeting_at_one_lambda() {
    let (p, v, x) = ([0.5, 0.3, 0.2], [2.0, 1.0, 0.0], [0.0, 1.0, 2.0]);
    for radius in [0.1, 0.4, 0.9, 1.5] {
        let a = Ambiguity::from_values(&x, radius, 1.0).unwrap();
        let (w, _) = worst_case_dual(&p, &v, &a.cost(), a.budget());
        // each unit of transport lowers the value by exactly 1, up to moving everything to x = 2
        // (cost 0.5·2 + 0.3·1 = 1.3)
        let nominal: f64 = 0.5 * 2.0 + 0.3;
        let want = nominal - radius.min(1.3);
        assert!((w - want).abs() < 1e-15, "m = {radius}: {w} vs {want}");
        let lp = worst_case_lp(&p, &v, &a.cost(), a.budget(), 1e-13).unwrap();
        assert!((lp.value - want).abs() < 1e-11);
    }
}

/// A flat top of the dual: with x = (0, 1), v = (0, 1), p̂ = (½, ½), q = 1 and m = ½, g(λ) = 0 on
/// [0, 1] (moving the good outcome's half to the bad one costs exactly the budget), so λ = 0 and
/// the one crossing λ = 1 both maximise it, in exact arithmetic and in floating point. The exact
/// rule keeps λ = 0, the first candidate, as the peer's argmax over its sorted grid keeps the
/// smallest λ; robust MFQ's sampled targets depend on which (at e = 1 they are 0 and ½), though
/// their mean does not.
#[test]
fn on_a_flat_top_the_dual_keeps_lambda_zero() {
    use mfrl::learn::robust_mfq::robust_target;
    let (p, v) = ([0.5, 0.5], [0.0, 1.0]);
    let a = Ambiguity::from_values(&[0.0, 1.0], 0.5, 1.0).unwrap();
    let (cost, budget) = (a.cost(), a.budget());
    assert_eq!((cost.clone(), budget), (vec![0.0, 1.0, 1.0, 0.0], 0.5));
    assert_eq!(worst_case_dual(&p, &v, &cost, budget), (0.0, 0.0));
    assert_eq!(
        worst_case_on_grid(&p, &v, &cost, budget, &[0.0, 1.0]),
        (0.0, 0.0)
    );
    assert_eq!(
        worst_case_on_grid(&p, &v, &cost, budget, &[1.0]),
        (0.0, 1.0)
    );
    let t = |e| robust_target(0.0, 1.0, &v, e, &p, &cost, budget, &LambdaRule::Exact);
    assert_eq!((t(0), t(1)), (0.0, 0.0));
}

/// A radius so large that every law is in the ball: the worst law puts all its mass on the worst
/// outcome, W = min_e v_e.
#[test]
fn a_huge_ball_is_the_worst_outcome() {
    let (p, v, x) = instance(3, 5);
    let a = Ambiguity::from_values(&x, 10.0, 1.0).unwrap();
    let (w, _) = worst_case_dual(&p, &v, &a.cost(), a.budget());
    let vmin = v.iter().cloned().fold(f64::INFINITY, f64::min);
    assert!((w - vmin).abs() < 1e-14, "{w} vs {vmin}");
}

/// `Ambiguity::from_metric` takes exactly K × K entries (fewer, more, or K = 0 are refused by
/// name, not read out of range or ignored), and the triangle inequality up to rounding only
/// (relative 10⁻¹²): a metric off it by 0.5 on distances of 1 is refused, the collinear one that
/// meets it with equality is a metric.
#[test]
fn a_metric_of_the_wrong_size_or_off_the_triangle_is_refused() {
    let e = |r: mfrl::Result<Ambiguity>| r.unwrap_err().to_string();
    let two = vec![0.0, 1.0, 1.0, 0.0];
    assert!(Ambiguity::from_metric(two.clone(), 2, 0.1, 1.0).is_ok());
    for len in [3, 5] {
        let mut m = two.clone();
        m.resize(len, 0.0);
        let msg = e(Ambiguity::from_metric(m, 2, 0.1, 1.0));
        assert!(
            msg.contains("robust.metric") && msg.contains("K × K = 4"),
            "{len} entries: {msg}"
        );
    }
    assert!(e(Ambiguity::from_metric(vec![], 0, 0.1, 1.0)).contains("robust.metric"));
    let line = |d02: f64| vec![0.0, 1.0, d02, 1.0, 0.0, 1.0, d02, 1.0, 0.0];
    assert!(Ambiguity::from_metric(line(2.0), 3, 0.1, 1.0).is_ok());
    assert!(e(Ambiguity::from_metric(line(2.5), 3, 0.1, 1.0)).contains("triangle"));
}

#[test]
fn bad_balls_are_refused_by_name() {
    let e = |r: mfrl::Result<Ambiguity>| r.unwrap_err().to_string();
    assert!(e(Ambiguity::from_values(&[0.0, 1.0], -0.1, 1.0)).contains("`radius`"));
    assert!(e(Ambiguity::from_values(&[0.0, 1.0], f64::NAN, 1.0)).contains("`radius`"));
    assert!(e(Ambiguity::from_values(&[0.0, 1.0], 0.1, 0.5)).contains("`order`"));
    // equal noise values: two outcomes the ground metric cannot tell apart
    assert!(e(Ambiguity::from_values(&[0.5, 0.5], 0.1, 1.0)).contains("robust.metric"));
    // not symmetric, and no triangle inequality
    let asym = vec![0.0, 1.0, 2.0, 0.0];
    assert!(e(Ambiguity::from_metric(asym, 2, 0.1, 1.0)).contains("symmetric"));
    let tri = vec![0.0, 1.0, 5.0, 1.0, 0.0, 1.0, 5.0, 1.0, 0.0];
    assert!(e(Ambiguity::from_metric(tri, 3, 0.1, 1.0)).contains("triangle"));
    // a ball on a model without common noise
    let m = CyberParams::default().build().unwrap();
    let mdp = ProjectedMdp::build(&m, SimplexGrid::new(2, 4).unwrap()).unwrap();
    let a = Ambiguity::from_metric(vec![0.0], 1, 0.1, 1.0).unwrap();
    let msg = RobustMdp::new(&mdp, a).unwrap_err().to_string();
    assert!(
        msg.contains("`radius`") && msg.contains("without common noise"),
        "{msg}"
    );
    assert!(LambdaRule::parse("1,-2")
        .unwrap_err()
        .to_string()
        .contains("lambda-grid"));
}

/// `mfrl solve --radius`: radius 0 prints the nominal values; the peer's λ grid is below the exact
/// robust values (a sup over fewer λ) and reports its distance to them; bad input exits 2 naming
/// the flag.
#[test]
fn solve_radius_from_the_cli() {
    let bin = env!("CARGO_BIN_EXE_mfrl");
    let run = |args: &[&str]| {
        std::process::Command::new(bin)
            .args([
                "solve",
                "--model-file",
                "models/sis.toml",
                "--grid",
                "12",
                "--json",
            ])
            .args(args)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .unwrap()
    };
    let json = |args: &[&str]| {
        let o = run(args);
        assert!(
            o.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap()
    };
    let values = |v: &serde_json::Value| -> Vec<f64> {
        v["points"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| p["value"].as_f64().unwrap())
            .collect()
    };
    let nominal = json(&["--solver", "vi"]);
    let r0 = json(&["--radius", "0"]);
    assert_eq!(values(&nominal), values(&r0));
    let exact = json(&["--radius", "0.5"]);
    let peer = json(&["--radius", "0.5", "--lambda-grid", "peer"]);
    assert!(exact["accurate"].as_bool().unwrap());
    for (e, p) in values(&exact).iter().zip(values(&peer)) {
        assert!(
            p <= e + 1e-12,
            "λ grid {p} above the exact robust value {e}"
        );
    }
    assert!(values(&exact)
        .iter()
        .zip(values(&nominal))
        .all(|(e, n)| *e <= n + 1e-12));
    assert!(peer["grid_vs_exact_values"].as_f64().unwrap() > 0.0);
    assert!(exact["grid_vs_exact_values"].is_null());
    for (args, flag) in [
        (&["--radius", "-0.5"][..], "`radius`"),
        (&["--radius", "0.5", "--order", "0"][..], "`order`"),
        (&["--radius", "0.5", "--ground", "gamma"][..], "ground"),
        (&["--radius", "0.5", "--solver", "lp"][..], "`solver`"),
    ] {
        let o = run(args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(flag), "{args:?}: {err}");
    }
}

/// The peer's SIS benchmark (models/sis-robust.toml) and their published table (Laurière, Neufeld,
/// Park: best radius per drift, 20 seeds of robust Q-learning, their λ grid; cost = the mean over
/// the 13 grid points of the policy's discounted cost, evaluated exactly on the projected grid):
/// at drift p = 0.5 their best radius M = 0.03 costs 1.08020722462. The robust-optimal policy of
/// their λ-grid operator at M = 0.03, evaluated exactly here, costs the same to 7e-11 (their
/// evaluation stops at a 1e-10 step), so their learned policies there have that policy's cost.
/// The exact operator first gives that cost at M = 0.25 among the radii of proofs/robust.md R5.
#[test]
fn the_peers_sis_table_reproduced() {
    let model = mfrl::model::declared::Declared::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/models/sis-robust.toml"
    )))
    .unwrap();
    let mdp = ProjectedMdp::build(&model, SimplexGrid::new(12, 2).unwrap()).unwrap();
    let beta = [0.5, 0.81, 1.8];
    let cost = |rule: &str, radius: f64, drift: f64| {
        let mut a = Ambiguity::from_values(&beta, 0.0, 1.0).unwrap();
        a.lambda = LambdaRule::parse(rule).unwrap();
        let c = mfrl::exact::robust::exact_profile(&mdp, &a, &[radius], &[drift], 2).unwrap();
        -c[0].mean_value
    };
    let published = 1.08020722462;
    let peer = cost("peer", 0.03, 0.5);
    assert!(
        (peer - published).abs() < 1e-9,
        "{peer} vs their {published}"
    );
    let exact = cost("exact", 0.25, 0.5);
    assert!((exact - peer).abs() < 1e-12, "exact M = 0.25: {exact}");
    // at M = 0.03 the exact operator's policy is still the nominal one: costlier under this drift
    assert!(cost("exact", 0.03, 0.5) > published + 1e-4);
}

fn sis_robust() -> mfrl::model::declared::Declared {
    mfrl::model::declared::Declared::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/models/sis-robust.toml"
    )))
    .unwrap()
}

/// Robust MFQ's sampled target, line by line the peer's `compute_single_robust_target`: its mean
/// over the drawn outcome e ~ p̂ is the robust backup f̃ + γ·W_rule(J) of its own λ rule (exact:
/// the dual at its breakpoints; a grid: the sup over the grid), to rounding. The test has teeth:
/// the target of the grid {0} (the inner minimum taken at λ = 0 whatever λ* is) misses the exact
/// backup on most of these instances.
#[test]
fn robust_mfq_target_is_the_robust_backup_in_expectation() {
    use mfrl::learn::robust_mfq::robust_target;
    let mut missed = 0;
    for seed in 0..200u64 {
        let k = 2 + (seed % 6) as usize;
        let (probs, v, x) = instance(seed, k);
        let radius = 0.05 + 0.01 * (seed % 50) as f64;
        let a = Ambiguity::from_values(&x, radius, 1.0 + (seed % 2) as f64).unwrap();
        let (cost, budget) = (a.cost(), a.budget());
        for rule in [LambdaRule::Exact, LambdaRule::peer()] {
            let mean: f64 = (0..k)
                .map(|e| probs[e] * robust_target(-0.3, 0.9, &v, e, &probs, &cost, budget, &rule))
                .sum();
            let w = match &rule {
                LambdaRule::Exact => worst_case_dual(&probs, &v, &cost, budget).0,
                LambdaRule::Grid(g) => worst_case_on_grid(&probs, &v, &cost, budget, g).0,
            };
            let backup = -0.3 + 0.9 * w;
            assert!(
                (mean - backup).abs() <= 1e-12 * (1.0 + backup.abs()),
                "seed {seed}, {rule:?}: mean target {mean} vs backup {backup}"
            );
        }
        let zero = LambdaRule::Grid(vec![0.0]);
        let wrong: f64 = (0..k)
            .map(|e| probs[e] * robust_target(-0.3, 0.9, &v, e, &probs, &cost, budget, &zero))
            .sum();
        let exact = -0.3 + 0.9 * worst_case_dual(&probs, &v, &cost, budget).0;
        missed += ((wrong - exact).abs() > 1e-9) as usize;
    }
    assert!(missed > 100, "the λ = 0 target missed only {missed} of 200");
}

/// Robust MFQ converges to the exact robust Q̌ of its own λ rule (robust value iteration on the
/// same grid), with the exact rule and with the peer's grid, on the peer's SIS at Š_4
/// (5 points × 11 feedbacks) and m = 0.3: after 10⁶ updates (w = 0.7) its sup distance to its
/// own rule's Q̌ is below 0.01 (measured 2.6e-3 and 4.1e-3 for the exact rule with seeds 0 and
/// 1, 2.8e-6 and 7.3e-6 for the grid, whose maximiser here is λ = 0, a target that does not
/// depend on the draw), while the two rules' Q̌ are further apart than that, so the test tells
/// the rules apart. Same seed, same bits. About 2 s.
#[test]
fn robust_mfq_converges_to_the_robust_q_of_its_rule() {
    use mfrl::learn::robust_mfq::{robust_mfq, RobustMfqSettings};
    use mfrl::metrics::sup_distance;
    let model = sis_robust();
    let grid = SimplexGrid::new(4, 2).unwrap();
    let mdp = ProjectedMdp::build(&model, grid.clone()).unwrap();
    let beta = [0.5, 0.81, 1.8];
    let exact_q = |rule: &LambdaRule| {
        let mut a = Ambiguity::from_values(&beta, 0.3, 1.0).unwrap();
        a.lambda = rule.clone();
        let r = RobustMdp::new(&mdp, a.clone()).unwrap();
        let s = robust_value_iteration(&r, 1e-12, 10_000);
        assert_eq!(s.status, Status::Converged);
        (a, r.q_table(&s.values))
    };
    let sim = mfrl::model::Sampled::new(&model);
    let rules = [LambdaRule::Exact, LambdaRule::peer()];
    let qs: Vec<_> = rules.iter().map(exact_q).collect();
    let apart = sup_distance(&qs[0].1, &qs[1].1);
    assert!(apart > 0.02, "the rules' fixed points are {apart} apart");
    for (a, q) in &qs {
        let s = RobustMfqSettings {
            ambiguity: Some(a.clone()),
            w: 0.7,
            coverage_passes: 0,
            updates: 1_000_000,
            projection: Default::default(),
        };
        let r = robust_mfq(&sim, &grid, &s, 1).unwrap();
        let err = sup_distance(&r.q, q);
        assert!(err < 0.01, "{:?}: q_error {err}", a.lambda);
        assert_eq!(r.coverage, 1.0);
        let again = robust_mfq(&sim, &grid, &s, 1).unwrap();
        assert!(r
            .q
            .iter()
            .zip(&again.q)
            .all(|(x, y)| x.to_bits() == y.to_bits()));
    }
}

/// A run of `mfrl robust-profile` into `dir`.
fn profile(dir: &std::path::Path, args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_mfrl"))
        .args([
            "robust-profile",
            "--model-file",
            "models/sis-robust.toml",
            "--out",
        ])
        .arg(dir)
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap()
}

/// `mfrl robust-profile`: the exact profile with the peer's λ grid gives their published SIS
/// entry (p = 0.5: best M = 0.03 at 1.08020722462, 20 seeds of robust Q-learning; their
/// evaluation iterates to a 10⁻¹⁰ step, hence 1e-9); the files are written; a rerun with the same
/// settings recomputes nothing, one with another radius adds only it, one with other drifts is
/// refused (exit 2, naming the field); bad input exits 2 naming the flag.
#[test]
fn robust_profile_cli_reproduces_resumes_and_refuses() {
    let tmp = std::env::temp_dir().join(format!("mfrl-rp-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    let base = [
        "--radii",
        "0,0.03,0.25",
        "--drifts",
        "0,0.5,1",
        "--lambda-grid",
        "peer",
    ];
    let o = profile(&tmp, &[&base[..], &["--json"]].concat());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rep: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(
        rep["worst"], 2,
        "δ at β = 1.8 costs the nominal policy most"
    );
    let b = &rep["best"][1];
    assert_eq!(b["drift"], 0.5);
    assert_eq!(b["best_radius"], 0.03);
    let c = b["best_cost"].as_f64().unwrap();
    assert!((c - 1.08020722462).abs() < 1e-9, "{c}");
    assert!(
        b["best_cost_ci95"].is_null(),
        "an exact policy has no interval"
    );
    for f in [
        "profile.csv",
        "best.csv",
        "profile.json",
        "report.md",
        "profile.svg",
        "best_radius.svg",
        "rows.jsonl",
    ] {
        assert!(tmp.join(f).exists(), "{f}");
    }
    let md = std::fs::read_to_string(tmp.join("report.md")).unwrap();
    assert!(
        md.contains("p = 0.5: the best radius is 0.03 at cost 1.0802072247"),
        "{md}"
    );
    let o = profile(&tmp, &[&base[..], &["--json"]].concat());
    let rep: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(
        (rep["computed_rows"].as_u64(), rep["reused_rows"].as_u64()),
        (Some(0), Some(3))
    );
    let o = profile(
        &tmp,
        &[
            "--radii",
            "0,0.03,0.25,1",
            "--drifts",
            "0,0.5,1",
            "--lambda-grid",
            "peer",
            "--json",
        ],
    );
    let rep: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(
        (rep["computed_rows"].as_u64(), rep["reused_rows"].as_u64()),
        (Some(1), Some(3))
    );
    let o = profile(
        &tmp,
        &[
            "--radii",
            "0,0.03",
            "--drifts",
            "0,1",
            "--lambda-grid",
            "peer",
        ],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("drifts"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let _ = std::fs::remove_dir_all(&tmp);
    for (args, flag) in [
        (&["--radii", "-1,0"][..], "radii"),
        (&["--drifts", "0,1.5"][..], "drifts"),
        (&["--worst", "3"][..], "worst"),
        (&["--order", "0.5"][..], "order"),
        (&["--lambda-grid=-2"][..], "lambda-grid"),
        (&["--set", "w=0.7"][..], "set"),
        (&["--learner", "robust-mfq", "--set", "w=0.4"][..], "w"),
    ] {
        let o = profile(&tmp, args);
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
        assert!(
            e.contains(&format!("`{flag}`")) && !e.contains("panicked"),
            "{args:?}: {e}"
        );
    }
    let _ = std::fs::remove_dir_all(&tmp);
}

/// With a learner, each radius has one row per seed, the costs carry 95% intervals over seeds
/// and each row its q_error against the exact robust Q̌ of its radius. robust-mfq on Š_4 with
/// 2·10⁴ updates, 3 seeds: about 1 s.
#[test]
fn robust_profile_of_a_learner_has_intervals_over_seeds() {
    let tmp = std::env::temp_dir().join(format!("mfrl-rpl-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    let o = profile(
        &tmp,
        &[
            "--grid",
            "4",
            "--radii",
            "0,0.3",
            "--drifts",
            "0,1",
            "--learner",
            "robust-mfq",
            "--seeds",
            "3",
            "--set",
            "updates=20000",
            "--json",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rep: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(rep["computed_rows"], 6);
    for c in rep["cells"].as_array().unwrap() {
        assert_eq!(c["seeds"], 3);
        let ci = c["cost_ci95"].as_array().unwrap();
        let (lo, hi, m) = (
            ci[0].as_f64().unwrap(),
            ci[1].as_f64().unwrap(),
            c["cost"].as_f64().unwrap(),
        );
        assert!(lo <= m && m <= hi);
    }
    let rows = std::fs::read_to_string(tmp.join("rows.jsonl")).unwrap();
    for l in rows.lines() {
        let r: serde_json::Value = serde_json::from_str(l).unwrap();
        let q = r["q_error"].as_f64().unwrap();
        assert!(q.is_finite() && q < 0.1, "{l}");
    }
    let _ = std::fs::remove_dir_all(&tmp);
}

/// The peer's published numbers depend on how their projection (scipy's KDTree) breaks exact
/// ties between equidistant grid points (proofs/robust.md R7). SIS: with the crate's projection
/// the exact λ-grid policy at M = 0.3 costs 1.1339330024 under p = 1; with the ties-high rule
/// (the lexicographically smaller point, KDTree's choice in all five ties of this grid) it costs
/// their idealized 1.13817204294 and their published learned best (M = 0.75: 1.13817204295, a
/// 20-seed interval of width 1e-11), and their idealized costs at M = 0.3 under p = 0 and 0.5
/// (paper_results/final_policy_costs.csv of their repository). SEIR (models/seir-robust.toml,
/// Š_8, γ = 0.9): KDTree's ties there follow no rule this crate has, so the pin is the other
/// way round: this crate's solver with its own projection equals their code run with every
/// transition re-projected by this crate's rule (scripts/peer_tie_rule.py: 2.50915826588,
/// 2.70939737796, 2.59055237143), a check of the model file against their `seir_env.py`; the
/// same for the systemic risk (models/sysrisk-robust.toml against `sysrisk_env.py`, 1e-9). Their
/// evaluation stops at a 10⁻¹⁰ step: the tolerances are 1e-9 (γ = 0.5) and 1e-8 (γ = 0.9).
#[test]
fn the_peers_tables_reproduced_with_their_tie_rule() {
    let cost = |model: &mfrl::model::declared::Declared,
                n: usize,
                d: usize,
                radius: f64,
                drift: f64,
                peer_ties: bool| {
        let grid = SimplexGrid::new(n, d).unwrap();
        let mdp = if peer_ties {
            ProjectedMdp::build_with_projection(model, grid, |g, mu| g.project_rank_ties_high(mu))
                .unwrap()
        } else {
            ProjectedMdp::build(model, grid).unwrap()
        };
        let mut a = Ambiguity::from_values(&[0.5, 0.81, 1.8], 0.0, 1.0).unwrap();
        a.lambda = LambdaRule::peer();
        -mfrl::exact::robust::exact_profile(&mdp, &a, &[radius], &[drift], 2).unwrap()[0].mean_value
    };
    let sis = sis_robust();
    let ours = cost(&sis, 12, 2, 0.3, 1.0, false);
    assert!((ours - 1.1339330024813894).abs() < 1e-12, "{ours}");
    for (radius, drift, theirs, tol) in [
        (0.3, 1.0, 1.13817204294, 1e-9),
        (0.75, 1.0, 1.13817204295, 1e-9),
        (0.3, 0.5, 1.09957387176, 1e-9),
        (0.3, 0.0, 1.05069160824, 1e-9),
        (0.03, 0.5, 1.08020722462, 1e-9),
    ] {
        let c = cost(&sis, 12, 2, radius, drift, true);
        assert!(
            (c - theirs).abs() < tol,
            "SIS M = {radius}, p = {drift}: {c} vs their {theirs}"
        );
    }
    assert!(
        (ours - 1.13817204294).abs() > 1e-3,
        "the tie rule is what differs"
    );
    let seir = mfrl::model::declared::Declared::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/models/seir-robust.toml"
    )))
    .unwrap();
    for (radius, drift, theirs) in [
        (0.0, 0.0, 2.50915826588),
        (0.0, 1.0, 2.70939737796),
        (0.5, 1.0, 2.59055237143),
    ] {
        let c = cost(&seir, 8, 4, radius, drift, false);
        assert!(
            (c - theirs).abs() < 1e-8,
            "SEIR M = {radius}, p = {drift}: {c} vs their code's {theirs}"
        );
    }
    // systemic risk (models/sysrisk-robust.toml, Š_5, 216 feedbacks): ground metric on the shocks
    // {−1, 0, 1}, drift towards the −1 shock (outcome 0), their code under this crate's projection
    let sys = mfrl::model::declared::Declared::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/models/sysrisk-robust.toml"
    )))
    .unwrap();
    let mdp = ProjectedMdp::build(&sys, SimplexGrid::new(5, 3).unwrap()).unwrap();
    let mut a = Ambiguity::from_values(&[-1.0, 0.0, 1.0], 0.0, 1.0).unwrap();
    a.lambda = LambdaRule::peer();
    let cells =
        mfrl::exact::robust::exact_profile(&mdp, &a, &[0.0, 0.6], &[0.0, 0.5, 1.0], 0).unwrap();
    let theirs = [
        2.16493506487,
        3.47471655322,
        4.74666666662,
        2.57442598403,
        2.88149031249,
        3.33714285712,
    ];
    for (c, t) in cells.iter().zip(theirs) {
        assert!(
            (-c.mean_value - t).abs() < 1e-9,
            "systemic risk M = {}, p = {}: {} vs their code's {t}",
            c.radius,
            c.drift,
            -c.mean_value
        );
    }
}

/// The harness on a robust problem (`Harness::with_robust`): a robust-mfq table's `q_error` is
/// its distance to the exact robust Q̌ of the ball (the same figure `robust_figures` computes from
/// robust value iteration), beside its distance to the nominal Q̌; its greedy policy's exact costs
/// under the drifted laws come with it; the peer's SIS on Š_4, m = 0.3, 2·10⁵ updates.
#[test]
fn the_harness_scores_a_robust_learner_against_the_robust_q() {
    use mfrl::eval::{Harness, Problem, RobustScoring};
    let model = sis_robust();
    let mut a = Ambiguity::from_values(&[0.5, 0.81, 1.8], 0.3, 1.0).unwrap();
    a.lambda = LambdaRule::Exact;
    let h = Harness::new(
        Problem::Finite {
            name: "sis-robust".into(),
            model: &model,
        },
        &mfrl::app::bench::suite_eval("quick").unwrap(),
    )
    .unwrap()
    .with_robust(RobustScoring {
        ambiguity: a.clone(),
        worst: 2,
        drifts: vec![0.0, 1.0],
    })
    .unwrap();
    let ctx = mfrl::learn::registry::LearnerContext {
        grid: 4,
        ambiguity: Some(a.clone()),
        ..Default::default()
    };
    let l = mfrl::learn::registry::Registry::builtin()
        .build_tabular(
            &mfrl::learn::registry::LearnerSpec::named("robust-mfq").with("updates", 200_000),
            &ctx,
        )
        .unwrap();
    let sim = mfrl::model::Sampled::new(&model);
    let learned = l.learn(mfrl::learn::Env::Finite(&sim), 200_000, 0).unwrap();
    let t = learned.q_table.clone().unwrap();
    let row = h.score("robust-mfq".into(), 200_000, 0, learned).unwrap();
    let rs = row.robust.as_ref().unwrap();
    let grid = SimplexGrid::new(4, 2).unwrap();
    let mdp = ProjectedMdp::build(&model, grid.clone()).unwrap();
    let r = RobustMdp::new(&mdp, a).unwrap();
    let s = robust_value_iteration(&r, 1e-12, 10_000);
    let direct = mfrl::metrics::sup_distance(&t.values, &r.q_table(&s.values));
    assert!((row.q_error.unwrap() - direct).abs() < 1e-9, "{row:?}");
    assert!((rs.q_error - direct).abs() < 1e-9);
    assert!(rs.q_error < 0.02, "{}", rs.q_error);
    let nominal = rs.q_error_nominal.unwrap();
    assert!(nominal > rs.q_error + 0.01, "nominal {nominal}");
    assert_eq!(rs.values.len(), 2);
    assert!(
        rs.values[1].mean_value < rs.values[0].mean_value,
        "the drift costs"
    );
}

/// Robust MFQ with the peer's tie rule (its setting `projection = "ties-high"`, which
/// `robust-profile --projection ties-high` gives it) reproduces their published learned SIS entry
/// at large M: p = 1, best M = 0.75, 1.13817204295 (20 seeds, an interval of width 1e-11;
/// `paper_results/best_radius_by_p.csv` of their repository). Every seed here gives it to 1e-9
/// (their evaluation stops at a 10⁻¹⁰ step; measured 6e-11) after 2·10⁵ updates (there the grid's
/// maximiser is λ = 0 and the target does not depend on the draw, proofs/robust.md R6); with the
/// crate's projection the same learner gives 1.13393300 (R7), more than 1e-3 away. A learner
/// setting that contradicts the profile's rule is refused by name. About 2 s.
#[test]
fn robust_mfq_with_the_peers_tie_rule_reproduces_their_large_radius_entry() {
    let base = std::env::temp_dir().join(format!("mfrl-robust-ties-{}", std::process::id()));
    let run = |name: &str, extra: &[&str]| -> Vec<f64> {
        let dir = base.join(name);
        let _ = std::fs::remove_dir_all(&dir);
        let args = [
            &[
                "--radii",
                "0.75",
                "--drifts",
                "1",
                "--lambda-grid",
                "peer",
                "--learner",
                "robust-mfq",
                "--seeds",
                "2",
                "--set",
                "updates=200000",
                "--json",
            ][..],
            extra,
        ]
        .concat();
        let o = profile(&dir, &args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        std::fs::read_to_string(dir.join("rows.jsonl"))
            .unwrap()
            .lines()
            .map(|l| {
                serde_json::from_str::<serde_json::Value>(l).unwrap()["costs"][0]
                    .as_f64()
                    .unwrap()
            })
            .collect()
    };
    let published = 1.13817204295;
    let high = run("high", &["--projection", "ties-high"]);
    assert_eq!(high.len(), 2);
    for c in &high {
        assert!((c - published).abs() < 1e-9, "{c} vs {published}");
    }
    let same = run(
        "set",
        &["--projection", "ties-high", "--set", "projection=ties-high"],
    );
    assert_eq!(same, high);
    for c in run("nearest", &[]) {
        assert!((c - published).abs() > 1e-3, "{c}");
    }
    let o = profile(
        &base.join("bad"),
        &[
            "--radii",
            "0.75",
            "--learner",
            "robust-mfq",
            "--projection",
            "ties-high",
            "--set",
            "projection=nearest",
        ],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("`projection`"), "{err}");
}

/// L_Φ^B of the robust problem (proofs/robust.md R9), on the cyber model with three noise
/// outcomes (quadratic: each L_{ã,e} is exact by T1's vertex argument): radius 0 is L_Φ to the
/// bit; it grows with the radius from L_Φ to max_{ã,e} L_{ã,e}, which a ball containing every law
/// (W_1 radius ≥ the diameter 0.6 of v_H) attains and a λ grid takes at any radius; and it
/// bounds the worst-law Lipschitz ratio sup_{p∈B} Σ_e p_e ‖Φ_e(x) − Φ_e(y)‖/‖x − y‖ on random
/// and near-vertex pairs, which reaches 99% of it (so half of it would fail).
#[test]
fn robust_lipschitz_constant_of_the_ball() {
    use mfrl::theory::constants::{lipschitz_phi, lipschitz_phi_robust, outcome_lipschitz_phi};
    let m = noisy_cyber();
    let ball = |r: f64| Ambiguity::from_values(&[0.3, 0.6, 0.9], r, 1.0).unwrap();
    let nominal = lipschitz_phi(&m);
    assert!(nominal.certified());
    assert_eq!(
        lipschitz_phi_robust(&m, &ball(0.0)).value.to_bits(),
        nominal.value.to_bits()
    );
    let l = outcome_lipschitz_phi(&m);
    let top = mfrl::metrics::sup_of(l.iter().cloned());
    let mut last = nominal.value;
    for r in [0.01, 0.05, 0.2, 0.6] {
        let c = lipschitz_phi_robust(&m, &ball(r));
        assert!(c.certified());
        assert!(
            c.value >= last - 1e-15 && c.value <= top + 1e-15,
            "{r}: {}",
            c.value
        );
        last = c.value;
    }
    assert!(
        last > nominal.value + 1e-6,
        "the ball's constant {last} is the nominal one"
    );
    assert!((lipschitz_phi_robust(&m, &ball(1.0)).value - top).abs() < 1e-14);
    let mut g = ball(0.05);
    g.lambda = LambdaRule::peer();
    assert_eq!(lipschitz_phi_robust(&m, &g).value, top);
    // the audit: the worst-law ratio over sampled pairs stays below L_Φ^B and comes close to it
    let a = ball(0.05);
    let bound = lipschitz_phi_robust(&m, &a).value;
    let (cost, budget) = (a.cost(), a.budget());
    let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
    let (d, k) = (4, 3);
    let mut seen: f64 = 0.0;
    let (mut fx, mut fy) = ([0.0; 4], [0.0; 4]);
    for t in 0..4000 {
        let x = if t % 2 == 0 {
            let mut v = vec![0.0; d];
            v[t / 2 % d] = 1.0;
            v
        } else {
            mfrl::simplex::uniform_simplex(d, &mut rng)
        };
        // a short step along a random tangent direction (near a vertex the Jacobian's norm is
        // attained)
        let mut y = mfrl::simplex::uniform_simplex(d, &mut rng);
        let s = if t % 2 == 0 { 1e-4 } else { 1.0 };
        for (yi, xi) in y.iter_mut().zip(&x) {
            *yi = xi + s * (*yi - xi);
        }
        let dist = x
            .iter()
            .zip(&y)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt();
        if dist == 0.0 {
            continue;
        }
        for j in 0..m.n_feedbacks() {
            let neg: Vec<f64> = (0..k)
                .map(|e| {
                    m.step(&x, j, e, &mut fx);
                    m.step(&y, j, e, &mut fy);
                    -fx.iter()
                        .zip(&fy)
                        .map(|(a, b)| (a - b).powi(2))
                        .sum::<f64>()
                        .sqrt()
                        / dist
                })
                .collect();
            let ratio = -worst_case_dual(m.noise_probs(), &neg, &cost, budget).0;
            assert!(ratio <= bound * (1.0 + 1e-9), "{ratio} > {bound}");
            seen = seen.max(ratio);
        }
    }
    assert!(seen > 0.99 * bound, "sampled {seen} of {bound}");
}

/// The peer's λ grid (`LambdaRule::peer`) is what its doc and the peer's `make_lambda_grid` say:
/// {0} ∪ linspace(0, 100, 26) ∪ geomspace(1, 1000, 20), sorted, without repeats. Built here from
/// the other side of each formula (the linspace as 4i, exact; the geomspace as 1000^{i/19}): 46
/// values, increasing, each within 1e-14 relative of the one built here, with the ends 0, 100,
/// 1 and 1000 exactly.
#[test]
fn the_peers_lambda_grid_is_its_definition() {
    let LambdaRule::Grid(g) = LambdaRule::peer() else {
        panic!("peer() is a grid")
    };
    let mut want: Vec<f64> = (0..=25).map(|i| 4.0 * i as f64).collect();
    want.extend((0..20).map(|i| 1000f64.powf(i as f64 / 19.0)));
    want.sort_by(f64::total_cmp);
    assert_eq!(g.len(), 46);
    assert_eq!(want.len(), 46);
    assert!(g.windows(2).all(|w| w[0] < w[1]), "{g:?}");
    for (a, b) in g.iter().zip(&want) {
        assert!((a - b).abs() <= 1e-14 * b.max(1.0), "{a} against {b}");
    }
    for end in [0.0, 1.0, 100.0, 1000.0] {
        assert!(g.contains(&end), "{end} in {g:?}");
    }
}

/// `LambdaRule::spec` is what `parse` reads back: `exact`, `peer` for the peer's grid only, and
/// any other grid as its list (sorted, without repeats, each λ as Rust prints an f64, so that the
/// round trip keeps every bit).
#[test]
fn a_lambda_rule_is_spelled_as_parse_reads_it() {
    assert_eq!(LambdaRule::Exact.spec(), "exact");
    assert_eq!(LambdaRule::peer().spec(), "peer");
    let g = LambdaRule::parse("2.5, 0.1, 0, 2.5").unwrap();
    assert_eq!(g, LambdaRule::Grid(vec![0.0, 0.1, 2.5]));
    assert_eq!(g.spec(), "0.0,0.1,2.5");
    for rule in [LambdaRule::Exact, LambdaRule::peer(), g] {
        assert_eq!(LambdaRule::parse(&rule.spec()).unwrap(), rule);
    }
}

/// `BallOverrides::is_empty` is true only when no ball flag is given, `Ball::is_robust` only for a
/// radius > 0, and the two commands that take no ball refuse one by name (exit 2, `radius`):
/// `solve` on an LQ model file (no finite common noise; without a flag it runs) and `check
/// --sweep-config` (the point's settings are the sweep's; not run here without one).
#[test]
fn ball_flags_are_refused_where_no_ball_is_taken() {
    use mfrl::exact::robust::BallOverrides;
    assert!(BallOverrides::default().is_empty());
    let given = [
        BallOverrides {
            radius: Some(0.0),
            ..Default::default()
        },
        BallOverrides {
            order: Some(2.0),
            ..Default::default()
        },
        BallOverrides {
            ground: Some("v_h".into()),
            ..Default::default()
        },
        BallOverrides {
            lambda_grid: Some("peer".into()),
            ..Default::default()
        },
    ];
    for o in &given {
        assert!(!o.is_empty(), "{o:?}");
    }
    // a ball is robust where its radius is > 0, whether the flag or the file gave it
    for (radius, robust) in [(0.0, false), (1e-9, true), (0.5, true)] {
        for radius_from_flag in [false, true] {
            let b = mfrl::exact::robust::Ball {
                ambiguity: Ambiguity::from_values(&[0.0, 1.0], radius, 1.0).unwrap(),
                ground: None,
                radius_from_flag,
            };
            assert_eq!(b.is_robust(), robust, "radius {radius}");
        }
    }
    let bin = env!("CARGO_BIN_EXE_mfrl");
    let run = |args: &[&str]| {
        std::process::Command::new(bin)
            .args(args)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .unwrap()
    };
    let lq = ["solve", "--model-file", "models/lq-2d.toml", "--json"];
    let o = run(&lq);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let sweep = [
        "check",
        "theorem2",
        "--sweep-config",
        "configs/sweep-small.toml",
    ];
    for base in [&lq[..], &sweep[..]] {
        for flag in [&["--radius", "0.1"][..], &["--lambda-grid", "peer"][..]] {
            let args = [base, flag].concat();
            let o = run(&args);
            let err = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
            assert!(err.contains("`radius`"), "{args:?}: {err}");
        }
    }
}

/// `WorstCase` (the worst-case expectation at points off the grid, used by the robust reference
/// and the robust Theorem 2 check): radius 0 is Σ_e p̂_e v_e summed in index order, bit for bit,
/// and its `model_q` is `bellman::model_q` bit for bit; a radius > 0 is the exact dual or the
/// grid's sup by the ball's rule, bit for bit, at most the nominal expectation.
#[test]
fn the_worst_case_at_a_point_is_its_rule() {
    use mfrl::exact::robust::WorstCase;
    let m = noisy_cyber();
    let probs = m.noise_probs().to_vec();
    let x = [0.3, 0.6, 0.9];
    let mut rng = rand_pcg::Pcg64::seed_from_u64(44);
    let nominal = WorstCase::new(&probs, &Ambiguity::from_values(&x, 0.0, 1.0).unwrap()).unwrap();
    let exact = Ambiguity::from_values(&x, 0.2, 1.0).unwrap();
    let mut on_grid = exact.clone();
    on_grid.lambda = LambdaRule::peer();
    let LambdaRule::Grid(lambdas) = LambdaRule::peer() else {
        panic!("peer() is a grid")
    };
    let (cost, budget) = (exact.cost(), exact.budget());
    let robust = WorstCase::new(&probs, &exact).unwrap();
    let grid = WorstCase::new(&probs, &on_grid).unwrap();
    for _ in 0..50 {
        let v: Vec<f64> = (0..3).map(|_| rng.random_range(-3.0..1.0)).collect();
        let mut sum = 0.0;
        for (p, y) in probs.iter().zip(&v) {
            sum += p * y;
        }
        assert_eq!(nominal.eval(&v).to_bits(), sum.to_bits(), "{v:?}");
        let w = robust.eval(&v);
        assert_eq!(
            w.to_bits(),
            worst_case_dual(&probs, &v, &cost, budget).0.to_bits()
        );
        assert_eq!(
            grid.eval(&v).to_bits(),
            worst_case_on_grid(&probs, &v, &cost, budget, &lambdas)
                .0
                .to_bits()
        );
        assert!(w <= sum + 1e-15, "W {w} above the expectation {sum}");
    }
    let vf = |mu: &[f64]| mu[0] - 2.0 * mu[3] + mu[1] * mu[2];
    for mu in [[0.25; 4], [0.7, 0.1, 0.1, 0.1], [0.0, 0.0, 0.5, 0.5]] {
        for j in 0..m.n_feedbacks() {
            assert_eq!(
                nominal.model_q(&m, &mu, j, vf).to_bits(),
                mfrl::bellman::model_q(&m, &mu, j, vf).to_bits(),
                "μ {mu:?}, feedback {j}"
            );
        }
    }
}

/// `robust_report`'s figures are their definitions: with the peer's λ grid on noisy cyber
/// (radii 0.05 to 1, Š_4), `grid_vs_exact_values` is the sup distance between the grid rule's and the
/// exact rule's robust VI values, `grid_vs_exact_policy` the fraction of grid points where their
/// greedy feedbacks differ, both bit for bit; `distance_to_exact_bound` is the exact operator's
/// residual over 1 − γ, bit for bit, and bounds the grid rule's distance to the exact V*; with
/// the exact rule the residual check's tolerance is (1 − γ)·10⁻⁹·max(1, ‖V‖∞), bit for bit.
#[test]
fn the_robust_report_is_its_definitions() {
    use mfrl::exact::robust::robust_report;
    let m = noisy_cyber();
    let x = [0.3, 0.6, 0.9];
    let inits = vec![vec![0.25; 4]];
    let mdp = ProjectedMdp::build(&m, SimplexGrid::new(4, 4).unwrap()).unwrap();
    let solve = |a: &Ambiguity| {
        let r = RobustMdp::new(&mdp, a.clone()).unwrap();
        robust_value_iteration(&r, 1e-12, 1_000_000)
    };
    let mut fractions = Vec::new();
    for radius in [0.05, 0.2, 0.5, 1.0] {
        let exact = Ambiguity::from_values(&x, radius, 1.0).unwrap();
        let mut peer = exact.clone();
        peer.lambda = LambdaRule::peer();
        let (vg, ve) = (solve(&peer), solve(&exact));
        let r = robust_report(&m, 4, peer, None, &inits).unwrap();
        assert_eq!(r.vi.values, vg.values);
        let d = mfrl::metrics::sup_distance(&vg.values, &ve.values);
        assert_eq!(r.grid_vs_exact_values.unwrap().to_bits(), d.to_bits());
        let differ = vg
            .policy
            .iter()
            .zip(&ve.policy)
            .filter(|(a, b)| a != b)
            .count();
        let frac = differ as f64 / vg.policy.len() as f64;
        assert_eq!(r.grid_vs_exact_policy.unwrap().to_bits(), frac.to_bits());
        fractions.push(frac);
        // the certified bound is the residual over 1 − γ, and it does bound the grid rule's
        // distance to the exact robust V*; ve is within 10⁻¹² (VI's stopping bound) of V*
        let bound = r.distance_to_exact_bound.unwrap();
        assert_eq!(
            bound.to_bits(),
            (r.residual_exact_operator.unwrap() / (1.0 - m.gamma())).to_bits()
        );
        assert!(r.residual_message.is_none());
        assert!(d <= bound + 1e-12, "{d} vs {bound}");
        let r = robust_report(&m, 4, exact, None, &inits).unwrap();
        assert!(r.grid_vs_exact_values.is_none() && r.grid_vs_exact_policy.is_none());
        let scale = mfrl::metrics::sup_of(r.vi.values.iter().map(|v| v.abs())).max(1.0);
        let c = r.checks["robust_residual"];
        assert_eq!(
            c.tolerance.to_bits(),
            ((1.0 - m.gamma()) * 1e-9 * scale).to_bits()
        );
        assert!(c.ok && c.value <= c.tolerance, "{c:?}");
    }
    // the fraction's definition is seen only where some, not all, feedbacks differ
    assert!(
        fractions.iter().any(|&f| f > 0.0 && f < 0.5),
        "fractions {fractions:?}"
    );
}

/// A robust report whose value iteration stops at its sweep limit is not accurate, even where it
/// has no check that fails: with a λ grid there is no residual check, so only VI's status can
/// say so. models/sis-robust.toml at γ = 0.99999 on Š_1 does not meet VI's stopping bound
/// γ/(1−γ)·‖ΔV‖∞ ≤ 10⁻¹² in 10⁶ sweeps (measured: the exact operator's residual is then
/// 4.5·10⁻⁵; at γ = 0.9999 VI converges in 265 070 sweeps).
#[test]
fn a_robust_report_that_stops_unconverged_is_not_accurate() {
    use mfrl::exact::robust::robust_report;
    let m = mfrl::model::declared::Declared::load(std::path::Path::new("models/sis-robust.toml"))
        .unwrap()
        .with_gamma(0.99999)
        .unwrap();
    let mut a = Ambiguity::from_values(&[0.5, 0.81, 1.8], 0.1, 1.0).unwrap();
    a.lambda = LambdaRule::Grid(vec![0.0, 1.0]);
    let r = robust_report(&m, 1, a, None, &[vec![0.5, 0.5]]).unwrap();
    assert_eq!(r.vi.status, Status::MaxIterations);
    assert!(r.checks.is_empty());
    assert!(!r.accurate);
}

/// W(a + s·v) = a·Σp̂ + s·W(v) for s > 0, and the transport LP keeps it at any size: values near
/// 10⁶ (a robust V at γ = 1 − 10⁻⁶), or spread up to 8·10⁵, give the dual's W within the same
/// allowance relative to their spread as values of size 3 (`dual_equals_the_transport_lp`), with
/// clarabel's status Solved, and its dual objective as close; a constant v gives v·Σp̂ exactly.
/// Before the LP moved v to [0, 1], clarabel stopped at AlmostSolved on 668 of 4000 instances
/// shifted by 10⁶ (proofs/robust.md R2).
#[test]
fn the_transport_lp_keeps_its_accuracy_at_large_values() {
    for seed in 0..40u64 {
        let k = 2 + (seed as usize % 10);
        let (p, v, x) = instance(seed, k);
        let a = Ambiguity::from_values(&x, 0.05 + 0.03 * seed as f64, 1.0).unwrap();
        let (c, b) = (a.cost(), a.budget());
        let (w, _) = worst_case_dual(&p, &v, &c, b);
        for (shift, scale) in [(1e6, 1.0), (-3e5, 7.0), (2.5e6, 0.25), (0.0, 2e5)] {
            let big: Vec<f64> = v.iter().map(|y| shift + scale * y).collect();
            let (wb, _) = worst_case_dual(&p, &big, &c, b);
            let lp = worst_case_lp(&p, &big, &c, b, 1e-13).unwrap();
            assert_eq!(lp.status, "Solved");
            assert!(
                (lp.value - wb).abs() <= lp_allowance(&big, wb),
                "seed {seed}: dual {wb} vs LP {}",
                lp.value
            );
            assert!(
                (lp.dual - wb).abs() <= lp_allowance(&big, wb),
                "seed {seed}: dual {wb} vs the LP's dual objective {}",
                lp.dual
            );
            // a constant v is its W, v·Σp̂, exactly (the LP's objective is 0)
            let flat = vec![shift + scale; k];
            let lp = worst_case_lp(&p, &flat, &c, b, 1e-13).unwrap();
            let mass: f64 = p.iter().sum();
            assert_eq!(lp.value, (shift + scale) * mass, "constant values {flat:?}");
            // and the dual is equivariant, within the same allowance
            let want = shift + scale * w;
            assert!(
                (wb - want).abs() <= lp_allowance(&big, want),
                "{wb} vs {want}"
            );
        }
    }
}

/// clarabel's tolerance is checked by name: 0, a negative, NaN and ∞ are refused, by the LP and
/// by the report (before its value iteration); so are values and costs of the wrong lengths.
#[test]
fn the_lp_tolerance_is_checked() {
    use mfrl::exact::robust::robust_report_with;
    let (p, v, x) = instance(3, 3);
    let a = Ambiguity::from_values(&x, 0.1, 1.0).unwrap();
    for tol in [0.0, -1e-9, f64::NAN, f64::INFINITY] {
        let e = worst_case_lp(&p, &v, &a.cost(), a.budget(), tol).unwrap_err();
        assert!(e.to_string().contains("`tol`"), "{e}");
        let e = robust_report_with(&noisy_cyber(), 2, a.clone(), None, &[], tol).unwrap_err();
        assert!(e.to_string().contains("`lp_tol`"), "{e}");
    }
    let e = worst_case_lp(&p, &v[..2], &a.cost(), a.budget(), 1e-13).unwrap_err();
    assert!(
        e.to_string().contains("`v`") && e.to_string().contains("3 values"),
        "{e}"
    );
    let e = worst_case_lp(&p, &v, &a.cost()[..8], a.budget(), 1e-13).unwrap_err();
    assert!(
        e.to_string().contains("`cost`") && e.to_string().contains("9 costs"),
        "{e}"
    );
}

/// A residual that cannot be computed is null, not a number: at a tolerance clarabel cannot
/// reach (10⁻³⁰⁰, and its retries at 10⁻²⁹⁹ and 10⁻²⁹⁸) the transport LPs stop short of Solved,
/// and the report keeps its VI but has
/// no residual and no bound, says why (clarabel's status), fails its check with a null value and
/// is not accurate; its text says "none" (the CLI exits 3 on such a report). Under a λ grid,
/// which has no residual check, it is not accurate either.
#[test]
fn a_residual_not_computed_is_null_and_not_accurate() {
    use mfrl::exact::robust::{robust_report, robust_report_with};
    let m = noisy_cyber();
    let a = Ambiguity::from_values(&[0.3, 0.6, 0.9], 0.2, 1.0).unwrap();
    let inits = vec![vec![0.25; 4]];
    let good = robust_report(&m, 2, a.clone(), None, &inits).unwrap();
    assert!(good.accurate && good.residual_exact_operator.is_some());
    let r = robust_report_with(&m, 2, a, None, &inits, 1e-300).unwrap();
    assert_eq!(r.vi.values, good.vi.values);
    assert!(r.residual_exact_operator.is_none() && r.distance_to_exact_bound.is_none());
    let why = r.residual_message.as_deref().unwrap();
    assert!(
        why.contains("the transport LP of grid point 0, feedback 0: clarabel stopped at "),
        "{why}"
    );
    assert!(
        !why.contains("stopped at Solved")
            && why.contains("not Solved, at tolerance 1.0000000000000001e-298"),
        "{why}"
    );
    assert!(r.residual_lp_tol.is_none() && r.residual_lp_retried.is_none());
    let c = r.checks["robust_residual"];
    assert!(c.value.is_nan() && !c.ok);
    assert!(!r.accurate);
    let json = serde_json::to_value(&r).unwrap();
    assert!(json["residual_exact_operator"].is_null() && json["distance_to_exact_bound"].is_null());
    assert!(json["checks"]["robust_residual"]["value"].is_null());
    assert!(
        r.to_string().contains(
            "residual of the exact robust operator: none (the transport LP of grid point 0"
        ),
        "{r}"
    );
    // under a λ grid there is no residual check, and a residual not computed still makes the
    // report inaccurate
    let mut peer = Ambiguity::from_values(&[0.3, 0.6, 0.9], 0.2, 1.0).unwrap();
    peer.lambda = LambdaRule::peer();
    let good = robust_report(&m, 2, peer.clone(), None, &inits).unwrap();
    assert!(good.accurate && good.checks.is_empty());
    let r = robust_report_with(&m, 2, peer, None, &inits, 1e-300).unwrap();
    assert!(r.checks.is_empty() && r.residual_exact_operator.is_none() && !r.accurate);
}

/// The residual's LPs are retried at 10 and 100 times the tolerance where clarabel stops short
/// of Solved, and the report says how many needed it and the largest tolerance used. On noisy
/// cyber (Š_2, radius 0.2), measured: at 10⁻¹⁷ (below f64's resolution of a [0, 1] problem) no LP
/// is solved at first and every one at 10⁻¹⁶; at the report's own 10⁻¹³ none needs a retry. The
/// residual is the same to 10⁻¹⁵ either way.
#[test]
fn unsolved_residual_lps_are_retried_and_counted() {
    use mfrl::exact::robust::{robust_report, robust_report_with, RESIDUAL_LP_TOL};
    let m = noisy_cyber();
    let a = Ambiguity::from_values(&[0.3, 0.6, 0.9], 0.2, 1.0).unwrap();
    let mdp = ProjectedMdp::build(&m, SimplexGrid::new(2, 4).unwrap()).unwrap();
    let lps = mdp.n_points() * mdp.n_feedbacks;
    let plain = robust_report(&m, 2, a.clone(), None, &[]).unwrap();
    assert_eq!(plain.residual_lp_retried, Some(0));
    assert_eq!(plain.residual_lp_tol, Some(RESIDUAL_LP_TOL));
    let r = robust_report_with(&m, 2, a, None, &[], 1e-17).unwrap();
    let n = r.residual_lp_retried.unwrap();
    assert!(n >= 1 && n <= lps, "{n} of {lps}");
    let t = r.residual_lp_tol.unwrap();
    assert!(t == 10.0 * 1e-17 || t == 100.0 * 1e-17, "{t:e}");
    let (x, y) = (
        r.residual_exact_operator.unwrap(),
        plain.residual_exact_operator.unwrap(),
    );
    assert!((x - y).abs() <= 1e-15, "{x:e} vs {y:e}");
    assert!(
        r.accurate && r.to_string().contains("LPs solved only at tolerance up to"),
        "{r}"
    );
}

/// A law whose probabilities sum to 1 − 10⁻¹⁰ (within the 10⁻⁹ a model's law is checked to): the
/// LP's plan has mass Σp̂, so W(a + v) = a·Σp̂ + W(v), as the dual's; values near 10⁶ then agree
/// with the dual within the same allowance. Moving v back by a alone (a mass of 1) would put them
/// 10⁶·10⁻¹⁰ = 10⁻⁴ apart.
#[test]
fn the_lp_moves_back_by_the_laws_mass() {
    let p = [0.3333333333, 0.3333333333, 0.3333333334 - 1e-10];
    let mass: f64 = p.iter().sum();
    assert!((1.0 - mass - 1e-10).abs() < 1e-15, "{mass}");
    let a = Ambiguity::from_values(&[0.0, 1.0, 2.0], 0.3, 1.0).unwrap();
    let (c, b) = (a.cost(), a.budget());
    for v in [[1e6, 1e6 + 1.0, 1e6 - 2.0], [-5e5, -5e5 + 0.5, -5e5 + 3.0]] {
        let (w, _) = worst_case_dual(&p, &v, &c, b);
        let lp = worst_case_lp(&p, &v, &c, b, 1e-13).unwrap();
        assert!(
            (lp.value - w).abs() <= lp_allowance(&v, w),
            "dual {w} vs LP {}",
            lp.value
        );
    }
}
