//! Interval arithmetic on formulas (src/model/formula/interval.rs), which certifies a declared
//! model's rate bound and Lipschitz constants (proofs/theorem2.md T9): each end of an exact
//! operation moved one float outwards, the documented answers where an operation is undefined
//! on the box, the generalised gradient at kinks, and, on random boxes, value and gradient
//! enclosures against the formula's own evaluation and finite differences.

use mfrl::model::formula::{parse, Expr, IDual, Interval};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

const INF: f64 = f64::INFINITY;

fn slot(s: &str) -> Option<usize> {
    ["x", "y", "z"].iter().position(|n| *n == s)
}

fn p(src: &str) -> Expr {
    parse(src, &slot).unwrap_or_else(|e| panic!("`{src}`: {e}"))
}

/// The dual of `src` over the box `b` (one pair per slot), the gradient in every slot.
fn dual(src: &str, b: &[(f64, f64)]) -> IDual {
    let vars: Vec<Interval> = b.iter().map(|&(lo, hi)| Interval::new(lo, hi)).collect();
    let wrt: Vec<usize> = (0..b.len()).collect();
    p(src).eval_dual(&vars, &wrt)
}

fn iv(lo: f64, hi: f64) -> Interval {
    Interval::new(lo, hi)
}

/// [x, x] widened one float each way: an exact result, rounded outwards.
fn out(x: f64) -> Interval {
    iv(x.next_down(), x.next_up())
}

fn out2(lo: f64, hi: f64) -> Interval {
    iv(lo.next_down(), hi.next_up())
}

fn encloses(i: Interval, x: f64) -> bool {
    i.lo <= x && x <= i.hi
}

#[test]
fn exact_operations_round_each_end_one_float_outwards() {
    let b = [(1.0, 2.0), (3.0, 4.0)];
    assert_eq!(dual("x + y", &b).v, out2(4.0, 6.0));
    assert_eq!(dual("x - y", &b).v, out2(-3.0, -1.0));
    assert_eq!(dual("y - x", &b).v, out2(1.0, 3.0));
    // the four products' least and greatest, whatever the signs
    assert_eq!(dual("x * y", &[(-1.0, 2.0), (3.0, 4.0)]).v, out2(-4.0, 8.0));
    assert_eq!(
        dual("x * y", &[(-2.0, -1.0), (3.0, 4.0)]).v,
        out2(-8.0, -3.0)
    );
    assert_eq!(
        dual("x * y", &[(-2.0, -1.0), (-4.0, 3.0)]).v,
        out2(-6.0, 8.0)
    );
    // negation is exact
    assert_eq!(dual("-x", &b).v, iv(-2.0, -1.0));
    // x/y is x·(1/y): 1/[2, 4] = [0.25⁻, 0.5⁺], then [1, 2] times it, rounded again
    let d = dual("x / y", &[(1.0, 2.0), (2.0, 4.0)]);
    assert_eq!(d.v.lo, 0.25f64.next_down().next_down());
    assert_eq!(d.v.hi, 1.0f64.next_up().next_up());
    // infinite ends stay infinite, and a constant is a point
    assert_eq!(dual("x + y", &[(1.0, INF), (-INF, 0.0)]).v, iv(-INF, INF));
    assert_eq!(dual("0.5", &b).v, iv(0.5, 0.5));
}

#[test]
fn undefined_operations_give_the_whole_line() {
    let all = iv(-INF, INF);
    // 0·∞
    assert_eq!(dual("x * y", &[(0.0, 1.0), (1.0, INF)]).v, all);
    // a divisor whose interval holds 0, at an end or inside
    for yb in [(-1.0, 1.0), (0.0, 1.0), (-1.0, 0.0), (0.0, 0.0)] {
        assert_eq!(dual("x / y", &[(1.0, 2.0), yb]).v, all, "y in {yb:?}");
        assert_eq!(dual("x^-1", &[yb]).v, all, "x in {yb:?}");
    }
    // log at or below 0: value and gradient unbounded
    for xb in [(0.0, 1.0), (-1.0, -0.5)] {
        let d = dual("log(x)", &[xb]);
        assert_eq!((d.v, d.g[0]), (all, all), "x in {xb:?}");
    }
    // sqrt at or below 0: the value is enclosed, the gradient is not
    let d = dual("sqrt(x)", &[(0.0, 4.0)]);
    assert_eq!((d.v, d.g[0]), (iv(0.0, 2.0f64.next_up()), all));
    let d = dual("sqrt(x)", &[(-1.0, -0.5)]);
    assert_eq!(d.v, iv(0.0, 0.0f64.next_up()));
}

#[test]
fn magnitude() {
    assert_eq!(iv(-3.0, 2.0).mag(), 3.0);
    assert_eq!(iv(-1.0, 4.0).mag(), 4.0);
    assert_eq!(iv(1.0, f64::NAN).mag(), INF);
    assert_eq!(iv(f64::NAN, 1.0).mag(), INF);
    assert_eq!(Interval::point(-2.5), iv(-2.5, -2.5));
}

#[test]
fn variables_carry_unit_gradients_in_their_own_slot() {
    let d = dual("y", &[(1.0, 2.0), (3.0, 4.0)]);
    assert_eq!(d.v, iv(3.0, 4.0));
    assert_eq!(d.g, vec![iv(0.0, 0.0), iv(1.0, 1.0)]);
    // the gradient in a chosen subset of slots, in its order
    let vars = [iv(1.0, 2.0), iv(3.0, 4.0), iv(5.0, 6.0)];
    let d = p("z").eval_dual(&vars, &[2, 0]);
    assert_eq!(d.g, vec![iv(1.0, 1.0), iv(0.0, 0.0)]);
    // a constant has gradient 0
    assert_eq!(dual("2", &[(1.0, 2.0)]).g, vec![iv(0.0, 0.0)]);
}

#[test]
fn elementary_functions_enclose_value_and_derivative() {
    let e1 = 1f64.exp();
    let d = dual("exp(x)", &[(0.0, 1.0)]);
    assert_eq!(d.v, iv(1.0f64.next_down(), e1.next_up()));
    assert!(encloses(d.g[0], 1.0) && encloses(d.g[0], e1));
    let d = dual("log(x)", &[(1.0, 2.0)]);
    assert_eq!(d.v, iv(0.0f64.next_down(), 2f64.ln().next_up()));
    assert!(encloses(d.g[0], 0.5) && encloses(d.g[0], 1.0) && d.g[0].hi < 1.0 + 1e-15);
    let d = dual("sqrt(x)", &[(4.0, 9.0)]);
    assert_eq!(d.v, out2(2.0, 3.0));
    assert!(encloses(d.g[0], 1.0 / 6.0) && encloses(d.g[0], 0.25) && d.g[0].hi < 0.25 + 1e-15);
}

#[test]
fn abs_takes_the_sign_of_the_box() {
    for (xb, v, g) in [
        ((-3.0, -1.0), iv(1.0, 3.0), out(-1.0)),
        ((1.0, 3.0), iv(1.0, 3.0), out(1.0)),
        ((-1.0, 2.0), iv(0.0, 2.0), out2(-1.0, 1.0)),
        ((0.0, 2.0), iv(0.0, 2.0), out(1.0)),
        ((-2.0, 0.0), iv(0.0, 2.0), out(-1.0)),
    ] {
        let d = dual("abs(x)", &[xb]);
        assert_eq!((d.v, d.g[0]), (v, g), "x in {xb:?}");
    }
}

#[test]
fn min_max_and_clamp_pick_a_side_or_take_the_hull() {
    let z = iv(0.0, 0.0);
    let one = iv(1.0, 1.0);
    let hull = iv(0.0, 1.0);
    for (src, b, v, g) in [
        // apart: the smaller (larger) side, its gradient unchanged
        (
            "min(x, y)",
            [(0.0, 1.0), (2.0, 3.0)],
            iv(0.0, 1.0),
            [one, z],
        ),
        (
            "min(x, y)",
            [(2.0, 3.0), (0.0, 1.0)],
            iv(0.0, 1.0),
            [z, one],
        ),
        (
            "max(x, y)",
            [(0.0, 1.0), (2.0, 3.0)],
            iv(2.0, 3.0),
            [z, one],
        ),
        (
            "max(x, y)",
            [(2.0, 3.0), (0.0, 1.0)],
            iv(2.0, 3.0),
            [one, z],
        ),
        // overlapping, or touching: the ends' min (max), the gradients' hull
        (
            "min(x, y)",
            [(0.0, 2.0), (1.0, 3.0)],
            iv(0.0, 2.0),
            [hull, hull],
        ),
        (
            "min(x, y)",
            [(0.0, 1.0), (1.0, 2.0)],
            iv(0.0, 1.0),
            [hull, hull],
        ),
        (
            "max(x, y)",
            [(0.0, 2.0), (1.0, 3.0)],
            iv(1.0, 3.0),
            [hull, hull],
        ),
        (
            "max(x, y)",
            [(1.0, 2.0), (0.0, 1.0)],
            iv(1.0, 2.0),
            [hull, hull],
        ),
        // touching the other way round: the second operand's box below the first's (min), above
        // it (max)
        (
            "min(x, y)",
            [(1.0, 2.0), (0.0, 1.0)],
            iv(0.0, 1.0),
            [hull, hull],
        ),
        (
            "max(x, y)",
            [(0.0, 1.0), (1.0, 2.0)],
            iv(1.0, 2.0),
            [hull, hull],
        ),
        // clamp(x, lo, hi) = min(max(x, lo), hi)
        (
            "clamp(x, 0, 1)",
            [(2.0, 3.0), (0.0, 0.0)],
            iv(1.0, 1.0),
            [z, z],
        ),
        (
            "clamp(x, 0, 1)",
            [(-3.0, -2.0), (0.0, 0.0)],
            iv(0.0, 0.0),
            [z, z],
        ),
        (
            "clamp(x, 0, 1)",
            [(0.25, 0.5), (0.0, 0.0)],
            iv(0.25, 0.5),
            [one, z],
        ),
        (
            "clamp(x, y, 1)",
            [(0.5, 0.75), (0.0, 2.0)],
            iv(0.5, 1.0),
            [hull, hull],
        ),
    ] {
        let d = dual(src, &b);
        assert_eq!(d.v, v, "{src} on {b:?}");
        assert_eq!(d.g, g.to_vec(), "{src} on {b:?}");
    }
}

#[test]
fn integer_powers() {
    let d = dual("x^0", &[(-1.0, 2.0)]);
    assert_eq!((d.v, d.g[0]), (iv(1.0, 1.0), iv(0.0, 0.0)));
    // by repeated products: x^2 on [1, 2] is [1⁻, 4⁺], 2x is enclosed, a few floats wide
    let d = dual("x^2", &[(1.0, 2.0)]);
    assert_eq!(d.v, out2(1.0, 4.0));
    assert!(encloses(d.g[0], 2.0) && encloses(d.g[0], 4.0));
    assert!(
        d.g[0].lo > 2.0 - 1e-14 && d.g[0].hi < 4.0 + 1e-14,
        "{:?}",
        d.g[0]
    );
    let d = dual("x^3", &[(1.0, 2.0)]);
    assert!(
        encloses(d.v, 1.0) && encloses(d.v, 8.0) && d.v.lo > 1.0 - 1e-14 && d.v.hi < 8.0 + 1e-14
    );
    assert!(encloses(d.g[0], 3.0) && encloses(d.g[0], 12.0));
    assert!(
        d.g[0].lo > 3.0 - 1e-13 && d.g[0].hi < 12.0 + 1e-13,
        "{:?}",
        d.g[0]
    );
    // negative powers through 1/x: d(1/x) = −x'/x²
    let d = dual("x^-1", &[(2.0, 4.0)]);
    assert_eq!(d.v, out2(0.25, 0.5));
    assert!(encloses(d.g[0], -0.25) && encloses(d.g[0], -1.0 / 16.0));
    assert!(
        d.g[0].lo > -0.25 - 1e-15 && d.g[0].hi < -1.0 / 16.0 + 1e-15,
        "{:?}",
        d.g[0]
    );
    let d = dual("x^-2", &[(1.0, 2.0)]);
    assert!(encloses(d.v, 0.25) && encloses(d.v, 1.0) && d.v.hi < 1.0 + 1e-15);
    assert!(encloses(d.g[0], -2.0) && encloses(d.g[0], -0.25) && d.g[0].lo > -2.0 - 1e-14);
}

#[test]
fn comparisons_decided_or_undecided_on_the_box() {
    let (t, f, u) = (iv(1.0, 1.0), iv(0.0, 0.0), iv(0.0, 1.0));
    for (b, lt, le, eq, ge, gt) in [
        // x entirely below y
        ([(0.0, 1.0), (2.0, 3.0)], t, t, f, f, f),
        // x entirely above y
        ([(3.0, 4.0), (1.0, 2.0)], f, f, f, t, t),
        // touching from below: x ≤ y holds everywhere, x < y and x ≥ y only somewhere
        ([(0.0, 2.0), (2.0, 3.0)], u, t, u, u, f),
        // touching from above
        ([(3.0, 4.0), (2.0, 3.0)], f, u, u, t, u),
        // overlapping
        ([(0.0, 2.0), (1.0, 3.0)], u, u, u, u, u),
        // the same single number, and two different ones
        ([(1.0, 1.0), (1.0, 1.0)], f, t, t, t, f),
        ([(1.0, 1.0), (2.0, 2.0)], t, t, f, f, f),
    ] {
        for (op, want) in [("<", lt), ("<=", le), ("==", eq), (">=", ge), (">", gt)] {
            let d = dual(&format!("x {op} y"), &b);
            assert_eq!(d.v, want, "x {op} y on {b:?}");
            assert_eq!(d.g, vec![f, f], "x {op} y on {b:?}");
        }
    }
}

/// Smooth formulas and their gradients in (x, y, z), for the enclosure test.
type Grad = fn(f64, f64, f64) -> [f64; 3];
const SMOOTH: &[(&str, Grad)] = &[
    ("x * y - z", |x, y, _| [y, x, -1.0]),
    ("x / (1 + y * y) + exp(z)", |x, y, z| {
        let q = 1.0 + y * y;
        [1.0 / q, -2.0 * x * y / (q * q), z.exp()]
    }),
    ("sqrt(1 + x * x) - log(2 + y) * z", |x, y, z| {
        [x / (1.0 + x * x).sqrt(), -z / (2.0 + y), -(2.0 + y).ln()]
    }),
    ("(x + 2)^3 * z^-2 - y^2", |x, y, z| {
        [
            3.0 * (x + 2.0).powi(2) * z.powi(-2),
            -2.0 * y,
            -2.0 * (x + 2.0).powi(3) * z.powi(-3),
        ]
    }),
    ("-(x - y)^2 + 0.5 * z", |x, y, _| {
        [-2.0 * (x - y), 2.0 * (x - y), 0.5]
    }),
];

#[test]
fn random_boxes_enclose_values_and_gradients() {
    let mut rng = Pcg64::seed_from_u64(20261224);
    for &(src, grad) in SMOOTH {
        let e = p(src);
        for _ in 0..200 {
            // a box in x, y ∈ [−1, 1] and z ∈ [0.5, 2] (away from z = 0 and y = −2)
            let mut b = [(0.0, 0.0); 3];
            for (k, bk) in b.iter_mut().enumerate() {
                let (a, c) = if k == 2 { (0.5, 2.0) } else { (-1.0, 1.0) };
                let (u, v): (f64, f64) = (rng.random_range(a..c), rng.random_range(a..c));
                *bk = (u.min(v), u.max(v));
            }
            let d = dual(src, &b);
            for _ in 0..5 {
                let pt: Vec<f64> = b
                    .iter()
                    .map(|&(lo, hi)| lo + (hi - lo) * rng.random::<f64>())
                    .collect();
                let v = e.eval(&pt);
                assert!(encloses(d.v, v), "{src} at {pt:?}: {v} not in {:?}", d.v);
                let g = grad(pt[0], pt[1], pt[2]);
                for (k, (&gk, dk)) in g.iter().zip(&d.g).enumerate() {
                    // the closed form is computed in floats, a few roundings of 2⁻⁵³ each: 10⁻¹²
                    // is thousands of them, and still far below the O(1) error of a wrong rule
                    let tol = 1e-12 * (1.0 + gk.abs());
                    assert!(
                        dk.lo - tol <= gk && gk <= dk.hi + tol,
                        "{src} at {pt:?}: d/d{k} = {gk} not in {dk:?}"
                    );
                }
            }
        }
    }
}
