//! Criterion benchmark of one DDPG training step (critic and actor update and soft target update;
//! batch 16; widths 300 and 300), on one thread, for the cyber dimensions (state 4, action 4) and
//! the swarm dimensions at N_p = 64 (state 64, action 64); steps per second; in f32 (the default)
//! and f64.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};

use mfrl::learn::ddpg::{init, update, DdpgConfig, Precision, Workspace};
use mfrl::learn::nn::Real;
use mfrl::model::cyber::{Cyber, RelaxedCyber};
use mfrl::model::swarm::{SwarmParams, SwarmSim};
use mfrl::model::ContinuousSimulator;

fn bench_one<T: Real, S: ContinuousSimulator>(c: &mut Criterion, name: &str, sim: &S) {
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
    // fill the buffer with 200 transitions of one episode
    mfrl::learn::ddpg::train(sim, &cfg, &mut st, 1, |_| Ok(()), |_| {}).unwrap();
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

criterion_group!(benches, ddpg_step);
criterion_main!(benches);
