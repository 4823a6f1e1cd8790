#!/usr/bin/env python3
"""Regenerates proofs/performance.md's table (between its markers) from one run of the criterion
benches on this machine: the swarm's particle kernel beside the kernel of stop 30 and the numpy peer,
the normal draws, DDPG's training step beside this core's measured FMA peak, and MFQ on a declared
model beside the built-in one. Every figure of the table comes from this run.

Usage: python3 scripts/performance.py [--no-run]   (--no-run: rebuild the table from
target/criterion as the last run left it). The numpy peer needs a python3 with numpy (or
MFRL_PYTHON naming one); PyTorch's figure is not measured here (benches/pytorch_ddpg_step.py).
Benches run on one thread each; the load average at the start and the end is printed in the
page, since a second process on the core halves a wall-clock figure.
"""
import json
import os
import platform
import re
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CRIT = ROOT / "target" / "criterion"
PAGE = ROOT / "proofs" / "performance.md"
BEGIN, END = "<!-- performance:begin -->", "<!-- performance:end -->"

BENCHES = [
    ("population", "swarm_particle|normal_draws", {}),
    ("ddpg", "", {}),
    ("step_over_peak", "", {}),
    # the AVX2 kernels against the AVX2 loop's peak: what an AVX2-only CPU runs (on one, the same
    # as the row above; src/learn/kernels.rs, `Isa::best`)
    ("step_over_peak", "", {"MFRL_ISA": "avx2"}),
    ("mfq", "mfq_cyber_declared|cyber_step", {}),
]


def run_benches():
    peer = None
    for bench, filt, env in BENCHES:
        cmd = ["cargo", "bench", "--bench", bench]
        if filt:
            cmd += ["--", filt]
        print("+", *(f"{k}={v}" for k, v in env.items()), " ".join(cmd), flush=True)
        out = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True,
                             env={**os.environ, **env})
        if out.returncode != 0:
            sys.exit(f"{' '.join(cmd)} failed:\n{out.stderr[-2000:]}")
        if bench == "ddpg":
            # the peak again, right after the steps and products: a host whose speed drifts during
            # the run shows as two different peaks, and the fractions are given against both
            first = {isa: rate(f"fma_peak/{isa}_fma_f32") for isa in ["avx2", "avx512"]
                     if (CRIT / "fma_peak" / f"{isa}_fma_f32").exists()}
            again = subprocess.run(cmd + ["--", "fma_peak"], cwd=ROOT, capture_output=True, text=True)
            if again.returncode != 0:
                sys.exit(f"the second fma_peak run failed:\n{again.stderr[-2000:]}")
            (CRIT / "fma_peak_first.json").write_text(json.dumps(first))
        m = re.search(r"numpy_euler_particle_steps_per_s ([0-9.e+]+)", out.stdout)
        if m:
            peer = float(m.group(1))
            (CRIT / "numpy_peer.txt").write_text(m.group(1) + "\n")
        elif "peer not measured" in out.stdout:
            print(out.stdout[out.stdout.index("peer not measured"):].splitlines()[0])
    return peer


def median_ns(bid):
    """criterion's median time per iteration (ns) and its 95% interval for benchmark `bid`."""
    d = json.loads((CRIT / bid / "new" / "estimates.json").read_text())["median"]
    return d["point_estimate"], d["confidence_interval"]["lower_bound"], d["confidence_interval"]["upper_bound"]


def elements(bid):
    b = json.loads((CRIT / bid / "new" / "benchmark.json").read_text())
    return b["throughput"]["Elements"]


def rate(bid):
    """(elements per second at the median, the interval's low and high ends)."""
    t, lo, hi = median_ns(bid)
    n = elements(bid)
    return n / t * 1e9, n / hi * 1e9, n / lo * 1e9


def fmt(x):
    e = int(f"{x:e}".split("e")[1])
    return f"{x / 10**e:.2f}·10^{e}" if abs(e) > 2 else f"{x:.3g}"


def ddpg_macs(sd, ad, width=300, batch=16):
    """Multiply–adds of one `update` (src/learn/ddpg.rs): the target actor's and target critic's
    forward passes, the critic's forward and full backward pass (dW of every layer, dX of all but
    the first), the actor's forward, the critic's forward and its backward in the action columns
    only (dX of the layers after the first, ad columns of the first), the actor's full backward."""
    actor = [(sd, width), (width, width), (width, ad)]
    critic = [(sd + ad, width), (width, width), (width, 1)]
    fwd = lambda net: sum(i * o for i, o in net)
    later = lambda net: sum(i * o for i, o in net[1:])
    full = lambda net: fwd(net) + later(net)
    per = (fwd(actor) + fwd(critic) + fwd(critic) + full(critic) + fwd(actor) + fwd(critic)
           + later(critic) + ad * width + full(actor))
    return per * batch


def median_interval(xs):
    """The median of xs and its distribution-free 95 % interval: the order statistics x_(k) and
    x_(n+1-k), k the largest with P(Bin(n, 1/2) < k) <= 0.025 (the sign test's interval; it holds
    for any continuous law of independent rounds)."""
    from math import comb
    xs, n = sorted(xs), len(xs)
    cdf, k = 0.0, 0
    while True:
        nxt = cdf + comb(n, k) / 2 ** n  # P(Bin(n, 1/2) <= k)
        if nxt > 0.025:
            break
        cdf, k = nxt, k + 1
    # P(Bin < k) <= 0.025 with k >= 1 needs n >= 6
    if k == 0:
        return xs[n // 2], None, None
    return xs[n // 2], xs[k - 1], xs[n - k]


def paired(since=None, isa=None):
    """The step's fraction of the peak, both measured in each round of benches/step_over_peak.rs:
    {name: (median, low, high, rounds)}, or None where the bench did not run (or, with `since`,
    left no file written after that time: a file of an earlier run is not this run's). With `isa`,
    the run under MFRL_ISA=isa."""
    f = CRIT / (f"step_over_peak-{isa}.json" if isa else "step_over_peak.json")
    if not f.exists() or (since is not None and f.stat().st_mtime < since):
        return None
    rounds = json.loads(f.read_text())["rounds"]
    out = {}
    for name, sd, ad in [("cyber", 4, 4), ("swarm64", 64, 64)]:
        macs = ddpg_macs(sd, ad)
        out[name] = median_interval([macs / r[name] / r["peak"] for r in rounds]) + (len(rounds),)
    return out


def paired_row(p, label):
    """A table row for one step's paired fraction `p` = (median, low, high, rounds), with the
    verdict on the 60 % target read from the interval."""
    m, plo, phi, n = p
    if plo is None:
        verdict = "too few rounds for an interval"
    elif plo >= 0.6:
        verdict = "met: the interval's low end is at least 60 %"
    elif phi < 0.6:
        verdict = "not met: the interval is below 60 %"
    else:
        verdict = "undecided: the interval holds 60 %"
    return (label.format(n=n), f"{m:.1%}", (f"{plo:.1%}", f"{phi:.1%}") if plo is not None else ("—", "—"),
            None, "—", f"≥ 60 % ({verdict})")


def machine():
    model = "unknown CPU"
    flags = ""
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name") and model == "unknown CPU":
                model = line.split(":", 1)[1].strip()
            if line.startswith("flags") and not flags:
                fl = line.split(":", 1)[1].split()
                flags = ", ".join(f for f in ["avx2", "fma", "avx512f"] if f in fl) or "no AVX2"
    except OSError:
        pass
    return f"{model} ({flags}; {os.cpu_count()} logical CPUs; {platform.system()} {platform.machine()})"


def table(peer, load0, load1, when, start=None):
    rows = []
    e_new, e_lo, e_hi = rate("swarm_particle_step/euler/100000")
    h_new, h_lo, h_hi = rate("swarm_particle_step/heun/100000")
    e_old = rate("swarm_particle_step_legacy/euler/100000")[0]
    h_old = rate("swarm_particle_step_legacy/heun/100000")[0]
    rows.append(("particles, Euler–Maruyama (N = 10⁵, particle-steps/s)", e_new, (e_lo, e_hi), e_old,
                 f"numpy {fmt(peer)} ({e_new / peer:.1f}×)" if peer else "numpy: not measured", "≥ 10^8"))
    rows.append(("particles, Heun", h_new, (h_lo, h_hi), h_old, "", "≥ 6·10^7"))
    z_new = rate("normal_draws/normal_block/100000")
    z_old = rate("normal_draws/rand_distr_pcg64/100000")
    rows.append(("normal draws (per s)", z_new[0], z_new[1:], z_old[0], "", ""))
    # the measured peak: the larger of the AVX2 and (where the CPU has it) AVX-512 FMA loops
    peaks = {isa: rate(f"fma_peak/{isa}_fma_f32") for isa in ["avx2", "avx512"]
             if (CRIT / "fma_peak" / f"{isa}_fma_f32").exists()}
    peak = max(peaks.values(), key=lambda r: r[0]) if peaks else None
    # the peak measured before the steps (the second figure, `peak`, is from just after them)
    ff = CRIT / "fma_peak_first.json"
    first = json.loads(ff.read_text()) if ff.exists() else {}
    peak0 = max((v for v in first.values()), key=lambda r: r[0]) if first else None
    if peak and peak0 and peak0[0] > peak[0]:
        peak, peak0 = peak0, peak  # `peak`: the larger, so the fractions below are not flattered
    pair = paired(start)
    pair_avx2 = paired(start, "avx2")
    for name, sd, ad in [("cyber", 4, 4), ("swarm64", 64, 64)]:
        t, lo, hi = median_ns(f"ddpg_step/{name}_f32/300x300")
        macs = ddpg_macs(sd, ad)
        frac = f"{macs / (t * 1e-9) / peak[0]:.0%} of peak" if peak else "peak not measured"
        if peak and peak0:
            frac += f" ({macs / (t * 1e-9) / peak0[0]:.0%} of the other peak measured)"
        if pair:
            goal = "≥ 60 % of peak: the paired row decides"
        else:
            goal = "≥ 60 % of peak" + (f" ({'met' if macs / (t * 1e-9) >= 0.6 * peak[0] else 'not met'})"
                                        if peak else "")
        rows.append((f"DDPG step, {name}, f32 (ms; {macs / 1e6:.2f}·10^6 multiply–adds)", t / 1e6,
                     (lo / 1e6, hi / 1e6), None, frac, goal))
        if pair:
            rows.append(paired_row(pair[name], "the same step's fraction of the peak, paired "
                                   "(`step_over_peak`: {n} rounds, each the peak and the step in the "
                                   "same 0.1 s; the median over the rounds)"))
        if pair_avx2 and "avx512f" in machine():
            rows.append(paired_row(pair_avx2[name], "the same, with the AVX2 kernels against the AVX2 "
                                   "loop's peak (`MFRL_ISA=avx2`: what an AVX2-only CPU runs; {n} rounds)"))
    for kind, what in [("forward", "Z = X·Wᵀ (broadcast tiles)"), ("weight_grad", "dW = dZᵀ·X (broadcast tiles)"),
                       ("input_grad", "dX = dZ·W (dot tiles)")]:
        bid = f"products/{kind}_kernel"  # criterion's folder for the id "{kind}/kernel"
        if not (CRIT / bid).exists():
            continue
        k = rate(bid)
        f = rate(f"products/{kind}_faer")
        pk = (lambda r: f"{r / peak[0]:.0%} of peak") if peak else (lambda r: "peak not measured")
        a2 = f"products/{kind}_kernel_avx2"
        avx2 = f"; the AVX2 kernel {pk(rate(a2)[0])}" if (CRIT / a2).exists() else ""
        rows.append((f"f32 product {what}, 16 × 300 × 300 (multiply–adds/s)", k[0], k[1:], f[0],
                     f"{pk(k[0])}{avx2}; faer {pk(f[0])}", "—"))
    b = rate("mfq_cyber_declared_episode/builtin/10")
    d = rate("mfq_cyber_declared_episode/declared/10")
    bu = rate("mfq_cyber_declared_episode/builtin_untabulated/10")
    du = rate("mfq_cyber_declared_episode/declared_untabulated/10")
    # `before`: the same episodes with the simulator called at every update (stop 32's MFQ)
    met = lambda r: "met" if r >= 0.8 else "not met"
    rows.append(("MFQ on models/cyber.toml (Q-updates/s; 10 episodes on Š_10, K = 1, transitions "
                 "tabulated)", d[0], d[1:], du[0],
                 f"built-in {fmt(b[0])}: {d[0] / b[0]:.2f} of it", f"≥ 0.8 of the built-in ({met(d[0] / b[0])})"))
    rows.append(("the same MFQ, the simulator called at every update", du[0], du[1:], None,
                 f"built-in {fmt(bu[0])}: {du[0] / bu[0]:.2f} of it",
                 f"≥ 0.8 of the built-in ({met(du[0] / bu[0])})"))
    sb = median_ns("cyber_step/builtin")
    sd = median_ns("cyber_step/declared")
    n = elements("cyber_step/declared")
    rows.append(("one step and reward on cyber, declared (ns a call)", sd[0] / n, (sd[1] / n, sd[2] / n),
                 None, f"built-in {sb[0] / n:.1f} ns: the declared model at {sb[0] / sd[0]:.2f} of "
                 "the built-in's speed", "—"))
    out = [f"Measured {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime(when))} on {machine()}, one thread "
           f"per bench; load average {load0:.2f} at the start, {load1:.2f} at the end "
           "(a load above 1 on this machine means another process shared the cores, and the wall-clock "
           "figures are lower than on a quiet core). Figures: criterion's median, [95 % interval].",
           ""]
    if peak:
        both = " and ".join(f"{isa.upper()} {fmt(r[0])}" for isa, r in peaks.items())
        if first:
            both = ("before the steps " + " and ".join(f"{isa.upper()} {fmt(r[0])}" for isa, r in first.items())
                    + ", after them " + both)
        out.append(f"This core's f32 FMA peak, measured (`fma_peak`: 12 independent FMA chains of 8 "
                   f"lanes (AVX2) and of 16 lanes (AVX-512, where the CPU has it): {both} FMA/s): "
                   f"the larger, {fmt(peak[0])} FMA/s, i.e. {peak[0] / 16 / 1e9:.2f} GHz × 16 "
                   "(two 256-bit FMA pipes of eight lanes; a core whose AVX-512 FMAs run on the same "
                   "two pipes, as AMD's Zen 4 does, reaches about the same figure with both).")
        if peak0:
            drift = 1 - peak0[0] / peak[0]
            if drift > 0.05:
                out.append("")
                out.append(f"**The host's speed drifted during this run**: the two measurements of the peak "
                           f"differ by {drift:.0%}. Ratios of benches measured minutes apart (a step's "
                           "fraction of the peak, the MFQ rows' ratio to the built-in) carry that drift "
                           "beyond criterion's intervals; rerun on a quiet machine before quoting them.")
        out.append("")
    out += ["| figure | now | 95 % interval | before (same run: below) | peer / ratio | target |",
            "| --- | --- | --- | --- | --- | --- |"]
    for name, v, (lo, hi), old, peer_s, target in rows:
        f = (lambda x: x) if isinstance(v, str) else fmt  # a row may come formatted (a fraction)
        out.append(f"| {name} | {f(v)} | [{f(lo)}, {f(hi)}] | {fmt(old) if old else '—'} | "
                   f"{peer_s or '—'} | {target or '—'} |")
    out += ["", "*Before*, measured in the same run: for the particles, stop 30's kernel "
            "(`swarm_particle_step_legacy`); for the normal draws, rand_distr's `StandardNormal` on "
            "one `Pcg64`; for MFQ, the same episodes with the simulator called at every update "
            "(`mfq_with(…, false)`, stop 32's MFQ); for the f32 products, faer's `matmul` on the same "
            "operands (what the DDPG step used until stop 33)."]
    return "\n".join(out)


def main():
    load0 = os.getloadavg()[0]
    meta = CRIT / "performance_meta.json"
    start = time.time()
    if "--no-run" not in sys.argv:
        peer = run_benches()
        load1 = os.getloadavg()[0]
        when = time.time()
        meta.write_text(json.dumps({"load0": load0, "load1": load1, "when": when, "start": start}))
    else:
        f = CRIT / "numpy_peer.txt"
        peer = float(f.read_text()) if f.exists() else None
        m = json.loads(meta.read_text()) if meta.exists() else {}
        load0, load1 = m.get("load0", float("nan")), m.get("load1", float("nan"))
        when = m.get("when", time.time())
        start = m.get("start")
    page = PAGE.read_text()
    i, j = page.index(BEGIN) + len(BEGIN), page.index(END)
    PAGE.write_text(page[:i] + "\n" + table(peer, load0, load1, when, start) + "\n" + page[j:])
    print(f"wrote {PAGE.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
