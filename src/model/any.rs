//! [`FiniteModel`]: the finite models a command can be given — the built-in cyber model
//! (`--model cyber`) or a declared model (`--model-file FILE.toml`, [`super::declared`]) — behind
//! one type, so that every solver, learner and check takes either without dynamic dispatch in the
//! inner loops.

use super::cyber::{CommonNoise, Cyber};
use super::declared::Declared;
use super::random::RandomModel;
use super::{LipschitzBounds, MeanFieldModel, RelaxedModel};
use crate::error::{Error, Result};

/// A finite model: built-in or declared.
// The declared variant is larger than the others (its compiled formulas), but a command builds one
// model and passes it by reference, so the size never multiplies; boxing it would change the
// public variant's type for every caller that matches on it.
#[allow(clippy::large_enum_variant)]
#[derive(Debug)]
pub enum FiniteModel {
    /// The cyber-security model (paper §4, Example 1).
    Cyber(Cyber),
    /// A model read from a TOML file.
    Declared(Declared),
    /// A seeded random model (property tests, sweeps).
    Random(RandomModel),
}

impl FiniteModel {
    /// The values of the common-noise outcomes that give a robust ball its ground metric
    /// (|x_e − x_e'|): cyber's v_H, or a declared model's noise parameter `name` (the only one if
    /// `name` is None), with the name used. An error names `ground` when the model has no such
    /// values.
    pub fn noise_values(&self, name: Option<&str>) -> Result<(String, Vec<f64>)> {
        match self {
            FiniteModel::Cyber(c) => match (&c.params().common_noise, name) {
                (None, _) => Err(Error::range(
                    "radius",
                    "> 0",
                    "0: this cyber model has no common noise (set [cyber.common_noise])",
                )),
                (Some(n), None | Some("v_h")) => Ok(("v_h".into(), n.v_h.clone())),
                (Some(_), Some(other)) => Err(Error::unknown("ground", other, "v_h")),
            },
            FiniteModel::Declared(m) => {
                let ps = m.noise_params();
                let names: Vec<&str> = ps.iter().map(|(k, _)| k.as_str()).collect();
                let pick = match name {
                    Some(n) => ps.iter().find(|(k, _)| k == n),
                    None if ps.len() == 1 => ps.first(),
                    None => None,
                };
                match pick {
                    Some((k, v)) => Ok((k.clone(), v.clone())),
                    None if ps.is_empty() => Err(Error::range(
                        "radius",
                        "> 0",
                        "0: this model has no common noise ([noise] in the model file)",
                    )),
                    None => Err(Error::unknown(
                        "ground",
                        name.unwrap_or("(none given)"),
                        &format!(
                            "the noise parameter whose values give the ground metric: {}",
                            names.join(", ")
                        ),
                    )),
                }
            }
            FiniteModel::Random(_) => Err(Error::range(
                "radius",
                "> 0",
                "0: a random model's noise outcomes have no values for a ground metric",
            )),
        }
    }

    /// The model's robust ball (proofs/robust.md R8): the model file's `[robust]` with each flag of
    /// `o` overriding it; None when neither declares a radius (the nominal problem, and then no
    /// other flag may be given). The ground metric is, in this order: `--ground`'s noise values,
    /// the file's `metric`, the file's `ground`, the model's only noise list (cyber: v_H). A model
    /// without common noise takes radius 0 only (a trivial 1 × 1 metric) and no `--ground`.
    pub fn ball(
        &self,
        o: &crate::exact::robust::BallOverrides,
    ) -> Result<Option<crate::exact::robust::Ball>> {
        self.ball_with(o, None)
    }

    /// [`FiniteModel::ball`] with `builtin` as the declaration of a built-in model (a config's
    /// `[robust]`, [`crate::config::Config::robust`]); a model file's own `[robust]` is its
    /// declaration, and a `builtin` beside a model file is refused by name.
    pub fn ball_with(
        &self,
        o: &crate::exact::robust::BallOverrides,
        builtin: Option<&crate::model::declared::RobustDecl>,
    ) -> Result<Option<crate::exact::robust::Ball>> {
        use crate::exact::robust::{Ambiguity, Ball, LambdaRule};
        let decl = match (self, builtin) {
            (FiniteModel::Declared(_), Some(_)) => {
                return Err(Error::range(
                    "robust",
                    "a config's [robust]",
                    "nothing beside a model file: its own [robust] declares the ball",
                ))
            }
            (FiniteModel::Declared(m), None) => m.robust().cloned(),
            (_, b) => b.cloned(),
        };
        if o.radius.is_none() && decl.is_none() {
            let needs =
                "nothing without a radius (--radius m, or [robust] radius in the model file)";
            if let Some(q) = o.order {
                return Err(Error::range("order", q, needs));
            }
            if let Some(g) = &o.ground {
                return Err(Error::range("ground", g, needs));
            }
            if let Some(l) = &o.lambda_grid {
                return Err(Error::range("lambda-grid", l, needs));
            }
            return Ok(None);
        }
        let radius = o.radius.or(decl.as_ref().map(|d| d.radius)).unwrap_or(0.0);
        if !(radius.is_finite() && radius >= 0.0) {
            return Err(Error::range("radius", radius, "a finite radius m ≥ 0"));
        }
        let order = o.order.or(decl.as_ref().map(|d| d.order)).unwrap_or(1.0);
        if !(order.is_finite() && order >= 1.0) {
            return Err(Error::range("order", order, "a finite order q ≥ 1"));
        }
        let lambda = LambdaRule::parse(
            o.lambda_grid
                .as_deref()
                .or(decl.as_ref().and_then(|d| d.lambda_grid.as_deref()))
                .unwrap_or("exact"),
        )?;
        let k = self.noise_probs().len();
        let (mut ambiguity, ground) = if k < 2 {
            if radius > 0.0 {
                return Err(Error::range(
                    "radius",
                    radius,
                    "0 for a model without common noise (one outcome: no other law to fear)",
                ));
            }
            if let Some(g) = &o.ground {
                return Err(Error::range(
                    "ground",
                    g,
                    "nothing: this model has no common noise, so no ground metric",
                ));
            }
            (Ambiguity::from_metric(vec![0.0], 1, 0.0, order)?, None)
        } else if let Some(g) = &o.ground {
            let (name, xs) = self.noise_values(Some(g))?;
            (Ambiguity::from_values(&xs, radius, order)?, Some(name))
        } else if let Some(m) = decl.as_ref().and_then(|d| d.metric.clone()) {
            (Ambiguity::from_metric(m, k, radius, order)?, None)
        } else {
            match self.noise_values(decl.as_ref().and_then(|d| d.ground.as_deref())) {
                Ok((name, xs)) => (Ambiguity::from_values(&xs, radius, order)?, Some(name)),
                // radius 0 needs no metric: the discrete one stands in where the outcomes have
                // no values (a random model)
                Err(_) if radius == 0.0 && matches!(self, FiniteModel::Random(_)) => {
                    let m = (0..k * k)
                        .map(|r| if r / k == r % k { 0.0 } else { 1.0 })
                        .collect();
                    (Ambiguity::from_metric(m, k, 0.0, order)?, None)
                }
                Err(e) => return Err(e),
            }
        };
        ambiguity.lambda = lambda;
        Ok(Some(Ball {
            ambiguity,
            ground,
            radius_from_flag: o.radius.is_some(),
        }))
    }

    /// The model's name (cyber, or the file's `name`).
    pub fn name(&self) -> &str {
        match self {
            FiniteModel::Cyber(_) => "cyber",
            FiniteModel::Declared(m) => m.name(),
            FiniteModel::Random(_) => "random",
        }
    }

    /// The same model under other probabilities `probs` of the same common-noise outcomes
    /// (`--eval-noise`): an error when the model has no common noise or the length differs.
    pub fn with_noise_probs(&self, probs: &[f64]) -> Result<FiniteModel> {
        match self {
            FiniteModel::Cyber(c) => {
                let p = c.params();
                let Some(n) = &p.common_noise else {
                    return Err(Error::range(
                        "eval-noise",
                        format!("{probs:?}"),
                        "nothing: this cyber model has no common noise (set [cyber.common_noise])",
                    ));
                };
                if probs.len() != n.v_h.len() {
                    return Err(Error::range(
                        "eval-noise",
                        probs.len(),
                        format!("{} probabilities, one per value of v_H", n.v_h.len()),
                    ));
                }
                let mut q = p.clone();
                q.common_noise = Some(CommonNoise {
                    v_h: n.v_h.clone(),
                    prob: probs.to_vec(),
                });
                Ok(FiniteModel::Cyber(q.build().map_err(|e| {
                    Error::range("eval-noise", format!("{probs:?}"), e.to_string())
                })?))
            }
            FiniteModel::Declared(m) => {
                if m.noise_probs().len() == 1 {
                    return Err(Error::range(
                        "eval-noise",
                        format!("{probs:?}"),
                        format!("nothing: {} declares no [noise]", m.origin()),
                    ));
                }
                Ok(FiniteModel::Declared(m.with_noise_probs(probs)?))
            }
            FiniteModel::Random(_) => Err(Error::range(
                "eval-noise",
                format!("{probs:?}"),
                "nothing: a random model's noise law is fixed",
            )),
        }
    }
}

macro_rules! each {
    ($self:ident, $m:ident => $e:expr) => {
        match $self {
            FiniteModel::Cyber($m) => $e,
            FiniteModel::Declared($m) => $e,
            FiniteModel::Random($m) => $e,
        }
    };
}

impl MeanFieldModel for FiniteModel {
    fn n_states(&self) -> usize {
        each!(self, m => m.n_states())
    }
    fn n_actions(&self) -> usize {
        each!(self, m => m.n_actions())
    }
    fn n_feedbacks(&self) -> usize {
        each!(self, m => m.n_feedbacks())
    }
    fn noise_probs(&self) -> &[f64] {
        each!(self, m => m.noise_probs())
    }
    fn gamma(&self) -> f64 {
        each!(self, m => m.gamma())
    }
    #[inline]
    fn step(&self, mu: &[f64], feedback: usize, e: usize, out: &mut [f64]) {
        each!(self, m => m.step(mu, feedback, e, out))
    }
    #[inline]
    fn reward(&self, mu: &[f64], feedback: usize) -> f64 {
        each!(self, m => m.reward(mu, feedback))
    }
    fn reward_bound(&self) -> f64 {
        each!(self, m => m.reward_bound())
    }
    fn is_quadratic(&self) -> bool {
        each!(self, m => m.is_quadratic())
    }
    fn dt(&self) -> f64 {
        each!(self, m => MeanFieldModel::dt(m))
    }
    fn state_names(&self) -> Vec<String> {
        each!(self, m => m.state_names())
    }
    fn reward_range(&self) -> (f64, f64) {
        each!(self, m => m.reward_range())
    }
    fn standard_starts(&self) -> Vec<Vec<f64>> {
        each!(self, m => m.standard_starts())
    }
    fn relaxed(&self) -> Option<&dyn RelaxedModel> {
        each!(self, m => m.relaxed())
    }
    fn actions_of(&self, feedback: usize, out: &mut [usize]) {
        each!(self, m => m.actions_of(feedback, out))
    }
    fn feedback_params(&self, feedback: usize) -> Vec<(String, f64)> {
        each!(self, m => m.feedback_params(feedback))
    }
    fn lipschitz_bounds(&self) -> Option<LipschitzBounds> {
        each!(self, m => m.lipschitz_bounds())
    }
    fn agent_kernel(&self, mu: &[f64], feedback: usize, e: usize, out: &mut [f64]) -> bool {
        each!(self, m => m.agent_kernel(mu, feedback, e, out))
    }
}
