//! Code shared by the DDPG benches (benches/ddpg.rs and benches/step_over_peak.rs): the loops that
//! measure this core's f32 FMA peak, and the set-up of one DDPG training step.

#![allow(dead_code)]

use mfrl::learn::ddpg::{init, DdpgConfig, Precision, TrainState};
use mfrl::learn::nn::Real;
use mfrl::model::ContinuousSimulator;

/// The step's configuration (batch 16, widths 300 and 300, the defaults) and its state after one
/// episode of 200 transitions has filled the buffer.
pub fn step_state<T: Real, S: ContinuousSimulator>(sim: &S) -> (DdpgConfig, TrainState<T>) {
    let cfg = DdpgConfig {
        episodes: 1,
        steps: 200,
        buffer: 1000,
        precision: if T::NAME == "f32" {
            Precision::F32
        } else {
            Precision::F64
        },
        ..DdpgConfig::default()
    };
    let mut st = init::<T, _>(sim, &cfg).unwrap();
    mfrl::learn::ddpg::train(sim, &cfg, &mut st, 1, |_| Ok(()), |_| {}).unwrap();
    (cfg, st)
}

/// Twelve independent accumulators of eight f32 lanes, `n` rounds of one FMA each: 96·n FMAs with
/// no dependency shorter than twelve FMAs apart (more than the FMA latency times the pipes).
///
/// # Safety
/// The CPU must have AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
pub unsafe fn fma_rounds(n: usize, x: f32) -> f32 {
    use std::arch::x86_64::*;
    let (a, b) = (_mm256_set1_ps(x), _mm256_set1_ps(0.999_999));
    let mut acc = [_mm256_set1_ps(1.0); 12];
    for _ in 0..n {
        for v in acc.iter_mut() {
            *v = _mm256_fmadd_ps(*v, b, a);
        }
    }
    let mut s = _mm256_setzero_ps();
    for v in acc {
        s = _mm256_add_ps(s, v);
    }
    let mut out = [0.0f32; 8];
    _mm256_storeu_ps(out.as_mut_ptr(), s);
    out.iter().sum()
}

/// [`fma_rounds`] with sixteen-lane AVX-512 FMAs: 192·n FMAs. On a core whose 512-bit FMAs are
/// split over two 256-bit pipes (AMD Zen 4) it gives the AVX2 figure; on one with a 512-bit FMA
/// pipe or two, more.
///
/// # Safety
/// The CPU must have AVX-512F.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
pub unsafe fn fma_rounds_512(n: usize, x: f32) -> f32 {
    use std::arch::x86_64::*;
    let (a, b) = (_mm512_set1_ps(x), _mm512_set1_ps(0.999_999));
    let mut acc = [_mm512_set1_ps(1.0); 12];
    for _ in 0..n {
        for v in acc.iter_mut() {
            *v = _mm512_fmadd_ps(*v, b, a);
        }
    }
    let mut s = _mm512_setzero_ps();
    for v in acc {
        s = _mm512_add_ps(s, v);
    }
    _mm512_reduce_add_ps(s)
}
