//! The ergodic reference solver of the swarm example (paper §4, Example 2): the discrete ergodic
//! mean-field control problem on the torus, solved two independent ways, each judged by the same
//! a-posteriori checks.
//!
//! With the density m and the flux w = a·m on the periodic grid x_i = i·h, h = 1/N:
//!
//! maximise J_h = h Σ_i [−w_i²/(2m_i) + φ_i m_i − m_i ln m_i]
//! subject to (σ²/2) D₂m − D₁w = 0 (stationary Fokker–Planck), h Σ m_i = 1,
//!
//! which is concave in (m, w) (the perspective w²/m is jointly convex; −m ln m strictly concave),
//! so its KKT system has one solution. Centred D₁ is second order; the upwind split w = w⁺ − w⁻,
//! w^± ≥ 0, face flux w⁺_i − w⁻_{i+1}, kinetic term ((w⁺)² + (w⁻)²)/(2m), is monotone and first order
//! (Briceño-Arias, Kalise & Silva, SIAM J. Control Optim. 56(2), 2018).
//!
//! **Flux form.** The divergence (σ²/2)D₂m − D₁w at node i is (F_{i+½} − F_{i−½})/h with the face
//! flux F_{i+½} = (σ²/2)(m_{i+1} − m_i)/h − (w_{i+1} + w_i)/2 (centred), so stationarity is
//! F_{i+½} = c for every face, with one free constant c (the net flux around the torus). Both
//! solvers use these N first-order rows instead of N − 1 second-order ones: their conditioning grows
//! like N instead of N², which is what made the conic program fail silently from N = 4096 on
//! (proofs/swarm_ergodic.md S5, with the evidence; [`ConicForm::Laplacian`] keeps the old rows for it).
//!
//! * **Conic program** ([`ErgodicMethod::Conic`], clarabel): the kinetic term is a rotated
//!   second-order cone 2 s_i m_i ≥ w_i², the entropy an exponential cone (t_i, m_i, 1) ∈ K_exp, the
//!   flux rows and the mass a zero cone. The duals of the flux rows are the face gradients
//!   p_{i+½} = (u_{i+1} − u_i)/h of the value function and the dual of the mass row is the HJB
//!   constant λ (proofs/swarm_ergodic.md S2, S6).
//! * **Newton** ([`ErgodicMethod::Newton`], centred scheme): Newton's method on the discrete
//!   optimality system in the unknowns ℓ = ln m, p, λ, c: the HJB equation
//!   ½a_i² + (σ²/2)(p_{i+½} − p_{i−½})/h + φ_i − ℓ_i − 1 = λ with a_i = (p_{i+½} + p_{i−½})/2, the
//!   flux rows with w = a·m, the mass, and Σp = 0 (u periodic). The Jacobian is cyclic banded with
//!   two dense rows and columns; each step is one sparse LU (faer), O(N). Grid sequencing: solved
//!   from a flat start at N = 64 (damped), then interpolated to the finer grid, a few steps each.
//!
//! **A-posteriori checks** ([`crate::metrics::ergodic_checks`], computed from (m, w, p, λ) alone):
//! the Fokker–Planck rows, the HJB equation, the control a = w/m against the value function's
//! gradient, the mass and positivity, each against a tolerance scaled to N. They decide the status:
//! a solver that stops with Solved but fails a check is reported inaccurate, with the check named.

use std::time::Instant;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SupportedConeT};
use serde::{Deserialize, Serialize};

use crate::error::{check_positive, Error, Result};
use crate::metrics::{ergodic_checks, Check};
use crate::model::swarm::{ergodic_control, ergodic_density, phi, J_STAR};

/// The discretisation of the drift term.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum ErgodicScheme {
    /// Centred differences (second order, default).
    #[default]
    Centred,
    /// The monotone upwind split (first order).
    Upwind,
}

impl ErgodicScheme {
    /// Parses "centred" (or "centered") and "upwind".
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "centred" | "centered" => Ok(ErgodicScheme::Centred),
            "upwind" => Ok(ErgodicScheme::Upwind),
            _ => Err(Error::unknown("scheme", s, "centred, upwind")),
        }
    }
}

/// Which solver.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum ErgodicMethod {
    /// The convex conic program (clarabel), both schemes.
    #[default]
    Conic,
    /// Newton's method on the optimality system (centred scheme).
    Newton,
}

impl ErgodicMethod {
    /// Parses "conic" or "newton".
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "conic" => Ok(ErgodicMethod::Conic),
            "newton" => Ok(ErgodicMethod::Newton),
            _ => Err(Error::unknown("method", s, "conic, newton")),
        }
    }
}

/// The rows of the conic program's Fokker–Planck constraint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum ConicForm {
    /// N first-order flux rows F_{i+½} = c (default).
    #[default]
    Flux,
    /// N − 1 second-order rows (σ²/2)D₂m − D₁w = 0 scaled by h² (the first version: wrong from
    /// N = 4096 on; kept for the evidence of proofs/swarm_ergodic.md S5).
    Laplacian,
}

/// The largest N each method accepts (verified: second order to N = 65 536 for the conic program,
/// proofs/swarm_ergodic.md S5; Newton to 2²⁰, above which the sparse LU's memory passes 1 GB).
pub const MAX_N_CONIC: usize = 65_536;
/// See [`MAX_N_CONIC`].
pub const MAX_N_NEWTON: usize = 1 << 20;

/// What the ergodic solve reports.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ErgodicReport {
    /// "Solved" when every a-posteriori check holds (whatever the solver said: see `solver_status`); otherwise
    /// "Inaccurate (solver status; failed: check, …)".
    pub status: String,
    /// The solver's own status (clarabel's, or Newton's: Solved, MaxIterations, Failed).
    pub solver_status: String,
    /// Whether every a-posteriori check holds.
    pub accurate: bool,
    /// The a-posteriori checks, by name.
    pub checks: std::collections::BTreeMap<String, Check>,
    /// Which solver.
    pub method: ErgodicMethod,
    /// Iterations (interior-point or Newton, all levels).
    pub iterations: u32,
    /// Seconds (setup and solve).
    pub seconds: f64,
    /// J_h, the discrete optimal long-run average reward (the objective at (m, w)).
    pub value: f64,
    /// The HJB constant λ (the mass row's dual; = J_h − 1 at the optimum).
    pub hjb_constant: f64,
    /// The conic program's primal objective (−J_h); NaN for Newton.
    pub primal_objective: f64,
    /// The conic program's dual objective; NaN for Newton.
    pub dual_objective: f64,
    /// |primal − dual| (conic), or |J_h − (λ + 1)| (Newton: the same envelope identity).
    pub duality_gap: f64,
    /// max_i |m_i − μ(x_i)| against the explicit density (meaningful for σ = 1).
    pub max_err_m: f64,
    /// max_i |a_i − 2π cos(2πx_i)| for a = w/m.
    pub max_err_a: f64,
    /// J_h − J*, J* = ln I₀(2).
    pub value_err: f64,
    /// N.
    pub n: usize,
    /// The scheme.
    pub scheme: ErgodicScheme,
    /// The grid points.
    pub x: Vec<f64>,
    /// The density m.
    pub m: Vec<f64>,
    /// The control a = w/m.
    pub a: Vec<f64>,
    /// The value function's face gradients p_{i+½} (the flux rows' duals; empty for upwind).
    pub p: Vec<f64>,
}

impl ErgodicReport {
    /// A warning when a check fails: the report's answer is not to be trusted.
    pub fn accuracy_warning(&self) -> Option<String> {
        (!self.accurate).then(|| {
            format!(
                "warning: the ergodic solution at N = {} is inaccurate: {}",
                self.n, self.status
            )
        })
    }
}

/// Solves the ergodic problem on N points with diffusion σ by the conic program.
pub fn solve_ergodic(n: usize, sigma: f64, scheme: ErgodicScheme) -> Result<ErgodicReport> {
    solve_ergodic_with(n, sigma, scheme, ErgodicMethod::Conic)
}

/// Solves the ergodic problem with the chosen method.
pub fn solve_ergodic_with(
    n: usize,
    sigma: f64,
    scheme: ErgodicScheme,
    method: ErgodicMethod,
) -> Result<ErgodicReport> {
    check_args(n, sigma, scheme, method)?;
    match method {
        ErgodicMethod::Conic => solve_conic(n, sigma, scheme, ConicForm::Flux),
        ErgodicMethod::Newton => crate::exact::ergodic_newton::solve(n, sigma),
    }
}

fn check_args(n: usize, sigma: f64, scheme: ErgodicScheme, method: ErgodicMethod) -> Result<()> {
    let max = match method {
        ErgodicMethod::Conic => MAX_N_CONIC,
        ErgodicMethod::Newton => MAX_N_NEWTON,
    };
    if !(3..=max).contains(&n) {
        return Err(Error::range(
            "grid",
            n,
            format!("3 ≤ N ≤ {max} for the {method:?} method"),
        ));
    }
    check_positive("sigma", sigma)?;
    if method == ErgodicMethod::Newton && scheme == ErgodicScheme::Upwind {
        return Err(Error::unknown(
            "method",
            "newton with the upwind scheme",
            "conic for the upwind scheme (its optimality system is not smooth); newton solves the centred scheme",
        ));
    }
    crate::resources::check_memory(
        "grid",
        n,
        n as u64
            * if method == ErgodicMethod::Conic {
                12_000
            } else {
                1_000
            },
        "the solver's factorisation",
    )
}

/// The objective J_h = h Σ [−k_i + φ_i m_i − m_i ln m_i] at the density `m` with kinetic terms
/// `kinetic` (k_i = w_i²/(2m_i) for the centred scheme, ((w⁺_i)² + (w⁻_i)²)/(2m_i) for the upwind
/// split, where w⁺_i and w⁻_i feed different faces and may both be positive).
pub fn objective(m: &[f64], kinetic: &[f64]) -> f64 {
    let h = 1.0 / m.len() as f64;
    h * m
        .iter()
        .zip(kinetic)
        .enumerate()
        .map(|(i, (&mi, &ki))| {
            let ent = if mi > 0.0 { mi * mi.ln() } else { 0.0 };
            -ki + phi(i as f64 * h) * mi - ent
        })
        .sum::<f64>()
}

/// Assembles a report from a solver's raw answer, running the checks.
#[allow(clippy::too_many_arguments)]
pub(crate) fn finish(
    n: usize,
    sigma: f64,
    scheme: ErgodicScheme,
    method: ErgodicMethod,
    solver_status: String,
    iterations: u32,
    start: Instant,
    m: Vec<f64>,
    w: Vec<f64>,
    kinetic: Vec<f64>,
    face_flux: Vec<f64>,
    p: Vec<f64>,
    lambda: f64,
    objectives: (f64, f64),
) -> ErgodicReport {
    let h = 1.0 / n as f64;
    let x: Vec<f64> = (0..n).map(|i| i as f64 * h).collect();
    let a: Vec<f64> = m.iter().zip(&w).map(|(mi, wi)| wi / mi).collect();
    let value = objective(&m, &kinetic);
    let checks = ergodic_checks(sigma, &m, &face_flux, &w, &p, lambda, value);
    let failed: Vec<&str> = checks
        .iter()
        .filter(|(_, c)| !c.ok)
        .map(|(k, _)| k.as_str())
        .collect();
    let accurate =
        failed.is_empty() && solver_status != "Failed" && !solver_status.starts_with("Setup");
    let status = if accurate {
        "Solved".to_string()
    } else {
        format!(
            "Inaccurate ({solver_status}; failed: {})",
            failed.join(", ")
        )
    };
    let max_err_m = crate::bellman::nan_max((0..n).map(|i| (m[i] - ergodic_density(x[i])).abs()));
    let max_err_a = crate::bellman::nan_max((0..n).map(|i| (a[i] - ergodic_control(x[i])).abs()));
    let (primal, dual) = objectives;
    ErgodicReport {
        status,
        solver_status,
        accurate,
        checks,
        method,
        iterations,
        seconds: start.elapsed().as_secs_f64(),
        value,
        hjb_constant: lambda,
        primal_objective: primal,
        dual_objective: dual,
        duality_gap: if primal.is_nan() {
            (value - (lambda + 1.0)).abs()
        } else {
            (primal - dual).abs()
        },
        max_err_m,
        max_err_a,
        value_err: value - J_STAR,
        n,
        scheme,
        x,
        m,
        a,
        p,
    }
}

/// The conic program (see the module docs) with the chosen Fokker–Planck rows.
pub fn solve_conic(
    n: usize,
    sigma: f64,
    scheme: ErgodicScheme,
    form: ConicForm,
) -> Result<ErgodicReport> {
    check_args(n, sigma, scheme, ErgodicMethod::Conic)?;
    let start = Instant::now();
    let h = 1.0 / n as f64;
    let nv = match scheme {
        ErgodicScheme::Centred => 4,
        ErgodicScheme::Upwind => 5,
    };
    // Variable indices.
    let m = |i: usize| nv * (i % n);
    let w = |i: usize| nv * (i % n) + 1; // centred: w; upwind: w⁺
    let wm = |i: usize| nv * (i % n) + 2; // upwind only: w⁻
    let s = |i: usize| nv * (i % n) + nv - 2;
    let t = |i: usize| nv * (i % n) + nv - 1;
    let cvar = nv * n; // the flux constant c (flux form)
    let nx = nv * n + usize::from(form == ConicForm::Flux);
    let mut q = vec![0.0; nx];
    for i in 0..n {
        q[s(i)] = h;
        q[m(i)] = -h * phi(i as f64 * h);
        q[t(i)] = -h;
    }
    let (mut ri, mut ci, mut vi) = (Vec::new(), Vec::new(), Vec::new());
    let mut b = Vec::new();
    let mut row = 0usize;
    let mut push = |r: usize, c: usize, v: f64| {
        ri.push(r);
        ci.push(c);
        vi.push(v);
    };
    let dcoef = 0.5 * sigma * sigma;
    match form {
        ConicForm::Flux => {
            // face i+½, scaled by h: (σ²/2)(m_{i+1} − m_i) − h·(face flux of w) − h·c = 0
            for i in 0..n {
                push(row, m(i + 1), dcoef);
                push(row, m(i), -dcoef);
                match scheme {
                    ErgodicScheme::Centred => {
                        push(row, w(i + 1), -h / 2.0);
                        push(row, w(i), -h / 2.0);
                    }
                    ErgodicScheme::Upwind => {
                        push(row, w(i), -h);
                        push(row, wm(i + 1), h);
                    }
                }
                push(row, cvar, -h);
                b.push(0.0);
                row += 1;
            }
        }
        ConicForm::Laplacian => {
            // node i, scaled by h²: (σ²/2)(m_{i+1} − 2m_i + m_{i−1}) − h²·D₁w = 0 (one redundant row
            // dropped)
            for i in 0..n - 1 {
                push(row, m(i + 1), dcoef);
                push(row, m(i), -2.0 * dcoef);
                push(row, m(i + n - 1), dcoef);
                match scheme {
                    ErgodicScheme::Centred => {
                        push(row, w(i + 1), -h / 2.0);
                        push(row, w(i + n - 1), h / 2.0);
                    }
                    ErgodicScheme::Upwind => {
                        push(row, w(i), -h);
                        push(row, wm(i + 1), h);
                        push(row, w(i + n - 1), h);
                        push(row, wm(i), -h);
                    }
                }
                b.push(0.0);
                row += 1;
            }
        }
    }
    let fp_rows = row;
    let mass_row = row;
    for i in 0..n {
        push(row, m(i), h);
    }
    b.push(1.0);
    row += 1;
    let mut cones = vec![SupportedConeT::ZeroConeT(row)];
    if scheme == ErgodicScheme::Upwind {
        for i in 0..n {
            push(row, w(i), -1.0);
            push(row + 1, wm(i), -1.0);
            b.extend([0.0, 0.0]);
            row += 2;
        }
        cones.push(SupportedConeT::NonnegativeConeT(2 * n));
    }
    let r2 = std::f64::consts::SQRT_2;
    for i in 0..n {
        // [s + m, s − m, √2 w (, √2 w⁻)] ∈ SOC
        push(row, s(i), -1.0);
        push(row, m(i), -1.0);
        push(row + 1, s(i), -1.0);
        push(row + 1, m(i), 1.0);
        push(row + 2, w(i), -r2);
        let dim = if scheme == ErgodicScheme::Upwind {
            push(row + 3, wm(i), -r2);
            4
        } else {
            3
        };
        b.extend(std::iter::repeat_n(0.0, dim));
        row += dim;
        cones.push(SupportedConeT::SecondOrderConeT(dim));
    }
    for i in 0..n {
        // (t, m, 1) ∈ K_exp
        push(row, t(i), -1.0);
        push(row + 1, m(i), -1.0);
        b.extend([0.0, 0.0, 1.0]);
        row += 3;
        cones.push(SupportedConeT::ExponentialConeT());
    }
    let a = CscMatrix::new_from_triplets(row, nx, ri, ci, vi);
    let pm = CscMatrix::<f64>::zeros((nx, nx));
    // clarabel is sensitive to its iterative-refinement tolerance on this problem: no one setting
    // reached the scheme's accuracy at every N from 64 to 65 536 (measured, proofs/swarm_ergodic.md
    // S5), so the settings are tried in turn and the first answer whose a-posteriori checks all
    // hold is kept (else the one with the smallest worst check, reported inaccurate).
    let ladder = [(1e-13, 1e-12), (1e-13, 1e-15), (1e-12, 1e-10)];
    let mut best: Option<ErgodicReport> = None;
    let mut iterations = 0;
    for (tol, refine) in ladder {
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .max_iter(200)
            .tol_gap_abs(tol)
            .tol_gap_rel(tol)
            .tol_feas(tol)
            .iterative_refinement_reltol(refine)
            .iterative_refinement_abstol(refine)
            .build()
            .expect("static settings are valid");
        let mut solver = match DefaultSolver::new(&pm, &q, &a, &b, &cones, settings) {
            Ok(sv) => sv,
            Err(e) => {
                return Ok(finish(
                    n,
                    sigma,
                    scheme,
                    ErgodicMethod::Conic,
                    format!("SetupError: {e:?}"),
                    0,
                    start,
                    vec![f64::NAN; n],
                    vec![f64::NAN; n],
                    vec![f64::NAN; n],
                    vec![f64::NAN; n],
                    vec![],
                    f64::NAN,
                    (f64::NAN, f64::NAN),
                ))
            }
        };
        solver.solve();
        let sol = &solver.solution;
        iterations += sol.iterations;
        let dens: Vec<f64> = (0..n).map(|i| sol.x[m(i)]).collect();
        let flux: Vec<f64> = (0..n)
            .map(|i| match scheme {
                ErgodicScheme::Centred => sol.x[w(i)],
                ErgodicScheme::Upwind => sol.x[w(i)] - sol.x[wm(i)],
            })
            .collect();
        let face_flux: Vec<f64> = (0..n)
            .map(|i| match scheme {
                ErgodicScheme::Centred => 0.5 * (sol.x[w(i + 1)] + sol.x[w(i)]),
                ErgodicScheme::Upwind => sol.x[w(i)] - sol.x[wm(i + 1)],
            })
            .collect();
        let kinetic: Vec<f64> = (0..n)
            .map(|i| {
                let k2 = match scheme {
                    ErgodicScheme::Centred => sol.x[w(i)].powi(2),
                    ErgodicScheme::Upwind => sol.x[w(i)].powi(2) + sol.x[wm(i)].powi(2),
                };
                k2 / (2.0 * dens[i])
            })
            .collect();
        // the flux rows' duals are the face gradients p (module docs); none for the other forms
        let p = if form == ConicForm::Flux && scheme == ErgodicScheme::Centred {
            sol.z[..fp_rows].to_vec()
        } else {
            vec![]
        };
        let mut rep = finish(
            n,
            sigma,
            scheme,
            ErgodicMethod::Conic,
            format!("{:?}", sol.status),
            iterations,
            start,
            dens,
            flux,
            kinetic,
            face_flux,
            p,
            sol.z[mass_row],
            (sol.obj_val, sol.obj_val_dual),
        );
        rep.iterations = iterations;
        let worst = |r: &ErgodicReport| {
            r.checks
                .iter()
                .filter(|(k, _)| k.as_str() != "positivity")
                .map(|(_, c)| c.value / c.tolerance)
                .fold(0.0, f64::max)
        };
        let better = best.as_ref().is_none_or(|b| worst(&rep) < worst(b));
        let done = rep.accurate;
        if better {
            best = Some(rep);
        }
        if done || form == ConicForm::Laplacian {
            break;
        }
    }
    let mut rep = best.expect("at least one attempt");
    rep.iterations = iterations;
    rep.seconds = start.elapsed().as_secs_f64();
    Ok(rep)
}

impl std::fmt::Display for ErgodicReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "ergodic swarm, N = {}, {:?}, {:?}: {} ({}) in {} iterations, {:.3} s",
            self.n,
            self.scheme,
            self.method,
            self.status,
            self.solver_status,
            self.iterations,
            self.seconds
        )?;
        writeln!(
            f,
            "  J_h = {:.10} (J* = ln I0(2) = {:.10}, error {:+.3e})",
            self.value, J_STAR, self.value_err
        )?;
        writeln!(
            f,
            "  HJB constant {:.10} (J_h − 1 = {:.10})",
            self.hjb_constant,
            self.value - 1.0
        )?;
        writeln!(
            f,
            "  max |m − μ| = {:.3e}, max |a − 2π cos 2πx| = {:.3e}",
            self.max_err_m, self.max_err_a
        )?;
        for (k, c) in &self.checks {
            writeln!(
                f,
                "  check {k}: {:.2e} ≤ {:.2e}: {}",
                c.value,
                c.tolerance,
                if c.ok { "ok" } else { "FAILS" }
            )?;
        }
        Ok(())
    }
}

impl ErgodicReport {
    /// Writes `density.csv`, `control.csv` and `ergodic.svg` into `dir`.
    pub fn write_outputs(&self, dir: &std::path::Path) -> Result<()> {
        use crate::plot::{line_plot, Series};
        std::fs::create_dir_all(dir).map_err(|e| Error::io("write", dir, e))?;
        let mut d = String::from("x,m,mu_exact\n");
        let mut c = String::from("x,a,a_exact\n");
        for i in 0..self.m.len() {
            d += &format!(
                "{},{},{}\n",
                self.x[i],
                self.m[i],
                ergodic_density(self.x[i])
            );
            c += &format!(
                "{},{},{}\n",
                self.x[i],
                self.a[i],
                ergodic_control(self.x[i])
            );
        }
        for (name, text) in [("density.csv", &d), ("control.csv", &c)] {
            let p = dir.join(name);
            std::fs::write(&p, text).map_err(|e| Error::io("write", &p, e))?;
        }
        // at most 512 points per curve in the figure (the CSV has all of them)
        let stride = self.m.len().div_ceil(512);
        let pts = |v: &[f64]| {
            self.x
                .iter()
                .cloned()
                .zip(v.iter().cloned())
                .step_by(stride)
                .collect::<Vec<_>>()
        };
        let data = |name: &str, v: &[f64]| {
            if self.m.len() <= 128 {
                Series::data(name, pts(v))
            } else {
                Series::line(name, pts(v))
            }
        };
        let fine: Vec<f64> = (0..=400).map(|k| k as f64 / 400.0).collect();
        let exact = |name: &str, f: fn(f64) -> f64| Series {
            dashed: true,
            ..Series::line(name, fine.iter().map(|&x| (x, f(x))).collect())
        };
        line_plot(
            &dir.join("ergodic.svg"),
            &format!(
                "ergodic swarm (N = {}, {:?}): the solver's density and control against the explicit solution",
                self.n, self.scheme
            ),
            "x (position on the torus)",
            "density m(x); velocity a(x)",
            &[
                data("density m_h", &self.m),
                exact("explicit μ = e^{2 sin 2πx}/I₀(2)", ergodic_density),
                data("control a_h", &self.a),
                exact("2π cos 2πx", ergodic_control),
            ],
        )
    }
}
