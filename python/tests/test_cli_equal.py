"""The Python API computes the CLI's numbers: each test runs the `mfrl` binary and the same
computation from Python, and compares the reports field by field (numbers to 1e-12; only the
timings may differ)."""

import sys

import numpy as np
import pytest

import mfrl
from conftest import ROOT, same


def test_solve_equals_cli_for_every_solver(cli):
    _, want = cli("solve", "--model", "cyber", "--grid", "8", "--solver", "all", "--values", "all")
    sol = mfrl.Model.builtin("cyber").solve(grid=8, solver="all", values_all=True)
    same(sol.report.to_dict(), want)
    # the arrays are the report's table, point by point
    table = want["table"]
    assert sol.points.shape == (len(table), 4)
    np.testing.assert_array_equal(sol.points, [t["point"] for t in table])
    np.testing.assert_array_equal(sol.values, [t["value"] for t in table])
    model = mfrl.Model.builtin("cyber")
    assert [model.actions_of(int(j)) for j in sol.policy] == [t["action"] for t in table]
    # the status and residual are the first solver's (VI)
    assert sol.solver == "vi" and sol.residual == want["solvers"]["vi"]["residual"]


def test_q_table_is_the_bellman_backup_of_the_values(cli):
    # Q̌(μ̌, ã) = f̃(μ̌, ã) + γ V̌(Proj Φ(μ̌, ã)) (eq. (10)), rebuilt here from the known model's
    # step and the grid's projection; max over ã is V̌ and the argmax the policy
    model = mfrl.Model.builtin("cyber")
    sol = model.solve(grid=6)
    g = model.grid(6)
    for i in [0, 5, 17, len(g) - 1]:
        for j in range(model.n_feedbacks):
            nxt, r = model.transition(sol.points[i], j)
            q = r + model.gamma * sol.values[g.project(nxt)]
            assert abs(q - sol.q[i, j]) <= 1e-12
        assert abs(sol.q[i].max() - sol.values[i]) <= 1e-12
        assert sol.q[i, sol.policy[i]] == sol.q[i].max()


def test_solve_of_params_random_and_file_models_equals_cli(cli):
    _, want = cli("solve", "--model", "cyber", "--dt", "0.1", "--grid", "6", "--solver", "pi")
    same(mfrl.Model.builtin("cyber", dt=0.1).solve(grid=6).report.to_dict(), want)
    _, want = cli("solve", "--model", "random:7:3", "--gamma", "0.9", "--grid", "10", "--solver", "lp")
    same(mfrl.Model.random(7, states=3, gamma=0.9).solve(grid=10, solver="lp").report.to_dict(), want)
    f = str(ROOT / "models" / "sis.toml")
    _, want = cli("solve", "--model-file", f, "--grid", "20", "--solver", "pi")
    same(mfrl.Model.from_toml(f).solve(grid=20).report.to_dict(), want)


@pytest.mark.skipif(sys.version_info < (3, 11), reason="tomllib needs Python 3.11")
def test_from_dict_is_the_model_file():
    import tomllib

    for name in ["sis", "seirs", "systemic"]:
        f = ROOT / "models" / f"{name}.toml"
        with open(f, "rb") as fh:
            d = tomllib.load(fh)
        a = mfrl.Model.from_dict(d).solve(grid=5)
        b = mfrl.Model.from_toml(f).solve(grid=5)
        np.testing.assert_array_equal(a.q, b.q)


def test_reference_equals_cli(cli):
    _, want = cli("reference", "--model", "cyber", "--grid", "10")
    model = mfrl.Model.builtin("cyber")
    ref = model.reference(grid=10)
    same(ref.report.to_dict(), want)
    for p in want["points"]:
        assert ref.v_star(p["init"]) == p["value"]


def test_mfq_equals_cli(cli):
    _, want = cli("mfq", "--model", "cyber", "--grid", "4", "--kappa", "0.8", "--episodes", "150", "--seed", "3")
    rep = mfrl.mfq(mfrl.Model.builtin("cyber"), grid=4, kappa=0.8, episodes=150, seed=3)
    same(rep.report.to_dict(), want)
    # eps is the sup distance of the table to the exact Q̌ (policy iteration)
    exact = mfrl.Model.builtin("cyber").solve(grid=4).q
    assert abs(np.abs(rep.q - exact).max() - want["eps"]) <= 1e-12


def test_theorem2_on_a_numpy_table_equals_cli(cli):
    # the CLI learns MFQ's table and checks it; here the same table (same route, same bits) is
    # handed over as a numpy array (a random model: its check takes 2 s, cyber's 30 s)
    args = ["--model", "random:1:3", "--grid", "6", "--kappa", "0.75", "--episodes", "100", "--seed", "0"]
    _, want = cli("check", "theorem2", *args, ok=(0, 4))
    assert want["verdict"] == "certified" and want["informative"]
    model = mfrl.Model.random(1, states=3, gamma=0.8)
    learned = mfrl.learn(model, "mfq", grid=6, kappa=0.75, episodes=100, seed=0)
    q = np.array(learned.q, dtype=np.float64, copy=True)
    rep = mfrl.check_theorem2(model, q, grid=6, seed=0, training=learned.training.to_dict())
    same(rep.report.to_dict(), want)
    # a table moved by 0.01 moves ε by 0.01 (ε = ‖Q̌_N − Q̌‖∞, measured against the exact Q̌)
    exact = model.solve(grid=6).q
    moved = mfrl.check_theorem2(model, q + 0.01, grid=6, seed=0)
    assert abs(moved.eps - np.abs(q + 0.01 - exact).max()) <= 1e-12
    assert moved.training.learner == "python"
    # the exact table itself: ε = 0 and the theorem holds with its ε_S part alone
    at_exact = mfrl.check_theorem2(model, exact, grid=6, seed=0)
    assert at_exact.eps <= 1e-12 and at_exact.verdict == "certified"


def test_corollary3_on_a_numpy_table_equals_cli(cli):
    args = ["--model", "random:1:3", "--grid", "6", "--episodes", "100", "--tau", "0.1,10"]
    _, want = cli("check", "corollary3", *args, ok=(0, 4))
    model = mfrl.Model.random(1, states=3)
    learned = mfrl.learn(model, "mfq", grid=6, episodes=100)
    rep = mfrl.check_corollary3(model, learned.q, grid=6, taus=[0.1, 10], training=learned.training.to_dict())
    same(rep.report.to_dict(), want)


def test_learners_listing_equals_cli(cli):
    _, want = cli("learners")
    same({"learners": [e.to_dict() for e in mfrl.learners()]}, want)
