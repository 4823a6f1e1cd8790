//! The swarm's particle system (src/population/particles.rs): the histogram of N particles
//! approaches the oracle's density at the rate of its sampling noise, the long-run average reward
//! carries the Miller–Madow bias of the histogram's entropy, the same seed gives the same bits on
//! any number of threads, and bad input is refused by name.

use mfrl::exact::ergodic::{solve_ergodic_with, ErgodicMethod, ErgodicReport, ErgodicScheme};
use mfrl::model::swarm::{Swarm, SwarmParams};
use mfrl::model::ContinuousSimulator;
use mfrl::population::particles::{
    evaluate, l1, NormalSource, ParticleScheme, ParticleSettings, ParticleSimulator, Particles,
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
        normals: NormalSource::default(),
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
            normals: NormalSource::default(),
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
        normals: NormalSource::default(),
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

/// The block sampler's draw (src/population/normal.rs) is rand_distr's `StandardNormal` call for
/// call: from two copies of one generator, 2·10⁵ draws give the same bits and leave the copies in
/// the same state, through every path of the ziggurat (the fast path, the wedges, and the tail
/// beyond r = 3.654, each hit here: counted, the tail by the draws beyond 3.66 > r, which only it
/// gives). A wrong table entry, a wrong uniform or a wrong acceptance test changes some draw.
#[test]
fn normal_block_is_rand_distr_draw_for_draw() {
    use mfrl::population::normal::ziggurat;
    use rand::{Rng, RngCore};
    let mut a = Pcg64::seed_from_u64(11);
    let mut b = a.clone();
    let (mut tail, mut slow) = (0, 0);
    for k in 0..200_000 {
        let x: f64 = a.sample(rand_distr::StandardNormal);
        let before = b.clone();
        let y = ziggurat(b.next_u64(), &mut b);
        assert_eq!(x.to_bits(), y.to_bits(), "draw {k}: {x} against {y}");
        let mut once = before.clone();
        once.next_u64();
        if once != b {
            slow += 1;
        }
        if x.abs() > 3.66 {
            tail += 1;
        }
    }
    assert!(a == b, "the generators' states differ after the draws");
    assert!(tail > 10 && slow > 1000, "tail {tail}, slow {slow}");
}

/// The block's draws are standard normals: 10⁶ of them (four interleaved streams), the fraction
/// under each of Φ⁻¹(0.001), Φ⁻¹(0.025), −1, 0, 1, Φ⁻¹(0.975) within 4.5 binomial standard errors
/// of its probability, and the correlation of consecutive draws (two different streams) and of
/// draws four apart (one stream) within 4.5/√n of 0. Reading the tables one layer off, or a lane
/// repeating another lane's words, fails.
#[test]
fn normal_block_draws_are_standard_normal() {
    use mfrl::population::normal::NormalBlock;
    let mut rng = Pcg64::seed_from_u64(3);
    let mut nb = NormalBlock::from_rng(&mut rng);
    let n = 1_000_000;
    let mut z = vec![0.0; n];
    for c in z.chunks_mut(256) {
        nb.fill(c);
    }
    let nf = n as f64;
    for (q, p) in [
        (-3.090232306167813, 0.001),
        (-1.959963984540054, 0.025),
        (-1.0, 0.15865525393145707),
        (0.0, 0.5),
        (1.0, 0.8413447460685429),
        (1.959963984540054, 0.975),
    ] {
        let f = z.iter().filter(|&&x| x < q).count() as f64 / nf;
        let se = (p * (1.0 - p) / nf).sqrt();
        assert!(
            (f - p).abs() < 4.5 * se,
            "P(Z < {q}) = {f}, expected {p} ± {se}"
        );
    }
    for lag in [1, 4] {
        let c: f64 = z.windows(lag + 1).map(|w| w[0] * w[lag]).sum::<f64>() / nf;
        assert!(c.abs() < 4.5 / nf.sqrt(), "lag {lag}: correlation {c}");
    }
}

/// The particle kernel (blocks, passes without branches, the AVX2 build where the CPU has it)
/// against the plain per-particle scheme written out here, fed the same normals: the same
/// positions and the same histogram bit for bit, for Euler and Heun, one and three sub-steps, and
/// N neither a multiple of the block nor of 4. With σ = 400 a sub-step moves a particle by several periods: the
/// kernel's exact wrap keeps every position in [0, N_p) and the histogram a density.
#[test]
fn particle_kernel_is_the_per_particle_scheme() {
    use mfrl::population::normal::NormalBlock;
    use mfrl::population::particles::BLOCK;
    let (sw, erg) = setup();
    let np = 64usize;
    let npf = np as f64;
    let reference = |u: &mut [f64], z: &[Vec<f64>], k: usize, heun: bool, hist: &mut [f64]| {
        let p = sw.params();
        let dts = p.dt / k as f64;
        let mut drift: Vec<f64> = erg
            .a
            .iter()
            .map(|x| x.clamp(-p.a_max, p.a_max) * npf * dts)
            .collect();
        drift.push(drift[0]);
        let slope: Vec<f64> = (0..np).map(|i| drift[i + 1] - drift[i]).collect();
        let sd = p.sigma * npf * dts.sqrt();
        let b = |v: f64| {
            let i = (v as usize).min(np - 1);
            drift[i] + (v - i as f64) * slope[i]
        };
        let wrap = |mut v: f64| {
            if !(0.0..npf).contains(&v) {
                v -= npf * (v / npf).floor();
                if v >= npf {
                    v = 0.0;
                }
            }
            v
        };
        let mut counts = vec![0u64; np];
        for (j, x) in u.iter_mut().enumerate() {
            let (blk, off) = (j / BLOCK, j % BLOCK);
            let mut v = *x;
            for s in 0..k {
                let w = sd * z[blk * k + s][off];
                let b0 = b(v);
                v = if heun {
                    let pred = wrap(v + b0 + w);
                    wrap(v + 0.5 * (b0 + b(pred)) + w)
                } else {
                    wrap(v + b0 + w)
                };
            }
            *x = v;
            counts[((v + 0.5) as usize) % np] += 1;
        }
        let scale = npf / u.len() as f64;
        for (o, c) in hist.iter_mut().zip(&counts) {
            *o = *c as f64 * scale;
        }
    };
    // 1003: the last block's 235 particles reach the count's remainder (not a multiple of 4)
    let n = 1003;
    for (scheme, heun) in [(ParticleScheme::Euler, false), (ParticleScheme::Heun, true)] {
        for k in [1, 3] {
            let ps = Particles::new(&sw, n, k).unwrap().with_scheme(scheme);
            let mut rng = Pcg64::seed_from_u64(8);
            let u0 = ps.sample(&erg.m, &mut rng).unwrap();
            let mut nb = NormalBlock::from_rng(&mut rng);
            let blocks = (n as usize).div_ceil(BLOCK);
            let z: Vec<Vec<f64>> = (0..blocks * k)
                .map(|i| {
                    let len = if i / k == blocks - 1 {
                        n as usize - (blocks - 1) * BLOCK
                    } else {
                        BLOCK
                    };
                    let mut v = vec![0.0; len];
                    nb.fill(&mut v);
                    v
                })
                .collect();
            let mut served = 0;
            let (mut u, mut hist) = (u0.clone(), vec![0.0; np]);
            ps.step_with(&mut u, &erg.a, &mut hist, &mut |out| {
                out.copy_from_slice(&z[served]);
                served += 1;
            })
            .unwrap();
            assert_eq!(served, blocks * k);
            let (mut v, mut hv) = (u0.clone(), vec![0.0; np]);
            reference(&mut v, &z, k, heun, &mut hv);
            for (j, (x, y)) in u.iter().zip(&v).enumerate() {
                assert_eq!(
                    x.to_bits(),
                    y.to_bits(),
                    "{scheme:?}, K = {k}, particle {j}"
                );
            }
            assert_eq!(hist, hv, "{scheme:?}, K = {k}");
        }
    }
    let wide = SwarmParams {
        sigma: 400.0,
        ..SwarmParams::default()
    }
    .build()
    .unwrap();
    let ps = Particles::new(&wide, 5000, 1).unwrap();
    let mut rng = Pcg64::seed_from_u64(2);
    let mut u = ps.sample(&erg.m, &mut rng).unwrap();
    let mut hist = vec![0.0; np];
    ps.step(&mut u, &erg.a, &mut rng, &mut hist).unwrap();
    assert!(u.iter().all(|v| (0.0..npf).contains(v)));
    assert!((wide.h() * hist.iter().sum::<f64>() - 1.0).abs() < 1e-12);
}

/// `Particles::histogram` (the scalar call of the kernel's cell; the unit test
/// `cell_is_the_integer_form` tests the cell itself at other N_p) puts each position in the cell
/// of stop 34's integer form (the
/// truncation of v + ½ as `usize`, less N_p when it reaches N_p, clamped to N_p − 1), written out
/// here, for positions at and around every edge: the half-integer cell bounds, N_p and 2N_p, far
/// outside on both sides, ±∞ and NaN (a position the kernel never leaves outside [0, N_p), but the
/// method takes any).
#[test]
fn histogram_cells_are_the_integer_form_at_every_edge() {
    let (sw, _) = setup();
    let np = sw.n_p();
    let npf = np as f64;
    let ps = Particles::new(&sw, 1, 1).unwrap();
    let integer_cell = |v: f64| {
        let c = (v + 0.5) as usize;
        if c >= np {
            (c - np).min(np - 1)
        } else {
            c
        }
    };
    let below = |x: f64| f64::from_bits(x.to_bits() - 1);
    let mut u = vec![
        0.0,
        -0.0,
        0.49,
        0.5,
        below(0.5),
        npf - 0.5,
        below(npf - 0.5),
        below(npf),
        npf,
        1.5 * npf,
        2.0 * npf - 0.5,
        below(2.0 * npf - 0.5),
        2.0 * npf,
        1e300,
        -0.3,
        -1e300,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NAN,
        f64::MAX,
        i32::MAX as f64 + 7.0,
    ];
    u.extend((0..4 * np).map(|i| i as f64 * 0.25 + 0.125));
    let mut counts = vec![0u64; np];
    for &v in &u {
        counts[integer_cell(v)] += 1;
    }
    let scale = npf / u.len() as f64;
    let expected: Vec<f64> = counts.iter().map(|&c| c as f64 * scale).collect();
    let mut got = vec![0.0; np];
    ps.histogram(&u, &mut got);
    for (i, (g, e)) in got.iter().zip(&expected).enumerate() {
        assert_eq!(g.to_bits(), e.to_bits(), "cell {i}");
    }
    // one position at a time, so that a cell off by one is named
    for &v in &u {
        let mut h = vec![0.0; np];
        ps.histogram(&[v], &mut h);
        let c = h.iter().position(|&x| x > 0.0).unwrap();
        assert_eq!(c, integer_cell(v), "position {v:e}");
    }
}
