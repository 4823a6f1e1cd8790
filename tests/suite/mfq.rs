//! MFQ (Algorithm 1): same seed, same bits; converges to the exact projected Q̌; the trajectory
//! variant reports its covering time; bad settings are rejected.

use mfrl::exact::{pi, ProjectedMdp};
use mfrl::learn::mfq::{mfq, MfqSettings, Variant, Visit};
use mfrl::metrics::sup_distance;
use mfrl::model::cyber::Cyber;
use mfrl::model::Sampled;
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

/// Same seed, same bits; with a common noise a different seed gives a different table. (Without
/// noise the exploring-starts table does not depend on the seed at all: every target is taken from
/// the table at the start of the episode, so the shuffled order cannot matter.)
#[test]
fn same_seed_same_bits() {
    let noisy = mfrl::model::cyber::CyberParams {
        common_noise: Some(mfrl::model::cyber::CommonNoise {
            v_h: vec![0.3, 0.9],
            prob: vec![0.5, 0.5],
        }),
        ..Default::default()
    };
    let sim = Sampled::new(noisy.build().unwrap());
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
