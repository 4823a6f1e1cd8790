#!/usr/bin/env python3
"""The peer's published best-radius table against 20 seeds of this crate's robust MFQ
(proofs/robust.md R11).

Laurière, Neufeld & Park publish, per benchmark and drift p, the radius M of least mean cost over
20 seeds of their robust Q-learning and that mean (paper_results/best_radius_by_p.csv of
https://github.com/mlauriere/RobustMeanFieldControlQLearning, built by `best_radius_rows` of
paper_experiments/collect_hpc_results.py from the per-seed costs of
paper_results/final_policy_costs.csv, stage `stage3_final`). This script reads those two files from
a checkout of their repository and the folders written by `mfrl robust-profile` (its profile.csv
and rows.jsonl: one learned run with robust-mfq over 20 seeds and one run of the exact policy of
the same λ rule, both with --projection ties-high), and prints, per table entry, the published
number, the mean of this crate's 20 seeds with its 95% Student-t interval, the peer's own
per-seed mean and interval (the same statistic on their per-seed costs), the idealized policies'
costs (theirs: their value iteration on their KDTree-projected tables, stage1_idealized; ours:
robust VI with their λ grid on the ties-high projection) and verdicts computed from these numbers.

Tolerance: their `evaluate_policy_exact` iterates V ← c + γPV from 0 until a step below 1e-10, so
their cost is the exact one to within τ = γ/(1 − γ)·1e-10 (from below); a number is "inside" an
interval when it lies in [lo − τ, hi + τ].

Usage (Python 3 only, no packages):
    git clone https://github.com/mlauriere/RobustMeanFieldControlQLearning peer
    python3 scripts/peer_table_seeds.py peer \
        sis=OUT/sis-learned,OUT/sis-exact seir=OUT/seir-learned,OUT/seir-exact \
        sysrisk=OUT/sysrisk-learned,OUT/sysrisk-exact
"""
import csv
import json
import math
import os
import statistics
import sys

# the table's entries of issue 23: (example, drift p)
ENTRIES = [("sis", 0.5), ("sis", 1.0), ("seir", 1.0), ("sysrisk", 1.0)]
GAMMA = {"sis": 0.5, "seir": 0.9, "sysrisk": 0.5}
# their final stage's grids (build_hpc_manifests.py `build_stage3`)
GRID = {"sis": ("12", "10"), "seir": ("8", "10"), "sysrisk": ("5", "2")}

# two-sided 97.5% Student-t quantiles by degrees of freedom (df ≥ 30: the normal's)
T975 = {1: 12.706, 2: 4.303, 3: 3.182, 4: 2.776, 5: 2.571, 6: 2.447, 7: 2.365, 8: 2.306,
        9: 2.262, 10: 2.228, 11: 2.201, 12: 2.179, 13: 2.160, 14: 2.145, 15: 2.131, 16: 2.120,
        17: 2.110, 18: 2.101, 19: 2.093, 20: 2.086, 25: 2.060, 29: 2.045}


def t975(df):
    if df in T975:
        return T975[df]
    return 1.96 if df >= 30 else T975[max(k for k in T975 if k <= df)]


def mean_ci(xs):
    n = len(xs)
    m = statistics.fmean(xs)
    if n < 2:
        return m, None, n
    se = statistics.stdev(xs) / math.sqrt(n)
    h = t975(n - 1) * se
    return m, (m - h, m + h), n


def inside(x, ci, tau):
    return ci is not None and ci[0] - tau <= x <= ci[1] + tau


def fmt(x):
    return f"{x:.11f}"


def fmt_ci(ci):
    return "—" if ci is None else f"[{ci[0]:.11f}, {ci[1]:.11f}]"


def read_rows(folder):
    """rows.jsonl of a robust-profile folder: {radius: [costs per drift, one list per seed]}."""
    out = {}
    with open(os.path.join(folder, "rows.jsonl")) as f:
        for line in f:
            r = json.loads(line)
            out.setdefault(r["radius"], []).append(r["costs"])
    return out


def read_drifts(folder):
    with open(os.path.join(folder, "profile.json")) as f:
        return json.load(f)["settings"]["drifts"]


def ours(folder):
    rows, drifts = read_rows(folder), read_drifts(folder)
    return {(m, p): [c[d] for c in cs] for m, cs in rows.items() for d, p in enumerate(drifts)}


def main():
    peer = sys.argv[1]
    folders = dict(a.split("=", 1) for a in sys.argv[2:])
    with open(os.path.join(peer, "paper_results/best_radius_by_p.csv")) as f:
        published = {(r["example"], float(r["p"])): r for r in csv.DictReader(f)}
    seeds, ideal = {}, {}
    with open(os.path.join(peer, "paper_results/final_policy_costs.csv")) as f:
        for r in csv.DictReader(f):
            key = (r["example"], float(r["M"]), float(r["p"]))
            if r["stage"] == "stage3_final":
                seeds.setdefault(key, []).append(float(r["cost"]))
            elif r["stage"] == "stage1_idealized" and (r["n_disc"], r["a_disc"]) == GRID[r["example"]]:
                ideal[key] = float(r["cost"])
    table = ["| entry | M | published (their 95% bootstrap interval) | ours, 20 seeds: mean [95% t] | "
             "exact policy here (ties-high) | theirs idealized (KDTree) | published in our interval? | "
             "their 20 seeds against ours (difference, combined 95% half-width) |",
             "|---|---|---|---|---|---|---|---|"]
    gaps = ["| entry | M | their 20 seeds − their idealized [95% t] | our 20 seeds − our idealized "
            "[95% t] | learning gaps (difference, combined 95% half-width) | model: our idealized − "
            "theirs |", "|---|---|---|---|---|---|"]
    notes = []
    for ex, p in ENTRIES:
        if ex not in folders:
            continue
        learned_dir, exact_dir = folders[ex].split(",")
        learned, exact = ours(learned_dir), ours(exact_dir)
        tau = GAMMA[ex] / (1 - GAMMA[ex]) * 1e-10
        pub = published[(ex, p)]
        best_m = float(pub["best_M"])
        for m, pub_cost, pub_ci in [
            (best_m, float(pub["best_cost_mean"]),
             (float(pub["best_cost_ci_low"]), float(pub["best_cost_ci_high"]))),
            (0.0, float(pub["M0_cost_mean"]), None),
        ]:
            name = f"{ex} p = {p:g}"
            if (m, p) not in learned:
                table.append(f"| {name} | {m:g} | {fmt(pub_cost)} | (radius not run) | | | | |")
                continue
            o_mean, o_ci, _ = mean_ci(learned[(m, p)])
            t_mean, t_ci, _ = mean_ci(seeds[(ex, m, p)])
            o_ideal, t_ideal = exact[(m, p)][0], ideal[(ex, m, p)]
            verdict = "inside" if inside(pub_cost, o_ci, tau) else "outside"
            h_o = 0.0 if o_ci is None else (o_ci[1] - o_ci[0]) / 2
            h_t = 0.0 if t_ci is None else (t_ci[1] - t_ci[0]) / 2
            two = math.hypot(h_o, h_t) + tau
            direct = "consistent" if abs(o_mean - t_mean) <= two else "different"
            table.append(f"| {name} | {m:g} | {fmt(pub_cost)} {fmt_ci(pub_ci)} | {fmt(o_mean)} "
                         f"{fmt_ci(o_ci)} | {fmt(o_ideal)} | {fmt(t_ideal)} | {verdict} | "
                         f"{direct} ({o_mean - t_mean:+.3g}, ±{two:.2g}) |")
            g_o, g_t = o_mean - o_ideal, t_mean - t_ideal
            comb = math.hypot(h_o, h_t) + 2 * tau
            agree = "consistent" if abs(g_o - g_t) <= comb else "different"
            gaps.append(f"| {name} | {m:g} | {g_t:+.3g} ± {h_t:.2g} | {g_o:+.3g} ± {h_o:.2g} | "
                        f"{agree} ({g_o - g_t:+.3g}, ±{comb:.2g}) | {o_ideal - t_ideal:+.3g} |")
        # the best radius: ours, and every radius within τ of the least mean (theirs and ours)
        radii = sorted({m for (m, q) in learned if q == p})
        o_means = {m: statistics.fmean(learned[(m, p)]) for m in radii}
        t_means = {m: statistics.fmean(v) for (e, m, q), v in seeds.items() if e == ex and q == p}
        o_best = min(radii, key=lambda m: (o_means[m], m))
        o_tied = [m for m in radii if o_means[m] <= o_means[o_best] + tau]
        t_best = min(t_means, key=lambda m: t_means[m])
        t_tied = sorted(m for m in t_means if t_means[m] <= t_means[t_best] + tau)
        e_best = min(radii, key=lambda m: (exact[(m, p)][0], m))
        e_tied = [m for m in radii if exact[(m, p)][0] <= exact[(e_best, p)][0] + tau]
        same = "the same radius" if o_best == best_m else (
            "a different radius, the published one among ours within τ" if best_m in o_tied
            else "a different radius")
        notes.append(
            f"- {ex}, p = {p:g}: published best M = {best_m:g}; ours {o_best:g} ({same}); radii "
            f"within τ = {tau:.1g} of the least mean: ours {o_tied}, theirs {t_tied} (their "
            f"per-seed costs); the exact ties-high policy's best {e_best:g} (within τ: {e_tied}); "
            f"radii run here {radii}.")
    for ex in ("sis", "seir", "sysrisk"):
        if ex not in folders:
            continue
        learned = ours(folders[ex].split(",")[0])
        drifts = sorted({q for (_, q) in learned})
        tau = GAMMA[ex] / (1 - GAMMA[ex]) * 1e-10
        row, near = [], 0
        for q in drifts:
            cells = {m: mean_ci(v) for (m, d), v in learned.items() if d == q}
            mine = min(cells, key=lambda m: (cells[m][0], m))
            theirs = float(published[(ex, q)]["best_M"])
            # the published best radius is "not told apart" from ours when its mean here is
            # within the two cells' combined 95% half-width of our least mean
            half = lambda m: 0.0 if cells[m][1] is None else (cells[m][1][1] - cells[m][1][0]) / 2
            tied = theirs in cells and (
                cells[theirs][0] - cells[mine][0] <= math.hypot(half(theirs), half(mine)) + tau)
            near += tied
            row.append((q, mine, theirs, tied))
        exact = ours(folders[ex].split(",")[1])
        e_best = [min((m for (m, d) in exact if d == q), key=lambda m: (exact[(m, q)][0], m))
                  for q in drifts]
        t_best = []
        for q in drifts:
            c = {m: v for (e, m, d), v in ideal.items() if e == ex and d == q}
            t_best.append(min(c, key=lambda m: (c[m], m)) if c else None)
        notes.append(f"- {ex}, the idealized policies' best radius per drift p = "
                     + ", ".join(f"{q:g}" for q in drifts)
                     + ": theirs (KDTree ties) " + ", ".join(f"{m:g}" for m in t_best)
                     + "; ours (ties-high) " + ", ".join(f"{m:g}" for m in e_best) + ".")
        same = sum(1 for _, a, b, _ in row if a == b)
        notes.append(f"- {ex}, the best radius per drift p (ours/published): "
                     + ", ".join(f"{q:g}: {a:g}/{b:g}" + ("" if a == b else (" (not told apart)" if t else " (told apart)"))
                                 for q, a, b, t in row)
                     + f" — {same} of {len(row)} the same; the published radius is not told apart "
                       f"from ours by our 20 seeds at {near} of {len(row)}.")
    print("\n".join(table))
    print()
    print("\n".join(gaps))
    print()
    print("\n".join(notes))


if __name__ == "__main__":
    main()
