//! DDPG's f32 training step as a fraction of this core's FMA peak, the two measured in the same
//! tenth of a second. benches/ddpg.rs measures the peak and the steps with criterion, minutes apart; on a
//! host whose speed drifts over minutes (proofs/performance.md) their ratio then carries the
//! drift. Here each of R rounds runs the peak's loops (AVX2, and AVX-512 where the CPU has it;
//! the larger figure is the round's peak) for about 10 ms each, then cyber's step and the swarm
//! step at N_p = 64, each for about 40 ms, and keeps the round's peak and mean step times; a
//! first round is a warm-up and is not kept. The round's fraction is the step's multiply–adds
//! over its time, divided by the round's peak; scripts/performance.py counts the multiply–adds
//! (`ddpg_macs`) and gives the fractions' median with its distribution-free 95 % interval.
//!
//! Run: `cargo bench --bench step_over_peak` (about 8 s); writes
//! target/criterion/step_over_peak.json and prints the rounds' median figures. Under
//! `MFRL_ISA=avx2` the step runs the AVX2 kernels and the peak is the AVX2 loop's alone (what an
//! AVX2-only CPU runs), written to step_over_peak-avx2.json. With
//! `STEP_ALONE=1` it first prints how many allocations a step makes once its workspace is warm
//! (none), then times each step alone for 1 s, three times, which separates the step's own time
//! from the pairing. Run it with `GLIBC_TUNABLES=glibc.malloc.mmap_threshold=4096` (or
//! `=33554432`) to see that the step's time no longer depends on where the allocator puts its
//! buffers (it did, by 1.7×, until Adam's loads came before its stores and the step stopped
//! allocating: proofs/performance.md, "The fraction, paired").

use std::time::{Duration, Instant};

use mfrl::learn::ddpg::{update, DdpgConfig, TrainState, Workspace};
use mfrl::model::cyber::{Cyber, RelaxedCyber};
use mfrl::model::swarm::{SwarmParams, SwarmSim};
use mfrl::model::ContinuousSimulator;

mod common;

/// Rounds kept (odd, so that the median is one round's).
const ROUNDS: usize = 61;

/// FMA/s of the larger of the peak's loops, each run for about `each`.
#[cfg(target_arch = "x86_64")]
fn peak(each: Duration) -> Option<f64> {
    use std::hint::black_box;
    if !(std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma"))
    {
        return None;
    }
    let n = 20_000usize;
    let time = |f: &dyn Fn() -> f32, fmas: usize| {
        let (start, mut calls) = (Instant::now(), 0usize);
        while start.elapsed() < each {
            black_box(f());
            calls += 1;
        }
        (calls * fmas) as f64 / start.elapsed().as_secs_f64()
    };
    // SAFETY: the CPU supports AVX2 and FMA (checked above).
    let mut best = time(
        &|| unsafe { common::fma_rounds(black_box(n), 1e-3) },
        96 * n,
    );
    // under `MFRL_ISA=avx2` the step runs the AVX2 kernels, and its peak is the AVX2 loop's
    if mfrl::learn::kernels::Isa::best() == mfrl::learn::kernels::Isa::Avx512 {
        // SAFETY: `Isa::best` gives Avx512 only where the CPU supports AVX-512F (and AVX2, FMA).
        best = best.max(time(
            &|| unsafe { common::fma_rounds_512(black_box(n), 1e-3) },
            192 * n,
        ));
    }
    Some(best)
}

#[cfg(not(target_arch = "x86_64"))]
fn peak(_: Duration) -> Option<f64> {
    None
}

/// The system allocator, counting its allocations: `STEP_ALONE` prints how many one step makes
/// once its workspace is warm (none: ddpg::Workspace).
struct Counting;

static ALLOCATIONS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

// SAFETY: every call is passed to the system allocator unchanged.
unsafe impl std::alloc::GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: std::alloc::Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        unsafe { std::alloc::System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: std::alloc::Layout) {
        unsafe { std::alloc::System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: std::alloc::Layout, size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        unsafe { std::alloc::System.realloc(ptr, layout, size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// One DDPG step's set-up, and the mean time of the steps run for about `each`.
struct Step<'a, S: ContinuousSimulator> {
    sim: &'a S,
    cfg: DdpgConfig,
    st: TrainState<f32>,
    work: Workspace<f32>,
}

impl<'a, S: ContinuousSimulator> Step<'a, S> {
    fn new(sim: &'a S) -> Self {
        let (cfg, st) = common::step_state::<f32, _>(sim);
        Step {
            sim,
            cfg,
            st,
            work: Workspace::default(),
        }
    }

    /// The allocations (and reallocations) of one step, after one that warms the workspace.
    fn allocations(&mut self) -> usize {
        self.time(Duration::ZERO);
        let before = ALLOCATIONS.load(std::sync::atomic::Ordering::Relaxed);
        self.time(Duration::ZERO);
        ALLOCATIONS.load(std::sync::atomic::Ordering::Relaxed) - before
    }

    fn time(&mut self, each: Duration) -> f64 {
        let (start, mut steps) = (Instant::now(), 0usize);
        while steps == 0 || start.elapsed() < each {
            std::hint::black_box(update(
                &mut self.st.agent,
                &self.st.buffer,
                &self.cfg,
                self.sim.gamma(),
                &mut self.st.rng,
                &mut self.work,
            ));
            steps += 1;
        }
        start.elapsed().as_secs_f64() / steps as f64
    }
}

fn main() {
    let dir = std::path::Path::new(
        &std::env::var("CARGO_TARGET_DIR").unwrap_or_else(|_| "target".into()),
    )
    .join("criterion");
    // a run under MFRL_ISA (the kernels capped) writes its own file
    if let Err(e) = mfrl::learn::kernels::Isa::cap() {
        eprintln!("step_over_peak: {e}");
        std::process::exit(2);
    }
    let path = dir.join(match std::env::var("MFRL_ISA") {
        Ok(v) if !v.is_empty() => format!("step_over_peak-{v}.json"),
        _ => "step_over_peak.json".into(),
    });
    // a file of an earlier run is not this run's: gone before anything is measured
    let _ = std::fs::remove_file(&path);
    let cyber = RelaxedCyber::new(Cyber::default_model()).unwrap();
    let swarm = SwarmSim::new(SwarmParams::default().build().unwrap());
    let (mut c, mut s) = (Step::new(&cyber), Step::new(&swarm));
    let (pk, st) = (Duration::from_millis(10), Duration::from_millis(40));
    if std::env::var_os("STEP_ALONE").is_some() {
        // the steps alone, not between the peak's loops (a diagnostic: the module docs)
        println!(
            "allocations in one step after the first: cyber {}, swarm64 {}",
            c.allocations(),
            s.allocations()
        );
        for _ in 0..3 {
            let (tc, ts) = (
                c.time(Duration::from_secs(1)),
                s.time(Duration::from_secs(1)),
            );
            println!(
                "alone: cyber {:.1} µs, swarm64 {:.1} µs",
                tc * 1e6,
                ts * 1e6
            );
        }
    }
    let mut rounds = Vec::with_capacity(ROUNDS);
    for r in 0..=ROUNDS {
        let Some(p) = peak(pk) else {
            println!("step_over_peak: no AVX2 and FMA on this CPU; the peak is not measured");
            return;
        };
        let (tc, ts) = (c.time(st), s.time(st));
        if r > 0 {
            rounds.push((p, tc, ts));
        }
    }
    let json: Vec<String> = rounds
        .iter()
        .map(|(p, tc, ts)| format!("{{\"peak\": {p:e}, \"cyber\": {tc:e}, \"swarm64\": {ts:e}}}"))
        .collect();
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(&path, format!("{{\"rounds\": [{}]}}\n", json.join(", "))).unwrap();
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    println!(
        "step_over_peak: {ROUNDS} rounds, medians: peak {:.3e} FMA/s, cyber step {:.1} µs, swarm64 step {:.1} µs; rounds in {}",
        median(rounds.iter().map(|r| r.0).collect()),
        median(rounds.iter().map(|r| r.1).collect()) * 1e6,
        median(rounds.iter().map(|r| r.2).collect()) * 1e6,
        path.display()
    );
}
