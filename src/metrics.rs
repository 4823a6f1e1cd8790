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

/// One a-posteriori check: the measured value, its tolerance, and whether it holds.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Check {
    /// What was measured.
    pub value: f64,
    /// The tolerance.
    pub tolerance: f64,
    /// value ≤ tolerance (for `positivity`: value > tolerance = 0).
    pub ok: bool,
}

/// The relative tolerance of the ergodic checks at N points: max(64·ε·N, 10⁻³·h), h = 1/N.
///
/// The residuals are differences of neighbouring values divided by h: their rounding alone is a
/// few ε·N relative to the terms' scale (as faer scales its tolerances to the size, `eps * 8 * n`),
/// hence the floor 64εN. Above it, a relative residual r of these first-order rows (conditioning
/// O(N)) means errors of order r·h in (m, a, p); r ≤ 10⁻³·h keeps them below 10⁻³·h², a thousandth
/// of the second-order scheme's own error, so an answer that passes is as good as the exact discrete
/// solution (proofs/swarm_ergodic.md S7, with the values measured for both solvers).
pub fn ergodic_tolerance(n: usize) -> f64 {
    let n = n as f64;
    (64.0 * f64::EPSILON * n).max(1e-3 / n)
}

/// The a-posteriori checks of an ergodic solution (see [`crate::exact::ergodic`]), from the
/// density `m`, the flux `w` (net, per node), the value function's face gradients `p` (empty when
/// the solver gives none), the HJB constant λ and the objective J_h at the primal solution
/// ([`crate::exact::ergodic::objective`]). Computed from these alone, apart from the solvers.
///
/// * `fokker_planck`: max over faces of |F_{i+½} − mean F| over the scale of the flux terms, with
///   F_{i+½} = (σ²/2)(m_{i+1} − m_i)/h − `face_flux[i]` (the drift's face flux: (w_{i+1} + w_i)/2
///   for the centred scheme, w⁺_i − w⁻_{i+1} for the upwind one); the Fokker–Planck rows are the
///   differences of consecutive face fluxes divided by h, so this is their conservative form.
/// * `hjb`: max |½a_i² + (σ²/2)(p_{i+½} − p_{i−½})/h + φ_i − ln m_i − 1 − λ| over the terms' scale,
///   a_i = (p_{i+½} + p_{i−½})/2 (needs `p`).
/// * `control`: max |w_i/m_i − a_i| / max |a| (the optimal control is the value function's gradient).
/// * `periodic`: |h Σ p| / max |p| (u is periodic).
/// * `duality`: |J_h − 1 − λ| / (|J_h| + 1) (the envelope identity of proofs/swarm_ergodic.md S2).
/// * `mass`: |h Σ m − 1|.
/// * `positivity`: min m (> 0).
pub fn ergodic_checks(
    sigma: f64,
    m: &[f64],
    face_flux: &[f64],
    w: &[f64],
    p: &[f64],
    lambda: f64,
    value: f64,
) -> std::collections::BTreeMap<String, Check> {
    use crate::model::swarm::phi;
    let n = m.len();
    let h = 1.0 / n as f64;
    let d = 0.5 * sigma * sigma;
    let tol = ergodic_tolerance(n);
    let mut out = std::collections::BTreeMap::new();
    let mut put = |k: &str, value: f64, tolerance: f64| {
        out.insert(
            k.to_string(),
            Check {
                value,
                tolerance,
                ok: value <= tolerance,
            },
        );
    };
    // Fokker–Planck, conservative form
    let f: Vec<f64> = (0..n)
        .map(|i| d * (m[(i + 1) % n] - m[i]) / h - face_flux[i])
        .collect();
    let mean = f.iter().sum::<f64>() / n as f64;
    let scale =
        sup_of((0..n).map(|i| d * ((m[(i + 1) % n] - m[i]) / h).abs() + face_flux[i].abs()));
    put(
        "fokker_planck",
        sup_of(f.iter().map(|x| (x - mean).abs())) / scale,
        tol,
    );
    put("mass", (h * m.iter().sum::<f64>() - 1.0).abs(), tol);
    let min_m = m.iter().cloned().fold(f64::INFINITY, f64::min);
    out.insert(
        "positivity".into(),
        Check {
            value: min_m,
            tolerance: 0.0,
            ok: min_m > 0.0,
        },
    );
    let a: Vec<f64> = m.iter().zip(w).map(|(mi, wi)| wi / mi).collect();
    let mut put = |k: &str, value: f64| {
        out.insert(
            k.to_string(),
            Check {
                value,
                tolerance: tol,
                ok: value <= tol,
            },
        );
    };
    put(
        "duality",
        (value - 1.0 - lambda).abs() / (value.abs() + 1.0),
    );
    if p.len() == n {
        let ap: Vec<f64> = (0..n).map(|i| 0.5 * (p[i] + p[(i + n - 1) % n])).collect();
        let terms = |i: usize| {
            let dd = d * (p[i] - p[(i + n - 1) % n]) / h;
            [
                0.5 * ap[i] * ap[i],
                dd,
                phi(i as f64 * h),
                -m[i].ln(),
                -1.0,
                -lambda,
            ]
        };
        let res = sup_of((0..n).map(|i| terms(i).iter().sum::<f64>().abs()));
        let sc = sup_of((0..n).map(|i| terms(i).iter().map(|x| x.abs()).sum::<f64>()));
        put("hjb", res / sc);
        let amax = sup_of(ap.iter().map(|x| x.abs())).max(1e-300);
        put(
            "control",
            sup_of((0..n).map(|i| (a[i] - ap[i]).abs())) / amax,
        );
        let pmax = sup_of(p.iter().map(|x| x.abs())).max(1e-300);
        put("periodic", (h * p.iter().sum::<f64>()).abs() / pmax);
    }
    out
}
