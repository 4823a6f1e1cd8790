//! The finite population: the multinomial step has the law of N agents moving one by one (a
//! seeded χ² goodness-of-fit test against the exact law, for both), J^N approaches J, the same
//! seed gives the same bits on any number of threads, and bad input is refused by name.

use std::process::Command;

use mfrl::model::cyber::CyberParams;
use mfrl::model::declared::Declared;
use mfrl::model::{ConstantPolicy, MeanFieldModel};
use mfrl::population::{evaluate, multinomial_into, Population, PopulationSettings};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

/// The exact law of Σ_x Binomial(c_x, p_x) by convolution.
fn law_of_sum(counts: &[u64], p: &[f64]) -> Vec<f64> {
    let mut law = vec![1.0];
    for (&c, &q) in counts.iter().zip(p) {
        let c = c as usize;
        let mut b = vec![0.0; c + 1];
        if q <= 0.0 || q >= 1.0 {
            // a point mass (0 · ln 0 would be NaN below)
            b[if q <= 0.0 { 0 } else { c }] = 1.0;
        }
        for (k, bk) in b.iter_mut().enumerate().filter(|_| q > 0.0 && q < 1.0) {
            let lc: f64 = (1..=c).map(|i| (i as f64).ln()).sum::<f64>()
                - (1..=k).map(|i| (i as f64).ln()).sum::<f64>()
                - (1..=c - k).map(|i| (i as f64).ln()).sum::<f64>();
            *bk = (lc + k as f64 * q.ln() + (c - k) as f64 * (1.0 - q).ln()).exp();
        }
        let mut next = vec![0.0; law.len() + c];
        for (i, a) in law.iter().enumerate() {
            for (k, bk) in b.iter().enumerate() {
                next[i + k] += a * bk;
            }
        }
        law = next;
    }
    law
}

/// Pearson's χ² of `hist` (K draws) against `law`, cells with expected count < 5 pooled; returns
/// (statistic, degrees of freedom).
fn chi2(hist: &[u64], law: &[f64], draws: f64) -> (f64, usize) {
    let (mut stat, mut cells) = (0.0, 0usize);
    let (mut o, mut e) = (0.0, 0.0);
    for (h, p) in hist.iter().zip(law) {
        o += *h as f64;
        e += p * draws;
        if e >= 5.0 {
            stat += (o - e).powi(2) / e;
            cells += 1;
            o = 0.0;
            e = 0.0;
        }
    }
    assert!(
        e.is_finite() && stat.is_finite(),
        "the law must be a probability vector"
    );
    if e > 0.0 {
        stat += (o - e).powi(2) / e;
        cells += 1;
    } else {
        assert!(o == 0.0, "draws where the law has no mass");
    }
    (stat, cells.saturating_sub(1))
}

/// The 0.999 quantile of χ²(k) (Wilson–Hilferty, accurate to a few percent for k ≥ 3).
fn chi2_999(k: usize) -> f64 {
    let k = k as f64;
    let z = 3.090;
    k * (1.0 - 2.0 / (9.0 * k) + z * (2.0 / (9.0 * k)).sqrt()).powi(3)
}

/// The count arriving in each state after one step from counts c = (6, 5, 4, 5) of the cyber model
/// (feedback 9, at the empirical distribution): the multinomial route and a literal simulation of
/// the 20 agents one by one, 20 000 draws each from fixed seeds, against the exact law (a sum of
/// binomials, computed by convolution). The threshold is the 0.999 quantile of χ²: a correct
/// sampler exceeds it with probability 0.001 for a random seed, and the seeds are fixed, so the test
/// is deterministic; a sampler with a wrong conditional probability gives χ² in the thousands.
#[test]
fn multinomial_steps_have_the_law_of_agents_moving_one_by_one() {
    let m = CyberParams::default().build().unwrap();
    let counts = [6u64, 5, 4, 5];
    let n = 20u64;
    let mu: Vec<f64> = counts.iter().map(|&c| c as f64 / n as f64).collect();
    let mut k = vec![0.0; 16];
    assert!(m.agent_kernel(&mu, 9, 0, &mut k));
    // the kernel is the model's step: μP = Φ(μ)
    let mut phi = vec![0.0; 4];
    m.step(&mu, 9, 0, &mut phi);
    for y in 0..4 {
        let mp: f64 = (0..4).map(|x| mu[x] * k[x * 4 + y]).sum();
        assert!((mp - phi[y]).abs() < 1e-15, "μP ≠ Φ(μ) at {y}");
    }
    let pop = Population::new(&m, n).unwrap();
    let draws = 20_000usize;
    let mut rng = Pcg64::seed_from_u64(11);
    let mut agent_rng = Pcg64::seed_from_u64(12);
    let mut hist_multi = vec![vec![0u64; 21]; 4];
    let mut hist_agents = vec![vec![0u64; 21]; 4];
    let mut out = vec![0u64; 4];
    for _ in 0..draws {
        pop.step(&counts, 9, 0, &mut rng, &mut out);
        assert_eq!(out.iter().sum::<u64>(), n);
        for y in 0..4 {
            hist_multi[y][out[y] as usize] += 1;
        }
        let mut lit = [0u64; 4];
        for x in 0..4 {
            for _ in 0..counts[x] {
                let u: f64 = agent_rng.random();
                let mut acc = 0.0;
                let mut to = 3;
                for y in 0..4 {
                    acc += k[x * 4 + y];
                    if u < acc {
                        to = y;
                        break;
                    }
                }
                lit[to] += 1;
            }
        }
        for y in 0..4 {
            hist_agents[y][lit[y] as usize] += 1;
        }
    }
    for y in 0..4 {
        let col: Vec<f64> = (0..4).map(|x| k[x * 4 + y]).collect();
        let law = law_of_sum(&counts, &col);
        for (what, h) in [("multinomial", &hist_multi[y]), ("agents", &hist_agents[y])] {
            let (s, df) = chi2(h, &law, draws as f64);
            assert!(df >= 1);
            assert!(
                s < chi2_999(df.max(3)),
                "{what}, state {y}: χ² = {s:.1} on {df} df"
            );
        }
    }
    // a sampler that forgets to condition on the mass left is caught by the same test
    let mut wrong = vec![vec![0u64; 21]; 4];
    let mut rng = Pcg64::seed_from_u64(13);
    for _ in 0..draws {
        let mut o = [0u64; 4];
        for x in 0..4 {
            let row = &k[x * 4..x * 4 + 4];
            let mut left = counts[x];
            for y in 0..3 {
                let b = rand_distr::Binomial::new(left, row[y].clamp(0.0, 1.0)).unwrap();
                let kk = rand_distr::Distribution::sample(&b, &mut rng);
                o[y] += kk;
                left -= kk;
            }
            o[3] += left;
        }
        for y in 0..4 {
            wrong[y][o[y] as usize] += 1;
        }
    }
    let worst = (0..4)
        .map(|y| {
            let col: Vec<f64> = (0..4).map(|x| k[x * 4 + y]).collect();
            let (s, df) = chi2(&wrong[y], &law_of_sum(&counts, &col), draws as f64);
            s / chi2_999(df.max(3))
        })
        .fold(0.0, f64::max);
    assert!(
        worst > 1.0,
        "the wrong sampler passed every state (χ²/threshold ≤ {worst:.2})"
    );
    // and multinomial_into keeps the count at any size
    let mut big = vec![0u64; 4];
    multinomial_into(1 << 50, &k[..4], &mut Pcg64::seed_from_u64(1), &mut big);
    assert_eq!(big.iter().sum::<u64>(), 1 << 50);
}

/// J^N → J on the cyber model under a constant feedback (smooth dynamics): at N = 10⁵ the mean
/// field's value lies in the 95% interval of J^N − J's mean, the spread of J^N falls like N^(−½)
/// (a fitted slope whose interval contains −½), and sup_t E‖μ^N − μ‖₁ falls with N.
#[test]
fn the_population_approaches_the_mean_field() {
    let m = CyberParams::default().build().unwrap();
    let s = PopulationSettings {
        agents: vec![100, 1000, 10_000, 100_000],
        paths: 100,
        horizon: 10.0,
        seed: 3,
    };
    let init = [0.25; 4];
    let rep = evaluate(&m, &ConstantPolicy(5), &init, &s, &[], &mut |_| Ok(())).unwrap();
    let last = rep.rows.last().unwrap();
    assert!(
        last.error_ci95[0] <= 0.0 && 0.0 <= last.error_ci95[1],
        "J^N − J at N = 10⁵: {} {:?}",
        last.error,
        last.error_ci95
    );
    let sp = rep.spread_slope.unwrap();
    let ci = sp.interval().unwrap();
    assert!(ci[0] <= -0.5 && -0.5 <= ci[1], "spread slope {sp:?}");
    for w in rep.rows.windows(2) {
        assert!(
            w[1].flow_l1 < w[0].flow_l1,
            "flow distance does not fall: {:?}",
            rep.rows
        );
    }
}

/// Under a common noise (cyber's v_H ∈ {0.3, 0.9}, each with probability ½, drawn once per step
/// for every agent) J^N and J are driven by the same noise path: at N = 10⁶ the spread of J^N − J
/// over paths is below a twentieth of J^N's own spread (with independent noise it would be about
/// √2 times it), while J's Monte-Carlo error over the paths is positive; and J's mean over the
/// paths is within 4 standard errors of E J computed exactly over the 2¹⁰ leaves of the noise tree
/// (a plain recursion here, apart from the crate).
#[test]
fn agents_and_mean_field_share_the_common_noise() {
    use mfrl::model::cyber::CommonNoise;
    let m = CyberParams {
        common_noise: Some(CommonNoise {
            v_h: vec![0.3, 0.9],
            prob: vec![0.5, 0.5],
        }),
        ..CyberParams::default()
    }
    .build()
    .unwrap();
    let s = PopulationSettings {
        agents: vec![1_000_000],
        paths: 200,
        horizon: 2.0,
        seed: 5,
    };
    let init = [0.25; 4];
    let pol = ConstantPolicy(5);
    let rep = evaluate(&m, &pol, &init, &s, &[], &mut |_| Ok(())).unwrap();
    let row = &rep.rows[0];
    let own = row.std_error * (s.paths as f64).sqrt();
    assert!(rep.mean_field_std_error > 0.0);
    assert!(
        row.spread < 0.05 * own,
        "spread of J^N − J {} against J^N's {own}",
        row.spread
    );
    // E J over the noise tree: 10 steps of Δt = 0.2
    fn expect(m: &mfrl::model::cyber::Cyber, mu: &[f64], j: usize, steps: usize) -> f64 {
        if steps == 0 {
            return 0.0;
        }
        let mut next = vec![0.0; 4];
        let mut v = m.reward(mu, j);
        for (e, p) in m.noise_probs().iter().enumerate() {
            m.step(mu, j, e, &mut next);
            v += m.gamma() * p * expect(m, &next, j, steps - 1);
        }
        v
    }
    let exact = expect(&m, &init, 5, 10);
    assert!(
        (rep.mean_field_value - exact).abs() < 4.0 * rep.mean_field_std_error,
        "J over paths {} ± {} vs E J = {exact}",
        rep.mean_field_value,
        rep.mean_field_std_error
    );
}

/// Same seed, same bits, on one thread and on two (each path has its own seed).
#[test]
fn same_seed_same_bits_on_any_number_of_threads() {
    let m = CyberParams::default().build().unwrap();
    let s = PopulationSettings {
        agents: vec![50, 5000],
        paths: 16,
        horizon: 4.0,
        seed: 9,
    };
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                evaluate(
                    &m,
                    &ConstantPolicy(3),
                    &[0.1, 0.2, 0.3, 0.4],
                    &s,
                    &[],
                    &mut |_| Ok(()),
                )
                .unwrap()
            })
    };
    let (a, b) = (run(1), run(2));
    assert_eq!(a.mean_field_value.to_bits(), b.mean_field_value.to_bits());
    for (x, y) in a.rows.iter().zip(&b.rows) {
        assert_eq!(
            (x.value.to_bits(), x.flow_l1.to_bits()),
            (y.value.to_bits(), y.flow_l1.to_bits())
        );
    }
}

/// A `map` model has no agents; N = 0 and N beyond 2⁵⁰ are refused by name.
#[test]
fn population_bad_input() {
    let sis = Declared::load(std::path::Path::new("models/sis.toml")).unwrap();
    let e = Population::new(&sis, 100).err().unwrap().to_string();
    assert!(e.contains("map"), "{e}");
    let m = CyberParams::default().build().unwrap();
    assert!(Population::new(&m, 0)
        .err()
        .unwrap()
        .to_string()
        .contains("agents"));
    assert!(Population::new(&m, (1 << 50) + 1)
        .err()
        .unwrap()
        .to_string()
        .contains("agents"));
    // a kernel model has agents
    let sys = Declared::load(std::path::Path::new("models/systemic.toml")).unwrap();
    assert!(Population::new(&sys, 100).is_ok());
    let cli = |args: &[&str]| {
        let o = Command::new(env!("CARGO_BIN_EXE_mfrl"))
            .args(args)
            .output()
            .unwrap();
        (
            o.status.code().unwrap_or(-1),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    for (args, needle) in [
        (
            vec!["population", "--model", "cyber", "--agents", "0"],
            "agents",
        ),
        (
            vec!["population", "--model", "cyber", "--agents", "10,x"],
            "agents",
        ),
        (
            vec!["population", "--model", "cyber", "--paths", "0"],
            "paths",
        ),
        (vec!["population", "--model-file", "models/sis.toml"], "map"),
        (
            vec!["population", "--model", "cyber", "--policy", "constant:99"],
            "policy",
        ),
        (
            vec!["population", "--model", "cyber", "--horizon", "-1"],
            "horizon",
        ),
    ] {
        let (code, err) = cli(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(
            err.contains(needle) && !err.contains("panicked"),
            "{args:?}: {err}"
        );
    }
}

/// `mfrl population --json`: the contract's fields, and `--out` resumes (a rerun reuses the rows).
#[test]
fn population_contract_and_resume() {
    let dir = std::env::temp_dir().join(format!("mfrl-pop-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let args = [
        "population",
        "--model",
        "cyber",
        "--policy",
        "constant:0",
        "--agents",
        "10,100,1000",
        "--paths",
        "20",
        "--horizon",
        "2",
        "--json",
        "--out",
    ];
    let run = || {
        let o = Command::new(env!("CARGO_BIN_EXE_mfrl"))
            .args(args)
            .arg(&dir)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap()
    };
    let a = run();
    assert!(a["mean_field_value"].as_f64().unwrap() < 0.0);
    let rows = a["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 3);
    for r in rows {
        for f in ["agents", "value", "std_error", "error", "flow_l1"] {
            assert!(r[f].is_number(), "{f}: {r}");
        }
        assert_eq!(r["ci95"].as_array().unwrap().len(), 2);
    }
    assert!(a["bias_slope"]["value"].is_number() && a["spread_slope"]["value"].is_number());
    for f in ["rows.jsonl", "population.csv", "population.svg", "run.json"] {
        assert!(dir.join(f).exists(), "{f}");
    }
    let b = run();
    assert_eq!(
        a["rows"], b["rows"],
        "the rerun reuses the rows (their seconds included)"
    );
    let text = std::fs::read_to_string(dir.join("rows.jsonl")).unwrap();
    assert_eq!(text.lines().count(), 3);
    // a kill in the middle of the last line: that N is recomputed, the others reused, same bits
    let lines: Vec<&str> = text.lines().collect();
    let cut = format!(
        "{}\n{}\n{}",
        lines[0],
        lines[1],
        &lines[2][..lines[2].len() / 2]
    );
    std::fs::write(dir.join("rows.jsonl"), cut).unwrap();
    let c = run();
    assert_eq!(a["rows"][0], c["rows"][0]);
    assert_eq!(a["rows"][2]["value"], c["rows"][2]["value"]);
    assert_eq!(
        std::fs::read_to_string(dir.join("rows.jsonl"))
            .unwrap()
            .lines()
            .count(),
        3
    );
    // a malformed line in the middle is an error naming the file and the line, exit 2
    let text = std::fs::read_to_string(dir.join("rows.jsonl")).unwrap();
    std::fs::write(dir.join("rows.jsonl"), format!("{{oops\n{text}")).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_mfrl"))
        .args(args)
        .arg(&dir)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("rows.jsonl") && err.contains("line 1"),
        "{err}"
    );
}

/// A learner trains on agents through the same `Simulator` trait: MFQ on 10⁶ agents learns the
/// same table as MFQ on the mean field, bit for bit (measured; at the points of Š_4 the N·μ̌ agents
/// are exact counts, so f̃ is the same, and the projection on Š_4 absorbs the O(10⁻³) fluctuation
/// of the next distribution), and on 10 agents a clearly worse one (measured 0.35 against 0.18:
/// the empirical distribution of 10 agents is a noisy observation).
#[test]
fn mfq_trains_on_agents() {
    use mfrl::exact::{pi, ProjectedMdp};
    use mfrl::learn::mfq::{mfq, MfqSettings, Variant, Visit};
    use mfrl::metrics::sup_distance;
    use mfrl::model::Sampled;
    use mfrl::population::PopulationSimulator;
    use mfrl::simplex::SimplexGrid;
    let m = CyberParams::default().build().unwrap();
    let grid = SimplexGrid::new(4, 4).unwrap();
    let mdp = ProjectedMdp::build(&m, grid.clone()).unwrap();
    let exact = mdp.q_table(&pi::policy_iteration(&mdp, 100).values);
    let s = MfqSettings {
        kappa: 0.75,
        episodes: 300,
        seed: 1,
        visit: Visit::ExploringStarts,
        variant: Variant::Projected,
    };
    let eps = |q: &[f64]| sup_distance(q, &exact);
    let mf = eps(&mfq(&Sampled::new(&m), &grid, &s).unwrap().q);
    let big = eps(
        &mfq(&PopulationSimulator::new(&m, 1_000_000).unwrap(), &grid, &s)
            .unwrap()
            .q,
    );
    let small = eps(&mfq(&PopulationSimulator::new(&m, 10).unwrap(), &grid, &s)
        .unwrap()
        .q);
    assert!(
        big.to_bits() == mf.to_bits() && small > 1.25 * big,
        "mean field {mf}, 10⁶ agents {big}, 10 agents {small}"
    );
}

/// Every model with agents: the kernel's rows are probability vectors and μP^{ã,e}(μ) = Φ^{ã,e}(μ)
/// (its own step) at random points, for every feedback and noise outcome — cyber (Euler and
/// expm), a random model, a declared kernel model and a declared rates model. A kernel that is not
/// the model's would move the agents by other dynamics than the mean field they approximate.
#[test]
fn every_agent_kernel_is_its_models_step() {
    use mfrl::model::cyber::Scheme;
    use mfrl::model::random::RandomModel;
    let expm = CyberParams {
        scheme: Scheme::Expm,
        ..CyberParams::default()
    }
    .build()
    .unwrap();
    let models: Vec<(&str, Box<dyn MeanFieldModel>)> = vec![
        ("cyber", Box::new(CyberParams::default().build().unwrap())),
        ("cyber expm", Box::new(expm)),
        (
            "random",
            Box::new(RandomModel::new(7, 4, 0.8, true).unwrap()),
        ),
        (
            "systemic",
            Box::new(Declared::load(std::path::Path::new("models/systemic.toml")).unwrap()),
        ),
        (
            "seirs",
            Box::new(Declared::load(std::path::Path::new("models/seirs.toml")).unwrap()),
        ),
    ];
    let mut rng = Pcg64::seed_from_u64(5);
    for (name, m) in &models {
        let d = m.n_states();
        let mut k = vec![0.0; d * d];
        let mut phi = vec![0.0; d];
        for _ in 0..20 {
            let raw: Vec<f64> = (0..d).map(|_| rng.random::<f64>()).collect();
            let s: f64 = raw.iter().sum();
            let mu: Vec<f64> = raw.iter().map(|x| x / s).collect();
            for j in 0..m.n_feedbacks() {
                for e in 0..m.noise_probs().len() {
                    assert!(m.agent_kernel(&mu, j, e, &mut k), "{name}");
                    m.step(&mu, j, e, &mut phi);
                    for x in 0..d {
                        let row = &k[x * d..(x + 1) * d];
                        assert!(
                            row.iter().all(|p| *p >= -1e-15),
                            "{name}: negative entry {row:?}"
                        );
                        assert!(
                            (row.iter().sum::<f64>() - 1.0).abs() < 1e-13,
                            "{name}: row {row:?}"
                        );
                    }
                    for y in 0..d {
                        let mp: f64 = (0..d).map(|x| mu[x] * k[x * d + y]).sum();
                        assert!(
                            (mp - phi[y]).abs() < 1e-13,
                            "{name}: μP {mp} ≠ Φ {} at {y}",
                            phi[y]
                        );
                    }
                }
            }
        }
    }
}

/// The initial counts are N agents whatever μ is within the input check's tolerance of the
/// simplex (a μ summing to 1 + 1e-10 must not give N + 1 agents), and the nearest ones.
#[test]
fn initial_counts_sum_to_n() {
    use mfrl::population::counts_of;
    assert_eq!(counts_of(&[0.25; 4], 10), vec![3, 3, 2, 2]);
    for n in [1u64, 7, 10_000_000, 1 << 50] {
        for mu in [[0.5 + 1e-10, 0.5], [0.5 - 1e-10, 0.5], [1.0, 0.0]] {
            let c = counts_of(&mu, n);
            assert_eq!(c.iter().sum::<u64>(), n, "{mu:?} at N = {n}: {c:?}");
            for (ci, m) in c.iter().zip(mu) {
                assert!(
                    (*ci as f64 - m * n as f64).abs() <= 1.0 + 1e-9 * n as f64,
                    "{c:?}"
                );
            }
        }
    }
}

/// The harness trains on N agents when asked and scores on the mean field: the seed result says
/// it was trained on N; with 10 agents MFQ's table is not the one it learns on the mean field (the
/// agents' noise moves it), and a model with no agents (a `map` model), or a continuous learner on
/// a model whose relaxed view has none, is refused by name. `bench-learners --population` runs both beside each other.
#[test]
fn harness_trains_on_agents_and_scores_on_the_mean_field() {
    use mfrl::eval::{EvalSettings, Harness, Problem};
    let m = CyberParams::default().build().unwrap();
    let eval = EvalSettings {
        reference: mfrl::exact::reference::ReferenceSettings {
            fine_grid: 16,
            sample_grid: 4,
            sample_random: 20,
            ..Default::default()
        },
        gap_sample: 5,
        ..EvalSettings::default()
    };
    let h = Harness::new(
        Problem::Finite {
            name: "cyber".into(),
            model: &m,
        },
        &eval,
    )
    .unwrap();
    use mfrl::learn::registry::{LearnerContext, LearnerSpec, Registry};
    let (registry, ctx) = (
        Registry::builtin(),
        LearnerContext {
            grid: 4,
            ..Default::default()
        },
    );
    let l = registry
        .build(&LearnerSpec::named("mfq-interpolated"), &ctx)
        .unwrap();
    let mf = h
        .measure_seed_on(l.as_ref(), 35 * 16 * 20, 0, None)
        .unwrap();
    let ten = h
        .measure_seed_on(l.as_ref(), 35 * 16 * 20, 0, Some(10))
        .unwrap();
    assert_eq!((mf.agents, ten.agents), (None, Some(10)));
    assert_ne!(
        mf.q_error.unwrap().to_bits(),
        ten.q_error.unwrap().to_bits()
    );
    // both are scored against the same reference, on the mean field
    assert_eq!(mf.reference_bound.to_bits(), ten.reference_bound.to_bits());
    // DDPG trains on the relaxed view's agents here; a kernel model without a relaxed view has
    // none, and a `map` model has no agents at all
    let ddpg = registry.build(&LearnerSpec::named("ddpg"), &ctx).unwrap();
    assert!(h.supports_agents(ddpg.as_ref()));
    let systemic = Declared::load(std::path::Path::new("models/systemic.toml")).unwrap();
    let hk = Harness::new(
        Problem::Finite {
            name: "systemic".into(),
            model: &systemic,
        },
        &eval,
    )
    .unwrap();
    assert!(hk.supports_agents(l.as_ref()) && !hk.supports_agents(ddpg.as_ref()));
    let e = hk
        .measure_seed_on(ddpg.as_ref(), 100, 0, Some(10))
        .unwrap_err()
        .to_string();
    assert!(e.contains("N agents"), "{e}");
    let sis = Declared::load(std::path::Path::new("models/sis.toml")).unwrap();
    let hs = Harness::new(
        Problem::Finite {
            name: "sis".into(),
            model: &sis,
        },
        &eval,
    )
    .unwrap();
    assert!(!hs.supports_agents(l.as_ref()));
}

/// `bench-learners --population`: rows per N beside the mean field's for the tabular learner and
/// for DDPG (on the relaxed cyber agents and the swarm's particles), a bad size refused (exit 2)
/// before anything runs.
#[test]
fn bench_learners_population_contract() {
    let dir = std::env::temp_dir().join(format!("mfrl-blpop-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let run = |extra: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_mfrl"))
            .args([
                "bench-learners",
                "--suite",
                "quick",
                "--learners",
                "mfq-interpolated,ddpg",
                // the quick suite's models before the LQ ones (LQ's flow has no agents)
                "--models",
                "cyber,cyber-noise,random-1,random-2-noise,swarm-16",
                "--seeds",
                "1",
                "--budget",
                "20000",
                "--json",
                "--out",
            ])
            .arg(&dir)
            .args(extra)
            .output()
            .unwrap()
    };
    let bad = run(&["--population", "0"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("agents"));
    // more particles than the swarm allows: refused by the swarm, before anything is written
    let bad = run(&["--population", "17179869185"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("agents"));
    assert!(!dir.exists());
    let o = run(&["--population", "50"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let rows = v["rows"].as_array().unwrap();
    let cyber: Vec<&serde_json::Value> = rows
        .iter()
        .filter(|r| r["model"] == "cyber" && r["learner"] == "mfq-interpolated")
        .collect();
    let agents: Vec<&serde_json::Value> = cyber.iter().map(|r| &r["agents"]).collect();
    assert!(agents.contains(&&serde_json::Value::Null) && agents.contains(&&serde_json::json!(50)));
    assert!(rows
        .iter()
        .any(|r| r["model"] == "swarm-16" && r["learner"] == "ddpg" && r["agents"] == 50));
    assert!(rows
        .iter()
        .any(|r| r["model"] == "cyber" && r["learner"] == "ddpg" && r["agents"] == 50));
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(md.contains("| trained on |") && md.contains("N = 50"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// The relaxed view's agents (DDPG on N agents): the kernel's rows are probability vectors and
/// μP^{a,e}(μ) = Φ^{a,e}(μ) for random intensities a ∈ [0,1]^S (cyber, Euler and expm; a random
/// model with noise); the simulator returns multiples of 1/N and the relaxed reward at the
/// empirical distribution.
#[test]
fn relaxed_agent_kernels_are_their_models_relaxed_step() {
    use mfrl::model::{ContinuousSimulator, RelaxedModel};
    use mfrl::population::RelaxedPopulationSimulator;
    let expm = CyberParams {
        scheme: mfrl::model::cyber::Scheme::Expm,
        ..CyberParams::default()
    }
    .build()
    .unwrap();
    let models: Vec<Box<dyn MeanFieldModel>> = vec![
        Box::new(CyberParams::default().build().unwrap()),
        Box::new(expm),
        Box::new(mfrl::model::random::RandomModel::new(3, 4, 0.8, true).unwrap()),
    ];
    let mut rng = Pcg64::seed_from_u64(8);
    for m in &models {
        let d = m.n_states();
        let rel: &dyn RelaxedModel = m.relaxed().unwrap();
        for _ in 0..50 {
            let mu = mfrl::simplex::uniform_simplex(d, &mut rng);
            let a: Vec<f64> = (0..d).map(|_| rng.random::<f64>()).collect();
            for e in 0..m.noise_probs().len() {
                let mut k = vec![0.0; d * d];
                assert!(rel.agent_kernel_relaxed(&mu, &a, e, &mut k));
                let mut phi = vec![0.0; d];
                rel.step_relaxed(&mu, &a, e, &mut phi);
                for y in 0..d {
                    let next: f64 = (0..d).map(|x| mu[x] * k[x * d + y]).sum();
                    assert!((next - phi[y]).abs() < 1e-13, "{next} against {}", phi[y]);
                }
                for x in 0..d {
                    let row = &k[x * d..(x + 1) * d];
                    assert!(row.iter().all(|&p| p >= -1e-15));
                    assert!((row.iter().sum::<f64>() - 1.0).abs() < 1e-13);
                }
            }
        }
        let sim = RelaxedPopulationSimulator::new(m.as_ref(), 40).unwrap();
        let m0 = sim.sample_initial(&mut rng);
        let a = vec![0.5; d];
        let mut out = vec![0.0; d];
        let r = sim.sample_step(&m0, &a, &mut rng, &mut out);
        assert_eq!(r.to_bits(), rel.reward_relaxed(&m0, &a).to_bits());
        for v in m0.iter().chain(&out) {
            assert!((v * 40.0 - (v * 40.0).round()).abs() < 1e-9);
        }
    }
    let sis = Declared::load(std::path::Path::new("models/sis.toml")).unwrap();
    assert!(RelaxedPopulationSimulator::new(&sis, 10).is_err());
}

/// `fit_power` on known data: errors exactly 0.04·N⁻¹ give b = −1 to the grid's refinement and an
/// interval around it; c·N^(−½) gives −½ and an interval without −1; a point within its noise of
/// 0 (where a log–log fit of |e| would dive) leaves the interval containing −1; fewer than three
/// points, or a zero standard error, give no fit.
#[test]
fn fit_power_recovers_known_rates() {
    use mfrl::population::{fit_power, fit_slope};
    let ns = [64.0, 128.0, 256.0, 512.0, 1024.0];
    let pts = |b: f64| -> Vec<(f64, f64, f64)> {
        ns.iter()
            .map(|&n: &f64| (n, 0.04 * n.powf(b), 2e-6))
            .collect()
    };
    let one = fit_power(&pts(-1.0)).unwrap();
    assert!((one.value + 1.0).abs() < 1e-6, "{one:?}");
    let c = one.interval().unwrap();
    assert!(c[0] <= -1.0 && -1.0 <= c[1] && c[1] - c[0] < 0.1, "{c:?}");
    let half = fit_power(&pts(-0.5)).unwrap();
    assert!((half.value + 0.5).abs() < 1e-6);
    assert!(half.interval().unwrap()[0] > -1.0);
    // the largest N's error at 1e-7 with a standard error of 2e-5: noise, not a rate
    let mut noisy: Vec<(f64, f64, f64)> = ns.iter().map(|&n: &f64| (n, 0.04 / n, 2e-5)).collect();
    noisy[4].1 = 1e-7;
    let w = fit_power(&noisy).unwrap();
    let c = w.interval().unwrap();
    assert!(c[0] <= -1.0 && -1.0 <= c[1], "{w:?}");
    let ll: Vec<(f64, f64)> = noisy.iter().map(|p| (p.0, p.1.abs())).collect();
    assert!(fit_slope(&ll).unwrap().value < -1.5);
    assert!(fit_power(&noisy[..2]).is_none());
    noisy[0].2 = 0.0;
    assert!(fit_power(&noisy).is_none());
}
