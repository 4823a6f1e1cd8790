//! Every plot the crate draws, rendered once: each SVG contains its title, its axis labels, the
//! names of its data series and, on log axes, decade tick labels (the structure, not the pixels).
//! The sweep's plots are checked in tests/suite/sweep.rs, the population's in tests/suite/population.rs.

use std::path::{Path, PathBuf};
use std::process::Command;

fn mfrl(args: &[&str]) {
    let o = Command::new(env!("CARGO_BIN_EXE_mfrl"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

fn texts(path: &Path) -> Vec<String> {
    let s = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut out = Vec::new();
    let mut rest = s.as_str();
    while let Some(i) = rest.find("<text") {
        let after = &rest[i..];
        let open = after.find('>').unwrap() + 1;
        let close = after.find("</text>").unwrap();
        out.push(after[open..close].trim().replace("&apos;", "'"));
        rest = &after[close..];
    }
    out
}

fn has(path: &Path, wanted: &[&str]) {
    let t = texts(path);
    for w in wanted {
        assert!(
            t.iter().any(|x| x.contains(w)),
            "{}: no text {w:?} in {t:?}",
            path.display()
        );
    }
    // no tick label that is rounding noise
    assert!(
        !t.iter().any(|x| x.contains("e-17") || x.contains("e-16")),
        "{t:?}"
    );
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mfrl-plots-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn ergodic_plot() {
    let d = tmp("ergodic");
    mfrl(&["ergodic", "--grid", "64", "--out", d.to_str().unwrap()]);
    has(
        &d.join("ergodic.svg"),
        &[
            "against the explicit solution",
            "x (position on the torus)",
            "density m(x); velocity a(x)",
        ],
    );
}

// About 20 s on 2 cores: the whole quick suite of bench-learners runs, since its figures are the
// subject.
#[test]
fn bench_learners_plots() {
    let d = tmp("bench");
    mfrl(&[
        "bench-learners",
        "--suite",
        "quick",
        "--out",
        d.to_str().unwrap(),
    ]);
    let f = d.join("policy_gap_cyber.svg");
    has(
        &f,
        &[
            "policy gap against simulator calls",
            "simulator calls",
            "policy gap V* − V^π",
            "mfq-projected",
            "10²",
        ],
    );
    // a marker per (learner, budget) point
    let s = std::fs::read_to_string(&f).unwrap();
    assert!(s.matches("<circle").count() >= 9);
}

#[test]
fn ddpg_plots() {
    let d = tmp("ddpg");
    mfrl(&[
        "ddpg",
        "--model",
        "cyber",
        "--config",
        "configs/ddpg-cyber-quick.toml",
        "--out",
        d.to_str().unwrap(),
    ]);
    has(
        &d.join("flow_0.svg"),
        &["DDPG control from", "μ_t(x)", "DI", "DS", "UI", "US"],
    );
    has(
        &d.join("training_return.svg"),
        &["discounted return", "episode", "return"],
    );
    has(
        &d.join("training_loss.svg"),
        &["critic loss", "episode", "10⁻"],
    );
}
