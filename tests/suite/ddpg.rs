//! DDPG (Algorithm 2): same seed, same bits; a resumed run ends with the same bits as an
//! uninterrupted one; a NaN stops the run with an error naming the episode; a short run improves
//! the cyber value; the CLI writes its files and keeps its JSON fields.

use std::process::Command;

use mfrl::learn::ddpg::{
    act, act_final, init, load, save, train, DdpgConfig, FinalPolicy, Precision, TrainState,
};
use mfrl::learn::kernels::Isa;
use mfrl::learn::nn::Real;
use mfrl::model::cyber::{Cyber, CyberParams, RelaxedCyber};
use mfrl::model::swarm::{SwarmParams, SwarmSim};
use mfrl::model::ContinuousSimulator;

fn small() -> DdpgConfig {
    DdpgConfig {
        episodes: 6,
        steps: 30,
        hidden: vec![16, 16],
        buffer: 500,
        checkpoint_every: 2,
        ..DdpgConfig::default()
    }
}

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("mfrl-ddpg-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The bits of each value (f32 widens to f64 exactly).
fn bits<T: Real>(v: &[T]) -> Vec<u64> {
    v.iter().map(|x| x.f64().to_bits()).collect()
}

fn precision<T: Real>() -> Precision {
    if T::NAME == "f32" {
        Precision::F32
    } else {
        Precision::F64
    }
}

fn resume_matches<T: Real, S: ContinuousSimulator>(sim: &S, name: &str) {
    let cfg = DdpgConfig {
        precision: precision::<T>(),
        ..small()
    };
    let mut full = init::<T, _>(sim, &cfg).unwrap();
    train(sim, &cfg, &mut full, 6, |_| Ok(()), |_| {}).unwrap();
    let dir = tmp(&format!("{name}-{}", T::NAME));
    let mut part = init::<T, _>(sim, &cfg).unwrap();
    train(sim, &cfg, &mut part, 3, |s| save(s, &dir), |_| {}).unwrap();
    save(&part, &dir).unwrap();
    drop(part);
    let mut back = load::<T>(&dir).unwrap().expect("a checkpoint");
    assert_eq!(back.episode, 3);
    train(sim, &cfg, &mut back, 6, |_| Ok(()), |_| {}).unwrap();
    assert_eq!(
        bits(&back.agent.actor.params),
        bits(&full.agent.actor.params),
        "{name}: actor"
    );
    assert_eq!(
        bits(&back.agent.critic.params),
        bits(&full.agent.critic.params),
        "{name}: critic"
    );
    assert_eq!(
        bits(&back.agent.critic_target.params),
        bits(&full.agent.critic_target.params)
    );
    assert_eq!(back.curve, full.curve);
}

#[test]
fn resume_gives_the_same_bits_cyber() {
    let sim = RelaxedCyber::new(Cyber::default_model()).unwrap();
    resume_matches::<f32, _>(&sim, "cyber");
    resume_matches::<f64, _>(&sim, "cyber");
}

/// A checkpoint written in f32 does not load as f64: the error names `ddpg.precision`.
#[test]
fn checkpoint_of_another_precision_is_refused() {
    let sim = RelaxedCyber::new(Cyber::default_model()).unwrap();
    let cfg = small();
    let st: TrainState<f32> = init(&sim, &cfg).unwrap();
    let dir = tmp("precision");
    save(&st, &dir).unwrap();
    let e = load::<f64>(&dir).unwrap_err().to_string();
    assert!(e.contains("ddpg.precision") && e.contains("f32"), "{e}");
    assert!(load::<f32>(&dir).unwrap().is_some());
    // and a config asking for f64 does not train an f32 state
    let cfg64 = DdpgConfig {
        precision: Precision::F64,
        ..small()
    };
    let e = init::<f32, _>(&sim, &cfg64).unwrap_err().to_string();
    assert!(e.contains("ddpg.precision"), "{e}");
}

#[test]
fn resume_gives_the_same_bits_swarm() {
    let sim = SwarmSim::new(
        SwarmParams {
            n_p: 16,
            ..SwarmParams::default()
        }
        .build()
        .unwrap(),
    );
    resume_matches::<f32, _>(&sim, "swarm");
}

#[test]
fn same_seed_same_bits_other_seed_differs() {
    let sim = RelaxedCyber::new(Cyber::default_model()).unwrap();
    let run = |seed| {
        let cfg = DdpgConfig { seed, ..small() };
        let mut s = init::<f32, _>(&sim, &cfg).unwrap();
        train(&sim, &cfg, &mut s, 3, |_| Ok(()), |_| {}).unwrap();
        bits(&s.agent.actor.params)
    };
    assert_eq!(run(1), run(1));
    assert_ne!(run(1), run(2));
}

/// A NaN in the critic's weights (bad input is rejected before training, so we poison the state)
/// stops the run with an error that names the episode and the quantity, not a silent NaN policy.
#[test]
fn nan_stops_the_run_with_the_episode() {
    let sim = RelaxedCyber::new(Cyber::default_model()).unwrap();
    let cfg = small();
    let mut s = init(&sim, &cfg).unwrap();
    train(&sim, &cfg, &mut s, 2, |_| Ok(()), |_| {}).unwrap();
    s.agent.critic.params[0] = f32::NAN;
    let e = train(&sim, &cfg, &mut s, 6, |_| Ok(()), |_| {})
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("diverged at episode 2") && e.contains("critic loss"),
        "{e}"
    );
}

#[test]
fn bad_hyperparameters() {
    let sim = RelaxedCyber::new(Cyber::default_model()).unwrap();
    for cfg in [
        DdpgConfig {
            batch: 0,
            ..small()
        },
        DdpgConfig {
            actor_lr: -1.0,
            ..small()
        },
        DdpgConfig {
            tau: 0.0,
            ..small()
        },
        DdpgConfig {
            noise_var: f64::NAN,
            ..small()
        },
        DdpgConfig {
            hidden: vec![],
            ..small()
        },
    ] {
        assert!(init::<f32, _>(&sim, &cfg).is_err());
    }
    let _ = CyberParams::default();
}

fn cli(args: &[&str]) -> serde_json::Value {
    let out = Command::new(env!("CARGO_BIN_EXE_mfrl"))
        .args(args)
        .arg("--json")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// `MFRL_ISA` caps the kernels' and Adam's instruction set: 10 episodes of the quick cyber run
/// leave the same state.json (networks, moments, RNG) byte for byte on the portable loop, on AVX2,
/// under the cap avx512 and on the CPU's best, unset or set empty (run.json's `kernels` names the
/// one that ran); a value that names no instruction set, or is not UTF-8, exits 2 and names the
/// variable.
#[test]
fn every_instruction_set_gives_the_same_run() {
    let cfgp = format!(
        "{}/configs/ddpg-cyber-quick.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let run = |isa: Option<&std::ffi::OsStr>| {
        let name = isa.map_or("best".into(), |v| v.to_string_lossy().into_owned());
        let d = tmp(&format!("isa-{}", name.replace('\u{fffd}', "-bad")));
        let mut c = Command::new(env!("CARGO_BIN_EXE_mfrl"));
        c.args([
            "ddpg",
            "--config",
            &cfgp,
            "--stop-after",
            "10",
            "--json",
            "--out",
        ])
        .arg(&d);
        match isa {
            Some(v) => c.env("MFRL_ISA", v),
            None => c.env_remove("MFRL_ISA"),
        };
        let out = c.output().unwrap();
        (out, d)
    };
    let (out, best) = run(None);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let state = std::fs::read(best.join("state.json")).unwrap();
    let kernels = |d: &std::path::Path| {
        let info: serde_json::Value =
            serde_json::from_slice(&std::fs::read(d.join("run.json")).unwrap()).unwrap();
        info["kernels"].as_str().unwrap().to_string()
    };
    let uncapped = Isa::ALL.into_iter().find(|i| i.supported()).unwrap();
    assert_eq!(kernels(&best), uncapped.name());
    // every name (avx512 on a CPU without it runs the best below it), and the empty value, which
    // is no cap
    for isa in ["avx512", "avx2", "portable", ""] {
        let (out, d) = run(Some(isa.as_ref()));
        assert!(
            out.status.success(),
            "{isa}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        // the cap ran: the best instruction set at or below it
        let ran = Isa::ALL
            .into_iter()
            .skip_while(|i| !isa.is_empty() && i.name() != isa)
            .find(|i| i.supported())
            .unwrap();
        assert_eq!(kernels(&d), ran.name(), "MFRL_ISA={isa}");
        assert!(
            std::fs::read(d.join("state.json")).unwrap() == state,
            "MFRL_ISA={isa} changed the run's state"
        );
    }
    let (out, d) = run(Some("avx3".as_ref()));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("MFRL_ISA") && err.contains("avx512, avx2 or portable"),
        "{err}"
    );
    assert!(
        !d.join("state.json").exists(),
        "a refused run wrote a state"
    );
    // a value that is not UTF-8 is refused the same way (lossily printed), not ignored
    #[cfg(unix)]
    {
        use std::os::unix::ffi::OsStrExt;
        let (out, d) = run(Some(std::ffi::OsStr::from_bytes(b"avx2\xff")));
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(
            err.contains("MFRL_ISA") && err.contains("avx2\u{fffd}"),
            "{err}"
        );
        assert!(!d.join("state.json").exists());
    }
}

/// The quick cyber config improves the value (direction, not the final targets) and the CLI's
/// --stop-after / --resume pair ends where an uninterrupted run ends.
#[test]
fn cli_quick_cyber_and_resume() {
    let root = env!("CARGO_MANIFEST_DIR");
    let cfgp = format!("{root}/configs/ddpg-cyber-quick.toml");
    let (a, b) = (tmp("cli-a"), tmp("cli-b"));
    let full = cli(&[
        "ddpg",
        "--model",
        "cyber",
        "--config",
        &cfgp,
        "--out",
        a.to_str().unwrap(),
    ]);
    for f in [
        "episodes",
        "seconds",
        "steps_per_second",
        "final_distributions",
        "final_values",
        "reference_values",
        "value_gap",
    ] {
        assert!(!full[f].is_null(), "{f}");
    }
    assert_eq!(full["episodes"], 40);
    let first = cli(&[
        "ddpg",
        "--model",
        "cyber",
        "--config",
        &cfgp,
        "--out",
        b.to_str().unwrap(),
        "--stop-after",
        "20",
    ]);
    assert_eq!(first["episodes"], 20);
    let rest = cli(&[
        "ddpg",
        "--model",
        "cyber",
        "--config",
        &cfgp,
        "--out",
        b.to_str().unwrap(),
        "--resume",
    ]);
    assert_eq!(rest["resumed_from"], 20);
    assert_eq!(rest["final_values"], full["final_values"]);
    // direction: the mean relative gap to V* over the three starts after 40 episodes is below
    // half of that of the untrained actor (measured: 0.47 → 0.14)
    let zero = cli(&[
        "ddpg",
        "--model",
        "cyber",
        "--config",
        &cfgp,
        "--out",
        tmp("cli-c").to_str().unwrap(),
        "--stop-after",
        "0",
    ]);
    let mean = |r: &serde_json::Value| {
        (0..3)
            .map(|k| r["value_gap"][k].as_f64().unwrap())
            .sum::<f64>()
            / 3.0
    };
    assert!(
        mean(&full) < 0.5 * mean(&zero),
        "{} vs {}",
        mean(&full),
        mean(&zero)
    );
    for f in [
        "curve.csv",
        "flow_0.svg",
        "training_return.svg",
        "summary.json",
        "state.json",
    ] {
        assert!(a.join(f).exists(), "{f}");
    }
}

/// With `action_repeat = k` each stored transition is k simulator steps under the held action: the
/// reward is Σ_{j<k} γʲ f̃_j and M' the state after k steps (recomputed here from the stored M, a).
#[test]
fn action_repeat_stores_k_step_transitions() {
    let sim = RelaxedCyber::new(Cyber::default_model()).unwrap();
    let cfg = DdpgConfig {
        episodes: 1,
        steps: 5,
        action_repeat: 3,
        ..small()
    };
    let mut s = init::<f32, _>(&sim, &cfg).unwrap();
    train(&sim, &cfg, &mut s, 1, |_| Ok(()), |_| {}).unwrap();
    assert_eq!(s.buffer.len, 5);
    let (sd, ad) = (s.buffer.sd, s.buffer.ad);
    let w = 2 * sd + ad + 1;
    let mut rng = <rand_pcg::Pcg64 as rand::SeedableRng>::seed_from_u64(0);
    let g = sim.gamma();
    for i in 0..5 {
        let row = &s.buffer.data[i * w..(i + 1) * w];
        let (m, a) = (&row[..sd], &row[sd..sd + ad]);
        let (mut cur, mut next) = (m.to_vec(), vec![0.0; sd]);
        let (mut r, mut d) = (0.0, 1.0);
        for _ in 0..3 {
            r += d * sim.sample_step(&cur, a, &mut rng, &mut next);
            d *= g;
            std::mem::swap(&mut cur, &mut next);
        }
        assert_eq!(row[sd + ad].to_bits(), r.to_bits(), "reward of row {i}");
        assert_eq!(bits(&row[sd + ad + 1..]), bits(&cur), "M' of row {i}");
        if i > 0 {
            // consecutive rows chain: this row's M is the previous row's M'
            let prev = &s.buffer.data[(i - 1) * w..i * w];
            assert_eq!(bits(&prev[sd + ad + 1..]), bits(m));
        }
    }
    assert!(DdpgConfig {
        action_repeat: 2_000_000,
        ..small()
    }
    .check()
    .unwrap_err()
    .to_string()
    .contains("1..=1000000"));
    assert!(DdpgConfig {
        action_repeat: 0,
        ..small()
    }
    .check()
    .unwrap_err()
    .to_string()
    .contains("ddpg.action_repeat"));
}

/// After its first update a DDPG update allocates nothing (its buffers live in the `Workspace`
/// and the `Tape`s), in f32 and f64, so its time does not depend on where the allocator puts
/// buffers (proofs/performance.md, "The cause, and the fix"). The first update does allocate,
/// which shows that the count sees the update's allocations.
#[test]
fn a_warm_update_allocates_nothing() {
    fn check<T: Real>() {
        let sim = RelaxedCyber::new(Cyber::default_model()).unwrap();
        let cfg = DdpgConfig {
            precision: precision::<T>(),
            ..small()
        };
        let mut s = init::<T, _>(&sim, &cfg).unwrap();
        train(&sim, &cfg, &mut s, 1, |_| Ok(()), |_| {}).unwrap();
        let mut work = mfrl::learn::ddpg::Workspace::<T>::default();
        let mut step = |s: &mut TrainState<T>| {
            let before = super::allocations_here();
            std::hint::black_box(mfrl::learn::ddpg::update(
                &mut s.agent,
                &s.buffer,
                &cfg,
                0.9,
                &mut s.rng,
                &mut work,
            ));
            super::allocations_here() - before
        };
        assert!(step(&mut s) > 0, "{}: the first update allocates", T::NAME);
        for _ in 0..3 {
            assert_eq!(step(&mut s), 0, "{}: a warm update allocated", T::NAME);
        }
    }
    check::<f32>();
    check::<f64>();
}

/// `final_policy = "target"` evaluates π' (the target actor), "actor" evaluates π; after training
/// they differ.
#[test]
fn final_policy_picks_the_network() {
    let sim = RelaxedCyber::new(Cyber::default_model()).unwrap();
    let cfg = small();
    let mut s = init::<f32, _>(&sim, &cfg).unwrap();
    train(&sim, &cfg, &mut s, 3, |_| Ok(()), |_| {}).unwrap();
    let m = [0.25; 4];
    let pi = act_final(&s.agent, FinalPolicy::Actor, &m);
    let pit = act_final(&s.agent, FinalPolicy::Target, &m);
    assert_eq!(bits(&pi), bits(&act(&s.agent, &m)));
    let mut swapped = s.agent.clone();
    std::mem::swap(&mut swapped.actor, &mut swapped.actor_target);
    assert_eq!(bits(&pit), bits(&act(&swapped, &m)));
    assert_ne!(bits(&pi), bits(&pit));
}

/// A checkpoint's state and buffer are a pair: a kill after the new buffer is written but before the
/// new state.json leaves the previous state, which still loads with its own buffer; a state whose
/// buffer file is missing or truncated is refused with the file named.
#[test]
fn checkpoint_pair_is_atomic() {
    let sim = RelaxedCyber::new(Cyber::default_model()).unwrap();
    let cfg = small();
    let dir = tmp("pair");
    let mut s = init::<f32, _>(&sim, &cfg).unwrap();
    train(&sim, &cfg, &mut s, 2, |_| Ok(()), |_| {}).unwrap();
    save(&s, &dir).unwrap();
    assert!(dir.join("buffer-2.bin").exists());
    // the next checkpoint's buffer lands, then the process dies before state.json is renamed
    train(&sim, &cfg, &mut s, 4, |_| Ok(()), |_| {}).unwrap();
    std::fs::write(dir.join("buffer-4.bin"), vec![0u8; 16]).unwrap();
    let back = load::<f32>(&dir).unwrap().unwrap();
    assert_eq!(back.episode, 2);
    assert_eq!(back.buffer_file, "buffer-2.bin");
    // a torn buffer is refused
    std::fs::write(dir.join("buffer-2.bin"), vec![0u8; 16]).unwrap();
    let e = load::<f32>(&dir).unwrap_err().to_string();
    assert!(e.contains("buffer-2.bin"), "{e}");
    // saving again writes a consistent pair and removes stale buffers
    save(&s, &dir).unwrap();
    assert_eq!(load::<f32>(&dir).unwrap().unwrap().episode, 4);
    assert!(!dir.join("buffer-2.bin").exists());
}

/// A resume with a hyperparameter that changes the trajectory is refused, naming the field and
/// both values; a longer `episodes` is what resuming is for and is accepted.
#[test]
fn resume_with_other_hyperparameters_is_refused() {
    let sim = RelaxedCyber::new(Cyber::default_model()).unwrap();
    let cfg = small();
    let mut s = init::<f32, _>(&sim, &cfg).unwrap();
    train(&sim, &cfg, &mut s, 2, |_| Ok(()), |_| {}).unwrap();
    let other = DdpgConfig {
        batch: 32,
        ..small()
    };
    let e = train(&sim, &other, &mut s, 4, |_| Ok(()), |_| {})
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("ddpg.batch") && e.contains("32") && e.contains("16"),
        "{e}"
    );
    let e = train(
        &sim,
        &DdpgConfig { seed: 9, ..small() },
        &mut s,
        4,
        |_| Ok(()),
        |_| {},
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("ddpg.seed"), "{e}");
    let longer = DdpgConfig {
        episodes: 10,
        ..small()
    };
    train(&sim, &longer, &mut s, 3, |_| Ok(()), |_| {}).unwrap();
    assert_eq!(s.episode, 3);
}

/// Through the CLI: a checkpoint resumed with another model parameter is refused naming it, and
/// `--resume` with no checkpoint says so on stderr and starts fresh.
#[test]
fn cli_resume_checks() {
    let root = env!("CARGO_MANIFEST_DIR");
    let cfgp = format!("{root}/configs/ddpg-cyber-quick.toml");
    let dir = tmp("cli-resume");
    let run = |extra: &[&str], cfg: &str| {
        Command::new(env!("CARGO_BIN_EXE_mfrl"))
            .args([
                "ddpg",
                "--config",
                cfg,
                "--out",
                dir.to_str().unwrap(),
                "--json",
            ])
            .args(extra)
            .output()
            .unwrap()
    };
    let out = run(&["--resume", "--stop-after", "2"], &cfgp);
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("no checkpoint"));
    let other = dir.join("other.toml");
    let text = std::fs::read_to_string(&cfgp).unwrap() + "[cyber]\nlambda = 0.7\n";
    std::fs::write(&other, text).unwrap();
    let out = run(&["--resume"], other.to_str().unwrap());
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cyber.lambda"));
}

/// The three divergence branches, each reached and reported with the episode and the quantity: a
/// finite critic loss above `max_loss`; a NaN actor output; non-finite parameters at the end of an
/// episode (an infinite step size: the first update's loss is finite, its step is not).
#[test]
fn divergence_branches() {
    let sim = RelaxedCyber::new(Cyber::default_model()).unwrap();
    let cfg = DdpgConfig {
        max_loss: 1e-30,
        ..small()
    };
    let mut s = init::<f64, _>(
        &sim,
        &DdpgConfig {
            precision: Precision::F64,
            ..cfg.clone()
        },
    )
    .unwrap();
    let e = train(
        &sim,
        &DdpgConfig {
            precision: Precision::F64,
            ..cfg
        },
        &mut s,
        6,
        |_| Ok(()),
        |_| {},
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("critic loss") && e.contains("episode 0"), "{e}");
    assert!(!e.contains("NaN"), "a finite loss above max_loss: {e}");
    let cfg = small();
    let mut s = init::<f32, _>(&sim, &cfg).unwrap();
    let last = s.agent.actor.params.len() - 1;
    s.agent.actor.params[last] = f32::NAN;
    let e = train(&sim, &cfg, &mut s, 6, |_| Ok(()), |_| {})
        .unwrap_err()
        .to_string();
    assert!(e.contains("actor output") && e.contains("episode 0"), "{e}");
    let cfg = DdpgConfig {
        steps: 1,
        batch: 1,
        actor_lr: 1e300,
        critic_lr: 1e300,
        ..small()
    };
    let mut s = init::<f32, _>(&sim, &cfg).unwrap();
    let e = train(&sim, &cfg, &mut s, 6, |_| Ok(()), |_| {})
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("network parameters") && e.contains("episode 0"),
        "{e}"
    );
}
