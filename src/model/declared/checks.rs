//! The load-time checks of a declared model (see the module docs of [`super`]): at every point of
//! the check grid Š_m and every start, for every (ã, e), finite values, probabilities and rates
//! ≥ 0 (up to [`super::NEG_TOL`]), kernel rows and map outputs summing to 1 (up to
//! [`super::SUM_TOL`]) and a finite reward; for kind `rates`, Δt against the exit rate, sampled on
//! the grid (a lower bound on its sup) and enclosed by interval arithmetic over the box cover of
//! the simplex (an upper bound, proofs/theorem2.md T9); and the reward's range [lo, hi] over the
//! simplex, exact at the vertices for a reward affine in μ, else an interval enclosure.

use rayon::prelude::*;

use super::lipschitz::box_around;
use super::{merr, Declared, Kind, CHECK_BUDGET, CHECK_GRID, NEG_TOL, SUM_TOL};
use crate::error::{Error, Result};
use crate::model::cyber::Scheme;
use crate::model::formula::{Expr, Interval};
use crate::model::MeanFieldModel;
use crate::simplex::{SimplexGrid, MAX_STATES};

/// A number with 12 significant digits, trailing zeros dropped (0.8999999999999999 → 0.9).
fn short(x: f64) -> String {
    let s = format!("{x:.12e}");
    let (m, e) = s.split_once('e').expect("exponent form");
    let m = m.trim_end_matches('0').trim_end_matches('.');
    let e: i32 = e.parse().expect("exponent");
    if (-4..12).contains(&e) {
        format!("{}", format!("{m}e{e}").parse::<f64>().expect("a number"))
    } else {
        format!("{m}e{e}")
    }
}

fn fmt_mu(mu: &[f64], states: &[String]) -> String {
    let parts: Vec<String> = states
        .iter()
        .zip(mu)
        .map(|(s, v)| format!("{s} = {v:.4}"))
        .collect();
    format!("μ = ({})", parts.join(", "))
}

impl Declared {
    /// The load-time checks (see the module docs).
    pub(super) fn check(&mut self) -> Result<()> {
        let d = self.d;
        let jk = (self.n_feedbacks * self.n_noise) as u64;
        let mut m = CHECK_GRID;
        while m > 1 && SimplexGrid::new(m, d)?.size() as u64 * jk > CHECK_BUDGET {
            m -= 1;
        }
        self.check_grid = m;
        let grid = SimplexGrid::new(m, d)?;
        let mut points: Vec<Vec<f64>> = (0..grid.size()).map(|r| grid.point(r)).collect();
        points.extend(self.standard_starts());
        let origin = self.spec.origin.clone();
        let states = self.spec.states.clone();
        let where_ = |mu: &[f64], j: usize, e: usize, on_grid: bool| {
            let mut a = vec![0; d];
            self.actions_of(j, &mut a);
            let fb: Vec<String> = states
                .iter()
                .zip(&a)
                .map(|(s, k)| format!("{s}: {k}"))
                .collect();
            format!(
                "at {} ({}), feedback ({}){}",
                fmt_mu(mu, &states),
                if on_grid {
                    format!("a point of the check grid Š_{m}")
                } else {
                    "a start of the model".into()
                },
                fb.join(", "),
                if self.n_noise > 1 {
                    format!(", noise outcome {e}")
                } else {
                    String::new()
                }
            )
        };
        let nf = self.spec.formulas.len();
        let ngrid = grid.size();
        let bad: Option<Error> = points
            .par_iter()
            .enumerate()
            .find_map_first(|(pi, mu)| {
                let on_grid = pi < ngrid;
                for j in 0..self.n_feedbacks {
                    let r = self.reward(mu, j);
                    if !r.is_finite() {
                        return Some(merr(&origin, &self.spec.reward.key, format!("the reward is {r} {}", where_(mu, j, 0, on_grid))));
                    }
                    for e in 0..self.n_noise {
                        let base = (j * self.n_noise + e) * nf;
                        let vals: Vec<f64> = self.progs[base..base + nf].iter().map(|p| p.eval(mu)).collect();
                        for (f, v) in vals.iter().enumerate() {
                            let key = &self.spec.formulas[f].key;
                            if !v.is_finite() {
                                return Some(merr(&origin, key, format!("the formula is {v} {}", where_(mu, j, e, on_grid))));
                            }
                            if self.spec.kind != Kind::Map && *v < -NEG_TOL {
                                let what = if self.spec.kind == Kind::Kernel { "a negative probability" } else { "a negative rate" };
                                return Some(merr(&origin, key, format!("{what} ({v:e}) {}", where_(mu, j, e, on_grid))));
                            }
                        }
                        match self.spec.kind {
                            Kind::Kernel => {
                                for (x, state) in states.iter().enumerate().take(d) {
                                    let s: f64 = (0..nf).filter(|&f| self.pairs[f].0 == x).map(|f| vals[f]).sum();
                                    if (s - 1.0).abs() > SUM_TOL {
                                        return Some(merr(&origin, &format!("dynamics.P.{state}"), format!("the row sums to {}, not 1 (tolerance {SUM_TOL:e}) {}", short(s), where_(mu, j, e, on_grid))));
                                    }
                                }
                            }
                            Kind::Map => {
                                if let Some(y) = vals.iter().position(|v| *v < -NEG_TOL) {
                                    return Some(merr(&origin, &self.spec.formulas[y].key, format!("the next distribution has a negative entry ({:e}) {}: a map must stay on the simplex", vals[y], where_(mu, j, e, on_grid))));
                                }
                                let s: f64 = vals.iter().sum();
                                if (s - 1.0).abs() > SUM_TOL {
                                    return Some(merr(&origin, "dynamics.next", format!("the next distribution sums to {}, not 1 (tolerance {SUM_TOL:e}) {}: a map must stay on the simplex", short(s), where_(mu, j, e, on_grid))));
                                }
                            }
                            Kind::Rates => {}
                        }
                    }
                }
                None
            });
        if let Some(e) = bad {
            return Err(e);
        }
        if self.spec.kind == Kind::Rates {
            self.check_rates(&grid)?;
        }
        self.reward_range = self.reward_enclosure(&grid)?;
        Ok(())
    }

    /// The exit rate of each state over the simplex: sampled on the grid (a lower bound on the
    /// sup) and enclosed over the box cover (an upper bound); Δt is checked against both.
    fn check_rates(&mut self, grid: &SimplexGrid) -> Result<()> {
        let d = self.d;
        let origin = self.spec.origin.clone();
        let (lower, at) = self.sampled_exit_rate(grid);
        let mut upper = self.enclosed_exit_rate(grid.n());
        // refine the cover while the bound cannot decide (at most Š_64 or the budget)
        let mut m = grid.n();
        let dt = self.spec.dt;
        let jk = (self.n_feedbacks * self.n_noise) as u64;
        while dt * upper > 1.0 && dt * lower <= 1.0 && m < 64 {
            m *= 2;
            // a cover too large for the grid's own cap is over the budget too (not an error)
            let affordable =
                SimplexGrid::new(m, d).is_ok_and(|g| g.size() as u64 * jk <= 4 * CHECK_BUDGET);
            if !affordable {
                break;
            }
            upper = upper.min(self.enclosed_exit_rate(m));
        }
        self.max_exit_rate = Some(upper);
        let (state, mu, j) = at;
        let sname = &self.spec.states[state];
        match self.spec.scheme {
            Scheme::Euler => {
                if dt * lower > 1.0 {
                    return Err(merr(&origin, "dynamics.dt", format!(
                        "{dt} is out of range: allowed (0, {:.6}] for the Euler scheme (1 / the exit rate {lower:.6} of {sname} {}, feedback {j}; beyond it I + ΔtR has a negative diagonal), or use scheme = \"expm\"",
                        1.0 / lower, fmt_mu(&mu, &self.spec.states))));
                }
                if dt * upper > 1.0 {
                    return Err(merr(&origin, "dynamics.dt", format!(
                        "{dt} is out of range: allowed (0, {:.6}] for the Euler scheme (1 / a certified bound {upper:.6} on the largest exit rate over the simplex; the largest sampled one is {lower:.6}, so the step may be stochastic up to Δt = {:.6}, but that could not be proved), or use scheme = \"expm\"",
                        1.0 / upper, 1.0 / lower)));
                }
            }
            Scheme::Expm => {
                if dt * upper > 1e6 || !upper.is_finite() {
                    return Err(merr(&origin, "dynamics.dt", format!(
                        "{dt} is out of range: allowed (0, {:.6e}] for the exponential scheme (its uniformization takes ⌈qΔt⌉ sub-steps, q ≤ {upper:.6} the largest exit rate; at most 10⁶)",
                        1e6 / upper)));
                }
            }
        }
        Ok(())
    }

    /// The largest exit rate at the grid's points, with its witness (state, μ, feedback): where
    /// several tie, the first in the loops' order (point rank, feedback, noise outcome, state).
    fn sampled_exit_rate(&self, grid: &SimplexGrid) -> (f64, (usize, Vec<f64>, usize)) {
        let nf = self.spec.formulas.len();
        let mut best = (0.0, (0, grid.point(0), 0));
        for r in 0..grid.size() {
            let mu = grid.point(r);
            for j in 0..self.n_feedbacks {
                for e in 0..self.n_noise {
                    let base = (j * self.n_noise + e) * nf;
                    let mut exit = [0.0; MAX_STATES];
                    for f in 0..nf {
                        exit[self.pairs[f].0] += self.progs[base + f].eval(&mu);
                    }
                    for (x, &q) in exit[..self.d].iter().enumerate() {
                        if q > best.0 {
                            best = (q, (x, mu.clone(), j));
                        }
                    }
                }
            }
        }
        best
    }

    fn enclosed_exit_rate(&self, m: usize) -> f64 {
        let Ok(grid) = SimplexGrid::new(m, self.d) else {
            return f64::INFINITY;
        };
        let exprs: Vec<Vec<Expr>> = (0..self.n_feedbacks * self.n_noise)
            .map(|je| {
                let vals = self.slot_values(je / self.n_noise, je % self.n_noise);
                self.spec
                    .formulas
                    .iter()
                    .map(|f| f.expr.substitute(&vals))
                    .collect()
            })
            .collect();
        (0..grid.size())
            .into_par_iter()
            .map(|r| {
                let bx = box_around(&grid.point(r), m);
                let mut worst: f64 = 0.0;
                for fs in &exprs {
                    let mut exit = [Interval::point(0.0); MAX_STATES];
                    for (f, e) in fs.iter().enumerate() {
                        let x = self.pairs[f].0;
                        let v = e.eval_dual(&bx, &[]).v;
                        exit[x] = Interval::new(exit[x].lo + v.lo, (exit[x].hi + v.hi).next_up());
                    }
                    for q in &exit[..self.d] {
                        worst = if q.hi.is_nan() {
                            f64::INFINITY
                        } else {
                            worst.max(q.hi)
                        };
                    }
                }
                worst
            })
            .reduce(|| 0.0, f64::max)
    }

    /// Bounds (lo, hi) on f̃ over the simplex: exact at the vertices for a reward affine in μ,
    /// else an interval enclosure over the box cover of Š_m.
    fn reward_enclosure(&self, grid: &SimplexGrid) -> Result<(f64, f64)> {
        let d = self.d;
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for j in 0..self.n_feedbacks {
            let e = self.reward_expr(j);
            if e.degree().is_some_and(|g| g <= 1) {
                for k in 0..d {
                    let mut v = vec![0.0; d];
                    v[k] = 1.0;
                    let r = self.reward(&v, j);
                    lo = lo.min(r);
                    hi = hi.max(r);
                }
                continue;
            }
            let (l, h) = (0..grid.size())
                .into_par_iter()
                .map(|r| {
                    let iv = e.eval_dual(&box_around(&grid.point(r), grid.n()), &[]).v;
                    if iv.lo.is_nan() || iv.hi.is_nan() {
                        (f64::NEG_INFINITY, f64::INFINITY)
                    } else {
                        (iv.lo, iv.hi)
                    }
                })
                .reduce(
                    || (f64::INFINITY, f64::NEG_INFINITY),
                    |a, b| (a.0.min(b.0), a.1.max(b.1)),
                );
            lo = lo.min(l);
            hi = hi.max(h);
        }
        if !(lo.is_finite() && hi.is_finite()) {
            return Err(merr(&self.spec.origin, &self.spec.reward.key, format!(
                "the reward could not be bounded on the simplex (its interval enclosure over the boxes of Š_{} is [{lo}, {hi}]): the theory and the certified reference need a bounded f̃",
                grid.n())));
        }
        Ok((lo, hi))
    }
}
