"""Shared helpers: the `mfrl` CLI binary (the Rust crate's, built by `cargo build --release`) and
a comparison of two JSON reports that allows only timings to differ."""

import importlib.util
import json
import math
import re
import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]

# fields that measure time, not the computation: they differ between any two runs
TIMINGS = {"seconds", "updates_per_second", "eval_seconds", "steps_per_second"}
# a duration inside a message ("…, 0.27 s, stopped: decided")
DURATION = re.compile(r"\b\d+(\.\d+)? s\b")


def timing(key):
    """Whether a field measures time (a duration, a rate, a clock reading `…_at`)."""
    return key in TIMINGS or key.endswith("_at")


def load_script(name):
    """The module scripts/NAME.py (plain Python, no crate build needed), for its tests."""
    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def cli_path():
    p = os.environ.get("MFRL_BIN") or str(ROOT / "target" / "release" / "mfrl")
    return p if os.path.exists(p) else None


@pytest.fixture(scope="session")
def cli():
    """Runs `mfrl ARGS --json` and returns (exit code, parsed JSON)."""
    path = cli_path()
    if path is None:
        if os.environ.get("MFRL_REQUIRE_CLI"):
            pytest.fail("the mfrl binary is missing (cargo build --release, or set MFRL_BIN)")
        pytest.skip("the mfrl binary is missing (cargo build --release, or set MFRL_BIN)")

    def run(*args, ok=(0,)):
        r = subprocess.run([path, *args, "--json"], capture_output=True, text=True, cwd=ROOT, timeout=600)
        assert r.returncode in ok, f"mfrl {' '.join(args)}: exit {r.returncode}\n{r.stderr}"
        return r.returncode, json.loads(r.stdout)

    return run


def same(a, b, path="", tol=1e-12):
    """Asserts that two JSON values are equal, numbers to `tol` (absolute, relative above 1),
    ignoring the timing fields and the durations inside messages."""
    if isinstance(a, dict) and isinstance(b, dict):
        ka = {k for k in a if not timing(k)}
        kb = {k for k in b if not timing(k)}
        assert ka == kb, f"{path}: keys differ: {sorted(ka ^ kb)}"
        for k in ka:
            same(a[k], b[k], f"{path}.{k}", tol)
    elif isinstance(a, list) and isinstance(b, list):
        assert len(a) == len(b), f"{path}: lengths {len(a)} != {len(b)}"
        for i, (x, y) in enumerate(zip(a, b)):
            same(x, y, f"{path}[{i}]", tol)
    elif isinstance(a, str) and isinstance(b, str):
        assert DURATION.sub("<t> s", a) == DURATION.sub("<t> s", b), f"{path}: {a!r} != {b!r}"
    elif isinstance(a, bool) or isinstance(b, bool) or a is None or b is None or isinstance(a, str):
        assert a == b, f"{path}: {a!r} != {b!r}"
    elif isinstance(a, (int, float)) and isinstance(b, (int, float)):
        assert math.isclose(a, b, rel_tol=tol, abs_tol=tol), f"{path}: {a!r} != {b!r}"
    else:
        assert a == b, f"{path}: {a!r} != {b!r}"
