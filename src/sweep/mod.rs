//! Parameter sweeps of the Theorem 2 and Corollary 3 checks: configs, a parallel, resumable,
//! shardable runner, and CSV / JSON / Markdown / SVG output.
//!
//! A sweep is the Cartesian product of the lists in `[sweep]`. Each point's result is appended to
//! `DIR/results.jsonl` (one JSON object a line, flushed) as soon as it is done; a rerun on the same
//! DIR skips the points already there, so a killed sweep loses at most the points in flight.
//! `--shard K/M` runs the points whose index is ≡ K−1 (mod M), so a job array can split a sweep;
//! `mfrl merge DIR...` joins shards. The report (`results.csv`, `results.json`, `report.md`, SVG
//! plots) is rewritten from all finished points at the end of each run.

pub mod report;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::eval::f64_or_nan;
use crate::exact::reference::ReferenceSettings;
use crate::learn::mfq::Variant;
use crate::learn::registry::{LearnerContext, LearnerSpec, Registry};
use crate::learn::Env;
use crate::model::any::FiniteModel;
use crate::model::cyber::{CommonNoise, CyberParams};
use crate::model::declared::Declared;
use crate::model::random::RandomModel;
use crate::model::MeanFieldModel;
use crate::theory::checks::{
    corollary3, learn_on, theorem2, CheckSettings, Context, StepId, Verdict, Witness,
};

/// The lists to sweep over (`[sweep]` in the config).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SweepGrid {
    /// The models: `cyber` (the `[cyber]` section), `random:SEED` or `random:SEED:D` (a seeded
    /// random model on D = 2..4 states, default 3, [`crate::model::random`]), or a model file
    /// `….toml` (relative to the sweep config's folder). γ is set per point; the noise axis applies
    /// to cyber and random models, a model file keeps its own noise law (one value of the axis).
    pub models: Vec<String>,
    /// Grid resolutions n (ε_S = 1/n for the cyber model, n ≥ 2).
    pub n: Vec<usize>,
    /// γ per step.
    pub gamma: Vec<f64>,
    /// κ of the learning rates (a setting of the learner; an empty list: not an axis, the
    /// learner's default).
    pub kappa: Vec<f64>,
    /// N_epi (a setting of the learner that sets its budget; empty: the learner's default).
    pub episodes: Vec<usize>,
    /// Without (false) and with (true) the common noise `noise_v_h`.
    pub noise: Vec<bool>,
    /// Seeds.
    pub seeds: Vec<u64>,
    /// The learner's target (`variant` setting; empty: not an axis).
    pub variant: Vec<Variant>,
    /// Further axes of the learner's own settings (`[sweep.settings]`, e.g. `tau = [10.0, 50.0]`):
    /// each point sets one value of each.
    pub settings: std::collections::BTreeMap<String, Vec<serde_json::Value>>,
    /// The common noise's values of v_H (probability ½ each when two).
    pub noise_v_h: Vec<f64>,
    /// Amplitudes s ∈ [0, 1] of the common noise (an axis of the points with noise; empty: not an
    /// axis, the full noise s = 1): the cyber model's v_H values become m + s(v − m), m their mean;
    /// a random model's factor s_e ∈ {1 − s/2, 1 + s/2} ([`RandomModel::with_noise_scale`]); a
    /// model file keeps its own noise law.
    pub noise_amplitude: Vec<f64>,
    /// Uniform μ₀ of the policy gap of each point's greedy policy ([`crate::eval::policy_gap`],
    /// the harness's one definition; 0: no policy gap).
    pub gap_sample: usize,
    /// Monte-Carlo paths per μ₀ of that policy gap where the noise tree is not taken exactly.
    pub gap_paths: usize,
    /// Uniform random points in the sample S of each check.
    pub sample_random: usize,
    /// Softmax temperatures for Corollary 3.
    pub taus: Vec<f64>,
    /// The tabular learner whose table is checked, a name of the learner registry (default mfq;
    /// `mfrl sweep --learner` overrides).
    pub learner: String,
    /// Radii m ≥ 0 of the Wasserstein ball around the common noise's law (an axis of the points
    /// with noise; empty: not an axis, the nominal problem, or a model file's `[robust]` radius):
    /// a point with m > 0 is the robust check (proofs/robust.md R9) against the robust Q̌ and
    /// the robust reference, its ball's order, ground metric and λ rule the model file's
    /// `[robust]` or the defaults (order 1, the noise values, the exact rule; cyber: v_H).
    pub radius: Vec<f64>,
}

impl Default for SweepGrid {
    fn default() -> Self {
        SweepGrid {
            models: vec!["cyber".into()],
            n: vec![2, 3, 4],
            gamma: vec![0.87],
            kappa: vec![0.75],
            episodes: vec![100, 1000],
            noise: vec![false],
            seeds: vec![0],
            variant: vec![Variant::Projected],
            settings: Default::default(),
            noise_v_h: vec![0.3, 0.9],
            noise_amplitude: Vec::new(),
            gap_sample: 8,
            gap_paths: 64,
            sample_random: CheckSettings::default().sample_random,
            taus: vec![0.1, 1.0, 10.0, 100.0, 1000.0],
            learner: "mfq".into(),
            radius: Vec::new(),
        }
    }
}

/// An `[[also]]` block: the axes it gives replace those of `[sweep]`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Block {
    /// Models.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub models: Option<Vec<String>>,
    /// n.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub n: Option<Vec<usize>>,
    /// γ per step.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gamma: Option<Vec<f64>>,
    /// κ.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kappa: Option<Vec<f64>>,
    /// N_epi.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub episodes: Option<Vec<usize>>,
    /// Noise.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub noise: Option<Vec<bool>>,
    /// Noise amplitudes.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub noise_amplitude: Option<Vec<f64>>,
    /// Seeds.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seeds: Option<Vec<u64>>,
    /// Variants.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub variant: Option<Vec<Variant>>,
    /// The learner's other settings' axes.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub settings: Option<std::collections::BTreeMap<String, Vec<serde_json::Value>>>,
    /// Radii of the ball.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub radius: Option<Vec<f64>>,
}

impl Block {
    fn apply(&self, base: &SweepGrid) -> SweepGrid {
        let mut g = base.clone();
        macro_rules! over {
            ($($f:ident),*) => {$(
                if let Some(v) = &self.$f {
                    g.$f = v.clone();
                }
            )*};
        }
        over!(
            models,
            n,
            gamma,
            kappa,
            episodes,
            noise,
            noise_amplitude,
            seeds,
            variant,
            settings,
            radius
        );
        g
    }
}

/// A sweep config file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SweepConfig {
    /// The lists.
    pub sweep: SweepGrid,
    /// Further blocks of points (`[[also]]`): each replaces some axes of `[sweep]` and adds its
    /// grid of points (a point in two blocks runs once), so that one config can hold a design of
    /// several sub-grids instead of one full factorial.
    pub also: Vec<Block>,
    /// The base cyber model (γ and the noise are set per point).
    pub cyber: CyberParams,
    /// The reference's settings.
    pub reference: ReferenceSettings,
    /// The local maximisation of the sups over μ (default: that of `mfrl check`, so that a row and
    /// the check at its parameters are the same computation).
    pub sup: crate::supremum::SupSettings,
    /// Certified upper bounds (branch-and-bound) on the sups where Š_n has at most this many points
    /// (default: that of `mfrl check`; 0 turns them off).
    pub certify_grid_max: usize,
    /// How far each branch-and-bound refines (default: that of `mfrl check`).
    pub bound: crate::supremum::BoundSettings,
    /// The folder model files are read from (the config's; not part of the file).
    #[serde(skip)]
    pub base_dir: PathBuf,
    /// Whether each model file declares a common noise (filled by [`SweepConfig::check`]).
    #[serde(skip)]
    file_noise: std::sync::OnceLock<std::collections::BTreeMap<String, bool>>,
}

impl Default for SweepConfig {
    fn default() -> Self {
        SweepConfig {
            sweep: SweepGrid::default(),
            also: Vec::new(),
            cyber: CyberParams::default(),
            reference: ReferenceSettings::default(),
            sup: CheckSettings::default().sup,
            certify_grid_max: CheckSettings::default().certify_grid_max,
            bound: CheckSettings::default().bound,
            base_dir: PathBuf::from("."),
            file_noise: std::sync::OnceLock::new(),
        }
    }
}

/// A model named in `sweep.models`: the one model source ([`crate::model::source`]).
pub use crate::model::source::ModelSource as ModelSpec;

/// Parses a `sweep.models` entry: any model source but the swarm (the sweep checks finite
/// models).
pub fn parse_model(s: &str) -> Result<ModelSpec> {
    match ModelSpec::parse(s, "sweep.models entry")? {
        ModelSpec::Swarm => Err(Error::unknown(
            "sweep.models entry",
            s,
            "a finite model: cyber, random:SEED, random:SEED:D (D = 2..4), or a model file ending in .toml",
        )),
        m => Ok(m),
    }
}

impl SweepConfig {
    /// Reads and checks a sweep config.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io("read", path, e))?;
        let mut cfg: SweepConfig = toml::from_str(&text).map_err(|e| Error::Config {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        cfg.base_dir = path.parent().unwrap_or(Path::new(".")).to_path_buf();
        cfg.check()?;
        Ok(cfg)
    }

    /// Checks every list before any work.
    pub fn check(&self) -> Result<()> {
        for (b, g) in self.grids().iter().enumerate() {
            self.check_grid(g).map_err(|e| match (b, e) {
                (0, e) => e,
                (
                    b,
                    Error::OutOfRange {
                        param,
                        value,
                        range,
                    },
                ) => Error::OutOfRange {
                    param: format!("also[{b}].{}", param.trim_start_matches("sweep.")),
                    value,
                    range,
                },
                (_, e) => e,
            })?;
        }
        self.check_files()
    }

    /// `[sweep]` and each `[[also]]` block applied to it.
    pub fn grids(&self) -> Vec<SweepGrid> {
        std::iter::once(self.sweep.clone())
            .chain(self.also.iter().map(|b| b.apply(&self.sweep)))
            .collect()
    }

    /// Every model named in any block.
    fn all_models(&self) -> Vec<String> {
        let mut v: Vec<String> = Vec::new();
        for g in self.grids() {
            for m in g.models {
                if !v.contains(&m) {
                    v.push(m);
                }
            }
        }
        v
    }

    fn check_grid(&self, s: &SweepGrid) -> Result<()> {
        for (name, empty) in [
            ("sweep.models", s.models.is_empty()),
            ("sweep.n", s.n.is_empty()),
            ("sweep.gamma", s.gamma.is_empty()),
            ("sweep.noise", s.noise.is_empty()),
            ("sweep.seeds", s.seeds.is_empty()),
        ] {
            if empty {
                return Err(Error::range(name, "[]", "a non-empty list"));
            }
        }
        for &n in &s.n {
            if n == 0 {
                return Err(Error::range("sweep.n", n, "n ≥ 1"));
            }
        }
        for &g in &s.gamma {
            crate::error::check_open("sweep.gamma", g, 0.0, 1.0)?;
        }
        for &k in &s.kappa {
            crate::error::check_open("sweep.kappa", k, 0.5, 1.0)?;
        }
        for &e in &s.episodes {
            if e == 0 {
                return Err(Error::range("sweep.episodes", e, "≥ 1"));
            }
        }
        for &t in &s.taus {
            crate::error::check_positive("sweep.taus", t)?;
        }
        for &a in &s.noise_amplitude {
            if !(0.0..=1.0).contains(&a) {
                return Err(Error::range("sweep.noise_amplitude", a, "[0, 1]"));
            }
        }
        for &r in &s.radius {
            if !(r.is_finite() && r >= 0.0) {
                return Err(Error::range("sweep.radius", r, "a finite radius m ≥ 0"));
            }
        }
        if s.gap_sample > 0 && s.gap_paths < 2 {
            return Err(Error::range("sweep.gap_paths", s.gap_paths, "≥ 2"));
        }
        for (k, v) in &s.settings {
            if v.is_empty() {
                return Err(Error::range(
                    &format!("sweep.settings.{k}"),
                    "[]",
                    "a non-empty list",
                ));
            }
            if ["kappa", "episodes", "variant", "grid"].contains(&k.as_str()) {
                return Err(Error::range(
                    &format!("sweep.settings.{k}"),
                    "given",
                    format!("not here: `{k}` is an axis of [sweep] (grid: `n`)"),
                ));
            }
        }
        Ok(())
    }

    /// Checks that the learner of every point can be built from its settings (nothing is run).
    pub fn check_learner(&self, registry: &Registry) -> Result<()> {
        let points = self.points();
        for p in &points {
            registry.build_tabular(&p.spec(), &p.context())?;
        }
        // a learner without a budget of its own is refused here, not at its first point
        if let Some(p) = points.first() {
            let l = registry.build_tabular(&p.spec(), &p.context())?;
            let model = p.model(self, None)?;
            if l.budget(Env::Finite(&crate::model::Sampled::new(&model)))
                .is_none()
            {
                return Err(Error::unknown(
                    "learner for a sweep",
                    &p.learner,
                    "a learner with a budget of its own (a setting such as `episodes`)",
                ));
            }
        }
        Ok(())
    }

    fn check_files(&self) -> Result<()> {
        self.reference.check()?;
        let mut files = std::collections::BTreeMap::new();
        for m in &self.all_models() {
            if let ModelSpec::File(f) = parse_model(m)? {
                let d = Declared::load(&self.base_dir.join(f))?;
                files.insert(m.clone(), d.noise_probs().len() > 1);
            }
        }
        if self.file_noise.set(files.clone()).is_err() && self.file_noise.get() != Some(&files) {
            return Err(Error::Config {
                path: "sweep config".into(),
                message: "the model files changed while the sweep was set up".into(),
            });
        }
        for p in self.points() {
            if !matches!(parse_model(&p.model)?, ModelSpec::File(_)) {
                let m = p.model(self, None)?;
                p.ambiguity(&m)?;
            } else if p.radius.is_some() {
                p.ambiguity(&p.model(self, None)?)?;
            }
        }
        Ok(())
    }

    /// The model files' base models, loaded once (their Lipschitz bounds computed once).
    pub fn load_files(&self) -> Result<std::collections::BTreeMap<String, Declared>> {
        let mut out = std::collections::BTreeMap::new();
        for m in &self.all_models() {
            if let ModelSpec::File(f) = parse_model(m)? {
                let d = Declared::load(&self.base_dir.join(f))?;
                let _ = d.lipschitz_bounds();
                out.insert(m.clone(), d);
            }
        }
        Ok(out)
    }

    /// The points of the sweep, in a fixed order.
    pub fn points(&self) -> Vec<SweepPoint> {
        let mut out: Vec<SweepPoint> = Vec::new();
        let mut seen = BTreeSet::new();
        for g in self.grids() {
            for p in self.grid_points(&g) {
                if seen.insert(p.key()) {
                    out.push(p);
                }
            }
        }
        out
    }

    fn grid_points(&self, s: &SweepGrid) -> Vec<SweepPoint> {
        let mut out = Vec::new();
        let all = self.all_models();
        for model in &s.models {
            let files = self.file_noise.get_or_init(|| {
                all.iter()
                    .filter_map(|m| match parse_model(m) {
                        Ok(ModelSpec::File(f)) => Declared::load(&self.base_dir.join(f))
                            .ok()
                            .map(|d| (m.clone(), d.noise_probs().len() > 1)),
                        _ => None,
                    })
                    .collect()
            });
            let noises: Vec<bool> = match files.get(model) {
                Some(&has) => vec![has],
                None if model.ends_with(".toml") => vec![false],
                None => s.noise.clone(),
            };
            // a model file's own [robust] radius > 0, when the sweep gives no radius axis
            let file_radius = if s.radius.is_empty() && model.ends_with(".toml") {
                parse_model(model)
                    .ok()
                    .and_then(|m| match m {
                        ModelSpec::File(f) => Declared::load(&self.base_dir.join(f)).ok(),
                        _ => None,
                    })
                    .and_then(|d| d.robust().map(|r| r.radius))
                    .filter(|&r| r > 0.0)
            } else {
                None
            };
            // an empty list of a learner setting is not an axis: one value, the learner's default
            let opt = |v: Vec<Option<serde_json::Value>>| if v.is_empty() { vec![None] } else { v };
            let kappas = opt(s.kappa.iter().map(|&k| Some(k.into())).collect());
            let episodes = opt(s.episodes.iter().map(|&e| Some(e.into())).collect());
            let variants = opt(s.variant.iter().map(|&v| Some(variant_value(v))).collect());
            let extra = settings_product(&s.settings);
            let file = model.ends_with(".toml");
            for &noise in &noises {
                // the amplitude is an axis of the points with a noise the sweep sets
                let amps: Vec<Option<f64>> = if noise && !file && !s.noise_amplitude.is_empty() {
                    s.noise_amplitude.iter().map(|&a| Some(a)).collect()
                } else {
                    vec![None]
                };
                // the radius is an axis of the points with noise
                let radii: Vec<Option<f64>> = if noise && !s.radius.is_empty() {
                    s.radius.iter().map(|&r| Some(r)).collect()
                } else {
                    vec![file_radius.filter(|_| noise)]
                };
                for (&noise_amplitude, &radius) in
                    amps.iter().flat_map(|a| radii.iter().map(move |r| (a, r)))
                {
                    for &gamma in &s.gamma {
                        for &n in &s.n {
                            for kappa in &kappas {
                                for ep in &episodes {
                                    for variant in &variants {
                                        for &seed in &s.seeds {
                                            for settings in &extra {
                                                out.push(SweepPoint {
                                                    model: model.clone(),
                                                    learner: s.learner.clone(),
                                                    n,
                                                    gamma,
                                                    kappa: kappa.as_ref().and_then(|k| k.as_f64()),
                                                    episodes: ep
                                                        .as_ref()
                                                        .and_then(|e| e.as_u64())
                                                        .map(|e| e as usize),
                                                    noise,
                                                    seed,
                                                    variant: variant.as_ref().and_then(|v| {
                                                        serde_json::from_value(v.clone()).ok()
                                                    }),
                                                    settings: settings.clone(),
                                                    noise_amplitude,
                                                    radius,
                                                });
                                            }
                                        }
                                    }
                                }
                            }
                        }
                    }
                }
            }
        }
        out
    }
}

fn cyber_name() -> String {
    "cyber".into()
}

fn mfq_name() -> String {
    "mfq".into()
}

fn is_mfq(s: &str) -> bool {
    s == "mfq"
}

fn variant_value(v: Variant) -> serde_json::Value {
    serde_json::to_value(v).expect("variants serialise")
}

/// Every combination of one value per axis (one empty map without axes).
fn settings_product(
    axes: &std::collections::BTreeMap<String, Vec<serde_json::Value>>,
) -> Vec<std::collections::BTreeMap<String, serde_json::Value>> {
    let mut out = vec![std::collections::BTreeMap::new()];
    for (k, vs) in axes {
        out = out
            .into_iter()
            .flat_map(|m| {
                vs.iter().map(move |v| {
                    let mut m = m.clone();
                    m.insert(k.clone(), v.clone());
                    m
                })
            })
            .collect();
    }
    out
}

/// One point of a sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepPoint {
    /// The model (an entry of `sweep.models`).
    #[serde(default = "cyber_name")]
    pub model: String,
    /// The learner (a registry name).
    #[serde(default = "mfq_name", skip_serializing_if = "is_mfq")]
    pub learner: String,
    /// n (the learner's grid and the check's).
    pub n: usize,
    /// γ per step.
    pub gamma: f64,
    /// The learner's κ (absent: its default).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kappa: Option<f64>,
    /// The learner's N_epi, which sets its budget (absent: its default).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub episodes: Option<usize>,
    /// With common noise.
    pub noise: bool,
    /// Seed.
    pub seed: u64,
    /// The learner's target (absent: its default).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub variant: Option<Variant>,
    /// The learner's other settings.
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub settings: std::collections::BTreeMap<String, serde_json::Value>,
    /// The common noise's amplitude s (absent: the full noise, s = 1; see
    /// [`SweepGrid::noise_amplitude`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise_amplitude: Option<f64>,
    /// The radius of the ball around the noise law (absent: the nominal problem; see
    /// [`SweepGrid::radius`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius: Option<f64>,
}

impl SweepPoint {
    /// A key that names the point (used to skip finished points).
    pub fn key(&self) -> String {
        // the order of the keys of sweeps from before the learner's settings were axes
        let mut k = format!("n={} gamma={}", self.n, self.gamma);
        if let Some(x) = self.kappa {
            k += &format!(" kappa={x}");
        }
        if let Some(x) = self.episodes {
            k += &format!(" episodes={x}");
        }
        k += &format!(" noise={} seed={}", self.noise, self.seed);
        if let Some(v) = self.variant {
            k += &format!(" variant={v:?}");
        }
        for (name, v) in &self.settings {
            k += &format!(" {name}={v}");
        }
        if let Some(a) = self.noise_amplitude {
            k += &format!(" noise_amplitude={a}");
        }
        if let Some(r) = self.radius {
            k += &format!(" radius={r}");
        }
        // the cyber model's and MFQ's keys are those of sweeps from before these axes
        if !is_mfq(&self.learner) {
            k = format!("learner={} {k}", self.learner);
        }
        if self.model == "cyber" {
            k
        } else {
            format!("model={} {k}", self.model)
        }
    }

    /// The learner's spec at this point: its name and the point's values of its settings.
    pub fn spec(&self) -> LearnerSpec {
        let mut spec = LearnerSpec::named(&self.learner);
        if let Some(k) = self.kappa {
            spec = spec.with("kappa", k);
        }
        if let Some(e) = self.episodes {
            spec = spec.with("episodes", e);
        }
        if let Some(v) = self.variant {
            spec = spec.with("variant", variant_value(v));
        }
        for (k, v) in &self.settings {
            spec = spec.with(k, v.clone());
        }
        spec
    }

    /// The context the learner is built in: the point's grid.
    pub fn context(&self) -> LearnerContext {
        LearnerContext {
            grid: self.n,
            ..LearnerContext::default()
        }
    }

    /// The point's ball on its model (`model`, [`SweepPoint::model`]): `None` for the nominal
    /// problem (no radius, or 0), else the model's ball ([`FiniteModel::ball`]: a model file's
    /// `[robust]` order, ground and λ rule) at the point's radius; a radius > 0 on a model with
    /// no noise values (a random model) is an error naming `radius`.
    pub fn ambiguity(
        &self,
        model: &FiniteModel,
    ) -> Result<Option<crate::exact::robust::Ambiguity>> {
        let Some(r) = self.radius else {
            return Ok(None);
        };
        let o = crate::exact::robust::BallOverrides {
            radius: Some(r),
            ..Default::default()
        };
        let ball = model.ball(&o).map_err(|e| match e {
            Error::OutOfRange {
                param,
                value,
                range,
            } => Error::OutOfRange {
                param: format!("sweep.radius ({param} of {})", self.model),
                value,
                range,
            },
            e => e,
        })?;
        Ok(ball.map(|b| b.ambiguity).filter(|a| !a.is_nominal()))
    }

    /// The point's model: `files` holds the loaded model files ([`SweepConfig::load_files`]).
    pub fn model(
        &self,
        cfg: &SweepConfig,
        files: Option<&std::collections::BTreeMap<String, Declared>>,
    ) -> Result<FiniteModel> {
        match parse_model(&self.model)? {
            ModelSpec::Cyber => {
                let mut p = cfg.cyber.clone();
                p.gamma = Some(self.gamma);
                p.common_noise = if self.noise {
                    let v = &cfg.sweep.noise_v_h;
                    let k = v.len();
                    let m = v.iter().sum::<f64>() / k as f64;
                    Some(CommonNoise {
                        v_h: match self.noise_amplitude {
                            Some(s) => v.iter().map(|x| m + s * (x - m)).collect(),
                            None => v.clone(),
                        },
                        prob: vec![1.0 / k as f64; k],
                    })
                } else {
                    None
                };
                Ok(FiniteModel::Cyber(p.build()?))
            }
            ModelSpec::Random { seed, d } => Ok(FiniteModel::Random(
                match (self.noise, self.noise_amplitude) {
                    (true, Some(s)) => RandomModel::with_noise_scale(seed, d, self.gamma, s)?,
                    (noise, _) => RandomModel::new(seed, d, self.gamma, noise)?,
                },
            )),
            ModelSpec::File(f) => {
                let base = match files.and_then(|m| m.get(&self.model)) {
                    Some(b) => b.clone(),
                    None => Declared::load(&cfg.base_dir.join(f))?,
                };
                Ok(FiniteModel::Declared(base.with_gamma(self.gamma)?))
            }
            ModelSpec::Swarm => unreachable!("parse_model refuses the swarm"),
        }
    }
}

/// The value of a field a row does not have (written before the field existed): not a number,
/// written as null, never 0. A null read back is NaN too ([`crate::eval::f64_or_nan`]: serde_json
/// writes a non-finite f64 as null, and a row holding one must still be read when a sweep
/// resumes).
fn nan() -> f64 {
    f64::NAN
}

/// Corollary 3 at one τ of a sweep point.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TauRow {
    /// τ.
    #[serde(deserialize_with = "f64_or_nan")]
    pub tau: f64,
    /// max over Š of ‖softmax_τ(Q̌_N) − argmaxe(Q)‖.
    #[serde(deserialize_with = "f64_or_nan")]
    pub lhs: f64,
    /// The bound τε' + 2|Ã|e^{−τK_A}.
    #[serde(deserialize_with = "f64_or_nan")]
    pub bound: f64,
    /// lhs ≤ bound.
    pub holds: bool,
    /// bound < √2 (the largest distance of two probability vectors).
    pub informative: bool,
}

/// One finished point: the parameters and what the checks measured.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SweepRow {
    /// The point's key.
    pub key: String,
    /// The point.
    pub point: SweepPoint,
    /// ε_S.
    #[serde(deserialize_with = "f64_or_nan")]
    pub eps_s: f64,
    /// ε = ‖Q̌_N − Q̌‖∞.
    #[serde(deserialize_with = "f64_or_nan")]
    pub eps: f64,
    /// ε'.
    #[serde(deserialize_with = "f64_or_nan")]
    pub eps_prime: f64,
    /// The Theorem 2 left side (maximised).
    #[serde(deserialize_with = "f64_or_nan")]
    pub lhs: f64,
    /// The Theorem 2 left side on the sample alone.
    #[serde(default = "nan", deserialize_with = "f64_or_nan")]
    pub lhs_sampled: f64,
    /// A certified upper bound on the left side, when computed.
    #[serde(default)]
    pub lhs_upper: Option<f64>,
    /// Step 3's left side on the sample alone.
    #[serde(default = "nan", deserialize_with = "f64_or_nan")]
    pub step3_lhs_sampled: f64,
    /// lhs ≤ ε'.
    pub holds: bool,
    /// lhs / ε'.
    #[serde(deserialize_with = "f64_or_nan")]
    pub slack: f64,
    /// Step 1's left side ‖Q̌_N − Q̌‖∞ and its bound ε (equal for a learner measured exactly).
    #[serde(default = "nan", deserialize_with = "f64_or_nan")]
    pub step1_lhs: f64,
    /// Step 1's bound.
    #[serde(default = "nan", deserialize_with = "f64_or_nan")]
    pub step1_bound: f64,
    /// Step 2's left side and bound.
    #[serde(deserialize_with = "f64_or_nan")]
    pub step2_lhs: f64,
    /// Step 2's bound.
    #[serde(deserialize_with = "f64_or_nan")]
    pub step2_bound: f64,
    /// Step 3's left side.
    #[serde(deserialize_with = "f64_or_nan")]
    pub step3_lhs: f64,
    /// Step 3's bound.
    #[serde(deserialize_with = "f64_or_nan")]
    pub step3_bound: f64,
    /// Whether every step held.
    pub steps_hold: bool,
    /// The steps that failed only because the reference is too coarse to decide them (its error
    /// ρ_Q is at least the step's bound): "1", "2", "3" joined by commas, empty if none.
    #[serde(default)]
    pub steps_inconclusive: String,
    /// ρ_Q, the reference's bound on its error in Q (added to every left side); null in rows from
    /// before it was recorded.
    #[serde(default = "nan", deserialize_with = "f64_or_nan")]
    pub reference_q_bound: f64,
    /// A certified lower bound on the Theorem 2 left side (the value at the witness less ρ_Q).
    #[serde(default)]
    pub lhs_lower: Option<f64>,
    /// Theorem 2's verdict (certified, refuted, undecided; null in rows from before verdicts).
    #[serde(default)]
    pub verdict: Option<Verdict>,
    /// Where Theorem 2's left side is attained.
    #[serde(default)]
    pub witness: Option<Witness>,
    /// How `lhs_upper` was obtained, or why it is null.
    #[serde(default)]
    pub upper_note: Option<String>,
    /// Step 2's verdict.
    #[serde(default)]
    pub step2_verdict: Option<Verdict>,
    /// Step 3's verdict.
    #[serde(default)]
    pub step3_verdict: Option<Verdict>,
    /// Step 3's certified lower bound.
    #[serde(default)]
    pub step3_lhs_lower: Option<f64>,
    /// Step 3's certified upper bound.
    #[serde(default)]
    pub step3_lhs_upper: Option<f64>,
    /// Where step 3's left side is attained.
    #[serde(default)]
    pub step3_witness: Option<Witness>,
    /// How step 3's upper bound was obtained, or why it is null.
    #[serde(default)]
    pub step3_upper_note: Option<String>,
    /// Every setting of the check besides the point (sample, sup search, bounds, reference).
    #[serde(default)]
    pub check: Option<CheckSettings>,
    /// The hash of the journal's settings ([`crate::journal`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub settings_hash: Option<String>,
    /// Whether every constant was certified.
    pub all_certified: bool,
    /// The learner.
    #[serde(default)]
    pub learner: String,
    /// ε' below the trivial bound: the theorem could have failed here.
    #[serde(default)]
    pub informative: bool,
    /// Step 2's bound below the trivial bound.
    #[serde(default)]
    pub step2_informative: bool,
    /// Step 3's bound below the trivial bound.
    #[serde(default)]
    pub step3_informative: bool,
    /// The trivial bound (max f̃ − min f̃)/(1 − γ).
    #[serde(default = "nan", deserialize_with = "f64_or_nan")]
    pub trivial_bound: f64,
    /// The number of τ whose Corollary 3 bound is below √2.
    #[serde(default)]
    pub corollary3_informative: usize,
    /// Corollary 3 at each τ.
    #[serde(default)]
    pub corollary3: Vec<TauRow>,
    /// L_V and its label.
    #[serde(deserialize_with = "f64_or_nan")]
    pub l_v: f64,
    /// "certified" or "estimated".
    pub l_v_label: String,
    /// L_Φ.
    #[serde(deserialize_with = "f64_or_nan")]
    pub l_phi: f64,
    /// L_f̃.
    #[serde(deserialize_with = "f64_or_nan")]
    pub l_f: f64,
    /// K_A, the smallest gap to a strictly worse feedback; None (∞) when no grid point has one
    /// (every feedback ties everywhere, as on a coarse grid of a model whose action matters only
    /// through a state with little mass): Corollary 3's second term is then 0.
    pub k_a: Option<f64>,
    /// Whether Corollary 3 held for every τ.
    pub corollary3_holds: bool,
    /// The largest slack of Corollary 3 over τ.
    #[serde(deserialize_with = "f64_or_nan")]
    pub corollary3_max_slack: f64,
    /// Q-updates per second of MFQ.
    #[serde(deserialize_with = "f64_or_nan")]
    pub updates_per_second: f64,
    /// Seconds for the point (with its share of the context it shares with its group).
    #[serde(deserialize_with = "f64_or_nan")]
    pub seconds: f64,
    /// When the point finished (seconds since the Unix epoch; null in rows from before the field):
    /// the report's wall time is the span of these.
    #[serde(default = "nan", deserialize_with = "f64_or_nan")]
    pub finished_at: f64,
    /// The worker threads of the run that produced the row (the cores it used).
    #[serde(default)]
    pub threads: usize,
    /// The share of the ε_S part of the bound that the measured error uses beyond the learner's
    /// own error: (lhs − ε)/(ε' − ε) (null in rows from before the field; [`SweepRow::share`]
    /// computes it from the row's numbers).
    #[serde(default)]
    pub eps_s_share: Option<f64>,
    /// The fraction of the points of Š_n where the learned table's greedy feedback is not a
    /// maximiser of the exact Q̌ (ties within 1e-9 relative count as maximisers).
    #[serde(default)]
    pub policy_mismatch: Option<f64>,
    /// The policy gap of the learned greedy policy, V* − V^π averaged over `gap_sample` uniform μ₀
    /// (the harness's one definition, [`crate::eval::policy_gap`]).
    #[serde(default)]
    pub policy_gap: Option<f64>,
    /// Its Monte-Carlo standard error (0 where V^π is exact).
    #[serde(default)]
    pub policy_gap_std_error: Option<f64>,
    /// The reference's bound on V* (a gap below it cannot be told from 0).
    #[serde(default)]
    pub policy_gap_reference_bound: Option<f64>,
    /// The gap's verdict ([`crate::eval::gap_verdict`]).
    #[serde(default)]
    pub policy_gap_verdict: Option<crate::eval::GapVerdict>,
    /// An estimate of L_V from finite differences of the reference V* (a searched max over 100
    /// random μ and the tangent basis, δ = 1e-3: a lower estimate of the true constant).
    #[serde(default)]
    pub l_v_empirical: Option<f64>,
    /// Step 2's bound without the factor (1 + L_Φ): γ/(1−γ)·L_V·ε_S.
    #[serde(default)]
    pub step2_bound_no_lphi: Option<f64>,
    /// Step 2's bound with the empirical L_V: γ/(1−γ)·L_V^emp(1 + L_Φ)·ε_S.
    #[serde(default)]
    pub step2_bound_empirical_lv: Option<f64>,
    /// ‖Q̌‖∞, the learner's error at N_epi = 0 (its table starts at 0).
    #[serde(default)]
    pub q_exact_sup: Option<f64>,
    /// The covering time of (A4) as measured, in Q-updates (exploring starts: one episode).
    #[serde(default)]
    pub covering_time: Option<u64>,
    /// |Š|·|Ã|, the updates of one episode (the covering time in episodes is their ratio).
    #[serde(default)]
    pub pairs: Option<u64>,
}

impl SweepRow {
    /// (lhs − ε)/(ε' − ε): the row's field, or from its numbers for a row from before the field
    /// (None where ε' = ε).
    pub fn share(&self) -> Option<f64> {
        self.eps_s_share.or_else(|| {
            let d = self.eps_prime - self.eps;
            (d > 0.0 && (self.lhs - self.eps).is_finite()).then(|| (self.lhs - self.eps) / d)
        })
    }
}

/// The version of the rows' fields (in the journal's settings): 2 added the policy's mismatch
/// and gap, the empirical L_V and step 2's sharper bounds, `eps_s_share` and the covering time.
pub const ROW_FORMAT: u32 = 2;

/// Runs one point with the learners of `registry`.
pub fn run_point(cfg: &SweepConfig, registry: &Registry, p: &SweepPoint) -> Result<SweepRow> {
    let start = std::time::Instant::now();
    let model = p.model(cfg, None)?;
    let ctx = Context::build_with(
        &model,
        &check_settings(cfg, p),
        p.ambiguity(&model)?.as_ref(),
    )?;
    let mut row = check_point(cfg, registry, p, &model, &ctx)?;
    row.seconds = start.elapsed().as_secs_f64();
    Ok(row)
}

/// The check settings of a point: every setting of the check that is not the point's coordinates
/// (recorded in each row as `check`).
pub fn check_settings(cfg: &SweepConfig, p: &SweepPoint) -> CheckSettings {
    CheckSettings {
        n: p.n,
        seed: p.seed,
        sample_random: cfg.sweep.sample_random,
        reference: cfg.reference.clone(),
        sup: cfg.sup,
        certify_grid_max: cfg.certify_grid_max,
        bound: cfg.bound,
        ..CheckSettings::default()
    }
}

/// The points that share a check context: the same model, n, γ, noise and seed (the reference,
/// the exact Q̌, the sample and the constants depend on nothing else), so it is built once.
fn group_key(p: &SweepPoint) -> String {
    format!(
        "{} {} {} {} {} {:?} {:?}",
        p.model, p.n, p.gamma, p.noise, p.seed, p.noise_amplitude, p.radius
    )
}

/// Runs points that share a [`group_key`]: the model and the check context are built once (the
/// seconds of that are shared equally among the points), then each point learns and is checked;
/// `done` receives each point's row, or its error message, as it finishes (an error building the
/// context is every point's).
fn run_group(
    cfg: &SweepConfig,
    registry: &Registry,
    points: &[SweepPoint],
    files: Option<&std::collections::BTreeMap<String, Declared>>,
    done: &mut dyn FnMut(&SweepPoint, std::result::Result<SweepRow, String>),
) {
    let Some(first) = points.first() else {
        return;
    };
    let start = std::time::Instant::now();
    let model = match first.model(cfg, files) {
        Ok(m) => m,
        Err(e) => return points.iter().for_each(|p| done(p, Err(e.to_string()))),
    };
    let ctx = match first
        .ambiguity(&model)
        .and_then(|a| Context::build_with(&model, &check_settings(cfg, first), a.as_ref()))
    {
        Ok(c) => c,
        Err(e) => return points.iter().for_each(|p| done(p, Err(e.to_string()))),
    };
    let shared = start.elapsed().as_secs_f64() / points.len() as f64;
    for p in points {
        let t = std::time::Instant::now();
        let row = check_point(cfg, registry, p, &model, &ctx)
            .map(|mut r| {
                r.seconds = shared + t.elapsed().as_secs_f64();
                r
            })
            .map_err(|e| e.to_string());
        done(p, row);
    }
}

/// The one route of a point, shared by the sweep and `mfrl check theorem2 --sweep-config`: the
/// point's learner built from the registry with the point's settings, trained at the point's seed
/// with the budget its settings ask for (MFQ: N_epi·|Š_n|·|Ã|), then Theorem 2 and Corollary 3 on
/// its table in the built context.
pub fn point_reports(
    cfg: &SweepConfig,
    registry: &Registry,
    p: &SweepPoint,
    model: &FiniteModel,
    ctx: &Context<'_, FiniteModel>,
) -> Result<(
    crate::theory::checks::Theorem2Report,
    crate::theory::checks::Corollary3Report,
    crate::learn::Learned,
)> {
    // a robust learner gets the point's ball (the context's)
    let lctx = LearnerContext {
        ambiguity: p.ambiguity(model)?,
        ..p.context()
    };
    let learner = registry.build_tabular(&p.spec(), &lctx)?;
    let sim = crate::model::Sampled::new(model);
    let budget = learner.budget(Env::Finite(&sim)).ok_or_else(|| {
        Error::unknown(
            "learner for a sweep",
            &p.learner,
            "a learner with a budget of its own (a setting such as `episodes`)",
        )
    })?;
    let learned = learn_on(model, learner.as_ref(), budget, p.seed)?;
    let t2 = theorem2(ctx, &learned)?;
    let c3 = corollary3(ctx, &learned, &cfg.sweep.taus)?;
    Ok((t2, c3, learned))
}

/// Runs one point from scratch (model, context, learner, checks) by the route of the sweep.
pub fn run_point_reports(
    cfg: &SweepConfig,
    registry: &Registry,
    p: &SweepPoint,
) -> Result<(
    crate::theory::checks::Theorem2Report,
    crate::theory::checks::Corollary3Report,
)> {
    let model = p.model(cfg, None)?;
    let ctx = Context::build_with(
        &model,
        &check_settings(cfg, p),
        p.ambiguity(&model)?.as_ref(),
    )?;
    let (t2, c3, _) = point_reports(cfg, registry, p, &model, &ctx)?;
    Ok((t2, c3))
}

/// Learns and checks one point in a built context.
fn check_point(
    cfg: &SweepConfig,
    registry: &Registry,
    p: &SweepPoint,
    model: &FiniteModel,
    ctx: &Context<'_, FiniteModel>,
) -> Result<SweepRow> {
    let (t2, c3, learned) = point_reports(cfg, registry, p, model, ctx)?;
    let lv = &t2.constants.l_v;
    let c = &t2.constants;
    let (g, es) = (c.gamma.value, c.eps_s.value);
    let l_v_emp = crate::theory::checks::empirical_l_v(&ctx.reference, model.n_states(), p.seed);
    let nj = model.n_feedbacks();
    let np = ctx.grid.size();
    let mismatch = learned.q_table.as_ref().map(|t| {
        let bad = (0..np)
            .filter(|&i| {
                let row = &ctx.q_exact[i * nj..(i + 1) * nj];
                let mine = crate::bellman::greedy_row(&t.values[i * nj..(i + 1) * nj]).0;
                let best = crate::bellman::greedy_row(row).1;
                row[mine] < best - 1e-9 * (1.0 + best.abs())
            })
            .count();
        bad as f64 / np as f64
    });
    // a robust point's policy gap would need the policy's value against the worst law, the
    // adversary's control problem (proofs/robust.md R1): not computed, null
    let gap = if cfg.sweep.gap_sample > 0 && ctx.robust.is_none() {
        let es = crate::eval::EvalSettings {
            reference: cfg.reference.clone(),
            gap_sample: cfg.sweep.gap_sample,
            mc_paths: cfg.sweep.gap_paths,
            ..crate::eval::EvalSettings::default()
        };
        Some(crate::eval::policy_gap(
            &ctx.reference,
            learned.policy.as_ref(),
            &model.standard_starts(),
            &es,
            p.seed,
        )?)
    } else {
        None
    };
    let finite = |x: f64| x.is_finite().then_some(x);
    let (s2, s3) = (t2.step(StepId::Step2), t2.step(StepId::Step3));
    let s1 = t2.step(StepId::Step1);
    Ok(SweepRow {
        key: p.key(),
        point: p.clone(),
        eps_s: t2.constants.eps_s.value,
        eps: t2.eps,
        eps_prime: t2.eps_prime,
        lhs: t2.lhs,
        lhs_sampled: t2.lhs_sampled,
        lhs_upper: t2.lhs_upper,
        step3_lhs_sampled: s3.lhs_sampled.unwrap_or(f64::NAN),
        holds: t2.holds,
        slack: t2.slack,
        step1_lhs: s1.lhs,
        step1_bound: s1.bound,
        step2_lhs: s2.lhs,
        step2_bound: s2.bound,
        step3_lhs: s3.lhs,
        step3_bound: s3.bound,
        steps_hold: t2.steps.iter().all(|s| s.holds),
        steps_inconclusive: t2
            .steps
            .iter()
            .enumerate()
            .filter(|(_, s)| !s.holds && s.inconclusive)
            .map(|(i, _)| (i + 1).to_string())
            .collect::<Vec<_>>()
            .join(","),
        reference_q_bound: t2.reference_q_bound,
        lhs_lower: t2.lhs_lower,
        verdict: Some(t2.verdict),
        witness: t2.witness.clone(),
        upper_note: t2.upper_note.clone(),
        step2_verdict: Some(s2.verdict),
        step3_verdict: Some(s3.verdict),
        step3_lhs_lower: s3.lhs_lower,
        step3_lhs_upper: s3.lhs_upper,
        step3_witness: s3.witness.clone(),
        step3_upper_note: s3.upper_note.clone(),
        check: Some(check_settings(cfg, p)),
        settings_hash: None,
        all_certified: t2.all_certified,
        learner: t2.learner.clone(),
        informative: t2.informative,
        step2_informative: s2.informative,
        step3_informative: s3.informative,
        trivial_bound: t2.trivial_bound,
        corollary3_informative: c3.informative,
        corollary3: c3
            .taus
            .iter()
            .map(|l| TauRow {
                tau: l.tau,
                lhs: l.lhs,
                bound: l.bound,
                holds: l.holds,
                informative: l.informative,
            })
            .collect(),
        l_v: lv.value,
        l_v_label: format!("{:?}", lv.label).to_lowercase(),
        l_phi: t2.constants.l_phi.value,
        l_f: t2.constants.l_f.value,
        k_a: c3.k_a.is_finite().then_some(c3.k_a),
        corollary3_holds: c3.taus.iter().all(|l| l.holds),
        corollary3_max_slack: c3.taus.iter().map(|l| l.slack).fold(0.0, f64::max),
        updates_per_second: learned.report.updates as f64 / learned.report.seconds.max(1e-12),
        seconds: 0.0,
        finished_at: std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0.0, |d| d.as_secs_f64()),
        threads: rayon::current_num_threads(),
        eps_s_share: {
            let d = t2.eps_prime - t2.eps;
            (d > 0.0).then(|| (t2.lhs - t2.eps) / d)
        },
        policy_mismatch: mismatch,
        policy_gap: gap.as_ref().map(|g| g.mean_sample_gap),
        policy_gap_std_error: gap.as_ref().map(|g| g.mean_sample_gap_std_error),
        policy_gap_reference_bound: gap.as_ref().map(|g| g.reference_bound),
        policy_gap_verdict: gap.as_ref().and_then(|g| g.verdict),
        l_v_empirical: finite(l_v_emp),
        step2_bound_no_lphi: finite(g / (1.0 - g) * lv.value * es),
        step2_bound_empirical_lv: finite(g / (1.0 - g) * l_v_emp * (1.0 + c.l_phi.value) * es),
        q_exact_sup: finite(ctx.q_exact.iter().fold(0.0, |m: f64, x| m.max(x.abs()))),
        covering_time: learned
            .report
            .details
            .get("covering_time")
            .and_then(|v| v.as_u64()),
        pairs: Some((np * nj) as u64),
    })
}

/// Parses `K/M` (1 ≤ K ≤ M).
pub fn parse_shard(s: &str) -> Result<(usize, usize)> {
    let bad = || Error::range("shard", s, "K/M with 1 ≤ K ≤ M, e.g. 2/8");
    let (k, m) = s.split_once('/').ok_or_else(bad)?;
    let k: usize = k.trim().parse().map_err(|_| bad())?;
    let m: usize = m.trim().parse().map_err(|_| bad())?;
    if k == 0 || m == 0 || k > m {
        return Err(bad());
    }
    Ok((k, m))
}

/// Reads the finished rows of a sweep folder. A truncated last line (a kill while writing) is
/// dropped; a malformed line anywhere else is an error naming the file and the line.
pub fn read_rows(dir: &Path) -> Result<Vec<SweepRow>> {
    let path = dir.join("results.jsonl");
    if !path.exists() {
        return Ok(Vec::new());
    }
    let text = std::fs::read_to_string(&path).map_err(|e| Error::io("read", &path, e))?;
    let complete = text.ends_with('\n');
    let lines: Vec<&str> = text.lines().collect();
    let mut rows = Vec::with_capacity(lines.len());
    for (k, l) in lines.iter().enumerate() {
        if l.trim().is_empty() {
            continue;
        }
        match serde_json::from_str::<SweepRow>(l) {
            Ok(r) => rows.push(r),
            Err(_) if k + 1 == lines.len() && !complete => {} // the line a kill cut short
            Err(e) => {
                return Err(Error::Config {
                    path: path.display().to_string(),
                    message: format!("line {}: {e}", k + 1),
                })
            }
        }
    }
    Ok(rows)
}

/// What a run did.
#[derive(Debug, Clone, Serialize)]
pub struct RunSummary {
    /// Points in this shard.
    pub points: usize,
    /// Points skipped because they were already finished.
    pub skipped: usize,
    /// Points run now.
    pub ran: usize,
    /// Points that failed with an error (message per point).
    pub errors: Vec<String>,
    /// Rows in the folder after the run.
    pub rows: usize,
    /// The output folder.
    pub out: PathBuf,
}

impl std::fmt::Display for RunSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "{} points in this shard: {} already done, {} run; {} rows in {}",
            self.points,
            self.skipped,
            self.ran,
            self.rows,
            self.out.display()
        )?;
        for e in &self.errors {
            writeln!(f, "  error: {e}")?;
        }
        Ok(())
    }
}

/// The journal of a sweep ([`crate::journal`]): the settings are the whole config but its axes
/// (every setting, the learner included, and each model file's hash); the one axis is the list
/// of the points' keys, which a rerun may extend (a new value on an axis, a new block).
pub fn journal_settings(
    cfg: &SweepConfig,
) -> Result<(
    serde_json::Value,
    serde_json::Map<String, serde_json::Value>,
)> {
    let mut v = serde_json::to_value(cfg).expect("configs serialise");
    if let Some(o) = v.as_object_mut() {
        o.remove("also");
        if let Some(g) = o.get_mut("sweep").and_then(|g| g.as_object_mut()) {
            for axis in [
                "models",
                "n",
                "gamma",
                "kappa",
                "episodes",
                "noise",
                "noise_amplitude",
                "seeds",
                "variant",
                "settings",
                "radius",
            ] {
                g.remove(axis);
            }
        }
    }
    let mut files = serde_json::Map::new();
    for m in &cfg.all_models() {
        if let ModelSpec::File(f) = parse_model(m)? {
            files.insert(
                m.clone(),
                crate::journal::file_hash(&cfg.base_dir.join(f))?.into(),
            );
        }
    }
    // the rows' format: a folder of rows from before a field was computed is not resumed
    let settings = serde_json::json!({ "config": v, "model_files": files, "rows": ROW_FORMAT });
    let keys: Vec<String> = cfg.points().iter().map(|p| p.key()).collect();
    Ok((
        settings,
        crate::journal::axes([("points", serde_json::json!(keys))]),
    ))
}

/// Checks the config and that `dir` may be resumed with it (nothing is written).
pub fn check_run(cfg: &SweepConfig, registry: &Registry, dir: &Path) -> Result<()> {
    cfg.check()?;
    cfg.check_learner(registry)?;
    let (settings, axes) = journal_settings(cfg)?;
    crate::journal::Journal::check(dir, "results.jsonl", "sweep", &settings, &axes)
}

/// Runs the sweep (or one shard of it) into `dir`, resuming what was computed with the same
/// settings ([`crate::journal`]: a folder written with other settings is refused), and rewrites
/// the report.
pub fn run(
    cfg: &SweepConfig,
    registry: &Registry,
    dir: &Path,
    shard: (usize, usize),
    progress: bool,
) -> Result<RunSummary> {
    cfg.check()?;
    cfg.check_learner(registry)?;
    let (settings, axes) = journal_settings(cfg)?;
    let (journal, finished) =
        crate::journal::Journal::open::<SweepRow>(dir, "results.jsonl", "sweep", settings, axes)?;
    let text = toml::to_string(cfg).map_err(|e| Error::Config {
        path: dir.join("config.toml").display().to_string(),
        message: format!("the sweep config does not serialise: {e}"),
    })?;
    std::fs::write(dir.join("config.toml"), text)
        .map_err(|e| Error::io("write", dir.join("config.toml"), e))?;
    let done: BTreeSet<String> = finished.into_iter().map(|r| r.key).collect();
    let all = cfg.points();
    let mine: Vec<SweepPoint> = all
        .iter()
        .enumerate()
        .filter(|(i, _)| i % shard.1 == shard.0 - 1)
        .map(|(_, p)| p.clone())
        .collect();
    let todo: Vec<SweepPoint> = mine
        .iter()
        .filter(|p| !done.contains(&p.key()))
        .cloned()
        .collect();
    let files = cfg.load_files()?;
    let bar = if progress {
        ProgressBar::new(todo.len() as u64)
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} points, {elapsed} elapsed, eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let errors = Mutex::new(Vec::new());
    let write_error: Mutex<Option<Error>> = Mutex::new(None);
    // points that share a context run together, in the order of the config; groups in parallel
    let mut groups: Vec<(String, Vec<SweepPoint>)> = Vec::new();
    for p in &todo {
        let g = group_key(p);
        match groups.iter_mut().find(|(k, _)| *k == g) {
            Some((_, v)) => v.push(p.clone()),
            None => groups.push((g, vec![p.clone()])),
        }
    }
    // the largest grids first, so the slowest groups do not start last
    groups.sort_by_key(|(_, v)| std::cmp::Reverse(v[0].n));
    groups.par_iter().for_each(|(_, pts)| {
        if write_error.lock().expect("no panics while held").is_some()
            || crate::progress::cancelled()
        {
            return;
        }
        run_group(cfg, registry, pts, Some(&files), &mut |p, r| {
            match r {
                Ok(mut row) => {
                    row.settings_hash = Some(journal.settings_hash().to_string());
                    if let Err(e) = journal.append(&row) {
                        *write_error.lock().expect("no panics while held") = Some(e);
                    }
                }
                Err(e) => errors
                    .lock()
                    .expect("no panics while held")
                    .push(format!("{}: {e}", p.key())),
            }
            bar.inc(1);
        });
    });
    bar.finish_and_clear();
    if let Some(e) = write_error.into_inner().expect("no panics while held") {
        return Err(e);
    }
    crate::progress::check_cancelled()?;
    let rows = read_rows(dir)?;
    report::write_report(dir, &rows)?;
    Ok(RunSummary {
        points: mine.len(),
        skipped: mine.len() - todo.len(),
        ran: todo.len(),
        errors: errors.into_inner().expect("no panics while held"),
        rows: rows.len(),
        out: dir.to_path_buf(),
    })
}

/// Joins the rows of several sweep folders (shards) into `out` and writes the report there.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<usize> {
    // shards of one sweep only: the same settings in every journal
    crate::journal::merge_journals(dirs, out)?;
    let mut seen = BTreeSet::new();
    let mut rows = Vec::new();
    for d in dirs {
        for r in read_rows(d)? {
            if seen.insert(r.key.clone()) {
                rows.push(r);
            }
        }
    }
    std::fs::create_dir_all(out).map_err(|e| Error::io("write", out, e))?;
    let path = out.join("results.jsonl");
    let text: String = rows
        .iter()
        .map(|r| serde_json::to_string(r).expect("rows serialise") + "\n")
        .collect();
    std::fs::write(&path, text).map_err(|e| Error::io("write", &path, e))?;
    report::write_report(out, &rows)?;
    Ok(rows.len())
}
