//! The cyber model: the step is stochastic, the exponential scheme is exact for the frozen
//! generator, the reward is the paper's f̃, γ = 0.5^Δt.

use mfrl::model::cyber::{Cyber, CyberParams, Scheme, DI, DS, UI, US};
use mfrl::model::{decode_feedback, encode_feedback, MeanFieldModel, Sampled, Simulator};
use mfrl::simplex::uniform_simplex;
use rand::SeedableRng;
use rand_pcg::Pcg64;

#[test]
fn euler_step_conserves_mass_and_positivity() {
    let m = Cyber::default_model();
    let mut rng = Pcg64::seed_from_u64(1);
    let mut out = [0.0; 4];
    for _ in 0..2000 {
        let mu = uniform_simplex(4, &mut rng);
        for j in 0..16 {
            m.step(&mu, j, 0, &mut out);
            assert!((out.iter().sum::<f64>() - 1.0).abs() < 1e-14);
            assert!(out.iter().all(|&x| x >= 0.0));
        }
    }
}

/// The Euler step written flow by flow equals μ + Δt μR with the generator matrix.
#[test]
fn euler_step_matches_the_generator() {
    let m = Cyber::default_model();
    let mut rng = Pcg64::seed_from_u64(12);
    for _ in 0..500 {
        let mu = uniform_simplex(4, &mut rng);
        for j in 0..16 {
            let mut a = [0usize; 4];
            decode_feedback(j, 2, &mut a);
            let r = m.generator(&mu, &a.map(|x| x as f64), 0.6);
            let mut out = [0.0; 4];
            m.step(&mu, j, 0, &mut out);
            for k in 0..4 {
                let want = mu[k] + 0.2 * (0..4).map(|i| mu[i] * r[i][k]).sum::<f64>();
                assert!((out[k] - want).abs() < 1e-15);
            }
        }
    }
}

/// The generator's rows match the paper's matrix (§4, Example 1) at a chosen μ and ã.
#[test]
fn generator_entries() {
    let m = Cyber::default_model();
    let mu = [0.1, 0.2, 0.3, 0.4];
    let r = m.generator(&mu, &[1.0, 0.0, 1.0, 0.0], 0.6);
    assert!((r[DS][DI] - (0.6 * 0.4 + 0.4 * 0.1 + 0.4 * 0.3)).abs() < 1e-15);
    assert!((r[US][UI] - (0.6 * 0.3 + 0.3 * 0.3 + 0.3 * 0.1)).abs() < 1e-15);
    assert!((r[DI][UI] - 0.8).abs() < 1e-15 && r[DS][US].abs() < 1e-15);
    assert!((r[UI][DI] - 0.8).abs() < 1e-15 && (r[UI][US] - 0.4).abs() < 1e-15);
    for row in r {
        assert!(row.iter().sum::<f64>().abs() < 1e-15);
    }
}

/// expm = the limit of many Euler sub-steps with the generator frozen at μ_t (an independent
/// computation: (I + (Δt/N)R)^N → e^{ΔtR}, error O(1/N)); checked at N = 2^16 to 1e-5.
#[test]
fn expm_is_the_exponential_of_the_frozen_generator() {
    let p = CyberParams {
        scheme: Scheme::Expm,
        dt: 1.5, // beyond the Euler limit, which expm does not have
        ..CyberParams::default()
    };
    let m = p.build().unwrap();
    let mut rng = Pcg64::seed_from_u64(2);
    for _ in 0..20 {
        let mu = uniform_simplex(4, &mut rng);
        let j = 0b1010;
        let mut out = [0.0; 4];
        m.step(&mu, j, 0, &mut out);
        let mut a = [0usize; 4];
        decode_feedback(j, 2, &mut a);
        let af = a.map(|x| x as f64);
        let r = m.generator(&mu, &af, 0.6);
        let nsub = 1 << 16;
        let h = 1.5 / nsub as f64;
        let mut cur = mu.clone();
        for _ in 0..nsub {
            let mut next = cur.clone();
            for jj in 0..4 {
                for i in 0..4 {
                    next[jj] += h * cur[i] * r[i][jj];
                }
            }
            cur = next;
        }
        for k in 0..4 {
            assert!((out[k] - cur[k]).abs() < 1e-5, "{out:?} vs {cur:?}");
        }
        assert!((out.iter().sum::<f64>() - 1.0).abs() < 1e-14);
    }
}

#[test]
fn reward_and_discount_follow_the_paper() {
    let m = Cyber::default_model();
    let mu = [0.1, 0.2, 0.3, 0.4];
    // f̃ = −[k_D μ(DI,DS) + k_I μ(DI,UI)] = −[0.3·0.3 + 0.5·0.4], times Δt = 0.2
    assert!((m.reward(&mu, 5) - 0.2 * -(0.3 * 0.3 + 0.5 * 0.4)).abs() < 1e-15);
    assert!((m.gamma() - 0.5f64.powf(0.2)).abs() < 1e-15);
    let _ = (UI, US);
}

#[test]
fn feedback_order_first_state_most_significant() {
    assert_eq!(encode_feedback(&[1, 0, 1, 0], 2), 10);
    let mut a = [0; 4];
    decode_feedback(10, 2, &mut a);
    assert_eq!(a, [1, 0, 1, 0]);
}

/// The simulator samples the common noise with the seeded RNG: same seed, same bits; and over many
/// draws it picks each outcome with its probability (binomial tolerance: 5 standard deviations).
#[test]
fn simulator_samples_the_noise() {
    let p = CyberParams {
        common_noise: Some(mfrl::model::cyber::CommonNoise {
            v_h: vec![0.3, 0.9],
            prob: vec![0.25, 0.75],
        }),
        ..CyberParams::default()
    };
    let known = p.build().unwrap();
    let mu = [0.0, 0.5, 0.0, 0.5];
    let (mut lo, mut hi) = ([0.0; 4], [0.0; 4]);
    known.step(&mu, 0, 0, &mut lo);
    known.step(&mu, 0, 1, &mut hi);
    let sim = Sampled::new(known);
    let draw = |seed| {
        let mut rng = Pcg64::seed_from_u64(seed);
        let mut out = [0.0; 4];
        (0..10_000)
            .map(|_| {
                sim.sample_step(&mu, 0, &mut rng, &mut out);
                out[DI].to_bits()
            })
            .collect::<Vec<_>>()
    };
    assert_eq!(draw(3), draw(3));
    let n_hi = draw(4).iter().filter(|&&b| b == hi[DI].to_bits()).count() as f64;
    let sd = (10_000.0f64 * 0.75 * 0.25).sqrt();
    assert!((n_hi - 7500.0).abs() < 5.0 * sd, "{n_hi}");
    let _ = (lo, DS);
}
