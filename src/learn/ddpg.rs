//! DDPG for mean-field control (paper §3 "Second method", appendix D, Algorithm 2; Lillicrap et al.
//! 2016).
//!
//! An actor π(M) and a critic Q(M, a), two hidden layers each ([`crate::learn::nn`]), target copies
//! updated softly θ' ← τθ + (1−τ)θ', a replay buffer, minibatches. At each step:
//! a_t = π(M_t) + 𝒩(0, σ²) (clipped to the action box); the transition (M_t, a_t, f̃_t, M_{t+1}) is
//! stored; a minibatch gives y_i = f̃_i + γQ'(M_{i+1}, π'(M_{i+1})); the critic descends
//! (1/N)Σ(y_i − Q(M_i, a_i))²; the actor ascends (1/N)Σ Q(M_i, π(M_i)) through ∇_a Q; the targets
//! follow. Each episode starts from a random initial distribution drawn by the simulator.
//!
//! The learner sees the model only as a [`ContinuousSimulator`]. Same seed, same bits on one machine
//! (faer's matrix kernels are chosen at run time by CPU features, so another CPU may round
//! differently). A NaN or exploding loss stops the run with [`Error::Diverged`].
//!
//! Defaults are the paper's (§4): Adam with learning rate 1e-4, minibatches of 16, Gaussian noise of
//! variance 0.02, widths ≤ 300. Where the paper gives none: τ = 1e-3 and the uniform ±1/√fan-in
//! initialisation with ±3e-3 on the last layer (Lillicrap et al. §7). Algorithm 2 as printed
//! re-initialises the replay buffer at every episode; Lillicrap et al. keep one buffer for the whole
//! run, which is the default here (`reset_buffer_each_episode = false`).
//!
//! Three settings go past the paper. The networks train in f32 by default (`precision`, as
//! PyTorch and TensorFlow do; "f64" on request), with subnormal numbers flushed to zero inside the
//! update ([`super::nn::flush_subnormals`]). `action_repeat = k` holds each action for k simulator
//! steps (default 1, Algorithm 2 as printed), and `final_policy = "target"` reports the target
//! actor π' instead of π (default "actor"); the swarm example needs both at Δt = 0.01
//! (proofs/ddpg.md D3, configs/ddpg-swarm-tuned.toml).

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

use super::nn::{Activation, Adam, Mlp, Real, Tape};
use crate::error::{check_open, check_positive, Error, Result};
use crate::model::ContinuousSimulator;

/// DDPG's hyperparameters (TOML `[ddpg]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DdpgConfig {
    /// N_epi.
    pub episodes: usize,
    /// Steps T per episode.
    pub steps: usize,
    /// Minibatch size (16).
    pub batch: usize,
    /// Actor learning rate (1e-4).
    pub actor_lr: f64,
    /// Critic learning rate (1e-4).
    pub critic_lr: f64,
    /// Soft update τ (1e-3, Lillicrap et al.).
    pub tau: f64,
    /// Variance of the Gaussian action noise (0.02).
    pub noise_var: f64,
    /// Hidden widths (two layers, ≤ 300 in the paper).
    pub hidden: Vec<usize>,
    /// Replay buffer capacity.
    pub buffer: usize,
    /// Algorithm 2 as printed (true) or one buffer for the run (false, default).
    pub reset_buffer_each_episode: bool,
    /// Checkpoint every K episodes.
    pub checkpoint_every: usize,
    /// Seed.
    pub seed: u64,
    /// A critic loss above this counts as exploding.
    pub max_loss: f64,
    /// The networks' scalar: "f32" (default, as PyTorch and TensorFlow) or "f64".
    pub precision: Precision,
    /// Each decision holds its action for this many simulator steps (1: Algorithm 2 as printed).
    /// The transition stores the discounted reward sum over the k steps and the targets use γᵏ.
    /// With a small Δt, Q(M, a) − V(M) = O(kΔt) (Tallec, Blier & Ollivier 2019, "Making deep
    /// Q-learning methods robust to time discretization"), so k > 1 makes the action visible to
    /// the critic.
    pub action_repeat: usize,
    /// The policy a run reports and evaluates: "actor" (π, default) or "target" (π', the Polyak
    /// average of the actor's recent iterates with weight τ, which smooths SGD's final-iterate
    /// noise; Polyak & Juditsky 1992).
    pub final_policy: FinalPolicy,
}

/// Which network is the learned policy at the end of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FinalPolicy {
    /// π.
    Actor,
    /// π'.
    Target,
}

/// The scalar the networks train in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    /// Single precision.
    F32,
    /// Double precision.
    F64,
}

impl Precision {
    /// The precision of the scalar `T`.
    pub fn of<T: Real>() -> Precision {
        if T::NAME == "f32" {
            Precision::F32
        } else {
            Precision::F64
        }
    }

    /// "f32" or "f64".
    pub fn as_str(self) -> &'static str {
        match self {
            Precision::F32 => "f32",
            Precision::F64 => "f64",
        }
    }
}

impl Default for DdpgConfig {
    fn default() -> Self {
        DdpgConfig {
            episodes: 300,
            steps: 100,
            batch: 16,
            actor_lr: 1e-4,
            critic_lr: 1e-4,
            tau: 1e-3,
            noise_var: 0.02,
            hidden: vec![300, 300],
            buffer: 100_000,
            reset_buffer_each_episode: false,
            checkpoint_every: 50,
            seed: 0,
            max_loss: 1e8,
            precision: Precision::F32,
            action_repeat: 1,
            final_policy: FinalPolicy::Actor,
        }
    }
}

impl DdpgConfig {
    /// The first field, among those that change the trajectory (all but `episodes`,
    /// `checkpoint_every`, `max_loss` and `final_policy`), where `self` and `other` differ: its name
    /// and both values.
    pub fn trajectory_mismatch(
        &self,
        other: &DdpgConfig,
    ) -> Option<(&'static str, String, String)> {
        macro_rules! cmp {
            ($($f:ident),*) => {$(
                // exact: a resumed run must use the same bits
                #[allow(clippy::float_cmp)]
                if self.$f != other.$f {
                    return Some((concat!("ddpg.", stringify!($f)), format!("{:?}", self.$f), format!("{:?}", other.$f)));
                }
            )*};
        }
        cmp!(
            steps,
            batch,
            actor_lr,
            critic_lr,
            tau,
            noise_var,
            hidden,
            buffer,
            reset_buffer_each_episode,
            seed,
            precision,
            action_repeat
        );
        None
    }

    /// Checks every field.
    pub fn check(&self) -> Result<()> {
        for (name, v) in [
            ("ddpg.episodes", self.episodes),
            ("ddpg.steps", self.steps),
            ("ddpg.batch", self.batch),
            ("ddpg.buffer", self.buffer),
            ("ddpg.checkpoint_every", self.checkpoint_every),
            ("ddpg.action_repeat", self.action_repeat),
        ] {
            if v == 0 {
                return Err(Error::range(name, v, "≥ 1"));
            }
        }
        if self.action_repeat > 1_000_000 {
            return Err(Error::range(
                "ddpg.action_repeat",
                self.action_repeat,
                "1..=1000000",
            ));
        }
        check_positive("ddpg.actor_lr", self.actor_lr)?;
        check_positive("ddpg.critic_lr", self.critic_lr)?;
        check_open("ddpg.tau", self.tau, 0.0, 1.0 + 1e-12)?;
        if !(self.noise_var >= 0.0 && self.noise_var.is_finite()) {
            return Err(Error::range("ddpg.noise_var", self.noise_var, "[0, ∞)"));
        }
        if self.hidden.is_empty() || self.hidden.iter().any(|&h| h == 0 || h > 4096) {
            return Err(Error::range(
                "ddpg.hidden",
                format!("{:?}", self.hidden),
                "one or more widths in 1..=4096",
            ));
        }
        check_positive("ddpg.max_loss", self.max_loss)?;
        Ok(())
    }
}

/// Actor, critic, their targets and optimisers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct Agent<T: Real = f32> {
    /// π.
    pub actor: Mlp<T>,
    /// Q.
    pub critic: Mlp<T>,
    /// π'.
    pub actor_target: Mlp<T>,
    /// Q'.
    pub critic_target: Mlp<T>,
    /// The actor's Adam.
    pub actor_opt: Adam<T>,
    /// The critic's Adam.
    pub critic_opt: Adam<T>,
}

/// The replay buffer: rows (M, a, f̃, M') in a ring.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Buffer {
    /// Capacity.
    pub cap: usize,
    /// State dimension.
    pub sd: usize,
    /// Action dimension.
    pub ad: usize,
    /// Rows stored.
    pub len: usize,
    /// Next slot.
    pub next: usize,
    /// The rows, flat.
    #[serde(skip)]
    pub data: Vec<f64>,
}

impl Buffer {
    fn row(&self) -> usize {
        2 * self.sd + self.ad + 1
    }
    fn push(&mut self, m: &[f64], a: &[f64], r: f64, m2: &[f64]) {
        let w = self.row();
        if self.data.len() < self.cap * w {
            self.data.resize(self.cap * w, 0.0);
        }
        let o = self.next * w;
        self.data[o..o + self.sd].copy_from_slice(m);
        self.data[o + self.sd..o + self.sd + self.ad].copy_from_slice(a);
        self.data[o + self.sd + self.ad] = r;
        self.data[o + self.sd + self.ad + 1..o + w].copy_from_slice(m2);
        self.next = (self.next + 1) % self.cap;
        self.len = (self.len + 1).min(self.cap);
    }
}

/// One episode's line of the training curve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CurvePoint {
    /// Episode.
    pub episode: usize,
    /// Σ_t γ^t f̃_t along the (noisy) episode.
    pub ret: f64,
    /// Mean critic loss over the episode's updates.
    pub critic_loss: f64,
    /// Mean Q(M, π(M)) over the updates.
    pub actor_q: f64,
}

/// Reused buffers of the updates (not part of a checkpoint: only capacity).
#[derive(Debug, Clone)]
/// After the first update, an update allocates nothing: its time then does not depend on where
/// the allocator puts buffers (proofs/performance.md, "The fraction, paired").
pub struct Workspace<T: Real = f32> {
    gc: Vec<T>,
    ga: Vec<T>,
    tapes: [Tape<T>; 5],
    /// The minibatch's (M, a), M, f̃ and M', then the networks' inputs and outputs.
    ma: Vec<T>,
    ms: Vec<T>,
    r: Vec<T>,
    m2: Vec<T>,
    a2: Vec<T>,
    xa2: Vec<T>,
    y: Vec<T>,
    dq: Vec<T>,
    api: Vec<T>,
    xpi: Vec<T>,
    dout: Vec<T>,
    da: Vec<T>,
}

impl<T: Real> Default for Workspace<T> {
    fn default() -> Self {
        Workspace {
            gc: Vec::new(),
            ga: Vec::new(),
            tapes: Default::default(),
            ma: Vec::new(),
            ms: Vec::new(),
            r: Vec::new(),
            m2: Vec::new(),
            a2: Vec::new(),
            xa2: Vec::new(),
            y: Vec::new(),
            dq: Vec::new(),
            api: Vec::new(),
            xpi: Vec::new(),
            dout: Vec::new(),
            da: Vec::new(),
        }
    }
}

impl<T: Real> PartialEq for Workspace<T> {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

/// Everything a run needs to continue: a checkpoint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct TrainState<T: Real = f32> {
    /// The networks.
    pub agent: Agent<T>,
    /// The buffer.
    pub buffer: Buffer,
    /// The RNG.
    pub rng: Pcg64,
    /// Episodes done.
    pub episode: usize,
    /// Decisions done (each with one update; `action_repeat` simulator steps each).
    pub steps: u64,
    /// The curve.
    pub curve: Vec<CurvePoint>,
    /// The networks' scalar, checked when a checkpoint is loaded.
    pub precision: Precision,
    /// The file of this checkpoint's replay buffer (written before `state.json`, which names it,
    /// so that a state and its buffer always come from the same episode).
    #[serde(default = "default_buffer_file", skip_serializing)]
    pub buffer_file: String,
    /// The hyperparameters the run was started with; a resume with a different value of one that
    /// changes the trajectory is refused ([`DdpgConfig::trajectory_mismatch`]).
    #[serde(default)]
    pub config: Option<DdpgConfig>,
    /// The simulator's parameters (the model's config section), set by the runner; a resume on
    /// another model is refused.
    #[serde(default)]
    pub model_config: serde_json::Value,
    /// Reused buffers.
    #[serde(skip)]
    pub work: Workspace<T>,
}

fn output_of(bounds: (f64, f64)) -> Result<(Activation, f64)> {
    let (lo, hi) = bounds;
    if lo == 0.0 && hi > 0.0 {
        Ok((Activation::Sigmoid, hi))
    } else if hi > 0.0 && (lo + hi).abs() < 1e-12 * hi {
        Ok((Activation::Tanh, hi))
    } else {
        Err(Error::range(
            "action bounds",
            format!("[{lo}, {hi}]"),
            "[0, b] or [−b, b]",
        ))
    }
}

/// A fresh state for `sim` and `cfg`.
pub fn init<T: Real, S: ContinuousSimulator + ?Sized>(
    sim: &S,
    cfg: &DdpgConfig,
) -> Result<TrainState<T>> {
    cfg.check()?;
    check_precision::<T>(cfg)?;
    let (sd, ad) = (sim.state_dim(), sim.action_dim());
    crate::resources::check_memory(
        "ddpg.buffer",
        cfg.buffer,
        cfg.buffer as u64 * (2 * sd + ad + 1) as u64 * 8 * 2,
        "the replay buffer (and its checkpoint copy)",
    )?;
    let (out, scale) = output_of(sim.action_bounds())?;
    let mut rng = Pcg64::seed_from_u64(cfg.seed);
    let mut sizes_a = vec![sd];
    sizes_a.extend(&cfg.hidden);
    sizes_a.push(ad);
    let mut sizes_c = vec![sd + ad];
    sizes_c.extend(&cfg.hidden);
    sizes_c.push(1);
    let actor = Mlp::new(&sizes_a, Activation::Relu, out, scale, &mut rng);
    let critic = Mlp::new(
        &sizes_c,
        Activation::Relu,
        Activation::Identity,
        1.0,
        &mut rng,
    );
    let agent = Agent {
        actor_opt: Adam::new(actor.params.len(), cfg.actor_lr),
        critic_opt: Adam::new(critic.params.len(), cfg.critic_lr),
        actor_target: actor.clone(),
        critic_target: critic.clone(),
        actor,
        critic,
    };
    Ok(TrainState {
        agent,
        buffer: Buffer {
            cap: cfg.buffer,
            sd,
            ad,
            len: 0,
            next: 0,
            data: Vec::new(),
        },
        rng,
        episode: 0,
        steps: 0,
        curve: Vec::new(),
        precision: Precision::of::<T>(),
        buffer_file: default_buffer_file(),
        config: Some(cfg.clone()),
        model_config: serde_json::Value::Null,
        work: Workspace::default(),
    })
}

/// A standard normal draw (Box–Muller, from the seeded RNG).
fn normal(rng: &mut Pcg64) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// π(M), the deterministic action.
pub fn act<T: Real>(agent: &Agent<T>, m: &[f64]) -> Vec<f64> {
    act_with(agent, m, &mut Tape::default())
}

/// The final policy's action: π(M) or π'(M) as `which` says.
pub fn act_final<T: Real>(agent: &Agent<T>, which: FinalPolicy, m: &[f64]) -> Vec<f64> {
    let net = match which {
        FinalPolicy::Actor => &agent.actor,
        FinalPolicy::Target => &agent.actor_target,
    };
    let x: Vec<T> = m.iter().map(|&v| T::of(v)).collect();
    net.forward(&x, 1, &mut Tape::default())
        .iter()
        .map(|v| v.f64())
        .collect()
}

fn act_with<T: Real>(agent: &Agent<T>, m: &[f64], t: &mut Tape<T>) -> Vec<f64> {
    let x: Vec<T> = m.iter().map(|&v| T::of(v)).collect();
    agent
        .actor
        .forward(&x, 1, t)
        .iter()
        .map(|v| v.f64())
        .collect()
}

fn default_buffer_file() -> String {
    "buffer.bin".into()
}

/// The configured precision must be the state's scalar.
fn check_precision<T: Real>(cfg: &DdpgConfig) -> Result<()> {
    if cfg.precision != Precision::of::<T>() {
        return Err(Error::range(
            "ddpg.precision",
            cfg.precision.as_str(),
            T::NAME,
        ));
    }
    Ok(())
}

/// Statistics of one update.
#[derive(Debug, Clone, Copy)]
pub struct UpdateStats {
    /// The critic loss.
    pub critic_loss: f64,
    /// Mean Q(M, π(M)).
    pub actor_q: f64,
}

/// One DDPG update on a minibatch drawn from the buffer: critic, actor, soft targets.
pub fn update<T: Real>(
    agent: &mut Agent<T>,
    buf: &Buffer,
    cfg: &DdpgConfig,
    gamma: f64,
    rng: &mut Pcg64,
    work: &mut Workspace<T>,
) -> UpdateStats {
    super::nn::flush_subnormals(|| update_impl(agent, buf, cfg, gamma, rng, work))
}

fn update_impl<T: Real>(
    agent: &mut Agent<T>,
    buf: &Buffer,
    cfg: &DdpgConfig,
    gamma: f64,
    rng: &mut Pcg64,
    work: &mut Workspace<T>,
) -> UpdateStats {
    let (sd, ad, w) = (buf.sd, buf.ad, buf.row());
    let nb = cfg.batch;
    let Workspace {
        gc,
        ga,
        tapes,
        ma,
        ms,
        r,
        m2,
        a2,
        xa2,
        y,
        dq,
        api,
        xpi,
        dout,
        da,
    } = work;
    for v in [&mut *ma, &mut *ms, &mut *r, &mut *m2, &mut *xa2, &mut *xpi] {
        v.clear();
    }
    for _ in 0..nb {
        let i = rng.random_range(0..buf.len);
        let row = &buf.data[i * w..(i + 1) * w];
        ma.extend(row[..sd + ad].iter().map(|&v| T::of(v)));
        ms.extend(row[..sd].iter().map(|&v| T::of(v)));
        r.push(T::of(row[sd + ad]));
        m2.extend(row[sd + ad + 1..].iter().map(|&v| T::of(v)));
    }
    // y_i = f̃_i + γ Q'(M_{i+1}, π'(M_{i+1}))
    let [t, tc, ta, tq, _] = tapes;
    a2.clear();
    a2.extend_from_slice(agent.actor_target.forward(m2, nb, t));
    for i in 0..nb {
        xa2.extend_from_slice(&m2[i * sd..(i + 1) * sd]);
        xa2.extend_from_slice(&a2[i * ad..(i + 1) * ad]);
    }
    let q2 = agent.critic_target.forward(xa2, nb, t);
    let g = T::of(gamma);
    y.clear();
    y.extend((0..nb).map(|i| r[i] + g * q2[i]));
    // critic: minimise (1/N) Σ (y − Q)²
    let q = agent.critic.forward(ma, nb, tc);
    let loss = q
        .iter()
        .zip(y.iter())
        .map(|(&a, &b)| (a - b).f64().powi(2))
        .sum::<f64>()
        / nb as f64;
    let two_n = T::of(2.0 / nb as f64);
    dq.clear();
    dq.extend(q.iter().zip(y.iter()).map(|(&a, &b)| two_n * (a - b)));
    gc.resize(agent.critic.params.len(), T::ZERO); // overwritten by backward
    agent.critic.backward(tc, dq, gc, None);
    // critic step and its target's soft update in one pass (the target is not read again here)
    agent.critic_opt.step_and_track(
        &mut agent.critic.params,
        gc,
        &mut agent.critic_target.params,
        cfg.tau,
    );
    // actor: ascend (1/N) Σ Q(M, π(M)), i.e. descend its negative through ∇_a Q
    api.clear();
    api.extend_from_slice(agent.actor.forward(ms, nb, ta));
    for i in 0..nb {
        xpi.extend_from_slice(&ms[i * sd..(i + 1) * sd]);
        xpi.extend_from_slice(&api[i * ad..(i + 1) * ad]);
    }
    let qpi = agent.critic.forward(xpi, nb, tq);
    let actor_q = qpi.iter().map(|v| v.f64()).sum::<f64>() / nb as f64;
    dout.clear();
    dout.resize(nb, T::of(-1.0 / nb as f64));
    da.clear();
    da.resize(nb * ad, T::ZERO);
    agent.critic.backward_input_cols(tq, dout, sd..sd + ad, da);
    ga.resize(agent.actor.params.len(), T::ZERO); // overwritten by backward
    agent.actor.backward(ta, da, ga, None);
    agent.actor_opt.step_and_track(
        &mut agent.actor.params,
        ga,
        &mut agent.actor_target.params,
        cfg.tau,
    );
    UpdateStats {
        critic_loss: loss,
        actor_q,
    }
}

/// Trains from `state` until `state.episode == until` (≤ cfg.episodes), calling `checkpoint` every
/// `cfg.checkpoint_every` episodes and `tick` after each episode.
pub fn train<R, S, C, K>(
    sim: &S,
    cfg: &DdpgConfig,
    state: &mut TrainState<R>,
    until: usize,
    mut checkpoint: C,
    mut tick: K,
) -> Result<()>
where
    R: Real,
    S: ContinuousSimulator + ?Sized,
    C: FnMut(&TrainState<R>) -> Result<()>,
    K: FnMut(&TrainState<R>),
{
    cfg.check()?;
    check_precision::<R>(cfg)?;
    if let Some(rec) = &state.config {
        if let Some((field, now, was)) = cfg.trajectory_mismatch(rec) {
            return Err(Error::range(
                field,
                now,
                format!("{was}, the value this state (checkpoint) was trained with; a resumed run must keep it"),
            ));
        }
    }
    let (lo, hi) = sim.action_bounds();
    let sd = sim.state_dim();
    let std = cfg.noise_var.sqrt();
    let g1 = sim.gamma();
    let k = cfg.action_repeat;
    // the discount per decision
    let g = g1.powi(k as i32);
    let mut next = vec![0.0; sd];
    let mut cur = vec![0.0; sd];
    while state.episode < until.min(cfg.episodes) {
        crate::progress::check_cancelled()?;
        let ep = state.episode;
        if cfg.reset_buffer_each_episode {
            state.buffer.len = 0;
            state.buffer.next = 0;
        }
        let mut m = sim.sample_initial(&mut state.rng);
        let (mut ret, mut disc) = (0.0, 1.0);
        let (mut lsum, mut qsum, mut nupd) = (0.0, 0.0, 0usize);
        for _ in 0..cfg.steps {
            let mut a = act_with(&state.agent, &m, &mut state.work.tapes[4]);
            if let Some(bad) = a.iter().find(|v| !v.is_finite()) {
                return Err(Error::Diverged {
                    episode: ep,
                    quantity: "actor output".into(),
                    value: bad.to_string(),
                });
            }
            for v in a.iter_mut() {
                *v = (*v + std * normal(&mut state.rng)).clamp(lo, hi);
            }
            let mut rwd = sim.sample_step(&m, &a, &mut state.rng, &mut next);
            let mut dk = 1.0;
            for _ in 1..k {
                dk *= g1;
                std::mem::swap(&mut cur, &mut next);
                rwd += dk * sim.sample_step(&cur, &a, &mut state.rng, &mut next);
            }
            ret += disc * rwd;
            disc *= g;
            state.buffer.push(&m, &a, rwd, &next);
            std::mem::swap(&mut m, &mut next);
            state.steps += 1;
            if state.buffer.len >= cfg.batch {
                let st = update(
                    &mut state.agent,
                    &state.buffer,
                    cfg,
                    g,
                    &mut state.rng,
                    &mut state.work,
                );
                if !st.critic_loss.is_finite() || st.critic_loss > cfg.max_loss {
                    return Err(Error::Diverged {
                        episode: ep,
                        quantity: "critic loss".into(),
                        value: st.critic_loss.to_string(),
                    });
                }
                lsum += st.critic_loss;
                qsum += st.actor_q;
                nupd += 1;
            }
        }
        if !state.agent.actor.is_finite() || !state.agent.critic.is_finite() {
            return Err(Error::Diverged {
                episode: ep,
                quantity: "network parameters".into(),
                value: "NaN or ∞".into(),
            });
        }
        let k = nupd.max(1) as f64;
        state.curve.push(CurvePoint {
            episode: ep,
            ret,
            critic_loss: lsum / k,
            actor_q: qsum / k,
        });
        state.episode += 1;
        tick(state);
        if state.episode % cfg.checkpoint_every == 0 || state.episode == cfg.episodes {
            checkpoint(state)?;
        }
    }
    Ok(())
}

/// Writes a checkpoint: the buffer's rows as little-endian f64 in `buffer-<episode>.bin`, then
/// `state.json` (networks, optimisers, RNG, curve; floats round-trip exactly), which names that
/// buffer file. Each is written to a temporary file and renamed, the buffer first, so a kill at any
/// point leaves the previous pair or the new one, never a state with another episode's buffer;
/// older buffer files are removed afterwards.
pub fn save<T: Real>(state: &TrainState<T>, dir: &std::path::Path) -> Result<()> {
    let name = format!("buffer-{}.bin", state.episode);
    let tmp = dir.join(format!("{name}.tmp"));
    let used = state.buffer.len.max(state.buffer.next) * state.buffer.row();
    let bytes: Vec<u8> = state.buffer.data[..used.min(state.buffer.data.len())]
        .iter()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    std::fs::write(&tmp, bytes).map_err(|e| Error::io("write", &tmp, e))?;
    std::fs::rename(&tmp, dir.join(&name)).map_err(|e| Error::io("write", dir.join(&name), e))?;
    #[derive(Serialize)]
    #[serde(bound = "")]
    struct Head<'a, T: Real> {
        #[serde(flatten)]
        state: &'a TrainState<T>,
        buffer_file: &'a str,
    }
    let head = Head {
        state,
        buffer_file: &name,
    };
    let tmpj = dir.join("state.json.tmp");
    std::fs::write(
        &tmpj,
        serde_json::to_string(&head).expect("state serialises"),
    )
    .map_err(|e| Error::io("write", &tmpj, e))?;
    std::fs::rename(&tmpj, dir.join("state.json"))
        .map_err(|e| Error::io("write", dir.join("state.json"), e))?;
    if let Ok(entries) = std::fs::read_dir(dir) {
        for e in entries.flatten() {
            let f = e.file_name().to_string_lossy().to_string();
            if f != name && f.starts_with("buffer") && f.ends_with(".bin") {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
    Ok(())
}

/// Reads a checkpoint written by [`save`]; None if there is none.
pub fn load<T: Real>(dir: &std::path::Path) -> Result<Option<TrainState<T>>> {
    let sj = dir.join("state.json");
    if !sj.exists() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(&sj).map_err(|e| Error::io("read", &sj, e))?;
    #[derive(Deserialize)]
    struct Head {
        precision: Precision,
    }
    let bad = |e: serde_json::Error| Error::Config {
        path: sj.display().to_string(),
        message: e.to_string(),
    };
    let head: Head = serde_json::from_str(&text).map_err(bad)?;
    if head.precision != Precision::of::<T>() {
        return Err(Error::range(
            "ddpg.precision",
            T::NAME,
            format!(
                "{} (the checkpoint in {})",
                head.precision.as_str(),
                dir.display()
            ),
        ));
    }
    let mut st: TrainState<T> = serde_json::from_str(&text).map_err(bad)?;
    let bp = dir.join(&st.buffer_file);
    let bytes = std::fs::read(&bp).map_err(|e| Error::io("read", &bp, e))?;
    let want = st.buffer.len.max(st.buffer.next) * st.buffer.row() * 8;
    if bytes.len() != want {
        return Err(Error::Config {
            path: bp.display().to_string(),
            message: format!(
                "the buffer has {} bytes, the state in state.json expects {want}",
                bytes.len()
            ),
        });
    }
    let mut data: Vec<f64> = bytes
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
        .collect();
    data.resize(st.buffer.cap * st.buffer.row(), 0.0);
    st.buffer.data = data;
    Ok(Some(st))
}

/// A trained network as a policy: the feedback is the network's output (a relaxed feedback or a
/// velocity field).
pub struct NetPolicy<T: Real> {
    /// The network (the actor or its Polyak-averaged target).
    pub net: super::nn::Mlp<T>,
}

impl<T: Real> crate::model::Policy for NetPolicy<T> {
    fn feedback(&self, mu: &[f64]) -> crate::model::Feedback {
        let x: Vec<T> = mu.iter().map(|&v| T::of(v)).collect();
        crate::model::Feedback::Vector(
            self.net
                .forward(&x, 1, &mut Tape::default())
                .iter()
                .map(|v| v.f64())
                .collect(),
        )
    }
}

/// The final policy of a training state, as `which` says.
pub fn final_policy<T: Real>(agent: &Agent<T>, which: FinalPolicy) -> NetPolicy<T> {
    NetPolicy {
        net: match which {
            FinalPolicy::Actor => agent.actor.clone(),
            FinalPolicy::Target => agent.actor_target.clone(),
        },
    }
}

/// DDPG as a [`crate::learn::Learner`] on a continuous-action simulator: a budget of B calls runs
/// ⌊B / (steps·action_repeat)⌋ episodes of the config (whose `episodes` the budget overrides)
/// from a fresh state, without checkpoints (`mfrl ddpg` is the checkpointed runner).
#[derive(Debug, Clone)]
pub struct DdpgLearner {
    /// The hyperparameters (checked at construction).
    pub cfg: DdpgConfig,
}

impl DdpgLearner {
    /// Checks the config.
    pub fn new(cfg: DdpgConfig) -> Result<Self> {
        cfg.check()?;
        Ok(DdpgLearner { cfg })
    }

    fn per_episode(&self) -> u64 {
        (self.cfg.steps * self.cfg.action_repeat) as u64
    }

    fn learn_as<T: Real>(
        &self,
        sim: &dyn ContinuousSimulator,
        episodes: usize,
        seed: u64,
    ) -> Result<crate::learn::Learned> {
        let cfg = DdpgConfig {
            episodes,
            seed,
            precision: Precision::of::<T>(),
            ..self.cfg.clone()
        };
        let start = std::time::Instant::now();
        let mut st = init::<T, _>(sim, &cfg)?;
        // a diverged run is an outcome: its report says so, and the harness does not evaluate it
        let (status, status_note) = match train(sim, &cfg, &mut st, episodes, |_| Ok(()), |_| {}) {
            Ok(_) => (crate::learn::TrainingStatus::Completed, None),
            Err(e @ Error::Diverged { .. }) => {
                (crate::learn::TrainingStatus::Diverged, Some(e.to_string()))
            }
            Err(e) => return Err(e),
        };
        let per = self.per_episode();
        Ok(crate::learn::Learned {
            policy: Box::new(final_policy(&st.agent, cfg.final_policy)),
            q_table: None,
            report: crate::learn::TrainingReport {
                status,
                status_note,
                learner: "ddpg".into(),
                calls: st.steps * cfg.action_repeat as u64,
                updates: st.steps,
                seconds: start.elapsed().as_secs_f64(),
                curve_label: "episode return (with exploration noise)".into(),
                curve: st
                    .curve
                    .iter()
                    .map(|c| crate::learn::CurvePoint {
                        calls: (c.episode as u64 + 1) * per,
                        value: c.ret,
                    })
                    .collect(),
                details: serde_json::json!({"episodes": episodes, "precision": cfg.precision,
                    "final_policy": cfg.final_policy, "last_critic_loss": st.curve.last().map(|c| c.critic_loss)}),
            },
        })
    }
}

impl crate::learn::Learner for DdpgLearner {
    fn name(&self) -> String {
        "ddpg".into()
    }
    fn env_kind(&self) -> crate::learn::EnvKind {
        crate::learn::EnvKind::Continuous
    }
    fn min_budget(&self, _env: crate::learn::Env<'_>) -> u64 {
        self.per_episode()
    }
    fn learn(
        &self,
        env: crate::learn::Env<'_>,
        budget: u64,
        seed: u64,
    ) -> Result<crate::learn::Learned> {
        let crate::learn::Env::Continuous(sim) = env else {
            return Err(crate::learn::wrong_env("ddpg", env.kind()));
        };
        let per = self.per_episode();
        if budget < per {
            return Err(crate::learn::budget_too_small(
                budget,
                per,
                "one episode: steps × action_repeat",
            ));
        }
        let episodes = (budget / per) as usize;
        match self.cfg.precision {
            Precision::F32 => self.learn_as::<f32>(sim, episodes, seed),
            Precision::F64 => self.learn_as::<f64>(sim, episodes, seed),
        }
    }
}

/// DDPG's registry entry: its settings are [`DdpgConfig`], defaulting to the context's (the
/// suite's network for the model).
pub fn entries() -> Vec<crate::learn::registry::LearnerEntry> {
    vec![crate::learn::registry::LearnerEntry::new(
        "ddpg",
        "DDPG (Algorithm 2) on the continuous-action view",
        crate::learn::EnvKind::Continuous,
        false,
        |ctx| ctx.ddpg.clone(),
        |cfg: DdpgConfig, _| Ok(Box::new(DdpgLearner::new(cfg)?) as Box<dyn crate::learn::Learner>),
    )]
}
