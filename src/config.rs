//! Configs in TOML, and the one rule that resolves the effective config of every command:
//! **defaults < config file < command-line flags**.
//!
//! Every section and field is optional and has a documented default; unknown fields are rejected,
//! so a typo is an error rather than a silent default.
//!
//! ```toml
//! model = "cyber"    # or: model_file = "../models/sis.toml" (relative to this file)
//! [cyber]            # see model::cyber::CyberParams for every field and its default
//! dt = 0.2
//! discount = 0.5     # per unit of time; gamma = discount^dt per step
//! scheme = "euler"   # or "expm"
//! [cyber.common_noise]
//! v_h = [0.3, 0.9]
//! prob = [0.5, 0.5]
//! [reference]        # see exact::reference::ReferenceSettings
//! fine_grid = 40
//! [ddpg]             # see learn::ddpg::DdpgConfig (mfrl ddpg)
//! episodes = 300
//! ```

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::exact::reference::ReferenceSettings;
use crate::learn::ddpg::DdpgConfig;
use crate::model::any::FiniteModel;
use crate::model::cyber::{CyberParams, Scheme};
use crate::model::declared::{Declared, DeclaredOverrides};
use crate::model::swarm::{FpScheme, SwarmParams};

/// The built-in models.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum ModelName {
    /// The cyber-security model (paper §4, Example 1).
    #[default]
    Cyber,
    /// The swarm-motion oracle (paper §4, Example 2).
    Swarm,
}

impl ModelName {
    /// Parses "cyber" or "swarm".
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "cyber" => Ok(ModelName::Cyber),
            "swarm" => Ok(ModelName::Swarm),
            _ => Err(Error::unknown("model", s, "cyber, swarm")),
        }
    }

    /// Its name.
    pub fn as_str(self) -> &'static str {
        match self {
            ModelName::Cyber => "cyber",
            ModelName::Swarm => "swarm",
        }
    }
}

/// A whole config file.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// The model (default cyber); the CLI's `--model` overrides it.
    pub model: Option<ModelName>,
    /// A declared model file (models/*.toml) instead of `model`; a relative path is taken from
    /// the config file's folder. The CLI's `--model-file` overrides it, `--model` clears it.
    pub model_file: Option<PathBuf>,
    /// `--dt`, `--gamma`, `--scheme` for a declared model (not part of a config file).
    #[serde(skip)]
    pub declared: DeclaredOverrides,
    /// `--model random:SEED[:D]`: a seeded random model ([`crate::model::random`]) with γ =
    /// `--gamma` (default 0.8) and no common noise (not part of a config file).
    #[serde(skip_deserializing, skip_serializing_if = "Option::is_none")]
    pub random: Option<RandomSource>,
    /// The cyber model's parameters.
    pub cyber: CyberParams,
    /// The swarm oracle's parameters.
    pub swarm: SwarmParams,
    /// The reference solver's settings.
    pub reference: ReferenceSettings,
    /// DDPG's hyperparameters (`mfrl ddpg`; default: the paper's for the model).
    pub ddpg: Option<DdpgConfig>,
    /// The swarm DDPG evaluation horizon, in units of time (default 5).
    pub eval_time: Option<f64>,
    /// `[robust]`: the ball around the common noise's law of a built-in model (cyber with
    /// `[cyber.common_noise]`), as a model file's `[robust]` declares it (proofs/robust.md R8);
    /// `--radius`, `--order`, `--ground`, `--lambda-grid` override it.
    pub robust: Option<ConfigRobust>,
}

/// A config's `[robust]` (see [`Config::robust`]): `radius` m ≥ 0 (default 0), `order` q ≥ 1
/// (default 1), `ground` (a noise parameter: cyber's `v_h`) or an explicit `metric` (K rows of K),
/// and `lambda_grid` ("exact", "peer" or a comma-separated list of λ ≥ 0).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConfigRobust {
    /// The radius m ≥ 0.
    #[serde(default)]
    pub radius: f64,
    /// The order q ≥ 1.
    #[serde(default = "one")]
    pub order: f64,
    /// The noise parameter of the ground metric.
    pub ground: Option<String>,
    /// An explicit ground metric, K rows of K.
    pub metric: Option<Vec<Vec<f64>>>,
    /// The dual's λ rule.
    pub lambda_grid: Option<String>,
}

fn one() -> f64 {
    1.0
}

impl ConfigRobust {
    /// The declaration the models' ball reads, checked: m ≥ 0, q ≥ 1, a square metric, a λ rule
    /// that parses (the rest, a metric's axioms and the ground's name, when the ball is formed).
    pub fn decl(&self) -> Result<crate::model::declared::RobustDecl> {
        if !(self.radius.is_finite() && self.radius >= 0.0) {
            return Err(Error::range(
                "robust.radius",
                self.radius,
                "a finite radius m ≥ 0",
            ));
        }
        if !(self.order.is_finite() && self.order >= 1.0) {
            return Err(Error::range(
                "robust.order",
                self.order,
                "a finite order q ≥ 1",
            ));
        }
        if self.ground.is_some() && self.metric.is_some() {
            return Err(Error::range(
                "robust.metric",
                "given with robust.ground",
                "one of ground and metric",
            ));
        }
        let metric = match &self.metric {
            Some(rows) => {
                let k = rows.len();
                if rows.iter().any(|r| r.len() != k) {
                    return Err(Error::range(
                        "robust.metric",
                        format!(
                            "{k} rows of lengths {:?}",
                            rows.iter().map(|r| r.len()).collect::<Vec<_>>()
                        ),
                        "K rows of K numbers",
                    ));
                }
                Some(rows.concat())
            }
            None => None,
        };
        if let Some(l) = &self.lambda_grid {
            crate::exact::robust::LambdaRule::parse(l)?;
        }
        Ok(crate::model::declared::RobustDecl {
            radius: self.radius,
            order: self.order,
            ground: self.ground.clone(),
            metric,
            lambda_grid: self.lambda_grid.clone(),
        })
    }
}

/// A random model named on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RandomSource {
    /// Its seed.
    pub seed: u64,
    /// Its number of states.
    pub d: usize,
    /// γ per step.
    pub gamma: f64,
}

/// The command-line flags that override a config.
#[derive(Debug, Clone, Default)]
pub struct Overrides {
    /// `--model`.
    pub model: Option<String>,
    /// `--model-file`.
    pub model_file: Option<PathBuf>,
    /// `--dt` (of the effective model).
    pub dt: Option<f64>,
    /// `--gamma` (of the effective model).
    pub gamma: Option<f64>,
    /// `--scheme` (cyber: euler | expm; swarm: implicit | explicit).
    pub scheme: Option<String>,
}

impl Config {
    /// Parses TOML text; `origin` names the source in errors.
    pub fn from_toml(text: &str, origin: &str) -> Result<Config> {
        toml::from_str(text).map_err(|e| Error::Config {
            path: origin.to_string(),
            message: e.to_string(),
        })
    }

    /// Reads and parses a TOML file.
    pub fn load(path: &Path) -> Result<Config> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io("read", path, e))?;
        Config::from_toml(&text, &path.display().to_string())
    }

    /// The effective config: defaults, then the file (if any), then the flags.
    pub fn resolve(file: Option<&Path>, flags: &Overrides) -> Result<Config> {
        let mut cfg = match file {
            Some(p) => {
                let mut c = Config::load(p)?;
                if let Some(f) = &c.model_file {
                    if f.is_relative() {
                        c.model_file = Some(p.parent().unwrap_or(Path::new(".")).join(f));
                    }
                }
                c
            }
            None => Config::default(),
        };
        if let (Some(_), Some(f)) = (&flags.model, &flags.model_file) {
            return Err(Error::range(
                "model-file",
                f.display(),
                "not with --model: give a built-in model or a model file",
            ));
        }
        if let Some(m) = &flags.model {
            use crate::model::source::ModelSource;
            match ModelSource::parse(m, "model")? {
                ModelSource::Cyber => cfg.model = Some(ModelName::Cyber),
                ModelSource::Swarm => cfg.model = Some(ModelName::Swarm),
                ModelSource::Random { seed, d } => {
                    for (flag, given) in [
                        ("dt", flags.dt.is_some()),
                        ("scheme", flags.scheme.is_some()),
                    ] {
                        if given {
                            return Err(Error::range(
                                flag,
                                "given",
                                "nothing for a random model (it has no time step); only --gamma",
                            ));
                        }
                    }
                    let gamma = flags.gamma.unwrap_or(0.8);
                    crate::error::check_open("gamma", gamma, 0.0, 1.0)?;
                    cfg.model = None;
                    cfg.random = Some(RandomSource { seed, d, gamma });
                    cfg.model_file = None;
                    return Ok(cfg);
                }
                ModelSource::File(f) => {
                    return Err(Error::unknown(
                        "model",
                        &f.display().to_string(),
                        "cyber, swarm or random:SEED[:D]; a model file goes to --model-file",
                    ))
                }
            }
            cfg.model_file = None;
        }
        if let Some(f) = &flags.model_file {
            cfg.model_file = Some(f.clone());
            cfg.model = None;
        }
        if cfg.model_file.is_some() {
            if cfg.model.is_some() {
                return Err(Error::Config {
                    path: file.map_or("(flags)".into(), |p| p.display().to_string()),
                    message: "`model` and `model_file` both given: choose one".into(),
                });
            }
            cfg.declared = DeclaredOverrides {
                dt: flags.dt,
                gamma: flags.gamma,
                scheme: match flags.scheme.as_deref() {
                    None => None,
                    Some("euler") => Some(Scheme::Euler),
                    Some("expm") => Some(Scheme::Expm),
                    Some(s) => return Err(Error::unknown("scheme", s, "euler, expm")),
                },
                noise_probs: None,
            };
            return Ok(cfg);
        }
        match cfg.model_name() {
            ModelName::Cyber => {
                if let Some(dt) = flags.dt {
                    cfg.cyber.dt = dt;
                }
                if let Some(g) = flags.gamma {
                    cfg.cyber.gamma = Some(g);
                }
                if let Some(s) = &flags.scheme {
                    cfg.cyber.scheme = match s.as_str() {
                        "euler" => Scheme::Euler,
                        "expm" => Scheme::Expm,
                        _ => return Err(Error::unknown("scheme", s, "euler, expm")),
                    };
                }
            }
            ModelName::Swarm => {
                if let Some(dt) = flags.dt {
                    cfg.swarm.dt = dt;
                }
                if let Some(g) = flags.gamma {
                    cfg.swarm.gamma = Some(g);
                }
                if let Some(s) = &flags.scheme {
                    cfg.swarm.scheme = match s.as_str() {
                        "implicit" => FpScheme::Implicit,
                        "explicit" => FpScheme::Explicit,
                        _ => return Err(Error::unknown("scheme", s, "implicit, explicit")),
                    };
                }
            }
        }
        Ok(cfg)
    }

    /// The effective model (cyber when none is named).
    pub fn model_name(&self) -> ModelName {
        self.model.unwrap_or_default()
    }

    /// The ball of `model` under the flags `o`: the model file's `[robust]`, or this config's for
    /// a built-in model ([`FiniteModel::ball_with`]).
    pub fn ball(
        &self,
        model: &FiniteModel,
        o: &crate::exact::robust::BallOverrides,
    ) -> Result<Option<crate::exact::robust::Ball>> {
        let decl = self.robust.as_ref().map(|r| r.decl()).transpose()?;
        model.ball_with(o, decl.as_ref())
    }

    /// The finite model of the config: the declared model file if one is named, else the cyber
    /// model; an error naming the model for the swarm oracle.
    pub fn finite_model(&self) -> Result<FiniteModel> {
        if let Some(r) = self.random {
            return Ok(FiniteModel::Random(crate::model::random::RandomModel::new(
                r.seed, r.d, r.gamma, false,
            )?));
        }
        match &self.model_file {
            Some(f) => Ok(FiniteModel::Declared(Declared::load_with(
                f,
                &self.declared,
            )?)),
            None => Ok(FiniteModel::Cyber(self.cyber_model()?)),
        }
    }

    /// The cyber model, checked; an error naming the model if the config is for another one.
    pub fn cyber_model(&self) -> Result<crate::model::cyber::Cyber> {
        if let Some(r) = self.random {
            return Err(Error::unknown(
                "model",
                &format!("random:{}:{}", r.seed, r.d),
                "cyber or swarm (this command does not take a random model)",
            ));
        }
        if let Some(f) = &self.model_file {
            return Err(Error::unknown(
                "model",
                &f.display().to_string(),
                "cyber or swarm (this command does not take a model file)",
            ));
        }
        match self.model_name() {
            ModelName::Cyber => self.cyber.build(),
            other => Err(Error::unknown(
                "model",
                other.as_str(),
                "cyber (this command needs a finite model)",
            )),
        }
    }
}
