//! Conversions across the boundary: the crate's errors into Python exceptions, reports into
//! Python objects (through the CLI's JSON), Python values into JSON settings and TOML, and
//! distributions and feedbacks from numpy arrays or sequences.

use numpy::{PyArrayDescrMethods, PyReadonlyArray1, PyUntypedArrayMethods};
use pyo3::exceptions::{PyFileNotFoundError, PyOSError, PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use serde_json::Value;

use mfrl::model::any::FiniteModel;
use mfrl::model::{Feedback, MeanFieldModel};

/// The Python exception of a crate error: bad input is a `ValueError` whose message names the
/// parameter and its allowed range (the CLI's exit code 2); a file that cannot be read an
/// `OSError` (`FileNotFoundError` when it is missing); a diverged run, or a solver that stopped
/// short of its tolerance, a `RuntimeError`.
pub fn err(e: mfrl::Error) -> PyErr {
    let msg = e.to_string();
    match &e {
        mfrl::Error::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound => {
            PyFileNotFoundError::new_err(msg)
        }
        mfrl::Error::Io { .. } => PyOSError::new_err(msg),
        mfrl::Error::Diverged { .. } | mfrl::Error::NotSolved { .. } => {
            PyRuntimeError::new_err(msg)
        }
        _ => PyValueError::new_err(msg),
    }
}

/// `Result<T, mfrl::Error>` into `PyResult<T>`.
pub trait OrPy<T> {
    /// Maps the error with [`err`].
    fn py(self) -> PyResult<T>;
}

impl<T> OrPy<T> for mfrl::Result<T> {
    fn py(self) -> PyResult<T> {
        self.map_err(err)
    }
}

/// A report as the Python object of its JSON (the CLI's `--json` output, parsed by `json.loads`):
/// dicts, lists, floats (non-finite numbers are `None`, as in the CLI's JSON), ints, strings.
pub fn to_py<T: serde::Serialize>(py: Python<'_>, value: &T) -> PyResult<Py<PyAny>> {
    let text = serde_json::to_string(value)
        .map_err(|e| PyRuntimeError::new_err(format!("a report does not serialise: {e}")))?;
    Ok(py.import("json")?.call_method1("loads", (text,))?.unbind())
}

/// A Python value as JSON (settings of a learner, a model file's dict, a config): None, bools,
/// ints, floats, strings, lists and tuples, dicts with string keys, numpy scalars and arrays.
/// `what` names the parameter in a `TypeError`.
pub fn to_json(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Value> {
    if obj.is_none() {
        return Ok(Value::Null);
    }
    if let Ok(b) = obj.cast::<PyBool>() {
        return Ok(Value::Bool(b.is_true()));
    }
    if let Ok(i) = obj.cast::<PyInt>() {
        if let Ok(v) = i.extract::<i64>() {
            return Ok(Value::from(v));
        }
        return Ok(Value::from(i.extract::<u64>()?));
    }
    if let Ok(f) = obj.cast::<PyFloat>() {
        let x = f.value();
        return serde_json::Number::from_f64(x)
            .map(Value::Number)
            .ok_or_else(|| PyValueError::new_err(format!("`{what}`: {x} is not a finite number")));
    }
    if let Ok(s) = obj.cast::<PyString>() {
        return Ok(Value::String(s.extract::<String>()?));
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        let mut m = serde_json::Map::new();
        for (k, v) in d.iter() {
            let key: String = k.extract().map_err(|_| {
                PyTypeError::new_err(format!("`{what}`: dict keys must be strings, found {k}"))
            })?;
            let val = to_json(&v, &format!("{what}.{key}"))?;
            m.insert(key, val);
        }
        return Ok(Value::Object(m));
    }
    if obj.cast::<PyList>().is_ok() || obj.cast::<PyTuple>().is_ok() {
        let mut out = Vec::new();
        for (i, v) in obj.try_iter()?.enumerate() {
            out.push(to_json(&v?, &format!("{what}[{i}]"))?);
        }
        return Ok(Value::Array(out));
    }
    // numpy scalars and arrays (and anything else with `tolist`, or `__index__`, or `__float__`)
    if obj.hasattr("tolist")? {
        let l = obj.call_method0("tolist")?;
        if !l.is(obj) {
            return to_json(&l, what);
        }
    }
    if let Ok(v) = obj.extract::<i64>() {
        return Ok(Value::from(v));
    }
    if let Ok(x) = obj.extract::<f64>() {
        return serde_json::Number::from_f64(x)
            .map(Value::Number)
            .ok_or_else(|| PyValueError::new_err(format!("`{what}`: {x} is not a finite number")));
    }
    Err(PyTypeError::new_err(format!(
        "`{what}`: expected None, a bool, a number, a string, a list or a dict, found {}",
        obj.get_type().name()?
    )))
}

/// JSON as TOML (a model file's dict, a config's sections); `what` names the key of a `null`,
/// which TOML cannot hold.
pub fn json_to_toml(v: &Value, what: &str) -> PyResult<toml::Value> {
    Ok(match v {
        Value::Null => {
            return Err(PyValueError::new_err(format!(
                "`{what}` is None: a model file or config has no null (leave the key out)"
            )))
        }
        Value::Bool(b) => toml::Value::Boolean(*b),
        Value::Number(n) => match n.as_i64() {
            Some(i) => toml::Value::Integer(i),
            None => toml::Value::Float(n.as_f64().unwrap_or(f64::NAN)),
        },
        Value::String(s) => toml::Value::String(s.clone()),
        Value::Array(a) => toml::Value::Array(
            a.iter()
                .enumerate()
                .map(|(i, x)| json_to_toml(x, &format!("{what}[{i}]")))
                .collect::<PyResult<_>>()?,
        ),
        Value::Object(m) => {
            let mut t = toml::Table::new();
            for (k, x) in m {
                let key = if what.is_empty() {
                    k.clone()
                } else {
                    format!("{what}.{k}")
                };
                t.insert(k.clone(), json_to_toml(x, &key)?);
            }
            toml::Value::Table(t)
        }
    })
}

/// A distribution μ from a 1-D numpy array or a sequence of numbers (copied: a few numbers).
/// Its membership of the simplex is checked by the library where it is used.
pub fn vector(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<f64>> {
    if let Ok(a) = obj.extract::<PyReadonlyArray1<'_, f64>>() {
        return Ok(a.as_array().iter().copied().collect());
    }
    obj.extract::<Vec<f64>>().map_err(|_| {
        PyTypeError::new_err(format!(
            "`{what}`: expected a 1-D array or a sequence of numbers, found {}",
            obj.get_type()
                .name()
                .map(|n| n.to_string())
                .unwrap_or_default()
        ))
    })
}

/// A list of distributions: a 2-D array (one per row), a list of sequences, or one sequence.
pub fn vectors(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<Vec<f64>>> {
    if let Ok(a) = obj.extract::<numpy::PyReadonlyArray2<'_, f64>>() {
        return Ok(a
            .as_array()
            .rows()
            .into_iter()
            .map(|r| r.to_vec())
            .collect());
    }
    if let Ok(v) = obj.extract::<Vec<Vec<f64>>>() {
        return Ok(v);
    }
    Ok(vec![vector(obj, what)?])
}

/// The number of options of each state (|A| for the built-in and random models; the counts of a
/// model file's `[actions]`).
pub fn options(model: &FiniteModel) -> Vec<usize> {
    match model {
        FiniteModel::Declared(m) => m.options().to_vec(),
        _ => vec![model.n_actions(); model.n_states()],
    }
}

/// The feedback index of per-state options `a` (first state most significant, the mixed radix
/// of the states' option counts: the inverse of `MeanFieldModel::actions_of`).
pub fn encode(model: &FiniteModel, a: &[i64], what: &str) -> PyResult<usize> {
    let opts = options(model);
    if a.len() != opts.len() {
        return Err(PyValueError::new_err(format!(
            "`{what}` has {} per-state options: expected {} (one option index per state)",
            a.len(),
            opts.len()
        )));
    }
    let mut j = 0usize;
    for (x, (&k, &n)) in a.iter().zip(&opts).enumerate() {
        if k < 0 || k as usize >= n {
            return Err(PyValueError::new_err(format!(
                "`{what}[{x}]` = {k} is out of range: allowed 0..{n} (the options of state {x})"
            )));
        }
        j = j * n + k as usize;
    }
    Ok(j)
}

/// A feedback from Python: an int (the feedback index j ∈ 0..|Ã|), a sequence or integer array of
/// per-state option indices, or a float array of per-state intensities in [0, 1] (relaxed
/// models). `what` names it in errors.
pub fn feedback(model: &FiniteModel, obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Feedback> {
    if let Ok(i) = obj.cast::<PyInt>() {
        return index(model, i.extract::<i64>()?, what);
    }
    if let Ok(a) = obj.cast::<numpy::PyUntypedArray>() {
        let kind = a.dtype().kind();
        if a.ndim() == 0 {
            return match kind {
                b'i' | b'u' => index(model, obj.extract::<i64>()?, what),
                _ => Err(PyTypeError::new_err(format!(
                    "`{what}`: a scalar feedback must be an integer index, found dtype {}",
                    a.dtype()
                ))),
            };
        }
        return match kind {
            b'i' | b'u' | b'b' => {
                let v: Vec<i64> = obj.call_method0("tolist")?.extract()?;
                Ok(Feedback::Index(encode(model, &v, what)?))
            }
            b'f' => Ok(Feedback::Vector(vector(
                &obj.call_method1("astype", ("float64",))?,
                what,
            )?)),
            _ => Err(PyTypeError::new_err(format!(
                "`{what}`: an array feedback must have an integer or float dtype, found {}",
                a.dtype()
            ))),
        };
    }
    if obj.hasattr("__index__")? && !obj.is_instance_of::<PyFloat>() {
        return index(model, obj.extract::<i64>()?, what);
    }
    if let Ok(v) = obj.extract::<Vec<i64>>() {
        if obj
            .try_iter()?
            .all(|x| x.map(|x| !x.is_instance_of::<PyFloat>()).unwrap_or(false))
        {
            return Ok(Feedback::Index(encode(model, &v, what)?));
        }
    }
    if let Ok(v) = obj.extract::<Vec<f64>>() {
        return Ok(Feedback::Vector(v));
    }
    Err(PyTypeError::new_err(format!(
        "`{what}`: expected a feedback index (int), per-state option indices (ints) or per-state intensities (floats), found {}",
        obj.get_type().name()?
    )))
}

fn index(model: &FiniteModel, j: i64, what: &str) -> PyResult<Feedback> {
    let n = model.n_feedbacks();
    if j < 0 || j as u64 >= n as u64 {
        return Err(PyValueError::new_err(format!(
            "`{what}` = {j} is out of range: allowed 0..{n} (feedback indices, |Ã| = {n})"
        )));
    }
    Ok(Feedback::Index(j as usize))
}
