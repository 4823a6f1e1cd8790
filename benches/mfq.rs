//! Criterion benchmark of MFQ (Algorithm 1) on the cyber model: one episode of exploring starts
//! (every pair of Š_n × Ã updated once, each update one simulator call), in Q-updates per second,
//! for n = 10, 20 and both targets.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};

use mfrl::learn::mfq::{mfq, MfqSettings, Variant, Visit};
use mfrl::model::cyber::Cyber;
use mfrl::model::Sampled;
use mfrl::simplex::SimplexGrid;

fn mfq_updates(c: &mut Criterion) {
    let sim = Sampled::new(Cyber::default_model());
    let mut g = c.benchmark_group("mfq_cyber_episode");
    for n in [10usize, 20] {
        let grid = SimplexGrid::new(n, 4).unwrap();
        for variant in [Variant::Projected, Variant::Interpolated] {
            let s = MfqSettings {
                kappa: 0.75,
                episodes: 10,
                seed: 0,
                visit: Visit::ExploringStarts,
                variant,
            };
            g.throughput(Throughput::Elements((10 * grid.size() * 16) as u64));
            g.bench_with_input(BenchmarkId::new(format!("{variant:?}"), n), &n, |b, _| {
                b.iter(|| mfq(&sim, &grid, &s).unwrap())
            });
        }
    }
    g.finish();
}

/// The same episode on models/cyber.toml (the declared model computes the same bits; the issue's
/// target is at least half the built-in's Q-updates per second).
fn mfq_declared(c: &mut Criterion) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/cyber.toml");
    let file = mfrl::model::declared::Declared::load(&path).unwrap();
    let builtin = Sampled::new(Cyber::default_model());
    let declared = Sampled::new(file);
    let mut g = c.benchmark_group("mfq_cyber_declared_episode");
    let n = 10usize;
    let grid = SimplexGrid::new(n, 4).unwrap();
    let s = MfqSettings {
        kappa: 0.75,
        episodes: 10,
        seed: 0,
        visit: Visit::ExploringStarts,
        variant: Variant::Projected,
    };
    g.throughput(Throughput::Elements((10 * grid.size() * 16) as u64));
    g.bench_with_input(BenchmarkId::new("builtin", n), &n, |b, _| {
        b.iter(|| mfq(&builtin, &grid, &s).unwrap())
    });
    g.bench_with_input(BenchmarkId::new("declared", n), &n, |b, _| {
        b.iter(|| mfq(&declared, &grid, &s).unwrap())
    });
    g.finish();
}

criterion_group!(benches, mfq_updates, mfq_declared);
criterion_main!(benches);
