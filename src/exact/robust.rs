//! Robust control under a misspecified common-noise law: the exact robust Bellman operator on a
//! finite noise grid, and robust value iteration on the projected problem (proofs/robust.md).
//!
//! The planner trusts the noise law p̂ only up to a Wasserstein-q ball of radius m on the same
//! outcomes, with ground cost c(e, e') = d(e, e')^q (d a metric on the outcomes, by default
//! |x_e − x_e'| for the noise values x), and maximises its reward against the worst law in the ball
//! (Laurière, Neufeld, Park, robust Q-learning for mean-field control). With V = max_ã Q the
//! robust operator is
//!
//!   T Q(μ, ã) = f̃(μ, ã) + γ · W(V(Φ(μ, ã, ·))),
//!   W(v) = min { Σ_e' p_e' v_e' : W_q(p, p̂) ≤ m } = min_π { Σ π_{ee'} v_e' : π ≥ 0,
//!          Σ_e' π_{ee'} = p̂_e, Σ π_{ee'} c(e, e') ≤ m^q },
//!
//! a transport linear program with |E|² variables. Its dual (strong duality holds: π = diag(p̂) is
//! feasible) is
//!
//!   W(v) = sup_{λ ≥ 0} g(λ),   g(λ) = Σ_e p̂_e min_e' (v_e' + λ c(e, e')) − λ m^q,
//!
//! concave and piecewise linear in λ, so its sup is attained at λ = 0 or at a crossing of two lines
//! of one of the lower envelopes λ ↦ min_e' (v_e' + λ c(e, e')) (proofs/robust.md R2). Three evaluations
//! are given: [`worst_case_dual`] (exact, at the breakpoints), [`worst_case_lp`] (the primal LP,
//! solved by clarabel: an independent route), and [`worst_case_on_grid`] (the sup over a fixed
//! grid Λ of λ values, the peer's approximation, a lower bound on W). Radius 0 is the nominal
//! expectation, computed by the nominal backup, bit for bit.
//!
//! W is monotone and commutes with adding a constant, so it is 1-Lipschitz in sup norm and T is a
//! γ-contraction (proofs/robust.md R1): [`robust_value_iteration`] keeps value iteration's
//! certified stop. Policy iteration is not offered: evaluating a policy against the worst law is
//! itself a control problem (the adversary's), not a linear solve.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use serde::Serialize;

use super::{ProjectedMdp, Solution, Status};
use crate::error::{Error, Result};

/// How the sup over λ of the dual is taken.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "kind", content = "values")]
pub enum LambdaRule {
    /// Exactly, at λ = 0 and the breakpoints.
    Exact,
    /// Over a fixed grid of λ ≥ 0 (a lower bound on the exact W).
    Grid(Vec<f64>),
}

impl LambdaRule {
    /// The peer's grid Λ = {0} ∪ linspace(0, 100, 26) ∪ geomspace(1, 1000, 20), sorted, without
    /// repeats (their `make_lambda_grid`).
    pub fn peer() -> Self {
        let mut g = vec![0.0];
        g.extend((0..26).map(|i| 100.0 * i as f64 / 25.0));
        g.extend((0..20).map(|i| 10f64.powf(3.0 * i as f64 / 19.0)));
        g.sort_by(f64::total_cmp);
        g.dedup();
        LambdaRule::Grid(g)
    }

    /// The rule as [`LambdaRule::parse`] reads it: `exact`, `peer`, or the list of λ.
    pub fn spec(&self) -> String {
        match self {
            LambdaRule::Exact => "exact".into(),
            g if *g == LambdaRule::peer() => "peer".into(),
            LambdaRule::Grid(g) => g
                .iter()
                .map(|x| format!("{x:?}"))
                .collect::<Vec<_>>()
                .join(","),
        }
    }

    /// Parses `exact`, `peer` or a comma-separated list of λ ≥ 0.
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "exact" => Ok(LambdaRule::Exact),
            "peer" => Ok(LambdaRule::peer()),
            _ => {
                let mut g = Vec::new();
                for x in s.split(',') {
                    let v: f64 = x.trim().parse().map_err(|_| {
                        Error::range(
                            "lambda-grid",
                            s,
                            "`exact`, `peer` or a comma-separated list of numbers λ ≥ 0",
                        )
                    })?;
                    if !(v.is_finite() && v >= 0.0) {
                        return Err(Error::range("lambda-grid", v, "finite λ ≥ 0"));
                    }
                    g.push(v);
                }
                g.sort_by(f64::total_cmp);
                g.dedup();
                Ok(LambdaRule::Grid(g))
            }
        }
    }
}

/// The ambiguity set: a Wasserstein-q ball of radius m around the nominal noise law.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Ambiguity {
    /// The radius m ≥ 0 (0: the nominal problem).
    pub radius: f64,
    /// The order q ≥ 1.
    pub order: f64,
    /// The ground metric d(e, e') on the K outcomes, row-major K × K.
    pub metric: Vec<f64>,
    /// K.
    pub outcomes: usize,
    /// How the dual's sup over λ is taken.
    pub lambda: LambdaRule,
}

impl Ambiguity {
    /// A ball on outcomes with values `values` (ground metric |x_e − x_e'|).
    pub fn from_values(values: &[f64], radius: f64, order: f64) -> Result<Self> {
        for &x in values {
            if !x.is_finite() {
                return Err(Error::range("robust.ground", x, "finite noise values"));
            }
        }
        let k = values.len();
        let metric = (0..k * k)
            .map(|r| (values[r / k] - values[r % k]).abs())
            .collect();
        Self::from_metric(metric, k, radius, order)
    }

    /// A ball with an explicit ground metric (row-major K × K), checked to be a metric: finite,
    /// zero on the diagonal, positive off it, symmetric, with the triangle inequality.
    pub fn from_metric(metric: Vec<f64>, k: usize, radius: f64, order: f64) -> Result<Self> {
        if !(radius.is_finite() && radius >= 0.0) {
            return Err(Error::range("radius", radius, "a finite radius m ≥ 0"));
        }
        if !(order.is_finite() && order >= 1.0) {
            return Err(Error::range("order", order, "a finite order q ≥ 1"));
        }
        if k == 0 || metric.len() != k * k {
            return Err(Error::range(
                "robust.metric",
                metric.len(),
                format!("K × K = {} entries for the K = {k} noise outcomes", k * k),
            ));
        }
        let d = |a: usize, b: usize| metric[a * k + b];
        for a in 0..k {
            for b in 0..k {
                let x = d(a, b);
                let ok = x.is_finite()
                    && if a == b { x == 0.0 } else { x > 0.0 }
                    && x.total_cmp(&d(b, a)).is_eq();
                if !ok {
                    return Err(Error::range(
                        "robust.metric",
                        format!("d({a}, {b}) = {x}"),
                        "a metric: finite, 0 on the diagonal, > 0 off it, symmetric \
                         (outcomes with equal noise values cannot be told apart)",
                    ));
                }
                for c in 0..k {
                    if d(a, c) > (d(a, b) + d(b, c)) * (1.0 + 1e-12) {
                        return Err(Error::range(
                            "robust.metric",
                            format!("d({a}, {c}) = {} > d({a}, {b}) + d({b}, {c})", d(a, c)),
                            "a metric: the triangle inequality",
                        ));
                    }
                }
            }
        }
        Ok(Ambiguity {
            radius,
            order,
            metric,
            outcomes: k,
            lambda: LambdaRule::Exact,
        })
    }

    /// The ground cost c(e, e') = d(e, e')^q, row-major.
    pub fn cost(&self) -> Vec<f64> {
        self.metric.iter().map(|d| d.powf(self.order)).collect()
    }

    /// The transport budget m^q.
    pub fn budget(&self) -> f64 {
        self.radius.powf(self.order)
    }

    /// Whether this is the nominal problem (radius 0).
    pub fn is_nominal(&self) -> bool {
        self.radius == 0.0
    }
}

/// What the command line says about the ball (`--radius`, `--order`, `--ground`,
/// `--lambda-grid`): each given flag overrides the model file's `[robust]` (proofs/robust.md R8).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct BallOverrides {
    /// `--radius` m ≥ 0.
    pub radius: Option<f64>,
    /// `--order` q ≥ 1.
    pub order: Option<f64>,
    /// `--ground`: the noise parameter whose values give the ground metric.
    pub ground: Option<String>,
    /// `--lambda-grid`: exact, peer or a list of λ ≥ 0.
    pub lambda_grid: Option<String>,
}

impl BallOverrides {
    /// Whether no flag is given.
    pub fn is_empty(&self) -> bool {
        *self == BallOverrides::default()
    }
}

/// A model's ball as a command resolves it ([`crate::model::any::FiniteModel::ball`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Ball {
    /// The ball and its λ rule.
    pub ambiguity: Ambiguity,
    /// The noise parameter whose values give the ground metric (null for an explicit metric or a
    /// model without common noise).
    pub ground: Option<String>,
    /// Whether `--radius` was given (else the radius is the model file's).
    pub radius_from_flag: bool,
}

impl Ball {
    /// Whether the ball makes the problem robust (radius > 0).
    pub fn is_robust(&self) -> bool {
        !self.ambiguity.is_nominal()
    }
}

/// g(λ) = Σ_e p̂_e min_e' (v_e' + λ c(e, e')) − λ b.
fn dual_objective(probs: &[f64], v: &[f64], cost: &[f64], budget: f64, lambda: f64) -> f64 {
    let k = probs.len();
    let mut s = 0.0;
    for (e, &p) in probs.iter().enumerate() {
        if p == 0.0 {
            continue;
        }
        let mut m = f64::INFINITY;
        for (f, &vf) in v.iter().enumerate() {
            m = m.min(vf + lambda * cost[e * k + f]);
        }
        s += p * m;
    }
    s - lambda * budget
}

/// W(v) exactly: the dual's sup over λ ≥ 0, the largest g at λ = 0 and at every crossing of two
/// lines of a lower envelope (proofs/robust.md R2), with the maximising λ. `budget` = m^q > 0.
/// Ties keep the first: λ = 0, then the crossings in the loops' order (e, then f < h); a later
/// λ is kept only where its g is strictly larger.
pub fn worst_case_dual(probs: &[f64], v: &[f64], cost: &[f64], budget: f64) -> (f64, f64) {
    let k = probs.len();
    let mut best = (dual_objective(probs, v, cost, budget, 0.0), 0.0);
    for e in 0..k {
        if probs[e] == 0.0 {
            continue;
        }
        // a breakpoint of λ ↦ min_f (v_f + λ c(e, f)) is a λ > 0 where two of its lines cross;
        // every crossing is evaluated, attained or not: by weak duality each g(λ) ≤ W, so an
        // extra candidate cannot overshoot, and no rounding test can drop the maximiser (three
        // lines meeting at one λ)
        for f in 0..k {
            for h in (f + 1)..k {
                let dc = cost[e * k + h] - cost[e * k + f];
                if dc == 0.0 {
                    continue;
                }
                let lam = (v[f] - v[h]) / dc;
                if !(lam > 0.0 && lam.is_finite()) {
                    continue;
                }
                let g = dual_objective(probs, v, cost, budget, lam);
                if g > best.0 {
                    best = (g, lam);
                }
            }
        }
    }
    best
}

/// The dual's sup over a fixed grid of λ ≥ 0: a lower bound on W(v) (the peer's operator), with
/// the maximising λ; ties keep the grid's first.
pub fn worst_case_on_grid(
    probs: &[f64],
    v: &[f64],
    cost: &[f64],
    budget: f64,
    grid: &[f64],
) -> (f64, f64) {
    let mut best = (f64::NEG_INFINITY, f64::NAN);
    for &lam in grid {
        let g = dual_objective(probs, v, cost, budget, lam);
        if g > best.0 {
            best = (g, lam);
        }
    }
    best
}

/// What clarabel reports about one transport LP.
#[derive(Debug, Clone, Serialize)]
pub struct TransportEvidence {
    /// The primal objective Σ π v.
    pub value: f64,
    /// The dual objective.
    pub dual: f64,
    /// clarabel's status.
    pub status: String,
}

/// W(v) by the primal transport LP, solved by clarabel at tolerance `tol` for v moved affinely to
/// [0, 1] (so `tol` is relative to v's spread max v − min v): an independent route. An LP that
/// clarabel does not solve to that tolerance is [`Error::NotSolved`], naming its status; `v` has
/// one value per outcome and `cost` one per pair of outcomes (checked).
pub fn worst_case_lp(
    probs: &[f64],
    v: &[f64],
    cost: &[f64],
    budget: f64,
    tol: f64,
) -> Result<TransportEvidence> {
    if !(tol > 0.0 && tol.is_finite()) {
        return Err(Error::range("tol", tol, "(0, ∞): clarabel's tolerance"));
    }
    let k = probs.len();
    let nv = k * k;
    if v.len() != k {
        return Err(Error::range(
            "v",
            v.len(),
            format!("{k} values, one per outcome"),
        ));
    }
    if cost.len() != nv {
        return Err(Error::range(
            "cost",
            cost.len(),
            format!("{nv} costs, one per pair of outcomes"),
        ));
    }
    // rows: K equalities (marginals), 1 budget row, K² non-negativity rows
    let (mut ri, mut ci, mut vi) = (Vec::new(), Vec::new(), Vec::new());
    for e in 0..k {
        for f in 0..k {
            ri.push(e);
            ci.push(e * k + f);
            vi.push(1.0);
        }
    }
    for (x, &c) in cost.iter().enumerate() {
        if c != 0.0 {
            ri.push(k);
            ci.push(x);
            vi.push(c);
        }
    }
    for x in 0..nv {
        ri.push(k + 1 + x);
        ci.push(x);
        vi.push(-1.0);
    }
    let a = CscMatrix::new_from_triplets(k + 1 + nv, nv, ri, ci, vi);
    let mut b = probs.to_vec();
    b.push(budget);
    b.extend(std::iter::repeat_n(0.0, nv));
    // W(a + s·v) = a·Σp̂ + s·W(v) for s > 0: the plan's constraints do not depend on v, and its
    // mass is Σp̂ (1 up to the 1e-9 a model's law is checked to). So the LP is solved for v moved
    // to [0, 1] and its value moved back. Measured (proofs/robust.md R2): without the move,
    // clarabel stopped at AlmostSolved on 668 of 4000 random instances shifted by 10⁶, and on
    // sis-robust at γ = 0.999999, whose LPs have a constant v near −6·10⁵; with it, on 2 of 4000
    // at every size.
    let (lo, hi) = v
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &x| {
            (l.min(x), h.max(x))
        });
    // a constant v has W = v·Σp̂ (scale 1 leaves 0 in the LP); where v has a NaN or an infinite
    // value, or a spread that overflows, no move
    let (shift, scale) = if lo.is_finite() && (hi - lo).is_finite() {
        (lo, if hi > lo { hi - lo } else { 1.0 })
    } else {
        (0.0, 1.0)
    };
    let mass: f64 = probs.iter().sum();
    let q: Vec<f64> = (0..nv).map(|x| (v[x % k] - shift) / scale).collect();
    let p = CscMatrix::<f64>::zeros((nv, nv));
    let cones = [
        SupportedConeT::ZeroConeT(k),
        SupportedConeT::NonnegativeConeT(1 + nv),
    ];
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(200)
        .tol_gap_abs(tol)
        .tol_gap_rel(tol)
        .tol_feas(tol)
        .build()
        .expect("static settings are valid");
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings)
        .map_err(|e| Error::range("robust LP", format!("{e:?}"), "a well-formed LP"))?;
    solver.solve();
    let s = &solver.solution;
    // AlmostSolved is judged by clarabel's looser reduced tolerances: not a certificate here
    if !matches!(s.status, SolverStatus::Solved) {
        return Err(Error::NotSolved {
            what: "the transport LP".into(),
            status: format!("{:?}", s.status),
            tol,
        });
    }
    Ok(TransportEvidence {
        value: shift * mass + scale * s.obj_val,
        dual: shift * mass + scale * s.obj_val_dual,
        status: format!("{:?}", s.status),
    })
}

/// The worst-case expectation W under a ball around the nominal law p̂, for values given at the
/// outcomes (module docs; proofs/robust.md R2, R9): the exact dual at its breakpoints or the sup
/// over a λ grid, by the ball's rule; radius 0 is the expectation Σ_e p̂_e v_e in index order
/// (the nominal backup's sum, [`crate::bellman::backup`]). It is what the robust reference and the
/// robust Theorem 2 check use at points of the simplex off the grid.
#[derive(Debug, Clone)]
pub struct WorstCase {
    probs: Vec<f64>,
    cost: Vec<f64>,
    budget: f64,
    lambda: LambdaRule,
    nominal: bool,
}

impl WorstCase {
    /// W for the nominal law `probs` under `ambiguity` (its outcomes must be the law's).
    pub fn new(probs: &[f64], ambiguity: &Ambiguity) -> Result<Self> {
        if ambiguity.outcomes != probs.len() {
            return Err(Error::range(
                "robust.metric",
                ambiguity.outcomes,
                format!("the model's {} common-noise outcomes", probs.len()),
            ));
        }
        if probs.len() < 2 && !ambiguity.is_nominal() {
            return Err(Error::range(
                "radius",
                ambiguity.radius,
                "0 for a model without common noise (one outcome: no other law to fear)",
            ));
        }
        Ok(WorstCase {
            probs: probs.to_vec(),
            cost: ambiguity.cost(),
            budget: ambiguity.budget(),
            lambda: ambiguity.lambda.clone(),
            nominal: ambiguity.is_nominal(),
        })
    }

    /// W(v) for v_e the value after outcome e.
    #[inline]
    pub fn eval(&self, v: &[f64]) -> f64 {
        if self.nominal {
            let mut ev = 0.0;
            for (p, x) in self.probs.iter().zip(v) {
                ev += p * x;
            }
            return ev;
        }
        match &self.lambda {
            LambdaRule::Exact => worst_case_dual(&self.probs, v, &self.cost, self.budget).0,
            LambdaRule::Grid(g) => worst_case_on_grid(&self.probs, v, &self.cost, self.budget, g).0,
        }
    }

    /// The robust Q(μ, ã) = f̃(μ, ã) + γ W(V(Φ^{ã,·}(μ))) of the known model for any function V of
    /// μ (the robust eq. (8); radius 0 is [`crate::bellman::model_q`] bit for bit).
    pub fn model_q<M: crate::model::MeanFieldModel + ?Sized>(
        &self,
        model: &M,
        mu: &[f64],
        feedback: usize,
        mut v: impl FnMut(&[f64]) -> f64,
    ) -> f64 {
        if self.nominal {
            return crate::bellman::model_q(model, mu, feedback, v);
        }
        let d = model.n_states();
        let mut out = [0.0; crate::simplex::MAX_STATES];
        let vals: Vec<f64> = (0..self.probs.len())
            .map(|e| {
                model.step(mu, feedback, e, &mut out[..d]);
                v(&out[..d])
            })
            .collect();
        model.reward(mu, feedback) + model.gamma() * self.eval(&vals)
    }

    /// The robust (T V)(μ) and its greedy feedback ([`crate::bellman::greedy`]'s tie rule).
    pub fn model_greedy<M: crate::model::MeanFieldModel + ?Sized>(
        &self,
        model: &M,
        mu: &[f64],
        mut v: impl FnMut(&[f64]) -> f64,
    ) -> (usize, f64) {
        crate::bellman::greedy(model.n_feedbacks(), |j| self.model_q(model, mu, j, &mut v))
    }
}

/// The projected problem with an ambiguity set on its noise law.
#[derive(Debug, Clone)]
pub struct RobustMdp<'a> {
    /// The nominal projected problem.
    pub mdp: &'a ProjectedMdp,
    /// The ball.
    pub ambiguity: Ambiguity,
    cost: Vec<f64>,
    budget: f64,
}

impl<'a> RobustMdp<'a> {
    /// The robust problem of `mdp` under `ambiguity` (its outcomes must be the mdp's).
    pub fn new(mdp: &'a ProjectedMdp, ambiguity: Ambiguity) -> Result<Self> {
        // the same checks as the worst case at a point of the simplex (outcomes, radius)
        WorstCase::new(&mdp.probs, &ambiguity)?;
        Ok(RobustMdp {
            mdp,
            cost: ambiguity.cost(),
            budget: ambiguity.budget(),
            ambiguity,
        })
    }

    /// The worst-case expectation of `next_values` (one per outcome) under the rule.
    #[inline]
    pub fn worst(&self, next_values: &[f64]) -> f64 {
        let p = &self.mdp.probs;
        match &self.ambiguity.lambda {
            LambdaRule::Exact => worst_case_dual(p, next_values, &self.cost, self.budget).0,
            LambdaRule::Grid(g) => worst_case_on_grid(p, next_values, &self.cost, self.budget, g).0,
        }
    }

    /// Robust Q(i, j) = f̃(μ̌_i, j) + γ W(V(next(i, j, ·))); radius 0 is the nominal backup.
    pub fn q_value(&self, v: &[f64], i: usize, j: usize, buf: &mut Vec<f64>) -> f64 {
        if self.ambiguity.is_nominal() {
            return self.mdp.q_value(v, i, j);
        }
        let m = self.mdp;
        let k = m.n_noise();
        let base = (i * m.n_feedbacks + j) * k;
        buf.clear();
        buf.extend((0..k).map(|e| v[m.next[base + e] as usize]));
        m.reward[i * m.n_feedbacks + j] + m.gamma * self.worst(buf)
    }

    /// The greedy feedback of `v` at point `i` under the robust backup ([`crate::bellman::greedy`]'s
    /// tie rule).
    pub fn greedy_at(&self, v: &[f64], i: usize, buf: &mut Vec<f64>) -> (usize, f64) {
        crate::bellman::greedy(self.mdp.n_feedbacks, |j| self.q_value(v, i, j, buf))
    }

    /// The robust Q table of `v` (row-major |Š| × |Ã|).
    pub fn q_table(&self, v: &[f64]) -> Vec<f64> {
        let mut buf = Vec::new();
        let nj = self.mdp.n_feedbacks;
        (0..self.mdp.n_points() * nj)
            .map(|r| self.q_value(v, r / nj, r % nj, &mut buf))
            .collect()
    }
}

/// Robust value iteration from V = 0 with the certified stop γ/(1−γ)‖V_{k+1} − V_k‖∞ ≤ `tol`
/// (T is a γ-contraction, proofs/robust.md R1); radius 0 gives nominal VI's values bit for bit.
pub fn robust_value_iteration(rmdp: &RobustMdp, tol: f64, max_iter: usize) -> Solution {
    if rmdp.ambiguity.is_nominal() {
        return super::vi::value_iteration(rmdp.mdp, tol, max_iter);
    }
    let mut buf = Vec::new();
    super::vi::iterate(
        rmdp.mdp.n_points(),
        rmdp.mdp.gamma,
        tol,
        max_iter,
        |v, out, policy| {
            for (i, (o, p)) in out.iter_mut().zip(policy.iter_mut()).enumerate() {
                (*p, *o) = rmdp.greedy_at(v, i, &mut buf);
            }
        },
    )
}

/// The robust residual by the transport LP ([`robust_residual_lp`]), and the tolerances it
/// needed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ResidualLp {
    /// ‖T V − V‖∞.
    pub residual: f64,
    /// The largest clarabel tolerance an LP needed: the one asked for, or a multiple of it from
    /// [`RESIDUAL_LP_RETRIES`] where clarabel stopped short of Solved at first.
    pub tol: f64,
    /// How many LPs needed more than the tolerance asked for.
    pub retried: usize,
}

/// The multiples of the asked tolerance the residual's LPs are tried at, in order: on 4000 random
/// instances the one LP clarabel left at AlmostSolved at 1e-13 was solved at 1e-12
/// (`cargo run --release --example transport_lp_accuracy`).
pub const RESIDUAL_LP_RETRIES: [f64; 3] = [1.0, 10.0, 100.0];

/// The robust Bellman residual ‖T V − V‖∞ with W computed by the primal LP (clarabel), apart
/// from the dual that robust VI uses: the a-posteriori check of a robust solution. With the
/// residual r, ‖V − V*‖∞ ≤ r/(1−γ) (up to the LPs' error, about their tolerance times the spread
/// of V over a point's successors). Each LP is tried at `tol` and then at the larger multiples of
/// [`RESIDUAL_LP_RETRIES`]; one that none solves is [`Error::NotSolved`], naming its grid point
/// and feedback.
pub fn robust_residual_lp(rmdp: &RobustMdp, v: &[f64], tol: f64) -> Result<ResidualLp> {
    let m = rmdp.mdp;
    let (k, nj) = (m.n_noise(), m.n_feedbacks);
    let cost = rmdp.ambiguity.cost();
    let budget = rmdp.ambiguity.budget();
    let mut out = ResidualLp {
        residual: 0.0,
        tol,
        retried: 0,
    };
    let mut nv = vec![0.0; k];
    for i in 0..m.n_points() {
        let mut best = f64::NEG_INFINITY;
        for j in 0..nj {
            let base = (i * nj + j) * k;
            for e in 0..k {
                nv[e] = v[m.next[base + e] as usize];
            }
            let w = if rmdp.ambiguity.is_nominal() {
                m.probs.iter().zip(&nv).map(|(p, x)| p * x).sum()
            } else {
                let mut solved = None;
                let mut last = String::new();
                for (r, f) in RESIDUAL_LP_RETRIES.iter().enumerate() {
                    match worst_case_lp(&m.probs, &nv, &cost, budget, f * tol) {
                        Ok(e) => {
                            if r > 0 {
                                out.retried += 1;
                                out.tol = out.tol.max(f * tol);
                            }
                            solved = Some(e.value);
                            break;
                        }
                        Err(Error::NotSolved { status, .. }) => last = status,
                        Err(e) => return Err(e),
                    }
                }
                solved.ok_or_else(|| Error::NotSolved {
                    what: format!("the transport LP of grid point {i}, feedback {j}"),
                    status: last,
                    tol: tol * RESIDUAL_LP_RETRIES[RESIDUAL_LP_RETRIES.len() - 1],
                })?
            };
            best = best.max(m.reward[i * nj + j] + m.gamma * w);
        }
        out.residual = out.residual.max((best - v[i]).abs());
    }
    Ok(out)
}

/// `mfrl solve --radius m`: robust value iteration on Š_n, its a-posteriori check, and the values
/// at the model's standard starts; with a λ grid, also its distance to the exact robust solution.
#[derive(Debug, Clone, Serialize)]
pub struct RobustReport {
    /// The grid.
    pub grid: super::solve::GridInfo,
    /// γ per step.
    pub gamma: f64,
    /// The number of common-noise outcomes K.
    pub noise_outcomes: usize,
    /// The nominal law p̂.
    pub nominal_probs: Vec<f64>,
    /// The noise values whose distances are the ground metric (null for an explicit metric).
    pub ground: Option<String>,
    /// The ball and the λ rule.
    pub ambiguity: Ambiguity,
    /// Robust value iteration (its certified bound is on the distance to the fixed point of the
    /// operator it iterates: the exact one, or the λ grid's).
    pub vi: Solution,
    /// ‖T V − V‖∞ for the exact robust operator, with W by the primal LP (clarabel); null where
    /// an LP was not solved at any tolerance of [`RESIDUAL_LP_RETRIES`] (`residual_message` says
    /// where, and clarabel's status), and the report is then not accurate.
    pub residual_exact_operator: Option<f64>,
    /// The largest tolerance the residual's LPs needed ([`ResidualLp::tol`]; null with the
    /// residual).
    pub residual_lp_tol: Option<f64>,
    /// How many of the residual's LPs needed more than the tolerance asked for (null with the
    /// residual).
    pub residual_lp_retried: Option<usize>,
    /// residual_exact_operator / (1 − γ): a certified bound on ‖V − V*‖∞ for the exact robust V*
    /// (up to the LP's tolerance); null with the residual.
    pub distance_to_exact_bound: Option<f64>,
    /// Why the residual is null (clarabel's status on the LP that failed); null when computed.
    pub residual_message: Option<String>,
    /// With a λ grid: the sup distance between its values and the exact robust values (null for
    /// the exact rule).
    pub grid_vs_exact_values: Option<f64>,
    /// With a λ grid: the fraction of grid points where its greedy feedback differs from the
    /// exact robust one (null for the exact rule).
    pub grid_vs_exact_policy: Option<f64>,
    /// The robust value V(Proj μ₀) and the greedy feedback at the model's standard μ₀.
    pub points: Vec<super::solve::PointValue>,
    /// The a-posteriori check (exact rule: the residual of the exact operator against
    /// (1 − γ)·10⁻⁹·max(1, ‖V‖∞), as `mfrl solve`'s checks).
    pub checks: std::collections::BTreeMap<String, crate::metrics::Check>,
    /// Whether every check holds.
    pub accurate: bool,
}

/// The tolerance of clarabel in the robust residual.
pub const RESIDUAL_LP_TOL: f64 = 1e-13;

/// Robust VI on Š_n for `model` under `ambiguity` (see [`RobustReport`]), its residual's LPs at
/// clarabel's tolerance [`RESIDUAL_LP_TOL`].
pub fn robust_report<M: crate::model::MeanFieldModel + ?Sized>(
    model: &M,
    n: usize,
    ambiguity: Ambiguity,
    ground: Option<String>,
    inits: &[Vec<f64>],
) -> Result<RobustReport> {
    robust_report_with(model, n, ambiguity, ground, inits, RESIDUAL_LP_TOL)
}

/// [`robust_report`] with the residual's LPs at tolerance `lp_tol` (relative to the values'
/// spread at each LP, [`worst_case_lp`]); a tolerance clarabel cannot reach leaves the residual
/// null and the report not accurate.
pub fn robust_report_with<M: crate::model::MeanFieldModel + ?Sized>(
    model: &M,
    n: usize,
    ambiguity: Ambiguity,
    ground: Option<String>,
    inits: &[Vec<f64>],
    lp_tol: f64,
) -> Result<RobustReport> {
    if !(lp_tol > 0.0 && lp_tol.is_finite()) {
        return Err(Error::range(
            "lp_tol",
            lp_tol,
            "(0, ∞): clarabel's tolerance",
        ));
    }
    let grid = crate::simplex::SimplexGrid::new(n, model.n_states())?;
    let mdp = ProjectedMdp::build(model, grid)?;
    let rmdp = RobustMdp::new(&mdp, ambiguity.clone())?;
    let vi = robust_value_iteration(&rmdp, super::solve::VI_TOL, super::solve::VI_MAX_ITER);
    let exact_rule = Ambiguity {
        lambda: LambdaRule::Exact,
        ..ambiguity.clone()
    };
    let exact = RobustMdp::new(&mdp, exact_rule)?;
    // an LP clarabel does not solve is a residual not computed, not bad input: null, and the
    // report is not accurate (exit 3 from the CLI)
    let (lp, residual_message) = match robust_residual_lp(&exact, &vi.values, lp_tol) {
        Ok(r) => (Some(r), None),
        Err(e @ Error::NotSolved { .. }) => (None, Some(e.to_string())),
        Err(e) => return Err(e),
    };
    let residual = lp.map(|r| r.residual);
    let g = mdp.gamma;
    let (gv, gp) = match ambiguity.lambda {
        LambdaRule::Exact => (None, None),
        LambdaRule::Grid(_) => {
            let ex =
                robust_value_iteration(&exact, super::solve::VI_TOL, super::solve::VI_MAX_ITER);
            let d = crate::metrics::sup_distance(&vi.values, &ex.values);
            let diff = vi
                .policy
                .iter()
                .zip(&ex.policy)
                .filter(|(a, b)| a != b)
                .count();
            (Some(d), Some(diff as f64 / vi.policy.len() as f64))
        }
    };
    let scale = crate::bellman::nan_max(vi.values.iter().map(|v| v.abs())).max(1.0);
    let mut checks = std::collections::BTreeMap::new();
    if matches!(ambiguity.lambda, LambdaRule::Exact) {
        let tol = (1.0 - g) * 1e-9 * scale;
        // a residual not computed is NaN here (JSON null) and fails
        let value = residual.unwrap_or(f64::NAN);
        checks.insert(
            "robust_residual".to_string(),
            crate::metrics::Check {
                value,
                tolerance: tol,
                ok: value <= tol,
            },
        );
    }
    let accurate =
        checks.values().all(|c| c.ok) && vi.status == Status::Converged && residual.is_some();
    let mut buf = Vec::new();
    let mut points = Vec::with_capacity(inits.len());
    for mu in inits {
        crate::error::check_distribution("init", mu, model.n_states())?;
        let i = mdp.grid.project_rank(mu);
        let (j, _) = rmdp.greedy_at(&vi.values, i, &mut buf);
        points.push(super::solve::PointValue {
            init: mu.clone(),
            value: vi.values[i],
            action: super::solve::actions_of(j, model),
            eval_value: None,
        });
    }
    Ok(RobustReport {
        grid: super::solve::GridInfo::of(&mdp.grid),
        gamma: g,
        noise_outcomes: mdp.n_noise(),
        nominal_probs: mdp.probs.clone(),
        ground,
        ambiguity,
        residual_exact_operator: residual,
        residual_lp_tol: lp.map(|r| r.tol),
        residual_lp_retried: lp.map(|r| r.retried),
        distance_to_exact_bound: residual.map(|r| r / (1.0 - g)),
        residual_message,
        grid_vs_exact_values: gv,
        grid_vs_exact_policy: gp,
        vi,
        points,
        checks,
        accurate,
    })
}

impl std::fmt::Display for RobustReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let a = &self.ambiguity;
        let rule = match &a.lambda {
            LambdaRule::Exact => "exact (dual at its breakpoints)".to_string(),
            LambdaRule::Grid(g) => format!("a grid of {} λ values", g.len()),
        };
        writeln!(
            f,
            "robust projected problem on Š_{} ({} points), γ = {:.6}: Wasserstein-{} ball of radius {} \
             around p̂ = {} on {} ({}), λ: {rule}",
            self.grid.n,
            self.grid.size,
            self.gamma,
            a.order,
            a.radius,
            super::solve::fmt_vec(&self.nominal_probs),
            self.ground.as_deref().unwrap_or("an explicit metric"),
            self.noise_outcomes,
        )?;
        writeln!(
            f,
            "  robust VI: {:?}, {} sweeps, certified bound {:.2e}, {:.3} s",
            self.vi.status,
            self.vi.iterations,
            self.vi.error_bound.unwrap_or(f64::NAN),
            self.vi.seconds
        )?;
        match (self.residual_exact_operator, self.distance_to_exact_bound) {
            (Some(r), Some(d)) => writeln!(
                f,
                "  residual of the exact robust operator (W by the transport LP{}): {r:.2e}, so ‖V − V*‖∞ ≤ {d:.2e}",
                match (self.residual_lp_retried, self.residual_lp_tol) {
                    (Some(n), Some(t)) if n > 0 => format!("; {n} LPs solved only at tolerance up to {t:e}"),
                    _ => String::new(),
                }
            )?,
            _ => writeln!(
                f,
                "  residual of the exact robust operator: none ({})",
                self.residual_message.as_deref().unwrap_or("not computed")
            )?,
        }
        if let (Some(d), Some(p)) = (self.grid_vs_exact_values, self.grid_vs_exact_policy) {
            writeln!(
                f,
                "  λ grid against the exact operator: values {d:.3e} apart, greedy feedback differs at {:.1}% of the points",
                100.0 * p
            )?;
        }
        for p in &self.points {
            writeln!(
                f,
                "  V_robust(Proj {}) = {:.8}, action {:?}",
                super::solve::fmt_vec(&p.init),
                p.value,
                p.action
            )?;
        }
        Ok(())
    }
}

/// The drifted law (1 − p)·p̂ + p·δ_worst (the peer's `make_true_law`), checked: p ∈ [0, 1],
/// `worst` an outcome index.
pub fn drifted_law(probs: &[f64], drift: f64, worst: usize) -> Result<Vec<f64>> {
    if !(0.0..=1.0).contains(&drift) {
        return Err(Error::range("drifts", drift, "[0, 1]"));
    }
    if worst >= probs.len() {
        return Err(Error::range(
            "worst",
            worst,
            format!("an outcome index < {}", probs.len()),
        ));
    }
    Ok(probs
        .iter()
        .enumerate()
        .map(|(e, &q)| (1.0 - drift) * q + if e == worst { drift } else { 0.0 })
        .collect())
}

/// The feedback `policy` (one per grid point) on the projected chain of `mdp`, evaluated exactly
/// under the law `probs` by one sparse LU solve: the mean of its reward-to-go over the grid
/// points (the peer's `evaluate_policy_exact`, a uniform start on the grid; they iterate to a
/// 10⁻¹⁰ step instead).
pub fn mean_value_under(mdp: &ProjectedMdp, policy: &[usize], probs: &[f64]) -> Result<f64> {
    let mut t = mdp.clone();
    t.probs = probs.to_vec();
    let v = super::pi::evaluate(&t, policy)
        .map_err(|e| Error::range("policy evaluation", e, "a solvable system"))?;
    Ok(v.iter().sum::<f64>() / v.len() as f64)
}

/// The greedy feedback of each row of a Q table (row-major |Š| × |Ã|), [`crate::bellman::greedy`]'s
/// tie rule.
pub fn greedy_of_table(q: &[f64], n_feedbacks: usize) -> Vec<usize> {
    q.chunks(n_feedbacks)
        .map(|r| crate::bellman::greedy_row(r).0)
        .collect()
}

/// One cell of a robustness profile: the policy that is optimal for the ball of `radius`, evaluated
/// exactly on the projected chain under the drifted law (1 − drift)·p̂ + drift·δ_worst.
#[derive(Debug, Clone, Serialize)]
pub struct ProfileCell {
    /// The radius the policy was computed for.
    pub radius: f64,
    /// The drift p of the true law towards the worst outcome.
    pub drift: f64,
    /// The true law.
    pub true_probs: Vec<f64>,
    /// The policy's mean reward-to-go over the grid points under the true law (the peer's
    /// evaluation: a uniform start on the grid).
    pub mean_value: f64,
}

/// The exact robust policy (greedy of robust VI under the rule of `metric`) of the ball of radius
/// `radius` around the law of `mdp` with the ground metric of `metric`.
pub fn robust_policy(mdp: &ProjectedMdp, metric: &Ambiguity, radius: f64) -> Result<Solution> {
    let k = mdp.n_noise();
    let mut a = Ambiguity::from_metric(metric.metric.clone(), k, radius, metric.order)?;
    a.lambda = metric.lambda.clone();
    let r = RobustMdp::new(mdp, a)?;
    Ok(robust_value_iteration(
        &r,
        super::solve::VI_TOL,
        super::solve::VI_MAX_ITER,
    ))
}

/// The exact robustness profile on the projected problem `mdp`: for each radius, the greedy
/// policy of robust VI (the `lambda` rule), evaluated by one sparse LU solve under each drifted
/// law (1 − p)·p̂ + p·δ_worst.
pub fn exact_profile(
    mdp: &ProjectedMdp,
    metric: &Ambiguity,
    radii: &[f64],
    drifts: &[f64],
    worst: usize,
) -> Result<Vec<ProfileCell>> {
    let mut out = Vec::new();
    for &p in drifts {
        drifted_law(&mdp.probs, p, worst)?;
    }
    for &radius in radii {
        let s = robust_policy(mdp, metric, radius)?;
        for &p in drifts {
            let law = drifted_law(&mdp.probs, p, worst)?;
            out.push(ProfileCell {
                radius,
                drift: p,
                mean_value: mean_value_under(mdp, &s.policy, &law)?,
                true_probs: law,
            });
        }
    }
    Ok(out)
}
