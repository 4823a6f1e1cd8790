//! `mfrl bench-learners`: every learner on every model of a suite at a common budget of
//! simulator calls, scored by the harness ([`crate::eval::Harness`]).
//!
//! Each (model, learner, budget, seed) is one task; its [`SeedResult`] is appended to
//! `DIR/results.jsonl` as soon as it finishes, and a rerun skips the tasks already there. Budgets
//! form a ladder B/100, B/10, B (below a learner's minimum, e.g. one MFQ episode, a rung is left
//! out); the tables of `report.md` are at B, and `policy_gap.svg` plots the gap against the calls
//! spent at every rung, with 95% intervals over seeds.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::eval::{aggregate, EvalSettings, Harness, LearnerReport, Problem, SeedResult};
use crate::learn::ddpg::DdpgConfig;
use crate::learn::registry::{LearnerContext, LearnerSpec, Registry};
use crate::learn::{Env, EnvKind, Learner};
use crate::lq::env::LqFlowSettings;
use crate::model::any::FiniteModel;
use crate::model::cyber::CyberParams;
use crate::model::random::RandomModel;
use crate::model::swarm::{SwarmParams, SwarmSim};
use crate::model::{MeanFieldModel, Relaxed, Sampled};
use crate::plot::{draw, Figure, Series};
use serde_json::{Map, Value};

/// A suite: its models (each with its grid, budget, DDPG network and learners) and its
/// evaluation settings, read from TOML. `standard` and `quick` are `configs/suite-standard.toml`
/// and `configs/suite-quick.toml` (built into the binary); any other suite is a file.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Suite {
    /// What it is, in a line.
    #[serde(default)]
    pub about: String,
    /// The default number of seeds (`--seeds` overrides).
    pub seeds: usize,
    /// How policies are evaluated.
    #[serde(default)]
    pub eval: EvalSettings,
    /// How models given by `--model-file` are set up.
    pub files: FileDefaults,
    /// Its models.
    pub models: Vec<SuiteEntry>,
    /// The folder its model files are read from (the suite file's, `configs` for a built-in
    /// suite; not part of the file).
    #[serde(skip)]
    pub base_dir: PathBuf,
    /// Whether it is a built-in suite (its `--model-file` models are then read from the working
    /// directory).
    #[serde(skip)]
    pub builtin: bool,
}

/// How `--model-file` models are set up in a suite.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FileDefaults {
    /// The grid: the finest n with |Š_n|·|Ã| ≤ this (n ≤ 64).
    pub table_cap: usize,
    /// The default top budget.
    pub budget: u64,
}

/// One model of a suite file.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SuiteEntry {
    /// Its name in reports (default: the source's model name).
    #[serde(default)]
    pub name: Option<String>,
    /// The one model source ([`crate::model::source`]): `cyber`, `swarm`, `random:SEED:D` or a
    /// model file.
    pub source: String,
    /// The cyber model's parameters (source `cyber`).
    #[serde(default)]
    pub cyber: Option<CyberParams>,
    /// The swarm's parameters (source `swarm`).
    #[serde(default)]
    pub swarm: Option<SwarmParams>,
    /// γ of a random model.
    #[serde(default)]
    pub gamma: Option<f64>,
    /// Whether a random model has a common noise.
    #[serde(default)]
    pub noise: Option<bool>,
    /// The grid of tabular learners (default: the finest within `files.table_cap`).
    #[serde(default)]
    pub grid: Option<usize>,
    /// The default top budget (default: `files.budget`).
    #[serde(default)]
    pub budget: Option<u64>,
    /// The learners run here by default (default: every learner of the registry that runs in
    /// suites and needs a finite-feedback simulator).
    #[serde(default)]
    pub learners: Option<Vec<String>>,
    /// DDPG's hyperparameters here (over DDPG's defaults).
    #[serde(default)]
    pub ddpg: Option<DdpgConfig>,
    /// An LQ model's flow view for continuous learners (action box, evaluation paths; source an
    /// LQ model file).
    #[serde(default)]
    pub lq: Option<LqFlowSettings>,
    /// Learners' settings on this model, by learner name (over each learner's defaults), e.g.
    /// `settings = { lq-exact = { step = 0.1 } }`.
    #[serde(default)]
    pub settings: Option<BTreeMap<String, Map<String, Value>>>,
    /// Learners' top budgets on this model, by learner name (default: `budget`), e.g.
    /// `budgets = { ddpg = 40000 }`; `--budget` sets every learner's.
    #[serde(default)]
    pub budgets: Option<BTreeMap<String, u64>>,
}

impl Suite {
    /// `standard`, `quick` (the built-in suite files) or the path of a suite file.
    pub fn load(spec: &str) -> Result<Self> {
        let (text, origin, base) = match spec {
            "standard" => (
                include_str!("../../configs/suite-standard.toml").to_string(),
                "configs/suite-standard.toml".to_string(),
                PathBuf::from("configs"),
            ),
            "quick" => (
                include_str!("../../configs/suite-quick.toml").to_string(),
                "configs/suite-quick.toml".to_string(),
                PathBuf::from("configs"),
            ),
            path if path.ends_with(".toml") => {
                let p = Path::new(path);
                (
                    std::fs::read_to_string(p).map_err(|e| Error::io("read", p, e))?,
                    path.to_string(),
                    p.parent().unwrap_or(Path::new(".")).to_path_buf(),
                )
            }
            other => return Err(Error::unknown(
                "suite",
                other,
                "standard, quick, or a suite file ending in .toml (see configs/suite-quick.toml)",
            )),
        };
        let mut suite: Suite = toml::from_str(&text).map_err(|e| Error::Config {
            path: origin.clone(),
            message: e.to_string(),
        })?;
        suite.base_dir = base;
        suite.builtin = matches!(spec, "standard" | "quick");
        if suite.seeds == 0 {
            return Err(Error::range(&format!("{origin}: seeds"), 0, "≥ 1"));
        }
        if suite.models.is_empty() {
            return Err(Error::range(
                &format!("{origin}: models"),
                "[]",
                "at least one model",
            ));
        }
        suite.eval.check()?;
        Ok(suite)
    }

    /// Its models, built.
    pub fn build_models(&self) -> Result<Vec<SuiteModel>> {
        let mut out: Vec<SuiteModel> = Vec::new();
        for e in &self.models {
            let m = self.build_entry(e)?;
            if out.iter().any(|o| o.name == m.name) {
                return Err(Error::unknown(
                    "suite model name",
                    &m.name,
                    "a name not already in the suite (set `name`)",
                ));
            }
            out.push(m);
        }
        Ok(out)
    }

    /// The `--model-file` models set up as this suite sets up model files.
    pub fn file_models(&self, files: &[PathBuf]) -> Result<Vec<SuiteModel>> {
        let mut out: Vec<SuiteModel> = Vec::new();
        for f in files {
            let f = if self.builtin && f.is_relative() {
                std::path::absolute(f).map_err(|e| Error::io("read", f, e))?
            } else {
                f.clone()
            };
            let mut m = self.build_entry(&SuiteEntry {
                name: None,
                source: f.display().to_string(),
                cyber: None,
                swarm: None,
                gamma: None,
                noise: None,
                grid: None,
                budget: None,
                learners: None,
                ddpg: None,
                lq: None,
                settings: None,
                budgets: None,
            })?;
            if out.iter().any(|o| o.name == m.name) {
                m.name = format!("{}-{}", m.name, out.len() + 1);
            }
            out.push(m);
        }
        Ok(out)
    }

    fn build_entry(&self, e: &SuiteEntry) -> Result<SuiteModel> {
        use crate::model::source::ModelSource;
        let src = ModelSource::parse(&e.source, "suite models.source")?;
        // a parameter table that its source does not read is refused, not ignored
        let src = src.relative_to(&self.base_dir);
        if let ModelSource::File(f) = &src {
            if !f.exists() {
                return Err(Error::io(
                    "read",
                    f,
                    std::io::Error::new(std::io::ErrorKind::NotFound, "no such model file"),
                ));
            }
        }
        let lq_file = matches!(&src, ModelSource::File(f) if crate::lq::is_lq_file(f));
        let stray = match src {
            ModelSource::Cyber => e.swarm.is_some() || e.gamma.is_some() || e.noise.is_some(),
            ModelSource::Swarm => e.cyber.is_some() || e.gamma.is_some() || e.noise.is_some(),
            ModelSource::Random { .. } => e.cyber.is_some() || e.swarm.is_some(),
            ModelSource::File(_) => {
                e.cyber.is_some() || e.swarm.is_some() || e.gamma.is_some() || e.noise.is_some()
            }
        } || (e.lq.is_some() && !lq_file);
        if stray {
            return Err(Error::unknown(
                "suite model parameters",
                &e.source,
                "cyber = {…} for cyber, swarm = {…} for swarm, gamma and noise for random:SEED:D, lq = {…} for an LQ model file, none for another model file",
            ));
        }
        let settings = e.settings.clone().unwrap_or_default();
        let budgets = e.budgets.clone().unwrap_or_default();
        if let Some((l, _)) = budgets.iter().find(|(_, b)| **b == 0) {
            return Err(Error::range(
                &format!("suite models.budgets.{l}"),
                0,
                "≥ 1 simulator call",
            ));
        }
        if lq_file {
            let ModelSource::File(f) = &src else {
                unreachable!("an LQ source is a file")
            };
            let model = crate::lq::LqModel::from_file(f)?;
            let flow = e.lq.clone().unwrap_or_default();
            flow.check()?;
            if e.grid.is_some() {
                return Err(Error::unknown(
                    "suite model parameters",
                    &e.source,
                    "no grid for an LQ model (it has no tabular learners)",
                ));
            }
            let name = if model.name().is_empty() {
                f.file_stem()
                    .map_or("lq".into(), |s| s.to_string_lossy().to_string())
            } else {
                model.name().to_string()
            };
            return Ok(SuiteModel {
                name: e.name.clone().unwrap_or(name),
                finite: None,
                swarm: None,
                lq: Some(model),
                lq_flow: flow,
                n: 0,
                ddpg: e.ddpg.clone().unwrap_or_default(),
                budget: e.budget.unwrap_or(self.files.budget),
                learners: e.learners.clone(),
                settings,
                budgets,
            });
        }
        let (finite, swarm, default_name): (Option<Box<FiniteModel>>, _, String) = match src {
            ModelSource::Cyber => (
                Some(Box::new(FiniteModel::Cyber(
                    e.cyber.clone().unwrap_or_default().build()?,
                ))),
                None,
                "cyber".into(),
            ),
            ModelSource::Swarm => {
                let p = e.swarm.clone().unwrap_or_default();
                p.build()?;
                (None, Some(p.clone()), format!("swarm-{}", p.n_p))
            }
            ModelSource::Random { seed, d } => (
                Some(Box::new(FiniteModel::Random(RandomModel::new(
                    seed,
                    d,
                    e.gamma.unwrap_or(0.8),
                    e.noise.unwrap_or(false),
                )?))),
                None,
                format!("random-{seed}"),
            ),
            ModelSource::File(f) => {
                let m = crate::model::declared::Declared::load(&f)?;
                let name = m.name().to_string();
                (Some(Box::new(FiniteModel::Declared(m))), None, name)
            }
        };
        let n = match (e.grid, &finite) {
            (Some(0), _) => return Err(Error::range("suite models.grid", 0, "n ≥ 1")),
            (Some(n), _) => n,
            (None, Some(m)) => {
                let mut n = 1;
                while n < 64
                    && crate::simplex::SimplexGrid::new(n + 1, m.n_states())
                        .is_ok_and(|g| g.size() * m.n_feedbacks() <= self.files.table_cap)
                {
                    n += 1;
                }
                n
            }
            (None, None) => 0,
        };
        if let Some(m) = &finite {
            // a grid too large for memory is refused when the suite is read, not at its first run
            crate::simplex::SimplexGrid::new(n, m.n_states())?;
        }
        Ok(SuiteModel {
            name: e.name.clone().unwrap_or(default_name),
            finite,
            swarm,
            lq: None,
            lq_flow: LqFlowSettings::default(),
            n,
            ddpg: e.ddpg.clone().unwrap_or_default(),
            budget: e.budget.unwrap_or(self.files.budget),
            learners: e.learners.clone(),
            settings,
            budgets,
        })
    }
}

/// The options of a run.
#[derive(Debug, Clone, Serialize)]
pub struct BenchOptions {
    /// The suite: `standard`, `quick` or a suite file (`configs/suite-*.toml`).
    pub suite: String,
    /// The learners (default: every built-in learner that applies to each model).
    pub learners: Option<Vec<String>>,
    /// The top budget B of simulator calls (default: the suite's).
    pub budget: Option<u64>,
    /// Seeds 0..K.
    pub seeds: usize,
    /// Declared models (`--model-file`): when given, the suite runs on these instead of its own.
    #[serde(default)]
    pub model_files: Vec<PathBuf>,
    /// Only these models of the suite (`--models`, by their names in reports); default all.
    #[serde(default)]
    pub models: Option<Vec<String>>,
    /// Population sizes (`--population`): each learner also trains on N agents for each N (the
    /// N-agent system; the swarm's particles) and is scored on the mean field as always, beside
    /// its training on the mean field at the same budget.
    #[serde(default)]
    pub population: Vec<u64>,
    /// The seed of the evaluation's Monte-Carlo paths (`--eval-seed`): learner seed s is evaluated
    /// on the stream (eval_seed, s), so each learner seed has its own paths.
    #[serde(default)]
    pub eval_seed: u64,
    /// Monte-Carlo paths per μ₀ of V^π under common noise (`--mc-paths`; default: the suite's).
    #[serde(default)]
    pub mc_paths: Option<usize>,
    /// Leaves of the noise tree taken exactly per μ₀ (`--exact-leaves`; default: the suite's).
    #[serde(default)]
    pub exact_leaves: Option<usize>,
    /// `--radius`, `--order`, `--ground`, `--lambda-grid`: the robust ball of every finite model
    /// of the run, over its model file's `[robust]` (proofs/robust.md R8); a model whose ball has
    /// radius > 0 is scored against its exact robust Q̌ and its robust learners get the ball.
    #[serde(
        default,
        skip_serializing_if = "crate::exact::robust::BallOverrides::is_empty"
    )]
    pub robust: crate::exact::robust::BallOverrides,
}

/// The robust ball of a model of the run (radius > 0; None: the nominal problem): its model
/// file's `[robust]` under the options' flags; a radius > 0 on the swarm or an LQ model is an
/// error naming `radius`.
pub fn model_ball(
    m: &SuiteModel,
    o: &crate::exact::robust::BallOverrides,
) -> Result<Option<crate::exact::robust::Ambiguity>> {
    match &m.finite {
        Some(f) => Ok(f.ball(o)?.filter(|b| b.is_robust()).map(|b| b.ambiguity)),
        None => match o.radius.filter(|&r| r != 0.0) {
            Some(r) => Err(Error::range(
                "radius",
                r,
                format!("0 for {}: it has no finite common noise", m.name),
            )),
            None => Ok(None),
        },
    }
}

/// A model of the suite and how learners are set up on it.
pub struct SuiteModel {
    /// The name in reports.
    pub name: String,
    /// The finite model, or None for the swarm.
    pub finite: Option<Box<FiniteModel>>,
    /// The swarm oracle's parameters (for the swarm entry).
    pub swarm: Option<SwarmParams>,
    /// The LQ model (for an LQ entry).
    pub lq: Option<crate::lq::LqModel>,
    /// The LQ flow view's settings (LQ entries).
    pub lq_flow: LqFlowSettings,
    /// Grid resolution of tabular learners.
    pub n: usize,
    /// DDPG's hyperparameters here.
    pub ddpg: DdpgConfig,
    /// The default top budget.
    pub budget: u64,
    /// The learners run here by default; `None`: every learner of the registry that runs in
    /// suites and needs a finite-feedback simulator (an LQ model: the LQ learners).
    pub learners: Option<Vec<String>>,
    /// Learners' settings on this model, by learner name.
    pub settings: BTreeMap<String, Map<String, Value>>,
    /// Learners' top budgets on this model, by learner name (default: `budget`).
    pub budgets: BTreeMap<String, u64>,
}

impl SuiteModel {
    /// The learners run here by default.
    pub fn default_learners(&self, registry: &Registry) -> Vec<String> {
        match &self.learners {
            Some(l) => l.clone(),
            None => {
                let kind = if self.lq.is_some() {
                    EnvKind::Lq
                } else {
                    EnvKind::Finite
                };
                registry
                    .entries()
                    .iter()
                    .filter(|e| e.in_suites && e.env == kind)
                    .map(|e| e.name.clone())
                    .collect()
            }
        }
    }

    /// The top budget of learner `name` here.
    pub fn budget_of(&self, name: &str) -> u64 {
        self.budgets.get(name).copied().unwrap_or(self.budget)
    }

    /// The spec of learner `name` here: its name and this model's settings for it.
    pub fn spec(&self, name: &str) -> LearnerSpec {
        LearnerSpec {
            name: name.into(),
            settings: self.settings.get(name).cloned().unwrap_or_default(),
        }
    }

    /// The context its learners are built in: its grid and its DDPG network.
    pub fn context(&self) -> LearnerContext {
        LearnerContext {
            grid: self.n.max(1),
            ddpg: self.ddpg.clone(),
            ambiguity: None,
        }
    }
}

/// The models of a built-in suite (`standard`, `quick`) or a suite file.
pub fn suite_models(suite: &str) -> Result<Vec<SuiteModel>> {
    Suite::load(suite)?.build_models()
}

/// The evaluation settings of a built-in suite or a suite file.
pub fn suite_eval(suite: &str) -> Result<EvalSettings> {
    Ok(Suite::load(suite)?.eval)
}

/// One task's key (skipped on a rerun when present).
fn key(model: &str, learner: &str, budget: u64, seed: u64, agents: Option<u64>) -> String {
    match agents {
        None => format!("{model}|{learner}|{budget}|{seed}"),
        Some(n) => format!("{model}|{learner}|{budget}|{seed}|N={n}"),
    }
}

/// "the mean field" or "N = …".
fn trained_on(agents: Option<u64>) -> String {
    agents.map_or("mean field".into(), |n| format!("N = {n}"))
}

/// A row of `--json`: one (model, learner) at the top budget.
#[derive(Debug, Clone, Serialize)]
pub struct BenchRow {
    /// The model.
    pub model: String,
    /// The learner.
    pub learner: String,
    /// The budget B.
    pub budget: u64,
    /// Trained on N agents (null: on the mean field).
    pub agents: Option<u64>,
    /// Seeds measured.
    pub seeds: usize,
    /// Seeds whose training diverged (out of the means; all diverged: the figures are null).
    pub diverged: usize,
    /// Mean simulator calls.
    pub calls: f64,
    /// Mean training seconds.
    pub seconds: f64,
    /// Mean sup |Q̌_N − Q̌| (null without a table).
    pub q_error: Option<f64>,
    /// Its 95% interval.
    pub q_error_ci95: Option<[f64; 2]>,
    /// The exact solver's status behind `q_error` (converged: certified).
    pub q_reference_status: Option<crate::exact::Status>,
    /// Mean absolute policy gap.
    pub policy_gap_abs: f64,
    /// Its 95% interval (the spread over seeds and the Monte-Carlo error).
    pub policy_gap_abs_ci95: Option<[f64; 2]>,
    /// Its standard error (seeds and Monte Carlo).
    pub policy_gap_abs_std_error: f64,
    /// The verdict on the gap (positive, indistinguishable from 0, not decided, below the optimum).
    pub verdict: Option<crate::eval::GapVerdict>,
    /// The seed of the evaluation's Monte-Carlo paths.
    pub eval_seed: u64,
    /// Mean relative policy gap.
    pub policy_gap_rel: f64,
    /// Its 95% interval.
    pub policy_gap_rel_ci95: Option<[f64; 2]>,
    /// The reference's own bound.
    pub reference_bound: f64,
    /// LQ models: the mean ‖K̂ − K*‖_F (null elsewhere).
    pub k_error: Option<f64>,
    /// Its 95% interval over seeds.
    pub k_error_ci95: Option<[f64; 2]>,
    /// LQ models: the mean ‖L̂ − L*‖_F (null elsewhere).
    pub l_error: Option<f64>,
    /// Its 95% interval over seeds.
    pub l_error_ci95: Option<[f64; 2]>,
    /// LQ models: the seeds whose policy is linear, its cost exact (null elsewhere).
    pub lq_linear_seeds: Option<usize>,
}

impl From<&LearnerReport> for BenchRow {
    fn from(r: &LearnerReport) -> Self {
        BenchRow {
            model: r.model.clone(),
            learner: r.learner.clone(),
            budget: r.budget,
            agents: r.agents,
            seeds: r.seeds,
            diverged: r.diverged,
            calls: r.calls,
            seconds: r.seconds,
            q_error: r.q_error,
            q_error_ci95: r.q_error_ci95,
            q_reference_status: r.q_reference_status,
            policy_gap_abs: r.policy_gap_abs,
            policy_gap_abs_ci95: r.policy_gap_abs_ci95,
            policy_gap_abs_std_error: r.policy_gap_abs_std_error,
            verdict: r.verdict,
            eval_seed: r.per_seed.first().map_or(0, |s| s.eval_seed),
            policy_gap_rel: r.policy_gap_rel,
            policy_gap_rel_ci95: r.policy_gap_rel_ci95,
            reference_bound: r.reference_bound,
            k_error: r.k_error,
            k_error_ci95: r.k_error_ci95,
            l_error: r.l_error,
            l_error_ci95: r.l_error_ci95,
            lq_linear_seeds: r.lq_linear_seeds,
        }
    }
}

/// What a run did.
#[derive(Debug, Clone, Serialize)]
pub struct BenchSummary {
    /// The suite.
    pub suite: String,
    /// One row per (model, learner) at the top budget.
    pub rows: Vec<BenchRow>,
    /// Every (model, learner, budget).
    pub curve_rows: Vec<BenchRow>,
    /// Tasks run now.
    pub ran: usize,
    /// Tasks found finished in the folder.
    pub skipped: usize,
    /// (model, learner, budget) left out, with why.
    pub left_out: Vec<String>,
    /// The output folder.
    pub out: PathBuf,
}

impl std::fmt::Display for BenchSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "{} runs ({} already done) into {}",
            self.ran,
            self.skipped,
            self.out.display()
        )?;
        for r in &self.rows {
            writeln!(
                f,
                "  {:16} {:18} {:12} gap {:+.3e} (rel {:+.3e}), q_error {}, {:.0} calls{}",
                r.model,
                r.learner,
                trained_on(r.agents),
                r.policy_gap_abs,
                r.policy_gap_rel,
                r.q_error.map_or("—".into(), |q| format!("{q:.3e}")),
                r.calls,
                if r.diverged > 0 {
                    format!(", {} of {} seeds diverged", r.diverged, r.seeds)
                } else {
                    String::new()
                }
            )?;
        }
        Ok(())
    }
}

/// Reads the finished tasks of a folder (a truncated last line from a kill is dropped).
pub fn read_results(dir: &Path) -> Result<Vec<SeedResult>> {
    crate::journal::read_rows(&dir.join("results.jsonl"))
}

/// The journal of a run ([`crate::journal`]): the settings (suite, budget, the evaluation with its
/// seed, every model's fingerprint and every model file's hash) and the axes that may grow
/// (models, learners, seeds, population sizes).
pub fn journal_settings(
    opts: &BenchOptions,
    models: &[SuiteModel],
) -> Result<(
    serde_json::Value,
    serde_json::Map<String, serde_json::Value>,
)> {
    let eval = run_eval(opts)?;
    // every model of the suite (not only those `--models` keeps), so that a rerun may add models
    let all = every_model(opts)?;
    let fps: BTreeMap<String, String> = all
        .iter()
        .map(|m| {
            let fp = match (&m.finite, &m.swarm, &m.lq) {
                (Some(f), _, _) => crate::journal::fingerprint(f.as_ref()),
                (None, Some(p), _) => crate::journal::hash_hex(
                    serde_json::to_string(p)
                        .expect("params serialise")
                        .as_bytes(),
                ),
                (None, None, Some(q)) => crate::journal::hash_hex(
                    serde_json::to_string(q)
                        .expect("the model serialises")
                        .as_bytes(),
                ),
                (None, None, None) => String::new(),
            };
            (m.name.clone(), fp)
        })
        .collect();
    let files = opts
        .model_files
        .iter()
        .map(|f| crate::journal::file_hash(f))
        .collect::<Result<Vec<_>>>()?;
    // how each model is set up (a suite file edited between runs changes rows with the same key)
    let setup: BTreeMap<String, serde_json::Value> = all
        .iter()
        .map(|m| {
            (
                m.name.clone(),
                {
                    let mut v = if m.lq.is_some() || !m.settings.is_empty() || !m.budgets.is_empty()
                    {
                        serde_json::json!({"grid": m.n, "budget": m.budget, "learners": m.learners, "ddpg": m.ddpg, "lq": m.lq_flow, "settings": m.settings, "budgets": m.budgets})
                    } else {
                        serde_json::json!({"grid": m.n, "budget": m.budget, "learners": m.learners, "ddpg": m.ddpg})
                    };
                    // a robust model's ball (a model the run leaves out may fail to have one:
                    // check_options refuses only the models kept)
                    if let Ok(Some(a)) = model_ball(m, &opts.robust) {
                        v["robust"] = serde_json::to_value(a).expect("the ball serialises");
                    }
                    v
                },
            )
        })
        .collect();
    let settings = serde_json::json!({
        "suite": opts.suite,
        "setup": setup,
        "budget": opts.budget,
        "eval": eval,
        "models": fps,
        "model_files": files,
    });
    let learners: Vec<String> = match &opts.learners {
        Some(l) => l.clone(),
        None => vec!["(every learner that applies)".into()],
    };
    let axes = crate::journal::axes([
        (
            "models",
            serde_json::json!(models.iter().map(|m| m.name.clone()).collect::<Vec<_>>()),
        ),
        ("learners", serde_json::json!(learners)),
        (
            "seeds",
            serde_json::json!((0..opts.seeds as u64).collect::<Vec<_>>()),
        ),
        ("population", serde_json::json!(opts.population)),
    ]);
    Ok((settings, axes))
}

/// The evaluation settings of a run: the suite's, with the options' seed, paths and exact leaves.
pub fn run_eval(opts: &BenchOptions) -> Result<EvalSettings> {
    let mut eval = suite_eval(&opts.suite)?;
    eval.seed = opts.eval_seed;
    if let Some(p) = opts.mc_paths {
        eval.mc_paths = p;
    }
    if let Some(l) = opts.exact_leaves {
        eval.exact_leaves = l;
    }
    Ok(eval)
}

/// Every model of the run's suite, or its `--model-file` models set up as the suite sets up files.
fn every_model(opts: &BenchOptions) -> Result<Vec<SuiteModel>> {
    let suite = Suite::load(&opts.suite)?;
    if opts.model_files.is_empty() {
        suite.build_models()
    } else {
        suite.file_models(&opts.model_files)
    }
}

/// Checks the options and that `dir` may be resumed with them (nothing is written).
pub fn check_run(opts: &BenchOptions, registry: &Registry, dir: &Path) -> Result<()> {
    let models = check_options(opts, registry)?;
    run_eval(opts)?.check()?;
    let (settings, axes) = journal_settings(opts, &models)?;
    crate::journal::Journal::check(dir, "results.jsonl", "bench-learners", &settings, &axes)
}

struct Task<'h, 'a> {
    harness: &'h Harness<'a>,
    learner: Box<dyn Learner>,
    name: String,
    budget: u64,
    seed: u64,
    agents: Option<u64>,
}

/// Checks the options before anything is written (seeds, budget, learners, models, population
/// sizes against every model kept); returns the models of the run.
pub fn check_options(opts: &BenchOptions, registry: &Registry) -> Result<Vec<SuiteModel>> {
    if opts.seeds == 0 {
        return Err(Error::range("seeds", 0, "≥ 1"));
    }
    if let Some(0) = opts.budget {
        return Err(Error::range("budget", 0, "≥ 1 simulator call"));
    }
    let mut models = every_model(opts)?;
    if let Some(keep) = &opts.models {
        let names: Vec<String> = models.iter().map(|m| m.name.clone()).collect();
        for k in keep {
            if !names.contains(k) {
                return Err(Error::unknown("models", k, &names.join(", ")));
            }
        }
        models.retain(|m| keep.contains(&m.name));
    }
    if let Some(ls) = &opts.learners {
        for l in ls {
            registry.get(l)?;
        }
    }
    for m in &models {
        model_ball(m, &opts.robust)?;
        for name in m.budgets.keys() {
            registry.get(name)?;
        }
        // a model's learner settings name learners of the registry and settings they have
        for name in m.settings.keys() {
            registry
                .get(name)?
                .build(&m.spec(name).settings, &m.context())?;
        }
    }
    for &n in &opts.population {
        for m in &models {
            match (&m.finite, &m.swarm, &m.lq) {
                (Some(f), _, _) => {
                    if crate::population::Population::new(f.as_ref(), 1).is_ok() {
                        crate::population::Population::new(f.as_ref(), n)?;
                    }
                }
                (None, Some(p), _) => {
                    crate::population::particles::Particles::new(&p.build()?, n, 4)?;
                }
                (None, None, Some(_)) => {
                    if n == 0 {
                        return Err(Error::range("population", 0, "N ≥ 1"));
                    }
                }
                (None, None, None) => {}
            }
        }
    }
    Ok(models)
}

/// Runs the suite into `dir` (resuming), then writes `results.csv`, `report.md` and
/// `policy_gap.svg` from every finished task.
pub fn run(
    opts: &BenchOptions,
    registry: &Registry,
    dir: &Path,
    progress: bool,
) -> Result<BenchSummary> {
    let models = check_options(opts, registry)?;
    let (settings, axes) = journal_settings(opts, &models)?;
    let (journal, mut finished) = crate::journal::Journal::open::<SeedResult>(
        dir,
        "results.jsonl",
        "bench-learners",
        settings,
        axes,
    )?;
    let done: BTreeSet<String> = finished
        .iter()
        .map(|r| key(&r.model, &r.learner, r.budget, r.seed, r.agents))
        .collect();
    let eval = run_eval(opts)?;
    eval.check()?;
    let harnesses: Vec<(Harness<'_>, &SuiteModel, _)> = models
        .iter()
        .map(|m| {
            let problem = match (&m.finite, &m.swarm, &m.lq) {
                (Some(f), _, _) => Problem::Finite {
                    name: m.name.clone(),
                    model: f.as_ref(),
                },
                (None, Some(p), _) => Problem::Swarm {
                    name: m.name.clone(),
                    oracle: p.build()?,
                },
                (None, None, Some(q)) => Problem::Lq {
                    name: m.name.clone(),
                    model: q,
                    flow: m.lq_flow.clone(),
                },
                (None, None, None) => {
                    unreachable!("every suite model is finite, the swarm or LQ")
                }
            };
            let h = Harness::new(problem, &eval)?;
            let ball = model_ball(m, &opts.robust)?;
            let h = match (&ball, &m.finite) {
                (Some(a), Some(f)) => {
                    h.with_robust(crate::app::mfq::robust_scoring(f.as_ref(), m.n, a)?)?
                }
                _ => h,
            };
            Ok((h, m, ball))
        })
        .collect::<Result<_>>()?;
    let pops: Vec<Option<u64>> = std::iter::once(None)
        .chain(opts.population.iter().map(|&n| Some(n)))
        .collect();
    let mut tasks = Vec::new();
    let mut left_out = Vec::new();
    let mut skipped = 0;
    for (h, m, ball) in &harnesses {
        let mut ctx = m.context();
        ctx.ambiguity = ball.clone();
        let names: Vec<String> = match &opts.learners {
            Some(ls) => ls.clone(),
            None => m.default_learners(registry),
        };
        for name in &names {
            let top = opts.budget.unwrap_or(m.budget_of(name));
            let learner = registry.build(&m.spec(name), &ctx)?;
            // a finished task's row names the learner as it reports itself (`mfq` gives
            // `mfq-projected`), so a rerun looks for that name, not the one asked for
            let reported = learner.name();
            if !h.supports(learner.as_ref()) {
                left_out.push(format!("{} / {name}: does not apply", m.name));
                continue;
            }
            let min = min_budget(h, learner.as_ref())?;
            for &agents in &pops {
                if agents.is_some() && !h.supports_agents(learner.as_ref()) {
                    left_out.push(format!(
                        "{} / {name} / {}: no N-agent simulator for it (a `map` model has no agents; a continuous learner needs a relaxed view with agents)",
                        m.name,
                        trained_on(agents)
                    ));
                    continue;
                }
                for budget in [top / 100, top / 10, top] {
                    if budget == 0 || budget < min {
                        if agents.is_none() {
                            left_out.push(format!(
                                "{} / {name} / {budget}: below the learner's minimum of {min} calls",
                                m.name
                            ));
                        }
                        continue;
                    }
                    for seed in 0..opts.seeds as u64 {
                        if done.contains(&key(&m.name, &reported, budget, seed, agents)) {
                            skipped += 1;
                            continue;
                        }
                        tasks.push(Task {
                            harness: h,
                            learner: registry.build(&m.spec(name), &ctx)?,
                            name: name.clone(),
                            budget,
                            seed,
                            agents,
                        });
                    }
                }
            }
        }
    }
    let bar = if progress {
        ProgressBar::new(tasks.len() as u64)
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} runs, {elapsed} elapsed, eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let results: Vec<Result<SeedResult>> = tasks
        .par_iter()
        .map(|t| {
            crate::progress::check_cancelled()?;
            let r = t
                .harness
                .measure_seed_on(t.learner.as_ref(), t.budget, t.seed, t.agents)
                .map(|mut r| {
                    r.settings_hash = Some(journal.settings_hash().to_string());
                    r
                });
            if let Ok(r) = &r {
                journal.append(r)?;
            }
            bar.inc(1);
            r.map_err(|e| {
                Error::range(
                    "bench-learners run",
                    format!(
                        "{} / {} / {} / seed {} / trained on {}",
                        t.harness.problem().name(),
                        t.name,
                        t.budget,
                        t.seed,
                        trained_on(t.agents)
                    ),
                    format!("a run that succeeds: {e}"),
                )
            })
        })
        .collect();
    bar.finish_and_clear();
    let ran = results.len();
    for r in results {
        finished.push(r?);
    }
    let (rows, curve_rows) = write_report(dir, &finished, &harnesses)?;
    Ok(BenchSummary {
        suite: opts.suite.clone(),
        rows,
        curve_rows,
        ran,
        skipped,
        left_out,
        out: dir.to_path_buf(),
    })
}

fn min_budget(h: &Harness<'_>, l: &dyn Learner) -> Result<u64> {
    Ok(match h.problem() {
        Problem::Finite { model, .. } => match l.env_kind() {
            EnvKind::Finite => l.min_budget(Env::Finite(&Sampled::new(*model))),
            EnvKind::Continuous => l.min_budget(Env::Continuous(&Relaxed::new(*model)?)),
            EnvKind::Lq => u64::MAX,
        },
        Problem::Swarm { oracle, .. } => {
            l.min_budget(Env::Continuous(&SwarmSim::new(oracle.clone())))
        }
        Problem::Lq { model, flow, .. } => match l.env_kind() {
            EnvKind::Lq => l.min_budget(Env::Lq(&crate::lq::env::LqOracle::new(model, None)?)),
            EnvKind::Continuous => l.min_budget(Env::Continuous(&crate::lq::env::LqFlowSim::new(
                model, flow,
            )?)),
            EnvKind::Finite => u64::MAX,
        },
    })
}

fn fmt_ci(mean: Option<f64>, ci: Option<[f64; 2]>) -> String {
    match (mean, ci) {
        (None, _) => "—".into(),
        (Some(m), Some([lo, hi])) => format!("{m:.3e} [{lo:.2e}, {hi:.2e}]"),
        (Some(m), None) => format!("{m:.3e}"),
    }
}

/// The section of report.md for an LQ model: one row per learner at the top budget.
fn lq_section(
    name: &str,
    q: &crate::lq::LqModel,
    h: &Harness<'_>,
    rows: &[&&LearnerReport],
    _reports: &[LearnerReport],
) -> String {
    let r = h.lq_reference().expect("an LQ harness");
    let sol = &r.solution;
    let mut md = format!(
        "## {name}\n\nLQ mean-field control, d = {}, k = {}, γ = {}; C* = {:.12} (Riccati, residuals {:.1e} and {:.1e}), K* = {:?}, L* = {:?}. \
         Scores: the cost gap C^π/C* − 1 (exact for a linear policy: the Lyapunov evaluation; otherwise on the exact flow with \
         {} common-noise paths, control variate the optimum), ‖K̂ − K*‖_F and ‖L̂ − L*‖_F of the policy's linear feedback \
         (fitted on the states it visits when it is not linear). A call: an exact gradient (lq-exact, lq-natural) or a simulator step \
         (lq-model-free, ddpg). Intervals: 95% over seeds with the Monte-Carlo error.\n\n\
         | learner | trained on | budget | seeds | linear | C/C* − 1 | SE | verdict | ‖K − K*‖ | ‖L − L*‖ | calls | seconds |\n\
         | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n",
        q.d(),
        q.k(),
        q.gamma(),
        sol.cost,
        sol.y.residual,
        sol.z.residual,
        sol.y.k.data,
        sol.z.k.data,
        h.problem_lq_paths(),
    );
    let mut rows = rows.to_vec();
    rows.sort_by(|a, b| {
        a.agents
            .map_or(0, |n| n + 1)
            .cmp(&b.agents.map_or(0, |n| n + 1))
            .then(a.policy_gap_rel.total_cmp(&b.policy_gap_rel))
    });
    for r in rows {
        md += &format!(
            "| {} | {} | {} | {} | {} | {} | {:.1e} | {} | {} | {} | {:.0} | {:.3} |\n",
            r.learner,
            trained_on(r.agents),
            r.budget,
            seeds_cell(r.seeds, r.diverged),
            r.lq_linear_seeds
                .map_or("—".into(), |n| format!("{n} of {}", r.seeds - r.diverged)),
            fmt_ci(finite_or_none(r.policy_gap_rel), r.policy_gap_rel_ci95),
            r.policy_gap_abs_std_error / sol.cost,
            r.verdict.map_or("—", |v| v.words()),
            fmt_ci(r.k_error, r.k_error_ci95),
            fmt_ci(r.l_error, r.l_error_ci95),
            r.calls,
            r.seconds,
        );
    }
    md += "\n";
    md
}

fn finite_or_none(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// The floor of the LQ plot's log axis: gaps at round-off are drawn there.
const LQ_GAP_FLOOR: f64 = 1e-16;

/// The relative cost gap against the calls spent, log–log, per learner (an LQ model).
fn lq_plot(dir: &Path, name: &str, reports: &[LearnerReport]) -> Result<String> {
    let mut by_learner: BTreeMap<String, Vec<&LearnerReport>> = BTreeMap::new();
    for r in reports.iter().filter(|r| r.model == name) {
        let label = match r.agents {
            None => r.learner.clone(),
            Some(n) => format!("{} (N = {n})", r.learner),
        };
        by_learner.entry(label).or_default().push(r);
    }
    let mut series = Vec::new();
    for (l, mut rs) in by_learner {
        rs.sort_by_key(|r| r.budget);
        // a gap at round-off (≤ 10⁻¹⁶, e.g. exactly 0) is drawn at 10⁻¹⁶, the log axis's floor;
        // a non-finite one (an unstable policy) is left out
        let pts: Vec<(f64, f64)> = rs
            .iter()
            .filter(|r| r.policy_gap_rel.is_finite())
            .map(|r| (r.calls.max(1.0), r.policy_gap_rel.max(LQ_GAP_FLOOR)))
            .collect();
        if pts.is_empty() {
            continue;
        }
        let mut s = Series::data(&l, pts);
        s.intervals = rs
            .iter()
            .filter(|r| r.policy_gap_rel.is_finite() && r.policy_gap_rel > 0.0)
            .filter_map(|r| {
                r.policy_gap_rel_ci95
                    .map(|c| (r.calls.max(1.0), c[0].max(r.policy_gap_rel * 1e-3), c[1]))
            })
            .collect();
        series.push(s);
    }
    let svg = format!(
        "policy_gap_{}.svg",
        name.replace(|c: char| !c.is_ascii_alphanumeric(), "_")
    );
    draw(
        &dir.join(&svg),
        &Figure {
            title: format!("{name}: C/C* − 1 against calls (mean, 95% interval; ≤ 1e-16 at 1e-16)"),
            x_label: "calls (exact gradients or simulator steps)".into(),
            y_label: "C/C* − 1".into(),
            x_log: true,
            y_log: true,
            series,
        },
    )?;
    Ok(svg)
}

/// Writes results.csv, report.md and policy_gap.svg; returns the top-budget rows and all rows.
fn write_report(
    dir: &Path,
    results: &[SeedResult],
    harnesses: &[(
        Harness<'_>,
        &SuiteModel,
        Option<crate::exact::robust::Ambiguity>,
    )],
) -> Result<(Vec<BenchRow>, Vec<BenchRow>)> {
    let mut groups: BTreeMap<(String, String, u64, Option<u64>), Vec<SeedResult>> = BTreeMap::new();
    for r in results {
        groups
            .entry((r.model.clone(), r.learner.clone(), r.budget, r.agents))
            .or_default()
            .push(r.clone());
    }
    let reports: Vec<LearnerReport> = groups.values().filter_map(|v| aggregate(v)).collect();
    let mut csv = String::from("model,learner,budget,agents,seeds,calls,seconds,q_error,q_error_lo,q_error_hi,policy_gap_abs,policy_gap_abs_lo,policy_gap_abs_hi,policy_gap_std_error,policy_gap_rel,policy_gap_rel_lo,policy_gap_rel_hi,reference_bound,verdict,diverged,k_error,k_error_lo,k_error_hi,l_error,l_error_lo,l_error_hi\n");
    let f = |x: Option<f64>| x.map_or(String::new(), |v| v.to_string());
    let lo = |c: Option<[f64; 2]>| c.map_or(String::new(), |c| c[0].to_string());
    let hi = |c: Option<[f64; 2]>| c.map_or(String::new(), |c| c[1].to_string());
    for r in &reports {
        csv += &format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            r.model,
            r.learner,
            r.budget,
            r.agents.map_or(String::new(), |n| n.to_string()),
            r.seeds,
            r.calls,
            r.seconds,
            f(r.q_error),
            lo(r.q_error_ci95),
            hi(r.q_error_ci95),
            r.policy_gap_abs,
            lo(r.policy_gap_abs_ci95),
            hi(r.policy_gap_abs_ci95),
            r.policy_gap_abs_std_error,
            r.policy_gap_rel,
            lo(r.policy_gap_rel_ci95),
            hi(r.policy_gap_rel_ci95),
            r.reference_bound,
            r.verdict.map_or("", |v| v.words()),
            r.diverged,
            f(r.k_error),
            lo(r.k_error_ci95),
            hi(r.k_error_ci95),
            f(r.l_error),
            lo(r.l_error_ci95),
            hi(r.l_error_ci95)
        );
    }
    let p = dir.join("results.csv");
    std::fs::write(&p, csv).map_err(|e| Error::io("write", &p, e))?;
    // top budget per (model, learner)
    let mut top: BTreeMap<(String, String, Option<u64>), &LearnerReport> = BTreeMap::new();
    for r in &reports {
        let e = top
            .entry((r.model.clone(), r.learner.clone(), r.agents))
            .or_insert(r);
        if r.budget > e.budget {
            *e = r;
        }
    }
    let mut md = String::from("# Learners against the certified reference\n\n");
    md += "Each learner sees only a simulator and spends the budget of simulator calls; the harness \
           (`src/eval/`) measures it against the exact solution: `q_error` = sup|Q̌_N − Q̌| on the \
           learner's grid (tabular learners), `policy gap` = V*(μ₀) − V^π(μ₀) on the true dynamics \
           averaged over uniform μ₀ (finite models; relative: divided by |V*|), or J_h − the long-run \
           average reward (swarm). Under common noise V^π is estimated: the first levels of the noise \
           tree exactly and the rest by seeded Monte-Carlo paths, a different stream for each learner \
           seed; its standard error is in `SE`. Each interval is the mean over seeds ± the Student-t \
           half-width over seeds combined with 1.96 Monte-Carlo standard errors \
           (√(h_seeds² + (1.96·SE_mc)²)). The verdict on a gap g with reference bound b and standard \
           error SE: *positive* when g > b + 2·SE; *indistinguishable from 0* when |g| ≤ b + 2·SE and \
           SE ≤ b; *not decided* when the Monte-Carlo error is too large to tell (SE > b, or g just \
           below −(b + 2·SE)); *below the optimum* (a defect of the reference, flagged) only when \
           g < −(b + 3·SE).\n\n";
    for (h, m, _) in harnesses {
        let name = h.problem().name();
        let rows: Vec<&&LearnerReport> = top
            .iter()
            .filter(|(k, _)| k.0 == name)
            .map(|(_, v)| v)
            .collect();
        if rows.is_empty() {
            continue;
        }
        if let Some(q) = &m.lq {
            md += &lq_section(name, q, h, &rows, &reports);
            let svg = lq_plot(dir, name, &reports)?;
            md += &format!("![relative cost gap against calls]({svg})\n\n");
            continue;
        }
        md += &format!(
            "## {name}\n\n{}\n\n| learner | trained on | budget | seeds | q_error | policy_gap_abs | SE | verdict | policy_gap_rel | calls | seconds | reference bound |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n",
            match &m.finite {
                Some(f) => format!("{} states, |Ã| = {}, γ = {:.4}, {} noise outcomes; tabular learners on Š_{}.", f.n_states(), f.n_feedbacks(), f.gamma(), f.noise_probs().len(), m.n),
                None => "the swarm oracle; the gap is J_h − the long-run average reward.".into(),
            }
        );
        let mut rows = rows;
        // the mean field first, then N agents by N; within each, best gap first
        rows.sort_by(|a, b| {
            a.agents
                .map_or(0, |n| n + 1)
                .cmp(&b.agents.map_or(0, |n| n + 1))
                .then(a.policy_gap_abs.total_cmp(&b.policy_gap_abs))
        });
        for r in rows {
            md += &format!(
                "| {} | {} | {} | {} | {} | {} | {:.1e} | {} | {} | {:.0} | {:.3} | {:.1e} |\n",
                r.learner,
                trained_on(r.agents),
                r.budget,
                seeds_cell(r.seeds, r.diverged),
                match r.q_reference_status {
                    Some(st) if st != crate::exact::Status::Converged => format!(
                        "{} (not certified: the exact Q̌ is {st:?})",
                        fmt_ci(r.q_error, r.q_error_ci95)
                    ),
                    _ => fmt_ci(r.q_error, r.q_error_ci95),
                },
                fmt_ci(Some(r.policy_gap_abs), r.policy_gap_abs_ci95),
                r.policy_gap_abs_std_error,
                r.verdict.map_or("—", |v| v.words()),
                fmt_ci(Some(r.policy_gap_rel), r.policy_gap_rel_ci95),
                r.calls,
                r.seconds,
                r.reference_bound
            );
        }
        md += "\n";
        // the gap against the calls spent, per learner
        let mut series = Vec::new();
        let mut by_learner: BTreeMap<String, Vec<&LearnerReport>> = BTreeMap::new();
        for r in reports.iter().filter(|r| r.model == name) {
            let label = match r.agents {
                None => r.learner.clone(),
                Some(n) => format!("{} (N = {n})", r.learner),
            };
            by_learner.entry(label).or_default().push(r);
        }
        for (l, mut rs) in by_learner {
            rs.sort_by_key(|r| r.budget);
            let mut s = Series::data(
                &l,
                rs.iter()
                    .map(|r| (r.calls.max(1.0), r.policy_gap_abs))
                    .collect(),
            );
            s.intervals = rs
                .iter()
                .filter_map(|r| {
                    r.policy_gap_abs_ci95
                        .map(|c| (r.calls.max(1.0), c[0], c[1]))
                })
                .collect();
            series.push(s);
        }
        let svg = format!(
            "policy_gap_{}.svg",
            name.replace(|c: char| !c.is_ascii_alphanumeric(), "_")
        );
        draw(
            &dir.join(&svg),
            &Figure {
                title: format!(
                    "{name}: policy gap against simulator calls (mean, 95% interval: seeds and Monte Carlo)"
                ),
                x_label: "simulator calls".into(),
                y_label: "policy gap V* − V^π (absolute)".into(),
                x_log: true,
                y_log: false,
                series,
            },
        )?;
        md += &format!("![policy gap against calls]({svg})\n\n");
    }
    let p = dir.join("report.md");
    std::fs::write(&p, md).map_err(|e| Error::io("write", &p, e))?;
    Ok((
        top.values().map(|r| BenchRow::from(*r)).collect(),
        reports.iter().map(BenchRow::from).collect(),
    ))
}

/// A report's seeds cell: the count, and how many diverged (those are not evaluated and are left
/// out of the means).
fn seeds_cell(seeds: usize, diverged: usize) -> String {
    if diverged == 0 {
        seeds.to_string()
    } else {
        format!("{seeds} ({diverged} diverged: not evaluated, out of the means)")
    }
}
