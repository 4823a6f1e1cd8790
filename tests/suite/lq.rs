//! Linear-quadratic mean-field control (src/lq, proofs/lq.md): the Riccati solution against the
//! scalar closed form, the exact gradient against finite differences and the tutorial's formula,
//! the optimum's optimality, Monte Carlo against the exact cost, the N-agent gap's 1/N rate, the
//! policy-gradient rates against the Hessian's and the theorem's, the zeroth-order estimator's
//! bias and variance, and the rejection of bad models. Every reference names its source; every
//! Monte-Carlo tolerance is a multiple of the measured standard error.

use std::path::Path;

use mfrl::lq::pg::{self, LqLearner, Method, ModelFreeSettings, Oracle};
use mfrl::lq::sim;
use mfrl::lq::{self, Feedback, LqModel, LqSettings, LqSpec, Mat};
use proptest::prelude::*;
use rand::SeedableRng;
use rand_pcg::Pcg64;

fn model(name: &str) -> LqModel {
    LqModel::from_file(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("models")
            .join(name),
    )
    .expect("a valid model file")
}

fn tutorial() -> LqModel {
    model("lq-tutorial.toml")
}

fn two_d() -> LqModel {
    model("lq-2d.toml")
}

fn scalar(k: f64, l: f64) -> Feedback {
    Feedback {
        k: Mat::from_vec(1, 1, vec![k]),
        l: Mat::from_vec(1, 1, vec![l]),
    }
}

/// Mean and standard error of a sample.
fn mean_se(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0);
    (m, (var / n).sqrt())
}

// ---------------------------------------------------------------------------------------------
// The exact solution

/// The scalar discounted Riccati equation P = Q + γA²P − γ²A²B²P²/(R + γB²P) is the quadratic
/// γB²P² + [R(1 − γA²) − γB²Q]P − QR = 0 (proofs/lq.md, "Scalar check"), whose positive root is a
/// closed form independent of the iteration.
fn scalar_riccati(a: f64, b: f64, q: f64, r: f64, g: f64) -> (f64, f64) {
    let c2 = g * b * b;
    let c1 = r * (1.0 - g * a * a) - g * b * b * q;
    let p = (-c1 + (c1 * c1 + 4.0 * c2 * q * r).sqrt()) / (2.0 * c2);
    let k = g * a * b * p / (r + g * b * b * p);
    (p, k)
}

#[test]
fn tutorial_riccati_matches_the_scalar_closed_form() {
    let m = tutorial();
    let sol = lq::solve(&m);
    // (A, B, Q, R) = (0.5, 0.5, 0.5, 0.5) and (A + Ā, …) = (1, 1, 1, 1), γ = 0.9 (the tutorial)
    let (p, k) = scalar_riccati(0.5, 0.5, 0.5, 0.5, 0.9);
    let (pt, l) = scalar_riccati(1.0, 1.0, 1.0, 1.0, 0.9);
    // tolerance: a few ulps of the closed form's own round-off (its square root of a sum)
    for (got, want, what) in [
        (sol.y.p.at(0, 0), p, "P"),
        (sol.y.k.at(0, 0), k, "K*"),
        (sol.z.p.at(0, 0), pt, "P~"),
        (sol.z.k.at(0, 0), l, "L*"),
    ] {
        assert!(
            (got - want).abs() < 1e-14,
            "{what}: {got} against the closed form {want}"
        );
    }
    // the residual of the returned P is a few ulps (measured 1.1e-16 and 2.2e-16)
    assert!(sol.y.residual < 1e-15 && sol.z.residual < 1e-15);
    // C* = P S_eff + P~ S~_eff with S_eff = 1/3 + 0.9·0.01/0.1 (the tutorial's sigma_k at K*
    // times (1 − ρ)... written as P·S_eff, proofs/lq.md)
    let s_eff = 1.0 / 3.0 + 0.9 * 0.01 / 0.1;
    let c_star = (p + pt) * s_eff;
    assert!(
        (sol.cost - c_star).abs() < 1e-14,
        "{} vs {c_star}",
        sol.cost
    );
    assert!((sol.cost_lyapunov - sol.cost).abs() < 1e-14);
}

#[test]
fn two_d_riccati_residuals_are_round_off() {
    let sol = lq::solve(&two_d());
    for s in [&sol.y, &sol.z] {
        assert_eq!(s.status, lq::RiccatiStatus::Converged);
        // the residual is recomputed at the returned P; round-off of a 2 × 2 product is ~1e-16
        assert!(s.residual_rel < 1e-14, "residual {}", s.residual_rel);
        assert!(s.closed_loop_radius < 1.0);
    }
    // C* by the Riccati P and by the Lyapunov evaluation of (K*, L*) agree to round-off
    assert!((sol.cost - sol.cost_lyapunov).abs() < 1e-12 * sol.cost);
}

/// The tutorial's `compute_cost` and `compute_exact_gradients` (lq_mfc_policy_gradient.py),
/// transcribed: the scalar closed forms the matrix code must reproduce.
fn tutorial_cost_grad(k: f64, l: f64) -> (f64, f64, f64) {
    let (a, b, q, r, g) = (0.5, 0.5, 0.5, 0.5, 0.9);
    let (at, bt, qt, rt) = (1.0, 1.0, 1.0, 1.0);
    let (var0, eps) = (1.0 / 3.0, 0.01);
    let rho_y = g * (a - b * k).powi(2);
    let rho_z = g * (at - bt * l).powi(2);
    let sk = (var0 + g * eps / (1.0 - g)) / (1.0 - rho_y);
    let sl = (var0 + g * eps / (1.0 - g)) / (1.0 - rho_z);
    let cost = (q + k * k * r) * sk + (qt + l * l * rt) * sl;
    let pk = (q + k * k * r) / (1.0 - rho_y);
    let pl = (qt + l * l * rt) / (1.0 - rho_z);
    let gk = 2.0 * ((r + g * b * b * pk) * k - g * a * b * pk) * sk;
    let gl = 2.0 * ((rt + g * bt * bt * pl) * l - g * at * bt * pl) * sl;
    (cost, gk, gl)
}

#[test]
fn scalar_cost_and_gradient_match_the_tutorials_formulas() {
    let m = tutorial();
    for (k, l) in [(0.0, 0.0), (0.3, 0.5), (-0.5, 1.2), (1.0, 0.9)] {
        let ev = lq::evaluate(&m, &scalar(k, l));
        let (c, gk, gl) = tutorial_cost_grad(k, l);
        let (ek, el) = (ev.y.grad.unwrap().at(0, 0), ev.z.grad.unwrap().at(0, 0));
        // tolerance: round-off of the Kronecker solve against the scalar division
        assert!((ev.cost - c).abs() < 1e-12 * c, "cost at ({k}, {l})");
        assert!(
            (ek - gk).abs() < 1e-12 * (1.0 + gk.abs()),
            "∇_K at ({k}, {l})"
        );
        assert!(
            (el - gl).abs() < 1e-12 * (1.0 + gl.abs()),
            "∇_L at ({k}, {l})"
        );
    }
}

#[test]
fn an_unstable_feedback_costs_infinity() {
    let m = two_d();
    // ρ(√γ A) > 1 for lq-2d's A (its file says so): K = 0 leaves the deviation unstable
    let ev = lq::evaluate(&m, &Feedback::zero(&m));
    assert!(!ev.y.stable && ev.y.radius >= 1.0, "radius {}", ev.y.radius);
    assert!(ev.cost.is_infinite() && ev.cost > 0.0);
    assert!(ev.y.grad.is_none());
    // the mean's part at L = 0 is stable (A + Ā is damped) and finite
    assert!(ev.z.stable && ev.z.cost.is_finite());
    // an exact method that starts there stops with a status, not a panic
    let s = LqSettings {
        iterations: 5,
        ..LqSettings::default()
    };
    let run = pg::ExactGradient.run(&m, &s, 0).unwrap();
    assert_eq!(run.status, pg::RunStatus::Diverged);
}

fn central_fd(m: &LqModel, fb: &Feedback, h: f64) -> (Mat, Mat) {
    let mut gk = fb.k.clone();
    let mut gl = fb.l.clone();
    for which in 0..2 {
        let n = fb.k.data.len();
        for i in 0..n {
            let (mut p, mut q) = (fb.clone(), fb.clone());
            let (tp, tq) = if which == 0 {
                (&mut p.k, &mut q.k)
            } else {
                (&mut p.l, &mut q.l)
            };
            tp.data[i] += h;
            tq.data[i] -= h;
            let d = (lq::evaluate(m, &p).cost - lq::evaluate(m, &q).cost) / (2.0 * h);
            if which == 0 {
                gk.data[i] = d;
            } else {
                gl.data[i] = d;
            }
        }
    }
    (gk, gl)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// ∇C by the Lyapunov formula against central differences of the exact cost, at random
    /// stable (K, L) around the optimum of lq-2d.
    #[test]
    fn gradient_matches_central_differences(
        dk in prop::collection::vec(-0.8f64..0.8, 2),
        dl in prop::collection::vec(-0.8f64..0.8, 2),
    ) {
        let m = two_d();
        let opt = lq::solve(&m).feedback();
        let fb = Feedback {
            k: opt.k.add(&Mat::from_vec(1, 2, dk)),
            l: opt.l.add(&Mat::from_vec(1, 2, dl)),
        };
        let ev = lq::evaluate(&m, &fb);
        prop_assume!(ev.stable() && ev.y.radius < 0.97 && ev.z.radius < 0.97);
        let h = 1e-5;
        let (fk, fl) = central_fd(&m, &fb, h);
        let (gk, gl) = (ev.y.grad.unwrap(), ev.z.grad.unwrap());
        // central differences err by O(h²)·C''' plus round-off ε·C/h ≈ 1e-16·C/1e-5: relative
        // 1e-7 of the gradient's size (measured below 1e-8 over these cases)
        let scale = 1.0 + gk.norm_fro() + gl.norm_fro() + ev.cost;
        prop_assert!(gk.sub(&fk).norm_fro() < 1e-7 * scale, "∇_K {:?} vs {:?}", gk, fk);
        prop_assert!(gl.sub(&fl).norm_fro() < 1e-7 * scale, "∇_L {:?} vs {:?}", gl, fl);
    }

    /// C(K, L) ≥ C* for random stable (K, L) (C* the Riccati value: the optimum over all
    /// feedbacks).
    #[test]
    fn no_feedback_beats_the_riccati_optimum(
        dk in prop::collection::vec(-1.5f64..1.5, 2),
        dl in prop::collection::vec(-1.5f64..1.5, 2),
    ) {
        let m = two_d();
        let sol = lq::solve(&m);
        let opt = sol.feedback();
        let fb = Feedback {
            k: opt.k.add(&Mat::from_vec(1, 2, dk)),
            l: opt.l.add(&Mat::from_vec(1, 2, dl)),
        };
        let c = lq::evaluate(&m, &fb).cost;
        // round-off slack of 1e-12 relative: C − C* is quadratic in the distance
        prop_assert!(c >= sol.cost * (1.0 - 1e-12), "C = {c} < C* = {}", sol.cost);
    }
}

#[test]
fn the_gradient_vanishes_at_the_optimum() {
    for m in [tutorial(), two_d()] {
        let sol = lq::solve(&m);
        let ev = lq::evaluate(&m, &sol.feedback());
        let g = ev.y.grad.unwrap().norm_fro() + ev.z.grad.unwrap().norm_fro();
        // E_{K*} = 0 exactly at a solved Riccati equation; round-off of P's residual (1e-16)
        // times the sizes: 1e-13 (measured ≤ 1e-15)
        assert!(g < 1e-13, "‖∇C(K*, L*)‖ = {g}");
        assert!((ev.cost - sol.cost).abs() < 1e-12 * sol.cost);
    }
}

// ---------------------------------------------------------------------------------------------
// Monte Carlo against the exact cost; N agents

#[test]
fn monte_carlo_costs_match_the_exact_ones() {
    let m = tutorial();
    let fb = lq::solve(&m).feedback();
    let mut rng = Pcg64::seed_from_u64(7);
    // the mean-field flow on sampled common noise paths: E = C (H = 200: γ^H C ≈ 7e-10)
    let flows: Vec<f64> = (0..4000)
        .map(|_| sim::mean_field_path(&m, &fb, 200, &mut rng).cost)
        .collect();
    let (mf, mf_se) = mean_se(&flows);
    let c = lq::evaluate(&m, &fb).cost;
    eprintln!("flow: {mf} ± {mf_se} against C = {c}");
    // 4 standard errors: a false alarm once in ~16 000 runs
    assert!((mf - c).abs() < 4.0 * mf_se, "flow {mf} ± {mf_se} vs {c}");
    // N = 10 agents: E J^N = C + tr((P~ − P)(Cov y_0 + γ/(1−γ)W))/10 (proofs/lq.md)
    let n = 10;
    let js: Vec<f64> = (0..4000)
        .map(|_| sim::n_agent_cost(&m, &fb, n, 200, &mut rng))
        .collect();
    let (jn, jn_se) = mean_se(&js);
    let exact_n = lq::cost_n_agents(&m, &fb, n);
    eprintln!("N = {n}: {jn} ± {jn_se} against J^N = {exact_n} (C = {c})");
    assert!(
        (jn - exact_n).abs() < 4.0 * jn_se,
        "J^N {jn} ± {jn_se} vs {exact_n}"
    );
    // and the representative agent over H = 10 (the tutorial's simulator_mkv) against the
    // exact truncated cost
    let h = 10;
    let reps: Vec<f64> = (0..20000)
        .map(|_| sim::representative_cost(&m, &fb, h, &mut rng))
        .collect();
    let (rc, rc_se) = mean_se(&reps);
    let exact_h = sim::truncated_cost(&m, &fb, h);
    eprintln!("H = {h}: {rc} ± {rc_se} against C_H = {exact_h}");
    assert!((rc - exact_h).abs() < 4.0 * rc_se);
}

#[test]
fn two_d_monte_carlo_matches_the_exact_n_agent_cost() {
    let m = two_d();
    let fb = lq::solve(&m).feedback();
    let mut rng = Pcg64::seed_from_u64(11);
    let n = 5;
    // H = 250: γ^H C ≈ 1e-11 C
    let js: Vec<f64> = (0..3000)
        .map(|_| sim::n_agent_cost(&m, &fb, n, 250, &mut rng))
        .collect();
    let (jn, se) = mean_se(&js);
    let exact = lq::cost_n_agents(&m, &fb, n);
    eprintln!("2d N = {n}: {jn} ± {se} against {exact}");
    assert!((jn - exact).abs() < 4.0 * se, "{jn} ± {se} vs {exact}");
}

/// The N-agent gap E J^N − C, measured with the mean-field path on the same common noise, is
/// c/N with the closed form c = tr((P~_L − P_K) S_eff^y) (proofs/lq.md, "N agents"); the fitted
/// log–log slope is −1.
#[test]
fn the_n_agent_gap_falls_as_one_over_n() {
    let m = tutorial();
    let fb = lq::solve(&m).feedback();
    let c_inf = lq::evaluate(&m, &fb).cost;
    let mut rng = Pcg64::seed_from_u64(3);
    let (mut xs, mut ys, mut ws) = (vec![], vec![], vec![]);
    for (n, paths) in [(2usize, 4000usize), (8, 4000), (32, 4000), (128, 2000)] {
        let diffs: Vec<f64> = (0..paths)
            .map(|_| {
                let (jn, j) = sim::coupled_gap(&m, &fb, n, 150, &mut rng);
                jn - j
            })
            .collect();
        let (g, se) = mean_se(&diffs);
        let exact = lq::cost_n_agents(&m, &fb, n) - c_inf;
        eprintln!("N = {n}: gap {g:.6} ± {se:.6}, exact {exact:.6}");
        // 4 standard errors (the H = 150 truncation, γ^H ≈ 1.4e-7, is far below)
        assert!(
            (g - exact).abs() < 4.0 * se,
            "N = {n}: {g} ± {se} vs {exact}"
        );
        xs.push((n as f64).ln());
        ys.push(g.ln());
        ws.push((g / se).powi(2));
    }
    // weighted least-squares slope of ln gap on ln N, weights 1/Var(ln gap) = (g/se)²
    let sw: f64 = ws.iter().sum();
    let mx = xs.iter().zip(&ws).map(|(x, w)| x * w).sum::<f64>() / sw;
    let my = ys.iter().zip(&ws).map(|(y, w)| y * w).sum::<f64>() / sw;
    let sxx: f64 = xs.iter().zip(&ws).map(|(x, w)| w * (x - mx).powi(2)).sum();
    let sxy: f64 = xs
        .iter()
        .zip(&ys)
        .zip(&ws)
        .map(|((x, y), w)| w * (x - mx) * (y - my))
        .sum();
    let slope = sxy / sxx;
    let slope_se = (1.0 / sxx).sqrt();
    eprintln!("slope {slope:.4} ± {slope_se:.4}");
    assert!(
        (slope + 1.0).abs() < 4.0 * slope_se,
        "slope {slope} ± {slope_se}"
    );
}

// ---------------------------------------------------------------------------------------------
// Policy gradient

/// The ratio per iteration of a positive series over the iterations where it is above `floor`,
/// from iteration `from` on.
fn tail_rate(v: &[f64], from: usize, floor: f64) -> f64 {
    let t: Vec<f64> = v[from..]
        .iter()
        .copied()
        .take_while(|x| *x > floor)
        .collect();
    pg::geometric_rate(&t)
}

#[test]
fn exact_gradient_descent_converges_at_the_hessians_rate() {
    for (m, step) in [(tutorial(), 0.01), (two_d(), 0.1)] {
        let sol = lq::solve(&m);
        // lq-2d: start at K* + 0.2 (K = 0 is unstable there), L = 0
        let start = if m.d() == 2 {
            Feedback {
                k: sol.y.k.add(&Mat::from_vec(1, 2, vec![0.2, 0.2])),
                l: Mat::zeros(1, 2),
            }
        } else {
            Feedback::zero(&m)
        };
        let s = LqSettings {
            iterations: 1500,
            step,
            start: Some(start.clone()),
            ..LqSettings::default()
        };
        let run = pg::ExactGradient.run(&m, &s, 0).unwrap();
        assert_eq!(run.status, pg::RunStatus::Completed);
        let th = pg::rate_theory(&m, Method::Exact, step, &start);
        // inside the local stability limit 2/λ_max(Hessian) (0.82 and 2.85)
        assert!(step < th.step_limit);
        let ke: Vec<f64> = run.curve.iter().map(|p| p.k_error).collect();
        let le: Vec<f64> = run.curve.iter().map(|p| p.l_error).collect();
        let gap: Vec<f64> = run.curve.iter().map(|p| p.gap).collect();
        // the local rates hold once the iterate is near (K*, L*): from iteration 500 on, above a
        // floor where round-off (1e-10 in ‖·‖) takes over
        let (rk, rl, rg) = (
            tail_rate(&ke, 500, 1e-9),
            tail_rate(&le, 500, 1e-9),
            tail_rate(&gap, 500, 1e-13),
        );
        eprintln!(
            "d = {}: measured ‖K − K*‖ {rk:.6} (Hessian {:.6}), ‖L − L*‖ {rl:.6} (Hessian {:.6}), gap {rg:.6} (local {:.6}, bound {:.6})",
            m.d(), th.local_k, th.local_l, th.local_gap, th.bound_gap
        );
        // the measured rate equals the Hessian's to the size of the nonlinear remainder, which
        // decays with the error: 2e-4 (measured below 3e-5)
        assert!(
            (rk - th.local_k).abs() < 2e-4,
            "K rate {rk} vs {}",
            th.local_k
        );
        if rl.is_finite() {
            assert!(
                (rl - th.local_l).abs() < 2e-4,
                "L rate {rl} vs {}",
                th.local_l
            );
        }
        // the gap mixes both parts' modes: no slower than the slowest local rate, and equal to it
        // where one mode dominates (d = 1: the deviation's, slower by far)
        assert!(
            rg <= th.local_gap + 1e-4,
            "gap rate {rg} vs {}",
            th.local_gap
        );
        if m.d() == 1 {
            assert!(
                (rg - th.local_gap).abs() < 5e-4,
                "gap rate {rg} vs {}",
                th.local_gap
            );
        }
        // the global bound (gradient domination + descent lemma) is looser than what happens
        assert!(
            rg <= th.bound_gap,
            "gap rate {rg} above the bound {}",
            th.bound_gap
        );
        // and the gap fell by two orders of magnitude at least
        assert!(run.final_gap > 0.0 && run.final_gap < 1e-2 * run.curve[0].gap);
    }
}

#[test]
fn the_natural_gradient_contracts_at_its_rate() {
    let m = tutorial();
    let step = 0.01;
    let run = pg::NaturalGradient
        .run(
            &m,
            &LqSettings {
                iterations: 1000,
                step,
                ..LqSettings::default()
            },
            0,
        )
        .unwrap();
    let th = pg::rate_theory(&m, Method::Natural, step, &Feedback::zero(&m));
    let ke: Vec<f64> = run.curve.iter().map(|p| p.k_error).collect();
    let gap: Vec<f64> = run.curve.iter().map(|p| p.gap).collect();
    let rk = tail_rate(&ke, 300, 1e-9);
    let rg = tail_rate(&gap, 300, 1e-13);
    eprintln!(
        "natural: ‖K − K*‖ {rk:.6} (local {:.6}), gap {rg:.6} (local {:.6}, Fazel Thm 7 bound {:.6}, step limit {:.4})",
        th.local_k, th.local_gap, th.bound_gap, th.step_limit
    );
    // the same nonlinear-remainder tolerance as gradient descent
    assert!((rk - th.local_k).abs() < 2e-4);
    assert!((rg - th.local_gap).abs() < 5e-4);
    // η = 0.01 is inside Fazel et al.'s step condition here, so their bound must hold
    assert!(step <= th.step_limit);
    assert!(rg <= th.bound_gap);
}

#[test]
fn adam_on_the_exact_gradient_reaches_the_optimum() {
    // the tutorial's run: Adam, step 0.01, 1000 iterations from K = L = 0
    let run = pg::AdamGradient
        .run(&tutorial(), &LqSettings::default(), 0)
        .unwrap();
    eprintln!(
        "adam: gap {:.3e}, ‖K − K*‖ {:.3e}, ‖L − L*‖ {:.3e}",
        run.final_gap, run.k_error, run.l_error
    );
    // a pin of this deterministic run (measured gap 1.50e-6): an order of magnitude of slack
    assert!(run.final_gap < 2e-5 && run.final_gap >= 0.0);
    assert_eq!(run.curve.len(), 1001);
}

// ---------------------------------------------------------------------------------------------
// The zeroth-order estimator

fn err(a: &(Mat, Mat), b: &(Mat, Mat)) -> f64 {
    (a.0.sub(&b.0).norm_fro().powi(2) + a.1.sub(&b.1).norm_fro().powi(2)).sqrt()
}

/// The estimator's exact mean (enumerated over the Rademacher signs, exact expected costs) against
/// ∇C: the smoothing bias is O(r²) (the odd terms of the Taylor expansion cancel over ±U, and the
/// even ones vanish against U), the truncation bias falls with H.
#[test]
fn the_estimators_bias_falls_with_the_radius_and_the_horizon() {
    let m = tutorial();
    let fb = scalar(0.1, 0.3);
    let ev = lq::evaluate(&m, &fb);
    let grad = (ev.y.grad.unwrap(), ev.z.grad.unwrap());
    let bias_r: Vec<f64> = [0.1, 0.05, 0.025]
        .iter()
        .map(|&r| err(&pg::zeroth_order_mean(&m, &fb, r, None, false), &grad))
        .collect();
    eprintln!("bias at H = ∞ for r = 0.1, 0.05, 0.025: {bias_r:?}");
    for w in bias_r.windows(2) {
        // O(r²): halving r divides the bias by 4 up to the next order, O(r⁴)/O(r²)
        let ratio = w[0] / w[1];
        assert!((ratio - 4.0).abs() < 0.5, "bias ratio {ratio}");
    }
    // the truncation's share: the H-step estimator's mean against the infinite-horizon one at
    // the same r. The neglected tail Σ_{t≥H} γ^t E[…] tends to γ^H times a constant (the second
    // moments settle at their stationary values), so 10 more steps divide it by γ^{-10}
    let r = 0.025;
    let full = pg::zeroth_order_mean(&m, &fb, r, None, false);
    let trunc: Vec<f64> = [20, 30, 40, 50]
        .iter()
        .map(|&h| err(&pg::zeroth_order_mean(&m, &fb, r, Some(h), false), &full))
        .collect();
    eprintln!("truncation bias at r = {r} for H = 20, 30, 40, 50: {trunc:?}");
    for w in trunc.windows(2) {
        let ratio = w[1] / w[0] / 0.9f64.powi(10);
        eprintln!("  ratio / γ^10 = {ratio:.4}");
        // → 1 as H grows: the moments' transient decays as ρ² = 0.49 per step on the mean's part
        // at L = 0.3 and starts 33 times the noise's stationary share (1/3 against 0.01), so from
        // H = 20 on it is ~33·20·0.49^20 ≈ 4e-4 of the tail (measured ≤ 1e-4): 2e-3
        assert!((ratio - 1.0).abs() < 2e-3, "{trunc:?}");
    }
    // the two-point variant has the same mean as the one-point one over symmetric signs
    let one = pg::zeroth_order_mean(&m, &fb, 0.1, Some(10), false);
    let two = pg::zeroth_order_mean(&m, &fb, 0.1, Some(10), true);
    assert!(err(&one, &two) < 1e-12 * (1.0 + one.0.norm_fro()));
}

/// The sampled estimator: its mean matches the enumerated exact mean (within its standard error),
/// and its variance is ∝ 1/m.
#[test]
fn the_estimators_variance_falls_as_one_over_m() {
    let m = tutorial();
    let fb = scalar(0.1, 0.3);
    let exact = pg::zeroth_order_mean(&m, &fb, 0.1, Some(10), false);
    let mut rng = Pcg64::seed_from_u64(5);
    let mut vars = vec![];
    for (samples, reps) in [(10usize, 4000usize), (40, 1000)] {
        let mf = ModelFreeSettings {
            samples,
            ..ModelFreeSettings::default()
        };
        let (gk, gl): (Vec<f64>, Vec<f64>) = (0..reps)
            .map(|_| {
                let g = pg::zeroth_order_gradient(&m, &fb, &mf, &mut rng);
                (g.0.at(0, 0), g.1.at(0, 0))
            })
            .unzip();
        let (mk, sek) = mean_se(&gk);
        let (ml, sel) = mean_se(&gl);
        eprintln!(
            "m = {samples}: ĝ_K {mk:.4} ± {sek:.4} (exact mean {:.4}), ĝ_L {ml:.4} ± {sel:.4} (exact {:.4})",
            exact.0.at(0, 0),
            exact.1.at(0, 0)
        );
        // 4 standard errors
        assert!((mk - exact.0.at(0, 0)).abs() < 4.0 * sek);
        assert!((ml - exact.1.at(0, 0)).abs() < 4.0 * sel);
        vars.push(sek.powi(2) * reps as f64 + sel.powi(2) * reps as f64);
    }
    let ratio = vars[0] / vars[1];
    eprintln!("variance ratio m = 10 / m = 40: {ratio:.3} (expected 4)");
    // the variances from 4000 and 1000 draws have relative standard errors ≈ √(2/n): 2.2% and
    // 4.5% (more with heavy tails); the ratio's ≈ 5–8%: ±25% is about 3–5 of them
    assert!((ratio / 4.0 - 1.0).abs() < 0.25, "ratio {ratio}");
}

#[test]
fn model_free_policy_gradient_approaches_the_truncated_optimum() {
    // the tutorial's model-free run, shortened: 300 iterations of Adam with r = 0.1, m = 100,
    // H = 10, on the mean-field oracle and on N = 10 agents
    let m = tutorial();
    for oracle in [Oracle::MeanField, Oracle::Agents(10)] {
        let s = LqSettings {
            iterations: 300,
            model_free: ModelFreeSettings {
                oracle,
                ..ModelFreeSettings::default()
            },
            ..LqSettings::default()
        };
        let run = pg::ModelFreeGradient.run(&m, &s, 1).unwrap();
        eprintln!("model-free {oracle:?}: gap {:.3e}", run.final_gap);
        // from C(0, 0)/C* − 1 = 3.85 the gap falls by two orders in 300 iterations (measured
        // ~1e-2 on both oracles, seed 1); the H = 10 truncation keeps it off 0
        assert_eq!(run.status, pg::RunStatus::Completed);
        assert!(run.final_gap < 0.05, "{oracle:?}: gap {}", run.final_gap);
    }
}

// ---------------------------------------------------------------------------------------------
// Bad input

fn spec() -> LqSpec {
    toml::from_str(
        &std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("models/lq-2d.toml"))
            .unwrap(),
    )
    .unwrap()
}

fn rejects(s: &LqSpec, needle: &str) {
    match LqModel::new(s) {
        Ok(_) => panic!("accepted a model that should fail on {needle}"),
        Err(e) => {
            let msg = e.to_string();
            assert!(msg.contains(needle), "`{msg}` does not name {needle}");
        }
    }
}

#[test]
fn bad_models_are_rejected_with_the_matrix_named() {
    let mut s = spec();
    s.b_bar = vec![vec![0.0, 1.0], vec![0.1, 0.0]];
    rejects(&s, "`B_bar`");
    let mut s = spec();
    s.q = vec![vec![1.0, 0.0], vec![0.0, -0.1]];
    rejects(&s, "`Q`");
    let mut s = spec();
    s.q_bar = vec![vec![-2.0, 0.0], vec![0.0, 0.0]];
    rejects(&s, "`Q + Q_bar`");
    let mut s = spec();
    s.r = vec![vec![0.0]];
    rejects(&s, "`R`");
    let mut s = spec();
    s.r_bar = vec![vec![-0.2]];
    rejects(&s, "`R + R_bar`");
    let mut s = spec();
    s.gamma = 1.0;
    rejects(&s, "`gamma`");
    let mut s = spec();
    s.noise_cov = vec![vec![0.01, 0.0], vec![0.1, 0.02]];
    rejects(&s, "`noise_cov`");
    let mut s = spec();
    s.init_mean = vec![0.0];
    rejects(&s, "`init_mean`");
    let mut s = spec();
    s.a = vec![vec![f64::NAN, 0.2], vec![-0.2, 1.05]];
    rejects(&s, "`A`");
    // an unstable mode the control cannot reach: A = diag(1.2, 0.5), B = (0, 1)'
    let mut s = spec();
    s.a = vec![vec![1.2, 0.0], vec![0.0, 0.5]];
    s.b = vec![vec![0.0], vec![1.0]];
    s.b_bar = vec![vec![0.0], vec![0.0]];
    rejects(&s, "`(A, B)`");
    let mut s = spec();
    s.a_bar = vec![vec![0.3, 0.0], vec![0.0, 0.0]];
    s.b = vec![vec![0.0], vec![0.2]];
    s.b_bar = vec![vec![0.0], vec![0.0]];
    s.a = vec![vec![1.0, 0.0], vec![0.0, 0.5]];
    // A + Ā = diag(1.3, 0.5) with B + B̄ = (0, 0.2)': the mean's pair
    rejects(&s, "`(A + A_bar, B + B_bar)`");
    let mut s = spec();
    s.kind = "map".into();
    rejects(&s, "lq");
}

#[test]
fn lq_files_are_recognised() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    assert!(lq::is_lq_file(&root.join("models/lq-tutorial.toml")));
    assert!(lq::is_lq_file(&root.join("models/lq-2d.toml")));
    assert!(!lq::is_lq_file(&root.join("models/cyber.toml")));
    assert!(!lq::is_lq_file(&root.join("models/no-such-file.toml")));
    let rep = lq::cli_solve(&root.join("models/lq-tutorial.toml")).unwrap();
    assert!(rep.accurate);
    let text = rep.to_string();
    assert!(text.contains("K*") && text.contains("L*") && text.contains("residual"));
}

#[test]
fn run_gradient_writes_its_files() {
    let dir = std::env::temp_dir().join(format!("mfrl-lq-gradient-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let args = lq::GradientArgs {
        method: "exact".into(),
        iterations: 50,
        model_file: Path::new(env!("CARGO_MANIFEST_DIR")).join("models/lq-tutorial.toml"),
        out: Some(dir.clone()),
        ..lq::GradientArgs::default()
    };
    let rep = lq::run_gradient(&args).unwrap();
    for f in ["curve.csv", "report.json", "gap.svg"] {
        assert!(dir.join(f).exists(), "{f}");
    }
    let csv = std::fs::read_to_string(dir.join("curve.csv")).unwrap();
    assert_eq!(csv.lines().count(), 52);
    assert!(rep.theory.is_some() && rep.final_gap > 0.0);
    let bad = lq::GradientArgs {
        method: "newton".into(),
        ..args.clone()
    };
    assert!(lq::run_gradient(&bad)
        .unwrap_err()
        .to_string()
        .contains("newton"));
    let bad = lq::GradientArgs { step: -1.0, ..args };
    assert!(lq::run_gradient(&bad)
        .unwrap_err()
        .to_string()
        .contains("`step`"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_cli_exits_2_on_bad_lq_input() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("models/lq-tutorial.toml"))
        .unwrap()
        .replace("R = [[0.5]]", "R = [[-0.5]]");
    let bad = std::env::temp_dir().join(format!("mfrl-lq-bad-{}.toml", std::process::id()));
    std::fs::write(&bad, text).unwrap();
    let bin = env!("CARGO_BIN_EXE_mfrl");
    let solve = std::process::Command::new(bin)
        .args(["solve", "--model-file"])
        .arg(&bad)
        .output()
        .unwrap();
    let msg = String::from_utf8_lossy(&solve.stderr);
    assert_eq!(solve.status.code(), Some(2), "{msg}");
    assert!(msg.contains("`R`"), "{msg}");
    let grad = std::process::Command::new(bin)
        .args(["lq-gradient", "--method", "newton", "--model-file"])
        .arg(root.join("models/lq-tutorial.toml"))
        .output()
        .unwrap();
    assert_eq!(grad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&grad.stderr).contains("newton"));
    // the good file through the binary, as JSON
    let ok = std::process::Command::new(bin)
        .args(["solve", "--json", "--model-file"])
        .arg(root.join("models/lq-tutorial.toml"))
        .output()
        .unwrap();
    assert_eq!(ok.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&ok.stdout).unwrap();
    assert!(v["accurate"].as_bool().unwrap());
    std::fs::remove_file(&bad).ok();
}

/// `lq-gradient --start-k/--start-l` starts where K = 0 is not stabilising (lq-2d): exact
/// gradient descent from K* + (0.17, 0.13), L* + (0.19, 0.15) reaches K* (‖K − K*‖ < 1e-9 after
/// 2000 steps of 0.1, at the measured local rate 0.973), and a start of the wrong size is refused
/// with exit 2 naming the flag.
#[test]
fn lq_gradient_starts_where_asked() {
    let bin = env!("CARGO_BIN_EXE_mfrl");
    let o = std::process::Command::new(bin)
        .args([
            "lq-gradient",
            "--model-file",
            "models/lq-2d.toml",
            "--method",
            "exact",
            "--iterations",
            "2000",
            "--step",
            "0.1",
            "--start-k",
            "1.195668295122,2.502727270767",
            "--start-l",
            "0.499937018723,0.500711163778",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["k_error"].as_f64().unwrap() < 1e-9, "{}", v["k_error"]);
    assert!(v["l_error"].as_f64().unwrap() < 1e-6, "{}", v["l_error"]);
    let o = std::process::Command::new(bin)
        .args([
            "lq-gradient",
            "--model-file",
            "models/lq-2d.toml",
            "--start-k",
            "1,2,3",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("start-k"));
}
