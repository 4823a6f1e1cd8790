//! `mfrl mfq`: MFQ (Algorithm 1) through the simulator on Š_n, measured by the harness
//! ([`crate::eval::Harness`]): ε = ‖Q̌_N − Q̌‖∞ and the policy gap, with MFQ's own figures
//! (episodes, updates per second, the covering time of (A4)). On a robust problem (`--radius m`
//! or the model file's `[robust]`, m > 0) ε is measured against the exact robust Q̌ of the ball
//! instead, and `robust` adds the table's robust figures ([`crate::eval::RobustScore`]); the
//! policy gap stays the nominal one (against the certified nominal reference).

use serde::Serialize;

use crate::error::{Error, Result};
use crate::eval::{EvalSettings, Harness, PolicyGap, Problem};
use crate::learn::{Env, Learner};
use crate::model::{Feedback, MeanFieldModel, Sampled};
use crate::simplex::SimplexGrid;

/// `mfrl mfq`: MFQ through the simulator, measured by the harness.
#[derive(Debug, Clone, Serialize)]
pub struct MfqReport {
    /// ε = ‖Q̌_N − Q̌‖∞ against the exact projected Q̌ (policy iteration): the harness's `q_error`.
    pub eps: f64,
    /// Episodes.
    pub episodes: usize,
    /// Q-updates (simulator calls).
    pub updates: u64,
    /// Updates per second.
    pub updates_per_second: f64,
    /// Whether MFQ tabulated the transitions ([`crate::learn::mfq::mfq_with`]: the same bits).
    pub tabulated: bool,
    /// The simulator's evaluations: the distinct (μ̌, ã, e) computed when tabulated, else
    /// `updates`.
    pub evaluations: u64,
    /// The covering time of (A4), measured.
    pub covering_time: Option<u64>,
    /// The value gap of the learned greedy policy on the true dynamics.
    pub policy_gap: PolicyGap,
    /// The greedy feedback at the model's standard starts, with Q̌_N there.
    pub points: Vec<crate::exact::solve::PointValue>,
    /// The variant.
    pub variant: crate::learn::mfq::Variant,
    /// The grid.
    pub grid: crate::exact::solve::GridInfo,
    /// κ.
    pub kappa: f64,
    /// The seed.
    pub seed: u64,
    /// On a robust problem (radius > 0): the table's robust figures (ε above is then its
    /// `q_error`, against the exact robust Q̌); absent otherwise.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub robust: Option<crate::eval::RobustScore>,
}

/// Runs MFQ with `settings` on Š_n through the simulator of `model` and measures it.
pub fn mfq_report(
    model: &dyn MeanFieldModel,
    n: usize,
    settings: &crate::learn::mfq::MfqSettings,
    eval: &EvalSettings,
) -> Result<MfqReport> {
    mfq_report_and_table(model, n, settings, eval, None).map(|(r, _)| r)
}

/// The harness's robust problem for a ball `a` on Š_n of `model`: δ_worst the outcome whose δ law
/// costs the nominal optimal policy most ([`crate::app::robust_profile::worst_outcome`]), the
/// drifts 0 (the nominal law) and 1 (δ_worst).
pub fn robust_scoring(
    model: &dyn MeanFieldModel,
    n: usize,
    a: &crate::exact::robust::Ambiguity,
) -> Result<crate::eval::RobustScoring> {
    let grid = SimplexGrid::new(n, model.n_states())?;
    let mdp = crate::exact::ProjectedMdp::build(model, grid)?;
    Ok(crate::eval::RobustScoring {
        ambiguity: a.clone(),
        worst: crate::app::robust_profile::worst_outcome(&mdp)?,
        drifts: vec![0.0, 1.0],
    })
}

/// [`mfq_report`] with the learned table Q̌_N itself (the Python bindings' `mfrl.mfq`).
pub fn mfq_report_and_table(
    model: &dyn MeanFieldModel,
    n: usize,
    settings: &crate::learn::mfq::MfqSettings,
    eval: &EvalSettings,
    robust: Option<&crate::exact::robust::Ambiguity>,
) -> Result<(MfqReport, crate::learn::QTable)> {
    use crate::learn::mfq::MfqLearner;
    let grid = SimplexGrid::new(n, model.n_states())?;
    let learner = MfqLearner::new(n, settings.clone())?;
    let sim = Sampled::new(model);
    let pairs = learner.min_budget(Env::Finite(&sim));
    let budget = (settings.episodes as u64)
        .checked_mul(pairs)
        .ok_or_else(|| Error::range("episodes", settings.episodes, "episodes × |Š|·|Ã| < 2⁶⁴"))?;
    let harness = Harness::new(
        Problem::Finite {
            name: "model".into(),
            model,
        },
        eval,
    )?;
    // radius 0 is the nominal problem: the harness is left as it is, bit for bit
    let harness = match robust.filter(|a| !a.is_nominal()) {
        Some(a) => harness.with_robust(robust_scoring(model, n, a)?)?,
        None => harness,
    };
    let (learned, m) = learner.learn_with_result(&sim, budget, settings.seed)?;
    let table = learned.q_table.clone().expect("MFQ has a table");
    let points = model
        .standard_starts()
        .iter()
        .map(|mu| {
            let i = grid.project_rank(mu);
            let Feedback::Index(j) = learned.policy.feedback(mu) else {
                unreachable!("MFQ plays feedback indices")
            };
            crate::exact::solve::PointValue {
                init: mu.clone(),
                value: table.values[i * model.n_feedbacks() + j],
                action: crate::exact::solve::actions_of(j, model),
                eval_value: None,
            }
        })
        .collect();
    let r = harness.score(learner.name(), budget, settings.seed, learned)?;
    let report = MfqReport {
        eps: r.q_error.expect("MFQ has a table"),
        episodes: m.episodes,
        updates: m.updates,
        updates_per_second: m.updates_per_second,
        tabulated: m.tabulated,
        evaluations: m.evaluations,
        covering_time: m.covering_time,
        policy_gap: r.policy_gap.expect("finite problem"),
        points,
        variant: settings.variant,
        grid: crate::exact::solve::GridInfo::of(&grid),
        kappa: settings.kappa,
        seed: settings.seed,
        robust: r.robust,
    };
    Ok((report, table))
}

impl std::fmt::Display for MfqReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "MFQ ({:?}) on Š_{}: {} episodes, {} updates, {:.3e} updates/s ({} simulator evaluations{})",
            self.variant,
            self.grid.n,
            self.episodes,
            self.updates,
            self.updates_per_second,
            self.evaluations,
            if self.tabulated { ", transitions tabulated" } else { "" }
        )?;
        match &self.robust {
            None => writeln!(f, "  ε = ‖Q̌_N − Q̌‖∞ = {:.4e}", self.eps)?,
            Some(r) => {
                writeln!(
                    f,
                    "  robust problem: Wasserstein-{} ball of radius {}, λ rule {}",
                    r.order, r.radius, r.lambda_grid
                )?;
                writeln!(
                    f,
                    "  ε = ‖Q̌_N − Q̌_robust‖∞ = {:.4e} (to the nominal Q̌: {})",
                    self.eps,
                    r.q_error_nominal
                        .map_or("not computed".into(), |x| format!("{x:.4e}"))
                )?;
                for v in &r.values {
                    writeln!(
                        f,
                        "  greedy policy's mean value on the grid under drift {} towards outcome {}: {:.8}",
                        v.drift, r.worst, v.mean_value
                    )?;
                }
            }
        }
        let g = &self.policy_gap;
        writeln!(
            f,
            "  policy gap: mean {:.3e} ± {:.1e} (its Monte-Carlo standard error; relative {:.3e}), max {:.3e} over {} μ₀; reference bound {:.1e}: {}",
            g.mean_sample_gap,
            g.mean_sample_gap_std_error,
            g.mean_sample_gap_rel,
            g.max_sample_gap,
            g.sample_size,
            g.reference_bound,
            g.verdict.map_or("no verdict (a value is not finite)", |v| v.words())
        )?;
        for l in &g.points {
            writeln!(
                f,
                "  {}: V^π = {:.6} ± {:.1e}, V* = {:.6}, gap {:.3e}",
                crate::exact::solve::fmt_vec(&l.init),
                l.value,
                l.std_error,
                l.reference,
                l.gap
            )?;
        }
        Ok(())
    }
}
