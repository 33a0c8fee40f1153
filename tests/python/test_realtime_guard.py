"""The guard that turns a failed real-time system test into a skip
(tests/system/conftest.py) does so only for the reasons it names: steal above
its limit, or, without real-time priority, other processes' load above its
limit. Every other failure stays a failure."""
import importlib.util
from pathlib import Path

import pytest

CONFTEST = Path(__file__).resolve().parents[2] / "tests" / "system" / "conftest.py"


@pytest.fixture()
def guard(monkeypatch):
    spec = importlib.util.spec_from_file_location("system_conftest_under_test", CONFTEST)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    monkeypatch.setattr(module.os, "sysconf", lambda name: 100)
    return module


def judge(guard, monkeypatch, *, stolen, busy, total, own_s, fifo):
    """The guard's verdict on a test that saw these jiffies and used own_s CPU seconds itself."""
    monkeypatch.setattr(guard, "cpu_jiffies", lambda: (stolen, busy, total))
    monkeypatch.setattr(guard, "own_cpu_s", lambda: own_s)
    monkeypatch.setattr(guard, "sched_fifo_unavailable", lambda: "" if fifo else "no SCHED_FIFO")
    return guard._why_unjudgeable(((0, 0, 0), 0.0))


def test_a_quiet_machine_keeps_the_failure(guard, monkeypatch):
    # 10 s on 2 CPUs = 2000 jiffies; the test's own processes used 5 s, others 0.5 s.
    assert judge(guard, monkeypatch, stolen=2, busy=550, total=2000, own_s=5.0, fifo=False) == ""


def test_steal_above_its_limit_is_a_skip_with_the_share(guard, monkeypatch):
    why = judge(guard, monkeypatch, stolen=100, busy=550, total=2000, own_s=5.0, fifo=True)
    assert "hypervisor took 5.0 %" in why


def test_other_load_without_fifo_is_a_skip_with_the_share(guard, monkeypatch):
    why = judge(guard, monkeypatch, stolen=2, busy=1500, total=2000, own_s=5.0, fifo=False)
    assert "others, which used 50 %" in why


def test_other_load_with_fifo_keeps_the_failure(guard, monkeypatch):
    # With real-time priority the others cannot delay the run: their load is no excuse.
    assert judge(guard, monkeypatch, stolen=2, busy=1500, total=2000, own_s=5.0, fifo=True) == ""


def test_the_tests_own_load_is_not_counted_as_others(guard, monkeypatch):
    # Both CPUs busy, all of it the test's own processes (15 s of 20 s).
    assert judge(guard, monkeypatch, stolen=2, busy=1500, total=2000, own_s=15.0, fifo=False) == ""
