//! The integration tests, in one test binary so that the crate's generics are instantiated and
//! linked once (instead of once per file) and the tests of every file share the test threads;
//! each module is one former test file, and `cargo test --release MODULE::` runs one of them.
//! `scripts/mutants.sh` runs the modules that exercise a scope of the numerical core.

mod bad_input;
mod bellman;
mod cli;
mod cli_models;
mod common;
mod constants;
mod corollary3;
mod cyber;
mod ddpg;
mod declared;
mod docs_commands;
mod ergodic;
mod formula;
mod fuzz_cli;
mod interval;
mod kernels;
mod learners;
mod lq;
mod lq_learners;
mod metrics;
mod mfq;
mod model_contract;
mod model_core;
mod model_source;
mod nn;
mod particles;
mod plots;
mod population;
mod projected_tables;
mod readme;
mod reference;
mod robust;
mod robust_files;
mod robust_theorem2;
mod simplex;
mod solve_checks;
mod solvers_agree;
mod statuses;
mod suites;
mod supremum;
mod swarm;
mod sweep;
mod teeth;
mod theorem2;
mod verdicts;

/// The system allocator, counting each thread's allocations (a test reads its own thread's count,
/// so the tests running beside it do not change it): `ddpg::a_warm_update_allocates_nothing`.
pub struct CountingAlloc;

thread_local! {
    static ALLOCATIONS: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
}

/// Allocations and reallocations made so far on this thread.
pub fn allocations_here() -> u64 {
    ALLOCATIONS.with(|c| c.get())
}

// SAFETY: every call goes to the system allocator unchanged; the count is a const-initialised
// thread-local without a destructor, so reading it allocates nothing.
unsafe impl std::alloc::GlobalAlloc for CountingAlloc {
    unsafe fn alloc(&self, layout: std::alloc::Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        unsafe { std::alloc::System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: std::alloc::Layout) {
        unsafe { std::alloc::System.dealloc(ptr, layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: std::alloc::Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        unsafe { std::alloc::System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: std::alloc::Layout, size: usize) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        unsafe { std::alloc::System.realloc(ptr, layout, size) }
    }
}

#[global_allocator]
static GLOBAL: CountingAlloc = CountingAlloc;
