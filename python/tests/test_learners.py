"""A Python learner in the harness: scored by bench-learners with the same figures as
`Model.evaluate` gives its policy, beside a built-in learner."""

import json

import numpy as np

import mfrl

# the quick suite's cyber model is evaluated with these settings (configs/suite-quick.toml)
QUICK = dict(gap_sample=10, mc_paths=32, exact_leaves=16,
             reference={"fine_grid": 16, "sample_grid": 4, "sample_random": 40})


class OneStepGreedy:
    """Tries every feedback once from the centre and keeps the best immediate reward."""

    name = "one-step-greedy"

    def learn(self, sim, budget, seed):
        d = sim.n_states
        n = min(budget, sim.n_feedbacks)
        mus = np.full((n, d), 1.0 / d)
        _, rewards = sim.step_many(mus, np.arange(n))
        best = int(np.argmax(rewards))
        assert sim.calls == n <= budget
        return lambda mu: best


def test_a_python_learner_is_scored_like_evaluate(tmp_path):
    rep = mfrl.bench_learners("quick", learners=[OneStepGreedy(), "best-constant"], models=["cyber"], seeds=1, out=tmp_path)
    assert {r.learner for r in rep.rows} == {"one-step-greedy", "best-constant"}  # top budget
    # every run of the ladder B/100, B/10, B, one line each in results.jsonl
    lines = [json.loads(x) for x in (tmp_path / "results.jsonl").read_text().splitlines()]
    rows = [r for r in lines if r.get("learner") == "one-step-greedy"]
    assert sorted(r["budget"] for r in rows) == [560, 5600, 56000]
    assert [r["calls"] for r in rows] == [16, 16, 16]  # 16 feedbacks, whatever the budget
    top = [r for r in rep.rows if r.learner == "one-step-greedy"][0]
    assert top.policy_gap_abs == rows[-1]["policy_gap_abs"]
    # the learner's policy is a constant: the harness's figure is evaluate's, bit for bit
    model = mfrl.Model.builtin("cyber")
    sim = model.simulator(seed=0)
    _, rewards = sim.step_many(np.full((16, 4), 0.25), np.arange(16))
    best = int(np.argmax(rewards))
    ev = model.evaluate(lambda mu: best, **QUICK)
    for r in rows:
        assert r["policy_gap_abs"] == ev.mean_sample_gap
        assert r["policy_gap"]["verdict"] == ev.verdict
    assert (tmp_path / "results.jsonl").exists() and (tmp_path / "report.md").exists()


def test_learn_gives_the_registry_learners_table_and_policy():
    model = mfrl.Model.builtin("cyber")
    a = mfrl.learn(model, "mfq", grid=3, episodes=50, seed=1)
    b = mfrl.learn(model, "mfq", grid=3, episodes=50, seed=1)
    np.testing.assert_array_equal(a.q, b.q)  # same seed, same bits
    assert a.q.shape == (model.grid(3).size, 16) and a.training.learner.startswith("mfq")
    # its policy is the table's greedy feedback at Proj μ
    g = model.grid(3)
    for mu in g.points[:5]:
        assert a.policy(mu) == int(np.argmax(a.q[g.project(mu)]))
    # a learner without a table
    r = mfrl.learn(model, "random", budget=100, seed=0)
    assert r.q is None and 0 <= r.policy(np.full(4, 0.25)) < 16


def test_a_learner_may_call_the_library_and_threads_may_too(tmp_path):
    # a learner that (against the rules of a fair comparison, but allowed) solves the model it
    # closes over: the nested call runs inside the bench's worker without a deadlock
    model = mfrl.Model.builtin("cyber")

    class Cheat:
        name = "cheat"

        def learn(self, sim, budget, seed):
            sol = model.solve(grid=4)
            g = model.grid(4)
            return lambda mu: int(sol.policy[g.project(mu)])

    rep = mfrl.bench_learners("quick", learners=[Cheat()], models=["cyber"], seeds=1, out=tmp_path)
    assert rep.rows[0].learner == "cheat" and rep.rows[0].calls == 0
    # a long call from another Python thread (no signals there): runs with the GIL released
    import threading

    out = {}
    t = threading.Thread(target=lambda: out.setdefault("v", model.solve(grid=6).values))
    t.start()
    t.join(timeout=120)
    np.testing.assert_array_equal(out["v"], model.solve(grid=6).values)
