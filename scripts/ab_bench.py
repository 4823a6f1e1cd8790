#!/usr/bin/env python3
"""Before and after in one run: two builds of one criterion bench binary, run alternately.

Usage: python3 scripts/ab_bench.py BEFORE_BINARY AFTER_BINARY FILTER [--rounds R]

Each of R rounds (default 21) runs BEFORE, then AFTER (the order swapped every other round), each
with criterion's `--bench FILTER --output-format bencher` (0.5 s of warm-up, 2 s of measurement),
and keeps the round's time per benchmark of each. For each benchmark it prints both builds'
median times and the median over the rounds of the ratio before/after with its distribution-free
95 % interval (the sign test's, as for the DDPG step's paired fraction: scripts/performance.py).
A host whose speed drifts over minutes moves both builds of a round alike, so the ratio of a round
carries less of it than two figures taken minutes apart. The binaries are what
`cargo bench --bench NAME --no-run` builds (target/release/deps/NAME-HASH), copied aside at each
commit.
"""
import re
import statistics
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from performance import median_interval  # noqa: E402


def run(binary, filt):
    out = subprocess.run([binary, "--bench", filt, "--warm-up-time", "0.5", "--measurement-time", "2",
                          "--noplot", "--output-format", "bencher"], capture_output=True, text=True)
    if out.returncode != 0:
        sys.exit(f"{binary} failed:\n{out.stderr[-2000:]}")
    return {m.group(1): int(m.group(2).replace(",", ""))
            for m in re.finditer(r"^test (\S+) \.\.\. bench:\s+([0-9,]+) ns/iter", out.stdout, re.M)}


def main():
    args = sys.argv[1:]
    rounds = 21
    if "--rounds" in args:
        i = args.index("--rounds")
        rounds = int(args[i + 1])
        del args[i:i + 2]
    if len(args) != 3 or rounds < 6:
        sys.exit(__doc__)
    before, after, filt = args
    times = defaultdict(lambda: ([], []))
    for r in range(rounds):
        order = [(0, before), (1, after)] if r % 2 == 0 else [(1, after), (0, before)]
        for which, binary in order:
            for name, t in run(binary, filt).items():
                times[name][which].append(t)
        print(f"round {r + 1} of {rounds}", file=sys.stderr, flush=True)
    for name, (b, a) in sorted(times.items()):
        m, lo, hi = median_interval([x / y for x, y in zip(b, a)])
        print(f"{name}: before {statistics.median(b):,.0f} ns, after {statistics.median(a):,.0f} ns "
              f"(medians of {len(b)} rounds); before/after per round: median {m:.3f}, "
              f"95 % interval [{lo:.3f}, {hi:.3f}]")


if __name__ == "__main__":
    main()
