//! Records the git commit the crate is built from (for `run.json`), when built inside a git
//! checkout of this crate; otherwise nothing.
//!
//! The script reruns when HEAD moves: it names HEAD's file, HEAD's reflog (appended at every
//! commit and checkout), a reftable repository's table folder and, on a branch, the branch's
//! loose ref and `packed-refs`, or, while the branch is only in `packed-refs`, the branch refs'
//! folder (a commit then writes its loose ref there), each as git resolves it, so that a
//! worktree (where `.git` is a file, not a folder) works too. It names only paths that exist:
//! cargo treats a missing path as changed, and would rerun the script, and rebuild the crate, on
//! every build. Only a checkout of this crate itself counts: a copy vendored inside another
//! repository records no commit (that repository's HEAD would not be this crate's). Uncommitted
//! changes are not recorded.

use std::path::{Path, PathBuf};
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
    let mut commit = String::new();
    let here = std::env::var("CARGO_MANIFEST_DIR").ok().map(PathBuf::from);
    let top = git(&["rev-parse", "--show-toplevel"]).map(PathBuf::from);
    let own_checkout = match (
        here.and_then(|p| p.canonicalize().ok()),
        top.and_then(|p| p.canonicalize().ok()),
    ) {
        (Some(h), Some(t)) => h == t,
        _ => false,
    };
    if own_checkout {
        let mut names = vec!["HEAD".to_string(), "logs/HEAD".into(), "reftable".into()];
        // on a branch, its ref moves without HEAD's file: watch it where it may be (a detached
        // HEAD moves only with HEAD's file, and a commit on another branch is not this build's);
        // the refs folder only while the branch has no loose ref, since any branch's commit
        // touches it, and each rerun rebuilds the crate
        if let Some(branch) = git(&["symbolic-ref", "-q", "HEAD"]) {
            let loose = git(&["rev-parse", "--git-path", &branch]);
            if !loose.as_deref().is_some_and(|p| Path::new(p).exists()) {
                names.push("refs/heads".into());
            }
            names.extend([branch, "packed-refs".into()]);
        }
        for name in names {
            if let Some(path) = git(&["rev-parse", "--git-path", &name]) {
                if Path::new(&path).exists() {
                    watched.push(path);
                }
            }
        }
        commit = git(&["rev-parse", "HEAD"]).unwrap_or_default();
    }
    if watched.is_empty() {
        // outside a checkout: run once (cargo's default would rerun on any file's change)
        watched.push("build.rs".to_string());
    }
    for path in &watched {
        println!("cargo:rerun-if-changed={path}");
    }
    println!("cargo:rustc-env=MFRL_GIT_COMMIT={commit}");
}
