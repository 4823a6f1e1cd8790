//! Does this core's divider run beside its FMA pipes? Adam's pass (src/learn/nn.rs) takes a square
//! root and a division for every 8 parameters (one AVX2 vector) and no FMA, so it can only stop
//! costing the DDPG step time if those instructions run while the products' FMAs do
//! (proofs/performance.md, "Part 2 on Zen 3: the divider"). This measures that, with nothing from
//! the crate: a block of 96 independent FMA instructions (12 accumulators, 8 rounds), a block of D
//! Adam-like vectors (load, `vsqrtps`, add, `vdivps`, store, on independent inputs as Adam's
//! elements are), and the two interleaved in one loop (the D vectors spread among the 8 rounds).
//! If the core ran the two streams on separate units, the interleaved block would take the longer
//! of the two alone; if they shared a unit, their sum. The figure printed is the part of the
//! divider block's time that the interleaved block hides, (t_fma + t_div − t_both) / t_div, its
//! median over R rounds (each round times the three blocks one after the other, so the host's
//! drift over minutes cancels in the round) with the rounds' range.
//!
//! Run: `cargo bench --bench divider_overlap` (about 7 s; AVX2 and FMA needed, else it says so).

use std::time::Instant;

/// Rounds kept (odd, so that the median is one round's).
const ROUNDS: usize = 31;
/// Blocks per timing.
const BLOCKS: usize = 1_000_000;

#[cfg(target_arch = "x86_64")]
mod x86 {
    use std::arch::x86_64::*;

    /// `BLOCKS` blocks of F rounds of 12 independent FMAs, with D Adam-like vectors spread among
    /// them (after round g for g < D); the result keeps every value live.
    #[target_feature(enable = "avx2,fma")]
    pub unsafe fn blocks<const F: usize, const D: usize>(
        n: usize,
        src: &[f32],
        dst: &mut [f32],
    ) -> f32 {
        // SAFETY: every load and store is at off..off + 8 < src.len() = dst.len().
        unsafe {
            let b = _mm256_set1_ps(std::hint::black_box(0.999_999));
            let mut acc = [_mm256_set1_ps(1.0); 12];
            let eps = _mm256_set1_ps(1e-8);
            let num = _mm256_set1_ps(3.0);
            let mut off = 0;
            for _ in 0..std::hint::black_box(n) {
                for g in 0..F.max(D) {
                    if g < F {
                        for a in acc.iter_mut() {
                            *a = _mm256_fmadd_ps(*a, b, b);
                        }
                    }
                    if g < D {
                        let v = _mm256_loadu_ps(src.as_ptr().add(off));
                        let q = _mm256_div_ps(num, _mm256_add_ps(_mm256_sqrt_ps(v), eps));
                        _mm256_storeu_ps(dst.as_mut_ptr().add(off), q);
                        off += 8;
                        if off + 8 > src.len() {
                            off = 0;
                        }
                    }
                }
            }
            let mut t = _mm256_setzero_ps();
            for a in acc {
                t = _mm256_add_ps(t, a);
            }
            let mut r = [0f32; 8];
            _mm256_storeu_ps(r.as_mut_ptr(), t);
            r.iter().sum::<f32>() + dst[3]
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
    // 16 KiB of inputs and outputs: L1-resident, so the loads and stores do not bound the block.
    let src = vec![2.0f32; 2048];
    let mut dst = vec![0.0f32; 2048];
    println!(
        "divider_overlap: {BLOCKS} blocks of 96 FMA instructions and D sqrt+div vectors, {ROUNDS} rounds"
    );
    println!("D | ns/block: FMA alone, divider alone, interleaved | hidden part of the divider's time: median [min, max]");
    macro_rules! row {
        ($d:literal) => {{
            let mut t = [Vec::new(), Vec::new(), Vec::new()];
            let mut hidden = Vec::new();
            for round in 0..=ROUNDS {
                // SAFETY: AVX2 and FMA were detected above.
                let f = seconds(|| unsafe { x86::blocks::<8, 0>(BLOCKS, &src, &mut dst) });
                let d = seconds(|| unsafe { x86::blocks::<0, $d>(BLOCKS, &src, &mut dst) });
                let b = seconds(|| unsafe { x86::blocks::<8, $d>(BLOCKS, &src, &mut dst) });
                if round == 0 {
                    continue; // warm-up
                }
                for (v, s) in t.iter_mut().zip([f, d, b]) {
                    v.push(s / BLOCKS as f64 * 1e9);
                }
                hidden.push((f + d - b) / d);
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
