//! The grid Š_n of the simplex, its projection, its covering radius and barycentric interpolation.
//!
//! Š_n = {k/n : k ∈ ℕ^d, Σk = n} discretises the simplex 𝕊 of distributions on d states (paper §3,
//! "Tabular MFQ-learning with projection", and assumption (A3)). It has C(n+d−1, d−1) points.
//!
//! * **Rank and unrank** use the combinatorial number system on the "stars and bars" positions
//!   c_j = k_0 + … + k_j + j (j = 0..d−2), which are strictly increasing in [0, n+d−2]; the rank is
//!   Σ_j C(c_j, j+1) (colex order). Rank is O(d) with a table of binomials; unrank is O(d log n)
//!   (a binary search per coordinate).
//! * **Projection** Proj_Š(μ): the nearest grid point in Euclidean distance is ⌊nμ⌋ plus one unit on
//!   the n − Σ⌊nμ⌋ coordinates with the largest remainders nμ_i − ⌊nμ_i⌋ (proof: `proofs/projection.md`).
//!   **Tie rule**: among equal remainders the lower index gets its unit first.
//! * **Covering radius** ε_S(n, d) = max_{μ∈𝕊} d(μ, Proj_Š μ) = √(r(d−r)/d) / n with
//!   r = min(n, ⌊d/2⌋) (the circumradius of the largest Delaunay cell of the lattice A_{d−1} that fits
//!   in the simplex; for n ≥ ⌊d/2⌋ this is the covering radius of A_{d−1} (Conway & Sloane, *Sphere
//!   Packings*, ch. 4 §6.1), for d = 4 and n ≥ 2 it is 1/n). Proof: `proofs/projection.md`.
//! * **Barycentric interpolation** on the Freudenthal (Kuhn) triangulation, taken in the cumulative
//!   coordinates y_j = n(μ_0 + … + μ_{j−1}), j = 1..d−1: the vertices are ⌊y⌋ plus the indicators of
//!   the m largest fractional parts (m = 0..d−1), with weights given by the gaps between sorted
//!   fractional parts. The weights are ≥ 0, sum to 1, and reproduce affine functions exactly.

use crate::error::{check_distribution, Error, Result};

/// The largest number of states a grid supports (the projection works on the stack).
pub const MAX_STATES: usize = 16;

/// The largest number of grid points accepted (tables of this many rows must fit in memory).
pub const MAX_POINTS: u64 = 50_000_000;

/// The grid Š_n on the simplex of d states.
#[derive(Debug, Clone)]
pub struct SimplexGrid {
    n: usize,
    d: usize,
    size: usize,
    /// binom[m * (d + 1) + k] = C(m, k) for m ≤ n + d, k ≤ d.
    binom: Vec<u64>,
}

fn binomial(m: u64, k: u64) -> Option<u64> {
    let k = k.min(m.saturating_sub(k));
    let mut acc: u128 = 1;
    for i in 0..k {
        acc = acc * u128::from(m - i) / u128::from(i + 1);
        if acc > u128::from(u64::MAX) {
            return None;
        }
    }
    Some(acc as u64)
}

/// A point of the grid as a barycentric weight: the grid point's rank and its weight.
pub type Weighted = (usize, f64);

impl SimplexGrid {
    /// The grid with resolution `n ≥ 1` on `d` states, 2 ≤ d ≤ [`MAX_STATES`].
    pub fn new(n: usize, d: usize) -> Result<Self> {
        if n == 0 {
            return Err(Error::range("grid.n", n, "n ≥ 1"));
        }
        if !(2..=MAX_STATES).contains(&d) {
            return Err(Error::range("states", d, format!("2 ≤ d ≤ {MAX_STATES}")));
        }
        let size = binomial((n + d - 1) as u64, (d - 1) as u64)
            .filter(|s| *s <= MAX_POINTS)
            .ok_or_else(|| {
                Error::range(
                    "grid.n",
                    n,
                    format!("C(n+d−1, d−1) ≤ {MAX_POINTS} grid points (d = {d})"),
                )
            })? as usize;
        let w = d + 1;
        let mut binom = vec![0u64; (n + d + 1) * w];
        for m in 0..=n + d {
            binom[m * w] = 1;
            for k in 1..=d.min(m) {
                binom[m * w + k] = binom[(m - 1) * w + k - 1] + binom[(m - 1) * w + k];
            }
        }
        Ok(SimplexGrid { n, d, size, binom })
    }

    /// The resolution n.
    pub fn n(&self) -> usize {
        self.n
    }

    /// The number of states d.
    pub fn dim(&self) -> usize {
        self.d
    }

    /// The number of grid points |Š_n| = C(n+d−1, d−1).
    pub fn size(&self) -> usize {
        self.size
    }

    #[inline]
    fn c(&self, m: usize, k: usize) -> u64 {
        self.binom[m * (self.d + 1) + k]
    }

    /// The covering radius ε_S of assumption (A3): the largest distance from a point of the simplex
    /// to the grid, √(r(d−r)/d)/n with r = min(n, ⌊d/2⌋).
    pub fn eps_s(&self) -> f64 {
        covering_radius(self.n, self.d)
    }

    /// A deep hole of the grid: a point of the simplex at distance exactly ε_S from the grid,
    /// (k + (r/d)·1)/n for the composition k of n − r given by `base` (None if `base` does not sum
    /// to n − r with r = min(n, ⌊d/2⌋)).
    pub fn deep_hole(&self, base: &[usize]) -> Option<Vec<f64>> {
        let r = self.n.min(self.d / 2);
        if base.len() != self.d || base.iter().sum::<usize>() + r != self.n {
            return None;
        }
        let shift = r as f64 / self.d as f64;
        Some(
            base.iter()
                .map(|&k| (k as f64 + shift) / self.n as f64)
                .collect(),
        )
    }

    /// The rank of the composition `k` (Σk = n) in colex order, O(d).
    #[inline]
    pub fn rank(&self, k: &[u32]) -> usize {
        debug_assert_eq!(k.len(), self.d);
        let mut cum = 0usize;
        let mut r = 0u64;
        for (j, &kj) in k[..self.d - 1].iter().enumerate() {
            cum += kj as usize;
            r += self.c(cum + j, j + 1);
        }
        r as usize
    }

    /// The composition k of the grid point with rank `r` (0 ≤ r < size), written into `k`.
    pub fn unrank_into(&self, mut r: usize, k: &mut [u32]) {
        let d = self.d;
        let mut hi = self.n + d - 1; // exclusive upper bound for c_j
        let mut cs = [0usize; MAX_STATES];
        for j in (0..d - 1).rev() {
            // largest c in [j, hi) with C(c, j+1) ≤ r
            let (mut lo, mut up) = (j, hi - 1);
            while lo < up {
                let mid = (lo + up).div_ceil(2);
                if self.c(mid, j + 1) as usize <= r {
                    lo = mid;
                } else {
                    up = mid - 1;
                }
            }
            cs[j] = lo;
            r -= self.c(lo, j + 1) as usize;
            hi = lo;
        }
        let mut prev = 0usize; // c_{-1} + 1
        for j in 0..d - 1 {
            k[j] = (cs[j] - prev) as u32;
            prev = cs[j] + 1;
        }
        k[d - 1] = (self.n + d - 1 - prev) as u32;
    }

    /// The grid point with rank `r` as a distribution k/n.
    pub fn point(&self, r: usize) -> Vec<f64> {
        let mut k = vec![0u32; self.d];
        self.unrank_into(r, &mut k);
        k.iter().map(|&v| v as f64 / self.n as f64).collect()
    }

    /// All grid points, in rank order, as a flat row-major array (size × d).
    pub fn points_flat(&self) -> Vec<f64> {
        let mut out = Vec::with_capacity(self.size * self.d);
        let mut k = vec![0u32; self.d];
        for r in 0..self.size {
            self.unrank_into(r, &mut k);
            out.extend(k.iter().map(|&v| v as f64 / self.n as f64));
        }
        out
    }

    /// Proj_Š(μ) as a composition written into `k`: floor plus the largest remainders (lower index
    /// first among equal remainders). `mu` must be on the simplex (not checked: see
    /// [`SimplexGrid::project_checked`]).
    #[inline]
    pub fn project_into(&self, mu: &[f64], k: &mut [u32]) {
        let d = self.d;
        let nf = self.n as f64;
        let mut rem = [0f64; MAX_STATES];
        let mut total: i64 = 0;
        for i in 0..d {
            let x = (mu[i] * nf).max(0.0);
            // x ≥ 0, so truncation is the floor (and avoids a libm call on baseline x86-64).
            let ki = x as u32;
            k[i] = ki;
            rem[i] = x - ki as f64;
            total += ki as i64;
        }
        let mut deficit = self.n as i64 - total;
        if deficit > 0 {
            // Rank the remainders (descending, lower index first among ties) without branches:
            // coordinate i gets a unit iff fewer than `deficit` coordinates come before it.
            for i in 0..d {
                let mut before = 0i64;
                for j in 0..i {
                    before += (rem[j] >= rem[i]) as i64;
                }
                for j in i + 1..d {
                    before += (rem[j] > rem[i]) as i64;
                }
                k[i] += (before < deficit) as u32;
            }
            deficit = 0;
        }
        while deficit < 0 {
            let mut best = usize::MAX;
            for i in 0..d {
                if k[i] > 0 && (best == usize::MAX || rem[i] < rem[best]) {
                    best = i;
                }
            }
            k[best] -= 1;
            rem[best] = f64::INFINITY;
            deficit += 1;
        }
    }

    /// The rank of the nearest grid point with exact ties broken the other way: among equal
    /// remainders the unit goes to the higher index, so for μ on the simplex the lexicographically
    /// smaller of two equidistant points wins ([`SimplexGrid::project_rank`] gives the unit to the
    /// lower index). On the SIS benchmark of Laurière, Neufeld and Park this is the choice their
    /// scipy `KDTree.query` made in all five exact ties; on their SEIR and systemic-risk grids the
    /// tree's choice follows no such rule (proofs/robust.md R7).
    pub fn project_rank_ties_high(&self, mu: &[f64]) -> usize {
        let d = self.d;
        let nf = self.n as f64;
        let mut k = [0u32; MAX_STATES];
        let mut rem = [0f64; MAX_STATES];
        let mut total: i64 = 0;
        for i in 0..d {
            let x = (mu[i] * nf).max(0.0);
            k[i] = x as u32;
            rem[i] = x - k[i] as f64;
            total += k[i] as i64;
        }
        let mut deficit = self.n as i64 - total;
        if deficit > 0 {
            let mut add = [0u32; MAX_STATES];
            for i in 0..d {
                let mut before = 0i64;
                for j in 0..i {
                    before += (rem[j] > rem[i]) as i64;
                }
                for j in i + 1..d {
                    before += (rem[j] >= rem[i]) as i64;
                }
                add[i] = (before < deficit) as u32;
            }
            for i in 0..d {
                k[i] += add[i];
            }
            deficit = 0;
        }
        while deficit < 0 {
            let mut best = usize::MAX;
            for i in (0..d).rev() {
                if k[i] > 0 && (best == usize::MAX || rem[i] < rem[best]) {
                    best = i;
                }
            }
            k[best] -= 1;
            rem[best] = f64::INFINITY;
            deficit += 1;
        }
        self.rank(&k[..d])
    }

    /// The rank of Proj_Š(μ).
    #[inline]
    pub fn project_rank(&self, mu: &[f64]) -> usize {
        let mut k = [0u32; MAX_STATES];
        self.project_into(mu, &mut k[..self.d]);
        self.rank(&k[..self.d])
    }

    /// Proj_Š(μ) as a distribution, after checking that μ is on the simplex.
    pub fn project_checked(&self, mu: &[f64]) -> Result<Vec<f64>> {
        check_distribution("mu", mu, self.d)?;
        let mut k = vec![0u32; self.d];
        self.project_into(mu, &mut k);
        Ok(k.iter().map(|&v| v as f64 / self.n as f64).collect())
    }

    /// Barycentric weights of μ on the Freudenthal triangulation: at most d pairs (rank, weight),
    /// weights > 0 summing to 1, with Σ w_k μ̌_k = μ. Written into `out` (cleared first).
    pub fn interpolate_into(&self, mu: &[f64], out: &mut Vec<Weighted>) {
        out.clear();
        let d = self.d;
        let m = d - 1;
        let nf = self.n as f64;
        let mut b = [0i64; MAX_STATES];
        let mut g = [0f64; MAX_STATES];
        let mut cum = 0.0;
        for j in 0..m {
            cum += mu[j].max(0.0);
            let y = (cum * nf).min(nf);
            let fl = y as i64; // y ≥ 0: truncation is the floor
            b[j] = fl;
            g[j] = y - fl as f64;
        }
        // Order by fractional part, descending; among equal parts the larger index first, which keeps
        // every vertex monotone (so a composition with non-negative entries).
        let mut order = [0usize; MAX_STATES];
        for (j, o) in order.iter_mut().enumerate().take(m) {
            *o = j;
        }
        let ord = &mut order[..m];
        // Insertion sort (m ≤ 15): fractional part descending, larger index first among ties.
        for p in 1..m {
            let cur = ord[p];
            let mut q = p;
            while q > 0
                && (g[ord[q - 1]] < g[cur]
                    || (g[ord[q - 1]].total_cmp(&g[cur]).is_eq() && ord[q - 1] < cur))
            {
                ord[q] = ord[q - 1];
                q -= 1;
            }
            ord[q] = cur;
        }
        let mut v = b;
        let mut k = [0u32; MAX_STATES];
        for step in 0..=m {
            if step > 0 {
                v[ord[step - 1]] += 1;
            }
            let hi = if step == 0 { 1.0 } else { g[ord[step - 1]] };
            let lo = if step == m { 0.0 } else { g[ord[step]] };
            let w = hi - lo;
            if w <= 0.0 {
                continue;
            }
            let mut prev = 0i64;
            for j in 0..m {
                k[j] = (v[j] - prev) as u32;
                prev = v[j];
            }
            k[m] = (self.n as i64 - prev) as u32;
            out.push((self.rank(&k[..d]), w));
        }
    }

    /// Barycentric interpolation Σ_k w_k f(μ̌_k) of grid values `values` (indexed by rank) at μ.
    pub fn interpolate(&self, values: &[f64], mu: &[f64]) -> f64 {
        let mut w = Vec::with_capacity(self.d);
        self.interpolate_into(mu, &mut w);
        w.iter().map(|&(r, wt)| wt * values[r]).sum()
    }
}

/// The covering radius ε_S(n, d) = √(r(d−r)/d)/n, r = min(n, ⌊d/2⌋) (see the module docs).
pub fn covering_radius(n: usize, d: usize) -> f64 {
    let r = n.min(d / 2) as f64;
    let df = d as f64;
    (r * (df - r) / df).sqrt() / n as f64
}

/// A uniform random point of the simplex on `d` states (Dirichlet(1, …, 1): normalised
/// exponentials), from the seeded RNG.
pub fn uniform_simplex(d: usize, rng: &mut rand_pcg::Pcg64) -> Vec<f64> {
    use rand::Rng;
    let mut x: Vec<f64> = (0..d)
        .map(|_| {
            let u: f64 = rng.random();
            -(1.0 - u).ln()
        })
        .collect();
    let s: f64 = x.iter().sum();
    for v in x.iter_mut() {
        *v /= s;
    }
    x
}

/// Euclidean distance between two distributions (the metric d_𝕊 of the paper).
pub fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

/// How the projection on Š_n breaks exact ties between equidistant grid points.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum TieRule {
    /// [`SimplexGrid::project_rank`]: the unit to the lower index (the crate's projection).
    #[default]
    Nearest,
    /// [`SimplexGrid::project_rank_ties_high`]: the lexicographically smaller point (the
    /// choice of the peer's KDTree in every tie of their SIS grid, proofs/robust.md R7).
    TiesHigh,
}

impl TieRule {
    /// Parses `nearest` or `ties-high`.
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "nearest" => Ok(TieRule::Nearest),
            "ties-high" => Ok(TieRule::TiesHigh),
            _ => Err(Error::unknown("projection", s, "nearest, ties-high")),
        }
    }

    /// The rule's name, as [`TieRule::parse`] reads it.
    pub fn name(self) -> &'static str {
        match self {
            TieRule::Nearest => "nearest",
            TieRule::TiesHigh => "ties-high",
        }
    }

    /// The grid point of `mu` under the rule (its rank).
    #[inline]
    pub fn project(self, grid: &SimplexGrid, mu: &[f64]) -> usize {
        match self {
            TieRule::Nearest => grid.project_rank(mu),
            TieRule::TiesHigh => grid.project_rank_ties_high(mu),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rank_unrank_roundtrip_small() {
        for d in 2..=5 {
            for n in 1..=7 {
                let g = SimplexGrid::new(n, d).unwrap();
                let mut k = vec![0u32; d];
                for r in 0..g.size() {
                    g.unrank_into(r, &mut k);
                    assert_eq!(k.iter().sum::<u32>() as usize, n);
                    assert_eq!(g.rank(&k), r);
                }
            }
        }
    }

    #[test]
    fn size_is_binomial() {
        // C(30+3, 3) = 5456 (stars and bars: 30 units in 4 states).
        assert_eq!(SimplexGrid::new(30, 4).unwrap().size(), 5456);
    }
}
