//! A fuzz test of the CLI's numeric flags: for each flag, each value out of its documented range
//! (0, negative, NaN, ±∞, 10³⁰⁰, 10⁻³⁰⁰ where they are out, just past an edge) must exit 2 with a
//! message naming the flag's parameter, and each value in range (the edges just inside, a typical
//! value) must exit 0 — never 3, a signal, a panic or a hang. Values are passed as `--flag=VALUE`
//! so that a negative number reaches the parser of the flag instead of reading as another flag,
//! and the flag under test is never also in the base (a duplicated flag is refused by the argument
//! parser before any range is checked). The in-range runs are small (grids of 1–4, a few episodes,
//! γ = 0.5 for the theorem checks); the runs that need seconds whatever their flags (a sweep
//! shard, bench-learners) are exercised in range by tests/suite/sweep.rs and tests/suite/suites.rs
//! and only their refusals are here. The cases are a fixed list, so the test cannot pass or fail
//! by chance.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("mfrl-fuzz-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A run's exit code (None for a signal or a kill), its stderr, and whether it was killed.
type Outcome = (Option<i32>, String, bool);

/// Runs the binary with `args`, killing it after `limit`.
fn run(args: &[String], limit: Duration) -> Outcome {
    let mut child = Command::new(env!("CARGO_BIN_EXE_mfrl"))
        .args(args)
        .arg("--json")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            let mut err = String::new();
            use std::io::Read;
            child
                .stderr
                .take()
                .unwrap()
                .read_to_string(&mut err)
                .unwrap();
            return (status.code(), err, false);
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            return (None, String::new(), true);
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// One flag: the base command (without the flag), the values out of range (exit 2, the message
/// names one of `names`) and in range (exit 0).
struct Case {
    base: Vec<String>,
    flag: &'static str,
    bad: &'static [&'static str],
    good: &'static [&'static str],
    names: &'static [&'static str],
}

/// `base` followed by the `defaults` (flag, value) pairs other than `flag`.
fn with(base: &[&str], defaults: &[(&str, &str)], flag: &str) -> Vec<String> {
    let mut v: Vec<String> = base.iter().map(|s| s.to_string()).collect();
    for (k, x) in defaults {
        if *k != flag {
            v.push(k.to_string());
            v.push(x.to_string());
        }
    }
    v
}

fn cases(q: &str, ddpg: &str) -> Vec<Case> {
    let mut v = Vec::new();
    let mut add = |base: &[&str],
                   defaults: &[(&str, &str)],
                   flag: &'static str,
                   bad: &'static [&'static str],
                   good: &'static [&'static str],
                   names: &'static [&'static str]| {
        v.push(Case {
            base: with(base, defaults, flag),
            flag,
            bad,
            good,
            names,
        })
    };
    // the allowed ranges are those the error messages and the README give: γ ∈ (0, 1), Δt > 0 with
    // the Euler bound 1/1.44 on cyber and γ = 0.5^Δt in (0, 1), κ ∈ (½, 1), ε ∈ [0, 1], counts ≥ 1
    // (grids, episodes, paths, sub-steps, agents ≤ 2⁵⁰, particles ≤ 2³⁴), ergodic N ∈ [3, 65 536]
    // (conic) or [3, 2²⁰] (Newton), a grid whose tables fit in memory
    let solve = ["solve", "--solver", "pi"];
    let sd = [("--grid", "4")];
    add(
        &solve,
        &sd,
        "--grid",
        &[
            "0",
            "-1",
            "1e300",
            "NaN",
            "18446744073709551616",
            "2.5",
            "100000",
        ],
        &["1", "3"],
        &["grid"],
    );
    add(
        &solve,
        &sd,
        "--dt",
        &["0", "-0.5", "NaN", "inf", "-inf", "1e300", "0.7", "1e-300"],
        &["0.5", "0.694"],
        &["dt"],
    );
    add(
        &solve,
        &sd,
        "--gamma",
        &["0", "-0.5", "NaN", "inf", "-inf", "1", "1.000001", "1e300"],
        &["1e-300", "0.5", "0.999"],
        &["gamma"],
    );
    add(
        &["reference", "--config", q],
        &[("--grid", "3")],
        "--gamma",
        &["0", "1", "NaN", "-inf"],
        &["0.5"],
        &["gamma"],
    );
    add(
        &["reference", "--config", q],
        &[],
        "--grid",
        &["0", "-1", "NaN"],
        &["2"],
        &["grid"],
    );
    let roll = ["rollout", "--policy", "projected"];
    let rd = [("--grid", "4"), ("--horizon", "2")];
    add(
        &roll,
        &rd,
        "--horizon",
        &["-0.5", "NaN", "inf", "1e300"],
        &["0", "0.2", "2"],
        &["horizon"],
    );
    add(&roll, &rd, "--grid", &["0", "NaN"], &["3"], &["grid"]);
    add(
        &roll,
        &rd,
        "--dt",
        &["0", "-0.5", "NaN", "inf", "1e300", "1e-300"],
        &["0.5"],
        &["dt"],
    );
    add(
        &roll,
        &rd,
        "--init",
        &[
            "NaN,0,0,1",
            "inf,0,0,0",
            "-1,1,0.5,0.5",
            "0.5,0.5",
            "0,0,0,0",
            "1e300,0,0,0",
        ],
        &["0.25,0.25,0.25,0.25", "1,0,0,0"],
        &["init"],
    );
    let swarm = ["rollout", "--model", "swarm"];
    let wd = [("--horizon", "0.1")];
    add(
        &swarm,
        &wd,
        "--horizon",
        &["-0.5", "NaN", "inf"],
        &["0", "0.1"],
        &["horizon"],
    );
    add(
        &swarm,
        &wd,
        "--dt",
        &["0", "NaN", "inf", "1e300"],
        &["0.01"],
        &["dt"],
    );
    add(
        &swarm,
        &wd,
        "--gamma",
        &["0", "1", "NaN"],
        &["0.5"],
        &["gamma"],
    );
    add(
        &swarm,
        &wd,
        "--init",
        &[
            "gaussian:NaN,0.1",
            "gaussian:0.5,0",
            "gaussian:0.5,-1",
            "gaussian:inf,1e300",
        ],
        &["gaussian:0.5,0.1", "ergodic"],
        &["init"],
    );
    add(
        &["ergodic"],
        &[],
        "--grid",
        &["0", "2", "65537", "-1", "NaN"],
        &["3", "64"],
        &["grid"],
    );
    add(
        &["ergodic", "--method", "newton"],
        &[],
        "--grid",
        &["2", "1048577", "NaN"],
        &["4", "1024"],
        &["grid"],
    );
    add(
        &["ergodic", "--grid", "16"],
        &[],
        "--discounted",
        &["0", "1", "NaN", "inf", "-0.5", "1e300"],
        &["0.5", "0.5,0.9"],
        &["discount"],
    );
    let mfq = ["mfq", "--config", q];
    let md = [("--grid", "3"), ("--episodes", "5"), ("--gap-sample", "2")];
    add(
        &mfq,
        &md,
        "--kappa",
        &["0.5", "1", "0", "NaN", "inf", "-inf", "1e300"],
        &["0.5000001", "0.75", "0.9999999"],
        &["kappa"],
    );
    add(
        &mfq,
        &md,
        "--episodes",
        &["0", "-1", "NaN", "1e300"],
        &["1", "3"],
        &["episodes"],
    );
    add(
        &mfq,
        &md,
        "--epsilon",
        &["-0.5", "1.000001", "NaN", "inf", "1e300"],
        &["0", "0.3", "1"],
        &["epsilon"],
    );
    add(
        &mfq,
        &md,
        "--grid",
        &["0", "-1", "NaN"],
        &["1", "2"],
        &["grid"],
    );
    add(
        &mfq,
        &md,
        "--gap-sample",
        &["-1", "NaN"],
        &["0", "1"],
        &["gap-sample"],
    );
    add(
        &mfq,
        &md,
        "--seed",
        &["-1", "NaN", "18446744073709551616"],
        &["0", "7"],
        &["seed"],
    );
    add(
        &mfq,
        &md,
        "--gamma",
        &["0", "1", "NaN"],
        &["0.5", "1e-300"],
        &["gamma"],
    );
    add(
        &["mfq", "--config", q, "--visit", "trajectory"],
        &md,
        "--restart",
        &["0", "-1", "NaN"],
        &["1", "7"],
        &["restart"],
    );
    // the theorem checks: one in-range run with every flag at an in-range value (below), since a
    // check takes about a second even on Š_1
    let check = ["check", "theorem2", "--config", q];
    let cd = [
        ("--grid", "1"),
        ("--episodes", "1"),
        ("--sample", "0"),
        ("--gamma", "0.5"),
    ];
    add(
        &check,
        &cd,
        "--kappa",
        &["0.5", "1", "NaN", "inf"],
        &[],
        &["kappa"],
    );
    add(&check, &cd, "--grid", &["0", "NaN"], &[], &["grid"]);
    add(
        &check,
        &cd,
        "--episodes",
        &["0", "-1", "NaN"],
        &[],
        &["episodes"],
    );
    add(&check, &cd, "--sample", &["-1", "NaN"], &[], &["sample"]);
    add(&check, &cd, "--gamma", &["0", "1", "NaN"], &[], &["gamma"]);
    add(
        &["check", "corollary3", "--config", q],
        &cd,
        "--tau",
        &["0", "-1", "NaN", "inf"],
        &["1", "0.1,1,10"],
        &["tau"],
    );
    let pop = ["population", "--policy", "constant:3"];
    let pd = [("--agents", "10,100"), ("--paths", "2"), ("--horizon", "1")];
    add(
        &pop,
        &pd,
        "--horizon",
        &["-0.5", "NaN", "inf", "1e300"],
        &["0", "1"],
        &["horizon"],
    );
    add(
        &pop,
        &pd,
        "--paths",
        &["0", "-1", "NaN"],
        &["1", "3"],
        &["paths"],
    );
    add(&pop, &pd, "--seed", &["-1", "NaN"], &["0"], &["seed"]);
    add(
        &pop,
        &pd,
        "--agents",
        &["0", "-1", "NaN", "1125899906842625", "5,", ""],
        &["1", "1125899906842624"],
        &["agents"],
    );
    let part = ["population", "--model", "swarm"];
    let qd = [
        ("--agents", "10,100"),
        ("--paths", "2"),
        ("--horizon", "0.1"),
    ];
    add(
        &part,
        &qd,
        "--horizon",
        &["NaN", "-0.5"],
        &["0.1"],
        &["horizon"],
    );
    add(
        &part,
        &qd,
        "--substeps",
        &["0", "-1", "NaN"],
        &["1", "4"],
        &["substeps"],
    );
    add(
        &part,
        &qd,
        "--agents",
        &["0", "NaN", "17179869185"],
        &["10"],
        &["agents"],
    );
    add(
        &part,
        &qd,
        "--particle-scheme",
        &["rk4", ""],
        &["heun", "euler"],
        &["particle-scheme"],
    );
    add(
        &part,
        &qd,
        "--init",
        &["gaussian:0.5,0", "gaussian:NaN,0.1", "x"],
        &["ergodic"],
        &["init"],
    );
    add(
        &["ddpg", "--config", ddpg],
        &[],
        "--stop-after",
        &["-1", "NaN", "1e300"],
        &["1"],
        &["stop-after"],
    );
    let bench = ["bench-learners", "--suite", "quick", "--learners", "random"];
    add(
        &bench,
        &[],
        "--budget",
        &["0", "-1", "NaN", "1e300"],
        &[],
        &["budget"],
    );
    add(
        &bench,
        &[("--budget", "100")],
        "--seeds",
        &["0", "-1", "NaN"],
        &[],
        &["seeds"],
    );
    add(
        &bench,
        &[("--budget", "100"), ("--seeds", "1")],
        "--population",
        &["0", "-1", "NaN", "17179869185", "5,", ""],
        &[],
        &["agents"],
    );
    add(
        &["sweep", "--config", "configs/sweep-small.toml"],
        &[],
        "--shard",
        &["0/2", "3/2", "1/0", "-1/2", "NaN/2", "1e300/1", "x"],
        &[],
        &["shard"],
    );
    v
}

#[test]
fn every_numeric_flag_refuses_out_of_range_and_runs_in_range() {
    let dir = tmp("cfg");
    let quick = dir.join("quick.toml");
    std::fs::write(
        &quick,
        "[reference]\ntruncation = 1e-6\nfine_grid = 8\nsample_grid = 3\nsample_random = 10\nmc_paths = 4\n",
    )
    .unwrap();
    let ddpg = dir.join("ddpg.toml");
    std::fs::write(
        &ddpg,
        "model = \"cyber\"\n[ddpg]\nepisodes = 2\nsteps = 10\nhidden = [8, 8]\nbuffer = 100\n[reference]\ntruncation = 1e-6\nfine_grid = 8\nsample_grid = 3\nsample_random = 10\n",
    )
    .unwrap();
    let q = quick.to_str().unwrap();
    // every run: its arguments, the exit code it must give, and the names one of which its
    // message must hold (for exit 2)
    let mut all: Vec<(Vec<String>, i32, &[&str])> = Vec::new();
    for c in cases(q, ddpg.to_str().unwrap()) {
        for (vals, code) in [(c.bad, 2), (c.good, 0)] {
            for val in vals {
                let mut args = c.base.clone();
                args.push(format!("{}={val}", c.flag));
                if matches!(c.base[0].as_str(), "ddpg" | "bench-learners" | "sweep") {
                    args.push("--out".into());
                    args.push(tmp(&format!("out-{}", all.len())).to_str().unwrap().into());
                }
                all.push((args, code, c.names));
            }
        }
    }
    // the theorem check in range, every flag at once
    all.push((
        [
            "check",
            "theorem2",
            "--config",
            q,
            "--grid=1",
            "--episodes=1",
            "--sample=0",
            "--gamma=0.5",
            "--kappa=0.75",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect(),
        0,
        &[],
    ));
    // independent processes, two at a time (the machine's two cores), results kept in order
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results: Vec<std::sync::Mutex<Option<(Outcome, f64)>>> =
        all.iter().map(|_| std::sync::Mutex::new(None)).collect();
    std::thread::scope(|sc| {
        for _ in 0..2 {
            sc.spawn(|| loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                let Some((args, _, _)) = all.get(i) else {
                    break;
                };
                let t = Instant::now();
                // the slowest in-range run takes about a second here; a hang is a run that never
                // ends, and 60 s leaves room for a loaded machine
                let r = run(args, Duration::from_secs(60));
                *results[i].lock().unwrap() = Some((r, t.elapsed().as_secs_f64()));
            });
        }
    });
    let mut problems = Vec::new();
    let mut slow = Vec::new();
    for ((args, want, names), r) in all.iter().zip(results) {
        let ((code, err, killed), secs) = r.into_inner().unwrap().expect("every run ran");
        if secs > 3.0 {
            slow.push(format!("{secs:.1} s: {args:?}"));
        }
        let named = names.iter().any(|n| err.contains(n));
        if killed || code != Some(*want) || err.contains("panicked") || (*want == 2 && !named) {
            problems.push(format!(
                "{args:?}: code {code:?} (want {want}), killed {killed}, names {names:?}: {}",
                err.trim()
            ));
        }
    }
    eprintln!("fuzz: {} runs; slow: {slow:#?}", all.len());
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}
