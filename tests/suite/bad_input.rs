//! Bad input gets an error naming the parameter, its value and the allowed range; the CLI exits
//! with code 2 and prints no panic. One test per case.

use std::process::Command;

use mfrl::config::Config;
use mfrl::model::cyber::CyberParams;
use mfrl::simplex::SimplexGrid;

fn cli(args: &[&str]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_mfrl"))
        .args(args)
        .output()
        .expect("the binary runs");
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(!err.contains("panicked"), "panic: {err}");
    (out.status.code().unwrap_or(-1), err)
}

fn rejects(args: &[&str], needle: &str) {
    let (code, err) = cli(args);
    assert_eq!(code, 2, "{args:?}: {err}");
    assert!(err.contains(needle), "{args:?}: `{needle}` not in {err}");
}

#[test]
fn gamma_outside_unit_interval() {
    for g in [1.5, 0.0, 1.0, -0.2, f64::NAN] {
        let e = CyberParams {
            gamma: Some(g),
            ..CyberParams::default()
        }
        .build()
        .unwrap_err()
        .to_string();
        assert!(e.contains("gamma") && e.contains("(0, 1)"), "{e}");
    }
    rejects(
        &["solve", "--model", "cyber", "--grid", "6", "--gamma", "1.5"],
        "gamma",
    );
    rejects(&["solve", "--gamma", "NaN"], "gamma");
}

#[test]
fn negative_rate() {
    let e = CyberParams {
        beta_uu: -0.1,
        ..CyberParams::default()
    }
    .build()
    .unwrap_err()
    .to_string();
    assert!(e.contains("cyber.beta_uu") && e.contains("-0.1"), "{e}");
    let e = CyberParams {
        lambda: 0.0,
        ..CyberParams::default()
    }
    .build()
    .unwrap_err()
    .to_string();
    assert!(e.contains("cyber.lambda"), "{e}");
}

/// The Euler step is stochastic for Δt ≤ 1/max exit rate; with the defaults the largest exit
/// rate is DS's: v_H q_inf^D + β_DD + λ = 0.24 + 0.4 + 0.8 = 1.44, so Δt ≤ 0.694444.
#[test]
fn dt_too_large_names_the_largest_allowed() {
    let e = CyberParams {
        dt: 0.8,
        ..CyberParams::default()
    }
    .build()
    .unwrap_err()
    .to_string();
    assert!(e.contains("cyber.dt") && e.contains("0.694444"), "{e}");
    rejects(&["solve", "--dt", "0.8"], "0.694444");
    rejects(&["solve", "--dt", "-1"], "cyber.dt");
    // the exponential scheme has no such limit
    assert!(CyberParams {
        dt: 0.8,
        scheme: mfrl::model::cyber::Scheme::Expm,
        ..CyberParams::default()
    }
    .build()
    .is_ok());
}

#[test]
fn grid_zero() {
    let e = SimplexGrid::new(0, 4).unwrap_err().to_string();
    assert!(e.contains("grid.n") && e.contains("n ≥ 1"), "{e}");
    rejects(&["solve", "--grid", "0"], "grid.n");
}

#[test]
fn grid_too_large() {
    rejects(&["solve", "--grid", "100000"], "grid.n");
}

#[test]
fn distribution_off_the_simplex_or_nan() {
    let g = SimplexGrid::new(4, 4).unwrap();
    for mu in [
        vec![0.5, 0.5, 0.5, 0.0],
        vec![-0.1, 0.6, 0.3, 0.2],
        vec![f64::NAN, 0.0, 0.0, 1.0],
        vec![1.0, 0.0, 0.0],
    ] {
        let e = g.project_checked(&mu).unwrap_err().to_string();
        assert!(e.contains("mu"), "{e}");
    }
    rejects(&["rollout", "--init", "0.5,0.5,0.5,0"], "sum");
    rejects(&["rollout", "--init", "NaN,0,0,1"], "NaN");
    rejects(&["rollout", "--init", "a,b"], "init");
    rejects(&["rollout", "--init", "0.5,0.5"], "4 states");
}

#[test]
fn unknown_names() {
    rejects(&["solve", "--model", "nosuch"], "unknown model `nosuch`");
    rejects(&["solve", "--solver", "simplex"], "unknown solver");
    rejects(&["rollout", "--policy", "greedy"], "unknown policy");
    rejects(&["solve", "--scheme", "rk4"], "unknown scheme");
}

#[test]
fn malformed_toml() {
    let e = Config::from_toml("[cyber]\nlambda = \"fast\"\n", "x.toml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("malformed config x.toml"), "{e}");
    let e = Config::from_toml("[cyber]\nlamda = 0.8\n", "x.toml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("lamda"), "unknown fields are rejected: {e}");
    let dir = std::env::temp_dir().join(format!("mfrl-bad-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("bad.toml");
    std::fs::write(&f, "[cyber\n").unwrap();
    rejects(
        &["solve", "--config", f.to_str().unwrap()],
        "malformed config",
    );
    rejects(&["solve", "--config", "/nonexistent/x.toml"], "cannot read");
}

#[test]
fn bad_common_noise() {
    let t = "[cyber.common_noise]\nv_h = [0.3, 0.9]\nprob = [0.5, 0.6]\n";
    let e = Config::from_toml(t, "n.toml")
        .unwrap()
        .cyber
        .build()
        .unwrap_err()
        .to_string();
    assert!(e.contains("cyber.common_noise.prob"), "{e}");
    let t = "[cyber.common_noise]\nv_h = [0.3]\nprob = [0.5, 0.5]\n";
    let e = Config::from_toml(t, "n.toml")
        .unwrap()
        .cyber
        .build()
        .unwrap_err()
        .to_string();
    assert!(e.contains("length"), "{e}");
}

#[test]
fn negative_horizon() {
    rejects(&["rollout", "--horizon", "-1"], "horizon");
}
