//! One check per numerical claim of the paper, and the runner `mfrl paper-checks`.
//!
//! Each check states the claim, the paper's section, the paper's value, what we measure, the
//! tolerance and whether it passes. A failed check is a finding, reported as such.

pub mod corollary3;
pub mod cyber_ddpg;
pub mod cyber_stationary;
pub mod swarm_ddpg;
pub mod swarm_ergodic;
pub mod theorem2;

use serde::Serialize;

/// The outcome of one paper check.
#[derive(Debug, Clone, Serialize)]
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
    /// Extra detail (numbers per case).
    pub detail: serde_json::Value,
}

/// Parses a built-in DDPG config (the files in configs/, included at compile time).
fn ddpg_config(text: &str) -> crate::Result<crate::jobs_ddpg::DdpgFile> {
    toml::from_str(text).map_err(|e| crate::Error::Config {
        path: "configs/ (built in)".into(),
        message: e.to_string(),
    })
}

/// Runs every check; `quick` selects the small versions used by `cargo test`.
pub fn run_all(quick: bool) -> crate::Result<Vec<CheckResult>> {
    Ok(vec![
        cyber_stationary::run(quick)?,
        swarm_ergodic::run(quick)?,
        theorem2::run(quick)?,
        corollary3::run(quick)?,
        cyber_ddpg::run(quick)?,
        swarm_ddpg::run(quick)?,
    ])
}

/// The Markdown report of a set of results.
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
            if r.pass { "pass" } else { "**FAIL**" }
        ));
    }
    s
}
