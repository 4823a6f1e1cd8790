//! The LQ learners in the registry and the harness (src/learn/lq.rs, src/eval/lq.rs, proofs/lq.md
//! §8): the registry's model-free learner is the tutorial's run bit for bit; the exact learners
//! reach the Riccati optimum and the harness's exact scores agree with `lq::pg`'s own; the
//! harness's Monte-Carlo cost of a linear policy agrees with its exact cost; DDPG on the mean-field
//! flow beats the K = L = 0 feedback by a margin, its fitted linear feedback's exact cost checked
//! against an independent Monte Carlo (`lq::sim::mean_field_path`); bad settings are refused with
//! the parameter named. Every Monte-Carlo tolerance is a multiple of the measured standard error.

use std::path::Path;
use std::process::Command;

use mfrl::eval::{aggregate, EvalSettings, Harness, Problem};
use mfrl::learn::ddpg::{DdpgConfig, DdpgLearner, FinalPolicy};
use mfrl::learn::registry::{LearnerContext, LearnerSpec, Registry};
use mfrl::learn::{Env, Learner};
use mfrl::lq::env::{LqFlowSettings, LqOracle};
use mfrl::lq::pg::{self, Method};
use mfrl::lq::{self, Feedback, LqModel, LqSettings, Mat};
use rand::SeedableRng;
use rand_pcg::Pcg64;

fn model(name: &str) -> LqModel {
    LqModel::from_file(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("models")
            .join(name),
    )
    .expect("a valid model file")
}

fn harness<'a>(m: &'a LqModel, flow: LqFlowSettings) -> Harness<'a> {
    Harness::new(
        Problem::Lq {
            name: "lq".into(),
            model: m,
            flow,
        },
        &EvalSettings::default(),
    )
    .unwrap()
}

fn build(name: &str, spec: LearnerSpec) -> Box<dyn Learner> {
    assert_eq!(spec.name, name);
    Registry::builtin()
        .build(&spec, &LearnerContext::default())
        .unwrap()
}

/// Cross-implementation: the registry's `lq-model-free`, which sees only `LqEnv`'s sampled costs,
/// ends at the same (K, L), bit for bit, as `lq::pg::run` (which holds the model) with the same
/// seed and the tutorial's settings; its budget counts m·H = 1000 simulator steps per iteration.
#[test]
fn the_registry_model_free_learner_is_the_tutorials_run() {
    let m = model("lq-tutorial.toml");
    let l = build("lq-model-free", LearnerSpec::named("lq-model-free"));
    let env = LqOracle::new(&m, None).unwrap();
    let learned = l.learn(Env::Lq(&env), 40 * 1000 + 999, 7).unwrap();
    assert_eq!(learned.report.calls, 40_000);
    assert_eq!(learned.report.updates, 40);
    let run = pg::run(
        &m,
        Method::ModelFree,
        &LqSettings {
            iterations: 40,
            ..LqSettings::default()
        },
        7,
    )
    .unwrap();
    let d = &learned.report.details;
    let k: Vec<f64> = serde_json::from_value(d["k"].clone()).unwrap();
    let lv: Vec<f64> = serde_json::from_value(d["l"].clone()).unwrap();
    assert_eq!(k, run.feedback.k.data);
    assert_eq!(lv, run.feedback.l.data);
    // the policy is that linear feedback: (z, S) ↦ (K, −Lz)
    match learned.policy.feedback(&[2.0, 0.3]) {
        mfrl::model::Feedback::Vector(a) => {
            assert_eq!(a, vec![k[0], -lv[0] * 2.0]);
        }
        other => panic!("{other:?}"),
    }
}

/// The exact learners through the harness: at a small budget the harness's exact gap and
/// ‖K − K*‖, ‖L − L*‖ are `lq::pg::run`'s curve at that iteration (an independent route to the same
/// numbers: pg scores its own iterates with the model); at a large one they stop at ‖∇C‖ ≤ 1e-10
/// with the gap at round-off. The harness's Monte-Carlo cost of the (linear) policy agrees with
/// the exact one within 4 standard errors.
#[test]
fn exact_learners_score_exactly_in_the_harness() {
    let m = model("lq-tutorial.toml");
    let h = harness(&m, LqFlowSettings::default());
    for (name, method) in [("lq-exact", Method::Exact), ("lq-natural", Method::Natural)] {
        let l = build(name, LearnerSpec::named(name));
        let r = h.measure_seed(l.as_ref(), 25, 0).unwrap();
        let run = pg::run(
            &m,
            method,
            &LqSettings {
                iterations: 25,
                ..LqSettings::default()
            },
            0,
        )
        .unwrap();
        let sc = r.lq.as_ref().unwrap();
        assert!(sc.linear && sc.exact, "{name}: {sc:?}");
        assert!(
            (r.policy_gap_rel - run.final_gap).abs() <= 1e-12 * run.final_gap,
            "{name}: {} against {}",
            r.policy_gap_rel,
            run.final_gap
        );
        assert!((r.k_error.unwrap() - run.k_error).abs() <= 1e-14, "{name}");
        assert!((r.l_error.unwrap() - run.l_error).abs() <= 1e-14, "{name}");
        assert!(
            r.policy_gap_rel > 1e-3,
            "{name}: 25 steps of 0.01 are far from K*"
        );
        assert_eq!(r.policy_gap_std_error, 0.0);
        // the Monte-Carlo estimate of the same policy's cost (common-noise paths of the exact flow,
        // the optimum as control variate) against the exact cost
        let mc = sc.mc_cost.unwrap();
        let c = sc.cost.unwrap();
        assert!(
            (mc - c).abs() <= 4.0 * sc.mc_std_error + 1e-9,
            "{name}: Monte Carlo {mc} ± {} against exact {c}",
            sc.mc_std_error
        );
        assert!(sc.mc_std_error > 0.0);
        // converged: stopped by its own rule, at the optimum to round-off
        let r = h.measure_seed(l.as_ref(), 100_000, 0).unwrap();
        assert!(r.calls < 10_000, "{name}: {} calls", r.calls);
        assert!(r.training.details["stopped"].is_string(), "{name}");
        assert!(
            r.policy_gap_rel.abs() < 1e-12,
            "{name}: {}",
            r.policy_gap_rel
        );
        assert!(
            r.k_error.unwrap() < 1e-8 && r.l_error.unwrap() < 1e-8,
            "{name}"
        );
    }
}

/// Over seeds: the model-free learner is random (its errors have intervals of positive width);
/// exact gradient descent is not (every seed the same bits). lq-2d from the stabilising
/// K₀ = (0, 1) of configs/suite-quick.toml.
#[test]
fn model_free_scores_carry_intervals_over_seeds() {
    let m = model("lq-2d.toml");
    let h = harness(&m, LqFlowSettings::default());
    let start = serde_json::json!([[0.0, 1.0]]);
    let mf = build(
        "lq-model-free",
        LearnerSpec::named("lq-model-free")
            .with("start_k", start.clone())
            .with("samples", 20),
    );
    let rs: Vec<_> = (0..3)
        .map(|s| h.measure_seed(mf.as_ref(), 200 * 20 * 10, s).unwrap())
        .collect();
    let rep = aggregate(&rs).unwrap();
    let [lo, hi] = rep.k_error_ci95.unwrap();
    assert!(hi > lo, "{lo} {hi}");
    let [lo, hi] = rep.policy_gap_rel_ci95.unwrap();
    assert!(hi > lo && rep.policy_gap_rel > 0.0);
    // 200 iterations of Adam from K₀ improve on K₀'s exact cost
    let c0 = lq::evaluate(
        &m,
        &Feedback {
            k: Mat::from_vec(1, 2, vec![0.0, 1.0]),
            l: Mat::zeros(1, 2),
        },
    )
    .cost;
    assert!(rep.policy_gap_rel < c0 / 3.387941273745 - 1.0);
    let ex = build(
        "lq-exact",
        LearnerSpec::named("lq-exact")
            .with("start_k", start)
            .with("step", 0.1),
    );
    let rs: Vec<_> = (0..2)
        .map(|s| h.measure_seed(ex.as_ref(), 50, s).unwrap())
        .collect();
    assert_eq!(rs[0].k_error, rs[1].k_error);
    assert_eq!(rs[0].policy_gap_rel, rs[1].policy_gap_rel);
}

/// DDPG (Algorithm 2) on the LQ mean-field flow (state (z, vech S), action (K, v)), 2000 steps:
/// its policy's cost (Monte Carlo on the exact flow, with its standard error) and its fitted
/// linear feedback's exact cost are both below half of C(0, 0) = 4.5065 (C* = 0.9295; the
/// starting actor plays K ≈ 0, v ≈ 0), and that exact cost agrees with an independent Monte-Carlo
/// estimate (`lq::sim::mean_field_path`, 3000 paths, H = 200) within 4 standard errors.
#[test]
fn ddpg_on_the_lq_flow_beats_the_zero_feedback() {
    let m = model("lq-tutorial.toml");
    let flow = LqFlowSettings {
        action_bound: 1.0,
        eval_paths: 100,
        ..LqFlowSettings::default()
    };
    let h = harness(&m, flow);
    let ddpg = DdpgLearner::new(DdpgConfig {
        hidden: vec![32, 32],
        steps: 20,
        buffer: 20_000,
        actor_lr: 1e-4,
        critic_lr: 1e-3,
        tau: 0.005,
        batch: 64,
        final_policy: FinalPolicy::Target,
        ..DdpgConfig::default()
    })
    .unwrap();
    let r = h.measure_seed(&ddpg, 2000, 0).unwrap();
    assert!(!r.status.diverged(), "{:?}", r.training.status_note);
    let sc = r.lq.as_ref().unwrap();
    let zero = lq::evaluate(&m, &Feedback::zero(&m)).cost;
    assert!((zero - 4.506452).abs() < 1e-6, "C(0, 0) = {zero}");
    assert!(!sc.linear, "a network is not linear: {sc:?}");
    let c = sc.cost.unwrap();
    assert!(
        c + 3.0 * sc.cost_std_error < 0.5 * zero,
        "DDPG's cost {c} ± {} against C(0, 0) = {zero}",
        sc.cost_std_error
    );
    let lin = sc.linearised_cost.unwrap();
    assert!(lin < 0.5 * zero, "{lin}");
    let fb = Feedback {
        k: Mat::from_vec(1, 1, sc.k.clone()),
        l: Mat::from_vec(1, 1, sc.l.clone()),
    };
    assert!((lq::evaluate(&m, &fb).cost - lin).abs() < 1e-12);
    let mut rng = Pcg64::seed_from_u64(11);
    let costs: Vec<f64> = (0..3000)
        .map(|_| lq::sim::mean_field_path(&m, &fb, 200, &mut rng).cost)
        .collect();
    let mean = costs.iter().sum::<f64>() / costs.len() as f64;
    let sd =
        (costs.iter().map(|c| (c - mean).powi(2)).sum::<f64>() / (costs.len() - 1) as f64).sqrt();
    let se = sd / (costs.len() as f64).sqrt();
    assert!(
        (mean - lin).abs() <= 4.0 * se,
        "Monte Carlo {mean} ± {se} against the exact {lin}"
    );
}

/// Bad input: a start of the wrong shape names `start_k`; a negative step names `step`; through
/// the CLI a suite whose LQ flow has a negative action bound, or whose learner settings are bad,
/// exits 2 naming the parameter, before anything is written; an LQ learner on a finite model
/// does not apply.
#[test]
fn bad_lq_settings_are_refused_with_the_parameter_named() {
    let m = model("lq-2d.toml");
    let env = LqOracle::new(&m, None).unwrap();
    let l = build(
        "lq-exact",
        LearnerSpec::named("lq-exact").with("start_k", serde_json::json!([[1.0]])),
    );
    let e = l.learn(Env::Lq(&env), 10, 0).err().unwrap().to_string();
    assert!(e.contains("start_k") && e.contains("1 × 2"), "{e}");
    let e = Registry::builtin()
        .build(
            &LearnerSpec::named("lq-natural").with("step", -1.0),
            &LearnerContext::default(),
        )
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("step"), "{e}");
    let cyber = mfrl::model::cyber::CyberParams::default().build().unwrap();
    let h = Harness::new(
        Problem::Finite {
            name: "cyber".into(),
            model: &cyber,
        },
        &EvalSettings::default(),
    )
    .unwrap();
    assert!(!h.supports(l.as_ref()));
    let dir = std::env::temp_dir().join(format!("mfrl-lq-learners-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/lq-2d.toml");
    let head = format!(
        "seeds = 1\n[files]\ntable_cap = 100\nbudget = 100\n[[models]]\nsource = \"{}\"\nlearners = [\"lq-exact\"]\n",
        src.display()
    );
    for (extra, want) in [
        ("lq = { action_bound = -1.0 }\n", "lq.action_bound"),
        ("settings = { lq-exact = { step = -0.1 } }\n", "step"),
        ("settings = { lq-exact = { stp = 0.1 } }\n", "stp"),
        ("budgets = { lq-exact = 0 }\n", "budgets.lq-exact"),
        ("grid = 3\n", "no grid"),
    ] {
        let p = dir.join("suite.toml");
        std::fs::write(&p, format!("{head}{extra}")).unwrap();
        let out = dir.join("out");
        let o = Command::new(env!("CARGO_BIN_EXE_mfrl"))
            .args(["bench-learners", "--suite"])
            .arg(&p)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{extra}: {err}");
        assert!(err.contains(want), "{extra}: no {want:?} in {err}");
        assert!(!err.contains("panicked"), "{err}");
        assert!(!out.exists(), "{extra}: wrote before checking");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
