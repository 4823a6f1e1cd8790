//! A model written against the `MeanFieldModel` trait is checked against the contract the exact
//! solvers' bounds rest on (src/model/mod.rs `check_contract` and `check_pair`), by the tabulation
//! every projected solve goes through: each breach is refused, naming what was broken, where a
//! solve would otherwise report a bound that bounds nothing (γ ≥ 1), or a trivial bound and a
//! truncation tail below the rewards it has (a reward outside the declared range).

use mfrl::exact::solve::solve;
use mfrl::exact::{ProjectedMdp, SolverName};
use mfrl::model::MeanFieldModel;
use mfrl::simplex::SimplexGrid;

/// Two states, two feedbacks: feedback j moves the mass half-way to state j and earns
/// `scale`·μ₀ − 0.1·j, so |f̃| ≤ max(scale, 0.1); every field can be set to break the contract.
#[derive(Clone)]
struct Custom {
    gamma: f64,
    probs: Vec<f64>,
    bound: f64,
    range: Option<(f64, f64)>,
    scale: f64,
    /// A step that leaves the simplex at the second vertex: its mass times this (1 keeps it on).
    leak: f64,
    feedbacks: usize,
    /// |S| as reported (the step and reward use the first two states only, so any other value is
    /// for the model-wide check alone).
    states: usize,
}

fn valid() -> Custom {
    Custom {
        gamma: 0.9,
        probs: vec![0.5, 0.5],
        bound: 1.0,
        range: None,
        scale: 1.0,
        leak: 1.0,
        feedbacks: 2,
        states: 2,
    }
}

impl MeanFieldModel for Custom {
    fn n_states(&self) -> usize {
        self.states
    }
    fn n_actions(&self) -> usize {
        2
    }
    fn n_feedbacks(&self) -> usize {
        self.feedbacks
    }
    fn noise_probs(&self) -> &[f64] {
        &self.probs
    }
    fn gamma(&self) -> f64 {
        self.gamma
    }
    fn step(&self, mu: &[f64], j: usize, _e: usize, out: &mut [f64]) {
        let mut target = [0.0, 0.0];
        target[j % 2] = 1.0;
        for s in 0..2 {
            out[s] = 0.5 * (mu[s] + target[s]);
        }
        if mu[1] == 1.0 {
            out[0] *= self.leak;
            out[1] *= self.leak;
        }
    }
    fn reward(&self, mu: &[f64], j: usize) -> f64 {
        self.scale * mu[0] - 0.1 * j as f64
    }
    fn reward_bound(&self) -> f64 {
        self.bound
    }
    fn reward_range(&self) -> (f64, f64) {
        self.range.unwrap_or((-self.bound, self.bound))
    }
}

/// The message of the refusal of `m` by the tabulation and by `solve`, the same error from both.
fn refused(m: &Custom) -> String {
    let grid = SimplexGrid::new(4, 2).unwrap();
    let Err(e) = ProjectedMdp::build(m, grid) else {
        panic!("tabulated a model outside its contract")
    };
    let Err(s) = solve(m, 4, &[SolverName::Pi], &[vec![0.5, 0.5]]) else {
        panic!("solved a model outside its contract")
    };
    let (e, s) = (e.to_string(), s.to_string());
    assert_eq!(e, s);
    e
}

#[test]
fn a_model_inside_its_contract_is_tabulated_and_solved() {
    let m = valid();
    let r = solve(&m, 4, &[SolverName::Pi, SolverName::Vi], &[vec![0.5, 0.5]]).unwrap();
    assert!(r.accurate, "{:?}", r.checks);
    // the reward range may be narrower than ±C_f, and the rewards may reach its ends
    let tight = Custom {
        range: Some((-0.1, 1.0)),
        ..valid()
    };
    ProjectedMdp::build(&tight, SimplexGrid::new(4, 2).unwrap()).unwrap();
}

#[test]
fn a_discount_outside_the_open_unit_interval_is_refused() {
    for g in [1.0, 1.5, 0.0, -0.5, f64::NAN] {
        let e = refused(&Custom {
            gamma: g,
            ..valid()
        });
        assert!(
            e.contains("`model.gamma`") && e.contains("(0, 1)"),
            "{g}: {e}"
        );
    }
}

#[test]
fn a_noise_law_that_is_not_a_distribution_is_refused() {
    for (probs, what) in [
        (vec![0.5, 0.6], "model.noise.prob (sum)"),
        (vec![1.5, -0.5], "model.noise.prob[0]"),
        (vec![], "model.noise.prob"),
    ] {
        let e = refused(&Custom {
            probs: probs.clone(),
            ..valid()
        });
        assert!(e.contains(&format!("`{what}`")), "{probs:?}: {e}");
    }
}

#[test]
fn a_reward_bound_or_range_that_cannot_hold_is_refused() {
    for c in [-1.0, f64::INFINITY, f64::NAN] {
        let e = refused(&Custom {
            bound: c,
            ..valid()
        });
        assert!(e.contains("`model.reward_bound`"), "{c}: {e}");
    }
    for range in [(-2.0, 1.0), (-1.0, 1.5), (0.5, 0.2), (f64::NAN, 1.0)] {
        let e = refused(&Custom {
            range: Some(range),
            ..valid()
        });
        assert!(e.contains("`model.reward_range`"), "{range:?}: {e}");
    }
}

/// A reward above the declared range (`scale` = 1.5 > C_f = 1: μ₀ = 0.75 earns 1.125) is refused
/// at the first grid point where it is found, in the grid's order, and so is one below it.
#[test]
fn a_reward_outside_the_declared_range_is_refused_where_it_is_found() {
    let e = refused(&Custom {
        scale: 1.5,
        ..valid()
    });
    assert!(
        e.contains("model reward f̃(μ, 0) at μ = [0.75, 0.25]") && e.contains("= 1.125 "),
        "{e}"
    );
    let e = refused(&Custom {
        range: Some((0.0, 1.0)),
        ..valid()
    });
    // feedback 1 earns −0.1 at the second vertex, the grid's first point
    assert!(
        e.contains("model reward f̃(μ, 1)") && e.contains("-0.1"),
        "{e}"
    );
    let e = refused(&Custom {
        scale: f64::NAN,
        ..valid()
    });
    assert!(e.contains("NaN"), "{e}");
}

/// A step off the simplex (the mass scaled by 0.9 at the second vertex) is refused as a step,
/// naming its feedback, noise outcome and point; 1e-10 off is within the 1e-9 tolerance.
#[test]
fn a_step_off_the_simplex_is_refused() {
    let e = refused(&Custom {
        leak: 0.9,
        ..valid()
    });
    assert!(
        e.contains("model step Φ^(0,0)(μ) at μ = [0.0, 1.0]") && e.contains("sum to 0.9"),
        "{e}"
    );
    let near = Custom {
        leak: 1.0 - 1e-10,
        ..valid()
    };
    ProjectedMdp::build(&near, SimplexGrid::new(4, 2).unwrap()).unwrap();
}

#[test]
fn a_model_without_feedbacks_is_refused() {
    let e = refused(&Custom {
        feedbacks: 0,
        ..valid()
    });
    assert!(e.contains("`model.n_feedbacks`"), "{e}");
}

/// The model-wide check at its edges, called directly: |S| from 1 to MAX_STATES, one feedback,
/// and a reward range that is a single value, or the whole of [−C_f, C_f].
#[test]
fn the_contract_is_checked_at_its_edges() {
    use mfrl::model::check_contract;
    use mfrl::simplex::MAX_STATES;
    for states in [1, 2, MAX_STATES] {
        check_contract(&Custom { states, ..valid() }).unwrap();
    }
    for states in [0, MAX_STATES + 1] {
        let e = check_contract(&Custom { states, ..valid() })
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`model.n_states`") && e.contains(&format!("1..={MAX_STATES}")),
            "{states}: {e}"
        );
    }
    for range in [(0.3, 0.3), (-1.0, 1.0), (-1.0, -1.0), (1.0, 1.0)] {
        check_contract(&Custom {
            range: Some(range),
            feedbacks: 1,
            ..valid()
        })
        .unwrap();
    }
    // just outside [−C_f, C_f] at either end
    for range in [(-1.0 - 1e-15, 1.0), (-1.0, 1.0 + 1e-15)] {
        let e = check_contract(&Custom {
            range: Some(range),
            ..valid()
        })
        .unwrap_err()
        .to_string();
        assert!(e.contains("`model.reward_range`"), "{range:?}: {e}");
    }
}
