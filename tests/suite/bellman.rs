//! The one greedy choice of `src/bellman.rs` as every solver and learner uses it: the first
//! maximiser wins a tie (the tie rule the exact solvers' policies and the learners' greedy
//! feedbacks share), a NaN is reported where it occurs, and the value returned is the maximum.

use mfrl::bellman::{greedy, greedy_row};

#[test]
fn greedy_row_breaks_ties_towards_the_first_and_returns_the_maximum() {
    // ties at the end, in the middle and everywhere: the first index of the maximum each time
    assert_eq!(greedy_row(&[-2.0, -1.5, -1.5]), (1, -1.5));
    assert_eq!(greedy_row(&[0.25, 0.75, 0.75, 0.5]), (1, 0.75));
    assert_eq!(greedy_row(&[7.0, 7.0, 7.0]), (0, 7.0));
    // a strict maximum anywhere, with values of either sign
    assert_eq!(greedy_row(&[-3.0, -4.0]), (0, -3.0));
    assert_eq!(greedy_row(&[-3.0, 2.5, -4.0]), (1, 2.5));
    assert_eq!(greedy_row(&[0.1, 0.2, 0.3, 1.0]), (3, 1.0));
    // greedy over a function: the same rule
    assert_eq!(greedy(4, |j| [1.0, 4.0, 4.0, 0.0][j]), (1, 4.0));
}

/// The one rollout: Σ_{t<T} γ^t r_t, and `visit` sees μ_0 … μ_T with their times in order.
#[test]
fn rollout_sums_discounted_rewards_and_visits_each_time_once() {
    let mut seen = Vec::new();
    // μ_{t+1} = μ_t / 2 with reward 10·μ_t[0]: r_t = 10·2^{−t}, so Σ_{t<4} 0.5^t·10·2^{−t}
    // = 10·(1 + 1/4 + 1/16 + 1/64)
    let v = mfrl::bellman::rollout(
        &[1.0, 0.0],
        4,
        0.5,
        |_, mu, out| {
            out[0] = mu[0] / 2.0;
            out[1] = 1.0 - out[0];
            10.0 * mu[0]
        },
        |t, mu| seen.push((t, mu[0])),
    );
    assert!(
        (v - 10.0 * (1.0 + 0.25 + 0.0625 + 0.015625)).abs() < 1e-13,
        "{v}"
    );
    let want: Vec<(usize, f64)> = (0..=4).map(|t| (t, 0.5f64.powi(t as i32))).collect();
    assert_eq!(seen, want);
}
