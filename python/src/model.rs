//! `Model`, `Grid` and `ReferenceFunction`: a finite model (paper §2, eq. (4)–(9)) from any of
//! the library's sources, its grid Š_n, the exact projected solution (eq. (10)), the certified
//! reference for the true V*, and the harness's policy gap of a Python policy.

use std::sync::{Arc, Mutex};

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use serde_json::Value;

use mfrl::eval::{EvalSettings, GapLine};
use mfrl::exact::reference::{Reference, ReferenceSettings};
use mfrl::exact::SolverName;
use mfrl::model::any::FiniteModel;
use mfrl::model::source::ModelSource;
use mfrl::model::{Feedback, MeanFieldModel, Policy};
use mfrl::simplex::SimplexGrid;

use crate::convert::{self, OrPy};
use crate::run::{interruptible, PyErrors};

/// A certified reference that owns (a share of) the model it borrows.
pub struct OwnedReference {
    // declared first: dropped before the model it borrows
    reference: Reference<'static, FiniteModel>,
    _model: Arc<FiniteModel>,
}

impl OwnedReference {
    /// Builds the reference of `model` (`Reference::build`).
    pub fn build(model: &Arc<FiniteModel>, settings: &ReferenceSettings) -> mfrl::Result<Self> {
        // SAFETY: the model lives on the heap behind the Arc, which this struct keeps alive for
        // as long as the reference (declared before it, so dropped first); the 'static borrow
        // never leaves this struct: `get` hands it out only for the lifetime of `&self`.
        let m: &'static FiniteModel = unsafe { &*Arc::as_ptr(model) };
        Ok(OwnedReference {
            reference: Reference::build(m, settings)?,
            _model: model.clone(),
        })
    }

    /// The reference.
    pub fn get(&self) -> &Reference<'_, FiniteModel> {
        &self.reference
    }
}

/// Reference settings from a Python dict (the `[reference]` section: unknown keys refused by
/// name; the defaults otherwise), checked.
pub fn reference_settings(d: Option<&Bound<'_, PyAny>>) -> PyResult<ReferenceSettings> {
    let s: ReferenceSettings = match d {
        None => ReferenceSettings::default(),
        Some(d) if d.is_none() => ReferenceSettings::default(),
        Some(d) => serde_json::from_value(convert::to_json(d, "reference")?)
            .map_err(|e| PyValueError::new_err(format!("`reference`: {e}")))?,
    };
    s.check().py()?;
    Ok(s)
}

/// A policy given by a Python callable μ (a numpy array) ↦ feedback (see
/// [`convert::feedback`]). An exception stops the evaluation: it is stored in `errors` and the
/// library sees an out-of-range feedback, whose error the binding replaces by it.
pub struct PyPolicy {
    /// The callable.
    pub f: Py<PyAny>,
    /// The model whose per-state options a returned list may name (None: indices and
    /// intensities only, for a learner that sees only the simulator).
    pub model: Option<Arc<FiniteModel>>,
    /// Where an exception goes.
    pub errors: PyErrors,
}

/// The feedback no model has: the library refuses it, and the stored exception is raised.
pub const BAD_FEEDBACK: usize = usize::MAX;

impl Policy for PyPolicy {
    fn feedback(&self, mu: &[f64]) -> Feedback {
        if self.errors.raised() {
            return Feedback::Index(BAD_FEEDBACK);
        }
        Python::attach(|py| {
            let arr = PyArray1::from_slice(py, mu);
            let r = self
                .f
                .bind(py)
                .call1((arr,))
                .and_then(|fb| match &self.model {
                    Some(m) => convert::feedback(m, &fb, "policy(mu)"),
                    None => crate::learners::bare_feedback(&fb),
                });
            match r {
                Ok(fb) => fb,
                Err(e) => {
                    self.errors.store(e);
                    Feedback::Index(BAD_FEEDBACK)
                }
            }
        })
    }
}

/// A finite mean-field model (paper §2): its distribution μ lives on the simplex over |S| states,
/// a feedback ã ∈ Ã = A^S is indexed with the first state as the most significant digit.
#[pyclass(module = "mfrl._native", frozen)]
pub struct Model {
    pub model: Arc<FiniteModel>,
    /// How to build it again (pickle).
    recipe: Value,
    refs: Mutex<Vec<(ReferenceSettings, Arc<OwnedReference>)>>,
}

impl Model {
    fn new(model: FiniteModel, recipe: Value) -> Self {
        Model {
            model: Arc::new(model),
            recipe,
            refs: Mutex::new(Vec::new()),
        }
    }

    /// The reference for `settings`, built once per model and settings.
    pub fn reference_for(
        &self,
        py: Python<'_>,
        settings: &ReferenceSettings,
    ) -> PyResult<Arc<OwnedReference>> {
        if let Some((_, r)) = self
            .refs
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .iter()
            .find(|(s, _)| s == settings)
        {
            return Ok(r.clone());
        }
        let model = self.model.clone();
        let s = settings.clone();
        let r = Arc::new(interruptible(py, move || {
            OwnedReference::build(&model, &s).py()
        })?);
        self.refs
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .push((settings.clone(), r.clone()));
        Ok(r)
    }

    fn from_recipe_value(recipe: &Value) -> PyResult<Model> {
        let kind = recipe.get("kind").and_then(Value::as_str).unwrap_or("");
        let model = match kind {
            "builtin" => build_builtin(
                recipe["name"].as_str().unwrap_or(""),
                recipe.get("params").unwrap_or(&Value::Null),
            )?,
            "toml" => FiniteModel::Declared(
                mfrl::model::declared::Declared::from_toml(
                    recipe["text"].as_str().unwrap_or(""),
                    recipe["origin"].as_str().unwrap_or("<model file>"),
                )
                .py()?,
            ),
            _ => {
                return Err(PyValueError::new_err(format!(
                    "not a model recipe: {recipe}"
                )))
            }
        };
        Ok(Model::new(model, recipe.clone()))
    }

    fn starts_or_default(&self, starts: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<Vec<f64>>> {
        match starts {
            Some(s) if !s.is_none() => convert::vectors(s, "init"),
            _ => Ok(self.model.standard_starts()),
        }
    }
}

/// The built-in model `name` (a model source: cyber, random:SEED[:D], or a model file path)
/// with `params` (cyber: the `[cyber]` section; random: `gamma`, `common_noise`).
fn build_builtin(name: &str, params: &Value) -> PyResult<FiniteModel> {
    let empty = serde_json::Map::new();
    let p = match params {
        Value::Object(m) => m,
        Value::Null => &empty,
        _ => return Err(PyTypeError::new_err("`params`: expected keyword arguments")),
    };
    match ModelSource::parse(name, "name").py()? {
        ModelSource::Cyber => {
            // the config's `[cyber]` section, read by the config's own parser
            let mut doc = toml::Table::new();
            doc.insert(
                "cyber".into(),
                convert::json_to_toml(&Value::Object(p.clone()), "")?,
            );
            let text = toml::to_string(&doc).map_err(|e| PyValueError::new_err(e.to_string()))?;
            let cfg = mfrl::config::Config::from_toml(&text, "Model.builtin(\"cyber\", …)").py()?;
            Ok(FiniteModel::Cyber(cfg.cyber.build().py()?))
        }
        ModelSource::Random { seed, d } => {
            let mut gamma = 0.8;
            let mut noise = false;
            for (k, v) in p {
                match k.as_str() {
                    "gamma" => {
                        gamma = v.as_f64().ok_or_else(|| {
                            PyTypeError::new_err("`gamma`: expected a number in (0, 1)")
                        })?
                    }
                    "common_noise" => {
                        noise = v
                            .as_bool()
                            .ok_or_else(|| PyTypeError::new_err("`common_noise`: expected a bool"))?
                    }
                    other => {
                        return Err(PyValueError::new_err(format!(
                            "unknown parameter `{other}` of a random model: expected gamma, common_noise"
                        )))
                    }
                }
            }
            Ok(FiniteModel::Random(
                mfrl::model::random::RandomModel::new(seed, d, gamma, noise).py()?,
            ))
        }
        ModelSource::File(f) => {
            if !p.is_empty() {
                return Err(PyValueError::new_err(
                    "a model file takes no parameters: edit the file, or use Model.from_dict",
                ));
            }
            Ok(FiniteModel::Declared(
                mfrl::model::declared::Declared::load(&f).py()?,
            ))
        }
        ModelSource::Swarm => Err(PyValueError::new_err(
            "unknown model `swarm` here: expected cyber, random:SEED[:D] or a model file (the swarm oracle is not a finite model; mfrl.ddpg(model=\"swarm\") trains on it)",
        )),
    }
}

#[pymethods]
impl Model {
    /// A built-in model by its source name (`cyber`, `random:SEED[:D]`, or a model file path)
    /// with its parameters as keyword arguments (cyber: the fields of the config's `[cyber]`
    /// section, e.g. `dt`, `gamma`, `discount`, `scheme`, `common_noise`).
    #[staticmethod]
    #[pyo3(signature = (name, **params))]
    fn builtin(name: &str, params: Option<&Bound<'_, PyDict>>) -> PyResult<Model> {
        let p = match params {
            Some(d) => convert::to_json(d.as_any(), "params")?,
            None => Value::Object(Default::default()),
        };
        let m = build_builtin(name, &p)?;
        Ok(Model::new(
            m,
            serde_json::json!({"kind": "builtin", "name": name, "params": p}),
        ))
    }

    /// A seeded random model (mfrl::model::random) on `states` = 2..4 states.
    #[staticmethod]
    #[pyo3(signature = (seed, states = 3, gamma = 0.8, common_noise = false))]
    fn random(seed: u64, states: usize, gamma: f64, common_noise: bool) -> PyResult<Model> {
        let name = format!("random:{seed}:{states}");
        if !(2..=4).contains(&states) {
            return Err(PyValueError::new_err(format!(
                "parameter `states` = {states} is out of range: allowed 2..=4"
            )));
        }
        let p = serde_json::json!({"gamma": gamma, "common_noise": common_noise});
        let m = build_builtin(&name, &p)?;
        Ok(Model::new(
            m,
            serde_json::json!({"kind": "builtin", "name": name, "params": p}),
        ))
    }

    /// A declared model from its TOML text; `origin` names it in errors.
    #[staticmethod]
    #[pyo3(signature = (text, origin = "<model file>"))]
    fn from_toml_text(text: &str, origin: &str) -> PyResult<Model> {
        let m = mfrl::model::declared::Declared::from_toml(text, origin).py()?;
        Ok(Model::new(
            FiniteModel::Declared(m),
            serde_json::json!({"kind": "toml", "text": text, "origin": origin}),
        ))
    }

    /// A declared model from a dict with the model-file schema (the keys of a models/*.toml).
    #[staticmethod]
    fn from_dict(d: &Bound<'_, PyAny>) -> PyResult<Model> {
        let v = convert::to_json(d, "model")?;
        if !v.is_object() {
            return Err(PyTypeError::new_err(
                "`d`: expected a dict (the model-file schema)",
            ));
        }
        let t = convert::json_to_toml(&v, "")?;
        let text = toml::to_string(&t).map_err(|e| PyValueError::new_err(e.to_string()))?;
        Self::from_toml_text(&text, "<dict>")
    }

    /// Rebuilds a model from its recipe (pickle).
    #[staticmethod]
    fn _from_recipe(recipe: &str) -> PyResult<Model> {
        let v: Value =
            serde_json::from_str(recipe).map_err(|e| PyValueError::new_err(e.to_string()))?;
        Model::from_recipe_value(&v)
    }

    /// The recipe (JSON) that rebuilds this model.
    #[getter]
    fn recipe(&self) -> String {
        self.recipe.to_string()
    }

    /// The model's name (cyber, random, or the file's `name`).
    #[getter]
    fn name(&self) -> String {
        self.model.name().to_string()
    }
    /// |S|.
    #[getter]
    fn n_states(&self) -> usize {
        self.model.n_states()
    }
    /// |A| (the largest number of options of a state).
    #[getter]
    fn n_actions(&self) -> usize {
        self.model.n_actions()
    }
    /// The number of options of each state.
    #[getter]
    fn options(&self) -> Vec<usize> {
        convert::options(&self.model)
    }
    /// |Ã|, the number of feedback maps.
    #[getter]
    fn n_feedbacks(&self) -> usize {
        self.model.n_feedbacks()
    }
    /// γ per step.
    #[getter]
    fn gamma(&self) -> f64 {
        self.model.gamma()
    }
    /// Δt, the length of one step in units of time.
    #[getter]
    fn dt(&self) -> f64 {
        self.model.dt()
    }
    /// The probabilities of the common-noise outcomes.
    #[getter]
    fn noise_probs<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.model.noise_probs())
    }
    /// The states' names.
    #[getter]
    fn state_names(&self) -> Vec<String> {
        self.model.state_names()
    }
    /// C_f, a bound on |f̃| over the simplex and Ã.
    #[getter]
    fn reward_bound(&self) -> f64 {
        self.model.reward_bound()
    }
    /// Whether the model has a relaxed view (per-state intensities in [0, 1]).
    #[getter]
    fn relaxed(&self) -> bool {
        self.model.relaxed().is_some()
    }
    /// The standard initial distributions of reports (rows).
    #[getter]
    fn standard_starts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        PyArray2::from_vec2(py, &self.model.standard_starts())
            .map_err(|e| PyValueError::new_err(e.to_string()))
    }

    /// The per-state options of feedback index `j`.
    fn actions_of(&self, j: usize) -> PyResult<Vec<usize>> {
        if j >= self.model.n_feedbacks() {
            return Err(PyValueError::new_err(format!(
                "parameter `j` = {j} is out of range: allowed 0..{}",
                self.model.n_feedbacks()
            )));
        }
        let mut a = vec![0; self.model.n_states()];
        self.model.actions_of(j, &mut a);
        Ok(a)
    }

    /// The feedback index of a feedback (an int, per-state options, or intensities: returned
    /// as given).
    fn feedback_index(&self, feedback: &Bound<'_, PyAny>) -> PyResult<usize> {
        match convert::feedback(&self.model, feedback, "feedback")? {
            Feedback::Index(j) => Ok(j),
            Feedback::Vector(_) => Err(PyTypeError::new_err(
                "`feedback`: intensities have no feedback index",
            )),
        }
    }

    /// Φ^{ã,e}(μ) (eq. (5)) and f̃(μ, ã) of the known model: one step from μ under `feedback`
    /// with the common-noise outcome `outcome`.
    #[pyo3(signature = (mu, feedback, outcome = 0))]
    fn transition<'py>(
        &self,
        py: Python<'py>,
        mu: &Bound<'py, PyAny>,
        feedback: &Bound<'py, PyAny>,
        outcome: usize,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, f64)> {
        let mu = convert::vector(mu, "mu")?;
        let d = self.model.n_states();
        mfrl::error::check_distribution("mu", &mu, d).py()?;
        let k = self.model.noise_probs().len();
        if outcome >= k {
            return Err(PyValueError::new_err(format!(
                "parameter `outcome` = {outcome} is out of range: allowed 0..{k}"
            )));
        }
        let fb = convert::feedback(&self.model, feedback, "feedback")?;
        let mut out = vec![0.0; d];
        let r = mfrl::eval::apply_feedback(&*self.model, &mu, &fb, outcome, &mut out).py()?;
        Ok((out.into_pyarray(py), r))
    }

    /// The grid Š_n of the simplex.
    fn grid(&self, n: usize) -> PyResult<Grid> {
        Ok(Grid {
            grid: SimplexGrid::new(n, self.model.n_states()).py()?,
        })
    }

    /// The projected problem on Š_grid solved exactly (`mfrl solve`): returns (report, points,
    /// values, policy, q) with the report the CLI's JSON.
    #[pyo3(signature = (grid = 20, solver = "pi", starts = None, values_all = false))]
    #[allow(clippy::type_complexity)]
    fn _solve<'py>(
        &self,
        py: Python<'py>,
        grid: usize,
        solver: &str,
        starts: Option<&Bound<'py, PyAny>>,
        values_all: bool,
    ) -> PyResult<(
        Py<PyAny>,
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<usize>>,
        Bound<'py, PyArray2<f64>>,
    )> {
        let which = SolverName::parse_list(solver).py()?;
        let inits = self.starts_or_default(starts)?;
        let model = self.model.clone();
        let t = interruptible(py, move || {
            let opts = mfrl::exact::solve::SolveOptions {
                values_all,
                eval_model: None,
            };
            let t = mfrl::exact::solve::solve_tables(&*model, grid, &which, &inits, &opts).py()?;
            let q = t.mdp.q_table(&t.values);
            Ok((t, q))
        })?;
        let (t, q) = t;
        let report = convert::to_py(py, &t.report)?;
        let g = &t.mdp.grid;
        let (np, d, nj) = (g.size(), g.dim(), t.mdp.n_feedbacks);
        let points = Array2::from_shape_vec((np, d), g.points_flat())
            .map_err(|e| PyValueError::new_err(e.to_string()))?
            .into_pyarray(py);
        let q = Array2::from_shape_vec((np, nj), q)
            .map_err(|e| PyValueError::new_err(e.to_string()))?
            .into_pyarray(py);
        Ok((
            report,
            points,
            t.values.into_pyarray(py),
            t.policy.into_pyarray(py),
            q,
        ))
    }

    /// The robust projected problem on Š_grid (`mfrl solve --radius`): robust value iteration
    /// against the worst law of the model's ball ([robust] under these arguments), with its
    /// a-posteriori check; returns (report, values, policy). No radius anywhere is an error
    /// naming `radius`.
    #[pyo3(signature = (grid = 20, radius = None, order = None, ground = None, lambda_grid = None, starts = None))]
    #[allow(clippy::type_complexity, clippy::too_many_arguments)]
    fn _solve_robust<'py>(
        &self,
        py: Python<'py>,
        grid: usize,
        radius: Option<f64>,
        order: Option<f64>,
        ground: Option<String>,
        lambda_grid: Option<String>,
        starts: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<(
        Py<PyAny>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<usize>>,
    )> {
        let ball = crate::checks::ball_of(&self.model, radius, order, ground, lambda_grid)?
            .ok_or_else(|| {
                PyValueError::new_err(
                    "parameter `radius` is missing: give radius (or declare [robust] radius in \
                     the model file)",
                )
            })?;
        let inits = self.starts_or_default(starts)?;
        let model = self.model.clone();
        let rep = interruptible(py, move || {
            mfrl::exact::robust::robust_report(&*model, grid, ball.ambiguity, ball.ground, &inits)
                .py()
        })?;
        let report = convert::to_py(py, &rep)?;
        Ok((
            report,
            rep.vi.values.clone().into_pyarray(py),
            rep.vi.policy.clone().into_pyarray(py),
        ))
    }

    /// The certified reference (`mfrl reference`): (report, V* as a function).
    #[pyo3(signature = (grid = 20, starts = None, settings = None))]
    fn _reference(
        &self,
        py: Python<'_>,
        grid: usize,
        starts: Option<&Bound<'_, PyAny>>,
        settings: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<(Py<PyAny>, ReferenceFunction)> {
        let s = reference_settings(settings)?;
        let inits = self.starts_or_default(starts)?;
        let r = self.reference_for(py, &s)?;
        let r2 = r.clone();
        let rep = interruptible(py, move || {
            mfrl::exact::reference::reference_report_of(r2.get(), &inits, grid).py()
        })?;
        Ok((
            convert::to_py(py, &rep)?,
            ReferenceFunction {
                r,
                d: self.model.n_states(),
            },
        ))
    }

    /// The harness's policy gap of a Python policy (`mfrl::eval::policy_gap`): the report as
    /// JSON with each start's verdict added.
    #[pyo3(signature = (policy, init = None, eval_noise = None, eval_seed = 0, gap_sample = 20, mc_paths = 128, exact_leaves = 64, reference = None, stream = 0))]
    #[allow(clippy::too_many_arguments)]
    fn _evaluate(
        &self,
        py: Python<'_>,
        policy: Py<PyAny>,
        init: Option<&Bound<'_, PyAny>>,
        eval_noise: Option<&Bound<'_, PyAny>>,
        eval_seed: u64,
        gap_sample: usize,
        mc_paths: usize,
        exact_leaves: usize,
        reference: Option<&Bound<'_, PyAny>>,
        stream: u64,
    ) -> PyResult<Py<PyAny>> {
        if !policy.bind(py).is_callable() {
            return Err(PyTypeError::new_err(
                "`policy`: expected a callable mu -> feedback",
            ));
        }
        let rs = reference_settings(reference)?;
        let settings = EvalSettings {
            reference: rs.clone(),
            gap_sample,
            mc_paths,
            exact_leaves,
            seed: eval_seed,
            ..EvalSettings::default()
        };
        settings.check().py()?;
        let starts = self.starts_or_default(init)?;
        let d = self.model.n_states();
        for (i, mu) in starts.iter().enumerate() {
            mfrl::error::check_distribution(&format!("init[{i}]"), mu, d).py()?;
        }
        // under another noise law: the model with those probabilities, and its own reference
        let (model, r) = match eval_noise {
            Some(p) if !p.is_none() => {
                let probs = convert::vector(p, "eval_noise")?;
                let other = Arc::new(self.model.with_noise_probs(&probs).py()?);
                let o2 = other.clone();
                let r = interruptible(py, move || OwnedReference::build(&o2, &rs).py())?;
                (other, Arc::new(r))
            }
            _ => (self.model.clone(), self.reference_for(py, &rs)?),
        };
        let errors = PyErrors::default();
        let pol = PyPolicy {
            f: policy,
            model: Some(model.clone()),
            errors: errors.clone(),
        };
        let gap = interruptible(py, move || {
            let r = mfrl::eval::policy_gap(r.get(), &pol, &starts, &settings, stream).py();
            pol.errors.resolve(r)
        });
        let gap = errors.resolve(gap)?;
        let verdicts: Vec<Option<mfrl::eval::GapVerdict>> = gap
            .points
            .iter()
            .map(|l: &GapLine| mfrl::eval::gap_verdict(l.gap, gap.reference_bound, l.std_error))
            .collect();
        let v = convert::to_py(py, &gap)?;
        let dict = v.bind(py).cast::<PyDict>()?.clone();
        dict.set_item("point_verdicts", convert::to_py(py, &verdicts)?)?;
        Ok(v)
    }

    /// A seeded simulator of the model (`Sampled`: one sampled transition per call), or with
    /// `agents` = N the N-agent system (`PopulationSimulator`).
    #[pyo3(signature = (seed = 0, agents = None))]
    fn simulator(&self, seed: u64, agents: Option<u64>) -> PyResult<crate::sim::Simulator> {
        crate::sim::Simulator::new(self.model.clone(), seed, agents)
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let py = slf.py();
        let f = py.get_type::<Model>().getattr("_from_recipe")?;
        let args = PyTuple::new(py, [slf.get().recipe.to_string()])?;
        PyTuple::new(py, [f, args.into_any()])
    }

    fn __repr__(&self) -> String {
        format!(
            "Model({:?}: |S| = {}, |Ã| = {}, γ = {}, {} noise outcome(s))",
            self.model.name(),
            self.model.n_states(),
            self.model.n_feedbacks(),
            self.model.gamma(),
            self.model.noise_probs().len()
        )
    }
}

/// The grid Š_n: the points k/n of the simplex (eq. (10)), its covering radius ε_S.
#[pyclass(module = "mfrl._native", frozen)]
pub struct Grid {
    pub grid: SimplexGrid,
}

#[pymethods]
impl Grid {
    /// The resolution n.
    #[getter]
    fn n(&self) -> usize {
        self.grid.n()
    }
    /// The number of states.
    #[getter]
    fn dim(&self) -> usize {
        self.grid.dim()
    }
    /// |Š_n|.
    #[getter]
    fn size(&self) -> usize {
        self.grid.size()
    }
    /// The covering radius ε_S (assumption (A3)).
    #[getter]
    fn eps_s(&self) -> f64 {
        self.grid.eps_s()
    }
    /// The points, one row per rank (the order of every table: Q[i, j] is at point i).
    #[getter]
    fn points<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        Ok(
            Array2::from_shape_vec((self.grid.size(), self.grid.dim()), self.grid.points_flat())
                .map_err(|e| PyValueError::new_err(e.to_string()))?
                .into_pyarray(py),
        )
    }
    /// The rank of Proj_Š(μ), the nearest grid point.
    fn project(&self, mu: &Bound<'_, PyAny>) -> PyResult<usize> {
        let mu = convert::vector(mu, "mu")?;
        mfrl::error::check_distribution("mu", &mu, self.grid.dim()).py()?;
        Ok(self.grid.project_rank(&mu))
    }
    fn __len__(&self) -> usize {
        self.grid.size()
    }
    fn __repr__(&self) -> String {
        format!(
            "Grid(n = {}, {} states, {} points, ε_S = {:.6})",
            self.grid.n(),
            self.grid.dim(),
            self.grid.size(),
            self.grid.eps_s()
        )
    }
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let py = slf.py();
        let f = py.get_type::<Grid>().getattr("_new")?;
        let g = &slf.get().grid;
        let args = PyTuple::new(py, [g.n(), g.dim()])?;
        PyTuple::new(py, [f, args.into_any()])
    }
    /// Š_n on `dim` states.
    #[staticmethod]
    fn _new(n: usize, dim: usize) -> PyResult<Grid> {
        Ok(Grid {
            grid: SimplexGrid::new(n, dim).py()?,
        })
    }
}

/// The certified reference V*(μ) as a function: V^π(μ) of the certified candidate, with
/// V^π(μ) ≤ V*(μ) ≤ V^π(μ) + bound.
#[pyclass(module = "mfrl._native", frozen)]
pub struct ReferenceFunction {
    r: Arc<OwnedReference>,
    d: usize,
}

#[pymethods]
impl ReferenceFunction {
    /// V*(μ) (the reference value).
    fn __call__(&self, py: Python<'_>, mu: &Bound<'_, PyAny>) -> PyResult<f64> {
        Ok(self.value(py, mu)?.0)
    }
    /// (V*(μ), its Monte-Carlo standard error).
    fn value(&self, py: Python<'_>, mu: &Bound<'_, PyAny>) -> PyResult<(f64, f64)> {
        let mu = convert::vector(mu, "mu")?;
        mfrl::error::check_distribution("mu", &mu, self.d).py()?;
        let r = self.r.clone();
        Ok(py.detach(move || r.get().value(&mu)))
    }
    /// Q(μ, ã) = f̃(μ, ã) + γ E V*(Φ^{ã,e}(μ)), within γ·bound of the true Q.
    fn q(&self, py: Python<'_>, mu: &Bound<'_, PyAny>, feedback: usize) -> PyResult<f64> {
        let mu = convert::vector(mu, "mu")?;
        mfrl::error::check_distribution("mu", &mu, self.d).py()?;
        let nj = self.r.get().model().n_feedbacks();
        if feedback >= nj {
            return Err(PyValueError::new_err(format!(
                "parameter `feedback` = {feedback} is out of range: allowed 0..{nj}"
            )));
        }
        let r = self.r.clone();
        Ok(py.detach(move || r.get().q(&mu, feedback)))
    }
    /// The reference's feedback at μ, per state.
    fn action(&self, mu: &Bound<'_, PyAny>) -> PyResult<Vec<usize>> {
        let mu = convert::vector(mu, "mu")?;
        mfrl::error::check_distribution("mu", &mu, self.d).py()?;
        Ok(self.r.get().action(&mu))
    }
    /// The certified bound on V* − V^π over the simplex.
    #[getter]
    fn bound(&self) -> f64 {
        self.r.get().certificate.bound
    }
    fn __repr__(&self) -> String {
        format!(
            "ReferenceFunction(V* on {} states, bound {:.3e})",
            self.d,
            self.r.get().certificate.bound
        )
    }
}
