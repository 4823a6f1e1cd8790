//! A small dense-network core for DDPG: fully connected layers, ReLU / tanh / sigmoid, forward and
//! hand-derived backward passes on row-major batches, and Adam. The matrix products are faer's
//! (sequential) in f64 and the register-blocked kernels of [`super::kernels`] in f32 (AVX-512 or
//! AVX2 + FMA chosen at run time, a portable loop with the same bits elsewhere).
//!
//! Parameters live in one flat vector (per layer: W, n_out × n_in stored column-major, then b), so
//! Adam, soft target updates and checkpoints are loops over a slice. Column-major W makes the
//! forward product Zᵀ = W Xᵀ read W without packing (measured: the DDPG step 7–8% faster than
//! row-major). The interface — [`Mlp::forward`],
//! [`Mlp::backward`], the flat parameter vector — is small enough for another backend to replace.
//!
//! For a batch X (B × n_in): Z = X Wᵀ + 1bᵀ, A = σ(Z) (the output layer's A is scaled by
//! `out_scale`). Backward from dA: dZ = dA ∘ σ'(Z), dW = dZᵀX, db = 1ᵀdZ, dX = dZ W.
//! Checked against central finite differences by proptest (tests/suite/nn.rs).
//!
//! Generic over the scalar ([`Real`]: `f64` or `f32`). The gradient checks run in f64; DDPG trains
//! in either (`ddpg.precision`), f32 being what PyTorch and TensorFlow use by default.

use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};
use rand::Rng;
use rand_pcg::Pcg64;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

/// The scalar of a network: `f64` or `f32`.
pub trait Real:
    faer::traits::RealField
    + faer::traits::ComplexField
    + faer::traits::Conjugate<Canonical = Self>
    + Copy
    + Default
    + PartialOrd
    + std::fmt::Debug
    + std::fmt::Display
    + Serialize
    + DeserializeOwned
    + Send
    + Sync
    + std::ops::Add<Output = Self>
    + std::ops::Sub<Output = Self>
    + std::ops::Mul<Output = Self>
    + std::ops::Div<Output = Self>
    + std::ops::Neg<Output = Self>
    + std::ops::AddAssign
    + std::ops::SubAssign
    + 'static
{
    /// 0.
    const ZERO: Self;
    /// 1.
    const ONE: Self;
    /// The name in configs and reports ("f64", "f32").
    const NAME: &'static str;
    /// Rounds an f64.
    fn of(x: f64) -> Self;
    /// Widens to f64.
    fn f64(self) -> f64;
    /// tanh.
    fn tanh(self) -> Self;
    /// exp.
    fn exp(self) -> Self;
    /// √.
    fn sqrt(self) -> Self;
    /// max (NaN-ignoring, as f64::max).
    fn max(self, o: Self) -> Self;
    /// NaN?
    fn is_nan(self) -> bool;
    /// Finite?
    fn is_finite(self) -> bool;

    /// The forward product `z (batch × n_out) += x (batch × n_in) · Wᵀ`, W column-major
    /// n_out × n_in. f64: faer's; f32: [`super::kernels::bcast`].
    fn product_forward(z: &mut [Self], x: &[Self], w: &[Self], batch: usize, n_in: usize) {
        let n_out = w.len() / n_in.max(1);
        matmul(
            mat_mut(z, batch, n_out),
            Accum::Add,
            mat(x, batch, n_in),
            MatRef::from_column_major_slice(w, n_out, n_in).transpose(),
            Self::ONE,
            Par::Seq,
        );
    }

    /// The weight gradient `gw (column-major n_out × n_in) = dzᵀ · x`, dz batch × n_out and x
    /// batch × n_in. f64: faer's; f32: [`super::kernels::bcast`] on xᵀ's strides.
    fn product_weight_grad(gw: &mut [Self], dz: &[Self], x: &[Self], batch: usize, n_in: usize) {
        let n_out = gw.len() / n_in.max(1);
        matmul(
            MatMut::from_column_major_slice_mut(gw, n_out, n_in),
            Accum::Replace,
            mat(dz, batch, n_out).transpose(),
            mat(x, batch, n_in),
            Self::ONE,
            Par::Seq,
        );
    }

    /// The input gradient `dx (batch × nc) = dz (batch × n_out) · W_c`, W_c column-major
    /// n_out × nc (columns of W). f64: faer's; f32: [`super::kernels::dot`].
    fn product_input_grad(dx: &mut [Self], dz: &[Self], wc: &[Self], batch: usize, n_out: usize) {
        let nc = wc.len() / n_out.max(1);
        matmul(
            mat_mut(&mut dx[..batch * nc], batch, nc),
            Accum::Replace,
            mat(dz, batch, n_out),
            MatRef::from_column_major_slice(wc, n_out, nc),
            Self::ONE,
            Par::Seq,
        );
    }
}

macro_rules! real {
    ($t:ty, $name:literal, { $($products:item)* }) => {
        impl Real for $t {
            const ZERO: Self = 0.0;
            const ONE: Self = 1.0;
            const NAME: &'static str = $name;
            #[inline]
            fn of(x: f64) -> Self {
                x as $t
            }
            #[inline]
            fn f64(self) -> f64 {
                self as f64
            }
            #[inline]
            fn tanh(self) -> Self {
                <$t>::tanh(self)
            }
            #[inline]
            fn exp(self) -> Self {
                <$t>::exp(self)
            }
            #[inline]
            fn sqrt(self) -> Self {
                <$t>::sqrt(self)
            }
            #[inline]
            fn max(self, o: Self) -> Self {
                <$t>::max(self, o)
            }
            #[inline]
            fn is_nan(self) -> bool {
                <$t>::is_nan(self)
            }
            #[inline]
            fn is_finite(self) -> bool {
                <$t>::is_finite(self)
            }
            $($products)*
        }
    };
}
real!(f64, "f64", {});
real!(f32, "f32", {
    fn product_forward(z: &mut [f32], x: &[f32], w: &[f32], batch: usize, n_in: usize) {
        let n_out = w.len() / n_in.max(1);
        // Z[b, o] += Σ_i x[b, i]·Wt[i, o], Wt = the column-major W read row-major (n_in × n_out)
        super::kernels::bcast(z, n_out, x, (n_in, 1), w, n_out, (batch, n_in, n_out), true);
    }
    fn product_weight_grad(gw: &mut [f32], dz: &[f32], x: &[f32], batch: usize, n_in: usize) {
        let n_out = gw.len() / n_in.max(1);
        // Gt[i, o] = Σ_b x[b, i]·dz[b, o]: A = xᵀ (strides 1, n_in), Gt row-major = gw
        super::kernels::bcast(
            gw,
            n_out,
            x,
            (1, n_in),
            dz,
            n_out,
            (n_in, batch, n_out),
            false,
        );
    }
    fn product_input_grad(dx: &mut [f32], dz: &[f32], wc: &[f32], batch: usize, n_out: usize) {
        let nc = wc.len() / n_out.max(1);
        // dx[b, c] = dz[b, :]·(column c of W), each column contiguous
        super::kernels::dot(dx, nc, dz, n_out, wc, n_out, (batch, n_out, nc));
    }
});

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
    fn f<T: Real>(self, z: T) -> T {
        match self {
            Activation::Identity => z,
            // f64::max would turn NaN into 0 and hide a diverged network.
            Activation::Relu => {
                if z.is_nan() {
                    z
                } else {
                    z.max(T::ZERO)
                }
            }
            Activation::Tanh => z.tanh(),
            Activation::Sigmoid => T::ONE / (T::ONE + (-z).exp()),
        }
    }
    /// σ'(z) given a = σ(z) (for ReLU, z > 0 exactly when a > 0, also for NaN).
    #[inline]
    fn df<T: Real>(self, a: T) -> T {
        match self {
            Activation::Identity => T::ONE,
            Activation::Relu => {
                if a > T::ZERO {
                    T::ONE
                } else {
                    T::ZERO
                }
            }
            Activation::Tanh => T::ONE - a * a,
            Activation::Sigmoid => a * (T::ONE - a),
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
    /// Offset of W (n_out × n_in, column-major) in the flat parameters (b follows W).
    pub offset: usize,
}

/// A multilayer perceptron with flat parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct Mlp<T: Real = f64> {
    /// The layers.
    pub layers: Vec<Layer>,
    /// The flat parameters.
    pub params: Vec<T>,
    /// The output is `out_scale`·σ(z) of the last layer.
    pub out_scale: T,
}

/// What a forward pass keeps for the backward pass.
#[derive(Debug, Clone)]
pub struct Tape<T: Real = f64> {
    /// The batch size.
    pub batch: usize,
    /// acts[0] = input, acts[l+1] = output of layer l (before the output scale for the last).
    /// σ' is computed from the activations, so the pre-activations are not kept.
    acts: Vec<Vec<T>>,
    /// The scaled output.
    pub out: Vec<T>,
    /// The backward pass's two buffers of d(loss)/d(activations), kept so that a step reuses
    /// them rather than allocates (the step's time then does not depend on the allocator).
    grads: [Vec<T>; 2],
}

impl<T: Real> Default for Tape<T> {
    fn default() -> Self {
        Tape {
            batch: 0,
            acts: Vec::new(),
            out: Vec::new(),
            grads: Default::default(),
        }
    }
}

fn mat<T: Real>(s: &[T], r: usize, c: usize) -> MatRef<'_, T> {
    MatRef::from_row_major_slice(s, r, c)
}
fn mat_mut<T: Real>(s: &mut [T], r: usize, c: usize) -> MatMut<'_, T> {
    MatMut::from_row_major_slice_mut(s, r, c)
}

impl<T: Real> Mlp<T> {
    /// A network with layer sizes `sizes` (input first), `hidden` on the hidden layers and `out` on
    /// the last. Hidden weights ~ U(±1/√n_in) (Lillicrap et al. 2016, §7), last layer ~ U(±3e-3),
    /// biases likewise.
    pub fn new(
        sizes: &[usize],
        hidden: Activation,
        out: Activation,
        out_scale: f64,
        rng: &mut Pcg64,
    ) -> Mlp<T> {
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
                params.push(T::of(rng.random_range(-bound..bound)));
            }
        }
        Mlp {
            layers,
            params,
            out_scale: T::of(out_scale),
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
    pub fn forward<'t>(&self, x: &[T], batch: usize, tape: &'t mut Tape<T>) -> &'t [T] {
        let nl = self.layers.len();
        tape.batch = batch;
        tape.acts.resize(nl + 1, Vec::new());
        tape.acts[0].clear();
        tape.acts[0].extend_from_slice(&x[..batch * self.n_in()]);
        for (l, ly) in self.layers.iter().enumerate() {
            let w = &self.params[ly.offset..ly.offset + ly.n_out * ly.n_in];
            let b =
                &self.params[ly.offset + ly.n_out * ly.n_in..ly.offset + ly.n_out * (ly.n_in + 1)];
            let (head, tail) = tape.acts.split_at_mut(l + 1);
            let z = &mut tail[0];
            z.clear();
            for _ in 0..batch {
                z.extend_from_slice(b);
            }
            T::product_forward(z, &head[l], w, batch, ly.n_in);
            let act = ly.act;
            if act != Activation::Identity {
                for v in z.iter_mut() {
                    *v = act.f(*v);
                }
            }
        }
        tape.out.clear();
        let s = self.out_scale;
        tape.out.extend(tape.acts[nl].iter().map(|v| s * v));
        &tape.out
    }

    /// Backward pass: writes d(loss)/d(params) into `grad` (same layout as `params`) given
    /// `dout` = d(loss)/d(out) (batch × n_out), and writes d(loss)/d(input) into `dinput` if given.
    /// The tape is `&mut` only for its reused buffers: the forward pass's values are not changed.
    pub fn backward(
        &self,
        tape: &mut Tape<T>,
        dout: &[T],
        grad: &mut [T],
        dinput: Option<&mut [T]>,
    ) {
        self.backward_impl(tape, dout, Some(grad), dinput, 0..self.n_in())
    }

    /// d(loss)/d(input) only (no parameter gradient: what the actor's update needs of the critic).
    pub fn backward_input(&self, tape: &mut Tape<T>, dout: &[T], dinput: &mut [T]) {
        self.backward_impl(tape, dout, None, Some(dinput), 0..self.n_in())
    }

    /// d(loss)/d(input) for the input columns `cols` only, written as batch × cols.len() (the
    /// critic's gradient in the action, without the state's columns).
    pub fn backward_input_cols(
        &self,
        tape: &mut Tape<T>,
        dout: &[T],
        cols: std::ops::Range<usize>,
        dinput: &mut [T],
    ) {
        assert!(cols.end <= self.n_in(), "columns out of range");
        self.backward_impl(tape, dout, None, Some(dinput), cols)
    }

    fn backward_impl(
        &self,
        tape: &mut Tape<T>,
        dout: &[T],
        grad: Option<&mut [T]>,
        dinput: Option<&mut [T]>,
        cols: std::ops::Range<usize>,
    ) {
        let mut grad = grad;
        let batch = tape.batch;
        let nl = self.layers.len();
        let [da, dx] = &mut tape.grads;
        da.clear();
        da.extend(dout.iter().map(|&v| v * self.out_scale));
        let mut dinput = dinput;
        for l in (0..nl).rev() {
            let ly = &self.layers[l];
            let a = &tape.acts[l + 1];
            let act = ly.act;
            // dz = da ⊙ σ'(a), in place (da is not needed again)
            match act {
                Activation::Identity => {}
                Activation::Relu => {
                    // a NaN activation gives 0, as σ' does
                    for (d, &a) in da.iter_mut().zip(a) {
                        *d = if a > T::ZERO { *d } else { T::ZERO };
                    }
                }
                _ => {
                    for (d, &a) in da.iter_mut().zip(a) {
                        *d *= act.df(a);
                    }
                }
            }
            let dz = &*da;
            if let Some(grad) = grad.as_deref_mut() {
                let (gw, gb) = grad[ly.offset..ly.offset + ly.n_out * (ly.n_in + 1)]
                    .split_at_mut(ly.n_out * ly.n_in);
                T::product_weight_grad(gw, dz, &tape.acts[l], batch, ly.n_in);
                gb.copy_from_slice(&dz[..ly.n_out]);
                for r in 1..batch {
                    for (g, d) in gb.iter_mut().zip(&dz[r * ly.n_out..(r + 1) * ly.n_out]) {
                        *g += *d;
                    }
                }
            }
            let w = &self.params[ly.offset..ly.offset + ly.n_out * ly.n_in];
            if l > 0 {
                // overwritten by the product
                dx.resize(batch * ly.n_in, T::ZERO);
                T::product_input_grad(dx, dz, w, batch, ly.n_out);
                std::mem::swap(da, dx);
            } else if let Some(di) = dinput.as_deref_mut() {
                // W is column-major, so the columns `cols` are one contiguous block
                let nc = cols.len();
                let wc = &w[cols.start * ly.n_out..cols.end * ly.n_out];
                T::product_input_grad(&mut di[..batch * nc], dz, wc, batch, ly.n_out);
            }
        }
    }

    /// θ' ← τθ + (1 − τ)θ' (a soft target update, Algorithm 2).
    pub fn soft_update_from(&mut self, source: &Mlp<T>, tau: f64) {
        let (a, b) = (T::of(tau), T::of(1.0 - tau));
        for (t, &s) in self.params.iter_mut().zip(&source.params) {
            *t = a * s + b * *t;
        }
    }

    /// Whether every parameter is finite.
    pub fn is_finite(&self) -> bool {
        self.params.iter().all(|p| p.is_finite())
    }
}

/// Runs `f` with subnormal numbers flushed to zero (the FTZ and DAZ bits of x86-64's MXCSR) and
/// restores the floating-point mode afterwards; elsewhere it just runs `f`.
///
/// Adam's moments decay geometrically where a gradient is zero (a dead ReLU), through the
/// subnormal range, where each operation takes a microcode assist (about 100 cycles on Intel): in
/// f32 that made the Adam pass half of a DDPG step. Flushing changes results only below the smallest
/// normal number (1.2e-38 in f32, 2.2e-308 in f64); it is deterministic on a machine.
#[inline]
pub fn flush_subnormals<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    {
        let mut old: u32 = 0;
        // SAFETY: stmxcsr/ldmxcsr read and write the SSE control register only; the mode is
        // restored before returning (also on a panic unwinding through here: see the guard).
        unsafe { core::arch::asm!("stmxcsr [{}]", in(reg) &mut old, options(nostack)) };
        struct Restore(u32);
        impl Drop for Restore {
            fn drop(&mut self) {
                // SAFETY: as above.
                unsafe { core::arch::asm!("ldmxcsr [{}]", in(reg) &self.0, options(nostack)) };
            }
        }
        let _guard = Restore(old);
        let new = old | 0x8040;
        // SAFETY: as above.
        unsafe { core::arch::asm!("ldmxcsr [{}]", in(reg) &new, options(nostack)) };
        f()
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        f()
    }
}

/// Adam (Kingma & Ba 2015) with β₁ = 0.9, β₂ = 0.999, ε = 1e-8.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct Adam<T: Real = f64> {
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
    pub m: Vec<T>,
    /// Second moments.
    pub v: Vec<T>,
}

impl<T: Real> Adam<T> {
    /// Adam for `n` parameters.
    pub fn new(n: usize, lr: f64) -> Adam<T> {
        Adam {
            lr,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            t: 0,
            m: vec![T::ZERO; n],
            v: vec![T::ZERO; n],
        }
    }

    /// One descent step for the gradient `g`, in the form of Kingma & Ba's §2 ("the efficiency of
    /// algorithm 1 can be improved"): θ ← θ − α_t·m/(√v + ε̂) with α_t = lr·√(1−β₂ᵗ)/(1−β₁ᵗ) and
    /// ε̂ = ε·√(1−β₂ᵗ), which equals lr·m̂/(√v̂ + ε) exactly in real arithmetic.
    pub fn step(&mut self, params: &mut [T], g: &[T]) {
        self.step_impl(params, g, None)
    }

    /// [`Adam::step`], then the soft update `target ← τ·params + (1 − τ)·target` in the same pass
    /// over the parameters (the same bits as the two passes).
    pub fn step_and_track(&mut self, params: &mut [T], g: &[T], target: &mut [T], tau: f64) {
        assert_eq!(
            target.len(),
            params.len(),
            "target and params differ in size"
        );
        self.step_impl(params, g, Some((target, tau)))
    }

    /// Counts a step and gives its constants `[β₁, β₂, α_t, ε̂, τ, 1 − τ]` (in T).
    fn begin_step(&mut self, tau: f64) -> [T; 6] {
        self.t += 1;
        let (b1, b2) = (self.beta1, self.beta2);
        let t = self.t.min(i32::MAX as u64) as i32;
        let c1 = 1.0 - b1.powi(t);
        let c2 = (1.0 - b2.powi(t)).sqrt();
        [b1, b2, self.lr * c2 / c1, self.eps * c2, tau, 1.0 - tau].map(T::of)
    }

    fn step_impl(&mut self, params: &mut [T], g: &[T], track: Option<(&mut [T], f64)>) {
        assert!(g.len() == params.len() && self.m.len() == params.len());
        let (tau, target) = match track {
            Some((t, tau)) => (tau, t),
            None => (0.0, &mut [][..]),
        };
        let c = self.begin_step(tau);
        adam_run(params, g, &mut self.m, &mut self.v, target, c);
    }
}

/// [`adam_kernel`] built for AVX-512 or AVX2 when the CPU has them and `MFRL_ISA` allows them
/// ([`super::kernels::Isa::best`]; the same bits: see there).
fn adam_run<T: Real>(
    params: &mut [T],
    g: &[T],
    m: &mut [T],
    v: &mut [T],
    target: &mut [T],
    c: [T; 6],
) {
    #[cfg(target_arch = "x86_64")]
    {
        use super::kernels::Isa;
        match Isa::best() {
            // SAFETY: `best` gives only an instruction set the CPU supports (AVX-512F, with AVX2).
            Isa::Avx512 => return unsafe { adam_avx512(params, g, m, v, target, c) },
            // SAFETY: as above (AVX2 and FMA).
            Isa::Avx2Fma => return unsafe { adam_avx2(params, g, m, v, target, c) },
            Isa::Portable => {}
        }
    }
    adam_kernel(params, g, m, v, target, c);
}

/// The Adam update loop. Rust never contracts a·b + c into an FMA, and sqrt and / are correctly
/// rounded, so the AVX2 build of this loop gives the same bits as the baseline one.
/// With a non-empty `target` it also applies the soft update (c[4] = τ, c[5] = 1 − τ).
#[inline(always)]
fn adam_kernel<T: Real>(
    params: &mut [T],
    g: &[T],
    m: &mut [T],
    v: &mut [T],
    target: &mut [T],
    c: [T; 6],
) {
    let [b1, b2, at, eh, tau, keep] = c;
    let (d1, d2) = (T::ONE - b1, T::ONE - b2);
    let it = params.iter_mut().zip(g).zip(m.iter_mut()).zip(v.iter_mut());
    // Every load of an element comes before its stores. The arrays are separate allocations,
    // which glibc places at one offset modulo 4096 once they exceed its mmap threshold (128 KiB);
    // a load issued after a store to another array at the same offset then waits on a false
    // store-to-load dependency ("4K aliasing"), which made this pass 1.7x slower
    // (proofs/performance.md, "The fraction, paired"). The arithmetic is unchanged.
    if target.is_empty() {
        for (((p, &gk), mk), vk) in it {
            let (p0, m0, v0) = (*p, *mk, *vk);
            let m1 = b1 * m0 + d1 * gk;
            let v1 = b2 * v0 + d2 * gk * gk;
            *mk = m1;
            *vk = v1;
            *p = p0 - at * m1 / (v1.sqrt() + eh);
        }
    } else {
        for ((((p, &gk), mk), vk), t) in it.zip(target.iter_mut()) {
            let (p0, m0, v0, t0) = (*p, *mk, *vk, *t);
            let m1 = b1 * m0 + d1 * gk;
            let v1 = b2 * v0 + d2 * gk * gk;
            let p1 = p0 - at * m1 / (v1.sqrt() + eh);
            *mk = m1;
            *vk = v1;
            *p = p1;
            *t = tau * p1 + keep * t0;
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn adam_avx2<T: Real>(
    params: &mut [T],
    g: &[T],
    m: &mut [T],
    v: &mut [T],
    target: &mut [T],
    c: [T; 6],
) {
    adam_kernel(params, g, m, v, target, c)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn adam_avx512<T: Real>(
    params: &mut [T],
    g: &[T],
    m: &mut [T],
    v: &mut [T],
    target: &mut [T],
    c: [T; 6],
) {
    adam_kernel(params, g, m, v, target, c)
}
