//! Criterion benchmark of one DDPG training step (critic and actor update and soft target update;
//! batch 16; widths 300 and 300), on one thread, for the cyber dimensions (state 4, action 4) and
//! the swarm dimensions at N_p = 64 (state 64, action 64); steps per second.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};

use mfrl::learn::ddpg::{init, update, DdpgConfig, Workspace};
use mfrl::model::cyber::{Cyber, RelaxedCyber};
use mfrl::model::swarm::{SwarmParams, SwarmSim};
use mfrl::model::ContinuousSimulator;

fn bench_one<S: ContinuousSimulator>(c: &mut Criterion, name: &str, sim: &S) {
    let cfg = DdpgConfig {
        episodes: 1,
        steps: 200,
        buffer: 1000,
        ..DdpgConfig::default()
    };
    let mut st = init(sim, &cfg).unwrap();
    // fill the buffer with 200 transitions of one episode
    mfrl::learn::ddpg::train(sim, &cfg, &mut st, 1, |_| Ok(()), |_| {}).unwrap();
    let mut g = c.benchmark_group("ddpg_step");
    g.throughput(Throughput::Elements(1));
    let mut work = Workspace::default();
    g.bench_function(BenchmarkId::new(name, "300x300"), |b| {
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
    });
    g.finish();
}

fn ddpg_step(c: &mut Criterion) {
    bench_one(c, "cyber", &RelaxedCyber::new(Cyber::default_model()));
    bench_one(
        c,
        "swarm64",
        &SwarmSim::new(SwarmParams::default().build().unwrap()),
    );
}

criterion_group!(benches, ddpg_step);
criterion_main!(benches);
