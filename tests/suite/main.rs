//! The integration tests, in one test binary so that the crate's generics are instantiated and
//! linked once (instead of once per file) and the tests of every file share the test threads;
//! each module is one former test file, and `cargo test --release MODULE::` runs one of them.
//! `scripts/mutants.sh` runs the modules that exercise a scope of the numerical core.

mod bad_input;
mod bellman;
mod cli;
mod cli_models;
mod common;
mod constants;
mod corollary3;
mod cyber;
mod ddpg;
mod declared;
mod docs_commands;
mod ergodic;
mod fuzz_cli;
mod kernels;
mod learners;
mod lq;
mod lq_learners;
mod metrics;
mod mfq;
mod model_source;
mod nn;
mod particles;
mod plots;
mod population;
mod projected_tables;
mod readme;
mod reference;
mod robust;
mod robust_files;
mod robust_theorem2;
mod simplex;
mod solve_checks;
mod solvers_agree;
mod statuses;
mod suites;
mod supremum;
mod swarm;
mod sweep;
mod teeth;
mod theorem2;
mod verdicts;
