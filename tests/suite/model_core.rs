//! The model layer's own functions (src/model/mod.rs), each against an independent value: the
//! order of Ã (module docs), the trait's defaults, the chain's one-step kernel against the
//! closed form of a two-state chain and a Taylor matrix exponential, the simulator views against
//! the known model they wrap (the same draws), the horizon, the non-finite action rule, the
//! noise sampler's law, the stream seeds' bits, and the fast path of the contract's pair check.
//! These run in a few milliseconds each, so they are the `model` mutation scope's tests.

use mfrl::model::{
    check_noise, check_pair, decode_feedback, encode_feedback, horizon_steps, kernel_of_generator,
    n_feedbacks, non_finite_action, sample_outcome, stream_seed, uniformized_step, ConstantPolicy,
    ContinuousSimulator, Feedback, MeanFieldModel, Policy, Relaxed, RelaxedModel, Sampled,
    Simulator,
};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

/// Three states, two actions, two noise outcomes, only the trait's required methods: feedback j
/// under outcome e moves half the mass to vertex (j + e) mod 3; f̃ = 0.3·μ₀ − 0.1·j + 0.05.
struct Plain;

impl MeanFieldModel for Plain {
    fn n_states(&self) -> usize {
        3
    }
    fn n_actions(&self) -> usize {
        2
    }
    fn noise_probs(&self) -> &[f64] {
        &[0.25, 0.75]
    }
    fn gamma(&self) -> f64 {
        0.9
    }
    fn step(&self, mu: &[f64], j: usize, e: usize, out: &mut [f64]) {
        for s in 0..3 {
            out[s] = 0.5 * mu[s] + if s == (j + e) % 3 { 0.5 } else { 0.0 };
        }
    }
    fn reward(&self, mu: &[f64], j: usize) -> f64 {
        0.3 * mu[0] - 0.1 * j as f64 + 0.05
    }
    fn reward_bound(&self) -> f64 {
        2.5
    }
}

#[test]
fn feedback_indices_are_base_a_numbers_with_the_first_state_most_significant() {
    assert_eq!(n_feedbacks(3, 2), Some(8));
    assert_eq!(n_feedbacks(4, 3), Some(81));
    // 2^64 does not fit a usize
    assert_eq!(n_feedbacks(64, 2), None);
    // the module docs' example: cyber's 0b1010 = 10 switches in DI and UI
    let mut a = [9; 4];
    decode_feedback(10, 2, &mut a);
    assert_eq!(a, [1, 0, 1, 0]);
    assert_eq!(encode_feedback(&[1, 0, 1, 0], 2), 10);
    // base 3: (2, 1, 0) is 2·9 + 1·3 + 0
    let mut b = [9; 3];
    decode_feedback(21, 3, &mut b);
    assert_eq!(b, [2, 1, 0]);
    assert_eq!(encode_feedback(&[2, 1, 0], 3), 21);
    for j in 0..27 {
        decode_feedback(j, 3, &mut b);
        assert!(b.iter().all(|&x| x < 3));
        assert_eq!(encode_feedback(&b, 3), j);
    }
}

#[test]
fn the_traits_defaults_are_the_documented_ones() {
    let m = Plain;
    assert_eq!(m.n_feedbacks(), 8);
    assert!(!m.is_quadratic());
    assert_eq!(m.dt(), 1.0);
    assert_eq!(m.state_names(), ["s0", "s1", "s2"]);
    // ±C_f, the reward bound
    assert_eq!(m.reward_range(), (-2.5, 2.5));
    let third = 1.0 / 3.0;
    assert_eq!(
        m.standard_starts(),
        vec![
            vec![third; 3],
            vec![1.0, 0.0, 0.0],
            vec![0.0, 1.0, 0.0],
            vec![0.0, 0.0, 1.0]
        ]
    );
    assert!(m.relaxed().is_none());
    assert!(m.lipschitz_bounds().is_none());
    let mut a = [9; 3];
    m.actions_of(5, &mut a);
    assert_eq!(a, [1, 0, 1]);
    assert_eq!(
        m.feedback_params(6),
        vec![
            ("s0.action".to_string(), 1.0),
            ("s1.action".to_string(), 1.0),
            ("s2.action".to_string(), 0.0)
        ]
    );
    let mut k = [7.0; 9];
    assert!(!m.agent_kernel(&[third; 3], 0, 0, &mut k));
    struct NoAgents;
    impl RelaxedModel for NoAgents {
        fn step_relaxed(&self, mu: &[f64], _a: &[f64], _e: usize, out: &mut [f64]) {
            out.copy_from_slice(mu);
        }
        fn reward_relaxed(&self, _mu: &[f64], _a: &[f64]) -> f64 {
            0.0
        }
    }
    assert!(!NoAgents.agent_kernel_relaxed(&[1.0], &[0.5], 0, &mut [0.0]));
    assert_eq!(ConstantPolicy(7).feedback(&[0.2, 0.8]), Feedback::Index(7));
}

/// exp(A) by scaling and squaring of a 30-term Taylor series (an independent route to e^{ΔtR}).
fn expm3(a: [[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let norm: f64 = a
        .iter()
        .map(|r| r.iter().map(|x| x.abs()).sum::<f64>())
        .fold(0.0, f64::max);
    let s = (norm / 0.05).log2().ceil().max(0.0) as i32;
    let scale = 0.5f64.powi(s);
    let b = a.map(|r| r.map(|x| x * scale));
    let mul = |x: &[[f64; 3]; 3], y: &[[f64; 3]; 3]| {
        let mut z = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                z[i][j] = (0..3).map(|k| x[i][k] * y[k][j]).sum();
            }
        }
        z
    };
    let mut e = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let mut term = e;
    for k in 1..30 {
        term = mul(&term, &b).map(|r| r.map(|x| x / k as f64));
        for i in 0..3 {
            for j in 0..3 {
                e[i][j] += term[i][j];
            }
        }
    }
    for _ in 0..s {
        e = mul(&e, &e);
    }
    e
}

/// The two-state chain with rates a (0 → 1) and b (1 → 0): μe^{tR} in closed form.
fn two_state(mu: [f64; 2], a: f64, b: f64, t: f64) -> [f64; 2] {
    let s = a + b;
    let x = (-s * t).exp();
    let p00 = (b + a * x) / s;
    let p11 = (a + b * x) / s;
    [
        mu[0] * p00 + mu[1] * (1.0 - p11),
        mu[0] * (1.0 - p00) + mu[1] * p11,
    ]
}

#[test]
fn the_uniformized_step_is_the_exponential_of_the_generator() {
    // two states, against the closed form: one sub-step (qΔt = 0.35), six (qΔt = 6), the larger
    // exit rate in either state
    for &(a, b, dt) in &[(0.3, 0.7, 0.5), (3.0, 1.0, 2.0), (0.5, 2.5, 0.9)] {
        let r = [-a, a, b, -b];
        for mu in [[1.0, 0.0], [0.0, 1.0], [0.35, 0.65]] {
            let mut out = [0.0; 2];
            uniformized_step(&mu, &r, dt, &mut out);
            let want = two_state(mu, a, b, dt);
            for i in 0..2 {
                assert!(
                    (out[i] - want[i]).abs() <= 1e-15,
                    "a {a} b {b} dt {dt} mu {mu:?}: {out:?} against {want:?}"
                );
            }
        }
    }
    // three states with distinct rates, against the Taylor exponential
    let r = [[-1.1, 0.4, 0.7], [0.2, -0.5, 0.3], [1.6, 0.9, -2.5]];
    let dt = 0.7;
    let e = expm3(r.map(|row| row.map(|x| x * dt)));
    for mu in [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.2, 0.5, 0.3]] {
        let mut out = [0.0; 3];
        uniformized_step(&mu, r.as_flattened(), dt, &mut out);
        for j in 0..3 {
            let want: f64 = (0..3).map(|i| mu[i] * e[i][j]).sum();
            assert!((out[j] - want).abs() <= 1e-14, "{out:?}, entry {j}: {want}");
        }
    }
    // no jumps: μ itself, bit for bit, not renormalised (this μ's entries add up to 1 − 2⁻⁵³ in
    // floats) and with no 0/0 from the zero rate
    let mu = [0.7, 0.2, 0.1];
    let mut out = [9.0; 3];
    uniformized_step(&mu, &[0.0; 9], 0.3, &mut out);
    assert_eq!(out, mu);
    // an absorbing state: its vertex stays exactly where it is
    let r = [0.0, 0.0, 0.0, 0.6, -1.0, 0.4, 0.2, 0.3, -0.5];
    uniformized_step(&[1.0, 0.0, 0.0], &r, 0.4, &mut out);
    assert_eq!(out, [1.0, 0.0, 0.0]);
}

#[test]
fn the_uniformized_step_takes_the_largest_number_of_states() {
    // on MAX_STATES = 16 states, the chain that jumps at rate λ to a uniform state:
    // R = λ(𝟙πᵀ − I), so μe^{tR} = e^{−λt}μ + (1 − e^{−λt})π
    let d = mfrl::simplex::MAX_STATES;
    let (lambda, t) = (1.3, 0.9);
    let mut r = vec![lambda / d as f64; d * d];
    for x in 0..d {
        r[x * d + x] -= lambda;
    }
    let mut mu = vec![0.0; d];
    mu[3] = 0.75;
    mu[d - 1] = 0.25;
    let mut out = vec![0.0; d];
    uniformized_step(&mu, &r, t, &mut out);
    let x = (-lambda * t).exp();
    for y in 0..d {
        let want = x * mu[y] + (1.0 - x) / d as f64;
        assert!(
            (out[y] - want).abs() <= 1e-15,
            "entry {y}: {} against {want}",
            out[y]
        );
    }
}

#[test]
fn the_uniformized_steps_weights_do_not_underflow_at_a_huge_rate_times_step() {
    // qΔt = 2.56·10⁶: one series would start at e^{−qΔt} = 0; the ⌈qΔt⌉ sub-steps keep each
    // Poisson weight at e^{−1} and above, and the chain is at its stationary law (b, a)/(a + b)
    let (a, b, dt) = (1600.0, 400.0, 1600.0);
    let mut out = [0.0; 2];
    uniformized_step(&[1.0, 0.0], &[-a, a, b, -b], dt, &mut out);
    assert!(
        (out[0] - 0.2).abs() <= 1e-12 && (out[1] - 0.8).abs() <= 1e-12,
        "{out:?}"
    );
}

#[test]
fn the_kernel_of_a_generator_is_its_euler_step_or_its_exponential_row_by_row() {
    let r = [[-1.1, 0.4, 0.7], [0.2, -0.5, 0.3], [1.6, 0.9, -2.5]];
    let dt = 0.3;
    let mut k = [9.0; 9];
    kernel_of_generator(r.as_flattened(), dt, false, &mut k);
    for x in 0..3 {
        for y in 0..3 {
            let identity = if x == y { 1.0 } else { 0.0 };
            assert_eq!(
                k[3 * x + y],
                identity + dt * r[x][y],
                "Euler entry ({x}, {y})"
            );
        }
        // a stochastic row (to rounding), since R's rows sum to 0
        assert!((k[3 * x..3 * x + 3].iter().sum::<f64>() - 1.0).abs() <= 1e-15);
    }
    kernel_of_generator(r.as_flattened(), dt, true, &mut k);
    let e = expm3(r.map(|row| row.map(|v| v * dt)));
    for x in 0..3 {
        for y in 0..3 {
            assert!(
                (k[3 * x + y] - e[x][y]).abs() <= 1e-14,
                "exp entry ({x}, {y})"
            );
        }
    }
}

#[test]
fn the_relaxed_simulator_is_the_relaxed_model_at_the_clipped_action_and_a_sampled_outcome() {
    // cyber with a common noise of three outcomes on v_H
    let model = super::robust::noisy_cyber();
    let sim = Relaxed::new(super::robust::noisy_cyber()).unwrap();
    assert_eq!((sim.state_dim(), sim.action_dim()), (4, 4));
    assert_eq!(sim.action_bounds(), (0.0, 1.0));
    assert_eq!(sim.gamma(), model.gamma());
    assert_eq!(sim.dt(), 0.2);
    let rel = model.relaxed().unwrap();
    let m = [0.1, 0.2, 0.3, 0.4];
    let a = [1.5, -0.2, 0.3, 0.7];
    let clipped = [1.0, 0.0, 0.3, 0.7];
    let mut seen = [0; 3];
    let mut rng = Pcg64::seed_from_u64(5);
    for _ in 0..40 {
        let mut twin = rng.clone();
        let e = sample_outcome(model.noise_probs(), &mut twin);
        seen[e] += 1;
        let mut out = [0.0; 4];
        let r = sim.sample_step(&m, &a, &mut rng, &mut out);
        let mut want = [0.0; 4];
        rel.step_relaxed(&m, &clipped, e, &mut want);
        assert_eq!(r, rel.reward_relaxed(&m, &clipped));
        assert!(r < -0.01, "cyber's cost is a negative reward: {r}");
        assert_eq!(out, want);
        // the draw consumed is the outcome's
        assert_eq!(rng.random::<u64>(), twin.random::<u64>());
    }
    assert!(seen.iter().all(|&n| n > 0), "{seen:?}");
    let mut r1 = Pcg64::seed_from_u64(8);
    let mut r2 = Pcg64::seed_from_u64(8);
    let x = sim.sample_initial(&mut r1);
    assert_eq!(x, mfrl::simplex::uniform_simplex(4, &mut r2));
    assert_eq!(x.len(), 4);
    assert!(Relaxed::new(Plain)
        .err()
        .unwrap()
        .to_string()
        .contains("relaxed model"));
}

#[test]
fn the_sampled_simulator_is_the_known_model_at_a_sampled_outcome() {
    let sim = Sampled::new(Plain);
    assert_eq!(
        (sim.n_states(), sim.n_actions(), sim.n_feedbacks()),
        (3, 2, 8)
    );
    assert_eq!(sim.gamma(), 0.9);
    let os = sim.outcomes().expect("a known model shows its outcomes");
    assert_eq!(os.nominal_probs(), &[0.25, 0.75]);
    let mu = [0.5, 0.3, 0.2];
    let mut rng = Pcg64::seed_from_u64(11);
    let mut seen = [0; 2];
    for j in 0..8 {
        for _ in 0..8 {
            let mut twin = rng.clone();
            let e = sample_outcome(&[0.25, 0.75], &mut twin);
            seen[e] += 1;
            let mut out = [0.0; 3];
            let r = sim.sample_step(&mu, j, &mut rng, &mut out);
            let mut want = [0.0; 3];
            Plain.step(&mu, j, e, &mut want);
            assert_eq!((r, out), (Plain.reward(&mu, j), want));
            assert_eq!(rng.random::<u64>(), twin.random::<u64>());
            // the trait's sampler draws the same outcome with the same draw
            let mut t1 = Pcg64::seed_from_u64(j as u64);
            let mut t2 = t1.clone();
            assert_eq!(
                os.sample_outcome(&mut t1),
                sample_outcome(&[0.25, 0.75], &mut t2)
            );
        }
        let mut out = [0.0; 3];
        let r = os.step_at(&mu, j, 1, &mut out);
        let mut want = [0.0; 3];
        Plain.step(&mu, j, 1, &mut want);
        assert_eq!((r, out), (Plain.reward(&mu, j), want));
    }
    assert!(seen[0] > 0 && seen[1] > 0, "{seen:?}");
    let mut count = [0; 2];
    let mut rng = Pcg64::seed_from_u64(3);
    for _ in 0..400 {
        count[os.sample_outcome(&mut rng)] += 1;
    }
    // 0.25 of 400: 100 ± 8.7 (σ)
    assert!((count[0] as f64 - 100.0).abs() < 45.0, "{count:?}");
    // a simulator that does not forward its outcomes hides them
    struct Hidden;
    impl Simulator for Hidden {
        fn n_states(&self) -> usize {
            1
        }
        fn n_actions(&self) -> usize {
            1
        }
        fn n_feedbacks(&self) -> usize {
            1
        }
        fn gamma(&self) -> f64 {
            0.5
        }
        fn sample_step(&self, mu: &[f64], _j: usize, _rng: &mut Pcg64, out: &mut [f64]) -> f64 {
            out.copy_from_slice(mu);
            0.0
        }
    }
    assert!(Hidden.outcomes().is_none());
}

#[test]
fn the_horizon_is_rounded_to_steps_and_checked() {
    assert_eq!(horizon_steps(2.0, 0.5).unwrap(), 4);
    assert_eq!(horizon_steps(1.0, 0.3).unwrap(), 3);
    assert_eq!(horizon_steps(0.0, 0.2).unwrap(), 0);
    // u32::MAX steps is the largest accepted
    assert_eq!(
        horizon_steps(u32::MAX as f64, 1.0).unwrap(),
        u32::MAX as usize
    );
    for bad in [
        -1.0,
        -1e-9,
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        1e10,
    ] {
        let e = horizon_steps(bad, 1.0).unwrap_err().to_string();
        assert!(e.contains("horizon"), "{bad}: {e}");
    }
}

#[test]
fn a_non_finite_action_keeps_the_distribution_and_returns_nan() {
    let m = [0.2, 0.3, 0.5];
    let mut out = [9.0; 3];
    assert_eq!(non_finite_action(&m, &[0.1, 2.0, -3.0], &mut out), None);
    assert_eq!(out, [9.0; 3]);
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let r = non_finite_action(&m, &[0.1, bad, 0.3], &mut out);
        assert!(r.unwrap().is_nan());
        assert_eq!(out, m);
        out = [9.0; 3];
    }
}

#[test]
fn the_noise_sampler_draws_its_law_with_one_uniform() {
    // one outcome: 0, and no draw
    let mut rng = Pcg64::seed_from_u64(1);
    let mut twin = rng.clone();
    assert_eq!(sample_outcome(&[1.0], &mut rng), 0);
    assert_eq!(rng.random::<u64>(), twin.random::<u64>());
    // otherwise one draw each
    let mut twin = rng.clone();
    sample_outcome(&[0.5, 0.5], &mut rng);
    let _: f64 = twin.random();
    assert_eq!(rng.random::<u64>(), twin.random::<u64>());
    // the frequencies of 2·10⁵ draws, each within 5σ (σ ≤ 1.2·10⁻³)
    let p = [0.2, 0.3, 0.5];
    let n = 200_000;
    let mut count = [0usize; 3];
    for _ in 0..n {
        count[sample_outcome(&p, &mut rng)] += 1;
    }
    for i in 0..3 {
        let f = count[i] as f64 / n as f64;
        let sigma = (p[i] * (1.0 - p[i]) / n as f64).sqrt();
        assert!((f - p[i]).abs() < 5.0 * sigma, "outcome {i}: {f}");
    }
    // the draw u = 0 exactly (a generator whose next output is 0: from state 0 its step lands on
    // the increment 2⁶⁴ + 1, whose two halves XOR to 0) does not draw an outcome of probability 0:
    // outcome i is drawn for u in [p₀ + … + p_{i−1}, p₀ + … + p_i), an empty set when p_i = 0
    let zero: Pcg64 =
        serde_json::from_str(r#"{"state": 0, "increment": 18446744073709551617}"#).unwrap();
    assert_eq!(zero.clone().random::<f64>(), 0.0);
    assert_eq!(sample_outcome(&[0.0, 1.0], &mut zero.clone()), 1);
    assert_eq!(sample_outcome(&[0.0, 0.0, 0.5, 0.5], &mut zero.clone()), 2);
    assert_eq!(sample_outcome(&[0.5, 0.5], &mut zero.clone()), 0);
    // a law whose partial sums end below 1 gives the rest to its last outcome
    let mut count = [0usize; 4];
    for _ in 0..20_000 {
        count[sample_outcome(&[0.5, 0.25], &mut rng)] += 1;
    }
    assert_eq!(count[2] + count[3], 0);
    assert!(count[1] > 9_000, "{count:?}");
}

#[test]
fn stream_seeds_have_fixed_bits() {
    // computed by an independent implementation of the documented mix (splitmix64 over the parts)
    // in Python, with explicit 64-bit masks; a change here changes every Monte-Carlo estimate:
    //   M = 2**64 - 1
    //   def ss(parts):
    //       h = 0x9e3779b97f4a7c15
    //       for p in parts:
    //           h ^= (p + 0x9e3779b97f4a7c15 + ((h << 6) & M) + (h >> 2)) & M
    //           z = ((h ^ (h >> 30)) * 0xbf58476d1ce4e5b9) & M
    //           z = ((z ^ (z >> 27)) * 0x94d049bb133111eb) & M
    //           h = z ^ (z >> 31)
    //       return h
    assert_eq!(stream_seed(&[]), 0x9e37_79b9_7f4a_7c15);
    assert_eq!(stream_seed(&[0]), 0xac21_48d9_c5bb_8f75);
    assert_eq!(stream_seed(&[1]), 0xa5c9_1e07_585a_c29e);
    assert_eq!(stream_seed(&[20261214, 3, 7]), 0xfa8a_fc49_1c33_7a60);
    assert_eq!(stream_seed(&[7, 3, 20261214]), 0x2e6a_71ab_0666_3725);
    assert_eq!(stream_seed(&[u64::MAX]), 0x0c12_d1d1_dc24_ef77);
}

#[test]
fn a_noise_law_is_checked() {
    assert!(check_noise("p", &[0.25, 0.75]).is_ok());
    assert!(check_noise("p", &[1.0]).is_ok());
    // within 1e-9 of 1
    assert!(check_noise("p", &[0.5, 0.5 + 5e-10]).is_ok());
    for (bad, what) in [
        (vec![], "p.prob"),
        (vec![0.5, 0.4], "p.prob (sum)"),
        (vec![0.5, 0.5 + 2e-9], "p.prob (sum)"),
        (vec![1.5, -0.5], "p.prob[0]"),
        (vec![0.5, f64::NAN], "p.prob[1]"),
    ] {
        let e = check_noise("p", &bad).unwrap_err().to_string();
        assert!(e.contains(what), "{bad:?}: {e}");
    }
}

#[test]
fn a_pair_is_checked_by_its_fast_path_as_by_the_full_check() {
    let m = Plain;
    let mu = [0.5, 0.3, 0.2];
    assert!(check_pair(&m, &mu, 1, 0.1, 0, &[0.2, 0.3, 0.5]).is_ok());
    assert!(check_pair(&m, &mu, 1, 2.5, 0, &[0.2, 0.3, 0.5]).is_ok());
    let bad_reward = check_pair(&m, &mu, 1, 2.6, 0, &[0.2, 0.3, 0.5]).unwrap_err();
    assert!(bad_reward.to_string().contains("reward"), "{bad_reward}");
    assert!(check_pair(&m, &mu, 1, f64::NAN, 0, &[0.2, 0.3, 0.5]).is_err());
    // summing to 1 but with a negative entry, or with an entry too many or too few
    for next in [
        &[1.5, -0.25, -0.25][..],
        &[0.2, 0.3, 0.5, 0.0][..],
        &[0.5, 0.5][..],
        &[0.2, 0.3, 0.6][..],
        &[0.2, f64::INFINITY, 0.5][..],
        &[0.0, 0.0, 0.0][..],
    ] {
        let e = check_pair(&m, &mu, 1, 0.1, 1, next)
            .unwrap_err()
            .to_string();
        assert!(e.contains("model step"), "{next:?}: {e}");
    }
}
