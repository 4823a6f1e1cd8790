"""A tabular mean-field Q-learner written in numpy, scored by the harness and checked by
Theorem 2 — the whole loop a user of mfrl runs on an algorithm of their own.

    python examples/python/tabular_q.py [--model cyber] [--grid 6] [--episodes 300]

The learner sees only the simulator (``sim.step_many``: one sampled transition per
(grid point, feedback) pair and episode, with the common noise drawn by the simulator). It is
MFQ's synchronous update written from scratch (paper Algorithm 1, projected target):
Q(μ̌, ã) ← Q + α_t [r + γ max_ã' Q(Proj μ', ã') − Q], α_t = (1 + t)^−κ. Then:

* ``mfrl.bench_learners`` measures it beside the built-in MFQ on the same model, budget and
  seeds (q_error against the exact Q̌, the policy gap against the certified V*, with verdicts);
* ``Model.evaluate`` scores its greedy policy on the true dynamics;
* ``mfrl.check_theorem2`` checks the bound of Theorem 2 on its table.
"""

import argparse
import tempfile

import numpy as np

import mfrl


class NumpyMfq:
    """Synchronous tabular Q-learning on Š_n with the projected target."""

    tabular = True

    def __init__(self, grid, episodes, kappa=0.75):
        self.grid = grid
        self.episodes = episodes
        self.kappa = kappa
        self.name = "numpy-q"

    def learn(self, sim, budget, seed):
        g = mfrl.Grid._new(self.grid, sim.n_states)
        pts, nj = g.points, sim.n_feedbacks
        npts = len(pts)
        q = np.zeros((npts, nj))
        # every (point, feedback) pair once per episode, as many episodes as the budget allows
        mus = np.repeat(pts, nj, axis=0)
        fbs = np.tile(np.arange(nj), npts)
        episodes = min(self.episodes, budget // (npts * nj))
        for t in range(episodes):
            nxt, r = sim.step_many(mus, fbs)
            target = r + sim.gamma * q[[g.project(m) for m in nxt]].max(axis=1)
            alpha = (1.0 + t) ** -self.kappa
            q += alpha * (target.reshape(npts, nj) - q)
        return (lambda mu: int(np.argmax(q[g.project(mu)]))), q


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--model", default="random:1:3", help="cyber, random:SEED:D or a model file")
    ap.add_argument("--grid", type=int, default=6)
    ap.add_argument("--episodes", type=int, default=300)
    a = ap.parse_args()
    model = mfrl.Model.builtin(a.model)
    learner = NumpyMfq(a.grid, a.episodes)
    pairs = model.grid(a.grid).size * model.n_feedbacks

    # 1. learn it once through the model's simulator and score its policy
    sim = model.simulator(seed=0)
    policy, q = learner.learn(sim, a.episodes * pairs, seed=0)
    ev = model.evaluate(policy)
    print(f"policy gap over the sample: {ev.mean_sample_gap:.3e} ± {ev.mean_sample_gap_std_error:.1e} "
          f"(reference bound {ev.reference_bound:.1e}): {ev.verdict}")
    exact = model.solve(grid=a.grid)
    print(f"‖Q̌_N − Q̌‖∞ = {np.abs(q - exact.q).max():.3e} (exact Q̌ by policy iteration, residual {exact.residual:.1e})")

    # 2. Theorem 2 on its table
    t2 = mfrl.check_theorem2(model, q, grid=a.grid)
    print(f"Theorem 2: sup |Q̌_N(Proj μ) − Q(μ)| ∈ [{t2.lhs_lower:.3e}, {t2.lhs_upper if t2.lhs_upper is not None else float('nan'):.3e}] "
          f"against ε' = {t2.eps_prime:.3e}: {t2.verdict} ({'informative' if t2.informative else 'vacuous here'})")

    # 3. the harness, beside the built-in MFQ, at one budget (N_epi·|Š|·|Ã| calls)
    suite = tempfile.NamedTemporaryFile("w", suffix=".toml", delete=False)
    suite.write(f"""about = "numpy-q against MFQ"
seeds = 2
[eval]
gap_sample = 10
[files]
table_cap = 560
budget = {a.episodes * pairs}
[[models]]
name = "model"
source = "{a.model}"
grid = {a.grid}
budget = {a.episodes * pairs}
""")
    suite.close()
    rep = mfrl.bench_learners(suite.name, learners=[learner, "mfq-projected"])
    for r in rep.rows:
        print(f"{r.learner:>14}: q_error {r.q_error:.3e}, policy gap {r.policy_gap_abs:.3e} "
              f"(95% {r.policy_gap_abs_ci95}), {r.verdict}")
    print(f"report: {rep.out}/report.md")


if __name__ == "__main__":
    main()
