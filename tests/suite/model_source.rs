//! The one model source on the command line: `--model random:SEED[:D]` is the seeded random model
//! of the sweep and the suites (the same bits as building it in Rust), and what does not apply to
//! it is refused with exit 2.

use std::process::Command;

use mfrl::exact::solve::{solve_with, SolveOptions};
use mfrl::exact::SolverName;
use mfrl::model::random::RandomModel;
use mfrl::model::MeanFieldModel;

fn mfrl(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_mfrl"))
        .args(args)
        .output()
        .unwrap()
}

/// `solve --model random:2:4 --gamma 0.7` prints the values of RandomModel::new(2, 4, 0.7, false)
/// solved in Rust, bit for bit.
#[test]
fn random_models_from_the_command_line_are_the_library_ones() {
    let o = mfrl(&[
        "solve",
        "--model",
        "random:2:4",
        "--gamma",
        "0.7",
        "--grid",
        "3",
        "--solver",
        "pi",
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let m = RandomModel::new(2, 4, 0.7, false).unwrap();
    let rep = solve_with(
        &m,
        3,
        &[SolverName::Pi],
        &m.standard_starts(),
        &SolveOptions::default(),
    )
    .unwrap();
    let got: Vec<f64> = v["points"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["value"].as_f64().unwrap())
        .collect();
    let want: Vec<f64> = rep.points.iter().map(|p| p.value).collect();
    assert_eq!(got, want);
    assert_eq!(v["gamma"].as_f64().unwrap(), 0.7);
}

#[test]
fn what_does_not_apply_to_a_random_model_is_refused() {
    for (args, word) in [
        (vec!["solve", "--model", "random:1:9"], "model"),
        (vec!["solve", "--model", "random:1:3", "--dt", "0.1"], "dt"),
        (
            vec!["solve", "--model", "random:1:3", "--gamma", "1.5"],
            "gamma",
        ),
        (vec!["solve", "--model", "x.toml"], "--model-file"),
        (
            vec!["ddpg", "--model", "random:1:3", "--out", "/nonexistent/x"],
            "random",
        ),
    ] {
        let o = mfrl(&args);
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
        assert!(e.contains(word), "{args:?}: {e}");
    }
}
