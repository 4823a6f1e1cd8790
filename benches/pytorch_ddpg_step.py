"""The same DDPG training step as benches/ddpg.rs, in PyTorch on one CPU thread, for comparison.

Not run by CI (PyTorch is not a dependency).
Usage: python3 benches/pytorch_ddpg_step.py [--dtype float32|float64] [--flush-denormal]
Architecture as in mfrl: actor S -> 300 -> 300 -> A (ReLU, sigmoid or tanh), critic S+A -> 300 -> 300 -> 1,
batch 16, Adam lr 1e-4, soft update tau = 1e-3. float32 is PyTorch's default (and mfrl's); mfrl
flushes subnormals in its update, which --flush-denormal does for PyTorch (torch.set_flush_denormal).
"""
import argparse
import time
import torch

ap = argparse.ArgumentParser()
ap.add_argument("--dtype", default="float32", choices=["float32", "float64"])
ap.add_argument("--flush-denormal", action="store_true")
args = ap.parse_args()
torch.set_num_threads(1)
torch.set_default_dtype(getattr(torch, args.dtype))
if args.flush_denormal:
    assert torch.set_flush_denormal(True)


def mlp(n_in, n_out, out):
    return torch.nn.Sequential(torch.nn.Linear(n_in, 300), torch.nn.ReLU(), torch.nn.Linear(300, 300),
                               torch.nn.ReLU(), torch.nn.Linear(300, n_out), out)


def bench(sd, ad, out, iters=2000):
    actor, critic = mlp(sd, ad, out), mlp(sd + ad, 1, torch.nn.Identity())
    actor_t, critic_t = mlp(sd, ad, out), mlp(sd + ad, 1, torch.nn.Identity())
    actor_t.load_state_dict(actor.state_dict()); critic_t.load_state_dict(critic.state_dict())
    oa, oc = torch.optim.Adam(actor.parameters(), 1e-4), torch.optim.Adam(critic.parameters(), 1e-4)
    m, a, r, m2 = torch.rand(16, sd), torch.rand(16, ad), torch.rand(16, 1), torch.rand(16, sd)

    def step():
        with torch.no_grad():
            y = r + 0.87 * critic_t(torch.cat([m2, actor_t(m2)], 1))
        loss = ((critic(torch.cat([m, a], 1)) - y) ** 2).mean()
        oc.zero_grad(); loss.backward(); oc.step()
        q = -critic(torch.cat([m, actor(m)], 1)).mean()
        oa.zero_grad(); q.backward(); oa.step()
        with torch.no_grad():
            for t, s in zip(list(actor_t.parameters()) + list(critic_t.parameters()),
                            list(actor.parameters()) + list(critic.parameters())):
                t.mul_(1 - 1e-3).add_(s, alpha=1e-3)

    for _ in range(100):
        step()
    t0 = time.perf_counter()
    for _ in range(iters):
        step()
    dt = (time.perf_counter() - t0) / iters
    return dt


print(f"torch {torch.__version__}, threads {torch.get_num_threads()}, {args.dtype}, flush {args.flush_denormal}")
for name, sd, ad, out in [("cyber", 4, 4, torch.nn.Sigmoid()), ("swarm64", 64, 64, torch.nn.Tanh())]:
    dt = bench(sd, ad, out)
    print(f"{name}: {dt * 1e3:.3f} ms per step, {1 / dt:.0f} steps/s")
