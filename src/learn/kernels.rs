//! Register-blocked f32 matrix products for the network core's three shapes (src/learn/nn.rs):
//! the forward product Z += X·Wᵀ, the weight gradient dW = dZᵀX and the input gradient dX = dZ·W,
//! for the small batches of DDPG (Algorithm 2: 16 rows) against layers of a few hundred units.
//!
//! Each output element has one rounding order, the same on every path, so the AVX2 kernel and the
//! portable loop give the same bits (for finite inputs; under `nn::flush_subnormals`, also with no
//! subnormal operand or result, which the hardware flushes and a software fma may not):
//!
//! * **broadcast form** ([`bcast`], the forward product and dW): `C[r, j] = fma(a(r, k−1), B[k−1, j],
//!   … fma(a(r, 0), B[0, j], C₀[r, j]))`, a chain over p in order, where C₀ is C itself
//!   (`accumulate`) or +0. A SIMD lane holds one column j and runs that chain; the lanes never mix.
//! * **dot form** ([`dot`], dX): both operands are contiguous along p. Eight partial sums, lane l
//!   holding the chain over p ≡ l (mod 8) with operands past k read as +0, then the fixed tree
//!   `((l0 + l4) + (l2 + l6)) + ((l1 + l5) + (l3 + l7))`.
//!
//! The portable path computes these orders with `f32::mul_add`, a correctly rounded fused
//! multiply–add (IEEE 754 fusedMultiplyAdd), which is what `vfmadd231ps` computes lane by lane. The
//! instruction set is chosen at run time ([`Isa::best`], by `is_x86_feature_detected!`, as Adam's
//! loop is): AVX-512F, else AVX2 + FMA, else the portable loop, at most the one that the
//! environment variable `MFRL_ISA` (`avx512`, `avx2` or `portable`) names; [`bcast_on`] and
//! [`dot_on`] run a given one, which is how the tests compare every path the CPU has with the
//! portable loop.
//!
//! Blocking (x86-64). AVX2 (16 ymm registers): the broadcast form keeps a 6 × 16 tile of C in 12
//! accumulators, loading 2 vectors of B and broadcasting 6 elements of A per p (12 FMAs to 8
//! loads), columns outer and rows inner; past 128 p it works in k-blocks of 128, so that a panel of
//! B and A's rows stay in L1 while every row block reads them (C is reloaded between blocks, which
//! leaves each element's chain as it is). AVX-512 (32 zmm registers): the broadcast form's tile is
//! 8 × 32 in 16 accumulators (a batch of 16 is two row blocks, where the AVX2 tiles split it 6, 6,
//! 4), in the same k-blocks. The dot form keeps a 4 × 3 tile (12 accumulators, 3 vectors of B and
//! one of A per eight p), columns outer, on AVX2 and AVX-512 alike: its bits are defined by eight
//! partial sums, which a 16-lane register would hold only as two columns or two rows at a time
//! (a shuffle per load); not written. Tails use masked loads and stores.
//! Measured against faer on the step's 16 × 300 × 300 shapes: `products` in benches/ddpg.rs.

/// `C (m × n, row stride ldc) ← C₀ + A·B`, with `A(r, p) = a[r·ars + p·acs]` (any strides, so Xᵀ
/// needs no copy), `B` row-major k × n with row stride `ldb`, and C₀ = C if `accumulate`, else 0.
/// Panics if a slice is too short for the shapes.
#[allow(clippy::too_many_arguments)]
pub fn bcast(
    c: &mut [f32],
    ldc: usize,
    a: &[f32],
    (ars, acs): (usize, usize),
    b: &[f32],
    ldb: usize,
    (m, k, n): (usize, usize, usize),
    accumulate: bool,
) {
    bcast_on(
        Isa::best(),
        c,
        ldc,
        a,
        (ars, acs),
        b,
        ldb,
        (m, k, n),
        accumulate,
    )
}

/// [`bcast`] on the instruction set `isa` (every one gives the same bits; the tests run each that
/// the CPU has). Panics if the CPU lacks `isa` or a slice is too short.
#[allow(clippy::too_many_arguments)]
pub fn bcast_on(
    isa: Isa,
    c: &mut [f32],
    ldc: usize,
    a: &[f32],
    (ars, acs): (usize, usize),
    b: &[f32],
    ldb: usize,
    (m, k, n): (usize, usize, usize),
    accumulate: bool,
) {
    assert!(isa.supported(), "bcast_on: this CPU lacks {isa:?}");
    if m == 0 || n == 0 {
        return;
    }
    assert!(
        n <= ldc && (m - 1) * ldc + n <= c.len(),
        "bcast: C too short"
    );
    if k == 0 {
        if !accumulate {
            for r in 0..m {
                c[r * ldc..r * ldc + n].fill(0.0);
            }
        }
        return;
    }
    assert!(
        (m - 1) * ars + (k - 1) * acs < a.len(),
        "bcast: A too short"
    );
    assert!(
        n <= ldb && (k - 1) * ldb + n <= b.len(),
        "bcast: B too short"
    );
    #[cfg(target_arch = "x86_64")]
    {
        let p = x86::Bcast {
            c: c.as_mut_ptr(),
            ldc,
            a: a.as_ptr(),
            ars,
            acs,
            b: b.as_ptr(),
            ldb,
            m,
            k,
            accumulate,
        };
        match isa {
            // SAFETY: the CPU has AVX-512F (asserted above: `supported`); every index the kernel
            // reads or writes is below the bounds asserted above (rows < m, columns < n, p < k
            // only; masked lanes are not accessed, and AVX-512's masked loads do not fault there).
            Isa::Avx512 => return unsafe { x512::bcast(p, n) },
            // SAFETY: the CPU has AVX2 and FMA (`supported`); the same bounds.
            Isa::Avx2Fma => return unsafe { x86::bcast(p, n) },
            Isa::Portable => {}
        }
    }
    bcast_portable(c, ldc, a, (ars, acs), b, ldb, (m, k, n), accumulate)
}

/// [`bcast`]'s order in plain loops (the reference every path matches bit for bit).
#[allow(clippy::too_many_arguments)]
pub fn bcast_portable(
    c: &mut [f32],
    ldc: usize,
    a: &[f32],
    (ars, acs): (usize, usize),
    b: &[f32],
    ldb: usize,
    (m, k, n): (usize, usize, usize),
    accumulate: bool,
) {
    for r in 0..m {
        for j in 0..n {
            let mut acc = if accumulate { c[r * ldc + j] } else { 0.0 };
            for p in 0..k {
                acc = a[r * ars + p * acs].mul_add(b[p * ldb + j], acc);
            }
            c[r * ldc + j] = acc;
        }
    }
}

/// `C (m × n, row stride ldc) ← A·B`, with A row-major m × k (row stride `lda`) and column j of B
/// the contiguous `b[j·ldb .. j·ldb + k]` (a column-major B). Panics if a slice is too short.
#[allow(clippy::too_many_arguments)]
pub fn dot(
    c: &mut [f32],
    ldc: usize,
    a: &[f32],
    lda: usize,
    b: &[f32],
    ldb: usize,
    (m, k, n): (usize, usize, usize),
) {
    dot_on(Isa::best(), c, ldc, a, lda, b, ldb, (m, k, n))
}

/// [`dot`] on the instruction set `isa` (the same bits on every one; [`Isa::Avx512`] runs the
/// AVX2 kernel, see the module's docs). Panics if the CPU lacks `isa` or a slice is too short.
#[allow(clippy::too_many_arguments)]
pub fn dot_on(
    isa: Isa,
    c: &mut [f32],
    ldc: usize,
    a: &[f32],
    lda: usize,
    b: &[f32],
    ldb: usize,
    (m, k, n): (usize, usize, usize),
) {
    assert!(isa.supported(), "dot_on: this CPU lacks {isa:?}");
    if m == 0 || n == 0 {
        return;
    }
    assert!(n <= ldc && (m - 1) * ldc + n <= c.len(), "dot: C too short");
    if k == 0 {
        for r in 0..m {
            c[r * ldc..r * ldc + n].fill(0.0);
        }
        return;
    }
    assert!(k <= lda && (m - 1) * lda + k <= a.len(), "dot: A too short");
    assert!(k <= ldb && (n - 1) * ldb + k <= b.len(), "dot: B too short");
    #[cfg(target_arch = "x86_64")]
    {
        if isa != Isa::Portable {
            let p = x86::Dot {
                c: c.as_mut_ptr(),
                ldc,
                a: a.as_ptr(),
                lda,
                b: b.as_ptr(),
                ldb,
                m,
                k,
            };
            // SAFETY: as in `bcast_on`: AVX2 and FMA are present (`supported`: AVX-512 here means
            // AVX-512F with AVX2 and FMA), and the kernel stays inside the asserted bounds (rows < m, columns < n, p < k; masked lanes are not accessed).
            unsafe { x86::dot(p, n) };
            return;
        }
    }
    dot_portable(c, ldc, a, lda, b, ldb, (m, k, n))
}

/// [`dot`]'s order in plain loops.
#[allow(clippy::too_many_arguments)]
pub fn dot_portable(
    c: &mut [f32],
    ldc: usize,
    a: &[f32],
    lda: usize,
    b: &[f32],
    ldb: usize,
    (m, k, n): (usize, usize, usize),
) {
    for r in 0..m {
        for j in 0..n {
            let mut l = [0.0f32; 8];
            for q in 0..k.div_ceil(8) {
                for (lane, acc) in l.iter_mut().enumerate() {
                    let p = 8 * q + lane;
                    let (x, y) = if p < k {
                        (a[r * lda + p], b[j * ldb + p])
                    } else {
                        (0.0, 0.0)
                    };
                    *acc = x.mul_add(y, *acc);
                }
            }
            c[r * ldc + j] = reduce8(l);
        }
    }
}

/// The dot form's tree: `((l0 + l4) + (l2 + l6)) + ((l1 + l5) + (l3 + l7))`.
#[inline]
pub fn reduce8(l: [f32; 8]) -> f32 {
    let s = [l[0] + l[4], l[1] + l[5], l[2] + l[6], l[3] + l[7]];
    (s[0] + s[2]) + (s[1] + s[3])
}

/// The instruction sets the kernels run on; [`Isa::best`] is the one [`bcast`] and [`dot`] use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Isa {
    /// [`bcast_portable`] and [`dot_portable`].
    Portable,
    /// AVX2 with FMA (16 ymm registers).
    Avx2Fma,
    /// AVX-512F, with AVX2 and FMA (32 zmm registers): the broadcast form's 8 × 32 tiles; the dot
    /// form runs the AVX2 kernel.
    Avx512,
}

impl Isa {
    /// Every variant, in order of preference (the last is always supported).
    pub const ALL: [Isa; 3] = [Isa::Avx512, Isa::Avx2Fma, Isa::Portable];

    /// Whether this CPU runs `self`.
    pub fn supported(self) -> bool {
        match self {
            Isa::Portable => true,
            Isa::Avx2Fma => avx2_fma(),
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => avx2_fma() && std::arch::is_x86_feature_detected!("avx512f"),
            #[cfg(not(target_arch = "x86_64"))]
            Isa::Avx512 => false,
        }
    }

    /// The first supported of [`Isa::ALL`] that the environment variable `MFRL_ISA` allows
    /// ([`Isa::cap`]), read once per process. Every instruction set gives the same bits, so the
    /// cap changes only the speed: it measures the AVX2 path on an AVX-512 CPU (benches/
    /// step_over_peak.rs) or checks the portable one. An invalid value is refused where a run
    /// starts (the CLI exits 2, Python raises `ValueError`: both call [`Isa::cap`] first); if it
    /// reaches here, it is ignored.
    pub fn best() -> Isa {
        static BEST: std::sync::OnceLock<Isa> = std::sync::OnceLock::new();
        *BEST.get_or_init(|| {
            let cap = Isa::cap().ok().flatten().unwrap_or(Isa::Avx512);
            Isa::ALL
                .into_iter()
                .skip_while(|&i| i != cap)
                .find(|i| i.supported())
                .unwrap_or(Isa::Portable)
        })
    }

    /// Its name: `avx512`, `avx2` or `portable` (what `MFRL_ISA` takes).
    pub fn name(self) -> &'static str {
        match self {
            Isa::Avx512 => "avx512",
            Isa::Avx2Fma => "avx2",
            Isa::Portable => "portable",
        }
    }

    /// The instruction set named `avx512`, `avx2` or `portable` ([`Isa::name`]).
    pub fn parse(name: &str) -> Option<Isa> {
        match name {
            "avx512" => Some(Isa::Avx512),
            "avx2" => Some(Isa::Avx2Fma),
            "portable" => Some(Isa::Portable),
            _ => None,
        }
    }

    /// The cap that `MFRL_ISA` sets on [`Isa::best`]: `None` where it is unset or empty, an error
    /// naming the variable and its values where it names no instruction set.
    pub fn cap() -> crate::Result<Option<Isa>> {
        match std::env::var(ISA_VAR) {
            Err(std::env::VarError::NotPresent) => Ok(None),
            Ok(v) if v.is_empty() => Ok(None),
            Ok(v) => Isa::parse(&v)
                .map(Some)
                .ok_or_else(|| crate::Error::range(ISA_VAR, v, "avx512, avx2 or portable")),
            Err(std::env::VarError::NotUnicode(v)) => Err(crate::Error::range(
                ISA_VAR,
                v.to_string_lossy(),
                "avx512, avx2 or portable",
            )),
        }
    }
}

/// The environment variable that caps the instruction set of the kernels and of Adam's loop
/// ([`Isa::best`]).
pub const ISA_VAR: &str = "MFRL_ISA";

/// Whether the AVX2 + FMA kernels run on this CPU.
#[cfg(target_arch = "x86_64")]
#[inline]
pub fn avx2_fma() -> bool {
    std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
}

/// Whether the AVX2 + FMA kernels run on this CPU.
#[cfg(not(target_arch = "x86_64"))]
#[inline]
pub fn avx2_fma() -> bool {
    false
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use core::arch::x86_64::*;

    /// Lanes 0..rem set: `mask(rem)` reads 8 lanes from `MASK[8 − rem..]`.
    static MASK: [i32; 16] = [-1, -1, -1, -1, -1, -1, -1, -1, 0, 0, 0, 0, 0, 0, 0, 0];

    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn mask(rem: usize) -> __m256i {
        debug_assert!((1..=8).contains(&rem));
        // SAFETY: 8 − rem ∈ 0..=7, so the 8 lanes read lie in MASK's 16.
        unsafe { _mm256_loadu_si256(MASK.as_ptr().add(8 - rem) as *const __m256i) }
    }

    /// Loads 8 lanes, or the first `mask`'s lanes (the rest +0) when `masked`.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn load(p: *const f32, masked: bool, mk: __m256i) -> __m256 {
        // SAFETY: the caller's bounds: 8 lanes, or the mask's lanes, lie inside the slice.
        unsafe {
            if masked {
                _mm256_maskload_ps(p, mk)
            } else {
                _mm256_loadu_ps(p)
            }
        }
    }

    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn store(p: *mut f32, v: __m256, masked: bool, mk: __m256i) {
        // SAFETY: as in `load`.
        unsafe {
            if masked {
                _mm256_maskstore_ps(p, mk, v)
            } else {
                _mm256_storeu_ps(p, v)
            }
        }
    }

    #[derive(Clone, Copy)]
    pub struct Bcast {
        pub c: *mut f32,
        pub ldc: usize,
        pub a: *const f32,
        pub ars: usize,
        pub acs: usize,
        pub b: *const f32,
        pub ldb: usize,
        pub m: usize,
        pub k: usize,
        pub accumulate: bool,
    }

    /// Columns outer in panels of 24, rows inner in blocks of 4.
    #[target_feature(enable = "avx2,fma")]
    pub unsafe fn bcast(p: Bcast, n: usize) {
        // SAFETY (all calls below): the tiles cover rows < m and columns < n, in the caller's
        // bounds.
        unsafe {
            let mut p0 = 0;
            while p0 < p.k {
                let kc = KC.min(p.k - p0);
                let q = Bcast {
                    a: p.a.add(p0 * p.acs),
                    b: p.b.add(p0 * p.ldb),
                    k: kc,
                    accumulate: p.accumulate || p0 > 0,
                    ..p
                };
                let mut j = 0;
                while j + 16 <= n {
                    bcast_rows::<2, false>(q, j, 8);
                    j += 16;
                }
                let rem = n - j;
                if rem > 8 {
                    bcast_rows::<2, true>(q, j, rem - 8)
                } else if rem > 0 {
                    bcast_rows::<1, true>(q, j, rem)
                }
                p0 += kc;
            }
        }
    }

    /// The broadcast form's k-block: a 16-column panel of B over KC rows (2 lines a row at most,
    /// 16 KiB) and A's rows over KC stay in a 32 KiB L1 while every row block reads them; C is
    /// reloaded between blocks, so each element's chain is unchanged.
    const KC: usize = 128;

    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn bcast_rows<const V: usize, const MASKED: bool>(p: Bcast, j: usize, last: usize) {
        // SAFETY: rows r..r+R < m.
        unsafe {
            let mut r = 0;
            while r + 6 <= p.m {
                bcast_tile::<6, V, MASKED>(p, r, j, last);
                r += 6;
            }
            match p.m - r {
                5 => bcast_tile::<5, V, MASKED>(p, r, j, last),
                4 => bcast_tile::<4, V, MASKED>(p, r, j, last),
                3 => bcast_tile::<3, V, MASKED>(p, r, j, last),
                2 => bcast_tile::<2, V, MASKED>(p, r, j, last),
                1 => bcast_tile::<1, V, MASKED>(p, r, j, last),
                _ => {}
            }
        }
    }

    /// One R × (8·V) tile of C (the last vector has `last` lanes when `MASKED`).
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn bcast_tile<const R: usize, const V: usize, const MASKED: bool>(
        p: Bcast,
        r0: usize,
        j0: usize,
        last: usize,
    ) {
        // SAFETY: rows r0..r0+R and the tile's columns lie in the caller's bounds.
        unsafe {
            let mk = mask(last);
            let mut acc = [[_mm256_setzero_ps(); V]; R];
            if p.accumulate {
                for (i, row) in acc.iter_mut().enumerate() {
                    for (v, x) in row.iter_mut().enumerate() {
                        let q = p.c.add((r0 + i) * p.ldc + j0 + 8 * v);
                        *x = load(q, MASKED && v == V - 1, mk);
                    }
                }
            }
            let mut ap = p.a.add(r0 * p.ars);
            let mut bp = p.b.add(j0);
            for _ in 0..p.k {
                let mut bv = [_mm256_setzero_ps(); V];
                for (v, x) in bv.iter_mut().enumerate() {
                    *x = load(bp.add(8 * v), MASKED && v == V - 1, mk);
                }
                for (i, row) in acc.iter_mut().enumerate() {
                    let x = _mm256_broadcast_ss(&*ap.add(i * p.ars));
                    for (v, y) in row.iter_mut().enumerate() {
                        *y = _mm256_fmadd_ps(x, bv[v], *y);
                    }
                }
                ap = ap.add(p.acs);
                bp = bp.add(p.ldb);
            }
            for (i, row) in acc.iter().enumerate() {
                for (v, x) in row.iter().enumerate() {
                    let q = p.c.add((r0 + i) * p.ldc + j0 + 8 * v);
                    store(q, *x, MASKED && v == V - 1, mk);
                }
            }
        }
    }

    #[derive(Clone, Copy)]
    pub struct Dot {
        pub c: *mut f32,
        pub ldc: usize,
        pub a: *const f32,
        pub lda: usize,
        pub b: *const f32,
        pub ldb: usize,
        pub m: usize,
        pub k: usize,
    }

    /// Columns outer in groups of 3, rows inner in blocks of 4.
    #[target_feature(enable = "avx2,fma")]
    pub unsafe fn dot(p: Dot, n: usize) {
        // SAFETY: the tiles cover rows < m and columns < n.
        unsafe {
            let mut j = 0;
            while j + 3 <= n {
                dot_rows::<3>(p, j);
                j += 3;
            }
            match n - j {
                2 => dot_rows::<2>(p, j),
                1 => dot_rows::<1>(p, j),
                _ => {}
            }
        }
    }

    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn dot_rows<const C: usize>(p: Dot, j: usize) {
        // SAFETY: rows r..r+R < m.
        unsafe {
            let mut r = 0;
            while r + 4 <= p.m {
                dot_tile::<4, C>(p, r, j);
                r += 4;
            }
            match p.m - r {
                3 => dot_tile::<3, C>(p, r, j),
                2 => dot_tile::<2, C>(p, r, j),
                1 => dot_tile::<1, C>(p, r, j),
                _ => {}
            }
        }
    }

    /// The tree of `super::reduce8`.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn reduce8(v: __m256) -> f32 {
        let s = _mm_add_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps::<1>(v));
        // [s0 + s2, s1 + s3, …]
        let t = _mm_add_ps(s, _mm_movehl_ps(s, s));
        _mm_cvtss_f32(_mm_add_ss(t, _mm_shuffle_ps::<1>(t, t)))
    }

    /// The eight p from 8q of an R × C tile (the first `mask`'s lanes when `masked`).
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn dot_step<const R: usize, const C: usize>(
        p: Dot,
        r0: usize,
        j0: usize,
        acc: &mut [[__m256; C]; R],
        q: usize,
        masked: bool,
        mk: __m256i,
    ) {
        // SAFETY: the caller's bounds (8q < k; masked lanes are not accessed).
        unsafe {
            let mut bv = [_mm256_setzero_ps(); C];
            for (cc, x) in bv.iter_mut().enumerate() {
                *x = load(p.b.add((j0 + cc) * p.ldb + 8 * q), masked, mk);
            }
            for (i, row) in acc.iter_mut().enumerate() {
                let av = load(p.a.add((r0 + i) * p.lda + 8 * q), masked, mk);
                for (cc, y) in row.iter_mut().enumerate() {
                    *y = _mm256_fmadd_ps(av, bv[cc], *y);
                }
            }
        }
    }

    /// One R × C tile of C: R·C dot products of length k.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn dot_tile<const R: usize, const C: usize>(p: Dot, r0: usize, j0: usize) {
        // SAFETY: rows r0..r0+R, columns j0..j0+C and p < k lie in the caller's bounds; the tail's
        // masked loads touch only its first k mod 8 lanes.
        unsafe {
            let mut acc = [[_mm256_setzero_ps(); C]; R];
            let full = p.k / 8;
            let rem = p.k % 8;
            let none = _mm256_setzero_si256();
            for q in 0..full {
                dot_step(p, r0, j0, &mut acc, q, false, none);
            }
            if rem > 0 {
                dot_step(p, r0, j0, &mut acc, full, true, mask(rem));
            }
            for (i, row) in acc.iter().enumerate() {
                for (cc, x) in row.iter().enumerate() {
                    *p.c.add((r0 + i) * p.ldc + j0 + cc) = reduce8(*x);
                }
            }
        }
    }
}

/// The broadcast form on AVX-512F: 8 × 32 tiles of C in 16 zmm accumulators (2 vectors of B and 8
/// broadcasts of A per p), columns outer and rows inner, in the k-blocks of the AVX2 kernel. A
/// lane still holds one column's chain over p in order, so the bits are the portable loop's.
#[cfg(target_arch = "x86_64")]
mod x512 {
    use super::x86::Bcast;
    use core::arch::x86_64::*;

    /// As in the AVX2 kernel: a 32-column panel of B over KC rows is 16 KiB.
    const KC: usize = 128;

    /// The first `last` lanes (1..=16).
    #[inline]
    fn mask(last: usize) -> __mmask16 {
        debug_assert!((1..=16).contains(&last));
        (u32::MAX >> (32 - last)) as __mmask16
    }

    #[target_feature(enable = "avx512f")]
    pub unsafe fn bcast(p: Bcast, n: usize) {
        // SAFETY (all calls below): the tiles cover rows < m and columns < n, in the caller's
        // bounds.
        unsafe {
            let mut p0 = 0;
            while p0 < p.k {
                let kc = KC.min(p.k - p0);
                let q = Bcast {
                    a: p.a.add(p0 * p.acs),
                    b: p.b.add(p0 * p.ldb),
                    k: kc,
                    accumulate: p.accumulate || p0 > 0,
                    ..p
                };
                let mut j = 0;
                while j + 32 <= n {
                    rows::<2>(q, j, 0xffff);
                    j += 32;
                }
                let rem = n - j;
                if rem > 16 {
                    rows::<2>(q, j, mask(rem - 16))
                } else if rem > 0 {
                    rows::<1>(q, j, mask(rem))
                }
                p0 += kc;
            }
        }
    }

    #[inline]
    #[target_feature(enable = "avx512f")]
    unsafe fn rows<const V: usize>(p: Bcast, j: usize, last: __mmask16) {
        // SAFETY: rows r..r+R < m.
        unsafe {
            let mut r = 0;
            while r + 8 <= p.m {
                tile::<8, V>(p, r, j, last);
                r += 8;
            }
            match p.m - r {
                7 => tile::<7, V>(p, r, j, last),
                6 => tile::<6, V>(p, r, j, last),
                5 => tile::<5, V>(p, r, j, last),
                4 => tile::<4, V>(p, r, j, last),
                3 => tile::<3, V>(p, r, j, last),
                2 => tile::<2, V>(p, r, j, last),
                1 => tile::<1, V>(p, r, j, last),
                _ => {}
            }
        }
    }

    /// One R × (16·V) tile of C; the last vector's lanes are `last`.
    #[inline]
    #[target_feature(enable = "avx512f")]
    unsafe fn tile<const R: usize, const V: usize>(
        p: Bcast,
        r0: usize,
        j0: usize,
        last: __mmask16,
    ) {
        let mk = |v: usize| if v == V - 1 { last } else { 0xffff };
        // SAFETY: rows r0..r0+R and the tile's lanes lie in the caller's bounds; masked lanes are
        // neither read nor written (AVX-512 masked accesses do not fault on them).
        unsafe {
            let mut acc = [[_mm512_setzero_ps(); V]; R];
            if p.accumulate {
                for (i, row) in acc.iter_mut().enumerate() {
                    for (v, x) in row.iter_mut().enumerate() {
                        let q = p.c.add((r0 + i) * p.ldc + j0 + 16 * v);
                        *x = _mm512_maskz_loadu_ps(mk(v), q);
                    }
                }
            }
            let mut ap = p.a.add(r0 * p.ars);
            let mut bp = p.b.add(j0);
            for _ in 0..p.k {
                let mut bv = [_mm512_setzero_ps(); V];
                for (v, x) in bv.iter_mut().enumerate() {
                    *x = _mm512_maskz_loadu_ps(mk(v), bp.add(16 * v));
                }
                for (i, row) in acc.iter_mut().enumerate() {
                    let x = _mm512_set1_ps(*ap.add(i * p.ars));
                    for (v, y) in row.iter_mut().enumerate() {
                        *y = _mm512_fmadd_ps(x, bv[v], *y);
                    }
                }
                ap = ap.add(p.acs);
                bp = bp.add(p.ldb);
            }
            for (i, row) in acc.iter().enumerate() {
                for (v, x) in row.iter().enumerate() {
                    let q = p.c.add((r0 + i) * p.ldc + j0 + 16 * v);
                    _mm512_mask_storeu_ps(q, mk(v), *x);
                }
            }
        }
    }
}
