"""Result objects: a report of the library (the CLI's JSON, field for field) with attribute
access, numpy arrays beside it where a table belongs, ``to_dict()``, a readable ``repr`` and
pickling. A number that was not computed is ``None`` (the CLI's ``null``), never 0."""

from __future__ import annotations

import copy
from typing import Any, Dict, Iterator, Mapping, Optional

import numpy as np


def _wrap(v: Any) -> Any:
    if isinstance(v, dict):
        return Report(v)
    if isinstance(v, list):
        return [_wrap(x) for x in v]
    return v


def _plain(v: Any) -> Any:
    if isinstance(v, Report):
        return v.to_dict()
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, np.generic):
        return v.item()
    return v


def _short(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, np.ndarray):
        return f"array{v.shape}"
    if isinstance(v, (list, dict)):
        return f"<{type(v).__name__} of {len(v)}>"
    return repr(v)


class Report:
    """A report: its fields as attributes (nested reports too) and by subscript.

    ``report.field`` and ``report["field"]`` give the same value; ``fields()`` lists them;
    ``to_dict()`` gives the plain JSON-like dict (arrays as lists); ``report`` is the library's
    report itself, equal to the CLI's ``--json`` output for the same inputs. (No ``keys()`` or
    ``values()`` methods: ``values`` is a field of several reports.)
    """

    _arrays: Dict[str, np.ndarray]

    def __init__(self, data: Mapping[str, Any], extra: Optional[Mapping[str, Any]] = None, **arrays: Any) -> None:
        object.__setattr__(self, "_data", dict(data))
        object.__setattr__(self, "_extra", dict(extra or {}))
        object.__setattr__(self, "_arrays", dict(arrays))

    @property
    def report(self) -> "Report":
        """The library's report itself: the CLI's ``--json`` object, field for field (without the
        arrays and conveniences this object adds)."""
        return Report(self._data)

    # attribute access -------------------------------------------------------------------
    def __getattr__(self, name: str) -> Any:
        if name.startswith("__"):
            raise AttributeError(name)
        d = object.__getattribute__(self, "_data")
        a = object.__getattribute__(self, "_arrays")
        e = object.__getattribute__(self, "_extra")
        if name in a:
            return a[name]
        if name in e:
            return _wrap(e[name])
        if name in d:
            return _wrap(d[name])
        raise AttributeError(
            f"{type(self).__name__} has no field {name!r}; fields: {', '.join(self.fields())}"
        )

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError(f"{type(self).__name__} is read-only")

    def fields(self) -> list:
        """The names of the fields (the report's, then the arrays')."""
        seen = list(self._data)
        for k in list(self._extra) + list(self._arrays):
            if k not in seen:
                seen.append(k)
        return seen

    def __dir__(self) -> list:
        return sorted(set(super().__dir__()) | set(self.fields()))

    # mapping ----------------------------------------------------------------------------
    def __getitem__(self, key: str) -> Any:
        if key in self._arrays:
            return self._arrays[key]
        if key in self._extra:
            return _wrap(self._extra[key])
        return _wrap(self._data[key])

    def __contains__(self, key: object) -> bool:
        return key in self.fields()

    def __iter__(self) -> Iterator[str]:
        return iter(self.fields())

    def __len__(self) -> int:
        return len(self.fields())

    def __eq__(self, other: object) -> bool:
        if isinstance(other, Report):
            return self.to_dict() == other.to_dict()
        if isinstance(other, Mapping):
            return self.to_dict() == _plain(dict(other))
        return NotImplemented

    __hash__ = None  # type: ignore[assignment]

    def to_dict(self) -> Dict[str, Any]:
        """The report as a plain dict (nested dicts and lists; arrays as lists): the library's
        report (``.report``, the CLI's JSON), with this object's additions over it."""
        out = copy.deepcopy(self._data)
        for k, v in self._extra.items():
            out[k] = _plain(v)
        for k, v in self._arrays.items():
            out[k] = _plain(v)
        return out

    # pickle -----------------------------------------------------------------------------
    def __getstate__(self) -> Dict[str, Any]:
        return {"data": self._data, "extra": self._extra, "arrays": self._arrays}

    def __setstate__(self, state: Dict[str, Any]) -> None:
        object.__setattr__(self, "_data", state["data"])
        object.__setattr__(self, "_extra", state["extra"])
        object.__setattr__(self, "_arrays", state["arrays"])

    def __reduce__(self) -> Any:
        return (_rebuild, (type(self), self._data, self._extra, self._arrays))

    # printing ---------------------------------------------------------------------------
    _headline: tuple = ()

    def __repr__(self) -> str:
        keys = [k for k in self._headline if k in self.fields()]
        if not keys:
            keys = [k for k, v in self._data.items() if not isinstance(v, (dict, list))][:8]
        body = ", ".join(f"{k}={_short(getattr(self, k))}" for k in keys)
        more = len(self.fields()) - len(keys)
        return f"{type(self).__name__}({body}{', …' if more > 0 else ''})"


def _rebuild(cls: type, data: Dict[str, Any], extra: Dict[str, Any], arrays: Dict[str, Any]) -> "Report":
    return cls(data, extra, **arrays)


class Solution(Report):
    """The exact solution of the projected problem on Š_n (paper eq. (10)): the report of
    ``mfrl solve`` (``grid``, ``gamma``, ``solvers``, ``max_disagreement``, ``points``,
    ``checks``, ``accurate``) and the tables: ``points`` (|Š_n| × |S|, the grid points; the report's
    standard-start lines are ``start_points``), ``values`` (V̌ at each grid point), ``policy`` (its
    greedy feedback index), ``q`` (Q̌, |Š_n| × |Ã|), with ``residual`` and ``status`` of the solver
    whose values these are. The report's own ``points`` (the standard starts' lines) are
    ``start_points`` here and ``report.points``."""

    _headline = ("solver", "status", "residual", "max_disagreement", "accurate")


class ReferenceReport(Report):
    """The certified reference V* (``mfrl reference``): ``points`` [{``init``, ``value``,
    ``bound``, ``action``, ``projected_value``, ``projected_gap``}] and the ``certificate``;
    ``v_star(mu)`` evaluates the reference at any μ (V^π(μ) ≤ V*(μ) ≤ V^π(μ) + ``bound``)."""

    _headline = ("gamma", "projected_grid", "fine_iterations")

    def __init__(self, data: Mapping[str, Any], extra: Optional[Mapping[str, Any]] = None, v_star: Any = None, **arrays: Any) -> None:
        super().__init__(data, extra, **arrays)
        object.__setattr__(self, "_v_star", v_star)

    @property
    def v_star(self) -> Any:
        """V* as a function of μ (an ``mfrl.ReferenceFunction``); not kept by pickle (rebuild
        it with ``model.reference(...)``)."""
        if self._v_star is None:
            raise AttributeError("v_star is not pickled: call model.reference(...) again")
        return self._v_star


class Evaluation(Report):
    """A policy scored by the harness (``mfrl.eval.policy_gap``)."""

    _headline = ("value", "v_star", "gap", "std_error", "reference_bound", "verdict")


class Theorem2Report(Report):
    """Theorem 2 checked on a table (``mfrl check theorem2``'s JSON)."""

    _headline = ("verdict", "lhs", "lhs_lower", "lhs_upper", "eps", "eps_prime", "holds", "informative")


class Corollary3Report(Report):
    """Corollary 3 checked on a table (``mfrl check corollary3``'s JSON)."""

    _headline = ("k_a", "assumption_b_as_stated")


class MfqReport(Report):
    """MFQ measured by the harness (``mfrl mfq``'s JSON) and its table ``q`` (|Š_n| × |Ã|)."""

    _headline = ("eps", "episodes", "updates", "updates_per_second", "kappa", "seed")


class BenchReport(Report):
    """bench-learners' summary (``mfrl bench-learners --json``): ``rows`` and the output folder."""

    _headline = ("suite", "ran", "skipped", "out")


class SweepReport(Report):
    """The sweep's summary (``mfrl sweep --json``)."""

    _headline = ("points", "ran", "skipped", "rows", "out")


class DdpgReport(Report):
    """A DDPG run's summary (``mfrl ddpg --json``)."""

    _headline = ("status", "episodes", "seconds", "value_gap")
