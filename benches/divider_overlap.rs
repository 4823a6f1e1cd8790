//! Does this core run Adam's pass beside its FMAs? Adam's pass (src/learn/nn.rs) takes a square
//! root and a division for every 8 parameters (one AVX2 vector), and multiplies and adds that are
//! not fused, so it can only stop costing the DDPG step time if its instructions run while the
//! products' FMAs do (proofs/performance.md, the "Stop 42" note). This measures that, with
//! nothing from the crate: a block of 96 independent FMA instructions (12 accumulators, 8 rounds),
//! a block of D Adam vectors (`adam_kernel`'s arithmetic on 8 parameters, L1-resident: see
//! `x86::blocks`), and the two interleaved in one loop (one Adam vector after every 8/D-th
//! round). If the core ran the two on separate units, the interleaved block would take the longer
//! of the two alone; if they shared every unit, their sum. The figure printed is the part of the
//! shorter block's time that the interleaving hides, (t_fma + t_adam − t_both) / min(t_fma,
//! t_adam): 100 % when the interleaved block takes the longer block's time, 0 % when it takes the
//! sum. Each of R rounds times the three blocks one after the other, so the host's drift over
//! minutes cancels in the round; the median over the rounds is printed, with their range. The
//! DDPG step has about 1.2 Adam vectors for every 96 FMA instructions (23 300 vectors for the
//! 186 305 parameters of cyber's two networks, 1.84·10⁶ FMA instructions of 8 lanes), so D = 1
//! and 2 are the step's case.
//!
//! Run: `cargo bench --bench divider_overlap` (about 10 s; AVX2 and FMA needed, else it says so).

use std::time::Instant;

/// Rounds kept (odd, so that the median is one round's).
const ROUNDS: usize = 31;
/// Blocks per timing.
const BLOCKS: usize = 1_000_000;

#[cfg(target_arch = "x86_64")]
mod x86 {
    use std::arch::x86_64::*;

    /// Adam's constants, as `adam_kernel` (src/learn/nn.rs) holds them: β₁, 1 − β₁, β₂, 1 − β₂,
    /// α_t, ε̂.
    const C: [f32; 6] = [0.9, 0.1, 0.999, 0.001, 1e-3, 1e-8];

    /// `BLOCKS` blocks, each of F rounds of 12 independent FMAs with D Adam vectors spread evenly
    /// among them (one after every F/D-th round; with F = 0, the D vectors alone). An Adam vector
    /// is `adam_kernel`'s arithmetic on 8 parameters: loads of θ, g, m and v; m ← β₁m + (1 − β₁)g;
    /// v ← β₂v + (1 − β₂)g·g; θ ← θ − α_t·m/(√v + ε̂) (6 multiplies, 4 adds, a square root and a
    /// division, none fused, as Rust compiles them); stores of θ, m and v. The four arrays are
    /// L1-resident and cycled through; the result keeps every value live.
    #[target_feature(enable = "avx2,fma")]
    pub unsafe fn blocks<const F: usize, const D: usize>(
        n: usize,
        arrays: &mut [Vec<f32>; 4],
    ) -> f32 {
        // SAFETY: every load and store is at off..off + 8 ≤ len, the arrays' common length.
        unsafe {
            let b = _mm256_set1_ps(std::hint::black_box(0.999_999));
            let c = C.map(|x| _mm256_set1_ps(std::hint::black_box(x)));
            let mut acc = [_mm256_set1_ps(1.0); 12];
            let len = arrays[0].len();
            let [th, g, m, v] = arrays;
            let (th, g, m, v) = (th.as_mut_ptr(), g.as_ptr(), m.as_mut_ptr(), v.as_mut_ptr());
            let mut off = 0;
            let ptrs = (th, g, m, v);
            for _ in 0..std::hint::black_box(n) {
                if F == 0 {
                    for _ in 0..D {
                        adam_vector(ptrs, &c, &mut off, len);
                    }
                }
                for r in 0..F {
                    for a in acc.iter_mut() {
                        *a = _mm256_fmadd_ps(*a, b, b);
                    }
                    if D > 0 && r % (F / D.max(1)) == F / D.max(1) - 1 {
                        adam_vector(ptrs, &c, &mut off, len);
                    }
                }
            }
            let mut t = _mm256_setzero_ps();
            for a in acc {
                t = _mm256_add_ps(t, a);
            }
            let mut r = [0f32; 8];
            _mm256_storeu_ps(r.as_mut_ptr(), t);
            r.iter().sum::<f32>() + *th.add(3)
        }
    }

    /// One Adam vector at `off` (then `off` moves on by 8, back to 0 at the arrays' end).
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn adam_vector(
        (th, g, m, v): (*mut f32, *const f32, *mut f32, *mut f32),
        c: &[__m256; 6],
        off: &mut usize,
        len: usize,
    ) {
        // SAFETY: off + 8 ≤ len, the arrays' common length (the caller's, and kept below).
        unsafe {
            let (p0, gk) = (_mm256_loadu_ps(th.add(*off)), _mm256_loadu_ps(g.add(*off)));
            let (m0, v0) = (_mm256_loadu_ps(m.add(*off)), _mm256_loadu_ps(v.add(*off)));
            let m1 = _mm256_add_ps(_mm256_mul_ps(c[0], m0), _mm256_mul_ps(c[1], gk));
            let v1 = _mm256_add_ps(
                _mm256_mul_ps(c[2], v0),
                _mm256_mul_ps(_mm256_mul_ps(c[3], gk), gk),
            );
            let den = _mm256_add_ps(_mm256_sqrt_ps(v1), c[5]);
            let p1 = _mm256_sub_ps(p0, _mm256_div_ps(_mm256_mul_ps(c[4], m1), den));
            _mm256_storeu_ps(m.add(*off), m1);
            _mm256_storeu_ps(v.add(*off), v1);
            _mm256_storeu_ps(th.add(*off), p1);
            *off += 8;
            if *off + 8 > len {
                *off = 0;
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
fn seconds(mut f: impl FnMut() -> f32) -> f64 {
    let t = Instant::now();
    std::hint::black_box(f());
    t.elapsed().as_secs_f64()
}

#[cfg(target_arch = "x86_64")]
fn median_and_range(mut x: Vec<f64>) -> (f64, f64, f64) {
    x.sort_by(f64::total_cmp);
    (x[x.len() / 2], x[0], x[x.len() - 1])
}

#[cfg(target_arch = "x86_64")]
fn main() {
    if !(std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma"))
    {
        println!("divider_overlap: this CPU lacks AVX2 or FMA; nothing measured");
        return;
    }
    // θ, g, m and v: 4 × 2 KiB, L1-resident, so that memory does not bound the block (the step's
    // Adam pass streams 6.7 MB: this is the arithmetic's side only)
    let mut arrays = [
        vec![0.5f32; 512],
        vec![0.25; 512],
        vec![0.0; 512],
        vec![1.0; 512],
    ];
    println!(
        "divider_overlap: {BLOCKS} blocks of 96 FMA instructions and D Adam vectors, {ROUNDS} rounds"
    );
    println!("D | ns/block: FMA alone, Adam alone, interleaved | hidden part of the shorter block's time: median [min, max]");
    macro_rules! row {
        ($d:literal) => {{
            let mut t = [Vec::new(), Vec::new(), Vec::new()];
            let mut hidden = Vec::new();
            for round in 0..=ROUNDS {
                // SAFETY: AVX2 and FMA were detected above.
                let f = seconds(|| unsafe { x86::blocks::<8, 0>(BLOCKS, &mut arrays) });
                let d = seconds(|| unsafe { x86::blocks::<0, $d>(BLOCKS, &mut arrays) });
                let b = seconds(|| unsafe { x86::blocks::<8, $d>(BLOCKS, &mut arrays) });
                if round == 0 {
                    continue; // warm-up
                }
                for (v, s) in t.iter_mut().zip([f, d, b]) {
                    v.push(s / BLOCKS as f64 * 1e9);
                }
                hidden.push((f + d - b) / f.min(d));
            }
            let [tf, td, tb] = t.map(|v| median_and_range(v).0);
            let (h, lo, hi) = median_and_range(hidden);
            println!(
                "{} | {tf:.2}, {td:.2}, {tb:.2} | {:.0} % [{:.0} %, {:.0} %]",
                $d,
                100.0 * h,
                100.0 * lo,
                100.0 * hi
            );
        }};
    }
    row!(1);
    row!(2);
    row!(4);
    row!(8);
}

#[cfg(not(target_arch = "x86_64"))]
fn main() {
    println!("divider_overlap: x86-64 only; nothing measured");
}
