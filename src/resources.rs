//! Memory checks before allocation: a command estimates what its parameters need and refuses, with
//! the parameter named, what would not fit, instead of aborting in the allocator.

use crate::error::{Error, Result};

thread_local! {
    static LIMIT: std::cell::Cell<Option<u64>> = const { std::cell::Cell::new(None) };
}

/// Runs `f` with [`available_memory`] taken as `bytes` on this thread (tests of the refusals, which
/// cannot set `MFRL_MEMORY_LIMIT` for one test among threads).
pub fn with_memory_limit<R>(bytes: u64, f: impl FnOnce() -> R) -> R {
    let old = LIMIT.with(|l| l.replace(Some(bytes)));
    let r = f();
    LIMIT.with(|l| l.set(old));
    r
}

/// The memory this process may use, in bytes: `MemAvailable` of /proc/meminfo where there is one
/// (Linux), else 4 GiB. `MFRL_MEMORY_LIMIT` (bytes) overrides it, for tests and shared machines,
/// and [`with_memory_limit`] overrides both on one thread.
pub fn available_memory() -> u64 {
    if let Some(v) = LIMIT.with(|l| l.get()) {
        return v;
    }
    if let Some(v) = std::env::var("MFRL_MEMORY_LIMIT")
        .ok()
        .and_then(|s| s.trim().parse::<u64>().ok())
    {
        return v;
    }
    std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("MemAvailable:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|kb| kb.parse::<u64>().ok())
        })
        .map_or(4 << 30, |kb| kb.saturating_mul(1024))
}

/// Formats a byte count.
pub fn human_bytes(b: u64) -> String {
    let b = b as f64;
    if b >= 1e9 {
        format!("{:.1} GB", b / 1e9)
    } else if b >= 1e6 {
        format!("{:.1} MB", b / 1e6)
    } else {
        format!("{:.0} kB", b / 1e3)
    }
}

/// Refuses `bytes` (what `param` = `value` needs for `what`) when it exceeds half of the available
/// memory.
pub fn check_memory(
    param: &str,
    value: impl std::fmt::Display,
    bytes: u64,
    what: &str,
) -> Result<()> {
    let avail = available_memory();
    if bytes > avail / 2 {
        return Err(Error::range(
            param,
            value,
            format!(
                "a value whose memory fits: it needs {} for {what}, and {} is half of what this machine has available",
                human_bytes(bytes),
                human_bytes(avail / 2)
            ),
        ));
    }
    Ok(())
}
