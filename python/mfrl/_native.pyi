"""Type stubs of the compiled module ``mfrl._native`` (python/src/*.rs). The public API is the
package ``mfrl``, which wraps these; the simulator and the grid are used as they are."""

from os import PathLike
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

_Path = Union[str, PathLike]
_Vec = Union[npt.NDArray[np.float64], Sequence[float]]
_Feedback = Union[int, Sequence[int], npt.NDArray[Any]]

def set_progress(on: bool) -> None:
    """Turns the library's progress bars (stderr) on or off."""

class Grid:
    """The grid Š_n of the simplex: the points k/n, covering radius ε_S (assumption (A3))."""

    @property
    def n(self) -> int: ...
    @property
    def dim(self) -> int: ...
    @property
    def size(self) -> int: ...
    @property
    def eps_s(self) -> float: ...
    @property
    def points(self) -> npt.NDArray[np.float64]:
        """|Š_n| × |S|, one row per rank (the row order of every table)."""
    def project(self, mu: _Vec) -> int:
        """The rank of Proj_Š(μ), the nearest grid point."""
    def __len__(self) -> int: ...
    @staticmethod
    def _new(n: int, dim: int) -> "Grid": ...

class ReferenceFunction:
    """V*(μ) of the certified reference: V^π(μ) ≤ V*(μ) ≤ V^π(μ) + bound."""

    def __call__(self, mu: _Vec) -> float: ...
    def value(self, mu: _Vec) -> Tuple[float, float]:
        """(V*(μ), its Monte-Carlo standard error)."""
    def q(self, mu: _Vec, feedback: int) -> float:
        """Q(μ, ã) within γ·bound."""
    def action(self, mu: _Vec) -> List[int]:
        """The reference's per-state feedback at μ."""
    @property
    def bound(self) -> float: ...

class Simulator:
    """One sampled transition per call: the common noise drawn from the seeded stream,
    μ' = Φ^{ã,e}(μ) and f̃(μ, ã)."""

    @property
    def n_states(self) -> int: ...
    @property
    def n_feedbacks(self) -> int: ...
    @property
    def gamma(self) -> float: ...
    @property
    def seed(self) -> int: ...
    @property
    def agents(self) -> Optional[int]: ...
    @property
    def calls(self) -> int: ...
    @property
    def budget(self) -> Optional[int]: ...
    @property
    def mu(self) -> npt.NDArray[np.float64]: ...
    def reset(self, mu0: _Vec) -> npt.NDArray[np.float64]:
        """Sets μ to ``mu0`` (a point of the simplex)."""
    def step(self, feedback: _Feedback) -> Tuple[npt.NDArray[np.float64], float]:
        """(μ', reward) from the current μ; μ becomes μ'."""
    def sample_step(self, mu: _Vec, feedback: _Feedback) -> Tuple[npt.NDArray[np.float64], float]:
        """(μ', reward) from ``mu``; the current μ is unchanged."""
    def step_many(
        self, mus: npt.ArrayLike, feedbacks: npt.ArrayLike
    ) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """K transitions: ``mus`` K × |S|, ``feedbacks`` K indices → (K × |S|, K)."""

class LearnedPolicy:
    """A learner's policy: μ ↦ feedback index (or intensities)."""

    def __call__(self, mu: _Vec) -> Union[int, npt.NDArray[np.float64]]: ...

class Model:
    """A finite mean-field model (see ``mfrl.Model``)."""

    @staticmethod
    def builtin(name: str, **params: Any) -> "Model": ...
    @staticmethod
    def random(seed: int, states: int = 3, gamma: float = 0.8, common_noise: bool = False) -> "Model": ...
    @staticmethod
    def from_toml_text(text: str, origin: str = "<model file>") -> "Model": ...
    @staticmethod
    def from_dict(d: Dict[str, Any]) -> "Model": ...
    @staticmethod
    def _from_recipe(recipe: str) -> "Model": ...
    @property
    def recipe(self) -> str: ...
    @property
    def name(self) -> str: ...
    @property
    def n_states(self) -> int: ...
    @property
    def n_actions(self) -> int: ...
    @property
    def options(self) -> List[int]: ...
    @property
    def n_feedbacks(self) -> int: ...
    @property
    def gamma(self) -> float: ...
    @property
    def dt(self) -> float: ...
    @property
    def noise_probs(self) -> npt.NDArray[np.float64]: ...
    @property
    def state_names(self) -> List[str]: ...
    @property
    def reward_bound(self) -> float: ...
    @property
    def relaxed(self) -> bool: ...
    @property
    def standard_starts(self) -> npt.NDArray[np.float64]: ...
    def actions_of(self, j: int) -> List[int]: ...
    def feedback_index(self, feedback: _Feedback) -> int: ...
    def transition(self, mu: _Vec, feedback: _Feedback, outcome: int = 0) -> Tuple[npt.NDArray[np.float64], float]: ...
    def grid(self, n: int) -> Grid: ...
    def _solve(
        self, grid: int = 20, solver: str = "pi", starts: Any = None, values_all: bool = False
    ) -> Tuple[
        Dict[str, Any],
        npt.NDArray[np.float64],
        npt.NDArray[np.float64],
        npt.NDArray[np.uintp],
        npt.NDArray[np.float64],
    ]: ...
    def _solve_robust(
        self,
        grid: int = 20,
        radius: Optional[float] = None,
        order: Optional[float] = None,
        ground: Optional[str] = None,
        lambda_grid: Optional[str] = None,
        starts: Any = None,
    ) -> Tuple[Dict[str, Any], npt.NDArray[np.float64], npt.NDArray[np.uintp]]: ...
    def _reference(
        self, grid: int = 20, starts: Any = None, settings: Optional[Dict[str, Any]] = None
    ) -> Tuple[Dict[str, Any], ReferenceFunction]: ...
    def _evaluate(
        self,
        policy: Callable[[npt.NDArray[np.float64]], Any],
        init: Any = None,
        eval_noise: Any = None,
        eval_seed: int = 0,
        gap_sample: int = 20,
        mc_paths: int = 128,
        exact_leaves: int = 64,
        reference: Optional[Dict[str, Any]] = None,
        stream: int = 0,
    ) -> Dict[str, Any]: ...
    def simulator(self, seed: int = 0, agents: Optional[int] = None) -> Simulator: ...

def check_theorem2(
    model: Model,
    q_table: npt.ArrayLike,
    grid: int,
    seed: int = 0,
    sample: int = 200,
    reference: Optional[Dict[str, Any]] = None,
    training: Optional[Dict[str, Any]] = None,
    radius: Optional[float] = None,
    order: Optional[float] = None,
    ground: Optional[str] = None,
    lambda_grid: Optional[str] = None,
) -> Dict[str, Any]: ...
def check_corollary3(
    model: Model,
    q_table: npt.ArrayLike,
    grid: int,
    taus: Sequence[float] = ...,
    seed: int = 0,
    sample: int = 200,
    reference: Optional[Dict[str, Any]] = None,
    training: Optional[Dict[str, Any]] = None,
    radius: Optional[float] = None,
    order: Optional[float] = None,
    ground: Optional[str] = None,
    lambda_grid: Optional[str] = None,
) -> Dict[str, Any]: ...
def gap_verdict(gap: float, bound: float, std_error: float) -> Optional[str]: ...
def learn(
    model: Model,
    learner: str = "mfq",
    grid: int = 4,
    budget: Optional[int] = None,
    seed: int = 0,
    **settings: Any,
) -> Tuple[LearnedPolicy, Optional[npt.NDArray[np.float64]], Dict[str, Any]]: ...
def mfq(
    model: Model,
    grid: int = 4,
    seed: int = 0,
    gap_sample: int = 20,
    reference: Optional[Dict[str, Any]] = None,
    radius: Optional[float] = None,
    order: Optional[float] = None,
    ground: Optional[str] = None,
    lambda_grid: Optional[str] = None,
    **settings: Any,
) -> Tuple[Dict[str, Any], npt.NDArray[np.float64]]: ...
def bench_learners(
    out: _Path,
    suite: str = "standard",
    learners: Optional[List[Any]] = None,
    budget: Optional[int] = None,
    seeds: Optional[int] = None,
    models: Optional[List[str]] = None,
    model_files: List[_Path] = ...,
    population: List[int] = ...,
    eval_seed: int = 0,
    mc_paths: Optional[int] = None,
    exact_leaves: Optional[int] = None,
    radius: Optional[float] = None,
    order: Optional[float] = None,
    ground: Optional[str] = None,
    lambda_grid: Optional[str] = None,
) -> Dict[str, Any]: ...
def sweep(config: _Path, out: _Path, shard: str = "1/1", learner: Any = None) -> Dict[str, Any]: ...
def ddpg(
    out: _Path,
    model: Optional[str] = None,
    config: Optional[_Path] = None,
    resume: bool = False,
    stop_after: Optional[int] = None,
    **hyper: Any,
) -> Dict[str, Any]: ...
def learners() -> Dict[str, Any]: ...
def _panic(in_worker: bool) -> None:
    """Panics (a test of the panic handling: raises PanicException)."""
