"""Gymnasium environments over the mean-field MDP (paper §2): the observation is the population's
distribution μ (a point of the simplex, a ``Box(0, 1, (|S|,))``), the action a feedback index
(``Discrete(|Ã|)``), the reward f̃(μ, ã) of one step, an episode ``horizon`` steps long (then
``truncated``; the MDP itself never terminates). The dynamics are the library's simulator
(``mfrl.Simulator``), seeded by ``reset(seed=…)``: same seed, same bits.

Without gymnasium installed the classes are plain classes with the same methods.
"""

from __future__ import annotations

from typing import Any, Dict, Optional, Tuple

import numpy as np

try:  # gymnasium is optional
    import gymnasium as _gym
    from gymnasium import spaces as _spaces

    _Env: Any = _gym.Env
except ImportError:  # pragma: no cover - exercised where gymnasium is absent
    _gym = None
    _spaces = None
    _Env = object

__all__ = ["MeanFieldEnv", "MeanFieldVectorEnv"]


def _seed_from(rng: np.random.Generator) -> int:
    return int(rng.integers(0, 2**63 - 1))


class MeanFieldEnv(_Env):  # type: ignore[misc, valid-type]
    """One mean-field MDP as a Gymnasium environment (see the module docs).

    ``reset(seed=None, options=None)``: ``options={"mu0": …}`` starts there; otherwise at
    ``init`` if given, else at a distribution drawn uniformly on the simplex from the
    environment's generator. ``step(action)`` → (μ', reward, False, truncated, {}).
    """

    metadata: Dict[str, Any] = {"render_modes": []}

    def __init__(self, model: Any, horizon: int = 100, init: Optional[Any] = None, agents: Optional[int] = None) -> None:
        if horizon < 1:
            raise ValueError(f"parameter `horizon` = {horizon} is out of range: allowed ≥ 1")
        self.model = model
        self.horizon = int(horizon)
        self.init = None if init is None else np.asarray(init, dtype=np.float64)
        self.agents = agents
        d, nj = model.n_states, model.n_feedbacks
        if _spaces is not None:
            self.observation_space = _spaces.Box(0.0, 1.0, shape=(d,), dtype=np.float64)
            self.action_space = _spaces.Discrete(nj)
        self._rng = np.random.default_rng()
        self._sim = model.simulator(seed=_seed_from(self._rng), agents=agents)
        self._t = 0

    def _obs(self, mu: np.ndarray) -> np.ndarray:
        # μ on the simplex; rounding may leave an entry at −1e-17, outside the Box by nothing
        return np.clip(mu, 0.0, 1.0)

    def reset(self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None) -> Tuple[np.ndarray, Dict[str, Any]]:
        if _gym is not None:
            super().reset(seed=seed)
            rng = self.np_random
        else:
            if seed is not None:
                self._rng = np.random.default_rng(seed)
            rng = self._rng
        if seed is not None:
            self._sim = self.model.simulator(seed=_seed_from(rng), agents=self.agents)
        mu0 = (options or {}).get("mu0")
        if mu0 is None:
            mu0 = self.init if self.init is not None else rng.dirichlet(np.ones(self.model.n_states))
        mu = self._sim.reset(np.asarray(mu0, dtype=np.float64))
        self._t = 0
        return self._obs(mu), {}

    def step(self, action: Any) -> Tuple[np.ndarray, float, bool, bool, Dict[str, Any]]:
        mu, r = self._sim.step(int(action))
        self._t += 1
        return self._obs(mu), float(r), False, self._t >= self.horizon, {}


class MeanFieldVectorEnv:
    """``num_envs`` copies stepped together (``Simulator.step_many``: one call for all).

    ``reset(seed=None)`` → (observations K × |S|, {}); ``step(actions)`` → (observations,
    rewards, terminated, truncated, {}), every copy truncated after ``horizon`` steps and then
    reset to a new uniform start (autoreset, its last observation in ``info["final_obs"]``).
    """

    def __init__(self, model: Any, num_envs: int, horizon: int = 100, agents: Optional[int] = None) -> None:
        if num_envs < 1:
            raise ValueError(f"parameter `num_envs` = {num_envs} is out of range: allowed ≥ 1")
        if horizon < 1:
            raise ValueError(f"parameter `horizon` = {horizon} is out of range: allowed ≥ 1")
        self.model = model
        self.num_envs = int(num_envs)
        self.horizon = int(horizon)
        self.agents = agents
        d, nj = model.n_states, model.n_feedbacks
        if _spaces is not None:
            self.single_observation_space = _spaces.Box(0.0, 1.0, shape=(d,), dtype=np.float64)
            self.single_action_space = _spaces.Discrete(nj)
            self.observation_space = _spaces.Box(0.0, 1.0, shape=(num_envs, d), dtype=np.float64)
            self.action_space = _spaces.MultiDiscrete([nj] * num_envs)
        self._rng = np.random.default_rng()
        self._sim = model.simulator(seed=_seed_from(self._rng), agents=agents)
        self._mu = self._rng.dirichlet(np.ones(d), size=num_envs)
        self._t = np.zeros(num_envs, dtype=np.int64)

    def reset(self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None) -> Tuple[np.ndarray, Dict[str, Any]]:
        if seed is not None:
            self._rng = np.random.default_rng(seed)
            self._sim = self.model.simulator(seed=_seed_from(self._rng), agents=self.agents)
        self._mu = self._rng.dirichlet(np.ones(self.model.n_states), size=self.num_envs)
        self._t[:] = 0
        return np.clip(self._mu, 0.0, 1.0), {}

    def step(self, actions: Any) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, Dict[str, Any]]:
        mus, rewards = self._sim.step_many(self._mu, np.asarray(actions, dtype=np.int64))
        self._t += 1
        truncated = self._t >= self.horizon
        terminated = np.zeros(self.num_envs, dtype=bool)
        info: Dict[str, Any] = {}
        if truncated.any():
            info["final_obs"] = np.clip(mus, 0.0, 1.0)
            k = int(truncated.sum())
            mus = mus.copy()
            mus[truncated] = self._rng.dirichlet(np.ones(self.model.n_states), size=k)
            self._t[truncated] = 0
        self._mu = mus
        return np.clip(mus, 0.0, 1.0), rewards, terminated, truncated, info

    def close(self) -> None:
        """Nothing to release."""
