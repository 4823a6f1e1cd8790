//! MFQ (Algorithm 1): same seed, same bits; converges to the exact projected Q̌; the trajectory
//! variant reports its covering time; bad settings are rejected.

use mfrl::exact::{pi, ProjectedMdp};
use mfrl::learn::mfq::{mfq, MfqSettings, Variant, Visit};
use mfrl::metrics::sup_distance;
use mfrl::model::cyber::Cyber;
use mfrl::model::{Sampled, Simulator};
use mfrl::simplex::SimplexGrid;

fn settings(episodes: usize, seed: u64, visit: Visit, variant: Variant) -> MfqSettings {
    MfqSettings {
        kappa: 0.75,
        episodes,
        seed,
        visit,
        variant,
    }
}

/// The cyber model with a common noise of two equally likely attack intensities.
fn noisy_cyber() -> Sampled<Cyber> {
    let p = mfrl::model::cyber::CyberParams {
        common_noise: Some(mfrl::model::cyber::CommonNoise {
            v_h: vec![0.3, 0.9],
            prob: vec![0.5, 0.5],
        }),
        ..Default::default()
    };
    Sampled::new(p.build().unwrap())
}

/// Same seed, same bits; with a common noise a different seed gives a different table. (Without
/// noise the exploring-starts table does not depend on the seed at all: every target is taken from
/// the table at the start of the episode, so the shuffled order cannot matter.)
#[test]
fn same_seed_same_bits() {
    let sim = noisy_cyber();
    let g = SimplexGrid::new(4, 4).unwrap();
    for visit in [
        Visit::ExploringStarts,
        Visit::Trajectory {
            epsilon: 0.2,
            restart: 30,
        },
    ] {
        let a = mfq(&sim, &g, &settings(50, 7, visit, Variant::Projected)).unwrap();
        let b = mfq(&sim, &g, &settings(50, 7, visit, Variant::Projected)).unwrap();
        let c = mfq(&sim, &g, &settings(50, 8, visit, Variant::Projected)).unwrap();
        assert!(a
            .q
            .iter()
            .zip(&b.q)
            .all(|(x, y)| x.to_bits() == y.to_bits()));
        assert!(
            a.q.iter()
                .zip(&c.q)
                .any(|(x, y)| x.to_bits() != y.to_bits()),
            "{visit:?}: the seed matters"
        );
    }
    let plain = Sampled::new(Cyber::default_model());
    let a = mfq(
        &plain,
        &g,
        &settings(50, 7, Visit::ExploringStarts, Variant::Projected),
    )
    .unwrap();
    let c = mfq(
        &plain,
        &g,
        &settings(50, 8, Visit::ExploringStarts, Variant::Projected),
    )
    .unwrap();
    assert!(a
        .q
        .iter()
        .zip(&c.q)
        .all(|(x, y)| x.to_bits() == y.to_bits()));
}

/// The exploring-starts table converges to Q̌ (policy iteration): ε at 4000 episodes is below a
/// quarter of ε at 250 (the rate of (11) is polynomial in N_epi).
#[test]
fn converges_to_the_projected_q() {
    let m = Cyber::default_model();
    let g = SimplexGrid::new(5, 4).unwrap();
    let mdp = ProjectedMdp::build(&m, g.clone()).unwrap();
    let q = mdp.q_table(&pi::policy_iteration(&mdp, 100).values);
    let sim = Sampled::new(m);
    let e1 = sup_distance(
        &mfq(
            &sim,
            &g,
            &settings(250, 1, Visit::ExploringStarts, Variant::Projected),
        )
        .unwrap()
        .q,
        &q,
    );
    let e2 = sup_distance(
        &mfq(
            &sim,
            &g,
            &settings(4000, 1, Visit::ExploringStarts, Variant::Projected),
        )
        .unwrap()
        .q,
        &q,
    );
    assert!(e2 < 0.25 * e1, "{e1} {e2}");
}

#[test]
fn trajectory_covering_time() {
    let sim = Sampled::new(Cyber::default_model());
    let g = SimplexGrid::new(3, 4).unwrap();
    let r = mfq(
        &sim,
        &g,
        &settings(
            300,
            2,
            Visit::Trajectory {
                epsilon: 0.5,
                restart: 20,
            },
            Variant::Projected,
        ),
    )
    .unwrap();
    let pairs = (g.size() * 16) as u64;
    assert_eq!(r.updates, 300 * pairs);
    let t = r.covering_time.expect("covered");
    assert!(t >= pairs && t <= r.updates);
    assert_eq!(r.unvisited, 0);
}

#[test]
fn bad_settings() {
    let sim = Sampled::new(Cyber::default_model());
    let g = SimplexGrid::new(3, 4).unwrap();
    for k in [0.5, 1.0, 0.3, f64::NAN] {
        let e = mfq(
            &sim,
            &g,
            &settings(10, 0, Visit::ExploringStarts, Variant::Projected).clone_with_kappa(k),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("kappa") && e.contains("(0.5, 1)"), "{e}");
    }
    assert!(mfq(
        &sim,
        &g,
        &settings(0, 0, Visit::ExploringStarts, Variant::Projected)
    )
    .is_err());
    assert!(mfq(
        &sim,
        &g,
        &settings(
            5,
            0,
            Visit::Trajectory {
                epsilon: 1.5,
                restart: 3
            },
            Variant::Projected
        )
    )
    .is_err());
}

trait WithKappa {
    fn clone_with_kappa(&self, k: f64) -> MfqSettings;
}
impl WithKappa for MfqSettings {
    fn clone_with_kappa(&self, k: f64) -> MfqSettings {
        MfqSettings {
            kappa: k,
            ..self.clone()
        }
    }
}

/// The interpolated variant converges to its own exact target, the Q of the semi-Lagrangian
/// problem on Š_5: Q(μ̌, ã) = f̃(μ̌, ã) + γ·I[W](Φ^ã(μ̌)) with W its fixed point (the reference's
/// interpolated policy iteration on Š_5, `InterpolatedPolicy`, an independent solver): ε at 4000
/// episodes is below a quarter of ε at 250; and it does not converge to the projected Q̌, which
/// differs from that target by more than 10× its final ε (so a variant that fell back to the
/// projected target fails).
#[test]
fn interpolated_variant_converges_to_its_exact_target() {
    use mfrl::exact::reference::InterpolatedPolicy;
    use mfrl::model::MeanFieldModel;
    let m = Cyber::default_model();
    let g = SimplexGrid::new(5, 4).unwrap();
    let w = InterpolatedPolicy::build(&m, 5, 200).unwrap();
    assert_eq!(w.status, mfrl::exact::Status::Converged);
    let nj = m.n_feedbacks();
    let mut next = vec![0.0; 4];
    let mut target = Vec::with_capacity(g.size() * nj);
    for i in 0..g.size() {
        let mu = g.point(i);
        for j in 0..nj {
            m.step(&mu, j, 0, &mut next);
            target.push(m.reward(&mu, j) + m.gamma() * g.interpolate(&w.values, &next));
        }
    }
    let mdp = ProjectedMdp::build(&m, g.clone()).unwrap();
    let projected = mdp.q_table(&pi::policy_iteration(&mdp, 100).values);
    let sim = Sampled::new(m);
    let run = |e| {
        mfq(
            &sim,
            &g,
            &settings(e, 1, Visit::ExploringStarts, Variant::Interpolated),
        )
        .unwrap()
        .q
    };
    let (q1, q2) = (run(250), run(4000));
    let (e1, e2) = (sup_distance(&q1, &target), sup_distance(&q2, &target));
    assert!(e2 < 0.25 * e1, "{e1} {e2}");
    let apart = sup_distance(&projected, &target);
    assert!(
        apart > 10.0 * e2,
        "projected Q̌ {apart} from the target, ε {e2}"
    );
}

/// A simulator that hides its outcomes (as a finite population's does): MFQ cannot tabulate it.
struct Opaque<S>(S);

impl<S: mfrl::model::Simulator> mfrl::model::Simulator for Opaque<S> {
    fn n_states(&self) -> usize {
        self.0.n_states()
    }
    fn n_actions(&self) -> usize {
        self.0.n_actions()
    }
    fn n_feedbacks(&self) -> usize {
        self.0.n_feedbacks()
    }
    fn gamma(&self) -> f64 {
        self.0.gamma()
    }
    fn sample_step(
        &self,
        mu: &[f64],
        feedback: usize,
        rng: &mut rand_pcg::Pcg64,
        out: &mut [f64],
    ) -> f64 {
        self.0.sample_step(mu, feedback, rng, out)
    }
}

/// Tabulated transitions (each (μ̌, ã, e) computed once) give the bits of the run that calls the
/// simulator at every update, for both visits and both targets, under a common noise of two and
/// three outcomes (a table indexed without the outcome, or a draw of e other than the simulator's,
/// gives other bits), on the built-in cyber model, models/sis.toml (a map) and a declared rates
/// model; a simulator that hides its outcomes is not tabulated.
#[test]
fn tabulated_mfq_has_the_bits_of_the_simulator_run() {
    use mfrl::learn::mfq::mfq_with;
    let cyber = noisy_cyber();
    let sis = Sampled::new(
        mfrl::model::declared::Declared::load(std::path::Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/models/sis.toml"
        )))
        .unwrap(),
    );
    // a declared `rates` model (the kind of models/cyber.toml) under a common noise of two outcomes
    let rates = Sampled::new(
        mfrl::model::declared::Declared::from_toml(
            r#"
name = "three"
states = ["A", "B", "C"]
gamma = 0.8
[noise]
prob = [0.3, 0.7]
z = [0.1, 0.9]
[actions]
A.u = [0.0, 1.0]
[dynamics]
kind = "rates"
dt = 0.2
scheme = "euler"
rate.A.B = "a.A.u * (z + mu.C)"
rate.B.C = "0.5 + z*mu.A"
rate.C.A = "0.4"
[reward]
cost = "mu.B + 0.3*a.A.u"
"#,
            "three",
        )
        .unwrap(),
    );
    let sims: [(&dyn mfrl::model::Simulator, usize, usize); 3] =
        [(&cyber, 4, 2), (&sis, 10, 3), (&rates, 8, 2)];
    for (sim, n, k) in sims {
        let g = SimplexGrid::new(n, sim.n_states()).unwrap();
        let pairs = (g.size() * sim.n_feedbacks()) as u64;
        for visit in [
            Visit::ExploringStarts,
            Visit::Trajectory {
                epsilon: 0.2,
                restart: 30,
            },
        ] {
            for variant in [Variant::Projected, Variant::Interpolated] {
                let s = settings(12, 5, visit, variant);
                let tab = mfq_with(sim, &g, &s, true).unwrap();
                let plain = mfq_with(sim, &g, &s, false).unwrap();
                assert!(tab.tabulated && !plain.tabulated);
                let bits = |q: &[f64]| q.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&tab.q), bits(&plain.q), "{visit:?} {variant:?}");
                assert_eq!(plain.evaluations, plain.updates);
                assert_eq!(tab.updates, plain.updates);
                // each (μ̌, ã, e) at most once; exploring starts meet every pair in each episode
                assert!(tab.evaluations <= pairs * k as u64, "{}", tab.evaluations);
                if visit == Visit::ExploringStarts {
                    assert!(tab.evaluations >= pairs, "{}", tab.evaluations);
                }
            }
        }
    }
    let opaque = Opaque(noisy_cyber());
    let g = SimplexGrid::new(4, 4).unwrap();
    let s = settings(3, 5, Visit::ExploringStarts, Variant::Projected);
    let r = mfq_with(&opaque, &g, &s, true).unwrap();
    assert!(!r.tabulated);
    assert_eq!(r.evaluations, r.updates);
    assert_eq!(
        r.q,
        mfq_with(&cyber, &g, &s, true).unwrap().q,
        "the opaque simulator samples as the model does"
    );
}

/// MFQ refuses, naming `grid.n`, a grid whose tables need more than half the memory available:
/// the table Q̌ (8 bytes a pair), the visit order or counts (4 a pair), max_ã Q̌ (8 a point) and
/// the points (8·d a point), B = 12·|Š|·|Ã| + 8·|Š|·(d + 1). With B + T (T the transitions' table:
/// 8·(d + 1) + 1 bytes per (μ̌, ã, e)) over half the memory it runs untabulated, the same bits.
#[test]
fn mfq_refuses_a_grid_beyond_memory_and_tabulates_only_what_fits() {
    use mfrl::learn::mfq::mfq_with;
    use mfrl::resources::with_memory_limit;
    let sim = noisy_cyber();
    let g = SimplexGrid::new(5, 4).unwrap();
    let (np, pairs, d, k) = (g.size() as u64, g.size() as u64 * 16, 4u64, 2u64);
    let b = 12 * pairs + 8 * np * (d + 1);
    let t = pairs * k * (8 * (d + 1) + 1);
    let s = settings(2, 1, Visit::ExploringStarts, Variant::Projected);
    let err = with_memory_limit(2 * b - 1, || mfq_with(&sim, &g, &s, true)).unwrap_err();
    assert!(err.to_string().contains("grid.n"), "{err}");
    let plain = with_memory_limit(2 * b, || mfq_with(&sim, &g, &s, true)).unwrap();
    assert!(!plain.tabulated);
    let short = with_memory_limit(2 * (b + t) - 1, || mfq_with(&sim, &g, &s, true)).unwrap();
    assert!(!short.tabulated);
    let tab = with_memory_limit(2 * (b + t), || mfq_with(&sim, &g, &s, true)).unwrap();
    assert!(tab.tabulated);
    assert_eq!(tab.q, plain.q);
}

/// The learning curve is thinned to at most 256 points: with E episodes it keeps the end of
/// episode t (calls (t + 1)·|Š|·|Ã|) where t + 1 is a multiple of ⌈E/256⌉, and the last episode's
/// end; for both visits (exploring starts: the sup change of max Q̌; trajectory: the fraction of
/// pairs visited, nondecreasing, ending at 1 − unvisited/pairs).
#[test]
fn the_learning_curve_keeps_every_thin_th_episode_and_the_last() {
    let sim = Sampled::new(Cyber::default_model());
    let g = SimplexGrid::new(1, 4).unwrap();
    let pairs = (g.size() * 16) as u64;
    for visit in [
        Visit::ExploringStarts,
        Visit::Trajectory {
            epsilon: 0.5,
            restart: 7,
        },
    ] {
        for episodes in [10usize, 601] {
            let r = mfq(&sim, &g, &settings(episodes, 3, visit, Variant::Projected)).unwrap();
            let thin = episodes.div_ceil(256).max(1);
            let want: Vec<u64> = (0..episodes)
                .filter(|t| (t + 1) % thin == 0 || t + 1 == episodes)
                .map(|t| (t as u64 + 1) * pairs)
                .collect();
            let calls: Vec<u64> = r.curve.iter().map(|c| c.calls).collect();
            assert_eq!(calls, want, "{visit:?}, {episodes} episodes");
            assert!(calls.len() <= 256);
            if let Visit::Trajectory { .. } = visit {
                assert!(r.curve.windows(2).all(|w| w[0].value <= w[1].value));
                let last = r.curve.last().unwrap().value;
                assert_eq!(last, 1.0 - r.unvisited as f64 / pairs as f64);
            } else {
                assert!(r.curve.iter().all(|c| c.value >= 0.0));
            }
        }
    }
    // exploring starts: the point at the end of episode t is sup over Š of |max Q̌_t − max Q̌_{t−1}|,
    // Q̌_t from a run of t episodes (the same seed draws the same first t episodes; Q̌_0 = 0)
    let sim = noisy_cyber();
    let g = SimplexGrid::new(3, 4).unwrap();
    let run = |e: usize| {
        mfq(
            &sim,
            &g,
            &settings(e, 9, Visit::ExploringStarts, Variant::Projected),
        )
    };
    let curve = run(5).unwrap().curve;
    let vmax = |q: &[f64]| -> Vec<f64> {
        q.chunks(16)
            .map(|r| r.iter().cloned().fold(f64::NEG_INFINITY, f64::max))
            .collect()
    };
    let mut before = vec![0.0; g.size()];
    for t in 1..=5 {
        let now = vmax(&run(t).unwrap().q);
        let want = now
            .iter()
            .zip(&before)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert_eq!(curve[t - 1].value, want, "episode {t}");
        assert!(want > 0.0);
        before = now;
    }
}

/// The learner's budget sets MFQ's episodes (⌊budget / (|Š|·|Ã|)⌋) and the call's seed replaces
/// the settings' one: `learn_with_result` gives the bits of `mfq` run with those two, and not those
/// of the settings it was built with (one episode, seed 1). Under a common noise the seed matters
/// (see `same_seed_same_bits`), and the episodes differ (3 against 1).
#[test]
fn the_learner_runs_the_budgets_episodes_with_the_calls_seed() {
    use mfrl::learn::mfq::MfqLearner;
    let sim = noisy_cyber();
    let g = SimplexGrid::new(4, 4).unwrap();
    let pairs = (g.size() * sim.n_feedbacks()) as u64;
    let built = settings(1, 1, Visit::ExploringStarts, Variant::Projected);
    let learner = MfqLearner::new(4, built).unwrap();
    let (learned, r) = learner.learn_with_result(&sim, 3 * pairs + 5, 29).unwrap();
    let direct = mfq(
        &sim,
        &g,
        &settings(3, 29, Visit::ExploringStarts, Variant::Projected),
    )
    .unwrap();
    assert_eq!(r.episodes, 3);
    assert_eq!(r.updates, 3 * pairs);
    let table = learned.q_table.unwrap().values;
    assert_eq!(table.len(), direct.q.len());
    for (a, b) in table.iter().zip(&direct.q) {
        assert_eq!(a.to_bits(), b.to_bits());
    }
    // and the two settings left out give other tables: the test can tell them apart
    let other_seed = mfq(
        &sim,
        &g,
        &settings(3, 1, Visit::ExploringStarts, Variant::Projected),
    )
    .unwrap();
    assert_ne!(other_seed.q, direct.q);
    let other_episodes = mfq(
        &sim,
        &g,
        &settings(1, 29, Visit::ExploringStarts, Variant::Projected),
    )
    .unwrap();
    assert_ne!(other_episodes.q, direct.q);
}

/// Where |Ã| is not a power of two (three actions in one state, |Ã| = 3: MFQ then splits a pair's
/// index into (μ̌, ã) by a division, not a shift) the exploring-starts table converges to Q̌
/// (policy iteration on the same grid) as on cyber: ε at 4000 episodes is below a quarter of ε at
/// 250, and below 1e-3 of Q̌'s size (measured: 1.4e-2 and 1.2e-4, |Q̌| = 0.67). A pair split the wrong way updates other entries, and the
/// table does not approach Q̌.
#[test]
fn converges_to_the_projected_q_when_the_feedbacks_are_not_a_power_of_two() {
    use mfrl::model::declared::Declared;
    let m = Declared::from_toml(
        r#"
name = "three-actions"
states = ["A", "B"]
gamma = 0.7
[actions]
A.u = [0.0, 0.5, 1.0]
[dynamics]
kind = "rates"
dt = 0.2
scheme = "euler"
rate.A.B = "0.1 + a.A.u * mu.B"
rate.B.A = "0.3 + 0.5 * mu.A"
[reward]
cost = "mu.B + 0.2 * a.A.u * mu.A"
"#,
        "three-actions",
    )
    .unwrap();
    let g = SimplexGrid::new(8, 2).unwrap();
    let mdp = ProjectedMdp::build(&m, g.clone()).unwrap();
    let sim = Sampled::new(m);
    assert_eq!(sim.n_feedbacks(), 3);
    let q = mdp.q_table(&pi::policy_iteration(&mdp, 100).values);
    let size = q.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let run = |e| {
        mfq(
            &sim,
            &g,
            &settings(e, 1, Visit::ExploringStarts, Variant::Projected),
        )
        .unwrap()
        .q
    };
    let (e1, e2) = (sup_distance(&run(250), &q), sup_distance(&run(4000), &q));
    println!("ε {e1:e} at 250 episodes, {e2:e} at 4000; |Q̌| {size}");
    assert!(e2 < 0.25 * e1 && e2 < 1e-3 * size, "{e1} {e2} (|Q̌| {size})");
}

/// The trajectory visit is the loop its docs describe: an implementation of that description
/// written here, drawing from the stream seeded by `seed` in the documented order (the start point;
/// at each step a restart draw every `restart` steps after the first, the ε draw, the explored
/// feedback, then the simulator's draw of the common noise), gives the same table bit for bit,
/// the same covering time and the same count of unvisited pairs. A restart at another step, an ε
/// test the wrong way, a greedy choice from another row, or a step from another point draws or
/// updates differently and changes the table. The second run sets ε to the stream's first ε draw
/// u: the test is strict (u < ε explores, so that P(explore) = ε exactly for draws on the 2⁻⁵³
/// lattice of [0, 1)), and a draw equal to ε exploits. Both targets: the projected one, max over
/// the row of Proj μ', and the interpolated one, Σ_k w_k max_ã' Q̌(μ̌_k, ã') over the barycentric
/// weights of μ' (summed in the weights' order). The learning curve is the fraction of pairs
/// visited after each episode's worth of updates, and the rate is updates over seconds.
#[test]
fn the_trajectory_visit_is_the_documented_loop() {
    use mfrl::bellman::greedy_row;
    use rand::{Rng, SeedableRng};
    let sim = noisy_cyber();
    let g = SimplexGrid::new(3, 4).unwrap();
    let (restart, episodes, seed, kappa) = (7usize, 30usize, 11u64, 0.75);
    let (np, nj, d) = (g.size(), sim.n_feedbacks(), sim.n_states());
    let pts = g.points_flat();
    let documented = |eps: f64, variant: Variant| {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
        let (mut q, mut visits) = (vec![0.0f64; np * nj], vec![0u32; np * nj]);
        let mut out = vec![0.0; d];
        let mut cover = None;
        let mut curve = Vec::new();
        let mut i = rng.random_range(0..np);
        for step in 0..episodes * np * nj {
            if step > 0 && step % restart == 0 {
                i = rng.random_range(0..np);
            }
            let j = if rng.random::<f64>() < eps {
                rng.random_range(0..nj)
            } else {
                greedy_row(&q[i * nj..(i + 1) * nj]).0
            };
            let p = i * nj + j;
            let f = sim.sample_step(&pts[i * d..(i + 1) * d], j, &mut rng, &mut out);
            let next = g.project_rank(&out);
            let row_max = |r: usize| greedy_row(&q[r * nj..(r + 1) * nj]).1;
            let tv = match variant {
                Variant::Projected => row_max(next),
                Variant::Interpolated => {
                    let mut w = Vec::new();
                    g.interpolate_into(&out, &mut w);
                    w.iter().map(|&(r, x)| x * row_max(r)).sum()
                }
            };
            let target = f + sim.gamma() * tv;
            let alpha = (1.0 + visits[p] as f64).powf(-kappa);
            visits[p] += 1;
            if cover.is_none() && visits.iter().all(|&v| v > 0) {
                cover = Some(step as u64 + 1);
            }
            q[p] = (1.0 - alpha) * q[p] + alpha * target;
            i = next;
            if (step + 1) % (np * nj) == 0 {
                // an episode's worth of updates: the fraction of pairs visited so far
                let unseen = visits.iter().filter(|&&v| v == 0).count();
                curve.push((step as u64 + 1, 1.0 - unseen as f64 / (np * nj) as f64));
            }
        }
        let unvisited = visits.iter().filter(|&&v| v == 0).count();
        (q, cover, unvisited, curve)
    };
    let run = |eps: f64, variant: Variant| {
        let visit = Visit::Trajectory {
            epsilon: eps,
            restart,
        };
        let s = MfqSettings {
            kappa,
            ..settings(episodes, seed, visit, variant)
        };
        mfq(&sim, &g, &s).unwrap()
    };
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    for variant in [Variant::Projected, Variant::Interpolated] {
        let got = run(0.5, variant);
        let (q, cover, unvisited, curve) = documented(0.5, variant);
        assert_eq!(bits(&got.q), bits(&q), "{variant:?}");
        // the curve: every episode's point (30 episodes, under the 256 kept), in bits
        let points: Vec<(u64, u64)> = got
            .curve
            .iter()
            .map(|c| (c.calls, c.value.to_bits()))
            .collect();
        let want: Vec<(u64, u64)> = curve.iter().map(|&(c, v)| (c, v.to_bits())).collect();
        assert_eq!(points, want);
        let rate = got.updates as f64 / got.seconds.max(1e-12);
        assert_eq!(got.updates_per_second.to_bits(), rate.to_bits());
        assert!(cover.is_some(), "the test's run must cover every pair");
        assert_eq!(got.covering_time, cover);
        assert_eq!((got.unvisited, unvisited), (0, 0));
    }
    // ε = the first ε draw of the stream (after the start point's draw)
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let _start = rng.random_range(0..np);
    let u: f64 = rng.random();
    let got = run(u, Variant::Projected);
    let (q, cover, unvisited, _) = documented(u, Variant::Projected);
    assert_eq!(bits(&got.q), bits(&q), "ε = the first draw {u}");
    assert_eq!((got.covering_time, got.unvisited), (cover, unvisited));
}

/// The greedy feedback of a learned table (`mfq::greedy`, what `TablePolicy` plays): at μ the
/// projected reading takes the first maximiser of the row of Proj μ, the interpolated one the
/// first maximiser over ã of Σ_k w_k Q̌(μ̌_k, ã) with μ's barycentric weights; both computed here
/// from their definitions, on a random table at 200 random points of the simplex, where the two
/// readings disagree at some points (so neither can pass for the other).
#[test]
fn the_greedy_feedback_of_a_table_reads_it_as_documented() {
    use mfrl::learn::mfq::greedy;
    use rand::{Rng, SeedableRng};
    let g = SimplexGrid::new(4, 3).unwrap();
    let nj = 5;
    let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
    let q: Vec<f64> = (0..g.size() * nj).map(|_| rng.random::<f64>()).collect();
    let first_max =
        |v: &dyn Fn(usize) -> f64| (0..nj).fold(0, |b, j| if v(j) > v(b) { j } else { b });
    let mut disagree = 0;
    for _ in 0..200 {
        let mut mu: Vec<f64> = (0..3).map(|_| -rng.random::<f64>().ln()).collect();
        let s: f64 = mu.iter().sum();
        mu.iter_mut().for_each(|x| *x /= s);
        let i = g.project_rank(&mu);
        let proj = first_max(&|j| q[i * nj + j]);
        assert_eq!(greedy(&q, nj, &g, Variant::Projected, &mu), proj, "{mu:?}");
        let mut w = Vec::new();
        g.interpolate_into(&mu, &mut w);
        let interp = first_max(&|j| w.iter().map(|&(r, x)| x * q[r * nj + j]).sum::<f64>());
        assert_eq!(
            greedy(&q, nj, &g, Variant::Interpolated, &mu),
            interp,
            "{mu:?}"
        );
        disagree += usize::from(proj != interp);
    }
    assert!(
        disagree > 0,
        "the two readings agree everywhere: the test cannot tell them apart"
    );
}

/// The learner's budget, for the harness: one episode (|Š|·|Ã| Q-updates) is the least it accepts
/// (a budget of exactly one episode runs, one call fewer is refused with an error naming `budget`
/// and the least), and its own budget is its settings' episodes times |Š|·|Ã|.
#[test]
fn the_learners_budget_is_its_episodes_of_every_pair() {
    use mfrl::learn::mfq::MfqLearner;
    use mfrl::learn::{Env, Learner};
    let sim = noisy_cyber();
    let g = SimplexGrid::new(3, 4).unwrap();
    let pairs = (g.size() * sim.n_feedbacks()) as u64;
    let learner = MfqLearner::new(
        3,
        settings(7, 1, Visit::ExploringStarts, Variant::Projected),
    )
    .unwrap();
    assert_eq!(learner.min_budget(Env::Finite(&sim)), pairs);
    assert_eq!(learner.budget(Env::Finite(&sim)), Some(7 * pairs));
    let (_, r) = learner.learn_with_result(&sim, pairs, 2).unwrap();
    assert_eq!((r.episodes, r.updates), (1, pairs));
    let e = match learner.learn_with_result(&sim, pairs - 1, 2) {
        Err(e) => e.to_string(),
        Ok(_) => panic!("a budget under one episode was accepted"),
    };
    assert!(
        e.contains("budget") && e.contains(&format!("≥ {pairs}")),
        "{e}"
    );
}

/// MFQ as data (`MfqSpec` and its registry entries): no settings resolve to the defaults on the
/// grid and given ones override them; ε outside [0, 1] and a restart period of 0 are refused with
/// an error naming the setting, whatever the visit, and the ends ε = 0, ε = 1, restart = 1 are
/// accepted; the three entries are `mfq`, `mfq-projected` and `mfq-interpolated`, each builds its
/// learner, and a fixed entry refuses the other target, naming the setting, where `mfq` takes
/// both.
#[test]
fn mfq_as_data_resolves_checks_and_builds() {
    use mfrl::learn::mfq::{entries, MfqSpec, VisitName};
    use mfrl::learn::registry::LearnerContext;
    use serde_json::{json, Map, Value};
    let obj = |v: Value| match v {
        Value::Object(m) => m,
        _ => unreachable!("an object literal"),
    };
    assert_eq!(
        MfqSpec::resolve(6, &Map::new()).unwrap(),
        MfqSpec::defaults(6, Variant::Projected)
    );
    let given = obj(json!({"epsilon": 0.1, "visit": "trajectory", "restart": 9}));
    let s = MfqSpec::resolve(6, &given).unwrap();
    assert_eq!(
        (s.grid, s.epsilon, s.visit, s.restart),
        (6, 0.1, VisitName::Trajectory, 9)
    );
    let cases = [
        (1.5, 5, Some("epsilon")),
        (-0.1, 5, Some("epsilon")),
        (0.3, 0, Some("restart")),
        (0.0, 1, None),
        (1.0, 1, None),
    ];
    for (epsilon, restart, bad) in cases {
        for visit in [VisitName::ExploringStarts, VisitName::Trajectory] {
            let spec = MfqSpec {
                epsilon,
                restart,
                visit,
                ..MfqSpec::defaults(4, Variant::Projected)
            };
            match (spec.check(), bad) {
                (Ok(()), None) => {}
                (Err(e), Some(name)) => assert!(e.to_string().contains(name), "{e}"),
                (r, b) => {
                    panic!("ε {epsilon}, restart {restart}: {r:?}; expected an error on {b:?}")
                }
            }
        }
    }
    let es = entries();
    let names: Vec<&str> = es.iter().map(|e| e.name.as_str()).collect();
    assert_eq!(names, ["mfq", "mfq-projected", "mfq-interpolated"]);
    let ctx = LearnerContext::default();
    for e in &es {
        for v in ["projected", "interpolated"] {
            let other = e.name != "mfq" && e.name != format!("mfq-{v}");
            match e.build(&obj(json!({ "variant": v })), &ctx) {
                Ok(l) => {
                    assert!(!other, "{} took variant {v}", e.name);
                    assert_eq!(l.name(), format!("mfq-{v}"));
                }
                Err(err) => {
                    assert!(other, "{}: {err}", e.name);
                    let want = format!("variant of learner {}", e.name);
                    assert!(err.to_string().contains(&want), "{err}");
                }
            }
        }
    }
}
