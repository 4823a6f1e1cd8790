"""The runners that write folders, from Python: the sweep (a built-in learner against the CLI's
rows, and a Python tabular learner) and DDPG (a few episodes against the CLI's summary)."""

import json

import numpy as np
import pytest

import mfrl
from conftest import same

SWEEP = """
[sweep]
models = ["random:1:3"]
n = [3]
gamma = [0.8]
kappa = [0.75]
episodes = [40]
noise = [false]
seeds = [0]
variant = ["projected"]
sample_random = 10
taus = [1.0]

[reference]
fine_grid = 12
sample_grid = 3
sample_random = 20
"""


def rows(folder):
    return [json.loads(x) for x in (folder / "results.jsonl").read_text().splitlines() if x.strip()]


def test_sweep_rows_equal_cli(cli, tmp_path):
    cfg = tmp_path / "sweep.toml"
    cfg.write_text(SWEEP)
    _, want = cli("sweep", "--config", str(cfg), "--out", str(tmp_path / "cli"))
    got = mfrl.sweep(cfg, out=tmp_path / "py")
    assert got.ran == want["ran"] == 1 and got.errors == []
    a, b = rows(tmp_path / "py"), rows(tmp_path / "cli")
    assert len(a) == len(b) == 1
    same(a[0], b[0])


class SyncQ:
    """Synchronous tabular Q-learning on Š_3 (the projected target), in numpy."""

    name = "sync-q"
    tabular = True
    grid = 3
    budget = 40 * 10 * 8  # 40 episodes of |Š_3|·|Ã| = 10·8 pairs (random:1:3 has |Ã| = 8)

    def learn(self, sim, budget, seed):
        g = mfrl.Grid._new(self.grid, sim.n_states)
        pts, nj = g.points, sim.n_feedbacks
        q = np.zeros((len(pts), nj))
        mus, fbs = np.repeat(pts, nj, axis=0), np.tile(np.arange(nj), len(pts))
        for t in range(budget // len(mus)):
            nxt, r = sim.step_many(mus, fbs)
            target = r + sim.gamma * q[[g.project(m) for m in nxt]].max(axis=1)
            q += (1.0 + t) ** -0.75 * (target.reshape(q.shape) - q)
        return (lambda mu: int(np.argmax(q[g.project(mu)]))), q


def test_a_python_learner_in_the_sweep(tmp_path):
    cfg = tmp_path / "sweep.toml"
    # a learner without MFQ's settings: the axes it does not have are empty
    cfg.write_text(SWEEP.replace("kappa = [0.75]", "kappa = []").replace("episodes = [40]", "episodes = []").replace('variant = ["projected"]', "variant = []"))
    rep = mfrl.sweep(cfg, out=tmp_path / "py", learner=SyncQ())
    assert rep.ran == 1 and rep.errors == []
    (row,) = rows(tmp_path / "py")
    assert row["learner"] == "sync-q"
    # its ε is the sup distance of its table to the exact Q̌
    model = mfrl.Model.random(1, states=3, gamma=0.8)
    _, q = SyncQ().learn(model.simulator(seed=0), SyncQ.budget, 0)
    assert abs(row["eps"] - np.abs(q - model.solve(grid=3).q).max()) <= 1e-12


def test_ddpg_equals_cli(cli, tmp_path):
    cfg = tmp_path / "ddpg.toml"
    cfg.write_text('model = "cyber"\n[ddpg]\nepisodes = 3\nsteps = 20\nbatch = 8\nhidden = [16, 16]\nbuffer = 1000\ncheckpoint_every = 2\n')
    _, want = cli("ddpg", "--config", str(cfg), "--out", str(tmp_path / "cli"))
    got = mfrl.ddpg(config=cfg, out=tmp_path / "py")
    same(got.report.to_dict() | {"out": None}, want | {"out": None})
    # the hyperparameters as keywords are the same run
    kw = mfrl.ddpg(model="cyber", out=tmp_path / "kw", episodes=3, steps=20, batch=8, hidden=[16, 16], buffer=1000, checkpoint_every=2)
    same(kw.report.to_dict() | {"out": None}, want | {"out": None})
    with pytest.raises(ValueError, match="episodez"):
        mfrl.ddpg(model="cyber", out=tmp_path / "bad", episodez=3)


def test_a_bad_isa_cap_is_refused(tmp_path, monkeypatch):
    # MFRL_ISA caps the network core's instruction set; a value naming none is refused before any
    # work, naming the variable and its values, as the CLI does (exit 2)
    monkeypatch.setenv("MFRL_ISA", "avx3")
    with pytest.raises(ValueError, match=r"MFRL_ISA.*avx512, avx2 or portable"):
        mfrl.ddpg(model="cyber", out=tmp_path / "isa", episodes=1, steps=5, hidden=[8, 8])
    assert not (tmp_path / "isa").exists()
