//! The robust ball of a model file (`[robust]`) and of the command line (`--radius`, `--order`,
//! `--ground`, `--lambda-grid`) on every command that solves, learns or checks
//! (proofs/robust.md R8): the section is checked at load with errors naming the key; the flags
//! override it; radius 0 is the nominal problem bit for bit on each command family; a model
//! without common noise takes no radius > 0 and no ground metric.

use mfrl::exact::robust::{BallOverrides, LambdaRule};
use mfrl::model::any::FiniteModel;
use mfrl::model::declared::Declared;

const SIS: &str = include_str!("../../models/sis-robust.toml");

/// models/sis-robust.toml with `section` inserted before its `[noise]`.
fn sis_with(section: &str) -> String {
    SIS.replacen("[noise]", &format!("{section}\n\n[noise]"), 1)
}

fn load(text: &str) -> mfrl::Result<Declared> {
    Declared::from_toml(text, "test.toml")
}

/// A model file in a fresh temporary folder.
fn write(name: &str, text: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("mfrl-robust-files-{}-{name}", std::process::id()));
    // a folder left by an earlier run whose process had the same id would be resumed
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("model.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn mfrl(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_mfrl"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap()
}

fn json(args: &[&str]) -> serde_json::Value {
    let o = mfrl(args);
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).unwrap()
}

/// Exit 2 and the message names `key`.
fn refused(args: &[&str], key: &str) {
    let o = mfrl(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    assert!(err.contains(key), "{args:?} should name {key}: {err}");
}

/// A JSON value with every field that measures time removed (the rest must be the same bits).
fn untimed(mut v: serde_json::Value) -> serde_json::Value {
    fn strip(v: &mut serde_json::Value) {
        match v {
            serde_json::Value::Object(m) => {
                m.retain(|k, _| !k.contains("seconds") && !k.contains("per_second"));
                m.values_mut().for_each(strip);
            }
            serde_json::Value::Array(a) => a.iter_mut().for_each(strip),
            _ => {}
        }
    }
    strip(&mut v);
    v
}

#[test]
fn the_robust_section_is_read_and_checked_by_key() {
    let m = load(&sis_with(
        "[robust]\nradius = 0.25\norder = 2\nground = \"beta\"",
    ))
    .unwrap();
    let r = m.robust().unwrap();
    assert_eq!(
        (r.radius, r.order, r.ground.as_deref()),
        (0.25, 2.0, Some("beta"))
    );
    let m = load(&sis_with(
        "[robust]\nmetric = [[0, 1, 3], [1, 0, 2], [3, 2, 0]]\nlambda_grid = [0, 1, 10]",
    ))
    .unwrap();
    let r = m.robust().unwrap();
    assert_eq!(r.radius, 0.0);
    assert_eq!(
        r.metric.as_deref(),
        Some(&[0., 1., 3., 1., 0., 2., 3., 2., 0.][..])
    );
    assert_eq!(r.lambda_grid.as_deref(), Some("0.0,1.0,10.0"));
    assert!(load(SIS).unwrap().robust().is_none());
    let no_noise = SIS
        .replace("prob = [0.1, 0.8, 0.1]\nbeta = [0.5, 0.81, 1.8]", "")
        .replace("[noise]", "")
        .replace("beta*", "0.81*");
    assert!(load(&no_noise).unwrap().robust().is_none());
    for (section, key, why) in [
        ("radius = -0.1", "robust.radius", "m ≥ 0"),
        ("radius = \"big\"", "robust.radius", "number"),
        ("order = 0.5", "robust.order", "q ≥ 1"),
        ("ground = \"gamma\"", "robust.ground", "beta"),
        ("lambda_grid = \"fine\"", "robust.lambda_grid", "exact"),
        ("lambda_grid = [1, -2]", "robust.lambda_grid", "λ ≥ 0"),
        ("metric = [[0, 1], [1, 0]]", "robust.metric", "K = 3"),
        (
            "metric = [[0, 1, 2], [1, 0, 1], [2, 1]]",
            "robust.metric[2]",
            "K = 3",
        ),
        (
            "metric = [[0, 1, 2], [1, 0, 1], [2, 3, 0]]",
            "robust.metric",
            "symmetric",
        ),
        (
            "metric = [[0, 1, 5], [1, 0, 1], [5, 1, 0]]",
            "robust.metric",
            "triangle",
        ),
        (
            "metric = [[0, 0, 1], [0, 0, 1], [1, 1, 0]]",
            "robust.metric",
            "> 0 off",
        ),
        (
            "metric = [[1, 1, 1], [1, 0, 1], [1, 1, 0]]",
            "robust.metric",
            "diagonal",
        ),
        (
            "ground = \"beta\"\nmetric = [[0, 1, 2], [1, 0, 1], [2, 1, 0]]",
            "robust.metric",
            "not both",
        ),
        ("size = 1", "robust.size", "unknown key"),
    ] {
        let msg = load(&sis_with(&format!("[robust]\n{section}")))
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains(&format!("`{key}`")) && msg.contains(why),
            "{section}: {msg}"
        );
    }
    // a model without common noise: radius 0 only, no ground metric
    let nn = |s: &str| {
        load(&format!("{no_noise}\n[robust]\n{s}\n"))
            .map(|_| ())
            .map_err(|e| e.to_string())
    };
    assert!(nn("radius = 0").is_ok());
    assert!(nn("radius = 0.1").unwrap_err().contains("`robust.radius`"));
    assert!(nn("metric = [[0]]")
        .unwrap_err()
        .contains("`robust.metric`"));
    assert!(nn("ground = \"beta\"")
        .unwrap_err()
        .contains("`robust.ground`"));
}

#[test]
fn flags_override_the_file_and_built_in_models_take_a_ball() {
    let f = FiniteModel::Declared(
        load(&sis_with(
            "[robust]\nradius = 0.25\nmetric = [[0, 1, 3], [1, 0, 2], [3, 2, 0]]",
        ))
        .unwrap(),
    );
    let b = f.ball(&BallOverrides::default()).unwrap().unwrap();
    assert_eq!(b.ambiguity.radius, 0.25);
    assert!(!b.radius_from_flag && b.ground.is_none());
    assert_eq!(b.ambiguity.metric[2], 3.0);
    let o = BallOverrides {
        radius: Some(0.5),
        order: Some(2.0),
        ground: Some("beta".into()),
        lambda_grid: Some("peer".into()),
    };
    let b = f.ball(&o).unwrap().unwrap();
    assert_eq!((b.ambiguity.radius, b.ambiguity.order), (0.5, 2.0));
    assert!(b.radius_from_flag);
    assert_eq!(b.ambiguity.lambda, LambdaRule::peer());
    // --ground's values: |1.8 − 0.5|
    assert!((b.ambiguity.metric[2] - 1.3).abs() < 1e-15);
    // no section and no radius: the nominal problem, and no other flag on its own
    let plain = FiniteModel::Declared(load(SIS).unwrap());
    assert!(plain.ball(&BallOverrides::default()).unwrap().is_none());
    for (o, key) in [
        (
            BallOverrides {
                order: Some(2.0),
                ..Default::default()
            },
            "`order`",
        ),
        (
            BallOverrides {
                ground: Some("beta".into()),
                ..Default::default()
            },
            "`ground`",
        ),
        (
            BallOverrides {
                radius: Some(-1.0),
                ..Default::default()
            },
            "`radius`",
        ),
        (
            BallOverrides {
                radius: Some(0.1),
                order: Some(0.9),
                ..Default::default()
            },
            "`order`",
        ),
    ] {
        let msg = plain.ball(&o).unwrap_err().to_string();
        assert!(msg.contains(key), "{o:?}: {msg}");
    }
    // the built-in cyber model: with common noise, --radius alone takes v_H as the ground
    let noisy = mfrl::model::cyber::CyberParams {
        common_noise: Some(mfrl::model::cyber::CommonNoise {
            v_h: vec![0.3, 0.6, 0.9],
            prob: vec![0.25, 0.5, 0.25],
        }),
        ..Default::default()
    };
    let c = FiniteModel::Cyber(noisy.build().unwrap());
    let r = BallOverrides {
        radius: Some(0.1),
        ..Default::default()
    };
    let b = c.ball(&r).unwrap().unwrap();
    assert_eq!(b.ground.as_deref(), Some("v_h"));
    assert!((b.ambiguity.metric[2] - 0.6).abs() < 1e-15);
    // without common noise: radius 0 only, no --ground
    let c = FiniteModel::Cyber(mfrl::model::cyber::CyberParams::default().build().unwrap());
    assert!(c.ball(&r).unwrap_err().to_string().contains("`radius`"));
    let zero = BallOverrides {
        radius: Some(0.0),
        ..Default::default()
    };
    assert!(!c.ball(&zero).unwrap().unwrap().is_robust());
    let g = BallOverrides {
        radius: Some(0.0),
        ground: Some("v_h".into()),
        ..Default::default()
    };
    assert!(c.ball(&g).unwrap_err().to_string().contains("`ground`"));
}

/// `solve`: the file's radius gives the robust report, `--radius` overrides it, and `--radius 0`
/// gives nominal VI's values to the bit; bad input exits 2 naming the flag or the key.
#[test]
fn solve_reads_the_file_and_radius_zero_is_nominal() {
    let f = write(
        "solve",
        &sis_with("[robust]\nradius = 0.1\nground = \"beta\""),
    );
    let fs = f.to_str().unwrap();
    let base = ["solve", "--model-file", fs, "--grid", "12", "--json"];
    let with = |extra: &[&str]| json(&[&base[..], extra].concat());
    let file = with(&[]);
    assert_eq!(file["ambiguity"]["radius"].as_f64(), Some(0.1));
    assert_eq!(file["ground"].as_str(), Some("beta"));
    assert!(file["accurate"].as_bool().unwrap());
    let flag = with(&["--radius", "0.5"]);
    assert_eq!(flag["ambiguity"]["radius"].as_f64(), Some(0.5));
    // the same ball from the flag on the plain file: the same values to the bit
    let plain = json(&[
        "solve",
        "--model-file",
        "models/sis-robust.toml",
        "--grid",
        "12",
        "--json",
        "--radius",
        "0.1",
    ]);
    assert_eq!(untimed(file["vi"].clone()), untimed(plain["vi"].clone()));
    let r0 = with(&["--radius", "0"]);
    let nominal = json(&[
        "solve",
        "--model-file",
        "models/sis-robust.toml",
        "--grid",
        "12",
        "--json",
        "--solver",
        "vi",
    ]);
    let values = |v: &serde_json::Value| -> Vec<serde_json::Value> {
        v["points"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| p["value"].clone())
            .collect()
    };
    // the library test robust_value_iteration_is_certified compares every value; here the CLI's
    assert_eq!(values(&r0), values(&nominal));
    assert_eq!(
        r0["vi"]["iterations"],
        nominal["solvers"]["vi"]["iterations"]
    );
    assert_ne!(values(&file), values(&nominal));
    refused(&[&base[..], &["--radius", "-1"]].concat(), "`radius`");
    refused(&[&base[..], &["--order", "0.5"]].concat(), "`order`");
    refused(&[&base[..], &["--ground", "gamma"]].concat(), "ground");
    let bad = write(
        "bad",
        &sis_with("[robust]\nmetric = [[0, 1, 5], [1, 0, 1], [5, 1, 0]]"),
    );
    refused(
        &[
            "solve",
            "--model-file",
            bad.to_str().unwrap(),
            "--grid",
            "4",
        ],
        "robust.metric",
    );
    refused(
        &[
            "solve", "--model", "cyber", "--grid", "4", "--radius", "0.1",
        ],
        "`radius`",
    );
    refused(
        &[
            "solve", "--model", "cyber", "--grid", "4", "--radius", "0", "--ground", "v_h",
        ],
        "`ground`",
    );
}

/// `mfq`: with a radius > 0 ε is measured against the exact robust Q̌ (the report's `robust`);
/// radius 0 (flag or file) is the nominal report to the bit.
#[test]
fn mfq_takes_the_ball_and_radius_zero_is_nominal() {
    let f = write(
        "mfq",
        &sis_with("[robust]\nradius = 0.1\nground = \"beta\""),
    );
    let fs = f.to_str().unwrap();
    let args = |file: &str, extra: &[&str]| -> serde_json::Value {
        let base = [
            "mfq",
            "--model-file",
            file,
            "--grid",
            "4",
            "--episodes",
            "100",
            "--json",
        ];
        untimed(json(&[&base[..], extra].concat()))
    };
    let nominal = args("models/sis-robust.toml", &[]);
    assert!(nominal.get("robust").is_none());
    assert_eq!(args(fs, &["--radius", "0"]), nominal);
    assert_eq!(args("models/sis-robust.toml", &["--radius", "0"]), nominal);
    let robust = args(fs, &[]);
    let r = &robust["robust"];
    assert_eq!(r["radius"].as_f64(), Some(0.1));
    assert_eq!(robust["eps"], r["q_error"]);
    assert_eq!(nominal["eps"], r["q_error_nominal"]);
    assert_ne!(robust["eps"], nominal["eps"]);
    // the same learner: only the yardstick moved
    assert_eq!(robust["points"], nominal["points"]);
    refused(
        &[
            "mfq",
            "--model-file",
            "models/sis.toml",
            "--radius",
            "0.1",
            "--ground",
            "gamma",
        ],
        "ground",
    );
    refused(&["mfq", "--model", "cyber", "--radius", "0.1"], "`radius`");
}

/// `check`: radius 0 is the nominal check to the bit; a radius > 0 (here the model file's) is
/// the robust check (proofs/robust.md R9), robust MFQ its default learner, with the ball in the
/// report; a negative radius is refused by name.
#[test]
fn check_radius_zero_is_nominal_and_a_radius_is_robust() {
    // the reference on Š_16 (the sweeps' small one) with rollouts truncated at 1e-6, which
    // halves each check's time; radius 0 against none is what is compared, on any reference
    let cfg = write(
        "check-reference",
        "[reference]\ntruncation = 1e-6\nfine_grid = 16\nsample_grid = 4\nsample_random = 40\n",
    );
    let base = [
        "check",
        "theorem2",
        "--model",
        "cyber",
        "--config",
        cfg.to_str().unwrap(),
        "--grid",
        "2",
        "--episodes",
        "20",
        "--sample",
        "5",
        "--json",
    ];
    // step 3's notes carry its branch-and-bound's seconds
    let notes = |mut v: serde_json::Value| {
        v["upper_note"] = serde_json::Value::Null;
        for s in v["steps"].as_array_mut().unwrap() {
            s["upper_note"] = serde_json::Value::Null;
        }
        untimed(v)
    };
    let nominal = notes(json(&base));
    let r0 = notes(json(&[&base[..], &["--radius", "0"]].concat()));
    assert_eq!(nominal, r0);
    let f = write(
        "check",
        &sis_with("[robust]\nradius = 0.1\nground = \"beta\""),
    );
    let args = [
        "check",
        "theorem2",
        "--model-file",
        f.to_str().unwrap(),
        "--grid",
        "4",
        "--set",
        "updates=20000",
        "--json",
    ];
    let robust = json(&args);
    assert_eq!(robust["learner"], "robust-mfq");
    assert_eq!(robust["robust"]["radius"], 0.1);
    assert_eq!(robust["training"]["details"]["ambiguity"]["radius"], 0.1);
    refused(&[&args[..], &["--radius", "-1"]].concat(), "`radius`");
}

/// `bench-learners`: the file's ball scores every learner against the exact robust Q̌ and gives
/// robust MFQ its ball; radius 0 gives the nominal rows to the bit; a rerun with the same
/// settings runs nothing and adds no row; a resumed folder refuses another radius; the swarm takes
/// no radius.
#[test]
fn bench_learners_takes_the_ball_and_refuses_another_radius_on_resume() {
    let f = write(
        "bench",
        &sis_with("[robust]\nradius = 0.1\nground = \"beta\""),
    );
    let dir = f.parent().unwrap();
    let out = |name: &str| dir.join(name).to_str().unwrap().to_string();
    let rows = |path: &str| -> Vec<serde_json::Value> {
        let mut v = std::fs::read_to_string(format!("{path}/results.jsonl"))
            .unwrap()
            .lines()
            .map(|l| untimed(serde_json::from_str(l).unwrap()))
            .collect::<Vec<serde_json::Value>>();
        // the tasks run in parallel: rows in the order of (learner, budget, seed)
        v.sort_by_key(|r| {
            (
                r["learner"].to_string(),
                r["budget"].as_u64(),
                r["seed"].as_u64(),
            )
        });
        v
    };
    let run = |file: &str, o: &str, extra: &[&str]| {
        let base = [
            "bench-learners",
            "--suite",
            "quick",
            "--model-file",
            file,
            "--learners",
            "mfq,robust-mfq",
            "--budget",
            "20000",
            "--seeds",
            "1",
            "--out",
            o,
            "--json",
        ];
        json(&[&base[..], extra].concat())
    };
    let (a, b, c) = (out("nominal"), out("zero"), out("robust"));
    run("models/sis-robust.toml", &a, &[]);
    run("models/sis-robust.toml", &b, &["--radius", "0"]);
    run(f.to_str().unwrap(), &c, &[]);
    let (na, nb, nc) = (rows(&a), rows(&b), rows(&c));
    assert_eq!(na.len(), nc.len());
    // a rerun with the same settings finds every task done: the rows name `mfq` as it reports
    // itself (`mfq-projected`), and a row with a relative gap of NaN (V* = 0 at the start where
    // no one is infected), written as null, reads back
    assert!(
        na.iter().any(|r| r["policy_gap"]["points"]
            .as_array()
            .unwrap()
            .iter()
            .any(|p| p["gap_rel"].is_null())),
        "no null gap_rel to read back"
    );
    let again = run("models/sis-robust.toml", &a, &[]);
    assert_eq!(again["ran"], 0, "{again}");
    assert_eq!(again["skipped"].as_u64(), Some(na.len() as u64));
    assert_eq!(rows(&a), na);
    for (x, y) in na.iter().zip(&nb) {
        assert_eq!(x["q_error"], y["q_error"]);
        assert_eq!(x["policy_gap"], y["policy_gap"]);
        assert!(x.get("robust").is_none() && y.get("robust").is_none());
    }
    for r in &nc {
        let rs = &r["robust"];
        assert_eq!(rs["radius"].as_f64(), Some(0.1), "{r}");
        assert_eq!(r["q_error"], rs["q_error"]);
        if r["learner"] == "robust-mfq" {
            assert_eq!(
                r["training"]["details"]["ambiguity"]["radius"].as_f64(),
                Some(0.1)
            );
        }
    }
    refused(
        &[
            "bench-learners",
            "--suite",
            "quick",
            "--model-file",
            f.to_str().unwrap(),
            "--learners",
            "mfq",
            "--budget",
            "20000",
            "--seeds",
            "1",
            "--out",
            &c,
            "--radius",
            "0.2",
        ],
        "radius",
    );
    refused(
        &[
            "bench-learners",
            "--suite",
            "quick",
            "--models",
            "swarm-16",
            "--radius",
            "0.1",
            "--out",
            &out("swarm"),
        ],
        "`radius`",
    );
}

/// `robust-profile` reads the file's ground metric: a metric twice |β − β'| at radii 2m gives the
/// profile of the noise values at radii m (q = 1: the budget m^q scales with the cost).
#[test]
fn robust_profile_uses_the_files_metric() {
    let x = [0.5f64, 0.81, 1.8];
    let rows: Vec<String> = x
        .iter()
        .map(|a| {
            let r: Vec<String> = x
                .iter()
                .map(|b| format!("{:?}", 2.0 * (a - b).abs()))
                .collect();
            format!("[{}]", r.join(", "))
        })
        .collect();
    let f = write(
        "profile",
        &sis_with(&format!("[robust]\nmetric = [{}]", rows.join(", "))),
    );
    let dir = f.parent().unwrap();
    let prof = |file: &str, radii: &str, o: &str| -> Vec<f64> {
        let out = dir.join(o);
        json(&[
            "robust-profile",
            "--model-file",
            file,
            "--grid",
            "12",
            "--radii",
            radii,
            "--drifts",
            "0,1",
            "--out",
            out.to_str().unwrap(),
            "--json",
        ])["cells"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c["cost"].as_f64().unwrap())
            .collect()
    };
    // R5's table: on Š_12 the radii 0.5 and 1 give different policies
    let values = prof("models/sis-robust.toml", "0.5,1", "values");
    let doubled = prof(f.to_str().unwrap(), "1,2", "doubled");
    for (a, b) in values.iter().zip(&doubled) {
        assert!((a - b).abs() < 1e-12, "{values:?} vs {doubled:?}");
    }
    // and the file's metric is not the values' metric at the same radii
    let same = prof(f.to_str().unwrap(), "0.5,1", "same");
    assert!(values.iter().zip(&same).any(|(a, b)| (a - b).abs() > 1e-6));
}

/// A config's `[robust]` declares the ball of a built-in model (cyber with a common noise) as a
/// model file's does: `solve` with it gives the report of `--radius` on the same config without
/// it; the flags override it; beside a model file it is refused, and so is a bad radius, by name.
#[test]
fn a_configs_robust_section_declares_the_builtin_models_ball() {
    let noise = "[cyber.common_noise]\nv_h = [0.3, 0.6, 0.9]\nprob = [0.25, 0.5, 0.25]\n";
    let dir = std::env::temp_dir().join(format!("mfrl-config-robust-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = |name: &str, extra: &str| {
        let p = dir.join(name);
        std::fs::write(&p, format!("{noise}{extra}")).unwrap();
        p.to_str().unwrap().to_string()
    };
    let plain = cfg("plain.toml", "");
    let declared = cfg("robust.toml", "[robust]\nradius = 0.1\nground = \"v_h\"\n");
    let by_flag = json(&[
        "solve", "--config", &plain, "--grid", "6", "--radius", "0.1", "--json",
    ]);
    let by_file = json(&["solve", "--config", &declared, "--grid", "6", "--json"]);
    assert_eq!(untimed(by_flag.clone()), untimed(by_file));
    assert_eq!(by_flag["ambiguity"]["radius"], 0.1);
    let wider = json(&[
        "solve", "--config", &declared, "--grid", "6", "--radius", "0.2", "--json",
    ]);
    assert_eq!(wider["ambiguity"]["radius"], 0.2);
    let with_file = dir.join("file.toml");
    std::fs::write(&with_file, "[robust]\nradius = 0.1\n").unwrap();
    let with_file = with_file.to_str().unwrap().to_string();
    let sis = sis_with("");
    let p = write("config-robust-sis", &sis);
    refused(
        &[
            "solve",
            "--config",
            &with_file,
            "--model-file",
            p.to_str().unwrap(),
            "--grid",
            "4",
        ],
        "`robust`",
    );
    let bad = cfg("bad.toml", "[robust]\nradius = -1\n");
    refused(&["solve", "--config", &bad, "--grid", "4"], "robust.radius");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `mfrl sweep --radius LIST` replaces the config's radius axis; a negative or unreadable radius
/// is refused by name before anything is written.
#[test]
fn sweep_radius_flag_is_checked() {
    let out = std::env::temp_dir().join(format!("mfrl-sweep-radius-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let out = out.to_str().unwrap();
    let base = [
        "sweep",
        "--config",
        "configs/sweep-robust.toml",
        "--out",
        out,
    ];
    refused(&[&base[..], &["--radius", "-1"]].concat(), "`radius`");
    refused(&[&base[..], &["--radius", "0.1,x"]].concat(), "`radius`");
    assert!(!std::path::Path::new(out).exists());
}

/// γ near 1 is a valid input that robust VI cannot finish, not bad input: at γ = 0.999999 on Š_1
/// the run stops at its 10⁶-sweep limit and exits 3 (the a-posteriori check fails), with the
/// exact operator's residual computed and equal to its closed form. At the vertex where every
/// agent is infected the cost is 1 and the flow (to I = 0.7) projects back onto the vertex, so
/// on Š_1 it is absorbing: V_k = −(1 − γ^k)/(1 − γ) and T V_k − V_k = −γ^k, with k = 10⁶,
/// γ^k = e^{−1.0000005}; at the other vertex (no one infected, contact 1) V_k = 0 and the
/// residual is 0. The allowance is 8 ulps of 1/(1 − γ) = 10⁶, above V's size 6.3·10⁵: the
/// residual is a difference of two values of that size, each VI's sum of 10⁶ terms. Every LP here
/// has a constant v (the three outcomes lead to the same point), so this exercises the LP's move
/// of a constant v, not its scaling (`the_transport_lp_keeps_its_accuracy_at_large_values`).
/// Before the transport LP moved its values, clarabel stopped at AlmostSolved here and this
/// exited 2, "robust LP out of range".
#[test]
fn robust_solve_near_gamma_one_is_inaccurate_not_refused() {
    let out = mfrl(&[
        "solve",
        "--model-file",
        "models/sis-robust.toml",
        "--grid",
        "1",
        "--gamma",
        "0.999999",
        "--radius",
        "0.1",
        "--json",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{err}");
    assert!(err.contains("inaccurate"), "{err}");
    let o: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(o["vi"]["status"], "max_iterations");
    assert_eq!(o["vi"]["iterations"], 1_000_000);
    let g: f64 = 0.999999;
    let vmax = 1.0 / (1.0 - g);
    let res = o["residual_exact_operator"].as_f64().unwrap();
    let want = g.powi(1_000_000);
    assert!(
        (res - want).abs() <= 8.0 * f64::EPSILON * vmax,
        "{res} vs {want}"
    );
    assert!(o["residual_message"].is_null());
    assert_eq!(o["residual_lp_retried"], 0);
    assert!(!o["accurate"].as_bool().unwrap());
    assert!(!o["checks"]["robust_residual"]["ok"].as_bool().unwrap());
}
