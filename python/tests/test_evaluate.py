"""`Model.evaluate` against a rollout by hand: the cyber model's Kolmogorov equation written
out in numpy from the paper's rates (§4, Example 1; the values of Carmona–Delarue Vol. I
§7.2.3), one explicit Euler step of Δt = 0.2 per decision, discount 0.5 per unit of time."""

import numpy as np
import pytest

import mfrl

P = dict(lam=0.8, q_rec_d=0.5, q_rec_u=0.4, v_h=0.6, q_inf_d=0.4, q_inf_u=0.3,
         beta_uu=0.3, beta_ud=0.4, beta_du=0.3, beta_dd=0.4, k_d=0.3, k_i=0.5, dt=0.2)
DI, DS, UI, US = range(4)


def generator(mu, a):
    """The rates of the paper (row = from), a = per-state switching (DI, DS, UI, US)."""
    q = np.zeros((4, 4))
    q[DI, DS] = P["q_rec_d"]
    q[DI, UI] = P["lam"] * a[DI]
    q[DS, DI] = P["v_h"] * P["q_inf_d"] + P["beta_dd"] * mu[DI] + P["beta_ud"] * mu[UI]
    q[DS, US] = P["lam"] * a[DS]
    q[UI, US] = P["q_rec_u"]
    q[UI, DI] = P["lam"] * a[UI]
    q[US, UI] = P["v_h"] * P["q_inf_u"] + P["beta_uu"] * mu[UI] + P["beta_du"] * mu[DI]
    q[US, DS] = P["lam"] * a[US]
    np.fill_diagonal(q, -q.sum(axis=1))
    return q


def by_hand(mu0, a, steps=600):
    gamma = 0.5 ** P["dt"]
    mu, v, disc = np.array(mu0, dtype=float), 0.0, 1.0
    for _ in range(steps):
        cost = P["k_d"] * (mu[DI] + mu[DS]) + P["k_i"] * (mu[DI] + mu[UI])
        v += disc * P["dt"] * (-cost)
        mu = mu + P["dt"] * mu @ generator(mu, a)
        disc *= gamma
    return v


@pytest.mark.parametrize("actions", [(0, 0, 0, 0), (1, 0, 1, 0), (0, 1, 1, 0), (1, 1, 1, 1)])
def test_constant_policy_value_is_the_hand_rollout(actions):
    model = mfrl.Model.builtin("cyber")
    mu0 = np.array([0.1, 0.2, 0.3, 0.4])
    ev = model.evaluate(lambda mu: list(actions), init=mu0, gap_sample=2)
    want = by_hand(mu0, actions)
    # the library truncates where γ^H·C_f/(1−γ) < 1e-12; the hand rollout goes further
    assert abs(ev.value - want) <= 1e-11, (ev.value, want)
    assert ev.std_error == 0.0  # no common noise: the rollout is exact
    # the gap is V* − V^π, and V^π ≤ V* up to the reference's bound
    assert ev.gap == ev.v_star - ev.value
    assert ev.gap >= -ev.reference_bound
    assert ev.point_verdict == mfrl.gap_verdict(ev.gap, ev.reference_bound, ev.std_error)
    # the same policy given as its feedback index, and by a numpy integer array
    j = model.feedback_index(list(actions))
    assert j == sum(a << (3 - x) for x, a in enumerate(actions))
    ev2 = model.evaluate(lambda mu: j, init=mu0, gap_sample=2)
    ev3 = model.evaluate(lambda mu: np.array(actions), init=mu0, gap_sample=2)
    assert ev2.value == ev.value == ev3.value


def test_the_harness_verdicts_and_sample_figures():
    model = mfrl.Model.builtin("cyber")
    ref = model.reference()
    # the reference's own policy is optimal: its gap is 0 to the reference's resolution
    ev = model.evaluate(lambda mu: model.feedback_index(ref.v_star.action(mu)))
    assert ev.verdict == "indistinguishable_from_zero"
    assert np.all(np.abs(ev.gap) <= ev.reference_bound + 1e-12)
    # switching everything always is measurably worse
    bad = model.evaluate(lambda mu: model.n_feedbacks - 1)
    assert bad.verdict == "positive" and bad.mean_sample_gap > 0
    assert bad.verdict == mfrl.gap_verdict(bad.mean_sample_gap, bad.reference_bound, bad.mean_sample_gap_std_error)
    # arrays over the standard starts, in their order
    assert bad.value.shape == (len(model.standard_starts),)
    np.testing.assert_array_equal([p.init for p in bad.points], model.standard_starts)


def test_common_noise_values_carry_their_standard_error():
    model = mfrl.Model.builtin("cyber", common_noise={"v_h": [0.3, 0.9], "prob": [0.5, 0.5]})
    ev = model.evaluate(lambda mu: 0, init=[0.25] * 4, gap_sample=2, mc_paths=16, exact_leaves=8)
    assert ev.std_error > 0 and ev.noise is not None
    # same seed, same bits; another eval seed, other paths
    again = model.evaluate(lambda mu: 0, init=[0.25] * 4, gap_sample=2, mc_paths=16, exact_leaves=8)
    other = model.evaluate(lambda mu: 0, init=[0.25] * 4, gap_sample=2, mc_paths=16, exact_leaves=8, eval_seed=1)
    assert again.value == ev.value and other.value != ev.value
    assert abs(other.value - ev.value) < 6 * max(ev.std_error, other.std_error)
    # under another law of the same outcomes, both V^π and V* change
    shifted = model.evaluate(lambda mu: 0, init=[0.25] * 4, gap_sample=2, mc_paths=16, exact_leaves=8, eval_noise=[0.9, 0.1])
    assert shifted.value != ev.value and shifted.v_star != ev.v_star
