//! The constants of assumptions (A1)–(A3) and (B), each labelled `certified` (a proof in proofs/
//! and a test) or `estimated` (with how).
//!
//! * **L_f̃** and **L_Φ** (A1). When Φ^{ã,e} and f̃(·, ã) are polynomials of degree ≤ 2 in μ
//!   ([`MeanFieldModel::is_quadratic`]; for the cyber model the Euler step μ + Δt μR(μ) with R affine),
//!   their Jacobians are affine in μ, so the operator norm of the Jacobian restricted to the tangent
//!   space T = {Σv = 0} is a convex function of μ and is largest at a vertex of the simplex. The
//!   Jacobian at a vertex is computed by central differences along an orthonormal basis of T, which
//!   are exact for a quadratic map up to rounding (the third derivative vanishes). With common noise,
//!   L_Φ = max_ã Σ_e p_e max_vertex ‖J_{ã,e}‖, which gives the expectation form of (A1) and the
//!   recursion of L_V below. Otherwise the same numbers are labelled `estimated`.
//!   A model that is not quadratic may bound them itself ([`MeanFieldModel::lipschitz_bounds`]:
//!   a declared model by interval arithmetic on its formulas' derivatives over a box cover of the
//!   simplex, proofs/theorem2.md T9), certified where that bound is finite.
//! * **L_V** (A2): L_f̃/(1 − γL_Φ) when γL_Φ < 1 (for any control sequence adapted to the noise the
//!   two flows separate by at most L_Φ^t in expectation; certified when L_f̃ and L_Φ are); else
//!   estimated by finite differences of the reference V.
//! * **ε_S** (A3): exact, [`crate::simplex::covering_radius`].
//! * **K_A** (B): measured from the reference Q on Š.

use serde::{Deserialize, Serialize};

pub use crate::model::linalg::{spectral_norm, tangent_basis};
use crate::model::MeanFieldModel;
use crate::simplex::MAX_STATES;

/// Whether a constant is proved or measured.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ConstantLabel {
    /// An upper bound with a proof in proofs/ and a test.
    Certified,
    /// A measurement (no proof that it bounds the true constant).
    Estimated,
}

/// A constant with its label.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Constant {
    /// Its value.
    pub value: f64,
    /// Certified or estimated.
    pub label: ConstantLabel,
    /// How it was obtained.
    pub how: String,
}

impl Constant {
    /// A constant labelled certified when `certified`.
    pub fn new(value: f64, certified: bool, how: impl Into<String>) -> Self {
        Constant {
            value,
            label: if certified {
                ConstantLabel::Certified
            } else {
                ConstantLabel::Estimated
            },
            how: how.into(),
        }
    }
    /// Whether it is certified.
    pub fn certified(&self) -> bool {
        self.label == ConstantLabel::Certified
    }
}

fn vertex(d: usize, k: usize) -> Vec<f64> {
    let mut v = vec![0.0; d];
    v[k] = 1.0;
    v
}

/// Per (ã, e), row-major |Ã| × K: max over the vertices of ‖DΦ^{ã,e}|_T‖₂ by central differences
/// (the Lipschitz constant of Φ^{ã,e} when Φ is quadratic, T1; an estimate otherwise).
pub fn outcome_lipschitz_phi<M: MeanFieldModel + ?Sized>(model: &M) -> Vec<f64> {
    let d = model.n_states();
    let basis = tangent_basis(d);
    let h = 1e-3;
    let k = model.noise_probs().len();
    let mut out = Vec::with_capacity(model.n_feedbacks() * k);
    let (mut plus, mut minus) = ([0.0; MAX_STATES], [0.0; MAX_STATES]);
    for j in 0..model.n_feedbacks() {
        for e in 0..k {
            let mut worst: f64 = 0.0;
            for v in 0..d {
                let mu = vertex(d, v);
                // Jacobian times basis: d × (d−1), column c = (Φ(μ + h b_c) − Φ(μ − h b_c))/2h.
                let mut jac = vec![0.0; d * (d - 1)];
                for (c, b) in basis.iter().enumerate() {
                    let up: Vec<f64> = mu.iter().zip(b).map(|(m, x)| m + h * x).collect();
                    let dn: Vec<f64> = mu.iter().zip(b).map(|(m, x)| m - h * x).collect();
                    model.step(&up, j, e, &mut plus[..d]);
                    model.step(&dn, j, e, &mut minus[..d]);
                    for r in 0..d {
                        jac[r * (d - 1) + c] = (plus[r] - minus[r]) / (2.0 * h);
                    }
                }
                worst = worst.max(spectral_norm(&jac, d, d - 1));
            }
            out.push(worst);
        }
    }
    out
}

/// L_Φ (see the module docs).
pub fn lipschitz_phi<M: MeanFieldModel + ?Sized>(model: &M) -> Constant {
    if !model.is_quadratic() {
        if let Some(b) = model.lipschitz_bounds() {
            return Constant::new(b.phi, b.phi_certified, b.phi_how);
        }
    }
    let l = outcome_lipschitz_phi(model);
    let probs = model.noise_probs();
    let mut best: f64 = 0.0;
    for row in l.chunks(probs.len()) {
        let mut acc = 0.0;
        for (p, worst) in probs.iter().zip(row) {
            acc += p * worst;
        }
        best = best.max(acc);
    }
    Constant::new(
        best,
        model.is_quadratic(),
        "max over ã of Σ_e p_e max over vertices of ‖DΦ|_T‖₂ (central differences, exact for quadratic Φ)",
    )
}

/// L_Φ^B of the robust problem (proofs/robust.md R9): the worst law of the ball in place of p̂,
/// max over ã of sup_{p ∈ B} Σ_e p_e L_{ã,e} = max_ã −W(−L_{ã,·}) (the exact dual, R2) for the
/// exact λ rule, and max over (ã, e) of L_{ã,e} for a λ grid (whose operator is 1-Lipschitz only
/// in the sup over outcomes). Radius 0 is [`lipschitz_phi`]. A model that is not quadratic and
/// bounds only the expectation (interval arithmetic, T9) gets the certified but loose
/// L_Φ/min_e p_e ≥ max_{ã,e} L_{ã,e} (infinite when an outcome has probability 0).
pub fn lipschitz_phi_robust<M: MeanFieldModel + ?Sized>(
    model: &M,
    ball: &crate::exact::robust::Ambiguity,
) -> Constant {
    use crate::exact::robust::{worst_case_dual, LambdaRule};
    if ball.is_nominal() {
        return lipschitz_phi(model);
    }
    let probs = model.noise_probs();
    // per (ã, e): the declared model's proved interval bounds, else the vertex argument (T1)
    let mut how_outcomes = None;
    if !model.is_quadratic() {
        if let Some(b) = model.lipschitz_bounds() {
            match b.phi_outcomes {
                Some(l) => how_outcomes = Some((l, b.phi_how)),
                None => {
                    // an estimate of the expectation only: every outcome's constant is at most
                    // L_Φ/min_e p_e (an estimate too, labelled so)
                    let pmin = probs.iter().cloned().fold(f64::INFINITY, f64::min);
                    return Constant::new(
                        if pmin > 0.0 { b.phi / pmin } else { f64::INFINITY },
                        false,
                        format!(
                            "L_Φ/min_e p_e ≥ max over (ã, e) of L_{{ã,e}}, with L_Φ: {} (the bound is on the expectation only)",
                            b.phi_how
                        ),
                    );
                }
            }
        }
    }
    let declared = how_outcomes.is_some();
    let (l, outcomes_how) = how_outcomes.unwrap_or_else(|| {
        (
            outcome_lipschitz_phi(model),
            "max over vertices of ‖DΦ^{ã,e}|_T‖₂ (central differences, exact for quadratic Φ)"
                .to_string(),
        )
    });
    let (cost, budget) = (ball.cost(), ball.budget());
    let mut best: f64 = 0.0;
    let mut neg = vec![0.0; probs.len()];
    for row in l.chunks(probs.len()) {
        let v = match &ball.lambda {
            LambdaRule::Exact => {
                for (n, x) in neg.iter_mut().zip(row) {
                    *n = -x;
                }
                -worst_case_dual(probs, &neg, &cost, budget).0
            }
            LambdaRule::Grid(_) => row.iter().cloned().fold(0.0, f64::max),
        };
        best = best.max(v);
    }
    // +∞ (an outcome whose bound is unbounded, which a nominal law of probability 0 leaves out of
    // L_Φ but a ball can weigh) is no bound: labelled estimated, as the expectation-only case is
    Constant::new(
        best,
        (model.is_quadratic() || declared) && best.is_finite(),
        match &ball.lambda {
            LambdaRule::Exact => format!("max over ã of sup over the ball of Σ_e p_e L_{{ã,e}} (the exact dual), L_{{ã,e}}: {outcomes_how}"),
            LambdaRule::Grid(_) => format!("max over (ã, e) of L_{{ã,e}} (a λ grid: the sup over every law), L_{{ã,e}}: {outcomes_how}"),
        },
    )
}

/// L_f̃ (see the module docs).
pub fn lipschitz_f<M: MeanFieldModel + ?Sized>(model: &M) -> Constant {
    if !model.is_quadratic() {
        if let Some(b) = model.lipschitz_bounds() {
            return Constant::new(b.f, b.f_certified, b.f_how);
        }
    }
    let d = model.n_states();
    let basis = tangent_basis(d);
    let h = 1e-3;
    let mut best: f64 = 0.0;
    for j in 0..model.n_feedbacks() {
        for k in 0..d {
            let mu = vertex(d, k);
            let g2: f64 = basis
                .iter()
                .map(|b| {
                    let up: Vec<f64> = mu.iter().zip(b).map(|(m, v)| m + h * v).collect();
                    let dn: Vec<f64> = mu.iter().zip(b).map(|(m, v)| m - h * v).collect();
                    let gd = (model.reward(&up, j) - model.reward(&dn, j)) / (2.0 * h);
                    gd * gd
                })
                .sum();
            best = best.max(g2.sqrt());
        }
    }
    Constant::new(
        best,
        model.is_quadratic(),
        "max over ã and vertices of ‖∇f̃|_T‖₂ (central differences, exact for quadratic f̃)",
    )
}

/// L_V: certified L_f̃/(1 − γL_Φ) when γL_Φ < 1 and both are certified; otherwise `estimate` (a
/// finite-difference estimate from the reference V, supplied by the caller).
pub fn lipschitz_v(
    gamma: f64,
    lf: &Constant,
    lphi: &Constant,
    estimate: impl FnOnce() -> f64,
) -> Constant {
    if gamma * lphi.value < 1.0 {
        Constant::new(
            lf.value / (1.0 - gamma * lphi.value),
            lf.certified() && lphi.certified(),
            "L_f̃/(1 − γL_Φ)",
        )
    } else {
        Constant::new(
            estimate(),
            false,
            format!(
                "γL_Φ = {:.4} ≥ 1: max |V(μ+δv) − V(μ)|/δ over random μ, unit tangent v, δ = 1e-3, of the reference V",
                gamma * lphi.value
            ),
        )
    }
}

/// The constants of Theorem 2, by name (serialised under the names reports print: `L_f`,
/// `L_Phi`, `L_V`, `eps_S`, `gamma`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Constants {
    /// L_f̃ (A1).
    #[serde(rename = "L_f")]
    pub l_f: Constant,
    /// L_Φ (A1).
    #[serde(rename = "L_Phi")]
    pub l_phi: Constant,
    /// L_V (A2).
    #[serde(rename = "L_V")]
    pub l_v: Constant,
    /// ε_S (A3).
    #[serde(rename = "eps_S")]
    pub eps_s: Constant,
    /// γ.
    pub gamma: Constant,
}

impl Constants {
    /// Every constant with its printed name.
    pub fn all(&self) -> [(&'static str, &Constant); 5] {
        [
            ("L_f", &self.l_f),
            ("L_Phi", &self.l_phi),
            ("L_V", &self.l_v),
            ("eps_S", &self.eps_s),
            ("gamma", &self.gamma),
        ]
    }

    /// Whether every constant is certified.
    pub fn all_certified(&self) -> bool {
        self.all().iter().all(|(_, c)| c.certified())
    }
}
