"""Ctrl-C stops a long call: SIGINT sent from a timer thread raises KeyboardInterrupt in the
call, and the library is usable afterwards."""

import os
import signal
import threading
import time

import pytest

import mfrl


def interrupt_after(seconds):
    t = threading.Timer(seconds, os.kill, (os.getpid(), signal.SIGINT))
    t.start()
    return t


@pytest.fixture
def python_sigint_handler():
    """Python's own SIGINT handler for the test. A process started in the background by a
    non-interactive shell inherits SIGINT ignored, and Python then installs no handler, so Ctrl-C
    (and the os.kill below) would do nothing: the test would wait for the whole call."""
    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, old)


@pytest.mark.skipif(not hasattr(signal, "SIGINT") or os.name == "nt", reason="POSIX signals")
def test_ctrl_c_stops_mfq_and_a_python_policy(python_sigint_handler):
    model = mfrl.Model.builtin("cyber")
    # MFQ for 10⁶ episodes on Š_10 (286·16 pairs each): minutes if not stopped. Its harness's
    # reference is built first (a small one here, so that the interrupt falls in the episodes,
    # whose loop checks for it: the reference's own build is not interruptible inside)
    t = interrupt_after(1.0)
    start = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        mfrl.mfq(model, grid=10, episodes=1_000_000, reference={"fine_grid": 8, "sample_grid": 2, "sample_random": 10})
    t.join()
    # the call returned at the interrupt (plus the reference's build on a loaded machine), not
    # after its episodes
    assert time.monotonic() - start < 30.0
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
