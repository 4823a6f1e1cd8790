//! Criterion benchmark of MFQ (Algorithm 1) on the cyber model: ten episodes of exploring starts
//! (every pair of Š_n × Ã updated once an episode), in Q-updates per second, for n = 10, 20 and
//! both targets. Since stop 33 `mfq` tabulates the transitions (each (μ̌, ã, e) computed once, the
//! same bits), so these figures are not comparable with earlier ones; the `_untabulated` rows
//! call the simulator at every update, as MFQ did before.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};

use mfrl::learn::mfq::{mfq, mfq_with, MfqSettings, Variant, Visit};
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

/// The same episodes on models/cyber.toml (the declared model computes the same bits; the issue's
/// target is at least 0.8 of the built-in's Q-updates per second), tabulated (as `mfq` runs) and
/// with the simulator called at every update.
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
    // the simulator called at every update (no tabulated transitions): the step's own speed
    g.bench_with_input(BenchmarkId::new("builtin_untabulated", n), &n, |b, _| {
        b.iter(|| mfq_with(&builtin, &grid, &s, false).unwrap())
    });
    g.bench_with_input(BenchmarkId::new("declared_untabulated", n), &n, |b, _| {
        b.iter(|| mfq_with(&declared, &grid, &s, false).unwrap())
    });
    g.finish();
}

/// One step Φ(μ, ã, e) and its reward on cyber, built-in and declared, over the 16 feedbacks at
/// the 286 points of Š_10 (what the tabulated MFQ no longer repeats; rollouts and the exact
/// tables still do).
fn cyber_step(c: &mut Criterion) {
    use mfrl::model::MeanFieldModel;
    use std::hint::black_box;
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/cyber.toml");
    let declared = mfrl::model::declared::Declared::load(&path).unwrap();
    let builtin = Cyber::default_model();
    let grid = SimplexGrid::new(10, 4).unwrap();
    let pts = grid.points_flat();
    let calls = grid.size() * 16;
    let mut g = c.benchmark_group("cyber_step");
    g.throughput(Throughput::Elements(calls as u64));
    fn all<M: MeanFieldModel>(m: &M, pts: &[f64]) -> f64 {
        let mut out = [0.0; 4];
        let mut s = 0.0;
        for mu in pts.chunks_exact(4) {
            for j in 0..16 {
                m.step(black_box(mu), j, 0, &mut out);
                s += out[0] + m.reward(black_box(mu), j);
            }
        }
        s
    }
    g.bench_function("builtin", |b| b.iter(|| all(&builtin, &pts)));
    g.bench_function("declared", |b| b.iter(|| all(&declared, &pts)));
    g.finish();
}

criterion_group!(benches, mfq_updates, mfq_declared, cyber_step);
criterion_main!(benches);
