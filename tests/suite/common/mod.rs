//! Helpers shared by the integration tests.
#![allow(dead_code)]

use mfrl::exact::reference::ReferenceSettings;

/// `PROPTEST_CASES` (for a longer random run, see the README) or `n`.
pub fn cases(n: u32) -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(n)
}

/// A small reference (fine grid 16, a residual sample of Š_4 and 60 uniform points): enough for the
/// cyber and random models, whose candidate policies are exact (bounds ~1e-11, proofs/reference.md).
pub fn quick_reference() -> ReferenceSettings {
    ReferenceSettings {
        fine_grid: 16,
        sample_grid: 4,
        sample_random: 60,
        mc_paths: 8,
        ..ReferenceSettings::default()
    }
}

/// A light local maximisation of the sups (two starts, 80 evaluations each), for the tests that
/// are not about the maximisation itself; `tests/suite/theorem2.rs::sups_are_maximised` tests it.
pub fn light_sup() -> mfrl::supremum::SupSettings {
    mfrl::supremum::SupSettings {
        starts: 2,
        max_evals: 80,
        ..Default::default()
    }
}
