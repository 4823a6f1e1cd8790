//! `mfrl robust-profile`: robustness profiles (proofs/robust.md R5), the protocol of Laurière,
//! Neufeld and Park. For each radius m of a list, a policy is computed for the Wasserstein ball of
//! radius m around the noise law p̂ — the exact robust policy (greedy of robust value iteration,
//! [`crate::exact::robust`]) or a learner's greedy table policy, one per seed — and evaluated
//! exactly on the projected chain of its grid under each drifted law (1 − p)·p̂ + p·δ_worst: the
//! cost is the mean over the grid points of its discounted cost (minus its reward-to-go), by one
//! sparse LU solve. Per drift, the best radius is the one of least mean cost. Over seeds, each
//! cost carries its mean and 95% Student-t interval (an exact policy has none: null).
//!
//! The folder holds `rows.jsonl` (one row per radius and seed, appended as each finishes) under the
//! journal of [`crate::journal`] (a rerun resumes what was computed with the same settings; radii
//! and seeds are its axes, everything else a setting), `profile.csv`, `best.csv`, `profile.json`,
//! `report.md` (its sentences generated from the numbers) and the plots `profile.svg` (cost
//! against drift, one line per radius) and `best_radius.svg` (the best radius against drift).

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::exact::robust::{drifted_law, mean_value_under, robust_policy, Ambiguity};
use crate::exact::{ProjectedMdp, Status};
use crate::learn::registry::{LearnerContext, LearnerSpec, Registry};
use crate::model::MeanFieldModel;
use crate::simplex::SimplexGrid;
use crate::stats::summarise;

/// What a profile is computed with.
#[derive(Debug, Clone, Serialize)]
pub struct ProfileSettings {
    /// The grid Š_n of the exact policies (a learner's own `grid` setting defaults to it).
    pub grid: usize,
    /// The radii m ≥ 0.
    pub radii: Vec<f64>,
    /// The drifts p ∈ [0, 1].
    pub drifts: Vec<f64>,
    /// The outcome of δ_worst (None: the outcome whose δ law costs the nominal policy most).
    pub worst: Option<usize>,
    /// The ball's ground metric, order and λ rule (its radius is replaced by each of `radii`).
    pub metric: Ambiguity,
    /// The noise parameter behind the metric.
    pub ground: String,
    /// The learner (None: the exact robust policy).
    pub learner: Option<LearnerSpec>,
    /// The learner's seeds (ignored for the exact policy).
    pub seeds: Vec<u64>,
    /// The projection's rule in exact ties (exact policies only).
    pub projection: TieRule,
}

pub use crate::simplex::TieRule;

impl ProfileSettings {
    /// Checks the lists: non-empty, finite, radii ≥ 0, drifts in [0, 1], seeds ≥ 1 for a learner.
    pub fn check(&self) -> Result<()> {
        if self.grid == 0 {
            return Err(Error::range("grid", 0, "n ≥ 1"));
        }
        if self.radii.is_empty() {
            return Err(Error::range(
                "radii",
                "[]",
                "a non-empty list of radii m ≥ 0",
            ));
        }
        for &m in &self.radii {
            if !(m.is_finite() && m >= 0.0) {
                return Err(Error::range("radii", m, "finite radii m ≥ 0"));
            }
        }
        if self.drifts.is_empty() {
            return Err(Error::range(
                "drifts",
                "[]",
                "a non-empty list of p in [0, 1]",
            ));
        }
        for &p in &self.drifts {
            if !(0.0..=1.0).contains(&p) {
                return Err(Error::range("drifts", p, "[0, 1]"));
            }
        }
        if let Some(w) = self.worst {
            if w >= self.metric.outcomes {
                return Err(Error::range(
                    "worst",
                    w,
                    format!("an outcome index < {}", self.metric.outcomes),
                ));
            }
        }
        if let (Some(l), TieRule::TiesHigh) = (&self.learner, self.projection) {
            // the learner's transitions and the evaluation must project alike
            if let Some(v) = l.settings.get("projection") {
                if v.as_str() != Some("ties-high") {
                    return Err(Error::range(
                        "projection",
                        "ties-high",
                        format!(
                            "the learner's own projection setting ({v}) with --learner: \
                             the learned transitions and the evaluation project alike"
                        ),
                    ));
                }
            }
        }
        if self.learner.is_some() && self.seeds.is_empty() {
            return Err(Error::range("seeds", 0, "≥ 1 for a learner"));
        }
        Ok(())
    }
}

/// One row of `rows.jsonl`: one radius's policy (one seed of a learner) under every drift.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ProfileRow {
    /// The radius m.
    pub radius: f64,
    /// The learner's seed (null for the exact policy).
    pub seed: Option<u64>,
    /// The cost under each drift, in the order of the settings' drifts.
    pub costs: Vec<f64>,
    /// A learner's sup |Q̌_N − Q̌_robust| on its grid (Q̌_robust of the radius under the ball's λ
    /// rule); null for the exact policy.
    pub q_error: Option<f64>,
    /// The status of robust value iteration behind the policy or `q_error`.
    pub reference_status: Status,
    /// Seconds (learning and evaluation).
    pub seconds: f64,
    /// The hash of the journal's settings.
    #[serde(default)]
    pub settings_hash: String,
}

/// One cell of the profile: a radius under a drift, over seeds.
#[derive(Debug, Clone, Serialize)]
pub struct ProfileCell {
    /// m.
    pub radius: f64,
    /// p.
    pub drift: f64,
    /// The mean cost over seeds.
    pub cost: f64,
    /// Its 95% Student-t interval over seeds (null for one seed or the exact policy).
    pub cost_ci95: Option<[f64; 2]>,
    /// Seeds.
    pub seeds: usize,
}

/// The best radius under one drift.
#[derive(Debug, Clone, Serialize)]
pub struct BestRadius {
    /// p.
    pub drift: f64,
    /// The true law.
    pub true_probs: Vec<f64>,
    /// The radius of least mean cost (the smallest of equal ones).
    pub best_radius: f64,
    /// Its cost.
    pub best_cost: f64,
    /// Its interval over seeds.
    pub best_cost_ci95: Option<[f64; 2]>,
    /// The cost of the radius-0 policy (null when 0 is not among the radii).
    pub nominal_cost: Option<f64>,
    /// Its interval over seeds.
    pub nominal_cost_ci95: Option<[f64; 2]>,
    /// (nominal − best)/nominal (null without radius 0).
    pub relative_improvement: Option<f64>,
    /// Whether the two intervals are disjoint (null without intervals or without radius 0).
    pub intervals_disjoint: Option<bool>,
}

/// What `mfrl robust-profile` reports (and writes to `profile.json`).
#[derive(Debug, Clone, Serialize)]
pub struct ProfileReport {
    /// The settings.
    pub settings: ProfileSettings,
    /// The model.
    pub model: String,
    /// The nominal law p̂.
    pub nominal_probs: Vec<f64>,
    /// The outcome of δ_worst used.
    pub worst: usize,
    /// How it was chosen.
    pub worst_rule: String,
    /// radius × drift.
    pub cells: Vec<ProfileCell>,
    /// Per drift.
    pub best: Vec<BestRadius>,
    /// Rows computed by this run (the others were in the folder).
    pub computed_rows: usize,
    /// Rows reused from the folder.
    pub reused_rows: usize,
    /// The report's sentences (also in report.md).
    pub summary: Vec<String>,
}

/// The outcome whose δ law gives the nominal optimal policy of `mdp` the least mean value.
pub fn worst_outcome(mdp: &ProjectedMdp) -> Result<usize> {
    let s = crate::exact::vi::value_iteration(
        mdp,
        crate::exact::solve::VI_TOL,
        crate::exact::solve::VI_MAX_ITER,
    );
    let mut best = (f64::INFINITY, 0);
    for e in 0..mdp.n_noise() {
        let law = drifted_law(&mdp.probs, 1.0, e)?;
        let v = mean_value_under(mdp, &s.policy, &law)?;
        if v < best.0 {
            best = (v, e);
        }
    }
    Ok(best.1)
}

fn fmt_ci(ci: Option<[f64; 2]>) -> String {
    ci.map_or("exact (no interval)".into(), |[a, b]| {
        format!("95% interval [{a:.8}, {b:.8}]")
    })
}

/// Runs (or resumes) the profile into `dir`.
pub fn run<M: MeanFieldModel>(
    model: &M,
    model_name: &str,
    identity: serde_json::Value,
    s: &ProfileSettings,
    registry: &Registry,
    dir: &Path,
) -> Result<ProfileReport> {
    s.check()?;
    let k = model.noise_probs().len();
    if s.metric.outcomes != k {
        return Err(Error::range(
            "ground",
            s.metric.outcomes,
            format!("a metric on the model's {k} noise outcomes"),
        ));
    }
    if k < 2 && s.radii.iter().any(|&m| m > 0.0) {
        return Err(Error::range(
            "radii",
            "> 0",
            "0 only: this model has no common noise",
        ));
    }
    let grid = SimplexGrid::new(s.grid, model.n_states())?;
    let mdp = match s.projection {
        TieRule::Nearest => ProjectedMdp::build(model, grid)?,
        TieRule::TiesHigh => {
            ProjectedMdp::build_with_projection(model, grid, |g, mu| g.project_rank_ties_high(mu))?
        }
    };
    let (worst, worst_rule) = match s.worst {
        Some(w) => (w, "given (--worst)".to_string()),
        None => (
            worst_outcome(&mdp)?,
            "the outcome whose δ law costs the nominal optimal policy most".to_string(),
        ),
    };
    // build the learner once per radius up front: bad settings fail before anything is written
    let ball = |m: f64| -> Result<Ambiguity> {
        let mut a = Ambiguity::from_metric(s.metric.metric.clone(), k, m, s.metric.order)?;
        a.lambda = s.metric.lambda.clone();
        Ok(a)
    };
    let ctx = |m: f64| -> Result<LearnerContext> {
        Ok(LearnerContext {
            grid: s.grid,
            ambiguity: Some(ball(m)?),
            ..LearnerContext::default()
        })
    };
    // with ties-high the learner projects its transitions the same way (its `projection`
    // setting, which a learner without one refuses by name)
    let learner_spec = |spec: &LearnerSpec| -> LearnerSpec {
        let mut spec = spec.clone();
        if s.projection == TieRule::TiesHigh {
            spec.settings
                .entry("projection")
                .or_insert_with(|| "ties-high".into());
        }
        spec
    };
    if let Some(spec) = &s.learner {
        for &m in &s.radii {
            registry.build_tabular(&learner_spec(spec), &ctx(m)?)?;
        }
    }
    let seeds: Vec<Option<u64>> = match &s.learner {
        None => vec![None],
        Some(_) => s.seeds.iter().map(|&x| Some(x)).collect(),
    };
    let mut settings = serde_json::to_value(s).expect("settings serialise");
    if let Some(o) = settings.as_object_mut() {
        o.remove("radii");
        o.remove("seeds");
        o.insert("worst".into(), worst.into());
    }
    let settings = serde_json::json!({
        "profile": settings,
        "model": crate::journal::fingerprint(model),
        "identity": identity,
    });
    let axes = crate::journal::axes([
        ("radius", serde_json::json!(s.radii)),
        (
            "seed",
            serde_json::json!(seeds.iter().map(|x| x.unwrap_or(0)).collect::<Vec<_>>()),
        ),
    ]);
    let (journal, have) = crate::journal::Journal::open::<ProfileRow>(
        dir,
        "rows.jsonl",
        "robust-profile",
        settings,
        axes,
    )?;
    let laws: Vec<Vec<f64>> = s
        .drifts
        .iter()
        .map(|&p| drifted_law(&mdp.probs, p, worst))
        .collect::<Result<_>>()?;
    let mut rows: Vec<ProfileRow> = Vec::new();
    let mut computed = 0;
    let mut reused = 0;
    for &m in &s.radii {
        for &seed in &seeds {
            if let Some(r) = have
                .iter()
                .find(|r| r.radius.to_bits() == m.to_bits() && r.seed == seed)
            {
                rows.push(r.clone());
                reused += 1;
                continue;
            }
            crate::progress::check_cancelled()?;
            let start = std::time::Instant::now();
            let row = match (&s.learner, seed) {
                (Some(spec), Some(seed)) => {
                    let l = registry.build_tabular(&learner_spec(spec), &ctx(m)?)?;
                    let sim = crate::model::Sampled::new(model);
                    let env = crate::learn::Env::Finite(&sim);
                    let budget = l.budget(env).ok_or_else(|| {
                        Error::unknown(
                            "learner",
                            &spec.name,
                            "a learner with a budget of its own (a setting such as `updates`)",
                        )
                    })?;
                    let learned = l.learn(env, budget, seed)?;
                    let t = learned.q_table.as_ref().ok_or_else(|| {
                        Error::unknown("learner", &spec.name, "a tabular learner")
                    })?;
                    let scoring = crate::eval::RobustScoring {
                        ambiguity: ball(m)?,
                        worst,
                        drifts: s.drifts.clone(),
                    };
                    // on the profile's projected problem: its grid and its tie rule
                    let rq = crate::eval::exact_robust_q_on(&mdp, &scoring.ambiguity)?;
                    let fig = crate::eval::robust_figures_on(&mdp, t, &scoring, &rq, None)?;
                    ProfileRow {
                        radius: m,
                        seed: Some(seed),
                        costs: fig.values.iter().map(|v| -v.mean_value).collect(),
                        q_error: Some(fig.q_error),
                        reference_status: fig.reference_status,
                        seconds: start.elapsed().as_secs_f64(),
                        settings_hash: journal.settings_hash().into(),
                    }
                }
                _ => {
                    let sol = robust_policy(&mdp, &s.metric, m)?;
                    let costs = laws
                        .iter()
                        .map(|law| mean_value_under(&mdp, &sol.policy, law).map(|v| -v))
                        .collect::<Result<Vec<_>>>()?;
                    ProfileRow {
                        radius: m,
                        seed: None,
                        costs,
                        q_error: None,
                        reference_status: sol.status,
                        seconds: start.elapsed().as_secs_f64(),
                        settings_hash: journal.settings_hash().into(),
                    }
                }
            };
            journal.append(&row)?;
            rows.push(row);
            computed += 1;
        }
    }
    // cells
    let mut cells = Vec::new();
    for &m in &s.radii {
        for (d, &p) in s.drifts.iter().enumerate() {
            let xs: Vec<f64> = rows
                .iter()
                .filter(|r| r.radius.to_bits() == m.to_bits())
                .map(|r| r.costs[d])
                .collect();
            let sm = summarise(&xs);
            cells.push(ProfileCell {
                radius: m,
                drift: p,
                cost: sm.mean,
                cost_ci95: sm.ci95,
                seeds: sm.n,
            });
        }
    }
    let mut best = Vec::new();
    for (d, &p) in s.drifts.iter().enumerate() {
        let here: Vec<&ProfileCell> = cells
            .iter()
            .filter(|c| c.drift.to_bits() == p.to_bits())
            .collect();
        let b = here
            .iter()
            .copied()
            .reduce(|a, c| {
                if c.cost < a.cost || (c.cost.total_cmp(&a.cost).is_eq() && c.radius < a.radius) {
                    c
                } else {
                    a
                }
            })
            .expect("radii non-empty");
        let nom = here.iter().find(|c| c.radius == 0.0);
        best.push(BestRadius {
            drift: p,
            true_probs: laws[d].clone(),
            best_radius: b.radius,
            best_cost: b.cost,
            best_cost_ci95: b.cost_ci95,
            nominal_cost: nom.map(|c| c.cost),
            nominal_cost_ci95: nom.and_then(|c| c.cost_ci95),
            relative_improvement: nom.map(|c| (c.cost - b.cost) / c.cost.abs().max(1e-300)),
            intervals_disjoint: match (nom.and_then(|c| c.cost_ci95), b.cost_ci95) {
                (Some(a), Some(c)) => Some(a[1] < c[0] || c[1] < a[0]),
                _ => None,
            },
        });
    }
    let summary = sentences(s, &best, worst, model);
    let rep = ProfileReport {
        settings: s.clone(),
        model: model_name.into(),
        nominal_probs: mdp.probs.clone(),
        worst,
        worst_rule,
        cells,
        best,
        computed_rows: computed,
        reused_rows: reused,
        summary,
    };
    write_outputs(dir, &rep)?;
    Ok(rep)
}

fn sentences<M: MeanFieldModel + ?Sized>(
    s: &ProfileSettings,
    best: &[BestRadius],
    worst: usize,
    _model: &M,
) -> Vec<String> {
    let who = match &s.learner {
        None => "the exact robust policy (greedy of robust value iteration)".to_string(),
        Some(l) => format!("learner {} over {} seeds", l.name, s.seeds.len()),
    };
    let mut out = vec![format!(
        "Policies: {who}, on Š_{}, one per radius; each evaluated exactly on the projected chain \
         under (1 − p)·p̂ + p·δ_e with e = outcome {worst}; cost = the mean over the grid points \
         of the discounted cost.",
        s.grid
    )];
    for b in best {
        let mut line = format!(
            "p = {}: the best radius is {} at cost {:.10} ({})",
            b.drift,
            b.best_radius,
            b.best_cost,
            fmt_ci(b.best_cost_ci95)
        );
        match (b.nominal_cost, b.relative_improvement) {
            (Some(c), Some(r)) if b.best_radius != 0.0 => {
                line += &format!(
                    ", against {:.10} for radius 0 ({}), {:.3}% less",
                    c,
                    fmt_ci(b.nominal_cost_ci95),
                    100.0 * r
                );
                match b.intervals_disjoint {
                    Some(true) => line += "; the two intervals are disjoint",
                    Some(false) => {
                        line += "; the two intervals overlap: the seeds do not tell them apart"
                    }
                    None => {}
                }
            }
            (Some(_), _) => line += "; radius 0 (the nominal policy) is the best",
            (None, _) => line += " (radius 0 is not among the radii)",
        }
        out.push(line + ".");
    }
    let mono = best
        .windows(2)
        .all(|w| w[0].best_radius <= w[1].best_radius);
    out.push(if mono {
        "The best radius does not decrease as the drift grows.".into()
    } else {
        "The best radius is not monotone in the drift.".into()
    });
    out
}

fn write_outputs(dir: &Path, rep: &ProfileReport) -> Result<()> {
    let w = |name: &str, text: String| {
        let p = dir.join(name);
        std::fs::write(&p, text).map_err(|e| Error::io("write", &p, e))
    };
    let opt = |x: Option<[f64; 2]>, i: usize| x.map_or(String::new(), |c| c[i].to_string());
    let mut csv = String::from("radius,drift,cost,cost_ci95_lo,cost_ci95_hi,seeds\n");
    for c in &rep.cells {
        csv += &format!(
            "{},{},{},{},{},{}\n",
            c.radius,
            c.drift,
            c.cost,
            opt(c.cost_ci95, 0),
            opt(c.cost_ci95, 1),
            c.seeds
        );
    }
    w("profile.csv", csv)?;
    let mut csv = String::from(
        "drift,best_radius,best_cost,best_ci95_lo,best_ci95_hi,nominal_cost,nominal_ci95_lo,nominal_ci95_hi,relative_improvement\n",
    );
    let o = |x: Option<f64>| x.map_or(String::new(), |v| v.to_string());
    for b in &rep.best {
        csv += &format!(
            "{},{},{},{},{},{},{},{},{}\n",
            b.drift,
            b.best_radius,
            b.best_cost,
            opt(b.best_cost_ci95, 0),
            opt(b.best_cost_ci95, 1),
            o(b.nominal_cost),
            opt(b.nominal_cost_ci95, 0),
            opt(b.nominal_cost_ci95, 1),
            o(b.relative_improvement)
        );
    }
    w("best.csv", csv)?;
    w(
        "profile.json",
        serde_json::to_string_pretty(rep).expect("reports serialise") + "\n",
    )?;
    let mut md = format!(
        "# Robustness profile: {}\n\nNominal law p̂ = {:?}; drift towards outcome {} ({}).\n\n",
        rep.model, rep.nominal_probs, rep.worst, rep.worst_rule
    );
    for line in &rep.summary {
        md += &format!("- {line}\n");
    }
    md += "\n| drift p | best radius | best cost | cost at radius 0 |\n|---|---|---|---|\n";
    for b in &rep.best {
        md += &format!(
            "| {} | {} | {:.10} | {} |\n",
            b.drift,
            b.best_radius,
            b.best_cost,
            b.nominal_cost.map_or("—".into(), |c| format!("{c:.10}"))
        );
    }
    md +=
        "\nFiles: profile.csv (every radius × drift), best.csv, profile.json, rows.jsonl (one row \
           per radius and seed), profile.svg, best_radius.svg.\n";
    w("report.md", md)?;
    use crate::plot::{draw, Figure, Series};
    let mut series = Vec::new();
    for &m in &rep.settings.radii {
        let cs: Vec<&ProfileCell> = rep
            .cells
            .iter()
            .filter(|c| c.radius.to_bits() == m.to_bits())
            .collect();
        let mut sr = Series::data(
            format!("m = {m}"),
            cs.iter().map(|c| (c.drift, c.cost)).collect(),
        );
        sr.intervals = cs
            .iter()
            .filter_map(|c| c.cost_ci95.map(|[a, b]| (c.drift, a, b)))
            .collect();
        series.push(sr);
    }
    draw(
        &dir.join("profile.svg"),
        &Figure {
            title: format!(
                "{}: cost of each radius's policy under drifted laws",
                rep.model
            ),
            x_label: "drift p towards the worst outcome".into(),
            y_label: "cost (mean over the grid points of the discounted cost)".into(),
            series,
            ..Figure::default()
        },
    )?;
    draw(
        &dir.join("best_radius.svg"),
        &Figure {
            title: format!("{}: best radius against drift", rep.model),
            x_label: "drift p towards the worst outcome".into(),
            y_label: "best radius m".into(),
            series: vec![Series::data(
                "best radius",
                rep.best.iter().map(|b| (b.drift, b.best_radius)).collect(),
            )],
            ..Figure::default()
        },
    )?;
    Ok(())
}

impl std::fmt::Display for ProfileReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "robustness profile of {} ({} rows computed, {} reused)",
            self.model, self.computed_rows, self.reused_rows
        )?;
        for line in &self.summary {
            writeln!(f, "  {line}")?;
        }
        Ok(())
    }
}
