//! A certified reference for the true V and Q on the continuous simplex (what Theorem 2 compares
//! against).
//!
//! 1. **Candidate policy.** The semi-Lagrangian problem on a fine grid Š_m with barycentric
//!    interpolation, W(μ̌) = max_ã f̃(μ̌, ã) + γ E I[W](Φ^{ã,e⁰}(μ̌)), I the Freudenthal interpolant
//!    (a γ-contraction, since I averages), solved by policy iteration (sparse LU), whose cost does
//!    not grow like 1/(1−γ). The candidate is π(μ) = argmax_ã f̃(μ, ã) +
//!    γ E I[W](Φ^ã(μ)) at any μ of the simplex (first maximiser).
//! 2. **Evaluation.** V^π(μ) by rollout of the *unprojected* dynamics, truncated at the horizon H
//!    with γ^H·C_f/(1−γ) < `truncation` (the tail is added to the bound). Without common noise the
//!    rollout is exact; with it, V^π is a Monte-Carlo mean over `mc_paths` noise paths, with its
//!    standard error (three standard errors are added to the bound, labelled `monte_carlo`).
//! 3. **Certificate.** V^π ≤ V* (π is admissible), and for the true Bellman operator T of eq. (8),
//!    ‖V^π − V*‖∞ ≤ ‖TV^π − V^π‖∞/(1−γ) (appendix A: T is a γ-contraction with fixed point V*).
//!    The residual is measured by [`crate::metrics::true_bellman_residual_at`] on a sample of the
//!    simplex — every point of the grid Š_{sample_grid} (vertices, faces and interior) and
//!    `sample_random` uniform points (Dirichlet(1), seeded) — and then maximised from the sample's
//!    best points ([`crate::supremum`]). The maximised sup stands for the sup over the simplex: this
//!    is the one step that is searched, not proved (V^π jumps where π switches, so no Lipschitz
//!    bound extends it).
//!
//! Q(μ, ã) = f̃(μ, ã) + γ E V^π(Φ^ã(μ)) then has error at most γ·bound.
//!
//! **With common noise** (`method = "auto"`), the Monte-Carlo rollout's 3-SE term dominates its
//! bound, so the reference is instead the interpolated fine-grid value W itself, certified the same
//! way: for any function W, ‖W − V*‖∞ ≤ ‖TW − W‖∞/(1−γ), with the expectation over the noise taken
//! exactly. Its bound is larger than an exact rollout's (interpolation error) but deterministic.

use std::time::Instant;

use rand::SeedableRng;
use rand_pcg::Pcg64;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::robust::WorstCase;
use super::Status;
use crate::bellman::{backup, greedy, model_greedy, model_q, rollout};
use crate::error::{check_distribution, Error, Result};
use crate::model::{Feedback, MeanFieldModel, Policy};
use crate::simplex::{uniform_simplex, SimplexGrid, MAX_STATES};

/// Settings of the reference (TOML `[reference]`); every field has a default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReferenceSettings {
    /// Resolution m of the fine grid of the candidate policy (default 40).
    pub fine_grid: usize,
    /// Resolution of the grid included in the residual sample (default 12).
    pub sample_grid: usize,
    /// Number of uniform random points in the residual sample (default 1000).
    pub sample_random: usize,
    /// Seed of the sample and of the Monte-Carlo paths (default 0).
    pub seed: u64,
    /// Monte-Carlo noise paths per evaluation, with common noise (default 32).
    pub mc_paths: usize,
    /// Truncation of the rollout: γ^H·C_f/(1−γ) below this (default 1e-12).
    pub truncation: f64,
    /// How V* is represented (default auto: rollout without common noise, interpolated with it).
    pub method: ReferenceMethod,
    /// The largest number of policy evaluations of the fine-grid problem (default 200); reaching it
    /// is a status in the certificate, not a silent stop.
    pub max_sweeps: usize,
    /// The local maximisation of the Bellman residual from the sample's best points (default two
    /// starts, 60 evaluations each).
    pub sup: crate::supremum::SupSettings,
}

/// How the reference represents V*.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum ReferenceMethod {
    /// Rollout without common noise, interpolated with it.
    #[default]
    Auto,
    /// V^π of the candidate policy by rollout (Monte-Carlo with common noise).
    Rollout,
    /// The interpolated fine-grid value W, certified as a function.
    Interpolated,
}

impl Default for ReferenceSettings {
    fn default() -> Self {
        ReferenceSettings {
            fine_grid: 40,
            sample_grid: 12,
            sample_random: 1000,
            seed: 0,
            mc_paths: 32,
            truncation: 1e-12,
            method: ReferenceMethod::Auto,
            max_sweeps: 200,
            sup: crate::supremum::SupSettings {
                starts: 2,
                first_step: 0.04,
                min_step: 1e-7,
                max_evals: 60,
            },
        }
    }
}

impl ReferenceSettings {
    /// Checks the settings.
    pub fn check(&self) -> Result<()> {
        if self.fine_grid == 0 {
            return Err(Error::range("reference.fine_grid", self.fine_grid, "≥ 1"));
        }
        if self.sample_grid == 0 {
            return Err(Error::range(
                "reference.sample_grid",
                self.sample_grid,
                "≥ 1",
            ));
        }
        if self.mc_paths < 2 {
            return Err(Error::range("reference.mc_paths", self.mc_paths, "≥ 2"));
        }
        if self.max_sweeps == 0 {
            return Err(Error::range("reference.max_sweeps", 0, "≥ 1"));
        }
        if !(self.truncation > 0.0 && self.truncation < 1.0) {
            return Err(Error::range(
                "reference.truncation",
                self.truncation,
                "(0, 1)",
            ));
        }
        Ok(())
    }
}

/// Per fine-grid point: the interpolation weights of every successor, and the rewards.
type InterpRow = (Vec<(u32, f64)>, Vec<f64>);

/// V of a fixed policy on the interpolated fine-grid problem, by one sparse LU (faer).
fn evaluate_interpolated(
    rows: &[InterpRow],
    probs: &[f64],
    g: f64,
    d: usize,
    k: usize,
    policy: &[usize],
) -> Option<Vec<f64>> {
    use faer::linalg::solvers::Solve;
    use faer::sparse::{SparseColMat, Triplet};
    let n = rows.len();
    let mut trips = Vec::with_capacity(n * (k * d + 1));
    let mut row: Vec<(usize, f64)> = Vec::with_capacity(k * d + 1);
    for (i, &j) in policy.iter().enumerate() {
        row.clear();
        row.push((i, 1.0));
        let tab = &rows[i].0;
        for (e, p) in probs.iter().enumerate() {
            let base = (j * k + e) * d;
            for &(r, x) in &tab[base..base + d] {
                if x == 0.0 {
                    continue;
                }
                let val = -g * p * x;
                match row.iter_mut().find(|(c, _)| *c == r as usize) {
                    Some(entry) => entry.1 += val,
                    None => row.push((r as usize, val)),
                }
            }
        }
        trips.extend(row.iter().map(|&(c, v)| Triplet::new(i, c, v)));
    }
    let a = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &trips).ok()?;
    let lu = a.sp_lu().ok()?;
    let mut rhs = faer::Mat::<f64>::from_fn(n, 1, |i, _| rows[i].1[policy[i]]);
    lu.solve_in_place(rhs.as_mut());
    let v: Vec<f64> = (0..n).map(|i| rhs[(i, 0)]).collect();
    v.iter().all(|x| x.is_finite()).then_some(v)
}

/// The candidate policy: greedy with respect to the interpolated fine-grid value W.
pub struct InterpolatedPolicy<'a, M: ?Sized> {
    model: &'a M,
    grid: SimplexGrid,
    /// W on the fine grid, by rank.
    pub values: Vec<f64>,
    /// Sweeps of the semi-Lagrangian iteration.
    pub iterations: usize,
    /// Converged (the policy is stable) or stopped at `max_sweeps` evaluations.
    pub status: Status,
    /// ‖TW − W‖∞/(1 − γ) at the stop: a bound on the distance to the interpolated problem's fixed
    /// point.
    pub stop_bound: f64,
    /// The robust problem's W (a ball around the noise law, [`InterpolatedPolicy::build_robust`]);
    /// `None`: the expectation.
    worst: Option<WorstCase>,
}

/// The interpolation rows of every point of the fine grid Š_m: per (i, j, e), the d (rank,
/// weight) pairs of I at Φ^{j,e}(μ̌_i), padded with weight 0, and the rewards f̃(μ̌_i, j).
fn interpolation_rows<M: MeanFieldModel + ?Sized>(
    model: &M,
    grid: &SimplexGrid,
    m: usize,
) -> Result<Vec<InterpRow>> {
    let d = model.n_states();
    let nj = model.n_feedbacks();
    let k = model.noise_probs().len();
    crate::resources::check_memory(
        "reference.fine_grid",
        m,
        grid.size() as u64 * nj as u64 * (k as u64 * d as u64 * 16 + 8) * 2,
        "the fine grid's interpolation tables",
    )?;
    Ok((0..grid.size())
        .into_par_iter()
        .map(|i| {
            let mu = grid.point(i);
            let mut out = [0.0; MAX_STATES];
            let mut w = Vec::with_capacity(d);
            let mut tab = Vec::with_capacity(nj * k * d);
            let mut rew = Vec::with_capacity(nj);
            for j in 0..nj {
                rew.push(model.reward(&mu, j));
                for e in 0..k {
                    model.step(&mu, j, e, &mut out[..d]);
                    grid.interpolate_into(&out[..d], &mut w);
                    for s in 0..d {
                        tab.push(w.get(s).map_or((0, 0.0), |&(r, x)| (r as u32, x)));
                    }
                }
            }
            (tab, rew)
        })
        .collect())
}

impl<'a, M: MeanFieldModel + ?Sized> InterpolatedPolicy<'a, M> {
    /// The semi-Lagrangian problem on Š_m solved by policy iteration, at most `max_sweeps`
    /// evaluations.
    #[allow(clippy::needless_range_loop)]
    pub fn build(model: &'a M, m: usize, max_sweeps: usize) -> Result<Self> {
        let d = model.n_states();
        let grid = SimplexGrid::new(m, d)?;
        let nj = model.n_feedbacks();
        let probs = model.noise_probs().to_vec();
        let k = probs.len();
        let rows = interpolation_rows(model, &grid, m)?;
        let g = model.gamma();
        let n = grid.size();
        // Q(i, j) of the interpolated problem for values v
        let q_of = |v: &[f64], i: usize, j: usize| {
            let (tab, rew) = &rows[i];
            backup(rew[j], g, &probs, |e| {
                let base = (j * k + e) * d;
                tab[base..base + d]
                    .iter()
                    .map(|&(r, x)| x * v[r as usize])
                    .sum()
            })
        };
        // Policy iteration: its cost does not grow like 1/(1−γ) (value iteration's does, which made
        // γ near 1 hang): evaluation by one sparse LU of (I − γ Σ_e p_e I_e^π) W = r_π, improvement
        // by the greedy feedback where it beats the current one by more than 1e-13·(1 + |Q|).
        let zero = vec![0.0; n];
        let mut policy: Vec<usize> = (0..n)
            .map(|i| greedy(nj, |j| q_of(&zero, i, j)).0)
            .collect();
        let mut v = zero;
        let mut iterations = 0;
        let bar = crate::progress::bar(
            max_sweeps.min(1000) as u64,
            "reference: policy iteration on the fine grid",
        );
        let status = loop {
            v = match evaluate_interpolated(&rows, &probs, g, d, k, &policy) {
                Some(v) => v,
                None => break Status::Failed,
            };
            iterations += 1;
            bar.inc(1);
            let mut changed = false;
            for (i, pol) in policy.iter_mut().enumerate() {
                let current = q_of(&v, i, *pol);
                let (arg, best) = greedy(nj, |j| q_of(&v, i, j));
                if arg != *pol && best > current + 1e-13 * (1.0 + current.abs()) {
                    *pol = arg;
                    changed = true;
                }
            }
            if !changed {
                break Status::Converged;
            }
            if iterations >= max_sweeps {
                break Status::MaxIterations;
            }
        };
        bar.finish_and_clear();
        // the distance to the interpolated problem's fixed point: ‖TW − W‖∞/(1 − γ)
        let res =
            crate::metrics::sup_of((0..n).map(|i| (greedy(nj, |j| q_of(&v, i, j)).1 - v[i]).abs()));
        let stop_bound = res / (1.0 - g);
        let status = if status == Status::Converged && stop_bound.is_nan() {
            Status::Failed
        } else {
            status
        };
        Ok(InterpolatedPolicy {
            model,
            grid,
            values: v,
            iterations,
            status,
            stop_bound,
            worst: None,
        })
    }

    /// The robust semi-Lagrangian problem on Š_m: W(μ̌) = max_ã f̃(μ̌, ã) + γ 𝒲(I[W](Φ^{ã,·}(μ̌)))
    /// with 𝒲 the worst-case expectation over the ball ([`WorstCase`]), solved by value iteration
    /// from 0 to the certified stop γ/(1−γ)‖W_k − W_{k−1}‖∞ ≤ `tol` (the operator is a
    /// γ-contraction: I averages and 𝒲 is monotone and commutes with constants, proofs/robust.md
    /// R1), at most `max_iter` sweeps. Policy iteration is not offered (evaluating a policy against
    /// the worst law is the adversary's control problem, proofs/robust.md R1).
    pub fn build_robust(
        model: &'a M,
        m: usize,
        worst: WorstCase,
        tol: f64,
        max_iter: usize,
    ) -> Result<Self> {
        let d = model.n_states();
        let grid = SimplexGrid::new(m, d)?;
        let nj = model.n_feedbacks();
        let k = model.noise_probs().len();
        let rows = interpolation_rows(model, &grid, m)?;
        let g = model.gamma();
        let q_of = |v: &[f64], i: usize, j: usize| {
            let (tab, rew) = &rows[i];
            let next: Vec<f64> = (0..k)
                .map(|e| {
                    let base = (j * k + e) * d;
                    tab[base..base + d]
                        .iter()
                        .map(|&(r, x)| x * v[r as usize])
                        .sum()
                })
                .collect();
            rew[j] + g * worst.eval(&next)
        };
        let sol = super::vi::iterate(grid.size(), g, tol, max_iter, |v, out, policy| {
            out.par_iter_mut()
                .zip(policy.par_iter_mut())
                .enumerate()
                .for_each(|(i, (o, p))| (*p, *o) = greedy(nj, |j| q_of(v, i, j)));
        });
        let v = sol.values;
        let res = crate::metrics::sup_of(
            (0..grid.size()).map(|i| (greedy(nj, |j| q_of(&v, i, j)).1 - v[i]).abs()),
        );
        let stop_bound = res / (1.0 - g);
        let status = if sol.status == Status::Converged && stop_bound.is_nan() {
            Status::Failed
        } else {
            sol.status
        };
        Ok(InterpolatedPolicy {
            model,
            grid,
            values: v,
            iterations: sol.iterations,
            status,
            stop_bound,
            worst: Some(worst),
        })
    }

    /// π(μ): the greedy feedback of f̃(μ, ã) + γ E I[W](Φ^ã(μ)) (first maximiser); on the robust
    /// problem, with the worst-case expectation over the ball in place of E.
    pub fn action(&self, mu: &[f64]) -> usize {
        let mut w = Vec::with_capacity(self.model.n_states());
        let value = |nu: &[f64]| {
            self.grid.interpolate_into(nu, &mut w);
            w.iter().map(|&(r, x)| x * self.values[r]).sum::<f64>()
        };
        match &self.worst {
            Some(wc) => wc.model_greedy(self.model, mu, value).0,
            None => model_greedy(self.model, mu, value).0,
        }
    }

    /// I\[W\](μ), the interpolated fine-grid value.
    pub fn value(&self, mu: &[f64]) -> f64 {
        self.grid.interpolate(&self.values, mu)
    }

    /// The fine grid.
    pub fn grid(&self) -> &SimplexGrid {
        &self.grid
    }
}

/// The discounted value of a stationary feedback policy from μ₀ along the unprojected dynamics,
/// truncated at `horizon` steps ([`crate::bellman::rollout`]). With common noise, a Monte-Carlo
/// mean over `paths` seeded paths; returns (value, standard error), the error 0 without noise.
pub fn rollout_value<M, P>(
    model: &M,
    policy: P,
    mu0: &[f64],
    horizon: usize,
    paths: usize,
    seed: u64,
) -> (f64, f64)
where
    M: MeanFieldModel + ?Sized,
    P: Fn(&[f64]) -> usize,
{
    let probs = model.noise_probs();
    let one_path = |rng: Option<&mut Pcg64>| {
        let mut rng = rng;
        rollout(
            mu0,
            horizon,
            model.gamma(),
            |_, mu, out| {
                let j = policy(mu);
                let e = match rng.as_deref_mut() {
                    None => 0,
                    Some(r) => crate::model::sample_outcome(probs, r),
                };
                model.step(mu, j, e, out);
                model.reward(mu, j)
            },
            |_, _| {},
        )
    };
    if probs.len() == 1 {
        return (one_path(None), 0.0);
    }
    let mut rng = Pcg64::seed_from_u64(seed);
    let vals: Vec<f64> = (0..paths).map(|_| one_path(Some(&mut rng))).collect();
    mean_and_se(&vals)
}

/// The mean of `vals` and its standard error s/√n (0 for one value; NaN and NaN for none).
pub fn mean_and_se(vals: &[f64]) -> (f64, f64) {
    let n = vals.len();
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let mean = vals.iter().sum::<f64>() / n as f64;
    if n < 2 {
        return (mean, 0.0);
    }
    let var = vals.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    (mean, (var / n as f64).sqrt())
}

/// The horizon H = ⌈log_γ(eps(1−γ)/C_f)⌉ + 1 (0 if C_f/(1−γ) < eps): γ^H·C_f/(1−γ) < eps.
pub fn truncation_horizon(gamma: f64, reward_bound: f64, eps: f64) -> usize {
    let tail0 = reward_bound / (1.0 - gamma);
    if tail0 < eps {
        return 0;
    }
    ((eps / tail0).ln() / gamma.ln()).ceil().max(0.0) as usize + 1
}

/// The certificate of the reference.
#[derive(Debug, Clone, Serialize)]
pub struct Certificate {
    /// sup over the simplex of |TV^π − V^π|: the sample's maximum, then climbed from its best
    /// points ([`crate::supremum`]).
    pub residual: f64,
    /// The same over the sample alone.
    pub residual_sampled: f64,
    /// The sample point where the residual is largest (its witness: the residual there is
    /// `residual`, so the sup is at least that).
    pub worst_point: Vec<f64>,
    /// A certified upper bound on the residual's sup: null, since none is computed (V^π of the
    /// candidate jumps where π switches, so no Lipschitz bound extends the sample; for the
    /// interpolated W it would need W's Lipschitz constant on each cell, not implemented). The
    /// reference's `bound` therefore rests on a searched sup, said in `residual_upper_note`.
    #[serde(default)]
    pub residual_upper: Option<f64>,
    /// Why `residual_upper` is null.
    #[serde(default)]
    pub residual_upper_note: String,
    /// The number of sample points (grid + random).
    pub sample_size: usize,
    /// The resolution of the grid in the sample.
    pub sample_grid: usize,
    /// The number of uniform random points in the sample.
    pub sample_random: usize,
    /// The rollout horizon H (steps).
    pub horizon: usize,
    /// γ^H·C_f/(1−γ), the truncation error of one rollout.
    pub truncation_error: f64,
    /// The largest Monte-Carlo standard error seen (0 without common noise).
    pub max_std_error: f64,
    /// The bound on ‖V̂ − V*‖∞ for the computed V̂: with δ = truncation_error + 3·max_std_error,
    /// (residual + (1+γ)δ)/(1−γ) + δ.
    pub bound: f64,
    /// How the reference value is computed.
    pub label: CertificateLabel,
    /// Whether the candidate's fine-grid iteration converged (a candidate stopped early is still
    /// certified by the residual, but reported).
    pub fine_status: Status,
    /// Why the route differs from the default, when it does.
    pub note: Option<String>,
    /// Seconds spent.
    pub seconds: f64,
}

/// How a certified value is computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CertificateLabel {
    /// V^π by exact (truncated) rollout, no common noise.
    ExactRollout,
    /// V^π by Monte-Carlo rollouts over the common noise (3 standard errors in the bound).
    MonteCarlo,
    /// The interpolated fine-grid value W itself.
    InterpolatedValue,
}

/// sup over μ of |TV(μ) − V(μ)|: on the sample, then climbed ([`crate::supremum`]).
fn maximised_residual<M, V>(
    model: &M,
    v: &V,
    points: &[Vec<f64>],
    s: &crate::supremum::SupSettings,
    worst: Option<&WorstCase>,
) -> crate::supremum::Supremum
where
    M: MeanFieldModel + ?Sized,
    V: Fn(&[f64]) -> f64 + Sync,
{
    match worst {
        // the robust operator's residual: |max_ã f̃ + γ 𝒲(V(Φ^{ã,·}(μ))) − V(μ)|
        Some(w) => crate::supremum::maximise(
            |mu| (w.model_greedy(model, mu, v).1 - v(mu)).abs(),
            points,
            s,
        ),
        None => crate::supremum::maximise(
            |mu| crate::metrics::true_bellman_residual_at(model, v, mu),
            points,
            s,
        ),
    }
}

/// The residual's sample: every point of Š_{sample_grid} and `sample_random` uniform points.
fn sample_points(settings: &ReferenceSettings, d: usize) -> Result<Vec<Vec<f64>>> {
    let sg = SimplexGrid::new(settings.sample_grid, d)?;
    let mut points: Vec<Vec<f64>> = (0..sg.size()).map(|i| sg.point(i)).collect();
    let mut rng = Pcg64::seed_from_u64(settings.seed);
    for _ in 0..settings.sample_random {
        points.push(uniform_simplex(d, &mut rng));
    }
    Ok(points)
}

/// Certifies any stationary feedback policy: V^π by rollout, and the bound on ‖V̂^π − V*‖∞ from
/// the true Bellman residual on the sample described in the module docs.
pub fn certify<M, P>(model: &M, policy: P, settings: &ReferenceSettings) -> Result<Certificate>
where
    M: MeanFieldModel + ?Sized,
    P: Fn(&[f64]) -> usize + Sync,
{
    settings.check()?;
    let start = Instant::now();
    let g = model.gamma();
    let horizon = truncation_horizon(g, model.reward_bound(), settings.truncation);
    let trunc = g.powi(horizon as i32) * model.reward_bound() / (1.0 - g);
    let d = model.n_states();
    let points = sample_points(settings, d)?;
    let noisy = model.noise_probs().len() > 1;
    let paths = settings.mc_paths;
    let seed = settings.seed;
    let max_se = std::sync::Mutex::new(0.0f64);
    let value = |mu: &[f64]| {
        let (v, se) = rollout_value(model, &policy, mu, horizon, paths, seed);
        if noisy {
            let mut m = max_se.lock().expect("no panics while held");
            *m = m.max(se);
        }
        v
    };
    let sup = maximised_residual(model, &value, &points, &settings.sup, None);
    let (residual, worst) = (sup.value, sup.argmax.clone());
    let max_std_error = *max_se.lock().expect("no panics while held");
    // With δ = truncation + 3 SE ≥ sup|V̂ − V^π|: |TV^π − V^π| ≤ residual + (1+γ)δ.
    let delta = trunc + 3.0 * max_std_error;
    let bound = (residual + (1.0 + g) * delta) / (1.0 - g) + delta;
    Ok(Certificate {
        residual,
        residual_sampled: sup.sampled,
        worst_point: worst,
        residual_upper: None,
        residual_upper_note: "not computed: V^π jumps where the candidate policy switches, so no Lipschitz bound extends the searched residual to the whole simplex; the bound rests on the searched sup".into(),
        sample_size: points.len(),
        sample_grid: settings.sample_grid,
        sample_random: settings.sample_random,
        horizon,
        truncation_error: trunc,
        max_std_error,
        bound,
        label: if noisy {
            CertificateLabel::MonteCarlo
        } else {
            CertificateLabel::ExactRollout
        },
        fine_status: Status::Converged,
        note: None,
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// Certifies any function W of μ as an approximation of V*: ‖W − V*‖∞ ≤ ‖TW − W‖∞/(1−γ), with the
/// expectation over the common noise taken exactly and the sup over the sample of the module docs.
pub fn certify_function<M, W>(model: &M, w: W, settings: &ReferenceSettings) -> Result<Certificate>
where
    M: MeanFieldModel + ?Sized,
    W: Fn(&[f64]) -> f64 + Sync,
{
    certify_function_with(model, w, settings, None)
}

/// [`certify_function`] for the robust operator of the ball of `worst` (`None`: the nominal
/// one): ‖W − V_R‖∞ ≤ ‖T_R W − W‖∞/(1−γ), since T_R is a γ-contraction on bounded functions of
/// the simplex with fixed point V_R (proofs/robust.md R1, R9).
pub fn certify_function_with<M, W>(
    model: &M,
    w: W,
    settings: &ReferenceSettings,
    worst: Option<&WorstCase>,
) -> Result<Certificate>
where
    M: MeanFieldModel + ?Sized,
    W: Fn(&[f64]) -> f64 + Sync,
{
    settings.check()?;
    let start = Instant::now();
    let d = model.n_states();
    let points = sample_points(settings, d)?;
    let sup = maximised_residual(model, &w, &points, &settings.sup, worst);
    Ok(Certificate {
        residual: sup.value,
        residual_sampled: sup.sampled,
        bound: sup.value / (1.0 - model.gamma()),
        worst_point: sup.argmax,
        residual_upper: None,
        residual_upper_note: "not computed: a certified sup of |TW − W| needs the interpolant's Lipschitz constant on each cell (not implemented); the bound rests on the searched sup".into(),
        sample_size: points.len(),
        sample_grid: settings.sample_grid,
        sample_random: settings.sample_random,
        horizon: 0,
        truncation_error: 0.0,
        max_std_error: 0.0,
        label: CertificateLabel::InterpolatedValue,
        fine_status: Status::Converged,
        note: None,
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// The longest rollout the `auto` method uses (γ^H·C_f/(1−γ) < truncation); beyond it (γ close
/// to 1) the reference is the interpolated value, whose cost does not grow like 1/(1−γ).
pub const ROLLOUT_MAX_HORIZON: usize = 20_000;

/// The reference: candidate policy, exact evaluation and its certificate.
pub struct Reference<'a, M: ?Sized> {
    /// The candidate policy.
    pub policy: InterpolatedPolicy<'a, M>,
    /// The settings used.
    pub settings: ReferenceSettings,
    /// The certificate.
    pub certificate: Certificate,
    horizon: usize,
    interpolated: bool,
    worst: Option<WorstCase>,
    ball: Option<super::robust::Ambiguity>,
}

/// The most sweeps of the robust reference's value iteration (γ = 0.999 needs about 3·10⁴ to
/// its stop); reaching it is the certificate's `fine_status`, and the certificate still holds.
pub const ROBUST_MAX_SWEEPS: usize = 200_000;

impl<'a, M: MeanFieldModel + ?Sized> Reference<'a, M> {
    /// Builds the candidate and certifies it (see the module docs).
    pub fn build(model: &'a M, settings: &ReferenceSettings) -> Result<Self> {
        Self::build_with(model, settings, None)
    }

    /// The reference for the robust problem of a ball around the noise law (proofs/robust.md
    /// R9), or the nominal one for `None` or radius 0 (bit for bit [`Reference::build`]): with a
    /// radius > 0, the interpolated fine-grid value of robust value iteration
    /// ([`InterpolatedPolicy::build_robust`], stopped at 10⁻¹²·(1 + max|f̃|/(1−γ))), certified by the
    /// robust operator's residual over the sample ([`certify_function_with`]); Q(μ, ã) = f̃ + γ
    /// 𝒲(V(Φ^{ã,·}(μ))) is then within γ·bound of the robust Q (𝒲 is 1-Lipschitz in sup norm).
    /// `method = "rollout"` is refused with a radius: a rollout evaluates a policy under one law,
    /// and evaluating it against the worst law is the adversary's control problem.
    pub fn build_with(
        model: &'a M,
        settings: &ReferenceSettings,
        ball: Option<&super::robust::Ambiguity>,
    ) -> Result<Self> {
        settings.check()?;
        if let Some(b) = ball.filter(|b| !b.is_nominal()) {
            return Self::build_robust(model, settings, b);
        }
        let start = Instant::now();
        let policy = InterpolatedPolicy::build(model, settings.fine_grid, settings.max_sweeps)?;
        let horizon = truncation_horizon(model.gamma(), model.reward_bound(), settings.truncation);
        let interpolated = match settings.method {
            ReferenceMethod::Rollout => {
                // every residual evaluation rolls out |Ã| + 1 flows of H steps
                let work = horizon as f64
                    * (model.n_feedbacks() + 1) as f64
                    * (sample_points(settings, model.n_states())?.len() as f64);
                if work > 1e11 {
                    return Err(Error::range(
                        "reference.method",
                        "rollout",
                        format!(
                            "auto or interpolated at γ = {}: the rollouts need H = {horizon} steps each, about {work:.1e} steps in all",
                            model.gamma()
                        ),
                    ));
                }
                false
            }
            ReferenceMethod::Interpolated => true,
            ReferenceMethod::Auto => model.noise_probs().len() > 1 || horizon > ROLLOUT_MAX_HORIZON,
        };
        let mut certificate = if interpolated {
            certify_function(model, |x| policy.value(x), settings)?
        } else {
            certify(model, |x| policy.action(x), settings)?
        };
        certificate.fine_status = policy.status;
        if interpolated
            && settings.method == ReferenceMethod::Auto
            && model.noise_probs().len() == 1
        {
            certificate.note = Some(format!(
                "γ = {}: exact rollouts would need H = {horizon} steps (more than {ROLLOUT_MAX_HORIZON}), so the reference is the interpolated value, certified by its residual over (1 − γ)",
                model.gamma()
            ));
        }
        certificate.seconds = start.elapsed().as_secs_f64();
        let horizon = certificate.horizon;
        Ok(Reference {
            policy,
            settings: settings.clone(),
            certificate,
            horizon,
            interpolated,
            worst: None,
            ball: None,
        })
    }

    fn build_robust(
        model: &'a M,
        settings: &ReferenceSettings,
        ball: &super::robust::Ambiguity,
    ) -> Result<Self> {
        if settings.method == ReferenceMethod::Rollout {
            return Err(Error::range(
                "reference.method",
                "rollout",
                "auto or interpolated with a radius > 0 (a rollout evaluates a policy under one \
                 noise law; against the worst law in the ball it is the adversary's control problem)",
            ));
        }
        let start = Instant::now();
        let worst = WorstCase::new(model.noise_probs(), ball)?;
        let g = model.gamma();
        let tol = 1e-12 * (1.0 + model.reward_bound() / (1.0 - g));
        let policy = InterpolatedPolicy::build_robust(
            model,
            settings.fine_grid,
            worst.clone(),
            tol,
            ROBUST_MAX_SWEEPS,
        )?;
        let mut certificate =
            certify_function_with(model, |x| policy.value(x), settings, Some(&worst))?;
        certificate.fine_status = policy.status;
        certificate.note = Some(format!(
            "robust: the worst law in the Wasserstein-{} ball of radius {} ({}); W by robust value \
             iteration on Š_{} ({} sweeps), certified by the robust operator's residual",
            ball.order,
            ball.radius,
            ball.lambda.spec(),
            settings.fine_grid,
            policy.iterations
        ));
        certificate.seconds = start.elapsed().as_secs_f64();
        Ok(Reference {
            policy,
            settings: settings.clone(),
            certificate,
            horizon: 0,
            interpolated: true,
            worst: Some(worst),
            ball: Some(ball.clone()),
        })
    }

    /// The robust problem's worst-case expectation, if the reference is robust.
    pub fn worst_case(&self) -> Option<&WorstCase> {
        self.worst.as_ref()
    }

    /// V^π(μ) (and its Monte-Carlo standard error): the reference for V*(μ), with
    /// V^π(μ) ≤ V*(μ) ≤ V^π(μ) + bound.
    pub fn value(&self, mu: &[f64]) -> (f64, f64) {
        if self.interpolated {
            return (self.policy.value(mu), 0.0);
        }
        rollout_value(
            self.policy.model,
            |x| self.policy.action(x),
            mu,
            self.horizon,
            self.settings.mc_paths,
            self.settings.seed,
        )
    }

    /// Q(μ, ã) = f̃(μ, ã) + γ E V^π(Φ^ã(μ)), within γ·bound of the true Q (robust: with the
    /// worst-case expectation over the ball in place of E).
    pub fn q(&self, mu: &[f64], feedback: usize) -> f64 {
        match &self.worst {
            Some(w) => w.model_q(self.policy.model, mu, feedback, |nu| self.value(nu).0),
            None => model_q(self.policy.model, mu, feedback, |nu| self.value(nu).0),
        }
    }

    /// The model the reference was built for.
    pub fn model(&self) -> &'a M {
        self.policy.model
    }

    /// The bound on |Q_ref − Q| (γ times the value bound).
    pub fn q_bound(&self) -> f64 {
        self.policy.model.gamma() * self.certificate.bound
    }

    /// The reference action at μ as per-state actions.
    pub fn action(&self, mu: &[f64]) -> Vec<usize> {
        let m = self.policy.model;
        let mut a = vec![0; m.n_states()];
        m.actions_of(self.policy.action(mu), &mut a);
        a
    }
}

impl<M: MeanFieldModel + ?Sized> Policy for Reference<'_, M> {
    fn feedback(&self, mu: &[f64]) -> Feedback {
        Feedback::Index(self.policy.action(mu))
    }
}

/// A reference point: V* within `bound`.
#[derive(Debug, Clone, Serialize)]
pub struct ReferencePoint {
    /// μ₀.
    pub init: Vec<f64>,
    /// The reference V*(μ₀) (V^π of the certified candidate).
    pub value: f64,
    /// The certified bound: V^π(μ₀) ≤ V*(μ₀) ≤ V^π(μ₀) + bound (up to the sampling of the sup).
    pub bound: f64,
    /// The candidate's feedback at μ₀, per state.
    pub action: Vec<usize>,
    /// The Monte-Carlo standard error (0 without common noise).
    pub std_error: f64,
    /// V̌(Proj μ₀) of the projected problem on the grid `projected_grid`.
    pub projected_value: f64,
    /// projected_value − value: how far the projected problem is from the true one here.
    pub projected_gap: f64,
}

/// `mfrl reference`.
#[derive(Debug, Clone, Serialize)]
pub struct ReferenceReport {
    /// γ per step.
    pub gamma: f64,
    /// The reference points.
    pub points: Vec<ReferencePoint>,
    /// The certificate.
    pub certificate: Certificate,
    /// The settings.
    pub settings: ReferenceSettings,
    /// Resolution of the projected problem compared against.
    pub projected_grid: usize,
    /// Sweeps of the fine-grid semi-Lagrangian iteration.
    pub fine_iterations: usize,
    /// The ball of a robust reference (proofs/robust.md R9; null: the nominal problem); the
    /// projected values are then robust value iteration's.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ball: Option<super::robust::Ambiguity>,
}

/// Builds the reference and evaluates it at `inits`; compares with the projected problem on Š_n
/// (solved by value iteration).
pub fn reference_report<M: MeanFieldModel + ?Sized>(
    model: &M,
    settings: &ReferenceSettings,
    inits: &[Vec<f64>],
    projected_grid: usize,
) -> Result<ReferenceReport> {
    let d = model.n_states();
    for (i, mu) in inits.iter().enumerate() {
        check_distribution(&format!("init[{i}]"), mu, d)?;
    }
    SimplexGrid::new(projected_grid, d)?;
    let r = Reference::build(model, settings)?;
    reference_report_of(&r, inits, projected_grid)
}

/// [`reference_report`] for the robust problem of a ball (`None` or radius 0: the nominal one,
/// bit for bit): the robust reference, compared with robust value iteration on Š_n.
pub fn reference_report_with<M: MeanFieldModel + ?Sized>(
    model: &M,
    settings: &ReferenceSettings,
    inits: &[Vec<f64>],
    projected_grid: usize,
    ball: Option<&super::robust::Ambiguity>,
) -> Result<ReferenceReport> {
    let d = model.n_states();
    for (i, mu) in inits.iter().enumerate() {
        check_distribution(&format!("init[{i}]"), mu, d)?;
    }
    SimplexGrid::new(projected_grid, d)?;
    let r = Reference::build_with(model, settings, ball)?;
    reference_report_of(&r, inits, projected_grid)
}

/// [`reference_report`] of a reference already built (the Python bindings keep one per model and
/// settings, for V*(μ) at any μ).
pub fn reference_report_of<M: MeanFieldModel + ?Sized>(
    r: &Reference<'_, M>,
    inits: &[Vec<f64>],
    projected_grid: usize,
) -> Result<ReferenceReport> {
    let model = r.model();
    let d = model.n_states();
    for (i, mu) in inits.iter().enumerate() {
        check_distribution(&format!("init[{i}]"), mu, d)?;
    }
    let settings = &r.settings;
    let grid = SimplexGrid::new(projected_grid, d)?;
    let mdp = super::ProjectedMdp::build(model, grid.clone())?;
    let vhat = match &r.ball {
        None => super::solve::run_solver(&mdp, super::SolverName::Vi).values,
        Some(b) => {
            let rmdp = super::robust::RobustMdp::new(&mdp, b.clone())?;
            let g = model.gamma();
            let tol = 1e-12 * (1.0 + model.reward_bound() / (1.0 - g));
            super::robust::robust_value_iteration(&rmdp, tol, ROBUST_MAX_SWEEPS).values
        }
    };
    let points = inits
        .iter()
        .map(|mu| {
            let (value, se) = r.value(mu);
            let pv = vhat[grid.project_rank(mu)];
            ReferencePoint {
                init: mu.clone(),
                value,
                bound: r.certificate.bound,
                action: r.action(mu),
                std_error: se,
                projected_value: pv,
                projected_gap: pv - value,
            }
        })
        .collect();
    Ok(ReferenceReport {
        gamma: model.gamma(),
        points,
        certificate: r.certificate.clone(),
        settings: settings.clone(),
        projected_grid,
        fine_iterations: r.policy.iterations,
        ball: r.ball.clone(),
    })
}

impl std::fmt::Display for ReferenceReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let c = &self.certificate;
        writeln!(
            f,
            "reference ({:?}): residual {:.2e} on {} sample points, bound {:.2e}, {:.2} s",
            c.label, c.residual, c.sample_size, c.bound, c.seconds
        )?;
        if let Some(b) = &self.ball {
            writeln!(
                f,
                "  robust: Wasserstein-{} ball of radius {} (λ rule {}); the projected values are robust value iteration's",
                b.order,
                b.radius,
                b.lambda.spec()
            )?;
        }
        for p in &self.points {
            writeln!(
                f,
                "  V*{} = {:.10} (+{:.1e}), action {:?}; projected Š_{}: {:.10} (gap {:+.2e})",
                super::solve::fmt_vec(&p.init),
                p.value,
                p.bound,
                p.action,
                self.projected_grid,
                p.projected_value,
                p.projected_gap
            )?;
        }
        Ok(())
    }
}
