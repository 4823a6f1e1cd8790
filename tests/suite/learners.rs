//! The Learner trait and the harness: a learner written outside the crate (examples/new_learner.rs)
//! is measured and its table checked like MFQ's; the floor baselines behave as specified; the
//! harness's figures agree with independent computations.

#[path = "../../examples/new_learner.rs"]
mod new_learner;

use super::common;
use common::light_sup;
use mfrl::eval::{EvalSettings, Harness, Problem};
use mfrl::exact::reference::ReferenceSettings;
use mfrl::learn::baselines::{BestConstant, RandomFeedback};
use mfrl::learn::mfq::{MfqLearner, MfqSettings, Variant};
use mfrl::learn::{Env, Learner};
use mfrl::model::cyber::Cyber;
use mfrl::model::{Feedback, MeanFieldModel, Sampled};
use mfrl::theory::checks::{learn_on, theorem2, CheckSettings, Context};

fn quick_eval() -> EvalSettings {
    EvalSettings {
        reference: ReferenceSettings {
            fine_grid: 16,
            sample_grid: 4,
            sample_random: 40,
            ..ReferenceSettings::default()
        },
        gap_sample: 10,
        ..EvalSettings::default()
    }
}

/// The example learner runs through the harness on the quick suite beside MFQ, with every figure
/// finite and its calls equal to the budget.
#[test]
fn example_learner_is_measured_beside_mfq() {
    let rows = new_learner::compare_on_quick_suite(&[0]).unwrap();
    assert_eq!(rows.len(), 4, "the quick suite's four finite models");
    for (sarsa, mfq) in &rows {
        assert_eq!(sarsa.learner, "expected-sarsa");
        assert_eq!(mfq.learner, "mfq-projected");
        assert!((sarsa.calls - sarsa.budget as f64).abs() < 0.5);
        assert!(sarsa.q_error.unwrap().is_finite() && sarsa.policy_gap_abs.is_finite());
    }
}

/// Theorem 2 takes any learner's table: the example's SARSA table is checked, and the check's ε
/// (against policy iteration's Q̌) is the harness's q_error and the sup distance to the Q̌ of the
/// linear program (an independent solver), within the LP's certified distance γ·residual/(1 − γ).
#[test]
fn theorem_checks_take_any_tabular_learner() {
    let m = Cyber::default_model();
    let n = 4;
    let learner = new_learner::ExpectedSarsa::defaults(n);
    let settings = CheckSettings {
        n,
        sample_random: 20,
        reference: quick_eval().reference,
        sup: light_sup(),
        certify_grid_max: 0,
        ..CheckSettings::default()
    };
    let ctx = Context::build(&m, &settings).unwrap();
    let learned = learn_on(&m, &learner, 20_000, 3).unwrap();
    let r = theorem2(&ctx, &learned).unwrap();
    assert_eq!(r.learner, "expected-sarsa");
    let h = Harness::new(
        Problem::Finite {
            name: "cyber".into(),
            model: &m,
        },
        &quick_eval(),
    )
    .unwrap();
    let scored = h
        .score(
            "expected-sarsa".into(),
            20_000,
            3,
            learn_on(&m, &learner, 20_000, 3).unwrap(),
        )
        .unwrap();
    assert!(
        (scored.q_error.unwrap() - r.eps).abs() < 1e-12,
        "{} vs {}",
        scored.q_error.unwrap(),
        r.eps
    );
    let mdp = mfrl::exact::ProjectedMdp::build(&m, mfrl::simplex::SimplexGrid::new(n, 4).unwrap())
        .unwrap();
    let lp = mfrl::exact::lp::linear_program(&mdp, mfrl::exact::solve::LP_TOL);
    let res = mfrl::metrics::projected_bellman_residual(&m, &ctx.grid, &lp.values);
    let via_lp = mfrl::metrics::sup_distance(
        &learned.q_table.as_ref().unwrap().values,
        &mdp.q_table(&lp.values),
    );
    let g = m.gamma();
    assert!(
        (via_lp - r.eps).abs() <= g * res / (1.0 - g) + 1e-12,
        "ε {} vs the LP's {via_lp} (residual {res})",
        r.eps
    );
    // a learner without a table is refused with an error naming it
    let e = theorem2(&ctx, &learn_on(&m, &BestConstant, 10_000, 0).unwrap())
        .unwrap_err()
        .to_string();
    assert!(e.contains("best-constant") && e.contains("Q-table"), "{e}");
}

/// On the cyber model the reference's optimal feedback is the constant (1, 1, 0, 0) = index 12 at
/// the standard starts (`mfrl reference`), so the best constant found from the simulator must be
/// that feedback and its gap must be within the reference's bound; the random floor is far worse.
#[test]
fn baselines_on_cyber() {
    let m = Cyber::default_model();
    let sim = Sampled::new(&m);
    let l = BestConstant.learn(Env::Finite(&sim), 20_000, 0).unwrap();
    assert_eq!(l.policy.feedback(&[0.25; 4]), Feedback::Index(0b1100));
    assert!(l.report.calls <= 20_000 && l.report.calls > 10_000);
    let h = Harness::new(
        Problem::Finite {
            name: "cyber".into(),
            model: &m,
        },
        &quick_eval(),
    )
    .unwrap();
    let best = h.measure_seed(&BestConstant, 20_000, 0).unwrap();
    assert!(
        best.policy_gap_abs.abs() <= best.reference_bound + 1e-12,
        "{}",
        best.policy_gap_abs
    );
    let rnd = h.measure(&RandomFeedback { n: 4 }, 0, &[0, 1, 2]).unwrap();
    assert!(
        rnd.policy_gap_abs > 0.05,
        "random feedback: {}",
        rnd.policy_gap_abs
    );
    assert_eq!(rnd.calls, 0.0);
    // below its minimum budget the best-constant search is refused, naming the budget
    let e = BestConstant
        .learn(Env::Finite(&sim), 10, 0)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("budget"), "{e}");
}

/// The random floor: same seed, same table; another seed, another table.
#[test]
fn random_feedback_is_seeded() {
    let m = Cyber::default_model();
    let sim = Sampled::new(&m);
    let pick = |seed| {
        let l = RandomFeedback { n: 5 }
            .learn(Env::Finite(&sim), 0, seed)
            .unwrap();
        let g = mfrl::simplex::SimplexGrid::new(5, 4).unwrap();
        (0..g.size())
            .map(|i| l.policy.feedback(&g.point(i)))
            .collect::<Vec<_>>()
    };
    assert_eq!(pick(1), pick(1));
    assert_ne!(pick(1), pick(2));
}

/// The harness's MFQ measurement: q_error equals an independent sup over the exact projected Q̌
/// (tabulated here by value iteration, not policy iteration), and the gap at each start equals
/// V* − V^π computed apart from the harness: V^π by a plain loop over the model's step and reward,
/// V* as the best constant feedback's value by the same loop (the cyber model's optimal feedback is
/// constant: tests/suite/reference.rs), within the harness reference's bound.
#[test]
fn harness_figures_match_independent_computations() {
    use mfrl::exact::reference::truncation_horizon;
    use mfrl::exact::{vi, ProjectedMdp};
    let m = Cyber::default_model();
    let l = MfqLearner::new(
        4,
        MfqSettings {
            kappa: 0.75,
            episodes: 1,
            seed: 0,
            visit: Default::default(),
            variant: Variant::Projected,
        },
    )
    .unwrap();
    let h = Harness::new(
        Problem::Finite {
            name: "cyber".into(),
            model: &m,
        },
        &quick_eval(),
    )
    .unwrap();
    let r = h.measure_seed(&l, 560 * 50, 0).unwrap();
    let learned = l
        .learn(Env::Finite(&Sampled::new(&m)), 560 * 50, 0)
        .unwrap();
    let g = mfrl::simplex::SimplexGrid::new(4, 4).unwrap();
    let mdp = ProjectedMdp::build(&m, g).unwrap();
    let q = mdp.q_table(&vi::value_iteration(&mdp, 1e-13, 1_000_000).values);
    let t = learned.q_table.as_ref().unwrap();
    assert_eq!(t.values.len(), q.len());
    let sup = mfrl::metrics::sup_distance(&t.values, &q);
    // VI stops within a certified 1e-13 of PI's solution; Q inherits γ times that
    assert!((r.q_error.unwrap() - sup).abs() < 1e-12);
    let hz = truncation_horizon(m.gamma(), m.reward_bound(), 1e-13);
    let plain = |pol: &dyn Fn(&[f64]) -> usize, mu0: &[f64]| {
        let (mut mu, mut next) = (mu0.to_vec(), vec![0.0; 4]);
        let (mut v, mut disc) = (0.0, 1.0);
        for _ in 0..hz {
            let j = pol(&mu);
            v += disc * m.reward(&mu, j);
            m.step(&mu, j, 0, &mut next);
            std::mem::swap(&mut mu, &mut next);
            disc *= m.gamma();
        }
        v
    };
    let greedy = |mu: &[f64]| match learned.policy.feedback(mu) {
        Feedback::Index(j) => j,
        Feedback::Vector(_) => unreachable!(),
    };
    let rho = r.reference_bound;
    assert!(rho < 1e-9, "{rho}");
    for line in &r.policy_gap.as_ref().unwrap().points {
        let v_star = (0..m.n_feedbacks())
            .map(|j| plain(&|_: &[f64]| j, &line.init))
            .fold(f64::NEG_INFINITY, f64::max);
        let want = v_star - plain(&greedy, &line.init);
        assert!(
            (line.gap - want).abs() <= rho + 1e-11,
            "{} vs {want}",
            line.gap
        );
    }
}

/// The example is a user's `mfrl` with one more learner: its binary (built by `cargo test` beside
/// this suite's) lists expected SARSA in the registry, and runs the README's bench-learners and
/// sweep commands for it (the sweep on one shard of nine) with rows that name it; a setting the
/// learner does not have is refused with exit 2 and the list of its settings. The sweep is a
/// two-point one written here (the README's configs/sweep-small.toml takes 37 s a shard; the rows'
/// keys and the refusal do not depend on the size).
#[test]
fn example_binary_runs_subcommands_for_its_learner() {
    use std::process::Command;
    let mfrl = std::path::PathBuf::from(env!("CARGO_BIN_EXE_mfrl"));
    let exe = mfrl
        .parent()
        .unwrap()
        .join("examples")
        .join(format!("new_learner{}", std::env::consts::EXE_SUFFIX));
    assert!(
        exe.exists(),
        "cargo test builds the examples: {}",
        exe.display()
    );
    let run = |args: &[&str]| Command::new(&exe).args(args).output().unwrap();
    let l = run(&["learners", "--json"]);
    assert!(l.status.success());
    let v: serde_json::Value = serde_json::from_slice(&l.stdout).unwrap();
    let names: Vec<&str> = v["learners"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["name"].as_str().unwrap())
        .collect();
    assert!(
        names.contains(&"expected-sarsa") && names.contains(&"mfq"),
        "{names:?}"
    );
    let tmp = std::env::temp_dir().join(format!("mfrl-example-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).unwrap();
    let bench = tmp.join("bench");
    let o = run(&[
        "bench-learners",
        "--suite",
        "quick",
        "--learners",
        "expected-sarsa",
        "--json",
        "--out",
        bench.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(
        rows.len(),
        4,
        "the quick suite's four finite models (the swarm does not apply)"
    );
    assert!(rows.iter().all(|r| r["learner"] == "expected-sarsa"));
    let sweep = tmp.join("sweep");
    let config = tmp.join("sweep.toml");
    std::fs::write(
        &config,
        "[sweep]\nn = [2, 3]\ngamma = [0.87]\nkappa = [0.75]\nepisodes = [30]\nnoise = [false]\n\
         seeds = [0]\nvariant = [\"projected\"]\nsample_random = 10\ntaus = [1.0, 10.0]\n\
         [reference]\ntruncation = 1e-6\nfine_grid = 8\nsample_grid = 4\nsample_random = 10\n\
         [bound]\nmax_cells = 300\nrel_tol = 1e-2\n",
    )
    .unwrap();
    let config = config.to_str().unwrap();
    let o = run(&[
        "sweep",
        "--config",
        config,
        "--learner",
        "expected-sarsa",
        "--shard",
        "1/2",
        "--out",
        sweep.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rows = mfrl::sweep::read_rows(&sweep).unwrap();
    assert_eq!(rows.len(), 1, "two points, one in two");
    for r in &rows {
        assert!(r.key.starts_with("learner=expected-sarsa "), "{}", r.key);
        assert_eq!(r.learner, "expected-sarsa");
        assert!(r.eps.is_finite() && r.lhs.is_finite());
    }
    // the same folder with another learner is refused: its rows are not that learner's
    let o = run(&[
        "sweep",
        "--config",
        config,
        "--shard",
        "1/2",
        "--out",
        sweep.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let o = run(&[
        "check",
        "theorem2",
        "--learner",
        "expected-sarsa",
        "--set",
        "alpha=0.1",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("alpha") && e.contains("tau") && e.contains("expected-sarsa"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&tmp);
}
