//! The swarm's particle system (paper §4, Example 2, as N agents): N particles X^k on the unit
//! torus, dX = a(X) dt + σ dW, under a feedback control a = π(M^N_t) chosen by the planner from
//! the particles' histogram M^N_t. The mean-field oracle ([`crate::model::swarm`]) is its N → ∞
//! limit, discretised by finite differences; here each particle moves by a stochastic Heun
//! (default) or Euler–Maruyama scheme.
//!
//! * **Positions** are kept in grid units u = x·N_p ∈ [0, N_p). The velocity at a particle is the
//!   linear interpolation of the control's values at the two grid points around it (periodic).
//! * **One step of the oracle** (Δt) is K = `substeps` sub-steps of Δt/K for each particle, one
//!   normal draw each ([`ParticleScheme`]); the histogram is taken after the last. Euler–Maruyama
//!   at K = 1 is far off at the oracle's Δt = 0.01 (|a′|Δt = 0.39; the long-run reward is off by
//!   −2.8); Heun at K = 4, the CLI's default, is within the noise of J_h (proofs/population.md P5).
//! * **The histogram** counts particles in the cell [x_i − h/2, x_i + h/2) of grid point x_i, so
//!   M^N_i = count_i/(N·h) is a density on the oracle's points (h·ΣM^N = 1) and the oracle's reward
//!   Δt·h·Σ[M(−½a² + φ) − M ln M] applies to it unchanged (its −M ln M needs a density, hence a
//!   histogram).
//! * **The kernel** moves blocks of [`BLOCK`] particles: the block's normals first
//!   ([`super::normal::NormalBlock`], rand_distr's ziggurat on four interleaved streams), then one
//!   pass per part of the sub-step (interpolation, the move, the wrap onto the torus), each a loop
//!   without branches over positions kept as one array (a move longer than N_p, which the one-period
//!   wrap misses, is caught by a check of the block and wrapped exactly); the histogram is counted
//!   from the block after its last sub-step (the block's cells in one pass, then the increments),
//!   into four interleaved counts per cell. Table and cell indices are computed as `i32` so that
//!   those passes vectorise, hence N_p ≤ [`crate::model::swarm::MAX_N_P`]. The AVX2 build of the kernel and of the
//!   count is chosen at run time where the CPU has it, with the same bits as the portable one. Before this kernel (to stop 30) each draw was rand_distr's `StandardNormal` on the path's
//!   own `Pcg64`; the draws now come from streams seeded from it, so a seed gives other (equally
//!   distributed) paths than it did then, and a `population` journal from then does not resume
//!   ([`ParticleSettings::normals`]).
//! * **Initial positions** from a density m₀: the counts per cell are one multinomial
//!   (N; h·m₀) and each particle is uniform in its cell, so the initial histogram is an exact
//!   draw of N i.i.d. particles with cell masses h·m₀.
//!
//! Under a control that does not depend on M (the ergodic solver's a_h) the particles are
//! independent, and the histogram's entropy term has the Miller–Madow bias
//! E[−h·ΣM^N ln M^N] − (−h·Σ m ln m) = −(K − 1)/(2N) + O(N⁻²) per unit of time (K the cells with
//! mass; G. Miller, "Note on the bias of information estimates", 1955), the N⁻¹ bias of the
//! long-run average reward (proofs/population.md P5).

use rand::Rng;
use rand_pcg::Pcg64;

use super::normal::NormalBlock;

use crate::error::{Error, Result};
use crate::model::swarm::Swarm;

/// The largest number of particles (positions are 8 bytes each; memory is also checked).
pub const MAX_PARTICLES: u64 = 1 << 34;

/// `mfrl population --model swarm`'s default number of paths per N.
pub const DEFAULT_PATHS: usize = 20;
/// Its default horizon, in units of time (the long-run average is over [T/2, T]).
pub const DEFAULT_HORIZON: f64 = 2.0;

/// How a particle takes a sub-step of length δ (one normal draw Z either way).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum ParticleScheme {
    /// Euler–Maruyama: X + a(X)δ + σ√δ·Z (weak order 1).
    Euler,
    /// Stochastic Heun (default): X̄ = X + a(X)δ + σ√δ·Z, then X + ½(a(X) + a(X̄))δ + σ√δ·Z with
    /// the same Z (weak order 2 for additive noise; Kloeden & Platen, *Numerical Solution of
    /// Stochastic Differential Equations*, 1992, §15.1).
    #[default]
    Heun,
}

impl ParticleScheme {
    /// Parses "euler" or "heun".
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "euler" => Ok(ParticleScheme::Euler),
            "heun" => Ok(ParticleScheme::Heun),
            _ => Err(Error::unknown("particle-scheme", s, "heun, euler")),
        }
    }
}

/// The particle system of a swarm oracle.
pub struct Particles<'a> {
    swarm: &'a Swarm,
    agents: usize,
    substeps: usize,
    scheme: ParticleScheme,
}

impl<'a> Particles<'a> {
    /// N = `agents` particles of `swarm`, moved by `substeps` Euler–Maruyama steps per step of
    /// the oracle; an error for N outside 1..=[`MAX_PARTICLES`] or substeps outside 1..=10⁴.
    pub fn new(swarm: &'a Swarm, agents: u64, substeps: usize) -> Result<Self> {
        if agents == 0 || agents > MAX_PARTICLES {
            return Err(Error::range(
                "agents",
                agents,
                format!("1 ≤ N ≤ 2³⁴ = {MAX_PARTICLES} particles"),
            ));
        }
        if !(1..=10_000).contains(&substeps) {
            return Err(Error::range("substeps", substeps, "1 ≤ K ≤ 10000"));
        }
        crate::resources::check_memory(
            "agents",
            agents,
            agents * 8,
            "the particles' positions (8 bytes each, per path in flight)",
        )?;
        Ok(Particles {
            swarm,
            agents: agents as usize,
            substeps,
            scheme: ParticleScheme::default(),
        })
    }

    /// The same system with another sub-step scheme.
    pub fn with_scheme(mut self, scheme: ParticleScheme) -> Self {
        self.scheme = scheme;
        self
    }

    /// N.
    pub fn agents(&self) -> usize {
        self.agents
    }

    /// The oracle.
    pub fn swarm(&self) -> &Swarm {
        self.swarm
    }

    /// N positions (grid units) drawn from the density `m0` (checked): multinomial counts per
    /// cell, uniform inside each cell.
    pub fn sample(&self, m0: &[f64], rng: &mut Pcg64) -> Result<Vec<f64>> {
        self.swarm.check_density("init", m0)?;
        Ok(self.sample_normalised(m0, rng))
    }

    /// [`Particles::sample`] from the cell masses max(m_i, 0)/Σ max(m_j, 0) (a learner's state
    /// within rounding of a density); a non-finite entry counts as 0.
    fn sample_normalised(&self, m0: &[f64], rng: &mut Pcg64) -> Vec<f64> {
        let np = self.swarm.n_p();
        let w = |m: f64| if m.is_finite() { m.max(0.0) } else { 0.0 };
        let total: f64 = m0.iter().map(|&m| w(m)).sum();
        let row: Vec<f64> = if total > 0.0 {
            m0.iter().map(|&m| w(m) / total).collect()
        } else {
            vec![1.0 / np as f64; np]
        };
        let mut counts = vec![0u64; np];
        super::multinomial_into(self.agents as u64, &row, rng, &mut counts);
        let mut u = Vec::with_capacity(self.agents);
        let npf = np as f64;
        for (i, &c) in counts.iter().enumerate() {
            for _ in 0..c {
                let v = i as f64 - 0.5 + rng.random::<f64>();
                u.push(if v < 0.0 { v + npf } else { v });
            }
        }
        u
    }

    /// The histogram density of positions `u` into `out` (N_p entries, h·Σ = 1).
    pub fn histogram(&self, u: &[f64], out: &mut [f64]) {
        let np = self.swarm.n_p();
        let (mut counts, npf) = (vec![0u64; np], np as f64);
        for &v in u {
            counts[cell(v, npf, np) as usize] += 1;
        }
        let scale = np as f64 / u.len() as f64;
        for (o, c) in out.iter_mut().zip(&counts) {
            *o = *c as f64 * scale;
        }
    }

    /// One step of the oracle's Δt under the velocity `a` (grid values, clipped to ±a_max): every
    /// particle takes `substeps` sub-steps of the scheme; the histogram of the new positions goes
    /// into `hist`. A non-finite velocity is an error naming its entry. The normals are
    /// [`NormalBlock`]'s, seeded from `rng` (the module docs: the kernel).
    pub fn step(&self, u: &mut [f64], a: &[f64], rng: &mut Pcg64, hist: &mut [f64]) -> Result<()> {
        let mut normals = NormalBlock::from_rng(rng);
        self.step_with(u, a, hist, &mut |z| normals.fill(z))
    }

    /// [`Particles::step`] with the normals from `normals`, which fills each block it is given
    /// (for a particle k of a block of [`BLOCK`], sub-step j uses entry k of the j-th fill of its
    /// block): what the tests drive with given draws.
    pub fn step_with(
        &self,
        u: &mut [f64],
        a: &[f64],
        hist: &mut [f64],
        normals: &mut dyn FnMut(&mut [f64]),
    ) -> Result<()> {
        let np = self.swarm.n_p();
        if a.len() != np {
            return Err(Error::range(
                "policy feedback length",
                a.len(),
                format!("{np} (one velocity per histogram point)"),
            ));
        }
        if let Some((i, v)) = a.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(Error::range(
                "policy feedback",
                format!("entry {i} = {v}"),
                "finite velocities",
            ));
        }
        let p = self.swarm.params();
        let npf = np as f64;
        let dts = p.dt / self.substeps as f64;
        // the drift in grid units per sub-step, with the periodic copy of point 0 at the end
        let mut drift: Vec<f64> = a
            .iter()
            .map(|x| x.clamp(-p.a_max, p.a_max) * npf * dts)
            .collect();
        drift.push(drift[0]);
        let slope: Vec<f64> = (0..np).map(|i| drift[i + 1] - drift[i]).collect();
        drift.pop();
        let k = Kernel {
            drift: &drift,
            slope: &slope,
            sd: p.sigma * npf * dts.sqrt(),
            heun: self.scheme == ParticleScheme::Heun,
        };
        // four interleaved counts per cell, so that consecutive particles in one cell do not wait
        // on each other's increment
        let mut counts = vec![[0u64; 4]; np];
        let mut z = [0.0f64; BLOCK];
        for block in u.chunks_mut(BLOCK) {
            let z = &mut z[..block.len()];
            for _ in 0..self.substeps {
                normals(z);
                k.substep(block, z);
            }
            k.count(block, &mut counts);
        }
        let scale = npf / u.len() as f64;
        for (o, c) in hist.iter_mut().zip(&counts) {
            *o = (c[0] + c[1] + c[2] + c[3]) as f64 * scale;
        }
        Ok(())
    }
}

/// Particles per block of the kernel: the normals and the kernel's scratch of one block stay in
/// the L1 cache.
pub const BLOCK: usize = 256;

/// One sub-step's constants: the drift in grid units at each grid point and its slope to the next
/// (periodic), the noise's standard deviation in grid units, the scheme.
struct Kernel<'a> {
    drift: &'a [f64],
    slope: &'a [f64],
    sd: f64,
    heun: bool,
}

impl Kernel<'_> {
    /// One sub-step of a block, with its normals `z`. Run by the AVX2 build of [`substep_impl`]
    /// where the CPU has it, else by the portable one: the same additions, products, comparisons
    /// and selections (Rust never contracts a·b + c into an FMA), so the same bits either way.
    fn substep(&self, u: &mut [f64], z: &[f64]) {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports AVX2 (checked just above).
                unsafe { substep_avx2(self, u, z) };
                return;
            }
        }
        substep_impl(self, u, z)
    }

    /// Adds a block's positions to the cell counts ([`count_cells`], its AVX2 build where the CPU
    /// has it: integer counts, the same either way).
    fn count(&self, u: &[f64], counts: &mut [[u64; 4]]) {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports AVX2 (checked just above).
                unsafe { count_cells_avx2(u, counts) };
                return;
            }
        }
        count_cells(u, counts)
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn count_cells_avx2(u: &[f64], counts: &mut [[u64; 4]]) {
    count_cells(u, counts)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn substep_avx2(k: &Kernel<'_>, u: &mut [f64], z: &[f64]) {
    substep_impl(k, u, z)
}

/// The interpolated drift at position v (the linear interpolation between the grid points around
/// v); v is clamped into [0, N_p − 1] for the index, so any v reads inside the tables (`f64::max`
/// takes a NaN to 0). The index is the truncation of the clamped v, as `i32` (N_p ≤
/// [`crate::model::swarm::MAX_N_P`]) so that the pass vectorises, and its integer clamp below `drift.len()` lets the
/// compiler drop the bounds checks.
#[inline(always)]
fn interpolate(drift: &[f64], slope: &[f64], last: f64, v: f64) -> f64 {
    let i = (v.max(0.0).min(last) as i32).max(0) as usize;
    let i = i.min(drift.len() - 1).min(slope.len() - 1);
    drift[i] + (v - i as f64) * slope[i]
}

/// v taken into [0, N_p) when it is within one period of it (one addition or subtraction of N_p);
/// what is still outside (a move longer than N_p, or a non-finite v) is left for [`wrap_slow`].
#[inline(always)]
fn wrap_fast(v: f64, npf: f64) -> f64 {
    let v = if v < 0.0 { v + npf } else { v };
    if v >= npf {
        v - npf
    } else {
        v
    }
}

/// v mod N_p in [0, N_p), for any v (NaN to 0).
#[cold]
#[inline(never)]
fn wrap_slow(v: f64, npf: f64) -> f64 {
    let w = v - npf * (v / npf).floor();
    // rounding of a tiny negative v + N_p can give N_p itself
    if (0.0..npf).contains(&w) {
        w
    } else {
        0.0
    }
}

/// Applies [`wrap_slow`] to what [`wrap_fast`] left outside [0, N_p) (rare: checked in one pass,
/// a reduction without branches, so that it vectorises).
#[inline(always)]
fn wrap_rest(v: &mut [f64], npf: f64) {
    let outside = v
        .iter()
        .fold(false, |out, &x| out | !((x >= 0.0) & (x < npf)));
    if outside {
        for x in v.iter_mut() {
            if !(0.0..npf).contains(x) {
                *x = wrap_slow(*x, npf);
            }
        }
    }
}

/// The kernel: each pass is a loop over the block without branches (the compiler vectorises all
/// but the tables' reads), so a block takes a few passes over the L1 cache.
/// Euler–Maruyama: v ← v + b(v) + σ√δ·z. Heun: p = v + b(v) + σ√δ·z, then
/// v ← v + ½(b(v) + b(p)) + σ√δ·z, with p and v taken back into [0, N_p).
#[inline(always)]
fn substep_impl(k: &Kernel<'_>, u: &mut [f64], z: &[f64]) {
    let np = k.slope.len();
    let (npf, last) = (np as f64, (np - 1) as f64);
    let (drift, slope) = (&k.drift[..np], &k.slope[..np]);
    let n = u.len().min(BLOCK);
    let (u, z) = (&mut u[..n], &z[..n]);
    let mut b0 = [0.0f64; BLOCK];
    let b0 = &mut b0[..n];
    for (b, &v) in b0.iter_mut().zip(u.iter()) {
        *b = interpolate(drift, slope, last, v);
    }
    if k.heun {
        let mut p = [0.0f64; BLOCK];
        let p = &mut p[..n];
        for ((p, &v), (&b, &z)) in p.iter_mut().zip(u.iter()).zip(b0.iter().zip(z)) {
            *p = wrap_fast(v + b + k.sd * z, npf);
        }
        wrap_rest(p, npf);
        for p in p.iter_mut() {
            *p = interpolate(drift, slope, last, *p);
        }
        for ((v, &b1), (&b, &z)) in u.iter_mut().zip(p.iter()).zip(b0.iter().zip(z)) {
            *v = wrap_fast(*v + 0.5 * (b + b1) + k.sd * z, npf);
        }
    } else {
        for (v, (&b, &z)) in u.iter_mut().zip(b0.iter().zip(z)) {
            *v = wrap_fast(*v + b + k.sd * z, npf);
        }
    }
    wrap_rest(u, npf);
}

/// Adds a block's positions to the interleaved cell counts (particle k to copy k mod 4): the
/// cells of the block in one pass (it vectorises), then the increments, four at a time.
#[inline(always)]
fn count_cells(u: &[f64], counts: &mut [[u64; 4]]) {
    debug_assert!(u.len() <= BLOCK, "a block has at most BLOCK particles");
    let np = counts.len();
    let npf = np as f64;
    let mut cells = [0u32; BLOCK];
    let n = u.len().min(BLOCK);
    let cells = &mut cells[..n];
    for (c, &v) in cells.iter_mut().zip(u) {
        *c = cell(v, npf, np);
    }
    let mut quads = cells.chunks_exact(4);
    for q in &mut quads {
        counts[q[0] as usize][0] += 1;
        counts[q[1] as usize][1] += 1;
        counts[q[2] as usize][2] += 1;
        counts[q[3] as usize][3] += 1;
    }
    for (k, &c) in quads.remainder().iter().enumerate() {
        counts[c as usize][k] += 1;
    }
}

/// The histogram cell of grid point i holds the positions v with fl(v + ½) in [i, i + 1) (grid
/// units, periodic; [i − ½, i + ½) up to the rounding of v + ½): for v in [0, N_p), the
/// truncation of w = fl(v + ½), N_p taken to 0. Computed in floating point so that it vectorises:
/// w less N_p where w ≥ N_p, truncated as `i32` (saturating, NaN to 0) and clamped into
/// [0, N_p − 1]. For every f64 v that is the cell of stop 34's integer form (w truncated as
/// `usize`, less N_p when ≥ N_p, clamped to N_p − 1), since N_p ≤
/// [`crate::model::swarm::MAX_N_P`]: for w < N_p (negatives, −∞) both truncate w alike; for
/// N_p ≤ w ≤ 2N_p, w − N_p is exact (Sterbenz's lemma); for w > 2N_p (+∞ included), fl(w − N_p) ≥
/// N_p (rounding is monotone, N_p is a float), so both clamp to N_p − 1; NaN gives 0 in both
/// (the unit test `cell_is_the_integer_form`).
#[inline(always)]
fn cell(v: f64, npf: f64, np: usize) -> u32 {
    let w = v + 0.5;
    let w = if w >= npf { w - npf } else { w };
    (w as i32).clamp(0, np as i32 - 1) as u32
}

/// Settings of [`evaluate`].
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ParticleSettings {
    /// The population sizes N.
    pub agents: Vec<u64>,
    /// Paths per N.
    pub paths: usize,
    /// The horizon in units of time (round(T/Δt) steps of the oracle).
    pub horizon: f64,
    /// The seed: path p of size N is seeded from (seed, N, p).
    pub seed: u64,
    /// Sub-steps per step of the oracle.
    pub substeps: usize,
    /// The sub-step scheme.
    #[serde(default)]
    pub scheme: ParticleScheme,
    /// Where the normal draws come from (in the journal's settings, so that a folder computed with
    /// other draws does not resume).
    pub normals: NormalSource,
}

/// The normal draws of the particle kernel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, Default)]
pub enum NormalSource {
    /// [`super::normal::NormalBlock`]: rand_distr's ziggurat on four `Pcg64Mcg` streams and a
    /// `Pcg64`, seeded from the path's generator at each step of the oracle.
    #[default]
    #[serde(rename = "ziggurat-4xpcg64mcg")]
    ZigguratBlock,
}

/// One path: (the long-run average reward over the second half of the horizon, the final
/// histogram, the histogram averaged over the second half).
pub fn particle_path(
    ps: &Particles<'_>,
    policy: &dyn crate::model::Policy,
    m0: &[f64],
    steps: usize,
    rng: &mut Pcg64,
) -> Result<(f64, Vec<f64>, Vec<f64>)> {
    let sw = ps.swarm;
    let np = sw.n_p();
    let mut u = ps.sample(m0, rng)?;
    let mut hist = vec![0.0; np];
    ps.histogram(&u, &mut hist);
    let mut next = vec![0.0; np];
    let mut avg = vec![0.0; np];
    let (mut sum, half) = (0.0, steps / 2);
    for t in 0..steps {
        let a = match policy.feedback(&hist) {
            crate::model::Feedback::Vector(a) => a,
            crate::model::Feedback::Index(_) => {
                return Err(Error::unknown(
                    "policy",
                    "a feedback index",
                    "a velocity field (vector feedback) for the swarm",
                ))
            }
        };
        if t >= half {
            sum += sw.reward(&hist, &a) / sw.dt();
            for (s, m) in avg.iter_mut().zip(&hist) {
                *s += m;
            }
        }
        ps.step(&mut u, &a, rng, &mut next)?;
        std::mem::swap(&mut hist, &mut next);
    }
    let k = (steps - half) as f64;
    for s in avg.iter_mut() {
        *s /= k;
    }
    Ok((sum / k, hist, avg))
}

/// h·Σ|p − q|, the L¹ distance of two densities on the grid.
pub fn l1(h: f64, p: &[f64], q: &[f64]) -> f64 {
    h * p.iter().zip(q).map(|(a, b)| (a - b).abs()).sum::<f64>()
}

/// The N-particle swarm against the ergodic solution: for each N, the long-run average reward
/// J^N of N particles (over the second half of the horizon, `paths` paths) against J_h, the L¹
/// distance of the final histogram to m_h (`flow_l1`), and of the histogram averaged over time and
/// paths (`average_l1`: the particle law's own distance, with the sampling noise averaged out);
/// `entropy_bias` is the Miller–Madow prediction −(K − 1)/(2N) of the module docs. Paths run in
/// parallel, each seeded from (seed, N, p): the same bits for any number of threads.
pub fn evaluate(
    swarm: &Swarm,
    erg: &crate::exact::ergodic::ErgodicReport,
    policy: &dyn crate::model::Policy,
    m0: &[f64],
    s: &ParticleSettings,
    have: &[super::PopulationRow],
    done: &mut dyn FnMut(&super::PopulationRow) -> Result<()>,
) -> Result<super::PopulationReport> {
    use rand::SeedableRng;
    use rayon::prelude::*;
    let steps = check_settings(swarm, m0, s)?;
    let h = swarm.h();
    let cells = m0.len() as f64;
    let bar = super::pending_bar(&s.agents, s.paths, have, "particle paths");
    let mut rows = Vec::new();
    for &n in &s.agents {
        if let Some(r) = have.iter().find(|r| r.agents == n && r.paths == s.paths) {
            rows.push(r.clone());
            continue;
        }
        let t0 = std::time::Instant::now();
        let ps = Particles::new(swarm, n, s.substeps)?.with_scheme(s.scheme);
        let res: Vec<(f64, Vec<f64>, Vec<f64>)> = (0..s.paths as u64)
            .into_par_iter()
            .map(|p| {
                let mut rng = Pcg64::seed_from_u64(super::seed_of(&[s.seed, n, p]));
                let r = particle_path(&ps, policy, m0, steps, &mut rng);
                bar.inc(1);
                r
            })
            .collect::<Result<_>>()?;
        let vals: Vec<f64> = res.iter().map(|r| r.0).collect();
        let sv = crate::stats::summarise(&vals);
        let sd = super::std_dev(&vals, sv.mean);
        let flow_l1 = res.iter().map(|r| l1(h, &r.1, &erg.m)).sum::<f64>() / res.len() as f64;
        let mut mean_avg = vec![0.0; m0.len()];
        for r in &res {
            for (a, b) in mean_avg.iter_mut().zip(&r.2) {
                *a += b / res.len() as f64;
            }
        }
        let ci = sv.ci95.unwrap_or([sv.mean, sv.mean]);
        let row = super::PopulationRow {
            agents: n,
            value: sv.mean,
            std_error: sd / (vals.len() as f64).sqrt(),
            ci95: ci,
            error: sv.mean - erg.value,
            error_ci95: [ci[0] - erg.value, ci[1] - erg.value],
            spread: sd,
            flow_l1,
            paths: s.paths,
            seconds: t0.elapsed().as_secs_f64(),
            average_l1: Some(l1(h, &mean_avg, &erg.m)),
            entropy_bias: Some(-(cells - 1.0) / (2.0 * n as f64)),
        };
        done(&row)?;
        rows.push(row);
    }
    bar.finish_and_clear();
    let mut rep = super::report_of(erg.value, rows, steps, m0.to_vec());
    rep.particles = Some(ParticleInfo {
        n_p: swarm.n_p(),
        dt: swarm.dt(),
        substeps: s.substeps,
        scheme: s.scheme,
        duality_gap: erg.duality_gap,
    });
    Ok(rep)
}

/// How a particle evaluation was run (in its report).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ParticleInfo {
    /// N_p, the histogram's cells.
    pub n_p: usize,
    /// Δt of the oracle.
    pub dt: f64,
    /// Sub-steps per Δt.
    pub substeps: usize,
    /// The sub-step scheme.
    pub scheme: ParticleScheme,
    /// The ergodic solver's duality gap (J_h's own accuracy).
    pub duality_gap: f64,
}

impl ParticleInfo {
    pub(crate) fn fmt_report(
        &self,
        rep: &super::PopulationReport,
        f: &mut std::fmt::Formatter<'_>,
    ) -> std::fmt::Result {
        writeln!(
            f,
            "J_h = {:.10} (ergodic solver, N_p = {}); particles: {:?}, {} sub-steps per Δt = {}, {} steps, average over the second half",
            rep.mean_field_value, self.n_p, self.scheme, self.substeps, self.dt, rep.steps
        )?;
        writeln!(
            f,
            "{:>10} {:>12} {:>10} {:>12} {:>24} {:>12} {:>12} {:>12}",
            "N",
            "J^N",
            "std err",
            "J^N − J_h",
            "95% interval",
            "M-M bias",
            "‖M^N_T−m_h‖₁",
            "‖M̄−m_h‖₁"
        )?;
        for r in &rep.rows {
            writeln!(
                f,
                "{:>10} {:>12.6} {:>10.2e} {:>12.3e} [{:>10.3e}, {:>10.3e}] {:>12.3e} {:>12.3e} {:>12.3e}",
                r.agents,
                r.value,
                r.std_error,
                r.error,
                r.error_ci95[0],
                r.error_ci95[1],
                r.entropy_bias.unwrap_or(f64::NAN),
                r.flow_l1,
                r.average_l1.unwrap_or(f64::NAN)
            )?;
        }
        let sl = |s: &Option<super::Slope>| s.as_ref().map_or("—".into(), super::Slope::text);
        writeln!(
            f,
            "slope of |J^N − J_h| in N: {} (−1 while the entropy bias dominates; flat where the time step's bias does); of the spread: {} (expected −½)",
            sl(&rep.bias_slope),
            sl(&rep.spread_slope)
        )
    }
}

/// Checks the settings (before any work); returns the steps of the horizon.
pub fn check_settings(swarm: &Swarm, m0: &[f64], s: &ParticleSettings) -> Result<usize> {
    swarm.check_density("init", m0)?;
    if s.agents.is_empty() {
        return Err(Error::range("agents", "[]", "a non-empty list of N ≥ 1"));
    }
    for &n in &s.agents {
        Particles::new(swarm, n, s.substeps)?;
    }
    if s.paths == 0 {
        return Err(Error::range("paths", 0, "≥ 1"));
    }
    let steps = crate::model::horizon_steps(s.horizon, swarm.dt())?;
    if steps < 2 {
        return Err(Error::range(
            "horizon",
            s.horizon,
            format!(
                "at least two steps of Δt = {} (the average is over the second half)",
                swarm.dt()
            ),
        ));
    }
    // positions of the paths in flight (one per thread)
    let threads = rayon::current_num_threads() as u64;
    let top = s.agents.iter().copied().max().unwrap_or(1);
    crate::resources::check_memory(
        "agents",
        top,
        top.saturating_mul(8)
            .saturating_mul(threads.min(s.paths as u64)),
        "the positions of the paths in flight (8 bytes a particle, one path per thread)",
    )?;
    Ok(steps)
}

/// The N-particle swarm as a [`ContinuousSimulator`](crate::model::ContinuousSimulator): at a
/// density M (the histogram a learner observed) N particles are drawn from it
/// ([`Particles::sample`]), moved one step under the action, and their histogram returned with
/// the reward at M. A learner trained on it sees particles, not the Fokker–Planck flow.
pub struct ParticleSimulator<'a> {
    ps: Particles<'a>,
    oracle: crate::model::swarm::SwarmSim,
}

impl<'a> ParticleSimulator<'a> {
    /// N = `agents` particles of `swarm`, moved as `mfrl population` moves them by default (four
    /// Heun sub-steps per step of the oracle).
    pub fn new(swarm: &'a Swarm, agents: u64) -> Result<Self> {
        Ok(ParticleSimulator {
            ps: Particles::new(swarm, agents, 4)?,
            oracle: crate::model::swarm::SwarmSim::new(swarm.clone()),
        })
    }
}

impl crate::model::ContinuousSimulator for ParticleSimulator<'_> {
    fn state_dim(&self) -> usize {
        self.oracle.state_dim()
    }
    fn action_dim(&self) -> usize {
        self.oracle.action_dim()
    }
    fn action_bounds(&self) -> (f64, f64) {
        self.oracle.action_bounds()
    }
    fn gamma(&self) -> f64 {
        self.oracle.gamma()
    }
    fn dt(&self) -> f64 {
        self.oracle.dt()
    }
    fn sample_step(&self, m: &[f64], a: &[f64], rng: &mut Pcg64, out: &mut [f64]) -> f64 {
        if let Some(r) = crate::model::non_finite_action(m, a, out) {
            return r;
        }
        let sw = self.ps.swarm;
        let r = sw.reward(m, a);
        // a learner passes densities it got from this simulator (normalised again here)
        let mut u = self.ps.sample_normalised(m, rng);
        if self.ps.step(&mut u, a, rng, out).is_err() {
            out.copy_from_slice(m);
        }
        r
    }
    fn sample_initial(&self, rng: &mut Pcg64) -> Vec<f64> {
        let m = self.oracle.sample_initial(rng);
        // the learner starts from what N particles drawn from it show
        let u = self.ps.sample_normalised(&m, rng);
        let mut hist = vec![0.0; m.len()];
        self.ps.histogram(&u, &mut hist);
        hist
    }
}

#[cfg(test)]
mod tests {
    use super::cell;
    use crate::model::swarm::MAX_N_P;

    /// The integer form of stop 34 (the truncation of v + ½ as `usize`, less N_p when it reaches
    /// N_p, clamped to N_p − 1).
    fn integer_cell(v: f64, np: usize) -> usize {
        let c = (v + 0.5) as usize;
        if c >= np {
            (c - np).min(np - 1)
        } else {
            c
        }
    }

    /// `cell` against the integer form at N_p = 3, 64, 2³⁰ + 1 and the largest N_p: every
    /// half-integer and integer point near 0, N_p and 2N_p and one ulp either side, ±0, ±∞, NaN,
    /// the extremes, and 10⁵ random bit patterns.
    #[test]
    fn cell_is_the_integer_form() {
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        let mut next = || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            state
        };
        let random: Vec<f64> = (0..100_000).map(|_| f64::from_bits(next())).collect();
        for np in [3usize, 64, (1 << 30) + 1, MAX_N_P] {
            let npf = np as f64;
            let mut vs = vec![
                0.0,
                -0.0,
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::NAN,
                f64::MAX,
                f64::MIN,
                f64::MIN_POSITIVE,
                -f64::MIN_POSITIVE,
                i32::MAX as f64,
                i32::MAX as f64 + 7.0,
                u64::MAX as f64,
            ];
            for base in [0.0, npf, 2.0 * npf] {
                for k in -3i64..=3 {
                    for half in [0.0, 0.5] {
                        let x = base + k as f64 + half;
                        vs.extend([x.next_down(), x, x.next_up()]);
                    }
                }
            }
            vs.extend(&random);
            for &v in &vs {
                assert_eq!(
                    cell(v, npf, np) as usize,
                    integer_cell(v, np),
                    "N_p = {np}, v = {v:e} ({:#x})",
                    v.to_bits()
                );
            }
        }
    }
}
