//! The `mfrl` command line as a library function over a learner registry: [`run`].
//!
//! Each subcommand parses its flags, resolves one effective config by one rule (defaults <
//! `--config FILE` < flags, [`crate::config::Config::resolve`]), calls one library function and
//! prints its report (`--json`: one JSON object on stdout). Bad input exits with code 2 and a
//! message naming the parameter and its allowed range; a report whose a-posteriori checks fail
//! exits 3; a refuted theorem, proof step or audit exits 4.
//!
//! A user's binary adds its learner to the registry and gets every subcommand for it
//! (`examples/new_learner.rs`):
//!
//! ```no_run
//! use mfrl::learn::registry::Registry;
//! fn main() -> std::process::ExitCode {
//!     let registry = Registry::builtin(); // .with(my_learner_entry())
//!     mfrl::cli::run(std::env::args_os(), &registry)
//! }
//! ```

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};
use serde::Serialize;

use crate::config::{Config, ModelName, Overrides};
use crate::error::{Error, Result};
use crate::eval::EvalSettings;
use crate::exact::SolverName;
use crate::learn::mfq::MfqSpec;
use crate::learn::registry::{LearnerContext, LearnerSpec, Registry};
use crate::run_info::RunInfo;

#[derive(Parser)]
#[command(
    name = "mfrl",
    version,
    about = "Mean-field control and RL: exact solvers, learners and theorem checks (Carmona, Laurière, Tan)"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Args, Clone)]
struct Common {
    /// Print one JSON object on stdout instead of text.
    #[arg(long, global = true)]
    json: bool,
    /// A TOML config (see the README); flags override it.
    #[arg(long, global = true)]
    config: Option<PathBuf>,
    /// The model: cyber, swarm (rollout, population) or random:SEED[:D] (a seeded random model on
    /// D = 2..4 states, default 3, γ = --gamma or 0.8, no common noise).
    #[arg(long)]
    model: Option<String>,
    /// A declared model (models/*.toml, see the README's "Define a model") instead of --model.
    #[arg(long)]
    model_file: Option<PathBuf>,
    /// Δt, the time step (cyber: default 0.2).
    #[arg(long, allow_negative_numbers = true)]
    dt: Option<f64>,
    /// γ per step (default: 0.5 per unit of time, γ = 0.5^Δt).
    #[arg(long, allow_negative_numbers = true)]
    gamma: Option<f64>,
    /// Time stepping: euler (default) or expm (cyber); implicit or explicit (swarm).
    #[arg(long)]
    scheme: Option<String>,
}

impl Common {
    fn resolve(&self) -> Result<Config> {
        Config::resolve(
            self.config.as_deref(),
            &Overrides {
                model: self.model.clone(),
                model_file: self.model_file.clone(),
                dt: self.dt,
                gamma: self.gamma,
                scheme: self.scheme.clone(),
            },
        )
    }
}

/// The learner's settings on the command line: each flag given sets the setting of its name
/// (the learner's defaults otherwise: MFQ's are κ = 0.75, N_epi = 1000, exploring starts,
/// ε = 0.3, restart 50, projected); `--set KEY=VALUE` sets any other.
#[derive(Args, Clone)]
struct LearnArgs {
    /// The grid resolution N.
    #[arg(long, default_value_t = 4)]
    grid: usize,
    /// κ ∈ (½, 1) of the learning rates (assumption (A5)) [MFQ default: 0.75].
    #[arg(long, allow_negative_numbers = true)]
    kappa: Option<f64>,
    /// N_epi [MFQ default: 1000].
    #[arg(long)]
    episodes: Option<usize>,
    /// The target [MFQ default: projected].
    #[arg(long, value_enum)]
    variant: Option<VariantArg>,
    /// How pairs are visited [MFQ default: exploring-starts].
    #[arg(long, value_enum)]
    visit: Option<VisitArg>,
    /// ε of the trajectory's ε-greedy exploration [MFQ default: 0.3].
    #[arg(long, allow_negative_numbers = true)]
    epsilon: Option<f64>,
    /// Steps between restarts of the trajectory [MFQ default: 50].
    #[arg(long)]
    restart: Option<usize>,
    /// Any setting of the learner, KEY=VALUE (repeatable; `mfrl learners` lists them).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// The seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

/// MFQ's target.
#[derive(Clone, Copy, clap::ValueEnum)]
enum VariantArg {
    /// max Q̌(Proj μ', ·) (Algorithm 1).
    Projected,
    /// Σ_k w_k(μ') max Q̌(μ̌_k, ·).
    Interpolated,
}

/// How MFQ visits pairs.
#[derive(Clone, Copy, clap::ValueEnum)]
enum VisitArg {
    /// Every pair once per episode.
    ExploringStarts,
    /// One ε-greedy trajectory.
    Trajectory,
}

impl LearnArgs {
    /// The spec of learner `name` with the settings given on the command line.
    fn spec(&self, name: &str) -> Result<LearnerSpec> {
        // NaN and ±∞ have no JSON value: refused by name here, not read as null by the registry
        for (flag, x) in [("kappa", self.kappa), ("epsilon", self.epsilon)] {
            if let Some(x) = x.filter(|x| !x.is_finite()) {
                return Err(Error::range(flag, x, "a finite number"));
            }
        }
        let mut spec = LearnerSpec::named(name);
        if let Some(k) = self.kappa {
            spec = spec.with("kappa", k);
        }
        if let Some(e) = self.episodes {
            spec = spec.with("episodes", e);
        }
        if let Some(v) = self.variant {
            spec = spec.with(
                "variant",
                match v {
                    VariantArg::Projected => "projected",
                    VariantArg::Interpolated => "interpolated",
                },
            );
        }
        if let Some(v) = self.visit {
            spec = spec.with(
                "visit",
                match v {
                    VisitArg::ExploringStarts => "exploring-starts",
                    VisitArg::Trajectory => "trajectory",
                },
            );
        }
        if let Some(e) = self.epsilon {
            spec = spec.with("epsilon", e);
        }
        if let Some(r) = self.restart {
            spec = spec.with("restart", r);
        }
        for kv in &self.set {
            let (k, v) = crate::learn::registry::parse_setting(kv)?;
            if k == "grid" {
                // the check's grid and the table's must be one: --grid sets both
                return Err(Error::range(
                    "set",
                    kv,
                    "a setting other than grid (use --grid N)",
                ));
            }
            spec.settings.insert(k, v);
        }
        Ok(spec)
    }

    /// MFQ's settings from the flags (`mfrl mfq`).
    fn mfq_settings(&self) -> Result<crate::learn::mfq::MfqSettings> {
        let spec = MfqSpec::resolve(self.grid, &self.spec("mfq")?.settings)?;
        spec.check()?;
        let s = spec.settings(self.seed);
        s.check()?;
        Ok(s)
    }

    fn context(&self) -> LearnerContext {
        LearnerContext {
            grid: self.grid,
            ..LearnerContext::default()
        }
    }
}

fn parse_list(name: &str, s: &str) -> Result<Vec<f64>> {
    s.split(',')
        .map(|t| {
            t.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite() && *v > 0.0)
                .ok_or_else(|| Error::range(name, s, "comma-separated positive numbers"))
        })
        .collect()
}

fn parse_nonneg_list(name: &str, s: &str, range: &str) -> Result<Vec<f64>> {
    s.split(',')
        .map(|t| {
            t.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite() && *v >= 0.0)
                .ok_or_else(|| Error::range(name, s, range))
        })
        .collect()
}

/// The model under the noise law of `--eval-noise` (comma-separated probabilities), if given.
fn eval_model(
    model: &crate::model::any::FiniteModel,
    spec: Option<&str>,
) -> Result<Option<crate::model::any::FiniteModel>> {
    let Some(spec) = spec else { return Ok(None) };
    let probs: Vec<f64> = spec
        .split(',')
        .map(|t| {
            t.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite() && (0.0..=1.0).contains(v))
                .ok_or_else(|| {
                    Error::range(
                        "eval-noise",
                        spec,
                        "comma-separated probabilities in [0, 1] summing to 1",
                    )
                })
        })
        .collect::<Result<_>>()?;
    model.with_noise_probs(&probs).map(Some)
}

fn parse_init(s: &str) -> Result<Vec<f64>> {
    s.split(',')
        .map(|t| {
            t.trim().parse::<f64>().map_err(|_| {
                Error::range(
                    "init",
                    s,
                    "comma-separated numbers, e.g. 0.25,0.25,0.25,0.25",
                )
            })
        })
        .collect()
}

#[derive(Subcommand)]
enum Cmd {
    /// Solve the projected problem (paper eq. (10)) on the grid Š_N by VI, PI and/or the LP.
    Solve {
        #[command(flatten)]
        common: Common,
        /// The grid resolution N.
        #[arg(long, default_value_t = 20)]
        grid: usize,
        /// vi, pi, lp or all.
        #[arg(long, default_value = "all")]
        solver: String,
        /// `all`: add `table`, every grid point's value, action and action parameters.
        #[arg(long, value_parser = ["all", "none"])]
        values: Option<String>,
        /// Evaluate the greedy policy under other probabilities of the same noise outcomes
        /// (comma separated): `eval_value` beside each value.
        #[arg(long)]
        eval_noise: Option<String>,
        #[command(flatten)]
        robust: RobustArgs,
    },
    /// The certified reference V* on the continuous simplex at the model's standard distributions.
    Reference {
        #[command(flatten)]
        common: Common,
        /// The projected problem's grid to compare with.
        #[arg(long, default_value_t = 20)]
        grid: usize,
        #[command(flatten)]
        robust: RobustArgs,
    },
    /// Roll out a policy on the unprojected dynamics.
    Rollout {
        #[command(flatten)]
        common: Common,
        /// cyber: reference or projected; swarm: ergodic.
        #[arg(long, default_value = "reference")]
        policy: String,
        /// The grid of the projected policy.
        #[arg(long, default_value_t = 20)]
        grid: usize,
        /// The initial distribution: cyber: DI,DS,UI,US comma separated; swarm: gaussian:MEAN,STD or ergodic.
        #[arg(long)]
        init: Option<String>,
        /// The horizon T in units of time.
        #[arg(long, default_value_t = 10.0, allow_negative_numbers = true)]
        horizon: f64,
        /// Also evaluate the policy under other probabilities of the same noise outcomes (comma
        /// separated): `eval_value` beside `nominal_value`.
        #[arg(long)]
        eval_noise: Option<String>,
        /// The seed of the Monte-Carlo paths of `--eval-noise`.
        #[arg(long, default_value_t = 0)]
        eval_seed: u64,
    },
    /// The finite population: N agents under a mean-field policy, J^N against J for each N (the
    /// swarm: N particles under the ergodic control against J_h).
    Population {
        #[command(flatten)]
        common: Common,
        /// reference, projected or constant:<feedback index>; the swarm: ergodic.
        #[arg(long)]
        policy: Option<String>,
        /// The grid of the projected policy.
        #[arg(long, default_value_t = 20)]
        grid: usize,
        /// The population sizes N, comma separated.
        #[arg(long, default_value = "10,100,1000,10000,100000")]
        agents: String,
        /// Paths per N (default 200; the swarm: 20).
        #[arg(long)]
        paths: Option<usize>,
        /// The horizon T in units of time (default 10; the swarm: 2, averaged over [T/2, T]).
        #[arg(long, allow_negative_numbers = true)]
        horizon: Option<f64>,
        /// The initial distribution, comma separated (default: the model's first standard start);
        /// the swarm: ergodic (default) or gaussian:MEAN,STD.
        #[arg(long)]
        init: Option<String>,
        /// The seed of the paths.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// The swarm: particle sub-steps per step Δt of the oracle.
        #[arg(long, default_value_t = 4)]
        substeps: usize,
        /// The swarm: the particles' sub-step scheme, heun (weak order 2) or euler (Euler–Maruyama).
        #[arg(long, default_value = "heun", value_parser = ["heun", "euler"])]
        particle_scheme: String,
        /// Write rows.jsonl (one line per N as it finishes; a rerun resumes), population.csv and
        /// population.svg here.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// The ergodic swarm problem as a conic program (clarabel); `--out DIR` writes CSV and SVG.
    Ergodic {
        /// Print one JSON object on stdout instead of text.
        #[arg(long)]
        json: bool,
        /// A TOML config (uses `[swarm] sigma`).
        #[arg(long)]
        config: Option<PathBuf>,
        /// The number of grid points N.
        #[arg(long, default_value_t = 64)]
        grid: usize,
        /// centred or upwind.
        #[arg(long, default_value = "centred", value_parser = ["centred", "upwind"])]
        scheme: String,
        /// conic (clarabel, both schemes) or newton (the optimality system, centred).
        #[arg(long, default_value = "conic", value_parser = ["conic", "newton"])]
        method: String,
        /// The conic program's Fokker–Planck rows: flux (default) or laplacian (the first version,
        /// wrong from N = 4096 on and flagged by the checks; kept for proofs/swarm_ergodic.md S5).
        #[arg(long, default_value = "flux", value_parser = ["flux", "laplacian"])]
        form: String,
        /// Write density.csv, control.csv and ergodic.svg here.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Also compare (1−γ)/Δt·V_γ of the oracle (N_p = N, under the solver's control, from m_h)
        /// with J_h for these discounts per unit of time, comma separated (e.g. 0.5,0.9,0.99).
        #[arg(long)]
        discounted: Option<String>,
    },
    /// MFQ (Algorithm 1) on Š_N through the simulator, measured against the exact solution.
    Mfq {
        #[command(flatten)]
        common: Common,
        #[command(flatten)]
        learn: LearnArgs,
        /// Uniform μ₀ in the policy-gap sample.
        #[arg(long, default_value_t = 20)]
        gap_sample: usize,
        #[command(flatten)]
        robust: RobustArgs,
    },
    /// Check Theorem 2 or Corollary 3 numerically on a learner's Q-table.
    Check {
        /// theorem2 or corollary3.
        #[arg(value_parser = ["theorem2", "corollary3"])]
        which: String,
        #[command(flatten)]
        common: Common,
        #[command(flatten)]
        learn: LearnArgs,
        /// The tabular learner whose table is checked, a name of the registry (`mfrl learners`;
        /// default mfq, or with --sweep-config the config's learner).
        #[arg(long)]
        learner: Option<String>,
        /// Uniform random points in the sample S.
        #[arg(long, default_value_t = 200)]
        sample: usize,
        /// Softmax temperatures for Corollary 3, comma separated.
        #[arg(long, default_value = "0.1,1,10,100,1000")]
        tau: String,
        /// Recompute one point of a sweep by the sweep's own route (with `--point`): the same bits
        /// as its row in results.jsonl; the point's flags and the config's settings replace the
        /// flags above.
        #[arg(long)]
        sweep_config: Option<PathBuf>,
        /// The point's key (the `key` of its row), with `--sweep-config`.
        #[arg(long)]
        point: Option<String>,
        #[command(flatten)]
        robust: RobustArgs,
    },
    /// Robustness profiles: the cost of each radius's robust policy (exact, or a learner's over
    /// seeds) under drifted noise laws, and the best radius per drift; writes CSV, JSON,
    /// report.md and plots into --out (resumable).
    RobustProfile {
        #[command(flatten)]
        common: Common,
        /// The grid Š_n.
        #[arg(long, default_value_t = 12)]
        grid: usize,
        /// The radii m ≥ 0, comma separated.
        #[arg(
            long,
            default_value = "0,0.03,0.1,0.25,0.5,0.75,1",
            allow_hyphen_values = true
        )]
        radii: String,
        /// The drifts p ∈ [0, 1] of the true laws (1 − p)·p̂ + p·δ_worst, comma separated.
        #[arg(
            long,
            default_value = "0,0.125,0.25,0.375,0.5,0.625,0.75,0.875,1",
            allow_hyphen_values = true
        )]
        drifts: String,
        /// The outcome index of δ_worst (default: the outcome whose δ law costs the nominal optimal
        /// policy most).
        #[arg(long)]
        worst: Option<usize>,
        /// The order q ≥ 1 of the Wasserstein distance [default: the model file's [robust], else 1].
        #[arg(long, allow_negative_numbers = true)]
        order: Option<f64>,
        /// The noise parameter whose values give the ground metric [default: the model file's
        /// [robust], else the only noise list].
        #[arg(long)]
        ground: Option<String>,
        /// The dual's sup over λ: exact, peer or a comma-separated list of λ ≥ 0 [default: the
        /// model file's [robust], else exact].
        #[arg(long)]
        lambda_grid: Option<String>,
        /// A tabular learner of the registry (default: the exact robust policy).
        #[arg(long)]
        learner: Option<String>,
        /// The learner's seeds 0..N.
        #[arg(long, default_value_t = 5)]
        seeds: u64,
        /// The projection's rule in exact ties: nearest (the crate's: the unit to the lower index)
        /// or ties-high (the lexicographically smaller point, the peer's); with --learner the
        /// learner's `projection` setting follows it (robust-mfq has one).
        #[arg(long, default_value = "nearest")]
        projection: String,
        /// Any setting of the learner, KEY=VALUE (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// The folder of the results.
        #[arg(long)]
        out: PathBuf,
    },
    /// Sweep the Theorem 2 / Corollary 3 checks over a TOML grid (resumable, shardable).
    Sweep {
        /// Print the run summary as JSON.
        #[arg(long)]
        json: bool,
        /// The sweep config (see configs/).
        #[arg(long)]
        config: PathBuf,
        /// The output folder (reused: finished points are skipped).
        #[arg(long)]
        out: PathBuf,
        /// Run part K of M (K/M).
        #[arg(long, default_value = "1/1")]
        shard: String,
        /// The tabular learner whose table is checked (default: the config's, else mfq).
        #[arg(long)]
        learner: Option<String>,
        /// Radii m ≥ 0 of the Wasserstein ball around the noise law, comma-separated: replaces the
        /// config's `[sweep] radius` axis (a point with m > 0 is the robust check, proofs/robust.md
        /// R9).
        #[arg(long, allow_hyphen_values = true)]
        radius: Option<String>,
    },
    /// Join sweep shards into one report.
    Merge {
        /// The shard folders.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Where the merged report goes (default: the first folder).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// DDPG (Algorithm 2) on the relaxed cyber model or the swarm oracle; checkpoints in DIR.
    Ddpg {
        /// Print one JSON object on stdout instead of text.
        #[arg(long)]
        json: bool,
        /// cyber or swarm (default: the config's, else cyber).
        #[arg(long)]
        model: Option<String>,
        /// A TOML config: [ddpg] hyperparameters and the model's section (see configs/).
        #[arg(long)]
        config: Option<PathBuf>,
        /// The output folder (checkpoint, curve, figures, summary).
        #[arg(long)]
        out: PathBuf,
        /// Continue from the checkpoint in DIR.
        #[arg(long)]
        resume: bool,
        /// Stop after this many episodes in total (resume later with --resume).
        #[arg(long)]
        stop_after: Option<usize>,
    },
    /// Every learner on every model of a suite at a common budget, scored against the exact solution.
    BenchLearners {
        /// Print one JSON object on stdout instead of text.
        #[arg(long)]
        json: bool,
        /// standard, quick (about 10 s on 2 cores), or a suite file (configs/suite-*.toml: models from
        /// any source, their grids, budgets and learners).
        #[arg(long, default_value = "standard")]
        suite: String,
        /// Comma-separated learners (default: each model's `learners` in the suite; a model without
        /// a list: every registry learner that runs in suites and needs a finite simulator).
        #[arg(long)]
        learners: Option<String>,
        /// The top budget B of simulator calls (the ladder is B/100, B/10, B).
        #[arg(long)]
        budget: Option<u64>,
        /// Seeds 0..K.
        #[arg(long)]
        seeds: Option<usize>,
        /// Run the tabular learners on this declared model instead of the suite's models
        /// (repeatable).
        #[arg(long)]
        model_file: Vec<PathBuf>,
        /// Only these models of the suite, comma separated (names as in the report).
        #[arg(long)]
        models: Option<String>,
        /// Also train each learner on N agents for each N, comma separated (the N-agent system;
        /// the swarm's particles), scored on the mean field beside its training on the mean field.
        #[arg(long)]
        population: Option<String>,
        /// The seed of the evaluation's Monte-Carlo paths (learner seed s uses the stream
        /// (eval-seed, s)).
        #[arg(long, default_value_t = 0)]
        eval_seed: u64,
        /// Monte-Carlo paths per μ₀ of V^π under common noise (default: the suite's).
        #[arg(long)]
        mc_paths: Option<usize>,
        /// Leaves of the noise tree taken exactly per μ₀ (default: the suite's).
        #[arg(long)]
        exact_leaves: Option<usize>,
        /// The output folder (reused: finished runs are skipped).
        #[arg(long)]
        out: PathBuf,
        #[command(flatten)]
        robust: RobustArgs,
    },
    /// Run every check in paper_checks/ and write DIR/report.md and DIR/report.json.
    PaperChecks {
        /// Print one JSON object on stdout instead of text.
        #[arg(long)]
        json: bool,
        /// The small versions (as in `cargo test`).
        #[arg(long)]
        quick: bool,
        /// Only these checks (comma-separated names, as in the report; default: every check).
        #[arg(long)]
        only: Option<String>,
        /// Output folder.
        #[arg(long, default_value = "paper-checks")]
        out: PathBuf,
    },
    /// Policy gradient on an LQ mean-field model (`kind = "lq"`), scored exactly.
    LqGradient(crate::lq::cli::LqGradientCli),
    /// The learners of the registry: what each applies to and its settings with their defaults.
    Learners {
        /// Print one JSON object on stdout instead of text.
        #[arg(long)]
        json: bool,
    },
}

/// Writes to stdout; a closed pipe (`mfrl … | head`) ends the output quietly instead of panicking.
fn out(text: &str) {
    use std::io::Write;
    let mut o = std::io::stdout().lock();
    let _ = o.write_all(text.as_bytes()).and_then(|_| o.flush());
}

fn emit<T: Serialize + std::fmt::Display>(json: bool, value: &T) {
    if json {
        out(&(serde_json::to_string_pretty(value).expect("reports serialise") + "\n"));
    } else {
        out(&value.to_string());
    }
}

fn emit_json<T: Serialize>(json: bool, value: &T, text: impl FnOnce() -> String) {
    if json {
        out(&(serde_json::to_string_pretty(value).expect("reports serialise") + "\n"));
    } else {
        out(&text());
    }
}

/// Runs `f` with `DIR/run.json` written before (status running) and after (ok or the error).
fn with_run_info<T>(
    dir: &Path,
    config: serde_json::Value,
    seed: Option<u64>,
    f: impl FnOnce() -> Result<T>,
) -> Result<T> {
    let cmd: Vec<String> = std::env::args().skip(1).collect();
    let info = RunInfo::start(dir, cmd, config, seed)?;
    let r = f();
    info.finish(dir, r.as_ref().map(|_| ()).map_err(|e| e.to_string()))?;
    r
}

/// The hash of the config's model file's contents (null without one).
fn model_file_hash(cfg: &Config) -> Result<Option<String>> {
    cfg.model_file
        .as_deref()
        .map(crate::journal::file_hash)
        .transpose()
}

fn to_json<T: Serialize>(v: &T) -> serde_json::Value {
    serde_json::to_value(v).expect("configs serialise")
}

impl Cmd {
    /// Whether the subcommand prints JSON.
    fn json(&self) -> bool {
        match self {
            Cmd::Solve { common, .. }
            | Cmd::Reference { common, .. }
            | Cmd::Rollout { common, .. }
            | Cmd::Population { common, .. }
            | Cmd::Mfq { common, .. }
            | Cmd::Check { common, .. }
            | Cmd::RobustProfile { common, .. } => common.json,
            Cmd::Ergodic { json, .. }
            | Cmd::Sweep { json, .. }
            | Cmd::Merge { json, .. }
            | Cmd::Ddpg { json, .. }
            | Cmd::BenchLearners { json, .. }
            | Cmd::PaperChecks { json, .. }
            | Cmd::Learners { json } => *json,
            Cmd::LqGradient(a) => a.json,
        }
    }
}

/// The robust problem's flags: a Wasserstein-q ball of radius m around the common noise's law, on
/// the same outcomes (src/exact/robust.rs, proofs/robust.md R8); each flag given overrides the
/// model file's `[robust]`.
#[derive(Args, Debug, Clone)]
struct RobustArgs {
    /// The radius m ≥ 0 of the Wasserstein ball around the noise law (0: the nominal problem);
    /// overrides the model file's [robust] radius.
    #[arg(long, allow_negative_numbers = true)]
    radius: Option<f64>,
    /// The order q ≥ 1 of the Wasserstein distance (ground cost d(e, e')^q) [default: the model
    /// file's, else 1].
    #[arg(long, allow_negative_numbers = true)]
    order: Option<f64>,
    /// The noise parameter whose values x_e give the ground metric |x_e − x_e'| (cyber: v_h; a
    /// model file: the name in [noise]) [default: the model file's [robust], else the only one].
    #[arg(long)]
    ground: Option<String>,
    /// The dual's sup over λ: exact (at its breakpoints), peer (the grid {0} ∪ linspace(0,100,26) ∪
    /// geomspace(1,1000,20)) or a comma-separated list of λ ≥ 0 [default: the model file's, else
    /// exact].
    #[arg(long)]
    lambda_grid: Option<String>,
}

impl RobustArgs {
    fn overrides(&self) -> crate::exact::robust::BallOverrides {
        crate::exact::robust::BallOverrides {
            radius: self.radius,
            order: self.order,
            ground: self.ground.clone(),
            lambda_grid: self.lambda_grid.clone(),
        }
    }
}

fn dispatch(cli: Cli, registry: &Registry) -> Result<()> {
    use std::io::IsTerminal;
    // progress bars on stderr, except with --json when stderr is not a terminal
    crate::progress::enable(!cli.cmd.json() || std::io::stderr().is_terminal());
    match cli.cmd {
        Cmd::Solve {
            common,
            grid,
            solver,
            values,
            eval_noise,
            robust,
        } => {
            if let Some(p) = common
                .model_file
                .as_deref()
                .filter(|p| crate::lq::is_lq_file(p))
            {
                if !robust.overrides().is_empty() {
                    return Err(Error::range(
                        "radius",
                        "given",
                        "nothing for an LQ model (it has no finite common noise)",
                    ));
                }
                emit(common.json, &crate::lq::cli_solve(p)?);
                return Ok(());
            }
            let cfg = common.resolve()?;
            let model = cfg.finite_model()?;
            let ball = cfg.ball(&model, &robust.overrides())?;
            // the robust report: for --radius (0 included), or the model file's radius > 0
            if let Some(ball) = ball.filter(|b| b.radius_from_flag || b.is_robust()) {
                if solver != "vi" && solver != "all" {
                    return Err(Error::range(
                        "solver",
                        &solver,
                        "vi or all with a radius: robust policy evaluation is the adversary's \
                         control problem, not PI's linear solve (proofs/robust.md R1)",
                    ));
                }
                if values.is_some() || eval_noise.is_some() {
                    return Err(Error::unknown(
                        "flag",
                        if values.is_some() {
                            "--values"
                        } else {
                            "--eval-noise"
                        },
                        "flags of `solve` with a radius: --grid, --radius, --order, --ground, \
                         --lambda-grid",
                    ));
                }
                let inits = crate::model::MeanFieldModel::standard_starts(&model);
                let rep = crate::exact::robust::robust_report(
                    &model,
                    grid,
                    ball.ambiguity,
                    ball.ground,
                    &inits,
                )?;
                emit(common.json, &rep);
                if !rep.accurate {
                    warn_inaccurate(Some(format!(
                        "warning: the robust solution is inaccurate: residual of the exact robust \
                         operator {}, VI status {:?}",
                        match rep.residual_exact_operator {
                            Some(r) => format!("{r:e}"),
                            None => format!(
                                "none ({})",
                                rep.residual_message.as_deref().unwrap_or("not computed")
                            ),
                        },
                        rep.vi.status
                    )));
                }
                return Ok(());
            }
            let values_all = match values.as_deref() {
                None | Some("none") => false,
                Some("all") => true,
                Some(other) => return Err(Error::unknown("values", other, "all, none")),
            };
            let which = SolverName::parse_list(&solver)?;
            let eval = eval_model(&model, eval_noise.as_deref())?;
            let inits = crate::model::MeanFieldModel::standard_starts(&model);
            let opts = crate::exact::solve::SolveOptions {
                values_all,
                eval_model: eval
                    .as_ref()
                    .map(|m| m as &dyn crate::model::MeanFieldModel),
            };
            let rep = crate::exact::solve::solve_with(&model, grid, &which, &inits, &opts)?;
            emit(common.json, &rep);
            warn_inaccurate(rep.accuracy_warning());
        }
        Cmd::Reference {
            common,
            grid,
            robust,
        } => {
            let cfg = common.resolve()?;
            let model = cfg.finite_model()?;
            let inits = crate::model::MeanFieldModel::standard_starts(&model);
            // a radius > 0 (the flag's or the model file's) is the robust reference
            let ball = cfg
                .ball(&model, &robust.overrides())?
                .filter(|b| b.is_robust());
            emit(
                common.json,
                &crate::exact::reference::reference_report_with(
                    &model,
                    &cfg.reference,
                    &inits,
                    grid,
                    ball.as_ref().map(|b| &b.ambiguity),
                )?,
            );
        }
        Cmd::Rollout {
            common,
            policy,
            grid,
            init,
            horizon,
            eval_noise,
            eval_seed,
        } => {
            let cfg = common.resolve()?;
            if cfg.model_name() == ModelName::Swarm && cfg.model_file.is_none() {
                if eval_noise.is_some() {
                    return Err(Error::unknown(
                        "flag",
                        "--eval-noise",
                        "flags of a finite model: the swarm oracle has no common noise",
                    ));
                }
                if !matches!(
                    crate::eval::rollout::PolicySpec::parse(&policy)?,
                    crate::eval::rollout::PolicySpec::Ergodic
                        | crate::eval::rollout::PolicySpec::Reference
                ) {
                    return Err(Error::unknown("policy", &policy, "ergodic (swarm)"));
                }
                let model = cfg.swarm.build()?;
                let init = crate::eval::rollout::swarm_init(
                    &model,
                    init.as_deref().unwrap_or("gaussian:0.5,0.1"),
                )?;
                emit(
                    common.json,
                    &crate::eval::rollout::rollout_swarm(&model, &init, horizon)?,
                );
                return Ok(());
            }
            let model = cfg.finite_model()?;
            let init = match init.as_deref() {
                Some(s) => parse_init(s)?,
                None => crate::model::MeanFieldModel::standard_starts(&model)[0].clone(),
            };
            let eval = eval_model(&model, eval_noise.as_deref())?;
            let rep = crate::eval::rollout::rollout_named(
                &model,
                &crate::eval::rollout::PolicySpec::parse(&policy)?,
                grid,
                &cfg.reference,
                &init,
                horizon,
                eval.as_ref()
                    .map(|m| m as &dyn crate::model::MeanFieldModel),
                eval_seed,
            )?;
            emit(common.json, &rep);
        }
        Cmd::Population {
            common,
            policy,
            grid,
            agents,
            paths,
            horizon,
            init,
            seed,
            substeps,
            particle_scheme,
            out,
        } => {
            let cfg = common.resolve()?;
            if cfg.model_name() == ModelName::Swarm && cfg.model_file.is_none() {
                return population_swarm(
                    &cfg,
                    common.json,
                    policy.as_deref().unwrap_or("ergodic"),
                    &agents,
                    paths.unwrap_or(crate::population::particles::DEFAULT_PATHS),
                    horizon.unwrap_or(crate::population::particles::DEFAULT_HORIZON),
                    init.as_deref().unwrap_or("ergodic"),
                    seed,
                    substeps,
                    &particle_scheme,
                    out.as_deref(),
                );
            }
            let (paths, horizon) = (
                paths.unwrap_or(crate::population::DEFAULT_PATHS),
                horizon.unwrap_or(crate::population::DEFAULT_HORIZON),
            );
            let policy = policy.unwrap_or_else(|| "reference".into());
            let model = cfg.finite_model()?;
            let agents = parse_agents(&agents, crate::population::MAX_AGENTS)?;
            let init = match init.as_deref() {
                Some(s) => parse_init(s)?,
                None => crate::model::MeanFieldModel::standard_starts(&model)[0].clone(),
            };
            let settings = crate::population::PopulationSettings {
                agents,
                paths,
                horizon,
                seed,
            };
            crate::population::check_settings(&model, &init, &settings)?;
            let pol = crate::eval::rollout::PolicySpec::parse(&policy)?.build_finite(
                &model,
                grid,
                &cfg.reference,
            )?;
            let rep = match &out {
                None => crate::population::evaluate(
                    &model,
                    pol.as_ref(),
                    &init,
                    &settings,
                    &[],
                    &mut |_| Ok(()),
                )?,
                Some(dir) => {
                    // what changes a row besides the settings: the policy and what it is built from
                    let identity = serde_json::json!({
                        "policy": policy,
                        "grid": (policy == "projected").then_some(grid),
                        "reference": (policy == "reference").then(|| to_json(&cfg.reference)),
                        "model_file": model_file_hash(&cfg)?,
                    });
                    let fp = serde_json::json!({
                        "model": crate::journal::fingerprint(&model),
                        "run": identity,
                    });
                    crate::population::check_resumable(
                        dir,
                        &crate::population::journal_settings(to_json(&settings), &init, fp),
                        &settings.agents,
                    )?;
                    with_run_info(dir, to_json(&settings), Some(seed), || {
                        crate::population::run_to(
                            dir,
                            &model,
                            pol.as_ref(),
                            &init,
                            &settings,
                            identity,
                        )
                    })?
                }
            };
            emit(common.json, &rep);
        }
        Cmd::Ergodic {
            json,
            config,
            grid,
            scheme,
            method,
            form,
            out,
            discounted,
        } => {
            use crate::exact::ergodic::{
                solve_conic, solve_ergodic_with, ConicForm, ErgodicMethod, ErgodicScheme,
            };
            let cfg = Config::resolve(config.as_deref(), &Overrides::default())?;
            let scheme = ErgodicScheme::parse(&scheme)?;
            let method = ErgodicMethod::parse(&method)?;
            let form = match form.as_str() {
                "flux" => ConicForm::Flux,
                "laplacian" => ConicForm::Laplacian,
                other => return Err(Error::unknown("form", other, "flux, laplacian")),
            };
            let solve = || match (method, form) {
                (ErgodicMethod::Conic, ConicForm::Laplacian) => {
                    solve_conic(grid, cfg.swarm.sigma, scheme, form)
                }
                _ => solve_ergodic_with(grid, cfg.swarm.sigma, scheme, method),
            };
            let rep = match &out {
                Some(dir) => with_run_info(dir, to_json(&cfg), None, || {
                    let r = solve()?;
                    r.write_outputs(dir)?;
                    Ok(r)
                })?,
                None => solve()?,
            };
            if let Some(list) = discounted {
                let rhos: Vec<f64> = parse_list("discounted", &list)?;
                let params = crate::model::swarm::SwarmParams {
                    n_p: grid,
                    ..cfg.swarm.clone()
                };
                let lines = crate::eval::rollout::discounted_vs_ergodic(&params, &rhos)?;
                let warning = rep.accuracy_warning();
                emit(
                    json,
                    &crate::eval::rollout::ErgodicWithDiscounted {
                        ergodic: rep,
                        discounted: lines,
                    },
                );
                warn_inaccurate(warning);
                return Ok(());
            }
            emit(json, &rep);
            warn_inaccurate(rep.accuracy_warning());
        }
        Cmd::Mfq {
            common,
            learn,
            gap_sample,
            robust,
        } => {
            let cfg = common.resolve()?;
            let model = cfg.finite_model()?;
            let ball = cfg.ball(&model, &robust.overrides())?;
            let eval = EvalSettings {
                reference: cfg.reference.clone(),
                gap_sample,
                ..EvalSettings::default()
            };
            emit(
                common.json,
                &crate::app::mfq::mfq_report_and_table(
                    &model,
                    learn.grid,
                    &learn.mfq_settings()?,
                    &eval,
                    ball.as_ref().map(|b| &b.ambiguity),
                )?
                .0,
            );
        }
        Cmd::Check {
            which,
            common,
            learn,
            learner,
            sample,
            tau,
            sweep_config,
            point,
            robust,
        } => {
            use crate::theory::checks::{corollary3, learn_on, theorem2, CheckSettings, Context};
            if which != "theorem2" && which != "corollary3" {
                return Err(Error::unknown("check", &which, "theorem2, corollary3"));
            }
            if let Some(sc) = sweep_config {
                if !robust.overrides().is_empty() {
                    return Err(Error::range(
                        "radius",
                        "given",
                        "nothing with --sweep-config (the point's settings are the sweep's)",
                    ));
                }
                let mut cfg = crate::sweep::SweepConfig::load(&sc)?;
                if let Some(l) = &learner {
                    // as `mfrl sweep --learner` does
                    cfg.sweep.learner = l.clone();
                }
                let key = point.ok_or_else(|| {
                    Error::range(
                        "point",
                        "none",
                        "the key of a point of the sweep (its row's `key`), with --sweep-config",
                    )
                })?;
                let p = cfg
                    .points()
                    .into_iter()
                    .find(|p| p.key() == key)
                    .ok_or_else(|| {
                        Error::unknown("point", &key, "the key of a point of the sweep config")
                    })?;
                let (t2, c3) = crate::sweep::run_point_reports(&cfg, registry, &p)?;
                if which == "theorem2" {
                    emit(common.json, &t2);
                    mark_refuted(theorem2_refuted(&t2));
                } else {
                    emit(common.json, &c3);
                    mark_refuted(corollary3_refuted(&c3));
                }
                return Ok(());
            }
            if point.is_some() {
                return Err(Error::range(
                    "point",
                    "given",
                    "--point only with --sweep-config",
                ));
            }
            let cfg = common.resolve()?;
            let model = cfg.finite_model()?;
            // radius 0 is the nominal check, bit for bit; a radius > 0 is the robust check
            // (proofs/robust.md R9; Corollary 3 follows from Theorem 2's ε' on the robust Q as
            // on the nominal one), with robust MFQ as the default learner
            let ball = cfg
                .ball(&model, &robust.overrides())?
                .filter(|b| b.is_robust());
            let default_learner = if ball.is_some() { "robust-mfq" } else { "mfq" };
            let spec = learn.spec(learner.as_deref().unwrap_or(default_learner))?;
            let l = registry.build_tabular(
                &spec,
                &LearnerContext {
                    ambiguity: ball.as_ref().map(|b| b.ambiguity.clone()),
                    ..learn.context()
                },
            )?;
            let settings = CheckSettings {
                n: learn.grid,
                seed: learn.seed,
                sample_random: sample,
                reference: cfg.reference.clone(),
                ..CheckSettings::default()
            };
            let taus = match which.as_str() {
                "theorem2" => vec![],
                "corollary3" => parse_list("tau", &tau)?,
                other => return Err(Error::unknown("check", other, "theorem2, corollary3")),
            };
            let sim = crate::model::Sampled::new(&model);
            let budget = l.budget(crate::learn::Env::Finite(&sim)).ok_or_else(|| {
                Error::unknown(
                    "learner",
                    &spec.name,
                    "a learner with a budget of its own (a setting such as `episodes`)",
                )
            })?;
            let ctx = Context::build_with(&model, &settings, ball.as_ref().map(|b| &b.ambiguity))?;
            let learned = learn_on(&model, l.as_ref(), budget, learn.seed)?;
            if which == "theorem2" {
                let t2 = theorem2(&ctx, &learned)?;
                emit(common.json, &t2);
                mark_refuted(theorem2_refuted(&t2));
            } else {
                let c3 = corollary3(&ctx, &learned, &taus)?;
                emit(common.json, &c3);
                mark_refuted(corollary3_refuted(&c3));
            }
        }
        Cmd::RobustProfile {
            common,
            grid,
            radii,
            drifts,
            worst,
            order,
            ground,
            lambda_grid,
            learner,
            seeds,
            projection,
            set,
            out,
        } => {
            let cfg = common.resolve()?;
            let model = cfg.finite_model()?;
            // the ground metric, order and λ rule of the model's ball; each radius replaces its
            // radius
            let ball = cfg
                .ball(
                    &model,
                    &crate::exact::robust::BallOverrides {
                        radius: Some(0.0),
                        order,
                        ground,
                        lambda_grid,
                    },
                )?
                .expect("a radius is given");
            let metric = ball.ambiguity;
            let name = ball.ground.unwrap_or_else(|| "metric".into());
            let spec = match learner {
                None => {
                    if !set.is_empty() {
                        return Err(Error::range(
                            "set",
                            set.join(" "),
                            "nothing without --learner (the exact policy has no settings)",
                        ));
                    }
                    None
                }
                Some(l) => {
                    let mut spec = LearnerSpec::named(&l);
                    for kv in &set {
                        let (k, v) = crate::learn::registry::parse_setting(kv)?;
                        if k == "grid" {
                            return Err(Error::range(
                                "set",
                                kv,
                                "a setting other than grid (use --grid N)",
                            ));
                        }
                        spec.settings.insert(k, v);
                    }
                    Some(spec)
                }
            };
            let settings = crate::app::robust_profile::ProfileSettings {
                grid,
                radii: parse_nonneg_list("radii", &radii, "comma-separated radii m ≥ 0")?,
                drifts: parse_nonneg_list("drifts", &drifts, "comma-separated p in [0, 1]")?,
                worst,
                metric,
                ground: name,
                learner: spec,
                seeds: (0..seeds).collect(),
                projection: crate::app::robust_profile::TieRule::parse(&projection)?,
            };
            settings.check()?;
            let identity = serde_json::json!({
                "model": model.name(),
                "model_file": common.model_file.as_ref().map(|p| p.display().to_string()),
            });
            let rep = with_run_info(
                &out,
                serde_json::to_value(&settings).expect("settings serialise"),
                None,
                || {
                    crate::app::robust_profile::run(
                        &model,
                        model.name(),
                        identity,
                        &settings,
                        registry,
                        &out,
                    )
                },
            )?;
            emit(common.json, &rep);
        }
        Cmd::Sweep {
            json,
            config,
            out,
            shard,
            learner,
            radius,
        } => {
            let mut cfg = crate::sweep::SweepConfig::load(&config)?;
            if let Some(l) = learner {
                cfg.sweep.learner = l;
            }
            if let Some(r) = radius {
                // every block's axis ([[also]] blocks that name their own radii keep them)
                cfg.sweep.radius = parse_nonneg_list("radius", &r, "comma-separated radii m ≥ 0")?;
                cfg.check()?;
            }
            let shard = crate::sweep::parse_shard(&shard)?;
            // a folder of other settings is refused before anything is written there
            crate::sweep::check_run(&cfg, registry, &out)?;
            let rep = with_run_info(&out, to_json(&cfg), None, || {
                crate::sweep::run(&cfg, registry, &out, shard, true)
            })?;
            emit(json, &rep);
        }
        Cmd::Merge { dirs, out, json } => {
            let out = out.unwrap_or_else(|| dirs[0].clone());
            let n = crate::sweep::merge(&dirs, &out)?;
            let v = serde_json::json!({"rows": n, "out": out.display().to_string()});
            emit_json(json, &v, || {
                format!("{n} rows merged into {}\n", out.display())
            });
        }
        Cmd::Ddpg {
            json,
            model,
            config,
            out,
            resume,
            stop_after,
        } => {
            let cfg = Config::resolve(
                config.as_deref(),
                &Overrides {
                    model,
                    ..Overrides::default()
                },
            )?;
            if let Some(f) = &cfg.model_file {
                return Err(Error::unknown(
                    "model",
                    &f.display().to_string(),
                    "cyber, swarm: DDPG needs a continuous-action view, which a model file does not declare",
                ));
            }
            let seed = crate::app::ddpg::effective_config(&cfg).seed;
            if resume && !crate::app::ddpg::has_checkpoint(&out) {
                eprintln!(
                    "note: --resume: no checkpoint in {}, starting a fresh run",
                    out.display()
                );
            }
            let rep = with_run_info(&out, to_json(&cfg), Some(seed), || {
                crate::app::ddpg::run(&cfg, &out, resume, stop_after, !json)
            })?;
            emit(json, &rep);
            warn_inaccurate(
                rep.status_note.as_ref().map(|n| {
                    format!("DDPG diverged ({n}): the report has no figures (exit code 3)")
                }),
            );
        }
        Cmd::BenchLearners {
            json,
            suite,
            learners,
            budget,
            seeds,
            model_file,
            models,
            population,
            eval_seed,
            mc_paths,
            exact_leaves,
            out,
            robust,
        } => {
            use crate::app::bench::{BenchOptions, Suite};
            let population = match population.as_deref() {
                None => vec![],
                Some(l) => parse_agents(l, crate::population::MAX_AGENTS)?,
            };
            let default_seeds = Suite::load(&suite)?.seeds;
            let opts = BenchOptions {
                suite,
                learners: learners.map(|l| l.split(',').map(|s| s.trim().to_string()).collect()),
                budget,
                seeds: seeds.unwrap_or(default_seeds),
                model_files: model_file,
                models: models.map(|l| l.split(',').map(|s| s.trim().to_string()).collect()),
                population,
                eval_seed,
                mc_paths,
                exact_leaves,
                robust: robust.overrides(),
            };
            // bad options (a model file, a model name, a population size) are refused before
            // anything is written
            crate::app::bench::check_run(&opts, registry, &out)?;
            let rep = with_run_info(&out, to_json(&opts), None, || {
                crate::app::bench::run(&opts, registry, &out, !json)
            })?;
            emit(json, &rep);
        }
        Cmd::Learners { json } => emit(json, &registry.info()),
        Cmd::LqGradient(a) => emit(a.json, &crate::lq::run_gradient(&a.args())?),
        Cmd::PaperChecks {
            json,
            quick,
            only,
            out,
        } => {
            let names: Vec<&str> = match &only {
                Some(list) => list.split(',').map(str::trim).collect(),
                None => crate::paper_checks::NAMES.to_vec(),
            };
            // refused before the output folder is touched
            crate::paper_checks::check_names(&names)?;
            let cfg = serde_json::json!({"quick": quick, "only": only});
            let results = with_run_info(&out, cfg, None, || {
                crate::paper_checks::run_some_in(quick, &names, &out)
            })?;
            let md = crate::paper_checks::write_reports(&results, &out)?;
            emit(json, &crate::paper_checks::Summary::of(results, md, &out));
        }
    }
    Ok(())
}

/// A comma-separated list of population sizes 1 ≤ N ≤ `max`.
fn parse_agents(list: &str, max: u64) -> Result<Vec<u64>> {
    list.split(',')
        .map(|t| {
            t.trim()
                .parse::<u64>()
                .ok()
                .filter(|n| (1..=max).contains(n))
                .ok_or_else(|| {
                    Error::range(
                        "agents",
                        list,
                        format!("comma-separated integers 1 ≤ N ≤ {max}"),
                    )
                })
        })
        .collect()
}

/// `mfrl population --model swarm`: N particles under the ergodic control against J_h.
#[allow(clippy::too_many_arguments)]
fn population_swarm(
    cfg: &Config,
    json: bool,
    policy: &str,
    agents: &str,
    paths: usize,
    horizon: f64,
    init: &str,
    seed: u64,
    substeps: usize,
    scheme: &str,
    out: Option<&Path>,
) -> Result<()> {
    use crate::population::particles::{self, ParticleScheme, ParticleSettings};
    if policy != "ergodic" {
        return Err(Error::unknown(
            "policy",
            policy,
            "ergodic (the swarm: the ergodic solver's control a_h)",
        ));
    }
    let swarm = cfg.swarm.build()?;
    let settings = ParticleSettings {
        agents: parse_agents(agents, particles::MAX_PARTICLES)?,
        paths,
        horizon,
        seed,
        substeps,
        scheme: ParticleScheme::parse(scheme)?,
        normals: particles::NormalSource::default(),
    };
    let m0 = crate::eval::rollout::swarm_init(&swarm, init)?;
    particles::check_settings(&swarm, &m0, &settings)?;
    let erg = crate::exact::ergodic::solve_ergodic_with(
        swarm.n_p(),
        swarm.params().sigma,
        crate::exact::ergodic::ErgodicScheme::Centred,
        crate::exact::ergodic::ErgodicMethod::Newton,
    )?;
    warn_inaccurate(erg.accuracy_warning());
    let pol = crate::eval::swarm::VelocityField(erg.a.clone());
    let rep = match out {
        None => particles::evaluate(&swarm, &erg, &pol, &m0, &settings, &[], &mut |_| Ok(()))?,
        Some(dir) => {
            let js = crate::population::journal_settings(
                to_json(&settings),
                &m0,
                serde_json::json!({ "swarm": to_json(&cfg.swarm) }),
            );
            crate::population::check_resumable(dir, &js, &settings.agents)?;
            with_run_info(dir, to_json(&settings), Some(seed), || {
                crate::population::resumable(
                    dir,
                    js.clone(),
                    &settings.agents,
                    &mut |have, done| {
                        particles::evaluate(&swarm, &erg, &pol, &m0, &settings, have, done)
                    },
                )
            })?
        }
    };
    emit(json, &rep);
    Ok(())
}

/// Whether a Theorem 2 report refutes something: the theorem or a step of its proof (its certified
/// lower bound above its bound), or an audit of an ingredient.
fn theorem2_refuted(t2: &crate::theory::checks::Theorem2Report) -> bool {
    use crate::theory::checks::Verdict;
    t2.verdict == Verdict::Refuted
        || t2.steps.iter().any(|s| s.verdict == Verdict::Refuted)
        || !t2.audits_hold
}

/// Whether a Corollary 3 report refutes it: a τ whose finite left side exceeds its finite bound
/// (a NaN is not a refutation; it is printed as such).
fn corollary3_refuted(c3: &crate::theory::checks::Corollary3Report) -> bool {
    c3.taus
        .iter()
        .any(|l| l.lhs.is_finite() && l.bound.is_finite() && l.lhs > l.bound)
}

/// Set when a check refutes a theorem or an audit fails: the process then exits with code 4.
static REFUTED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Marks the exit code 4 (and says so on stderr) when `refuted`.
fn mark_refuted(refuted: bool) {
    if refuted {
        eprintln!("a theorem, a proof step or an audit is refuted (exit code 4): see the report");
        REFUTED.store(true, std::sync::atomic::Ordering::SeqCst);
    }
}

/// Set when a report's a-posteriori checks fail: the process then exits with code 3.
static INACCURATE: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Prints a report's accuracy warning on stderr and marks the exit code 3.
fn warn_inaccurate(warning: Option<String>) {
    if let Some(w) = warning {
        eprintln!("{w}");
        INACCURATE.store(true, std::sync::atomic::Ordering::SeqCst);
    }
}

/// Runs the command line `args` (the program's name first, as `std::env::args_os()` gives them)
/// with the learners of `registry`; returns the exit code: 0, 2 for bad input (and clap's usage
/// errors), 3 when a report's a-posteriori checks fail, 4 when a check refutes a theorem, a step
/// of its proof or an audit.
pub fn run<I, T>(args: I, registry: &Registry) -> ExitCode
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    REFUTED.store(false, std::sync::atomic::Ordering::SeqCst);
    INACCURATE.store(false, std::sync::atomic::Ordering::SeqCst);
    let cli = match Cli::try_parse_from(args) {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { 2 } else { 0 });
        }
    };
    // a bad MFRL_ISA is refused before any work (the kernels would ignore it)
    if let Err(e) = crate::learn::kernels::Isa::cap() {
        eprintln!("error: {e}");
        return ExitCode::from(2);
    }
    match dispatch(cli, registry) {
        Ok(()) if REFUTED.load(std::sync::atomic::Ordering::SeqCst) => ExitCode::from(4),
        Ok(()) if INACCURATE.load(std::sync::atomic::Ordering::SeqCst) => ExitCode::from(3),
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
