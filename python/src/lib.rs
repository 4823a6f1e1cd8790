//! `mfrl._native`: the compiled module behind the Python package `mfrl` (python/mfrl).
//!
//! Every function here is a thin binding over the library's own code path — the model sources
//! (`mfrl::model::source`, `mfrl::config`), the exact solvers (`mfrl::exact::solve`), the certified
//! reference, the harness (`mfrl::eval`), the theorem checks (`mfrl::theory::checks`), the learner
//! registry and the runners of `mfrl::app` and `mfrl::sweep` — so that a figure computed from
//! Python has the same bits as the CLI's. Reports cross the boundary as the CLI's JSON (serde),
//! parsed into Python objects; tables cross as numpy arrays, moved without a copy.
//!
//! Behaviour: an `mfrl::Error` becomes a `ValueError` (bad input: the message names the parameter
//! and its allowed range) or an `OSError`; a wrong Python type a `TypeError`; a Rust panic a
//! `pyo3_runtime.PanicException` (never an abort). Long calls run on a worker thread with the
//! GIL released while the calling thread checks for signals every 50 ms: Ctrl-C raises
//! `KeyboardInterrupt` at once and asks the library to stop ([`run::interruptible`]).

#![warn(missing_docs)]
#![deny(clippy::float_cmp)]

use pyo3::prelude::*;

mod checks;
mod convert;
mod learners;
mod model;
mod run;
mod sim;

/// The compiled module `mfrl._native`.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    use std::io::IsTerminal;
    // progress bars on stderr when it is a terminal, as the CLI draws them
    mfrl::progress::enable(std::io::stderr().is_terminal());
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<model::Model>()?;
    m.add_class::<model::Grid>()?;
    m.add_class::<model::ReferenceFunction>()?;
    m.add_class::<sim::Simulator>()?;
    m.add_class::<learners::LearnedPolicy>()?;
    m.add_function(wrap_pyfunction!(checks::check_theorem2, m)?)?;
    m.add_function(wrap_pyfunction!(checks::check_corollary3, m)?)?;
    m.add_function(wrap_pyfunction!(checks::gap_verdict, m)?)?;
    m.add_function(wrap_pyfunction!(learners::learn, m)?)?;
    m.add_function(wrap_pyfunction!(learners::mfq, m)?)?;
    m.add_function(wrap_pyfunction!(learners::bench_learners, m)?)?;
    m.add_function(wrap_pyfunction!(learners::sweep, m)?)?;
    m.add_function(wrap_pyfunction!(learners::ddpg, m)?)?;
    m.add_function(wrap_pyfunction!(learners::learners, m)?)?;
    m.add_function(wrap_pyfunction!(set_progress, m)?)?;
    m.add_function(wrap_pyfunction!(_panic, m)?)?;
    Ok(())
}

/// Turns the library's progress bars (on stderr) on or off; by default they are on when stderr
/// is a terminal.
#[pyfunction]
fn set_progress(on: bool) {
    mfrl::progress::enable(on);
}

/// Panics inside a long call's worker (`in_worker`) or on the calling thread: what a bug in the
/// library would do. The tests check that it reaches Python as `PanicException`, not an abort.
#[pyfunction]
fn _panic(py: Python<'_>, in_worker: bool) -> PyResult<()> {
    if in_worker {
        run::interruptible(py, || -> PyResult<()> {
            panic!("a deliberate panic (mfrl._native._panic)")
        })
    } else {
        panic!("a deliberate panic (mfrl._native._panic)")
    }
}
