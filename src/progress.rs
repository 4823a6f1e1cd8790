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

/// Set when a caller asks the long computations to stop (the Python bindings on Ctrl-C).
static CANCELLED: AtomicBool = AtomicBool::new(false);

/// Asks every long computation of the process to stop at its next check (`true`), or clears
/// the request (`false`). The library never sets it itself; the CLI stops on Ctrl-C by exiting.
pub fn set_cancelled(on: bool) {
    CANCELLED.store(on, Ordering::SeqCst);
}

/// Whether a stop was asked for.
pub fn cancelled() -> bool {
    CANCELLED.load(Ordering::SeqCst)
}

/// [`crate::Error::Interrupted`] once a stop was asked for ([`set_cancelled`]): the check that
/// the long loops (MFQ's episodes, the policy gap's sample, bench-learners' and the sweep's runs,
/// DDPG's episodes) make once per unit of work.
pub fn check_cancelled() -> crate::Result<()> {
    if cancelled() {
        Err(crate::Error::Interrupted)
    } else {
        Ok(())
    }
}
