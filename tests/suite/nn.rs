#![allow(clippy::needless_range_loop)]
//! The network core: exact gradients against central finite differences (proptest over random
//! shapes and inputs, relative error below 1e-6), serde round trip bit for bit, Adam descends.

use super::common;
use common::cases;

use mfrl::learn::nn::{flush_subnormals, Activation, Adam, Mlp, Tape};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

/// loss = Σ c ∘ out, a linear functional, so d loss/d out = c.
fn loss(net: &Mlp, x: &[f64], batch: usize, c: &[f64]) -> f64 {
    let mut t = Tape::default();
    net.forward(x, batch, &mut t)
        .iter()
        .zip(c)
        .map(|(o, c)| o * c)
        .sum()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / (a.abs() + b.abs()).max(1e-6)
}

/// The pre-activations of every hidden and output layer, computed here from the documented layout
/// (per layer W, n_out × n_in column-major, then b) with plain loops, independently of `forward`.
fn pre_activations(net: &Mlp, x: &[f64], batch: usize) -> Vec<f64> {
    let mut a = x.to_vec();
    let mut all = Vec::new();
    for ly in &net.layers {
        let w = &net.params[ly.offset..ly.offset + ly.n_out * ly.n_in];
        let b = &net.params[ly.offset + ly.n_out * ly.n_in..ly.offset + ly.n_out * (ly.n_in + 1)];
        let mut next = vec![0.0; batch * ly.n_out];
        for r in 0..batch {
            for o in 0..ly.n_out {
                let z = b[o]
                    + (0..ly.n_in)
                        .map(|i| w[o + i * ly.n_out] * a[r * ly.n_in + i])
                        .sum::<f64>();
                all.push(z);
                next[r * ly.n_out + o] = match ly.act {
                    Activation::Identity => z,
                    Activation::Relu => z.max(0.0),
                    Activation::Tanh => z.tanh(),
                    Activation::Sigmoid => 1.0 / (1.0 + (-z).exp()),
                };
            }
        }
        a = next;
    }
    all
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(cases(64)))]

    #[test]
    fn gradients_match_central_differences(
        seed in any::<u64>(),
        n_in in 1usize..5, h1 in 1usize..6, h2 in 1usize..6, n_out in 1usize..4, batch in 1usize..4,
        hidden in prop::sample::select(vec![Activation::Tanh, Activation::Relu]),
        out in prop::sample::select(vec![Activation::Identity, Activation::Sigmoid, Activation::Tanh]),
    ) {
        let mut rng = Pcg64::seed_from_u64(seed);
        let mut net = Mlp::new(&[n_in, h1, h2, n_out], hidden, out, 1.7, &mut rng);
        // larger weights than the init, so that every layer matters
        for p in net.params.iter_mut() { *p = rng.random_range(-1.0..1.0); }
        let x: Vec<f64> = (0..batch * n_in).map(|_| rng.random_range(-1.0..1.0)).collect();
        let c: Vec<f64> = (0..batch * n_out).map(|_| rng.random_range(-1.0..1.0)).collect();
        // A ReLU kink within reach of the difference quotient makes it meaningless there: a
        // perturbation h of one parameter or input moves a pre-activation by at most h·(1 + Σ|w|·|a|),
        // below 1e-4 here, so inputs with every pre-activation at least 1e-3 from 0 are kept (the
        // filter is on the input, never on the outcome of the comparison).
        prop_assume!(hidden != Activation::Relu || pre_activations(&net, &x, batch).iter().all(|z| z.abs() > 1e-3));
        let mut tape = Tape::default();
        net.forward(&x, batch, &mut tape);
        let mut g = vec![0.0; net.params.len()];
        let mut gx = vec![0.0; x.len()];
        net.backward(&mut tape, &c, &mut g, Some(&mut gx));
        let h = 1e-6;
        for k in 0..net.params.len() {
            let keep = net.params[k];
            net.params[k] = keep + h;
            let up = loss(&net, &x, batch, &c);
            net.params[k] = keep - h;
            let dn = loss(&net, &x, batch, &c);
            net.params[k] = keep;
            let fd = (up - dn) / (2.0 * h);
            prop_assert!(rel(fd, g[k]) < 1e-6 || (fd - g[k]).abs() < 1e-9, "param {k}: fd {fd} vs {}", g[k]);
        }
        let mut xx = x.clone();
        for k in 0..x.len() {
            xx[k] = x[k] + h;
            let up = loss(&net, &xx, batch, &c);
            xx[k] = x[k] - h;
            let dn = loss(&net, &xx, batch, &c);
            xx[k] = x[k];
            let fd = (up - dn) / (2.0 * h);
            prop_assert!(rel(fd, gx[k]) < 1e-6 || (fd - gx[k]).abs() < 1e-9, "input {k}: fd {fd} vs {}", gx[k]);
        }
    }
}

/// Smooth activations everywhere: no kinks, so every case must pass (no assumption filtering).
#[test]
fn tanh_network_gradients_exact() {
    let mut rng = Pcg64::seed_from_u64(5);
    let mut net = Mlp::new(
        &[3, 7, 5, 2],
        Activation::Tanh,
        Activation::Sigmoid,
        2.0,
        &mut rng,
    );
    for p in net.params.iter_mut() {
        *p = rng.random_range(-1.0..1.0);
    }
    let x: Vec<f64> = (0..9).map(|_| rng.random_range(-1.0..1.0)).collect();
    let c = vec![0.3, -1.2, 0.7, 0.1, -0.4, 0.9];
    let mut tape = Tape::default();
    net.forward(&x, 3, &mut tape);
    let mut g = vec![0.0; net.params.len()];
    net.backward(&mut tape, &c, &mut g, None);
    let mut worst: f64 = 0.0;
    for k in 0..net.params.len() {
        let keep = net.params[k];
        net.params[k] = keep + 1e-6;
        let up = loss(&net, &x, 3, &c);
        net.params[k] = keep - 1e-6;
        let dn = loss(&net, &x, 3, &c);
        net.params[k] = keep;
        let fd = (up - dn) / 2e-6;
        // rounding in the difference quotient is ~1e-16/h = 1e-10 absolute: below 1e-9 a relative
        // error says nothing
        if (fd - g[k]).abs() > 1e-9 {
            worst = worst.max(rel(fd, g[k]));
        }
    }
    assert!(worst < 1e-6, "{worst}");
}

/// A dead ReLU unit (a = 0) passes no gradient back, even an infinite one: its incoming weight
/// and bias get 0, where multiplying the gradient by σ' = 0 would give ∞·0 = NaN. The network
/// 1 → 2 → 1 with hidden weights (1, −1), zero biases and output weights (1, 1) at x = 0.5 has
/// the hidden pre-activations (0.5, −0.5), so unit 1 is dead; d loss/d out = +∞.
#[test]
fn a_dead_relu_unit_passes_no_gradient_even_an_infinite_one() {
    let mut rng = Pcg64::seed_from_u64(4);
    let mut net = Mlp::<f64>::new(
        &[1, 2, 1],
        Activation::Relu,
        Activation::Identity,
        1.0,
        &mut rng,
    );
    let (l0, l1) = (net.layers[0].offset, net.layers[1].offset);
    net.params[l0..l0 + 4].copy_from_slice(&[1.0, -1.0, 0.0, 0.0]);
    net.params[l1..l1 + 3].copy_from_slice(&[1.0, 1.0, 0.0]);
    let mut tape = Tape::default();
    assert_eq!(net.forward(&[0.5], 1, &mut tape), &[0.5]);
    let mut g = vec![f64::NAN; net.params.len()];
    net.backward(&mut tape, &[f64::INFINITY], &mut g, None);
    // unit 0 (alive): weight and bias get +∞; unit 1 (dead): exactly 0
    assert_eq!(g[l0], f64::INFINITY, "{g:?}");
    assert_eq!(g[l0 + 2], f64::INFINITY, "{g:?}");
    assert_eq!(g[l0 + 1], 0.0, "{g:?}");
    assert_eq!(g[l0 + 3], 0.0, "{g:?}");
}

/// The widths a network reports are its first layer's inputs and its last layer's outputs, and
/// a forward pass gives batch × n_out outputs.
#[test]
fn widths_are_the_first_inputs_and_the_last_outputs() {
    let mut rng = Pcg64::seed_from_u64(9);
    for sizes in [vec![3, 7, 5, 2], vec![4, 1], vec![1, 6, 3]] {
        let net = Mlp::<f64>::new(
            &sizes,
            Activation::Relu,
            Activation::Identity,
            1.0,
            &mut rng,
        );
        assert_eq!(net.n_in(), sizes[0], "{sizes:?}");
        assert_eq!(net.n_out(), *sizes.last().unwrap(), "{sizes:?}");
        let mut tape = Tape::default();
        let out = net.forward(&vec![0.5; 2 * sizes[0]], 2, &mut tape);
        assert_eq!(out.len(), 2 * net.n_out(), "{sizes:?}");
    }
}

#[test]
fn save_then_load_gives_the_same_outputs_bit_for_bit() {
    let mut rng = Pcg64::seed_from_u64(9);
    let net: Mlp = Mlp::new(
        &[4, 30, 30, 4],
        Activation::Relu,
        Activation::Sigmoid,
        1.0,
        &mut rng,
    );
    let text = serde_json::to_string(&net).unwrap();
    let back: Mlp = serde_json::from_str(&text).unwrap();
    assert!(net
        .params
        .iter()
        .zip(&back.params)
        .all(|(a, b)| a.to_bits() == b.to_bits()));
    let x: Vec<f64> = (0..8).map(|_| rng.random::<f64>()).collect();
    let (mut t1, mut t2) = (Tape::default(), Tape::default());
    let (o1, o2) = (
        net.forward(&x, 2, &mut t1).to_vec(),
        back.forward(&x, 2, &mut t2).to_vec(),
    );
    assert!(o1.iter().zip(&o2).all(|(a, b)| a.to_bits() == b.to_bits()));
}

/// Adam fits a linear regression target: the loss falls by 100× in 2000 steps.
#[test]
fn adam_descends() {
    let mut rng = Pcg64::seed_from_u64(2);
    let mut net = Mlp::new(
        &[2, 16, 1],
        Activation::Tanh,
        Activation::Identity,
        1.0,
        &mut rng,
    );
    let mut adam = Adam::new(net.params.len(), 1e-2);
    let data: Vec<f64> = (0..64).map(|_| rng.random_range(-1.0..1.0)).collect();
    let target: Vec<f64> = data.chunks(2).map(|p| 0.5 * p[0] - 0.3 * p[1]).collect();
    let mse = |net: &Mlp| {
        let mut t = Tape::default();
        net.forward(&data, 32, &mut t)
            .iter()
            .zip(&target)
            .map(|(o, y)| (o - y).powi(2))
            .sum::<f64>()
            / 32.0
    };
    let l0 = mse(&net);
    for _ in 0..2000 {
        let mut t = Tape::default();
        let out = net.forward(&data, 32, &mut t).to_vec();
        let d: Vec<f64> = out
            .iter()
            .zip(&target)
            .map(|(o, y)| 2.0 * (o - y) / 32.0)
            .collect();
        let mut g = vec![0.0; net.params.len()];
        net.backward(&mut t, &d, &mut g, None);
        adam.step(&mut net.params, &g);
    }
    assert!(mse(&net) < l0 / 100.0, "{} vs {l0}", mse(&net));
}

/// The f32 network is the f64 one rounded: with the same (f32-representable) parameters and inputs,
/// outputs, parameter gradients and input gradients agree to f32 precision. The f32 products are
/// the kernels of src/learn/kernels.rs, the f64 ones faer's, so this checks the kernels' wiring
/// (the forward layout, dW through xᵀ's strides, dX and the critic's column block) on widths and a
/// batch that reach every tail (37 and 29 units, batch 7). Each is compared in absolute error
/// against its largest entry: measured 7·10⁻⁸ to 3·10⁻⁷ of it (`--nocapture` prints them); the
/// bound 1e-5 is f32's precision (6·10⁻⁸) with room for three layers, far below one dropped term.
#[test]
fn f32_network_agrees_with_f64() {
    let mut rng = Pcg64::seed_from_u64(11);
    let n64: Mlp<f64> = Mlp::new(
        &[5, 37, 29, 3],
        Activation::Tanh,
        Activation::Tanh,
        2.0,
        &mut rng,
    );
    let n32 = Mlp::<f32> {
        layers: n64.layers.clone(),
        params: n64.params.iter().map(|&p| p as f32).collect(),
        out_scale: 2.0,
    };
    let n64 = Mlp::<f64> {
        params: n32.params.iter().map(|&p| p as f64).collect(),
        ..n64
    };
    let batch = 7;
    let x: Vec<f32> = (0..batch * 5)
        .map(|_| rng.random_range(-1.0f32..1.0))
        .collect();
    let x64: Vec<f64> = x.iter().map(|&v| v as f64).collect();
    let (mut t32, mut t64) = (Tape::default(), Tape::default());
    let o32 = n32.forward(&x, batch, &mut t32).to_vec();
    let o64 = n64.forward(&x64, batch, &mut t64).to_vec();
    let c: Vec<f64> = (0..batch * 3)
        .map(|_| rng.random_range(-1.0..1.0))
        .collect();
    let c32: Vec<f32> = c.iter().map(|&v| v as f32).collect();
    let mut g32 = vec![0.0f32; n32.params.len()];
    let mut g64 = vec![0.0f64; n64.params.len()];
    let mut d32 = vec![0.0f32; batch * 5];
    let mut d64 = vec![0.0f64; batch * 5];
    n32.backward(&mut t32, &c32, &mut g32, Some(&mut d32));
    n64.backward(&mut t64, &c, &mut g64, Some(&mut d64));
    let mut cols32 = vec![0.0f32; batch * 3];
    let mut cols64 = vec![0.0f64; batch * 3];
    n32.backward_input_cols(&mut t32, &c32, 1..4, &mut cols32);
    n64.backward_input_cols(&mut t64, &c, 1..4, &mut cols64);
    let close = |a: &[f32], b: &[f64]| {
        let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(scale > 0.0);
        let worst = a
            .iter()
            .zip(b)
            .map(|(x, y)| (*x as f64 - y).abs() / scale)
            .fold(0.0f64, f64::max);
        assert!(worst < 1e-5, "{worst:e} of the largest");
        worst
    };
    let worst = [
        close(&o32, &o64),
        close(&g32, &g64),
        close(&d32, &d64),
        close(&cols32, &cols64),
    ];
    // the column block is the full input gradient's columns 1..4
    for r in 0..batch {
        for j in 0..3 {
            assert_eq!(cols32[r * 3 + j].to_bits(), d32[r * 5 + 1 + j].to_bits());
        }
    }
    eprintln!("outputs, gradients, input gradients, columns: {worst:?} of the largest");
}

/// Adam's step against Kingma & Ba's Algorithm 1 as the paper writes it (m̂ = m/(1 − β₁ᵗ),
/// v̂ = v/(1 − β₂ᵗ), θ ← θ − α·m̂/(√v̂ + ε)), in f64, over 60 steps of random gradients on 37
/// parameters (not a multiple of a vector width), with a learning rate and moments of its own
/// (lr 3e-2, β₁ 0.8, β₂ 0.99, ε 1e-3: an ε that matters beside √v̂, and β's that no swap of the
/// two defaults leaves unchanged). The step uses §2's efficient form, equal in real arithmetic,
/// so the two agree to rounding: measured, θ to 1.4e-16 and the moments exactly (they are the
/// same recursion, in the same order; absolute, values of order 1); asserted, 1e-14 (45–90 ulps
/// at 0.5–1, far under any change of α, β, ε or t). Then the bias correction's end: at t = 2⁴⁰
/// (where β^t underflows to 0 and `t` is clamped before `powi`) one step is the uncorrected update
/// θ − α·m/(√v + ε), bit for bit (α_t = α and ε̂ = ε exactly there, the same operations).
#[test]
fn adam_is_kingma_and_ba_algorithm_1() {
    let mut rng = Pcg64::seed_from_u64(13);
    let n = 37;
    let (lr, b1, b2, eps) = (3e-2, 0.8, 0.99, 1e-3);
    let mut adam = Adam::<f64>::new(n, lr);
    (adam.beta1, adam.beta2, adam.eps) = (b1, b2, eps);
    let mut theta: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
    let (mut r_theta, mut r_m, mut r_v) = (theta.clone(), vec![0.0; n], vec![0.0; n]);
    let mut worst = [0.0f64; 3];
    for t in 1..=60 {
        let g: Vec<f64> = (0..n).map(|_| rng.random_range(-2.0..2.0)).collect();
        adam.step(&mut theta, &g);
        assert_eq!(adam.t, t as u64);
        for i in 0..n {
            r_m[i] = b1 * r_m[i] + (1.0 - b1) * g[i];
            r_v[i] = b2 * r_v[i] + (1.0 - b2) * g[i] * g[i];
            let m_hat = r_m[i] / (1.0 - b1.powi(t));
            let v_hat = r_v[i] / (1.0 - b2.powi(t));
            r_theta[i] -= lr * m_hat / (v_hat.sqrt() + eps);
            let e = [
                (theta[i] - r_theta[i]).abs(),
                (adam.m[i] - r_m[i]).abs(),
                (adam.v[i] - r_v[i]).abs(),
            ];
            for (w, e) in worst.iter_mut().zip(e) {
                *w = w.max(e);
            }
        }
    }
    eprintln!("θ, m, v: largest differences from Algorithm 1 {worst:?}");
    assert!(worst.iter().all(|&w| w <= 1e-14), "{worst:?}");

    adam.t = 1 << 40;
    let g: Vec<f64> = (0..n).map(|_| rng.random_range(-2.0..2.0)).collect();
    let before = theta.clone();
    adam.step(&mut theta, &g);
    assert_eq!(adam.t, (1 << 40) + 1);
    for i in 0..n {
        r_m[i] = b1 * r_m[i] + (1.0 - b1) * g[i];
        r_v[i] = b2 * r_v[i] + (1.0 - b2) * g[i] * g[i];
        let want = before[i] - lr * r_m[i] / (r_v[i].sqrt() + eps);
        assert_eq!(
            theta[i].to_bits(),
            want.to_bits(),
            "parameter {i} at t = 2^40 + 1: {} against {want}",
            theta[i]
        );
    }
}

/// The fused Adam step with soft target update gives the same bits as Adam then the soft update.
#[test]
fn fused_adam_and_soft_update_match_two_passes() {
    let mut rng = Pcg64::seed_from_u64(4);
    let n = 1003; // not a multiple of any vector width
    let p0: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
    let t0: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
    let (mut a1, mut a2) = (Adam::new(n, 1e-3), Adam::new(n, 1e-3));
    let (mut p1, mut p2, mut t1, mut t2) = (p0.clone(), p0.clone(), t0.clone(), t0.clone());
    for _ in 0..5 {
        let g: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
        a1.step(&mut p1, &g);
        for (t, &p) in t1.iter_mut().zip(&p1) {
            *t = 1e-2 * p + (1.0 - 1e-2) * *t;
        }
        a2.step_and_track(&mut p2, &g, &mut t2, 1e-2);
    }
    let b = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(b(&p1), b(&p2));
    assert_eq!(b(&t1), b(&t2));
    assert_eq!(b(&a1.v), b(&a2.v));
}

/// `soft_update_from` is the soft target update θ' ← τθ + (1 − τ)θ' (Algorithm 2), the same
/// arithmetic as the fused step's above, bit for bit.
#[test]
fn soft_update_from_is_the_soft_target_update() {
    let mut rng = Pcg64::seed_from_u64(12);
    let sizes = [3, 5, 2];
    let src = Mlp::<f64>::new(
        &sizes,
        Activation::Relu,
        Activation::Identity,
        1.0,
        &mut rng,
    );
    let mut tgt = Mlp::<f64>::new(
        &sizes,
        Activation::Relu,
        Activation::Identity,
        1.0,
        &mut rng,
    );
    let before = tgt.params.clone();
    tgt.soft_update_from(&src, 1e-2);
    for k in 0..before.len() {
        let want = 1e-2 * src.params[k] + (1.0 - 1e-2) * before[k];
        assert_eq!(tgt.params[k].to_bits(), want.to_bits(), "parameter {k}");
    }
    assert!(tgt.params != before);
}

/// Inside `flush_subnormals` a product below the smallest normal is 0; outside it is not, and the
/// mode is restored afterwards.
#[test]
fn flush_subnormals_flushes_inside_only() {
    let tiny = std::hint::black_box(f32::MIN_POSITIVE);
    let half = std::hint::black_box(0.5f32);
    let outside = tiny * half;
    assert!(outside > 0.0 && !outside.is_normal());
    // black_box on the product pins the multiply inside the call (see the nested test below)
    let inside = flush_subnormals(|| {
        std::hint::black_box(std::hint::black_box(tiny) * std::hint::black_box(half))
    });
    if cfg!(target_arch = "x86_64") {
        assert_eq!(inside, 0.0);
    }
    let after = std::hint::black_box(tiny) * std::hint::black_box(half);
    assert_eq!(after.to_bits(), outside.to_bits());
}

/// A nested `flush_subnormals` (a caller that already flushes, as a learner inside a harness that
/// flushes may be) keeps flushing: the mode is set by or-ing its bits in, not by toggling them, and
/// the inner call's restore leaves the outer call's mode. (The nn run's survivor: `old | 0x8040`
/// made `old ^ 0x8040`, which clears the bits an outer call set.)
#[test]
fn a_nested_flush_subnormals_still_flushes() {
    let tiny = std::hint::black_box(f32::MIN_POSITIVE);
    let half = std::hint::black_box(0.5f32);
    // the product passes through black_box, so that it is computed where it is written: the
    // compiler assumes the default floating-point mode and may move a multiply across the asm
    // that sets it (without this, the outer call's product came out unflushed at opt-level 1)
    let product = || std::hint::black_box(std::hint::black_box(tiny) * std::hint::black_box(half));
    let (inner, after_inner) = flush_subnormals(|| (flush_subnormals(product), product()));
    if cfg!(target_arch = "x86_64") {
        assert_eq!(inner.to_bits(), 0.0f32.to_bits(), "the nested call");
        assert_eq!(
            after_inner.to_bits(),
            0.0f32.to_bits(),
            "the outer call after it"
        );
    }
    let after = product();
    assert!(
        after > 0.0 && !after.is_normal(),
        "restored outside: {after:e}"
    );
}

/// `backward_input_cols` (the critic's gradient in its action columns, used by the actor update)
/// against central finite differences of the loss in those input columns, on a ReLU network whose
/// pre-activations are all farther from 0 than a perturbation h = 1e-6 of one input can move them
/// (h·Π‖W_l‖_∞, ReLU being 1-Lipschitz; asserted), so no central quotient straddles a kink and all
/// 15 entries are compared; then `backward_input` (every column) against the full backward pass's
/// input gradient and those columns, bit for bit.
#[test]
fn input_gradient_of_some_columns() {
    let mut rng = Pcg64::seed_from_u64(8);
    let net: Mlp = Mlp::new(
        &[7, 12, 9, 1],
        Activation::Relu,
        Activation::Identity,
        1.0,
        &mut rng,
    );
    let x: Vec<f64> = (0..5 * 7).map(|_| rng.random_range(-1.0..1.0)).collect();
    let h = 1e-6;
    // how far a change h of one input can move any pre-activation: h times the product of the
    // layers' ℓ∞ operator norms max_o Σ_i |W_oi| (W is n_out × n_in, column-major)
    let reach = h * net
        .layers
        .iter()
        .map(|ly| {
            let w = &net.params[ly.offset..ly.offset + ly.n_out * ly.n_in];
            (0..ly.n_out)
                .map(|o| (0..ly.n_in).map(|i| w[o + i * ly.n_out].abs()).sum::<f64>())
                .fold(0.0, f64::max)
        })
        .product::<f64>();
    let nearest = pre_activations(&net, &x, 5)
        .iter()
        .fold(f64::INFINITY, |m, z| m.min(z.abs()));
    assert!(
        nearest > reach && reach > 0.0,
        "a pre-activation {nearest} within reach {reach} of a kink"
    );
    let mut t = Tape::default();
    net.forward(&x, 5, &mut t);
    let d = vec![0.2; 5];
    let mut some = vec![0.0; 5 * 3];
    net.backward_input_cols(&mut t, &d, 4..7, &mut some);
    let mut xx = x.clone();
    for b in 0..5 {
        for c in 0..3 {
            let k = b * 7 + 4 + c;
            xx[k] = x[k] + h;
            let up = loss(&net, &xx, 5, &d);
            xx[k] = x[k] - h;
            let dn = loss(&net, &xx, 5, &d);
            xx[k] = x[k];
            let fd = (up - dn) / (2.0 * h);
            assert!(
                rel(fd, some[b * 3 + c]) < 1e-6 || (fd - some[b * 3 + c]).abs() < 1e-9,
                "{fd} vs {}",
                some[b * 3 + c]
            );
        }
    }
    // every column: backward_input gives the bits of the full backward pass's input gradient,
    // and its columns 4..7 are the ones above
    let mut all = vec![f64::NAN; 5 * 7];
    net.backward_input(&mut t, &d, &mut all);
    let mut g = vec![0.0; net.params.len()];
    let mut full = vec![f64::NAN; 5 * 7];
    net.backward(&mut t, &d, &mut g, Some(&mut full));
    assert_eq!(
        all.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
        full.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
    );
    for b in 0..5 {
        for c in 0..3 {
            assert_eq!(all[b * 7 + 4 + c].to_bits(), some[b * 3 + c].to_bits());
        }
    }
    assert!(
        all.iter().all(|v| v.is_finite()) && all.iter().any(|v| *v != 0.0),
        "{all:?}"
    );
}

/// The tape keeps the backward pass's buffers between calls (so that a DDPG step allocates
/// nothing): a backward pass on a tape that a larger network's passes left full of other values
/// gives the same bits as on a fresh tape, for the parameter gradient, the input gradient and
/// some input columns, in f64 and f32.
#[test]
fn a_reused_tape_gives_the_bits_of_a_fresh_one() {
    fn check<T: mfrl::learn::nn::Real>(seed: u64) {
        let mut rng = Pcg64::seed_from_u64(seed);
        let big: Mlp<T> = Mlp::new(
            &[9, 40, 33, 2],
            Activation::Tanh,
            Activation::Identity,
            2.0,
            &mut rng,
        );
        let net: Mlp<T> = Mlp::new(
            &[5, 12, 7, 1],
            Activation::Relu,
            Activation::Tanh,
            3.0,
            &mut rng,
        );
        let batch = 6;
        let of = |v: Vec<f64>| v.into_iter().map(T::of).collect::<Vec<T>>();
        let xb = of((0..8 * 9).map(|_| rng.random_range(-1.0..1.0)).collect());
        let x = of((0..batch * 5)
            .map(|_| rng.random_range(-1.0..1.0))
            .collect());
        let d = of((0..batch).map(|_| rng.random_range(-1.0..1.0)).collect());
        let run = |tape: &mut Tape<T>| {
            net.forward(&x, batch, tape);
            let (mut g, mut gx, mut cols) = (
                vec![T::ZERO; net.params.len()],
                vec![T::ZERO; batch * 5],
                vec![T::ZERO; batch * 2],
            );
            net.backward(tape, &d, &mut g, Some(&mut gx));
            net.backward_input_cols(tape, &d, 3..5, &mut cols);
            [g, gx, cols].map(|v| v.iter().map(|t| t.f64().to_bits()).collect::<Vec<u64>>())
        };
        let fresh = run(&mut Tape::default());
        let mut used = Tape::default();
        big.forward(&xb, 8, &mut used);
        let (mut gb, mut gxb) = (vec![T::ZERO; big.params.len()], vec![T::ZERO; 8 * 9]);
        big.backward(&mut used, &of(vec![0.5; 16]), &mut gb, Some(&mut gxb));
        assert_eq!(
            run(&mut used),
            fresh,
            "{}: a used tape changed the gradients",
            T::NAME
        );
        // and again on the same tape (its buffers now sized for `net`)
        assert_eq!(
            run(&mut used),
            fresh,
            "{}: a second reuse changed them",
            T::NAME
        );
    }
    check::<f64>(11);
    check::<f32>(12);
}
