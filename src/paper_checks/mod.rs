//! One check per numerical claim of the paper, and the runner `mfrl paper-checks`.
//!
//! Each check states the claim, the paper's section, the paper's value, what we measure, the
//! tolerance and whether it passes. A failed check is a finding, reported as such.

pub mod corollary3;
pub mod cyber_ddpg;
pub mod cyber_stationary;
pub mod population;
pub mod swarm_ddpg;
pub mod swarm_ergodic;
pub mod theorem2;

use serde::{Deserialize, Serialize};

/// The outcome of one paper check.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct CheckResult {
    /// The check's name (its file in paper_checks/).
    pub name: String,
    /// The claim, in words.
    pub claim: String,
    /// Where the paper makes it.
    pub section: String,
    /// The paper's value, as printed.
    pub paper_value: String,
    /// What this crate measures.
    pub ours: String,
    /// The tolerance, in words.
    pub tolerance: String,
    /// Whether the check passes.
    pub pass: bool,
    /// For a bound: whether it is informative (below the trivial bound that any input in range
    /// satisfies); a pass that is not informative is reported as "holds, vacuous here".
    #[serde(default)]
    pub informative: Option<bool>,
    /// Extra detail (numbers per case).
    pub detail: serde_json::Value,
}

/// The reference settings of the quick checks (as in `cargo test`): fine grid 16, a certificate
/// sample of Š_4 and 40 random points.
fn quick_reference() -> crate::exact::reference::ReferenceSettings {
    crate::exact::reference::ReferenceSettings {
        fine_grid: 16,
        sample_grid: 4,
        sample_random: 40,
        ..Default::default()
    }
}

/// Parses a built-in DDPG config (the files in configs/, included at compile time).
fn ddpg_config(text: &str) -> crate::Result<crate::config::Config> {
    crate::config::Config::from_toml(text, "configs/ (built in)")
}

/// Where a DDPG check trains: `work` (checkpointed there, so that a rerun resumes: the bool is
/// true) or a fresh temporary folder (emptied first) that [`ddpg_done`] removes.
fn ddpg_dir(name: &str, quick: bool, work: Option<&std::path::Path>) -> (std::path::PathBuf, bool) {
    match work {
        Some(w) => (w.to_path_buf(), true),
        None => {
            // removed first: a folder left by a killed run of an earlier process with the same id
            // would otherwise be resumed
            let d = std::env::temp_dir()
                .join(format!("mfrl-paper-{name}-{}-{quick}", std::process::id()));
            let _ = std::fs::remove_dir_all(&d);
            (d, false)
        }
    }
}

/// Removes a DDPG check's temporary folder (a `work` folder is kept for resuming).
fn ddpg_done(dir: &std::path::Path, resume: bool) {
    if !resume {
        let _ = std::fs::remove_dir_all(dir);
    }
}

/// The checks in report order.
pub const NAMES: [&str; 8] = [
    "cyber_stationary",
    "cyber_mu10",
    "swarm_ergodic",
    "theorem2",
    "corollary3",
    "population",
    "cyber_ddpg",
    "swarm_ddpg",
];

/// Runs every check (`quick`: the small versions used by `cargo test`), writing each result to `out/checks/NAME.json` as it finishes (atomically) and
/// reusing the results already there, so a killed run loses at most the check in progress; the
/// DDPG checks keep their checkpoints in `out/work/NAME` and resume from them.
pub fn run_all_in(quick: bool, out: &std::path::Path) -> crate::Result<Vec<CheckResult>> {
    run_some_in(quick, &NAMES, out)
}

/// An error naming the first of `names` that is not a check of [`NAMES`], and the list.
/// An empty list, or an empty name in it, is refused too.
pub fn check_names(names: &[&str]) -> crate::Result<()> {
    let allowed = || format!("a comma-separated list of: {}", NAMES.join(", "));
    if names.is_empty() {
        return Err(crate::Error::range("--only", "no check", allowed()));
    }
    match names.iter().find(|n| !NAMES.contains(n)) {
        Some(&"") => Err(crate::Error::range("--only", "an empty name", allowed())),
        Some(bad) => Err(crate::Error::range("--only", format!("`{bad}`"), allowed())),
        None => Ok(()),
    }
}

/// [`run_all_in`] for the checks `names` only (each one of [`NAMES`], else an error naming it and
/// the list), in report order.
pub fn run_some_in(
    quick: bool,
    names: &[&str],
    out: &std::path::Path,
) -> crate::Result<Vec<CheckResult>> {
    check_names(names)?;
    let checks = out.join("checks");
    std::fs::create_dir_all(&checks).map_err(|e| crate::Error::io("write", &checks, e))?;
    let mut results = Vec::new();
    for name in NAMES.into_iter().filter(|n| names.contains(n)) {
        let path = checks.join(format!("{name}.json"));
        let done = std::fs::read_to_string(&path)
            .ok()
            .and_then(|t| serde_json::from_str::<Saved>(&t).ok())
            .filter(|s| s.quick == quick);
        let r = match done {
            Some(s) => s.result,
            None => {
                let work = out.join("work").join(name);
                let r = match name {
                    "cyber_stationary" => cyber_stationary::run(quick)?.remove(0),
                    "cyber_mu10" => cyber_stationary::run(quick)?.remove(1),
                    "swarm_ergodic" => swarm_ergodic::run(quick)?,
                    "theorem2" => theorem2::run(quick)?,
                    "corollary3" => corollary3::run(quick)?,
                    "population" => population::run(quick)?,
                    "cyber_ddpg" => cyber_ddpg::run_in(quick, Some(&work))?,
                    _ => swarm_ddpg::run_in(quick, Some(&work))?,
                };
                let tmp = checks.join(format!("{name}.json.tmp"));
                let text = serde_json::to_string_pretty(&Saved {
                    quick,
                    result: r.clone(),
                })
                .expect("results serialise");
                std::fs::write(&tmp, text).map_err(|e| crate::Error::io("write", &tmp, e))?;
                std::fs::rename(&tmp, &path).map_err(|e| crate::Error::io("write", &path, e))?;
                r
            }
        };
        results.push(r);
    }
    Ok(results)
}

/// A finished check on disk.
#[derive(Serialize, Deserialize)]
struct Saved {
    quick: bool,
    result: CheckResult,
}

/// The Markdown report of a set of results (the checks of [`NAMES`] without a result are named
/// below the table as not run).
pub fn markdown(results: &[CheckResult]) -> String {
    let mut s = String::from("# Paper checks\n\n| check | claim | section | paper | ours | tolerance | result |\n| --- | --- | --- | --- | --- | --- | --- |\n");
    let esc = |t: &str| t.replace('|', "\\|");
    for r in results {
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} |\n",
            r.name,
            esc(&r.claim),
            esc(&r.section),
            esc(&r.paper_value),
            esc(&r.ours),
            esc(&r.tolerance),
            match (r.pass, r.informative) {
                (false, _) => "**FAIL**",
                (true, Some(false)) => "holds, vacuous here",
                (true, _) => "pass",
            }
        ));
    }
    let missing: Vec<&str> = NAMES
        .into_iter()
        .filter(|n| !results.iter().any(|r| r.name == *n))
        .collect();
    if !missing.is_empty() {
        s.push_str(&format!(
            "\nNot run here (`--only`): {}.\n",
            missing.join(", ")
        ));
    }
    s
}

/// Writes `out/report.md` and `out/report.json` for `results`; returns the Markdown.
pub fn write_reports(results: &[CheckResult], out: &std::path::Path) -> crate::Result<String> {
    let md = markdown(results);
    let jpath = out.join("report.json");
    let mpath = out.join("report.md");
    std::fs::write(
        &jpath,
        serde_json::to_string_pretty(results).expect("reports serialise"),
    )
    .map_err(|e| crate::Error::io("write", &jpath, e))?;
    std::fs::write(&mpath, &md).map_err(|e| crate::Error::io("write", &mpath, e))?;
    Ok(md)
}

/// What `mfrl paper-checks` prints: every check, the counts, the report's Markdown.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Every check.
    pub checks: Vec<CheckResult>,
    /// Checks that pass.
    pub passed: usize,
    /// Checks that pass vacuously here (their bound is not informative).
    pub vacuous: usize,
    /// Checks that fail.
    pub failed: usize,
    /// The output folder.
    pub out: String,
    /// report.md's text.
    #[serde(skip)]
    pub markdown: String,
}

impl Summary {
    /// The summary of `checks`, whose report.md is `markdown`, written to `out`.
    pub fn of(checks: Vec<CheckResult>, markdown: String, out: &std::path::Path) -> Self {
        let passed = checks.iter().filter(|r| r.pass).count();
        let vacuous = checks
            .iter()
            .filter(|r| r.pass && r.informative == Some(false))
            .count();
        Summary {
            failed: checks.len() - passed,
            checks,
            passed,
            vacuous,
            out: out.display().to_string(),
            markdown,
        }
    }
}

impl std::fmt::Display for Summary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "{}\n{} of {} checks pass ({} of them vacuous here); written to {}",
            self.markdown,
            self.passed,
            self.checks.len(),
            self.vacuous,
            self.out
        )
    }
}
