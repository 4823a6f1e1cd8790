//! The f32 product kernels (src/learn/kernels.rs): each instruction set the CPU has (AVX-512 and
//! AVX2 + FMA, or AVX2 + FMA alone, on the machines here) gives the portable loop's bits, the
//! dispatched kernels are within the a-priori error bound of the exact product, and no store lands
//! outside the C block.

use mfrl::learn::kernels::{
    avx2_fma, bcast, bcast_on, bcast_portable, dot, dot_on, dot_portable, reduce8, Isa,
};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

fn randv(rng: &mut Pcg64, n: usize) -> Vec<f32> {
    (0..n).map(|_| rng.random_range(-1.0f32..1.0)).collect()
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// Shapes that reach every tile of both broadcast kernels: rows across the AVX2 kernel's blocks of 6
/// and the AVX-512 kernel's blocks of 8 with each tail (1..=7, 9, 13, 16), columns across the
/// 16-wide (AVX2) and 32-wide (AVX-512) panels and their masked tails (1, 7, 8, 9, 15, 16, 17, 24,
/// 31, 32, 33, 48, 300 = 9·32 + 12), and k from 0 to past a vector and past the k-block of 128.
const ROWS: [usize; 10] = [1, 2, 3, 4, 5, 6, 7, 9, 13, 16];
const COLS: [usize; 13] = [1, 7, 8, 9, 15, 16, 17, 24, 31, 32, 33, 48, 300];
const KS: [usize; 9] = [0, 1, 4, 7, 8, 9, 17, 129, 300];

/// The instruction sets this CPU runs, the portable loop left out (it is the reference).
fn simd_isas() -> Vec<Isa> {
    Isa::ALL
        .into_iter()
        .filter(|i| *i != Isa::Portable && i.supported())
        .collect()
}

/// Where the CPU has AVX2 and FMA (or AVX-512F too) the kernels detect it, the dispatched kernel is
/// the best of them, and the comparisons below run each; elsewhere there is only the portable loop.
#[test]
fn the_machine_runs_its_best_kernels() {
    #[cfg(target_arch = "x86_64")]
    {
        let avx2 = std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma");
        let avx512 = avx2 && std::arch::is_x86_feature_detected!("avx512f");
        assert_eq!(avx2_fma(), avx2);
        assert_eq!(Isa::Avx2Fma.supported(), avx2);
        assert_eq!(Isa::Avx512.supported(), avx512);
        let best = if avx512 {
            Isa::Avx512
        } else if avx2 {
            Isa::Avx2Fma
        } else {
            Isa::Portable
        };
        assert_eq!(Isa::best(), best);
        println!("kernels: {:?} (tested: {:?})", Isa::best(), simd_isas());
    }
    assert!(Isa::Portable.supported());
    // the names MFRL_ISA takes, each parsed back to its instruction set
    for isa in Isa::ALL {
        assert_eq!(Isa::parse(isa.name()), Some(isa), "{}", isa.name());
    }
    assert_eq!(Isa::parse("AVX2"), None);
    assert_eq!(Isa::parse(""), None);
}

/// The broadcast form: each instruction set = portable, bit for bit, for both the forward layout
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
                    let mut c2 = c0.clone();
                    bcast_portable(&mut c2, ldc, &a, strides, &b, ldb, (m, k, n), accumulate);
                    for isa in simd_isas() {
                        let mut c1 = c0.clone();
                        bcast_on(
                            isa,
                            &mut c1,
                            ldc,
                            &a,
                            strides,
                            &b,
                            ldb,
                            (m, k, n),
                            accumulate,
                        );
                        let at = format!("{isa:?} m {m} n {n} k {k} t {transposed}");
                        assert_eq!(bits(&c1), bits(&c2), "{at}");
                        for r in 0..m {
                            for j in n..ldc {
                                assert!(c1[r * ldc + j].is_nan(), "{at}: padding at ({r}, {j})");
                            }
                        }
                    }
                }
            }
        }
    }
}

/// An empty product (no rows or no columns of C) reads and writes nothing and does not panic, on
/// every instruction set and the portable loop, however short the slices (here C has no room
/// beyond its m × n block's padding, and A and B are empty): the shape check (m − 1)·ldc + n ≤
/// |C| is undefined for m = 0, so both kernels return before it; an empty k with columns and
/// rows is the zero product (bcast's without `accumulate`, dot's always), over the block only.
#[test]
fn empty_products_touch_nothing() {
    let isas: Vec<Isa> = Isa::ALL.into_iter().filter(|i| i.supported()).collect();
    for isa in isas {
        for (m, k, n) in [(0, 3, 5), (0, 0, 5), (4, 3, 0), (4, 0, 0), (0, 0, 0)] {
            let ldc = n + 3;
            let c0 = vec![f32::NAN; m * ldc];
            for accumulate in [false, true] {
                let mut c = c0.clone();
                bcast_on(isa, &mut c, ldc, &[], (1, 1), &[], n, (m, k, n), accumulate);
                assert!(c.iter().all(|x| x.is_nan()), "bcast {isa:?} {m}×{k}×{n}");
            }
            let mut c = c0.clone();
            dot_on(isa, &mut c, ldc, &[], k, &[], k, (m, k, n));
            assert!(c.iter().all(|x| x.is_nan()), "dot {isa:?} {m}×{k}×{n}");
        }
        // k = 0 with rows and columns: C's block is zeroed (or kept, accumulating), its padding not
        let (m, n, ldc) = (3, 5, 8);
        for accumulate in [false, true] {
            let mut c = vec![f32::NAN; m * ldc];
            bcast_on(isa, &mut c, ldc, &[], (1, 1), &[], n, (m, 0, n), accumulate);
            for (i, x) in c.iter().enumerate() {
                let zero = !accumulate && i % ldc < n;
                assert!(
                    if zero { *x == 0.0 } else { x.is_nan() },
                    "bcast {isa:?} k = 0 at {i}"
                );
            }
        }
        let mut c = vec![f32::NAN; m * ldc];
        dot_on(isa, &mut c, ldc, &[], 0, &[], 0, (m, 0, n));
        for (i, x) in c.iter().enumerate() {
            assert!(
                if i % ldc < n { *x == 0.0 } else { x.is_nan() },
                "dot {isa:?} k = 0 at {i}"
            );
        }
    }
}

/// The dot form: each instruction set = portable, bit for bit, for every k mod 8 (the masked tail), with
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
                let mut c2 = c0.clone();
                dot_portable(&mut c2, ldc, &a, lda, &b, ldb, (m, k, n));
                for isa in simd_isas() {
                    let mut c1 = c0.clone();
                    dot_on(isa, &mut c1, ldc, &a, lda, &b, ldb, (m, k, n));
                    assert_eq!(bits(&c1), bits(&c2), "{isa:?} m {m} n {n} k {k}");
                    for r in 0..m {
                        for j in n..ldc {
                            assert!(c1[r * ldc + j].is_nan(), "{isa:?}: padding at ({r}, {j})");
                        }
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
