//! An independent construction of the projected problem (paper eq. (10)) for small grids: the
//! nearest grid point by brute-force enumeration of every composition (the tie rule written as
//! "the lexicographically largest among the exactly nearest"), the cyber model's step written out
//! from the paper's generator (§4, Example 1: μ' = μ + Δt·μR(μ, ã)) and its reward, compared with
//! `ProjectedMdp` entry by entry, ties included, with and without common noise. VI, PI and the LP
//! all read `ProjectedMdp`, so this is what makes their agreement mean something. A projection with
//! the wrong tie rule or off by one grid step is caught.
//!
//! Where two grid points are equidistant in exact arithmetic but not in floating point (common for
//! the cyber model's symmetric rates), the entry must be one of the brute-force nearest points
//! within 1e-12; the tie rule itself is checked on a model whose arithmetic is exact.

use std::collections::HashMap;

use mfrl::exact::ProjectedMdp;
use mfrl::model::cyber::{CommonNoise, CyberParams};
use mfrl::model::{decode_feedback, MeanFieldModel};
use mfrl::simplex::SimplexGrid;

/// Every composition of n into d parts.
fn compositions(n: u32, d: usize) -> Vec<Vec<u32>> {
    if d == 1 {
        return vec![vec![n]];
    }
    let mut out = Vec::new();
    for k in 0..=n {
        for mut rest in compositions(n - k, d - 1) {
            rest.insert(0, k);
            out.push(rest);
        }
    }
    out
}

/// Σ_i (k_i − nμ_i)², the terms summed in increasing order (so that two compositions whose terms
/// are the same numbers in other places get the same sum, and exact ties stay exact).
fn scaled_sq_dist(k: &[u32], mu: &[f64], n: f64) -> f64 {
    let mut t: Vec<f64> = k
        .iter()
        .zip(mu)
        .map(|(&k, &m)| {
            let x = (m * n).max(0.0);
            (k as f64 - x) * (k as f64 - x)
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t.iter().sum()
}

/// The nearest compositions by brute force: those within `tol` (relative) of the least scaled
/// squared distance; among them the lexicographically largest (`lex_largest`) or smallest; also
/// whether there was more than one.
fn brute_all(all: &[Vec<u32>], mu: &[f64], n: usize, tol: f64) -> Vec<Vec<u32>> {
    let nf = n as f64;
    let best = all
        .iter()
        .map(|k| scaled_sq_dist(k, mu, nf))
        .fold(f64::INFINITY, f64::min);
    let mut nearest: Vec<Vec<u32>> = all
        .iter()
        .filter(|k| scaled_sq_dist(k, mu, nf) <= best * (1.0 + tol))
        .cloned()
        .collect();
    nearest.sort();
    nearest
}

/// The nearest composition by brute force with exact comparisons; among exact ties the
/// lexicographically largest (`lex_largest`) or smallest; also whether there was a tie.
fn brute(all: &[Vec<u32>], mu: &[f64], n: usize, lex_largest: bool) -> (Vec<u32>, bool) {
    let nf = n as f64;
    let best = all
        .iter()
        .map(|k| scaled_sq_dist(k, mu, nf))
        .fold(f64::INFINITY, f64::min);
    let mut nearest: Vec<&Vec<u32>> = all
        .iter()
        .filter(|k| scaled_sq_dist(k, mu, nf) == best)
        .collect();
    nearest.sort();
    let tie = nearest.len() > 1;
    let k = if lex_largest {
        nearest[nearest.len() - 1]
    } else {
        nearest[0]
    };
    (k.clone(), tie)
}

struct Independent {
    next: Vec<u32>,
    reward: Vec<f64>,
    ties: usize,
}

/// `step(μ, j, e)`: the next distribution from μ under feedback j and noise outcome e.
type StepFn<'a> = dyn Fn(&[f64], usize, usize) -> Vec<f64> + 'a;

/// The tables built the second way, with `step(μ, j, e)` and `reward(μ, j)` given from the
/// definition and the brute-force projection.
fn independent(
    grid: &SimplexGrid,
    nj: usize,
    k: usize,
    step: &StepFn<'_>,
    reward: &dyn Fn(&[f64], usize) -> f64,
    lex_largest: bool,
) -> Independent {
    let (n, d) = (grid.n(), grid.dim());
    let all = compositions(n as u32, d);
    // the ranks of the grid points, by the crate's unrank (a bijection: tests/suite/simplex.rs)
    let mut rank: HashMap<Vec<u32>, usize> = HashMap::new();
    let mut kk = vec![0u32; d];
    for r in 0..grid.size() {
        grid.unrank_into(r, &mut kk);
        rank.insert(kk.clone(), r);
    }
    let (mut next, mut rew, mut ties) = (Vec::new(), Vec::new(), 0);
    for i in 0..grid.size() {
        grid.unrank_into(i, &mut kk);
        let mu: Vec<f64> = kk.iter().map(|&v| v as f64 / n as f64).collect();
        for j in 0..nj {
            rew.push(reward(&mu, j));
            for e in 0..k {
                let (c, tie) = brute(&all, &step(&mu, j, e), n, lex_largest);
                ties += tie as usize;
                next.push(rank[&c] as u32);
            }
        }
    }
    Independent {
        next,
        reward: rew,
        ties,
    }
}

fn mismatches(mdp: &ProjectedMdp, ind: &Independent, reward_tol: f64) -> usize {
    let bad_next = mdp
        .next
        .iter()
        .zip(&ind.next)
        .filter(|(a, b)| a != b)
        .count();
    let bad_rew = mdp
        .reward
        .iter()
        .zip(&ind.reward)
        .filter(|(a, b)| (*a - *b).abs() > reward_tol)
        .count();
    assert_eq!(mdp.next.len(), ind.next.len());
    bad_next + bad_rew
}

/// The cyber generator of the paper (§4, Example 1), row = from, in the order DI, DS, UI, US.
fn cyber_step<'a>(
    p: &'a CyberParams,
    v_h: &[f64],
) -> impl Fn(&[f64], usize, usize) -> Vec<f64> + 'a {
    let v_h = v_h.to_vec();
    move |mu: &[f64], j: usize, e: usize| {
        let mut a = [0usize; 4];
        decode_feedback(j, 2, &mut a);
        let l = p.lambda;
        let v = v_h[e];
        let mut r = [[0.0f64; 4]; 4];
        r[0][1] = p.q_rec_d;
        r[0][2] = l * a[0] as f64;
        r[1][0] = v * p.q_inf_d + p.beta_dd * mu[0] + p.beta_ud * mu[2];
        r[1][3] = l * a[1] as f64;
        r[2][3] = p.q_rec_u;
        r[2][0] = l * a[2] as f64;
        r[3][2] = v * p.q_inf_u + p.beta_uu * mu[2] + p.beta_du * mu[0];
        r[3][1] = l * a[3] as f64;
        (0..4)
            .map(|y| {
                let inflow: f64 = (0..4).filter(|&x| x != y).map(|x| mu[x] * r[x][y]).sum();
                let outflow: f64 = (0..4).filter(|&z| z != y).map(|z| r[y][z]).sum::<f64>() * mu[y];
                mu[y] + p.dt * (inflow - outflow)
            })
            .collect()
    }
}

fn cyber_reward(p: &CyberParams) -> impl Fn(&[f64], usize) -> f64 + '_ {
    move |mu: &[f64], _| -p.dt * (p.k_d * (mu[0] + mu[1]) + p.k_i * (mu[0] + mu[2]))
}

/// The cyber model, with and without common noise, n = 1..6: the step written from the generator
/// equals the model's to rounding (1e-15), the rewards agree to rounding, and every entry of
/// `next` is a nearest grid point by brute force. The cyber parameters make many distributions
/// equidistant from two grid points in exact arithmetic (equal rates, e.g. DI and UI both 0.456 at
/// (0.4, 0, 0.6, 0)); rounding then decides which is nearer, so those entries are checked to be
/// among the brute-force nearest within 1e-12 (the exact tie rule is checked where arithmetic is
/// exact, in `ties_follow_the_documented_rule`). Counted: such near ties occur.
#[test]
fn cyber_tables_match_the_independent_construction() {
    let mut near_ties = 0;
    for noise in [false, true] {
        let p = CyberParams {
            common_noise: noise.then(|| CommonNoise {
                v_h: vec![0.3, 0.9],
                prob: vec![0.5, 0.5],
            }),
            ..CyberParams::default()
        };
        let v_h = if noise { vec![0.3, 0.9] } else { vec![p.v_h] };
        let m = p.build().unwrap();
        let step = cyber_step(&p, &v_h);
        let reward = cyber_reward(&p);
        for n in 1..=6 {
            let g = SimplexGrid::new(n, 4).unwrap();
            let mdp = ProjectedMdp::build(&m, g.clone()).unwrap();
            let all = compositions(n as u32, 4);
            let k = v_h.len();
            let mut kk = vec![0u32; 4];
            let mut out = [0.0; 4];
            for i in 0..g.size() {
                let mu = g.point(i);
                for j in 0..16 {
                    let r = mdp.reward[i * 16 + j];
                    assert!((r - reward(&mu, j)).abs() < 1e-15, "reward at {i}, {j}");
                    for e in 0..k {
                        let want = step(&mu, j, e);
                        m.step(&mu, j, e, &mut out);
                        for y in 0..4 {
                            assert!((out[y] - want[y]).abs() < 1e-15, "step at {mu:?}, {j}, {e}");
                        }
                        let nearest = brute_all(&all, &want, n, 1e-12);
                        near_ties += (nearest.len() > 1) as usize;
                        g.unrank_into(mdp.next[(i * 16 + j) * k + e] as usize, &mut kk);
                        assert!(
                            nearest.contains(&kk),
                            "noise={noise} n={n}: Proj Φ({mu:?}) = {kk:?}, nearest {nearest:?}"
                        );
                    }
                }
            }
        }
    }
    assert!(near_ties > 20, "{near_ties}");
}

/// A model whose steps land on exact ties: Φ(μ) = (μ + c_j)/2 with dyadic c_j, on d = 3 and 4
/// states. The crate's tie rule (the lower index first) is the lexicographically largest nearest
/// point: identical tables, with ties counted to show they were exercised.
struct Halfway {
    d: usize,
    c: Vec<Vec<f64>>,
}

impl MeanFieldModel for Halfway {
    fn n_states(&self) -> usize {
        self.d
    }
    fn n_actions(&self) -> usize {
        2
    }
    fn n_feedbacks(&self) -> usize {
        self.c.len()
    }
    fn noise_probs(&self) -> &[f64] {
        &[1.0]
    }
    fn gamma(&self) -> f64 {
        0.5
    }
    fn step(&self, mu: &[f64], j: usize, _e: usize, out: &mut [f64]) {
        for i in 0..self.d {
            out[i] = 0.5 * (mu[i] + self.c[j][i]);
        }
    }
    fn reward(&self, mu: &[f64], j: usize) -> f64 {
        -mu[0] - 0.1 * j as f64
    }
    fn reward_bound(&self) -> f64 {
        2.0
    }
}

fn halfway(d: usize) -> Halfway {
    let mut c = vec![vec![0.0; d]; 4];
    c[0][0] = 1.0;
    c[1][d - 1] = 1.0;
    // a dyadic interior point: ½ on the first state, the rest split in powers of two
    c[2] = if d == 4 {
        vec![0.25; 4]
    } else {
        vec![0.5, 0.25, 0.25]
    };
    c[3][0] = 0.5;
    c[3][1] = 0.5;
    Halfway { d, c }
}

/// With n a power of two every number here is dyadic with few bits, so the step, the projection's
/// remainders and the brute force's distances are exact: exact ties stay exact.
#[test]
fn ties_follow_the_documented_rule() {
    let mut ties = 0;
    for d in [3, 4] {
        let m = halfway(d);
        for n in [1, 2, 4, 8] {
            let g = SimplexGrid::new(n, d).unwrap();
            let mdp = ProjectedMdp::build(&m, g.clone()).unwrap();
            let step = |mu: &[f64], j: usize, e: usize| {
                let mut out = vec![0.0; d];
                m.step(mu, j, e, &mut out);
                out
            };
            let ind = independent(&g, 4, 1, &step, &|mu, j| m.reward(mu, j), true);
            ties += ind.ties;
            assert_eq!(mismatches(&mdp, &ind, 0.0), 0, "d={d} n={n}");
        }
    }
    assert!(ties > 50, "only {ties} ties exercised");
}

/// The check catches a wrong projection: the other tie rule (the higher index first), and a
/// projection one grid step off (a unit moved from the largest coordinate to the next).
#[test]
fn wrong_projections_are_caught() {
    let d = 4;
    let m = halfway(d);
    let g = SimplexGrid::new(4, d).unwrap();
    let step = |mu: &[f64], j: usize, e: usize| {
        let mut out = vec![0.0; d];
        m.step(mu, j, e, &mut out);
        out
    };
    let ind = independent(&g, 4, 1, &step, &|mu, j| m.reward(mu, j), true);
    let all = compositions(4, d);
    let other_rule = ProjectedMdp::build_with_projection(&m, g.clone(), |g, mu| {
        let (k, _) = brute(&all, mu, g.n(), false);
        g.rank(&k)
    })
    .unwrap();
    assert!(mismatches(&other_rule, &ind, 0.0) > 0);
    let off_by_one = ProjectedMdp::build_with_projection(&m, g.clone(), |g, mu| {
        let mut k = vec![0u32; g.dim()];
        g.project_into(mu, &mut k);
        let i = (0..k.len()).max_by_key(|&i| k[i]).unwrap();
        k[i] -= 1;
        let next = (i + 1) % k.len();
        k[next] += 1;
        g.rank(&k)
    })
    .unwrap();
    assert!(mismatches(&off_by_one, &ind, 0.0) > ind.next.len() / 2);
}

/// The tables are refused, naming `grid.n`, when they need more than half the memory available:
/// |Š|·|Ã| rows of K successor ranks (4 bytes each) and a reward (8 bytes), counted twice, since
/// the rows are built per point and then copied into the flat tables. Exactly at the limit they
/// are built. On cyber with a common noise of K = 3 outcomes (K = 1 would leave 4·K = 4/K), 16
/// feedbacks, on Š_4 (35 points).
#[test]
fn the_tables_are_refused_past_half_the_memory_available() {
    use mfrl::resources::with_memory_limit;
    let p = CyberParams {
        common_noise: Some(CommonNoise {
            v_h: vec![0.3, 0.6, 0.9],
            prob: vec![0.25, 0.5, 0.25],
        }),
        ..CyberParams::default()
    };
    let m = p.build().unwrap();
    let g = SimplexGrid::new(4, 4).unwrap();
    let (points, nj, k) = (g.size() as u64, m.n_feedbacks() as u64, 3u64);
    assert_eq!((points, nj, m.noise_probs().len() as u64), (35, 16, k));
    let bytes = points * nj * (4 * k + 8) * 2;
    let err = with_memory_limit(2 * bytes - 1, || ProjectedMdp::build(&m, g.clone())).unwrap_err();
    assert!(err.to_string().contains("grid.n"), "{err}");
    let mdp = with_memory_limit(2 * bytes, || ProjectedMdp::build(&m, g.clone())).unwrap();
    assert_eq!(mdp.n_points(), 35);
}
