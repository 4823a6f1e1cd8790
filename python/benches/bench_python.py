"""The speed of the Python package (a benchmark, not a test: nothing here asserts a time).

    python python/benches/bench_python.py [--quick]

* ``Simulator.step``: one call from Python (the cyber model, a feedback index), per call;
* ``Simulator.step_many``: K distributions in one call, per distribution;
* ``Model.solve`` from Python against the same solve by the ``mfrl`` binary (``mfrl solve
  --solver pi --json``, wall clock of the process), at the same grid; and the report's own solver
  seconds of each, which time the same code inside.

Timings are the best of several repeats (the least disturbed by other processes)."""

import json
import os
import pathlib
import subprocess
import sys
import time

import numpy as np

import mfrl

ROOT = pathlib.Path(__file__).resolve().parents[2]


def best(f, repeats):
    out = []
    for _ in range(repeats):
        t = time.perf_counter()
        f()
        out.append(time.perf_counter() - t)
    return min(out)


def main():
    quick = "--quick" in sys.argv
    model = mfrl.Model.builtin("cyber")
    noisy = mfrl.Model.builtin("cyber", common_noise={"v_h": [0.3, 0.9], "prob": [0.5, 0.5]})
    n = 20_000 if quick else 200_000
    for name, m in [("cyber", model), ("cyber, common noise", noisy)]:
        sim = m.simulator(seed=0)
        sim.reset([0.25] * 4)
        step = sim.step

        def steps():
            for _ in range(n):
                step(3)

        t = best(steps, 5)
        print(f"Simulator.step ({name}): {t / n * 1e9:.0f} ns per call")
    for k in [1_000, 100_000]:
        sim = model.simulator(seed=0)
        rng = np.random.default_rng(0)
        mus = rng.dirichlet(np.ones(4), size=k)
        fbs = rng.integers(0, 16, size=k)
        t = best(lambda: sim.step_many(mus, fbs), 5 if quick else 20)
        print(f"Simulator.step_many (K = {k}): {t / k * 1e9:.1f} ns per distribution")
    binary = os.environ.get("MFRL_BIN") or str(ROOT / "target" / "release" / "mfrl")
    for grid in ([20] if quick else [20, 40]):
        model.solve(grid=grid)  # warm
        tp = best(lambda: model.solve(grid=grid), 10)
        inner_py = model.solve(grid=grid).report.solvers.pi.seconds
        if os.path.exists(binary):
            cmd = [binary, "solve", "--model", "cyber", "--grid", str(grid), "--solver", "pi", "--json"]
            tr = best(lambda: subprocess.run(cmd, capture_output=True, check=True), 10)
            inner_rs = json.loads(subprocess.run(cmd, capture_output=True, check=True).stdout)["solvers"]["pi"]["seconds"]
            print(
                f"solve, grid {grid}: Python {tp * 1e3:.1f} ms, the mfrl binary {tr * 1e3:.1f} ms "
                f"(Python/Rust = {tp / tr:.3f}); policy iteration inside: {inner_py * 1e3:.1f} ms and {inner_rs * 1e3:.1f} ms"
            )
        else:
            print(f"solve, grid {grid}: Python {tp * 1e3:.1f} ms (no mfrl binary at {binary} to compare)")


if __name__ == "__main__":
    main()
