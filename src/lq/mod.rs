//! # Linear-quadratic mean-field control: exact solution, exact gradients, policy gradient
//!
//! The model (Carmona, Laurière, Tan 2019, arXiv:1910.04295, §2–3; the tutorial
//! mlauriere/mfrl-tutorial-code, `lq_mfc_policy_gradient.py`): for x ∈ ℝ^d, u ∈ ℝ^k,
//!
//! x_{t+1} = A x_t + Ā x̄_t + B u_t + B̄ ū_t + ε_{t+1} + ε⁰_{t+1},
//! C = E Σ_t γ^t (x_t'Q x_t + x̄_t'Q̄ x̄_t + u_t'R u_t + ū_t'R̄ ū_t),
//!
//! with ε idiosyncratic and ε⁰ common (centred, covariances W and W⁰), x̄ = E[x | ε⁰] the
//! population mean and ū likewise, under linear feedbacks u = −K(x − x̄) − L x̄.
//!
//! With y = x − x̄ and z = x̄ the problem splits in two discounted LQ problems ([`riccati::Part`]):
//!
//! * y_{t+1} = (A − BK) y_t + ε_{t+1}, cost y'(Q + K'RK)y, E y_0 y_0' = Cov(y_0);
//! * z_{t+1} = (A + Ā − (B + B̄)L) z_t + ε⁰_{t+1}, cost z'(Q + Q̄ + L'(R + R̄)L)z,
//!   E z_0 z_0' = Cov(x̄_0) + m m';
//!
//! so C(K, L) = C_y(K) + C_z(L) (the cross terms vanish since E[y | ε⁰] = 0), each solved by its
//! discounted Riccati equation and each evaluated exactly by two discounted Lyapunov equations
//! (see [`riccati`]): C_y(K) = tr(P_K S_eff), ∇C_y(K) = 2[(R + γB'P_K B)K − γB'P_K A] Σ_K, with
//! S_eff = Cov(y_0) + γ/(1 − γ)·W the noise-augmented initial second moment.
//!
//! * [`model`]: [`LqModel`], validated at construction, read from TOML (`kind = "lq"`).
//! * [`riccati`]: Riccati (value iteration + Newton–Hewer, with its residual), Lyapunov, cost,
//!   gradient, the Hessian at the optimum.
//! * [`sim`]: the exact mean-field flow on a common-noise path, the representative agent and N
//!   agents with common noise (seeded [`rand_pcg::Pcg64`]), the exact truncated cost.
//! * [`pg`]: exact gradient descent, the natural gradient, Adam, and the model-free zeroth-order
//!   estimator (Rademacher perturbations, as the tutorial), each returning a curve.
//! * [`cli`]: `mfrl solve --model-file F.toml` for an LQ file and `mfrl lq-gradient`.
//!
//! The linear algebra is hand-written dense code ([`linalg`]: products, LU, the Lyapunov
//! equations in Kronecker form) with faer for the spectra.
//!
//! ## References
//! * R. Carmona, M. Laurière, Z. Tan (2019), *Linear-quadratic mean-field reinforcement
//!   learning: convergence of policy gradient methods*, arXiv:1910.04295.
//! * M. Fazel, R. Ge, S. Kakade, M. Mesbahi (2018), *Global convergence of policy gradient
//!   methods for the linear quadratic regulator*, ICML (Lemmas 1, 11; Theorems 4, 7).
//! * G. Hewer (1971), *An iterative technique for the computation of the steady state gains for
//!   the discrete optimal regulator*, IEEE TAC 16(4).
//! * proofs/lq.md: the derivations and what was measured.

pub mod cli;
pub mod env;
pub mod linalg;
pub mod model;
pub mod pg;
pub mod riccati;
pub mod sim;

use serde::Serialize;

pub use cli::{cli_solve, run_gradient, GradientArgs, GradientReport, LqSolveReport};
pub use linalg::Mat;
pub use model::{is_lq_file, InitLaw, LqModel, LqSpec};
pub use pg::{LqRun, LqSettings, Method};
pub use riccati::{Evaluation, RiccatiSolution, RiccatiStatus};

/// A linear feedback u = −K(x − x̄) − L x̄ (K, L both k × d).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Feedback {
    /// K, on the deviation.
    pub k: Mat,
    /// L, on the mean.
    pub l: Mat,
}

impl Feedback {
    /// K = L = 0.
    pub fn zero(model: &LqModel) -> Self {
        Feedback {
            k: Mat::zeros(model.k(), model.d()),
            l: Mat::zeros(model.k(), model.d()),
        }
    }
}

/// The exact solution: the two Riccati solutions and the optimal cost.
#[derive(Debug, Clone, Serialize)]
pub struct LqSolution {
    /// The deviation's Riccati solution (P, K*).
    pub y: RiccatiSolution,
    /// The mean's Riccati solution (P̃, L*).
    pub z: RiccatiSolution,
    /// C* = tr(P S_eff^y) + tr(P̃ S_eff^z).
    pub cost: f64,
    /// C* from the Lyapunov evaluation of (K*, L*) (an independent route: equal to `cost` at a
    /// solved Riccati equation).
    pub cost_lyapunov: f64,
}

impl LqSolution {
    /// The optimal feedback (K*, L*).
    pub fn feedback(&self) -> Feedback {
        Feedback {
            k: self.y.k.clone(),
            l: self.z.k.clone(),
        }
    }
}

/// Solves both Riccati equations.
pub fn solve(model: &LqModel) -> LqSolution {
    let g = model.gamma();
    let (py, pz) = (model.part_y(), model.part_z());
    let y = riccati::solve_riccati(&py, g);
    let z = riccati::solve_riccati(&pz, g);
    let cost = y.p.dot(&py.s_eff(g)) + z.p.dot(&pz.s_eff(g));
    let cost_lyapunov = riccati::evaluate(&py, g, &y.k).cost + riccati::evaluate(&pz, g, &z.k).cost;
    LqSolution {
        y,
        z,
        cost,
        cost_lyapunov,
    }
}

/// The exact cost and gradient of a feedback (K, L).
#[derive(Debug, Clone, Serialize)]
pub struct CostEval {
    /// C(K, L) (+∞ when either part is unstable).
    pub cost: f64,
    /// The deviation's evaluation (cost C_y, ∇_K C, P_K, Σ_K).
    pub y: Evaluation,
    /// The mean's evaluation (cost C_z, ∇_L C, P̃_L, Σ_L).
    pub z: Evaluation,
}

impl CostEval {
    /// Whether both parts are stable (the cost is finite).
    pub fn stable(&self) -> bool {
        self.y.stable && self.z.stable
    }
}

/// The exact cost and gradients of (K, L) on the mean-field model.
pub fn evaluate(model: &LqModel, fb: &Feedback) -> CostEval {
    let g = model.gamma();
    let y = riccati::evaluate(&model.part_y(), g, &fb.k);
    let z = riccati::evaluate(&model.part_z(), g, &fb.l);
    CostEval {
        cost: y.cost + z.cost,
        y,
        z,
    }
}

/// The exact expected social cost of (K, L) for N agents (proofs/lq.md, "N agents"):
/// J^N = C(K, L) + tr((P̃_L − P_K)(Cov(y_0) + γ/(1 − γ)·W))/N.
pub fn cost_n_agents(model: &LqModel, fb: &Feedback, n: usize) -> f64 {
    let g = model.gamma();
    let (py, pz) = model.parts_n_agents(n);
    riccati::evaluate(&py, g, &fb.k).cost + riccati::evaluate(&pz, g, &fb.l).cost
}
