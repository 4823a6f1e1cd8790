"""mfrl: mean-field control and reinforcement learning, measured against exact solutions.

The Python face of the Rust crate ``mfrl`` (Carmona, Laurière, Tan, *Model-Free Mean-Field
Reinforcement Learning*, 2019): the mean-field MDP on the simplex (paper §2, eq. (4)–(9)), the
exact solution of the projected problem on the grid Š_n (eq. (10)) by value iteration, policy
iteration or the LP, the certified reference V* on the continuous simplex, the evaluation harness
(a policy's value on the true dynamics, its gap to V* with its standard error and verdict), and
the numerical checks of Theorem 2 and Corollary 3 on any Q-table — yours included.

Every figure comes from the crate's own code path, so it has the same bits as the CLI's
(``mfrl solve``, ``mfrl check theorem2``, …). Every number is certified, carries its error, or is
absent (``None``). Bad input raises ``ValueError`` (or ``TypeError``) naming the parameter and its
allowed range; long calls release the GIL and stop on Ctrl-C.

>>> import mfrl
>>> model = mfrl.Model.builtin("cyber")
>>> sol = model.solve(grid=10)
>>> sol.q.shape == (model.grid(10).size, model.n_feedbacks)
True
"""

from __future__ import annotations

import os
import tempfile
import time
from typing import Any, Callable, Dict, Iterable, List, Optional, Sequence, Tuple, Union

import numpy as np

from . import _native
from ._native import Grid, LearnedPolicy, ReferenceFunction, Simulator, set_progress
from ._results import (
    BenchReport,
    Corollary3Report,
    DdpgReport,
    Evaluation,
    MfqReport,
    ReferenceReport,
    Report,
    Solution,
    SweepReport,
    Theorem2Report,
)

__version__: str = _native.__version__

__all__ = [
    "Model",
    "Grid",
    "Simulator",
    "ReferenceFunction",
    "LearnedPolicy",
    "Learned",
    "Report",
    "Solution",
    "ReferenceReport",
    "Evaluation",
    "Theorem2Report",
    "Corollary3Report",
    "MfqReport",
    "BenchReport",
    "SweepReport",
    "DdpgReport",
    "check_theorem2",
    "check_corollary3",
    "gap_verdict",
    "learn",
    "mfq",
    "bench_learners",
    "sweep",
    "ddpg",
    "learners",
    "set_progress",
]

ArrayLike = Union[np.ndarray, Sequence[float]]
Feedback = Union[int, Sequence[int], np.ndarray]


class Model:
    """A finite mean-field model: the planner's state is the population's distribution μ on the
    simplex over |S| states, an action a feedback map ã ∈ Ã = A^S (its index j has the first
    state as the most significant digit; ``actions_of(j)`` gives the per-state options), the
    distribution moves by μ' = Φ^{ã,e}(μ) with a finite common noise e (eq. (5)) and the reward is
    f̃(μ, ã) (eq. (6)); the value V and Q solve the Bellman equations (8)–(9).

    Build one with :meth:`builtin`, :meth:`random`, :meth:`from_toml` or :meth:`from_dict`.
    """

    __slots__ = ("_m",)

    def __init__(self, native: "_native.Model") -> None:
        self._m = native

    # sources ------------------------------------------------------------------------------
    @staticmethod
    def builtin(name: str = "cyber", **params: Any) -> "Model":
        """A built-in model by its source name, with its parameters.

        ``name``: ``"cyber"`` (the paper's cyber-security model, §4 Example 1; ``params`` are the
        fields of the config's ``[cyber]`` section: ``lambda_``… as spelled there, e.g. ``dt``,
        ``gamma`` (per step), ``discount`` (per unit of time), ``scheme`` (``"euler"`` or
        ``"expm"``), ``common_noise={"v_h": [...], "prob": [...]}``; unknown names are refused),
        ``"random:SEED"`` or ``"random:SEED:D"`` (a seeded random model on D = 2..4 states;
        ``gamma``, ``common_noise``), or the path of a model file (``….toml``).
        """
        return Model(_native.Model.builtin(name, **params))

    @staticmethod
    def random(seed: int, states: int = 3, gamma: float = 0.8, common_noise: bool = False) -> "Model":
        """A seeded random model on ``states`` = 2..4 states with discount ``gamma`` ∈ (0, 1)
        (``mfrl --model random:SEED:D``); the same seed gives the same model."""
        return Model(_native.Model.random(seed, states, gamma, common_noise))

    @staticmethod
    def from_toml(path: Union[str, os.PathLike]) -> "Model":
        """A declared model from a model file (``models/*.toml``, the README's "Define a
        model"); every check of the file runs here, errors name the file and the key."""
        p = os.fspath(path)
        try:
            with open(p, encoding="utf-8") as f:
                text = f.read()
        except FileNotFoundError:
            raise FileNotFoundError(f"cannot read {p}: no such file") from None
        return Model(_native.Model.from_toml_text(text, p))

    @staticmethod
    def from_dict(d: Dict[str, Any]) -> "Model":
        """A declared model from a dict with the model-file schema (``name``, ``states``,
        ``gamma`` or ``discount``, ``[params]``, ``[noise]``, ``[actions]``, ``[dynamics]``,
        ``[reward]``): the dict a TOML model file parses to."""
        return Model(_native.Model.from_dict(d))

    # description --------------------------------------------------------------------------
    @property
    def name(self) -> str:
        """The model's name (``cyber``, ``random`` or the file's ``name``)."""
        return self._m.name

    @property
    def n_states(self) -> int:
        """|S|."""
        return self._m.n_states

    @property
    def n_actions(self) -> int:
        """|A| (the most options of a state)."""
        return self._m.n_actions

    @property
    def options(self) -> List[int]:
        """The number of options of each state."""
        return self._m.options

    @property
    def n_feedbacks(self) -> int:
        """|Ã|, the number of feedback maps."""
        return self._m.n_feedbacks

    @property
    def gamma(self) -> float:
        """γ, the discount per step."""
        return self._m.gamma

    @property
    def dt(self) -> float:
        """Δt, one step in units of time (1 in discrete time)."""
        return self._m.dt

    @property
    def noise_probs(self) -> np.ndarray:
        """The probabilities of the common-noise outcomes (one outcome: no common noise)."""
        return self._m.noise_probs

    @property
    def state_names(self) -> List[str]:
        """The states' names, in the simplex's coordinate order."""
        return self._m.state_names

    @property
    def reward_bound(self) -> float:
        """C_f, a bound on |f̃| over the simplex and Ã."""
        return self._m.reward_bound

    @property
    def relaxed(self) -> bool:
        """Whether feedbacks may be per-state intensities in [0, 1] (a relaxed view, for DDPG)."""
        return self._m.relaxed

    @property
    def standard_starts(self) -> np.ndarray:
        """The initial distributions reports evaluate at (rows)."""
        return self._m.standard_starts

    def actions_of(self, j: int) -> List[int]:
        """The per-state options of feedback index ``j``."""
        return self._m.actions_of(j)

    def feedback_index(self, feedback: Feedback) -> int:
        """The index j of a feedback given as an int or as per-state options."""
        return self._m.feedback_index(feedback)

    def transition(self, mu: ArrayLike, feedback: Feedback, outcome: int = 0) -> Tuple[np.ndarray, float]:
        """The known model's step: (Φ^{ã,e}(μ), f̃(μ, ã)) for noise outcome ``outcome``
        (eq. (5)–(6); f̃ of a model in continuous time is already multiplied by Δt)."""
        return self._m.transition(mu, feedback, outcome)

    def grid(self, n: int) -> Grid:
        """The grid Š_n of the simplex (its ``points`` are the rows of every table)."""
        return self._m.grid(n)

    # exact --------------------------------------------------------------------------------
    def solve(
        self,
        grid: int = 20,
        solver: str = "pi",
        starts: Optional[ArrayLike] = None,
        values_all: bool = False,
    ) -> Solution:
        """Solve the projected problem on Š_grid exactly (eq. (10), ``mfrl solve``).

        ``solver``: ``"vi"`` (value iteration with its certified stop), ``"pi"`` (policy
        iteration, sparse LU), ``"lp"`` (the linear program, clarabel) or ``"all"`` (the three,
        with their largest disagreement checked against their certified tolerances).
        ``starts``: the distributions of the report's ``points`` (default the model's standard
        starts). ``values_all``: add the report's ``table`` (every grid point), as
        ``--values all``.

        Returns a :class:`Solution`: the CLI's report, and the arrays ``points`` (|Š| × |S|),
        ``values`` (V̌), ``policy`` (greedy feedback indices), ``q`` (Q̌, |Š| × |Ã|) of the first
        solver that ran; ``residual`` is its Bellman residual ‖T̂V − V‖∞ computed apart from the
        solver, ``status`` its status, ``checks`` the a-posteriori checks.
        """
        rep, points, values, policy, q = self._m._solve(grid, solver, starts, values_all)
        order = {"vi": ["vi"], "pi": ["pi"], "lp": ["lp"], "all": ["vi", "pi", "lp"]}[solver]
        first = next(s for s in order if rep["solvers"][s]["report"]["status"] != "skipped")
        entry = rep["solvers"][first]
        extra = dict(
            solver=first,
            residual=entry["residual"],
            status=entry["report"]["status"],
            start_points=rep["points"],
        )
        return Solution(rep, extra, points=points, values=values, policy=policy, q=q)

    def solve_robust(
        self,
        grid: int = 20,
        radius: Optional[float] = None,
        order: Optional[float] = None,
        ground: Optional[str] = None,
        lambda_grid: Optional[str] = None,
        starts: Optional[ArrayLike] = None,
    ) -> Report:
        """The robust projected problem on Š_grid (``mfrl solve --radius``, proofs/robust.md):
        robust value iteration against the worst noise law in the Wasserstein-``order`` ball of
        radius ``radius`` around the model's law, ground metric |x_e − x_e'| on the values of
        the noise parameter ``ground``, the dual's sup over λ by ``lambda_grid`` (``"exact"``,
        ``"peer"`` or a comma-separated list). Each argument given overrides the model file's
        ``[robust]``; with neither, ``radius`` is missing (``ValueError``). The report is the
        CLI's JSON (``vi``, ``residual_exact_operator``, ``points``, ``checks``, ``accurate``),
        with the arrays ``values`` (robust V̌ on the grid) and ``policy``. A transport LP of the
        residual that clarabel does not solve leaves ``residual_exact_operator`` ``None`` (with
        ``residual_message``) and ``accurate`` false; it raises nothing."""
        rep, values, policy = self._m._solve_robust(grid, radius, order, ground, lambda_grid, starts)
        return Report(rep, None, values=values, policy=policy)

    def reference(
        self,
        grid: int = 20,
        starts: Optional[ArrayLike] = None,
        settings: Optional[Dict[str, Any]] = None,
    ) -> ReferenceReport:
        """The certified reference for the true V* on the continuous simplex (``mfrl
        reference``): a candidate policy from a fine grid, evaluated exactly (or by stratified
        Monte Carlo under common noise), with a certificate: V^π ≤ V* ≤ V^π + ``bound``.

        ``grid``: the projected problem compared against at ``starts`` (default the standard
        starts). ``settings``: the ``[reference]`` section (``fine_grid``, ``sample_grid``,
        ``sample_random``, ``seed``, ``mc_paths``, ``truncation``, ``method``, ``max_sweeps``).
        The result's ``v_star`` is the reference as a function of μ (also ``.q(mu, j)``,
        ``.value(mu)`` → (V*, standard error), ``.action(mu)``); it is built once per model and
        settings and shared with :meth:`evaluate`.
        """
        rep, f = self._m._reference(grid, starts, settings)
        return ReferenceReport(rep, None, v_star=f)

    def evaluate(
        self,
        policy: Callable[[np.ndarray], Any],
        init: Optional[ArrayLike] = None,
        eval_noise: Optional[ArrayLike] = None,
        eval_seed: int = 0,
        gap_sample: int = 20,
        mc_paths: int = 128,
        exact_leaves: int = 64,
        reference: Optional[Dict[str, Any]] = None,
    ) -> Evaluation:
        """Score any policy by the harness: its value on the true (unprojected) dynamics against
        the certified reference V*.

        ``policy``: a callable μ (a numpy array) → feedback: an int (the index j), per-state
        option indices (ints), or for a relaxed model per-state intensities in [0, 1] (floats).
        ``init``: one distribution or a list (default the model's standard starts).
        ``eval_noise``: other probabilities of the same common-noise outcomes: the policy and V*
        are then both evaluated under that law. ``eval_seed``: the seed of the Monte-Carlo
        paths (under common noise the first levels of the noise tree are exact, at most
        ``exact_leaves`` leaves, the rest ``mc_paths`` seeded paths: a stratified estimator with
        its standard error); ``gap_sample``: uniform μ₀ of the sample the harness averages over.

        Returns an :class:`Evaluation`: ``value`` (V^π(μ₀)), ``v_star``, ``gap`` = V* − V^π,
        ``std_error`` (its Monte-Carlo standard error, 0 when exact) and ``point_verdict`` at
        each start (scalars when ``init`` is one distribution, arrays otherwise);
        ``reference_bound`` (a gap below it cannot be told from 0); the harness's figures over the
        sample: ``mean_sample_gap`` with ``mean_sample_gap_std_error`` and ``verdict``
        (``positive``, ``indistinguishable_from_zero``, ``not_decided``, ``reference_defect``:
        the rule of ``mfrl.gap_verdict``), and the report's ``points``.
        """
        single = init is not None and np.ndim(init) == 1
        rep = self._m._evaluate(
            policy,
            None if init is None else np.atleast_2d(np.asarray(init, dtype=np.float64)),
            eval_noise,
            eval_seed,
            gap_sample,
            mc_paths,
            exact_leaves,
            reference,
        )
        pts = rep["points"]

        def col(k: str) -> Any:
            v = np.array([p[k] if p[k] is not None else np.nan for p in pts], dtype=np.float64)
            return float(v[0]) if single else v

        extra = dict(
            value=col("value"),
            v_star=col("reference"),
            gap=col("gap"),
            std_error=col("std_error"),
            point_verdict=rep["point_verdicts"][0] if single else rep["point_verdicts"],
        )
        return Evaluation(rep, extra)

    # simulation -----------------------------------------------------------------------------
    def simulator(self, seed: int = 0, agents: Optional[int] = None) -> Simulator:
        """A seeded simulator: ``reset(mu0)``, ``step(feedback)`` → (μ', reward),
        ``step_many(mus, feedbacks)`` → (mus', rewards) over K distributions at once. With
        ``agents`` = N, the N-agent system (exact multinomial steps) instead of the mean field.
        Same seed, same bits."""
        return self._m.simulator(seed, agents)

    def env(self, horizon: int = 100, init: Optional[ArrayLike] = None, agents: Optional[int] = None) -> Any:
        """A Gymnasium environment (``gymnasium.Env`` when gymnasium is installed, a plain class
        with the same methods otherwise): observations μ in a Box, actions the feedback indices
        (Discrete(|Ã|)), episodes of ``horizon`` steps (truncated). See :mod:`mfrl.gym`."""
        from .gym import MeanFieldEnv

        return MeanFieldEnv(self, horizon=horizon, init=init, agents=agents)

    def vector_env(self, num_envs: int, horizon: int = 100, agents: Optional[int] = None) -> Any:
        """``num_envs`` environments stepped together by ``Simulator.step_many``."""
        from .gym import MeanFieldVectorEnv

        return MeanFieldVectorEnv(self, num_envs=num_envs, horizon=horizon, agents=agents)

    # python protocol --------------------------------------------------------------------------
    def __repr__(self) -> str:
        return repr(self._m)

    def __reduce__(self) -> Any:
        return (_model_from_recipe, (self._m.recipe,))


def _model_from_recipe(recipe: str) -> Model:
    return Model(_native.Model._from_recipe(recipe))


def _native_model(model: Any) -> "_native.Model":
    if isinstance(model, Model):
        return model._m
    if isinstance(model, _native.Model):
        return model
    raise TypeError(f"`model`: expected an mfrl.Model, found {type(model).__name__}")


# theorem checks -------------------------------------------------------------------------------
def check_theorem2(
    model: Model,
    q_table: np.ndarray,
    grid: int,
    seed: int = 0,
    sample: int = 200,
    reference: Optional[Dict[str, Any]] = None,
    training: Optional[Dict[str, Any]] = None,
    *,
    radius: Optional[float] = None,
    order: Optional[float] = None,
    ground: Optional[str] = None,
    lambda_grid: Optional[str] = None,
) -> Theorem2Report:
    """Check Theorem 2 and each step of its proof (appendix C) on ``q_table``.

    ``q_table``: Q̌_N, |Š_grid| × |Ã|, rows in the order of ``model.grid(grid).points``.
    The check is ``mfrl check theorem2``'s with the same settings (``seed`` of the sample S and
    of the L_V estimate, ``sample`` uniform points in S, the ``[reference]`` ``reference``):
    sup_μ max_ã |Q̌_N(Proj μ, ã) − Q(μ, ã)| ≤ ε' = ε + [γ(2−γ)/(1−γ)·L_V(1+L_Φ) + L_f̃]·ε_S with
    ε = ‖Q̌_N − Q̌‖∞ measured, the left side as ``lhs`` (maximised, with its ``witness``),
    ``lhs_lower`` and ``lhs_upper`` (certified), the ``verdict`` (certified, refuted or
    undecided), the ``constants`` with their labels, the ``steps`` and the ``audits``.
    ``training``: a training report to echo (e.g. ``learn(...).training``), else an empty one.
    ``radius`` (with ``order``, ``ground``, ``lambda_grid``; else the model file's ``[robust]``):
    a radius m > 0 is the robust check (proofs/robust.md R9), ``q_table`` then a table of the
    robust problem, checked against robust value iteration's Q̌ and the robust reference with the
    ball's constants; the report's ``robust`` gives the ball. Radius 0 is the nominal check.
    """
    rep = _native.check_theorem2(
        _native_model(model), q_table, grid, seed, sample, reference, training,
        radius, order, ground, lambda_grid,
    )
    return Theorem2Report(rep)


def check_corollary3(
    model: Model,
    q_table: np.ndarray,
    grid: int,
    taus: Sequence[float] = (0.1, 1.0, 10.0, 100.0, 1000.0),
    seed: int = 0,
    sample: int = 200,
    reference: Optional[Dict[str, Any]] = None,
    training: Optional[Dict[str, Any]] = None,
    *,
    radius: Optional[float] = None,
    order: Optional[float] = None,
    ground: Optional[str] = None,
    lambda_grid: Optional[str] = None,
) -> Corollary3Report:
    """Check Corollary 3 (the softmax policy of ``q_table`` at each temperature τ of ``taus``)
    with ``mfrl check corollary3``'s settings: ``taus`` [{``tau``, ``lhs``, ``bound``, ``holds``,
    ``slack``, ``informative``, ``worst_point``}], ``k_a``, ``assumption_b_as_stated``, ``note``;
    ``radius`` … as in :func:`check_theorem2` (the robust Q and ε')."""
    rep = _native.check_corollary3(
        _native_model(model), q_table, grid, list(taus), seed, sample, reference, training,
        radius, order, ground, lambda_grid,
    )
    return Corollary3Report(rep)


def gap_verdict(gap: float, bound: float, std_error: float) -> Optional[str]:
    """The harness's one rule for a policy gap against the reference's ``bound`` and the gap's
    ``std_error``: ``positive`` (gap > b + 2·SE), ``reference_defect`` (gap < −(b + 3·SE)),
    ``indistinguishable_from_zero`` (|gap| ≤ b + 2·SE with SE ≤ b), else ``not_decided``; None
    when an input is not finite."""
    return _native.gap_verdict(gap, bound, std_error)


# learners and runs ----------------------------------------------------------------------------
class Learned:
    """A learner's result: ``policy`` (μ → feedback, callable), ``q`` (its Q-table on
    ``model.grid(grid)``, or None), ``training`` (its training report)."""

    __slots__ = ("policy", "q", "training", "grid")

    def __init__(self, policy: Callable[[np.ndarray], Any], q: Optional[np.ndarray], training: Report, grid: int) -> None:
        self.policy = policy
        self.q = q
        self.training = training
        self.grid = grid

    def __repr__(self) -> str:
        q = "None" if self.q is None else f"array{self.q.shape}"
        return f"Learned(learner={self.training.learner!r}, calls={self.training.calls}, q={q}, grid={self.grid})"


def learn(
    model: Model,
    learner: str = "mfq",
    grid: int = 4,
    budget: Optional[int] = None,
    seed: int = 0,
    **settings: Any,
) -> Learned:
    """Train the registry learner ``learner`` (``mfrl.learners()`` lists them and their settings)
    through the model's simulator only, with ``settings`` over its defaults (e.g. MFQ's
    ``kappa``, ``episodes``, ``variant``, ``visit``, ``epsilon``, ``restart``), on Š_grid, with
    ``budget`` simulator calls (default: the learner's own, MFQ's N_epi·|Š|·|Ã|): the same
    route and bits as ``mfrl check --learner NAME``."""
    policy, q, training = _native.learn(_native_model(model), learner, grid, budget, seed, **settings)
    return Learned(policy, q, Report(training), grid)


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
) -> MfqReport:
    """MFQ (Algorithm 1) on Š_grid through the simulator, measured by the harness (``mfrl mfq``):
    ``eps`` = ‖Q̌_N − Q̌‖∞, ``episodes``, ``updates``, ``updates_per_second``, ``covering_time``,
    ``policy_gap`` (the harness's), ``points``, and the table ``q``. ``settings``: ``kappa``
    (κ ∈ (½, 1), default 0.75), ``episodes`` (N_epi, 1000), ``variant`` (``projected`` or
    ``interpolated``), ``visit`` (``exploring-starts`` or ``trajectory``), ``epsilon``,
    ``restart``. ``radius``, ``order``, ``ground``, ``lambda_grid``: the robust ball over the
    model file's ``[robust]`` (as the CLI's flags): with a radius > 0, ``eps`` is measured
    against the exact robust Q̌ and ``robust`` holds the table's robust figures."""
    rep, q = _native.mfq(
        _native_model(model),
        grid,
        seed,
        gap_sample,
        reference,
        radius,
        order,
        ground,
        lambda_grid,
        **settings,
    )
    return MfqReport(rep, None, q=q)


def _out(out: Optional[Union[str, os.PathLike]], what: str) -> str:
    if out is None:
        return tempfile.mkdtemp(prefix=f"mfrl-{what}-")
    return os.fspath(out)


def bench_learners(
    suite: str = "standard",
    learners: Optional[Sequence[Any]] = None,
    out: Optional[Union[str, os.PathLike]] = None,
    budget: Optional[int] = None,
    seeds: Optional[int] = None,
    models: Optional[Sequence[str]] = None,
    model_files: Sequence[Union[str, os.PathLike]] = (),
    population: Sequence[int] = (),
    eval_seed: int = 0,
    mc_paths: Optional[int] = None,
    exact_leaves: Optional[int] = None,
    radius: Optional[float] = None,
    order: Optional[float] = None,
    ground: Optional[str] = None,
    lambda_grid: Optional[str] = None,
) -> BenchReport:
    """Every learner on every model of a suite at budgets B/100, B/10, B of simulator calls,
    scored by the harness (``mfrl bench-learners``).

    ``learners``: names of registry learners and/or Python learners: objects with
    ``learn(simulator, budget, seed)`` returning a policy callable (μ → feedback index) or
    ``(policy, q_table)``; optional attributes ``name``, ``about``, ``tabular``, ``grid`` (the
    table's n), ``budget``. A Python learner sees only the simulator (``reset``, ``step``,
    ``sample_step``, ``step_many``), which refuses calls beyond its budget. ``out``: the folder of
    ``results.jsonl``, ``results.csv``, ``report.md`` and the plots (default a new temporary
    folder; a rerun resumes). The other arguments are the CLI's flags (``radius``, ``order``,
    ``ground``, ``lambda_grid``: the robust ball of every finite model, over its ``[robust]``).
    """
    return BenchReport(
        _native.bench_learners(
            _out(out, "bench"),
            suite,
            None if learners is None else list(learners),
            budget,
            seeds,
            None if models is None else list(models),
            [os.fspath(f) for f in model_files],
            list(population),
            eval_seed,
            mc_paths,
            exact_leaves,
            radius,
            order,
            ground,
            lambda_grid,
        )
    )


def sweep(
    config: Union[str, os.PathLike],
    out: Optional[Union[str, os.PathLike]] = None,
    shard: str = "1/1",
    learner: Optional[Any] = None,
) -> SweepReport:
    """The Theorem 2 / Corollary 3 checks over a sweep config (``mfrl sweep``) into ``out``
    (default a new temporary folder); ``learner``: a registry name or a tabular Python learner
    (``tabular = True``, a ``budget``; write ``kappa = []`` in the config's ``[sweep]`` for a
    learner without that setting)."""
    return SweepReport(_native.sweep(os.fspath(config), _out(out, "sweep"), shard, learner))


def ddpg(
    model: Optional[str] = None,
    config: Optional[Union[str, os.PathLike]] = None,
    out: Optional[Union[str, os.PathLike]] = None,
    resume: bool = False,
    stop_after: Optional[int] = None,
    **hyper: Any,
) -> DdpgReport:
    """DDPG (Algorithm 2) on the relaxed cyber model or the swarm oracle (``mfrl ddpg``), with
    checkpoints in ``out`` (default a new temporary folder; ``resume`` continues with the same
    bits). ``hyper``: fields of the ``[ddpg]`` section over the config's or the paper's defaults
    (``episodes``, ``steps``, ``batch``, ``actor_lr``, ``critic_lr``, ``tau``, ``noise_var``,
    ``hidden``, ``seed``, ``precision``, …)."""
    return DdpgReport(
        _native.ddpg(
            _out(out, "ddpg"),
            model,
            None if config is None else os.fspath(config),
            resume,
            stop_after,
            **hyper,
        )
    )


def learners() -> List[Report]:
    """The learner registry (``mfrl learners --json``): each learner's ``name``, ``about``,
    ``applies_to``, ``env``, ``tabular``, ``in_suites`` and ``settings`` with their defaults."""
    return [Report(e) for e in _native.learners()["learners"]]
