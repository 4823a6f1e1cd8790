"""Bad input raises ValueError or TypeError naming the parameter and its allowed range (what a bad
flag gets from the CLI), an exception raised by a Python callback reaches the caller as itself,
and nothing crashes the interpreter."""

import numpy as np
import pytest

import mfrl


@pytest.fixture(scope="module")
def cyber():
    return mfrl.Model.builtin("cyber")


@pytest.mark.parametrize(
    "call, exc, words",
    [
        (lambda m: m.solve(grid=0), ValueError, ["grid.n", "n ≥ 1"]),
        (lambda m: m.solve(solver="newton"), ValueError, ["solver", "vi, pi, lp, all"]),
        (lambda m: m.grid(0), ValueError, ["grid.n"]),
        (lambda m: m.solve(starts=[[0.5, 0.6, 0, 0]]), ValueError, ["init[0]", "sum"]),
        (lambda m: m.transition([0.25] * 4, 16), ValueError, ["feedback", "0..16"]),
        (lambda m: m.transition([0.25] * 4, [0, 2, 0, 0]), ValueError, ["feedback[1]", "0..2"]),
        (lambda m: m.transition([0.25] * 4, 0, outcome=1), ValueError, ["outcome", "0..1"]),
        (lambda m: m.transition([0.25] * 3, 0), ValueError, ["mu", "4 states"]),
        (lambda m: m.transition("abc", 0), TypeError, ["mu"]),
        (lambda m: m.evaluate(3), TypeError, ["policy", "callable"]),
        (lambda m: m.evaluate(lambda mu: 99), ValueError, ["policy(mu)", "0..16"]),
        (lambda m: m.evaluate(lambda mu: "x"), TypeError, ["policy(mu)"]),
        (lambda m: m.evaluate(lambda mu: 0, mc_paths=1), ValueError, ["eval.mc_paths", "≥ 2"]),
        (lambda m: m.evaluate(lambda mu: 0, eval_noise=[0.5, 0.5]), ValueError, ["eval-noise", "no common noise"]),
        (lambda m: m.reference(settings={"fine_grd": 3}), ValueError, ["fine_grd", "fine_grid"]),
        (lambda m: m.reference(settings={"fine_grid": 0}), ValueError, ["reference.fine_grid", "≥ 1"]),
        (lambda m: m.simulator().reset([0.5, 0.6, 0, 0]), ValueError, ["mu0", "sum"]),
        (lambda m: m.simulator().step(16), ValueError, ["feedback", "0..16"]),
        (lambda m: m.simulator().step(-1), ValueError, ["feedback", "0..16"]),
        (lambda m: m.simulator().step(1.5), TypeError, ["feedback"]),
        (lambda m: m.simulator().step_many(np.full((2, 4), 0.25), [0]), ValueError, ["feedbacks", "2"]),
        (lambda m: m.simulator().step_many(np.full((2, 3), 1 / 3), [0, 0]), ValueError, ["mus", "|S| = 4"]),
        (lambda m: m.simulator().step_many([[0.25] * 4, [1, 1, 0, 0]], [0, 0]), ValueError, ["mus[1]", "sum"]),
        (lambda m: m.simulator().step_many(np.full((1, 4), 0.25), [16]), ValueError, ["feedbacks[0]", "0..16"]),
        (lambda m: m.simulator(agents=0), ValueError, ["agents"]),
        (lambda m: mfrl.check_theorem2(m, np.zeros((3, 16)), grid=4), ValueError, ["q_table", "(35, 16)"]),
        (lambda m: mfrl.check_theorem2(m, np.full((35, 16), np.nan), grid=4), ValueError, ["q_table[0, 0]", "not finite"]),
        (lambda m: mfrl.check_corollary3(m, np.zeros((35, 16)), grid=4, taus=[-1]), ValueError, ["taus", "positive"]),
        (lambda m: mfrl.mfq(m, kappa=0.3), ValueError, ["kappa", "(0.5, 1)"]),
        (lambda m: mfrl.mfq(m, kapa=0.7), ValueError, ["kapa", "kappa"]),
        (lambda m: mfrl.learn(m, "nope"), ValueError, ["learner", "mfq"]),
        (lambda m: mfrl.learn(m, "random"), ValueError, ["budget"]),
    ],
)
def test_bad_input_names_the_parameter(cyber, call, exc, words):
    with pytest.raises(exc) as e:
        call(cyber)
    for w in words:
        assert w in str(e.value), (w, str(e.value))


@pytest.mark.parametrize(
    "build, words",
    [
        (lambda: mfrl.Model.builtin("cyber", lamda=0.3), ["lamda", "lambda"]),
        (lambda: mfrl.Model.builtin("cyber", dt=5.0), ["dt"]),
        (lambda: mfrl.Model.builtin("cyber", gamma=1.5), ["gamma", "(0, 1)"]),
        (lambda: mfrl.Model.builtin("cybr"), ["name", "random:SEED"]),
        (lambda: mfrl.Model.builtin("swarm"), ["swarm", "not a finite model"]),
        (lambda: mfrl.Model.random(1, states=5), ["states", "2..=4"]),
        (lambda: mfrl.Model.random(1, gamma=1.0), ["gamma", "(0, 1)"]),
        (lambda: mfrl.Model.from_dict({"name": "x"}), ["states"]),
        (lambda: mfrl.Model.from_dict({"name": "x", "states": ["A", "B"], "gamma": 0.5,
                                       "dynamics": {"kind": "map", "next": {"A": "mu.A +", "B": "mu.B"}},
                                       "reward": {"reward": "0"}}), ["dynamics.next.A"]),
    ],
)
def test_bad_models_name_the_key(build, words):
    with pytest.raises(ValueError) as e:
        build()
    for w in words:
        assert w in str(e.value), (w, str(e.value))


def test_missing_files_are_os_errors():
    with pytest.raises(FileNotFoundError):
        mfrl.Model.from_toml("no/such/model.toml")
    with pytest.raises(FileNotFoundError):
        mfrl.Model.builtin("no/such/model.toml")


def test_a_policys_exception_reaches_the_caller(cyber):
    calls = []

    def policy(mu):
        calls.append(1)
        if len(calls) > 3:
            raise ZeroDivisionError("from the policy")
        return 0

    with pytest.raises(ZeroDivisionError, match="from the policy"):
        cyber.evaluate(policy)
    # the evaluation stopped calling Python after the exception
    n = len(calls)
    assert n < 50
    # and the model is still usable
    assert cyber.evaluate(lambda mu: 0, init=[0.25] * 4, gap_sample=2).std_error == 0.0


def test_a_learners_exception_and_budget_reach_the_caller(tmp_path):
    class Greedy:
        name = "greedy-budget"

        def learn(self, sim, budget, seed):
            for _ in range(budget + 1):  # one call too many
                sim.step(0)
            return lambda mu: 0

    with pytest.raises(ValueError, match="budget exhausted"):
        mfrl.bench_learners("quick", learners=[Greedy()], models=["cyber"], seeds=1, budget=100, out=tmp_path / "a")

    class Broken:
        name = "broken"

        def learn(self, sim, budget, seed):
            raise KeyError("inside learn")

    with pytest.raises(KeyError, match="inside learn"):
        mfrl.bench_learners("quick", learners=[Broken()], models=["cyber"], seeds=1, budget=100, out=tmp_path / "b")

    with pytest.raises(TypeError, match="learner name nor an object"):
        mfrl.bench_learners("quick", learners=[3], models=["cyber"], out=tmp_path / "c")


@pytest.mark.parametrize("in_worker", [True, False])
def test_a_rust_panic_is_an_exception_not_an_abort(in_worker):
    with pytest.raises(BaseException) as e:
        mfrl._native._panic(in_worker)
    assert type(e.value).__name__ == "PanicException" and "deliberate panic" in str(e.value)
    assert mfrl.Model.builtin("cyber").solve(grid=3).accurate  # and the interpreter goes on
