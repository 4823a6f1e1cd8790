//! The accuracy of the robust operator's transport LP ([`mfrl::exact::robust::worst_case_lp`],
//! clarabel at tolerance 1e-13) against the exact dual at its breakpoints
//! ([`mfrl::exact::robust::worst_case_dual`]), over random instances (K = 2 … 11 outcomes,
//! q ∈ {1, 2}, radius in [0.001, 1.5), values in [−3, 1)), each also moved to a + s·v for several
//! sizes: the largest |dual − LP| relative to the values' spread, and how many LPs clarabel did not
//! solve to its tolerance (an error naming its status). The figures quoted in proofs/robust.md R2
//! and beside `dual_equals_the_transport_lp`:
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
        let (mut worst, mut failed) = (0.0f64, 0);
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
                    worst = worst.max((w - lp.value).abs() / (hi - lo));
                }
                Err(_) => failed += 1,
            }
        }
        println!(
            "values a + s·v, a = {shift:e}, s = {scale:e}: max |dual − LP|/spread {worst:.3e}, not solved {failed} of {n}"
        );
    }
    std::process::ExitCode::SUCCESS
}
