//! The reference for the true V: its certificate is an upper bound on the real error (tested with
//! a deliberately coarse candidate against a fine one), and no admissible policy beats it.

use mfrl::exact::reference::{certify, rollout_value, Reference, ReferenceSettings};
use mfrl::model::cyber::Cyber;
use mfrl::model::cyber::CYBER_INITS;
use mfrl::model::MeanFieldModel;

fn small(fine: usize) -> ReferenceSettings {
    ReferenceSettings {
        fine_grid: fine,
        sample_grid: 6,
        sample_random: 200,
        ..ReferenceSettings::default()
    }
}

/// The default cyber reference certifies itself to better than 1e-9, and its Q to γ times that.
#[test]
fn cyber_reference_is_tight() {
    let m = Cyber::default_model();
    let r = Reference::build(&m, &small(24)).unwrap();
    assert_eq!(
        r.certificate.label,
        mfrl::exact::reference::CertificateLabel::ExactRollout
    );
    assert!(r.certificate.bound < 1e-9, "{:?}", r.certificate);
    // Q's bound is γ times V's: the backup f̃ + γ E V(Φ) is γ-Lipschitz in V (sup norm)
    assert_eq!(r.q_bound(), m.gamma() * r.certificate.bound);
    assert!(r.q_bound() > 0.0 && r.q_bound() < r.certificate.bound);
}

/// V of a constant feedback by a plain loop over the model's step and reward (no common noise),
/// apart from the crate's rollout: Σ_{t<H} γ^t f̃(μ_t, j), μ_{t+1} = Φ^j(μ_t).
fn plain_value<M: MeanFieldModel>(m: &M, j: usize, mu0: &[f64], horizon: usize) -> f64 {
    let (mut mu, mut next) = (mu0.to_vec(), vec![0.0; mu0.len()]);
    let (mut v, mut disc) = (0.0, 1.0);
    for _ in 0..horizon {
        v += disc * m.reward(&mu, j);
        m.step(&mu, j, 0, &mut next);
        std::mem::swap(&mut mu, &mut next);
        disc *= m.gamma();
    }
    v
}

/// No constant policy does better than V^π + bound (the 16 constant feedbacks, by the plain loop
/// above, not the crate's rollout), and the best of them is within the bound of the reference at
/// each standard start: the optimal feedback there is the constant (1, 1, 0, 0) (README findings;
/// asserted), so max_j V^j(μ) is an independent value of V*(μ). A reference too low (a poor
/// candidate) or too high (a wrong rollout) fails one side.
#[test]
fn no_constant_policy_beats_the_reference() {
    let m = Cyber::default_model();
    let r = Reference::build(&m, &small(24)).unwrap();
    let (h, bound) = (r.certificate.horizon, r.certificate.bound);
    let mut nonzero = 0;
    for init in CYBER_INITS {
        let (v, _) = r.value(&init);
        let vals: Vec<f64> = (0..m.n_feedbacks())
            .map(|j| plain_value(&m, j, &init, h))
            .collect();
        let best = vals.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        // the reference acts by its candidate's greedy feedback, as an index and per state (the
        // first state most significant); feedback 0 is not taken everywhere (measured: 8 at
        // (1, 0, 0, 0), where only the first state's action acts at once; 0 at (0, 0, 0, 1),
        // the first of the feedbacks that tie there)
        let j = r.policy.action(&init);
        assert_eq!(
            mfrl::model::Policy::feedback(&r, &init),
            mfrl::model::Feedback::Index(j)
        );
        let a = r.action(&init);
        assert_eq!(a.len(), 4);
        assert_eq!(mfrl::model::encode_feedback(&a, 2), j);
        nonzero += usize::from(j != 0);
        for (j, vc) in vals.iter().enumerate() {
            assert!(*vc <= v + bound, "feedback {j} from {init:?}: {vc} > {v}");
        }
        // (1, 1, 0, 0) attains the best (from (0, 0, 0, 1) it ties exactly with the feedbacks that
        // differ only in the states DI and DS, which the flow never reaches)
        assert!(vals[0b1100] >= best, "{init:?}: {vals:?}");
        // the truncation γ^H·C_f/(1−γ) ≤ 1e-12 of both sums, and rounding
        assert!(
            (best - v).abs() <= bound + 1e-11,
            "{init:?}: best constant {best} vs the reference {v} (bound {bound})"
        );
    }
    assert!(nonzero >= 1, "the reference took feedback 0 at every start");
}

/// The Monte-Carlo certificate (a rollout over sampled noise paths, method `rollout`, cyber with
/// a common noise on v_H) against the interpolated one (method `auto`, the noise's expectation
/// taken exactly): two independent routes to V*, so at each standard start their values differ by
/// at most the sum of their bounds; each bound is recomputed from its certificate's fields
/// (MC: δ = truncation + 3·max SE, (residual + (1+γ)δ)/(1−γ) + δ; interpolated: residual/(1−γ)).
#[test]
fn monte_carlo_and_interpolated_certificates_agree_within_their_bounds() {
    use mfrl::exact::reference::{CertificateLabel, ReferenceMethod};
    use mfrl::model::cyber::{CommonNoise, CyberParams};
    let m = CyberParams {
        common_noise: Some(CommonNoise {
            v_h: vec![0.3, 0.9],
            prob: vec![0.5, 0.5],
        }),
        ..CyberParams::default()
    }
    .build()
    .unwrap();
    // a small residual sample (Š_2 and two random points, one short climb) and a truncation at
    // 1e-6: each residual evaluation rolls out 33 flows on every noise path, with the candidate's
    // greedy step at every step (49 s with the default climb; about 2 s here)
    let s = ReferenceSettings {
        fine_grid: 12,
        sample_grid: 2,
        sample_random: 2,
        mc_paths: 8,
        truncation: 1e-6,
        sup: mfrl::supremum::SupSettings {
            starts: 1,
            max_evals: 6,
            ..ReferenceSettings::default().sup
        },
        ..ReferenceSettings::default()
    };
    let mc = Reference::build(
        &m,
        &ReferenceSettings {
            method: ReferenceMethod::Rollout,
            ..s.clone()
        },
    )
    .unwrap();
    let interp = Reference::build(&m, &s).unwrap();
    let (c, ci) = (&mc.certificate, &interp.certificate);
    assert_eq!(c.label, CertificateLabel::MonteCarlo);
    assert_eq!(ci.label, CertificateLabel::InterpolatedValue);
    let g = m.gamma();
    let delta = c.truncation_error + 3.0 * c.max_std_error;
    assert!(c.max_std_error > 0.0, "{c:?}");
    let want = (c.residual + (1.0 + g) * delta) / (1.0 - g) + delta;
    assert!(
        (c.bound - want).abs() <= 1e-15 * want,
        "{} vs {want}",
        c.bound
    );
    assert!((ci.bound - ci.residual / (1.0 - g)).abs() <= 1e-15 * ci.bound);
    for init in CYBER_INITS {
        let (a, se) = mc.value(&init);
        let (b, se_b) = interp.value(&init);
        assert!(se > 0.0 && se_b == 0.0);
        assert!(
            (a - b).abs() <= c.bound + ci.bound,
            "{init:?}: Monte Carlo {a} ± {se}, interpolated {b}: bounds {} + {}",
            c.bound,
            ci.bound
        );
    }
}

/// The interpolated certificate bounds a function's true error: W = V* + 0.01·μ(DI) (V* the exact
/// rollout reference, bound < 1e-9) is certified by ‖TW − W‖/(1−γ), which must be at least its
/// error 0.01 (at the vertex DI = 1, a sample point, |TW − W| ≥ 0.01(1 − γ)), and at most
/// (1+γ)/(1−γ) times it (‖TW − W‖ ≤ (1+γ)‖W − V*‖). At γ = 0.9999 the
/// auto method switches to the interpolated value and says why.
#[test]
fn the_interpolated_certificate_bounds_a_perturbed_value() {
    use mfrl::exact::reference::{certify_function, CertificateLabel};
    let m = Cyber::default_model();
    let s = small(16);
    let r = Reference::build(&m, &s).unwrap();
    let w = |mu: &[f64]| r.value(mu).0 + 0.01 * mu[0];
    let c = certify_function(&m, w, &s).unwrap();
    let g = m.gamma();
    assert_eq!(c.label, CertificateLabel::InterpolatedValue);
    // the residual at the vertex DI = 1 is at least 0.01(1 − γ), less (1 + γ)·ρ for the
    // reference's own error ρ in V*
    let err = 0.01 - (1.0 + g) / (1.0 - g) * r.certificate.bound;
    assert!(
        c.bound >= err && c.bound <= (1.0 + g) / (1.0 - g) * (0.01 + r.certificate.bound),
        "bound {} against the error 0.01",
        c.bound
    );
    let near1 = mfrl::model::cyber::CyberParams {
        gamma: Some(0.9999),
        ..Default::default()
    }
    .build()
    .unwrap();
    let far = Reference::build(
        &near1,
        &ReferenceSettings {
            fine_grid: 6,
            sample_grid: 3,
            sample_random: 5,
            ..ReferenceSettings::default()
        },
    )
    .unwrap();
    assert_eq!(far.certificate.label, CertificateLabel::InterpolatedValue);
    assert!(
        far.certificate
            .note
            .as_deref()
            .unwrap_or("")
            .contains("interpolated value"),
        "{:?}",
        far.certificate.note
    );
}

/// The certificate of poor policies (each constant feedback) still bounds their true error
/// against the reference, measured at uniform random points; and it is not vacuous for them
/// (it exceeds the measured error, which is positive for the suboptimal ones).
#[test]
fn certificate_bounds_the_error_of_poor_policies() {
    let m = Cyber::default_model();
    let s = small(24);
    let fine = Reference::build(&m, &s).unwrap();
    let h = fine.certificate.horizon;
    let mut rng = <rand_pcg::Pcg64 as rand::SeedableRng>::seed_from_u64(11);
    let pts: Vec<Vec<f64>> = (0..30)
        .map(|_| mfrl::simplex::uniform_simplex(4, &mut rng))
        .collect();
    let mut nontrivial = 0;
    for j in [0usize, 3, 12, 15] {
        let cert = certify(&m, |_| j, &s).unwrap();
        let mut worst: f64 = 0.0;
        for mu in &pts {
            let err = fine.value(mu).0 - rollout_value(&m, |_| j, mu, h, 2, 0).0;
            assert!(
                err >= -fine.certificate.bound,
                "feedback {j} beats the reference at {mu:?}"
            );
            worst = worst.max(err);
        }
        assert!(
            worst <= cert.bound + fine.certificate.bound,
            "feedback {j}: error {worst} > certificate {}",
            cert.bound
        );
        if worst > 1e-3 {
            nontrivial += 1;
        }
    }
    assert!(
        nontrivial >= 3,
        "the poor policies should be measurably suboptimal"
    );
}

/// The fine-grid iteration's limit is a status in the certificate, never a silent stop: one policy
/// evaluation leaves the myopic policy unimproved (measured: policy iteration needs 2 here).
#[test]
fn sweep_limit_is_reported() {
    let m = Cyber::default_model();
    let s = ReferenceSettings {
        max_sweeps: 1,
        ..small(12)
    };
    let r = Reference::build(&m, &s).unwrap();
    assert_eq!(
        r.certificate.fine_status,
        mfrl::exact::Status::MaxIterations
    );
    assert_eq!(r.policy.iterations, 1);
    let full = Reference::build(&m, &small(12)).unwrap();
    assert_eq!(full.certificate.fine_status, mfrl::exact::Status::Converged);
}

/// `ReferenceSettings::check` refuses each setting just outside its range, naming it, and accepts
/// its edge: fine_grid, sample_grid and max_sweeps ≥ 1, mc_paths ≥ 2 (a standard error needs two
/// paths), truncation in the open (0, 1) (NaN refused); the defaults pass.
#[test]
fn reference_settings_are_checked_at_their_edges() {
    let ok = ReferenceSettings::default();
    ok.check().unwrap();
    type Edit = fn(&mut ReferenceSettings);
    let refused: [(Edit, &str); 9] = [
        (|s| s.fine_grid = 0, "reference.fine_grid"),
        (|s| s.sample_grid = 0, "reference.sample_grid"),
        (|s| s.mc_paths = 1, "reference.mc_paths"),
        (|s| s.mc_paths = 0, "reference.mc_paths"),
        (|s| s.max_sweeps = 0, "reference.max_sweeps"),
        (|s| s.truncation = 0.0, "reference.truncation"),
        (|s| s.truncation = 1.0, "reference.truncation"),
        (|s| s.truncation = 2.0, "reference.truncation"),
        (|s| s.truncation = f64::NAN, "reference.truncation"),
    ];
    for (edit, name) in refused {
        let mut s = ok.clone();
        edit(&mut s);
        let e = s.check().unwrap_err().to_string();
        assert!(e.contains(&format!("`{name}`")), "{s:?}: {e}");
    }
    let accepted: [Edit; 6] = [
        |s| s.fine_grid = 1,
        |s| s.sample_grid = 1,
        |s| s.mc_paths = 2,
        |s| s.max_sweeps = 1,
        |s| s.truncation = 1e-300,
        |s| s.truncation = 1.0 - f64::EPSILON,
    ];
    for edit in accepted {
        let mut s = ok.clone();
        edit(&mut s);
        s.check().unwrap_or_else(|e| panic!("{s:?}: {e}"));
    }
}

/// `mean_and_se` in closed form: the sample mean and s/√n with the unbiased s² (n − 1 below);
/// one value has error 0, none gives NaN for both. (1, 2, 3, 6): mean 3, squared deviations
/// summing to 14, s² = 14/3, so the error is √(14/12); (1, 3): s² = 2, error 1.
#[test]
fn mean_and_standard_error_in_closed_form() {
    use mfrl::exact::reference::mean_and_se;
    let (m, se) = mean_and_se(&[1.0, 2.0, 3.0, 6.0]);
    assert_eq!(m, 3.0);
    assert!(
        (se - (14.0f64 / 12.0).sqrt()).abs() <= 4.0 * f64::EPSILON,
        "{se}"
    );
    assert_eq!(mean_and_se(&[1.0, 3.0]), (2.0, 1.0));
    assert_eq!(mean_and_se(&[2.5]), (2.5, 0.0));
    let (m, se) = mean_and_se(&[]);
    assert!(m.is_nan() && se.is_nan());
}

/// `truncation_horizon` is its formula ⌈log_γ(ε(1−γ)/C_f)⌉ + 1: its tail γ^H·C_f/(1−γ) is below
/// ε, and H − 2 steps leave a tail above ε (so H is the least such horizon or one more); a
/// whole tail already below ε needs no step, and a tail equal to ε needs one.
#[test]
fn truncation_horizon_is_its_formula() {
    use mfrl::exact::reference::truncation_horizon;
    for &(g, c, eps) in &[
        (0.5, 1.0, 1e-12),
        (0.9, 3.0, 1e-9),
        (0.99, 0.25, 1e-13),
        (0.3, 10.0, 1e-6),
        (0.999, 1.0, 1e-10),
    ] {
        let h = truncation_horizon(g, c, eps);
        let tail = |k: usize| g.powi(k as i32) * c / (1.0 - g);
        let x = (eps * (1.0 - g) / c).ln() / g.ln();
        assert_eq!(h, x.ceil() as usize + 1, "γ = {g}");
        assert!(tail(h) < eps, "γ = {g}: H = {h}, tail {}", tail(h));
        assert!(
            tail(h - 2) > eps,
            "γ = {g}: H − 2 = {}, tail {}",
            h - 2,
            tail(h - 2)
        );
    }
    // C_f/(1−γ) = 0.5/(1 − 0.5) = 1 < 2 = ε: no step; = ε: one
    assert_eq!(truncation_horizon(0.5, 0.5, 2.0), 0);
    assert_eq!(truncation_horizon(0.5, 0.5, 1.0), 1);
    assert_eq!(truncation_horizon(0.5, 0.0, 1e-12), 0);
}

/// A fine grid whose interpolation tables do not fit is refused before they are built, naming
/// `reference.fine_grid`, with its estimate: per point and feedback, K·d (rank, weight) pairs and
/// one reward, twice over (the rows and their collection), so 2·|Š_m|·|Ã|·(K·d·16 + 8) bytes.
/// On Š_20 of 4 states (C(23, 3) = 1771 points), with the memory taken as twice the estimate
/// less 2 bytes it is refused (the estimate is over half of it), and at twice the estimate it is
/// built; on cyber (K = 1) and on its 3-outcome noise.
#[test]
fn a_fine_grid_too_large_for_memory_is_refused_with_its_estimate() {
    use mfrl::exact::reference::InterpolatedPolicy;
    use mfrl::resources::{human_bytes, with_memory_limit};
    let quiet = Cyber::default_model();
    let noisy = super::robust::noisy_cyber();
    let models: [&dyn MeanFieldModel; 2] = [&quiet, &noisy];
    for m in models {
        let points: u64 = 23 * 22 * 21 / 6;
        let (k, d, nj) = (m.noise_probs().len() as u64, 4u64, m.n_feedbacks() as u64);
        let pair = std::mem::size_of::<(u32, f64)>() as u64;
        assert_eq!(pair, 16);
        let bytes = 2 * points * nj * (k * d * pair + 8);
        let e = with_memory_limit(2 * bytes - 2, || InterpolatedPolicy::build(m, 20, 10))
            .err()
            .expect("refused")
            .to_string();
        let want = format!(
            "it needs {} for the fine grid's interpolation tables",
            human_bytes(bytes)
        );
        assert!(
            e.contains("`reference.fine_grid` = 20") && e.contains(&want),
            "{e}\nwant: {want}"
        );
        with_memory_limit(2 * bytes, || InterpolatedPolicy::build(m, 20, 10)).unwrap();
    }
}

/// The candidate's W solves the interpolated problem W(μ̌) = max_ã f̃(μ̌, ã) + γ Σ_e p_e
/// I[W](Φ^{ã,e}(μ̌)) on the fine grid, checked by a residual recomputed here from the model's step
/// and the grid's interpolation (not the solver's tables): at most 1e-12·(1 + max|W|) at the
/// policy iteration's stop (measured: 2e-16 to 5e-16), whose `stop_bound` is that residual over
/// 1 − γ; stopped after one evaluation, the stop bound is the residual over 1 − γ to rounding,
/// where the residual is far from rounding (measured 0.069 on noisy cyber, 0.017 on the random
/// model; the two agree to the bit). On noisy cyber (Š_8) and a random model on 4 states (Š_6), where the first greedy policy
/// (myopic, at W = 0) is not optimal, so that policy iteration improves it at least once (on the
/// random 3-state models with common noise tried, seeds 1 to 7 at γ = 0.8 and 0.95, it is
/// optimal, and they would not tell a solver that stops at once from one that iterates).
#[test]
fn the_candidate_solves_the_interpolated_problem() {
    use mfrl::exact::reference::InterpolatedPolicy;
    use mfrl::model::random::RandomModel;
    use mfrl::simplex::SimplexGrid;
    let noisy = super::robust::noisy_cyber();
    let r4 = RandomModel::new(11, 4, 0.9, false).unwrap();
    let models: [(&dyn MeanFieldModel, usize); 2] = [(&noisy, 8), (&r4, 6)];
    for (m, n) in models {
        let grid = SimplexGrid::new(n, m.n_states()).unwrap();
        let mut next = vec![0.0; m.n_states()];
        let mut residual = |values: &[f64]| {
            let mut res = 0.0f64;
            for i in 0..grid.size() {
                let mu = grid.point(i);
                let best = (0..m.n_feedbacks())
                    .map(|j| {
                        let ev: f64 = (0..m.noise_probs().len())
                            .map(|e| {
                                m.step(&mu, j, e, &mut next);
                                m.noise_probs()[e] * grid.interpolate(values, &next)
                            })
                            .sum();
                        m.reward(&mu, j) + m.gamma() * ev
                    })
                    .fold(f64::NEG_INFINITY, f64::max);
                res = res.max((best - values[i]).abs());
            }
            res
        };
        // stopped after one evaluation (the myopic policy's W), the residual is far from
        // rounding, and the stop bound is its quotient by 1 − γ to rounding
        let w1 = InterpolatedPolicy::build(m, n, 1).unwrap();
        assert_eq!(w1.status, mfrl::exact::Status::MaxIterations);
        let r1 = residual(&w1.values);
        assert!(r1 > 1e-3, "{r1:e}");
        let want1 = r1 / (1.0 - m.gamma());
        // the two residuals sum in different orders: 8 ulps of the values' size apart at most
        let scale1 = 1.0 + mfrl::metrics::sup_of(w1.values.iter().map(|v| v.abs()));
        assert!(
            (w1.stop_bound - want1).abs() <= 8.0 * f64::EPSILON * scale1 / (1.0 - m.gamma()),
            "{} vs {want1}",
            w1.stop_bound
        );
        let w = InterpolatedPolicy::build(m, n, 200).unwrap();
        assert_eq!(w.status, mfrl::exact::Status::Converged);
        assert!(w.iterations >= 2, "{} iterations", w.iterations);
        let res = residual(&w.values);
        let scale = 1.0 + mfrl::metrics::sup_of(w.values.iter().map(|v| v.abs()));
        assert!(res <= 1e-12 * scale, "residual {res:e}");
        let want = res / (1.0 - m.gamma());
        assert!(
            (w.stop_bound - want).abs() <= 1e-12 * scale / (1.0 - m.gamma()),
            "{} vs {want}",
            w.stop_bound
        );
    }
}

/// Two feedbacks on two states: feedback 0 stays and earns μ₀; feedback 1 moves all the mass to
/// the second state and earns μ₀ + b. On the fine grid Š_1 (the two vertices) with γ = ½, the
/// myopic policy is feedback 1 at both vertices, and after its evaluation feedback 0 beats it at
/// the first vertex by ½ − b (W(e₂) = 2b, W(e₁) = 1 + 2b).
struct Margin {
    b: f64,
}

impl MeanFieldModel for Margin {
    fn n_states(&self) -> usize {
        2
    }
    fn n_actions(&self) -> usize {
        2
    }
    fn n_feedbacks(&self) -> usize {
        2
    }
    fn noise_probs(&self) -> &[f64] {
        &[1.0]
    }
    fn gamma(&self) -> f64 {
        0.5
    }
    fn step(&self, mu: &[f64], j: usize, _e: usize, out: &mut [f64]) {
        if j == 0 {
            out.copy_from_slice(mu);
        } else {
            out.copy_from_slice(&[0.0, 1.0]);
        }
    }
    fn reward(&self, mu: &[f64], j: usize) -> f64 {
        mu[0] + if j == 1 { self.b } else { 0.0 }
    }
    fn reward_bound(&self) -> f64 {
        2.0
    }
}

/// Policy iteration's improvement rule, at its margin: the current feedback is replaced only where
/// the greedy one beats it by more than 1e-13·(1 + |Q|) (a tie, or a gain within the margin, keeps
/// it, so that rounding cannot make the policy cycle). Stopped after one evaluation, the status
/// says whether it changed (MaxIterations) or not (Converged). The gain ½ − b is swept one ulp of b
/// at a time across the margin, so that it takes every value the rounding allows there, the margin
/// itself included; the rule's side is read from the values the build returns, with the
/// arithmetic of the build (one vertex's interpolation is its value, with weight 1).
#[test]
fn policy_iteration_improves_only_beyond_its_margin() {
    use mfrl::exact::reference::InterpolatedPolicy;
    use mfrl::exact::Status;
    let (e1, e2) = ([1.0, 0.0], [0.0, 1.0]);
    let (mut tie, mut within, mut at, mut beyond) = (0, 0, 0, 0);
    let mut check = |b: f64| {
        let m = Margin { b };
        let w = InterpolatedPolicy::build(&m, 1, 1).unwrap();
        assert_eq!(w.iterations, 1);
        let current = m.reward(&e1, 1) + 0.5 * w.value(&e2);
        let best = m.reward(&e1, 0) + 0.5 * w.value(&e1);
        let margin = 1e-13 * (1.0 + current.abs());
        let improves = best > current + margin;
        let want = if improves {
            Status::MaxIterations
        } else {
            Status::Converged
        };
        assert_eq!(
            w.status,
            want,
            "b = {b:e}: gain {:e}, margin {margin:e}",
            best - current
        );
        if best == current {
            tie += 1;
        } else if best == current + margin {
            at += 1;
        } else if best > current && !improves {
            within += 1;
        } else if improves {
            beyond += 1;
        }
    };
    // an exact tie (b = ½: both are worth 2) keeps feedback 1, the first maximiser being 0
    check(0.5);
    // the gain swept from 0.9 to 1.1 of the margin (≈ 3e-13 at |Q| ≈ 2), one ulp of b a step
    let mut b = 0.5 - 0.9 * 3e-13;
    while b > 0.5 - 1.1 * 3e-13 {
        check(b);
        b = f64::from_bits(b.to_bits() - 1);
    }
    // a gain of a third of the margin, and of 1e-6
    check(0.5 - 1e-13);
    check(0.5 - 1e-6);
    // every side of the rule was reached
    assert!(
        tie >= 1 && at >= 1 && within >= 100 && beyond >= 100,
        "{tie} {at} {within} {beyond}"
    );
}

/// A fine grid whose rewards are NaN is not called converged (the margin model with b = NaN:
/// feedback 1's reward is NaN at every μ, a model outside its contract, which the fine grid's own
/// tabulation does not check yet): the greedy rule passes a NaN on
/// (`bellman::greedy`), so the first policy's evaluation is non-finite and the build stops there
/// as Failed, with a NaN stop bound. (It does not reach the NaN guard after the loop,
/// reference.rs:299: applied by hand, its `==` → `!=` mutant passes this test; see
/// proofs/mutation.md.)
#[test]
fn a_nan_fine_grid_is_failed_not_converged() {
    use mfrl::exact::reference::InterpolatedPolicy;
    use mfrl::exact::Status;
    let w = InterpolatedPolicy::build(&Margin { b: f64::NAN }, 2, 10).unwrap();
    assert!(w.stop_bound.is_nan(), "{}", w.stop_bound);
    assert_eq!(w.status, Status::Failed);
    assert!(w.iterations <= 2, "{}", w.iterations);
}

/// The certificate's truncation is its formula: the horizon H = `truncation_horizon(γ, C_f,
/// truncation)` and the tail γ^H·C_f/(1−γ), recomputed here by H multiplications (each rounds by
/// at most half an ulp, so the two agree to H·2⁻⁵³ ≈ 2e-14 relative at H = 202; measured 5e-15),
/// below the setting's `truncation`; with the tail δ the bound is (residual + (1+γ)δ)/(1−γ) + δ,
/// no Monte-Carlo error without common noise. On cyber (γ = 0.8706, C_f = 0.16) at the default
/// truncation 1e-12 (H = 202) and at 1e-4 (H = 69), for a constant feedback.
#[test]
fn the_certificates_truncation_is_its_formula() {
    use mfrl::exact::reference::truncation_horizon;
    let m = Cyber::default_model();
    let (g, c) = (m.gamma(), m.reward_bound());
    for truncation in [ReferenceSettings::default().truncation, 1e-4] {
        let s = ReferenceSettings {
            sample_grid: 2,
            sample_random: 2,
            truncation,
            sup: mfrl::supremum::SupSettings {
                starts: 1,
                max_evals: 4,
                ..ReferenceSettings::default().sup
            },
            ..ReferenceSettings::default()
        };
        let cert = certify(&m, |_| 3, &s).unwrap();
        let h = truncation_horizon(g, c, truncation);
        assert_eq!(cert.horizon, h);
        let tail = (0..h).fold(c / (1.0 - g), |t, _| t * g);
        assert!(
            (cert.truncation_error - tail).abs() <= 1e-13 * tail,
            "{} vs {tail}",
            cert.truncation_error
        );
        assert!(cert.truncation_error < truncation && tail > 0.0);
        assert_eq!(cert.max_std_error, 0.0);
        let d = tail;
        let want = (cert.residual + (1.0 + g) * d) / (1.0 - g) + d;
        assert!(
            (cert.bound - want).abs() <= 1e-12 * want,
            "{} vs {want}",
            cert.bound
        );
    }
}

/// Cyber with discount `gamma`, and light residual settings for the sample `grid` and `random`
/// points (one climb of at most 4 evaluations).
fn cyber_at(gamma: f64) -> mfrl::model::cyber::Cyber {
    mfrl::model::cyber::CyberParams {
        gamma: Some(gamma),
        ..Default::default()
    }
    .build()
    .unwrap()
}

fn light(grid: usize, random: usize, truncation: f64) -> ReferenceSettings {
    ReferenceSettings {
        fine_grid: 2,
        sample_grid: grid,
        sample_random: random,
        truncation,
        sup: mfrl::supremum::SupSettings {
            starts: 1,
            max_evals: 4,
            ..ReferenceSettings::default().sup
        },
        ..ReferenceSettings::default()
    }
}

/// The rollout method is refused where its residual's rollouts would take more than 10¹¹ steps in
/// all, H·(|Ã| + 1)·(sample points), naming `reference.method` and the count: on cyber at
/// γ = 0.9999 (H = 350 072 at the default truncation 1e-12, by its formula), with a sample just over the cap (work
/// 1.03·10¹¹, which a cap computed with |Ã| or |Ã| − 1 flows in place of |Ã| + 1 would accept). The
/// side just under the cap is not tested: it would roll out 10¹¹ steps.
#[test]
fn the_rollout_method_is_refused_beyond_its_work() {
    use mfrl::exact::reference::{truncation_horizon, ReferenceMethod};
    let m = cyber_at(0.9999);
    let base = ReferenceSettings::default().truncation;
    let h = truncation_horizon(m.gamma(), m.reward_bound(), base) as f64;
    let flows = (m.n_feedbacks() + 1) as f64;
    // Š_2 on four states has 10 points
    let random = (1.03e11 / (h * flows)).ceil() as usize - 10;
    let work = h * flows * (10 + random) as f64;
    assert!(
        work > 1e11 && work * (flows - 1.0) / flows <= 1e11,
        "{work:e}"
    );
    let s = ReferenceSettings {
        method: ReferenceMethod::Rollout,
        ..light(2, random, base)
    };
    let e = Reference::build(&m, &s).err().expect("refused").to_string();
    assert!(
        e.contains("`reference.method`")
            && e.contains(&format!("H = {h} steps each, about {work:.1e} steps")),
        "{e}"
    );
}

/// Method `auto` rolls out up to H = ROLLOUT_MAX_HORIZON steps and takes the interpolated value,
/// saying why, beyond: on cyber at γ = 0.999 with the truncation found by bisection so that H is
/// exactly 20 000, then 20 001. The rollout's certificate has no note; the interpolated one says
/// the rollouts would need H steps.
#[test]
fn auto_switches_to_the_interpolated_value_just_beyond_the_rollout_horizon() {
    use mfrl::exact::reference::{truncation_horizon, CertificateLabel, ROLLOUT_MAX_HORIZON};
    let m = cyber_at(0.999);
    let (g, c) = (m.gamma(), m.reward_bound());
    // the largest truncation whose horizon is at least h (the horizon falls as it grows)
    let find = |h: usize| {
        let (mut lo, mut hi) = (1e-300f64, 0.5f64);
        for _ in 0..200 {
            let mid = (lo * hi).sqrt();
            if truncation_horizon(g, c, mid) >= h {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        lo
    };
    for (h, interpolated) in [
        (ROLLOUT_MAX_HORIZON, false),
        (ROLLOUT_MAX_HORIZON + 1, true),
    ] {
        let t = find(h);
        assert_eq!(truncation_horizon(g, c, t), h, "{t:e}");
        let r = Reference::build(&m, &light(1, 0, t)).unwrap();
        let cert = &r.certificate;
        if interpolated {
            assert_eq!(cert.label, CertificateLabel::InterpolatedValue);
            let note = cert.note.as_deref().unwrap_or("");
            assert!(note.contains(&format!("H = {h} steps")), "{note}");
        } else {
            assert_eq!(cert.label, CertificateLabel::ExactRollout);
            assert_eq!(cert.horizon, h);
            assert!(cert.note.is_none(), "{:?}", cert.note);
        }
    }
}
