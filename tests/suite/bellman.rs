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
