"""The Gymnasium environments: gymnasium's own check_env where gymnasium is installed; the
plain classes' episodes otherwise."""

import numpy as np
import pytest

import mfrl


def test_env_episode_is_the_simulators():
    model = mfrl.Model.builtin("cyber")
    env = model.env(horizon=5)
    obs, info = env.reset(seed=3, options={"mu0": [0.25] * 4})
    np.testing.assert_array_equal(obs, [0.25] * 4)
    sim = model.simulator(seed=3)
    sim.reset([0.25] * 4)
    for t in range(5):
        obs, r, terminated, truncated, info = env.step(7)
        mu, want = sim.step(7)
        np.testing.assert_array_equal(obs, mu)
        assert r == want and not terminated and truncated == (t == 4)


def test_vector_env_steps_every_copy():
    model = mfrl.Model.builtin("cyber")
    venv = model.vector_env(num_envs=4, horizon=3)
    obs, _ = venv.reset(seed=0)
    assert obs.shape == (4, 4)
    np.testing.assert_allclose(obs.sum(axis=1), 1.0)
    for _ in range(3):
        obs, r, term, trunc, _ = venv.step(np.array([0, 1, 2, 3]))
    assert r.shape == (4,) and trunc.all() and not term.any()


def test_gymnasium_check_env():
    gym = pytest.importorskip("gymnasium")
    from gymnasium.utils.env_checker import check_env

    env = mfrl.Model.builtin("cyber").env(horizon=20)
    assert isinstance(env, gym.Env)
    check_env(env, skip_render_check=True)
