//! The metrics' arithmetic on inputs small enough to compute by hand (src/metrics.rs): each
//! ergodic check's value against its documented formula worked out below, the tolerance's two
//! regimes, and the sup's edge cases. The solver tests (ergodic, swarm) only ask whether a check
//! passes; these pin what each one measures, so that a wrong sign or index in a formula fails here.

use mfrl::metrics::{ergodic_checks, ergodic_tolerance, sup_distance, sup_of};
use std::f64::consts::PI;

fn close(got: f64, want: f64, what: &str) {
    // the hand values are sums of a few terms of order 10: a few ulps of rounding
    assert!(
        (got - want).abs() <= 1e-14 * want.abs().max(1.0),
        "{what}: {got} against {want}"
    );
}

/// n = 4 (h = 1/4), σ = 1 (d = σ²/2 = 1/2, d/h = 2), and
///   m = [1, 2, 1, 1], face flux [1, 0, −1, 2], w = [2, 2, 1/2, 1], p = [2, 0, −1, 3], λ = 1, J = 3.
/// * mass: |hΣm − 1| = |5/4 − 1| = 1/4; positivity: min m = 1.
/// * Fokker–Planck: F_i = 2(m_{i+1} − m_i) − flux_i = [2−1, −2−0, 0+1, 0−2] = [1, −2, 1, −2], mean
///   −1/2, so sup |F − mean| = 3/2; the scale max(2|Δm_i| + |flux_i|) = max(3, 2, 1, 2) = 3: 1/2.
/// * duality: |J − 1 − λ|/(|J| + 1) = 1/4.
/// * the face gradients' averages a_i = (p_i + p_{i−1})/2 = [5/2, 1, −1/2, 1]; the control w/m =
///   [2, 1, 1/2, 1] differs by [1/2, 0, 1, 0]: control = 1/(5/2) = 2/5.
/// * periodic: |hΣp|/max|p| = (4/4)/3 = 1/3.
/// * HJB: the terms [a²/2, 2(p_i − p_{i−1}), φ(i/4), −ln m_i, −1, −λ] with φ(0) = φ(1/2) = −2π²,
///   φ(1/4) = 2π² + 2, φ(3/4) = −2π² − 2 (φ(x) = −2π²[−sin 2πx + cos² 2πx] + 2 sin 2πx) sum to
///   −7/8 − 2π², −7/2 + 2π² − ln 2, −31/8 − 2π², 9/2 − 2π²: the largest modulus is 31/8 + 2π²
///   (i = 2); the sums of moduli are 57/8 + 2π², 17/2 + 2π² + ln 2, 33/8 + 2π², 25/2 + 2π², the
///   largest 25/2 + 2π² (i = 3).
#[test]
fn ergodic_checks_measure_their_formulas() {
    let m = [1.0, 2.0, 1.0, 1.0];
    let flux = [1.0, 0.0, -1.0, 2.0];
    let w = [2.0, 2.0, 0.5, 1.0];
    let p = [2.0, 0.0, -1.0, 3.0];
    let c = ergodic_checks(1.0, &m, &flux, &w, &p, 1.0, 3.0);
    let keys: Vec<&str> = c.keys().map(|k| k.as_str()).collect();
    assert_eq!(
        keys,
        [
            "control",
            "duality",
            "fokker_planck",
            "hjb",
            "mass",
            "periodic",
            "positivity"
        ]
    );
    close(c["mass"].value, 0.25, "mass");
    close(c["positivity"].value, 1.0, "positivity");
    close(c["fokker_planck"].value, 0.5, "fokker_planck");
    close(c["duality"].value, 0.25, "duality");
    close(c["control"].value, 0.4, "control");
    close(c["periodic"].value, 1.0 / 3.0, "periodic");
    let two_pi2 = 2.0 * PI * PI;
    close(
        c["hjb"].value,
        (31.0 / 8.0 + two_pi2) / (25.0 / 2.0 + two_pi2),
        "hjb",
    );
    let tol = ergodic_tolerance(4);
    for (k, check) in &c {
        if k == "positivity" {
            assert_eq!(check.tolerance, 0.0);
            assert!(check.ok, "min m = 1 > 0");
        } else {
            assert_eq!(check.tolerance, tol, "{k}");
            assert!(!check.ok, "{k}: {check:?} is far above {tol}");
        }
    }
}

/// The diffusion coefficient is σ²/2: at σ = 2 the same inputs give F = (σ²/2)Δm/h − flux =
/// (7, −8, 1, −2), mean −½, so the Fokker–Planck residual is 7.5 over the scale 9, where σ = 1
/// gives ½ (a coefficient of ½, σ/σ or 1/σ², would not see σ).
#[test]
fn ergodic_checks_scale_the_diffusion_by_sigma_squared() {
    let m = [1.0, 2.0, 1.0, 1.0];
    let flux = [1.0, 0.0, -1.0, 2.0];
    let w = [2.0, 2.0, 0.5, 1.0];
    let p = [2.0, 0.0, -1.0, 3.0];
    let c = ergodic_checks(2.0, &m, &flux, &w, &p, 1.0, 3.0);
    close(
        c["fokker_planck"].value,
        7.5 / 9.0,
        "fokker_planck at σ = 2",
    );
    let c = ergodic_checks(0.5, &m, &flux, &w, &p, 1.0, 3.0);
    // σ²/2 = 1/8: F = (−1/2, −1/2, 1, −2), mean −1/2; scale max(1/2 + 1, 1/2, 1, 2) = 2
    close(
        c["fokker_planck"].value,
        1.5 / 2.0,
        "fokker_planck at σ = ½",
    );
}

/// A case where the checks hold exactly (the uniform density, zero flux, J = 1 + λ), and the same
/// with one density value 0. Without gradients, the checks that need them (hjb, control,
/// periodic) are absent, not 0.
#[test]
fn ergodic_checks_hold_at_exact_inputs_and_omit_what_they_cannot_compute() {
    let m = [1.0; 4];
    let zero = [0.0; 4];
    let c = ergodic_checks(1.0, &m, &zero, &zero, &[], 1.0, 2.0);
    let keys: Vec<&str> = c.keys().map(|k| k.as_str()).collect();
    assert_eq!(keys, ["duality", "fokker_planck", "mass", "positivity"]);
    // J = 2 = 1 + λ: duality exact; hΣm = 1: mass exact
    assert_eq!(c["duality"].value, 0.0);
    assert_eq!(c["mass"].value, 0.0);
    assert!(
        c["duality"].ok && c["mass"].ok && c["positivity"].ok,
        "{c:?}"
    );
    // a zero density: positivity fails (min m > 0 is strict), mass sees the lost quarter
    let c = ergodic_checks(1.0, &[1.0, 0.0, 1.0, 1.0], &zero, &zero, &[], 1.0, 2.0);
    assert_eq!(c["positivity"].value, 0.0);
    assert!(!c["positivity"].ok);
    close(c["mass"].value, 0.25, "mass");
}

/// The tolerance max(64·ε·N, 10⁻³/N): the second term below N ≈ 2.65·10⁵, the first above.
#[test]
fn ergodic_tolerance_has_both_regimes() {
    assert_eq!(ergodic_tolerance(4), 1e-3 / 4.0);
    assert_eq!(ergodic_tolerance(1000), 1e-3 / 1000.0);
    let big = 1usize << 20;
    assert_eq!(ergodic_tolerance(big), 64.0 * f64::EPSILON * big as f64);
}

/// The sup of non-negative numbers: 0 for none, NaN if any is NaN (wherever it is), the largest
/// otherwise; the sup distance is the largest |a_i − b_i|.
#[test]
fn sups_of_edge_cases() {
    assert_eq!(sup_of(std::iter::empty()), 0.0);
    assert_eq!(sup_of([0.5, 2.0, 1.0]), 2.0);
    assert!(sup_of([f64::NAN, 1.0]).is_nan());
    assert!(sup_of([1.0, f64::NAN]).is_nan());
    assert_eq!(sup_distance(&[1.0, -2.0, 3.0], &[1.5, 1.0, 3.0]), 3.0);
    assert!(sup_distance(&[1.0, f64::NAN], &[1.0, 0.0]).is_nan());
}

/// `true_bellman_residual` is the largest |TV − V| over the points and the first point attaining
/// it, computed here point by point with the model's own backup (model_greedy); a NaN value at a
/// point makes the result NaN at the first such point; among equal residuals the first point is
/// returned.
#[test]
fn true_bellman_residual_is_the_pointwise_max() {
    use mfrl::bellman::model_greedy;
    use mfrl::metrics::true_bellman_residual;
    let m = mfrl::model::cyber::CyberParams::default().build().unwrap();
    let points: Vec<Vec<f64>> = vec![
        vec![0.25, 0.25, 0.25, 0.25],
        vec![1.0, 0.0, 0.0, 0.0],
        vec![0.1, 0.2, 0.3, 0.4],
        vec![0.0, 0.0, 0.0, 1.0],
    ];
    let v = |mu: &[f64]| 0.3 * mu[0] - 0.2 * mu[3];
    let per: Vec<f64> = points
        .iter()
        .map(|mu| (model_greedy(&m, mu, v).1 - v(mu)).abs())
        .collect();
    let (k, want) = per
        .iter()
        .enumerate()
        .fold((0, 0.0), |b, (i, &r)| if r > b.1 { (i, r) } else { b });
    assert!(want > 0.1, "{per:?}");
    let (got, at) = true_bellman_residual(&m, v, &points);
    assert_eq!((got.to_bits(), at), (want.to_bits(), k));
    // the maximiser repeated last: ties keep the first point
    let mut twice = points.clone();
    twice.push(points[k].clone());
    assert_eq!(true_bellman_residual(&m, v, &twice).1, k);
    // NaN at the second and fourth points: NaN, at the second
    let bad = |mu: &[f64]| if mu[1] == 0.0 { f64::NAN } else { v(mu) };
    let (nan, at) = true_bellman_residual(&m, bad, &points);
    assert!(nan.is_nan());
    assert_eq!(at, 1);
}
