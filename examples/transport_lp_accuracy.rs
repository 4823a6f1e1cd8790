//! The accuracy of the robust operator's transport LP ([`mfrl::exact::robust::worst_case_lp`],
//! clarabel at tolerance 1e-13) against the exact dual at its breakpoints
//! ([`mfrl::exact::robust::worst_case_dual`]), over random instances (K = 2 … 11 outcomes,
//! q ∈ {1, 2}, radius in [0.001, 1.5), values in [−3, 1)), each also moved to a + s·v for several
//! sizes. Per size it prints the largest |dual − LP| over the tests' allowance
//! 2e-12·(max v − min v) + 8 ulps of |W| (tests/suite/robust.rs, `lp_allowance`), the largest
//! |dual − LP| over the spread alone and over ε·|W| alone, and the LPs clarabel did not solve to
//! 1e-13, with their outcome at 1e-12 (the residual's first retry, `RESIDUAL_LP_RETRIES`). The
//! figures quoted in proofs/robust.md R2:
//!
//!     cargo run --release --example transport_lp_accuracy [-- INSTANCES]
//!
//! INSTANCES defaults to 4000.

use mfrl::exact::robust::{worst_case_dual, worst_case_lp, Ambiguity};
use rand::{Rng, SeedableRng};

fn main() -> std::process::ExitCode {
    let n: u64 = match std::env::args().nth(1).map(|a| a.parse::<u64>()) {
        None => 4000,
        Some(Ok(n)) if n > 0 => n,
        Some(_) => {
            eprintln!("error: INSTANCES must be a positive integer");
            return std::process::ExitCode::from(2);
        }
    };
    println!("{n} instances, clarabel's tolerance 1e-13");
    for (shift, scale) in [(0.0, 1.0), (1e6, 1.0), (0.0, 2e5), (-3e5, 1e5), (5.0, 1e-3)] {
        let (mut of_allowance, mut of_spread, mut of_ulps) = (0.0f64, 0.0f64, 0.0f64);
        let mut failed = Vec::new();
        for seed in 0..n {
            let mut rng = rand_pcg::Pcg64::seed_from_u64(seed ^ 0xabcdef);
            let k = rng.random_range(2..=11usize);
            let radius = rng.random_range(0.001..1.5);
            let q = if rng.random_bool(0.5) { 1.0 } else { 2.0 };
            let p = mfrl::simplex::uniform_simplex(k, &mut rng);
            let v: Vec<f64> = (0..k)
                .map(|_| shift + scale * rng.random_range(-3.0..1.0))
                .collect();
            let mut x: Vec<f64> = (0..k).map(|_| rng.random_range(0.0..2.0)).collect();
            x.sort_by(f64::total_cmp);
            let a = Ambiguity::from_values(&x, radius, q).expect("valid ball");
            let (w, _) = worst_case_dual(&p, &v, &a.cost(), a.budget());
            match worst_case_lp(&p, &v, &a.cost(), a.budget(), 1e-13) {
                Ok(lp) => {
                    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
                    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                    let d = (w - lp.value).abs();
                    let ulps = f64::EPSILON * w.abs();
                    of_allowance = of_allowance.max(d / (2e-12 * (hi - lo) + 8.0 * ulps));
                    of_spread = of_spread.max(d / (hi - lo));
                    if ulps > 0.0 {
                        of_ulps = of_ulps.max(d / ulps);
                    }
                }
                Err(e) => {
                    let retry = match worst_case_lp(&p, &v, &a.cost(), a.budget(), 1e-12) {
                        Ok(lp) => format!(
                            "solved at 1e-12, |dual − LP| = {:.2e}",
                            (w - lp.value).abs()
                        ),
                        Err(e) => e.to_string(),
                    };
                    failed.push(format!("instance {seed}: {e}; {retry}"));
                }
            }
        }
        println!(
            "a = {shift:e}, s = {scale:e}: |dual − LP| at most {of_allowance:.2} of the allowance, \
             {of_spread:.3e} of the spread, {of_ulps:.1} ε|W|; not solved at 1e-13: {} of {n}",
            failed.len()
        );
        for f in failed {
            println!("  {f}");
        }
    }
    std::process::ExitCode::SUCCESS
}
