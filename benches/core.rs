//! Criterion benchmarks of the core: one value-iteration sweep of the projected cyber problem
//! (entries per second = |Š_n|·|Ã| per sweep) over a size grid, and projection + rank of one
//! distribution (ns); one sweep of robust VI (the exact dual, and the peer's λ grid) beside the
//! nominal sweep on the cyber model with a three-outcome noise (src/exact/robust.rs); whole
//! solves of robust VI against nominal VI on the same grid for the peer's SIS (Š_12) and SEIR
//! (Š_8) benchmarks; robust MFQ's Q-updates per second (src/learn/robust_mfq.rs); the tabulation
//! of the projected cyber problem on Š_20, beside the same loop of rewards, steps and the
//! model-contract check alone, and without the check (its cost, src/model/mod.rs `check_pair`).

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

fn robust_sweep(c: &mut Criterion) {
    use mfrl::exact::robust::{Ambiguity, LambdaRule, RobustMdp};
    use mfrl::model::cyber::{CommonNoise, CyberParams};
    let m = CyberParams {
        common_noise: Some(CommonNoise {
            v_h: vec![0.3, 0.6, 0.9],
            prob: vec![0.25, 0.5, 0.25],
        }),
        ..CyberParams::default()
    }
    .build()
    .unwrap();
    let mdp = ProjectedMdp::build(&m, SimplexGrid::new(10, 4).unwrap()).unwrap();
    let n = mdp.n_points();
    let v: Vec<f64> = (0..n).map(|i| -0.5 + 0.001 * i as f64).collect();
    let mut g = c.benchmark_group("robust_sweep_cyber3_n10");
    g.throughput(Throughput::Elements((n * mdp.n_feedbacks) as u64));
    let (mut out, mut pol) = (vec![0.0; n], vec![0usize; n]);
    g.bench_function("nominal", |b| {
        b.iter(|| mdp.bellman_sweep(black_box(&v), &mut out, &mut pol))
    });
    for (name, rule) in [
        ("exact", LambdaRule::Exact),
        ("peer_grid", LambdaRule::peer()),
    ] {
        let mut a = Ambiguity::from_values(&[0.3, 0.6, 0.9], 0.1, 1.0).unwrap();
        a.lambda = rule;
        let r = RobustMdp::new(&mdp, a).unwrap();
        let mut buf = Vec::new();
        g.bench_function(name, |b| {
            b.iter(|| {
                for (i, o) in out.iter_mut().enumerate() {
                    *o = r.greedy_at(black_box(&v), i, &mut buf).1;
                }
            })
        });
    }
    g.finish();
}

fn declared(name: &str) -> mfrl::model::declared::Declared {
    mfrl::model::declared::Declared::load(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(name),
    )
    .unwrap()
}

fn robust_vi_solve(c: &mut Criterion) {
    use mfrl::exact::robust::{robust_value_iteration, Ambiguity, LambdaRule, RobustMdp};
    use mfrl::exact::solve::{VI_MAX_ITER, VI_TOL};
    let mut g = c.benchmark_group("robust_vi_solve");
    g.sample_size(10);
    for (file, n, d) in [
        ("models/sis-robust.toml", 12, 2),
        ("models/seir-robust.toml", 8, 4),
    ] {
        let m = declared(file);
        let mdp = ProjectedMdp::build(&m, SimplexGrid::new(n, d).unwrap()).unwrap();
        let label = format!("{}_n{n}", m.name());
        g.bench_function(BenchmarkId::new("nominal_vi", &label), |b| {
            b.iter(|| mfrl::exact::vi::value_iteration(black_box(&mdp), VI_TOL, VI_MAX_ITER))
        });
        for (name, rule) in [
            ("exact", LambdaRule::Exact),
            ("peer_grid", LambdaRule::peer()),
        ] {
            let mut a = Ambiguity::from_values(&[0.5, 0.81, 1.8], 0.5, 1.0).unwrap();
            a.lambda = rule;
            let r = RobustMdp::new(&mdp, a).unwrap();
            g.bench_function(BenchmarkId::new(format!("robust_vi_{name}"), &label), |b| {
                b.iter(|| robust_value_iteration(black_box(&r), VI_TOL, VI_MAX_ITER))
            });
        }
    }
    g.finish();
}

fn robust_mfq_updates(c: &mut Criterion) {
    use mfrl::exact::robust::{Ambiguity, LambdaRule};
    use mfrl::learn::robust_mfq::{robust_mfq, RobustMfqSettings};
    let m = declared("models/sis-robust.toml");
    let sim = mfrl::model::Sampled::new(&m);
    let grid = SimplexGrid::new(12, 2).unwrap();
    let updates = 100_000u64;
    let mut g = c.benchmark_group("robust_mfq_sis_n12");
    g.sample_size(10);
    g.throughput(Throughput::Elements(updates));
    for (name, radius, rule) in [
        ("nominal_target", 0.0, LambdaRule::Exact),
        ("exact", 0.1, LambdaRule::Exact),
        ("peer_grid", 0.1, LambdaRule::peer()),
    ] {
        let mut a = Ambiguity::from_values(&[0.5, 0.81, 1.8], radius, 1.0).unwrap();
        a.lambda = rule;
        let s = RobustMfqSettings {
            ambiguity: Some(a),
            w: 0.7,
            coverage_passes: 0,
            updates,
            projection: Default::default(),
        };
        g.bench_function(name, |b| {
            b.iter(|| robust_mfq(&sim, &grid, black_box(&s), 0).unwrap())
        });
    }
    g.finish();
}

/// `ProjectedMdp::build` on Š_20 (one thread, as the loops beside it), and its loop of
/// rewards and steps over every (μ̌, ã, e) with and without `check_pair`.
fn tabulate(c: &mut Criterion) {
    use mfrl::model::MeanFieldModel;
    let m = Cyber::default_model();
    let grid = SimplexGrid::new(20, 4).unwrap();
    let pairs = (grid.size() * m.n_feedbacks()) as u64;
    let mut g = c.benchmark_group("tabulate_cyber_n20");
    g.throughput(Throughput::Elements(pairs));
    g.sample_size(20);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    g.bench_function("build", |b| {
        b.iter(|| pool.install(|| ProjectedMdp::build(&m, grid.clone()).unwrap()))
    });
    let points: Vec<Vec<f64>> = (0..grid.size()).map(|i| grid.point(i)).collect();
    let mut out = [0.0; 4];
    for check in [false, true] {
        let name = if check { "steps_checked" } else { "steps_only" };
        g.bench_function(name, |b| {
            b.iter(|| {
                let mut acc = 0.0;
                for mu in &points {
                    for j in 0..m.n_feedbacks() {
                        let r = m.reward(mu, j);
                        m.step(mu, j, 0, &mut out);
                        if check {
                            mfrl::model::check_pair(&m, mu, j, r, 0, &out).unwrap();
                        }
                        acc += r + out[0];
                    }
                }
                black_box(acc)
            })
        });
    }
    g.finish();
}

criterion_group!(
    benches,
    tabulate,
    vi_sweep,
    projection,
    robust_sweep,
    robust_vi_solve,
    robust_mfq_updates
);
criterion_main!(benches);
