//! # mfrl — mean-field control and reinforcement learning, checked against exact solvers
//!
//! This crate implements Carmona, Laurière and Tan, *Model-Free Mean-Field Reinforcement Learning:
//! Mean-Field MDP and Mean-Field Q-Learning* (2019), and measures it:
//!
//! * [`model`]: the mean-field MDP on the simplex (paper eq. (4)–(6), (9)) with a finite common
//!   noise, as a known model and as a simulator; policies; the cyber-security model of Example 1,
//!   the swarm oracle of Example 2, seeded random models.
//! * [`simplex`]: the grid Š_n, its exact projection Proj_Š, its covering radius ε_S (assumption
//!   (A3)), barycentric interpolation, uniform sampling of the simplex.
//! * [`bellman`]: the one Bellman backup (eq. (8)–(10)), the one greedy choice and its tie rule,
//!   the one rollout, shared by every solver and evaluator.
//! * [`exact`]: value iteration, policy iteration (faer sparse LU) and the linear program (clarabel)
//!   for the projected problem (eq. (10)); a certified reference for the true V and Q; the ergodic
//!   swarm solver.
//! * [`learn`]: the [`learn::Learner`] trait and the learners: MFQ (Algorithm 1), DDPG
//!   (Algorithm 2) with its network core, two floor baselines.
//! * [`lq`]: linear-quadratic mean-field control (Carmona, Laurière, Tan, arXiv:1910.04295):
//!   the exact solution by two discounted Riccati equations, the exact cost and gradient of any
//!   linear feedback, the mean-field flow and N agents, policy gradient (exact, natural, Adam,
//!   model-free).
//! * [`eval`]: the harness that scores any learner against the certified reference
//!   (`q_error`, `policy_gap_abs`, `policy_gap_rel`, each with its standard error and verdict;
//!   V^π under common noise by the exact first levels of the noise tree and stratified Monte
//!   Carlo), rollouts, `mfrl bench-learners`.
//! * [`theory`]: the constants of (A1)–(A3) and (B), and the checks of Theorem 2 and Corollary 3
//!   for any learner's Q-table.
//! * [`sweep`]: parameter sweeps of those checks (parallel, resumable, shardable) and their report.
//! * [`journal`]: the one resumable journal of every runner that writes rows to a folder (sweep,
//!   bench-learners, population): a rerun resumes only what was computed with the same settings.
//! * [`metrics`]: Bellman residuals and distances, computed apart from the solvers they judge.
//! * [`config`]: TOML configs with documented defaults and the one rule defaults < file < flags.
//! * [`plot`]: the one SVG style of every report; [`run_info`]: `run.json`; [`resources`]:
//!   memory checks before allocation.
//! * [`population`]: the finite N-agent system the mean field approximates (exact multinomial
//!   steps) and J^N against J, the agents as simulators learners train on (tabular, and the
//!   relaxed view for DDPG); [`population::particles`]: the swarm's N particles on the torus
//!   (Heun or Euler–Maruyama) under a feedback of their histogram, against the ergodic solution.
//! * [`paper_checks`]: one check per numerical claim of the paper, and their runner.
//!
//! Conventions: f64 throughout; randomness is a seeded [`rand_pcg::Pcg64`] passed in (same seed,
//! same bits); bad input is an [`Error`] naming the parameter, its value and the allowed range;
//! not converging is a status inside a report.
//!
//! ## References
//! * R. Carmona, M. Laurière, Z. Tan (2019), arXiv:1910.12802.
//! * R. Carmona, F. Delarue (2018), *Probabilistic Theory of Mean Field Games* I, §7.2.3.
//! * J. H. Conway, N. J. A. Sloane, *Sphere Packings, Lattices and Groups*, ch. 4 (A_n).

#![warn(missing_docs)]
#![deny(clippy::float_cmp)]
// `n % k == 0` is kept (clippy suggests `is_multiple_of`, stable since 1.87, once the MSRV passed
// it): the tested files would change under their mutation records (proofs/mutation.md) for no
// change in behaviour.
#![allow(clippy::manual_is_multiple_of)]

pub mod app;
pub mod bellman;
pub mod cli;
pub mod config;
pub mod error;
pub mod eval;
pub mod exact;
pub mod journal;
pub mod learn;
pub mod lq;
pub mod metrics;
pub mod model;
pub mod paper_checks;
pub mod plot;
pub mod population;
pub mod progress;
pub mod resources;
pub mod run_info;
pub mod simplex;
pub mod stats;
pub mod supremum;
pub mod sweep;
pub mod theory;

pub use error::{Error, Result};
