"""A small DDPG in PyTorch on the relaxed cyber model (paper Algorithm 2, §4 Example 1 with
DDPG), trained through mfrl's simulator and scored by its harness against the certified V*.
Skips cleanly (exit 0, a message) when torch is not installed.

    python examples/python/torch_ddpg.py [--episodes 60]

The actor maps μ to per-state intensities a ∈ [0, 1]^4 (the relaxed feedback: the switching rate
λ·a(x)); the simulator steps the relaxed model with them (``Simulator.step`` with a float
array); episodes start from uniform random distributions. The crate's own DDPG (``mfrl.ddpg``,
``mfrl ddpg``) is the reference implementation; this is what a user's PyTorch version looks like
when mfrl judges it.
"""

import argparse
import sys

import numpy as np

import mfrl

try:
    import torch
    from torch import nn
except ImportError:
    print("torch is not installed: skipping the PyTorch DDPG example (pip install torch to run it)")
    sys.exit(0)


def mlp(i, o, hidden=64, out=None):
    layers = [nn.Linear(i, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU(), nn.Linear(hidden, o)]
    if out is not None:
        layers.append(out)
    return nn.Sequential(*layers).double()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--episodes", type=int, default=60)
    ap.add_argument("--steps", type=int, default=50)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    torch.manual_seed(a.seed)
    rng = np.random.default_rng(a.seed)
    model = mfrl.Model.builtin("cyber")
    d, gamma = model.n_states, model.gamma
    sim = model.simulator(seed=a.seed)
    actor, critic = mlp(d, d, out=nn.Sigmoid()), mlp(2 * d, 1)
    actor_t, critic_t = mlp(d, d, out=nn.Sigmoid()), mlp(2 * d, 1)
    actor_t.load_state_dict(actor.state_dict())
    critic_t.load_state_dict(critic.state_dict())
    opt_a = torch.optim.Adam(actor.parameters(), lr=1e-3)
    opt_c = torch.optim.Adam(critic.parameters(), lr=1e-3)
    buf = []
    tau, batch, noise = 0.01, 64, 0.1
    for ep in range(a.episodes):
        mu = sim.reset(rng.dirichlet(np.ones(d)))
        for _ in range(a.steps):
            with torch.no_grad():
                act = actor(torch.from_numpy(mu)).numpy()
            act = np.clip(act + noise * rng.standard_normal(d), 0.0, 1.0)
            nxt, r = sim.step(act)  # floats: intensities of the relaxed model
            buf.append((mu, act, r, nxt))
            mu = nxt
            if len(buf) < batch:
                continue
            idx = rng.integers(0, len(buf), size=batch)
            m, ac, rr, nx = (torch.tensor(np.array(x)) for x in zip(*(buf[i] for i in idx)))
            with torch.no_grad():
                y = rr + gamma * critic_t(torch.cat([nx, actor_t(nx)], 1)).squeeze(1)  # the target
            loss_c = ((critic(torch.cat([m, ac], 1)).squeeze(1) - y) ** 2).mean()
            opt_c.zero_grad()
            loss_c.backward()
            opt_c.step()
            loss_a = -critic(torch.cat([m, actor(m)], 1)).mean()
            opt_a.zero_grad()
            loss_a.backward()
            opt_a.step()
            with torch.no_grad():  # the soft update
                for net, tgt in ((actor, actor_t), (critic, critic_t)):
                    for p, pt in zip(net.parameters(), tgt.parameters()):
                        pt.mul_(1 - tau).add_(tau * p)

    def policy(mu):
        with torch.no_grad():
            return actor(torch.from_numpy(np.asarray(mu, dtype=np.float64))).numpy()

    ev = model.evaluate(policy)
    for p in ev.points:
        print(f"V^π{tuple(np.round(p.init, 2))} = {p.value:.5f}, V* = {p.reference:.5f}, gap {p.gap:.2e}")
    print(f"mean gap over the sample {ev.mean_sample_gap:.3e} (reference bound {ev.reference_bound:.1e}): {ev.verdict}")


if __name__ == "__main__":
    main()
