//! The jobs behind the CLI's subcommands, as library functions returning plain serde reports (so
//! tests and scripts get the same numbers as `mfrl … --json`).

use std::collections::BTreeMap;

use serde::Serialize;

use crate::error::{check_distribution, Error, Result};
use crate::exact::reference::{Certificate, Reference, ReferenceSettings};
use crate::exact::{lp, pi, vi, ProjectedMdp, Solution};
use crate::metrics::{projected_bellman_residual, sup_distance};
use crate::model::cyber::Cyber;
use crate::model::{decode_feedback, MeanFieldModel};
use crate::simplex::SimplexGrid;

/// The three reference initial distributions of the cyber example (paper §4, Figure 2; Carmona &
/// Delarue Vol. I §7.2.3): (¼,¼,¼,¼), (1,0,0,0), (0,0,0,1).
pub const CYBER_INITS: [[f64; 4]; 3] = [
    [0.25, 0.25, 0.25, 0.25],
    [1.0, 0.0, 0.0, 0.0],
    [0.0, 0.0, 0.0, 1.0],
];

/// Tolerance of value iteration's certified stop in `solve`.
pub const VI_TOL: f64 = 1e-12;
/// Tolerance (absolute gap and feasibility) passed to clarabel for the LP.
pub const LP_TOL: f64 = 1e-10;

/// `grid` in the solve report.
#[derive(Debug, Clone, Serialize)]
pub struct GridInfo {
    /// The resolution n.
    pub n: usize,
    /// |Š_n|.
    pub size: usize,
    /// The covering radius ε_S.
    pub eps_s: f64,
}

/// One solver's entry in the solve report.
#[derive(Debug, Clone, Serialize)]
pub struct SolverEntry {
    /// Iterations.
    pub iterations: usize,
    /// ‖T̂V − V‖∞ by [`crate::metrics::projected_bellman_residual`].
    pub residual: f64,
    /// Seconds.
    pub seconds: f64,
    /// The solver's own report (status, certified bound, clarabel's evidence).
    pub report: Solution,
}

/// A reference distribution's line in a report.
#[derive(Debug, Clone, Serialize)]
pub struct PointValue {
    /// μ₀.
    pub init: Vec<f64>,
    /// The value.
    pub value: f64,
    /// The greedy feedback as per-state actions.
    pub action: Vec<usize>,
}

/// `mfrl solve`.
#[derive(Debug, Clone, Serialize)]
pub struct SolveReport {
    /// The grid.
    pub grid: GridInfo,
    /// γ per step.
    pub gamma: f64,
    /// Number of common-noise outcomes.
    pub noise_outcomes: usize,
    /// Each solver run.
    pub solvers: BTreeMap<String, SolverEntry>,
    /// The largest sup-norm distance between the values of any two solvers.
    pub max_disagreement: f64,
    /// V̌(Proj μ₀) and the greedy feedback there, for the three reference μ₀.
    pub points: Vec<PointValue>,
}

/// Which solvers to run: "vi", "pi", "lp" or "all".
pub fn parse_solvers(s: &str) -> Result<Vec<&'static str>> {
    match s {
        "vi" => Ok(vec!["vi"]),
        "pi" => Ok(vec!["pi"]),
        "lp" => Ok(vec!["lp"]),
        "all" => Ok(vec!["vi", "pi", "lp"]),
        _ => Err(Error::unknown("solver", s, "vi, pi, lp, all")),
    }
}

/// The greedy feedback of values `v` at grid point `i`, as per-state actions.
fn greedy_actions(
    mdp: &ProjectedMdp,
    v: &[f64],
    i: usize,
    n_actions: usize,
    d: usize,
) -> Vec<usize> {
    let mut best = f64::NEG_INFINITY;
    let mut arg = 0;
    for j in 0..mdp.n_feedbacks {
        let q = mdp.q_value(v, i, j);
        if q > best {
            best = q;
            arg = j;
        }
    }
    let mut a = vec![0; d];
    decode_feedback(arg, n_actions, &mut a);
    a
}

/// Solves the projected problem on Š_n with the chosen solvers.
pub fn solve<M: MeanFieldModel>(
    model: &M,
    n: usize,
    solvers: &[&str],
    inits: &[Vec<f64>],
) -> Result<SolveReport> {
    let d = model.n_states();
    for (i, mu) in inits.iter().enumerate() {
        check_distribution(&format!("init[{i}]"), mu, d)?;
    }
    let grid = SimplexGrid::new(n, d)?;
    let mdp = ProjectedMdp::build(model, grid.clone())?;
    let mut out = BTreeMap::new();
    let mut sols: Vec<Solution> = Vec::new();
    for &s in solvers {
        let sol = match s {
            "vi" => vi::value_iteration(&mdp, VI_TOL, 1_000_000),
            "pi" => pi::policy_iteration(&mdp, 10_000),
            "lp" => lp::linear_program(&mdp, LP_TOL),
            other => return Err(Error::unknown("solver", other, "vi, pi, lp")),
        };
        let residual = projected_bellman_residual(model, &grid, &sol.values);
        out.insert(
            s.to_string(),
            SolverEntry {
                iterations: sol.iterations,
                residual,
                seconds: sol.seconds,
                report: sol.clone(),
            },
        );
        sols.push(sol);
    }
    let mut max_dis: f64 = 0.0;
    for a in 0..sols.len() {
        for b in a + 1..sols.len() {
            max_dis = max_dis.max(sup_distance(&sols[a].values, &sols[b].values));
        }
    }
    let first = &sols[0];
    let points = inits
        .iter()
        .map(|mu| {
            let i = grid.project_rank(mu);
            PointValue {
                init: mu.clone(),
                value: first.values[i],
                action: greedy_actions(&mdp, &first.values, i, model.n_actions(), d),
            }
        })
        .collect();
    Ok(SolveReport {
        grid: GridInfo {
            n,
            size: grid.size(),
            eps_s: grid.eps_s(),
        },
        gamma: model.gamma(),
        noise_outcomes: model.noise_probs().len(),
        solvers: out,
        max_disagreement: max_dis,
        points,
    })
}

/// A reference point: V* within `bound`.
#[derive(Debug, Clone, Serialize)]
pub struct ReferencePoint {
    /// μ₀.
    pub init: Vec<f64>,
    /// The reference V*(μ₀) (V^π of the certified candidate).
    pub value: f64,
    /// The certified bound: V^π(μ₀) ≤ V*(μ₀) ≤ V^π(μ₀) + bound (up to the sampling of the sup).
    pub bound: f64,
    /// The candidate's feedback at μ₀, per state.
    pub action: Vec<usize>,
    /// The Monte-Carlo standard error (0 without common noise).
    pub std_error: f64,
    /// V̌(Proj μ₀) of the projected problem on the grid `projected_grid`.
    pub projected_value: f64,
    /// projected_value − value: how far the projected problem is from the true one here.
    pub projected_gap: f64,
}

/// `mfrl reference`.
#[derive(Debug, Clone, Serialize)]
pub struct ReferenceReport {
    /// γ per step.
    pub gamma: f64,
    /// The three reference points.
    pub points: Vec<ReferencePoint>,
    /// The certificate.
    pub certificate: Certificate,
    /// The settings.
    pub settings: ReferenceSettings,
    /// Resolution of the projected problem compared against.
    pub projected_grid: usize,
    /// Sweeps of the fine-grid semi-Lagrangian iteration.
    pub fine_iterations: usize,
}

/// Builds the reference and evaluates it at `inits`; compares with the projected problem on Š_n.
pub fn reference<M: MeanFieldModel>(
    model: &M,
    settings: &ReferenceSettings,
    inits: &[Vec<f64>],
    projected_grid: usize,
) -> Result<ReferenceReport> {
    let d = model.n_states();
    for (i, mu) in inits.iter().enumerate() {
        check_distribution(&format!("init[{i}]"), mu, d)?;
    }
    let r = Reference::build(model, settings)?;
    let grid = SimplexGrid::new(projected_grid, d)?;
    let mdp = ProjectedMdp::build(model, grid.clone())?;
    let vhat = vi::value_iteration(&mdp, VI_TOL, 1_000_000).values;
    let points = inits
        .iter()
        .map(|mu| {
            let (value, se) = r.value(mu);
            let pv = vhat[grid.project_rank(mu)];
            ReferencePoint {
                init: mu.clone(),
                value,
                bound: r.certificate.bound,
                action: r.action(mu),
                std_error: se,
                projected_value: pv,
                projected_gap: pv - value,
            }
        })
        .collect();
    Ok(ReferenceReport {
        gamma: model.gamma(),
        points,
        certificate: r.certificate.clone(),
        settings: settings.clone(),
        projected_grid,
        fine_iterations: r.policy.iterations,
    })
}

/// `mfrl rollout` (finite models).
#[derive(Debug, Clone, Serialize)]
pub struct RolloutReport {
    /// The policy's name.
    pub policy: String,
    /// Times t = 0, Δt, …, T.
    pub times: Vec<f64>,
    /// The distribution at each time.
    pub flow: Vec<Vec<f64>>,
    /// The feedback used at each step (per-state actions), one fewer than `flow`.
    pub actions: Vec<Vec<usize>>,
    /// Σ_t γ^t f̃(μ_t, ã_t) over the steps taken.
    pub value: f64,
}

/// A policy for rollouts on the unprojected cyber dynamics.
pub enum CyberPolicy<'a> {
    /// The reference candidate policy.
    Reference(Box<Reference<'a, Cyber>>),
    /// The greedy policy of the projected solution on Š_n, applied at Proj μ.
    Projected {
        /// The tabulated projected problem.
        mdp: Box<ProjectedMdp>,
        /// Its value.
        values: Vec<f64>,
    },
}

/// Rolls out `policy` from `init` for `horizon` units of time (round(T/Δt) steps) on the
/// unprojected dynamics with noise outcome 0 at every step (the model without common noise).
pub fn rollout_cyber(
    model: &Cyber,
    policy_name: &str,
    grid: usize,
    ref_settings: &ReferenceSettings,
    init: &[f64],
    horizon: f64,
) -> Result<RolloutReport> {
    check_distribution("init", init, 4)?;
    if !(horizon >= 0.0 && horizon.is_finite()) {
        return Err(Error::range(
            "horizon",
            horizon,
            "[0, ∞), finite (units of time)",
        ));
    }
    let policy = match policy_name {
        "reference" => CyberPolicy::Reference(Box::new(Reference::build(model, ref_settings)?)),
        "projected" => {
            let g = SimplexGrid::new(grid, 4)?;
            let mdp = ProjectedMdp::build(model, g)?;
            let values = vi::value_iteration(&mdp, VI_TOL, 1_000_000).values;
            CyberPolicy::Projected {
                mdp: Box::new(mdp),
                values,
            }
        }
        other => return Err(Error::unknown("policy", other, "reference, projected")),
    };
    let act = |mu: &[f64]| -> usize {
        match &policy {
            CyberPolicy::Reference(r) => r.policy.action(mu),
            CyberPolicy::Projected { mdp, values } => {
                let i = mdp.grid.project_rank(mu);
                (0..mdp.n_feedbacks)
                    .fold((0, f64::NEG_INFINITY), |(a, b), j| {
                        let q = mdp.q_value(values, i, j);
                        if q > b {
                            (j, q)
                        } else {
                            (a, b)
                        }
                    })
                    .0
            }
        }
    };
    Ok(rollout_with(model, policy_name, act, init, horizon))
}

/// Rolls out any feedback policy on a finite model (noise outcome 0).
pub fn rollout_with<M: MeanFieldModel, P: Fn(&[f64]) -> usize>(
    model: &M,
    name: &str,
    act: P,
    init: &[f64],
    horizon_steps_time: f64,
) -> RolloutReport {
    let d = model.n_states();
    let dtm = model.dt();
    let steps = (horizon_steps_time / dtm).round() as usize;
    let mut mu = init.to_vec();
    let mut flow = vec![mu.clone()];
    let mut actions = Vec::with_capacity(steps);
    let mut times = vec![0.0];
    let mut out = vec![0.0; d];
    let mut value = 0.0;
    let mut disc = 1.0;
    for t in 0..steps {
        let j = act(&mu);
        value += disc * model.reward(&mu, j);
        disc *= model.gamma();
        model.step(&mu, j, 0, &mut out);
        mu.copy_from_slice(&out);
        let mut a = vec![0; d];
        decode_feedback(j, model.n_actions(), &mut a);
        actions.push(a);
        flow.push(mu.clone());
        times.push((t + 1) as f64 * dtm);
    }
    RolloutReport {
        policy: name.into(),
        times,
        flow,
        actions,
        value,
    }
}

/// `mfrl rollout --model swarm`: the flow of the oracle under a stationary velocity field.
#[derive(Debug, Clone, Serialize)]
pub struct SwarmRolloutReport {
    /// The policy's name.
    pub policy: String,
    /// Times t = 0, Δt, …, T.
    pub times: Vec<f64>,
    /// The density at each time.
    pub flow: Vec<Vec<f64>>,
    /// L¹ distance h·Σ|M_t − m_h| to the ergodic density of the solver, at each time.
    pub distance_l1: Vec<f64>,
    /// Sup distance to the ergodic density, at each time.
    pub distance_sup: Vec<f64>,
    /// Σ_t γ^t r_t over the steps taken.
    pub value: f64,
    /// The ergodic value J_h of the solver on the same grid.
    pub ergodic_value: f64,
}

/// Parses an initial density: `gaussian:MEAN,STD` or `ergodic` (the explicit density).
pub fn swarm_init(model: &crate::model::swarm::Swarm, spec: &str) -> Result<Vec<f64>> {
    if spec == "ergodic" {
        return Ok(model.ergodic_histogram());
    }
    let bad = || Error::range("init", spec, "gaussian:MEAN,STD (STD > 0) or ergodic");
    let rest = spec.strip_prefix("gaussian:").ok_or_else(bad)?;
    let parts: Vec<f64> = rest
        .split(',')
        .map(|t| t.trim().parse::<f64>().map_err(|_| bad()))
        .collect::<Result<_>>()?;
    if parts.len() != 2 {
        return Err(bad());
    }
    model.gaussian(parts[0], parts[1])
}

/// Rolls the oracle out from `init` for `horizon` units of time under the ergodic solver's control
/// (centred scheme, same grid).
pub fn rollout_swarm(
    model: &crate::model::swarm::Swarm,
    init: &[f64],
    horizon: f64,
) -> Result<SwarmRolloutReport> {
    use crate::exact::ergodic::{solve_ergodic, ErgodicScheme};
    model.check_density("init", init)?;
    if !(horizon >= 0.0 && horizon.is_finite()) {
        return Err(Error::range(
            "horizon",
            horizon,
            "[0, ∞), finite (units of time)",
        ));
    }
    let erg = solve_ergodic(model.n_p(), model.params().sigma, ErgodicScheme::Centred)?;
    let steps = (horizon / model.dt()).round() as usize;
    let h = model.h();
    let dist = |m: &[f64]| {
        let l1 = h * m
            .iter()
            .zip(&erg.m)
            .map(|(a, b)| (a - b).abs())
            .sum::<f64>();
        (l1, sup_distance(m, &erg.m))
    };
    let mut m = init.to_vec();
    let mut out = vec![0.0; m.len()];
    let (l1, sup) = dist(&m);
    let mut rep = SwarmRolloutReport {
        policy: "ergodic".into(),
        times: vec![0.0],
        flow: vec![m.clone()],
        distance_l1: vec![l1],
        distance_sup: vec![sup],
        value: 0.0,
        ergodic_value: erg.value,
    };
    let mut disc = 1.0;
    for t in 0..steps {
        rep.value += disc * model.reward(&m, &erg.a);
        disc *= model.gamma();
        model.step(&m, &erg.a, &mut out);
        std::mem::swap(&mut m, &mut out);
        let (l1, sup) = dist(&m);
        rep.times.push((t + 1) as f64 * model.dt());
        rep.flow.push(m.clone());
        rep.distance_l1.push(l1);
        rep.distance_sup.push(sup);
    }
    Ok(rep)
}

/// One line of the discounted-versus-ergodic comparison.
#[derive(Debug, Clone, Serialize)]
pub struct DiscountedLine {
    /// The discount per unit of time ρ (γ = ρ^Δt per step).
    pub discount: f64,
    /// (1−γ)/Δt · V_γ from the ergodic density under the ergodic control.
    pub scaled_value: f64,
    /// The same from the wrapped Gaussian of mean 0.2 and standard deviation 0.1 (the transient
    /// costs weigh (1−γ) of their sum, so this tends to J_h only as γ → 1).
    pub scaled_value_from_gaussian: f64,
    /// J_h.
    pub ergodic_value: f64,
}

/// (1−γ)/Δt·V_γ against J_h for each discount per unit of time, started at the solver's ergodic
/// density (truncated where γ^H < 1e-10).
pub fn discounted_vs_ergodic(
    params: &crate::model::swarm::SwarmParams,
    discounts: &[f64],
) -> Result<Vec<DiscountedLine>> {
    use crate::exact::ergodic::{solve_ergodic, ErgodicScheme};
    let erg = solve_ergodic(params.n_p, params.sigma, ErgodicScheme::Centred)?;
    discounts
        .iter()
        .map(|&rho| {
            let p = crate::model::swarm::SwarmParams {
                discount: rho,
                gamma: None,
                ..params.clone()
            };
            let model = p.build()?;
            let g = model.gamma();
            let steps = (1e-10f64.ln() / g.ln()).ceil() as usize;
            let value_from = |mut m: Vec<f64>| {
                let mut out = vec![0.0; m.len()];
                let (mut v, mut disc) = (0.0, 1.0);
                for _ in 0..steps {
                    v += disc * model.reward(&m, &erg.a);
                    disc *= g;
                    model.step(&m, &erg.a, &mut out);
                    std::mem::swap(&mut m, &mut out);
                }
                (1.0 - g) / model.dt() * v
            };
            Ok(DiscountedLine {
                discount: rho,
                scaled_value: value_from(erg.m.clone()),
                scaled_value_from_gaussian: value_from(model.gaussian(0.2, 0.1)?),
                ergodic_value: erg.value,
            })
        })
        .collect()
}

/// One line of the policy gap.
#[derive(Debug, Clone, Serialize)]
pub struct GapLine {
    /// μ₀.
    pub init: Vec<f64>,
    /// V of the learned greedy policy on the true (unprojected) dynamics.
    pub value: f64,
    /// The reference V*(μ₀).
    pub reference: f64,
    /// reference − value (≥ 0 up to the reference's bound).
    pub gap: f64,
}

/// The gap a user cares about (issue: MFQ, item 5).
#[derive(Debug, Clone, Serialize)]
pub struct PolicyGap {
    /// At the three reference distributions.
    pub points: Vec<GapLine>,
    /// The mean gap over `sample_size` uniform μ₀ (seeded).
    pub mean_sample_gap: f64,
    /// The largest gap over the sample.
    pub max_sample_gap: f64,
    /// The sample size.
    pub sample_size: usize,
    /// The reference's bound on V*.
    pub reference_bound: f64,
}

/// `mfrl mfq`.
#[derive(Debug, Clone, Serialize)]
pub struct MfqReport {
    /// ε = ‖Q̌_N − Q̌‖∞ against the exact projected Q̌ (policy iteration).
    pub eps: f64,
    /// Episodes.
    pub episodes: usize,
    /// Q-updates (simulator calls).
    pub updates: u64,
    /// Updates per second.
    pub updates_per_second: f64,
    /// The covering time of (A4), measured.
    pub covering_time: Option<u64>,
    /// The value gap of the learned greedy policy on the true dynamics.
    pub policy_gap: PolicyGap,
    /// The greedy feedback at the three reference distributions.
    pub points: Vec<PointValue>,
    /// The variant.
    pub variant: crate::learn::mfq::Variant,
    /// The grid.
    pub grid: GridInfo,
    /// κ.
    pub kappa: f64,
    /// The seed.
    pub seed: u64,
}

/// Runs MFQ through the simulator and measures it against the exact projected solution and the
/// reference (the known model is used only for the measurement).
pub fn mfq_report<M: MeanFieldModel + Clone>(
    model: &M,
    n: usize,
    settings: &crate::learn::mfq::MfqSettings,
    reference: &ReferenceSettings,
    inits: &[Vec<f64>],
    gap_sample: usize,
) -> Result<MfqReport> {
    use crate::exact::reference::rollout_value;
    use crate::learn::mfq::{greedy, mfq};
    use rand::SeedableRng;
    let d = model.n_states();
    let grid = SimplexGrid::new(n, d)?;
    settings.check()?;
    let mdp = ProjectedMdp::build(model, grid.clone())?;
    let q_exact = mdp.q_table(&pi::policy_iteration(&mdp, 10_000).values);
    let learned = mfq(&crate::model::Sampled::new(model.clone()), &grid, settings)?;
    let eps = sup_distance(&learned.q, &q_exact);
    let r = Reference::build(model, reference)?;
    let nj = model.n_feedbacks();
    let h = crate::exact::reference::truncation_horizon(model.gamma(), model.reward_bound(), 1e-12);
    let pol = |mu: &[f64]| greedy(&learned.q, nj, &grid, settings.variant, mu);
    let line = |mu: &Vec<f64>| {
        let (v, _) = rollout_value(model, pol, mu, h, reference.mc_paths, reference.seed);
        let (rv, _) = r.value(mu);
        GapLine {
            init: mu.clone(),
            value: v,
            reference: rv,
            gap: rv - v,
        }
    };
    let points_gap: Vec<GapLine> = inits.iter().map(line).collect();
    let mut rng = rand_pcg::Pcg64::seed_from_u64(settings.seed ^ 0x6a9);
    let sample: Vec<Vec<f64>> = (0..gap_sample)
        .map(|_| crate::metrics::uniform_simplex(d, &mut rng))
        .collect();
    use rayon::prelude::*;
    let gaps: Vec<f64> = sample.par_iter().map(|mu| line(mu).gap).collect();
    let mean = gaps.iter().sum::<f64>() / gaps.len().max(1) as f64;
    let maxg = gaps.iter().cloned().fold(0.0, f64::max);
    let points = inits
        .iter()
        .map(|mu| {
            let i = grid.project_rank(mu);
            let j = pol(mu);
            let mut a = vec![0; d];
            decode_feedback(j, model.n_actions(), &mut a);
            PointValue {
                init: mu.clone(),
                value: learned.q[i * nj + j],
                action: a,
            }
        })
        .collect();
    Ok(MfqReport {
        eps,
        episodes: learned.episodes,
        updates: learned.updates,
        updates_per_second: learned.updates_per_second,
        covering_time: learned.covering_time,
        policy_gap: PolicyGap {
            points: points_gap,
            mean_sample_gap: mean,
            max_sample_gap: maxg,
            sample_size: gap_sample,
            reference_bound: r.certificate.bound,
        },
        points,
        variant: settings.variant,
        grid: GridInfo {
            n,
            size: grid.size(),
            eps_s: grid.eps_s(),
        },
        kappa: settings.kappa,
        seed: settings.seed,
    })
}
