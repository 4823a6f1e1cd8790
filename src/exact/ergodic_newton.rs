//! The second, independent solver of the discrete ergodic problem (centred scheme): Newton's method
//! on its optimality system (see [`super::ergodic`] for the system and proofs/swarm_ergodic.md S6
//! for its derivation from the conic program's KKT conditions).
//!
//! Unknowns x = (ℓ_0…ℓ_{N−1}, p_0…p_{N−1}, λ, c) with ℓ = ln m (so m > 0 throughout) and p_k the face
//! gradient (u_{k+1} − u_k)/h. Rows, each scaled by h/(σ²/2) so that every entry is O(1):
//!
//! * HJB at node i: (p_i − p_{i−1}) + (h/d)(½a_i² + φ_i − ℓ_i − 1 − λ), a_i = (p_i + p_{i−1})/2;
//! * flux at face k: (m_{k+1} − m_k) − (h/d)((m_{k+1}a_{k+1} + m_k a_k)/2 + c);
//! * mass: h Σ e^{ℓ_i} − 1; periodicity: h Σ p_k.
//!
//! Each step solves the Jacobian system (cyclic block tridiagonal with 2 × 2 blocks, two dense rows
//! and columns) by block elimination, O(N) (faer's general sparse LU took 7 s at N = 4096 for the
//! fill of the dense rows, and lost accuracy). Steps are damped (the largest α ∈ {1, ½, ¼, …} that
//! lowers the residual's max norm) and the iteration stops when the residual reaches rounding level
//! (8ε on the scaled rows) or stops decreasing below 1e-13. Grid sequencing: the problem is solved from a flat start at N = 64 and each solution
//! is interpolated (periodic, linear in x) to a grid twice as fine, up to N.

use std::time::Instant;

use super::ergodic::{finish, ErgodicMethod, ErgodicReport, ErgodicScheme};
use crate::error::Result;
use crate::model::swarm::phi;

struct Problem {
    n: usize,
    h: f64,
    d: f64,
    phi: Vec<f64>,
}

impl Problem {
    fn new(n: usize, sigma: f64) -> Self {
        let h = 1.0 / n as f64;
        Problem {
            n,
            h,
            d: 0.5 * sigma * sigma,
            phi: (0..n).map(|i| phi(i as f64 * h)).collect(),
        }
    }

    fn a(&self, x: &[f64], i: usize) -> f64 {
        let n = self.n;
        0.5 * (x[n + i] + x[n + (i + n - 1) % n])
    }

    fn residual(&self, x: &[f64], r: &mut [f64]) {
        let (n, h, d) = (self.n, self.h, self.d);
        let s = h / d;
        let (lam, c) = (x[2 * n], x[2 * n + 1]);
        for i in 0..n {
            let a = self.a(x, i);
            r[i] = (x[n + i] - x[n + (i + n - 1) % n])
                + s * (0.5 * a * a + self.phi[i] - x[i] - 1.0 - lam);
        }
        for k in 0..n {
            let k1 = (k + 1) % n;
            let (m0, m1) = (x[k].exp(), x[k1].exp());
            let (a0, a1) = (self.a(x, k), self.a(x, k1));
            r[n + k] = (m1 - m0) - s * (0.5 * (m1 * a1 + m0 * a0) + c);
        }
        r[2 * n] = h * x[..n].iter().map(|l| l.exp()).sum::<f64>() - 1.0;
        r[2 * n + 1] = h * x[n..2 * n].iter().sum::<f64>();
    }

    /// The Newton step: solves J·δ = −r with the block structure of the Jacobian (module docs):
    /// block row i = (HJB_i, flux_i), block column i = (ℓ_i, p_i); A_i, D_i, C_i couple columns
    /// i − 1, i, i + 1 (cyclically), E_i = −s·I the columns (λ, c), and the border rows (mass,
    /// periodicity) G_i. Block elimination of X_0 … X_{N−2} keeps the fill in the columns of
    /// (X_{N−1}, λ, c) and in the last four rows; the final 4 × 4 system is solved with partial
    /// pivoting. O(N) with 2 × 2 blocks.
    fn newton_step(&self, x: &[f64], r: &[f64]) -> Option<Vec<f64>> {
        let (n, h, d) = (self.n, self.h, self.d);
        let s = h / d;
        let m: Vec<f64> = x[..n].iter().map(|l| l.exp()).collect();
        let a: Vec<f64> = (0..n).map(|i| self.a(x, i)).collect();
        // a 2 × 2 block, and a block row's (sub-diagonal, diagonal, super-diagonal) blocks
        type B2 = [[f64; 2]; 2];
        let blk = |i: usize| -> (B2, B2, B2) {
            let i1 = (i + 1) % n;
            let dm = [
                [-s, 1.0 + 0.5 * s * a[i]],
                [-m[i] - 0.5 * s * m[i] * a[i], -0.25 * s * (m[i1] + m[i])],
            ];
            let am = [[0.0, -1.0 + 0.5 * s * a[i]], [0.0, -0.25 * s * m[i]]];
            let cm = [
                [0.0, 0.0],
                [m[i1] - 0.5 * s * m[i1] * a[i1], -0.25 * s * m[i1]],
            ];
            (am, dm, cm)
        };
        // the right side −r, per block
        let rhs = |i: usize| [-r[i], -r[n + i]];
        // the last four rows: block row N−1 (2) and the border rows (2); coefficients on X_j
        let g = |j: usize| [[h * m[j], 0.0], [0.0, h]];
        let (a_last, d_last, c_last) = blk(n - 1);
        let mut lcoef: Vec<[[f64; 2]; 4]> = vec![[[0.0; 2]; 4]; n - 1];
        for (j, lc) in lcoef.iter_mut().enumerate() {
            let gj = g(j);
            lc[2] = gj[0];
            lc[3] = gj[1];
        }
        lcoef[0][0] = c_last[0];
        lcoef[0][1] = c_last[1];
        lcoef[n - 2][0][0] += a_last[0][0];
        lcoef[n - 2][0][1] += a_last[0][1];
        lcoef[n - 2][1][0] += a_last[1][0];
        lcoef[n - 2][1][1] += a_last[1][1];
        // tail columns: (ℓ_{N−1}, p_{N−1}, λ, c); the last rows' tail block and right side
        let gl = g(n - 1);
        let mut ltail = [
            [d_last[0][0], d_last[0][1], -s, 0.0],
            [d_last[1][0], d_last[1][1], 0.0, -s],
            [gl[0][0], gl[0][1], 0.0, 0.0],
            [gl[1][0], gl[1][1], 0.0, 0.0],
        ];
        let mut lr = [-r[n - 1], -r[2 * n - 1], -r[2 * n], -r[2 * n + 1]];
        // forward elimination
        let mut dinv: Vec<[[f64; 2]; 2]> = Vec::with_capacity(n - 1);
        let mut cs: Vec<[[f64; 2]; 2]> = Vec::with_capacity(n - 1);
        let mut tails: Vec<[[f64; 4]; 2]> = Vec::with_capacity(n - 1);
        let mut rs: Vec<[f64; 2]> = Vec::with_capacity(n - 1);
        // the previous block row once eliminated: (D⁻¹, C, its tail columns, its right side)
        type Eliminated = (B2, B2, [[f64; 4]; 2], [f64; 2]);
        let mut prev: Option<Eliminated> = None;
        for i in 0..n - 1 {
            let (am, mut dm, mut cm) = blk(i);
            let mut t = [[-s, 0.0, 0.0, 0.0], [0.0, -s, 0.0, 0.0]];
            // columns 0, 1 of the tail are X_{N−1}; 2, 3 are (λ, c)
            t = [[0.0, 0.0, t[0][0], t[0][1]], [0.0, 0.0, t[1][0], t[1][1]]];
            if i == 0 {
                for r_ in 0..2 {
                    t[r_][0] += am[r_][0];
                    t[r_][1] += am[r_][1];
                }
            }
            if i == n - 2 {
                for r_ in 0..2 {
                    t[r_][0] += cm[r_][0];
                    t[r_][1] += cm[r_][1];
                }
                cm = [[0.0; 2]; 2];
            }
            let mut rr = rhs(i);
            if let Some((pdinv, pc, pt, pr)) = &prev {
                if i > 0 {
                    // row i −= A_i D'_{i−1}⁻¹ (row i−1)
                    let f = mul22(&am, pdinv);
                    let fc = mul22(&f, pc);
                    for r_ in 0..2 {
                        for c_ in 0..2 {
                            dm[r_][c_] -= fc[r_][c_];
                        }
                        for c_ in 0..4 {
                            t[r_][c_] -= f[r_][0] * pt[0][c_] + f[r_][1] * pt[1][c_];
                        }
                        rr[r_] -= f[r_][0] * pr[0] + f[r_][1] * pr[1];
                    }
                }
            }
            let di = inv22(&dm)?;
            // the last rows: eliminate X_i
            let l = lcoef[i];
            let ld: [[f64; 2]; 4] = std::array::from_fn(|r_| {
                [
                    l[r_][0] * di[0][0] + l[r_][1] * di[1][0],
                    l[r_][0] * di[0][1] + l[r_][1] * di[1][1],
                ]
            });
            for r_ in 0..4 {
                if i + 1 < n - 1 {
                    for c_ in 0..2 {
                        lcoef[i + 1][r_][c_] -= ld[r_][0] * cm[0][c_] + ld[r_][1] * cm[1][c_];
                    }
                }
                for c_ in 0..4 {
                    ltail[r_][c_] -= ld[r_][0] * t[0][c_] + ld[r_][1] * t[1][c_];
                }
                lr[r_] -= ld[r_][0] * rr[0] + ld[r_][1] * rr[1];
            }
            dinv.push(di);
            cs.push(cm);
            tails.push(t);
            rs.push(rr);
            prev = Some((di, cm, t, rr));
        }
        let tail = solve44(ltail, lr)?;
        let mut dx = vec![0.0; 2 * n + 2];
        dx[n - 1] = tail[0];
        dx[2 * n - 1] = tail[1];
        dx[2 * n] = tail[2];
        dx[2 * n + 1] = tail[3];
        let mut next = [tail[0], tail[1]];
        for i in (0..n - 1).rev() {
            let (t, c, rr, di) = (&tails[i], &cs[i], &rs[i], &dinv[i]);
            let mut v = [0.0; 2];
            for r_ in 0..2 {
                v[r_] = rr[r_]
                    - c[r_][0] * next[0]
                    - c[r_][1] * next[1]
                    - (0..4).map(|c_| t[r_][c_] * tail[c_]).sum::<f64>();
            }
            let xi = [
                di[0][0] * v[0] + di[0][1] * v[1],
                di[1][0] * v[0] + di[1][1] * v[1],
            ];
            dx[i] = xi[0];
            dx[n + i] = xi[1];
            next = xi;
        }
        dx.iter().all(|v| v.is_finite()).then_some(dx)
    }
}

fn mul22(a: &[[f64; 2]; 2], b: &[[f64; 2]; 2]) -> [[f64; 2]; 2] {
    std::array::from_fn(|i| std::array::from_fn(|j| a[i][0] * b[0][j] + a[i][1] * b[1][j]))
}

fn inv22(a: &[[f64; 2]; 2]) -> Option<[[f64; 2]; 2]> {
    let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    Some([
        [a[1][1] / det, -a[0][1] / det],
        [-a[1][0] / det, a[0][0] / det],
    ])
}

/// Gaussian elimination with partial pivoting on a 4 × 4 system.
fn solve44(mut a: [[f64; 4]; 4], mut b: [f64; 4]) -> Option<[f64; 4]> {
    for k in 0..4 {
        let p = (k..4).max_by(|&i, &j| a[i][k].abs().total_cmp(&a[j][k].abs()))?;
        if a[p][k] == 0.0 {
            return None;
        }
        a.swap(k, p);
        b.swap(k, p);
        for i in k + 1..4 {
            let f = a[i][k] / a[k][k];
            let row_k = a[k];
            for (aij, akj) in a[i][k..].iter_mut().zip(&row_k[k..]) {
                *aij -= f * akj;
            }
            b[i] -= f * b[k];
        }
    }
    let mut x = [0.0; 4];
    for k in (0..4).rev() {
        x[k] = (b[k] - (k + 1..4).map(|j| a[k][j] * x[j]).sum::<f64>()) / a[k][k];
    }
    Some(x)
}

fn max_abs(v: &[f64]) -> f64 {
    crate::bellman::nan_max(v.iter().map(|x| x.abs()))
}

/// Damped Newton from `x` on `pr`; returns (iterations, final residual max norm, converged).
fn newton(pr: &Problem, x: &mut [f64], max_iter: u32) -> (u32, f64, bool) {
    let dim = 2 * pr.n + 2;
    let mut r = vec![0.0; dim];
    let mut trial = vec![0.0; dim];
    let mut rt = vec![0.0; dim];
    pr.residual(x, &mut r);
    let mut norm = max_abs(&r);
    // the scaled rows have O(1) entries: their rounding is a few ε
    let target = 8.0 * f64::EPSILON;
    for it in 0..max_iter {
        if norm <= target {
            return (it, norm, true);
        }
        let Some(step) = pr.newton_step(x, &r) else {
            return (it, norm, false);
        };
        let mut alpha = 1.0;
        let mut accepted = false;
        for _ in 0..30 {
            for i in 0..dim {
                trial[i] = x[i] + alpha * step[i];
            }
            pr.residual(&trial, &mut rt);
            let nt = max_abs(&rt);
            if nt.is_finite() && nt < norm * (1.0 - 1e-4 * alpha) {
                x.copy_from_slice(&trial);
                r.copy_from_slice(&rt);
                norm = nt;
                accepted = true;
                break;
            }
            alpha *= 0.5;
        }
        if !accepted {
            // no decrease: converged if at rounding level (1e-13 on O(1) entries), else stuck
            return (it + 1, norm, norm <= 1e-13);
        }
    }
    (max_iter, norm, norm <= target)
}

/// Periodic linear interpolation of node values `v` (at i/N) onto M nodes, with `shift` = ½ for
/// face values (at (i + ½)/N).
fn interpolate(v: &[f64], m: usize, shift: f64) -> Vec<f64> {
    let n = v.len();
    (0..m)
        .map(|j| {
            let y = ((j as f64 + shift) / m as f64) * n as f64 - shift;
            let y = y.rem_euclid(n as f64);
            let k = y.floor() as usize % n;
            let f = y - y.floor();
            (1.0 - f) * v[k] + f * v[(k + 1) % n]
        })
        .collect()
}

/// Solves the centred ergodic problem on `n` points (see the module docs).
pub fn solve(n: usize, sigma: f64) -> Result<ErgodicReport> {
    let start = Instant::now();
    let mut levels = vec![n];
    while *levels.last().expect("non-empty") > 128 {
        let l = levels.last().expect("non-empty").div_ceil(2);
        levels.push(l.max(64));
    }
    levels.reverse();
    // flat start on the coarsest level: m = 1, p = 0, λ from the HJB's mean, c = 0
    let n0 = levels[0];
    let pr0 = Problem::new(n0, sigma);
    let mut x = vec![0.0; 2 * n0 + 2];
    x[2 * n0] = pr0.phi.iter().sum::<f64>() / n0 as f64 - 1.0;
    let mut iterations = 0;
    let mut ok = true;
    let mut norm = f64::NAN;
    for (li, &nl) in levels.iter().enumerate() {
        let pr = Problem::new(nl, sigma);
        if li > 0 {
            let prev = x.len() / 2 - 1;
            let l = interpolate(&x[..prev], nl, 0.0);
            let mut p = interpolate(&x[prev..2 * prev], nl, 0.5);
            let mean = p.iter().sum::<f64>() / nl as f64;
            p.iter_mut().for_each(|v| *v -= mean);
            let (lam, c) = (x[2 * prev], x[2 * prev + 1]);
            x = [l, p, vec![lam, c]].concat();
        }
        let (it, nr, conv) = newton(&pr, &mut x, 50);
        iterations += it;
        norm = nr;
        ok = conv;
        if !ok {
            break;
        }
    }
    let m: Vec<f64> = x[..n].iter().map(|l| l.exp()).collect();
    let pr = Problem::new(n, sigma);
    let a: Vec<f64> = (0..n).map(|i| pr.a(&x, i)).collect();
    let w: Vec<f64> = m.iter().zip(&a).map(|(mi, ai)| mi * ai).collect();
    let face: Vec<f64> = (0..n).map(|i| 0.5 * (w[(i + 1) % n] + w[i])).collect();
    let kinetic: Vec<f64> = m
        .iter()
        .zip(&a)
        .map(|(mi, ai)| 0.5 * ai * ai * mi)
        .collect();
    let status = if ok {
        "Solved".to_string()
    } else if norm.is_finite() {
        format!("MaxIterations (residual {norm:.1e})")
    } else {
        "Failed".to_string()
    };
    Ok(finish(
        n,
        sigma,
        ErgodicScheme::Centred,
        ErgodicMethod::Newton,
        status,
        iterations,
        start,
        m,
        w,
        kinetic,
        face,
        x[n..2 * n].to_vec(),
        x[2 * n],
        (f64::NAN, f64::NAN),
    ))
}
