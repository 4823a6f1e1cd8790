//! `--model-file` through the CLI: `solve --values all` and `--eval-noise` (contract and numbers),
//! the other subcommands on a model file, and bad model files (exit 2, the file and the key named,
//! nothing written).

use std::path::PathBuf;
use std::process::Command;

use serde_json::Value;

fn mfrl(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_mfrl"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn json(args: &[&str]) -> Value {
    let mut a = args.to_vec();
    a.push("--json");
    let (code, out, err) = mfrl(&a);
    assert_eq!(code, 0, "{args:?}: {err}");
    serde_json::from_str(&out).expect("one JSON object")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mfrl-cli-models-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap()
}

/// `--values all` lists every grid point with its value, per-state option indices and the chosen
/// parameters; `--eval-noise` with the model's own law gives back the values (the policy is
/// optimal for it), and under another law it is the value of a fixed policy, so it is at most the
/// optimum under that law (solved from a model file that declares that law) and at least the
/// worst of the constant policies there is not needed: it must be below the optimum at every point
/// and equal to it where the policy is also optimal for the other law.
#[test]
fn solve_values_all_and_eval_noise() {
    let n = 10;
    let own = json(&[
        "solve",
        "--model-file",
        "models/sis.toml",
        "--grid",
        "10",
        "--solver",
        "pi",
        "--values",
        "all",
        "--eval-noise",
        "0.1,0.8,0.1",
    ]);
    let table = own["table"].as_array().unwrap();
    assert_eq!(table.len(), n + 1, "|Š_10| on two states");
    for e in table {
        let p: Vec<f64> = e["point"].as_array().unwrap().iter().map(f).collect();
        assert_eq!(p.len(), 2);
        assert!((p[0] + p[1] - 1.0).abs() < 1e-15 && (p[0] * n as f64).fract() < 1e-9);
        let a = e["action"].as_array().unwrap();
        assert_eq!(a.len(), 2, "per-state option indices");
        assert!(a[0].as_u64().unwrap() < 5 && a[1].as_u64().unwrap() == 0);
        // the parameter is the option's value: S.u = option / 4
        let u = f(&e["params"]["S.u"]);
        assert_eq!(u, a[0].as_u64().unwrap() as f64 / 4.0);
        assert!(
            (f(&e["eval_value"]) - f(&e["value"])).abs() < 1e-10,
            "the model's own law: {e}"
        );
    }
    let other = json(&[
        "solve",
        "--model-file",
        "models/sis.toml",
        "--grid",
        "10",
        "--solver",
        "pi",
        "--values",
        "all",
        "--eval-noise",
        "0.4,0.2,0.4",
    ]);
    assert_eq!(other["eval_noise"].as_array().unwrap().len(), 3);
    // the same model with the other law declared, solved exactly
    let dir = tmp("eval");
    let text = std::fs::read_to_string("models/sis.toml")
        .unwrap()
        .replace("prob = [0.1, 0.8, 0.1]", "prob = [0.4, 0.2, 0.4]");
    let file = dir.join("sis-other.toml");
    std::fs::write(&file, text).unwrap();
    let best = json(&[
        "solve",
        "--model-file",
        file.to_str().unwrap(),
        "--grid",
        "10",
        "--solver",
        "pi",
        "--values",
        "all",
    ]);
    let mut strictly_worse = 0;
    for (e, b) in other["table"]
        .as_array()
        .unwrap()
        .iter()
        .zip(best["table"].as_array().unwrap())
    {
        assert_eq!(e["point"], b["point"]);
        let (ev, bv) = (f(&e["eval_value"]), f(&b["value"]));
        assert!(
            ev <= bv + 1e-10,
            "a fixed policy beats the optimum at {}: {ev} > {bv}",
            e["point"]
        );
        if ev < bv - 1e-6 {
            strictly_worse += 1;
        }
        // and the nominal values are unchanged by --eval-noise
    }
    assert!(
        strictly_worse > 0,
        "the nominal policy is not optimal for the other law"
    );
    for (a, b) in own["table"]
        .as_array()
        .unwrap()
        .iter()
        .zip(other["table"].as_array().unwrap())
    {
        assert_eq!(a["value"], b["value"]);
    }
    let pts = other["points"].as_array().unwrap();
    assert!(pts.iter().all(|p| p["eval_value"].is_number()));
}

/// The other subcommands take a model file: reference, rollout (with `--eval-noise`), mfq, check
/// theorem2 and corollary3, on the model's own two states.
#[test]
fn every_command_takes_a_model_file() {
    let m = ["--model-file", "models/sis.toml"];
    let r = json(&[&["reference"][..], &m].concat());
    let p0 = &r["points"][0];
    assert_eq!(p0["init"].as_array().unwrap().len(), 2);
    assert!(f(&p0["bound"]) > 0.0 && f(&p0["bound"]) < 0.05);
    let ro = json(
        &[
            &[
                "rollout",
                "--policy",
                "projected",
                "--grid",
                "10",
                "--horizon",
                "5",
                "--init",
                "0.9,0.1",
                "--eval-noise",
                "0.3,0.4,0.3",
            ][..],
            &m,
        ]
        .concat(),
    );
    assert_eq!(ro["flow"].as_array().unwrap().len(), 6);
    assert!(f(&ro["eval_value"]).is_finite() && f(&ro["nominal_value"]).is_finite());
    let q = json(
        &[
            &["mfq", "--grid", "6", "--kappa", "0.75", "--episodes", "100"][..],
            &m,
        ]
        .concat(),
    );
    assert!(f(&q["eps"]).is_finite() && q["updates"].as_u64().unwrap() > 0);
    let t = json(
        &[
            &[
                "check",
                "theorem2",
                "--grid",
                "4",
                "--kappa",
                "0.75",
                "--episodes",
                "100",
            ][..],
            &m,
        ]
        .concat(),
    );
    assert!(f(&t["lhs"]).is_finite() && f(&t["eps_prime"]) > 0.0);
    assert_eq!(
        t["constants"]["L_Phi"]["label"], "certified",
        "{}",
        t["constants"]["L_Phi"]
    );
    let c = json(
        &[
            &[
                "check",
                "corollary3",
                "--grid",
                "4",
                "--kappa",
                "0.75",
                "--episodes",
                "100",
                "--tau",
                "1",
            ][..],
            &m,
        ]
        .concat(),
    );
    assert_eq!(c["taus"].as_array().unwrap().len(), 1);
}

/// A bad model file is exit 2 with the file and the key named, and nothing is written.
#[test]
fn bad_model_files_exit_2() {
    let dir = tmp("bad");
    let good = std::fs::read_to_string("models/sis.toml").unwrap();
    let cases = [
        (
            "parse",
            good.replace(
                "beta*mu.I*mu.S*a.S.u, 0, 1)\"\nnext.S",
                "beta*mu.I*)*mu.S*a.S.u, 0, 1)\"\nnext.S",
            ),
            vec!["dynamics.next.I", "column"],
        ),
        (
            "name",
            good.replace("keep*mu.I + beta", "kep*mu.I + beta"),
            vec!["kep", "dynamics.next.I"],
        ),
        (
            "prob",
            good.replace("prob = [0.1, 0.8, 0.1]", "prob = [0.1, 0.8, 0.2]"),
            vec!["noise.prob"],
        ),
    ];
    for (name, text, needles) in cases {
        let file = dir.join(format!("{name}.toml"));
        std::fs::write(&file, &text).unwrap();
        let out = dir.join(format!("out-{name}"));
        for cmd in [
            vec!["solve", "--grid", "4"],
            vec!["mfq", "--grid", "4", "--kappa", "0.75", "--episodes", "10"],
            vec![
                "bench-learners",
                "--suite",
                "quick",
                "--out",
                out.to_str().unwrap(),
            ],
        ] {
            let mut args = cmd.clone();
            args.extend(["--model-file", file.to_str().unwrap()]);
            let (code, _, err) = mfrl(&args);
            assert_eq!(code, 2, "{name} {cmd:?}: {err}");
            assert!(err.contains(&format!("{name}.toml")), "{name}: {err}");
            for n in &needles {
                assert!(err.contains(n), "{name} {cmd:?}: no {n:?} in {err}");
            }
            assert!(!err.contains("panicked"), "{err}");
        }
        assert!(
            !out.exists(),
            "{name}: bench-learners wrote before checking the file"
        );
    }
    let (code, _, err) = mfrl(&["solve", "--model-file", "no/such.toml", "--grid", "4"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("no/such.toml"), "{err}");
    let (code, _, err) = mfrl(&[
        "ddpg",
        "--model-file",
        "models/sis.toml",
        "--out",
        dir.join("d").to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "ddpg refuses model files: {err}");
}
