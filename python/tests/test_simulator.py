"""The simulator: one sampled step of the known model per call, the same seed giving the same
bits, step_many equal to K single steps, the N-agent system on multiples of 1/N."""

import pickle

import numpy as np
import pytest

import mfrl

NOISY = dict(common_noise={"v_h": [0.3, 0.9], "prob": [0.5, 0.5]})


def test_step_is_the_known_models_transition_without_noise():
    model = mfrl.Model.builtin("cyber")
    sim = model.simulator(seed=3)
    mu = sim.reset([0.1, 0.2, 0.3, 0.4])
    for j in [0, 5, 15, 10]:
        nxt, r = sim.step(j)
        want, wr = model.transition(mu, j)
        np.testing.assert_array_equal(nxt, want)
        assert r == wr
        mu = nxt
    np.testing.assert_array_equal(sim.mu, mu)
    assert sim.calls == 4


def test_noise_is_drawn_from_the_seed():
    model = mfrl.Model.builtin("cyber", **NOISY)
    a, b, c = (model.simulator(seed=s) for s in (7, 7, 8))
    ra = [a.step(3) for _ in range(50)]
    rb = [b.step(3) for _ in range(50)]
    rc = [c.step(3) for _ in range(50)]
    assert all(np.array_equal(x[0], y[0]) and x[1] == y[1] for x, y in zip(ra, rb))
    assert any(not np.array_equal(x[0], y[0]) for x, y in zip(ra, rc))
    # every step is one of the noise outcomes' transitions
    mu = np.full(4, 0.25)
    for _ in range(20):
        nxt, _ = model.simulator(seed=_).sample_step(mu, 3)
        assert any(np.array_equal(nxt, model.transition(mu, 3, e)[0]) for e in range(2))


def test_step_many_is_k_single_steps():
    model = mfrl.Model.builtin("cyber", **NOISY)
    rng = np.random.default_rng(0)
    mus = rng.dirichlet(np.ones(4), size=64)
    fbs = rng.integers(0, 16, size=64)
    nxt, rew = model.simulator(seed=1).step_many(mus, fbs)
    one = model.simulator(seed=1)
    for k in range(64):
        x, r = one.sample_step(mus[k], int(fbs[k]))
        np.testing.assert_array_equal(nxt[k], x)
        assert rew[k] == r
    # other dtypes and layouts are accepted (converted once)
    nxt2, _ = model.simulator(seed=1).step_many(np.asfortranarray(mus), fbs.astype(np.int32))
    np.testing.assert_array_equal(nxt2, nxt)


def test_the_agents_simulator_moves_whole_agents():
    model = mfrl.Model.builtin("cyber")
    sim = model.simulator(seed=0, agents=100)
    sim.reset([0.25] * 4)
    for _ in range(10):
        mu, _ = sim.step(5)
        np.testing.assert_allclose(mu * 100, np.round(mu * 100), atol=1e-9)
    assert sim.agents == 100


def test_models_and_reports_pickle_and_print():
    model = mfrl.Model.builtin("cyber", dt=0.1)
    again = pickle.loads(pickle.dumps(model))
    sol = model.solve(grid=5)
    np.testing.assert_array_equal(again.solve(grid=5).q, sol.q)
    s2 = pickle.loads(pickle.dumps(sol))
    np.testing.assert_array_equal(s2.q, sol.q)
    assert s2.to_dict() == sol.to_dict() and s2.report == sol.report
    assert "Solution(" in repr(sol) and "residual=" in repr(sol)
    assert "cyber" in repr(model) and "|Ã| = 16" in repr(model)
    for m in [mfrl.Model.random(3, 4), mfrl.Model.from_dict({"name": "two", "states": ["A", "B"], "gamma": 0.5,
                                                           "actions": {"A": {"u": [0.0, 1.0]}},
                                                           "dynamics": {"kind": "kernel", "P": {"A": {"A": "1 - 0.5*a.A.u", "B": "0.5*a.A.u"}, "B": {"B": "1"}}},
                                                           "reward": {"reward": "mu.B"}})]:
        np.testing.assert_array_equal(pickle.loads(pickle.dumps(m)).solve(grid=4).values, m.solve(grid=4).values)
    g = pickle.loads(pickle.dumps(model.grid(3)))
    np.testing.assert_array_equal(g.points, model.grid(3).points)


def test_intensities_step_the_relaxed_model():
    # a relaxed cyber feedback is λ·a(x) per state: intensities 0 and 1 are the options 0 and 1
    model = mfrl.Model.builtin("cyber")
    assert model.relaxed
    mu = np.array([0.1, 0.2, 0.3, 0.4])
    for a in [(1, 0, 1, 0), (0, 1, 1, 1)]:
        x, r = model.simulator(seed=0).sample_step(mu, np.array(a, dtype=float))
        y, s = model.transition(mu, list(a))
        np.testing.assert_allclose(x, y, rtol=0, atol=1e-15)
        assert abs(r - s) <= 1e-15
    # in between, the model's relaxed step; out of [0, 1], clipped
    x, _ = model.simulator(seed=0).sample_step(mu, np.array([0.5, 0.5, 0.5, 0.5]))
    np.testing.assert_array_equal(x, model.transition(mu, np.array([0.5, 0.5, 0.5, 0.5]))[0])
    np.testing.assert_array_equal(
        model.simulator(seed=0).sample_step(mu, np.array([2.0, -1.0, 0.0, 0.0]))[0],
        model.transition(mu, np.array([1.0, 0.0, 0.0, 0.0]))[0],
    )
    with pytest.raises(TypeError, match="intensities"):
        model.simulator(seed=0, agents=10).step(np.array([0.5] * 4))
