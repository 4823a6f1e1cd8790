"""Ctrl-C stops a long call: SIGINT sent from a timer thread raises KeyboardInterrupt in the
call, and the library is usable afterwards."""

import os
import signal
import threading

import pytest

import mfrl


def interrupt_after(seconds):
    t = threading.Timer(seconds, os.kill, (os.getpid(), signal.SIGINT))
    t.start()
    return t


@pytest.mark.skipif(not hasattr(signal, "SIGINT") or os.name == "nt", reason="POSIX signals")
def test_ctrl_c_stops_mfq_and_a_python_policy():
    model = mfrl.Model.builtin("cyber")
    # MFQ for 10⁷ episodes on Š_10 (286·16 pairs each): hours if not stopped. Its harness's
    # reference is built first (a small one here, so that the interrupt falls in the episodes,
    # whose loop checks for it: the reference's own build is not interruptible inside)
    t = interrupt_after(1.0)
    with pytest.raises(KeyboardInterrupt):
        mfrl.mfq(model, grid=10, episodes=10_000_000, reference={"fine_grid": 8, "sample_grid": 2, "sample_random": 10})
    t.join()
    # a policy in Python under common noise: many calls
    noisy = mfrl.Model.builtin("cyber", common_noise={"v_h": [0.3, 0.9], "prob": [0.5, 0.5]})
    noisy.reference()  # built once per model and settings: the call below spends its time in Python
    t = interrupt_after(0.5)
    with pytest.raises(KeyboardInterrupt):
        noisy.evaluate(lambda mu: 0, mc_paths=100_000, gap_sample=1000)
    t.join()
    # afterwards, calls run to the end again
    assert model.solve(grid=4).accurate
    assert mfrl.mfq(model, grid=2, episodes=5).episodes == 5
