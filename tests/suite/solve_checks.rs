//! `mfrl solve`'s own judgement (src/exact/solve.rs): value iteration skipped where its certified
//! stop needs too many sweeps, the a-posteriori checks of [`solver_checks`] on perturbed and
//! disagreeing solutions, and exit 3 where no solver can certify its answer.

use std::collections::BTreeMap;
use std::process::Command;

use mfrl::exact::solve::{
    run_solver, solve, solver_checks, vi_sweeps_needed, SolverEntry, VI_MAX_ITER, VI_TOL,
};
use mfrl::exact::{lp, pi, vi, ProjectedMdp, SolverName, Status};
use mfrl::metrics::{projected_bellman_residual, sup_distance};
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
            took <= need.ceil() && took >= 0.8 * need,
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

/// The honest entries of VI, PI and the LP on cyber at Δt = 0.2 (γ = 0.5^0.2), Š_4.
fn all_three_on_cyber() -> (
    mfrl::model::cyber::Cyber,
    SimplexGrid,
    BTreeMap<SolverName, SolverEntry>,
) {
    let m = cyber(0.5f64.powf(0.2));
    let grid = SimplexGrid::new(4, 4).unwrap();
    let mdp = ProjectedMdp::build(&m, grid.clone()).unwrap();
    let out = SolverName::ALL
        .iter()
        .map(|&s| (s, entry(&m, &grid, &mdp, s)))
        .collect();
    (m, grid, out)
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
    let (m, grid, mut out) = all_three_on_cyber();
    let g = m.gamma();
    let (dis, checks) = solver_checks(g, &out);
    let dis = dis.unwrap();
    assert!(checks.values().all(|c| c.ok) && dis < 1e-9, "{checks:?}");
    let honest_residual = out[&SolverName::Lp].residual;
    let lp = out.get_mut(&SolverName::Lp).unwrap();
    lp.report.values[7] += 1e-6;
    lp.residual = projected_bellman_residual(&m, &grid, &lp.report.values);
    let (dis, checks) = solver_checks(g, &out);
    let dis = dis.unwrap();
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
    assert!(
        dis.unwrap().is_nan() && !checks["max_disagreement"].ok,
        "{checks:?}"
    );
    assert!(!checks["bellman_vi"].ok);
    // one solver (here with NaN values): no distance is computed, so none is reported, nor checked
    out.retain(|s, _| *s == SolverName::Vi);
    let (dis, checks) = solver_checks(g, &out);
    assert_eq!(dis, None);
    assert!(!checks.contains_key("max_disagreement") && !checks["bellman_vi"].ok);
}

/// Two solvers each certified within c = residual/(1 − γ) of V̌ may differ by up to 2c: the
/// disagreement's tolerance is the sum of the two largest certified distances (plus rounding at
/// 10⁻¹²·‖V‖∞), not their difference. The residuals are set by hand (solver_checks reads only
/// the entries), all three equal, so that the sum and the difference are far apart.
#[test]
fn two_solvers_may_differ_by_the_sum_of_their_certified_distances() {
    let (m, _, mut out) = all_three_on_cyber();
    let g = m.gamma();
    let rho = 1e-8;
    let c = rho / (1.0 - g);
    for e in out.values_mut() {
        e.residual = rho;
    }
    for (shift, ok) in [(1.5 * c, true), (2.5 * c, false)] {
        let mut o = out.clone();
        o.get_mut(&SolverName::Lp).unwrap().report.values[7] += shift;
        let (_, checks) = solver_checks(g, &o);
        let d = checks["max_disagreement"];
        assert_eq!(d.ok, ok, "shift {shift}: {d:?}");
        assert!((d.tolerance - 2.0 * c).abs() <= 1e-11, "{d:?}");
    }
}

/// The disagreement's rounding allowance is relative: 10⁻¹² of ‖V‖∞. Values of size 10⁶ (the
/// honest solution times 10⁶, residuals set to 0 by hand) that differ by 5·10⁻⁷, half the
/// allowance, pass; by 2·10⁻⁶ they do not.
#[test]
fn the_disagreements_rounding_allowance_is_relative_to_the_values() {
    let (m, _, mut out) = all_three_on_cyber();
    let g = m.gamma();
    let pi = out[&SolverName::Pi].report.values.clone();
    let big = 1e6 / mfrl::metrics::sup_of(pi.iter().map(|v| v.abs()));
    for e in out.values_mut() {
        e.residual = 0.0;
        e.report.values = pi.iter().map(|v| v * big).collect();
    }
    for (shift, ok) in [(5e-7, true), (2e-6, false)] {
        let mut o = out.clone();
        o.get_mut(&SolverName::Lp).unwrap().report.values[7] += shift;
        let (_, checks) = solver_checks(g, &o);
        let d = checks["max_disagreement"];
        assert_eq!(d.ok, ok, "shift {shift}: {d:?}");
        assert!((d.tolerance - 1e-6).abs() <= 1e-15, "{d:?}");
    }
}

/// `--eval-noise`: the nominal greedy policy evaluated under another noise law of the same model
/// is exact policy evaluation on that law's tables (bit for bit), and under the nominal law it is
/// the nominal value (the greedy policy of V̌ is optimal: within 10⁻⁹). A model with another
/// number of states or of feedbacks is refused by name, before anything is evaluated (the check
/// counts them; it cannot tell two models of the same shape apart).
#[test]
fn the_greedy_policy_is_evaluated_under_another_noise_law_of_the_same_model_only() {
    use mfrl::exact::solve::{solve_tables, solve_with, SolveOptions};
    use mfrl::model::declared::Declared;
    let sis = Declared::load(std::path::Path::new("models/sis.toml")).unwrap();
    let other = sis.with_noise_probs(&[0.0, 0.0, 1.0]).unwrap();
    let inits = vec![vec![0.7, 0.3], vec![0.2, 0.8]];
    fn with<'a>(em: &'a dyn MeanFieldModel) -> SolveOptions<'a> {
        SolveOptions {
            values_all: true,
            eval_model: Some(em),
        }
    }
    let t = solve_tables(&sis, 6, &[SolverName::Pi], &inits, &with(&other)).unwrap();
    let emdp = ProjectedMdp::build(&other, SimplexGrid::new(6, 2).unwrap()).unwrap();
    let ev = pi::evaluate(&emdp, &t.policy).unwrap();
    let table = t.report.table.as_ref().unwrap();
    for (i, e) in table.iter().enumerate() {
        assert_eq!(e.eval_value.unwrap().to_bits(), ev[i].to_bits());
    }
    let moved = table
        .iter()
        .filter(|e| (e.eval_value.unwrap() - e.value).abs() > 1e-6)
        .count();
    assert!(moved > 0, "the other law changes no value");
    let same = solve_with(&sis, 6, &[SolverName::Pi], &inits, &with(&sis)).unwrap();
    for p in &same.points {
        assert!((p.eval_value.unwrap() - p.value).abs() <= 1e-9, "{p:?}");
    }
    let refused = |em: &dyn MeanFieldModel| {
        let e = solve_with(&sis, 6, &[SolverName::Pi], &inits, &with(em)).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("eval-noise") && msg.contains("the same model under other noise"),
            "{msg}"
        );
    };
    // the same two states, another number of feedbacks (2, not sis's 5)
    refused(&flat(0.5, 1.0));
    // other states
    refused(&cyber(0.9));
}

/// `mfrl solve`'s text names each start by its distribution to four places, with its value and
/// action, and every grid point of the table by its coordinates.
#[test]
fn the_solve_text_names_each_point_by_its_distribution() {
    use mfrl::exact::solve::{solve_with, SolveOptions};
    let sis =
        mfrl::model::declared::Declared::load(std::path::Path::new("models/sis.toml")).unwrap();
    let inits = vec![vec![0.7, 0.3]];
    let opts = SolveOptions {
        values_all: true,
        eval_model: None,
    };
    let r = solve_with(&sis, 4, &[SolverName::Pi], &inits, &opts).unwrap();
    let text = r.to_string();
    let p = &r.points[0];
    let line = format!(
        "  V̌(Proj (0.7000, 0.3000)) = {:.8}, action {:?}\n",
        p.value, p.action
    );
    assert!(text.contains(&line), "{text}");
    // the table's rows: Š_4's points (i/4, 1 − i/4) in rank order
    let t = r.table.as_ref().unwrap();
    for e in t {
        let row = format!(
            "    ({:.4}, {:.4}); {:.10};",
            e.point[0], e.point[1], e.value
        );
        assert!(text.contains(&row), "{row} not in {text}");
    }
    assert!(text.contains("    (0.2500, 0.7500); "), "{text}");
    // one solver ran: no disagreement was computed, and the text says so rather than print 0
    assert_eq!(r.max_disagreement, None);
    assert!(
        text.contains("  max disagreement: none (one solver ran)\n"),
        "{text}"
    );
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

/// Value iteration (src/exact/vi.rs) against its definition, sweep by sweep: V_k = T^k 0, computed
/// here with `bellman_sweep`, and the bound γ/(1−γ)·‖V_k − V_{k−1}‖∞. Stopped after n sweeps
/// short of its tolerance, it reports MaxIterations, n sweeps, V_n and the n-th bound, bit for
/// bit; with a tolerance, it stops at the first sweep whose bound is ≤ tol (the tolerance set to
/// one of the bounds, so that one sweep more or less is seen) with that sweep's greedy policy, and
/// the fixed point (policy iteration's, an independent route) lies within the bound. A sweep that
/// gives NaN fails it at once.
#[test]
fn value_iteration_is_its_definition_sweep_by_sweep() {
    let mdp = ProjectedMdp::build(&cyber(0.9), SimplexGrid::new(4, 4).unwrap()).unwrap();
    let n = mdp.n_points();
    let factor = mdp.gamma / (1.0 - mdp.gamma);
    // vs[k] = T^k 0; bounds[k − 1] and policies[k − 1]: the k-th sweep's bound and greedy policy
    let (mut vs, mut bounds, mut policies) = (vec![vec![0.0; n]], vec![], vec![]);
    for _ in 0..400 {
        let (mut next, mut policy) = (vec![0.0; n], vec![0usize; n]);
        mdp.bellman_sweep(vs.last().unwrap(), &mut next, &mut policy);
        let diff = sup_distance(vs.last().unwrap(), &next);
        bounds.push(factor * diff);
        policies.push(policy);
        vs.push(next);
    }
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    for k in [1, 2, 7] {
        let sol = vi::value_iteration(&mdp, 0.0, k);
        assert_eq!(sol.status, Status::MaxIterations, "{k} sweeps");
        assert_eq!(sol.iterations, k);
        assert_eq!(bits(&sol.values), bits(&vs[k]), "V after {k} sweeps");
        assert_eq!(
            sol.error_bound.map(f64::to_bits),
            Some(bounds[k - 1].to_bits())
        );
        assert!(
            bounds[k - 1] > 0.1,
            "far from converged after {k} sweeps: {}",
            bounds[k - 1]
        );
    }
    // the first sweep whose bound is at most 1e-6 (bounds fall by about γ a sweep)
    let first = bounds
        .iter()
        .position(|&b| b <= 1e-6)
        .expect("within 400 sweeps")
        + 1;
    assert!(first > 100, "{first}");
    let tol = bounds[first - 1];
    let sol = vi::value_iteration(&mdp, tol, 10_000);
    assert_eq!(sol.status, Status::Converged);
    assert_eq!(sol.iterations, first);
    assert_eq!(bits(&sol.values), bits(&vs[first]));
    assert_eq!(sol.policy, policies[first - 1]);
    assert_eq!(sol.error_bound, Some(tol));
    // the tolerance at the sweep before's bound: it stops there (≤, not <)
    let at = vi::value_iteration(&mdp, bounds[first - 2], 10_000);
    assert_eq!((at.status, at.iterations), (Status::Converged, first - 1));
    let pi = pi::policy_iteration(&mdp, 1000);
    assert_eq!(pi.status, Status::Converged);
    let err = sup_distance(&sol.values, &pi.values);
    assert!(
        err <= tol,
        "‖V − V̌‖∞ = {err:e} against the certified {tol:e}"
    );
    // NaN from the third sweep: Failed at it, the bound NaN
    let mut calls = 0;
    let failed = vi::iterate(3, 0.9, 1e-9, 100, |v, out, _| {
        calls += 1;
        for (o, x) in out.iter_mut().zip(v) {
            *o = if calls == 3 { f64::NAN } else { 0.5 * x + 1.0 };
        }
    });
    assert_eq!(failed.status, Status::Failed);
    assert_eq!(failed.iterations, 3);
    assert!(failed.error_bound.unwrap().is_nan());
}

/// `--solver`'s names (`SolverName::parse_list`): each solver by its name, `all` for the three in
/// report order, and anything else refused with the names allowed.
#[test]
fn the_solver_names_parse_and_a_wrong_one_is_refused() {
    for s in SolverName::ALL {
        assert_eq!(SolverName::parse_list(s.as_str()).unwrap(), vec![s]);
    }
    assert_eq!(
        SolverName::parse_list("all").unwrap(),
        SolverName::ALL.to_vec()
    );
    for bad in ["LP", "", "vi,pi"] {
        let e = SolverName::parse_list(bad).unwrap_err().to_string();
        assert!(
            e.contains("solver") && e.contains("vi, pi, lp, all"),
            "{bad:?}: {e}"
        );
    }
}

/// The LP's evidence (src/exact/lp.rs) against policy iteration's V̌, an independent route: the
/// LP minimises Σ V over V ≥ T V, so its primal objective is Σ V̌, and so is its dual objective
/// (strong duality); the reported gap is the difference of the two reported objectives, and within
/// the tolerance clarabel was given when it reports Solved.
#[test]
fn the_lp_evidence_is_its_objectives_and_sums_to_v_check() {
    let mdp = ProjectedMdp::build(&cyber(0.9), SimplexGrid::new(4, 4).unwrap()).unwrap();
    let pi = pi::policy_iteration(&mdp, 1000);
    assert_eq!(pi.status, Status::Converged);
    let sum: f64 = pi.values.iter().sum();
    let l = lp::linear_program(&mdp, 1e-10);
    assert_eq!(l.status, Status::Converged);
    let ev = l.lp.expect("the LP's evidence");
    assert_eq!(ev.clarabel_status, "Solved");
    assert_eq!(
        ev.duality_gap.to_bits(),
        (ev.primal_objective - ev.dual_objective).abs().to_bits()
    );
    assert!(ev.duality_gap <= 1e-10, "gap {:e}", ev.duality_gap);
    // clarabel was given 1e-10 on the gap and on feasibility, so each objective may sit up to
    // about that on either side of the optimum: 2e-10 (Σ V̌ = −26.452; measured 3.2e-12 for the
    // primal, 4.5e-11 for the dual, the gap 4.1e-11)
    for (what, obj) in [("primal", ev.primal_objective), ("dual", ev.dual_objective)] {
        let err = (obj - sum).abs();
        assert!(
            err <= 2e-10,
            "{what} objective {obj} against Σ V̌ = {sum}: {err:e}"
        );
    }
}

/// Policy iteration (src/exact/pi.rs) step by step: it starts from the myopic policy (greedy for
/// V = 0) and evaluates it with `evaluate`; stopped after that one evaluation it reports
/// MaxIterations, one evaluation, V^π of the myopic policy bit for bit, and a policy that differs
/// from the myopic one only where its Q under that V^π is larger. Unstopped it takes more than one
/// evaluation here, and stops at a policy greedy for its own values (T V = V up to the LU's
/// rounding).
#[test]
fn policy_iteration_is_its_definition_step_by_step() {
    let mdp = ProjectedMdp::build(&cyber(0.9), SimplexGrid::new(4, 4).unwrap()).unwrap();
    let n = mdp.n_points();
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    let myopic = mdp.greedy_policy(&vec![0.0; n]);
    let v0 = pi::evaluate(&mdp, &myopic).unwrap();
    let full = pi::policy_iteration(&mdp, 1000);
    assert_eq!(full.status, Status::Converged);
    assert!(full.iterations >= 2, "{} evaluations", full.iterations);
    let one = pi::policy_iteration(&mdp, 1);
    assert_eq!((one.status, one.iterations), (Status::MaxIterations, 1));
    assert_eq!(bits(&one.values), bits(&v0));
    assert_ne!(
        one.policy, myopic,
        "the first improvement changes the policy"
    );
    for (i, (&pn, &po)) in one.policy.iter().zip(&myopic).enumerate() {
        if pn != po {
            let (new, old) = (mdp.q_value(&v0, i, pn), mdp.q_value(&v0, i, po));
            assert!(
                new > old,
                "point {i}: Q {new} for the new feedback, {old} for the old"
            );
        }
    }
    let (mut tv, mut greedy) = (vec![0.0; n], vec![0usize; n]);
    mdp.bellman_sweep(&full.values, &mut tv, &mut greedy);
    // its policy is greedy for its values, up to the guard's margin 1e-13·(1 + |Q|)
    for (i, (&p, &g)) in full.policy.iter().zip(&greedy).enumerate() {
        let (q, best) = (
            mdp.q_value(&full.values, i, p),
            mdp.q_value(&full.values, i, g),
        );
        assert!(
            best <= q + 1e-13 * (1.0 + q.abs()),
            "point {i}: Q {q}, greedy {best}"
        );
    }
    let res = sup_distance(&full.values, &tv);
    // measured 2.2e-16 (values of order 1, two evaluations); 1e-14 leaves the LU's rounding room
    assert!(res <= 1e-14, "‖T V − V‖∞ = {res:e}");
}

/// Policy iteration's guard (src/exact/pi.rs): the greedy feedback replaces the current one only
/// where it beats it by more than 1e-13·(1 + |Q|). A two-point table makes that margin exact: at
/// point 0, feedback 0 pays 1 and stays (V^π = 2 for γ = ½, the myopic choice), feedback 1 pays ½
/// and moves to the absorbing point 1, which pays R₁ whatever is chosen. Then Q(0, 1) = 2 + (R₁ − 3/2)
/// exactly in floating point (powers of two and no rounding), so R₁ sets how much feedback 1 beats
/// the current feedback by: by exactly the margin it must not be taken (PI stops after one
/// evaluation at the myopic policy), by one unit in the last place more it must be.
#[test]
fn policy_iteration_takes_a_better_feedback_only_beyond_its_margin() {
    let current = 2.0_f64;
    // the guard's threshold as floating point forms it, and its excess over Q(0, 0) = 2
    let threshold = current + 1e-13 * (1.0 + current.abs());
    let margin = threshold - current;
    assert!(margin > 0.0 && margin < 1e-12, "margin {margin:e}");
    let table = |r1: f64| ProjectedMdp {
        grid: SimplexGrid::new(1, 2).unwrap(),
        n_feedbacks: 2,
        probs: vec![1.0],
        gamma: 0.5,
        // next[(i·2 + j)]: point 0 stays under 0 and moves under 1; point 1 is absorbing
        next: vec![0, 1, 1, 1],
        reward: vec![1.0, 0.5, r1, r1],
    };
    for (excess, taken) in [(margin, false), (margin + f64::EPSILON * 2.0, true)] {
        let mdp = table(1.5 + excess);
        assert_eq!(mdp.n_points(), 2);
        let v0 = pi::evaluate(&mdp, &[0, 0]).unwrap();
        assert_eq!(
            v0,
            vec![2.0, 2.0 * (1.5 + excess)],
            "V^π of the myopic policy"
        );
        assert_eq!(mdp.q_value(&v0, 0, 0), current);
        assert_eq!(
            mdp.q_value(&v0, 0, 1),
            current + excess,
            "Q(0, 1) is 2 plus the excess exactly"
        );
        let sol = pi::policy_iteration(&mdp, 10);
        assert_eq!(sol.status, Status::Converged, "excess {excess:e}");
        let expect = if taken {
            (vec![1, 0], 2)
        } else {
            (vec![0, 0], 1)
        };
        assert_eq!(
            (sol.policy, sol.iterations),
            expect,
            "excess {excess:e} over a margin of {margin:e}"
        );
    }
}

/// A model whose cost is the constant r at every point and action, at discount γ.
fn flat(gamma: f64, r: f64) -> mfrl::model::declared::Declared {
    let text = format!(
        r#"
name = "flat"
states = ["S", "I"]
gamma = {gamma:?}
[actions]
S.u = [0.0, 1.0]
[dynamics]
kind = "kernel"
P.S.I = "0.5*a.S.u"
P.S.S = "1 - 0.5*a.S.u"
P.I.S = "0.3"
P.I.I = "0.7"
[reward]
cost = "{r:?}"
"#
    );
    mfrl::model::declared::Declared::from_toml(&text, "flat").unwrap()
}

/// The sweep estimate's bound is attained by a constant cost r = 2⁻¹⁰, the same at every point
/// and action: from V₀ = 0 value iteration's sweeps differ by ‖V_k − V_{k−1}‖∞ = r·γ^{k−1} exactly
/// (exact in binary at γ = ½ and ¼), so it stops at the first k with γ^k·r/(1 − γ) ≤ tol, after
/// ⌈k_r⌉ sweeps, k_r = ln(tol(1 − γ)/r)/ln γ, and the estimate is k_r itself, to rounding.
#[test]
fn value_iterations_sweep_estimate_is_attained_on_a_constant_cost() {
    let r = 2f64.powi(-10);
    for (g, sweeps) in [(0.5, 31), (0.25, 16)] {
        let m = flat(g, r);
        let mdp = ProjectedMdp::build(&m, SimplexGrid::new(3, 2).unwrap()).unwrap();
        let sol = run_solver(&mdp, SolverName::Vi);
        let k_r = (VI_TOL * (1.0 - g) / r).ln() / g.ln();
        assert_eq!(sol.status, Status::Converged);
        assert_eq!(sol.iterations, sweeps);
        assert_eq!(sweeps as f64, k_r.ceil(), "γ = {g}: k_r = {k_r}");
        let need = vi_sweeps_needed(&mdp, VI_TOL);
        assert!(
            (need - k_r).abs() <= 1e-12 * k_r,
            "γ = {g}: estimate {need}, k_r {k_r}"
        );
    }
    // a cost so small that γ·r/(1 − γ) ≤ tol: one sweep, and the estimate is one, not k_r < 1
    let m = flat(0.5, 1e-13);
    let mdp = ProjectedMdp::build(&m, SimplexGrid::new(3, 2).unwrap()).unwrap();
    assert_eq!(run_solver(&mdp, SolverName::Vi).iterations, 1);
    assert_eq!(vi_sweeps_needed(&mdp, VI_TOL), 1.0);
}

/// Value iteration is skipped only where its estimate is more than [`VI_MAX_ITER`]: at a constant
/// cost r whose estimate is 10⁶ exactly it runs, and at a slightly larger r it is skipped.
/// γ near 0.99996 puts the estimate at 10⁶ for r near 9.4. The estimate ln(tol(1 − γ)/r)/ln γ
/// moves in steps: its logarithm, near −40, changes by one unit in its last place (7·10⁻¹⁵) only
/// every 38 or so floats of r, which moves the estimate by about 1.8·10⁻¹⁰, while the floats
/// near 10⁶ are 1.2·10⁻¹⁰ apart; so some γ have no r whose estimate is 10⁶ exactly. The test
/// tries γ = 0.99996 + j·10⁻¹² for j = 0, 1, …: for each, a bisection over r and a walk over
/// the floats around its end, and fails if no γ of the first 64 gives such an r.
#[test]
fn value_iteration_runs_where_its_estimate_is_the_limit_exactly() {
    let grid = SimplexGrid::new(1, 2).unwrap();
    let mdp_at = |g: f64, r: f64| ProjectedMdp::build(&flat(g, r), grid.clone()).unwrap();
    let limit = VI_MAX_ITER as f64;
    let need = |g: f64, r: f64| vi_sweeps_needed(&mdp_at(g, r), VI_TOL);
    let at_limit = |g: f64| {
        // the estimate grows with r: bracket the limit, then bisect
        let (mut lo, mut hi) = (1.0, 100.0);
        assert!(need(g, lo) < limit && need(g, hi) > limit);
        loop {
            let mid = 0.5 * (lo + hi);
            if mid <= lo || mid >= hi {
                break;
            }
            if need(g, mid) > limit {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        let start = lo.to_bits() - 200;
        (0..400)
            .map(|d| f64::from_bits(start + d))
            .find(|&r| need(g, r) == limit)
    };
    let (g, r) = (0..64)
        .map(|j| 0.99996 + j as f64 * 1e-12)
        .find_map(|g| at_limit(g).map(|r| (g, r)))
        .expect("no γ of the 64 tried has a cost r whose estimate is 10⁶ exactly");
    let at = run_solver(&mdp_at(g, r), SolverName::Vi);
    assert!(
        at.status != Status::Skipped && at.iterations > 0,
        "γ = {g:?}, r = {r:?}: {:?}",
        at.status
    );
    let above = r * (1.0 + 1e-9);
    assert!(need(g, above) > limit);
    assert_eq!(
        run_solver(&mdp_at(g, above), SolverName::Vi).status,
        Status::Skipped
    );
}

/// Every clarabel outcome has the status its doc gives: only `Solved` is converged, only
/// `AlmostSolved` reduced accuracy, an iteration or time limit is `MaxIterations` (the LP ran
/// out of budget, which a larger budget may cure), and every other outcome failed.
#[test]
fn each_clarabel_outcome_has_its_status() {
    use clarabel::solver::SolverStatus as C;
    for (c, s) in [
        (C::Solved, Status::Converged),
        (C::AlmostSolved, Status::ReducedAccuracy),
        (C::MaxIterations, Status::MaxIterations),
        (C::MaxTime, Status::MaxIterations),
        (C::Unsolved, Status::Failed),
        (C::PrimalInfeasible, Status::Failed),
        (C::DualInfeasible, Status::Failed),
        (C::AlmostPrimalInfeasible, Status::Failed),
        (C::AlmostDualInfeasible, Status::Failed),
        (C::NumericalError, Status::Failed),
        (C::InsufficientProgress, Status::Failed),
        (C::CallbackTerminated, Status::Failed),
    ] {
        assert_eq!(lp::status_of(c), s, "{c:?}");
    }
}
