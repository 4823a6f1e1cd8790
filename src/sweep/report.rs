//! The sweep report: results.csv, results.json, report.md and SVG plots (log–log axes with decade
//! labels, [`crate::plot`]).

use std::collections::BTreeMap;
use std::path::Path;

use super::SweepRow;
use crate::error::{Error, Result};
use crate::plot::{draw, Figure, Series};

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

/// Writes every output file of the report for `rows`.
pub fn write_report(dir: &Path, rows: &[SweepRow]) -> Result<()> {
    let mut rows = rows.to_vec();
    rows.sort_by(|a, b| a.key.cmp(&b.key));
    // CSV
    let mut csv = String::from("model,n,gamma,kappa,episodes,noise,seed,variant,eps_s,eps,eps_prime,lhs,holds,slack,step2_lhs,step2_bound,step3_lhs,step3_bound,steps_hold,all_certified,l_v,l_v_label,l_phi,l_f,k_a,corollary3_holds,corollary3_max_slack,updates_per_second,seconds\n");
    for r in &rows {
        let p = &r.point;
        csv += &format!(
            "{},{},{},{},{},{},{},{:?},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            p.model, p.n, p.gamma, p.kappa, p.episodes, p.noise, p.seed, p.variant, r.eps_s, r.eps, r.eps_prime, r.lhs,
            r.holds, r.slack, r.step2_lhs, r.step2_bound, r.step3_lhs, r.step3_bound, r.steps_hold,
            r.all_certified, r.l_v, r.l_v_label, r.l_phi, r.l_f, r.k_a.map_or("inf".to_string(), |k| k.to_string()), r.corollary3_holds,
            r.corollary3_max_slack, r.updates_per_second, r.seconds
        );
    }
    write(&dir.join("results.csv"), &csv)?;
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
    // 1. error and bound against ε_S, at the largest N_epi, worst over the other parameters.
    let emax = rows.iter().map(|r| r.point.episodes).max().unwrap_or(0);
    let mut by_eps: BTreeMap<u64, (f64, f64, f64)> = BTreeMap::new();
    for r in rows.iter().filter(|r| r.point.episodes == emax) {
        let e = by_eps.entry(r.eps_s.to_bits()).or_insert((0.0, 0.0, 0.0));
        e.0 = e.0.max(r.lhs);
        e.1 = e.1.max(r.eps_prime);
        e.2 = e.2.max(r.step3_lhs);
    }
    let lhs_pts: Vec<(f64, f64)> = by_eps
        .iter()
        .map(|(k, v)| (f64::from_bits(*k), v.0))
        .collect();
    let bnd_pts: Vec<(f64, f64)> = by_eps
        .iter()
        .map(|(k, v)| (f64::from_bits(*k), v.1))
        .collect();
    let s3_pts: Vec<(f64, f64)> = by_eps
        .iter()
        .map(|(k, v)| (f64::from_bits(*k), v.2))
        .collect();
    let (sl, sb, s3) = (
        loglog_slope(&lhs_pts),
        loglog_slope(&bnd_pts),
        loglog_slope(&s3_pts),
    );
    loglog(
        &dir.join("error_vs_eps_s.svg"),
        &format!("Theorem 2 at N_epi = {emax}: measured error and the bound ε' against ε_S"),
        "covering radius ε_S",
        "error (sup over μ, ã)",
        vec![
            Series::data("sup |Q̌_N(Proj μ) − Q(μ)| (+ ref. error)", lhs_pts.clone()),
            Series::data("ε'", bnd_pts.clone()),
            Series::data("step 3: |Q(Proj μ) − Q(μ)|", s3_pts.clone()),
        ],
    )?;
    // 2. ε against N_epi for each κ (mean over the other parameters).
    let mut by_k: BTreeMap<u64, BTreeMap<usize, (f64, usize)>> = BTreeMap::new();
    for r in &rows {
        let e = by_k
            .entry(r.point.kappa.to_bits())
            .or_default()
            .entry(r.point.episodes)
            .or_insert((0.0, 0));
        e.0 += r.eps;
        e.1 += 1;
    }
    let mut rate_lines = Vec::new();
    let mut series = Vec::new();
    for (k, m) in &by_k {
        let kappa = f64::from_bits(*k);
        let pts: Vec<(f64, f64)> = m
            .iter()
            .map(|(e, (s, c))| (*e as f64, s / *c as f64))
            .collect();
        let slope = loglog_slope(&pts);
        rate_lines.push(format!(
            "| {kappa} | {} | {:.3} |",
            slope.map_or("—".into(), |s| format!("{:.3}", -s)),
            kappa / 2.0
        ));
        series.push(Series::data(format!("κ = {kappa}"), pts));
    }
    loglog(
        &dir.join("eps_vs_episodes.svg"),
        "ε = ‖Q̌_N − Q̌‖∞ against the number of episodes, per κ",
        "episodes N_epi",
        "ε",
        series,
    )?;
    // 3. slack over (γ, ε_S).
    let mut by_g: BTreeMap<u64, BTreeMap<u64, f64>> = BTreeMap::new();
    for r in rows.iter().filter(|r| r.point.episodes == emax) {
        let e = by_g
            .entry(r.point.gamma.to_bits())
            .or_default()
            .entry(r.eps_s.to_bits())
            .or_insert(0.0);
        *e = e.max(r.slack);
    }
    let series: Vec<Series> = by_g
        .iter()
        .map(|(g, m)| {
            let pts: Vec<(f64, f64)> = m.iter().map(|(e, s)| (f64::from_bits(*e), *s)).collect();
            Series::data(format!("γ = {}", f64::from_bits(*g)), pts)
        })
        .collect();
    loglog(
        &dir.join("slack.svg"),
        "Theorem 2's slack lhs/ε' against ε_S, per γ",
        "covering radius ε_S",
        "lhs / ε'",
        series,
    )?;
    // Markdown.
    let fails: Vec<&SweepRow> = rows
        .iter()
        .filter(|r| !r.holds || !r.steps_hold || !r.corollary3_holds)
        .collect();
    let estimated = rows.iter().filter(|r| !r.all_certified).count();
    let fmt = |s: Option<f64>| s.map_or("—".to_string(), |v| format!("{v:.3}"));
    let mut md = format!(
        "# Sweep report\n\n{} points; Theorem 2 holds at {}, every proof step at {}, Corollary 3 at {}. \
         {} points use an estimated constant (L_V when γL_Φ ≥ 1).\n\n",
        rows.len(),
        rows.iter().filter(|r| r.holds).count(),
        rows.iter().filter(|r| r.steps_hold).count(),
        rows.iter().filter(|r| r.corollary3_holds).count(),
        estimated
    );
    md += "## Error against ε_S (N_epi = max)\n\n![](error_vs_eps_s.svg)\n\n";
    md += &format!(
        "Fitted log–log slopes: error {}, ε' {}, step 3 {} (Theorem 2 predicts the ε_S part of ε' to be linear, slope 1 once ε is small).\n\n",
        fmt(sl), fmt(sb), fmt(s3)
    );
    md += "## ε against N_epi\n\n![](eps_vs_episodes.svg)\n\n| κ | fitted rate (ε ∝ N^−rate) | κ/2 (the first term of (11): N ∝ ε^{−2/κ}) |\n| --- | --- | --- |\n";
    md += &rate_lines.join("\n");
    md += "\n\n## Slack over (γ, ε_S)\n\n![](slack.svg)\n\n";
    md += "## Failures\n\n";
    if fails.is_empty() {
        md += "None: every bound held with the measured quantities.\n\n";
    } else {
        for r in &fails {
            md += &format!(
                "- {}: theorem {} (lhs {:.3e} vs ε' {:.3e}), steps {}, corollary 3 {}\n",
                r.key, r.holds, r.lhs, r.eps_prime, r.steps_hold, r.corollary3_holds
            );
        }
        md += "\n";
    }
    md += "## Points\n\n| n | γ | κ | N_epi | noise | seed | ε | ε' | lhs | slack | L_V | holds |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
    for r in &rows {
        let p = &r.point;
        md += &format!(
            "| {} | {} | {} | {} | {} | {} | {:.3e} | {:.3e} | {:.3e} | {:.3} | {:.3} ({}) | {} |\n",
            p.n, p.gamma, p.kappa, p.episodes, p.noise, p.seed, r.eps, r.eps_prime, r.lhs, r.slack, r.l_v, r.l_v_label, r.holds
        );
    }
    write(&dir.join("report.md"), &md)
}
