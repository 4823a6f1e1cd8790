//! `mfrl ddpg`: train DDPG on the relaxed cyber model or the swarm oracle, checkpoint, resume, and
//! measure the learned control against the exact references.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::exact::ergodic::{solve_ergodic, ErgodicScheme};
use crate::exact::reference::{Reference, ReferenceSettings};
use crate::jobs::CYBER_INITS;
use crate::learn::ddpg::{
    act_final, init, load, save, train, DdpgConfig, FinalPolicy, Precision, TrainState,
};
use crate::learn::nn::Real;
use crate::model::cyber::{Cyber, CyberParams, RelaxedCyber};
use crate::model::swarm::{ergodic_control, SwarmParams, SwarmSim};
use crate::model::ContinuousSimulator;
use crate::plot::{line_plot, Series};

/// A DDPG config file: `[ddpg]` plus the model's section.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DdpgFile {
    /// "cyber" or "swarm".
    pub model: Option<String>,
    /// The hyperparameters.
    pub ddpg: Option<DdpgConfig>,
    /// The cyber model.
    pub cyber: CyberParams,
    /// The swarm oracle.
    pub swarm: SwarmParams,
    /// The cyber reference's settings.
    pub reference: Option<ReferenceSettings>,
    /// Evaluation horizon for the swarm, in units of time (default 5).
    pub eval_time: Option<f64>,
}

/// The defaults per model: the paper's hyperparameters; cyber 300 episodes of T = 20 (100 steps),
/// swarm 3000 episodes of T = 1 (100 steps) as in the paper's Figure 3, buffer 20 000 rows.
pub fn default_config(model: &str) -> DdpgConfig {
    match model {
        "swarm" => DdpgConfig {
            episodes: 3000,
            steps: 100,
            buffer: 20_000,
            ..DdpgConfig::default()
        },
        _ => DdpgConfig {
            episodes: 300,
            steps: 100,
            ..DdpgConfig::default()
        },
    }
}

/// The summary of a run.
#[derive(Debug, Clone, Serialize)]
pub struct DdpgReport {
    /// The model.
    pub model: String,
    /// The networks' scalar ("f32" or "f64").
    pub precision: String,
    /// The policy evaluated: "actor" (π) or "target" (π').
    pub final_policy: FinalPolicy,
    /// Episodes trained (in total, over resumes).
    pub episodes: usize,
    /// Seconds of this invocation's training.
    pub seconds: f64,
    /// Decisions (each with one update and `action_repeat` simulator steps) per second in this
    /// invocation.
    pub steps_per_second: f64,
    /// The initial distributions evaluated (cyber: the three reference ones; swarm: two Gaussians).
    pub inits: Vec<String>,
    /// The distribution at the end of the evaluation (cyber: t = 20; swarm: t = eval_time).
    pub final_distributions: Vec<Vec<f64>>,
    /// Cyber: discounted value from each start; swarm: the long-run average reward (second half).
    pub final_values: Vec<f64>,
    /// Cyber: the reference V*; swarm: J_h of the ergodic solver.
    pub reference_values: Vec<f64>,
    /// (reference − final)/|reference|, per start: positive is worse than the reference. The
    /// relaxed cyber problem's optimum is at least V*, so a negative gap is possible there.
    pub value_gap: Vec<f64>,
    /// Cyber: the distribution at t = 10 (the paper's μ_10).
    pub mu_10: Vec<Vec<f64>>,
    /// Swarm: L¹ distance h·Σ|M − m_h| of the final distribution to the ergodic density, per start.
    pub l1_distance: Vec<f64>,
    /// Swarm: sup distance to the ergodic density, per start.
    pub sup_distance: Vec<f64>,
    /// Swarm: L² distance of the control at the end to 2π cos(2πx), per start.
    pub control_l2_distance: Vec<f64>,
    /// The episode the run resumed from (0 for a fresh run).
    pub resumed_from: usize,
    /// The last episode's return and critic loss.
    pub last_return: f64,
    /// The last episode's mean critic loss.
    pub last_critic_loss: f64,
    /// Cyber: MFQ with the same number of simulator calls, for comparison.
    pub mfq_same_budget: Vec<MfqComparison>,
}

/// MFQ on the same budget of simulator calls as the DDPG run (cyber).
#[derive(Debug, Clone, Serialize)]
pub struct MfqComparison {
    /// The grid.
    pub n: usize,
    /// The target.
    pub variant: crate::learn::mfq::Variant,
    /// MFQ episodes (each |Š_n|·16 calls).
    pub episodes: usize,
    /// Simulator calls.
    pub updates: u64,
    /// (V* − V)/|V*| of the greedy policy on the true dynamics, per start.
    pub value_gap: Vec<f64>,
}

/// The run's hyperparameters: the file's `[ddpg]`, or the model's defaults.
fn effective_config(file: &DdpgFile, model: &str) -> DdpgConfig {
    file.ddpg.clone().unwrap_or_else(|| default_config(model))
}

fn write(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).map_err(|e| Error::io("write", path, e))
}

fn curve_outputs<T: Real>(dir: &Path, st: &TrainState<T>) -> Result<()> {
    let mut csv = String::from("episode,return,critic_loss,actor_q\n");
    for c in &st.curve {
        csv += &format!("{},{},{},{}\n", c.episode, c.ret, c.critic_loss, c.actor_q);
    }
    write(&dir.join("curve.csv"), &csv)?;
    let pts = |f: &dyn Fn(&crate::learn::ddpg::CurvePoint) -> f64| {
        st.curve.iter().map(|c| (c.episode as f64, f(c))).collect()
    };
    line_plot(
        &dir.join("training_return.svg"),
        "DDPG: episode return",
        "episode",
        &[Series {
            name: "return",
            points: pts(&|c| c.ret),
        }],
    )?;
    line_plot(
        &dir.join("training_loss.svg"),
        "DDPG: log10 mean critic loss",
        "episode",
        &[Series {
            name: "log10 critic loss",
            points: pts(&|c| c.critic_loss.max(1e-300).log10()),
        }],
    )
}

/// Trains (or resumes) and evaluates. `stop_after` ends training after that many episodes in total
/// (a later `--resume` continues).
pub fn run(
    model: &str,
    file: &DdpgFile,
    dir: &Path,
    resume: bool,
    stop_after: Option<usize>,
    progress: bool,
) -> Result<DdpgReport> {
    let cfg = effective_config(file, model);
    cfg.check()?;
    match cfg.precision {
        Precision::F32 => run_as::<f32>(model, file, &cfg, dir, resume, stop_after, progress),
        Precision::F64 => run_as::<f64>(model, file, &cfg, dir, resume, stop_after, progress),
    }
}

fn run_as<T: Real>(
    model: &str,
    file: &DdpgFile,
    cfg: &DdpgConfig,
    dir: &Path,
    resume: bool,
    stop_after: Option<usize>,
    progress: bool,
) -> Result<DdpgReport> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io("write", dir, e))?;
    match model {
        "cyber" => {
            let known = file.cyber.build()?;
            let sim = RelaxedCyber::new(known.clone());
            let (st, secs, steps0, from) =
                train_loop::<T, _>(&sim, cfg, dir, resume, stop_after, progress)?;
            evaluate_cyber(&known, &sim, &st, file, dir, secs, steps0, from)
        }
        "swarm" => {
            let oracle = file.swarm.build()?;
            let sim = SwarmSim::new(oracle.clone());
            let (st, secs, steps0, from) =
                train_loop::<T, _>(&sim, cfg, dir, resume, stop_after, progress)?;
            evaluate_swarm(&oracle, &sim, &st, file, dir, secs, steps0, from)
        }
        other => Err(Error::unknown("model", other, "cyber, swarm")),
    }
}

fn train_loop<T: Real, S: ContinuousSimulator>(
    sim: &S,
    cfg: &DdpgConfig,
    dir: &Path,
    resume: bool,
    stop_after: Option<usize>,
    progress: bool,
) -> Result<(TrainState<T>, f64, u64, usize)> {
    let mut st = match (resume, load(dir)?) {
        (true, Some(s)) => s,
        _ => init(sim, cfg)?,
    };
    if st.buffer.sd != sim.state_dim() || st.buffer.ad != sim.action_dim() {
        return Err(Error::range(
            "checkpoint",
            dir.display(),
            "a checkpoint of the same model and size",
        ));
    }
    let from = st.episode;
    let steps0 = st.steps;
    let until = stop_after.unwrap_or(cfg.episodes).min(cfg.episodes);
    let bar = if progress {
        indicatif::ProgressBar::new(until.saturating_sub(from) as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    let start = std::time::Instant::now();
    train(sim, cfg, &mut st, until, |s| save(s, dir), |_| bar.inc(1))?;
    bar.finish_and_clear();
    if st.episode == until {
        save(&st, dir)?;
    }
    curve_outputs(dir, &st)?;
    Ok((st, start.elapsed().as_secs_f64(), steps0, from))
}

#[allow(clippy::too_many_arguments)]
fn evaluate_cyber<T: Real>(
    known: &Cyber,
    sim: &RelaxedCyber,
    st: &TrainState<T>,
    file: &DdpgFile,
    dir: &Path,
    secs: f64,
    steps0: u64,
    from: usize,
) -> Result<DdpgReport> {
    let rs = file.reference.clone().unwrap_or(ReferenceSettings {
        fine_grid: 24,
        sample_grid: 6,
        sample_random: 200,
        ..ReferenceSettings::default()
    });
    let r = Reference::build(known, &rs)?;
    let g = sim.gamma();
    let h = crate::exact::reference::truncation_horizon(
        g,
        crate::model::MeanFieldModel::reward_bound(known),
        1e-12,
    );
    let k20 = (20.0 / sim.dt()).round() as usize;
    let k10 = (10.0 / sim.dt()).round() as usize;
    let which = effective_config(file, "cyber").final_policy;
    let mut rep = empty(st, "cyber", secs, steps0, from);
    rep.final_policy = which;
    let mut rng = <rand_pcg::Pcg64 as rand::SeedableRng>::seed_from_u64(0);
    for (k, init) in CYBER_INITS.iter().enumerate() {
        let mut m = init.to_vec();
        let mut out = vec![0.0; 4];
        let (mut v, mut d) = (0.0, 1.0);
        let mut flow = vec![m.clone()];
        for t in 0..h.max(k20) {
            let a = act_final(&st.agent, which, &m);
            let rw = sim.sample_step(&m, &a, &mut rng, &mut out);
            if t < h {
                v += d * rw;
                d *= g;
            }
            m.copy_from_slice(&out);
            if t < k20 {
                flow.push(m.clone());
            }
        }
        let rv = r.value(init).0;
        rep.inits.push(format!("{init:?}"));
        rep.final_distributions.push(flow[k20].clone());
        rep.mu_10.push(flow[k10].clone());
        rep.final_values.push(v);
        rep.reference_values.push(rv);
        rep.value_gap.push((rv - v) / rv.abs().max(1e-300));
        let names = ["DI", "DS", "UI", "US"];
        let series: Vec<Series> = (0..4)
            .map(|s| Series {
                name: names[s],
                points: flow
                    .iter()
                    .enumerate()
                    .map(|(t, m)| (t as f64 * sim.dt(), m[s]))
                    .collect(),
            })
            .collect();
        line_plot(
            &dir.join(format!("flow_{k}.svg")),
            &format!("DDPG control from {init:?}"),
            "t",
            &series,
        )?;
    }
    // MFQ with the same number of simulator calls.
    use crate::learn::mfq::{greedy, mfq, MfqSettings, Variant, Visit};
    let calls = (st.steps * effective_config(file, "cyber").action_repeat as u64).max(1);
    for n in [4usize, 6, 8] {
        for variant in [Variant::Projected, Variant::Interpolated] {
            let grid = crate::simplex::SimplexGrid::new(n, 4)?;
            let pairs = (grid.size() * 16) as u64;
            let episodes = (calls / pairs).max(1) as usize;
            let s = MfqSettings {
                kappa: 0.75,
                episodes,
                seed: 0,
                visit: Visit::ExploringStarts,
                variant,
            };
            let learned = mfq(&crate::model::Sampled::new(known.clone()), &grid, &s)?;
            let pol = |mu: &[f64]| greedy(&learned.q, 16, &grid, variant, mu);
            let value_gap = CYBER_INITS
                .iter()
                .zip(&rep.reference_values)
                .map(|(init, rv)| {
                    let (v, _) = crate::exact::reference::rollout_value(known, pol, init, h, 2, 0);
                    (rv - v) / rv.abs().max(1e-300)
                })
                .collect();
            rep.mfq_same_budget.push(MfqComparison {
                n,
                variant,
                episodes,
                updates: learned.updates,
                value_gap,
            });
        }
    }
    finish(rep, dir)
}

#[allow(clippy::too_many_arguments)]
fn evaluate_swarm<T: Real>(
    oracle: &crate::model::swarm::Swarm,
    sim: &SwarmSim,
    st: &TrainState<T>,
    file: &DdpgFile,
    dir: &Path,
    secs: f64,
    steps0: u64,
    from: usize,
) -> Result<DdpgReport> {
    let erg = solve_ergodic(oracle.n_p(), oracle.params().sigma, ErgodicScheme::Centred)?;
    let t_end = file.eval_time.unwrap_or(5.0);
    let steps = (t_end / sim.dt()).round().max(2.0) as usize;
    let h = oracle.h();
    let x = oracle.points();
    let which = effective_config(file, "swarm").final_policy;
    let mut rep = empty(st, "swarm", secs, steps0, from);
    rep.final_policy = which;
    let mut rng = <rand_pcg::Pcg64 as rand::SeedableRng>::seed_from_u64(0);
    for (k, (mean, std)) in [(0.2, 0.1), (0.7, 0.05)].into_iter().enumerate() {
        let mut m = oracle.gaussian(mean, std)?;
        let mut out = vec![0.0; m.len()];
        let mut rewards = Vec::with_capacity(steps);
        let mut snaps = vec![(0.0, m.clone())];
        let snap_at: Vec<usize> = [0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0]
            .iter()
            .map(|f| ((f * steps as f64).round() as usize).max(1))
            .collect();
        for t in 0..steps {
            let a = act_final(&st.agent, which, &m);
            rewards.push(sim.sample_step(&m, &a, &mut rng, &mut out) / sim.dt());
            m.copy_from_slice(&out);
            // snapshots at 1, 2, 5, 10, 20, 50 and 100% of the horizon: the transient is fast
            if snap_at.contains(&(t + 1)) {
                snaps.push(((t + 1) as f64 * sim.dt(), m.clone()));
            }
        }
        let a = act_final(&st.agent, which, &m);
        let avg = rewards[steps / 2..].iter().sum::<f64>() / (steps - steps / 2) as f64;
        rep.inits.push(format!("gaussian:{mean},{std}"));
        rep.l1_distance.push(
            h * m
                .iter()
                .zip(&erg.m)
                .map(|(p, q)| (p - q).abs())
                .sum::<f64>(),
        );
        rep.sup_distance
            .push(crate::metrics::sup_distance(&m, &erg.m));
        rep.control_l2_distance.push(
            (h * a
                .iter()
                .zip(&x)
                .map(|(v, &xi)| (v - ergodic_control(xi)).powi(2))
                .sum::<f64>())
            .sqrt(),
        );
        rep.final_values.push(avg);
        rep.reference_values.push(erg.value);
        rep.value_gap.push((erg.value - avg) / erg.value.abs());
        rep.final_distributions.push(m.clone());
        let mut series: Vec<Series> = snaps
            .iter()
            .map(|(t, s)| Series {
                name: Box::leak(format!("M at t = {t:.2}").into_boxed_str()),
                points: x.iter().cloned().zip(s.iter().cloned()).collect(),
            })
            .collect();
        series.push(Series {
            name: "ergodic m_h",
            points: x.iter().cloned().zip(erg.m.iter().cloned()).collect(),
        });
        line_plot(
            &dir.join(format!("flow_{k}.svg")),
            &format!("DDPG swarm from gaussian({mean}, {std})"),
            "x",
            &series,
        )?;
        line_plot(
            &dir.join(format!("control_{k}.svg")),
            &format!("learned control at t = {t_end} vs 2π cos 2πx"),
            "x",
            &[
                Series {
                    name: "learned a",
                    points: x.iter().cloned().zip(a.iter().cloned()).collect(),
                },
                Series {
                    name: "2π cos 2πx",
                    points: x.iter().map(|&xi| (xi, ergodic_control(xi))).collect(),
                },
            ],
        )?;
    }
    finish(rep, dir)
}

fn empty<T: Real>(
    st: &TrainState<T>,
    model: &str,
    secs: f64,
    steps0: u64,
    from: usize,
) -> DdpgReport {
    let last = st.curve.last();
    DdpgReport {
        model: model.into(),
        precision: T::NAME.into(),
        final_policy: FinalPolicy::Actor,
        episodes: st.episode,
        seconds: secs,
        steps_per_second: (st.steps - steps0) as f64 / secs.max(1e-12),
        inits: vec![],
        final_distributions: vec![],
        final_values: vec![],
        reference_values: vec![],
        value_gap: vec![],
        mu_10: vec![],
        l1_distance: vec![],
        sup_distance: vec![],
        control_l2_distance: vec![],
        resumed_from: from,
        last_return: last.map_or(f64::NAN, |c| c.ret),
        last_critic_loss: last.map_or(f64::NAN, |c| c.critic_loss),
        mfq_same_budget: vec![],
    }
}

fn finish(rep: DdpgReport, dir: &Path) -> Result<DdpgReport> {
    write(
        &dir.join("summary.json"),
        &serde_json::to_string_pretty(&rep).expect("reports serialise"),
    )?;
    Ok(rep)
}
