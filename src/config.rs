//! Configs in TOML. Every section and field is optional and has a documented default; unknown
//! fields are rejected, so a typo is an error rather than a silent default.
//!
//! ```toml
//! model = "cyber"
//! [cyber]            # see model::cyber::CyberParams for every field and its default
//! dt = 0.2
//! discount = 0.5     # per unit of time; gamma = discount^dt per step
//! scheme = "euler"   # or "expm"
//! [cyber.common_noise]
//! v_h = [0.3, 0.9]
//! prob = [0.5, 0.5]
//! [reference]        # see exact::reference::ReferenceSettings
//! fine_grid = 40
//! ```

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::exact::reference::ReferenceSettings;
use crate::model::cyber::CyberParams;
use crate::model::swarm::SwarmParams;

/// A whole config file.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// The model's name ("cyber" or "swarm"); the CLI's `--model` overrides it.
    pub model: Option<String>,
    /// The cyber model's parameters.
    pub cyber: CyberParams,
    /// The swarm oracle's parameters.
    pub swarm: SwarmParams,
    /// The reference solver's settings.
    pub reference: ReferenceSettings,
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
}
