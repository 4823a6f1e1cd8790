//! The CLI contract: field names and shapes of `solve`, `reference`, `rollout`
//! and `paper-checks`, and that the numbers printed are the library's.

use std::process::Command;

use serde_json::Value;

fn json(args: &[&str]) -> Value {
    let out = Command::new(env!("CARGO_BIN_EXE_mfrl"))
        .args(args)
        .arg("--json")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object")
}

#[test]
fn solve_contract() {
    let o = json(&[
        "solve", "--model", "cyber", "--grid", "6", "--solver", "all",
    ]);
    assert_eq!(o["grid"]["n"], 6);
    assert_eq!(o["grid"]["size"], 84); // C(9, 3)
    assert!((o["grid"]["eps_s"].as_f64().unwrap() - 1.0 / 6.0).abs() < 1e-15);
    assert!((o["gamma"].as_f64().unwrap() - 0.5f64.powf(0.2)).abs() < 1e-15);
    for s in ["vi", "pi", "lp"] {
        let e = &o["solvers"][s];
        assert!(e["iterations"].as_u64().unwrap() > 0);
        assert!(e["residual"].as_f64().unwrap() < 1e-9);
        assert!(e["seconds"].as_f64().is_some());
    }
    assert!(o["max_disagreement"].as_f64().unwrap() < 1e-8);
    // one solver: no disagreement was computed, so it is null, not 0
    let one = json(&["solve", "--model", "cyber", "--grid", "6", "--solver", "pi"]);
    assert!(
        one["max_disagreement"].is_null(),
        "{}",
        one["max_disagreement"]
    );
    assert!(one.as_object().unwrap().contains_key("max_disagreement"));
    assert!(one["checks"].get("max_disagreement").is_none());
    let pts = o["points"].as_array().unwrap();
    assert_eq!(pts.len(), 3);
    assert_eq!(pts[0]["init"].as_array().unwrap().len(), 4);
    assert_eq!(pts[0]["action"].as_array().unwrap().len(), 4);
    // from the vertex US nobody is infected or defended yet and the projection on Š_6 holds μ at
    // the vertex (a step moves 0.036 of the mass, less than half a cell), so V̌ = 0 exactly.
    assert!(pts[2]["value"].as_f64().unwrap().abs() < 1e-12);
}

#[test]
fn reference_contract() {
    let dir = std::env::temp_dir().join(format!("mfrl-ref-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = dir.join("ref.toml");
    std::fs::write(
        &cfg,
        "[reference]\nfine_grid = 16\nsample_grid = 4\nsample_random = 50\n",
    )
    .unwrap();
    let o = json(&[
        "reference",
        "--model",
        "cyber",
        "--config",
        cfg.to_str().unwrap(),
    ]);
    // the numbers printed are the library's for the same settings
    let settings = mfrl::exact::reference::ReferenceSettings {
        fine_grid: 16,
        sample_grid: 4,
        sample_random: 50,
        ..Default::default()
    };
    let m = mfrl::model::cyber::Cyber::default_model();
    let r = mfrl::exact::reference::Reference::build(&m, &settings).unwrap();
    for p in o["points"].as_array().unwrap() {
        let init: Vec<f64> = p["init"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        assert_eq!(
            p["value"].as_f64().unwrap().to_bits(),
            r.value(&init).0.to_bits()
        );
        assert!(p["bound"].as_f64().unwrap() < 1e-9);
        assert_eq!(p["action"].as_array().unwrap().len(), 4);
    }
    // regression pin (proofs/reference.md R2, measured with the default reference): V*(0,0,0,1)
    assert!((o["points"][2]["value"].as_f64().unwrap() + 0.1263489758).abs() < 1e-9);
}

#[test]
fn rollout_contract() {
    let o = json(&[
        "rollout",
        "--model",
        "cyber",
        "--policy",
        "projected",
        "--grid",
        "10",
        "--init",
        "0.25,0.25,0.25,0.25",
        "--horizon",
        "2",
    ]);
    let flow = o["flow"].as_array().unwrap();
    assert_eq!(flow.len(), 11); // t = 0, 0.2, …, 2
    for m in flow {
        let s: f64 = m
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .sum();
        assert!((s - 1.0).abs() < 1e-12);
    }
    // the printed value is Σ_t γ^t f̃(μ_t) along the printed flow (f̃ independent of the action)
    let g = 0.5f64.powf(0.2);
    let want: f64 = flow
        .iter()
        .take(flow.len() - 1)
        .enumerate()
        .map(|(t, m)| {
            let m: Vec<f64> = m
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect();
            -0.2 * g.powi(t as i32) * (0.3 * (m[0] + m[1]) + 0.5 * (m[0] + m[2]))
        })
        .sum();
    assert!((o["value"].as_f64().unwrap() - want).abs() < 1e-15);
}

// The quick paper checks through the CLI, four of them (`--only`; about 3 s): the report, the one
// known failing finding, a rerun's reuse and the DDPG checkpoints are what it checks. Every check
// runs in-process in `paper_checks/` (until stop 36 this test ran all eight again, 15 to 30 s).
#[test]
fn paper_checks_writes_reports() {
    let dir = std::env::temp_dir().join(format!("mfrl-pc-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let only = "cyber_mu10,corollary3,cyber_stationary,cyber_ddpg";
    let args = ["paper-checks", "--quick", "--only", only, "--out"];
    let o = json(&[&args[..], &[dir.to_str().unwrap()]].concat());
    // in report order, whatever the order given
    let names: Vec<&str> = o["checks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["name"].as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        ["cyber_stationary", "cyber_mu10", "corollary3", "cyber_ddpg"]
    );
    // one known finding fails (the paper's μ_10 is the limit, not the flow at t = 10:
    // proofs/cyber_stationary.md C2); the other checks pass
    assert_eq!(o["failed"], 1, "{o}");
    let failing: Vec<&Value> = o["checks"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["pass"] == false)
        .collect();
    assert_eq!(failing[0]["name"], "cyber_mu10");
    assert!(dir.join("report.json").exists());
    // the report names what `--only` left out
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(
        md.contains("Not run here (`--only`): swarm_ergodic, theorem2, population, swarm_ddpg."),
        "{md}"
    );
    // each check was written as it finished; a rerun reuses them (here: a marked result is kept)
    let saved = dir.join("checks").join("corollary3.json");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&saved).unwrap()).unwrap();
    v["result"]["ours"] = "reused".into();
    std::fs::write(&saved, v.to_string()).unwrap();
    let o = json(&[&args[..], &[dir.to_str().unwrap()]].concat());
    let c3 = o["checks"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == "corollary3")
        .unwrap()
        .clone();
    assert_eq!(c3["ours"], "reused");
    // a check that is not one is refused, naming the flag and the list, before anything is written
    let bad = std::env::temp_dir().join(format!("mfrl-pc-bad-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&bad);
    let out = Command::new(env!("CARGO_BIN_EXE_mfrl"))
        .args([
            "paper-checks",
            "--quick",
            "--only",
            "theorem2,nope",
            "--out",
        ])
        .arg(&bad)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--only") && err.contains("nope") && err.contains("swarm_ddpg"),
        "{err}"
    );
    assert!(!bad.exists(), "a refused run made its folder");
    // the DDPG checks' checkpoints are there for a killed run to resume from
    assert!(dir.join("work/cyber_ddpg/state.json").exists());
}

#[test]
fn ergodic_contract() {
    let dir = std::env::temp_dir().join(format!("mfrl-erg-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let o = json(&["ergodic", "--grid", "32", "--out", dir.to_str().unwrap()]);
    assert!(
        dir.join("run.json").exists(),
        "every --out run writes run.json"
    );
    assert_eq!(o["status"], "Solved");
    for f in [
        "iterations",
        "seconds",
        "value",
        "hjb_constant",
        "max_err_m",
        "max_err_a",
    ] {
        assert!(o[f].as_f64().is_some(), "{f}");
    }
    for f in ["density.csv", "control.csv", "ergodic.svg", "run.json"] {
        assert!(dir.join(f).exists(), "{f}");
    }
    let o = json(&["ergodic", "--grid", "32", "--scheme", "upwind"]);
    assert_eq!(o["scheme"], "upwind");
}

#[test]
fn swarm_rollout_contract() {
    let o = json(&[
        "rollout",
        "--model",
        "swarm",
        "--policy",
        "ergodic",
        "--init",
        "gaussian:0.5,0.1",
        "--horizon",
        "1",
    ]);
    let flow = o["flow"].as_array().unwrap();
    assert_eq!(flow.len(), 101); // Δt = 0.01
    assert!(o["value"].as_f64().is_some());
    let d = o["distance_l1"].as_array().unwrap();
    assert!(
        d.last().unwrap().as_f64().unwrap() < 1e-6,
        "the flow reaches the solver's density"
    );
}

#[test]
fn swarm_bad_input_exits_2() {
    for args in [
        vec!["ergodic", "--grid", "2"],
        vec!["ergodic", "--scheme", "left"],
        vec!["rollout", "--model", "swarm", "--init", "gaussian:0.5,-1"],
        vec!["rollout", "--model", "swarm", "--init", "uniform"],
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_mfrl"))
            .args(&args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(!err.contains("panicked"));
    }
}

fn tmpdir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("mfrl-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// `bench-learners --suite quick`: the JSON rows carry every figure with its interval, the files are
/// written, `run.json` records the run, and a rerun resumes (runs nothing new, same rows).
#[test]
fn bench_learners_quick_contract_and_resume() {
    let dir = tmpdir("bench");
    let o = json(&[
        "bench-learners",
        "--suite",
        "quick",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let rows = o["rows"].as_array().unwrap();
    assert!(rows.len() >= 15, "{} rows", rows.len());
    for r in rows {
        for f in [
            "model",
            "learner",
            "seeds",
            "calls",
            "seconds",
            "q_error",
            "policy_gap_abs",
            "policy_gap_rel",
            "policy_gap_abs_ci95",
            "policy_gap_rel_ci95",
            "q_error_ci95",
            "reference_bound",
        ] {
            assert!(r.get(f).is_some(), "{f} in {r}");
        }
        // a tabular learner has a q_error, the others null
        let tabular = r["learner"].as_str().unwrap().starts_with("mfq");
        assert_eq!(r["q_error"].is_number(), tabular, "{r}");
    }
    for f in [
        "results.jsonl",
        "results.csv",
        "report.md",
        "policy_gap_cyber.svg",
        "run.json",
    ] {
        assert!(dir.join(f).exists(), "{f}");
    }
    let info: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("run.json")).unwrap()).unwrap();
    assert_eq!(info["status"], "ok");
    assert_eq!(info["version"], env!("CARGO_PKG_VERSION"));
    assert!(info["cpu_features"].is_array() && info["finished"].is_number());
    let again = json(&[
        "bench-learners",
        "--suite",
        "quick",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(again["ran"], 0);
    assert_eq!(again["rows"], o["rows"]);
}

/// One rule for every subcommand: defaults < config file < flags. A file naming the swarm loses to
/// an explicit `--model cyber`, and a file's γ loses to `--gamma`.
#[test]
fn command_line_wins_over_the_config_file() {
    let dir = tmpdir("precedence");
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("c.toml");
    std::fs::write(&f, "model = \"swarm\"\n[cyber]\ngamma = 0.5\n").unwrap();
    let o = json(&[
        "solve",
        "--model",
        "cyber",
        "--config",
        f.to_str().unwrap(),
        "--grid",
        "3",
        "--solver",
        "pi",
    ]);
    assert!(
        (o["gamma"].as_f64().unwrap() - 0.5).abs() < 1e-15,
        "the file's γ applies"
    );
    let o = json(&[
        "solve",
        "--model",
        "cyber",
        "--config",
        f.to_str().unwrap(),
        "--grid",
        "3",
        "--solver",
        "pi",
        "--gamma",
        "0.9",
    ]);
    assert!(
        (o["gamma"].as_f64().unwrap() - 0.9).abs() < 1e-15,
        "the flag's γ wins"
    );
    // without --model, the file's swarm is the model, and solve says it needs a finite model
    let out = Command::new(env!("CARGO_BIN_EXE_mfrl"))
        .args(["solve", "--config", f.to_str().unwrap(), "--grid", "3"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("finite model"));
}

/// `check theorem2 --learner` takes a built-in tabular learner, and refuses one without a table.
/// On the sweeps' small reference (Š_16, rollouts truncated at 1e-6): about 5.2 s alone, where the
/// default one took 11.9 s.
#[test]
fn check_takes_a_learner() {
    let cfg = std::env::temp_dir().join(format!("mfrl-cli-small-ref-{}.toml", std::process::id()));
    std::fs::write(
        &cfg,
        "[reference]\ntruncation = 1e-6\nfine_grid = 16\nsample_grid = 4\nsample_random = 40\n",
    )
    .unwrap();
    let o = json(&[
        "check",
        "theorem2",
        "--config",
        cfg.to_str().unwrap(),
        "--grid",
        "3",
        "--episodes",
        "20",
        "--learner",
        "mfq-interpolated",
        "--sample",
        "10",
    ]);
    assert_eq!(o["learner"], "mfq-interpolated");
    assert!(o["steps"]
        .as_array()
        .unwrap()
        .iter()
        .all(|s| s["id"].is_string()));
    let out = Command::new(env!("CARGO_BIN_EXE_mfrl"))
        .args(["check", "theorem2", "--grid", "3", "--learner", "random"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("Q-table"));
}
