//! Criterion benchmark of the finite population: one step of the cyber model's N-agent system
//! (the multinomial route, O(|S|²) per step whatever N), in population steps per second, at
//! N = 10³ and 10⁶; and the swarm's particle system at N = 10⁵, in particle-steps per second
//! (one sub-step of one particle: one normal draw, the interpolated drift — twice for Heun — and,
//! with one sub-step per Δt, one histogram increment).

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

fn particle_steps(c: &mut Criterion) {
    use mfrl::population::particles::{ParticleScheme, Particles};
    let sw = mfrl::model::swarm::SwarmParams::default().build().unwrap();
    let a: Vec<f64> = sw
        .points()
        .iter()
        .map(|&x| mfrl::model::swarm::ergodic_control(x))
        .collect();
    let n = 100_000u64;
    let mut g = c.benchmark_group("swarm_particle_step");
    g.sample_size(20);
    for (name, scheme) in [
        ("euler", ParticleScheme::Euler),
        ("heun", ParticleScheme::Heun),
    ] {
        let ps = Particles::new(&sw, n, 1).unwrap().with_scheme(scheme);
        let mut rng = Pcg64::seed_from_u64(0);
        let mut u = ps.sample(&sw.ergodic_histogram(), &mut rng).unwrap();
        let mut hist = vec![0.0; sw.n_p()];
        g.throughput(Throughput::Elements(n));
        g.bench_function(BenchmarkId::new(name, n), |b| {
            b.iter(|| {
                ps.step(&mut u, &a, &mut rng, &mut hist).unwrap();
                hist[0]
            })
        });
    }
    g.finish();
}

criterion_group!(benches, population_steps, particle_steps);
criterion_main!(benches);
