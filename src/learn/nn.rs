//! A small dense-network core for DDPG: fully connected layers, ReLU / tanh / sigmoid, forward and
//! hand-derived backward passes on row-major slices (matrix products by faer, sequential), and Adam.
//!
//! Parameters live in one flat vector (per layer: W, n_out × n_in row-major, then b), so Adam, soft
//! target updates and checkpoints are loops over a slice. The interface — [`Mlp::forward`],
//! [`Mlp::backward`], the flat parameter vector — is small enough for another backend to replace.
//!
//! For a batch X (B × n_in): Z = X Wᵀ + 1bᵀ, A = σ(Z) (the output layer's A is scaled by
//! `out_scale`). Backward from dA: dZ = dA ∘ σ'(Z), dW = dZᵀX, db = 1ᵀdZ, dX = dZ W.
//! Checked against central finite differences by proptest (tests/nn.rs).

use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};
use rand::Rng;
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

/// An activation function.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Activation {
    /// z.
    Identity,
    /// max(z, 0).
    Relu,
    /// tanh z.
    Tanh,
    /// 1/(1 + e^{−z}).
    Sigmoid,
}

impl Activation {
    #[inline]
    fn f(self, z: f64) -> f64 {
        match self {
            Activation::Identity => z,
            // f64::max would turn NaN into 0 and hide a diverged network.
            Activation::Relu => {
                if z.is_nan() {
                    z
                } else {
                    z.max(0.0)
                }
            }
            Activation::Tanh => z.tanh(),
            Activation::Sigmoid => 1.0 / (1.0 + (-z).exp()),
        }
    }
    /// σ'(z) given z and a = σ(z).
    #[inline]
    fn df(self, z: f64, a: f64) -> f64 {
        match self {
            Activation::Identity => 1.0,
            Activation::Relu => {
                if z > 0.0 {
                    1.0
                } else {
                    0.0
                }
            }
            Activation::Tanh => 1.0 - a * a,
            Activation::Sigmoid => a * (1.0 - a),
        }
    }
}

/// The shape of one layer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Layer {
    /// Inputs.
    pub n_in: usize,
    /// Outputs.
    pub n_out: usize,
    /// Its activation.
    pub act: Activation,
    /// Offset of W in the flat parameters (b follows W).
    pub offset: usize,
}

/// A multilayer perceptron with flat parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Mlp {
    /// The layers.
    pub layers: Vec<Layer>,
    /// The flat parameters.
    pub params: Vec<f64>,
    /// The output is `out_scale`·σ(z) of the last layer.
    pub out_scale: f64,
}

/// What a forward pass keeps for the backward pass.
#[derive(Debug, Clone, Default)]
pub struct Tape {
    /// The batch size.
    pub batch: usize,
    /// acts[0] = input, acts[l+1] = output of layer l (before the output scale for the last).
    acts: Vec<Vec<f64>>,
    /// Pre-activations of each layer.
    zs: Vec<Vec<f64>>,
    /// The scaled output.
    pub out: Vec<f64>,
}

fn mat(s: &[f64], r: usize, c: usize) -> MatRef<'_, f64> {
    MatRef::from_row_major_slice(s, r, c)
}
fn mat_mut(s: &mut [f64], r: usize, c: usize) -> MatMut<'_, f64> {
    MatMut::from_row_major_slice_mut(s, r, c)
}

impl Mlp {
    /// A network with layer sizes `sizes` (input first), `hidden` on the hidden layers and `out` on
    /// the last. Hidden weights ~ U(±1/√n_in) (Lillicrap et al. 2016, §7), last layer ~ U(±3e-3),
    /// biases likewise.
    pub fn new(
        sizes: &[usize],
        hidden: Activation,
        out: Activation,
        out_scale: f64,
        rng: &mut Pcg64,
    ) -> Mlp {
        let mut layers = Vec::new();
        let mut params = Vec::new();
        for l in 0..sizes.len() - 1 {
            let (n_in, n_out) = (sizes[l], sizes[l + 1]);
            let last = l == sizes.len() - 2;
            let bound = if last {
                3e-3
            } else {
                1.0 / (n_in as f64).sqrt()
            };
            layers.push(Layer {
                n_in,
                n_out,
                act: if last { out } else { hidden },
                offset: params.len(),
            });
            for _ in 0..n_out * n_in + n_out {
                params.push(rng.random_range(-bound..bound));
            }
        }
        Mlp {
            layers,
            params,
            out_scale,
        }
    }

    /// The input width.
    pub fn n_in(&self) -> usize {
        self.layers[0].n_in
    }
    /// The output width.
    pub fn n_out(&self) -> usize {
        self.layers[self.layers.len() - 1].n_out
    }

    /// Forward pass of a batch (row-major, batch × n_in); the output is in `tape.out`.
    pub fn forward<'t>(&self, x: &[f64], batch: usize, tape: &'t mut Tape) -> &'t [f64] {
        let nl = self.layers.len();
        tape.batch = batch;
        tape.acts.resize(nl + 1, Vec::new());
        tape.zs.resize(nl, Vec::new());
        tape.acts[0].clear();
        tape.acts[0].extend_from_slice(&x[..batch * self.n_in()]);
        for (l, ly) in self.layers.iter().enumerate() {
            let w = &self.params[ly.offset..ly.offset + ly.n_out * ly.n_in];
            let b =
                &self.params[ly.offset + ly.n_out * ly.n_in..ly.offset + ly.n_out * (ly.n_in + 1)];
            let z = &mut tape.zs[l];
            z.clear();
            for _ in 0..batch {
                z.extend_from_slice(b);
            }
            matmul(
                mat_mut(z, batch, ly.n_out),
                Accum::Add,
                mat(&tape.acts[l], batch, ly.n_in),
                mat(w, ly.n_out, ly.n_in).transpose(),
                1.0,
                Par::Seq,
            );
            let (head, tail) = tape.acts.split_at_mut(l + 1);
            let _ = head;
            let a = &mut tail[0];
            a.clear();
            a.extend(z.iter().map(|&v| ly.act.f(v)));
        }
        tape.out.clear();
        let s = self.out_scale;
        tape.out.extend(tape.acts[nl].iter().map(|v| s * v));
        &tape.out
    }

    /// Backward pass: writes d(loss)/d(params) into `grad` (same layout as `params`) given
    /// `dout` = d(loss)/d(out) (batch × n_out), and writes d(loss)/d(input) into `dinput` if given.
    pub fn backward(
        &self,
        tape: &Tape,
        dout: &[f64],
        grad: &mut [f64],
        dinput: Option<&mut [f64]>,
    ) {
        self.backward_impl(tape, dout, Some(grad), dinput)
    }

    /// d(loss)/d(input) only (no parameter gradient: what the actor's update needs of the critic).
    pub fn backward_input(&self, tape: &Tape, dout: &[f64], dinput: &mut [f64]) {
        self.backward_impl(tape, dout, None, Some(dinput))
    }

    fn backward_impl(
        &self,
        tape: &Tape,
        dout: &[f64],
        grad: Option<&mut [f64]>,
        dinput: Option<&mut [f64]>,
    ) {
        let mut grad = grad;
        let batch = tape.batch;
        let nl = self.layers.len();
        let mut da: Vec<f64> = dout.iter().map(|v| v * self.out_scale).collect();
        let mut dinput = dinput;
        for l in (0..nl).rev() {
            let ly = &self.layers[l];
            let z = &tape.zs[l];
            let a = &tape.acts[l + 1];
            let dz: Vec<f64> = (0..z.len())
                .map(|k| da[k] * ly.act.df(z[k], a[k]))
                .collect();
            if let Some(grad) = grad.as_deref_mut() {
                let (gw, gb) = grad[ly.offset..ly.offset + ly.n_out * (ly.n_in + 1)]
                    .split_at_mut(ly.n_out * ly.n_in);
                matmul(
                    mat_mut(gw, ly.n_out, ly.n_in),
                    Accum::Replace,
                    mat(&dz, batch, ly.n_out).transpose(),
                    mat(&tape.acts[l], batch, ly.n_in),
                    1.0,
                    Par::Seq,
                );
                gb.copy_from_slice(&dz[..ly.n_out]);
                for r in 1..batch {
                    for (g, d) in gb.iter_mut().zip(&dz[r * ly.n_out..(r + 1) * ly.n_out]) {
                        *g += d;
                    }
                }
            }
            if l > 0 || dinput.is_some() {
                let w = &self.params[ly.offset..ly.offset + ly.n_out * ly.n_in];
                let mut dx = vec![0.0; batch * ly.n_in];
                matmul(
                    mat_mut(&mut dx, batch, ly.n_in),
                    Accum::Replace,
                    mat(&dz, batch, ly.n_out),
                    mat(w, ly.n_out, ly.n_in),
                    1.0,
                    Par::Seq,
                );
                if l == 0 {
                    if let Some(di) = dinput.as_deref_mut() {
                        di[..dx.len()].copy_from_slice(&dx);
                    }
                }
                da = dx;
            }
        }
    }

    /// θ' ← τθ + (1 − τ)θ' (a soft target update, Algorithm 2).
    pub fn soft_update_from(&mut self, source: &Mlp, tau: f64) {
        for (t, s) in self.params.iter_mut().zip(&source.params) {
            *t = tau * s + (1.0 - tau) * *t;
        }
    }

    /// Whether every parameter is finite.
    pub fn is_finite(&self) -> bool {
        self.params.iter().all(|p| p.is_finite())
    }
}

/// Adam (Kingma & Ba 2015) with β₁ = 0.9, β₂ = 0.999, ε = 1e-8.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Adam {
    /// The learning rate.
    pub lr: f64,
    /// β₁.
    pub beta1: f64,
    /// β₂.
    pub beta2: f64,
    /// ε.
    pub eps: f64,
    /// Steps taken.
    pub t: u64,
    /// First moments.
    pub m: Vec<f64>,
    /// Second moments.
    pub v: Vec<f64>,
}

impl Adam {
    /// Adam for `n` parameters.
    pub fn new(n: usize, lr: f64) -> Adam {
        Adam {
            lr,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            t: 0,
            m: vec![0.0; n],
            v: vec![0.0; n],
        }
    }

    /// One descent step for the gradient `g`, in the form of Kingma & Ba's §2 ("the efficiency of
    /// algorithm 1 can be improved"): θ ← θ − α_t·m/(√v + ε̂) with α_t = lr·√(1−β₂ᵗ)/(1−β₁ᵗ) and
    /// ε̂ = ε·√(1−β₂ᵗ), which equals lr·m̂/(√v̂ + ε) exactly in real arithmetic.
    pub fn step(&mut self, params: &mut [f64], g: &[f64]) {
        self.t += 1;
        let (b1, b2) = (self.beta1, self.beta2);
        let t = self.t.min(i32::MAX as u64) as i32;
        let c1 = 1.0 - b1.powi(t);
        let c2 = (1.0 - b2.powi(t)).sqrt();
        let (at, eh) = (self.lr * c2 / c1, self.eps * c2);
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports AVX2 (checked just above).
                unsafe { adam_avx2(params, g, &mut self.m, &mut self.v, [b1, b2, at, eh]) };
                return;
            }
        }
        adam_kernel(params, g, &mut self.m, &mut self.v, [b1, b2, at, eh]);
    }
}

/// The Adam update loop. Rust never contracts a·b + c into an FMA, and sqrt and / are correctly
/// rounded, so the AVX2 build of this loop gives the same bits as the baseline one.
#[inline(always)]
fn adam_kernel(params: &mut [f64], g: &[f64], m: &mut [f64], v: &mut [f64], c: [f64; 4]) {
    let [b1, b2, at, eh] = c;
    for (((p, gk), mk), vk) in params.iter_mut().zip(g).zip(m.iter_mut()).zip(v.iter_mut()) {
        *mk = b1 * *mk + (1.0 - b1) * gk;
        *vk = b2 * *vk + (1.0 - b2) * gk * gk;
        *p -= at * *mk / (vk.sqrt() + eh);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn adam_avx2(params: &mut [f64], g: &[f64], m: &mut [f64], v: &mut [f64], c: [f64; 4]) {
    adam_kernel(params, g, m, v, c)
}
