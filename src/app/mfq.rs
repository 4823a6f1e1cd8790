//! `mfrl mfq`: MFQ (Algorithm 1) through the simulator on Š_n, measured by the harness
//! ([`crate::eval::Harness`]): ε = ‖Q̌_N − Q̌‖∞ and the policy gap, with MFQ's own figures
//! (episodes, updates per second, the covering time of (A4)).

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
}

/// Runs MFQ with `settings` on Š_n through the simulator of `model` and measures it.
pub fn mfq_report(
    model: &dyn MeanFieldModel,
    n: usize,
    settings: &crate::learn::mfq::MfqSettings,
    eval: &EvalSettings,
) -> Result<MfqReport> {
    mfq_report_and_table(model, n, settings, eval).map(|(r, _)| r)
}

/// [`mfq_report`] with the learned table Q̌_N itself (the Python bindings' `mfrl.mfq`).
pub fn mfq_report_and_table(
    model: &dyn MeanFieldModel,
    n: usize,
    settings: &crate::learn::mfq::MfqSettings,
    eval: &EvalSettings,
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
        covering_time: m.covering_time,
        policy_gap: r.policy_gap.expect("finite problem"),
        points,
        variant: settings.variant,
        grid: crate::exact::solve::GridInfo::of(&grid),
        kappa: settings.kappa,
        seed: settings.seed,
    };
    Ok((report, table))
}

impl std::fmt::Display for MfqReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "MFQ ({:?}) on Š_{}: {} episodes, {} updates, {:.3e} updates/s",
            self.variant, self.grid.n, self.episodes, self.updates, self.updates_per_second
        )?;
        writeln!(f, "  ε = ‖Q̌_N − Q̌‖∞ = {:.4e}", self.eps)?;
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
