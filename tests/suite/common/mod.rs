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
/// cyber and random models, whose candidate policies are exact (bounds ~1e-11 at the default
/// truncation, proofs/reference.md). Its rollouts stop at γ^H·C_f/(1−γ) < 1e-6, not 1e-12: on
/// cyber that halves their horizon (103 steps, not 202) and most of these tests' time (the
/// rollouts are most of it), and the truncation enters the certificate's bound, so every bound
/// stays valid and wider: 1.2e-5 on cyber, not 1.3e-11. The CLI tests' configs set
/// `truncation = 1e-6` in `[reference]` for the same reason; [`tight_reference`] keeps the default
/// for the tests where the bound's size matters.
pub fn quick_reference() -> ReferenceSettings {
    ReferenceSettings {
        fine_grid: 16,
        sample_grid: 4,
        sample_random: 60,
        mc_paths: 8,
        truncation: 1e-6,
        ..ReferenceSettings::default()
    }
}

/// [`quick_reference`] at the default truncation (1e-12), whose bound is ~1e-11.
pub fn tight_reference() -> ReferenceSettings {
    ReferenceSettings {
        truncation: ReferenceSettings::default().truncation,
        ..quick_reference()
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
