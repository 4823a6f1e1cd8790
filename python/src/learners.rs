//! Learners and runs: a registry learner trained through the simulator (`learn`), MFQ measured by
//! the harness (`mfrl mfq`), bench-learners and the sweep with Python learners beside the built-in
//! ones (each a `LearnerEntry` of the registry), and DDPG's checkpointed runs (`mfrl ddpg`).

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use numpy::ndarray::Array2;
use numpy::IntoPyArray;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyFloat, PyInt, PyTuple};
use serde_json::{Map, Value};

use mfrl::learn::registry::{LearnerContext, LearnerEntry, LearnerSpec, Registry};
use mfrl::learn::{Env, EnvKind, Learned, Learner, QTable, TrainingReport, TrainingStatus};
use mfrl::model::{Feedback, Policy};
use mfrl::simplex::SimplexGrid;

use crate::convert::{self, OrPy};
use crate::model::{Model, PyPolicy, BAD_FEEDBACK};
use crate::run::{interruptible, PyErrors};
use crate::sim::{Lease, Simulator};

/// A learned policy (a library `Policy`, e.g. a table's greedy feedback), callable from Python:
/// `policy(mu)` is the feedback index (or the intensities of a relaxed feedback).
#[pyclass(module = "mfrl._native", frozen)]
pub struct LearnedPolicy {
    policy: Arc<dyn Policy>,
}

#[pymethods]
impl LearnedPolicy {
    fn __call__(&self, py: Python<'_>, mu: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
        let mu = convert::vector(mu, "mu")?;
        Ok(match self.policy.feedback(&mu) {
            Feedback::Index(j) => j.into_pyobject(py)?.into_any().unbind(),
            Feedback::Vector(a) => a.into_pyarray(py).into_any().unbind(),
        })
    }
    fn __repr__(&self) -> String {
        "LearnedPolicy(mu -> feedback)".into()
    }
}

/// The registry: the built-in learners, and the Python learners of a call.
fn registry_with(
    py: Python<'_>,
    learners: &[Bound<'_, PyAny>],
    errors: &PyErrors,
) -> PyResult<(Registry, Vec<String>)> {
    let mut r = Registry::builtin();
    let mut names = Vec::new();
    for l in learners {
        if let Ok(s) = l.extract::<String>() {
            names.push(s);
            continue;
        }
        let e = python_entry(py, l, errors)?;
        names.push(e.name.clone());
        r.add(e).py()?;
    }
    Ok((r, names))
}

/// A Python learner as a registry entry: an object with `learn(simulator, budget, seed)`
/// returning a policy callable, or `(policy, q_table)`; optional attributes `name` (default the
/// class name), `about`, `tabular` (whether it returns a table), `grid` (the table's n),
/// `budget` (calls it asks for where a run gives none: the sweep, a check).
fn python_entry(
    py: Python<'_>,
    obj: &Bound<'_, PyAny>,
    errors: &PyErrors,
) -> PyResult<LearnerEntry> {
    if !obj.hasattr("learn")? || !obj.getattr("learn")?.is_callable() {
        return Err(PyTypeError::new_err(format!(
            "`learners`: {} is neither a learner name nor an object with learn(simulator, budget, seed)",
            obj.repr()?
        )));
    }
    let get = |k: &str| -> PyResult<Option<Bound<'_, PyAny>>> {
        Ok(match obj.getattr(k) {
            Ok(v) if !v.is_none() => Some(v),
            _ => None,
        })
    };
    let name: String = match get("name")? {
        Some(v) => v.extract()?,
        None => obj.get_type().name()?.to_string(),
    };
    let about: String = match get("about")? {
        Some(v) => v.extract()?,
        None => format!("a Python learner ({})", obj.get_type().name()?),
    };
    let tabular: bool = match get("tabular")? {
        Some(v) => v.extract()?,
        None => false,
    };
    let grid: Option<usize> = get("grid")?.map(|v| v.extract()).transpose()?;
    let budget: Option<u64> = get("budget")?.map(|v| v.extract()).transpose()?;
    let shared = Arc::new(PyLearner {
        obj: obj.clone().unbind(),
        name: name.clone(),
        grid,
        budget,
        errors: errors.clone(),
    });
    let _ = py;
    Ok(LearnerEntry::new::<Map<String, Value>, _, _>(
        &name,
        &about,
        EnvKind::Finite,
        tabular,
        |_| Map::new(),
        move |_, _ctx: &LearnerContext| {
            Ok(Box::new(SharedLearner(shared.clone())) as Box<dyn Learner>)
        },
    ))
}

/// A Python learner object (see [`python_entry`]).
struct PyLearner {
    obj: Py<PyAny>,
    name: String,
    grid: Option<usize>,
    budget: Option<u64>,
    errors: PyErrors,
}

struct SharedLearner(Arc<PyLearner>);

impl Learner for SharedLearner {
    fn name(&self) -> String {
        self.0.name.clone()
    }
    fn env_kind(&self) -> EnvKind {
        EnvKind::Finite
    }
    fn budget(&self, _env: Env<'_>) -> Option<u64> {
        self.0.budget
    }
    fn learn(&self, env: Env<'_>, budget: u64, seed: u64) -> mfrl::Result<Learned> {
        let l = &self.0;
        let Env::Finite(sim) = env else {
            return Err(mfrl::learn::wrong_env(&l.name, env.kind()));
        };
        let fail = |why: &str| {
            mfrl::Error::range(
                &format!("learner {}", l.name),
                "its learn()",
                format!("a learn(simulator, budget, seed) that returns a policy callable or (policy, q_table): {why}"),
            )
        };
        if l.errors.raised() {
            return Err(fail("a Python exception was raised"));
        }
        let start = Instant::now();
        let lease = Lease::default();
        let out = lease.lend(sim, || {
            Python::attach(|py| -> PyResult<(Py<PyAny>, Option<QTable>, u64)> {
                let s = Py::new(py, Simulator::lent(lease.clone(), sim, budget, seed))?;
                let r = l
                    .obj
                    .bind(py)
                    .call_method1("learn", (s.clone_ref(py), budget, seed))?;
                let calls = s.borrow(py).spent();
                let (policy, q) = match r.cast::<PyTuple>() {
                    Ok(t) if t.len() == 2 => (t.get_item(0)?, Some(t.get_item(1)?)),
                    _ => (r, None),
                };
                if !policy.is_callable() {
                    return Err(PyTypeError::new_err(format!(
                        "learner {}: learn() returned {}, not a policy callable (or (policy, q_table))",
                        l.name,
                        policy.get_type().name()?
                    )));
                }
                let table = match q {
                    Some(q) if !q.is_none() => Some(table_of(&q, sim, l.grid, &l.name)?),
                    _ => None,
                };
                Ok((policy.unbind(), table, calls))
            })
        });
        let (policy, q_table, calls) = match out {
            Ok(v) => v,
            Err(e) => {
                l.errors.store(e);
                return Err(fail("it raised (the exception is re-raised in Python)"));
            }
        };
        Ok(Learned {
            policy: Box::new(PyPolicy {
                f: policy,
                model: None,
                errors: l.errors.clone(),
            }),
            q_table,
            report: TrainingReport {
                status: TrainingStatus::Completed,
                status_note: None,
                learner: l.name.clone(),
                calls,
                updates: calls,
                seconds: start.elapsed().as_secs_f64(),
                curve_label: String::new(),
                curve: vec![],
                details: serde_json::json!({ "seed": seed }),
            },
        })
    }
}

/// A Python learner's table: |Š_n| × |Ã| on its grid n (the learner's `grid`, or the n whose
/// grid has as many points as the table has rows).
fn table_of(
    q: &Bound<'_, PyAny>,
    sim: &dyn mfrl::model::Simulator,
    grid: Option<usize>,
    name: &str,
) -> PyResult<QTable> {
    let a = q
        .py()
        .import("numpy")?
        .call_method1("ascontiguousarray", (q, "float64"))?;
    let a = a
        .extract::<numpy::PyReadonlyArray2<'_, f64>>()
        .map_err(|_| {
            PyTypeError::new_err(format!("learner {name}: its q_table is not a 2-D array"))
        })?;
    let d = sim.n_states();
    let nj = sim.n_feedbacks();
    let rows = a.as_array().nrows();
    let n = match grid {
        Some(n) => n,
        None => (1..=1000)
            .find(|&n| {
                SimplexGrid::new(n, d)
                    .map(|g| g.size())
                    .unwrap_or(usize::MAX)
                    >= rows
            })
            .unwrap_or(0),
    };
    let g = SimplexGrid::new(n, d).py()?;
    if a.as_array().dim() != (g.size(), nj) {
        return Err(PyValueError::new_err(format!(
            "learner {name}: its q_table has shape {:?}: expected ({}, {nj}) on Š_{n} (set the learner's `grid`)",
            a.as_array().dim(),
            g.size()
        )));
    }
    Ok(QTable {
        grid: g,
        n_feedbacks: nj,
        values: a.as_array().iter().copied().collect(),
    })
}

/// Settings from keyword arguments, the `None`s left out (a learner's defaults then apply).
fn settings_of(kw: Option<&Bound<'_, PyDict>>) -> PyResult<Map<String, Value>> {
    let mut m = Map::new();
    if let Some(d) = kw {
        for (k, v) in d.iter() {
            if v.is_none() {
                continue;
            }
            let k: String = k.extract()?;
            if k == "grid" {
                return Err(PyValueError::new_err(
                    "parameter `grid` is given as its own argument, not a setting",
                ));
            }
            let v = convert::to_json(&v, &k)?;
            m.insert(k, v);
        }
    }
    Ok(m)
}

/// Trains the registry learner `learner` with `settings` (`mfrl learners` lists them) through
/// the simulator of `model` (as `mfrl check` does): (policy, q table or None, training report).
#[pyfunction]
#[pyo3(signature = (model, learner = "mfq", grid = 4, budget = None, seed = 0, **settings))]
pub fn learn(
    py: Python<'_>,
    model: &Model,
    learner: &str,
    grid: usize,
    budget: Option<u64>,
    seed: u64,
    settings: Option<&Bound<'_, PyDict>>,
) -> PyResult<(LearnedPolicy, Option<Py<PyAny>>, Py<PyAny>)> {
    let spec = LearnerSpec {
        name: learner.to_string(),
        settings: settings_of(settings)?,
    };
    let m = model.model.clone();
    let learned = interruptible(py, move || {
        let ctx = LearnerContext {
            grid,
            ..LearnerContext::default()
        };
        let l = Registry::builtin().build(&spec, &ctx).py()?;
        let sim = mfrl::model::Sampled::new(&*m);
        let env = match l.env_kind() {
            EnvKind::Finite => None,
            EnvKind::Continuous => Some(mfrl::model::Relaxed::new(&*m).py()?),
            EnvKind::Lq => {
                return Err(PyValueError::new_err(format!(
                    "parameter `learner`: {} is an LQ learner; a finite model needs a learner for {} or {}",
                    spec.name,
                    EnvKind::Finite.describe(),
                    EnvKind::Continuous.describe()
                )))
            }
        };
        let e = match &env {
            None => Env::Finite(&sim),
            Some(r) => Env::Continuous(r),
        };
        let budget = match budget {
            Some(b) => b,
            None => l.budget(e).ok_or_else(|| {
                PyValueError::new_err(format!(
                    "parameter `budget` is None and learner {} has no budget of its own: give budget = simulator calls",
                    spec.name
                ))
            })?,
        };
        l.learn(e, budget, seed).py()
    })?;
    let training = convert::to_py(py, &learned.report)?;
    let q = learned.q_table.map(|t| {
        let np = t.grid.size();
        Array2::from_shape_vec((np, t.n_feedbacks), t.values)
            .expect("a table has |Š|·|Ã| values")
            .into_pyarray(py)
            .into_any()
            .unbind()
    });
    Ok((
        LearnedPolicy {
            policy: Arc::from(learned.policy),
        },
        q,
        training,
    ))
}

/// MFQ (Algorithm 1) measured by the harness (`mfrl mfq`): (report, Q̌_N).
#[pyfunction]
#[pyo3(signature = (model, grid = 4, seed = 0, gap_sample = 20, reference = None, radius = None, order = None, ground = None, lambda_grid = None, **settings))]
#[allow(clippy::too_many_arguments)]
pub fn mfq(
    py: Python<'_>,
    model: &Model,
    grid: usize,
    seed: u64,
    gap_sample: usize,
    reference: Option<&Bound<'_, PyAny>>,
    radius: Option<f64>,
    order: Option<f64>,
    ground: Option<String>,
    lambda_grid: Option<String>,
    settings: Option<&Bound<'_, PyDict>>,
) -> PyResult<(Py<PyAny>, Py<PyAny>)> {
    // the robust ball (`--radius` …): the model's [robust] under these arguments
    let ball = crate::checks::ball_of(&model.model, radius, order, ground, lambda_grid)?
        .map(|b| b.ambiguity);
    let given = settings_of(settings)?;
    let s = mfrl::learn::mfq::MfqSpec::resolve(grid, &given)
        .py()?
        .settings(seed);
    s.check().py()?;
    let eval = mfrl::eval::EvalSettings {
        reference: crate::model::reference_settings(reference)?,
        gap_sample,
        ..mfrl::eval::EvalSettings::default()
    };
    let m = model.model.clone();
    let (rep, table) = interruptible(py, move || {
        mfrl::app::mfq::mfq_report_and_table(&*m, grid, &s, &eval, ball.as_ref()).py()
    })?;
    let np = table.grid.size();
    let q = Array2::from_shape_vec((np, table.n_feedbacks), table.values)
        .expect("a table has |Š|·|Ã| values")
        .into_pyarray(py)
        .into_any()
        .unbind();
    Ok((convert::to_py(py, &rep)?, q))
}

fn run_info<T>(
    dir: &std::path::Path,
    what: &str,
    config: Value,
    seed: Option<u64>,
    f: impl FnOnce() -> mfrl::Result<T>,
) -> mfrl::Result<T> {
    let info =
        mfrl::run_info::RunInfo::start(dir, vec![format!("python: mfrl.{what}")], config, seed)?;
    let r = f();
    info.finish(dir, r.as_ref().map(|_| ()).map_err(|e| e.to_string()))?;
    r
}

/// `mfrl bench-learners` with Python learners beside the registry's.
#[pyfunction]
#[pyo3(signature = (out, suite = "standard".to_string(), learners = None, budget = None, seeds = None, models = None, model_files = vec![], population = vec![], eval_seed = 0, mc_paths = None, exact_leaves = None, radius = None, order = None, ground = None, lambda_grid = None))]
#[allow(clippy::too_many_arguments)]
pub fn bench_learners(
    py: Python<'_>,
    out: PathBuf,
    suite: String,
    learners: Option<Vec<Bound<'_, PyAny>>>,
    budget: Option<u64>,
    seeds: Option<usize>,
    models: Option<Vec<String>>,
    model_files: Vec<PathBuf>,
    population: Vec<u64>,
    eval_seed: u64,
    mc_paths: Option<usize>,
    exact_leaves: Option<usize>,
    radius: Option<f64>,
    order: Option<f64>,
    ground: Option<String>,
    lambda_grid: Option<String>,
) -> PyResult<Py<PyAny>> {
    use mfrl::app::bench::{BenchOptions, Suite};
    let errors = PyErrors::default();
    let (registry, names) = match &learners {
        Some(ls) => {
            let (r, n) = registry_with(py, ls, &errors)?;
            (r, Some(n))
        }
        None => (Registry::builtin(), None),
    };
    for &n in &population {
        if !(1..=mfrl::population::MAX_AGENTS).contains(&n) {
            return Err(PyValueError::new_err(format!(
                "parameter `population` = {n} is out of range: allowed 1 ≤ N ≤ {}",
                mfrl::population::MAX_AGENTS
            )));
        }
    }
    let seeds = match seeds {
        Some(s) => s,
        None => Suite::load(&suite).py()?.seeds,
    };
    let opts = BenchOptions {
        suite,
        learners: names,
        budget,
        seeds,
        model_files,
        models,
        population,
        eval_seed,
        mc_paths,
        exact_leaves,
        robust: mfrl::exact::robust::BallOverrides {
            radius,
            order,
            ground,
            lambda_grid,
        },
    };
    mfrl::app::bench::check_run(&opts, &registry, &out).py()?;
    let rep = interruptible(py, move || {
        let cfg = serde_json::to_value(&opts).unwrap_or(Value::Null);
        run_info(&out, "bench_learners", cfg, None, || {
            mfrl::app::bench::run(&opts, &registry, &out, mfrl::progress::enabled())
        })
        .py()
    });
    let rep = errors.resolve(rep)?;
    convert::to_py(py, &rep)
}

/// `mfrl sweep`: the Theorem 2 / Corollary 3 checks over a sweep config, into `out`.
#[pyfunction]
#[pyo3(signature = (config, out, shard = "1/1", learner = None))]
pub fn sweep(
    py: Python<'_>,
    config: PathBuf,
    out: PathBuf,
    shard: &str,
    learner: Option<Bound<'_, PyAny>>,
) -> PyResult<Py<PyAny>> {
    let errors = PyErrors::default();
    let mut cfg = mfrl::sweep::SweepConfig::load(&config).py()?;
    let registry = match &learner {
        Some(l) => {
            let (r, names) = registry_with(py, std::slice::from_ref(l), &errors)?;
            cfg.sweep.learner = names[0].clone();
            r
        }
        None => Registry::builtin(),
    };
    let shard = mfrl::sweep::parse_shard(shard).py()?;
    mfrl::sweep::check_run(&cfg, &registry, &out).py()?;
    let rep = interruptible(py, move || {
        let c = serde_json::to_value(&cfg).unwrap_or(Value::Null);
        run_info(&out, "sweep", c, None, || {
            mfrl::sweep::run(&cfg, &registry, &out, shard, mfrl::progress::enabled())
        })
        .py()
    });
    let rep = errors.resolve(rep)?;
    convert::to_py(py, &rep)
}

/// `mfrl ddpg`: DDPG (Algorithm 2) with checkpoints in `out`.
#[pyfunction]
#[pyo3(signature = (out, model = None, config = None, resume = false, stop_after = None, **hyper))]
pub fn ddpg(
    py: Python<'_>,
    out: PathBuf,
    model: Option<String>,
    config: Option<PathBuf>,
    resume: bool,
    stop_after: Option<usize>,
    hyper: Option<&Bound<'_, PyDict>>,
) -> PyResult<Py<PyAny>> {
    let mut cfg = mfrl::config::Config::resolve(
        config.as_deref(),
        &mfrl::config::Overrides {
            model,
            ..Default::default()
        },
    )
    .py()?;
    if let Some(f) = &cfg.model_file {
        return Err(PyValueError::new_err(format!(
            "unknown model `{}`: expected cyber, swarm: DDPG needs a continuous-action view, which a model file does not declare",
            f.display()
        )));
    }
    let given = settings_of(hyper)?;
    if !given.is_empty() {
        let mut base = serde_json::to_value(mfrl::app::ddpg::effective_config(&cfg))
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        if let Value::Object(m) = &mut base {
            for (k, v) in given {
                m.insert(k, v);
            }
        }
        cfg.ddpg = Some(
            serde_json::from_value(base)
                .map_err(|e| PyValueError::new_err(format!("a DDPG hyperparameter: {e}")))?,
        );
    }
    let dc = mfrl::app::ddpg::effective_config(&cfg);
    dc.check().py()?;
    let seed = dc.seed;
    let rep = interruptible(py, move || {
        let c = serde_json::to_value(&cfg).unwrap_or(Value::Null);
        run_info(&out, "ddpg", c, Some(seed), || {
            mfrl::app::ddpg::run(&cfg, &out, resume, stop_after, mfrl::progress::enabled())
        })
        .py()
    })?;
    convert::to_py(py, &rep)
}

/// The registry's learners (`mfrl learners --json`).
#[pyfunction]
pub fn learners(py: Python<'_>) -> PyResult<Py<PyAny>> {
    convert::to_py(py, &Registry::builtin().info())
}

/// Feedback from a Python policy's return value without a model: an int index or intensities.
pub fn bare_feedback(obj: &Bound<'_, PyAny>) -> PyResult<Feedback> {
    if let Ok(i) = obj.cast::<PyInt>() {
        let j: i64 = i.extract()?;
        return Ok(Feedback::Index(if j < 0 {
            BAD_FEEDBACK
        } else {
            j as usize
        }));
    }
    if !obj.is_instance_of::<PyFloat>() {
        if let Ok(j) = obj.extract::<i64>() {
            return Ok(Feedback::Index(if j < 0 {
                BAD_FEEDBACK
            } else {
                j as usize
            }));
        }
    }
    if let Ok(v) = convert::vector(obj, "policy(mu)") {
        return Ok(Feedback::Vector(v));
    }
    Err(PyTypeError::new_err(format!(
        "`policy(mu)`: expected a feedback index (int) or intensities (floats), found {}",
        obj.get_type().name()?
    )))
}
