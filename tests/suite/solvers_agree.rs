//! VI = PI = LP on the projected cyber problem (paper eq. (10)): three methods, with and without
//! common noise, for n = 5, 10, 20 (and VI = PI at n = 30), agreeing within tolerances derived from their own
//! certificates (not chosen): for any V, ‖V − V̌‖∞ ≤ ‖T̂V − V‖∞/(1−γ) (T̂ a γ-contraction), and VI
//! reports a certified bound on its distance to V̌. The residuals come from `metrics`, which
//! rebuilds the transitions from the model; `tests/suite/projected_tables.rs` checks the tables
//! themselves against an independent construction.

use mfrl::exact::{lp, pi, vi, ProjectedMdp, Status};
use mfrl::metrics::{projected_bellman_residual, sup_distance};
use mfrl::model::cyber::{CommonNoise, CyberParams};
use mfrl::model::MeanFieldModel;
use mfrl::simplex::SimplexGrid;

fn check(noise: bool, n: usize) {
    let mut p = CyberParams::default();
    if noise {
        p.common_noise = Some(CommonNoise {
            v_h: vec![0.3, 0.9],
            prob: vec![0.5, 0.5],
        });
    }
    let m = p.build().unwrap();
    let grid = SimplexGrid::new(n, 4).unwrap();
    let mdp = ProjectedMdp::build(&m, grid.clone()).unwrap();
    let v = vi::value_iteration(&mdp, 1e-12, 1_000_000);
    let q = pi::policy_iteration(&mdp, 1000);
    assert_eq!(v.status, Status::Converged);
    assert_eq!(q.status, Status::Converged);
    let tag = format!("noise={noise} n={n}");
    let g = m.gamma();
    let res = |s: &mfrl::exact::Solution| projected_bellman_residual(&m, &grid, &s.values);
    let (rv, rq) = (res(&v), res(&q));
    // PI's values solve the linear system of a stable policy exactly up to the LU's rounding
    // (measured ≤ 2.2e-16 at every n here; 1e-14 is 50 ulps of the values' scale)
    assert!(rq < 1e-14, "{tag}: PI residual {rq}");
    // VI: |T̂V − V| ≤ |T̂V − T̂V̌| + |V̌ − V| ≤ (1 + γ)·(its certified bound)
    let vb = v.error_bound.unwrap();
    assert!(
        vb <= 1e-12 && rv <= (1.0 + g) * vb,
        "{tag}: VI residual {rv}, bound {vb}"
    );
    // each distance within the sum of the two solutions' certified distances to V̌
    let d_pi = rq / (1.0 - g);
    let close = |a: &[f64], b: &[f64], tol: f64, what: &str| {
        let d = sup_distance(a, b);
        assert!(d <= tol, "{tag}: {what} {d} > {tol}");
    };
    close(&v.values, &q.values, vb + d_pi + 1e-15, "VI vs PI");
    if n > 20 {
        // the LP (clarabel's interior point) at n = 30 takes 24 s with the noise and 8 s without
        // on 2 cores, against 0.8 s at n = 20: it is checked up to n = 20, VI and PI beyond
        return;
    }
    let l = lp::linear_program(&mdp, 1e-10);
    assert!(
        matches!(l.status, Status::Converged | Status::ReducedAccuracy),
        "clarabel: {:?}",
        l.lp
    );
    let rl = res(&l);
    let d_lp = rl / (1.0 - g);
    close(&v.values, &l.values, vb + d_lp + 1e-15, "VI vs LP");
    close(&q.values, &l.values, d_pi + d_lp + 1e-15, "PI vs LP");
    // and the LP is accurate to the tolerance clarabel was given (1e-10 on the gap and the
    // feasibility): a wrong constraint matrix gives residuals of the rewards' scale. Measured
    // ≤ 1.8e-13 on one machine and 1.2e-12 on another (the interior point's rounding depends on
    // the CPU's vector paths), so the assertion is the solver's promise, not one machine's figure.
    assert!(rl < 1e-10, "{tag}: LP residual {rl}");
}

#[test]
fn agree_without_noise() {
    for n in [5, 10, 20, 30] {
        check(false, n);
    }
}

#[test]
fn agree_with_common_noise() {
    for n in [5, 10, 20, 30] {
        check(true, n);
    }
}

/// VI's certified stop is honest: stopped early at tol = 1e-3, its true error against PI's exact
/// solution is below the bound it reports (and not zero).
#[test]
fn value_iteration_bound_is_honest() {
    let m = CyberParams::default().build().unwrap();
    let mdp = ProjectedMdp::build(&m, SimplexGrid::new(10, 4).unwrap()).unwrap();
    let exact = pi::policy_iteration(&mdp, 1000).values;
    for tol in [1e-1, 1e-3, 1e-6] {
        let v = vi::value_iteration(&mdp, tol, 1_000_000);
        let err = sup_distance(&v.values, &exact);
        let bound = v.error_bound.unwrap();
        assert!(bound <= tol);
        assert!(
            err <= bound + 1e-13,
            "tol {tol}: error {err} > bound {bound}"
        );
        assert!(err > 0.0);
    }
}

/// A hand-solved instance: on Š_1 (the four vertices) the projection keeps every vertex where it
/// is for Δt = 0.2 (a step moves at most 0.26 of the mass, less than half the distance to another
/// vertex), so V̌(vertex) = f̃(vertex)/(1−γ): 0 at US, −Δt k_I/(1−γ) at UI, −Δt k_D/(1−γ) at DS and
/// −Δt (k_D + k_I)/(1−γ) at DI.
#[test]
fn vertices_on_the_coarsest_grid() {
    let m = CyberParams::default().build().unwrap();
    let g = SimplexGrid::new(1, 4).unwrap();
    let mdp = ProjectedMdp::build(&m, g.clone()).unwrap();
    let v = pi::policy_iteration(&mdp, 100).values;
    let gamma = 0.5f64.powf(0.2);
    let want = |x: [f64; 4], c: f64| (g.project_rank(&x), -0.2 * c / (1.0 - gamma));
    for (r, val) in [
        want([0.0, 0.0, 0.0, 1.0], 0.0),
        want([0.0, 0.0, 1.0, 0.0], 0.5),
        want([0.0, 1.0, 0.0, 0.0], 0.3),
        want([1.0, 0.0, 0.0, 0.0], 0.8),
    ] {
        assert!((v[r] - val).abs() < 1e-12, "vertex {r}: {} vs {val}", v[r]);
    }
}

/// An empty solver list is bad input, not a panic.
#[test]
fn no_solver_is_an_error() {
    let m = CyberParams::default().build().unwrap();
    let e = mfrl::exact::solve::solve(&m, 3, &[], &[])
        .unwrap_err()
        .to_string();
    assert!(e.contains("solver") && e.contains("at least one"), "{e}");
}
