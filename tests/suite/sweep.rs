//! Sweeps: a killed sweep loses nothing (a rerun skips finished points and ends with the same
//! rows), shards partition the points and merge back, bad configs are rejected.

use mfrl::learn::registry::Registry;
use std::path::PathBuf;

use mfrl::sweep::{merge, parse_shard, read_rows, run, SweepConfig};

fn tiny() -> SweepConfig {
    let text = r#"
# these tests are about running, resuming and reporting, not the upper bounds (tests/suite/verdicts.rs)
certify_grid_max = 0
[sweep]
n = [2, 3]
gamma = [0.8, 0.87]
kappa = [0.75]
episodes = [20]
noise = [false]
seeds = [0]
variant = ["projected"]
sample_random = 5
taus = [1.0, 10.0]
[reference]
truncation = 1e-6
fine_grid = 8
sample_grid = 3
sample_random = 10
"#;
    let cfg: SweepConfig = toml::from_str(text).unwrap();
    cfg.check().unwrap();
    cfg
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mfrl-sweep-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn strip(rows: Vec<mfrl::sweep::SweepRow>) -> Vec<(String, u64, u64, bool)> {
    let mut v: Vec<_> = rows
        .into_iter()
        .map(|r| (r.key, r.eps.to_bits(), r.lhs.to_bits(), r.holds))
        .collect();
    v.sort();
    v
}

// About 7.6 s alone, 14 s beside the other tests: the tiny sweep's four points, then the two that
// the simulated kill lost, each a Theorem 2 check with its certified bounds.
#[test]
fn resume_after_a_kill() {
    let cfg = tiny();
    let full = tmp("full");
    let s = run(&cfg, &Registry::builtin(), &full, (1, 1), false).unwrap();
    assert_eq!((s.points, s.ran, s.skipped, s.rows), (4, 4, 0, 4));
    // Simulate a kill: keep two finished lines and half of the third.
    let killed = tmp("killed");
    std::fs::create_dir_all(&killed).unwrap();
    let text = std::fs::read_to_string(full.join("results.jsonl")).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let partial = format!(
        "{}\n{}\n{}",
        lines[0],
        lines[1],
        &lines[2][..lines[2].len() / 2]
    );
    std::fs::write(killed.join("results.jsonl"), partial).unwrap();
    // a killed run's folder has its journal: written before the first row
    std::fs::copy(full.join("journal.json"), killed.join("journal.json")).unwrap();
    assert_eq!(read_rows(&killed).unwrap().len(), 2);
    let s = run(&cfg, &Registry::builtin(), &killed, (1, 1), false).unwrap();
    assert_eq!((s.skipped, s.ran), (2, 2));
    // Same points, same bits (seconds aside).
    assert_eq!(
        strip(read_rows(&killed).unwrap()),
        strip(read_rows(&full).unwrap())
    );
    // A third run does nothing.
    assert_eq!(
        run(&cfg, &Registry::builtin(), &killed, (1, 1), false)
            .unwrap()
            .ran,
        0
    );
    for f in [
        "results.csv",
        "results.json",
        "report.md",
        "claims.md",
        "steps_cyber_g08.svg",
        "steps_cyber_g087.svg",
    ] {
        assert!(killed.join(f).exists(), "{f}");
    }
}

#[test]
fn shards_partition_and_merge() {
    let cfg = tiny();
    let (a, b, m) = (tmp("a"), tmp("b"), tmp("m"));
    let ra = run(&cfg, &Registry::builtin(), &a, (1, 2), false).unwrap();
    let rb = run(&cfg, &Registry::builtin(), &b, (2, 2), false).unwrap();
    assert_eq!(ra.points + rb.points, 4);
    assert_eq!(merge(&[a.clone(), b.clone()], &m).unwrap(), 4);
    let keys: Vec<String> = strip(read_rows(&m).unwrap())
        .into_iter()
        .map(|r| r.0)
        .collect();
    let mut want: Vec<String> = cfg.points().iter().map(|p| p.key()).collect();
    want.sort();
    assert_eq!(keys, want);
}

#[test]
fn bad_sweep_configs() {
    assert!(
        parse_shard("3/2").is_err() && parse_shard("0/2").is_err() && parse_shard("x").is_err()
    );
    let mut c = tiny();
    c.sweep.kappa = vec![0.4];
    assert!(c.check().unwrap_err().to_string().contains("sweep.kappa"));
    let mut c = tiny();
    c.sweep.n = vec![];
    assert!(c.check().unwrap_err().to_string().contains("sweep.n"));
    let mut c = tiny();
    c.sweep.gamma = vec![1.2];
    assert!(c.check().unwrap_err().to_string().contains("sweep.gamma"));
}

/// The shipped configs parse and pass their checks.
#[test]
fn shipped_configs_parse() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    for f in [
        "configs/sweep-small.toml",
        "configs/sweep-theorem2.toml",
        "configs/sweep-theorem2-pilot.toml",
    ] {
        let c = SweepConfig::load(&root.join(f)).unwrap();
        assert!(!c.points().is_empty(), "{f}");
    }
    // the published design (issue 21): κ at more than one (n, γ), a second noise amplitude on
    // every model the sweep sets the noise of, trajectory visits, N_epi beyond 10⁴ with noise
    let c = SweepConfig::load(&root.join("configs/sweep-theorem2.toml")).unwrap();
    let pts = c.points();
    let kappa_at: std::collections::BTreeSet<(usize, u64)> = pts
        .iter()
        .filter(|p| p.kappa != Some(0.75))
        .map(|p| (p.n, p.gamma.to_bits()))
        .collect();
    assert!(kappa_at.len() > 1);
    for m in ["cyber", "random:1:3", "random:2:4"] {
        assert!(pts
            .iter()
            .any(|p| p.model == m && p.noise_amplitude == Some(0.5)));
    }
    assert!(pts
        .iter()
        .any(|p| p.settings.get("visit") == Some(&serde_json::json!("trajectory"))));
    assert!(pts
        .iter()
        .any(|p| p.noise && p.episodes.unwrap_or(0) > 10_000));
}

/// A malformed line in the middle of results.jsonl is an error naming the file and the line (only a
/// truncated last line, from a kill, is dropped).
#[test]
fn malformed_result_lines_are_errors() {
    let cfg = tiny();
    let dir = tmp("malformed");
    run(&cfg, &Registry::builtin(), &dir, (1, 1), false).unwrap();
    let text = std::fs::read_to_string(dir.join("results.jsonl")).unwrap();
    let mut lines: Vec<&str> = text.lines().collect();
    lines.insert(1, "{not json");
    std::fs::write(dir.join("results.jsonl"), lines.join("\n") + "\n").unwrap();
    let e = read_rows(&dir).unwrap_err().to_string();
    assert!(e.contains("results.jsonl") && e.contains("line 2"), "{e}");
    assert!(run(&cfg, &Registry::builtin(), &dir, (1, 1), false).is_err());
}

/// A row whose number was not finite (serde_json writes NaN and ±∞ as null) is read back on resume
/// with NaN there, not refused: the sweep resumes and the report still writes.
#[test]
fn non_finite_row_values_survive_a_resume() {
    let cfg = tiny();
    let dir = tmp("nonfinite");
    run(&cfg, &Registry::builtin(), &dir, (1, 1), false).unwrap();
    let text = std::fs::read_to_string(dir.join("results.jsonl")).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let mut v: serde_json::Value = serde_json::from_str(&lines[0]).unwrap();
    v["eps_prime"] = serde_json::Value::Null;
    v["corollary3"][0]["bound"] = serde_json::Value::Null;
    lines[0] = serde_json::to_string(&v).unwrap();
    std::fs::write(dir.join("results.jsonl"), lines.join("\n") + "\n").unwrap();
    let rows = read_rows(&dir).unwrap();
    assert!(rows[0].eps_prime.is_nan() && rows[0].corollary3[0].bound.is_nan());
    assert!(rows[1].eps_prime.is_finite());
    run(&cfg, &Registry::builtin(), &dir, (1, 1), false).unwrap();
}

/// The model axis: the cyber model, a seeded random model and a model file (found relative to the
/// config file) in one sweep. Every model gets its points, a cyber point keeps its key (so old
/// results resume), the file's rows are checked on its own two states, and a rerun resumes.
#[test]
fn sweeps_over_models_and_model_files() {
    let dir = tmp("models");
    std::fs::create_dir_all(&dir).unwrap();
    let sis = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("models/sis.toml");
    std::fs::copy(&sis, dir.join("sis.toml")).unwrap();
    let text = r#"
# these tests are about running, resuming and reporting, not the upper bounds (tests/suite/verdicts.rs)
certify_grid_max = 0
[sweep]
models = ["cyber", "random:3:3", "sis.toml"]
n = [2]
gamma = [0.8]
kappa = [0.75]
episodes = [20]
noise = [false]
seeds = [0]
variant = ["projected"]
sample_random = 5
taus = [1.0]
[reference]
truncation = 1e-6
fine_grid = 8
sample_grid = 3
sample_random = 10
"#;
    std::fs::write(dir.join("sweep.toml"), text).unwrap();
    let cfg = SweepConfig::load(&dir.join("sweep.toml")).unwrap();
    let out = dir.join("out");
    run(&cfg, &Registry::builtin(), &out, (1, 1), false).unwrap();
    let rows = read_rows(&out).unwrap();
    assert_eq!(rows.len(), 3, "one point per model");
    let model = |m: &str| rows.iter().find(|r| r.point.model == m).unwrap();
    let cyber = model("cyber");
    assert!(!cyber.key.contains("model="), "{}", cyber.key);
    for m in ["random:3:3", "sis.toml"] {
        let r = model(m);
        assert!(r.key.starts_with(&format!("model={m} ")), "{}", r.key);
        assert!(r.eps.is_finite() && r.eps_prime.is_finite() && r.lhs.is_finite());
    }
    // each row is on its model's simplex: ε_S = √(r(d−r)/d)/n with r = 1, n = 2 (d = 2 and d = 3)
    let sis_row = model("sis.toml");
    assert!(
        (sis_row.eps_s - (0.5f64).sqrt() / 2.0).abs() < 1e-15,
        "{}",
        sis_row.eps_s
    );
    assert!((model("random:3:3").eps_s - (2.0f64 / 3.0).sqrt() / 2.0).abs() < 1e-15);
    // a rerun finds every point done
    run(&cfg, &Registry::builtin(), &out, (1, 1), false).unwrap();
    assert_eq!(strip(read_rows(&out).unwrap()), strip(rows));
    // a bad model entry names the key
    let bad = text.replace("\"sis.toml\"", "\"nosuch.toml\"");
    std::fs::write(dir.join("bad.toml"), bad).unwrap();
    let e = SweepConfig::load(&dir.join("bad.toml"))
        .and_then(|c| c.load_files().map(|_| ()))
        .unwrap_err()
        .to_string();
    assert!(e.contains("nosuch.toml"), "{e}");
    let bad = text.replace("\"cyber\"", "\"cyberr\"");
    std::fs::write(dir.join("bad2.toml"), bad).unwrap();
    let e = SweepConfig::load(&dir.join("bad2.toml"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("sweep.models"), "{e}");
}

fn rates_config() -> SweepConfig {
    let text = r#"
# these tests are about running, resuming and reporting, not the upper bounds (tests/suite/verdicts.rs)
certify_grid_max = 0
[sweep]
n = [2, 3]
gamma = [0.8]
kappa = [0.75]
episodes = [10, 30, 100]
noise = [false]
seeds = [0, 1]
variant = ["projected"]
sample_random = 5
taus = [1.0, 10.0]
[reference]
fine_grid = 8
sample_grid = 3
sample_random = 10
method = "interpolated"
"#;
    let cfg: SweepConfig = toml::from_str(text).unwrap();
    cfg.check().unwrap();
    cfg
}

/// The report is written from the numbers: its summary counts the rows' outcomes, and every SVG
/// it draws contains its data series (one marker per point), its axis labels and log-axis decade
/// labels (the structure, not the pixels).
#[test]
fn report_summary_and_plots_carry_the_data() {
    let cfg = rates_config();
    let dir = tmp("report");
    run(&cfg, &Registry::builtin(), &dir, (1, 1), false).unwrap();
    let rows = read_rows(&dir).unwrap();
    assert_eq!(rows.len(), 12);
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    let holds = rows.iter().filter(|r| r.holds).count();
    let inf = rows.iter().filter(|r| r.informative).count();
    let summary = md.lines().nth(2).unwrap();
    assert!(
        summary.starts_with("12 points on cyber (2 seeds each)"),
        "{summary}"
    );
    assert!(
        summary.contains(&format!(
            "Theorem 2 held at {holds} of 12 points; {inf} were informative"
        )),
        "{summary}"
    );
    assert!(summary.contains("N_epi^(−r)"), "{summary}");
    let svg = |f: &str| std::fs::read_to_string(dir.join(f)).unwrap();
    let steps = svg("steps_cyber_g08.svg");
    for want in [
        "covering radius ε_S",
        "sup over μ, ã (units of reward)",
        "theorem: lhs",
        "theorem: ε&apos;",
        "step 2: bound",
        "step 2: bound without",
        "step 3: |Q(Proj μ) − Q(μ)|",
        "trivial bound",
        "γ = 0.8",
        "10⁻",
    ] {
        assert!(steps.contains(want), "steps_cyber_g08.svg lacks {want:?}");
    }
    let eps = svg("eps_vs_episodes_cyber.svg");
    for want in [
        "episodes N_epi",
        "ε (units of reward)",
        "κ = 0.75",
        "product of (11)",
        "10¹",
        "10²",
    ] {
        assert!(
            eps.contains(want),
            "eps_vs_episodes_cyber.svg lacks {want:?}"
        );
    }
    // a marker per data point: two n × three N_epi, one series per n (and one per legend entry
    // of data); the product curves have none
    assert_eq!(eps.matches("<circle").count(), 6 + 2, "markers");
    // every figure is embedded in report.md with its caption
    for f in std::fs::read_dir(&dir).unwrap() {
        let f = f.unwrap().file_name().into_string().unwrap();
        if f.ends_with(".svg") {
            assert!(
                md.contains(&format!("]({f})\n\n*")),
                "{f} not embedded with a caption"
            );
        }
    }
    // a noiseless series is deterministic: the report says so and shows it against the product
    assert!(md.contains("| yes |"), "seeds agree to the bit");
    // the CSV has one line per point, with the informative flag
    let csv = std::fs::read_to_string(dir.join("results.csv")).unwrap();
    assert_eq!(csv.lines().count(), 13);
    assert!(csv.lines().next().unwrap().contains(",informative,"));
}

/// The Slurm array script, run as two array tasks (the variables Slurm sets), then `mfrl merge`:
/// the same rows and the same report as the unsharded run (the lines that carry timings aside).
#[test]
fn slurm_shards_merge_to_the_unsharded_report() {
    let cfg = rates_config();
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let dir = tmp("slurm");
    std::fs::create_dir_all(&dir).unwrap();
    let cfg_path = dir.join("sweep.toml");
    std::fs::write(&cfg_path, toml::to_string(&cfg).unwrap()).unwrap();
    let out = dir.join("out");
    for k in [1, 2] {
        let st = std::process::Command::new("bash")
            .arg(root.join("scripts/sweep-slurm.sh"))
            .arg(&cfg_path)
            .arg(&out)
            .env("MFRL", env!("CARGO_BIN_EXE_mfrl"))
            .env("SLURM_ARRAY_TASK_ID", k.to_string())
            .env("SLURM_ARRAY_TASK_MIN", "1")
            .env("SLURM_ARRAY_TASK_COUNT", "2")
            .status()
            .unwrap();
        assert!(st.success(), "task {k}");
    }
    let shards: Vec<PathBuf> = (1..=2)
        .map(|k| out.join("shards").join(k.to_string()))
        .collect();
    assert!(
        shards.iter().all(|s| !read_rows(s).unwrap().is_empty()),
        "both shards ran points"
    );
    merge(&shards, &out).unwrap();
    let whole = dir.join("whole");
    run(&cfg, &Registry::builtin(), &whole, (1, 1), false).unwrap();
    assert_eq!(
        strip(read_rows(&out).unwrap()),
        strip(read_rows(&whole).unwrap())
    );
    let timeless = |d: &PathBuf| -> Vec<String> {
        std::fs::read_to_string(d.join("report.md"))
            .unwrap()
            .lines()
            .map(|l| {
                // the summary's first sentence carries the wall time
                match l.find("). Theorem 2") {
                    Some(i) if l.contains("wall time") => l[i..].to_string(),
                    _ => l.to_string(),
                }
            })
            .collect()
    };
    assert_eq!(timeless(&out), timeless(&whole));
}

/// The paragraphs that proofs/theorem2.md T10 and proofs/corollary3.md C6 embed are those the
/// report code generates from the published rows (regenerate: `mfrl merge` on the folder, then
/// scripts/sweep_claims.py).
#[test]
fn published_claims_are_current() {
    let rows = read_rows(std::path::Path::new("proofs/sweeps/theorem2")).unwrap();
    assert!(!rows.is_empty());
    let c = mfrl::sweep::report::claims(&rows);
    for (page, name, text) in [
        ("proofs/theorem2.md", "T10", &c.theorem2),
        ("proofs/corollary3.md", "C6", &c.corollary3),
    ] {
        let cur = std::fs::read_to_string(page).unwrap();
        let want = mfrl::sweep::report::replace_block(&cur, name, text)
            .unwrap_or_else(|| panic!("{page} has no generated block {name}"));
        assert!(
            cur == want,
            "{page}: block {name} is not current; run `mfrl merge proofs/sweeps/theorem2` and scripts/sweep_claims.py"
        );
    }
    // the claims follow the numbers: change one row's ε and the paragraph changes
    let mut changed = rows.clone();
    let k = changed.iter().position(|r| r.informative).unwrap();
    changed[k].eps *= 0.5;
    assert_ne!(mfrl::sweep::report::claims(&changed).theorem2, c.theorem2);
}

/// Every figure of a report renders to PNG (librsvg's rsvg-convert; CI installs it and sets
/// MFRL_REQUIRE_RSVG) and keeps its text inside the canvas (the structure: every text element
/// starts inside it and its estimated width, 0.6 em a character, ends inside it).
#[test]
fn sweep_figures_render_inside_the_canvas() {
    let cfg = rates_config();
    let dir = tmp("render");
    run(&cfg, &Registry::builtin(), &dir, (1, 1), false).unwrap();
    let have = std::process::Command::new("rsvg-convert")
        .arg("--version")
        .output()
        .is_ok();
    if !have {
        assert!(
            std::env::var_os("MFRL_REQUIRE_RSVG").is_none(),
            "rsvg-convert is required (MFRL_REQUIRE_RSVG set)"
        );
        eprintln!("rsvg-convert not installed: the PNG rendering is not checked here");
    }
    let mut n = 0;
    for f in std::fs::read_dir(&dir).unwrap() {
        let p = f.unwrap().path();
        if p.extension().is_none_or(|e| e != "svg") {
            continue;
        }
        n += 1;
        let s = std::fs::read_to_string(&p).unwrap();
        let mut rest = s.as_str();
        while let Some(i) = rest.find("<text") {
            let after = &rest[i..];
            let open = after.find('>').unwrap();
            let close = after.find("</text>").unwrap();
            let attrs = &after[..open];
            let body = &after[open + 1..close];
            let num = |key: &str| -> f64 {
                let j = attrs.find(&format!(" {key}=\"")).unwrap() + key.len() + 3;
                attrs[j..attrs[j..].find('"').unwrap() + j].parse().unwrap()
            };
            let (x, size) = (num("x"), num("font-size"));
            let w = 0.6 * size * body.chars().count() as f64;
            let (lo, hi) = if attrs.contains("text-anchor=\"middle\"") {
                (x - w / 2.0, x + w / 2.0)
            } else if attrs.contains("text-anchor=\"end\"") {
                (x - w, x)
            } else {
                (x, x + w)
            };
            // rotated axis labels are centred on their own axis
            if !attrs.contains("rotate") {
                assert!(
                    lo >= -1.0 && hi <= 961.0,
                    "{}: text {body:?} spans [{lo:.0}, {hi:.0}] outside the canvas",
                    p.display()
                );
            }
            rest = &after[close..];
        }
        if have {
            let png = p.with_extension("png");
            let o = std::process::Command::new("rsvg-convert")
                .arg(&p)
                .arg("-o")
                .arg(&png)
                .output()
                .unwrap();
            assert!(
                o.status.success(),
                "{}: {}",
                p.display(),
                String::from_utf8_lossy(&o.stderr)
            );
            assert!(
                std::fs::metadata(&png).unwrap().len() > 1000,
                "{}",
                png.display()
            );
        }
    }
    assert!(n >= 2, "{n} figures");
}

/// The noise amplitude is an axis of the points with noise: s = 1 is the full noise to the bit,
/// another s a different model with its own key; points without noise have no amplitude.
#[test]
fn noise_amplitude_axis() {
    use mfrl::model::MeanFieldModel;
    let full = mfrl::model::random::RandomModel::new(1, 3, 0.8, true).unwrap();
    let one = mfrl::model::random::RandomModel::with_noise_scale(1, 3, 0.8, 1.0).unwrap();
    let half = mfrl::model::random::RandomModel::with_noise_scale(1, 3, 0.8, 0.5).unwrap();
    let mu = [0.2, 0.3, 0.5];
    let (mut a, mut b, mut c) = ([0.0; 3], [0.0; 3], [0.0; 3]);
    for e in 0..2 {
        full.step(&mu, 3, e, &mut a);
        one.step(&mu, 3, e, &mut b);
        half.step(&mu, 3, e, &mut c);
        assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits));
        assert_ne!(a.map(f64::to_bits), c.map(f64::to_bits));
    }
    assert!(
        mfrl::model::random::RandomModel::with_noise_scale(1, 3, 0.8, 1.5)
            .unwrap_err()
            .to_string()
            .contains("noise amplitude")
    );
    let mut cfg = tiny();
    cfg.sweep.models = vec!["cyber".into(), "random:1:3".into()];
    cfg.sweep.noise = vec![false, true];
    cfg.sweep.noise_amplitude = vec![0.5, 1.0];
    cfg.check().unwrap();
    let pts = cfg.points();
    assert!(pts.iter().all(|p| p.noise == p.noise_amplitude.is_some()));
    assert!(pts.iter().any(|p| p.key().contains("noise_amplitude=0.5")));
    let keys: std::collections::BTreeSet<String> = pts.iter().map(|p| p.key()).collect();
    assert_eq!(keys.len(), pts.len());
    cfg.sweep.noise_amplitude = vec![1.5];
    assert!(cfg
        .check()
        .unwrap_err()
        .to_string()
        .contains("sweep.noise_amplitude"));
}

/// A folder is resumed only with the same settings: a setting of the rows' new fields (the
/// policy gap's sample) is part of them, and so is the rows' format (a folder of older rows is
/// refused rather than mixed with rows that carry more fields).
#[test]
fn resume_refuses_other_gap_settings_and_row_formats() {
    let cfg = tiny();
    let dir = tmp("format");
    run(&cfg, &Registry::builtin(), &dir, (1, 1), false).unwrap();
    let mut other = cfg.clone();
    other.sweep.gap_sample = 3;
    let e = run(&other, &Registry::builtin(), &dir, (1, 1), false)
        .unwrap_err()
        .to_string();
    assert!(e.contains("gap_sample"), "{e}");
    let j = std::fs::read_to_string(dir.join("journal.json")).unwrap();
    let old = j.replace(
        &format!("\"rows\": {}", mfrl::sweep::ROW_FORMAT),
        "\"rows\": 1",
    );
    assert_ne!(old, j, "the journal records the rows' format");
    std::fs::write(dir.join("journal.json"), old).unwrap();
    assert!(run(&cfg, &Registry::builtin(), &dir, (1, 1), false).is_err());
}
