//! Criterion benchmarks of the core: one value-iteration sweep of the projected cyber problem
//! (entries per second = |Š_n|·|Ã| per sweep) over a size grid, and projection + rank of one
//! distribution (ns).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use std::hint::black_box;

use mfrl::exact::ProjectedMdp;
use mfrl::model::cyber::Cyber;
use mfrl::simplex::SimplexGrid;

fn vi_sweep(c: &mut Criterion) {
    let m = Cyber::default_model();
    let mut g = c.benchmark_group("vi_sweep_cyber");
    for n in [10usize, 20, 30] {
        let mdp = ProjectedMdp::build(&m, SimplexGrid::new(n, 4).unwrap()).unwrap();
        let v = vec![0.1; mdp.n_points()];
        let mut out = vec![0.0; mdp.n_points()];
        let mut pol = vec![0usize; mdp.n_points()];
        g.throughput(Throughput::Elements(
            (mdp.n_points() * mdp.n_feedbacks) as u64,
        ));
        g.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| mdp.bellman_sweep(black_box(&v), &mut out, &mut pol))
        });
    }
    g.finish();
}

fn projection(c: &mut Criterion) {
    let mut g = c.benchmark_group("project_rank");
    for n in [10usize, 30, 100] {
        let grid = SimplexGrid::new(n, 4).unwrap();
        let mu = [0.137, 0.291, 0.402, 0.17];
        g.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| grid.project_rank(black_box(&mu)))
        });
    }
    g.finish();
}

criterion_group!(benches, vi_sweep, projection);
criterion_main!(benches);
