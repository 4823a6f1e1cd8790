//! A fuzz test of the CLI: every subcommand's numeric flags, on small settings, with values in
//! range, at the edges, just outside, 0, negative, NaN, ±inf, 1e300 and 1e-300. Each run must exit
//! with 0 (done), 2 (bad input, with a message) or 3 (an answer flagged inaccurate) within its time
//! limit — never by a signal, a panic or a hang. The cases are a fixed list (no randomness), so the
//! test cannot pass or fail by chance.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const FLOATS: [&str; 12] = [
    "0", "-0.5", "NaN", "inf", "-inf", "1e300", "1e-300", "0.5", "0.999999", "1", "1.000001",
    "-1e300",
];
const INTS: [&str; 9] = [
    "0",
    "1",
    "2",
    "3",
    "-1",
    "1e300",
    "NaN",
    "18446744073709551616",
    "7",
];

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("mfrl-fuzz-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A run's exit code (None for a signal or a kill), its stderr, and whether it was killed.
type Outcome = (Option<i32>, String, bool);

/// Runs the binary with `args`, killing it after `limit`; returns the exit code (None for a
/// signal or a kill) and stderr.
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

struct Case {
    base: Vec<&'static str>,
    flag: &'static str,
    values: Vec<String>,
}

fn cases(quick_ref: &str, ddpg_cfg: &str) -> Vec<Case> {
    let f = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    let floats = f(&FLOATS);
    let ints = f(&INTS);
    let q = Box::leak(quick_ref.to_string().into_boxed_str()) as &'static str;
    let dc = Box::leak(ddpg_cfg.to_string().into_boxed_str()) as &'static str;
    let solve = vec!["solve", "--grid", "4", "--solver", "pi"];
    let mfq = vec![
        "mfq",
        "--grid",
        "3",
        "--episodes",
        "5",
        "--gap-sample",
        "2",
        "--config",
        q,
    ];
    let check = vec![
        "check",
        "theorem2",
        "--grid",
        "3",
        "--episodes",
        "5",
        "--sample",
        "5",
        "--config",
        q,
    ];
    let rollout = vec![
        "rollout",
        "--policy",
        "projected",
        "--grid",
        "4",
        "--horizon",
        "2",
    ];
    let swarm = vec!["rollout", "--model", "swarm", "--horizon", "0.1"];
    let mut v = vec![
        Case {
            base: solve.clone(),
            flag: "--grid",
            values: ints.clone(),
        },
        Case {
            base: solve.clone(),
            flag: "--dt",
            values: floats.clone(),
        },
        Case {
            base: solve.clone(),
            flag: "--gamma",
            values: floats.clone(),
        },
        Case {
            base: vec!["reference", "--grid", "3", "--config", q],
            flag: "--gamma",
            values: floats.clone(),
        },
        Case {
            base: vec!["reference", "--config", q],
            flag: "--grid",
            values: ints.clone(),
        },
        Case {
            base: rollout.clone(),
            flag: "--horizon",
            values: floats.clone(),
        },
        Case {
            base: rollout.clone(),
            flag: "--grid",
            values: ints.clone(),
        },
        Case {
            base: rollout.clone(),
            flag: "--dt",
            values: floats.clone(),
        },
        Case {
            base: rollout.clone(),
            flag: "--init",
            values: f(&[
                "0.25,0.25,0.25,0.25",
                "1,0,0,0",
                "NaN,0,0,1",
                "inf,0,0,0",
                "1e300,0,0,0",
                "-1,1,0.5,0.5",
                "0.5,0.5",
                "0,0,0,0",
            ]),
        },
        Case {
            base: swarm.clone(),
            flag: "--horizon",
            values: floats.clone(),
        },
        Case {
            base: swarm.clone(),
            flag: "--dt",
            values: floats.clone(),
        },
        Case {
            base: swarm.clone(),
            flag: "--gamma",
            values: floats.clone(),
        },
        Case {
            base: swarm.clone(),
            flag: "--init",
            values: f(&[
                "gaussian:0.5,0.1",
                "gaussian:NaN,0.1",
                "gaussian:0.5,0",
                "gaussian:0.5,-1",
                "gaussian:inf,1e300",
                "gaussian:1e300,1e-300",
                "ergodic",
            ]),
        },
        Case {
            base: vec!["ergodic"],
            flag: "--grid",
            values: f(&["3", "64", "65536", "65537", "0", "-1", "1e300", "NaN"]),
        },
        Case {
            base: vec!["ergodic", "--method", "newton"],
            flag: "--grid",
            values: f(&["3", "4", "1048576", "1048577", "0", "NaN"]),
        },
        Case {
            base: vec!["ergodic", "--grid", "16"],
            flag: "--discounted",
            values: f(&[
                "0.5", "0", "1", "NaN", "inf", "1e300", "-0.5", "0.5,0.9", "0.999999",
            ]),
        },
        Case {
            base: mfq.clone(),
            flag: "--kappa",
            values: floats.clone(),
        },
        Case {
            base: mfq.clone(),
            flag: "--episodes",
            values: ints.clone(),
        },
        Case {
            base: mfq.clone(),
            flag: "--epsilon",
            values: floats.clone(),
        },
        Case {
            base: mfq.clone(),
            flag: "--grid",
            values: ints.clone(),
        },
        Case {
            base: mfq.clone(),
            flag: "--gap-sample",
            values: ints.clone(),
        },
        Case {
            base: mfq.clone(),
            flag: "--seed",
            values: ints.clone(),
        },
        Case {
            base: mfq.clone(),
            flag: "--gamma",
            values: floats.clone(),
        },
        Case {
            base: vec![
                "mfq",
                "--grid",
                "3",
                "--episodes",
                "5",
                "--gap-sample",
                "2",
                "--visit",
                "trajectory",
                "--config",
                q,
            ],
            flag: "--restart",
            values: ints.clone(),
        },
        Case {
            base: check.clone(),
            flag: "--kappa",
            values: floats.clone(),
        },
        Case {
            base: check.clone(),
            flag: "--grid",
            values: ints.clone(),
        },
        Case {
            base: check.clone(),
            flag: "--episodes",
            values: ints.clone(),
        },
        Case {
            base: check.clone(),
            flag: "--sample",
            values: ints.clone(),
        },
        Case {
            base: check.clone(),
            flag: "--gamma",
            values: floats.clone(),
        },
        Case {
            base: vec![
                "check",
                "corollary3",
                "--grid",
                "3",
                "--episodes",
                "5",
                "--sample",
                "5",
                "--config",
                q,
            ],
            flag: "--tau",
            values: f(&["1", "0", "-1", "NaN", "inf", "1e300", "1e-300", "0.1,1,10"]),
        },
        Case {
            base: vec!["ddpg", "--config", dc],
            flag: "--stop-after",
            values: f(&["0", "1", "2", "-1", "NaN", "1e300"]),
        },
        Case {
            base: vec![
                "bench-learners",
                "--suite",
                "quick",
                "--learners",
                "random,best-constant",
            ],
            flag: "--budget",
            values: f(&["0", "1", "-1", "NaN", "1e300"]),
        },
        Case {
            base: vec![
                "bench-learners",
                "--suite",
                "quick",
                "--learners",
                "random",
                "--budget",
                "100",
            ],
            flag: "--seeds",
            values: f(&["0", "1", "-1", "NaN", "1e300"]),
        },
        Case {
            base: vec![
                "bench-learners",
                "--suite",
                "quick",
                "--learners",
                "random",
                "--budget",
                "100",
                "--seeds",
                "1",
            ],
            flag: "--population",
            values: f(&["0", "1", "-1", "NaN", "1e300", "17179869185", "5,", ""]),
        },
        Case {
            base: vec!["sweep", "--config", "configs/sweep-small.toml"],
            flag: "--shard",
            values: f(&[
                "0/2",
                "3/2",
                "1/0",
                "-1/2",
                "NaN/2",
                "1e300/1",
                "x",
                "1/1000000000",
            ]),
        },
    ];
    // the finite population: its sizes, paths, horizon and seed
    let pop = vec![
        "population",
        "--policy",
        "constant:3",
        "--agents",
        "10,100",
        "--paths",
        "2",
        "--horizon",
        "1",
    ];
    for (flag, values) in [
        ("--horizon", floats.clone()),
        ("--paths", ints.clone()),
        ("--seed", ints.clone()),
        (
            "--agents",
            f(&[
                "0",
                "1",
                "-1",
                "NaN",
                "1e300",
                "1125899906842625",
                "1125899906842624",
                "5,",
                "",
            ]),
        ),
    ] {
        v.push(Case {
            base: pop.clone(),
            flag,
            values,
        });
    }
    // the swarm's particles: sizes, sub-steps, scheme and horizon
    let particles = vec![
        "population",
        "--model",
        "swarm",
        "--agents",
        "10,100",
        "--paths",
        "2",
        "--horizon",
        "0.1",
    ];
    for (flag, values) in [
        ("--horizon", floats.clone()),
        ("--substeps", ints.clone()),
        (
            "--agents",
            f(&["0", "1", "-1", "NaN", "17179869184", "17179869185", "5,"]),
        ),
        ("--particle-scheme", f(&["heun", "euler", "rk4", ""])),
        (
            "--init",
            f(&["ergodic", "gaussian:0.5,0", "gaussian:NaN,0.1", "x"]),
        ),
    ] {
        v.push(Case {
            base: particles.clone(),
            flag,
            values,
        });
    }
    // every float flag also at a value just inside its range where one is documented
    v.push(Case {
        base: mfq.clone(),
        flag: "--kappa",
        values: f(&["0.5000001", "0.9999999", "0.75"]),
    });
    v
}

#[test]
fn every_numeric_flag_exits_cleanly() {
    let dir = tmp("cfg");
    let quick = dir.join("quick.toml");
    std::fs::write(
        &quick,
        "[reference]\nfine_grid = 8\nsample_grid = 3\nsample_random = 10\nmc_paths = 4\n",
    )
    .unwrap();
    let ddpg = dir.join("ddpg.toml");
    std::fs::write(
        &ddpg,
        "model = \"cyber\"\n[ddpg]\nepisodes = 2\nsteps = 10\nhidden = [8, 8]\nbuffer = 100\n[reference]\nfine_grid = 8\nsample_grid = 3\nsample_random = 10\n",
    )
    .unwrap();
    // every run's arguments, in a fixed order
    let mut all: Vec<Vec<String>> = Vec::new();
    for (k, c) in cases(quick.to_str().unwrap(), ddpg.to_str().unwrap())
        .iter()
        .enumerate()
    {
        for val in &c.values {
            let mut args: Vec<String> = c.base.iter().map(|s| s.to_string()).collect();
            args.push(c.flag.into());
            args.push(val.clone());
            if matches!(c.base[0], "ddpg" | "bench-learners" | "sweep") {
                args.push("--out".into());
                args.push(
                    tmp(&format!("out-{k}-{}", all.len()))
                        .to_str()
                        .unwrap()
                        .into(),
                );
            }
            all.push(args);
        }
    }
    // the runs are independent processes: two at a time (the machine's two cores), results kept
    // in the fixed order
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results: Vec<std::sync::Mutex<Option<Outcome>>> =
        all.iter().map(|_| std::sync::Mutex::new(None)).collect();
    std::thread::scope(|sc| {
        for _ in 0..2 {
            sc.spawn(|| loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                let Some(args) = all.get(i) else { break };
                let t = Instant::now();
                // a hang is a run that never ends; the slowest legitimate run is `ergodic --grid
                // 65536` (15 s here), so 120 s leaves room for a loaded CI machine
                let r = run(args, Duration::from_secs(120));
                let secs = t.elapsed().as_secs_f64();
                if secs > 5.0 {
                    eprintln!("fuzz: slow run ({secs:.1} s): {args:?}");
                }
                *results[i].lock().unwrap() = Some(r);
            });
        }
    });
    let tried = all.len();
    let mut codes = std::collections::BTreeMap::new();
    let mut problems = Vec::new();
    for (args, r) in all.iter().zip(results) {
        let (code, err, killed) = r.into_inner().unwrap().expect("every run ran");
        *codes.entry(format!("{code:?}")).or_insert(0) += 1;
        let ok = matches!(code, Some(0) | Some(2) | Some(3)) && !err.contains("panicked");
        if !ok || killed {
            problems.push(format!(
                "{args:?}: code {code:?}, killed {killed}: {}",
                err.trim()
            ));
        }
        if code == Some(2) && err.trim().is_empty() {
            problems.push(format!("{args:?}: exit 2 without a message"));
        }
    }
    eprintln!("fuzz: {tried} runs, exit codes {codes:?}");
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    assert!(tried >= 250, "{tried} runs");
}
