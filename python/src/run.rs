//! Long calls: run on a worker thread with the GIL released, while the calling thread checks for
//! signals every [`POLL`]; Ctrl-C (or any signal handler that raises) returns at once with the
//! handler's exception (`KeyboardInterrupt`) and asks the library to stop
//! (`mfrl::progress::set_cancelled`): its long loops return at their next check, and the
//! Python callbacks of a call (policies, learners) stop calling Python.
//!
//! A Python callback that raises inside a library call (a policy, a learner) stores its
//! exception in the call's [`PyErrors`]; the library call then fails, and the binding raises the
//! stored exception, not the library's message about it.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;

/// How often the calling thread checks for signals.
pub const POLL: Duration = Duration::from_millis(50);
/// How long an interrupted call waits for the worker to stop before returning anyway.
pub const GRACE: Duration = Duration::from_millis(500);

/// Workers still running (an interrupted call may leave its worker to finish its current
/// library step).
static WORKERS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// Whether this thread is a worker (a Python callback that calls the library again runs its
    /// call inline: no second worker, no wait).
    static IN_WORKER: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// The first exception raised by a Python callback during a call.
#[derive(Clone, Default)]
pub struct PyErrors(Arc<Mutex<Option<PyErr>>>);

impl PyErrors {
    /// Keeps `e` if it is the first.
    pub fn store(&self, e: PyErr) {
        let mut g = self.0.lock().unwrap_or_else(|p| p.into_inner());
        if g.is_none() {
            *g = Some(e);
        }
    }

    /// Whether a callback has raised (callbacks then stop calling Python).
    pub fn raised(&self) -> bool {
        self.0.lock().unwrap_or_else(|p| p.into_inner()).is_some() || mfrl::progress::cancelled()
    }

    /// The stored exception, if any.
    pub fn take(&self) -> Option<PyErr> {
        self.0.lock().unwrap_or_else(|p| p.into_inner()).take()
    }

    /// `r`, with a library error replaced by the stored Python exception when there is one
    /// (the library's error is then a consequence of it).
    pub fn resolve<T>(&self, r: PyResult<T>) -> PyResult<T> {
        match r {
            Ok(v) => Ok(v),
            Err(e) => Err(self.take().unwrap_or(e)),
        }
    }
}

fn panic_err(payload: Box<dyn std::any::Any + Send>) -> PyErr {
    let msg = if let Some(s) = payload.downcast_ref::<&str>() {
        s.to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "a Rust panic".to_string()
    };
    pyo3::panic::PanicException::new_err(format!("mfrl panicked (a bug: please report it): {msg}"))
}

/// Whether this is Python's main thread (the only one that receives signals).
fn on_main_thread(py: Python<'_>) -> PyResult<bool> {
    let threading = py.import("threading")?;
    let current = threading.call_method0("current_thread")?;
    let main = threading.call_method0("main_thread")?;
    Ok(current.is(&main))
}

/// Runs `f` on a worker thread with the GIL released; see the module docs. A panic in `f`
/// becomes a `PanicException`.
pub fn interruptible<T, F>(py: Python<'_>, f: F) -> PyResult<T>
where
    T: Send + 'static,
    F: FnOnce() -> PyResult<T> + Send + 'static,
{
    // a bad MFRL_ISA (the kernels' instruction-set cap) is refused before any work, as the CLI does
    crate::convert::OrPy::py(mfrl::learn::kernels::Isa::cap())?;
    if IN_WORKER.with(|w| w.get()) || !on_main_thread(py)? {
        // a callback of a running call (a Python learner or policy calling the library again),
        // or a Python thread other than the main one, where no signal is delivered: run here with
        // the GIL released (a second worker waited on from a rayon thread could starve the pool)
        return py.detach(move || {
            std::panic::catch_unwind(std::panic::AssertUnwindSafe(f))
                .unwrap_or_else(|p| Err(panic_err(p)))
        });
    }
    // a call interrupted earlier may still be finishing its step: let it end, then clear the flag
    while mfrl::progress::cancelled() {
        if WORKERS.load(Ordering::SeqCst) == 0 {
            mfrl::progress::set_cancelled(false);
            break;
        }
        py.detach(|| std::thread::sleep(POLL));
        py.check_signals()?;
    }
    let (tx, rx) = mpsc::channel();
    WORKERS.fetch_add(1, Ordering::SeqCst);
    let spawned = std::thread::Builder::new()
        .name("mfrl-worker".into())
        .spawn(move || {
            IN_WORKER.with(|w| w.set(true));
            let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
            WORKERS.fetch_sub(1, Ordering::SeqCst);
            let _ = tx.send(r);
        });
    if let Err(e) = spawned {
        WORKERS.fetch_sub(1, Ordering::SeqCst);
        return Err(PyRuntimeError::new_err(format!(
            "cannot start a worker thread: {e}"
        )));
    }
    // a Receiver is not Sync: the closures that wait on it borrow it through a mutex
    let rx = Mutex::new(rx);
    let recv = |t: Duration| rx.lock().unwrap_or_else(|p| p.into_inner()).recv_timeout(t);
    loop {
        match py.detach(|| recv(POLL)) {
            Ok(Ok(r)) => return r,
            Ok(Err(p)) => return Err(panic_err(p)),
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                return Err(PyRuntimeError::new_err(
                    "the worker thread ended without a result",
                ))
            }
            Err(mpsc::RecvTimeoutError::Timeout) => {
                if let Err(e) = py.check_signals() {
                    mfrl::progress::set_cancelled(true);
                    // give the library a moment to stop, then return whatever happens
                    let _ = py.detach(|| recv(GRACE));
                    if WORKERS.load(Ordering::SeqCst) == 0 {
                        mfrl::progress::set_cancelled(false);
                    }
                    return Err(e);
                }
            }
        }
    }
}
