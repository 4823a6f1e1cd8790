//! Sound verdicts: every estimate carries its error and every verdict uses it; sups are brackets
//! with a witness; a missing value is null; a resumed run never mixes settings; exit codes say
//! what happened. Each test fails on the defect it names (the review's cases are reproduced).

use super::common;
use common::{light_sup, quick_reference};

use mfrl::eval::{combined_interval, gap_verdict, policy_value, GapVerdict, NoiseEval};
use mfrl::model::random::RandomModel;
use mfrl::model::{ConstantPolicy, MeanFieldModel};
use mfrl::theory::checks::{verdict, CheckSettings, Context, StepId, Verdict};
use serde_json::Value;
use std::path::PathBuf;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_mfrl"))
}

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mfrl-verdicts-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn run(args: &[&str]) -> (i32, Value, String) {
    let o = bin().args(args).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    let v = serde_json::from_slice(&o.stdout).unwrap_or(Value::Null);
    (o.status.code().unwrap_or(-1), v, err)
}

/// V^π of a constant feedback on a model with common noise, horizon 10 (1024 noise paths): the
/// whole tree (exact) against the stratified estimator and plain Monte Carlo over 60 streams each.
/// Both are unbiased and their standard errors are honest: the z-scores of the 60 estimates have
/// mean within 4/√60 of 0 and a standard deviation in [0.6, 1.5] (a wrong variance formula — the
/// leaves' weights p_l instead of p_l² — gives a z spread far outside); with equiprobable leaves
/// (proportional allocation) the stratified standard error is below plain Monte Carlo's at the same
/// number of paths, and falls as more levels are exact (all at 128 paths).
#[test]
fn stratified_values_are_unbiased_with_honest_errors() {
    let m = RandomModel::new(2, 4, 0.9, true).unwrap();
    assert_eq!(m.noise_probs().len(), 2);
    let pol = ConstantPolicy(3);
    let mu0 = vec![0.4, 0.3, 0.2, 0.1];
    let h = 10;
    let exact = policy_value(
        &m,
        &pol,
        &mu0,
        h,
        &NoiseEval {
            paths: 2,
            exact_leaves: 1 << 10,
            seed: 0,
        },
    )
    .unwrap();
    assert!(exact.exact && exact.std_error == 0.0 && exact.exact_levels == h);
    let zs = |leaves: usize| -> (Vec<f64>, f64) {
        let mut z = Vec::new();
        let mut se = 0.0;
        for seed in 0..60 {
            let v = policy_value(
                &m,
                &pol,
                &mu0,
                h,
                &NoiseEval {
                    paths: 128,
                    exact_leaves: leaves,
                    seed,
                },
            )
            .unwrap();
            assert!(!v.exact && v.std_error > 0.0 && v.paths == 128);
            z.push((v.value - exact.value) / v.std_error);
            se += v.std_error / 60.0;
        }
        (z, se)
    };
    for leaves in [1, 4, 64] {
        let (z, _) = zs(leaves);
        let mean = z.iter().sum::<f64>() / z.len() as f64;
        let sd = (z.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (z.len() - 1) as f64).sqrt();
        assert!(
            mean.abs() < 4.0 / 60f64.sqrt(),
            "leaves {leaves}: z mean {mean}"
        );
        assert!((0.6..1.5).contains(&sd), "leaves {leaves}: z sd {sd}");
    }
    let (_, plain) = zs(1);
    let (_, strat) = zs(4);
    let (_, deep) = zs(64);
    assert!(
        strat < plain && deep < strat,
        "SE plain {plain}, 4 leaves {strat}, 64 {deep}"
    );
}

/// With unequal noise probabilities (SIS: 0.1, 0.8, 0.1) the continuations are allocated in
/// proportion to the leaves' probabilities, so the stratified error stays below plain Monte Carlo's
/// at the same number of paths (with an equal number per leaf it would not: the 0.1 leaves would
/// take as many paths as the 0.8 one), and the estimate stays within 4 standard errors of the whole
/// tree (3⁶ = 729 leaves at H = 6).
#[test]
fn proportional_allocation_under_unequal_noise() {
    let m = mfrl::model::declared::Declared::load(std::path::Path::new("models/sis.toml")).unwrap();
    assert_eq!(m.noise_probs().len(), 3);
    let pol = ConstantPolicy(2);
    let mu0 = vec![0.7, 0.3];
    let est = |leaves: usize, seed: u64| {
        policy_value(
            &m,
            &pol,
            &mu0,
            6,
            &NoiseEval {
                paths: 200,
                exact_leaves: leaves,
                seed,
            },
        )
        .unwrap()
    };
    let exact = est(729, 0);
    assert!(exact.exact);
    let (mut plain, mut strat) = (0.0, 0.0);
    for seed in 0..20 {
        let (a, b) = (est(1, seed), est(9, seed));
        assert!((a.value - exact.value).abs() <= 4.0 * a.std_error + 1e-12);
        assert!((b.value - exact.value).abs() <= 4.0 * b.std_error + 1e-12);
        assert!(b.paths >= 200 && b.paths <= 200 + 2 * 9);
        plain += a.std_error;
        strat += b.std_error;
    }
    assert!(strat < plain, "stratified {strat} vs plain {plain}");
}

/// The one gap rule at each of its borders (b = bound, SE = standard error).
#[test]
fn the_gap_verdict_rule() {
    let (b, se) = (1e-3, 1e-4);
    assert_eq!(
        gap_verdict(b + 2.0 * se + 1e-9, b, se),
        Some(GapVerdict::Positive)
    );
    assert_eq!(
        gap_verdict(b + 2.0 * se - 1e-9, b, se),
        Some(GapVerdict::IndistinguishableFromZero)
    );
    assert_eq!(
        gap_verdict(-(b + 2.0 * se) + 1e-9, b, se),
        Some(GapVerdict::IndistinguishableFromZero)
    );
    assert_eq!(
        gap_verdict(-(b + 2.5 * se), b, se),
        Some(GapVerdict::NotDecided)
    );
    assert_eq!(
        gap_verdict(-(b + 3.0 * se) - 1e-9, b, se),
        Some(GapVerdict::ReferenceDefect)
    );
    // a Monte-Carlo error above the reference's bound cannot say "indistinguishable"
    assert_eq!(gap_verdict(0.0, b, 2.0 * b), Some(GapVerdict::NotDecided));
    assert_eq!(gap_verdict(f64::NAN, b, se), None);
}

/// The review's case: two seeds of a deterministic learner with the same Monte-Carlo stream gave
/// a zero-width interval. The interval now holds the Monte-Carlo error: with one seed it is
/// ±1.96·SE, never of zero width while SE > 0; with seeds its half-width is at least the larger of
/// the two sources.
#[test]
fn intervals_hold_the_monte_carlo_error() {
    let (ci, se) = combined_interval(&[-7.9e-4, -7.9e-4], &[2.7e-3, 2.7e-3]);
    let [lo, hi] = ci.unwrap();
    let mc = (2.0f64 * 2.7e-3 * 2.7e-3).sqrt() / 2.0;
    assert!((hi - lo - 2.0 * 1.96 * mc).abs() < 1e-12, "{lo} {hi}");
    assert!((se - mc).abs() < 1e-15);
    let (ci1, _) = combined_interval(&[0.5], &[0.1]);
    let [a, b] = ci1.unwrap();
    assert!((b - a - 2.0 * 1.96 * 0.1).abs() < 1e-12);
    // no Monte-Carlo error and no spread: exact, no interval to give but the point
    let (ci0, se0) = combined_interval(&[0.5], &[0.0]);
    assert!(ci0.is_none() && se0 == 0.0);
}

/// `bench-learners` on the review's models: best-constant is optimal on cyber (its optimal
/// feedback is constant), and under common noise its gap must come out indistinguishable from 0
/// (within the reference's bound and twice the standard error), never "below the optimum", with a
/// standard error recorded and a different stream for each seed.
#[test]
fn best_constant_is_not_better_than_optimal() {
    let d = tmpdir("bc");
    let (code, v, err) = run(&[
        "bench-learners",
        "--suite",
        "quick",
        "--models",
        "cyber-noise,random-2-noise",
        "--learners",
        "best-constant",
        "--seeds",
        "2",
        "--out",
        d.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    for r in v["rows"].as_array().unwrap() {
        let se = r["policy_gap_abs_std_error"].as_f64().unwrap();
        let ci = r["policy_gap_abs_ci95"].as_array().unwrap();
        let w = ci[1].as_f64().unwrap() - ci[0].as_f64().unwrap();
        assert!(se > 0.0 && w > 0.0, "{r}");
        assert_eq!(r["verdict"], "indistinguishable_from_zero", "{r}");
    }
    let rows: Vec<Value> = std::fs::read_to_string(d.join("results.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    // the two seeds of one (model, budget) are evaluated on different paths: their values differ
    let a = rows
        .iter()
        .find(|r| r["model"] == "cyber-noise" && r["seed"] == 0)
        .unwrap();
    let b = rows
        .iter()
        .find(|r| r["model"] == "cyber-noise" && r["seed"] == 1 && r["budget"] == a["budget"])
        .unwrap();
    assert_ne!(a["policy_gap_abs"], b["policy_gap_abs"]);
    let _ = std::fs::remove_dir_all(&d);
}

/// The verdict rule of the checks: certified needs the upper bound, refuted the lower one.
#[test]
fn the_check_verdict_rule() {
    assert_eq!(verdict(Some(0.1), Some(0.2), 0.3), Verdict::Certified);
    assert_eq!(verdict(Some(0.4), Some(0.5), 0.3), Verdict::Refuted);
    assert_eq!(verdict(Some(0.1), None, 0.3), Verdict::Undecided);
    assert_eq!(verdict(Some(0.2), Some(0.4), 0.3), Verdict::Undecided);
    assert_eq!(
        verdict(Some(f64::NAN), Some(f64::NAN), 0.3),
        Verdict::Undecided
    );
    // a NaN anywhere proves nothing: a finite upper bound beside a NaN value is not a certificate
    assert_eq!(verdict(Some(f64::NAN), Some(0.1), 0.3), Verdict::Undecided);
    assert_eq!(verdict(Some(0.4), Some(f64::NAN), 0.3), Verdict::Undecided);
    assert_eq!(verdict(Some(0.1), Some(0.2), f64::NAN), Verdict::Undecided);
}

/// Step 3 on the cyber model at n = 4: its certified upper bound is at least every value of the
/// step's left side found by a search written here, apart from the crate's maximiser (the review
/// found 0.1127 at one μ): 300 uniform points, then a pattern search from the best 3 (mass moved
/// between two states, steps 1/32 halved down to 1/1024). Each value is a rollout per feedback,
/// which is what this test's time goes on (13–17 s beside the other tests, stop 37). Until stop 36 it enumerated Š_24 and
/// 3000 uniform points (39 s), whose largest value was 0.1208; this search finds 0.1280. And the
/// witness reproduces the reported left side.
#[test]
fn step3_upper_bound_is_above_every_value_found() {
    let m = mfrl::model::cyber::CyberParams::default().build().unwrap();
    let s = CheckSettings {
        n: 4,
        reference: quick_reference(),
        sample_random: 40,
        sup: light_sup(),
        ..CheckSettings::default()
    };
    let ctx = Context::build(&m, &s).unwrap();
    let learned = mfrl::learn::Learned {
        policy: Box::new(ConstantPolicy(0)),
        q_table: Some(mfrl::learn::QTable {
            grid: ctx.grid.clone(),
            n_feedbacks: m.n_feedbacks(),
            values: ctx.q_exact.clone(),
        }),
        report: mfrl::learn::TrainingReport {
            status: Default::default(),
            status_note: None,
            learner: "exact Q̌".into(),
            calls: 0,
            updates: 0,
            seconds: 0.0,
            curve_label: String::new(),
            curve: vec![],
            details: Value::Null,
        },
    };
    let t2 = mfrl::theory::checks::theorem2(&ctx, &learned).unwrap();
    let s3 = t2.step(StepId::Step3);
    let upper = s3.lhs_upper.expect("every constant is certified on cyber");
    let rho = ctx.reference.q_bound();
    let nj = m.n_feedbacks();
    let f = |mu: &[f64]| {
        let i = ctx.grid.project_rank(mu);
        (0..nj)
            .map(|j| (ctx.q_ref_grid[i * nj + j] - ctx.reference.q(mu, j)).abs())
            .fold(0.0, f64::max)
    };
    let mut rng = <rand_pcg::Pcg64 as rand::SeedableRng>::seed_from_u64(7);
    let mut pts: Vec<(f64, Vec<f64>)> = (0..300)
        .map(|_| {
            let p = mfrl::simplex::uniform_simplex(4, &mut rng);
            (f(&p), p)
        })
        .collect();
    pts.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut found = pts[0].0;
    for (mut v, mut p) in pts.into_iter().take(3) {
        let mut step = 1.0 / 32.0;
        while step >= 1.0 / 1024.0 {
            let mut better = None;
            for (i, j) in (0..4).flat_map(|i| (0..4).map(move |j| (i, j))) {
                if i == j || p[i] < step {
                    continue;
                }
                let mut q = p.clone();
                q[i] -= step;
                q[j] += step;
                let fq = f(&q);
                if fq > better.as_ref().map_or(v, |b: &(f64, Vec<f64>)| b.0) {
                    better = Some((fq, q));
                }
            }
            match better {
                Some((fq, q)) => (v, p) = (fq, q),
                None => step /= 2.0,
            }
        }
        found = found.max(v);
    }
    assert!(found >= 0.1208, "the enumeration's value: {found}");
    assert!(
        upper >= found + 2.0 * rho,
        "upper {upper} below a value found {found}"
    );
    let w = s3.witness.as_ref().unwrap();
    assert!((f(&w.mu) - w.value).abs() < 1e-12);
    assert!((s3.lhs - (w.value + 2.0 * rho)).abs() < 1e-12);
    assert!(s3.lhs_lower.unwrap() <= s3.lhs && s3.lhs <= upper);
}

fn tiny_sweep(dir: &std::path::Path) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let p = dir.join("tiny.toml");
    std::fs::write(
        &p,
        "[sweep]\nn = [2, 3]\ngamma = [0.87]\nkappa = [0.75]\nepisodes = [30]\nnoise = [false]\nseeds = [0]\n\
         variant = [\"projected\"]\nsample_random = 10\ntaus = [1.0]\n\
         [reference]\ntruncation = 1e-6\nfine_grid = 8\nsample_grid = 3\nsample_random = 10\n\
         [bound]\nmax_cells = 300\nrel_tol = 1e-3\n",
    )
    .unwrap();
    p
}

/// A sweep row and `check theorem2 --sweep-config C --point KEY` are one computation: the same
/// bits. And a rerun into the folder with another learner is refused (exit 2, naming the field),
/// where it used to reuse the MFQ rows as the other learner's; a new value on an axis resumes.
// About 8 s alone, 15 s beside the other tests: four Theorem 2 checks through the CLI (the
// sweep's two points, the check of one of them, the resumed third), each with its certified bounds.
#[test]
fn one_route_for_a_point_and_a_journal_that_refuses_other_settings() {
    let d = tmpdir("sweep");
    let cfg = tiny_sweep(&d);
    let out = d.join("out");
    let (code, _, err) = run(&[
        "sweep",
        "--config",
        cfg.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let rows: Vec<Value> = std::fs::read_to_string(out.join("results.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(rows.len(), 2);
    let row = rows.iter().find(|r| r["point"]["n"] == 3).unwrap();
    let (code, t2, err) = run(&[
        "check",
        "theorem2",
        "--sweep-config",
        cfg.to_str().unwrap(),
        "--point",
        row["key"].as_str().unwrap(),
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    for (a, b) in [
        ("lhs", "lhs"),
        ("eps", "eps"),
        ("eps_prime", "eps_prime"),
        ("lhs_upper", "lhs_upper"),
    ] {
        assert_eq!(row[a], t2[b], "{a}");
    }
    assert_eq!(row["step3_lhs"], t2["steps"][2]["lhs"]);
    assert_eq!(row["witness"], t2["witness"]);
    // another learner into the same folder: refused before anything is written
    let before = std::fs::read_to_string(out.join("results.jsonl")).unwrap();
    let (code, _, err) = run(&[
        "sweep",
        "--config",
        cfg.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--learner",
        "mfq-interpolated",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("learner"), "{err}");
    assert_eq!(
        std::fs::read_to_string(out.join("results.jsonl")).unwrap(),
        before
    );
    // a new n resumes: the two rows kept, one added
    let text = std::fs::read_to_string(&cfg)
        .unwrap()
        .replace("n = [2, 3]", "n = [2, 3, 4]");
    std::fs::write(&cfg, text).unwrap();
    let (code, s, err) = run(&[
        "sweep",
        "--config",
        cfg.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(
        (s["skipped"].as_u64(), s["ran"].as_u64()),
        (Some(2), Some(1))
    );
    // another sample size: refused, naming it
    let text = std::fs::read_to_string(&cfg)
        .unwrap()
        .replace("sample_random = 10\ntaus", "sample_random = 11\ntaus");
    std::fs::write(&cfg, text).unwrap();
    let (code, _, err) = run(&[
        "sweep",
        "--config",
        cfg.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("sample_random"), "{err}");
    let _ = std::fs::remove_dir_all(&d);
}

/// bench-learners and population go through the same journal: another evaluation seed or another
/// number of paths is refused; more agents resume.
#[test]
fn bench_and_population_resume_only_the_same_settings() {
    let d = tmpdir("journal");
    let b = d.join("bench");
    let args = |seed: &'static str| {
        vec![
            "bench-learners",
            "--suite",
            "quick",
            "--models",
            "random-1",
            "--learners",
            "best-constant",
            "--seeds",
            "1",
            "--eval-seed",
            seed,
            "--out",
            b.to_str().unwrap(),
        ]
    };
    let args: Vec<Vec<String>> = ["0", "0", "5"]
        .iter()
        .map(|s| args(s).iter().map(|x| x.to_string()).collect())
        .collect();
    let o = |a: &Vec<String>| bin().args(a).output().unwrap();
    assert!(o(&args[0]).status.success());
    assert!(o(&args[1]).status.success());
    let r = o(&args[2]);
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("eval"), "{r:?}");
    let p = d.join("pop");
    let pop = |agents: &str, paths: &str| {
        bin()
            .args([
                "population",
                "--model",
                "cyber",
                "--policy",
                "constant:3",
                "--agents",
                agents,
                "--paths",
                paths,
                "--horizon",
                "1",
                "--out",
                p.to_str().unwrap(),
                "--json",
            ])
            .output()
            .unwrap()
    };
    assert!(pop("10", "4").status.success());
    assert!(pop("10,20", "4").status.success());
    let r = pop("10,20", "5");
    assert_eq!(r.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&r.stderr).contains("paths"),
        "{r:?}"
    );
    let _ = std::fs::remove_dir_all(&d);
}

/// A power-law rate whose profile interval reaches the end of the searched exponents is unbounded
/// there: that end is null, never −4 or 2 (the review's case printed the search range).
#[test]
fn an_unbounded_rate_interval_has_a_null_end() {
    // three sizes whose errors are all within noise of 0: any exponent fits
    let pts = [
        (30.0, 1e-4, 1e-2),
        (300.0, -2e-4, 1e-2),
        (30000.0, 1e-4, 1e-2),
    ];
    let s = mfrl::population::fit_power(&pts).unwrap();
    let ci = s.ci95.unwrap();
    assert!(ci[0].is_none() || ci[1].is_none(), "{s:?}");
    assert!(s.interval().is_none());
    let j = serde_json::to_value(s).unwrap();
    assert!(j["ci95"][0].is_null() || j["ci95"][1].is_null());
    assert!(s.text().contains('∞'));
}

/// A field a row was written without is null (NaN on read, null in JSON, an empty CSV cell),
/// never 0: the 576 published rows from before ρ_Q was recorded read ρ_Q = 0.
#[test]
fn a_missing_value_is_null_not_zero() {
    let line = std::fs::read_to_string("proofs/sweeps/theorem2/results.jsonl")
        .expect("the published sweep's rows")
        .lines()
        .next()
        .expect("a row")
        .to_string();
    let mut v: Value = serde_json::from_str(&line).unwrap();
    v.as_object_mut().unwrap().remove("reference_q_bound");
    let row: mfrl::sweep::SweepRow = serde_json::from_value(v).unwrap();
    assert!(row.reference_q_bound.is_nan());
    let back = serde_json::to_value(&row).unwrap();
    assert!(back["reference_q_bound"].is_null());
    let d = tmpdir("null");
    std::fs::create_dir_all(&d).unwrap();
    mfrl::sweep::report::write_report(&d, &[row]).unwrap();
    let csv = std::fs::read_to_string(d.join("results.csv")).unwrap();
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let vals: Vec<&str> = lines.next().unwrap().split(',').collect();
    let k = head.iter().position(|h| *h == "reference_q_bound").unwrap();
    assert_eq!(vals[k], "");
    let md = std::fs::read_to_string(d.join("report.md")).unwrap();
    assert!(!md.contains("ρ_Q = 0.000e0"));
    let _ = std::fs::remove_dir_all(&d);
}

/// The population's mean-field value under common noise carries its standard error (0 without).
#[test]
fn the_mean_field_value_carries_its_error() {
    let pop = |model: [&str; 2]| {
        let mut a = vec!["population", model[0], model[1]];
        a.extend([
            "--policy",
            "constant:0",
            "--agents",
            "10",
            "--paths",
            "20",
            "--horizon",
            "2",
            "--json",
        ]);
        run(&a)
    };
    let (code, v, err) = pop(["--model-file", "models/systemic.toml"]);
    assert_eq!(code, 0, "{err}");
    assert!(v["mean_field_std_error"].as_f64().unwrap() > 0.0, "{v}");
    let (code, v, err) = pop(["--model", "cyber"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(
        v["mean_field_std_error"].as_f64(),
        Some(0.0),
        "no common noise: every path is one flow"
    );
}

/// The lattice enumeration of the branch-and-bound's candidates equals brute force (every point of
/// Š_n within the radius), on 4 states at radii from below one grid step to the whole simplex.
#[test]
fn grid_points_near_is_brute_force() {
    use mfrl::simplex::{dist, uniform_simplex, SimplexGrid};
    let g = SimplexGrid::new(6, 4).unwrap();
    let mut rng = <rand_pcg::Pcg64 as rand::SeedableRng>::seed_from_u64(3);
    for k in 0..200 {
        let c = uniform_simplex(4, &mut rng);
        let r = [0.05, 0.17, 0.4, 1.5][k % 4];
        let mut got = mfrl::theory::checks::grid_points_near(&g, &c, r);
        got.sort();
        let want: Vec<usize> = (0..g.size())
            .filter(|&i| dist(&g.point(i), &c) <= r)
            .collect();
        assert_eq!(got, want, "c {c:?} r {r}");
    }
}

/// A table that is wrong is refuted, not "undecided": Q̌ + 1.2 against the claim ε = 0 (on Š_16,
/// where ε' = its ε_S part ≈ 0.94 is informative) has step 1's exact left side 1.2 > 0 (refuted),
/// and its Theorem 2 lower bound, about 1.2 less the reference's error, is above ε' — the verdicts
/// that make `mfrl check` exit 4. The exact table with its measured ε is not refuted anywhere.
#[test]
fn a_wrong_table_is_refuted() {
    let m = mfrl::model::cyber::CyberParams::default().build().unwrap();
    let s = CheckSettings {
        n: 16,
        reference: quick_reference(),
        sample_random: 20,
        sup: light_sup(),
        certify_grid_max: 0,
        ..CheckSettings::default()
    };
    let ctx = Context::build(&m, &s).unwrap();
    let table = |shift: f64| mfrl::learn::Learned {
        policy: Box::new(ConstantPolicy(0)),
        q_table: Some(mfrl::learn::QTable {
            grid: ctx.grid.clone(),
            n_feedbacks: m.n_feedbacks(),
            values: ctx.q_exact.iter().map(|q| q + shift).collect(),
        }),
        report: mfrl::learn::TrainingReport {
            status: Default::default(),
            status_note: None,
            learner: "shifted Q̌".into(),
            calls: 0,
            updates: 0,
            seconds: 0.0,
            curve_label: String::new(),
            curve: vec![],
            details: Value::Null,
        },
    };
    let bad = mfrl::theory::checks::theorem2_with(&ctx, &table(1.2), Some(0.0)).unwrap();
    assert_eq!(bad.step(StepId::Step1).verdict, Verdict::Refuted);
    assert!(bad.eps_prime < 1.0 && bad.informative, "{bad}");
    assert_eq!(bad.verdict, Verdict::Refuted, "{bad}");
    assert!(bad
        .upper_note
        .as_deref()
        .unwrap()
        .contains("certify_grid_max"));
    let good = mfrl::theory::checks::theorem2(&ctx, &table(0.0)).unwrap();
    assert!(
        good.steps.iter().all(|s| s.verdict != Verdict::Refuted),
        "{good}"
    );
    assert_ne!(good.verdict, Verdict::Refuted);
}

/// `solve`'s solvers disagreeing is one of its checks, with the tolerance their certificates give.
#[test]
fn solve_checks_the_solvers_disagreement() {
    let (code, v, err) = run(&["solve", "--model", "cyber", "--grid", "6", "--json"]);
    assert_eq!(code, 0, "{err}");
    let c = &v["checks"]["max_disagreement"];
    assert_eq!(c["value"], v["max_disagreement"]);
    assert!(c["value"].as_f64().unwrap() <= c["tolerance"].as_f64().unwrap());
    assert_eq!(c["ok"], true);
    assert_eq!(v["accurate"], true);
}
