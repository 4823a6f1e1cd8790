//! A-posteriori audits of the ingredients of Theorem 2, each able to fail: a constant that is too
//! small, a covering radius that is understated, a reference value that is off by more than its
//! certified bound. Each audit measures the claimed quantity independently of how it was computed
//! and reports `holds` = the claim survives the measurement (proofs/theorem2.md T7 says which step
//! each one protects and which test shows it failing on a broken input).
//!
//! * [`lipschitz_phi_audit`] / [`lipschitz_f_audit`]: the largest ratio E_e‖Φ(x) − Φ(y)‖/‖x − y‖
//!   (resp. |f̃(x) − f̃(y)|/‖x − y‖) over uniform random pairs and over short pairs at every vertex
//!   along random tangent directions (where the quadratic models attain their constants) must not
//!   exceed the claim (A1).
//! * [`covering_audit`]: the largest distance to the grid, by brute force over every grid point, at
//!   the deep holes of Š_n and at uniform random points, must not exceed the claimed ε_S (A3).
//! * [`value_bound_audit`]: a function claimed within `bound` of V* must have a true Bellman
//!   residual with ‖TV − V‖/(1−γ) ≤ bound (proofs/reference.md R1): catches a value shifted up or
//!   down by more than its bound.
//! * [`admissible_audit`]: no constant feedback may beat a claimed V* by more than its bound
//!   (V^π ≤ V* for every admissible π): catches a value understated by more than its bound.

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

use crate::exact::reference::{
    certify_function, rollout_value, truncation_horizon, ReferenceSettings,
};
use crate::model::MeanFieldModel;
use crate::simplex::{dist, uniform_simplex, SimplexGrid};

/// The outcome of one audit.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Audit {
    /// What is audited.
    pub name: String,
    /// The claimed value (an upper bound).
    pub claimed: f64,
    /// What the audit measured (a lower bound on the true quantity).
    pub observed: f64,
    /// observed ≤ claimed (up to rounding).
    pub holds: bool,
    /// How it was measured.
    pub how: String,
}

fn audit(name: &str, claimed: f64, observed: f64, tol: f64, how: String) -> Audit {
    Audit {
        name: name.into(),
        claimed,
        observed,
        holds: observed <= claimed + tol,
        how,
    }
}

/// Pairs (x, y) for the Lipschitz audits: `n` uniform random pairs, and at each vertex `n / d`
/// pairs 0.97·e_k + 0.01·(1 − e_k) ± 10⁻⁴·v along random tangent directions v.
fn pairs(d: usize, n: usize, seed: u64) -> Vec<(Vec<f64>, Vec<f64>)> {
    let mut rng = Pcg64::seed_from_u64(seed);
    let mut out: Vec<(Vec<f64>, Vec<f64>)> = (0..n)
        .map(|_| (uniform_simplex(d, &mut rng), uniform_simplex(d, &mut rng)))
        .collect();
    for k in 0..d {
        for _ in 0..n / d {
            let mut v: Vec<f64> = (0..d).map(|_| rng.random_range(-1.0..1.0)).collect();
            let mean = v.iter().sum::<f64>() / d as f64;
            v.iter_mut().for_each(|x| *x -= mean);
            let mut c = vec![0.01; d];
            c[k] = 1.0 - 0.01 * (d - 1) as f64;
            let x: Vec<f64> = c.iter().zip(&v).map(|(c, v)| c + 1e-4 * v).collect();
            let y: Vec<f64> = c.iter().zip(&v).map(|(c, v)| c - 1e-4 * v).collect();
            out.push((x, y));
        }
    }
    out
}

/// The rounding error of a difference quotient |g(x) − g(y)|/‖x − y‖ whose values have magnitude
/// `scale` (Σ of |g|) and whose quotient is `q`: a few units in the last place of the values and of
/// the coordinates, divided by ‖x − y‖. Pairs a millionth apart (the audits' near-vertex pairs can
/// be closer on two states) otherwise show a rounding excess of 1e-9 over an exact constant.
fn rounding(scale: f64, q: f64, x: &[f64], y: &[f64], dxy: f64) -> f64 {
    let coords: f64 = x.iter().chain(y).map(|v| v.abs()).sum();
    8.0 * f64::EPSILON * (scale + q * coords) / dxy
}

/// Audits a claimed L_Φ (see the module docs) on `n` random pairs and as many near the vertices.
pub fn lipschitz_phi_audit<M: MeanFieldModel + ?Sized>(
    model: &M,
    claimed: f64,
    n: usize,
    seed: u64,
) -> Audit {
    let d = model.n_states();
    let (mut a, mut b) = (vec![0.0; d], vec![0.0; d]);
    let mut worst: f64 = 0.0;
    for (x, y) in pairs(d, n, seed) {
        let dxy = dist(&x, &y);
        for j in 0..model.n_feedbacks() {
            let mut e_dist = 0.0;
            let mut scale = 0.0;
            for (e, p) in model.noise_probs().iter().enumerate() {
                model.step(&x, j, e, &mut a);
                model.step(&y, j, e, &mut b);
                e_dist += p * dist(&a, &b);
                scale += p * (a.iter().chain(&b).map(|v| v.abs()).sum::<f64>());
            }
            let q = e_dist / dxy;
            worst = crate::bellman::nan_max([worst, q - rounding(scale, q, &x, &y, dxy)]);
        }
    }
    audit(
        "L_Phi",
        claimed,
        worst,
        1e-9 * claimed.abs(),
        format!(
            "max over {} pairs and |Ã| feedbacks of E_e‖Φ(x) − Φ(y)‖/‖x − y‖",
            n + (n / d) * d
        ),
    )
}

/// Audits a claimed L_f̃ (see the module docs).
pub fn lipschitz_f_audit<M: MeanFieldModel + ?Sized>(
    model: &M,
    claimed: f64,
    n: usize,
    seed: u64,
) -> Audit {
    let d = model.n_states();
    let mut worst: f64 = 0.0;
    for (x, y) in pairs(d, n, seed) {
        let dxy = dist(&x, &y);
        for j in 0..model.n_feedbacks() {
            let (fx, fy) = (model.reward(&x, j), model.reward(&y, j));
            let q = (fx - fy).abs() / dxy;
            worst =
                crate::bellman::nan_max([worst, q - rounding(fx.abs() + fy.abs(), q, &x, &y, dxy)]);
        }
    }
    audit(
        "L_f",
        claimed,
        worst,
        1e-9 * claimed.abs(),
        format!(
            "max over {} pairs and |Ã| feedbacks of |f̃(x) − f̃(y)|/‖x − y‖",
            n + (n / d) * d
        ),
    )
}

/// The distance from μ to the nearest point of `grid`, by brute force over every grid point.
pub fn brute_distance(grid: &SimplexGrid, mu: &[f64]) -> f64 {
    (0..grid.size())
        .map(|r| dist(&grid.point(r), mu))
        .fold(f64::INFINITY, f64::min)
}

/// Audits a claimed covering radius of `grid` (see the module docs): at most 200 deep holes and
/// `random` uniform points.
pub fn covering_audit(grid: &SimplexGrid, claimed: f64, random: usize, seed: u64) -> Audit {
    let sample = crate::theory::checks::theorem2_sample(grid, seed, random).unwrap_or_default();
    let observed = sample
        .iter()
        .skip(grid.size())
        .map(|mu| brute_distance(grid, mu))
        .fold(0.0, f64::max);
    audit(
        "eps_S",
        claimed,
        observed,
        1e-12,
        format!(
            "max distance to the nearest of the {} grid points (brute force) over {} deep holes, finer-grid and random points",
            grid.size(),
            sample.len().saturating_sub(grid.size())
        ),
    )
}

/// Audits a function `v` claimed within `claimed` of V* by its true Bellman residual
/// ‖TV − V‖∞/(1 − γ) on the sample of `settings` (see [`crate::exact::reference`]).
pub fn value_bound_audit<M, V>(
    model: &M,
    v: V,
    claimed: f64,
    settings: &ReferenceSettings,
) -> crate::Result<Audit>
where
    M: MeanFieldModel + ?Sized,
    V: Fn(&[f64]) -> f64 + Sync,
{
    let c = certify_function(model, v, settings)?;
    Ok(audit(
        "reference bound (residual)",
        claimed,
        c.bound,
        // the residual of an exact rollout is not smaller than the rollout's truncation
        1e-13,
        format!("‖TV − V‖∞/(1−γ) on {} sample points", c.sample_size),
    ))
}

/// Audits a function `v` claimed within `claimed` of V* from below: no constant feedback's value
/// (exact rollout, or Monte-Carlo with 2 paths under common noise) exceeds v + claimed at `points`.
pub fn admissible_audit<M, V>(model: &M, v: V, claimed: f64, points: &[Vec<f64>]) -> Audit
where
    M: MeanFieldModel + ?Sized,
    V: Fn(&[f64]) -> f64,
{
    let h = truncation_horizon(model.gamma(), model.reward_bound(), 1e-13);
    let mut worst = f64::NEG_INFINITY;
    for mu in points {
        let base = v(mu);
        for j in 0..model.n_feedbacks() {
            let (vj, _) = rollout_value(model, |_| j, mu, h, 2, 0);
            worst = crate::bellman::nan_max([worst, vj - base]);
        }
    }
    audit(
        "reference bound (admissible policies)",
        claimed,
        worst,
        2e-13,
        format!(
            "max over {} points and every constant feedback of V^ã − V_ref",
            points.len()
        ),
    )
}
