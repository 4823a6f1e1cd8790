//! A sup over the simplex is a maximisation, not a sample. Every "sup over μ" the crate reports
//! (Theorem 2's left side and its step 3, the reference's Bellman residual) starts from a sample
//! and then climbs from its best points by compass search on the simplex: moves of mass t from one
//! state to another (the directions e_i − e_j, which keep Σμ = 1; a move is shortened where a
//! coordinate would turn negative), the first improving move taken, t halved when none improves,
//! down to `min_step`. The functions maximised are piecewise smooth with jumps where Proj μ changes
//! cell, so the search is derivative-free. The report keeps both values: the maximised one and the
//! sample's, so a reader sees how much the sample missed.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// How hard to climb.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SupSettings {
    /// The number of best sample points to climb from.
    pub starts: usize,
    /// The first step (mass moved between two states).
    pub first_step: f64,
    /// The smallest step.
    pub min_step: f64,
    /// The largest number of evaluations per start.
    pub max_evals: usize,
}

impl Default for SupSettings {
    fn default() -> Self {
        SupSettings {
            starts: 4,
            first_step: 0.05,
            min_step: 1e-9,
            max_evals: 400,
        }
    }
}

/// The result of a maximisation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Supremum {
    /// The largest value found (the sample's or higher).
    pub value: f64,
    /// The largest value on the sample alone.
    pub sampled: f64,
    /// Where `value` is attained.
    pub argmax: Vec<f64>,
    /// Evaluations of the function, the sample's included.
    pub evaluations: usize,
}

fn climb<F: Fn(&[f64]) -> f64>(
    f: &F,
    start: &[f64],
    v0: f64,
    s: &SupSettings,
) -> (f64, Vec<f64>, usize) {
    let d = start.len();
    let mut mu = start.to_vec();
    let mut best = v0;
    let mut t = s.first_step;
    let mut evals = 0;
    let mut trial = vec![0.0; d];
    while t >= s.min_step && evals < s.max_evals {
        let mut improved = false;
        'dirs: for i in 0..d {
            for j in 0..d {
                if i == j || mu[j] <= 0.0 {
                    continue;
                }
                let step = t.min(mu[j]);
                trial.copy_from_slice(&mu);
                trial[i] += step;
                trial[j] -= step;
                if trial[j] < 0.0 {
                    trial[j] = 0.0;
                }
                let v = f(&trial);
                evals += 1;
                if v.is_nan() {
                    return (v, trial, evals);
                }
                if v > best {
                    best = v;
                    mu.copy_from_slice(&trial);
                    improved = true;
                    break 'dirs;
                }
                if evals >= s.max_evals {
                    break 'dirs;
                }
            }
        }
        if !improved {
            t *= 0.5;
        }
    }
    (best, mu, evals)
}

/// The sup of `f` over the simplex: the sample's maximum, then compass search from the
/// `s.starts` best sample points (see the module docs). NaN anywhere gives NaN.
pub fn maximise<F>(f: F, sample: &[Vec<f64>], s: &SupSettings) -> Supremum
where
    F: Fn(&[f64]) -> f64 + Sync,
{
    let bar = crate::progress::bar(sample.len() as u64, "sup over μ: the sample");
    let vals: Vec<f64> = sample
        .par_iter()
        .map(|mu| {
            let v = f(mu);
            bar.inc(1);
            v
        })
        .collect();
    bar.finish_and_clear();
    maximise_from(f, sample, &vals, s)
}

/// [`maximise`] with the sample's values already computed (`vals[k]` = f(`sample[k]`)).
pub fn maximise_from<F>(f: F, sample: &[Vec<f64>], vals: &[f64], s: &SupSettings) -> Supremum
where
    F: Fn(&[f64]) -> f64 + Sync,
{
    let mut order: Vec<usize> = (0..sample.len()).collect();
    if let Some(k) = vals.iter().position(|v| v.is_nan()) {
        return Supremum {
            value: f64::NAN,
            sampled: f64::NAN,
            argmax: sample[k].clone(),
            evaluations: sample.len(),
        };
    }
    order.sort_by(|&a, &b| vals[b].total_cmp(&vals[a]));
    let sampled = order.first().map_or(f64::NEG_INFINITY, |&k| vals[k]);
    let climbs: Vec<(f64, Vec<f64>, usize)> = order
        .iter()
        .take(s.starts)
        .collect::<Vec<_>>()
        .par_iter()
        .map(|&&k| climb(&f, &sample[k], vals[k], s))
        .collect();
    let mut out = Supremum {
        value: sampled,
        sampled,
        argmax: order.first().map_or_else(Vec::new, |&k| sample[k].clone()),
        evaluations: sample.len() + climbs.iter().map(|c| c.2).sum::<usize>(),
    };
    for (v, mu, _) in climbs {
        if v.is_nan() {
            out.value = v;
            out.argmax = mu;
            return out;
        }
        if v > out.value {
            out.value = v;
            out.argmax = mu;
        }
    }
    out
}

/// How far to refine a certified upper bound ([`branch_and_bound`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BoundSettings {
    /// The largest number of cells evaluated (each costs one evaluation of the function's
    /// ingredients at the cell's centre); reaching it leaves a valid but looser bound.
    pub max_cells: usize,
    /// Stop when upper − lower ≤ this × |upper|.
    pub rel_tol: f64,
}

impl Default for BoundSettings {
    fn default() -> Self {
        BoundSettings {
            max_cells: 20_000,
            rel_tol: 1e-3,
        }
    }
}

/// What one cell of the simplex gives: the function's value at the cell's centre (a point of the
/// simplex, so a lower bound on the sup) with a tag (e.g. the feedback where it is attained), and
/// an upper bound on the function over the whole cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellBound {
    /// The value at the centre.
    pub value: f64,
    /// Where in the centre's evaluation it is attained (a feedback index, say).
    pub tag: usize,
    /// An upper bound over the cell.
    pub upper: f64,
}

/// The result of a branch-and-bound.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Bounded {
    /// A certified upper bound on the sup over the simplex (the largest upper bound of the cells
    /// still open; valid however early the refinement stopped).
    pub upper: f64,
    /// The largest value found at a cell's centre.
    pub best: f64,
    /// Where it is attained.
    pub witness: Vec<f64>,
    /// The tag of that evaluation.
    pub tag: usize,
    /// Cells evaluated.
    pub cells: usize,
    /// Why it stopped: "converged" (upper − best within the tolerance), "decided" (the caller's
    /// rule), or "cell budget reached".
    pub stop: String,
    /// Seconds taken.
    pub seconds: f64,
}

#[derive(Debug, Clone)]
struct Cell {
    upper: f64,
    seq: u64,
    vertices: Vec<Vec<f64>>,
}

impl PartialEq for Cell {
    fn eq(&self, o: &Self) -> bool {
        self.upper.total_cmp(&o.upper).is_eq() && self.seq == o.seq
    }
}
impl Eq for Cell {}
impl PartialOrd for Cell {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Cell {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        // the largest upper bound first; among equals the oldest cell
        self.upper
            .total_cmp(&o.upper)
            .then_with(|| o.seq.cmp(&self.seq))
    }
}

/// The centre of a cell (the mean of its vertices) and its radius (the largest distance from the
/// centre to a vertex: the cell, the convex hull of its vertices, lies in that ball).
pub fn cell_ball(vertices: &[Vec<f64>]) -> (Vec<f64>, f64) {
    let d = vertices[0].len();
    let k = vertices.len() as f64;
    let c: Vec<f64> = (0..d)
        .map(|i| vertices.iter().map(|v| v[i]).sum::<f64>() / k)
        .collect();
    let r = vertices
        .iter()
        .map(|v| crate::simplex::dist(v, &c))
        .fold(0.0, f64::max);
    (c, r)
}

/// A certified upper bound on the sup of a function over the simplex by branch-and-bound: the
/// simplex is split into cells (each split halves a cell's longest edge), `bound(centre, radius)`
/// gives the value at the centre and an upper bound over the ball that holds the cell (from a
/// certified Lipschitz constant, say), and the cell with the largest upper bound is split next, in
/// batches of 32 (the same cells whatever the number of threads, so the same bits). The largest
/// upper bound of the open cells bounds the sup at every stage. Stops when upper − best ≤
/// `rel_tol`·|upper|, when `decided(upper, best)` holds, or after `max_cells` cells. A NaN value
/// or bound makes the result NaN.
pub fn branch_and_bound<F, D>(d: usize, bound: F, decided: D, s: &BoundSettings) -> Bounded
where
    F: Fn(&[f64], f64) -> CellBound + Sync,
    D: Fn(f64, f64) -> bool,
{
    use std::collections::BinaryHeap;
    let start = std::time::Instant::now();
    let root: Vec<Vec<f64>> = (0..d)
        .map(|i| {
            let mut v = vec![0.0; d];
            v[i] = 1.0;
            v
        })
        .collect();
    let (c0, r0) = cell_ball(&root);
    let b0 = bound(&c0, r0);
    let mut best = (b0.value, c0, b0.tag);
    let mut heap = BinaryHeap::new();
    heap.push(Cell {
        upper: b0.upper,
        seq: 0,
        vertices: root,
    });
    let mut seq = 1u64;
    let mut cells = 1usize;
    let nan = |b: &CellBound| b.value.is_nan() || b.upper.is_nan();
    if nan(&b0) {
        return Bounded {
            upper: f64::NAN,
            best: f64::NAN,
            witness: best.1,
            tag: best.2,
            cells,
            stop: "NaN".into(),
            seconds: start.elapsed().as_secs_f64(),
        };
    }
    let stop = loop {
        let top = heap.peek().map_or(f64::NEG_INFINITY, |c| c.upper);
        if top - best.0 <= s.rel_tol * top.abs() {
            break "converged";
        }
        if decided(top, best.0) {
            break "decided";
        }
        if cells >= s.max_cells {
            break "cell budget reached";
        }
        let mut batch = Vec::new();
        while batch.len() < 32 {
            match heap.pop() {
                Some(c) => batch.push(c),
                None => break,
            }
        }
        let children: Vec<(f64, Vec<Vec<f64>>)> = batch
            .iter()
            .flat_map(|c| {
                let v = &c.vertices;
                let (mut a, mut b, mut len) = (0, 1, -1.0);
                for i in 0..v.len() {
                    for j in i + 1..v.len() {
                        let l = crate::simplex::dist(&v[i], &v[j]);
                        if l > len {
                            (a, b, len) = (i, j, l);
                        }
                    }
                }
                let mid: Vec<f64> = v[a].iter().zip(&v[b]).map(|(x, y)| 0.5 * (x + y)).collect();
                let mut left = v.clone();
                left[a] = mid.clone();
                let mut right = v.clone();
                right[b] = mid;
                [(c.upper, left), (c.upper, right)]
            })
            .collect();
        let evals: Vec<(CellBound, Vec<f64>)> = children
            .par_iter()
            .map(|(_, v)| {
                let (c, r) = cell_ball(v);
                (bound(&c, r), c)
            })
            .collect();
        for ((parent, v), (b, c)) in children.into_iter().zip(evals) {
            cells += 1;
            if nan(&b) {
                return Bounded {
                    upper: f64::NAN,
                    best: f64::NAN,
                    witness: c,
                    tag: b.tag,
                    cells,
                    stop: "NaN".into(),
                    seconds: start.elapsed().as_secs_f64(),
                };
            }
            if b.value > best.0 {
                best = (b.value, c, b.tag);
            }
            heap.push(Cell {
                // a child lies in its parent: the parent's bound holds for it too
                upper: b.upper.min(parent),
                seq,
                vertices: v,
            });
            seq += 1;
        }
    };
    Bounded {
        upper: heap.peek().map_or(best.0, |c| c.upper.max(best.0)),
        best: best.0,
        witness: best.1,
        tag: best.2,
        cells,
        stop: stop.into(),
        seconds: start.elapsed().as_secs_f64(),
    }
}
