"""The real-time tests' stall guard (conftest.py): its observers see a stall built for them (an
observer stopped for 0.1 s by SIGSTOP, as a paused machine would stop it) and see none on a
quiet second, so a real-time failure is turned into a skip only with a measured stall."""
import os
import signal
import time

import pytest

import conftest

pytestmark = pytest.mark.skipif(not conftest.netns.is_root(), reason="the observers run at SCHED_FIFO 99, as root only")


def test_an_observer_stopped_for_a_tenth_of_a_second_reports_the_stall():
    observers = conftest.start_stall_observers()
    try:
        time.sleep(0.5)
        cpu, proc = observers[0]
        os.kill(proc.pid, signal.SIGSTOP)
        time.sleep(0.1)
        os.kill(proc.pid, signal.SIGCONT)
        time.sleep(0.3)
    finally:
        observed = conftest.stop_stall_observers(observers)
    assert set(observed) == {c for c, _ in observers}, observed
    gap, at, elapsed, slots = observed[cpu]
    assert 0.09 <= gap <= 0.5 and 0.4 <= at <= 1.0, observed[cpu]
    why = conftest._stall(observed)
    assert f"on CPU {cpu}" in why and "stalled" in why, why


def test_a_quiet_second_shows_no_such_gap():
    observers = conftest.start_stall_observers()
    time.sleep(1.0)
    observed = conftest.stop_stall_observers(observers)
    # Well under the stall built above (a stall of the machine itself would fail this too).
    assert observed and all(g[0] < 0.05 and g[2] > 0.9 for g in observed.values()), observed


def test_a_host_that_takes_many_1_ms_slots_is_named_and_a_steady_one_is_not():
    """The second rule on figures built for it: 30 and 20 slots of 1 ms lost in 10 s."""
    assert "0.30 % of the test's 1 ms slots" in conftest._stall({1: (0.008, 3.0, 10.0, 30)})
    assert conftest._stall({0: (0.004, 3.0, 10.0, 20), 1: (0.0, 0.0, 10.0, 0)}) == ""
