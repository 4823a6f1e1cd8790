//! The application layer: runners that write folders (a results journal, CSV, reports, plots,
//! `run.json`), above the learners ([`crate::learn`]), the harness ([`crate::eval`]), the exact
//! solvers ([`crate::exact`]) and the models ([`crate::model`]), which write nothing.
//!
//! * [`bench`]: `mfrl bench-learners`, every learner of a suite scored by the harness.
//! * [`ddpg`]: `mfrl ddpg`, checkpointed DDPG training runs with their figures and summary.
//! * [`mfq`]: `mfrl mfq`, MFQ measured by the harness with its own figures.
//! * [`robust_profile`]: `mfrl robust-profile`, the cost of each radius's robust policy under
//!   drifted noise laws (proofs/robust.md R5).
//!
//! The sweep of the theorem checks ([`crate::sweep`]) and the population runner
//! ([`crate::population::run_to`]) are runners too, over the same journal ([`crate::journal`]).

pub mod bench;
pub mod ddpg;
pub mod mfq;
pub mod robust_profile;
