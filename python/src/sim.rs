//! `Simulator`: one sampled transition of the mean-field MDP per call (`mfrl::model::Simulator`:
//! the common noise drawn from the simulator's seeded Pcg64, the next distribution Φ^{ã,e}(μ)
//! and the reward f̃(μ, ã)), stateful (`reset`, `step`) or batched (`step_many`). Either over a
//! model (`Model.simulator`: the mean field, or N agents) or over the simulator the harness hands
//! a Python learner (valid during its `learn` call only, with its budget of calls).

use std::sync::{Arc, Mutex};

use numpy::ndarray::Array2;
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyInt;
use rand::SeedableRng;
use rand_pcg::Pcg64;

use mfrl::model::any::FiniteModel;
use mfrl::model::{MeanFieldModel, Sampled, Simulator as SimTrait};
use mfrl::population::PopulationSimulator;

use crate::convert::{self, OrPy};

/// A pointer to the simulator of a running `learn` call; `None` once the call has returned.
#[derive(Clone, Default)]
pub struct Lease(Arc<Mutex<Option<SimPtr>>>);

/// The borrowed simulator (see [`Lease`]).
#[derive(Clone, Copy)]
pub struct SimPtr(*const (dyn SimTrait + 'static));
// SAFETY: the pointee is `Sync` (every `Simulator` is) and is only dereferenced while the lease
// holds it, i.e. while the `learn` call that lent it is running (see `Lease::lend`).
unsafe impl Send for SimPtr {}
unsafe impl Sync for SimPtr {}

impl Lease {
    /// Lends `sim` for the duration of `f`: the simulator objects made from this lease refuse
    /// every call once `f` has returned.
    pub fn lend<R>(&self, sim: &dyn SimTrait, f: impl FnOnce() -> R) -> R {
        // SAFETY: the lifetime is erased only for storage; the pointer is cleared below, before
        // `sim`'s borrow ends, and every use happens under the mutex while it is set.
        let p: *const (dyn SimTrait + '_) = sim;
        let p: *const (dyn SimTrait + 'static) = unsafe { std::mem::transmute(p) };
        *self.0.lock().unwrap_or_else(|e| e.into_inner()) = Some(SimPtr(p));
        struct Clear<'a>(&'a Lease);
        impl Drop for Clear<'_> {
            fn drop(&mut self) {
                *self.0 .0.lock().unwrap_or_else(|e| e.into_inner()) = None;
            }
        }
        let _clear = Clear(self);
        f()
    }

    fn with<R>(&self, f: impl FnOnce(&dyn SimTrait) -> R) -> PyResult<R> {
        let g = self.0.lock().unwrap_or_else(|e| e.into_inner());
        match *g {
            // SAFETY: set only while the lending call runs (see `lend`)
            Some(SimPtr(p)) => Ok(f(unsafe { &*p })),
            None => Err(PyRuntimeError::new_err(
                "this simulator was lent to a learn() call that has returned: it can no longer be used",
            )),
        }
    }
}

enum Backend {
    /// The mean field of a model (`Sampled`).
    Model(Arc<FiniteModel>),
    /// N agents of a model.
    Agents {
        // declared first: dropped before the model it borrows
        sim: Box<PopulationSimulator<'static, FiniteModel>>,
        model: Arc<FiniteModel>,
        agents: u64,
    },
    /// The harness's simulator during a Python learner's `learn` call.
    Lent(Lease),
}

/// One sampled transition per call (see the module docs).
#[pyclass(module = "mfrl._native")]
pub struct Simulator {
    backend: Backend,
    rng: Pcg64,
    seed: u64,
    mu: Vec<f64>,
    out: Vec<f64>,
    d: usize,
    nj: usize,
    gamma: f64,
    calls: u64,
    budget: Option<u64>,
}

impl Simulator {
    /// A simulator over `model` (N = `agents` agents when given) seeded with `seed`, at the
    /// model's first standard start.
    pub fn new(model: Arc<FiniteModel>, seed: u64, agents: Option<u64>) -> PyResult<Self> {
        let (d, nj, gamma) = (model.n_states(), model.n_feedbacks(), model.gamma());
        let mu = model.standard_starts()[0].clone();
        let backend = match agents {
            None => Backend::Model(model),
            Some(n) => {
                // SAFETY: the model lives behind the Arc kept in the same variant, declared after
                // the simulator, so it outlives every use of the borrow.
                let m: &'static FiniteModel = unsafe { &*Arc::as_ptr(&model) };
                Backend::Agents {
                    sim: Box::new(PopulationSimulator::new(m, n).py()?),
                    model,
                    agents: n,
                }
            }
        };
        Ok(Simulator {
            backend,
            rng: Pcg64::seed_from_u64(seed),
            seed,
            mu,
            out: vec![0.0; d],
            d,
            nj,
            gamma,
            calls: 0,
            budget: None,
        })
    }

    /// The simulator a Python learner sees: the harness's `sim`, lent through `lease`, with at
    /// most `budget` calls and its noise from `seed`.
    pub fn lent(lease: Lease, sim: &dyn SimTrait, budget: u64, seed: u64) -> Self {
        let d = sim.n_states();
        let mut mu = vec![0.0; d];
        mu[0] = 1.0;
        Simulator {
            backend: Backend::Lent(lease),
            rng: Pcg64::seed_from_u64(seed),
            seed,
            mu,
            out: vec![0.0; d],
            d,
            nj: sim.n_feedbacks(),
            gamma: sim.gamma(),
            calls: 0,
            budget: Some(budget),
        }
    }

    /// Simulator calls spent.
    pub fn spent(&self) -> u64 {
        self.calls
    }

    fn charge(&mut self, k: u64) -> PyResult<()> {
        if let Some(b) = self.budget {
            if self.calls + k > b {
                return Err(PyValueError::new_err(format!(
                    "budget exhausted: {} simulator calls asked for, the budget is {b} (spent {})",
                    self.calls + k,
                    self.calls
                )));
            }
        }
        self.calls += k;
        Ok(())
    }

    /// One call of the backend's `sample_step` at `mu` (checked by the caller) into `out`:
    /// a feedback index through the simulator, intensities through the model's relaxed view
    /// (`mfrl::model::Relaxed`: clipped to [0, 1], the noise drawn the same way).
    #[inline]
    fn sample(
        backend: &Backend,
        mu: &[f64],
        fb: &Fb,
        rng: &mut Pcg64,
        out: &mut [f64],
    ) -> PyResult<f64> {
        Ok(match (backend, fb) {
            (Backend::Model(m), Fb::Index(j)) => Sampled::new(&**m).sample_step(mu, *j, rng, out),
            (Backend::Agents { sim, .. }, Fb::Index(j)) => sim.sample_step(mu, *j, rng, out),
            (Backend::Lent(l), Fb::Index(j)) => l.with(|s| s.sample_step(mu, *j, rng, out))?,
            (Backend::Model(m), Fb::Intensities(a)) => {
                use mfrl::model::ContinuousSimulator;
                let rel = mfrl::model::Relaxed::new(&**m).py()?;
                if a.len() != mu.len() {
                    return Err(PyValueError::new_err(format!(
                        "`feedback` has {} intensities: expected one per state ({})",
                        a.len(),
                        mu.len()
                    )));
                }
                rel.sample_step(mu, a, rng, out)
            }
            (_, Fb::Intensities(_)) => {
                return Err(PyTypeError::new_err(
                    "`feedback`: intensities need the mean field of a relaxed model; this simulator takes feedback indices",
                ))
            }
        })
    }

    #[inline]
    fn parse(&self, fb: &Bound<'_, PyAny>) -> PyResult<Fb> {
        let j: i64 = if let Ok(i) = fb.cast::<PyInt>() {
            i.extract()?
        } else {
            match &self.backend {
                Backend::Model(m) | Backend::Agents { model: m, .. } => {
                    match convert::feedback(m, fb, "feedback")? {
                        mfrl::model::Feedback::Index(j) => j as i64,
                        mfrl::model::Feedback::Vector(a) => return Ok(Fb::Intensities(a)),
                    }
                }
                Backend::Lent(_) => fb.extract::<i64>().map_err(|_| {
                    PyTypeError::new_err("`feedback`: expected a feedback index (an int)")
                })?,
            }
        };
        if j < 0 || j as u64 >= self.nj as u64 {
            return Err(PyValueError::new_err(format!(
                "`feedback` = {j} is out of range: allowed 0..{} (feedback indices)",
                self.nj
            )));
        }
        Ok(Fb::Index(j as usize))
    }
}

/// A parsed feedback.
enum Fb {
    Index(usize),
    Intensities(Vec<f64>),
}

fn check_mu(mu: &[f64], d: usize, what: &str) -> PyResult<()> {
    mfrl::error::check_distribution(what, mu, d).py()
}

#[pymethods]
impl Simulator {
    /// |S|.
    #[getter]
    fn n_states(&self) -> usize {
        self.d
    }
    /// |Ã|.
    #[getter]
    fn n_feedbacks(&self) -> usize {
        self.nj
    }
    /// γ per step.
    #[getter]
    fn gamma(&self) -> f64 {
        self.gamma
    }
    /// The seed the simulator's noise stream started from.
    #[getter]
    fn seed(&self) -> u64 {
        self.seed
    }
    /// N, when the simulator is the N-agent system.
    #[getter]
    fn agents(&self) -> Option<u64> {
        match &self.backend {
            Backend::Agents { agents, .. } => Some(*agents),
            _ => None,
        }
    }
    /// Simulator calls spent so far (each distribution of `step_many` is one call).
    #[getter]
    fn calls(&self) -> u64 {
        self.calls
    }
    /// The budget of calls (a learner's simulator), or None.
    #[getter]
    fn budget(&self) -> Option<u64> {
        self.budget
    }
    /// The current distribution μ (a copy).
    #[getter]
    fn mu<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.mu)
    }

    /// Sets the current distribution to `mu0` (checked: a point of the simplex) and returns it.
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        mu0: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let mu = convert::vector(mu0, "mu0")?;
        check_mu(&mu, self.d, "mu0")?;
        self.mu = mu;
        Ok(PyArray1::from_slice(py, &self.mu))
    }

    /// Plays `feedback` (an index, per-state options, or for a relaxed model per-state
    /// intensities in [0, 1] as floats) at the current μ: draws the common noise,
    /// moves to μ' = Φ^{ã,e}(μ) and returns (μ', f̃(μ, ã)).
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        feedback: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, f64)> {
        let fb = self.parse(feedback)?;
        self.charge(1)?;
        let r = Self::sample(&self.backend, &self.mu, &fb, &mut self.rng, &mut self.out)?;
        std::mem::swap(&mut self.mu, &mut self.out);
        Ok((PyArray1::from_slice(py, &self.mu), r))
    }

    /// One transition from a given `mu` (checked), without changing the current μ: (μ', f̃).
    fn sample_step<'py>(
        &mut self,
        py: Python<'py>,
        mu: &Bound<'py, PyAny>,
        feedback: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, f64)> {
        let mu = convert::vector(mu, "mu")?;
        check_mu(&mu, self.d, "mu")?;
        let fb = self.parse(feedback)?;
        self.charge(1)?;
        let r = Self::sample(&self.backend, &mu, &fb, &mut self.rng, &mut self.out)?;
        Ok((PyArray1::from_slice(py, &self.out), r))
    }

    #[allow(clippy::type_complexity)]
    /// K transitions at once: `mus` (K × |S|, each row a distribution, checked) under
    /// `feedbacks` (K indices), the noise drawn in row order from the simulator's stream; returns
    /// (next distributions K × |S|, rewards K). The current μ is not changed.
    fn step_many<'py>(
        &mut self,
        py: Python<'py>,
        mus: &Bound<'py, PyAny>,
        feedbacks: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<f64>>)> {
        let np = py.import("numpy")?;
        let mus = match mus.extract::<PyReadonlyArray2<'py, f64>>() {
            Ok(a) => a,
            Err(_) => np
                .call_method1("ascontiguousarray", (mus, "float64"))?
                .extract::<PyReadonlyArray2<'py, f64>>()
                .map_err(|_| PyTypeError::new_err("`mus`: expected a 2-D array K × |S|"))?,
        };
        let fbs = match feedbacks.extract::<PyReadonlyArray1<'py, i64>>() {
            Ok(a) => a,
            Err(_) => np
                .call_method1("asarray", (feedbacks, "int64"))?
                .extract::<PyReadonlyArray1<'py, i64>>()
                .map_err(|_| PyTypeError::new_err("`feedbacks`: expected a 1-D integer array"))?,
        };
        let shape = mus.shape();
        let (k, d) = (shape[0], shape[1]);
        if d != self.d {
            return Err(PyValueError::new_err(format!(
                "`mus` has {d} columns: expected |S| = {}",
                self.d
            )));
        }
        if fbs.len() != k {
            return Err(PyValueError::new_err(format!(
                "`feedbacks` has {} entries: expected one per row of `mus` ({k})",
                fbs.len()
            )));
        }
        let mv = mus.as_array();
        let fv = fbs.as_array();
        for (i, &j) in fv.iter().enumerate() {
            if j < 0 || j as u64 >= self.nj as u64 {
                return Err(PyValueError::new_err(format!(
                    "`feedbacks[{i}]` = {j} is out of range: allowed 0..{}",
                    self.nj
                )));
            }
        }
        for (i, row) in mv.rows().into_iter().enumerate() {
            let s: f64 = row.iter().sum();
            if !(row.iter().all(|x| *x >= 0.0 && x.is_finite()) && (s - 1.0).abs() <= 1e-9) {
                let r: Vec<f64> = row.to_vec();
                check_mu(&r, d, &format!("mus[{i}]"))?;
            }
        }
        self.charge(k as u64)?;
        let mut next = vec![0.0; k * d];
        let mut rewards = vec![0.0; k];
        let flat: Option<&[f64]> = mv.as_slice();
        let owned;
        let flat = match flat {
            Some(f) => f,
            None => {
                owned = mv.iter().copied().collect::<Vec<f64>>();
                &owned
            }
        };
        for i in 0..k {
            rewards[i] = Self::sample(
                &self.backend,
                &flat[i * d..(i + 1) * d],
                &Fb::Index(fv[i] as usize),
                &mut self.rng,
                &mut next[i * d..(i + 1) * d],
            )?;
        }
        let next = Array2::from_shape_vec((k, d), next)
            .map_err(|e| PyValueError::new_err(e.to_string()))?
            .into_pyarray(py);
        Ok((next, rewards.into_pyarray(py)))
    }

    fn __repr__(&self) -> String {
        let what = match &self.backend {
            Backend::Model(m) => format!("the mean field of {}", m.name()),
            Backend::Agents { model, agents, .. } => format!("{agents} agents of {}", model.name()),
            Backend::Lent(_) => "a learner's simulator".to_string(),
        };
        format!(
            "Simulator({what}: |S| = {}, |Ã| = {}, γ = {}, seed {}, {} calls{})",
            self.d,
            self.nj,
            self.gamma,
            self.seed,
            self.calls,
            self.budget.map(|b| format!(" of {b}")).unwrap_or_default()
        )
    }
}
