//! The grid Š_n: rank/unrank, the projection against brute force, the covering radius against a
//! brute-force maximisation, and barycentric interpolation (proofs/projection.md).

use super::common;
use common::cases;

use mfrl::simplex::uniform_simplex;
use mfrl::simplex::{covering_radius, dist, SimplexGrid};
use proptest::prelude::*;
use rand::SeedableRng;
use rand_pcg::Pcg64;

fn all_points(g: &SimplexGrid) -> Vec<Vec<f64>> {
    (0..g.size()).map(|r| g.point(r)).collect()
}

fn brute_nearest(points: &[Vec<f64>], mu: &[f64]) -> f64 {
    points
        .iter()
        .map(|p| dist(p, mu))
        .fold(f64::INFINITY, f64::min)
}

fn arb_simplex(d: usize) -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(0.0f64..1.0, d).prop_map(|x| {
        let s: f64 = x.iter().sum::<f64>() + 1e-300;
        x.iter().map(|v| v / s).collect()
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(cases(256)))]

    /// Proj_Š(μ) is a Euclidean nearest grid point (brute force over all of Š_n).
    #[test]
    fn projection_is_nearest((n, d, mu) in (1usize..9, 2usize..6).prop_flat_map(|(n, d)| (Just(n), Just(d), arb_simplex(d)))) {
        let g = SimplexGrid::new(n, d).unwrap();
        let p = g.project_checked(&mu).unwrap();
        let best = brute_nearest(&all_points(&g), &mu);
        prop_assert!(dist(&p, &mu) <= best + 1e-12, "proj {} vs brute {}", dist(&p, &mu), best);
        prop_assert!(dist(&p, &mu) <= g.eps_s() + 1e-12);
        // the rank of the projection is the rank of the point it returns
        prop_assert_eq!(g.point(g.project_rank(&mu)), p);
    }

    /// The projection with ties broken the other way (`project_rank_ties_high`) is also a
    /// Euclidean nearest grid point (brute force over all of Š_n), and away from exact ties it is
    /// the same point as `project_rank`.
    #[test]
    fn projection_ties_high_is_nearest((n, d, mu) in (1usize..9, 2usize..6).prop_flat_map(|(n, d)| (Just(n), Just(d), arb_simplex(d)))) {
        let g = SimplexGrid::new(n, d).unwrap();
        let p = g.point(g.project_rank_ties_high(&mu));
        prop_assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        let best = brute_nearest(&all_points(&g), &mu);
        prop_assert!(dist(&p, &mu) <= best + 1e-12, "ties-high proj {} vs brute {}", dist(&p, &mu), best);
        // random μ has no exact tie of remainders (almost surely)
        prop_assert_eq!(g.project_rank_ties_high(&mu), g.project_rank(&mu));
    }

    /// Barycentric weights: ≥ 0, sum 1, at most d vertices, reproduce μ and affine functions.
    #[test]
    fn interpolation_is_barycentric((n, d, mu, a, b) in (1usize..12, 2usize..6).prop_flat_map(|(n, d)| (Just(n), Just(d), arb_simplex(d), prop::collection::vec(-3.0f64..3.0, d), -2.0f64..2.0))) {
        let g = SimplexGrid::new(n, d).unwrap();
        let mut w = Vec::new();
        g.interpolate_into(&mu, &mut w);
        prop_assert!(!w.is_empty() && w.len() <= d);
        let s: f64 = w.iter().map(|x| x.1).sum();
        prop_assert!((s - 1.0).abs() < 1e-12);
        let mut back = vec![0.0; d];
        for &(r, wt) in &w {
            prop_assert!(wt > 0.0);
            for (bk, p) in back.iter_mut().zip(g.point(r)) { *bk += wt * p; }
        }
        prop_assert!(dist(&back, &mu) < 1e-12, "Σ w μ̌ = {:?} vs μ = {:?}", back, mu);
        let f = |m: &[f64]| m.iter().zip(&a).map(|(x, y)| x * y).sum::<f64>() + b;
        let values: Vec<f64> = (0..g.size()).map(|r| f(&g.point(r))).collect();
        prop_assert!((g.interpolate(&values, &mu) - f(&mu)).abs() < 1e-11);
    }
}

/// Interpolation where fractional parts of n·(cumulative μ) tie exactly (the property test above
/// almost surely draws none). The vertex between two tied parts has weight 0 and is left out, so
/// the order of the tie does not matter; this pins the answer, by hand. At n = 2 on 3 states,
/// μ = (¼, 0, ¾) has cumulative parts (0.5, 0.5), floors (0, 0): the vertices are (0, 0, 2)/2
/// with weight 1 − 0.5 and (1, 0, 1)/2 with weight 0.5 − 0; the one between has weight 0. At
/// n = 4 on 4 states, μ = (⅛, ⅛, ⅛, ⅝) has parts (0.5, 0, 0.5) and floors (0, 1, 1): the vertices
/// (0, 1, 0, 3)/4 and (1, 0, 1, 2)/4 with weight ½ each (the tie of the first and third parts,
/// where the third is inserted last, is left out; the second part, 0, gives the last vertex weight
/// 0.5 − 0 and the first 1 − 0.5).
#[test]
fn interpolation_at_exact_ties_of_the_fractional_parts() {
    // (n, μ, the (vertex, weight) pairs in the order interpolate_into gives them)
    type Case<'a> = (usize, &'a [f64], Vec<(Vec<f64>, f64)>);
    let cases: [Case; 2] = [
        (
            2,
            &[0.25, 0.0, 0.75],
            vec![(vec![0.0, 0.0, 1.0], 0.5), (vec![0.5, 0.0, 0.5], 0.5)],
        ),
        (
            4,
            &[0.125, 0.125, 0.125, 0.625],
            vec![
                (vec![0.0, 0.25, 0.0, 0.75], 0.5),
                (vec![0.25, 0.0, 0.25, 0.5], 0.5),
            ],
        ),
    ];
    for (n, mu, want) in cases {
        let g = SimplexGrid::new(n, mu.len()).unwrap();
        let mut w = Vec::new();
        g.interpolate_into(mu, &mut w);
        let got: Vec<(Vec<f64>, f64)> = w.iter().map(|&(r, x)| (g.point(r), x)).collect();
        assert_eq!(got, want, "n = {n}, μ = {mu:?}");
    }
}

#[test]
fn rank_unrank_is_a_bijection() {
    for d in 2..=6 {
        for n in 1..=8 {
            let g = SimplexGrid::new(n, d).unwrap();
            let mut k = vec![0u32; d];
            let mut seen = std::collections::HashSet::new();
            for r in 0..g.size() {
                g.unrank_into(r, &mut k);
                assert_eq!(k.iter().sum::<u32>() as usize, n);
                assert_eq!(g.rank(&k), r);
                assert!(seen.insert(k.clone()));
            }
        }
    }
}

/// ε_S against a brute-force maximisation: the largest distance to the grid (by brute force over
/// all grid points, not by the projection) over every point of a finer grid Š_m with m = n·d, which
/// contains the deep holes (k + (r/d)·1)/n, and over 2000 uniform random points.
#[test]
fn covering_radius_matches_brute_force() {
    let mut rng = Pcg64::seed_from_u64(7);
    for d in 2..=5 {
        for n in 1..=5 {
            let g = SimplexGrid::new(n, d).unwrap();
            let pts = all_points(&g);
            let fine = SimplexGrid::new(n * d, d).unwrap();
            let mut worst: f64 = 0.0;
            for r in 0..fine.size() {
                worst = worst.max(brute_nearest(&pts, &fine.point(r)));
            }
            for _ in 0..2000 {
                let mu = uniform_simplex(d, &mut rng);
                let b = brute_nearest(&pts, &mu);
                assert!(
                    b <= g.eps_s() + 1e-12,
                    "n={n} d={d}: random point at {b} > ε_S"
                );
            }
            assert!(
                (worst - g.eps_s()).abs() < 1e-12,
                "n={n} d={d}: brute force {worst} vs formula {}",
                g.eps_s()
            );
        }
    }
}

#[test]
fn covering_radius_closed_forms() {
    // d = 4, n ≥ 2: 1/n (A_3 covering radius √(2·2/4) = 1, scaled by 1/n).
    for n in 2..40 {
        assert!((covering_radius(n, 4) - 1.0 / n as f64).abs() < 1e-15);
    }
    // d = 4, n = 1: the centroid is at √(3/4) from every vertex.
    assert!((covering_radius(1, 4) - 0.75f64.sqrt()).abs() < 1e-15);
    // the deep hole is at distance ε_S from its projection
    let g = SimplexGrid::new(5, 4).unwrap();
    let hole = g.deep_hole(&[1, 1, 0, 1]).unwrap();
    let p = g.project_checked(&hole).unwrap();
    assert!((dist(&hole, &p) - g.eps_s()).abs() < 1e-14);
}

#[test]
fn tie_rule_lower_index_first() {
    // n = 1, μ uniform on 2 states: remainders tie at ½; the lower index takes the unit.
    let g = SimplexGrid::new(1, 2).unwrap();
    assert_eq!(g.project_checked(&[0.5, 0.5]).unwrap(), vec![1.0, 0.0]);
}

/// `project_rank_ties_high` gives an exact tie's units to the higher indices (the
/// lexicographically smaller of the equidistant points), by hand: on 2 states at n = 1 the unit
/// of (½, ½) goes to the second; on 3 states the remainders of (⅓, ⅓, ⅓) tie, at n = 1 the one
/// unit goes to the third state and at n = 2 (remainders ⅔) the two go to the second and third;
/// at n = 4, μ = (0.3, 0.45, 0.25) has floors (1, 1, 1) and remainders (0.2, 0.8, 0.0), so the
/// unit goes to the second state however ties are broken.
#[test]
fn tie_rule_ties_high_higher_index_first() {
    let cases: [(usize, &[f64], &[f64]); 4] = [
        (1, &[0.5, 0.5], &[0.0, 1.0]),
        (1, &[1.0 / 3.0; 3], &[0.0, 0.0, 1.0]),
        (2, &[1.0 / 3.0; 3], &[0.0, 0.5, 0.5]),
        (4, &[0.3, 0.45, 0.25], &[0.25, 0.5, 0.25]),
    ];
    for (n, mu, want) in cases {
        let g = SimplexGrid::new(n, mu.len()).unwrap();
        assert_eq!(
            g.point(g.project_rank_ties_high(mu)),
            want,
            "n = {n}, μ = {mu:?}"
        );
    }
}

/// A grid whose size overflows 64 bits is refused by name, not wrapped into a small size (the
/// size C(n+d−1, d−1) of n = 10⁹ on 16 states is about 10¹²⁰).
#[test]
fn huge_grids_are_refused() {
    let e = SimplexGrid::new(1_000_000_000, 16).unwrap_err().to_string();
    assert!(e.contains("grid.n"), "{e}");
    // just over the cap (C(n+3, 3) > 5·10⁷ at n = 668) and just under it
    assert!(SimplexGrid::new(667, 4).is_ok());
    assert!(SimplexGrid::new(668, 4).is_err());
}

/// A deep hole needs a base of the right length and the right sum; either wrong is None.
#[test]
fn deep_hole_rejects_bad_bases() {
    let g = SimplexGrid::new(5, 4).unwrap(); // r = 2: the base sums to 3
    assert!(g.deep_hole(&[1, 1, 1, 0]).is_some());
    assert!(g.deep_hole(&[1, 1, 1]).is_none(), "wrong length, right sum");
    assert!(
        g.deep_hole(&[1, 1, 1, 1]).is_none(),
        "right length, wrong sum"
    );
    assert!(
        g.deep_hole(&[1, 1, 0, 1, 0]).is_none(),
        "wrong length, right sum"
    );
}

/// `points_flat` is every grid point in rank order, row after row: the points of `point(r)`
/// concatenated, size × d entries.
#[test]
fn points_flat_is_the_points_in_rank_order() {
    for (n, d) in [(1, 2), (3, 2), (4, 3), (2, 5), (5, 4)] {
        let g = SimplexGrid::new(n, d).unwrap();
        let flat = g.points_flat();
        assert_eq!(flat.len(), g.size() * d, "n = {n}, d = {d}");
        for r in 0..g.size() {
            assert_eq!(
                &flat[r * d..(r + 1) * d],
                g.point(r).as_slice(),
                "n = {n}, d = {d}, rank {r}"
            );
        }
    }
}

/// `project_into` off the simplex, where the floors of n·μ sum past n (which a μ on the simplex
/// cannot do): it takes one unit from each of the smallest remainders among the coordinates that
/// have one (lower index first among equal remainders) until the composition sums to n. At
/// n = 4, μ = (0.85, 0.85, 0.01): the floors (3, 3, 0) exceed 4 by 2, the remainders are
/// (0.4, 0.4, 0.04), and the third coordinate has no unit to give, so the answer is (2, 2, 0).
/// The crate's callers give points on the simplex; this pins the branch that guards the rest, in
/// `project_into` and in `project_rank_ties_high`.
#[test]
fn projection_of_a_point_past_the_simplex_gives_a_composition_of_n() {
    let g = SimplexGrid::new(4, 3).unwrap();
    let mut k = [9u32; 3];
    g.project_into(&[0.85, 0.85, 0.01], &mut k);
    assert_eq!(k, [2, 2, 0]);
    // and every coordinate has a unit to give: the smallest remainders lose theirs first
    g.project_into(&[0.6, 0.9, 0.55], &mut k);
    // 4μ = (2.4, 3.6, 2.2): floors (2, 3, 2) exceed 4 by 3; remainders 0.4, 0.6, 0.2 lose in the
    // order third, first, second
    assert_eq!(k, [1, 2, 1]);
    // equal remainders: the lower indices lose first (4μ = (2.2, 2.2, 2.2), 2 too many)
    g.project_into(&[0.55, 0.55, 0.55], &mut k);
    assert_eq!(k, [1, 1, 2]);
    // project_rank_ties_high: the same, but among equal remainders the higher index loses first
    let pt = |mu: &[f64]| g.point(g.project_rank_ties_high(mu));
    assert_eq!(pt(&[0.85, 0.85, 0.01]), [0.5, 0.5, 0.0]);
    assert_eq!(pt(&[0.6, 0.9, 0.55]), [0.25, 0.5, 0.25]);
    assert_eq!(pt(&[0.55, 0.55, 0.55]), [0.5, 0.25, 0.25]);
}

/// `uniform_simplex` draws Dirichlet(1, …, 1): each coordinate's law is Beta(1, d − 1), whose
/// CDF is 1 − (1 − t)^(d−1). The Kolmogorov–Smirnov statistic √n·D of 20 000 draws exceeds 1.95
/// with probability 0.1 % under that law (Kolmogorov's limit law); normalised draws of another
/// law fail it by far (e.g. −ln(1 + u) in place of the exponential −ln(1 − u): √n·D ≈ 16–24).
#[test]
fn uniform_simplex_has_dirichlet_one_marginals() {
    let n = 20_000;
    for d in [2usize, 3, 5] {
        let mut rng = Pcg64::seed_from_u64(20261224 + d as u64);
        let draws: Vec<Vec<f64>> = (0..n).map(|_| uniform_simplex(d, &mut rng)).collect();
        // the sum's rounding: s = Σx to (d − 1)u relative, each quotient to u, their sum to
        // (d − 1)u, with u = 2⁻⁵³: below 2d·u = d·ε
        let tol = d as f64 * f64::EPSILON;
        for p in &draws {
            assert_eq!(p.len(), d);
            assert!(p.iter().all(|&x| (0.0..=1.0).contains(&x)), "{p:?}");
            assert!((p.iter().sum::<f64>() - 1.0).abs() <= tol, "{p:?}");
        }
        for j in 0..d {
            let mut xs: Vec<f64> = draws.iter().map(|p| p[j]).collect();
            xs.sort_by(f64::total_cmp);
            let cdf = |t: f64| 1.0 - (1.0 - t).powi(d as i32 - 1);
            let ks = xs
                .iter()
                .enumerate()
                .map(|(i, &x)| {
                    let f = cdf(x);
                    ((i + 1) as f64 / n as f64 - f)
                        .abs()
                        .max((f - i as f64 / n as f64).abs())
                })
                .fold(0.0, f64::max);
            let stat = ks * (n as f64).sqrt();
            assert!(stat < 1.95, "d = {d}, coordinate {j}: √n·D = {stat}");
        }
    }
}

/// `TieRule` reads its two names (and nothing else: the error names the setting and the
/// choices), writes them back, and projects as the rule it names: on the exact tie (½, ½) at
/// n = 1 the two rules give the two different points, (1, 0) and (0, 1).
#[test]
fn tie_rules_parse_name_and_project() {
    use mfrl::simplex::TieRule;
    assert_eq!(TieRule::parse("nearest").unwrap(), TieRule::Nearest);
    assert_eq!(TieRule::parse("ties-high").unwrap(), TieRule::TiesHigh);
    assert_eq!(TieRule::default(), TieRule::Nearest);
    for rule in [TieRule::Nearest, TieRule::TiesHigh] {
        assert_eq!(TieRule::parse(rule.name()).unwrap(), rule);
    }
    for bad in ["", "Nearest", "ties_high", "high"] {
        let e = TieRule::parse(bad).unwrap_err().to_string();
        assert_eq!(
            e,
            format!("unknown projection `{bad}`: expected one of nearest, ties-high")
        );
    }
    let g = SimplexGrid::new(1, 2).unwrap();
    let mu = [0.5, 0.5];
    assert_eq!(g.point(TieRule::Nearest.project(&g, &mu)), vec![1.0, 0.0]);
    assert_eq!(g.point(TieRule::TiesHigh.project(&g, &mu)), vec![0.0, 1.0]);
}

/// A draw u = 0 exactly (rand's f64 is uniform on [0, 1), so 0 is a possible draw) is the
/// exponential −ln(1 − 0) = −0, a coordinate 0 of the point, not a NaN: a Pcg64 state whose
/// first two draws are exactly 0 (chosen so that its first step leaves the 128-bit state at 0,
/// whose output is 0, and the next at 1, whose output's top 53 bits are 0) gives the point
/// (0, 0, 1) on 3 states.
#[test]
fn uniform_simplex_takes_a_zero_draw_to_a_zero_coordinate() {
    use rand::Rng;
    let rng = Pcg64::new(0xec80_8b1d_306a_6c44_5ae9_c142_5717_8dc9, 0);
    let mut probe = rng.clone();
    let u: [f64; 3] = [probe.random(), probe.random(), probe.random()];
    assert_eq!(&u[..2], &[0.0, 0.0], "the state's first draws: {u:?}");
    let p = uniform_simplex(3, &mut rng.clone());
    assert!(p.iter().all(|x| x.is_finite()), "{p:?}");
    assert_eq!(p, vec![0.0, 0.0, 1.0]);
}
