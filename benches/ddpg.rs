//! Criterion benchmark of one DDPG training step (critic and actor update and soft target update;
//! batch 16; widths 300 and 300), on one thread, for the cyber dimensions (state 4, action 4) and
//! the swarm dimensions at N_p = 64 (state 64, action 64); steps per second; in f32 (the default)
//! and f64. Beside it, `fma_peak`: this core's measured f32 FMA throughput (twelve independent
//! 8-lane AVX2 accumulators, where the CPU has AVX2 and FMA), the peak a step's fraction is taken
//! of (scripts/performance.py, proofs/performance.md), and `products`: the step's three f32 products
//! of a 300 → 300 layer alone, by the crate's kernels and by faer.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};

use mfrl::learn::ddpg::{update, Workspace};
use mfrl::learn::nn::Real;
use mfrl::model::cyber::{Cyber, RelaxedCyber};
use mfrl::model::swarm::{SwarmParams, SwarmSim};
use mfrl::model::ContinuousSimulator;

mod common;
#[cfg(target_arch = "x86_64")]
use common::{fma_rounds, fma_rounds_512};

fn bench_one<T: Real, S: ContinuousSimulator>(c: &mut Criterion, name: &str, sim: &S) {
    // the buffer filled with 200 transitions of one episode
    let (cfg, mut st) = common::step_state::<T, _>(sim);
    let mut g = c.benchmark_group("ddpg_step");
    g.throughput(Throughput::Elements(1));
    let mut work = Workspace::<T>::default();
    g.bench_function(
        BenchmarkId::new(format!("{name}/{}", T::NAME), "300x300"),
        |b| {
            b.iter(|| {
                update(
                    &mut st.agent,
                    &st.buffer,
                    &cfg,
                    sim.gamma(),
                    &mut st.rng,
                    &mut work,
                )
            })
        },
    );
    g.finish();
}

fn ddpg_step(c: &mut Criterion) {
    let cyber = RelaxedCyber::new(Cyber::default_model()).unwrap();
    let swarm = SwarmSim::new(SwarmParams::default().build().unwrap());
    bench_one::<f32, _>(c, "cyber", &cyber);
    bench_one::<f64, _>(c, "cyber", &cyber);
    bench_one::<f32, _>(c, "swarm64", &swarm);
    bench_one::<f64, _>(c, "swarm64", &swarm);
}

fn fma_peak(c: &mut Criterion) {
    #[cfg(not(target_arch = "x86_64"))]
    let _ = c;
    #[cfg(target_arch = "x86_64")]
    {
        if !(std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma"))
        {
            println!("fma_peak: no AVX2 and FMA on this CPU; not measured");
            return;
        }
        let n = 100_000usize;
        let mut g = c.benchmark_group("fma_peak");
        g.throughput(Throughput::Elements((96 * n) as u64));
        g.bench_function("avx2_fma_f32", |b| {
            // SAFETY: the CPU supports AVX2 and FMA (checked above).
            b.iter(|| unsafe { fma_rounds(std::hint::black_box(n), 1e-3) })
        });
        if std::arch::is_x86_feature_detected!("avx512f") {
            g.throughput(Throughput::Elements((192 * n) as u64));
            g.bench_function("avx512_fma_f32", |b| {
                // SAFETY: the CPU supports AVX-512F (checked just above).
                b.iter(|| unsafe { fma_rounds_512(std::hint::black_box(n), 1e-3) })
            });
        }
        g.finish();
    }
}

/// The three f32 products of a 300 → 300 layer on a batch of 16 (1.44·10⁶ multiply–adds each),
/// by this crate's kernels (src/learn/kernels.rs) and by faer (what the step used before), so each
/// kernel's fraction of `fma_peak` can be read off (scripts/performance.py).
fn products(c: &mut Criterion) {
    use faer::linalg::matmul::matmul;
    use faer::{Accum, MatMut, MatRef, Par};
    use mfrl::learn::kernels::{bcast, bcast_on, dot, Isa};
    let (b, n) = (16usize, 300usize);
    let v = |len: usize, s: f32| -> Vec<f32> {
        (0..len).map(|i| ((i as f32 * s).sin()) * 0.1).collect()
    };
    let (x, w, dz) = (v(b * n, 0.37), v(n * n, 0.11), v(b * n, 0.23));
    let mut z = vec![0.0f32; b * n];
    let mut gw = vec![0.0f32; n * n];
    let mut g = c.benchmark_group("products");
    g.throughput(Throughput::Elements((b * n * n) as u64));
    g.bench_function("forward/kernel", |bn| {
        bn.iter(|| bcast(&mut z, n, &x, (n, 1), &w, n, (b, n, n), true))
    });
    if Isa::best() == Isa::Avx512 {
        // the AVX2 kernel on the same CPU (what `kernel` runs where there is no AVX-512)
        g.bench_function("forward/kernel_avx2", |bn| {
            bn.iter(|| bcast_on(Isa::Avx2Fma, &mut z, n, &x, (n, 1), &w, n, (b, n, n), true))
        });
    }
    g.bench_function("forward/faer", |bn| {
        bn.iter(|| {
            matmul(
                MatMut::from_row_major_slice_mut(&mut z, b, n),
                Accum::Add,
                MatRef::from_row_major_slice(&x, b, n),
                MatRef::from_column_major_slice(&w, n, n).transpose(),
                1.0f32,
                Par::Seq,
            )
        })
    });
    g.bench_function("weight_grad/kernel", |bn| {
        bn.iter(|| bcast(&mut gw, n, &x, (1, n), &dz, n, (n, b, n), false))
    });
    if Isa::best() == Isa::Avx512 {
        g.bench_function("weight_grad/kernel_avx2", |bn| {
            bn.iter(|| {
                bcast_on(
                    Isa::Avx2Fma,
                    &mut gw,
                    n,
                    &x,
                    (1, n),
                    &dz,
                    n,
                    (n, b, n),
                    false,
                )
            })
        });
    }
    g.bench_function("weight_grad/faer", |bn| {
        bn.iter(|| {
            matmul(
                MatMut::from_column_major_slice_mut(&mut gw, n, n),
                Accum::Replace,
                MatRef::from_row_major_slice(&dz, b, n).transpose(),
                MatRef::from_row_major_slice(&x, b, n),
                1.0f32,
                Par::Seq,
            )
        })
    });
    g.bench_function("input_grad/kernel", |bn| {
        bn.iter(|| dot(&mut z, n, &dz, n, &w, n, (b, n, n)))
    });
    g.bench_function("input_grad/faer", |bn| {
        bn.iter(|| {
            matmul(
                MatMut::from_row_major_slice_mut(&mut z, b, n),
                Accum::Replace,
                MatRef::from_row_major_slice(&dz, b, n),
                MatRef::from_column_major_slice(&w, n, n),
                1.0f32,
                Par::Seq,
            )
        })
    });
    g.finish();
}

// the peak first, so that scripts/performance.py measures it before the steps and again after them
criterion_group!(benches, fma_peak, ddpg_step, products);
criterion_main!(benches);
