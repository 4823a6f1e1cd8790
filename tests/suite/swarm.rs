//! The swarm oracle and the ergodic conic solver (paper §4, Example 2; proofs/swarm_ergodic.md).

use mfrl::eval::rollout::discounted_vs_ergodic;
use mfrl::exact::ergodic::{solve_ergodic, ErgodicScheme};
use mfrl::model::swarm::{
    cyclic_tridiagonal, ergodic_control, Drift, FpScheme, SwarmParams, J_STAR,
};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

fn random_density(n: usize, rng: &mut Pcg64) -> Vec<f64> {
    let mut m: Vec<f64> = (0..n).map(|_| rng.random::<f64>() + 0.01).collect();
    let s: f64 = m.iter().sum::<f64>() / n as f64;
    m.iter_mut().for_each(|v| *v /= s);
    m
}

#[test]
fn mass_and_positivity_both_schemes() {
    let mut rng = Pcg64::seed_from_u64(5);
    for (scheme, dt, drift) in [
        (FpScheme::Implicit, 0.05, Drift::Centred),
        (FpScheme::Explicit, 1.8e-4, Drift::Centred),
        (FpScheme::Implicit, 0.05, Drift::Upwind),
        (FpScheme::Explicit, 1.8e-4, Drift::Upwind),
    ] {
        let model = SwarmParams {
            scheme,
            dt,
            drift,
            ..SwarmParams::default()
        }
        .build()
        .unwrap();
        for _ in 0..50 {
            let m = random_density(64, &mut rng);
            let a: Vec<f64> = (0..64).map(|_| 20.0 * rng.random::<f64>() - 10.0).collect();
            let mut out = vec![0.0; 64];
            model.step(&m, &a, &mut out);
            let mass: f64 = out.iter().sum::<f64>() / 64.0;
            assert!((mass - 1.0).abs() < 1e-13, "{scheme:?}: mass {mass}");
            assert!(out.iter().all(|&v| v >= 0.0), "{scheme:?}: negative entry");
        }
    }
}

#[test]
fn cyclic_solver_solves() {
    let mut rng = Pcg64::seed_from_u64(6);
    let n = 17;
    let lower: Vec<f64> = (0..n).map(|_| -rng.random::<f64>()).collect();
    let upper: Vec<f64> = (0..n).map(|_| -rng.random::<f64>()).collect();
    let diag: Vec<f64> = (0..n)
        .map(|i| 2.5 - lower[i] * 0.0 + rng.random::<f64>())
        .collect();
    let rhs: Vec<f64> = (0..n).map(|_| rng.random::<f64>()).collect();
    let mut x = vec![0.0; n];
    cyclic_tridiagonal(&lower, &diag, &upper, &rhs, &mut x);
    for i in 0..n {
        let r = lower[i] * x[(i + n - 1) % n] + diag[i] * x[i] + upper[i] * x[(i + 1) % n];
        assert!((r - rhs[i]).abs() < 1e-13);
    }
}

/// The rate of change ‖(m' − m)/Δt‖∞ of the explicit scheme at the sampled explicit ergodic pair,
/// for N = 64, 128, 256, must fall at least at `order` (log2 of successive ratios).
fn assert_stationary_at_order(drift: Drift, order: f64) {
    let rates: Vec<f64> = [64usize, 128, 256]
        .iter()
        .map(|&n| {
            let model = SwarmParams {
                n_p: n,
                dt: 1e-6,
                scheme: FpScheme::Explicit,
                drift,
                ..SwarmParams::default()
            }
            .build()
            .unwrap();
            let m = model.ergodic_histogram();
            let a: Vec<f64> = model.points().iter().map(|&x| ergodic_control(x)).collect();
            let mut out = vec![0.0; n];
            model.step(&m, &a, &mut out);
            mfrl::metrics::sup_distance(&out, &m) / 1e-6
        })
        .collect();
    for w in rates.windows(2) {
        assert!((w[0] / w[1]).log2() >= order, "{drift:?}: rates {rates:?}");
    }
}

/// The explicit ergodic pair is stationary for the scheme up to O(h) (upwind drift): the rate of
/// change ‖(m' − m)/Δt‖∞ at the sampled pair halves (order ≥ 0.8) as N doubles.
#[test]
fn explicit_pair_is_stationary_up_to_order_h() {
    assert_stationary_at_order(Drift::Upwind, 0.8);
}

/// The implicit flow converges as Δt shrinks (first order): successive differences at T = 0.2
/// from a Gaussian shrink by a factor ≥ 1.6 when Δt halves.
#[test]
fn flow_converges_in_dt() {
    let flow = |dt: f64| {
        let model = SwarmParams {
            dt,
            ..SwarmParams::default()
        }
        .build()
        .unwrap();
        let mut m = model.gaussian(0.3, 0.08).unwrap();
        let a: Vec<f64> = model.points().iter().map(|&x| ergodic_control(x)).collect();
        let mut out = vec![0.0; 64];
        for _ in 0..(0.2 / dt).round() as usize {
            model.step(&m, &a, &mut out);
            std::mem::swap(&mut m, &mut out);
        }
        m
    };
    let f: Vec<Vec<f64>> = [0.01, 0.005, 0.0025].iter().map(|&d| flow(d)).collect();
    let d = |a: &[f64], b: &[f64]| {
        assert_eq!(a.len(), b.len());
        mfrl::metrics::sup_distance(a, b)
    };
    let (d1, d2) = (d(&f[0], &f[1]), d(&f[1], &f[2]));
    assert!(d1 / d2 >= 1.6, "{d1} {d2}");
}

/// Regression pin (not a theorem check): the centred scheme's errors at N = 64 against the explicit
/// solution, 4.486515e-3 in m, 4.985340e-3 in a and −1.107365e-2 in J, measured by both solvers
/// (they agree to 1e-10: tests/suite/ergodic.rs; proofs/swarm_ergodic.md S3, S5). They are the
/// discretisation's, so a change of the scheme moves them; the pin's relative tolerance 1e-6 is its
/// last digit (the rounding of the pinned values is up to 4.5e-7 relative, for J; measured
/// 2.5e-8, 6.2e-9 and 1.2e-7). (The first, second-order-row formulation gave 4.98578e-3 in a: its answer was off by
/// 4e-7 already at N = 64.)
#[test]
fn ergodic_at_64_pin() {
    let r = solve_ergodic(64, 1.0, ErgodicScheme::Centred).unwrap();
    assert!(r.accurate, "{}", r.status);
    let pin = |got: f64, want: f64, what: &str| {
        assert!(
            (got / want - 1.0).abs() < 1e-6,
            "{what}: {got} vs pin {want}"
        );
    };
    pin(r.max_err_m, 4.486515e-3, "max |m − μ|");
    pin(r.max_err_a, 4.985340e-3, "max |a − 2π cos|");
    pin(r.value - J_STAR, -1.107365e-2, "J_h − J*");
    assert!(r.duality_gap < 1e-8);
}

/// The dual variable of the mass row is the HJB constant J_h − 1 (envelope argument,
/// proofs/swarm_ergodic.md), to 3e-9: measured at most 2.2e-10 (upwind, N = 64; centred 2.2e-10 at
/// N = 128), the conic solver's stopping accuracy, with a factor 14 for another machine's.
#[test]
fn mass_dual_is_hjb_constant() {
    for scheme in [ErgodicScheme::Centred, ErgodicScheme::Upwind] {
        for n in [32usize, 64, 128] {
            let r = solve_ergodic(n, 1.0, scheme).unwrap();
            assert!(
                (r.hjb_constant - (r.value - 1.0)).abs() < 3e-9,
                "{scheme:?} {n}: {} vs {}",
                r.hjb_constant,
                r.value - 1.0
            );
        }
    }
}

#[test]
fn observed_orders() {
    for (scheme, min) in [(ErgodicScheme::Centred, 1.8), (ErgodicScheme::Upwind, 0.8)] {
        let e: Vec<(f64, f64)> = [64, 128, 256]
            .iter()
            .map(|&n| {
                let r = solve_ergodic(n, 1.0, scheme).unwrap();
                (r.max_err_m, r.max_err_a)
            })
            .collect();
        for w in e.windows(2) {
            assert!((w[0].0 / w[1].0).log2() >= min, "{scheme:?} m: {e:?}");
            assert!((w[0].1 / w[1].1).log2() >= min, "{scheme:?} a: {e:?}");
        }
    }
}

/// With the centred drift the oracle is the solver's own discrete operator, so the solver's
/// (m_h, a_h) is stationary for it and (1−γ)/Δt·V_γ from m_h equals J_h up to the solver's
/// tolerance, for every discount: measured 8.1e-11 for ρ = 0.5, 0.9 and 0.99 (the conic solve's
/// accuracy, the rollout's truncation is below 1e-12); 1e-9 allows 12 times that.
#[test]
fn discounted_values_match_ergodic_with_centred_drift() {
    let p = SwarmParams {
        drift: Drift::Centred,
        ..SwarmParams::default()
    };
    let lines = discounted_vs_ergodic(&p, &[0.5, 0.9, 0.99]).unwrap();
    for l in &lines {
        assert!((l.scaled_value - l.ergodic_value).abs() < 1e-9, "{l:?}");
    }
    // From a Gaussian the transient's excess Σ_t (r_t − J_h) is finite (the flow converges
    // geometrically), so (1−γ)/Δt·V_γ − J_h = (1−γ)/Δt·Σ_t γ^t (r_t − J_h) is first order in
    // 1 − γ = 1 − ρ^Δt ≈ −Δt·ln ρ: the gap divided by −ln ρ tends to a constant (measured 10.7,
    // 10.9, 10.9 for ρ = 0.5, 0.9, 0.99).
    let scaled: Vec<f64> = lines
        .iter()
        .map(|l| (l.scaled_value_from_gaussian - l.ergodic_value) / -l.discount.ln())
        .collect();
    for w in scaled.windows(2) {
        assert!((w[0] / w[1] - 1.0).abs() < 0.05, "{scaled:?}");
    }
}

/// The centred-drift oracle keeps the explicit pair stationary to O(h²): order ≥ 1.8.
#[test]
fn explicit_pair_is_stationary_up_to_order_h2_with_centred_drift() {
    assert_stationary_at_order(Drift::Centred, 1.8);
}

#[test]
fn bad_input() {
    let e = SwarmParams {
        n_p: 2,
        ..SwarmParams::default()
    }
    .build()
    .unwrap_err()
    .to_string();
    assert!(e.contains("swarm.n_p") && e.contains("3 ≤ N_p ≤"), "{e}");
    // the particle kernel's 32-bit indices: refused before anything is allocated
    let too_many = mfrl::model::swarm::MAX_N_P + 1;
    let e = SwarmParams {
        n_p: too_many,
        ..SwarmParams::default()
    }
    .build()
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("swarm.n_p") && e.contains(&too_many.to_string()) && e.contains("2147483647"),
        "{e}"
    );
    assert!(SwarmParams {
        n_p: 1 << 20,
        ..SwarmParams::default()
    }
    .build()
    .is_ok_and(|s| s.n_p() == 1 << 20));
    assert!(solve_ergodic(2, 1.0, ErgodicScheme::Centred)
        .unwrap_err()
        .to_string()
        .contains("3 ≤ N"));
    for (dt, sigma) in [(0.0, 1.0), (-0.1, 1.0), (0.01, 0.0), (0.01, -1.0)] {
        assert!(SwarmParams {
            dt,
            sigma,
            ..SwarmParams::default()
        }
        .build()
        .is_err());
    }
    let e = SwarmParams {
        a_max: 100.0,
        ..SwarmParams::default()
    }
    .build()
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("swarm.a_max") && e.contains("64"),
        "centred drift bound: {e}"
    );
    let e = SwarmParams {
        scheme: FpScheme::Explicit,
        dt: 0.01,
        ..SwarmParams::default()
    }
    .build()
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("swarm.dt") && e.contains("1.86"),
        "names the largest Δt: {e}"
    );
    let model = SwarmParams::default().build().unwrap();
    let mut m = model.ergodic_histogram();
    m[3] = -0.1;
    assert!(model
        .check_density("init", &m)
        .unwrap_err()
        .to_string()
        .contains("entry 3"));
    m[3] = f64::NAN;
    assert!(model.check_density("init", &m).is_err());
    let m2: Vec<f64> = vec![2.0; 64];
    assert!(model
        .check_density("init", &m2)
        .unwrap_err()
        .to_string()
        .contains("mass"));
}
