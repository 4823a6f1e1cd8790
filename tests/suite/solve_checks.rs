//! `mfrl solve`'s own judgement (src/exact/solve.rs): value iteration skipped where its certified
//! stop needs too many sweeps, the a-posteriori checks of [`solver_checks`] on perturbed and
//! disagreeing solutions, and exit 3 where no solver can certify its answer.

use std::collections::BTreeMap;
use std::process::Command;

use mfrl::exact::solve::{
    run_solver, solve, solver_checks, vi_sweeps_needed, SolverEntry, VI_MAX_ITER, VI_TOL,
};
use mfrl::exact::{ProjectedMdp, SolverName, Status};
use mfrl::metrics::projected_bellman_residual;
use mfrl::model::cyber::CyberParams;
use mfrl::model::MeanFieldModel;
use mfrl::simplex::SimplexGrid;

fn cyber(gamma: f64) -> mfrl::model::cyber::Cyber {
    CyberParams {
        gamma: Some(gamma),
        ..CyberParams::default()
    }
    .build()
    .unwrap()
}

/// The entry of one solver's run, its residual computed by metrics from `values`.
fn entry(
    m: &mfrl::model::cyber::Cyber,
    grid: &SimplexGrid,
    mdp: &ProjectedMdp,
    s: SolverName,
) -> SolverEntry {
    let sol = run_solver(mdp, s);
    SolverEntry {
        iterations: sol.iterations,
        residual: projected_bellman_residual(m, grid, &sol.values),
        seconds: 0.0,
        report: sol,
    }
}

/// Value iteration's sweep estimate is an upper bound on the sweeps it takes (at γ = 0.9 and 0.99
/// on Š_4, within 20% of them), and where it exceeds 10⁶ (γ = 0.99999) value iteration is skipped
/// with the reason, reported beside the solvers that ran (no bellman_vi check, no disagreement
/// with one solver left), and refused by name when it is the only solver asked for.
#[test]
fn value_iteration_is_skipped_where_its_stop_needs_too_many_sweeps() {
    let grid = SimplexGrid::new(4, 4).unwrap();
    for g in [0.9, 0.99] {
        let m = cyber(g);
        let mdp = ProjectedMdp::build(&m, grid.clone()).unwrap();
        let need = vi_sweeps_needed(&mdp, VI_TOL);
        let sol = run_solver(&mdp, SolverName::Vi);
        assert_eq!(sol.status, Status::Converged);
        let took = sol.iterations as f64;
        assert!(
            took <= need && took >= 0.8 * need,
            "γ = {g}: {took} sweeps, estimate {need}"
        );
    }
    let m = cyber(0.99999);
    let mdp = ProjectedMdp::build(&m, grid.clone()).unwrap();
    assert!(vi_sweeps_needed(&mdp, VI_TOL) > VI_MAX_ITER as f64);
    let sol = run_solver(&mdp, SolverName::Vi);
    assert_eq!((sol.status, sol.iterations), (Status::Skipped, 0));
    assert!(sol.values.iter().all(|v| v.is_nan()));
    assert!(
        sol.message.as_deref().unwrap().contains("sweeps"),
        "{:?}",
        sol.message
    );
    let inits = vec![vec![0.25; 4]];
    let r = solve(&m, 4, &[SolverName::Vi, SolverName::Pi], &inits).unwrap();
    assert_eq!(r.solvers[&SolverName::Vi].report.status, Status::Skipped);
    assert!(
        r.accurate && r.points[0].value.is_finite(),
        "{:?}",
        r.checks
    );
    let names: Vec<&str> = r.checks.keys().map(|k| k.as_str()).collect();
    assert_eq!(names, vec!["bellman_pi"]);
    let e = solve(&m, 4, &[SolverName::Vi], &inits)
        .unwrap_err()
        .to_string();
    assert!(e.contains("solver") && e.contains("sweeps"), "{e}");
}

/// The checks of solve on wrong solutions: (a) the LP's values moved by 10⁻⁶ at one point, with
/// the residual recomputed, fail bellman_lp (10⁻⁶·(1−γ) ≫ its tolerance (1−γ)·10⁻⁹·‖V‖∞) while
/// the disagreement stays within its certified tolerance, which that residual raises past 10⁻⁶;
/// (b) the same values reported with the unperturbed residual (a residual not of the values
/// reported) disagree with policy iteration beyond the certified tolerance: max_disagreement
/// fails; (c) a solver whose values are NaN makes the disagreement NaN and fails it, whatever the
/// order of the pairs.
#[test]
fn a_solver_that_disagrees_is_flagged() {
    let m = cyber(0.5f64.powf(0.2));
    let grid = SimplexGrid::new(4, 4).unwrap();
    let mdp = ProjectedMdp::build(&m, grid.clone()).unwrap();
    let g = m.gamma();
    let mut out: BTreeMap<SolverName, SolverEntry> = SolverName::ALL
        .iter()
        .map(|&s| (s, entry(&m, &grid, &mdp, s)))
        .collect();
    let (dis, checks) = solver_checks(g, &out);
    assert!(checks.values().all(|c| c.ok) && dis < 1e-9, "{checks:?}");
    let honest_residual = out[&SolverName::Lp].residual;
    let lp = out.get_mut(&SolverName::Lp).unwrap();
    lp.report.values[7] += 1e-6;
    lp.residual = projected_bellman_residual(&m, &grid, &lp.report.values);
    let (dis, checks) = solver_checks(g, &out);
    assert!(
        !checks["bellman_lp"].ok && checks["bellman_pi"].ok,
        "{checks:?}"
    );
    assert!(checks["max_disagreement"].ok && dis > 0.9e-6, "{checks:?}");
    out.get_mut(&SolverName::Lp).unwrap().residual = honest_residual;
    let (_, checks) = solver_checks(g, &out);
    let c = checks["max_disagreement"];
    assert!(!c.ok && c.value > 0.9e-6 && c.tolerance < 1e-9, "{c:?}");
    let lp = out.get_mut(&SolverName::Lp).unwrap();
    lp.report.values[7] -= 1e-6;
    let vi = out.get_mut(&SolverName::Vi).unwrap();
    vi.report.values.iter_mut().for_each(|v| *v = f64::NAN);
    vi.residual = f64::NAN;
    let (dis, checks) = solver_checks(g, &out);
    assert!(dis.is_nan() && !checks["max_disagreement"].ok, "{checks:?}");
    assert!(!checks["bellman_vi"].ok);
}

/// `mfrl solve` exits 3 where no solver can certify its answer: at γ = 1 − 10⁻⁸ the tolerance
/// (1−γ)·10⁻⁹·‖V‖∞ is 10⁻¹⁷‖V‖∞, below the f64 rounding of a Bellman residual of values of size
/// ‖V‖∞ (about 10⁻¹⁶‖V‖∞), so the check fails honestly: the answer is printed, `accurate` is false,
/// the warning names bellman_pi. At γ = 0.999 the same run exits 0. A Δt so small that
/// γ = 0.5^Δt rounds to 1 is refused (exit 2, naming cyber.dt), not solved as γ = 1.
#[test]
fn solve_exits_3_when_its_answer_is_not_certified() {
    let bin = env!("CARGO_BIN_EXE_mfrl");
    let run = |g: &str| {
        Command::new(bin)
            .args([
                "solve", "--grid", "4", "--solver", "pi", "--json", "--gamma", g,
            ])
            .output()
            .unwrap()
    };
    let out = run("0.99999999");
    assert_eq!(
        out.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("inaccurate") && err.contains("bellman_pi"),
        "{err}"
    );
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(j["accurate"], false);
    let c = &j["checks"]["bellman_pi"];
    assert!(c["ok"] == false && c["value"].as_f64().unwrap() > c["tolerance"].as_f64().unwrap());
    assert!(j["points"][0]["value"].as_f64().unwrap().is_finite());
    let out = run("0.999");
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = Command::new(bin)
        .args(["solve", "--grid", "4", "--dt", "1e-300"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("cyber.dt"), "{err}");
}
