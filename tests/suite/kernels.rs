//! The f32 product kernels (src/learn/kernels.rs): the dispatched path (AVX2 + FMA here) gives the
//! portable loop's bits, both are within the a-priori error bound of the exact product, and no
//! store lands outside the C block.

use mfrl::learn::kernels::{avx2_fma, bcast, bcast_portable, dot, dot_portable, reduce8};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

fn randv(rng: &mut Pcg64, n: usize) -> Vec<f32> {
    (0..n).map(|_| rng.random_range(-1.0f32..1.0)).collect()
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// Shapes that reach every tile: rows 1..=9 (blocks of 4 and each tail), columns across the 24-wide
/// panels' tails (1, 7, 8, 9, 16, 17, 23, 24, 25, 300 = 12·24 + 12), and k from 0 to past a vector.
const ROWS: [usize; 6] = [1, 2, 3, 4, 7, 16];
const COLS: [usize; 11] = [1, 3, 7, 8, 9, 16, 17, 23, 24, 25, 300];
const KS: [usize; 8] = [0, 1, 4, 7, 8, 9, 17, 300];

/// On this machine the dispatched kernel is the AVX2 one (the comparison below is then between two
/// paths); elsewhere both sides are the portable loop.
#[test]
fn the_machine_runs_the_avx2_kernels() {
    if cfg!(target_arch = "x86_64")
        && std::arch::is_x86_feature_detected!("avx2")
        && std::arch::is_x86_feature_detected!("fma")
    {
        assert!(avx2_fma());
    }
}

/// The broadcast form: dispatched = portable, bit for bit, for both the forward layout
/// (A row-major, accumulating into C) and the weight gradient's (A = Xᵀ by strides, C replaced),
/// with a row stride of C wider than n whose padding must stay untouched (NaN sentinels).
#[test]
fn broadcast_kernel_has_the_portable_bits_and_writes_only_its_block() {
    let mut rng = Pcg64::seed_from_u64(1);
    for &m in &ROWS {
        for &n in &COLS {
            for &k in &KS {
                for transposed in [false, true] {
                    let ldc = n + 3;
                    let ldb = n + 1;
                    // A(r, p): row-major m × k, or the transpose of a row-major k × m
                    let (a, strides) = if transposed {
                        (randv(&mut rng, k.max(1) * m), (1, m))
                    } else {
                        (randv(&mut rng, m * k.max(1)), (k.max(1), 1))
                    };
                    let b = randv(&mut rng, k.max(1) * ldb);
                    let mut c0 = randv(&mut rng, m * ldc);
                    for r in 0..m {
                        for j in n..ldc {
                            c0[r * ldc + j] = f32::NAN;
                        }
                    }
                    let accumulate = !transposed;
                    let (mut c1, mut c2) = (c0.clone(), c0.clone());
                    bcast(&mut c1, ldc, &a, strides, &b, ldb, (m, k, n), accumulate);
                    bcast_portable(&mut c2, ldc, &a, strides, &b, ldb, (m, k, n), accumulate);
                    assert_eq!(bits(&c1), bits(&c2), "m {m} n {n} k {k} t {transposed}");
                    for r in 0..m {
                        for j in n..ldc {
                            assert!(c1[r * ldc + j].is_nan(), "padding written at ({r}, {j})");
                        }
                    }
                }
            }
        }
    }
}

/// The dot form: dispatched = portable, bit for bit, for every k mod 8 (the masked tail), with
/// padding columns of C untouched.
#[test]
fn dot_kernel_has_the_portable_bits_and_writes_only_its_block() {
    let mut rng = Pcg64::seed_from_u64(2);
    for &m in &ROWS {
        for &n in &[1usize, 2, 3, 4, 5, 7, 300] {
            for k in (0..=17).chain([299, 300, 301]) {
                let (lda, ldb, ldc) = (k + 2, k + 5, n + 2);
                let a = randv(&mut rng, m * lda);
                let b = randv(&mut rng, n * ldb);
                let mut c0 = randv(&mut rng, m * ldc);
                for r in 0..m {
                    for j in n..ldc {
                        c0[r * ldc + j] = f32::NAN;
                    }
                }
                let (mut c1, mut c2) = (c0.clone(), c0.clone());
                dot(&mut c1, ldc, &a, lda, &b, ldb, (m, k, n));
                dot_portable(&mut c2, ldc, &a, lda, &b, ldb, (m, k, n));
                assert_eq!(bits(&c1), bits(&c2), "m {m} n {n} k {k}");
                for r in 0..m {
                    for j in n..ldc {
                        assert!(c1[r * ldc + j].is_nan(), "padding written at ({r}, {j})");
                    }
                }
            }
        }
    }
}

/// Both forms compute the product: against the exact sum (in f64, exact for these k: each product of
/// two f32 is exact in f64 and the sums' error is below 2⁻⁴⁰ of the bound), the error is within the
/// standard a-priori bound γ_k·Σ|a||b| with γ_k = k·u/(1 − k·u), u = 2⁻²⁴ (Higham, *Accuracy and
/// Stability of Numerical Algorithms*, 2nd ed., §3.1; an FMA chain or a tree of depth ≤ k rounds
/// each term at most k times). A kernel that dropped or repeated a term, or misread a stride, is
/// off by about one term's size, far above the bound (≈ 2·10⁻⁵ of Σ|a||b| at k = 300).
#[test]
fn both_forms_are_within_the_rounding_bound_of_the_exact_product() {
    let mut rng = Pcg64::seed_from_u64(3);
    let u = 2f64.powi(-24);
    for &(m, k, n) in &[
        (16usize, 300usize, 300usize),
        (7, 9, 25),
        (16, 8, 300),
        (3, 300, 1),
    ] {
        let a = randv(&mut rng, m * k);
        let b = randv(&mut rng, k * n); // row-major k × n for bcast
        let bt: Vec<f32> = (0..n * k).map(|i| b[(i % k) * n + i / k]).collect(); // column-major
        let c0 = randv(&mut rng, m * n);
        let mut cb = c0.clone();
        bcast(&mut cb, n, &a, (k, 1), &b, n, (m, k, n), true);
        let mut cd = vec![0.0f32; m * n];
        dot(&mut cd, n, &a, k, &bt, k, (m, k, n));
        let g = k as f64 * u / (1.0 - (k + 1) as f64 * u);
        for r in 0..m {
            for j in 0..n {
                let (mut exact, mut mag) = (0.0f64, 0.0f64);
                for p in 0..k {
                    let t = a[r * k + p] as f64 * b[p * n + j] as f64;
                    exact += t;
                    mag += t.abs();
                }
                let e0 = c0[r * n + j] as f64;
                let eb = (cb[r * n + j] as f64 - (exact + e0)).abs();
                assert!(eb <= g * (mag + e0.abs()), "bcast ({r},{j}) k {k}: {eb:e}");
                let ed = (cd[r * n + j] as f64 - exact).abs();
                assert!(ed <= g * mag, "dot ({r},{j}) k {k}: {ed:e} > {:e}", g * mag);
            }
        }
    }
}

/// The dot form's tree is the documented one, not left to right: on lanes where the two orders
/// round differently (1 + 2⁻²⁴ added in different groupings), reduce8 gives the tree's value.
#[test]
fn the_dot_forms_tree_is_the_documented_one() {
    let e = 2f32.powi(-24);
    let l = [1.0, e, e, e, -1.0, e, e, e];
    // tree: (1 + -1) + (e + e) + ((e + e) + (e + e)) = 6e; left to right: 1 + e rounds to 1, …
    assert_eq!(reduce8(l), 6.0 * e);
    let left: f32 = l.iter().sum();
    assert_ne!(left, 6.0 * e);
}
