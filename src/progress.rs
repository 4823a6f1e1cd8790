//! Progress bars on stderr for the computations that can take more than a few seconds. The CLI
//! turns them on unless `--json` is given and stderr is not a terminal; the library is silent by
//! default. indicatif draws nothing when stderr is not a terminal.

use std::sync::atomic::{AtomicBool, Ordering};

use indicatif::{ProgressBar, ProgressStyle};

static ENABLED: AtomicBool = AtomicBool::new(false);

/// Turns the bars on or off for the process.
pub fn enable(on: bool) {
    ENABLED.store(on, Ordering::SeqCst);
}

/// Whether bars are on.
pub fn enabled() -> bool {
    ENABLED.load(Ordering::SeqCst)
}

/// A bar of `len` steps labelled `what`, hidden when bars are off.
pub fn bar(len: u64, what: &str) -> ProgressBar {
    if !enabled() {
        return ProgressBar::hidden();
    }
    let b = ProgressBar::new(len);
    b.set_style(
        ProgressStyle::with_template("{msg} {bar:30} {pos}/{len}, {elapsed} elapsed, eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    b.set_message(what.to_string());
    b
}
