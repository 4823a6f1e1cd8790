#!/usr/bin/env python3
"""The peer's robust benchmarks computed by their own code with two projection tie rules
(proofs/robust.md R7).

Laurière, Neufeld & Park's code (https://github.com/mlauriere/RobustMeanFieldControlQLearning)
projects on the simplex grid with scipy's KDTree; this crate uses the nearest point by largest
remainders, with exact ties (a next distribution exactly halfway between grid points) going to the
lower index. This script builds their tables (`engine.table_builder.precompute_tables`), solves
their λ-grid robust Bellman equation by their value iteration and evaluates the greedy policy by
their `evaluate_policy_exact` under the drifted laws, once with their tables and once with every
transition re-projected by this crate's rule, and counts the transitions that differ.

Usage (numpy and scipy needed):
    git clone https://github.com/mlauriere/RobustMeanFieldControlQLearning peer
    python3 scripts/peer_tie_rule.py peer sis 0,0.03,0.3
    python3 scripts/peer_tie_rule.py peer seir 0,0.5
    python3 scripts/peer_tie_rule.py peer sysrisk 0,0.6
The settings are those of their final stage (paper_experiments/build_hpc_manifests.py: SIS n = 12,
a_disc = 10, γ = 0.5; SEIR n = 8, a_disc = 10, γ = 0.9, cost_dist = 0.85; systemic risk n = 5,
a_disc = 2, γ = 0.5, cliff 2), q = 1, p̂ = (0.1, 0.8, 0.1), drifts p ∈ {0, 0.5, 1}.
"""
import sys
import numpy as np

sys.path.insert(0, sys.argv[1])
from engine.table_builder import precompute_tables
from engine.robust_solvers import compute_robust_bellman_target, make_lambda_grid
from engine.evaluation import evaluate_policy_exact
from examples.sis.sis_env import SISModularEnv
from examples.seir.seir_env import SEIRModularEnv
from examples.systemic_risk.sysrisk_env import SysRiskModularEnv
P_HAT = np.array([0.1, 0.8, 0.1]); BETAS = np.array([0.5, 0.81, 1.8]); SYS = np.array([-1.0, 0.0, 1.0])
example = sys.argv[2]
if example == 'sis':
    env, n, a, g, noise, adv = SISModularEnv(cost_distancing=0.5, lipschitz_constant=1.8), 12, 10, 0.5, BETAS, 2
elif example == 'seir':
    env, n, a, g, noise, adv = SEIRModularEnv(cost_distancing=0.85, distancing_efficacy=1.0, lipschitz_constant=3.2), 8, 10, 0.9, BETAS, 2
else:
    env, n, a, g, noise, adv = SysRiskModularEnv(cliff_penalty=2.0), 5, 2, 0.5, SYS, 0
t = precompute_tables(env, n_disc=n, a_disc=a, noise_grid=noise)
lg = make_lambda_grid()

def ours_project(mu, n):
    d = len(mu); x = np.maximum(np.asarray(mu) * n, 0.0); k = np.floor(x).astype(int); rem = x - k
    deficit = n - k.sum()
    if deficit > 0:
        add = np.zeros(d, int)
        for i in range(d):
            before = sum(rem[j] >= rem[i] for j in range(i)) + sum(rem[j] > rem[i] for j in range(i+1, d))
            add[i] = before < deficit
        k = k + add
    while deficit < 0:
        cands = [i for i in range(d) if k[i] > 0]
        b = min(cands, key=lambda i: (rem[i], i)); k[b] -= 1; rem[b] = np.inf; deficit += 1
    return tuple(k)

def solve(tables, m):
    Q = np.zeros((tables['S'], tables['A']))
    for _ in range(1000):
        Qn = compute_robust_bellman_target(Q, tables, m, 1, P_HAT, lg, g)
        r = np.max(np.abs(Qn - Q)); Q = Qn
        if r < 1e-9: break
    return Q

def profile(tables, ms, ps):
    out = {}
    for m in ms:
        Q = solve(tables, m)
        for p in ps:
            law = (1 - p) * P_HAT + p * np.eye(3)[adv]
            out[(m, p)] = evaluate_policy_exact(tables, Q, law, g)
    return out

ms = [float(x) for x in sys.argv[3].split(',')]; ps = [0.0, 0.5, 1.0]
base = profile(t, ms, ps)
# our projection
idx = {tuple(np.rint(s * n).astype(int)): i for i, s in enumerate(t['states'])}
T2 = t['transition_table'].copy(); diff = 0
for s in range(t['S']):
    for j in range(t['A']):
        for e in range(len(noise)):
            mu = env.transition(t['states'][s], t['global_policies'][j], noise[e])
            r = idx[ours_project(mu, n)]
            if r != T2[s, j, e]: diff += 1
            T2[s, j, e] = r
t2 = dict(t); t2['transition_table'] = T2
alt = profile(t2, ms, ps)
print(f"{example}: S={t['S']} A={t['A']}; transitions whose projection differs (KDTree vs floor+largest remainder): {diff} of {T2.size}")
for k in base:
    print(f"M={k[0]} p={k[1]}: peer tables {base[k]:.11f}  our projection {alt[k]:.11f}")
shown = 0
for s in range(t['S']):
    for j in range(t['A']):
        for e in range(len(noise)):
            if T2[s, j, e] != t['transition_table'][s, j, e] and shown < 5:
                shown += 1
                mu = env.transition(t['states'][s], t['global_policies'][j], noise[e])
                print("  tie:", "state", np.rint(t['states'][s]*n).astype(int), "action", j, "noise", noise[e], "next", repr(mu * n), "KDTree ->", np.rint(t['states'][t['transition_table'][s,j,e]]*n).astype(int), "ours ->", np.rint(t['states'][T2[s,j,e]]*n).astype(int))
