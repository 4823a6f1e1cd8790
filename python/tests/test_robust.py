"""The robust ball (proofs/robust.md R8) from Python: the model file's [robust] under the
arguments radius, order, ground, lambda_grid, as the CLI's flags; the same reports as the CLI;
radius 0 the nominal results; bad input a ValueError naming the parameter."""

import numpy as np
import pytest

import mfrl
from conftest import ROOT, same

SIS = ROOT / "models" / "sis-robust.toml"


def test_solve_robust_equals_cli(cli):
    _, want = cli("solve", "--model-file", str(SIS), "--grid", "12", "--radius", "0.25", "--lambda-grid", "peer")
    rep = mfrl.Model.from_toml(SIS).solve_robust(grid=12, radius=0.25, lambda_grid="peer")
    same(rep.report.to_dict(), want)
    assert rep.values.shape == (13,) and rep.policy.shape == (13,)


def test_radius_zero_is_the_nominal_problem():
    m = mfrl.Model.from_toml(SIS)
    np.testing.assert_array_equal(m.solve_robust(grid=12, radius=0).values, m.solve(grid=12, solver="vi").values)
    a = mfrl.mfq(m, grid=4, episodes=50)
    b = mfrl.mfq(m, grid=4, episodes=50, radius=0)
    assert a.eps == b.eps and "robust" not in b.report.fields()
    r = mfrl.mfq(m, grid=4, episodes=50, radius=0.25)
    assert r.robust.radius == 0.25 and r.eps == r.robust.q_error
    np.testing.assert_array_equal(a.q, r.q)


def test_mfq_equals_cli_with_a_radius(cli):
    _, want = cli("mfq", "--model-file", str(SIS), "--grid", "4", "--episodes", "50", "--radius", "0.25")
    same(mfrl.mfq(mfrl.Model.from_toml(SIS), grid=4, episodes=50, radius=0.25).report.to_dict(), want)


@pytest.mark.parametrize(
    "call, words",
    [
        (lambda m: m.solve_robust(grid=4), ["radius"]),
        (lambda m: m.solve_robust(grid=4, radius=-1), ["radius", "m ≥ 0"]),
        (lambda m: m.solve_robust(grid=4, radius=0.1, order=0.5), ["order", "q ≥ 1"]),
        (lambda m: m.solve_robust(grid=4, radius=0.1, ground="gamma"), ["ground", "beta"]),
        (lambda m: m.solve_robust(grid=4, radius=0.1, lambda_grid="1,-2"), ["lambda-grid"]),
        (lambda m: mfrl.mfq(m, grid=4, order=2), ["order"]),
    ],
)
def test_bad_balls_raise_value_error_naming_the_parameter(call, words):
    with pytest.raises(ValueError) as e:
        call(mfrl.Model.from_toml(SIS))
    for w in words:
        assert w in str(e.value)


def test_a_model_without_common_noise_takes_no_radius():
    with pytest.raises(ValueError, match="radius"):
        mfrl.Model.builtin("cyber").solve_robust(grid=4, radius=0.1)


def test_check_theorem2_with_a_radius_equals_cli(cli):
    """The robust check (proofs/robust.md R9) on robust MFQ's table: the same ε, ε', left side
    and ball as `mfrl check theorem2 --radius`, whose learner is the same robust MFQ (the ball's
    metric given here as its setting); radius 0 is the nominal check; a bad radius raises."""
    m = mfrl.Model.from_toml(SIS)
    beta = [0.5, 0.81, 1.8]
    metric = [abs(a - b) for a in beta for b in beta]
    learned = mfrl.learn(m, "robust-mfq", grid=4, radius=0.25, metric=metric, updates=20000)
    rep = mfrl.check_theorem2(m, learned.q, 4, radius=0.25).to_dict()
    _, want = cli(
        "check", "theorem2", "--model-file", str(SIS), "--grid", "4", "--radius", "0.25",
        "--set", "updates=20000", "--sample", "200",
    )
    for k in ["eps", "eps_prime", "lhs", "lhs_upper", "verdict", "robust"]:
        same(rep[k], want[k], k)
    assert rep["robust"]["radius"] == 0.25
    nominal = mfrl.check_theorem2(m, learned.q, 4).to_dict()
    zero = mfrl.check_theorem2(m, learned.q, 4, radius=0).to_dict()
    assert nominal.get("robust") is None and zero.get("robust") is None
    assert nominal["eps"] == zero["eps"] and nominal["eps"] != rep["eps"]
    with pytest.raises(ValueError, match="radius"):
        mfrl.check_corollary3(m, learned.q, 4, radius=-1)
