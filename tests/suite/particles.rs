//! The swarm's particle system (src/population/particles.rs): the histogram of N particles
//! approaches the oracle's density at the rate of its sampling noise, the long-run average reward
//! carries the Miller–Madow bias of the histogram's entropy, the same seed gives the same bits on
//! any number of threads, and bad input is refused by name.

use mfrl::exact::ergodic::{solve_ergodic_with, ErgodicMethod, ErgodicReport, ErgodicScheme};
use mfrl::model::swarm::{Swarm, SwarmParams};
use mfrl::model::ContinuousSimulator;
use mfrl::population::particles::{
    evaluate, l1, ParticleScheme, ParticleSettings, ParticleSimulator, Particles,
};
use rand::SeedableRng;
use rand_pcg::Pcg64;

fn setup() -> (Swarm, ErgodicReport) {
    let sw = SwarmParams::default().build().unwrap();
    let erg = solve_ergodic_with(64, 1.0, ErgodicScheme::Centred, ErgodicMethod::Newton).unwrap();
    (sw, erg)
}

/// From the Gaussian (0.2, 0.1) under the ergodic control, 25 steps of the oracle against N
/// particles. Each cell count of N independent particles is Binomial(N, p_i), so for large N
/// E‖M^N − M‖₁ = Σ_i E|count_i/N − p_i| ≈ Σ_i √(2p_i(1 − p_i)/(πN)) with p_i the cell masses of the
/// particles' law. If that law is the oracle's, the measured mean distance over 10 paths is this
/// prediction computed from the oracle (measured ratios 0.93–0.98 at N = 10³, 10⁴, 10⁵; each mean
/// is over 10 × 64 cell terms, a relative error near 2.5%, so [0.8, 1.2] is beyond 6 of them).
/// A law off the oracle's by b in L¹ adds about b: the default scheme (Heun, 4 sub-steps) passes at
/// every N; Euler–Maruyama with one step per Δt is 7× the prediction at N = 10⁵, and Heun with one
/// sub-step 1.4× (their time-step bias, 0.12 and 0.018 in L¹), and both are refused.
#[test]
fn particle_histogram_approaches_the_oracle_density() {
    let (sw, erg) = setup();
    let m0 = sw.gaussian(0.2, 0.1).unwrap();
    let steps = 25;
    let (mut m, mut nx) = (m0.clone(), m0.clone());
    for _ in 0..steps {
        sw.step(&m, &erg.a, &mut nx);
        std::mem::swap(&mut m, &mut nx);
    }
    let h = sw.h();
    let ratio = |n: u64, k: usize, scheme: ParticleScheme| {
        let ps = Particles::new(&sw, n, k).unwrap().with_scheme(scheme);
        let pred: f64 = m
            .iter()
            .map(|&mi| {
                let p = mi * h;
                (2.0 * p * (1.0 - p) / (std::f64::consts::PI * n as f64)).sqrt()
            })
            .sum();
        let paths = 10;
        let mut mean = 0.0;
        for p in 0..paths {
            let mut rng = Pcg64::seed_from_u64(p);
            let mut u = ps.sample(&m0, &mut rng).unwrap();
            let mut hist = vec![0.0; 64];
            for _ in 0..steps {
                ps.step(&mut u, &erg.a, &mut rng, &mut hist).unwrap();
            }
            assert!((h * hist.iter().sum::<f64>() - 1.0).abs() < 1e-12);
            mean += l1(h, &hist, &m) / paths as f64;
        }
        mean / pred
    };
    for n in [1_000, 10_000, 100_000] {
        let r = ratio(n, 4, ParticleScheme::Heun);
        assert!((0.8..=1.2).contains(&r), "N = {n}: ratio {r}");
    }
    let r = ratio(100_000, 1, ParticleScheme::Euler);
    assert!(r > 1.2, "Euler–Maruyama, one step: ratio {r}");
    let r = ratio(100_000, 1, ParticleScheme::Heun);
    assert!(r > 1.2, "Heun, one sub-step: ratio {r}");
}

/// Under the ergodic control from m_h the particles are independent, so E[J^N] − J_h is the
/// histogram entropy's Miller–Madow bias −(N_p − 1)/(2N) plus the time step's bias (Heun with 4
/// sub-steps: +2e-3 ± 6e-3 measured at N = 10⁵, proofs/population.md P5). At N = 640 and 2560
/// (10 and 40 particles a cell) the prediction must lie within 3.3 standard errors (the 99.9%
/// interval) of the measured error, and the error at 640 must exclude 0: a reward without the
/// entropy term, or with it taken of the mean field instead of the histogram, fails.
#[test]
fn long_run_reward_has_the_miller_madow_bias() {
    let (sw, erg) = setup();
    let s = ParticleSettings {
        agents: vec![640, 2560],
        paths: 100,
        horizon: 1.0,
        seed: 4,
        substeps: 4,
        scheme: ParticleScheme::Heun,
    };
    let pol = mfrl::eval::swarm::VelocityField(erg.a.clone());
    let rep = evaluate(&sw, &erg, &pol, &erg.m, &s, &[], &mut |_| Ok(())).unwrap();
    assert_eq!(rep.mean_field_value, erg.value);
    for r in &rep.rows {
        let mm = r.entropy_bias.unwrap();
        assert_eq!(mm, -63.0 / (2.0 * r.agents as f64));
        assert!(
            (r.error - mm).abs() <= 3.3 * r.std_error,
            "N = {}: error {} against Miller–Madow {mm} (se {})",
            r.agents,
            r.error,
            r.std_error
        );
    }
    let first = &rep.rows[0];
    assert!(first.error_ci95[1] < 0.0, "{first:?}");
}

/// Same seed, same bits on one thread and two; a different seed, different bits.
#[test]
fn particles_same_seed_same_bits_on_any_number_of_threads() {
    let (sw, erg) = setup();
    let pol = mfrl::eval::swarm::VelocityField(erg.a.clone());
    let m0 = sw.gaussian(0.7, 0.05).unwrap();
    let run = |threads: usize, seed: u64| {
        let s = ParticleSettings {
            agents: vec![100, 3000],
            paths: 6,
            horizon: 0.2,
            seed,
            substeps: 2,
            scheme: ParticleScheme::Heun,
        };
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| evaluate(&sw, &erg, &pol, &m0, &s, &[], &mut |_| Ok(())).unwrap())
    };
    let (a, b, c) = (run(1, 5), run(2, 5), run(2, 6));
    for ((x, y), z) in a.rows.iter().zip(&b.rows).zip(&c.rows) {
        assert_eq!(
            (x.value.to_bits(), x.flow_l1.to_bits()),
            (y.value.to_bits(), y.flow_l1.to_bits())
        );
        assert_ne!(x.value.to_bits(), z.value.to_bits());
    }
}

/// The simulator a learner trains on: the reward is the oracle's at the state it is handed, the
/// next state is a histogram of N particles (a density on the grid, multiples of N_p/N), and with
/// 10⁴ particles it is not the oracle's deterministic step.
#[test]
fn particle_simulator_gives_histograms() {
    let (sw, erg) = setup();
    let sim = ParticleSimulator::new(&sw, 10_000).unwrap();
    let oracle = mfrl::model::swarm::SwarmSim::new(sw.clone());
    let mut rng = Pcg64::seed_from_u64(1);
    let m = sim.sample_initial(&mut rng);
    let h = sw.h();
    assert!((h * m.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    let (mut a_out, mut b_out) = (vec![0.0; 64], vec![0.0; 64]);
    let r = sim.sample_step(&m, &erg.a, &mut rng, &mut a_out);
    let r2 = oracle.sample_step(&m, &erg.a, &mut rng, &mut b_out);
    assert_eq!(r.to_bits(), r2.to_bits());
    assert!((h * a_out.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    for v in &a_out {
        let c = v * 10_000.0 / 64.0;
        assert!((c - c.round()).abs() < 1e-9 && c >= 0.0, "{v}");
    }
    assert!(l1(h, &a_out, &b_out) > 1e-3);
}

/// N = 0, too many particles, zero sub-steps, a non-finite velocity, a horizon under two steps.
#[test]
fn particles_bad_input() {
    let (sw, erg) = setup();
    let e = |r: mfrl::Result<Particles>| r.err().unwrap().to_string();
    assert!(e(Particles::new(&sw, 0, 1)).contains("agents"));
    assert!(e(Particles::new(&sw, 1 << 40, 1)).contains("agents"));
    assert!(e(Particles::new(&sw, 10, 0)).contains("substeps"));
    let ps = Particles::new(&sw, 10, 1).unwrap();
    let mut rng = Pcg64::seed_from_u64(0);
    let mut u = ps.sample(&erg.m, &mut rng).unwrap();
    let mut a = erg.a.clone();
    a[3] = f64::NAN;
    let mut hist = vec![0.0; 64];
    let msg = ps
        .step(&mut u, &a, &mut rng, &mut hist)
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("policy feedback") && msg.contains("entry 3"),
        "{msg}"
    );
    assert!(ps.sample(&[1.0; 3], &mut rng).is_err());
    let s = ParticleSettings {
        agents: vec![10],
        paths: 1,
        horizon: 0.01,
        seed: 0,
        substeps: 1,
        scheme: ParticleScheme::Heun,
    };
    let msg = mfrl::population::particles::check_settings(&sw, &erg.m, &s)
        .unwrap_err()
        .to_string();
    assert!(msg.contains("horizon"), "{msg}");
}

/// `mfrl population --model swarm`: the contract's fields with the swarm's additions, `--out`
/// written per N and resumed (a grown list of N reuses the finished rows bit for bit), other
/// settings in the same folder refused (exit 2), and a finite policy name refused.
#[test]
fn swarm_population_cli_contract_and_resume() {
    let dir = std::env::temp_dir().join(format!("mfrl-swarm-pop-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let run = |args: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_mfrl"))
            .args([
                "population",
                "--model",
                "swarm",
                "--paths",
                "3",
                "--horizon",
                "0.2",
                "--json",
            ])
            .args(args)
            .output()
            .unwrap()
    };
    let d = dir.to_str().unwrap();
    let a = run(&["--agents", "100,1000", "--out", d]);
    assert!(a.status.success(), "{}", String::from_utf8_lossy(&a.stderr));
    let a: serde_json::Value = serde_json::from_slice(&a.stdout).unwrap();
    assert!(a["mean_field_value"].as_f64().unwrap() > 0.8);
    assert!(a["bias_slope"].is_object() || a["bias_slope"].is_null());
    for r in a["rows"].as_array().unwrap() {
        for k in [
            "agents",
            "value",
            "std_error",
            "ci95",
            "error",
            "flow_l1",
            "average_l1",
            "entropy_bias",
        ] {
            assert!(!r[k].is_null(), "{k} in {r}");
        }
    }
    for f in [
        "rows.jsonl",
        "population.csv",
        "population.svg",
        "journal.json",
    ] {
        assert!(dir.join(f).exists(), "{f}");
    }
    let b = run(&["--agents", "100,1000,300", "--out", d]);
    assert!(b.status.success(), "{}", String::from_utf8_lossy(&b.stderr));
    let b: serde_json::Value = serde_json::from_slice(&b.stdout).unwrap();
    assert_eq!(a["rows"][0]["value"], b["rows"][0]["value"]);
    assert_eq!(a["rows"][1]["seconds"], b["rows"][1]["seconds"]);
    assert_eq!(b["rows"].as_array().unwrap().len(), 3);
    let c = run(&["--agents", "100", "--substeps", "2", "--out", d]);
    assert_eq!(c.status.code(), Some(2));
    let e = run(&["--agents", "100", "--policy", "reference"]);
    assert_eq!(e.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&e.stderr).contains("ergodic"));
    let _ = std::fs::remove_dir_all(&dir);
}
