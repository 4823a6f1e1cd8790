//! Outcomes are statuses, not errors: a diverged training run is a row that says so (and the
//! report goes on over the other seeds), the exact solver's status travels with `q_error`, and
//! every continuous-action simulator follows the one rule for a non-finite action.

use mfrl::eval::{EvalSettings, Harness, Problem};
use mfrl::exact::Status;
use mfrl::learn::ddpg::{DdpgConfig, DdpgLearner};
use mfrl::learn::registry::{LearnerContext, LearnerSpec, Registry};
use mfrl::learn::TrainingStatus;
use mfrl::model::cyber::Cyber;
use mfrl::model::swarm::{SwarmParams, SwarmSim};
use mfrl::model::{ContinuousSimulator, Relaxed};
use rand::SeedableRng;
use rand_pcg::Pcg64;

/// The quick suite's evaluation settings (configs/suite-quick.toml), the crate's own.
fn quick_eval() -> EvalSettings {
    mfrl::app::bench::suite_eval("quick").unwrap()
}

/// DDPG with a loss ceiling below any loss (max_loss = 1e-300) diverges at its first update: each
/// seed's row is `diverged` with the note naming the critic loss and no figures (null, not 0),
/// the summary counts them, has no figures and no verdict, and nothing is an error.
#[test]
fn a_diverged_run_is_a_row_not_an_error() {
    let m = Cyber::default_model();
    let h = Harness::new(
        Problem::Finite {
            name: "cyber".into(),
            model: &m,
        },
        &quick_eval(),
    )
    .unwrap();
    let cfg = DdpgConfig {
        hidden: vec![8, 8],
        steps: 20,
        batch: 4,
        buffer: 100,
        max_loss: 1e-300,
        checkpoint_every: 1_000_000,
        ..DdpgConfig::default()
    };
    let learner = DdpgLearner::new(cfg).unwrap();
    let r = h.measure(&learner, 200, &[0, 1]).unwrap();
    assert_eq!((r.seeds, r.diverged), (2, 2));
    assert!(r.policy_gap_abs.is_nan() && r.policy_gap_abs_ci95.is_none());
    assert!(r.verdict.is_none());
    for s in &r.per_seed {
        assert_eq!(s.status, TrainingStatus::Diverged);
        assert_eq!(s.training.status, TrainingStatus::Diverged);
        let note = s.training.status_note.as_deref().unwrap();
        assert!(note.contains("critic loss"), "{note}");
        assert!(s.policy_gap.is_none() && s.policy_gap_abs.is_nan());
    }
    // serialised, a diverged row says so and its gap is null
    let v = serde_json::to_value(&r.per_seed[0]).unwrap();
    assert_eq!(v["status"], "diverged");
    assert!(v["policy_gap_abs"].is_null());
}

/// A tabular learner's `q_error` carries the status of the exact solver it is measured against.
#[test]
fn q_error_carries_the_exact_solvers_status() {
    let m = Cyber::default_model();
    let h = Harness::new(
        Problem::Finite {
            name: "cyber".into(),
            model: &m,
        },
        &quick_eval(),
    )
    .unwrap();
    let l = Registry::builtin()
        .build(
            &LearnerSpec::named("mfq-projected"),
            &LearnerContext {
                grid: 3,
                ..Default::default()
            },
        )
        .unwrap();
    let r = h.measure_seed(l.as_ref(), 20 * 20 * 16, 0).unwrap();
    assert_eq!(r.status, TrainingStatus::Completed);
    assert!(r.q_error.is_some());
    assert_eq!(r.q_reference_status, Some(Status::Converged));
    let b = Registry::builtin()
        .build(
            &LearnerSpec::named("best-constant"),
            &LearnerContext::default(),
        )
        .unwrap();
    let r = h.measure_seed(b.as_ref(), 10_000, 0).unwrap();
    assert_eq!((r.q_error, r.q_reference_status), (None, None));
}

fn nan_rule(sim: &dyn ContinuousSimulator) {
    let mut rng = Pcg64::seed_from_u64(1);
    let m = sim.sample_initial(&mut rng);
    let mut a = vec![0.5 * sim.action_bounds().1; sim.action_dim()];
    let mut out = vec![-1.0; m.len()];
    // a finite action moves the distribution and has a finite reward
    let r = sim.sample_step(&m, &a, &mut rng, &mut out);
    assert!(r.is_finite());
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        a[0] = bad;
        let mut out = vec![-1.0; m.len()];
        let r = sim.sample_step(&m, &a, &mut rng, &mut out);
        assert!(r.is_nan(), "reward {r} for action {bad}");
        assert_eq!(out, m, "the distribution stays where it is");
    }
}

/// The one rule, in every continuous-action simulator: a non-finite action coordinate leaves the
/// distribution where it is and makes the reward NaN (so a diverged learner shows it).
#[test]
fn every_continuous_simulator_has_the_one_nan_rule() {
    let m = Cyber::default_model();
    nan_rule(&Relaxed::new(&m).unwrap());
    nan_rule(&mfrl::population::RelaxedPopulationSimulator::new(&m, 100).unwrap());
    let sw = SwarmParams {
        n_p: 16,
        ..SwarmParams::default()
    }
    .build()
    .unwrap();
    nan_rule(&SwarmSim::new(sw.clone()));
    nan_rule(&mfrl::population::particles::ParticleSimulator::new(&sw, 200).unwrap());
}

/// `mfrl ddpg` whose run diverges (a loss ceiling below any loss) writes a report that says so,
/// with no figures, and exits 3 (the answer is flagged), not 2 (bad input).
#[test]
fn a_diverged_ddpg_command_reports_its_status() {
    let dir = std::env::temp_dir().join(format!("mfrl-diverged-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = dir.join("ddpg.toml");
    std::fs::write(
        &cfg,
        std::fs::read_to_string("configs/ddpg-cyber-quick.toml")
            .unwrap()
            .replace("episodes = 40", "episodes = 3\nmax_loss = 1e-300"),
    )
    .unwrap();
    let out = dir.join("run");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_mfrl"))
        .args(["ddpg", "--config", cfg.to_str().unwrap(), "--json", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(err.contains("diverged"), "{err}");
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["status"], "diverged");
    assert!(v["status_note"].as_str().unwrap().contains("critic loss"));
    assert!(v["final_values"].as_array().unwrap().is_empty());
    let _ = std::fs::remove_dir_all(&dir);
}
