//! Evaluation of a control on the swarm oracle (paper §4, Example 2) against the ergodic solution
//! of [`crate::exact::ergodic`]: from two wrapped Gaussians, the flow under the learned feedback
//! (applied at every oracle step) for `eval_time` units of time; the long-run average reward over
//! the second half against J_h; the L¹ and sup distances of the final density to m_h; the L²
//! distance of the final control to 2π cos(2πx).

use serde::{Deserialize, Serialize};

use crate::bellman::rollout;
use crate::error::{Error, Result};
use crate::exact::ergodic::ErgodicReport;
use crate::metrics::sup_distance;
use crate::model::swarm::{ergodic_control, Swarm};
use crate::model::{Feedback, Policy};

/// The Gaussians (mean, standard deviation) the swarm evaluation starts from.
pub const SWARM_STARTS: [(f64, f64); 2] = [(0.2, 0.1), (0.7, 0.05)];

/// The evaluation of one control.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SwarmEvaluation {
    /// The starts, as `gaussian:MEAN,STD`.
    pub inits: Vec<String>,
    /// The density at the end, per start.
    #[serde(deserialize_with = "super::vecvec_f64_or_nan")]
    pub final_distributions: Vec<Vec<f64>>,
    /// The long-run average reward (per unit of time, over the second half), per start.
    #[serde(deserialize_with = "super::vec_f64_or_nan")]
    pub final_values: Vec<f64>,
    /// J_h of the ergodic solver, per start.
    #[serde(deserialize_with = "super::vec_f64_or_nan")]
    pub reference_values: Vec<f64>,
    /// (J_h − average)/|J_h|, per start.
    #[serde(deserialize_with = "super::vec_f64_or_nan")]
    pub value_gap: Vec<f64>,
    /// J_h − average, per start.
    #[serde(deserialize_with = "super::vec_f64_or_nan")]
    pub value_gap_abs: Vec<f64>,
    /// L¹ distance h·Σ|M − m_h| of the final density, per start.
    #[serde(deserialize_with = "super::vec_f64_or_nan")]
    pub l1_distance: Vec<f64>,
    /// Sup distance to m_h, per start.
    #[serde(deserialize_with = "super::vec_f64_or_nan")]
    pub sup_distance: Vec<f64>,
    /// L² distance of the final control to 2π cos(2πx), per start.
    #[serde(deserialize_with = "super::vec_f64_or_nan")]
    pub control_l2_distance: Vec<f64>,
    /// Snapshots (t, M_t) at 0, 1, 2, 5, 10, 20, 50 and 100% of the horizon, per start.
    #[serde(skip)]
    pub snapshots: Vec<Vec<(f64, Vec<f64>)>>,
    /// The final control, per start.
    #[serde(skip)]
    pub final_controls: Vec<Vec<f64>>,
}

fn velocity(fb: Feedback, n: usize) -> Result<Vec<f64>> {
    match fb {
        Feedback::Vector(a) if a.len() == n => Ok(a),
        Feedback::Vector(a) => Err(Error::range(
            "policy feedback length",
            a.len(),
            format!("{n} (one velocity per histogram point)"),
        )),
        Feedback::Index(_) => Err(Error::unknown(
            "policy feedback",
            "a feedback index",
            "a velocity field (vector feedback) for the swarm",
        )),
    }
}

/// Evaluates `policy` on `oracle` for `eval_time` units of time (see the module docs).
pub fn evaluate(
    oracle: &Swarm,
    erg: &ErgodicReport,
    policy: &dyn Policy,
    eval_time: f64,
) -> Result<SwarmEvaluation> {
    let n = oracle.n_p();
    let steps = (eval_time / oracle.dt()).round().max(2.0) as usize;
    let h = oracle.h();
    let x = oracle.points();
    let mut ev = SwarmEvaluation {
        inits: vec![],
        final_distributions: vec![],
        final_values: vec![],
        reference_values: vec![],
        value_gap: vec![],
        value_gap_abs: vec![],
        l1_distance: vec![],
        sup_distance: vec![],
        control_l2_distance: vec![],
        snapshots: vec![],
        final_controls: vec![],
    };
    let snap_at: Vec<usize> = [0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0]
        .iter()
        .map(|f| ((f * steps as f64).round() as usize).max(1))
        .collect();
    for (mean, std) in SWARM_STARTS {
        let m0 = oracle.gaussian(mean, std)?;
        let mut rewards = Vec::with_capacity(steps);
        let mut snaps = vec![(0.0, m0.clone())];
        let mut last = m0.clone();
        let mut err = None;
        rollout(
            &m0,
            steps,
            1.0,
            |_, m, out| match velocity(policy.feedback(m), n) {
                Ok(a) => {
                    let r = oracle.reward(m, &a);
                    oracle.step(m, &a, out);
                    rewards.push(r / oracle.dt());
                    r
                }
                Err(e) => {
                    err.get_or_insert(e);
                    out.copy_from_slice(m);
                    0.0
                }
            },
            |t, m| {
                if snap_at.contains(&t) {
                    snaps.push((t as f64 * oracle.dt(), m.to_vec()));
                }
                if t == steps {
                    last = m.to_vec();
                }
            },
        );
        if let Some(e) = err {
            return Err(e);
        }
        let a = velocity(policy.feedback(&last), n)?;
        let avg = rewards[steps / 2..].iter().sum::<f64>() / (steps - steps / 2) as f64;
        ev.inits.push(format!("gaussian:{mean},{std}"));
        ev.l1_distance.push(
            h * last
                .iter()
                .zip(&erg.m)
                .map(|(p, q)| (p - q).abs())
                .sum::<f64>(),
        );
        ev.sup_distance.push(sup_distance(&last, &erg.m));
        ev.control_l2_distance.push(
            (h * a
                .iter()
                .zip(&x)
                .map(|(v, &xi)| (v - ergodic_control(xi)).powi(2))
                .sum::<f64>())
            .sqrt(),
        );
        ev.final_values.push(avg);
        ev.reference_values.push(erg.value);
        ev.value_gap.push((erg.value - avg) / erg.value.abs());
        ev.value_gap_abs.push(erg.value - avg);
        ev.final_distributions.push(last);
        ev.snapshots.push(snaps);
        ev.final_controls.push(a);
    }
    Ok(ev)
}

/// The constant velocity field a (e.g. the ergodic solver's a_h) as a policy.
pub struct VelocityField(pub Vec<f64>);

impl Policy for VelocityField {
    fn feedback(&self, _m: &[f64]) -> Feedback {
        Feedback::Vector(self.0.clone())
    }
}
