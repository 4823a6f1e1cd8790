"""The statistics of scripts/performance.py, which decide the performance page's verdicts: the
median's distribution-free interval, the paired fraction of the FMA peak read from
benches/step_over_peak.rs's rounds, the step's multiply–adds and the verdict on the 60 % target.
These run without the crate built (the script is plain Python)."""

import json
import os
import random
from fractions import Fraction
from math import comb

import pytest
from conftest import load_script



@pytest.fixture(scope="module")
def perf():
    return load_script("performance")


def shuffled(n, seed=0):
    xs = [float(i) for i in range(1, n + 1)]
    random.Random(seed).shuffle(xs)
    return xs


def test_median_interval_matches_the_sign_test_table(perf):
    # the median is x_(n//2 + 1), the upper one for an even n (11 of 1..20)
    # n = 20: the 95 % interval of the median is (x_(6), x_(15)) (the sign test's table, e.g.
    # Conover, Practical Nonparametric Statistics, 3rd ed., Table A3: P(Bin(20, 1/2) <= 5) = 0.0207)
    assert perf.median_interval(shuffled(20)) == (11.0, 6.0, 15.0)
    # n = 6: P(Bin(6, 1/2) = 0) = 1/64 <= 0.025 < 7/64, so the interval is the range
    assert perf.median_interval(shuffled(6)) == (4.0, 1.0, 6.0)
    # n = 5: 1/32 > 0.025, so no interval at 95 %
    assert perf.median_interval(shuffled(5)) == (3.0, None, None)


@pytest.mark.parametrize("n", [7, 21, 61, 101])
def test_median_interval_against_exact_rational_arithmetic(perf, n):
    # k is the largest with P(Bin(n, 1/2) < k) <= 1/40, computed here in exact fractions
    k = 0
    while sum(Fraction(comb(n, i), 2 ** n) for i in range(k + 1)) <= Fraction(1, 40):
        k += 1
    m, lo, hi = perf.median_interval(shuffled(n, seed=n))
    assert (m, lo, hi) == (float(n // 2 + 1), float(k), float(n + 1 - k))


def test_ddpg_macs_counts_the_step_by_hand(perf):
    # cyber (4 states, 4 actions), widths 300/300, batch 16: actor forward 4·300 + 300·300 + 300·4
    # = 92 400, critic forward 8·300 + 300·300 + 300 = 92 700 (each run three times: the target's,
    # the critic's own, on π(M)), the critic's dX past the first layer 90 300 (twice: its full
    # backward and the actor's pass), its dW 92 700, the action columns of its first layer
    # 4·300 = 1 200, the actor's target forward and forward 92 400 twice, its full backward
    # 92 400 + 300·300 + 300·4 = 183 600
    per = 2 * 92_400 + 3 * 92_700 + 92_700 + 2 * 90_300 + 1_200 + 183_600
    assert perf.ddpg_macs(4, 4) == 16 * per == 14_736_000


def test_paired_fraction_reads_this_runs_rounds(perf, tmp_path, monkeypatch):
    monkeypatch.setattr(perf, "CRIT", tmp_path)
    assert perf.paired() is None  # no file: the bench did not run
    macs = perf.ddpg_macs(4, 4)
    # 7 rounds with fractions 0.55, 0.56, …, 0.61 of the peak for cyber, 0.5 for swarm64
    rounds = []
    for i in range(7):
        peak = 5e10 * (1 + 0.01 * i)
        rounds.append({"peak": peak, "cyber": macs / (peak * (0.55 + 0.01 * i)),
                       "swarm64": perf.ddpg_macs(64, 64) / (peak * 0.5)})
    f = tmp_path / "step_over_peak-avx2.json"
    f.write_text(json.dumps({"rounds": rounds}))
    assert perf.paired(isa="avx2") is not None and perf.paired() is None
    m, lo, hi, n = perf.paired(isa="avx2")["cyber"]
    # n = 7: P(Bin(7, 1/2) = 0) = 1/128 <= 0.025 < 8/128, so the interval is the range
    assert n == 7 and (m, lo, hi) == pytest.approx((0.58, 0.55, 0.61), rel=1e-12)
    assert perf.paired(isa="avx2")["swarm64"][:3] == pytest.approx((0.5, 0.5, 0.5), rel=1e-12)
    # a file older than the run is not this run's; one written since is
    old = f.stat().st_mtime
    os.utime(f, (old - 100, old - 100))
    assert perf.paired(since=old - 50, isa="avx2") is None
    assert perf.paired(since=old - 150, isa="avx2")["cyber"][0] == pytest.approx(0.58, rel=1e-12)


@pytest.mark.parametrize("p, verdict", [
    ((0.62, 0.60, 0.63, 61), "met"),
    ((0.58, 0.57, 0.599, 61), "not met"),
    ((0.60, 0.595, 0.61, 61), "undecided"),
    ((0.59, 0.58, 0.60, 61), "undecided"),  # an interval that reaches 60 % does not refute it
    ((0.60, None, None, 5), "too few rounds"),
])
def test_paired_row_reads_the_verdict_from_the_interval(perf, p, verdict):
    row = perf.paired_row(p, "step ({n} rounds)")
    assert row[0] == f"step ({p[3]} rounds)"
    assert row[-1].startswith(f"≥ 60 % ({verdict}")
