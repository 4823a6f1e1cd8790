//! The Lipschitz constants L_Φ and L_f̃ of a declared model whose step or reward is not quadratic
//! in μ (assumption (A1); proofs/theorem2.md T9). For each (ã, e) the sup over the simplex of
//! ‖DΦ^{ã,e}|_T‖₂ (and of ‖∇f̃(·, ã)|_T‖₂) is bounded by branch and bound: the interval enclosure
//! of the Jacobian ([`crate::model::formula::Expr::eval_dual`]) restricted to the tangent space T = {Σv = 0}, bounded by
//! ‖mid‖₂ + ‖rad‖_F, over a cover of the simplex by boxes refined until within 1 % of the largest
//! value sampled by central differences; L_Φ = max_ã Σ_e p_e sup ‖DΦ^{ã,e}|_T‖₂. Where no bound is
//! possible (a comparison on μ, the exponential scheme, an unbounded enclosure) the sampled value
//! is returned, labelled estimated.

use rayon::prelude::*;

use super::{Declared, Kind};
use crate::model::cyber::Scheme;
use crate::model::formula::Interval;
use crate::model::linalg::{spectral_norm, tangent_basis};
use crate::model::{LipschitzBounds, MeanFieldModel};
use crate::simplex::{SimplexGrid, MAX_STATES};

/// The boxes [p − 1/m, p + 1/m] ∩ [0, 1]^d around the points p of Š_m (outward rounded): they
/// cover the simplex (proofs/theorem2.md T9: rounding μ to Š_m moves each coordinate by < 1/m).
pub(super) fn box_around(k: &[f64], m: usize) -> Vec<Interval> {
    let m = m as f64;
    k.iter()
        .map(|&p| {
            let c = (p * m).round();
            Interval::new(
                ((c - 1.0) / m).next_down().max(0.0),
                ((c + 1.0) / m).next_up().min(1.0),
            )
        })
        .collect()
}

impl Declared {
    /// ‖DΦ^{ã_j,e}(μ)|_T‖₂ by central differences at μ moved 10⁻³ towards the centre, with
    /// steps that stay inside the simplex (so that no formula is read outside it); 0 where
    /// undefined.
    fn sample_phi(&self, mu: &[f64], j: usize, e: usize, basis: &[Vec<f64>]) -> f64 {
        let d = self.d;
        let (mu, h) = inside(mu);
        let mu = &mu[..];
        let (mut up, mut dn) = ([0.0; MAX_STATES], [0.0; MAX_STATES]);
        let mut jac = vec![0.0; d * (d - 1)];
        for (c, b) in basis.iter().enumerate() {
            let p: Vec<f64> = mu.iter().zip(b).map(|(m, v)| m + h * v).collect();
            let q: Vec<f64> = mu.iter().zip(b).map(|(m, v)| m - h * v).collect();
            self.step(&p, j, e, &mut up[..d]);
            self.step(&q, j, e, &mut dn[..d]);
            for r in 0..d {
                jac[r * (d - 1) + c] = (up[r] - dn[r]) / (2.0 * h);
            }
        }
        if jac.iter().all(|x| x.is_finite()) {
            spectral_norm(&jac, d, d - 1)
        } else {
            0.0
        }
    }

    /// ‖∇f̃(μ, ã_j)|_T‖₂ by central differences, as [`Declared::sample_phi`]; 0 where undefined.
    fn sample_f(&self, mu: &[f64], j: usize, basis: &[Vec<f64>]) -> f64 {
        let (mu, h) = inside(mu);
        let mu = &mu[..];
        let mut g2 = 0.0;
        for b in basis {
            let p: Vec<f64> = mu.iter().zip(b).map(|(m, v)| m + h * v).collect();
            let q: Vec<f64> = mu.iter().zip(b).map(|(m, v)| m - h * v).collect();
            let gd = (self.reward(&p, j) - self.reward(&q, j)) / (2.0 * h);
            g2 += gd * gd;
        }
        if g2.is_finite() {
            g2.sqrt()
        } else {
            0.0
        }
    }

    pub(super) fn compute_lipschitz(&self) -> LipschitzBounds {
        let d = self.d;
        let basis = tangent_basis(d);
        let expm = self.spec.kind == Kind::Rates && self.spec.scheme == Scheme::Expm;
        let reward_disc = (0..self.n_feedbacks).any(|j| !self.reward_expr(j).is_continuous());
        let phi_disc = (0..self.n_feedbacks * self.n_noise).find_map(|je| {
            let vals = self.slot_values(je / self.n_noise, je % self.n_noise);
            self.spec
                .formulas
                .iter()
                .find(|f| !f.expr.substitute(&vals).is_continuous())
                .map(|f| f.key.clone())
        });
        let wrt: Vec<usize> = (0..d).collect();
        let tangent = |grad: &[Interval]| -> Vec<Interval> {
            basis
                .iter()
                .map(|b| {
                    let mut acc = Interval::point(0.0);
                    for (gi, bi) in grad.iter().zip(b) {
                        let t = scale(*gi, *bi);
                        acc = Interval::new((acc.lo + t.lo).next_down(), (acc.hi + t.hi).next_up());
                    }
                    acc
                })
                .collect()
        };
        let nje = self.n_feedbacks * self.n_noise;
        // per (ã, e): (bound, sampled, boxes) of ‖DΦ|_T‖₂, by branch and bound or sampling only
        let phi: Vec<Sup> = (0..nje)
            .into_par_iter()
            .map(|je| {
                let (j, e) = (je / self.n_noise, je % self.n_noise);
                let sample = |mu: &[f64]| self.sample_phi(mu, j, e, &basis);
                if expm || phi_disc.is_some() {
                    return sampled_sup(d, &sample);
                }
                let outs = self.phi_exprs(j, e);
                let bound = |bx: &[Interval]| {
                    let rows: Vec<Vec<Interval>> = outs
                        .iter()
                        .map(|o| tangent(&o.eval_dual(bx, &wrt).g))
                        .collect();
                    matrix_bound(&rows, d, d - 1)
                };
                branch_and_bound(d, &bound, &sample, (BNB_MAX_BOXES / nje).max(200))
            })
            .collect();
        let f: Vec<Sup> = (0..self.n_feedbacks)
            .into_par_iter()
            .map(|j| {
                let sample = |mu: &[f64]| self.sample_f(mu, j, &basis);
                if reward_disc {
                    return sampled_sup(d, &sample);
                }
                let r = self.reward_expr(j);
                let bound =
                    |bx: &[Interval]| matrix_bound(&[tangent(&r.eval_dual(bx, &wrt).g)], 1, d - 1);
                branch_and_bound(
                    d,
                    &bound,
                    &sample,
                    (BNB_MAX_BOXES / self.n_feedbacks).max(200),
                )
            })
            .collect();
        let k = self.n_noise;
        let combine = |get: &dyn Fn(&Sup) -> f64| -> f64 {
            (0..self.n_feedbacks)
                .map(|j| {
                    // an outcome of probability 0 adds nothing to Σ_e p_e·L_e, even where its
                    // bound is +∞ (0·∞ is NaN in f64, which would read as no bound at all)
                    (0..k)
                        .filter(|&e| self.spec.probs[e] > 0.0)
                        .map(|e| self.spec.probs[e] * get(&phi[j * k + e]))
                        .sum::<f64>()
                })
                .fold(0.0, nan_inf_max)
        };
        let (b_phi, s_phi) = (combine(&|s| s.bound), combine(&|s| s.sampled));
        let phi_boxes: usize = phi.iter().map(|s| s.boxes).sum();
        let b_f = f.iter().map(|s| s.bound).fold(0.0, nan_inf_max);
        let s_f = f.iter().map(|s| s.sampled).fold(0.0, nan_inf_max);
        let f_boxes: usize = f.iter().map(|s| s.boxes).sum();
        let ratio = |b: f64, s: f64| {
            if s > 0.0 {
                format!("{:.4}", b / s)
            } else {
                "—".into()
            }
        };
        let sampled_how = "max over ã of Σ_e p_e max over Š_16 of ‖DΦ|_T‖₂ by central differences";
        let (phi_v, phi_certified, phi_how) = if expm {
            (
                s_phi,
                false,
                format!("estimated: the exponential scheme has no formula for DΦ; {sampled_how}"),
            )
        } else if let Some(key) = phi_disc {
            (
                s_phi,
                false,
                format!("estimated: `{key}` holds a comparison on μ (Φ may jump); {sampled_how}"),
            )
        } else if !b_phi.is_finite() {
            (s_phi, false, "estimated: the interval enclosure of DΦ is unbounded on a box near the simplex (a formula undefined there?); the max of central differences at the boxes' points".to_string())
        } else {
            (b_phi, true, format!("interval bound of ‖DΦ|_T‖₂ (‖mid‖₂ + ‖rad‖_F) by branch and bound over {phi_boxes} boxes covering the simplex (proofs/theorem2.md T9); {} × the largest sampled value {s_phi:.6}", ratio(b_phi, s_phi)))
        };
        let (f_v, f_certified, f_how) = if reward_disc {
            (s_f, false, format!("estimated: `{}` holds a comparison on μ; max over Š_16 of ‖∇f̃|_T‖₂ by central differences", self.spec.reward.key))
        } else if !b_f.is_finite() {
            (s_f, false, "estimated: the interval enclosure of ∇f̃ is unbounded on a box near the simplex; the max of central differences at the boxes' points".to_string())
        } else {
            (b_f, true, format!("interval bound of ‖∇f̃|_T‖₂ by branch and bound over {f_boxes} boxes covering the simplex (proofs/theorem2.md T9); {} × the largest sampled value {s_f:.6}", ratio(b_f, s_f)))
        };
        LipschitzBounds {
            phi: phi_v,
            phi_certified,
            phi_how,
            phi_outcomes: phi_certified.then(|| phi.iter().map(|s| s.bound).collect()),
            f: f_v,
            f_certified,
            f_how,
        }
    }
}

/// μ moved to (1 − δ)μ + δ·centre (δ = 10⁻³) and a difference step h = δ/(2d), so that
/// μ ± h·b stays in the simplex for every unit tangent b.
fn inside(mu: &[f64]) -> (Vec<f64>, f64) {
    let d = mu.len() as f64;
    let delta = 1e-3;
    let m = mu.iter().map(|x| (1.0 - delta) * x + delta / d).collect();
    (m, delta / (2.0 * d))
}

/// A sup over the simplex: a proved upper bound (∞ when none), the largest sampled value, and the
/// number of boxes the bound took.
struct Sup {
    bound: f64,
    sampled: f64,
    boxes: usize,
}

/// The most boxes the branch and bound of one constant may evaluate, over all (ã, e).
const BNB_MAX_BOXES: usize = 200_000;
/// The target: stop refining a box once its bound is within this factor of the largest sample.
const BNB_TARGET: f64 = 1.01;

/// The point of the simplex in `bx` nearest its centre along (1, …, 1): clip(c + t·1) with
/// Σ = 1 (bisection on t), or None when the box misses the simplex.
fn simplex_point_in(bx: &[Interval]) -> Option<Vec<f64>> {
    let lo: f64 = bx.iter().map(|i| i.lo).sum();
    let hi: f64 = bx.iter().map(|i| i.hi).sum();
    if lo > 1.0 || hi < 1.0 {
        return None;
    }
    let c: Vec<f64> = bx.iter().map(|i| 0.5 * (i.lo + i.hi)).collect();
    let at = |t: f64| -> Vec<f64> {
        c.iter()
            .zip(bx)
            .map(|(x, i)| (x + t).clamp(i.lo, i.hi))
            .collect()
    };
    let (mut a, mut b) = (-1.0, 1.0);
    for _ in 0..60 {
        let m = 0.5 * (a + b);
        if at(m).iter().sum::<f64>() < 1.0 {
            a = m;
        } else {
            b = m;
        }
    }
    let mut p = at(0.5 * (a + b));
    let s: f64 = p.iter().sum();
    p.iter_mut().for_each(|x| *x = (*x / s).max(0.0));
    Some(p)
}

/// sup over the simplex of a function with an interval bound `bound(box)` and point values
/// `sample(μ)`: start from the boxes around Š_8 (which cover the simplex), split every box whose
/// bound exceeds [`BNB_TARGET`] × the largest sample along its longest edge (the halves cover it;
/// halves that miss the simplex are dropped), until none does, `max_boxes` boxes are spent or a
/// finite bound stagnates. The result's bound is the largest bound of the boxes left, an upper bound on the sup.
fn branch_and_bound(
    d: usize,
    bound: &(dyn Fn(&[Interval]) -> f64 + Sync),
    sample: &(dyn Fn(&[f64]) -> f64 + Sync),
    max_boxes: usize,
) -> Sup {
    let m = resolution_within(d, 8, 5_000);
    let g = SimplexGrid::new(m, d).expect("d checked");
    let mut best_sample: f64 = 0.0;
    let mut open: Vec<(Vec<Interval>, f64)> = Vec::new();
    let mut done: f64 = 0.0;
    let mut boxes = 0usize;
    for r in 0..g.size() {
        let p = g.point(r);
        best_sample = best_sample.max(sample(&p));
        let bx = box_around(&p, m);
        let b = bound(&bx);
        boxes += 1;
        open.push((bx, if b.is_nan() { f64::INFINITY } else { b }));
    }
    let mut history: Vec<f64> = Vec::new();
    while boxes < max_boxes {
        // stop when 2d rounds of splitting (each halves one edge of the boxes) lowered the bound
        // by at most 0.2 % (at a kink of min, max or abs the interval hull of the one-sided
        // derivatives does not shrink). `>=`, since a subnormal bound below about 250·2⁻¹⁰⁷⁴ (a
        // constant map's, matrix_bound's last rounding up of 0) is its own 0.998 multiple and
        // would never stop under `>`; an infinite bound never stagnates, since finer boxes may
        // bound what coarse ones cannot (a denominator that an enclosure takes through 0)
        let cur = open.iter().fold(done, |a, (_, b)| a.max(*b));
        history.push(cur);
        let w = 2 * d;
        if history.len() > w && cur.is_finite() && cur >= 0.998 * history[history.len() - 1 - w] {
            break;
        }
        let target = BNB_TARGET * best_sample;
        let (keep, split): (Vec<_>, Vec<_>) = open.into_iter().partition(|(_, b)| *b <= target);
        done = keep.iter().fold(done, |a, (_, b)| a.max(*b));
        if split.is_empty() {
            open = Vec::new();
            break;
        }
        open = Vec::new();
        for (bx, _) in split {
            let (k, _) = bx
                .iter()
                .enumerate()
                .map(|(k, i)| (k, i.hi - i.lo))
                .fold((0, -1.0), |a, b| if b.1 > a.1 { b } else { a });
            let mid = 0.5 * (bx[k].lo + bx[k].hi);
            for half in [Interval::new(bx[k].lo, mid), Interval::new(mid, bx[k].hi)] {
                let mut c = bx.clone();
                c[k] = half;
                let Some(p) = simplex_point_in(&c) else {
                    continue;
                };
                best_sample = best_sample.max(sample(&p));
                let b = bound(&c);
                boxes += 1;
                open.push((c, if b.is_nan() { f64::INFINITY } else { b }));
            }
        }
    }
    let left = open.iter().fold(0.0, |a: f64, (_, b)| a.max(*b));
    Sup {
        bound: done.max(left),
        sampled: best_sample,
        boxes,
    }
}

/// The largest m ≤ `m` with |Š_m| ≤ `max_points` (at least 1).
fn resolution_within(d: usize, m: usize, max_points: usize) -> usize {
    (1..=m)
        .rev()
        .find(|&k| SimplexGrid::new(k, d).is_ok_and(|g| g.size() <= max_points))
        .unwrap_or(1)
}

/// The largest sample over Š_16 (or a coarser grid for many states; no bound).
fn sampled_sup(d: usize, sample: &(dyn Fn(&[f64]) -> f64 + Sync)) -> Sup {
    let g = SimplexGrid::new(resolution_within(d, 16, 20_000), d).expect("d checked");
    let s = (0..g.size())
        .map(|r| sample(&g.point(r)))
        .fold(0.0, f64::max);
    Sup {
        bound: f64::INFINITY,
        sampled: s,
        boxes: 0,
    }
}

/// max that turns NaN into +∞ (an undefined bound is no bound).
fn nan_inf_max(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::INFINITY
    } else {
        a.max(b)
    }
}

/// x·[lo, hi] for a point x, outward rounded.
fn scale(i: Interval, x: f64) -> Interval {
    let (a, b) = (i.lo * x, i.hi * x);
    Interval::new(a.min(b).next_down(), a.max(b).next_up())
}

/// An upper bound on ‖J‖₂ over the interval matrix (rows × cols): ‖mid‖₂ + ‖rad‖_F, since
/// ‖J − mid‖₂ ≤ ‖J − mid‖_F ≤ ‖rad‖_F; the SVD's relative rounding is covered by a factor
/// 1 + 1e-12.
fn matrix_bound(rows: &[Vec<Interval>], r: usize, c: usize) -> f64 {
    let mut mid = vec![0.0; r * c];
    let mut rad2 = 0.0;
    for (i, row) in rows.iter().enumerate() {
        for (j, v) in row.iter().enumerate() {
            if !(v.lo.is_finite() && v.hi.is_finite()) {
                return f64::INFINITY;
            }
            let m = 0.5 * v.lo + 0.5 * v.hi;
            let rad = (v.hi - m).max(m - v.lo);
            mid[i * c + j] = m;
            rad2 += rad * rad;
        }
    }
    let s = if r == 1 {
        mid.iter().map(|x| x * x).sum::<f64>().sqrt()
    } else {
        spectral_norm(&mid, r, c)
    };
    (s * (1.0 + 1e-12) + rad2.sqrt() * (1.0 + 1e-12)).next_up()
}
