//! Criterion benchmark of the finite population: one step of the cyber model's N-agent system
//! (the multinomial route, O(|S|²) per step whatever N), in population steps per second, at
//! N = 10³ and 10⁶; and the swarm's particle system at N = 10⁵, in particle-steps per second
//! (one sub-step of one particle: one normal draw, the interpolated drift — twice for Heun — and,
//! with one sub-step per Δt, one histogram increment). Beside it, in the same run: the kernel of
//! stop 30 (one particle at a time, rand_distr's `StandardNormal` on the path's `Pcg64`; kept here
//! as `legacy_step`), the normal draws alone (rand_distr on `Pcg64` against
//! `mfrl::population::normal::NormalBlock`), and the plain numpy step of
//! benches/numpy_particles.py where `python3` has numpy (`MFRL_PYTHON` names another interpreter).

use criterion::{criterion_group, BenchmarkId, Criterion, Throughput};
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

/// The particle step of stop 30 (src/population/particles.rs then), for the comparison: one
/// particle at a time, its K sub-steps, rand_distr's `StandardNormal` on the path's `Pcg64`, one
/// count array.
fn legacy_step(
    sw: &mfrl::model::swarm::Swarm,
    heun: bool,
    u: &mut [f64],
    a: &[f64],
    rng: &mut Pcg64,
    hist: &mut [f64],
) {
    use rand::Rng;
    let np = sw.n_p();
    let p = sw.params();
    let npf = np as f64;
    let dts = p.dt;
    let mut drift: Vec<f64> = a
        .iter()
        .map(|x| x.clamp(-p.a_max, p.a_max) * npf * dts)
        .collect();
    drift.push(drift[0]);
    let slope: Vec<f64> = (0..np).map(|i| drift[i + 1] - drift[i]).collect();
    let sd = p.sigma * npf * dts.sqrt();
    let mut counts = vec![0u64; np];
    let b = |v: f64| {
        let i = (v as usize).min(np - 1);
        drift[i] + (v - i as f64) * slope[i]
    };
    let wrap = |mut v: f64| {
        if !(0.0..npf).contains(&v) {
            v -= npf * (v / npf).floor();
            if v >= npf {
                v = 0.0;
            }
        }
        v
    };
    for x in u.iter_mut() {
        let mut v = *x;
        let z: f64 = rng.sample(rand_distr::StandardNormal);
        let w = sd * z;
        let b0 = b(v);
        v = if heun {
            let pred = wrap(v + b0 + w);
            wrap(v + 0.5 * (b0 + b(pred)) + w)
        } else {
            wrap(v + b0 + w)
        };
        *x = v;
        let c = (v + 0.5) as usize;
        counts[if c >= np { c - np } else { c }] += 1;
    }
    let scale = npf / u.len() as f64;
    for (o, c) in hist.iter_mut().zip(&counts) {
        *o = *c as f64 * scale;
    }
}

fn particle_steps_legacy(c: &mut Criterion) {
    let sw = mfrl::model::swarm::SwarmParams::default().build().unwrap();
    let a: Vec<f64> = sw
        .points()
        .iter()
        .map(|&x| mfrl::model::swarm::ergodic_control(x))
        .collect();
    let n = 100_000u64;
    let ps = mfrl::population::particles::Particles::new(&sw, n, 1).unwrap();
    let mut g = c.benchmark_group("swarm_particle_step_legacy");
    g.sample_size(20);
    for (name, heun) in [("euler", false), ("heun", true)] {
        let mut rng = Pcg64::seed_from_u64(0);
        let mut u = ps.sample(&sw.ergodic_histogram(), &mut rng).unwrap();
        let mut hist = vec![0.0; sw.n_p()];
        g.throughput(Throughput::Elements(n));
        g.bench_function(BenchmarkId::new(name, n), |b| {
            b.iter(|| {
                legacy_step(&sw, heun, &mut u, &a, &mut rng, &mut hist);
                hist[0]
            })
        });
    }
    g.finish();
}

fn normal_draws(c: &mut Criterion) {
    use rand::Rng;
    let n = 100_000usize;
    let mut g = c.benchmark_group("normal_draws");
    g.throughput(Throughput::Elements(n as u64));
    let mut z = vec![0.0; n];
    let mut rng = Pcg64::seed_from_u64(0);
    g.bench_function(BenchmarkId::new("rand_distr_pcg64", n), |b| {
        b.iter(|| {
            for v in z.iter_mut() {
                *v = rng.sample(rand_distr::StandardNormal);
            }
            z[0]
        })
    });
    let mut nb = mfrl::population::normal::NormalBlock::from_rng(&mut rng);
    g.bench_function(BenchmarkId::new("normal_block", n), |b| {
        b.iter(|| {
            for c in z.chunks_mut(256) {
                nb.fill(c);
            }
            z[0]
        })
    });
    g.finish();
}

/// The numpy peer's figure (benches/numpy_particles.py), printed beside criterion's.
fn numpy_peer() {
    let py = std::env::var("MFRL_PYTHON").unwrap_or_else(|_| "python3".into());
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/benches/numpy_particles.py");
    match std::process::Command::new(&py).arg(script).output() {
        Ok(o) if o.status.success() => {
            print!("peer (same core): {}", String::from_utf8_lossy(&o.stdout))
        }
        Ok(o) => println!(
            "peer not measured: {py} {script} failed ({}); install numpy or set MFRL_PYTHON",
            String::from_utf8_lossy(&o.stderr)
                .lines()
                .last()
                .unwrap_or("")
        ),
        Err(e) => println!("peer not measured: {py}: {e}"),
    }
}

criterion_group!(
    benches,
    population_steps,
    particle_steps,
    particle_steps_legacy,
    normal_draws
);

fn main() {
    benches();
    Criterion::default().configure_from_args().final_summary();
    numpy_peer();
}
