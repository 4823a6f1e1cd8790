//! Metrics that judge solvers from outside: Bellman residuals, distances, samples of the simplex.
//!
//! Nothing here reads a solver's tables: the projected Bellman residual rebuilds Φ̌ = Proj ∘ Φ from
//! the model itself, so a bug in [`crate::exact::ProjectedMdp`] shows up as a residual.

use rand::Rng;
use rand_pcg::Pcg64;
use rayon::prelude::*;

use crate::model::MeanFieldModel;
use crate::simplex::{SimplexGrid, MAX_STATES};

/// ‖T̂V − V‖∞ for the projected problem on `grid`, T̂ the Bellman operator of eq. (10), computed from
/// the model (not from any table).
pub fn projected_bellman_residual<M: MeanFieldModel>(
    model: &M,
    grid: &SimplexGrid,
    v: &[f64],
) -> f64 {
    let d = model.n_states();
    let probs = model.noise_probs();
    let g = model.gamma();
    (0..grid.size())
        .into_par_iter()
        .map(|i| {
            let mu = grid.point(i);
            let mut out = [0.0; MAX_STATES];
            let mut best = f64::NEG_INFINITY;
            for j in 0..model.n_feedbacks() {
                let mut ev = 0.0;
                for (e, p) in probs.iter().enumerate() {
                    model.step(&mu, j, e, &mut out[..d]);
                    ev += p * v[grid.project_rank(&out[..d])];
                }
                best = best.max(model.reward(&mu, j) + g * ev);
            }
            (best - v[i]).abs()
        })
        .reduce(|| 0.0, f64::max)
}

/// The sup over `points` of |T V(μ) − V(μ)| for the *true* (unprojected) Bellman operator of
/// eq. (8), with `v` any function of μ. Returns the sup and the index of the point attaining it.
pub fn true_bellman_residual<M, V>(model: &M, v: V, points: &[Vec<f64>]) -> (f64, usize)
where
    M: MeanFieldModel,
    V: Fn(&[f64]) -> f64 + Sync,
{
    let d = model.n_states();
    let probs = model.noise_probs();
    let g = model.gamma();
    points
        .par_iter()
        .enumerate()
        .map(|(idx, mu)| {
            let mut out = [0.0; MAX_STATES];
            let mut best = f64::NEG_INFINITY;
            for j in 0..model.n_feedbacks() {
                let mut ev = 0.0;
                for (e, p) in probs.iter().enumerate() {
                    model.step(mu, j, e, &mut out[..d]);
                    ev += p * v(&out[..d]);
                }
                best = best.max(model.reward(mu, j) + g * ev);
            }
            ((best - v(mu)).abs(), idx)
        })
        .reduce(|| (0.0, 0), |a, b| if b.0 > a.0 { b } else { a })
}

/// The sup-norm distance between two vectors of the same length.
pub fn sup_distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// A uniform random point of the simplex on `d` states (Dirichlet(1, …, 1): normalised
/// exponentials).
pub fn uniform_simplex(d: usize, rng: &mut Pcg64) -> Vec<f64> {
    let mut x: Vec<f64> = (0..d)
        .map(|_| {
            let u: f64 = rng.random();
            -(1.0 - u).ln()
        })
        .collect();
    let s: f64 = x.iter().sum();
    for v in x.iter_mut() {
        *v /= s;
    }
    x
}
