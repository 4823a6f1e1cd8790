"""The swarm's Euler–Maruyama particle step of benches/population.rs, in plain numpy on one core, for
comparison (issue 25's peer figure): N = 10^5 particles on the torus in grid units, the control
interpolated linearly between the 64 grid points, one normal draw per particle (numpy's default
generator, PCG64 with its ziggurat), the wrap, and the histogram of the new positions.

Not run by CI (numpy is not a dependency). Prints one line: `numpy_euler_particle_steps_per_s X`.
Usage: python3 benches/numpy_particles.py [--n 100000] [--steps 200]
"""
import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
import numpy as np  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--n", type=int, default=100_000)
ap.add_argument("--steps", type=int, default=200)
args = ap.parse_args()

NP, SIGMA, DT, AMAX = 64, 1.0, 0.01, 10.0
rng = np.random.default_rng(0)
x = (np.arange(NP) + 0.0) / NP
a = np.clip(2 * np.pi * np.sin(2 * np.pi * x), -AMAX, AMAX)  # a smooth periodic velocity field
drift = np.append(a * NP * DT, a[0] * NP * DT)
slope = np.diff(drift)
sd = SIGMA * NP * np.sqrt(DT)
u = rng.uniform(0, NP, args.n)


def step(u):
    i = np.minimum(u.astype(np.int64), NP - 1)
    v = u + drift[i] + (u - i) * slope[i] + sd * rng.standard_normal(u.size)
    v = np.mod(v, NP)
    hist = np.bincount(np.minimum(((v + 0.5).astype(np.int64)) % NP, NP - 1), minlength=NP)
    return v, hist * (NP / u.size)


for _ in range(10):
    u, h = step(u)
best = 0.0
for _ in range(5):
    t = time.perf_counter()
    for _ in range(args.steps):
        u, h = step(u)
    best = max(best, args.n * args.steps / (time.perf_counter() - t))
print(f"numpy_euler_particle_steps_per_s {best:.4e}")
