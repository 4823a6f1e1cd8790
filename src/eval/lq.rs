//! The harness's one score of a policy on a linear-quadratic problem ([`crate::lq`]), whatever
//! learned it: a policy of the flow view (state (z, vech S), action (K, v), see
//! [`crate::lq::env`]) is
//!
//! 1. **rolled out** on P common-noise paths of the exact mean-field flow (S_t exact, z_t driven
//!    by sampled z_0 and ε⁰; horizon H with γ^H ≤ 10⁻¹²), beside the optimum (K*, L*) on the same
//!    noise: the policy's H-step cost is estimated as C*_H + mean(J^π − J^*) (C*_H the optimum's
//!    exact truncated cost, [`crate::lq::sim::truncated_cost`]), a control variate that removes
//!    the common noise shared by both, with its standard error over the paths;
//! 2. **linearised** on the states it visited: K̂ = the mean of its K outputs, and
//!    v ≈ −L̂z + c by least squares; the largest deviation of its actions from (K̂, −L̂z + c) is
//!    the fit's residual. A policy whose residual and intercept are at round-off (≤ 10⁻⁹ of its
//!    scale) is **linear**: its cost is C(K̂, L̂), exact (the Lyapunov evaluation, paper §3);
//!    otherwise its cost is the Monte-Carlo estimate of 1, and C(K̂, L̂) is reported beside it.
//!    A linear policy's (K̂, L̂) is then read off exactly: K̂ at z = 0, −L̂'s columns as the change of
//!    v from z = 0 to z = e_i.
//!
//! Scores: `k_error` = ‖K̂ − K*‖_F, `l_error` = ‖L̂ − L*‖_F, the cost gap C^π − C* (the policy gap
//! V* − V^π with V = −C) and its relative C^π/C* − 1, with standard error 0 when exact.

use rand::SeedableRng;
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

use crate::error::Result;
use crate::lq::env::{
    draw_initial_mean, pack_state, unpack_action, FlowStep, LinearPolicy, LqReference,
};
use crate::lq::linalg::Mat;
use crate::lq::model::LqModel;
use crate::lq::Feedback;
use crate::model::{Feedback as Fb, Policy};

/// The score of one policy on an LQ problem (see the module docs).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct LqScore {
    /// C*.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub optimal_cost: f64,
    /// K̂ (row-major, k × d).
    #[serde(deserialize_with = "super::vec_f64_or_nan")]
    pub k: Vec<f64>,
    /// L̂ (row-major, k × d).
    #[serde(deserialize_with = "super::vec_f64_or_nan")]
    pub l: Vec<f64>,
    /// The fit's intercept c (k).
    #[serde(deserialize_with = "super::vec_f64_or_nan")]
    pub intercept: Vec<f64>,
    /// The largest |action − (K̂, −L̂z + c)| over the visited states (null when not finite).
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub fit_residual: f64,
    /// Whether the policy is linear (residual and intercept at round-off): then its cost is exact.
    pub linear: bool,
    /// ‖K̂ − K*‖_F.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub k_error: f64,
    /// ‖L̂ − L*‖_F.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub l_error: f64,
    /// C(K̂, L̂), exact (null when (K̂, L̂) is not stabilising: +∞).
    pub linearised_cost: Option<f64>,
    /// The policy's cost: C(K̂, L̂) when linear, the Monte-Carlo estimate otherwise (null: +∞).
    pub cost: Option<f64>,
    /// Its standard error (0 when exact; null when the cost is +∞).
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub cost_std_error: f64,
    /// Whether `cost` is exact.
    pub exact: bool,
    /// The Monte-Carlo estimate of the policy's H-step cost (always computed: for a linear policy
    /// an independent check of the exact value; null when not finite).
    pub mc_cost: Option<f64>,
    /// Its standard error over the paths (null when not finite).
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub mc_std_error: f64,
    /// Paths P.
    pub mc_paths: usize,
    /// Horizon H.
    pub horizon: usize,
}

fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// The policy's action at a packed flow state, as a vector.
fn action(policy: &dyn Policy, m: &[f64]) -> Vec<f64> {
    match policy.feedback(m) {
        Fb::Vector(a) => a,
        Fb::Index(_) => Vec::new(),
    }
}

/// Scores `policy` on `model` against `reference` with `paths` Monte-Carlo paths from `seed`.
pub fn score(
    model: &LqModel,
    reference: &LqReference,
    policy: &dyn Policy,
    paths: usize,
    seed: u64,
) -> Result<LqScore> {
    let (d, k) = (model.d(), model.k());
    let g = model.gamma();
    let sol = &reference.solution;
    let opt = sol.feedback();
    let horizon = ((1e-12f64).ln() / g.ln()).ceil() as usize;
    let step = FlowStep::new(model);
    let f_z0 = model.init_common_cov().psd_sqrt();
    let optimal = LinearPolicy { fb: opt.clone() };
    let want = k * (d + 1);
    let mut visited: Vec<(Vec<f64>, Vec<f64>)> = Vec::new();
    let mut diffs = Vec::with_capacity(paths);
    let mut bad_action = None;
    for p in 0..paths {
        let mut rng = Pcg64::seed_from_u64(crate::model::stream_seed(&[seed, p as u64]));
        let z0 = draw_initial_mean(model, &f_z0, &mut rng);
        let noise: Vec<Vec<f64>> = (0..horizon)
            .map(|_| step.draw_common_noise(&mut rng))
            .collect();
        let mut j = [0.0f64; 2];
        for (w, pol) in [policy, &optimal as &dyn Policy].into_iter().enumerate() {
            let (mut z, mut s) = (z0.clone(), model.init_cov().clone());
            let mut disc = 1.0;
            for e0 in &noise {
                let m = pack_state(&z, &s);
                let a = action(pol, &m);
                if a.len() != want {
                    bad_action = Some(a.len());
                    break;
                }
                let (kk, v) = unpack_action(&a, k, d);
                j[w] += disc * step.stage_cost(&z, &s, &kk, &v);
                disc *= g;
                if w == 0 {
                    visited.push((z.clone(), a.clone()));
                }
                let (zn, sn) = step.step(&z, &s, &kk, &v, e0);
                z = zn;
                s = sn;
                if !j[w].is_finite() {
                    break;
                }
            }
        }
        diffs.push(j[0] - j[1]);
    }
    if let Some(n) = bad_action {
        return Err(crate::error::Error::range(
            "policy action length",
            n,
            format!("k(d + 1) = {want}: the entries of K, then v"),
        ));
    }
    let (mean, se) = crate::exact::reference::mean_and_se(&diffs);
    let mc = crate::lq::sim::truncated_cost(model, &opt, horizon) + mean;
    // the linearisation: K̂ the mean K, (−L̂, c) by least squares of v on (z, 1)
    let nv = visited.len().max(1) as f64;
    let mut khat = vec![0.0; k * d];
    for (_, a) in &visited {
        for (x, y) in khat.iter_mut().zip(a) {
            *x += y / nv;
        }
    }
    let p = d + 1;
    let mut xtx = Mat::zeros(p, p);
    let mut xtv = Mat::zeros(p, k);
    for (z, a) in &visited {
        let row: Vec<f64> = z.iter().copied().chain(std::iter::once(1.0)).collect();
        for i in 0..p {
            for jj in 0..p {
                xtx.data[i * p + jj] += row[i] * row[jj];
            }
            for c in 0..k {
                xtv.data[i * k + c] += row[i] * a[k * d + c];
            }
        }
    }
    let beta = xtx.solve(&xtv).unwrap_or_else(|| Mat::zeros(p, k));
    // v = Σ_j β[j, c] z_j + β[d, c] = −(L̂ z)_c + c_c
    let lhat = Mat::from_fn(k, d, |c, j| -beta.at(j, c));
    let intercept: Vec<f64> = (0..k).map(|c| beta.at(d, c)).collect();
    let khat = Mat::from_vec(k, d, khat);
    let mut resid = 0.0f64;
    let mut scale = 0.0f64;
    for (z, a) in &visited {
        for (ai, ki) in a.iter().zip(&khat.data) {
            resid = resid.max((ai - ki).abs());
        }
        for c in 0..k {
            let fit = -(0..d).map(|j| lhat.at(c, j) * z[j]).sum::<f64>() + intercept[c];
            resid = resid.max((a[k * d + c] - fit).abs());
        }
        scale = a.iter().chain(z).fold(scale, |s, v| s.max(v.abs()));
    }
    if !resid.is_finite() {
        resid = f64::INFINITY;
    }
    let tol = 1e-9 * (1.0 + scale);
    let linear = resid <= tol && intercept.iter().all(|c| c.abs() <= tol);
    // a linear policy's feedback read off exactly: K at z = 0, and −L's columns as the change of
    // v from z = 0 to z = e_i (with S = S_0): the same bits as its (K, L), free of the fit's
    // round-off
    let (khat, lhat) = if linear {
        let s0 = model.init_cov();
        let a0 = action(policy, &pack_state(&vec![0.0; d], s0));
        let kx = Mat::from_vec(k, d, a0[..k * d].to_vec());
        let mut lx = Mat::zeros(k, d);
        for j in 0..d {
            let mut e = vec![0.0; d];
            e[j] = 1.0;
            let a = action(policy, &pack_state(&e, s0));
            for c in 0..k {
                lx.data[c * d + j] = -(a[k * d + c] - a0[k * d + c]);
            }
        }
        (kx, lx)
    } else {
        (khat, lhat)
    };
    let lin = Feedback {
        k: khat.clone(),
        l: lhat.clone(),
    };
    let lin_cost = crate::lq::evaluate(model, &lin).cost;
    let (cost, cost_se, exact) = if linear {
        (lin_cost, 0.0, true)
    } else {
        (mc, se, false)
    };
    Ok(LqScore {
        optimal_cost: sol.cost,
        k: khat.data.clone(),
        l: lhat.data.clone(),
        intercept,
        fit_residual: resid,
        linear,
        k_error: khat.sub(&opt.k).norm_fro(),
        l_error: lhat.sub(&opt.l).norm_fro(),
        linearised_cost: finite(lin_cost),
        cost: finite(cost),
        cost_std_error: if cost.is_finite() { cost_se } else { f64::NAN },
        exact,
        mc_cost: finite(mc),
        mc_std_error: se,
        mc_paths: paths,
        horizon,
    })
}
