//! Suites are data: `configs/suite-*.toml`, any model source (built-in, random, model file) in one
//! suite, each model's grid, budget, network and learners from the file; bad entries refused with
//! the parameter named.

use mfrl::app::bench::{BenchOptions, Suite};
use mfrl::learn::registry::Registry;
use mfrl::model::MeanFieldModel;

fn write(name: &str, text: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("mfrl-suites-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::copy("models/sis.toml", dir.join("sis.toml")).unwrap();
    let p = dir.join("suite.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// Regression pin, not a theorem: the built-in suites, now data, set up every model as the
/// Rust-coded suites they replaced did (`suite_models` at commit a6ffff4: the same names, grids,
/// budgets, learners, noise (outcomes: cyber-noise two values of v_H, the random model two scales,
/// src/model/random.rs) and networks; the whole quick suite was rerun with both binaries and
/// its 104 runs agree bit for bit). A typo in configs/suite-*.toml fails here.
#[test]
fn builtin_suites_set_up_models_as_before() {
    let q = Suite::load("quick").unwrap().build_models().unwrap();
    let s = Suite::load("standard").unwrap().build_models().unwrap();
    let key = |v: &[mfrl::app::bench::SuiteModel]| -> Vec<(String, usize, u64, usize)> {
        v.iter()
            .map(|m| {
                (
                    m.name.clone(),
                    m.n,
                    m.budget,
                    m.finite.as_ref().map_or(0, |f| f.noise_probs().len()),
                )
            })
            .collect()
    };
    let k = |n: &str, g, b, e| (n.to_string(), g, b, e);
    assert_eq!(
        key(&q),
        [
            k("cyber", 4, 56_000, 1),
            k("cyber-noise", 3, 32_000, 2),
            k("random-1", 4, 12_000, 1),
            k("random-2-noise", 2, 16_000, 2),
            k("swarm-16", 0, 2_000, 0),
            k("lq-tutorial", 0, 20_000, 0),
            k("lq-2d", 0, 20_000, 0),
        ]
    );
    assert_eq!(
        key(&s),
        [
            k("cyber", 8, 300_000, 1),
            k("cyber-noise", 6, 300_000, 2),
            k("random-1", 8, 300_000, 1),
            k("random-2-noise", 6, 300_000, 2),
            k("swarm-64", 0, 300_000, 0),
            k("lq-tutorial", 0, 1_000_000, 0),
            k("lq-2d", 0, 1_000_000, 0),
        ]
    );
    // the LQ models (added with issue 24, after the pin above was taken): their learners, DDPG's
    // own budget, lq-2d's stabilising start and action box
    for v in [&q, &s] {
        for m in &v[5..] {
            assert!(m.lq.is_some(), "{}", m.name);
            assert_eq!(
                m.learners.as_deref().unwrap(),
                ["lq-exact", "lq-natural", "lq-model-free", "ddpg"]
            );
            assert!(m.budget_of("ddpg") < m.budget);
        }
        assert_eq!(
            v[6].settings["lq-exact"]["start_k"],
            serde_json::json!([[0.0, 1.0]])
        );
        assert_eq!(v[6].lq_flow.base_k, Some(vec![vec![0.0, 1.0]]));
    }
    let five = [
        "mfq-projected",
        "mfq-interpolated",
        "ddpg",
        "random",
        "best-constant",
    ];
    assert_eq!(q[0].learners.as_deref().unwrap(), five);
    assert_eq!(
        q[2].learners.as_deref().unwrap(),
        [five[0], five[1], five[3], five[4]]
    );
    assert_eq!(q[4].learners.as_deref().unwrap(), ["ddpg"]);
    // the quick networks are small, the standard swarm's the tuned one (proofs/ddpg.md D3)
    assert_eq!(q[0].ddpg.hidden, [32, 32]);
    assert_eq!((s[4].ddpg.action_repeat, s[4].ddpg.batch), (10, 64));
    assert_eq!(s[4].swarm.as_ref().unwrap().n_p, 64);
    // the file is what the name loads
    let f = Suite::load("configs/suite-quick.toml")
        .unwrap()
        .build_models()
        .unwrap();
    assert_eq!(key(&f), key(&q));
}

/// A user's suite mixes a random model and a model file (relative to the suite file); a model
/// without a grid gets the finest with |Š_n|·|Ã| ≤ table_cap (SIS: 2 states, 5 options, so
/// 5(n + 1) ≤ 100 gives n = 19); bench-learners runs it with rows for both models.
#[test]
fn a_user_suite_mixes_sources() {
    let p = write(
        "mix",
        "seeds = 1\n[files]\ntable_cap = 100\nbudget = 4000\n\
         [[models]]\nsource = \"random:3:2\"\ngamma = 0.7\ngrid = 3\nlearners = [\"mfq-projected\"]\n\
         [[models]]\nsource = \"sis.toml\"\nlearners = [\"best-constant\"]\n",
    );
    let suite = Suite::load(p.to_str().unwrap()).unwrap();
    let m = suite.build_models().unwrap();
    assert_eq!(
        m.iter().map(|m| (m.name.as_str(), m.n)).collect::<Vec<_>>(),
        [("random-3", 3), ("sis", 19)]
    );
    let out = p.parent().unwrap().join("out");
    let opts = BenchOptions {
        suite: p.to_str().unwrap().into(),
        learners: None,
        budget: None,
        seeds: 1,
        model_files: vec![],
        models: None,
        population: vec![],
        eval_seed: 0,
        mc_paths: None,
        exact_leaves: None,
        robust: Default::default(),
    };
    let r = mfrl::app::bench::run(&opts, &Registry::builtin(), &out, false).unwrap();
    let rows: Vec<(&str, &str)> = r
        .rows
        .iter()
        .map(|r| (r.model.as_str(), r.learner.as_str()))
        .collect();
    assert_eq!(
        rows,
        [("random-3", "mfq-projected"), ("sis", "best-constant")]
    );
    // the same folder under an edited suite (another grid for one model) is refused
    std::fs::write(
        &p,
        std::fs::read_to_string(&p)
            .unwrap()
            .replace("grid = 3", "grid = 4"),
    )
    .unwrap();
    let opts2 = BenchOptions { ..opts };
    let e = mfrl::app::bench::check_run(&opts2, &Registry::builtin(), &out)
        .unwrap_err()
        .to_string();
    assert!(e.contains("setup"), "{e}");
}

/// Bad entries: an unknown source, a parameter table its source does not read, an unknown field,
/// no models; each error names what is wrong.
#[test]
fn bad_suites_are_refused_with_the_parameter_named() {
    let head = "seeds = 1\n[files]\ntable_cap = 100\nbudget = 4000\n";
    for (body, want) in [
        ("[[models]]\nsource = \"cyberx\"\n", "models.source"),
        (
            "[[models]]\nsource = \"cyber\"\nswarm = { n_p = 8 }\n",
            "suite model parameters",
        ),
        ("[[models]]\nsource = \"cyber\"\nkappa = 3\n", "kappa"),
        ("models = []\n", "models"),
        ("[[models]]\nsource = \"random:1:3\"\ngrid = 0\n", "grid"),
        // C(100003, 3) grid points: refused when the suite is read, naming the grid
        ("[[models]]\nsource = \"cyber\"\ngrid = 100000\n", "grid.n"),
    ] {
        let p = write("bad", &format!("{head}{body}"));
        let e = Suite::load(p.to_str().unwrap())
            .and_then(|s| s.build_models().map(|_| ()))
            .unwrap_err()
            .to_string();
        assert!(e.contains(want), "{body}: {e}");
    }
    let e = Suite::load("nope").unwrap_err().to_string();
    assert!(e.contains("standard, quick"), "{e}");
}
