//! Theorem 2 and Corollary 3 on a Q-table made in Python (`mfrl::theory::checks`), with the same
//! settings as `mfrl check`, and the harness's one verdict rule on a gap.

use std::sync::Arc;

use numpy::{PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;

use mfrl::learn::mfq::{TablePolicy, Variant};
use mfrl::learn::{Learned, QTable, TrainingReport, TrainingStatus};
use mfrl::model::any::FiniteModel;
use mfrl::model::MeanFieldModel;
use mfrl::simplex::SimplexGrid;
use mfrl::theory::checks::{corollary3, theorem2, CheckSettings, Context};

use crate::convert::{self, OrPy};
use crate::model::{reference_settings, Model};
use crate::run::interruptible;

/// A `Learned` holding the table `q` (|Š_n| × |Ã|, rows in the order of `Grid.points`), its
/// greedy policy, and `training` (a training report as the CLI prints it, or an empty one).
fn learned_of(
    model: &FiniteModel,
    q: &Bound<'_, PyAny>,
    n: usize,
    training: Option<&Bound<'_, PyAny>>,
) -> PyResult<Learned> {
    let grid = SimplexGrid::new(n, model.n_states()).py()?;
    let nj = model.n_feedbacks();
    let np = py_np(q)?;
    let a = np.extract::<PyReadonlyArray2<'_, f64>>().map_err(|_| {
        PyTypeError::new_err("`q_table`: expected a 2-D float array (points × feedbacks)")
    })?;
    let shape = a.shape();
    if shape != [grid.size(), nj] {
        return Err(PyValueError::new_err(format!(
            "`q_table` has shape {shape:?}: expected ({}, {nj}) = (|Š_{n}|, |Ã|), rows in the order of model.grid({n}).points",
            grid.size()
        )));
    }
    let values: Vec<f64> = a.as_array().iter().copied().collect();
    if let Some(k) = values.iter().position(|v| !v.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "`q_table[{}, {}]` = {} is not finite",
            k / nj,
            k % nj,
            values[k]
        )));
    }
    let report: TrainingReport = match training {
        Some(t) if !t.is_none() => serde_json::from_value(convert::to_json(t, "training")?)
            .map_err(|e| {
                PyValueError::new_err(format!("`training`: not a training report: {e}"))
            })?,
        _ => TrainingReport {
            status: TrainingStatus::Completed,
            status_note: None,
            learner: "python".into(),
            calls: 0,
            updates: 0,
            seconds: 0.0,
            curve_label: String::new(),
            curve: vec![],
            details: serde_json::json!({}),
        },
    };
    let table = QTable {
        grid,
        n_feedbacks: nj,
        values,
    };
    Ok(Learned {
        policy: Box::new(TablePolicy {
            table: table.clone(),
            variant: Variant::Projected,
        }),
        q_table: Some(table),
        report,
    })
}

fn py_np<'py>(q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    q.py()
        .import("numpy")?
        .call_method1("ascontiguousarray", (q, "float64"))
}

/// The model's robust ball under the Python arguments `radius`, `order`, `ground`,
/// `lambda_grid` (as the CLI's flags over the model file's `[robust]`, `FiniteModel::ball`); `None`
/// when neither gives a radius.
pub(crate) fn ball_of(
    model: &FiniteModel,
    radius: Option<f64>,
    order: Option<f64>,
    ground: Option<String>,
    lambda_grid: Option<String>,
) -> PyResult<Option<mfrl::exact::robust::Ball>> {
    model
        .ball(&mfrl::exact::robust::BallOverrides {
            radius,
            order,
            ground,
            lambda_grid,
        })
        .py()
}

/// The check's ball: `None` for the nominal problem (no radius, or 0).
fn robust_ambiguity(
    model: &FiniteModel,
    radius: Option<f64>,
    order: Option<f64>,
    ground: Option<String>,
    lambda_grid: Option<String>,
) -> PyResult<Option<mfrl::exact::robust::Ambiguity>> {
    Ok(ball_of(model, radius, order, ground, lambda_grid)?
        .filter(|b| b.is_robust())
        .map(|b| b.ambiguity))
}

fn settings(
    grid: usize,
    seed: u64,
    sample: usize,
    reference: Option<&Bound<'_, PyAny>>,
) -> PyResult<CheckSettings> {
    Ok(CheckSettings {
        n: grid,
        seed,
        sample_random: sample,
        reference: reference_settings(reference)?,
        ..CheckSettings::default()
    })
}

/// Theorem 2 on `q_table` (`mfrl check theorem2`'s report).
#[pyfunction]
#[pyo3(signature = (model, q_table, grid, seed = 0, sample = 200, reference = None, training = None, radius = None, order = None, ground = None, lambda_grid = None))]
#[allow(clippy::too_many_arguments)]
pub fn check_theorem2(
    py: Python<'_>,
    model: &Model,
    q_table: &Bound<'_, PyAny>,
    grid: usize,
    seed: u64,
    sample: usize,
    reference: Option<&Bound<'_, PyAny>>,
    training: Option<&Bound<'_, PyAny>>,
    radius: Option<f64>,
    order: Option<f64>,
    ground: Option<String>,
    lambda_grid: Option<String>,
) -> PyResult<Py<PyAny>> {
    let ball = robust_ambiguity(&model.model, radius, order, ground, lambda_grid)?;
    let learned = learned_of(&model.model, q_table, grid, training)?;
    let s = settings(grid, seed, sample, reference)?;
    let m: Arc<FiniteModel> = model.model.clone();
    let rep = interruptible(py, move || {
        let ctx = Context::build_with(&*m, &s, ball.as_ref()).py()?;
        theorem2(&ctx, &learned).py()
    })?;
    convert::to_py(py, &rep)
}

/// Corollary 3 on `q_table` (`mfrl check corollary3`'s report).
#[pyfunction]
#[pyo3(signature = (model, q_table, grid, taus = vec![0.1, 1.0, 10.0, 100.0, 1000.0], seed = 0, sample = 200, reference = None, training = None, radius = None, order = None, ground = None, lambda_grid = None))]
#[allow(clippy::too_many_arguments)]
pub fn check_corollary3(
    py: Python<'_>,
    model: &Model,
    q_table: &Bound<'_, PyAny>,
    grid: usize,
    taus: Vec<f64>,
    seed: u64,
    sample: usize,
    reference: Option<&Bound<'_, PyAny>>,
    training: Option<&Bound<'_, PyAny>>,
    radius: Option<f64>,
    order: Option<f64>,
    ground: Option<String>,
    lambda_grid: Option<String>,
) -> PyResult<Py<PyAny>> {
    if taus.is_empty() || taus.iter().any(|t| !(t.is_finite() && *t > 0.0)) {
        return Err(PyValueError::new_err(format!(
            "parameter `taus` = {taus:?} is out of range: allowed a non-empty list of positive finite numbers"
        )));
    }
    let ball = robust_ambiguity(&model.model, radius, order, ground, lambda_grid)?;
    let learned = learned_of(&model.model, q_table, grid, training)?;
    let s = settings(grid, seed, sample, reference)?;
    let m: Arc<FiniteModel> = model.model.clone();
    let rep = interruptible(py, move || {
        let ctx = Context::build_with(&*m, &s, ball.as_ref()).py()?;
        corollary3(&ctx, &learned, &taus).py()
    })?;
    convert::to_py(py, &rep)
}

/// The harness's verdict on a gap against the reference's bound and the gap's standard error
/// (`mfrl::eval::gap_verdict`): "positive", "indistinguishable_from_zero", "not_decided",
/// "reference_defect", or None when an input is not finite.
#[pyfunction]
pub fn gap_verdict(py: Python<'_>, gap: f64, bound: f64, std_error: f64) -> PyResult<Py<PyAny>> {
    convert::to_py(py, &mfrl::eval::gap_verdict(gap, bound, std_error))
}
