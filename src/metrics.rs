//! Metrics that judge solvers from outside: Bellman residuals and distances.
//!
//! **Independence.** Nothing here reads a solver's tables: the projected Bellman residual rebuilds
//! Φ̌ = Proj ∘ Φ from the model itself (the model's step, then the grid's projection), so a bug in
//! building [`crate::exact::ProjectedMdp`] shows up as a residual. The arithmetic of one backup is
//! the crate's one [`crate::bellman::backup`], applied here to these freshly computed transitions.
//! Every reduction is NaN-propagating ([`crate::bellman::nan_max`]): a NaN value gives a NaN
//! residual, never 0.

use rayon::prelude::*;

use crate::bellman::{model_greedy, nan_max};
use crate::model::MeanFieldModel;
use crate::simplex::SimplexGrid;

/// ‖T̂V − V‖∞ for the projected problem on `grid`, T̂ the Bellman operator of eq. (10), computed from
/// the model (not from any table).
pub fn projected_bellman_residual<M: MeanFieldModel + ?Sized>(
    model: &M,
    grid: &SimplexGrid,
    v: &[f64],
) -> f64 {
    let per_point: Vec<f64> = (0..grid.size())
        .into_par_iter()
        .map(|i| {
            let mu = grid.point(i);
            let (_, tv) = model_greedy(model, &mu, |nu| v[grid.project_rank(nu)]);
            (tv - v[i]).abs()
        })
        .collect();
    sup_of(per_point)
}

/// |T V(μ) − V(μ)| for the *true* (unprojected) Bellman operator of eq. (8) at one μ, V any function
/// of μ.
pub fn true_bellman_residual_at<M, V>(model: &M, v: &V, mu: &[f64]) -> f64
where
    M: MeanFieldModel + ?Sized,
    V: Fn(&[f64]) -> f64,
{
    let (_, tv) = model_greedy(model, mu, v);
    (tv - v(mu)).abs()
}

/// The sup over `points` of |T V(μ) − V(μ)| for the true Bellman operator of eq. (8), with `v`
/// any function of μ. Returns the sup and the index of the point attaining it (NaN and the first
/// NaN point if any residual is NaN).
pub fn true_bellman_residual<M, V>(model: &M, v: V, points: &[Vec<f64>]) -> (f64, usize)
where
    M: MeanFieldModel + ?Sized,
    V: Fn(&[f64]) -> f64 + Sync,
{
    let res: Vec<f64> = points
        .par_iter()
        .map(|mu| true_bellman_residual_at(model, &v, mu))
        .collect();
    let mut best = (0.0, 0);
    for (i, &r) in res.iter().enumerate() {
        if r.is_nan() {
            return (f64::NAN, i);
        }
        if r > best.0 {
            best = (r, i);
        }
    }
    best
}

/// The sup-norm distance between two vectors of the same length (NaN if either holds a NaN).
pub fn sup_distance(a: &[f64], b: &[f64]) -> f64 {
    sup_of(a.iter().zip(b).map(|(x, y)| (x - y).abs()))
}

/// The sup of non-negative numbers: 0 for none, NaN if any is NaN.
pub fn sup_of(values: impl IntoIterator<Item = f64>) -> f64 {
    let m = nan_max(values);
    if m.is_nan() {
        m
    } else {
        m.max(0.0)
    }
}
