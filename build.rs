//! Records the git commit the crate is built from (for `run.json`), when built inside a git
//! checkout; otherwise nothing.
//!
//! The script reruns when HEAD moves: it names HEAD's file and the checked-out branch's ref
//! (loose, and `packed-refs`) as git resolves them, so that a worktree (where `.git` is a file,
//! not a folder) works too. It names only paths that exist: cargo treats a missing path as
//! changed, and would rerun the script, and rebuild the crate, on every build.

use std::path::Path;
use std::process::Command;

/// The trimmed standard output of `git ARGS`, or None when git fails or is absent.
fn git(args: &[&str]) -> Option<String> {
    Command::new("git")
        .args(args)
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .filter(|s| !s.is_empty())
}

fn main() {
    let mut watched = Vec::new();
    if git(&["rev-parse", "--is-inside-work-tree"]).as_deref() == Some("true") {
        let mut names = vec!["HEAD".to_string(), "packed-refs".to_string()];
        if let Some(branch) = git(&["symbolic-ref", "-q", "HEAD"]) {
            names.push(branch);
        }
        for name in names {
            if let Some(path) = git(&["rev-parse", "--git-path", &name]) {
                if Path::new(&path).exists() {
                    watched.push(path);
                }
            }
        }
    }
    if watched.is_empty() {
        // outside a checkout: run once (cargo's default would rerun on any file's change)
        watched.push("build.rs".to_string());
    }
    for path in &watched {
        println!("cargo:rerun-if-changed={path}");
    }
    let commit = git(&["rev-parse", "HEAD"]).unwrap_or_default();
    println!("cargo:rustc-env=MFRL_GIT_COMMIT={commit}");
}
