//! Criterion benchmarks of the swarm example: one oracle step (steps/s) at N_p = 64 and 256, and
//! the ergodic solve over N: the conic program at N = 64 … 4096, Newton at N = 64 … 65 536
//! (seconds, checks included).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use std::hint::black_box;

use mfrl::exact::ergodic::{solve_ergodic, solve_ergodic_with, ErgodicMethod, ErgodicScheme};
use mfrl::model::swarm::{ergodic_control, SwarmParams};

fn oracle_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("swarm_oracle_step");
    g.throughput(Throughput::Elements(1));
    for n in [64usize, 256] {
        let model = SwarmParams {
            n_p: n,
            ..SwarmParams::default()
        }
        .build()
        .unwrap();
        let m = model.gaussian(0.3, 0.1).unwrap();
        let a: Vec<f64> = model.points().iter().map(|&x| ergodic_control(x)).collect();
        let mut out = vec![0.0; n];
        g.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| model.step(black_box(&m), black_box(&a), &mut out))
        });
    }
    g.finish();
}

fn ergodic(c: &mut Criterion) {
    let mut g = c.benchmark_group("ergodic_solve");
    g.sample_size(10);
    for n in [64usize, 256, 1024, 4096] {
        g.bench_with_input(BenchmarkId::new("conic", n), &n, |b, &n| {
            b.iter(|| solve_ergodic(n, 1.0, ErgodicScheme::Centred).unwrap())
        });
    }
    for n in [64usize, 1024, 4096, 16384, 65536] {
        g.bench_with_input(BenchmarkId::new("newton", n), &n, |b, &n| {
            b.iter(|| {
                solve_ergodic_with(n, 1.0, ErgodicScheme::Centred, ErgodicMethod::Newton).unwrap()
            })
        });
    }
    g.finish();
}

criterion_group!(benches, oracle_step, ergodic);
criterion_main!(benches);
