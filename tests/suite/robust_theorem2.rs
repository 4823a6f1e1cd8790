//! The robust Theorem 2 check (proofs/robust.md R9): the robust reference certified by the robust
//! operator's residual (checked against the primal transport LP), the robust Q̌ of robust value
//! iteration behind ε, the robust constants, and radius 0 as the nominal check bit for bit.

use super::common::{light_sup, quick_reference};

use mfrl::exact::reference::Reference;
use mfrl::exact::robust::{worst_case_lp, Ambiguity};
use mfrl::exact::{pi, ProjectedMdp};
use mfrl::learn::robust_mfq::{RobustMfqLearner, RobustMfqSettings};
use mfrl::learn::Learned;
use mfrl::model::cyber::Cyber;
use mfrl::model::MeanFieldModel;
use mfrl::theory::checks::{
    learn_on, theorem2, theorem2_with, CheckSettings, Context, StepId, Verdict,
};

fn ball(r: f64) -> Ambiguity {
    Ambiguity::from_values(&[0.3, 0.6, 0.9], r, 1.0).unwrap()
}

fn settings(n: usize) -> CheckSettings {
    CheckSettings {
        n,
        reference: quick_reference(),
        sample_random: 40,
        sup: light_sup(),
        ..CheckSettings::default()
    }
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// Robust MFQ's table on Š_n for the ball (10⁵ updates: the tests below overwrite its values).
fn robust_learned(m: &Cyber, n: usize, a: &Ambiguity) -> Learned {
    let l = RobustMfqLearner::new(
        n,
        RobustMfqSettings {
            ambiguity: Some(a.clone()),
            w: 0.7,
            coverage_passes: 1,
            updates: 100_000,
            projection: Default::default(),
        },
    )
    .unwrap();
    learn_on(m, &l, 100_000, 0).unwrap()
}

/// Radius 0 is the nominal check: the same Q̌ (policy iteration's), the same reference, the same
/// constants, to the bit, and no robust section in the report.
#[test]
fn robust_check_at_radius_zero_is_the_nominal_check() {
    let m = super::robust::noisy_cyber();
    let s = settings(4);
    let nominal = Context::build(&m, &s).unwrap();
    let zero = Context::build_with(&m, &s, Some(&ball(0.0))).unwrap();
    assert!(zero.robust.is_none());
    assert_eq!(bits(&nominal.q_exact), bits(&zero.q_exact));
    assert_eq!(bits(&nominal.q_ref_grid), bits(&zero.q_ref_grid));
    assert_eq!(bits(&nominal.q_ref_sample), bits(&zero.q_ref_sample));
    assert_eq!(
        serde_json::to_string(&nominal.constants).unwrap(),
        serde_json::to_string(&zero.constants).unwrap()
    );
    assert_eq!(
        nominal.reference.certificate.bound.to_bits(),
        zero.reference.certificate.bound.to_bits()
    );
}

/// The robust reference's W is certified against the robust operator: its residual, recomputed at
/// every point of the sample grid with W taken by the primal transport LP (clarabel, apart from
/// the dual the reference uses), is at most the certificate's searched residual; under the
/// nominal operator the same W has a residual over a hundred times larger (so a certificate taken
/// with the expectation would be wrong); and the robust value is below the nominal reference's
/// (the worst law in the ball is no better than p̂) by more than both bounds somewhere.
#[test]
fn robust_reference_is_certified_by_the_robust_operator() {
    let m = super::robust::noisy_cyber();
    let a = ball(0.3);
    let s = quick_reference();
    let r = Reference::build_with(&m, &s, Some(&a)).unwrap();
    let nom = Reference::build(&m, &s).unwrap();
    let c = &r.certificate;
    assert!(c.bound.is_finite(), "{c:?}");
    let (cost, budget) = (a.cost(), a.budget());
    let grid = mfrl::simplex::SimplexGrid::new(s.sample_grid, m.n_states()).unwrap();
    let (mut lp_worst, mut nominal_worst, mut gap) = (0.0f64, 0.0f64, 0.0f64);
    let mut out = [0.0; 4];
    for i in 0..grid.size() {
        let mu = grid.point(i);
        let w = r.value(&mu).0;
        let mut best = f64::NEG_INFINITY;
        let mut best_nominal = f64::NEG_INFINITY;
        for j in 0..m.n_feedbacks() {
            let v: Vec<f64> = (0..3)
                .map(|e| {
                    m.step(&mu, j, e, &mut out);
                    r.value(&out).0
                })
                .collect();
            let lp = worst_case_lp(m.noise_probs(), &v, &cost, budget, 1e-10).unwrap();
            best = best.max(m.reward(&mu, j) + m.gamma() * lp.value);
            let ev: f64 = m.noise_probs().iter().zip(&v).map(|(p, x)| p * x).sum();
            best_nominal = best_nominal.max(m.reward(&mu, j) + m.gamma() * ev);
        }
        lp_worst = lp_worst.max((best - w).abs());
        nominal_worst = nominal_worst.max((best_nominal - w).abs());
        let (vn, _) = nom.value(&mu);
        assert!(
            w <= vn + c.bound + nom.certificate.bound,
            "{mu:?}: robust {w} above nominal {vn}"
        );
        gap = gap.max(vn - w - c.bound - nom.certificate.bound);
    }
    // at the certificate's worst point (off the fine grid), the LP gives the same residual
    let mut at = |mu: &[f64]| {
        let best = (0..m.n_feedbacks())
            .map(|j| {
                let v: Vec<f64> = (0..3)
                    .map(|e| {
                        m.step(mu, j, e, &mut out);
                        r.value(&out).0
                    })
                    .collect();
                let lp = worst_case_lp(m.noise_probs(), &v, &cost, budget, 1e-10).unwrap();
                m.reward(mu, j) + m.gamma() * lp.value
            })
            .fold(f64::NEG_INFINITY, f64::max);
        (best - r.value(mu).0).abs()
    };
    let worst = at(&c.worst_point);
    assert!(
        (worst - c.residual).abs() < 1e-8 && c.residual > 1e-6,
        "at the worst point: LP {worst:e} vs certified {:e}",
        c.residual
    );
    // the LP's own tolerance (1e-10 on its objective) on top of the dual's residual
    assert!(
        lp_worst <= c.residual + 1e-8,
        "LP residual {lp_worst:e} vs certified {:e}",
        c.residual
    );
    assert!(
        nominal_worst > 10.0 * c.residual,
        "nominal residual {nominal_worst:e}"
    );
    assert!(gap > 1e-3, "the robust value is the nominal one ({gap:e})");
}

/// The robust check on the noisy cyber model at radius 0.1 on Š_16: ε is measured against robust
/// value iteration's Q̌ (a table equal to it has ε within that solve's certified stop, while the
/// nominal Q̌ of policy iteration, fed as a learner's table, fails step 1 at that ε), the
/// constants are the ball's (L_Φ^B = 1.00958 above the nominal L_Φ = 1.00675), and with every
/// constant certified the theorem is informative (ε' = 0.93 below the trivial bound 1.236) and
/// certified by the branch-and-bound, as steps 1 and 2 are. About 5 s (the branch-and-bound).
#[test]
fn robust_theorem2_measures_against_the_robust_q() {
    let m = super::robust::noisy_cyber();
    let a = ball(0.1);
    let n = 16;
    let ctx = Context::build_with(&m, &settings(n), Some(&a)).unwrap();
    let info = ctx.robust.clone().expect("a robust context");
    assert_eq!(info.radius, 0.1);
    assert!(info.exact_q_error < 1e-9, "{info:?}");
    assert!(
        ctx.constants.l_phi.value > info.l_phi_nominal + 1e-6 && ctx.constants.l_phi.certified(),
        "{:?} vs {}",
        ctx.constants.l_phi,
        info.l_phi_nominal
    );
    assert!(ctx.constants.all_certified(), "{:?}", ctx.constants);
    let mut learned = robust_learned(&m, n, &a);
    learned.q_table.as_mut().unwrap().values = ctx.q_exact.clone();
    let exact = theorem2(&ctx, &learned).unwrap();
    assert!(exact.eps <= info.exact_q_error, "ε = {}", exact.eps);
    assert!(exact.robust.is_some());
    assert!(
        exact.informative && exact.verdict == Verdict::Certified,
        "{exact}"
    );
    for id in [StepId::Step1, StepId::Step2] {
        assert_eq!(exact.step(id).verdict, Verdict::Certified, "{exact}");
    }
    assert!(exact.step(StepId::Step3).holds, "{exact}");
    // the nominal projected Q̌, where a learner of the nominal problem would converge
    let mdp = ProjectedMdp::build(&m, ctx.grid.clone()).unwrap();
    let nominal = pi::policy_iteration(&mdp, 10_000);
    learned.q_table.as_mut().unwrap().values = mdp.q_table(&nominal.values);
    let bad = theorem2_with(&ctx, &learned, Some(exact.eps)).unwrap();
    let s1 = bad.step(StepId::Step1);
    assert!(!s1.holds && s1.lhs > 1e-3, "{s1:?}");
}

/// A sweep with a radius axis: each point with m > 0 is the robust check (its Q̌ is robust value
/// iteration's on the point's ball, its ε_S part uses L_Φ^B, its policy gap is null), radius 0 is
/// the nominal check, the keys and the report tell the radii apart, and bad radii are refused by
/// name (a negative one; one on a random model, whose noise has no values for a ground metric).
#[test]
fn sweep_radius_axis() {
    use mfrl::learn::registry::Registry;
    use mfrl::sweep::{run, SweepConfig};
    let text = r#"
certify_grid_max = 0
[sweep]
n = [6]
gamma = [0.5]
kappa = []
episodes = []
variant = []
noise = [true]
noise_v_h = [0.3, 0.6, 0.9]
seeds = [0]
sample_random = 5
taus = [1.0]
learner = "robust-mfq"
radius = [0.0, 0.3]
gap_sample = 2
[sweep.settings]
updates = [100000]
[reference]
fine_grid = 8
sample_grid = 3
sample_random = 10
"#;
    let cfg: SweepConfig = toml::from_str(text).unwrap();
    cfg.check().unwrap();
    let pts = cfg.points();
    assert_eq!(pts.len(), 2);
    assert!(pts.iter().any(|p| p.key().ends_with("radius=0")));
    assert!(pts.iter().any(|p| p.key().ends_with("radius=0.3")));
    let dir = std::env::temp_dir().join(format!("mfrl-robust-sweep-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    run(&cfg, &Registry::builtin(), &dir, (1, 1), false).unwrap();
    let rows = mfrl::sweep::read_rows(&dir).unwrap();
    let row = |r: f64| {
        rows.iter()
            .find(|x| x.point.radius == Some(r))
            .expect("a row per radius")
    };
    let (nominal, robust) = (row(0.0), row(0.3));
    assert!(nominal.policy_gap.is_some() && robust.policy_gap.is_none());
    assert!(
        robust.eps_prime - robust.eps > nominal.eps_prime - nominal.eps + 1e-6,
        "ε_S parts {} and {}",
        robust.eps_prime - robust.eps,
        nominal.eps_prime - nominal.eps
    );
    // the robust row is the robust check at its point: the context on the point's ball, the
    // learner given that ball (without it, robust MFQ learns the nominal target: another ε)
    let p = pts.iter().find(|p| p.radius == Some(0.3)).unwrap();
    let model = p.model(&cfg, None).unwrap();
    let a = p.ambiguity(&model).unwrap().expect("a ball");
    assert_eq!(a, ball(0.3));
    let ctx = Context::build_with(&model, &mfrl::sweep::check_settings(&cfg, p), Some(&a)).unwrap();
    let learned = |amb: Option<Ambiguity>| {
        let lctx = mfrl::learn::registry::LearnerContext {
            ambiguity: amb,
            ..p.context()
        };
        let l = Registry::builtin().build_tabular(&p.spec(), &lctx).unwrap();
        learn_on(&model, l.as_ref(), 100_000, 0).unwrap()
    };
    let t2 = theorem2(&ctx, &learned(Some(a.clone()))).unwrap();
    assert!(t2.robust.is_some());
    assert_eq!(robust.eps.to_bits(), t2.eps.to_bits());
    assert_eq!(robust.lhs.to_bits(), t2.lhs.to_bits());
    let other = theorem2(&ctx, &learned(None)).unwrap();
    // on Š_6 the ball changes Q̌ by 0.020 (on Š_3 not at all: every outcome projects to the same
    // grid point, so W is the expectation), so the learner's ball shows in ε
    let mdp = ProjectedMdp::build(&model, ctx.grid.clone()).unwrap();
    let q_n = mdp.q_table(&pi::policy_iteration(&mdp, 10_000).values);
    assert!(mfrl::metrics::sup_distance(&q_n, &ctx.q_exact) > 1e-2);
    assert!(
        (other.eps - t2.eps).abs() > 1e-4,
        "{} vs {}",
        other.eps,
        t2.eps
    );
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(report.contains("cyber (radius 0.3)"), "{report}");
    let _ = std::fs::remove_dir_all(&dir);
    let mut bad = cfg.clone();
    bad.sweep.radius = vec![-0.1];
    assert!(bad
        .check()
        .unwrap_err()
        .to_string()
        .contains("sweep.radius"));
    let mut bad = cfg.clone();
    bad.sweep.models = vec!["random:1:3".into()];
    bad.sweep.radius = vec![0.3];
    let e = bad.check().unwrap_err().to_string();
    assert!(e.contains("sweep.radius"), "{e}");
}

/// `mfrl reference --radius`: the robust reference, its projected values robust value
/// iteration's (those `solve --radius` prints, to its stop), its ball in the report, its
/// values below the nominal reference's (the worst law in the ball is no better than p̂), and on
/// both the projected gap the projected value less the reference's.
#[test]
fn reference_cli_takes_the_ball() {
    let run = |args: &[&str]| -> serde_json::Value {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_mfrl"))
            .args(args)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        serde_json::from_slice(&o.stdout).unwrap()
    };
    let f = ["--model-file", "models/sis-robust.toml", "--grid", "12"];
    let r = run(&[&["reference"], &f[..], &["--radius", "0.25", "--json"]].concat());
    let s = run(&[&["solve"], &f[..], &["--radius", "0.25", "--json"]].concat());
    let n = run(&[&["reference"], &f[..], &["--json"]].concat());
    assert_eq!(r["ball"]["radius"], 0.25);
    assert!(n.get("ball").is_none());
    let pts = r["points"].as_array().unwrap();
    for (k, p) in pts.iter().enumerate() {
        let pv = p["projected_value"].as_f64().unwrap();
        let sv = s["points"][k]["value"].as_f64().unwrap();
        assert!((pv - sv).abs() < 1e-10, "{pv} vs solve's {sv}");
        let (v, b) = (p["value"].as_f64().unwrap(), p["bound"].as_f64().unwrap());
        let (vn, bn) = (
            n["points"][k]["value"].as_f64().unwrap(),
            n["points"][k]["bound"].as_f64().unwrap(),
        );
        assert!(v <= vn + b + bn, "robust {v} above nominal {vn}");
        // the gap printed is the projected value less the reference's, on both (JSON keeps the
        // floats' bits)
        for (q, w) in [(p, v), (&n["points"][k], vn)] {
            let (qv, gap) = (
                q["projected_value"].as_f64().unwrap(),
                q["projected_gap"].as_f64().unwrap(),
            );
            assert_eq!(gap, qv - w, "{q}");
        }
    }
    // at the interior start the ball costs more than both bounds
    let gap = n["points"][0]["value"].as_f64().unwrap() - pts[0]["value"].as_f64().unwrap();
    assert!(gap > 0.02, "{gap}");
}

/// A rollout evaluates a policy under one noise law: the robust reference refuses it by name.
#[test]
fn robust_reference_refuses_the_rollout_method() {
    let m = super::robust::noisy_cyber();
    let s = mfrl::exact::reference::ReferenceSettings {
        method: mfrl::exact::reference::ReferenceMethod::Rollout,
        ..quick_reference()
    };
    let e = Reference::build_with(&m, &s, Some(&ball(0.1)))
        .err()
        .expect("refused");
    assert!(e.to_string().contains("reference.method"), "{e}");
}

/// The robust fine grid's W solves its interpolated problem W(μ̌) = max_ã f̃(μ̌, ã) + γ 𝒲(I[W] ∘
/// Φ^{ã,·}(μ̌)), checked by a residual recomputed here with the primal transport LP (clarabel,
/// apart from the dual the candidate uses) and the grid's interpolation of the model's step. The
/// LP's value is within 2e-12·spread + 8ε|W| of the exact one (examples/transport_lp_accuracy.rs),
/// so with |W| < 1 here the recomputed residual is within 2e-12 of the true one. After one sweep
/// of value iteration the residual is far from that (measured 0.122), and `stop_bound` is it over
/// 1 − γ (measured: the same bits); at the certified stop (γ/(1−γ)‖V_{k+1} − V_k‖∞ ≤ 1e-10,
/// Converged) the residual is at most (1 − γ)/γ·1e-10 (measured 1.20e-11 against 1.49e-11) and
/// the stop bound is it over 1 − γ (measured 4e-16 apart). On noisy cyber (three outcomes), the
/// ball of radius 0.3, Š_4.
#[test]
fn the_robust_candidate_solves_its_interpolated_problem() {
    use mfrl::exact::reference::InterpolatedPolicy;
    use mfrl::exact::robust::WorstCase;
    use mfrl::exact::Status;
    use mfrl::simplex::SimplexGrid;
    let m = super::robust::noisy_cyber();
    let a = ball(0.3);
    let (cost, budget) = (a.cost(), a.budget());
    let n = 4;
    let grid = SimplexGrid::new(n, 4).unwrap();
    let g = m.gamma();
    let residual = |values: &[f64]| {
        let mut out = [0.0; 4];
        let mut res = 0.0f64;
        for i in 0..grid.size() {
            let mu = grid.point(i);
            let best = (0..m.n_feedbacks())
                .map(|j| {
                    let v: Vec<f64> = (0..3)
                        .map(|e| {
                            m.step(&mu, j, e, &mut out);
                            grid.interpolate(values, &out)
                        })
                        .collect();
                    let lp = worst_case_lp(m.noise_probs(), &v, &cost, budget, 1e-12).unwrap();
                    m.reward(&mu, j) + g * lp.value
                })
                .fold(f64::NEG_INFINITY, f64::max);
            res = res.max((best - values[i]).abs());
        }
        res
    };
    let build = |max_iter| {
        let worst = WorstCase::new(m.noise_probs(), &a).unwrap();
        InterpolatedPolicy::build_robust(&m, n, worst, 1e-10, max_iter).unwrap()
    };
    let w1 = build(1);
    assert_eq!(w1.status, Status::MaxIterations);
    let r1 = residual(&w1.values);
    assert!(r1 > 1e-2, "{r1:e}");
    let lp = 2e-12;
    assert!(w1.values.iter().all(|v| v.abs() < 1.0));
    assert!(
        (w1.stop_bound - r1 / (1.0 - g)).abs() <= lp / (1.0 - g),
        "{} vs {}",
        w1.stop_bound,
        r1 / (1.0 - g)
    );
    let w = build(100_000);
    assert_eq!(w.status, Status::Converged);
    let r = residual(&w.values);
    assert!(w.values.iter().all(|v| v.abs() < 1.0));
    assert!(r <= 1e-10 * (1.0 - g) / g + lp, "{r:e}");
    assert!(
        (w.stop_bound - r / (1.0 - g)).abs() <= lp / (1.0 - g),
        "{} vs {}",
        w.stop_bound,
        r / (1.0 - g)
    );
}

/// The robust reference's two value iterations stop at the tolerance its docs give,
/// 1e-12·(1 + C_f/(1−γ)): the fine grid's (`Reference::build_with`) and the projected grid's of its
/// report (`reference_report_of`), each the same bits as the iteration run here with that
/// tolerance, and the fine grid's stop bound below it. The test's edge is checked too: half the
/// tolerance, or twice it, gives other bits (the stop moves by several sweeps). Noisy cyber, the
/// ball of radius 0.3, a fine grid Š_6 and a projected grid Š_8.
#[test]
fn the_robust_reference_iterates_to_its_documented_tolerance() {
    use mfrl::exact::reference::{
        reference_report_of, InterpolatedPolicy, ReferenceSettings, ROBUST_MAX_SWEEPS,
    };
    use mfrl::exact::robust::{robust_value_iteration, RobustMdp, WorstCase};
    use mfrl::exact::Status;
    use mfrl::model::cyber::CYBER_INITS;
    use mfrl::simplex::SimplexGrid;
    let m = super::robust::noisy_cyber();
    let a = ball(0.3);
    let g = m.gamma();
    let tol = 1e-12 * (1.0 + m.reward_bound() / (1.0 - g));
    let s = ReferenceSettings {
        fine_grid: 6,
        sample_grid: 2,
        sample_random: 4,
        sup: light_sup(),
        ..quick_reference()
    };
    let r = Reference::build_with(&m, &s, Some(&a)).unwrap();
    let fine = |t: f64| {
        let worst = WorstCase::new(m.noise_probs(), &a).unwrap();
        InterpolatedPolicy::build_robust(&m, 6, worst, t, ROBUST_MAX_SWEEPS).unwrap()
    };
    let w = fine(tol);
    assert_eq!(r.policy.status, Status::Converged);
    assert_eq!(r.policy.iterations, w.iterations);
    assert_eq!(bits(&r.policy.values), bits(&w.values));
    assert!(
        r.policy.stop_bound <= tol,
        "{:e} > {tol:e}",
        r.policy.stop_bound
    );
    for t in [0.5 * tol, 2.0 * tol] {
        assert_ne!(bits(&fine(t).values), bits(&w.values), "{t:e}");
    }
    let inits: Vec<Vec<f64>> = CYBER_INITS.iter().map(|x| x.to_vec()).collect();
    let rep = reference_report_of(&r, &inits, 8).unwrap();
    let grid = SimplexGrid::new(8, 4).unwrap();
    let mdp = ProjectedMdp::build(&m, grid.clone()).unwrap();
    let rmdp = RobustMdp::new(&mdp, a.clone()).unwrap();
    let vi = |t: f64| robust_value_iteration(&rmdp, t, ROBUST_MAX_SWEEPS).values;
    let (v, half, twice) = (vi(tol), vi(0.5 * tol), vi(2.0 * tol));
    for (p, mu) in rep.points.iter().zip(&inits) {
        let i = grid.project_rank(mu);
        assert_eq!(p.projected_value.to_bits(), v[i].to_bits(), "{mu:?}");
    }
    assert!(inits.iter().any(|mu| {
        let i = grid.project_rank(mu);
        half[i] != v[i] && twice[i] != v[i]
    }));
}
