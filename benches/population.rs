//! Criterion benchmark of the finite population: one step of the cyber model's N-agent system
//! (the multinomial route, O(|S|²) per step whatever N), in population steps per second, at
//! N = 10³ and 10⁶.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use rand::SeedableRng;
use rand_pcg::Pcg64;

use mfrl::model::cyber::Cyber;
use mfrl::population::{counts_of, Population};

fn population_steps(c: &mut Criterion) {
    let m = Cyber::default_model();
    let mut g = c.benchmark_group("population_cyber_step");
    for n in [1_000u64, 1_000_000] {
        let pop = Population::new(&m, n).unwrap();
        let start = counts_of(&[0.25; 4], n);
        g.throughput(Throughput::Elements(1000));
        g.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            let mut rng = Pcg64::seed_from_u64(0);
            b.iter(|| {
                let (mut c, mut next) = (start.clone(), vec![0u64; 4]);
                let mut r = 0.0;
                for t in 0..1000 {
                    r += pop.step(&c, t % 16, 0, &mut rng, &mut next);
                    std::mem::swap(&mut c, &mut next);
                }
                r
            })
        });
    }
    g.finish();
}

criterion_group!(benches, population_steps);
criterion_main!(benches);
