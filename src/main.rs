//! The `mfrl` command line. Every subcommand takes `--json` (one JSON object on stdout) and
//! `--config FILE` (TOML, see `mfrl::config`); flags override the config. Bad input exits with
//! code 2 and a message naming the parameter and its allowed range.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};
use serde::Serialize;

use mfrl::config::Config;
use mfrl::error::{Error, Result};
use mfrl::exact::ergodic::{solve_ergodic, ErgodicScheme};
use mfrl::jobs::{self, CYBER_INITS};
use mfrl::model::cyber::{Cyber, Scheme};

#[derive(Parser)]
#[command(
    name = "mfrl",
    version,
    about = "Mean-field control and RL: exact solvers, learners and theorem checks (Carmona, Laurière, Tan)"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Args, Clone)]
struct Common {
    /// Print one JSON object on stdout instead of text.
    #[arg(long, global = true)]
    json: bool,
    /// A TOML config (see the README); flags override it.
    #[arg(long, global = true)]
    config: Option<PathBuf>,
    /// The model (cyber).
    #[arg(long)]
    model: Option<String>,
    /// Δt, the time step (cyber: default 0.2).
    #[arg(long, allow_negative_numbers = true)]
    dt: Option<f64>,
    /// γ per step (default: 0.5 per unit of time, γ = 0.5^Δt).
    #[arg(long, allow_negative_numbers = true)]
    gamma: Option<f64>,
    /// Time stepping: euler (default) or expm.
    #[arg(long)]
    scheme: Option<String>,
}

#[derive(Args, Clone)]
struct LearnArgs {
    /// The grid resolution N.
    #[arg(long, default_value_t = 4)]
    grid: usize,
    /// κ ∈ (½, 1) of the learning rates (assumption (A5)).
    #[arg(long, default_value_t = 0.75, allow_negative_numbers = true)]
    kappa: f64,
    /// N_epi.
    #[arg(long, default_value_t = 1000)]
    episodes: usize,
    /// projected (Algorithm 1) or interpolated.
    #[arg(long, default_value = "projected")]
    variant: String,
    /// exploring-starts or trajectory.
    #[arg(long, default_value = "exploring-starts")]
    visit: String,
    /// ε of the trajectory's ε-greedy exploration.
    #[arg(long, default_value_t = 0.3)]
    epsilon: f64,
    /// Steps between restarts of the trajectory.
    #[arg(long, default_value_t = 50)]
    restart: usize,
    /// The seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

fn learn_settings(l: &LearnArgs) -> Result<mfrl::learn::mfq::MfqSettings> {
    use mfrl::learn::mfq::{MfqSettings, Variant, Visit};
    let visit = match l.visit.as_str() {
        "exploring-starts" => Visit::ExploringStarts,
        "trajectory" => Visit::Trajectory {
            epsilon: l.epsilon,
            restart: l.restart,
        },
        other => {
            return Err(Error::unknown(
                "visit",
                other,
                "exploring-starts, trajectory",
            ))
        }
    };
    let s = MfqSettings {
        kappa: l.kappa,
        episodes: l.episodes,
        seed: l.seed,
        visit,
        variant: Variant::parse(&l.variant)?,
    };
    s.check()?;
    Ok(s)
}

fn parse_list(name: &str, s: &str) -> Result<Vec<f64>> {
    s.split(',')
        .map(|t| {
            t.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite() && *v > 0.0)
                .ok_or_else(|| Error::range(name, s, "comma-separated positive numbers"))
        })
        .collect()
}

#[derive(Subcommand)]
enum Cmd {
    /// Solve the projected problem (paper eq. (10)) on the grid Š_N by VI, PI and/or the LP.
    Solve {
        #[command(flatten)]
        common: Common,
        /// The grid resolution N.
        #[arg(long, default_value_t = 20)]
        grid: usize,
        /// vi, pi, lp or all.
        #[arg(long, default_value = "all")]
        solver: String,
    },
    /// The certified reference V* on the continuous simplex at the three reference distributions.
    Reference {
        #[command(flatten)]
        common: Common,
        /// The projected problem's grid to compare with.
        #[arg(long, default_value_t = 20)]
        grid: usize,
    },
    /// Roll out a policy on the unprojected dynamics.
    Rollout {
        #[command(flatten)]
        common: Common,
        /// cyber: reference or projected; swarm: ergodic.
        #[arg(long, default_value = "reference")]
        policy: String,
        /// The grid of the projected policy.
        #[arg(long, default_value_t = 20)]
        grid: usize,
        /// The initial distribution: cyber: DI,DS,UI,US comma separated; swarm: gaussian:MEAN,STD or ergodic.
        #[arg(long)]
        init: Option<String>,
        /// The horizon T in units of time.
        #[arg(long, default_value_t = 10.0, allow_negative_numbers = true)]
        horizon: f64,
    },
    /// The ergodic swarm problem as a conic program (clarabel); `--out DIR` writes CSV and SVG.
    Ergodic {
        /// Print one JSON object on stdout instead of text.
        #[arg(long)]
        json: bool,
        /// A TOML config (uses `[swarm] sigma`).
        #[arg(long)]
        config: Option<PathBuf>,
        /// The number of grid points N.
        #[arg(long, default_value_t = 64)]
        grid: usize,
        /// centred or upwind.
        #[arg(long, default_value = "centred")]
        scheme: String,
        /// Write density.csv, control.csv and ergodic.svg here.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Also compare (1−γ)/Δt·V_γ of the oracle (N_p = N, under the solver's control, from m_h)
        /// with J_h for these discounts per unit of time, comma separated (e.g. 0.5,0.9,0.99).
        #[arg(long)]
        discounted: Option<String>,
    },
    /// MFQ (Algorithm 1) on Š_N through the simulator, measured against the exact solution.
    Mfq {
        #[command(flatten)]
        common: Common,
        #[command(flatten)]
        learn: LearnArgs,
        /// Uniform μ₀ in the policy-gap sample.
        #[arg(long, default_value_t = 20)]
        gap_sample: usize,
    },
    /// Check Theorem 2 or Corollary 3 numerically.
    Check {
        /// theorem2 or corollary3.
        which: String,
        #[command(flatten)]
        common: Common,
        #[command(flatten)]
        learn: LearnArgs,
        /// Uniform random points in the sample S.
        #[arg(long, default_value_t = 200)]
        sample: usize,
        /// Softmax temperatures for Corollary 3, comma separated.
        #[arg(long, default_value = "0.1,1,10,100,1000")]
        tau: String,
    },
    /// Sweep the Theorem 2 / Corollary 3 checks over a TOML grid (resumable, shardable).
    Sweep {
        /// Print the run summary as JSON.
        #[arg(long)]
        json: bool,
        /// The sweep config (see configs/).
        #[arg(long)]
        config: PathBuf,
        /// The output folder (reused: finished points are skipped).
        #[arg(long)]
        out: PathBuf,
        /// Run part K of M (K/M).
        #[arg(long, default_value = "1/1")]
        shard: String,
    },
    /// Join sweep shards into one report.
    Merge {
        /// The shard folders.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Where the merged report goes (default: the first folder).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// DDPG (Algorithm 2) on the relaxed cyber model or the swarm oracle; checkpoints in DIR.
    Ddpg {
        /// Print one JSON object on stdout instead of text.
        #[arg(long)]
        json: bool,
        /// cyber or swarm.
        #[arg(long, default_value = "cyber")]
        model: String,
        /// A TOML config: [ddpg] hyperparameters and the model's section (see configs/).
        #[arg(long)]
        config: Option<PathBuf>,
        /// The output folder (checkpoint, curve, figures, summary).
        #[arg(long)]
        out: PathBuf,
        /// Continue from the checkpoint in DIR.
        #[arg(long)]
        resume: bool,
        /// Stop after this many episodes in total (resume later with --resume).
        #[arg(long)]
        stop_after: Option<usize>,
    },
    /// Run every check in paper_checks/ and write DIR/report.md and DIR/report.json.
    PaperChecks {
        /// Print one JSON object on stdout instead of text.
        #[arg(long)]
        json: bool,
        /// The small versions (as in `cargo test`).
        #[arg(long)]
        quick: bool,
        /// Output folder.
        #[arg(long, default_value = "paper-checks")]
        out: PathBuf,
    },
}

fn load_config(c: &Common) -> Result<Config> {
    let mut cfg = match &c.config {
        Some(p) => Config::load(p)?,
        None => Config::default(),
    };
    if let Some(m) = &c.model {
        cfg.model = Some(m.clone());
    }
    if let Some(dt) = c.dt {
        cfg.cyber.dt = dt;
    }
    if let Some(g) = c.gamma {
        cfg.cyber.gamma = Some(g);
    }
    if let Some(s) = &c.scheme {
        cfg.cyber.scheme = match s.as_str() {
            "euler" => Scheme::Euler,
            "expm" => Scheme::Expm,
            _ => return Err(Error::unknown("scheme", s, "euler, expm")),
        };
    }
    Ok(cfg)
}

fn cyber_model(cfg: &Config) -> Result<Cyber> {
    match cfg.model.as_deref().unwrap_or("cyber") {
        "cyber" => cfg.cyber.build(),
        other => Err(Error::unknown(
            "model",
            other,
            "cyber (swarm: ergodic, rollout)",
        )),
    }
}

fn parse_init(s: &str) -> Result<Vec<f64>> {
    s.split(',')
        .map(|t| {
            t.trim().parse::<f64>().map_err(|_| {
                Error::range(
                    "init",
                    s,
                    "comma-separated numbers, e.g. 0.25,0.25,0.25,0.25",
                )
            })
        })
        .collect()
}

fn emit<T: Serialize>(json: bool, value: &T, text: impl FnOnce(&T) -> String) {
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(value).expect("reports serialise")
        );
    } else {
        print!("{}", text(value));
    }
}

fn fmt_vec(v: &[f64]) -> String {
    let parts: Vec<String> = v.iter().map(|x| format!("{x:.4}")).collect();
    format!("({})", parts.join(", "))
}

fn run(cli: Cli) -> Result<()> {
    match cli.cmd {
        Cmd::Solve {
            common,
            grid,
            solver,
        } => {
            let cfg = load_config(&common)?;
            let model = cyber_model(&cfg)?;
            let which = jobs::parse_solvers(&solver)?;
            let inits: Vec<Vec<f64>> = CYBER_INITS.iter().map(|m| m.to_vec()).collect();
            let rep = jobs::solve(&model, grid, &which, &inits)?;
            emit(common.json, &rep, |r| {
                let mut s = format!(
                    "projected cyber problem on Š_{} ({} points, ε_S = {:.4}), γ = {:.6}\n",
                    r.grid.n, r.grid.size, r.grid.eps_s, r.gamma
                );
                for (name, e) in &r.solvers {
                    s += &format!(
                        "  {name}: {:?}, {} iterations, residual {:.2e}, {:.3} s\n",
                        e.report.status, e.iterations, e.residual, e.seconds
                    );
                }
                s += &format!("  max disagreement {:.2e}\n", r.max_disagreement);
                for p in &r.points {
                    s += &format!(
                        "  V̌(Proj {}) = {:.8}, action {:?}\n",
                        fmt_vec(&p.init),
                        p.value,
                        p.action
                    );
                }
                s
            });
        }
        Cmd::Reference { common, grid } => {
            let cfg = load_config(&common)?;
            let model = cyber_model(&cfg)?;
            let inits: Vec<Vec<f64>> = CYBER_INITS.iter().map(|m| m.to_vec()).collect();
            let rep = jobs::reference(&model, &cfg.reference, &inits, grid)?;
            emit(common.json, &rep, |r| {
                let c = &r.certificate;
                let mut s = format!(
                    "reference ({}): residual {:.2e} on {} sample points, bound {:.2e}, {:.2} s\n",
                    c.label, c.residual, c.sample_size, c.bound, c.seconds
                );
                for p in &r.points {
                    s += &format!(
                        "  V*{} = {:.10} (+{:.1e}), action {:?}; projected Š_{}: {:.10} (gap {:+.2e})\n",
                        fmt_vec(&p.init),
                        p.value,
                        p.bound,
                        p.action,
                        r.projected_grid,
                        p.projected_value,
                        p.projected_gap
                    );
                }
                s
            });
        }
        Cmd::Rollout {
            common,
            policy,
            grid,
            init,
            horizon,
        } => {
            let cfg = load_config(&common)?;
            if cfg.model.as_deref() == Some("swarm") {
                if policy != "ergodic" && policy != "reference" {
                    return Err(Error::unknown("policy", &policy, "ergodic (swarm)"));
                }
                let mut sp = cfg.swarm.clone();
                if let Some(dt) = common.dt {
                    sp.dt = dt;
                }
                if let Some(g) = common.gamma {
                    sp.gamma = Some(g);
                }
                let model = sp.build()?;
                let init = jobs::swarm_init(&model, init.as_deref().unwrap_or("gaussian:0.5,0.1"))?;
                let rep = jobs::rollout_swarm(&model, &init, horizon)?;
                emit(common.json, &rep, |r| {
                    let mut s = format!(
                        "swarm, ergodic control, value {:.8}, J_h = {:.8}\n",
                        r.value, r.ergodic_value
                    );
                    let stride = (r.flow.len() / 10).max(1);
                    for k in (0..r.flow.len()).step_by(stride) {
                        s += &format!(
                            "  t = {:6.2}: L1 distance to the ergodic density {:.3e}\n",
                            r.times[k], r.distance_l1[k]
                        );
                    }
                    s
                });
                return Ok(());
            }
            let model = cyber_model(&cfg)?;
            let init = parse_init(init.as_deref().unwrap_or("0.25,0.25,0.25,0.25"))?;
            let rep = jobs::rollout_cyber(&model, &policy, grid, &cfg.reference, &init, horizon)?;
            emit(common.json, &rep, |r| {
                let mut s = format!("policy {}, value {:.10}\n", r.policy, r.value);
                let stride = (r.flow.len() / 10).max(1);
                for (k, (t, m)) in r.times.iter().zip(&r.flow).enumerate() {
                    if k % stride == 0 || k + 1 == r.flow.len() {
                        s += &format!("  t = {t:6.2}: {}\n", fmt_vec(m));
                    }
                }
                s
            });
        }
        Cmd::Ergodic {
            json,
            config,
            grid,
            scheme,
            out,
            discounted,
        } => {
            let cfg = match &config {
                Some(p) => Config::load(p)?,
                None => Config::default(),
            };
            let scheme = ErgodicScheme::parse(&scheme)?;
            let rep = solve_ergodic(grid, cfg.swarm.sigma, scheme)?;
            if let Some(dir) = &out {
                write_ergodic(dir, &rep)?;
            }
            if let Some(list) = discounted {
                let rhos: Vec<f64> = parse_list("discounted", &list)?;
                let params = mfrl::model::swarm::SwarmParams {
                    n_p: grid,
                    ..cfg.swarm.clone()
                };
                let lines = jobs::discounted_vs_ergodic(&params, &rhos)?;
                let mut v = serde_json::to_value(&rep).expect("reports serialise");
                v["discounted"] = serde_json::to_value(&lines).expect("reports serialise");
                emit(json, &v, |_| {
                    let mut s = format!("J_h = {:.10}\n", rep.value);
                    for l in &lines {
                        s += &format!(
                            "  discount {} per unit time: (1−γ)/Δt·V_γ = {:.10} from m_h, {:.10} from gaussian(0.2, 0.1)\n",
                            l.discount, l.scaled_value, l.scaled_value_from_gaussian
                        );
                    }
                    s
                });
                return Ok(());
            }
            emit(json, &rep, |r| {
                format!(
                    "ergodic swarm, N = {}, {:?}: {} in {} iterations, {:.3} s\n  J_h = {:.10} (J* = ln I0(2) = {:.10}, error {:+.3e})\n  HJB constant {:.10} (J_h − 1 = {:.10})\n  max |m − μ| = {:.3e}, max |a − 2π cos 2πx| = {:.3e}\n",
                    r.n, r.scheme, r.status, r.iterations, r.seconds, r.value, mfrl::model::swarm::J_STAR, r.value_err, r.hjb_constant, r.value - 1.0, r.max_err_m, r.max_err_a
                )
            });
        }
        Cmd::Mfq {
            common,
            learn,
            gap_sample,
        } => {
            let cfg = load_config(&common)?;
            let model = cyber_model(&cfg)?;
            let settings = learn_settings(&learn)?;
            let inits: Vec<Vec<f64>> = CYBER_INITS.iter().map(|m| m.to_vec()).collect();
            let rep = jobs::mfq_report(
                &model,
                learn.grid,
                &settings,
                &cfg.reference,
                &inits,
                gap_sample,
            )?;
            emit(common.json, &rep, |r| {
                let mut s = format!(
                    "MFQ ({:?}) on Š_{}: {} episodes, {} updates, {:.3e} updates/s\n  ε = ‖Q̌_N − Q̌‖∞ = {:.4e}\n  policy gap: mean {:.3e}, max {:.3e} over {} μ₀\n",
                    r.variant, r.grid.n, r.episodes, r.updates, r.updates_per_second, r.eps,
                    r.policy_gap.mean_sample_gap, r.policy_gap.max_sample_gap, r.policy_gap.sample_size
                );
                for g in &r.policy_gap.points {
                    s += &format!(
                        "  {}: V^π = {:.6}, V* = {:.6}, gap {:.3e}\n",
                        fmt_vec(&g.init),
                        g.value,
                        g.reference,
                        g.gap
                    );
                }
                s
            });
        }
        Cmd::Check {
            which,
            common,
            learn,
            sample,
            tau,
        } => {
            use mfrl::theory::checks::{corollary3, theorem2, CheckSettings, Context};
            let cfg = load_config(&common)?;
            let model = cyber_model(&cfg)?;
            let ls = learn_settings(&learn)?;
            let settings = CheckSettings {
                n: learn.grid,
                kappa: ls.kappa,
                episodes: ls.episodes,
                seed: ls.seed,
                variant: ls.variant,
                visit: ls.visit,
                sample_random: sample,
                reference: cfg.reference.clone(),
            };
            match which.as_str() {
                "theorem2" => {
                    let ctx = Context::build(&model, &settings)?;
                    let rep = theorem2(&ctx);
                    emit(common.json, &rep, |r| {
                        let mut s = format!(
                            "Theorem 2 on Š_{} (γ = {:.4}, κ = {}, N_epi = {}): lhs {:.4e} vs ε' = {:.4e}: {} (slack {:.3})\n  ε = {:.4e}\n",
                            r.n, r.gamma, r.kappa, r.episodes, r.lhs, r.eps_prime,
                            if r.holds { "holds" } else { "FAILS" }, r.slack, r.eps
                        );
                        for (k, c) in &r.constants {
                            s += &format!("  {k} = {:.6} ({})\n", c.value, c.label);
                        }
                        for st in &r.steps {
                            s += &format!(
                                "  {}: {:.4e} ≤ {:.4e}: {}\n",
                                st.name, st.lhs, st.bound, st.holds
                            );
                        }
                        s
                    });
                }
                "corollary3" => {
                    let taus = parse_list("tau", &tau)?;
                    let ctx = Context::build(&model, &settings)?;
                    let rep = corollary3(&ctx, &taus);
                    emit(common.json, &rep, |r| {
                        let mut s = format!(
                            "Corollary 3: K_A = {:.4e}, ε' = {:.4e}; {}\n",
                            r.k_a, r.eps_prime, r.note
                        );
                        for l in &r.taus {
                            s += &format!(
                                "  τ = {}: {:.4e} ≤ {:.4e}: {}\n",
                                l.tau, l.lhs, l.bound, l.holds
                            );
                        }
                        s
                    });
                }
                other => return Err(Error::unknown("check", other, "theorem2, corollary3")),
            }
        }
        Cmd::Sweep {
            json,
            config,
            out,
            shard,
        } => {
            let cfg = mfrl::sweep::SweepConfig::load(&config)?;
            let shard = mfrl::sweep::parse_shard(&shard)?;
            let rep = mfrl::sweep::run(&cfg, &out, shard, true)?;
            emit(json, &rep, |r| {
                let mut s = format!(
                    "{} points in this shard: {} already done, {} run; {} rows in {}\n",
                    r.points,
                    r.skipped,
                    r.ran,
                    r.rows,
                    r.out.display()
                );
                for e in &r.errors {
                    s += &format!("  error: {e}\n");
                }
                s
            });
        }
        Cmd::Merge { dirs, out, json } => {
            let out = out.unwrap_or_else(|| dirs[0].clone());
            let n = mfrl::sweep::merge(&dirs, &out)?;
            let v = serde_json::json!({"rows": n, "out": out.display().to_string()});
            emit(json, &v, |_| {
                format!("{n} rows merged into {}\n", out.display())
            });
        }
        Cmd::Ddpg {
            json,
            model,
            config,
            out,
            resume,
            stop_after,
        } => {
            let file: mfrl::jobs_ddpg::DdpgFile = match &config {
                Some(p) => {
                    let text = std::fs::read_to_string(p).map_err(|e| Error::io("read", p, e))?;
                    toml::from_str(&text).map_err(|e| Error::Config {
                        path: p.display().to_string(),
                        message: e.to_string(),
                    })?
                }
                None => Default::default(),
            };
            let model = file
                .model
                .clone()
                .filter(|_| model == "cyber" && config.is_some())
                .unwrap_or(model);
            let rep = mfrl::jobs_ddpg::run(&model, &file, &out, resume, stop_after, !json)?;
            emit(json, &rep, |r| {
                let mut s = format!(
                    "DDPG on {}: {} episodes ({} resumed), {:.1} s, {:.0} steps/s\n",
                    r.model, r.episodes, r.resumed_from, r.seconds, r.steps_per_second
                );
                for k in 0..r.inits.len() {
                    s += &format!(
                        "  {}: value {:.6} vs reference {:.6} (gap {:+.3e})\n",
                        r.inits[k], r.final_values[k], r.reference_values[k], r.value_gap[k]
                    );
                }
                s
            });
        }
        Cmd::PaperChecks { json, quick, out } => {
            std::fs::create_dir_all(&out).map_err(|e| Error::io("write", &out, e))?;
            let results = mfrl::paper_checks::run_all_in(quick, &out)?;
            let md = mfrl::paper_checks::markdown(&results);
            let jpath = out.join("report.json");
            let mpath = out.join("report.md");
            std::fs::write(
                &jpath,
                serde_json::to_string_pretty(&results).expect("reports serialise"),
            )
            .map_err(|e| Error::io("write", &jpath, e))?;
            std::fs::write(&mpath, &md).map_err(|e| Error::io("write", &mpath, e))?;
            let passed = results.iter().filter(|r| r.pass).count();
            let summary = serde_json::json!({
                "checks": results,
                "passed": passed,
                "failed": results.len() - passed,
                "out": out.display().to_string(),
            });
            emit(json, &summary, |_| {
                format!(
                    "{md}\n{passed} of {} checks pass; written to {}\n",
                    results.len(),
                    out.display()
                )
            });
        }
    }
    Ok(())
}

fn write_ergodic(dir: &std::path::Path, r: &mfrl::exact::ergodic::ErgodicReport) -> Result<()> {
    use mfrl::model::swarm::{ergodic_control, ergodic_density};
    use mfrl::plot::{line_plot, Series};
    std::fs::create_dir_all(dir).map_err(|e| Error::io("write", dir, e))?;
    let mut d = String::from("x,m,mu_exact\n");
    let mut c = String::from("x,a,a_exact\n");
    for i in 0..r.n {
        d += &format!("{},{},{}\n", r.x[i], r.m[i], ergodic_density(r.x[i]));
        c += &format!("{},{},{}\n", r.x[i], r.a[i], ergodic_control(r.x[i]));
    }
    for (name, text) in [("density.csv", &d), ("control.csv", &c)] {
        let p = dir.join(name);
        std::fs::write(&p, text).map_err(|e| Error::io("write", &p, e))?;
    }
    let pts = |v: &[f64]| {
        r.x.iter()
            .cloned()
            .zip(v.iter().cloned())
            .collect::<Vec<_>>()
    };
    let fine: Vec<f64> = (0..=400).map(|k| k as f64 / 400.0).collect();
    let exact = |f: fn(f64) -> f64| fine.iter().map(|&x| (x, f(x))).collect::<Vec<_>>();
    line_plot(
        &dir.join("ergodic.svg"),
        &format!("ergodic swarm, N = {} ({:?})", r.n, r.scheme),
        "x",
        &[
            Series {
                name: "density m_h",
                points: pts(&r.m),
            },
            Series {
                name: "explicit μ",
                points: exact(ergodic_density),
            },
            Series {
                name: "control a_h",
                points: pts(&r.a),
            },
            Series {
                name: "2π cos 2πx",
                points: exact(ergodic_control),
            },
        ],
    )
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
