//! `DIR/run.json`, written by every command that takes `--out DIR`: what produced the folder, so
//! a result can be traced and reproduced — the crate version, the git commit it was built from
//! (when known), the resolved config, the seed, the CPU features (faer picks its kernels by them,
//! which can change the bits of its f64 products; the network core's f32 kernels and Adam give
//! the same bits on every instruction set, and `kernels` names the one that ran), start and end
//! time, and the status.

use std::path::Path;
use std::time::{SystemTime, UNIX_EPOCH};

use serde::Serialize;

use crate::error::{Error, Result};

/// The record of one run.
#[derive(Debug, Clone, Serialize)]
pub struct RunInfo {
    /// The command line's subcommand and arguments.
    pub command: Vec<String>,
    /// The crate's version.
    pub version: String,
    /// The git commit the binary was built from (None outside a git checkout).
    pub git_commit: Option<String>,
    /// The resolved config of the run.
    pub config: serde_json::Value,
    /// The seed, where the command has one.
    pub seed: Option<u64>,
    /// CPU features detected at run time that select different kernels (and so can change bits).
    pub cpu_features: Vec<String>,
    /// The instruction set of the network core's f32 kernels and of Adam's loop (`avx512`, `avx2`
    /// or `portable`: `learn::kernels::Isa::best`, which `MFRL_ISA` caps; every one gives the
    /// same bits). The f64 network's products are faer's, which `MFRL_ISA` does not cap.
    pub kernels: String,
    /// Start time, seconds since the Unix epoch.
    pub started: f64,
    /// End time, seconds since the Unix epoch (None while running).
    pub finished: Option<f64>,
    /// "running", "ok", or "error: …".
    pub status: String,
}

fn now() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

/// The CPU features that change which kernels run.
pub fn cpu_features() -> Vec<String> {
    #[allow(unused_mut)]
    let mut v = Vec::new();
    #[cfg(target_arch = "x86_64")]
    {
        for (name, on) in [
            ("sse4.2", std::is_x86_feature_detected!("sse4.2")),
            ("avx", std::is_x86_feature_detected!("avx")),
            ("avx2", std::is_x86_feature_detected!("avx2")),
            ("fma", std::is_x86_feature_detected!("fma")),
            ("avx512f", std::is_x86_feature_detected!("avx512f")),
        ] {
            if on {
                v.push(name.to_string());
            }
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    v.push(std::env::consts::ARCH.to_string());
    v
}

impl RunInfo {
    /// Starts a record and writes it (status "running") to `dir/run.json`.
    pub fn start(
        dir: &Path,
        command: Vec<String>,
        config: serde_json::Value,
        seed: Option<u64>,
    ) -> Result<Self> {
        let info = RunInfo {
            command,
            version: env!("CARGO_PKG_VERSION").into(),
            git_commit: option_env!("MFRL_GIT_COMMIT")
                .filter(|s| !s.is_empty())
                .map(String::from),
            config,
            seed,
            cpu_features: cpu_features(),
            kernels: crate::learn::kernels::Isa::best().name().into(),
            started: now(),
            finished: None,
            status: "running".into(),
        };
        info.write(dir)?;
        Ok(info)
    }

    /// Records the end and the status and rewrites `dir/run.json`.
    pub fn finish(mut self, dir: &Path, status: std::result::Result<(), String>) -> Result<()> {
        self.finished = Some(now());
        self.status = match status {
            Ok(()) => "ok".into(),
            Err(e) => format!("error: {e}"),
        };
        self.write(dir)
    }

    fn write(&self, dir: &Path) -> Result<()> {
        std::fs::create_dir_all(dir).map_err(|e| Error::io("write", dir, e))?;
        let p = dir.join("run.json");
        let tmp = dir.join("run.json.tmp");
        std::fs::write(
            &tmp,
            serde_json::to_string_pretty(self).expect("serialises"),
        )
        .map_err(|e| Error::io("write", &tmp, e))?;
        std::fs::rename(&tmp, &p).map_err(|e| Error::io("write", &p, e))
    }
}
