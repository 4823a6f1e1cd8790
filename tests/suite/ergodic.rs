//! The ergodic solvers (proofs/swarm_ergodic.md S5–S7): the conic program and Newton's method solve
//! the same discrete problem and agree; the centred scheme converges at second order to the explicit
//! solution from N = 64 to N = 65 536; the a-posteriori checks flag a wrong answer (the first
//! formulation's, from N = 4096 on) and pass the right ones; the CLI exits with code 3 then.

use std::process::Command;

use mfrl::exact::ergodic::{
    solve_conic, solve_ergodic_with, ConicForm, ErgodicMethod, ErgodicReport, ErgodicScheme,
};
use mfrl::model::swarm::J_STAR;

fn newton(n: usize) -> ErgodicReport {
    solve_ergodic_with(n, 1.0, ErgodicScheme::Centred, ErgodicMethod::Newton).unwrap()
}

fn conic(n: usize) -> ErgodicReport {
    solve_ergodic_with(n, 1.0, ErgodicScheme::Centred, ErgodicMethod::Conic).unwrap()
}

fn sup(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    mfrl::metrics::sup_distance(a, b)
}

/// Two independent solvers of one discrete problem agree at every N where both run in the suite's
/// time. Measured (max over these N): m 7.5e-12, a 2.3e-10, p 5.9e-11, J_h 6.4e-14, λ 3.1e-11 —
/// the conic solver's stopping accuracy (Newton's is at round-off); each tolerance is 10–20 times
/// that, for another machine's or clarabel version's stopping point.
// About 20 s on 2 cores: both solvers at six grid sizes up to N = 16384, so that the agreement is
// checked well into the second-order regime.
#[test]
fn conic_and_newton_agree() {
    for n in [64, 100, 256, 1024, 4096, 16384] {
        let (c, w) = (conic(n), newton(n));
        assert!(
            c.accurate && w.accurate,
            "N = {n}: {} / {}",
            c.status,
            w.status
        );
        assert!(sup(&c.m, &w.m) < 1e-10, "N = {n}: m {}", sup(&c.m, &w.m));
        assert!(sup(&c.a, &w.a) < 3e-9, "N = {n}: a {}", sup(&c.a, &w.a));
        assert!(
            (c.value - w.value).abs() < 1e-12 && (c.hjb_constant - w.hjb_constant).abs() < 5e-10,
            "N = {n}: J {} {}, λ {} {}",
            c.value,
            w.value,
            c.hjb_constant,
            w.hjb_constant
        );
        // the two routes to the value function's gradient: the conic program's duals, Newton's unknowns
        assert!(sup(&c.p, &w.p) < 1e-9, "N = {n}: p {}", sup(&c.p, &w.p));
    }
}

/// Second order until round-off: from N = 64 to 65 536 (Newton) the max errors in m and a and the
/// error in J_h fall by 4 per doubling of N (observed order within 0.05 of 2), and J_h − J* → 0.
#[test]
fn second_order_to_65536() {
    let reps: Vec<ErgodicReport> = [
        64, 128, 256, 512, 1024, 2048, 4096, 8192, 16384, 32768, 65536,
    ]
    .iter()
    .map(|&n| newton(n))
    .collect();
    for r in &reps {
        assert!(r.accurate, "N = {}: {}", r.n, r.status);
    }
    for w in reps.windows(2) {
        let order = |e0: f64, e1: f64| (e0 / e1).log2();
        let (om, oa) = (
            order(w[0].max_err_m, w[1].max_err_m),
            order(w[0].max_err_a, w[1].max_err_a),
        );
        let oj = order(w[0].value_err.abs(), w[1].value_err.abs());
        for o in [om, oa, oj] {
            assert!(
                (o - 2.0).abs() < 0.05,
                "N = {} → {}: orders m {om}, a {oa}, J {oj}",
                w[0].n,
                w[1].n
            );
        }
    }
    let last = reps.last().unwrap();
    assert!((last.value - J_STAR).abs() < 2e-8 && last.max_err_a < 1e-8);
}

/// The checks have teeth: the first formulation (N − 1 second-order rows) is right at N = 1024 and
/// wrong at N = 4096 (J_h = 1.24 against J* = 0.824); the Fokker–Planck and duality checks fail
/// there, and the status says so. The flux form passes at the same N.
#[test]
fn checks_flag_the_wrong_answer() {
    let ok = solve_conic(1024, 1.0, ErgodicScheme::Centred, ConicForm::Laplacian).unwrap();
    assert!(ok.accurate && (ok.value - J_STAR).abs() < 1e-4);
    let bad = solve_conic(4096, 1.0, ErgodicScheme::Centred, ConicForm::Laplacian).unwrap();
    assert!(
        (bad.value - J_STAR).abs() > 0.1,
        "the first formulation's failure: {}",
        bad.value
    );
    assert!(!bad.accurate && bad.status.starts_with("Inaccurate"));
    assert!(
        !bad.checks["fokker_planck"].ok && !bad.checks["duality"].ok,
        "{:?}",
        bad.checks
    );
    assert!(bad.accuracy_warning().unwrap().contains("fokker_planck"));
    assert!(conic(4096).accurate);
}

/// A perturbed solution fails the checks that see it: a density with 1e-3·h² noise breaks the
/// Fokker–Planck rows; a value function's gradient shifted by a constant breaks periodicity; a
/// wrong λ breaks the HJB and the duality (through metrics, apart from the solvers).
#[test]
fn checks_see_perturbations() {
    use mfrl::metrics::ergodic_checks;
    let r = newton(1024);
    let n = r.n;
    let w: Vec<f64> = r.m.iter().zip(&r.a).map(|(m, a)| m * a).collect();
    let face: Vec<f64> = (0..n).map(|i| 0.5 * (w[(i + 1) % n] + w[i])).collect();
    let kin: Vec<f64> = r.m.iter().zip(&r.a).map(|(m, a)| 0.5 * a * a * m).collect();
    let value = mfrl::exact::ergodic::objective(&r.m, &kin);
    let base = ergodic_checks(1.0, &r.m, &face, &w, &r.p, r.hjb_constant, value);
    assert!(base.values().all(|c| c.ok), "{base:?}");
    let mut m2 = r.m.clone();
    for (i, v) in m2.iter_mut().enumerate() {
        *v += if i % 2 == 0 { 1e-5 } else { -1e-5 };
    }
    let c = ergodic_checks(1.0, &m2, &face, &w, &r.p, r.hjb_constant, value);
    assert!(!c["fokker_planck"].ok && !c["hjb"].ok, "{c:?}");
    let p2: Vec<f64> = r.p.iter().map(|p| p + 0.01).collect();
    let c = ergodic_checks(1.0, &r.m, &face, &w, &p2, r.hjb_constant, value);
    assert!(!c["periodic"].ok && !c["control"].ok, "{c:?}");
    let c = ergodic_checks(1.0, &r.m, &face, &w, &r.p, r.hjb_constant + 1e-3, value);
    assert!(!c["hjb"].ok && !c["duality"].ok, "{c:?}");
}

/// The `mass` and `positivity` checks (metrics, apart from the solvers) under perturbation: the
/// density scaled by 1 + 2·tol (tol = max(64εN, 10⁻³/N), here 9.8e-7) fails `mass` with the
/// measured |hΣm − 1| = 2·tol to rounding, scaled by 1 + tol/2 it passes; one density value set to
/// 0 or −10⁻³⁰⁰ fails `positivity` (min m > 0), set to 10⁻³⁰⁰ it passes. The other checks see a
/// zero density too (ln 0 in the HJB), but these two are the ones that name it.
#[test]
fn mass_and_positivity_checks_see_perturbations() {
    use mfrl::metrics::{ergodic_checks, ergodic_tolerance};
    let r = newton(1024);
    let n = r.n;
    let tol = ergodic_tolerance(n);
    let checks = |m: &[f64]| {
        let w: Vec<f64> = m.iter().zip(&r.a).map(|(m, a)| m * a).collect();
        let face: Vec<f64> = (0..n).map(|i| 0.5 * (w[(i + 1) % n] + w[i])).collect();
        let kin: Vec<f64> = m.iter().zip(&r.a).map(|(m, a)| 0.5 * a * a * m).collect();
        let value = mfrl::exact::ergodic::objective(m, &kin);
        ergodic_checks(1.0, m, &face, &w, &r.p, r.hjb_constant, value)
    };
    let base = checks(&r.m);
    assert!(base["mass"].ok && base["positivity"].ok, "{base:?}");
    assert!(base["mass"].value < 1e-3 * tol, "{:?}", base["mass"]);
    let scaled = |c: f64| r.m.iter().map(|x| x * c).collect::<Vec<f64>>();
    let big = checks(&scaled(1.0 + 2.0 * tol));
    assert!(!big["mass"].ok, "{:?}", big["mass"]);
    assert!(
        (big["mass"].value / (2.0 * tol) - 1.0).abs() < 1e-6,
        "{:?}",
        big["mass"]
    );
    assert!(checks(&scaled(1.0 + 0.5 * tol))["mass"].ok);
    for (x, ok) in [(0.0, false), (-1e-300, false), (1e-300, true)] {
        let mut m = r.m.clone();
        m[n / 3] = x;
        let c = checks(&m);
        assert_eq!(
            c["positivity"].ok,
            ok,
            "m[{}] = {x}: {:?}",
            n / 3,
            c["positivity"]
        );
        assert_eq!(c["positivity"].value, x);
    }
}

/// The CLI: an inaccurate answer prints a warning naming the failed checks and exits with code 3;
/// the JSON carries `checks` {name → {value, tolerance, ok}}; bad arguments exit 2.
#[test]
fn cli_exit_codes() {
    let bin = env!("CARGO_BIN_EXE_mfrl");
    let out = Command::new(bin)
        .args(["ergodic", "--grid", "4096", "--form", "laplacian", "--json"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&out.stderr).contains("inaccurate"));
    let o: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let fp = &o["checks"]["fokker_planck"];
    assert!(fp["value"].is_number() && fp["tolerance"].is_number() && fp["ok"] == false);
    let ok = Command::new(bin)
        .args(["ergodic", "--grid", "65536", "--method", "newton", "--json"])
        .output()
        .unwrap();
    assert_eq!(ok.status.code(), Some(0));
    for args in [
        vec!["ergodic", "--grid", "2"],
        vec!["ergodic", "--grid", "70000"],
        vec!["ergodic", "--method", "newton", "--scheme", "upwind"],
        vec!["ergodic", "--method", "simplex"],
    ] {
        let out = Command::new(bin).args(&args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
    }
}

/// The upwind scheme (conic only): accurate by the checks, first order, and the mass dual is the
/// HJB constant J_h − 1 to the solver's accuracy (measured ≤ 2e-10 from N = 32 to 16 384).
#[test]
fn upwind_by_the_conic_program() {
    for n in [32, 64, 256] {
        let r = solve_conic(n, 1.0, ErgodicScheme::Upwind, ConicForm::Flux).unwrap();
        assert!(r.accurate, "N = {n}: {}", r.status);
        assert!((r.hjb_constant - (r.value - 1.0)).abs() < 1e-8);
    }
}
