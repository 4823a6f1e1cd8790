//! The ergodic reference solver of the swarm example as a convex conic program (clarabel).
//!
//! With the density m and the flux w = a·m on the periodic grid x_i = i·h, h = 1/N:
//!
//! maximise h Σ_i [−w_i²/(2m_i) + φ_i m_i − m_i ln m_i]
//! subject to (σ²/2) D₂m − D₁w = 0 (stationary Fokker–Planck), h Σ m_i = 1,
//!
//! which is concave in (m, w) (the perspective w²/m is jointly convex). The kinetic term is a
//! rotated second-order cone 2 s_i m_i ≥ w_i² (written as ‖(s_i − m_i, √2 w_i)‖ ≤ s_i + m_i), the
//! entropy an exponential cone (t_i, m_i, 1) ∈ K_exp ⇔ t_i ≤ −m_i ln m_i, the equalities a zero
//! cone; one Fokker–Planck row is redundant (the rows sum to zero) and is dropped. Centred D₁ is
//! second order; the upwind split w = w⁺ − w⁻, w^± ≥ 0, flux w⁺_i − w⁻_{i+1} at face i+½, with
//! kinetic term ((w⁺)² + (w⁻)²)/(2m) is monotone and first order (Briceño-Arias, Kalise & Silva,
//! SIAM J. Control Optim. 56(2), 2018). The dual variable of the mass row is the HJB constant
//! λ = J_h − 1 (proofs/swarm_ergodic.md).

use std::time::Instant;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SupportedConeT};
use serde::{Deserialize, Serialize};

use crate::error::{check_positive, Error, Result};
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

/// What the ergodic solve reports.
#[derive(Debug, Clone, Serialize)]
pub struct ErgodicReport {
    /// clarabel's status ("Solved", …); anything but Solved is reported, not raised.
    pub status: String,
    /// Interior-point iterations.
    pub iterations: u32,
    /// Seconds (setup and solve).
    pub seconds: f64,
    /// J_h, the discrete optimal long-run average reward.
    pub value: f64,
    /// The dual variable of the mass row, the HJB constant λ (= J_h − 1 at the optimum).
    pub hjb_constant: f64,
    /// clarabel's primal objective (−J_h).
    pub primal_objective: f64,
    /// clarabel's dual objective.
    pub dual_objective: f64,
    /// |primal − dual|.
    pub duality_gap: f64,
    /// max_i |m_i − μ(x_i)| against the explicit density.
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
}

/// Solves the ergodic problem on N points with diffusion σ.
pub fn solve_ergodic(n: usize, sigma: f64, scheme: ErgodicScheme) -> Result<ErgodicReport> {
    if n < 3 {
        return Err(Error::range("grid", n, "N ≥ 3"));
    }
    check_positive("sigma", sigma)?;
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
    let nx = nv * n;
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
    // Fokker–Planck rows, scaled by h²: (σ²/2)(m_{i+1} − 2m_i + m_{i−1}) − h²·D₁w = 0.
    let dcoef = 0.5 * sigma * sigma;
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
                // −h·[(w⁺_i − w⁻_{i+1}) − (w⁺_{i−1} − w⁻_i)]
                push(row, w(i), -h);
                push(row, wm(i + 1), h);
                push(row, w(i + n - 1), h);
                push(row, wm(i), -h);
            }
        }
        b.push(0.0);
        row += 1;
    }
    let mass_row = row;
    for i in 0..n {
        push(row, m(i), h);
    }
    b.push(1.0);
    row += 1;
    let mut cones = vec![SupportedConeT::ZeroConeT(n)];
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
        b.extend(std::iter::repeat(0.0).take(dim));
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
    let p = CscMatrix::<f64>::zeros((nx, nx));
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(200)
        .tol_gap_abs(1e-10)
        .tol_gap_rel(1e-10)
        .tol_feas(1e-10)
        .build()
        .expect("static settings are valid");
    let x: Vec<f64> = (0..n).map(|i| i as f64 * h).collect();
    let mut solver = match DefaultSolver::new(&p, &q, &a, &b, &cones, settings) {
        Ok(sv) => sv,
        Err(e) => {
            return Ok(ErgodicReport {
                status: format!("SetupError: {e:?}"),
                iterations: 0,
                seconds: start.elapsed().as_secs_f64(),
                value: f64::NAN,
                hjb_constant: f64::NAN,
                primal_objective: f64::NAN,
                dual_objective: f64::NAN,
                duality_gap: f64::NAN,
                max_err_m: f64::NAN,
                max_err_a: f64::NAN,
                value_err: f64::NAN,
                n,
                scheme,
                x,
                m: vec![],
                a: vec![],
            })
        }
    };
    solver.solve();
    let sol = &solver.solution;
    let dens: Vec<f64> = (0..n).map(|i| sol.x[m(i)]).collect();
    let ctrl: Vec<f64> = (0..n)
        .map(|i| {
            let flux = match scheme {
                ErgodicScheme::Centred => sol.x[w(i)],
                ErgodicScheme::Upwind => sol.x[w(i)] - sol.x[wm(i)],
            };
            flux / dens[i]
        })
        .collect();
    let max_err_m = (0..n)
        .map(|i| (dens[i] - ergodic_density(x[i])).abs())
        .fold(0.0, f64::max);
    let max_err_a = (0..n)
        .map(|i| (ctrl[i] - ergodic_control(x[i])).abs())
        .fold(0.0, f64::max);
    let value = -sol.obj_val;
    Ok(ErgodicReport {
        status: format!("{:?}", sol.status),
        iterations: sol.iterations,
        seconds: start.elapsed().as_secs_f64(),
        value,
        hjb_constant: sol.z[mass_row],
        primal_objective: sol.obj_val,
        dual_objective: sol.obj_val_dual,
        duality_gap: (sol.obj_val - sol.obj_val_dual).abs(),
        max_err_m,
        max_err_a,
        value_err: value - J_STAR,
        n,
        scheme,
        x,
        m: dens,
        a: ctrl,
    })
}

impl std::fmt::Display for ErgodicReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "ergodic swarm, N = {}, {:?}: {} in {} iterations, {:.3} s",
            self.n, self.scheme, self.status, self.iterations, self.seconds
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
        )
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
        let pts = |v: &[f64]| {
            self.x
                .iter()
                .cloned()
                .zip(v.iter().cloned())
                .collect::<Vec<_>>()
        };
        let fine: Vec<f64> = (0..=400).map(|k| k as f64 / 400.0).collect();
        let exact = |f: fn(f64) -> f64| fine.iter().map(|&x| (x, f(x))).collect::<Vec<_>>();
        line_plot(
            &dir.join("ergodic.svg"),
            &format!(
                "ergodic swarm (N = {}, {:?}): the solver's density and control against the explicit solution",
                self.n, self.scheme
            ),
            "x (position on the torus)",
            "density m(x); velocity a(x)",
            &[
                Series::data("density m_h", pts(&self.m)),
                Series::line("explicit μ = e^{2 sin 2πx}/I₀(2)", exact(ergodic_density)),
                Series::data("control a_h", pts(&self.a)),
                Series::line("2π cos 2πx", exact(ergodic_control)),
            ],
        )
    }
}
