//! The one registry of learners: every command that builds a learner (`mfrl check`,
//! `mfrl bench-learners`, `mfrl sweep`, the paper checks; `mfrl mfq` resolves MFQ's settings by
//! the same rule) builds it here, from a [`LearnerSpec`]
//! (its name and its settings, data that serde reads from TOML, JSON or the command line).
//!
//! A [`LearnerEntry`] says what a learner is: its name, what it applies to (a finite-feedback
//! simulator, a continuous-action one: the relaxed finite models and the swarm), whether it
//! returns a Q-table (what the theorem checks need), its settings with their defaults (the
//! schema, listed by `mfrl learners`) and how to build it. Each learner module registers its own
//! entries ([`crate::learn::mfq::entries`], …); no other module names a learner.
//!
//! A user's learner joins by [`Registry::add`], and a user's binary then gets every subcommand
//! for it through [`crate::cli::run`] (see `examples/new_learner.rs`).
//!
//! Settings are resolved by one rule, [`resolve_settings`]: the learner's defaults (which may
//! depend on the [`LearnerContext`], e.g. the suite's grid for a model) < the spec's settings;
//! an unknown setting is an error naming the learner and its settings.

use std::sync::Arc;

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use super::{EnvKind, Learner};
use crate::error::{Error, Result};
use crate::learn::ddpg::DdpgConfig;

/// What a caller knows when it builds a learner for a model: defaults that depend on the model or
/// the run, which the spec's own settings override.
#[derive(Debug, Clone)]
pub struct LearnerContext {
    /// The grid resolution n of tabular learners (the suite's per model; the sweep's point).
    pub grid: usize,
    /// The network and hyperparameters of DDPG on this model (the suite's per model).
    pub ddpg: DdpgConfig,
    /// The ambiguity set of a robust run (`--radius`, or the model file's `[robust]`): the
    /// defaults of robust learners' ball; `None`: the nominal problem.
    pub ambiguity: Option<crate::exact::robust::Ambiguity>,
}

impl Default for LearnerContext {
    fn default() -> Self {
        LearnerContext {
            grid: 4,
            ddpg: DdpgConfig::default(),
            ambiguity: None,
        }
    }
}

/// A learner as data: its registry name and its settings (any subset of the entry's schema).
///
/// In TOML: `learner = { name = "mfq", kappa = 0.6 }`; on the command line `--learner mfq` and
/// `--set kappa=0.6`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LearnerSpec {
    /// The registry name.
    pub name: String,
    /// Its settings, by name.
    #[serde(flatten)]
    pub settings: Map<String, Value>,
}

impl LearnerSpec {
    /// A learner with its defaults.
    pub fn named(name: &str) -> Self {
        LearnerSpec {
            name: name.into(),
            settings: Map::new(),
        }
    }

    /// With one more setting.
    pub fn with(mut self, key: &str, value: impl Into<Value>) -> Self {
        self.settings.insert(key.into(), value.into());
        self
    }
}

/// One setting of a learner's schema.
#[derive(Debug, Clone, Serialize)]
pub struct SettingDoc {
    /// Its name (the key in a spec).
    pub name: String,
    /// Its default in [`LearnerContext::default`] (grid 4; a run's context may change it).
    pub default: Value,
}

/// Builds a learner from its resolved settings and the context.
pub type BuildFn =
    dyn Fn(&Map<String, Value>, &LearnerContext) -> Result<Box<dyn Learner>> + Send + Sync;

/// The defaults of a learner's settings in a context (an object).
pub type DefaultsFn = dyn Fn(&LearnerContext) -> Value + Send + Sync;

/// One learner of the registry.
#[derive(Clone)]
pub struct LearnerEntry {
    /// The registry name (what `--learner` takes).
    pub name: String,
    /// One line on what it is.
    pub about: String,
    /// The simulator it needs.
    pub env: EnvKind,
    /// Whether it returns a Q-table on a grid (what `mfrl check` and the sweep need).
    pub tabular: bool,
    /// Whether `bench-learners` runs it by default on every model it applies to.
    pub in_suites: bool,
    defaults: Arc<DefaultsFn>,
    build: Arc<BuildFn>,
}

impl std::fmt::Debug for LearnerEntry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LearnerEntry")
            .field("name", &self.name)
            .field("env", &self.env)
            .field("tabular", &self.tabular)
            .finish()
    }
}

impl LearnerEntry {
    /// An entry whose settings are the serde struct `T`: `defaults` gives them in a context, and
    /// `build` makes the learner from the resolved `T`.
    pub fn new<T, D, B>(
        name: &str,
        about: &str,
        env: EnvKind,
        tabular: bool,
        defaults: D,
        build: B,
    ) -> Self
    where
        T: Serialize + DeserializeOwned + 'static,
        D: Fn(&LearnerContext) -> T + Send + Sync + 'static,
        B: Fn(T, &LearnerContext) -> Result<Box<dyn Learner>> + Send + Sync + 'static,
    {
        let name_owned = name.to_string();
        let defaults = Arc::new(move |ctx: &LearnerContext| {
            serde_json::to_value(defaults(ctx)).expect("settings serialise")
        });
        let d2 = defaults.clone();
        LearnerEntry {
            name: name.into(),
            about: about.into(),
            env,
            tabular,
            in_suites: true,
            defaults,
            build: Arc::new(move |settings, ctx| {
                let parse =
                    |m: &Map<String, Value>| serde_json::from_value::<T>(Value::Object(m.clone()));
                let t: T = parse(settings).map_err(|e| {
                    // name the setting: the first whose value alone, over the defaults, fails
                    let base = match d2(ctx) {
                        Value::Object(m) => m,
                        _ => Map::new(),
                    };
                    let bad = settings.iter().find(|(k, v)| {
                        let mut m = base.clone();
                        m.insert((*k).clone(), (*v).clone());
                        parse(&m).is_err()
                    });
                    match bad {
                        Some((k, v)) => Error::range(
                            &format!("{k} (a setting of learner {name_owned})"),
                            v,
                            format!(
                                "a value of the type of its default {} ({e})",
                                base.get(k).unwrap_or(&Value::Null)
                            ),
                        ),
                        None => Error::range(
                            &format!("settings of learner {name_owned}"),
                            Value::Object(settings.clone()),
                            format!("its settings' types ({e})"),
                        ),
                    }
                })?;
                build(t, ctx)
            }),
        }
    }

    /// Not run by default in `bench-learners` (it stays available by name).
    pub fn not_in_suites(mut self) -> Self {
        self.in_suites = false;
        self
    }

    /// Its settings' defaults in `ctx` (an object).
    pub fn defaults(&self, ctx: &LearnerContext) -> Map<String, Value> {
        match (self.defaults)(ctx) {
            Value::Object(m) => m,
            _ => Map::new(),
        }
    }

    /// Its schema: every setting with its default in the default context.
    pub fn schema(&self) -> Vec<SettingDoc> {
        self.defaults(&LearnerContext::default())
            .into_iter()
            .map(|(name, default)| SettingDoc { name, default })
            .collect()
    }

    /// Builds it with `settings` over its defaults in `ctx`.
    pub fn build(
        &self,
        settings: &Map<String, Value>,
        ctx: &LearnerContext,
    ) -> Result<Box<dyn Learner>> {
        let resolved = resolve_settings(&self.name, &self.defaults(ctx), settings)?;
        (self.build)(&resolved, ctx)
    }
}

/// The one rule: `defaults` < `given`; a key of `given` that `defaults` lacks is an error naming
/// the learner and its settings.
pub fn resolve_settings(
    learner: &str,
    defaults: &Map<String, Value>,
    given: &Map<String, Value>,
) -> Result<Map<String, Value>> {
    let mut out = defaults.clone();
    for (k, v) in given {
        if !defaults.contains_key(k) {
            let names: Vec<&str> = defaults.keys().map(String::as_str).collect();
            return Err(Error::unknown(
                &format!("setting of learner {learner}"),
                k,
                &if names.is_empty() {
                    "none (it has no settings)".to_string()
                } else {
                    names.join(", ")
                },
            ));
        }
        out.insert(k.clone(), v.clone());
    }
    Ok(out)
}

/// The learners a run can name.
#[derive(Clone, Debug, Default)]
pub struct Registry {
    entries: Vec<LearnerEntry>,
}

/// A registry entry's description (`mfrl learners --json`).
#[derive(Debug, Clone, Serialize)]
pub struct EntryInfo {
    /// The name.
    pub name: String,
    /// What it is.
    pub about: String,
    /// What it applies to.
    pub applies_to: String,
    /// The simulator it needs.
    pub env: EnvKind,
    /// Whether it returns a Q-table.
    pub tabular: bool,
    /// Whether bench-learners runs it by default.
    pub in_suites: bool,
    /// Its settings with their defaults.
    pub settings: Vec<SettingDoc>,
}

impl Registry {
    /// An empty registry.
    pub fn empty() -> Self {
        Registry::default()
    }

    /// Every learner of the crate, each registered by its own module.
    pub fn builtin() -> Self {
        let mut r = Registry::empty();
        for e in crate::learn::mfq::entries()
            .into_iter()
            .chain(crate::learn::baselines::entries())
            .chain(crate::learn::ddpg::entries())
            .chain(crate::learn::lq::entries())
            .chain(crate::learn::robust_mfq::entries())
        {
            r.add(e).expect("built-in names are distinct");
        }
        r
    }

    /// Adds a learner; a name already taken is an error.
    pub fn add(&mut self, e: LearnerEntry) -> Result<()> {
        if self.entries.iter().any(|x| x.name == e.name) {
            return Err(Error::unknown(
                "new learner name",
                &e.name,
                &format!("a name not already registered ({})", self.names()),
            ));
        }
        self.entries.push(e);
        Ok(())
    }

    /// With one more learner (panics on a duplicate name: for a binary's own registry).
    pub fn with(mut self, e: LearnerEntry) -> Self {
        let name = e.name.clone();
        if let Err(err) = self.add(e) {
            panic!("registering {name}: {err}");
        }
        self
    }

    /// Every entry, in registration order.
    pub fn entries(&self) -> &[LearnerEntry] {
        &self.entries
    }

    /// The names, comma separated (for error messages).
    pub fn names(&self) -> String {
        self.entries
            .iter()
            .map(|e| e.name.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// The entry of a name.
    pub fn get(&self, name: &str) -> Result<&LearnerEntry> {
        self.entries
            .iter()
            .find(|e| e.name == name)
            .ok_or_else(|| Error::unknown("learner", name, &self.names()))
    }

    /// Builds the learner of a spec in a context.
    pub fn build(&self, spec: &LearnerSpec, ctx: &LearnerContext) -> Result<Box<dyn Learner>> {
        self.get(&spec.name)?.build(&spec.settings, ctx)
    }

    /// Builds a tabular learner (one that returns a Q-table), or says why not.
    pub fn build_tabular(
        &self,
        spec: &LearnerSpec,
        ctx: &LearnerContext,
    ) -> Result<Box<dyn Learner>> {
        let e = self.get(&spec.name)?;
        if !e.tabular {
            let tab: Vec<&str> = self
                .entries
                .iter()
                .filter(|e| e.tabular)
                .map(|e| e.name.as_str())
                .collect();
            return Err(Error::unknown(
                "tabular learner (one with a Q-table to check)",
                &spec.name,
                &tab.join(", "),
            ));
        }
        e.build(&spec.settings, ctx)
    }

    /// The description of every entry.
    pub fn info(&self) -> RegistryInfo {
        RegistryInfo {
            learners: self
                .entries
                .iter()
                .map(|e| EntryInfo {
                    name: e.name.clone(),
                    about: e.about.clone(),
                    applies_to: e.env.describe().into(),
                    env: e.env,
                    tabular: e.tabular,
                    in_suites: e.in_suites,
                    settings: e.schema(),
                })
                .collect(),
        }
    }
}

/// What `mfrl learners` prints.
#[derive(Debug, Clone, Serialize)]
pub struct RegistryInfo {
    /// Every learner.
    pub learners: Vec<EntryInfo>,
}

impl std::fmt::Display for RegistryInfo {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for e in &self.learners {
            writeln!(
                f,
                "{}: {}\n  applies to {}{}{}",
                e.name,
                e.about,
                e.applies_to,
                if e.tabular {
                    "; returns a Q-table (mfrl check, mfrl sweep)"
                } else {
                    ""
                },
                if e.in_suites {
                    ""
                } else {
                    "; not run by default in bench-learners"
                }
            )?;
            let s: Vec<String> = e
                .settings
                .iter()
                .map(|s| format!("{} = {}", s.name, s.default))
                .collect();
            writeln!(
                f,
                "  settings: {}",
                if s.is_empty() {
                    "none".to_string()
                } else {
                    s.join(", ")
                }
            )?;
        }
        Ok(())
    }
}

/// Parses `KEY=VALUE` (a `--set` flag): the value as TOML (a number, a string with or without
/// quotes, a boolean, a list).
pub fn parse_setting(s: &str) -> Result<(String, Value)> {
    let (k, v) = s
        .split_once('=')
        .ok_or_else(|| Error::range("set", s, "KEY=VALUE, e.g. kappa=0.6 or visit=trajectory"))?;
    let k = k.trim();
    if k.is_empty() {
        return Err(Error::range("set", s, "KEY=VALUE with a non-empty KEY"));
    }
    let v = v.trim();
    let value = match toml::from_str::<toml::Table>(&format!("x = {v}")) {
        Ok(t) => {
            serde_json::to_value(&t["x"]).map_err(|e| Error::range("set", s, e.to_string()))?
        }
        // a bare word is a string
        Err(_) => Value::String(v.to_string()),
    };
    // JSON has no NaN or ∞ (they would read as null): refuse them here, named
    if value.is_null() {
        return Err(Error::range(
            &format!("set {k}"),
            v,
            "a finite number, a string, a boolean or a list",
        ));
    }
    Ok((k.to_string(), value))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_unknown_setting_names_the_learner_and_its_settings() {
        let r = Registry::builtin();
        let spec = LearnerSpec::named("mfq").with("kapa", 0.6);
        let e = r
            .build(&spec, &LearnerContext::default())
            .err()
            .unwrap()
            .to_string();
        assert!(
            e.contains("learner mfq") && e.contains("kapa") && e.contains("kappa"),
            "{e}"
        );
    }

    #[test]
    fn a_bad_value_is_refused_with_its_range() {
        let r = Registry::builtin();
        let spec = LearnerSpec::named("mfq").with("kappa", 1.5);
        let e = r
            .build(&spec, &LearnerContext::default())
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("kappa") && e.contains("1.5"), "{e}");
        // a value of the wrong type names its setting and the type of its default
        let spec = LearnerSpec::named("mfq")
            .with("episodes", 10)
            .with("kappa", "high");
        let e = r
            .build(&spec, &LearnerContext::default())
            .err()
            .unwrap()
            .to_string();
        assert!(
            e.contains("kappa (a setting of learner mfq)") && e.contains("0.75"),
            "{e}"
        );
    }

    #[test]
    fn names_are_unique_and_an_unknown_name_lists_them() {
        let mut r = Registry::builtin();
        let dup = r.get("random").unwrap().clone();
        assert!(r.add(dup).is_err());
        let e = r
            .build(&LearnerSpec::named("sarsa"), &LearnerContext::default())
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("mfq-projected") && e.contains("ddpg"), "{e}");
    }

    #[test]
    fn settings_parse_as_toml_values() {
        assert_eq!(
            parse_setting("kappa=0.6").unwrap().1,
            serde_json::json!(0.6)
        );
        assert_eq!(
            parse_setting("visit=trajectory").unwrap().1,
            serde_json::json!("trajectory")
        );
        assert_eq!(
            parse_setting("hidden=[8, 8]").unwrap().1,
            serde_json::json!([8, 8])
        );
        assert!(parse_setting("kappa").is_err());
        assert!(parse_setting("=3").is_err());
        for bad in ["kappa=nan", "kappa=inf", "kappa=-inf"] {
            let e = parse_setting(bad).unwrap_err().to_string();
            assert!(e.contains("set kappa") && e.contains("finite"), "{e}");
        }
    }

    #[test]
    fn the_context_sets_defaults_and_the_spec_overrides_them() {
        let r = Registry::builtin();
        let ctx = LearnerContext {
            grid: 7,
            ..LearnerContext::default()
        };
        let e = r.get("mfq").unwrap();
        assert_eq!(e.defaults(&ctx)["grid"], serde_json::json!(7));
        let resolved = resolve_settings(
            "mfq",
            &e.defaults(&ctx),
            &LearnerSpec::named("mfq").with("grid", 3).settings,
        )
        .unwrap();
        assert_eq!(resolved["grid"], serde_json::json!(3));
    }
}
