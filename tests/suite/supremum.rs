//! The sup over the simplex (src/supremum.rs): compass search from the best sample points, and the
//! certified branch-and-bound, on functions whose sup and maximiser are known in closed form.
//! (Theorem 2's tests use both on real models; these pin the search's own rules: which points it
//! climbs from, how it counts, where it stops, how NaN and the budget end it.)

use mfrl::simplex::{dist, SimplexGrid};
use mfrl::supremum::{
    branch_and_bound, cell_ball, maximise, maximise_from, BoundSettings, CellBound, SupSettings,
};

fn grid_points(n: usize, d: usize) -> Vec<Vec<f64>> {
    let g = SimplexGrid::new(n, d).unwrap();
    (0..g.size()).map(|i| g.point(i)).collect()
}

fn on_simplex(mu: &[f64]) -> bool {
    mu.iter().all(|&x| x >= 0.0) && (mu.iter().sum::<f64>() - 1.0).abs() < 1e-12
}

/// f(μ) = −‖μ − c‖² has its sup 0 at the interior point c, which Š_4 misses by more than 10⁻³:
/// the climb reaches it to 10⁻¹², the sampled value is the sample's exact maximum, and the count
/// of evaluations is the sample's plus the climbs'.
#[test]
fn compass_search_finds_an_interior_maximum() {
    let c = [0.137, 0.291, 0.402, 0.17];
    let f = |mu: &[f64]| -mu.iter().zip(&c).map(|(a, b)| (a - b).powi(2)).sum::<f64>();
    let sample = grid_points(4, 4);
    let best_sampled = sample
        .iter()
        .map(|mu| f(mu))
        .fold(f64::NEG_INFINITY, f64::max);
    let r = maximise(f, &sample, &SupSettings::default());
    assert_eq!(r.sampled, best_sampled);
    assert!(r.sampled < -1e-3 && r.value > -1e-12, "{r:?}");
    assert!(dist(&r.argmax, &c) < 1e-6, "{r:?}");
    assert!(on_simplex(&r.argmax));
    assert_eq!(
        r.value,
        f(&r.argmax),
        "the value is the function at the argmax"
    );
    // 4 starts of at most 400 evaluations each
    assert!(r.evaluations > sample.len() && r.evaluations <= sample.len() + 4 * 400);
}

/// f(μ) = μ₀ has its sup 1 at the vertex e₀: the moves are shortened where a coordinate would turn
/// negative, so the climb ends exactly on the vertex, never outside the simplex.
#[test]
fn compass_search_reaches_a_vertex_and_stays_on_the_simplex() {
    let f = |mu: &[f64]| mu[0];
    let sample = vec![vec![0.3, 0.3, 0.4], vec![0.1, 0.2, 0.7]];
    let s = SupSettings {
        starts: 2,
        first_step: 0.25,
        ..SupSettings::default()
    };
    let r = maximise(f, &sample, &s);
    assert_eq!(r.sampled, 0.3);
    // the last moves take exactly what is left of μ₁ and μ₂: they end at 0, μ₀ at 1 to rounding
    assert!((r.value - 1.0).abs() < 1e-15, "{r:?}");
    assert_eq!(&r.argmax[1..], &[0.0, 0.0]);
}

/// The settings are obeyed: no start means the sample's maximum and its point, with the sample's
/// evaluations only; one start of at most 5 evaluations costs exactly 5 more (the climb has not
/// converged after 5); the climb starts from the best sample point, not another.
#[test]
fn compass_search_obeys_its_budget_and_starts() {
    let c = [0.137, 0.291, 0.402, 0.17];
    let f = |mu: &[f64]| -dist(mu, &c);
    let sample = grid_points(4, 4);
    let vals: Vec<f64> = sample.iter().map(|mu| f(mu)).collect();
    let k_best = (0..vals.len())
        .max_by(|&a, &b| vals[a].total_cmp(&vals[b]))
        .unwrap();
    let none = maximise_from(
        f,
        &sample,
        &vals,
        &SupSettings {
            starts: 0,
            ..SupSettings::default()
        },
    );
    assert_eq!(none.value, vals[k_best]);
    assert_eq!(none.sampled, vals[k_best]);
    assert_eq!(none.argmax, sample[k_best]);
    assert_eq!(none.evaluations, sample.len());
    let five = maximise_from(
        f,
        &sample,
        &vals,
        &SupSettings {
            starts: 1,
            max_evals: 5,
            ..SupSettings::default()
        },
    );
    assert_eq!(five.evaluations, sample.len() + 5);
    assert!(five.value >= vals[k_best]);
    // the one climb started at the best sample point: it moved at most 5 steps of 0.05 from it
    assert!(dist(&five.argmax, &sample[k_best]) <= 5.0 * 0.05 * 2f64.sqrt() + 1e-12);
    // a first step below the smallest: no climb at all
    let tiny = maximise_from(
        f,
        &sample,
        &vals,
        &SupSettings {
            first_step: 1e-10,
            min_step: 1e-9,
            ..SupSettings::default()
        },
    );
    assert_eq!(tiny.evaluations, sample.len());
    assert_eq!(tiny.value, vals[k_best]);
}

/// NaN proves nothing: a NaN on the sample, or one met only while climbing, makes the sup NaN,
/// with the point where it was met.
#[test]
fn compass_search_propagates_nan() {
    let sample = grid_points(4, 3);
    let bad = sample[3].clone();
    let at_sample = maximise(
        |mu: &[f64]| {
            if mu == bad.as_slice() {
                f64::NAN
            } else {
                mu[0]
            }
        },
        &sample,
        &SupSettings::default(),
    );
    assert!(at_sample.value.is_nan() && at_sample.sampled.is_nan());
    assert_eq!(at_sample.argmax, bad);
    // NaN above μ₀ = 0.9, which no sample point reaches (the points of Š_4 with μ₀ ≤ 0.5)
    let low: Vec<Vec<f64>> = sample.into_iter().filter(|mu| mu[0] <= 0.5).collect();
    let climbed = maximise(
        |mu: &[f64]| if mu[0] > 0.9 { f64::NAN } else { mu[0] },
        &low,
        &SupSettings::default(),
    );
    assert_eq!(climbed.sampled, 0.5);
    assert!(climbed.value.is_nan(), "{climbed:?}");
    assert!(climbed.argmax[0] > 0.9);
}

/// The ball around the standard simplex in R³: centre (1/3, 1/3, 1/3), radius √6/3.
#[test]
fn cell_ball_of_the_simplex() {
    let v = vec![
        vec![1.0, 0.0, 0.0],
        vec![0.0, 1.0, 0.0],
        vec![0.0, 0.0, 1.0],
    ];
    let (c, r) = cell_ball(&v);
    for x in &c {
        assert!((x - 1.0 / 3.0).abs() < 1e-15);
    }
    assert!((r - 6f64.sqrt() / 3.0).abs() < 1e-15, "{r}");
    // an edge [e₀, e₁]: centre its midpoint, radius half its length √2/2
    let (c, r) = cell_ball(&[vec![1.0, 0.0], vec![0.0, 1.0]]);
    assert_eq!(c, vec![0.5, 0.5]);
    assert!((r - 0.5 * 2f64.sqrt()).abs() < 1e-15);
}

fn lipschitz_bound(c: &[f64]) -> impl Fn(&[f64], f64) -> CellBound + Sync + '_ {
    // f(μ) = −‖μ − c‖ is 1-Lipschitz with sup 0 at c: over a ball of radius r around x, f ≤ f(x) + r
    move |x, r| CellBound {
        value: -dist(x, c),
        tag: 7,
        upper: -dist(x, c) + r,
    }
}

/// The branch-and-bound brackets the known sup 0: upper ≥ 0 ≥ best, within what was asked; its
/// witness is a point of the simplex where the value is the best; a smaller budget leaves a valid,
/// looser bound; the same run gives the same bits.
#[test]
fn branch_and_bound_brackets_a_known_sup() {
    let c = [0.137, 0.291, 0.402, 0.17];
    let s = BoundSettings {
        max_cells: 50_000,
        rel_tol: 0.0,
    };
    let b = branch_and_bound(4, lipschitz_bound(&c), |u, _| u <= 2e-3, &s);
    assert!(b.upper >= 0.0 && b.upper <= 2e-3, "{b:?}");
    assert!(b.best <= 0.0 && b.best > -2e-2, "{b:?}");
    assert_eq!(b.stop, "decided");
    assert_eq!(b.tag, 7);
    assert!(on_simplex(&b.witness));
    assert_eq!(b.best, -dist(&b.witness, &c));
    assert!(b.cells > 1 && b.cells <= 50_000 + 64);
    let again = branch_and_bound(4, lipschitz_bound(&c), |u, _| u <= 2e-3, &s);
    assert_eq!(
        (again.upper, again.best, again.cells),
        (b.upper, b.best, b.cells)
    );
    let loose = branch_and_bound(
        4,
        lipschitz_bound(&c),
        |_, _| false,
        &BoundSettings {
            max_cells: 40,
            rel_tol: 0.0,
        },
    );
    assert!(loose.upper >= 0.0 && loose.upper > b.upper, "{loose:?}");
    assert_eq!(loose.stop, "cell budget reached");
    // the budget is checked per batch of 32 cells split into 64 children
    assert!(
        loose.cells >= 40 && loose.cells < 40 + 64,
        "{}",
        loose.cells
    );
    // one cell only: the root's bound, f(centre) + radius
    let root = branch_and_bound(
        4,
        lipschitz_bound(&c),
        |_, _| false,
        &BoundSettings {
            max_cells: 1,
            rel_tol: 0.0,
        },
    );
    let centre = [0.25; 4];
    let r0 = dist(&centre, &[1.0, 0.0, 0.0, 0.0]);
    assert_eq!(root.cells, 1);
    assert_eq!(root.upper, -dist(&centre, &c) + r0);
    assert_eq!(root.best, -dist(&centre, &c));
}

/// Stopping rules: a constant function converges at once (upper = best); a relative tolerance
/// stops when upper − best ≤ tol·|upper| and the bracket then holds the sup 0.
#[test]
fn branch_and_bound_stops_when_converged() {
    let flat = branch_and_bound(
        3,
        |_, _| CellBound {
            value: 2.0,
            tag: 0,
            upper: 2.0,
        },
        |_, _| false,
        &BoundSettings::default(),
    );
    assert_eq!(flat.stop, "converged");
    assert_eq!((flat.upper, flat.best, flat.cells), (2.0, 2.0, 1));
    // f(μ) = 10 − ‖μ − c‖: sup 10; a 5 % relative tolerance, i.e. a gap of about 0.5 (the root's
    // is its radius √6/3 ≈ 0.82)
    let c = [0.2, 0.3, 0.5];
    let b = branch_and_bound(
        3,
        |x, r| CellBound {
            value: 10.0 - dist(x, &c),
            tag: 0,
            upper: 10.0 - dist(x, &c) + r,
        },
        |_, _| false,
        &BoundSettings {
            max_cells: 100_000,
            rel_tol: 0.05,
        },
    );
    assert_eq!(b.stop, "converged");
    assert!(b.upper - b.best <= 0.05 * b.upper.abs(), "{b:?}");
    assert!(b.upper >= 10.0 && b.best <= 10.0, "{b:?}");
    assert!(
        b.upper - b.best > 0.05,
        "stopped at the tolerance, not far below it: {b:?}"
    );
}

/// A child lies in its parent, so the parent's bound holds for it: a bound function that grows
/// as cells shrink (valid, but loose) never raises the result above the root's bound.
#[test]
fn branch_and_bound_keeps_the_parents_bound() {
    let root_upper = 10.0;
    let b = branch_and_bound(
        3,
        |x, r| CellBound {
            value: x[0],
            tag: 0,
            upper: if r > 0.5 { root_upper } else { 100.0 },
        },
        |_, _| false,
        &BoundSettings {
            max_cells: 500,
            rel_tol: 0.0,
        },
    );
    assert_eq!(b.upper, root_upper, "{b:?}");
    assert!(b.best > 0.8 && b.best <= 1.0, "{b:?}");
}

/// A NaN value or bound, at the root or at a later cell, makes the result NaN, with its cell.
#[test]
fn branch_and_bound_propagates_nan() {
    let nan_root = branch_and_bound(
        3,
        |_, _| CellBound {
            value: f64::NAN,
            tag: 0,
            upper: 1.0,
        },
        |_, _| false,
        &BoundSettings::default(),
    );
    assert!(nan_root.upper.is_nan() && nan_root.best.is_nan());
    assert_eq!(nan_root.stop, "NaN");
    assert_eq!(nan_root.cells, 1);
    let later = branch_and_bound(
        3,
        |x, r| CellBound {
            value: x[0],
            tag: 3,
            upper: if x[0] > 0.6 { f64::NAN } else { x[0] + r },
        },
        |_, _| false,
        &BoundSettings::default(),
    );
    assert!(later.upper.is_nan() && later.best.is_nan(), "{later:?}");
    assert_eq!(later.stop, "NaN");
    assert!(later.witness[0] > 0.6);
    assert_eq!(later.tag, 3);
}

/// Only a strict improvement moves the climb: on a constant function no move improves, so every
/// round evaluates each of the d(d − 1) = 6 directions once and halves t, from 0.25 while
/// t ≥ 0.01 (0.25, 0.125, 0.0625, 0.03125, 0.015625: 5 rounds, 30 evaluations), and the climb ends
/// where it started. Accepting an equal value instead walks the plateau until the budget ends.
#[test]
fn compass_search_moves_only_on_a_strict_improvement() {
    let start = vec![0.2, 0.3, 0.5];
    let s = SupSettings {
        starts: 1,
        first_step: 0.25,
        min_step: 0.01,
        max_evals: 1000,
    };
    let r = maximise(|_: &[f64]| 1.0, std::slice::from_ref(&start), &s);
    assert_eq!(r.evaluations, 1 + 30, "{r:?}");
    assert_eq!(r.argmax, start);
    assert_eq!(r.value, 1.0);
}

/// Ties keep the first sample point: f(μ) = −min(‖μ − p₁‖, ‖μ − p₂‖) has its sup 0 at p₁ and p₂,
/// both in the sample (p₁ first), and no climb improves on either; the result is p₁, the first of
/// the sample's points that attains the sup, whichever climb ran last.
#[test]
fn compass_search_keeps_the_first_of_tied_maximisers() {
    let (p1, p2) = (vec![0.2, 0.3, 0.5], vec![0.5, 0.3, 0.2]);
    let f = |mu: &[f64]| -dist(mu, &p1).min(dist(mu, &p2));
    let sample = vec![p1.clone(), p2.clone(), vec![1.0 / 3.0; 3]];
    let s = SupSettings {
        starts: 3,
        ..SupSettings::default()
    };
    let r = maximise(f, &sample, &s);
    assert_eq!(r.value, 0.0);
    assert_eq!(r.argmax, p1, "{r:?}");
}

/// The refinement's count is exact: each round splits the (at most) 32 open cells with the
/// largest bounds into two children each, and the budget is checked before a round. From the root
/// (1 cell) the rounds split 1, 2, 4, 8, 16, 32 cells (127 cells), and with a budget of 150 one
/// more round of 32 (64 children): 191 cells. A batch of 33 would give 193.
#[test]
fn branch_and_bound_splits_in_batches_of_32() {
    let c = [0.137, 0.291, 0.402, 0.17];
    let b = branch_and_bound(
        4,
        lipschitz_bound(&c),
        |_, _| false,
        &BoundSettings {
            max_cells: 150,
            rel_tol: 0.0,
        },
    );
    assert_eq!(b.stop, "cell budget reached");
    assert_eq!(b.cells, 191, "{b:?}");
}

/// Which of equal longest edges a split halves decides every later cell (and so the bits of every
/// certified bound): the first in vertex order; and among cells of equal value the witness is the
/// first evaluated. The root simplex of Δ² has three equal edges; its
/// split halves (e0, e1), so its two children are centred at the centroids (1/6, 1/2, 1/3) and
/// (1/2, 1/6, 1/3) of {m, e1, e2} and {e0, m, e2}, m = (½, ½, 0) (halving the last one, (e1, e2),
/// would centre them at (1/3, 1/6, 1/2) and (1/3, 1/2, 1/6)).
#[test]
fn a_split_halves_the_first_longest_edge() {
    let seen = std::sync::Mutex::new(Vec::new());
    let b = branch_and_bound(
        3,
        |x, r| {
            seen.lock().unwrap().push(x.to_vec());
            CellBound {
                value: 0.0,
                tag: 0,
                upper: 1.0 + r,
            }
        },
        |_, _| false,
        &BoundSettings {
            max_cells: 3,
            rel_tol: 0.0,
        },
    );
    assert_eq!(b.cells, 3);
    // every cell's value is 0: the witness stays the first cell's centre (ties keep the first)
    assert_eq!(b.best, 0.0);
    assert!(
        b.witness.iter().all(|x| (x - 1.0 / 3.0).abs() < 1e-15),
        "{:?}",
        b.witness
    );
    let seen = seen.into_inner().unwrap();
    assert_eq!(seen.len(), 3, "{seen:?}");
    let near = |a: &[f64], b: [f64; 3]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-15);
    for want in [[1.0 / 6.0, 0.5, 1.0 / 3.0], [0.5, 1.0 / 6.0, 1.0 / 3.0]] {
        assert!(
            seen[1..].iter().any(|c| near(c, want)),
            "{want:?} not in {seen:?}"
        );
    }
}

/// The cells split are the documented ones: with every upper bound equal, branch-and-bound splits
/// the oldest cells first, 32 at a time, each at its first longest edge. A breadth-first
/// subdivision written out here evaluates the same centres for a budget of 150 cells, which ends
/// inside a generation (1 + 2 + … + 64 = 127, then batches of 32 of the 128 cells of the next),
/// so a heap that broke ties otherwise, or another batch size, would evaluate other cells.
#[test]
fn equal_bounds_split_the_oldest_cells_first() {
    let seen = std::sync::Mutex::new(Vec::new());
    let b = branch_and_bound(
        3,
        |x, _| {
            seen.lock().unwrap().push(x.to_vec());
            CellBound {
                value: -x[0],
                tag: 0,
                upper: 1.0,
            }
        },
        |_, _| false,
        &BoundSettings {
            max_cells: 150,
            rel_tol: 0.0,
        },
    );
    let centre = |v: &[Vec<f64>]| -> Vec<f64> {
        (0..3)
            .map(|i| v.iter().map(|p| p[i]).sum::<f64>() / v.len() as f64)
            .collect()
    };
    let root: Vec<Vec<f64>> = (0..3)
        .map(|k| (0..3).map(|i| if i == k { 1.0 } else { 0.0 }).collect())
        .collect();
    let mut want = vec![centre(&root)];
    let mut queue = std::collections::VecDeque::from([root]);
    let mut cells = 1;
    while cells < 150 {
        let batch: Vec<_> = (0..32).filter_map(|_| queue.pop_front()).collect();
        for v in batch {
            let (mut a, mut c, mut len) = (0, 1, -1.0);
            for i in 0..3 {
                for j in i + 1..3 {
                    if dist(&v[i], &v[j]) > len {
                        (a, c, len) = (i, j, dist(&v[i], &v[j]));
                    }
                }
            }
            let mid: Vec<f64> = (0..3).map(|i| 0.5 * (v[a][i] + v[c][i])).collect();
            let (mut left, mut right) = (v.clone(), v.clone());
            left[a] = mid.clone();
            right[c] = mid;
            for child in [left, right] {
                cells += 1;
                want.push(centre(&child));
                queue.push_back(child);
            }
        }
    }
    let key = |v: &Vec<f64>| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    let mut got: Vec<_> = seen.into_inner().unwrap().iter().map(key).collect();
    let mut want: Vec<_> = want.iter().map(key).collect();
    got.sort();
    want.sort();
    assert_eq!(b.cells, 1 + 2 + 4 + 8 + 16 + 32 + 64 + 64);
    assert_eq!(got, want);
}
