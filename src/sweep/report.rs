//! The sweep report: results.csv, results.json, report.md and SVG plots (log–log axes with decade
//! labels, [`crate::plot`]).

use std::collections::BTreeMap;
use std::path::Path;

use super::SweepRow;
use crate::error::{Error, Result};
use crate::plot::{draw, Figure, Series};
use crate::stats::summarise;
use crate::theory::checks::{verdict, Verdict};

/// The least-squares slope of log y against log x (None with fewer than two distinct x).
pub fn loglog_slope(points: &[(f64, f64)]) -> Option<f64> {
    let pts: Vec<(f64, f64)> = points
        .iter()
        .filter(|(x, y)| *x > 0.0 && *y > 0.0)
        .map(|(x, y)| (x.ln(), y.ln()))
        .collect();
    let n = pts.len() as f64;
    if pts.len() < 2 {
        return None;
    }
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    if sxx <= 0.0 {
        return None;
    }
    Some(pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>() / sxx)
}

fn write(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).map_err(|e| Error::io("write", path, e))
}

fn loglog(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: Vec<Series>,
) -> Result<()> {
    draw(
        path,
        &Figure {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            x_log: true,
            y_log: true,
            series,
        },
    )
}

/// The median of the finite values (NaN when there are none).
fn median(v: impl IntoIterator<Item = f64>) -> f64 {
    let mut v: Vec<f64> = v.into_iter().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    if v.len() % 2 == 1 {
        v[m]
    } else {
        0.5 * (v[m - 1] + v[m])
    }
}

fn fmt3(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.3}")
    } else {
        "—".into()
    }
}

fn e3(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.3e}")
    } else {
        "—".into()
    }
}

/// A file-name-safe form of a model name.
fn slug(m: &str) -> String {
    let base = m.rsplit('/').next().unwrap_or(m).trim_end_matches(".toml");
    base.chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect()
}

/// The verdicts of steps 2 and 3 of a row, by the one rule of the checks
/// ([`crate::theory::checks::verdict`]): the row's own when it recorded them; for a row from before
/// verdicts, from its numbers — the left side is the measured value plus the reference's error in
/// it (ρ_Q in step 2, 2ρ_Q in step 3), so the true value lies above the left side less twice that
/// error; step 2's left side is itself an upper bound (a max over the grid); a row without ρ_Q is
/// undecided (its ρ_Q was not recorded).
fn step_verdicts(r: &SweepRow) -> (Verdict, Verdict) {
    let rho = r.reference_q_bound;
    let known = rho.is_finite();
    let s2 = r.step2_verdict.unwrap_or_else(|| {
        verdict(
            known.then_some(r.step2_lhs - 2.0 * rho),
            known.then_some(r.step2_lhs),
            r.step2_bound,
        )
    });
    let s3 = r.step3_verdict.unwrap_or_else(|| {
        verdict(
            known.then_some(r.step3_lhs - 4.0 * rho),
            r.step3_lhs_upper,
            r.step3_bound,
        )
    });
    (s2, s3)
}

/// Whether a row refutes a proof step ([`step_verdicts`]).
fn refutes(r: &SweepRow) -> bool {
    let (a, b) = step_verdicts(r);
    a == Verdict::Refuted || b == Verdict::Refuted
}

/// The verdicts in words, counted from the rows: Theorem 2's and step 3's (certified, refuted,
/// undecided, and why undecided — the stop reasons of their branch-and-bound), step 2's, and the
/// rows from before verdicts.
fn verdict_summary(rows: &[SweepRow]) -> String {
    let count = |f: &dyn Fn(&SweepRow) -> Option<Verdict>, v: Verdict| {
        rows.iter().filter(|r| f(r) == Some(v)).count()
    };
    let why = |note: &dyn Fn(&SweepRow) -> Option<String>,
               f: &dyn Fn(&SweepRow) -> Option<Verdict>| {
        let mut m: BTreeMap<String, usize> = BTreeMap::new();
        for r in rows.iter().filter(|r| f(r) == Some(Verdict::Undecided)) {
            let n = note(r).unwrap_or_default();
            let reason = n.rsplit("stopped: ").next().unwrap_or("").to_string();
            *m.entry(reason).or_default() += 1;
        }
        m.iter()
            .map(|(k, v)| {
                format!(
                    "{v} {}",
                    if k.is_empty() {
                        "for no recorded reason"
                    } else {
                        k
                    }
                )
            })
            .collect::<Vec<_>>()
            .join(", ")
    };
    let t = |r: &SweepRow| r.verdict;
    let s3 = |r: &SweepRow| Some(step_verdicts(r).1);
    let s2 = |r: &SweepRow| Some(step_verdicts(r).0);
    let old = rows.iter().filter(|r| r.verdict.is_none()).count();
    let mut out = format!(
        "Verdicts (certified: the branch-and-bound's certified upper bound is at most the bound; refuted: the certified lower bound exceeds it; undecided: neither): Theorem 2 certified at {} of {} points, refuted at {}, undecided at {}{}; step 2 certified at {}, refuted at {}; step 3 certified at {}, refuted at {}, undecided at {}{}.",
        count(&t, Verdict::Certified),
        rows.len(),
        count(&t, Verdict::Refuted),
        count(&t, Verdict::Undecided),
        {
            let w = why(&|r| r.upper_note.clone(), &t);
            if w.is_empty() { String::new() } else { format!(" ({w})") }
        },
        count(&s2, Verdict::Certified),
        count(&s2, Verdict::Refuted),
        count(&s3, Verdict::Certified),
        count(&s3, Verdict::Refuted),
        count(&s3, Verdict::Undecided),
        {
            let w = why(&|r| r.step3_upper_note.clone(), &s3);
            if w.is_empty() { String::new() } else { format!(" ({w})") }
        },
    );
    if old > 0 {
        out += &format!(
            " {old} rows are from before verdicts were recorded (their verdicts are not recorded)."
        );
    }
    out + "\n\n"
}

/// ρ_Q of a row, or "not recorded".
fn rho_text(r: &SweepRow) -> String {
    if r.reference_q_bound.is_finite() {
        format!("{:.3e}", r.reference_q_bound)
    } else {
        "not recorded".into()
    }
}

/// A model's name in legends and tables: a model file by its file name without the folder and
/// `.toml` (`../models/sis.toml` → `sis`), any other model as named.
pub fn model_label(m: &str) -> String {
    if m.ends_with(".toml") {
        m.rsplit('/')
            .next()
            .unwrap_or(m)
            .trim_end_matches(".toml")
            .to_string()
    } else {
        m.to_string()
    }
}

/// The distinct values, sorted.
fn distinct(v: impl IntoIterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = v.into_iter().filter(|x| x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    v.dedup_by(|a, b| a.to_bits() == b.to_bits());
    v
}

/// The models in the order of the rows.
fn models_of(rows: &[SweepRow]) -> Vec<String> {
    let mut v: Vec<String> = Vec::new();
    for r in rows {
        if !v.contains(&r.point.model) {
            v.push(r.point.model.clone());
        }
    }
    v
}

/// The learner's coordinates of a point besides its seed (κ, N_epi, its other settings): the
/// axes that change step 1 and the theorem's left side but neither step 2, step 3 nor ε' − ε.
fn learner_key(r: &SweepRow) -> String {
    let p = &r.point;
    format!(
        "{:?} {:?} {:?} {:?} {}",
        p.episodes, p.kappa, p.variant, p.settings, p.learner
    )
}

/// The problem's coordinates of a point: model, n, γ, noise, its amplitude and the ball's radius.
fn problem_key(r: &SweepRow) -> String {
    let p = &r.point;
    format!(
        "{} {} {} {} {:?} {:?}",
        p.model, p.n, p.gamma, p.noise, p.noise_amplitude, p.radius
    )
}

/// The rows of the ε_S × γ design: for each (model, γ, noise, amplitude), the rows of the learner
/// settings used at the most grid sizes n (ties: the larger N_epi), so that a block of rows
/// that varies N_epi or κ at one n does not enter the tables against n.
pub fn design_rows(rows: &[SweepRow]) -> Vec<&SweepRow> {
    type Cell = (String, u64, bool, Option<u64>, Option<u64>);
    let cell = |r: &SweepRow| -> Cell {
        (
            r.point.model.clone(),
            r.point.gamma.to_bits(),
            r.point.noise,
            r.point.noise_amplitude.map(f64::to_bits),
            r.point.radius.map(f64::to_bits),
        )
    };
    let mut ns: BTreeMap<(Cell, String), std::collections::BTreeSet<usize>> = BTreeMap::new();
    for r in rows {
        ns.entry((cell(r), learner_key(r)))
            .or_default()
            .insert(r.point.n);
    }
    let mut best: BTreeMap<Cell, (usize, usize, String)> = BTreeMap::new();
    for ((c, l), set) in &ns {
        let ep = rows
            .iter()
            .find(|r| &cell(r) == c && &learner_key(r) == l)
            .and_then(|r| r.point.episodes)
            .unwrap_or(0);
        let e = best.entry(c.clone()).or_insert((0, 0, l.clone()));
        if (set.len(), ep) > (e.0, e.1) {
            *e = (set.len(), ep, l.clone());
        }
    }
    rows.iter()
        .filter(|r| best.get(&cell(r)).is_some_and(|b| b.2 == learner_key(r)))
        .collect()
}

/// The deterministic product ∏_{t=a}^{b−1} (1 − (1−γ)(1+t)^(−κ)): the contraction of the
/// synchronous updates of Algorithm 1 from episode a to episode b (the second term of (11) is
/// the N_epi at which it reaches ε/Ṽ_max).
pub fn deterministic_product(gamma: f64, kappa: f64, a: usize, b: usize) -> f64 {
    (a..b)
        .map(|t| (1.0 - (1.0 - gamma) * (1.0 + t as f64).powf(-kappa)).ln())
        .sum::<f64>()
        .exp()
}

/// The best τ of Corollary 3's bound τε' + 2|Ã|e^(−τK_A) in closed form: τ* = ln(2|Ã|K_A/ε')/K_A
/// when 2|Ã|K_A > ε' (bound τ*ε' + ε'/K_A), else τ → 0 (bound → 2|Ã|).
pub fn corollary3_best(eps_prime: f64, k_a: f64, a: f64) -> (f64, f64) {
    if 2.0 * a * k_a > eps_prime {
        let t = (2.0 * a * k_a / eps_prime).ln() / k_a;
        (t, t * eps_prime + eps_prime / k_a)
    } else {
        (0.0, 2.0 * a)
    }
}

/// The largest ε' at which Corollary 3's bound is informative (below √2) for some τ:
/// sup over τ of (√2 − 2|Ã|e^(−τK_A))/τ, the τ where this is largest found by golden-section
/// search on log τ (the function of log τ is unimodal on the τ where it is positive).
pub fn corollary3_eps_needed(k_a: f64, a: f64) -> f64 {
    let h = |lt: f64| {
        let t = lt.exp();
        (std::f64::consts::SQRT_2 - 2.0 * a * (-t * k_a).exp()) / t
    };
    // positive only beyond τ₀ = ln(2|Ã|/√2)/K_A
    let t0 = (2.0 * a / std::f64::consts::SQRT_2).ln().max(1e-12) / k_a;
    let (mut lo, mut hi) = (t0.ln(), (t0 * 1e6).ln());
    let r = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..200 {
        let (m1, m2) = (hi - r * (hi - lo), lo + r * (hi - lo));
        if h(m1) < h(m2) {
            lo = m1;
        } else {
            hi = m2;
        }
    }
    h(0.5 * (lo + hi)).max(0.0)
}

/// |Ã| of a row, from its Corollary 3 bound at its smallest τ: bound = τε' + 2|Ã|e^(−τK_A)
/// (None where K_A is ∞ or no τ was checked).
fn n_feedbacks(r: &SweepRow) -> Option<f64> {
    if let (Some(p), Some(np)) = (r.pairs, r.point_grid_size()) {
        return Some((p / np as u64) as f64);
    }
    let k = r.k_a?;
    let l = r.corollary3.first()?;
    let a = (l.bound - l.tau * r.eps_prime) / (2.0 * (-l.tau * k).exp());
    a.is_finite().then(|| a.round())
}

impl SweepRow {
    /// |Š_n| of the row's grid (from the covering radius' grid: C(n + d − 1, d − 1)), where the
    /// number of states is known from the row's witness.
    fn point_grid_size(&self) -> Option<usize> {
        let d = self.witness.as_ref()?.mu.len();
        let n = self.point.n;
        let mut c: u128 = 1;
        for i in 1..d {
            c = c * (n + i) as u128 / i as u128;
        }
        Some(c as usize)
    }
}

/// A 95% interval's text, or "—".
fn ci_text(c: Option<[f64; 2]>) -> String {
    c.map_or("—".into(), |c| format!("[{:.3}, {:.3}]", c[0], c[1]))
}

/// "v (key)" for the row of the largest `f` among `rows`.
fn argmax<'a>(rows: &[&'a SweepRow], f: impl Fn(&SweepRow) -> f64) -> Option<&'a SweepRow> {
    rows.iter()
        .copied()
        .filter(|r| f(r).is_finite())
        .max_by(|a, b| f(a).total_cmp(&f(b)))
}

/// The series of ε against N_epi: rows that share every coordinate but N_epi (and the seed),
/// with at least three N_epi.
type RateKey = (
    String,
    usize,
    u64,
    u64,
    bool,
    Option<u64>,
    String,
    Option<u64>,
);

fn rate_series(rows: &[SweepRow]) -> BTreeMap<RateKey, Vec<&SweepRow>> {
    let mut m: BTreeMap<RateKey, Vec<&SweepRow>> = BTreeMap::new();
    for r in rows {
        let p = &r.point;
        m.entry((
            p.model.clone(),
            p.n,
            p.gamma.to_bits(),
            p.kappa.unwrap_or(f64::NAN).to_bits(),
            p.noise,
            p.noise_amplitude.map(f64::to_bits),
            settings_label(&p.settings),
            p.radius.map(f64::to_bits),
        ))
        .or_default()
        .push(r);
    }
    m.retain(|_, v| distinct(v.iter().map(|r| r.point.episodes.unwrap_or(0) as f64)).len() >= 3);
    m
}

fn rate_name(k: &RateKey) -> String {
    let mut s = format!(
        "{}, n = {}, γ = {}, κ = {}",
        model_label(&k.0),
        k.1,
        f64::from_bits(k.2),
        f64::from_bits(k.3)
    );
    if k.4 {
        s += ", noise";
        if let Some(a) = k.5 {
            s += &format!(" ×{}", f64::from_bits(a));
        }
    }
    if !k.6.is_empty() {
        s += &format!(", {}", k.6);
    }
    s
}

/// A point's other learner settings as `key = value, …` (strings without their quotes; empty
/// when there are none), for the reports' labels.
fn settings_label(settings: &BTreeMap<String, serde_json::Value>) -> String {
    settings
        .iter()
        .map(|(k, v)| match v {
            serde_json::Value::String(s) => format!("{k} = {s}"),
            other => format!("{k} = {other}"),
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// Per N_epi of a series: (N, the ε of each seed).
fn by_episodes(rs: &[&SweepRow]) -> Vec<(usize, Vec<(u64, f64)>)> {
    let mut m: BTreeMap<usize, Vec<(u64, f64)>> = BTreeMap::new();
    for r in rs {
        m.entry(r.point.episodes.unwrap_or(0))
            .or_default()
            .push((r.point.seed, r.eps));
    }
    m.into_iter().collect()
}

/// Whether the seeds of a group gave the learner the same bits (ε; the left side also depends on
/// the check's sample, which the seed draws).
fn same_bits(rs: &[&SweepRow]) -> bool {
    rs.windows(2)
        .all(|w| w[0].eps.to_bits() == w[1].eps.to_bits())
}

/// Everything the report computes that a sentence could state: generated once, used by report.md
/// and by the blocks of proofs/theorem2.md (T10) and proofs/corollary3.md (C6).
pub struct Claims {
    /// The summary paragraph of report.md and T10.
    pub theorem2: String,
    /// The Corollary 3 paragraph of report.md and C6.
    pub corollary3: String,
}

fn pct(x: f64) -> String {
    if x.is_finite() {
        format!("{:.0}%", 100.0 * x)
    } else {
        "—".into()
    }
}

/// The claims of the sweep, each sentence computed from `rows`.
pub fn claims(rows: &[SweepRow]) -> Claims {
    let mut rows = rows.to_vec();
    rows.sort_by(|a, b| a.key.cmp(&b.key));
    let rows = &rows[..];
    let models = models_of(rows);
    let mut t = String::new();
    if rows.is_empty() {
        return Claims {
            theorem2: "No finished points yet.".into(),
            corollary3: "No finished points yet.".into(),
        };
    }
    // ---- replication
    let problems: std::collections::BTreeSet<String> = rows.iter().map(problem_key).collect();
    let mut det: BTreeMap<String, Vec<&SweepRow>> = BTreeMap::new();
    for r in rows.iter().filter(|r| !r.point.noise) {
        det.entry(format!("{} {}", problem_key(r), learner_key(r)))
            .or_default()
            .push(r);
    }
    det.retain(|_, v| v.len() > 1);
    let det_same = det.values().filter(|v| same_bits(v)).count();
    t += &format!(
        "{} points, {} distinct problems (model, n, γ, noise{}: step 2, step 3 and ε' − ε depend on nothing else); the other axes (κ, N_epi, visits, seeds) vary the learner only. ",
        rows.len(),
        problems.len(),
        if rows.iter().any(|r| r.point.radius.is_some()) {
            ", its amplitude and the ball's radius"
        } else {
            " and its amplitude"
        }
    );
    if !det.is_empty() {
        t += &format!(
            "Without common noise the learner is deterministic: at {det_same} of {} groups of points that differ only in the seed, every seed gave the same ε to the bit, so each such group is one measurement of the learner (shown without an interval; the seed still draws the check's sample of μ, which moves the left side). ",
            det.len()
        );
    }
    // ---- the theorem
    t.push('\n');
    let inf: Vec<&SweepRow> = rows.iter().filter(|r| r.informative).collect();
    let holds = rows.iter().filter(|r| r.holds).count();
    let certified = rows
        .iter()
        .filter(|r| r.verdict == Some(Verdict::Certified))
        .count();
    t += &format!(
        "Theorem 2 held at {holds} of {} points (certified at {certified}); {} were informative (ε' below the trivial bound) and it held at {} of them. ",
        rows.len(),
        inf.len(),
        inf.iter().filter(|r| r.holds).count()
    );
    let share = |r: &SweepRow| r.share().unwrap_or(f64::NAN);
    t.push('\n');
    let cert_inf: Vec<&SweepRow> = inf
        .iter()
        .copied()
        .filter(|r| r.verdict == Some(Verdict::Certified))
        .collect();
    if let Some(tt) = argmax(&inf, |r| r.slack) {
        t += &format!(
            "The largest lhs/ε' over the informative points, {:.3}, is at {}, where the learner's own error is ε = {} of ε' = {}: the measured error uses {} of the ε_S part ε' − ε of the bound there. ",
            tt.slack,
            tt.key,
            e3(tt.eps),
            e3(tt.eps_prime),
            pct(share(tt))
        );
    }
    if let Some(m) = argmax(&cert_inf, share) {
        t += &format!(
            "Over the {} certified informative points the share (lhs − ε)/(ε' − ε) is at most {:.3} (at {}), median {:.3}",
            cert_inf.len(),
            share(m),
            m.key,
            median(cert_inf.iter().map(|r| share(r)))
        );
        let gs = distinct(cert_inf.iter().map(|r| r.point.gamma));
        let parts: Vec<String> = gs
            .iter()
            .map(|g| {
                format!(
                    "{:.3} at γ = {g}",
                    median(
                        cert_inf
                            .iter()
                            .filter(|r| r.point.gamma.to_bits() == g.to_bits())
                            .map(|r| share(r))
                    )
                )
            })
            .collect();
        t += &format!(" ({}). ", parts.join(", "));
    }
    let crit = inf
        .iter()
        .filter(|r| r.eps <= (r.eps_prime - r.eps) / 4.0)
        .count();
    t += &format!(
        "The learner's error is small enough for the ε_S term to be tested (ε ≤ (ε' − ε)/4) at {crit} of the {} informative points. ",
        inf.len()
    );
    // ---- steps against γ
    t.push('\n');
    let design = design_rows(rows);
    let t3 = |r: &SweepRow| r.step3_lhs / r.step3_bound;
    let t2 = |r: &SweepRow| r.step2_lhs / r.step2_bound;
    let gs_all = distinct(design.iter().map(|r| r.point.gamma));
    let per_gamma = |m: &str, f: &dyn Fn(&SweepRow) -> f64| -> Vec<f64> {
        gs_all
            .iter()
            .map(|g| {
                median(
                    design
                        .iter()
                        .filter(|r| r.point.model == m && r.point.gamma.to_bits() == g.to_bits())
                        .map(|r| f(r)),
                )
            })
            .collect()
    };
    let fmt_list = |v: &[f64]| v.iter().map(|x| fmt3(*x)).collect::<Vec<_>>().join(", ");
    if gs_all.len() > 1 {
        let gl = gs_all
            .iter()
            .map(|g| g.to_string())
            .collect::<Vec<_>>()
            .join(", ");
        let parts: Vec<String> = models
            .iter()
            .map(|m| format!("{} {}", model_label(m), fmt_list(&per_gamma(m, &t3))))
            .collect();
        t += &format!(
            "Step 3's median tightness (left side / bound) for γ = {gl}: {}. ",
            parts.join("; ")
        );
        let parts: Vec<String> = models
            .iter()
            .map(|m| format!("{} {}", model_label(m), fmt_list(&per_gamma(m, &t2))))
            .collect();
        t += &format!("Step 2's: {}. ", parts.join("; "));
    }
    let lphi_factor = median(rows.iter().map(|r| {
        r.step2_lhs
            / r.step2_bound_no_lphi
                .unwrap_or(r.step2_bound / (1.0 + r.l_phi))
    }));
    let emp: Vec<&SweepRow> = rows.iter().filter(|r| r.l_v_empirical.is_some()).collect();
    t += &format!(
        "Without the factor (1 + L_Φ) step 2's median tightness is {}",
        fmt3(lphi_factor)
    );
    if emp.is_empty() {
        t += " (the empirical L_V is not recorded in these rows). ";
    } else {
        t += &format!(
            ", and with the empirical L_V in place of the proof's {} (median L_V / L_V^emp = {}). ",
            fmt3(median(emp.iter().map(
                |r| r.step2_lhs / r.step2_bound_empirical_lv.unwrap_or(f64::NAN)
            ))),
            fmt3(median(
                emp.iter()
                    .map(|r| r.l_v / r.l_v_empirical.unwrap_or(f64::NAN))
            ))
        );
    }
    // ---- not decided
    t.push('\n');
    let undecided: Vec<&SweepRow> = rows
        .iter()
        .filter(|r| !r.steps_hold && !refutes(r))
        .collect();
    if !undecided.is_empty() {
        let measured_above = undecided
            .iter()
            .filter(|r| r.step3_lhs - 2.0 * r.reference_q_bound > r.step3_bound)
            .count();
        t += &format!(
            "At {} points a proof step fails but is not decided; step 3's left side there carries the reference's error twice (2ρ_Q): its certified lower bound is lhs − 4ρ_Q, and at {measured_above} of them the measurement itself, lhs − 2ρ_Q, exceeds the step's bound. ",
            undecided.len()
        );
    }
    let mut rho: Vec<String> = Vec::new();
    for g in &distinct(rows.iter().map(|r| r.point.gamma)) {
        let rg: Vec<&SweepRow> = rows
            .iter()
            .filter(|r| r.point.gamma.to_bits() == g.to_bits())
            .collect();
        if let Some(r) = argmax(&rg, |r| r.reference_q_bound) {
            rho.push(format!(
                "{} at γ = {g} ({})",
                e3(r.reference_q_bound),
                model_label(&r.point.model)
            ));
        }
    }
    if !rho.is_empty() {
        t += &format!(
            "The reference's error ρ_Q, largest over the models: {}. ",
            rho.join(", ")
        );
    }
    // ---- L_Φ with and without noise
    t.push('\n');
    let mut lp: Vec<String> = Vec::new();
    for m in &models {
        let v: Vec<String> = [false, true]
            .iter()
            .filter_map(|&nz| {
                rows.iter()
                    .find(|r| &r.point.model == m && r.point.noise == nz)
                    .map(|r| {
                        format!(
                            "{} {}",
                            fmt3(r.l_phi),
                            if nz { "with noise" } else { "without" }
                        )
                    })
            })
            .collect();
        lp.push(format!("{} {}", model_label(m), v.join(", ")));
    }
    t += &format!("L_Φ: {}. ", lp.join("; "));
    // ---- rates
    t.push('\n');
    t += &rate_claims(rows);
    // ---- the policy
    t.push('\n');
    let mm: Vec<f64> = rows.iter().filter_map(|r| r.policy_mismatch).collect();
    if !mm.is_empty() {
        let gaps: Vec<&SweepRow> = rows.iter().filter(|r| r.policy_gap.is_some()).collect();
        let pos = gaps
            .iter()
            .filter(|r| r.policy_gap_verdict == Some(crate::eval::GapVerdict::Positive))
            .count();
        t += &format!(
            "The learned greedy feedback differs from the exact one at a median {} of the grid points (at most {}); the policy gap V* − V^π is a median {} and measurably positive (above the reference's bound plus two standard errors) at {pos} of {} points. ",
            pct(median(mm.iter().copied())),
            pct(mm.iter().copied().fold(0.0, f64::max)),
            e3(median(gaps.iter().filter_map(|r| r.policy_gap))),
            gaps.len()
        );
    } else {
        t += "The policy's mismatch and gap are not recorded in these rows. ";
    }
    Claims {
        theorem2: bullets(&t),
        corollary3: corollary3_claims(rows),
    }
}

/// The paragraphs of `t` (one a line) as a Markdown list.
fn bullets(t: &str) -> String {
    t.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .map(|l| format!("- {l}"))
        .collect::<Vec<_>>()
        .join("\n")
}

/// Below this multiple of the trivial bound an ε is rounding noise (f64 sums of that scale), not
/// the product's contraction.
const ROUNDING: f64 = 1e-13;

/// The sentences on the rates of ε in N_epi.
fn rate_claims(rows: &[SweepRow]) -> String {
    let series = rate_series(rows);
    let mut t = String::new();
    // without noise: the deterministic product
    let mut ratios: Vec<f64> = Vec::new();
    let mut worst: Option<(f64, String)> = None;
    let mut rounding = 0;
    for (k, rs) in series.iter().filter(|(k, _)| !k.4) {
        let (g, kappa) = (f64::from_bits(k.2), f64::from_bits(k.3));
        let pts = by_episodes(rs);
        let floor = ROUNDING * rs[0].trivial_bound;
        for w in pts.windows(2) {
            let (a, b) = (w[0].0, w[1].0);
            if w[1].1[0].1.is_nan() || w[1].1[0].1 <= floor {
                rounding += 1;
                continue;
            }
            let meas = w[1].1[0].1 / w[0].1[0].1;
            let pred = deterministic_product(g, kappa, a, b);
            let q = meas / pred;
            if q.is_finite() {
                ratios.push(q);
                let dev = q.ln().abs();
                if worst.as_ref().is_none_or(|w| dev > w.0) {
                    worst = Some((dev, format!("{} from N = {a} to {b}", rate_name(k))));
                }
            }
        }
    }
    if !ratios.is_empty() {
        let lo = ratios.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = ratios.iter().copied().fold(0.0, f64::max);
        t += &format!(
            "Without noise ε follows the deterministic product ∏(1 − (1−γ)(1+t)^(−κ)) (the contraction behind the second term of (11)): over {} steps between successive N_epi the measured ratio of ε is {}–{} times the product's{}{}. ",
            ratios.len(),
            fmt3(lo),
            fmt3(hi),
            worst.map_or(String::new(), |w| format!(" (farthest: {})", w.1)),
            if rounding > 0 {
                format!("; {rounding} steps that end at rounding level (ε below {ROUNDING:e} times the trivial bound) are left out")
            } else {
                String::new()
            }
        );
    }
    // with noise: the last local slope against κ/2
    t.push('\n');
    let mut parts: Vec<String> = Vec::new();
    for (k, rs) in series.iter().filter(|(k, _)| k.4) {
        let slopes = local_slopes(rs);
        if let Some((a, b, s)) = slopes.last() {
            parts.push(format!(
                "{}: {} {} from N = {a} to {b} (κ/2 = {})",
                rate_name(k),
                fmt3(s.mean),
                ci_text(s.ci95),
                f64::from_bits(k.3) / 2.0
            ));
        }
    }
    if !parts.is_empty() {
        t += &format!(
            "With noise the local slope −Δlog ε/Δlog N_epi of the last step (mean and 95% interval over seeds): {}. ",
            parts.join("; ")
        );
    }
    t
}

/// The local slopes −Δlog ε/Δlog N between successive N_epi of a series, per seed, summarised
/// over the seeds: (N_a, N_b, summary).
fn local_slopes(rs: &[&SweepRow]) -> Vec<(usize, usize, crate::stats::Summary)> {
    let pts = by_episodes(rs);
    pts.windows(2)
        .map(|w| {
            let v: Vec<f64> = w[1]
                .1
                .iter()
                .filter_map(|(seed, e)| {
                    let e0 = w[0].1.iter().find(|x| x.0 == *seed)?.1;
                    let s = -(e / e0).ln() / (w[1].0 as f64 / w[0].0 as f64).ln();
                    s.is_finite().then_some(s)
                })
                .collect();
            (w[0].0, w[1].0, summarise(&v))
        })
        .collect()
}

/// The bias of a noisy series at N: the deterministic forgetting of the initial error,
/// ‖Q̌‖∞·∏_{t<N}(1 − (1−γ)(1+t)^(−κ)) (None where ‖Q̌‖∞ is not recorded).
fn bias(r: &SweepRow) -> Option<f64> {
    let (g, k) = (r.point.gamma, r.point.kappa?);
    Some(r.q_exact_sup? * deterministic_product(g, k, 0, r.point.episodes?))
}

/// Corollary 3's sentences: per model and γ, the best-τ bound and the ε' it would need.
fn corollary3_claims(rows: &[SweepRow]) -> String {
    let pairs: usize = rows.iter().map(|r| r.corollary3.len()).sum();
    let held: usize = rows
        .iter()
        .map(|r| r.corollary3.iter().filter(|l| l.holds).count())
        .sum();
    let inf: Vec<(&SweepRow, &super::TauRow)> = rows
        .iter()
        .flat_map(|r| {
            r.corollary3
                .iter()
                .filter(|l| l.informative)
                .map(move |l| (r, l))
        })
        .collect();
    let mut t = format!(
        "Corollary 3 held at {held} of {pairs} (point, τ) pairs; its bound τε' + 2|Ã|e^(−τK_A) was informative (below √2) at {} pairs",
        inf.len()
    );
    let inf_finite = inf.iter().filter(|(r, _)| r.k_a.is_some()).count();
    if !inf.is_empty() {
        let ms: Vec<String> = models_of(rows)
            .iter()
            .filter(|m| inf.iter().any(|(r, _)| &&r.point.model == m))
            .map(|m| model_label(m))
            .collect();
        t += &format!(
            " (on {}; {} of them where K_A is ∞, i.e. every feedback ties within the tolerance at every grid point and the second term vanishes)",
            ms.join(", "),
            inf.len() - inf_finite
        );
    }
    t += ".\n";
    let fin: Vec<&SweepRow> = rows.iter().filter(|r| r.k_a.is_some()).collect();
    if !fin.is_empty() {
        let best: Vec<f64> = fin
            .iter()
            .filter_map(|r| Some(corollary3_best(r.eps_prime, r.k_a?, n_feedbacks(r)?).1))
            .collect();
        let need: Vec<f64> = fin
            .iter()
            .filter_map(|r| Some(corollary3_eps_needed(r.k_a?, n_feedbacks(r)?)))
            .collect();
        t += &format!(
            "Where K_A is finite ({} points) the bound at its best τ (closed form) is at least {} (median {}); to be informative it would need ε' below a median {} (at most {}), against a median ε' of {}. ",
            fin.len(),
            fmt3(best.iter().copied().fold(f64::INFINITY, f64::min)),
            fmt3(median(best.iter().copied())),
            e3(median(need.iter().copied())),
            e3(need.iter().copied().fold(0.0, f64::max)),
            fmt3(median(fin.iter().map(|r| r.eps_prime)))
        );
        let mut parts: Vec<String> = Vec::new();
        for m in &models_of(rows) {
            let pts: Vec<(f64, f64)> = distinct(
                fin.iter()
                    .filter(|r| &r.point.model == m)
                    .map(|r| r.point.n as f64),
            )
            .iter()
            .map(|&n| {
                (
                    n,
                    median(
                        fin.iter()
                            .filter(|r| {
                                &r.point.model == m && (r.point.n as f64).to_bits() == n.to_bits()
                            })
                            .filter_map(|r| r.k_a),
                    ),
                )
            })
            .collect();
            if let Some(s) = loglog_slope(&pts) {
                let kn: Vec<f64> = pts.iter().map(|(n, k)| n * k).collect();
                parts.push(format!(
                    "{} {} (K_A·n from {} to {})",
                    model_label(m),
                    fmt3(s),
                    e3(kn.iter().copied().fold(f64::INFINITY, f64::min)),
                    e3(kn.iter().copied().fold(0.0, f64::max))
                ));
            }
        }
        if !parts.is_empty() {
            t += &format!(
                "\nThe fitted exponent of the median K_A in n (−1 would be K_A ∝ 1/n, C5): {}.",
                parts.join("; ")
            );
        }
    }
    bullets(&t)
}

/// The markers of a generated block in a page of proofs/.
pub fn block_markers(name: &str) -> (String, String) {
    (
        format!("<!-- generated from proofs/sweeps/theorem2/results.jsonl ({name}): begin -->"),
        format!("<!-- generated from proofs/sweeps/theorem2/results.jsonl ({name}): end -->"),
    )
}

/// Replaces the block `name` of `page` by `text` (None if the page has no such block).
pub fn replace_block(page: &str, name: &str, text: &str) -> Option<String> {
    let (b, e) = block_markers(name);
    let i = page.find(&b)? + b.len();
    let j = page[i..].find(&e)? + i;
    Some(format!("{}\n{}\n{}", &page[..i], text, &page[j..]))
}

/// A figure, its file and its caption.
struct Fig {
    file: String,
    caption: String,
}

/// Writes every output file of the report for `rows`: results.csv, results.json, report.md
/// (opening with the claims, every sentence computed from the numbers), claims.md (the same
/// claims, for the blocks of proofs/) and the SVG figures, each embedded with its caption.
pub fn write_report(dir: &Path, rows: &[SweepRow]) -> Result<()> {
    let mut rows = rows.to_vec();
    rows.sort_by(|a, b| a.key.cmp(&b.key));
    write_csv(dir, &rows)?;
    write(
        &dir.join("results.json"),
        &serde_json::to_string_pretty(&rows).expect("rows serialise"),
    )?;
    if rows.is_empty() {
        return write(
            &dir.join("report.md"),
            "# Sweep report\n\nNo finished points yet.\n",
        );
    }
    // a robust point (a radius, proofs/robust.md R9) is its own problem in every table and
    // sentence below: its model is labelled with the radius (the CSV and JSON above keep the fields)
    for r in rows.iter_mut() {
        if let Some(m) = r.point.radius {
            r.point.model = format!("{} (radius {m})", model_label(&r.point.model));
        }
    }
    let c = claims(&rows);
    write(
        &dir.join("claims.md"),
        &format!(
            "{}\n{}\n{}\n\n{}\n{}\n{}\n",
            block_markers("T10").0,
            c.theorem2,
            block_markers("T10").1,
            block_markers("C6").0,
            c.corollary3,
            block_markers("C6").1
        ),
    )?;
    let models = models_of(&rows);
    let seeds: std::collections::BTreeSet<u64> = rows.iter().map(|r| r.point.seed).collect();
    let n_pts = rows.len();
    let holds = rows.iter().filter(|r| r.holds).count();
    let inf: Vec<&SweepRow> = rows.iter().filter(|r| r.informative).collect();
    let steps_hold = rows.iter().filter(|r| r.steps_hold).count();
    // the time: the span of the finish times and the sum of the points' times
    let stamped: Vec<&SweepRow> = rows.iter().filter(|r| r.finished_at > 0.0).collect();
    let wall = if stamped.is_empty() {
        None
    } else {
        let end = stamped.iter().map(|r| r.finished_at).fold(0.0, f64::max);
        let begin = stamped
            .iter()
            .map(|r| r.finished_at - r.seconds)
            .fold(f64::INFINITY, f64::min);
        Some(end - begin)
    };
    let threads = rows.iter().map(|r| r.threads).max().unwrap_or(0);
    let point_seconds: f64 = rows.iter().map(|r| r.seconds).sum();
    let mut md =
        String::from("# Theorem 2 and Corollary 3 across ε_S, γ, κ, N_epi and common noise\n\n");
    // the first line: counts the tests read
    let refuted = rows.iter().filter(|r| refutes(r)).count();
    md += &format!(
        "{n_pts} points on {} ({} seed{} each){}. Theorem 2 held at {holds} of {n_pts} points; {} were informative (ε' below the trivial bound (max f̃ − min f̃)/(1 − γ), so the check could have failed) and it held at {} of them. Every proof step held at {steps_hold} of {n_pts} points; a step is refuted at {refuted}. The fitted power laws ε ∝ N_epi^(−r) are in the rates section, against the deterministic product of (11) without noise and κ/2 with noise.\n\n",
        models.iter().map(|m| model_label(m)).collect::<Vec<_>>().join(", "),
        seeds.len(),
        if seeds.len() == 1 { "" } else { "s" },
        match wall {
            Some(w) => format!(
                ", run over {:.1} minutes of wall time from the first point's start to the last point's end, on {threads} core{} ({:.0} s of point time)",
                w / 60.0,
                if threads == 1 { "" } else { "s" },
                point_seconds
            ),
            None => String::new(),
        },
        inf.len(),
        inf.iter().filter(|r| r.holds).count(),
    );
    md += &format!("## What the numbers say\n\n{}\n\n", c.theorem2);
    md += &verdict_summary(&rows);
    let mut figs: Vec<Fig> = Vec::new();
    md += &per_model_table(&rows, &models);
    md += &regime_maps(&rows, &models);
    md += &steps_tables(&rows, &models);
    figs.extend(step_figures(dir, &rows, &models)?);
    figs.extend(share_figures(dir, &rows, &models)?);
    for f in figs.drain(..) {
        md += &format!("![{}]({})\n\n*{}*\n\n", f.file, f.file, f.caption);
    }
    md += &policy_table(&rows, &models);
    md += &rates_section(&rows);
    md += &visits_section(&rows);
    figs.extend(rate_figures(dir, &rows)?);
    for f in figs.drain(..) {
        md += &format!("![{}]({})\n\n*{}*\n\n", f.file, f.file, f.caption);
    }
    md += &format!("## Corollary 3\n\n{}\n\n", c.corollary3);
    md += &corollary3_tables(&rows, &models);
    md += &failures(&rows);
    md += "Every point is in results.jsonl (the source, one JSON object a line) and results.csv (for reading; `informative` marked); results.json is the same rows as one JSON array; claims.md holds the generated paragraphs that proofs/theorem2.md T10 and proofs/corollary3.md C6 embed.\n";
    write(&dir.join("report.md"), &md)
}

fn write_csv(dir: &Path, rows: &[SweepRow]) -> Result<()> {
    // CSV: a value not computed (NaN, null) is an empty cell
    let num = |x: f64| {
        if x.is_finite() {
            x.to_string()
        } else {
            String::new()
        }
    };
    let opt = |x: Option<f64>| x.map_or(String::new(), num);
    let word = |v: Option<Verdict>| v.map_or(String::new(), |v| format!("{v:?}").to_lowercase());
    let mut csv = String::new();
    for (k, r) in rows.iter().enumerate() {
        let p = &r.point;
        let (v2, v3) = step_verdicts(r);
        let cols: Vec<(&str, String)> = vec![
            ("model", p.model.clone()),
            ("n", p.n.to_string()),
            ("gamma", p.gamma.to_string()),
            ("kappa", p.kappa.map_or(String::new(), |k| k.to_string())),
            (
                "episodes",
                p.episodes.map_or(String::new(), |e| e.to_string()),
            ),
            ("noise", p.noise.to_string()),
            ("seed", p.seed.to_string()),
            (
                "variant",
                p.variant.map_or(String::new(), |v| format!("{v:?}")),
            ),
            ("eps_s", num(r.eps_s)),
            ("eps", num(r.eps)),
            ("eps_prime", num(r.eps_prime)),
            ("lhs", num(r.lhs)),
            ("lhs_lower", opt(r.lhs_lower)),
            ("lhs_upper", opt(r.lhs_upper)),
            ("verdict", word(r.verdict)),
            ("holds", r.holds.to_string()),
            ("slack", num(r.slack)),
            ("informative", r.informative.to_string()),
            ("trivial_bound", num(r.trivial_bound)),
            ("reference_q_bound", num(r.reference_q_bound)),
            ("step1_lhs", num(r.step1_lhs)),
            ("step1_bound", num(r.step1_bound)),
            ("step2_lhs", num(r.step2_lhs)),
            ("step2_bound", num(r.step2_bound)),
            ("step2_verdict", word(Some(v2))),
            ("step3_lhs", num(r.step3_lhs)),
            ("step3_lhs_lower", opt(r.step3_lhs_lower)),
            ("step3_lhs_upper", opt(r.step3_lhs_upper)),
            ("step3_bound", num(r.step3_bound)),
            ("step3_verdict", word(Some(v3))),
            ("steps_hold", r.steps_hold.to_string()),
            ("all_certified", r.all_certified.to_string()),
            ("l_v", num(r.l_v)),
            ("l_v_label", r.l_v_label.clone()),
            ("l_phi", num(r.l_phi)),
            ("l_f", num(r.l_f)),
            ("k_a", r.k_a.map_or("inf".to_string(), |k| k.to_string())),
            ("corollary3_holds", r.corollary3_holds.to_string()),
            ("corollary3_max_slack", num(r.corollary3_max_slack)),
            (
                "corollary3_informative",
                r.corollary3_informative.to_string(),
            ),
            ("updates_per_second", num(r.updates_per_second)),
            ("seconds", num(r.seconds)),
            // added with the rows' format 2 (empty in rows from before, where not derivable)
            ("eps_s_share", opt(r.share())),
            ("policy_mismatch", opt(r.policy_mismatch)),
            ("policy_gap", opt(r.policy_gap)),
            ("policy_gap_std_error", opt(r.policy_gap_std_error)),
            (
                "policy_gap_reference_bound",
                opt(r.policy_gap_reference_bound),
            ),
            (
                "policy_gap_verdict",
                r.policy_gap_verdict
                    .map_or(String::new(), |v| format!("{v:?}").to_lowercase()),
            ),
            ("l_v_empirical", opt(r.l_v_empirical)),
            ("step2_bound_no_lphi", opt(r.step2_bound_no_lphi)),
            ("step2_bound_empirical_lv", opt(r.step2_bound_empirical_lv)),
            ("q_exact_sup", opt(r.q_exact_sup)),
            (
                "covering_time",
                r.covering_time.map_or(String::new(), |c| c.to_string()),
            ),
            ("pairs", r.pairs.map_or(String::new(), |c| c.to_string())),
            (
                "noise_amplitude",
                p.noise_amplitude.map_or(String::new(), |a| a.to_string()),
            ),
            ("radius", p.radius.map_or(String::new(), |r| r.to_string())),
            (
                "settings",
                if p.settings.is_empty() {
                    String::new()
                } else {
                    format!(
                        "\"{}\"",
                        serde_json::to_string(&p.settings)
                            .unwrap_or_default()
                            .replace('"', "'")
                    )
                },
            ),
        ];
        if k == 0 {
            csv += &cols.iter().map(|c| c.0).collect::<Vec<_>>().join(",");
            csv += "\n";
        }
        csv += &cols.into_iter().map(|c| c.1).collect::<Vec<_>>().join(",");
        csv += "\n";
    }
    write(&dir.join("results.csv"), &csv)
}

fn per_model_table(rows: &[SweepRow], models: &[String]) -> String {
    let mut md = String::from("## Per model\n\nL_Φ is the model's bound with and without the common noise (the noise changes Φ, hence L_Φ, L_V and ε').\n\n| model | points | informative | holds | holds (informative) | max lhs/ε' (informative) | median lhs/ε' (informative) | L_Φ without noise | L_Φ with noise | L_f̃ | L_V estimated at |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n");
    for m in models {
        let rs: Vec<&SweepRow> = rows.iter().filter(|r| &r.point.model == m).collect();
        let ri: Vec<&&SweepRow> = rs.iter().filter(|r| r.informative).collect();
        let lphi = |nz: bool| {
            rs.iter()
                .find(|r| r.point.noise == nz)
                .map_or("—".into(), |r| fmt3(r.l_phi))
        };
        md += &format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
            model_label(m),
            rs.len(),
            ri.len(),
            rs.iter().filter(|r| r.holds).count(),
            ri.iter().filter(|r| r.holds).count(),
            fmt3(ri.iter().map(|r| r.slack).fold(f64::NAN, f64::max)),
            fmt3(median(ri.iter().map(|r| r.slack))),
            lphi(false),
            lphi(true),
            fmt3(rs[0].l_f),
            rs.iter().filter(|r| r.l_v_label != "certified").count()
        );
    }
    md + "\n"
}

/// The regime map per model and noise: γ × n, each cell the median share (lhs − ε)/(ε' − ε) over
/// the seeds where the point is informative, "—" where it is not; a star where the learner's
/// error is too large for the ε_S term to be tested (ε > (ε' − ε)/4).
fn regime_maps(rows: &[SweepRow], models: &[String]) -> String {
    let design = design_rows(rows);
    let mut md = String::from("## Regime map: where the ε_S term is tested\n\nPer model, γ × n on the design's rows (the learner settings used at the most n for each γ): each cell is the median over seeds of the share (lhs − ε)/(ε' − ε) of the ε_S part of the bound that the measured error uses; — where the point is not informative (ε' at or above the trivial bound); * where the learner's own error is too large for the term to be tested (median ε > (ε' − ε)/4); N_epi is the design's at that γ.\n\n");
    for m in models {
        for nz in [false, true] {
            let rs: Vec<&&SweepRow> = design
                .iter()
                .filter(|r| &r.point.model == m && r.point.noise == nz)
                .collect();
            if rs.is_empty() {
                continue;
            }
            let ns = distinct(rs.iter().map(|r| r.point.n as f64));
            let gs = distinct(rs.iter().map(|r| r.point.gamma));
            md += &format!(
                "**{}, {}**\n\n| γ | N_epi | {} |\n| --- | --- |{}\n",
                model_label(m),
                if nz { "with noise" } else { "without noise" },
                ns.iter()
                    .map(|n| format!("n = {n}"))
                    .collect::<Vec<_>>()
                    .join(" | "),
                " --- |".repeat(ns.len())
            );
            for g in &gs {
                let rg: Vec<&&&SweepRow> = rs
                    .iter()
                    .filter(|r| r.point.gamma.to_bits() == g.to_bits())
                    .collect();
                let eps: Vec<String> =
                    distinct(rg.iter().filter_map(|r| r.point.episodes.map(|e| e as f64)))
                        .iter()
                        .map(|e| e.to_string())
                        .collect();
                let cells: Vec<String> = ns
                    .iter()
                    .map(|&n| {
                        let c: Vec<&&&&SweepRow> = rg
                            .iter()
                            .filter(|r| (r.point.n as f64).to_bits() == n.to_bits())
                            .collect();
                        if c.is_empty() {
                            return String::new();
                        }
                        if !c.iter().any(|r| r.informative) {
                            return "—".into();
                        }
                        let sh = median(c.iter().filter_map(|r| r.share()));
                        let eps = median(c.iter().map(|r| r.eps));
                        let part = median(c.iter().map(|r| r.eps_prime - r.eps));
                        format!("{}{}", fmt3(sh), if eps > part / 4.0 { " *" } else { "" })
                    })
                    .collect();
                md += &format!("| {g} | {} | {} |\n", eps.join(", "), cells.join(" | "));
            }
            md += "\n";
        }
    }
    md
}

/// Each step's measured left side against its bound, per model and γ (the design's rows): the
/// medians, and step 2's tightness against its bound, against the bound without (1 + L_Φ) and
/// against the bound with the empirical L_V.
fn steps_tables(rows: &[SweepRow], models: &[String]) -> String {
    let design = design_rows(rows);
    let mut md = String::from("## Each step of the proof against its bound, across γ\n\nMedians over the design's rows (all n, noise and seeds) of each model and γ. Step 1 is the learner's ε (its bound in the theorem is ε itself); step 2 is ‖Q̌ − Q‖ on Š against γ/(1−γ)·L_V(1+L_Φ)ε_S, also against the sharper γ/(1−γ)·L_V·ε_S (without the factor (1 + L_Φ)) and against the bound with the empirical L_V (finite differences of the reference V*, a lower estimate) in place of the proof's; step 3 is |Q(Proj μ) − Q(μ)| against (L_f̃ + γL_V L_Φ)ε_S. A tightness is left side / bound.\n\n| model | γ | points | ε | ε' − ε | step 2 lhs | step 2 bound | tightness | without (1+L_Φ) | with L_V^emp | L_V | L_V^emp | step 3 lhs | step 3 bound | tightness | ρ_Q |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n");
    for m in models {
        let rs: Vec<&&SweepRow> = design.iter().filter(|r| &r.point.model == m).collect();
        for g in &distinct(rs.iter().map(|r| r.point.gamma)) {
            let rg: Vec<&&&SweepRow> = rs
                .iter()
                .filter(|r| r.point.gamma.to_bits() == g.to_bits())
                .collect();
            let med = |f: &dyn Fn(&SweepRow) -> f64| median(rg.iter().map(|r| f(r)));
            md += &format!(
                "| {} | {g} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
                model_label(m),
                rg.len(),
                e3(med(&|r| r.eps)),
                e3(med(&|r| r.eps_prime - r.eps)),
                e3(med(&|r| r.step2_lhs)),
                e3(med(&|r| r.step2_bound)),
                fmt3(med(&|r| r.step2_lhs / r.step2_bound)),
                fmt3(med(&|r| r.step2_lhs
                    / r.step2_bound_no_lphi.unwrap_or(r.step2_bound / (1.0 + r.l_phi)))),
                fmt3(med(&|r| r.step2_lhs / r.step2_bound_empirical_lv.unwrap_or(f64::NAN))),
                fmt3(med(&|r| r.l_v)),
                fmt3(med(&|r| r.l_v_empirical.unwrap_or(f64::NAN))),
                e3(med(&|r| r.step3_lhs)),
                e3(med(&|r| r.step3_bound)),
                fmt3(med(&|r| r.step3_lhs / r.step3_bound)),
                e3(med(&|r| r.reference_q_bound)),
            );
        }
    }
    md + "\n"
}

/// A figure's series of (x, median, min, max) over seeds.
fn over_seeds(
    rows: &[&SweepRow],
    x: impl Fn(&SweepRow) -> f64,
    y: impl Fn(&SweepRow) -> f64,
) -> Vec<(f64, f64, f64, f64)> {
    let mut m: BTreeMap<u64, Vec<f64>> = BTreeMap::new();
    for r in rows {
        m.entry(x(r).to_bits()).or_default().push(y(r));
    }
    m.into_iter()
        .map(|(k, v)| {
            let fin: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
            let lo = fin.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = fin.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            (f64::from_bits(k), median(fin.iter().copied()), lo, hi)
        })
        .collect()
}

/// A series; intervals only where the seeds differ (a deterministic point has none).
fn seeded(name: String, pts: &[(f64, f64, f64, f64)], dashed: bool, markers: bool) -> Series {
    Series {
        name,
        points: pts.iter().map(|p| (p.0, p.1)).collect(),
        intervals: pts
            .iter()
            .filter(|p| p.3 > p.2)
            .map(|p| (p.0, p.2, p.3))
            .collect(),
        markers,
        dashed,
        colour: None,
    }
}

fn gamma_slug(g: f64) -> String {
    g.to_string().replace('.', "")
}

/// Per model and γ: each step's left side and its bound against ε_S (one figure each).
fn step_figures(dir: &Path, rows: &[SweepRow], models: &[String]) -> Result<Vec<Fig>> {
    let design = design_rows(rows);
    let mut out = Vec::new();
    for m in models {
        let rm: Vec<&SweepRow> = design
            .iter()
            .copied()
            .filter(|r| &r.point.model == m)
            .collect();
        // without noise where the model has such rows (deterministic), else with
        let nz = !rm.iter().any(|r| !r.point.noise);
        for g in &distinct(rm.iter().map(|r| r.point.gamma)) {
            let rs: Vec<&SweepRow> = rm
                .iter()
                .copied()
                .filter(|r| r.point.gamma.to_bits() == g.to_bits() && r.point.noise == nz)
                .collect();
            if distinct(rs.iter().map(|r| r.eps_s)).len() < 2 {
                continue;
            }
            let x = |r: &SweepRow| r.eps_s;
            let file = format!("steps_{}_g{}.svg", slug(m), gamma_slug(*g));
            let ep = distinct(rs.iter().filter_map(|r| r.point.episodes.map(|e| e as f64)));
            loglog(
                &dir.join(&file),
                &format!(
                    "Theorem 2 on {} at γ = {g}{}: each step's left side (solid) and bound (dashed) against ε_S",
                    model_label(m),
                    if nz { " with noise" } else { "" }
                ),
                "covering radius ε_S",
                "sup over μ, ã (units of reward)",
                vec![
                    seeded("theorem: lhs".into(), &over_seeds(&rs, x, |r| r.lhs), false, true),
                    seeded("theorem: ε'".into(), &over_seeds(&rs, x, |r| r.eps_prime), true, false),
                    seeded("step 1: ε = ‖Q̌_N − Q̌‖".into(), &over_seeds(&rs, x, |r| r.eps), false, true),
                    seeded("step 2: ‖Q̌ − Q‖ on Š".into(), &over_seeds(&rs, x, |r| r.step2_lhs), false, true),
                    seeded("step 2: bound".into(), &over_seeds(&rs, x, |r| r.step2_bound), true, false),
                    seeded(
                        "step 2: bound without (1 + L_Φ)".into(),
                        &over_seeds(&rs, x, |r| {
                            r.step2_bound_no_lphi.unwrap_or(r.step2_bound / (1.0 + r.l_phi))
                        }),
                        true,
                        false,
                    ),
                    seeded("step 3: |Q(Proj μ) − Q(μ)|".into(), &over_seeds(&rs, x, |r| r.step3_lhs), false, true),
                    seeded("step 3: bound".into(), &over_seeds(&rs, x, |r| r.step3_bound), true, false),
                    seeded("trivial bound".into(), &over_seeds(&rs, x, |r| r.trivial_bound), true, false),
                ],
            )?;
            out.push(Fig {
                file,
                caption: format!(
                    "{} at γ = {g}, {}, N_epi = {}: markers are the median over the {} seed(s) of each n; bars (where the seeds differ) span the seeds' minimum to maximum; dashed lines are bounds, evaluated at the same points (no markers: not measurements). The measured left sides include the reference's error (step 2 once, step 3 twice: ρ_Q = {} here, median).",
                    model_label(m),
                    if nz { "with common noise" } else { "without common noise" },
                    ep.iter().map(|e| e.to_string()).collect::<Vec<_>>().join(", "),
                    distinct(rs.iter().map(|r| r.point.seed as f64)).len(),
                    e3(median(rs.iter().map(|r| r.reference_q_bound)))
                ),
            });
        }
    }
    Ok(out)
}

/// Per model: the share (lhs − ε)/(ε' − ε) against ε_S, one series per γ and noise.
fn share_figures(dir: &Path, rows: &[SweepRow], models: &[String]) -> Result<Vec<Fig>> {
    let design = design_rows(rows);
    let mut out = Vec::new();
    for m in models {
        let rm: Vec<&SweepRow> = design
            .iter()
            .copied()
            .filter(|r| &r.point.model == m && r.informative)
            .collect();
        let mut series = Vec::new();
        for nz in [false, true] {
            for g in &distinct(rm.iter().map(|r| r.point.gamma)) {
                let rs: Vec<&SweepRow> = rm
                    .iter()
                    .copied()
                    .filter(|r| r.point.gamma.to_bits() == g.to_bits() && r.point.noise == nz)
                    .collect();
                if rs.len() < 2 {
                    continue;
                }
                series.push(seeded(
                    format!("γ = {g}{}", if nz { ", noise" } else { "" }),
                    &over_seeds(&rs, |r| r.eps_s, |r| r.share().unwrap_or(f64::NAN)),
                    nz,
                    true,
                ));
            }
        }
        if series.is_empty() {
            continue;
        }
        let file = format!("share_{}.svg", slug(m));
        loglog(
            &dir.join(&file),
            &format!(
                "{}: share of the ε_S part of the bound used, (lhs − ε)/(ε' − ε), against ε_S",
                model_label(m)
            ),
            "covering radius ε_S",
            "(lhs − ε)/(ε' − ε)",
            series,
        )?;
        out.push(Fig {
            file,
            caption: format!(
                "{}: informative points of the design only; one series per γ, solid without and dashed with common noise; markers are the median over seeds, bars (where the seeds differ) their minimum to maximum. A share near 1 would mean the ε_S term of Theorem 2 is attained.",
                model_label(m)
            ),
        });
    }
    Ok(out)
}

fn policy_table(rows: &[SweepRow], models: &[String]) -> String {
    if !rows.iter().any(|r| r.policy_mismatch.is_some()) {
        return "## The learned policy\n\nNot recorded in these rows (rows of format 1).\n\n"
            .into();
    }
    let design = design_rows(rows);
    let mut md = String::from("## The learned policy\n\nPer model and γ (the design's rows): the fraction of grid points where the learned greedy feedback is not a maximiser of the exact Q̌ (median and maximum over the rows), and the policy gap V* − V^π of the greedy policy on the true dynamics (the harness's definition: the mean over the gap sample, its Monte-Carlo standard error, the reference's bound; a gap is positive when above the bound plus two standard errors).\n\n| model | γ | points | mismatch (median) | mismatch (max) | gap (median) | its SE (median) | reference bound (median) | positive |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- |\n");
    for m in models {
        let rs: Vec<&&SweepRow> = design.iter().filter(|r| &r.point.model == m).collect();
        for g in &distinct(rs.iter().map(|r| r.point.gamma)) {
            let rg: Vec<&&&SweepRow> = rs
                .iter()
                .filter(|r| r.point.gamma.to_bits() == g.to_bits())
                .collect();
            md += &format!(
                "| {} | {g} | {} | {} | {} | {} | {} | {} | {} |\n",
                model_label(m),
                rg.len(),
                fmt3(median(rg.iter().filter_map(|r| r.policy_mismatch))),
                fmt3(
                    rg.iter()
                        .filter_map(|r| r.policy_mismatch)
                        .fold(f64::NAN, f64::max)
                ),
                e3(median(rg.iter().filter_map(|r| r.policy_gap))),
                e3(median(rg.iter().filter_map(|r| r.policy_gap_std_error))),
                e3(median(
                    rg.iter().filter_map(|r| r.policy_gap_reference_bound)
                )),
                rg.iter()
                    .filter(|r| r.policy_gap_verdict == Some(crate::eval::GapVerdict::Positive))
                    .count()
            );
        }
    }
    md + "\n"
}

/// The trajectory rows against exploring starts at the same point: the covering time of (A4) in
/// episodes (updates until every pair was visited / |Š|·|Ã|) and ε.
fn visits_section(rows: &[SweepRow]) -> String {
    let traj: Vec<&SweepRow> = rows
        .iter()
        .filter(|r| r.point.settings.get("visit").and_then(|v| v.as_str()) == Some("trajectory"))
        .collect();
    if traj.is_empty() {
        return String::new();
    }
    let mut md = String::from("## Trajectory visits against exploring starts

One ε-greedy trajectory (restarted every `restart` steps at a uniform grid point) makes the same number of updates as exploring starts but visits the pairs unevenly, so the covering time T_cov of (A4) is more than one episode; (11) grows with it. Medians over seeds; T_cov in episodes of |Š|·|Ã| updates (— where some pair was never visited).

| model | n | γ | κ | noise | N_epi | T_cov (episodes) | ε, trajectory | ε, exploring starts |
| --- | --- | --- | --- | --- | --- | --- | --- | --- |
");
    let mut cells: BTreeMap<String, Vec<&SweepRow>> = BTreeMap::new();
    for r in &traj {
        cells
            .entry(format!("{} {:?}", problem_key(r), r.point.episodes))
            .or_default()
            .push(r);
    }
    for rs in cells.values() {
        let p = &rs[0].point;
        let es: Vec<&SweepRow> = rows
            .iter()
            .filter(|r| {
                r.point.settings.is_empty()
                    && problem_key(r) == problem_key(rs[0])
                    && r.point.kappa == p.kappa
                    && r.point.episodes == p.episodes
            })
            .collect();
        let tcov = median(
            rs.iter()
                .filter_map(|r| Some(r.covering_time? as f64 / r.pairs? as f64)),
        );
        md += &format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
            model_label(&p.model),
            p.n,
            p.gamma,
            p.kappa.map_or("—".into(), |k| k.to_string()),
            p.noise,
            p.episodes.map_or("—".into(), |e| e.to_string()),
            fmt3(tcov),
            e3(median(rs.iter().map(|r| r.eps))),
            e3(median(es.iter().map(|r| r.eps)))
        );
    }
    md + "\n"
}

fn rates_section(rows: &[SweepRow]) -> String {
    let series = rate_series(rows);
    let mut md = String::from("## ε against N_epi\n\n");
    if series.is_empty() {
        return md + "No series with three or more N_epi.\n\n";
    }
    md += &rate_claims(rows);
    md += "\n\n";
    // without noise: measured against the product
    let det: Vec<(&RateKey, &Vec<&SweepRow>)> = series.iter().filter(|(k, _)| !k.4).collect();
    if !det.is_empty() {
        md += "**Without noise** (deterministic: one value per N_epi whatever the seed; the prediction is ε at the first N_epi times the product ∏_{t=N₀}^{N−1}(1 − (1−γ)(1+t)^(−κ))).\n\n| series | N_epi | ε | predicted | measured / predicted | seeds agree to the bit |\n| --- | --- | --- | --- | --- | --- |\n";
        for (k, rs) in &det {
            let (g, kappa) = (f64::from_bits(k.2), f64::from_bits(k.3));
            let pts = by_episodes(rs);
            let (n0, e0) = (pts[0].0, pts[0].1[0].1);
            for (n, es) in &pts {
                let pred = e0 * deterministic_product(g, kappa, n0, *n);
                let same = es.windows(2).all(|w| w[0].1.to_bits() == w[1].1.to_bits());
                let at_rounding = es[0].1.is_nan() || es[0].1 <= ROUNDING * rs[0].trivial_bound;
                md += &format!(
                    "| {} | {n} | {} | {} | {} | {} |\n",
                    rate_name(k),
                    e3(es[0].1),
                    e3(pred),
                    if at_rounding {
                        "— (ε at rounding level)".to_string()
                    } else {
                        fmt3(es[0].1 / pred)
                    },
                    if same { "yes" } else { "no" }
                );
            }
        }
        md += "\n";
    }
    let noisy: Vec<(&RateKey, &Vec<&SweepRow>)> = series.iter().filter(|(k, _)| k.4).collect();
    if !noisy.is_empty() {
        md += "**With noise**: the local slope −Δlog ε/Δlog N_epi between successive N_epi (per seed; mean and 95% Student-t interval over the seeds), beside κ/2 (the first term of (11): N ∝ ε^(−2/κ)); the fitted exponent only over the N_epi where the variance term dominates, i.e. where the deterministic forgetting of the initial error ‖Q̌‖∞·∏_{t<N}(1 − (1−γ)(1+t)^(−κ)) is below a quarter of the measured ε (not fitted where fewer than two such N_epi, or where ‖Q̌‖∞ is not recorded).\n\n| series | from N_epi | to N_epi | seeds | local slope (mean) | 95% interval | κ/2 |\n| --- | --- | --- | --- | --- | --- | --- |\n";
        let mut fits = String::new();
        for (k, rs) in &noisy {
            for (a, b, s) in local_slopes(rs) {
                md += &format!(
                    "| {} | {a} | {b} | {} | {} | {} | {} |\n",
                    rate_name(k),
                    s.n,
                    fmt3(s.mean),
                    ci_text(s.ci95),
                    f64::from_bits(k.3) / 2.0
                );
            }
            // the fit over the variance-dominated N_epi, per seed
            let var: Vec<&&SweepRow> = rs
                .iter()
                .filter(|r| bias(r).is_some_and(|b| b <= r.eps / 4.0))
                .collect();
            let ns = distinct(var.iter().map(|r| r.point.episodes.unwrap_or(0) as f64));
            let fitted = if ns.len() >= 2 {
                let v: Vec<f64> = distinct(var.iter().map(|r| r.point.seed as f64))
                    .iter()
                    .filter_map(|&sd| {
                        let pts: Vec<(f64, f64)> = var
                            .iter()
                            .filter(|r| (r.point.seed as f64).to_bits() == sd.to_bits())
                            .map(|r| (r.point.episodes.unwrap_or(0) as f64, r.eps))
                            .collect();
                        loglog_slope(&pts).map(|s| -s)
                    })
                    .collect();
                let s = summarise(&v);
                format!(
                    "{} {} over N_epi {}",
                    fmt3(s.mean),
                    ci_text(s.ci95),
                    ns.iter()
                        .map(|n| n.to_string())
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            } else if rs.iter().all(|r| r.q_exact_sup.is_none()) {
                "not fitted (‖Q̌‖∞ not recorded in these rows)".into()
            } else {
                format!(
                    "not fitted ({} N_epi where the variance term dominates)",
                    ns.len()
                )
            };
            fits += &format!(
                "| {} | {fitted} | {} |\n",
                rate_name(k),
                f64::from_bits(k.3) / 2.0
            );
        }
        md += "\n| series | fitted exponent r in ε ∝ N_epi^(−r), variance-dominated range | κ/2 |\n| --- | --- | --- |\n";
        md += &fits;
        md += "\n";
    }
    md
}

/// Per model: ε against N_epi without noise (the measured points and the deterministic product)
/// and with noise (median and range over seeds, with the slope κ/2 drawn through the last point).
fn rate_figures(dir: &Path, rows: &[SweepRow]) -> Result<Vec<Fig>> {
    let series = rate_series(rows);
    let mut out = Vec::new();
    let models: Vec<String> = {
        let mut v: Vec<String> = series.keys().map(|k| k.0.clone()).collect();
        v.dedup();
        v
    };
    for m in &models {
        for nz in [false, true] {
            let ks: Vec<(&RateKey, &Vec<&SweepRow>)> = series
                .iter()
                .filter(|(k, _)| &k.0 == m && k.4 == nz)
                .collect();
            if ks.is_empty() {
                continue;
            }
            let mut fig: Vec<Series> = Vec::new();
            for (idx, (k, rs)) in ks.iter().enumerate() {
                let (g, kappa) = (f64::from_bits(k.2), f64::from_bits(k.3));
                let pts = over_seeds(rs, |r| r.point.episodes.unwrap_or(0) as f64, |r| r.eps);
                let name = rate_name(k)
                    .trim_start_matches(&format!("{}, ", model_label(m)))
                    .replace(", noise", "")
                    .to_string();
                let mut data = seeded(name.clone(), &pts, false, true);
                data.colour = Some(idx);
                fig.push(data);
                if nz {
                    // the slope κ/2 through the last point
                    let (xn, yn) = (pts[pts.len() - 1].0, pts[pts.len() - 1].1);
                    let x0 = pts[0].0;
                    fig.push(Series::line(
                        format!("slope κ/2 = {}", kappa / 2.0),
                        vec![(x0, yn * (x0 / xn).powf(-kappa / 2.0)), (xn, yn)],
                    ));
                    if let Some(l) = fig.last_mut() {
                        l.dashed = true;
                        l.colour = Some(idx);
                    }
                } else {
                    // the deterministic product from the first point, on every integer N
                    let (n0, e0) = (pts[0].0 as usize, pts[0].1);
                    let nn = pts[pts.len() - 1].0 as usize;
                    let mut curve = Vec::new();
                    let mut n = n0;
                    let mut prod = e0;
                    let mut next = n0;
                    while n <= nn {
                        if n == next {
                            curve.push((n as f64, prod));
                            next = ((next as f64) * 1.1).ceil() as usize;
                        }
                        prod *= 1.0 - (1.0 - g) * (1.0 + n as f64).powf(-kappa);
                        n += 1;
                    }
                    let mut s = Series::line("product of (11) from the first point", curve);
                    s.dashed = true;
                    s.colour = Some(idx);
                    fig.push(s);
                }
            }
            let file = format!(
                "eps_vs_episodes_{}{}.svg",
                slug(m),
                if nz { "_noise" } else { "" }
            );
            loglog(
                &dir.join(&file),
                &format!(
                    "MFQ on {} {}: ε = ‖Q̌_N − Q̌‖∞ against N_epi",
                    model_label(m),
                    if nz {
                        "with common noise"
                    } else {
                        "without common noise"
                    }
                ),
                "episodes N_epi",
                "ε (units of reward)",
                fig,
            )?;
            out.push(Fig {
                file,
                caption: if nz {
                    format!("{} with common noise: markers are the median over seeds of ε at each N_epi, bars their minimum to maximum; each dashed line has slope κ/2 (the first term of (11)) and passes through the series' last point.", model_label(m))
                } else {
                    format!("{} without common noise: ε at each N_epi (deterministic: the seeds agree to the bit, so there are no bars); each dashed curve is the deterministic product ∏(1 − (1−γ)(1+t)^(−κ)) started at the series' first point, the contraction behind the second term of (11).", model_label(m))
                },
            });
        }
    }
    Ok(out)
}

fn corollary3_tables(rows: &[SweepRow], models: &[String]) -> String {
    let mut md = String::from("Per model and γ, over the points where K_A is finite: the bound at its best τ (closed form τ* = ln(2|Ã|K_A/ε')/K_A), the ε' below which some τ would make it informative (sup over τ of (√2 − 2|Ã|e^(−τK_A))/τ), and the measured ε'.\n\n| model | γ | points (K_A finite) | points (K_A = ∞) | best-τ bound (median) | ε' needed (median) | ε' (median) | K_A (median) |\n| --- | --- | --- | --- | --- | --- | --- | --- |\n");
    for m in models {
        let rs: Vec<&SweepRow> = rows.iter().filter(|r| &r.point.model == m).collect();
        for g in &distinct(rs.iter().map(|r| r.point.gamma)) {
            let rg: Vec<&&SweepRow> = rs
                .iter()
                .filter(|r| r.point.gamma.to_bits() == g.to_bits())
                .collect();
            let fin: Vec<&&&SweepRow> = rg.iter().filter(|r| r.k_a.is_some()).collect();
            md += &format!(
                "| {} | {g} | {} | {} | {} | {} | {} | {} |\n",
                model_label(m),
                fin.len(),
                rg.len() - fin.len(),
                fmt3(median(fin.iter().filter_map(|r| Some(
                    corollary3_best(r.eps_prime, r.k_a?, n_feedbacks(r)?).1
                )))),
                e3(median(fin.iter().filter_map(|r| Some(
                    corollary3_eps_needed(r.k_a?, n_feedbacks(r)?)
                )))),
                fmt3(median(fin.iter().map(|r| r.eps_prime))),
                e3(median(fin.iter().filter_map(|r| r.k_a)))
            );
        }
    }
    md += "\nK_A against n (median over the rows of each model and n where K_A is finite; C5 predicts K_A ∝ 1/n, so K_A·n flat):\n\n| model | n | points | K_A (median) | K_A·n |\n| --- | --- | --- | --- | --- |\n";
    for m in models {
        let rs: Vec<&SweepRow> = rows
            .iter()
            .filter(|r| &r.point.model == m && r.k_a.is_some())
            .collect();
        for n in distinct(rs.iter().map(|r| r.point.n as f64)) {
            let rn: Vec<&&SweepRow> = rs
                .iter()
                .filter(|r| (r.point.n as f64).to_bits() == n.to_bits())
                .collect();
            let k = median(rn.iter().filter_map(|r| r.k_a));
            md += &format!(
                "| {} | {n} | {} | {} | {} |\n",
                model_label(m),
                rn.len(),
                e3(k),
                e3(k * n)
            );
        }
    }
    // per τ
    type TauTally = (usize, usize, usize, Vec<f64>, Vec<f64>);
    let mut taus: BTreeMap<u64, TauTally> = BTreeMap::new();
    for r in rows {
        for l in &r.corollary3 {
            let e = taus.entry(l.tau.to_bits()).or_default();
            e.0 += 1;
            e.1 += usize::from(l.holds);
            e.2 += usize::from(l.informative);
            e.3.push(l.lhs);
            e.4.push(l.bound);
        }
    }
    md += "\nAcross τ: the left side is max over Š of ‖softmax_τ(Q̌_N) − argmaxe(Q)‖; the bound τε' + 2|Ã|e^(−τK_A) is informative only below √2 (the largest distance of two probability vectors).\n\n| τ | points | holds | informative | median left side | median bound |\n| --- | --- | --- | --- | --- | --- |\n";
    for (t, (n, h, i, l, b)) in &taus {
        md += &format!(
            "| {} | {n} | {h} | {i} | {} | {} |\n",
            f64::from_bits(*t),
            fmt3(median(l.iter().copied())),
            e3(median(b.iter().copied()))
        );
    }
    md + "\n"
}

fn failures(rows: &[SweepRow]) -> String {
    let fails: Vec<&SweepRow> = rows
        .iter()
        .filter(|r| !r.holds || !r.steps_hold || !r.corollary3_holds)
        .collect();
    let mut md = String::from("## Failures\n\n");
    if fails.is_empty() {
        return md + "None: every bound held with the measured quantities.\n\n";
    }
    md += "A failed step is refuted when its certified lower bound (step 2: lhs − 2ρ_Q; step 3: lhs − 4ρ_Q, its left side carrying 2ρ_Q) exceeds its bound, and otherwise not decided; the measurement itself is the left side less the reference's error it carries (step 2: lhs − ρ_Q; step 3: lhs − 2ρ_Q).\n\n";
    for r in &fails {
        let e = |x: f64| {
            if x.is_finite() {
                format!("{x:.3e}")
            } else {
                "not recorded".into()
            }
        };
        let rho = r.reference_q_bound;
        md += &format!(
            "- {}: theorem {} (lhs {:.3e} vs ε' {:.3e}, informative {}), steps {}{}, corollary 3 {}; ρ_Q = {}, L_V {} ({})\n",
            r.key,
            r.holds,
            r.lhs,
            r.eps_prime,
            r.informative,
            r.steps_hold,
            if r.steps_hold {
                String::new()
            } else if refutes(r) {
                " (refuted: above the bound even without the reference's error)".to_string()
            } else {
                format!(
                    " (not decided: step 2 measured {} / certified lower {} against bound {:.3e}; step 3 measured {} / certified lower {} against bound {:.3e})",
                    e(r.step2_lhs - rho),
                    e(r.step2_lhs - 2.0 * rho),
                    r.step2_bound,
                    e(r.step3_lhs - 2.0 * rho),
                    e(r.step3_lhs - 4.0 * rho),
                    r.step3_bound
                )
            },
            r.corollary3_holds,
            rho_text(r),
            fmt3(r.l_v),
            r.l_v_label
        );
    }
    md + "\n"
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_product_is_the_synchronous_contraction() {
        // one step from t = 0: α = 1, the factor is γ
        assert!((deterministic_product(0.8, 0.75, 0, 1) - 0.8).abs() < 1e-15);
        // products over adjacent ranges multiply
        let a = deterministic_product(0.9, 0.55, 10, 100);
        let b = deterministic_product(0.9, 0.55, 100, 1000);
        assert!((a * b / deterministic_product(0.9, 0.55, 10, 1000) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn corollary3_best_tau_and_needed_eps_against_a_brute_force() {
        for (ep, k, a) in [(1.5, 0.003, 16.0), (0.2, 0.05, 8.0), (0.01, 0.5, 5.0)] {
            let f = |t: f64| t * ep + 2.0 * a * (-t * k).exp();
            let brute = (0..200_000)
                .map(|i| 1e-3 * 1.0001f64.powi(i))
                .map(f)
                .fold(f64::INFINITY, f64::min)
                .min(2.0 * a);
            let (_, best) = corollary3_best(ep, k, a);
            assert!((best - brute).abs() <= 1e-3 * brute, "{best} {brute}");
            let need = corollary3_eps_needed(k, a);
            let g = |t: f64| (std::f64::consts::SQRT_2 - 2.0 * a * (-t * k).exp()) / t;
            let brute = (0..200_000)
                .map(|i| 1e-3 * 1.0001f64.powi(i))
                .map(g)
                .fold(0.0, f64::max);
            assert!((need - brute).abs() <= 1e-3 * brute, "{need} {brute}");
            // at that ε' the best bound is √2 (the boundary of informative)
            let (_, at) = corollary3_best(need, k, a);
            assert!((at - std::f64::consts::SQRT_2).abs() < 1e-6, "{at}");
        }
    }
}
