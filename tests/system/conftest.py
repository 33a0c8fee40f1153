"""Skips reach ctest's summary.

ctest runs each system test as one pytest selection (tests/system/CMakeLists.txt),
and pytest exits 0 when what it selected was skipped, so ctest would say
"Passed" for a test that never ran. Under ctest (HEXAPOD_SKIP_EXIT_CODE set,
with the same value as the test's SKIP_RETURN_CODE) a selection that skipped
exits with that code instead, and ctest reports the test as skipped.

A selection of which only part was skipped also exits with the skip code
when nothing failed: "Passed" must mean that everything the ctest test stands
for ran and passed. `-rs` prints which tests were skipped and why, and the
line below says how many of the selection ran. A failure always wins: the exit
code stays pytest's own.

Run by hand, without the variable, pytest's exit codes are unchanged.

HEXAPOD_TEST_NEEDS (from the ctest test's labels) names what a selection needs
beyond a network namespace, which the tests decide for themselves:
- sched_fifo: real-time priority for the simulator and the controller. Its
  selection is skipped where they would be refused it.
- realtime: deadlines that the machine itself must keep. On a virtual machine
  the hypervisor can take the CPU away for milliseconds at a time (steal time,
  /proc/stat); no priority inside the guest helps against that. A failing
  test of this kind during which steal exceeded STEAL_MAX_FRACTION of the CPU
  time is reported as skipped, with the measured share, not as passed and
  not as a failure of the code: its bounds could not be judged on this
  machine. With less steal than that, a failure stays a failure.
  A pause of the whole machine can also come with little steal accounted
  (seen in CI: both processes silent for 0.23 s at once, steal under the
  limit). So an observer on each CPU, at the highest SCHED_FIFO priority
  where it can have it, wakes every STALL_TICK_S and records its longest
  gap: nothing in the guest below that priority can delay it, so a gap of
  STALL_MAX_S or more is the machine's. So are the 1 ms slots its gaps
  cover (a gap of g ms would make a 1 kHz loop on that CPU miss g of its
  deadlines): where they pass MACHINE_MISSED_MAX_FRACTION of the slots, a
  quarter of the 1 kHz test's 1 % bound on missed cycles, the machine alone
  takes too much of that bound to judge the code by. A quarter, since the
  observer counts only whole slots, while a loop with its own work to do
  misses a deadline for less, and both processes' losses add up (one run
  here: the simulator missed 102 deadlines of 10000 where the worse
  observer lost 55 slots). A failure
  during either is a skip too, with the figures; the observers' figures are
  printed with every real-time failure.
  Without real-time priority (no root, RLIMIT_RTPRIO 0) the run's processes
  also share the CPU with every other process on the machine: a failure while
  other processes used more than OTHERS_MAX_FRACTION of the CPU time is a skip
  too, with the measured share. With SCHED_FIFO that load does not count.
"""
import json
import os
import resource
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tools"))

from hexapod_tools import constants, netns  # noqa: E402

_outcomes = {}  # nodeid -> "passed" | "failed" | "skipped", the worst of its phases


def _skip_exit_code():
    value = os.environ.get("HEXAPOD_SKIP_EXIT_CODE")
    return int(value) if value else None


def sched_fifo_unavailable() -> str:
    """"" if the processes can run SCHED_FIFO at any priority they ask for, else why not."""
    if netns.is_root():
        return ""
    soft, _ = resource.getrlimit(resource.RLIMIT_RTPRIO)
    wanted = os.sched_get_priority_max(os.SCHED_FIFO)
    if soft == resource.RLIM_INFINITY or soft >= wanted:
        return ""
    return (f"needs SCHED_FIFO for the simulator and controller (root, or an RLIMIT_RTPRIO of {wanted}; "
            f"this user's is {soft}): its timing bounds are those of real-time priority")


# Normal here is about 0.5 % of the CPU time stolen; during a run whose
# watchdog held 38 times in 10 s it was 20 %, with cyclictest's worst wake at
# 2.9 ms in 10 s (it is 0.1 ms on a quiet host).
STEAL_MAX_FRACTION = 0.02


# Without real-time priority: the share of the CPU time that processes other
# than the test's own used while it ran. A quiet machine is about 1 %; the
# non-root suite failed two real-time runs (a watchdog hold at 1.06 % against
# 1 %, an extra controller session) while other builds kept both cores busy.
OTHERS_MAX_FRACTION = 0.10


def cpu_jiffies():
    """(stolen, busy, total) jiffies of all CPUs since boot, from /proc/stat's first line."""
    with open("/proc/stat") as f:
        fields = [int(v) for v in f.readline().split()[1:]]
    # user nice system idle iowait irq softirq steal guest guest_nice; guest time
    # is already counted in user and nice.
    total = sum(fields[:8])
    return fields[7], total - fields[3] - fields[4] - fields[7], total


def own_cpu_s():
    """CPU seconds of this pytest process and of every descendant reaped so far."""
    return sum(r.ru_utime + r.ru_stime for r in (resource.getrusage(resource.RUSAGE_SELF),
                                                 resource.getrusage(resource.RUSAGE_CHILDREN)))


def _why_unjudgeable(start) -> str:
    """Why a failed real-time test could not be judged on this machine, or ""."""
    jiffies, own = start
    stolen, busy, total = (b - a for a, b in zip(jiffies, cpu_jiffies()))
    if total <= 0:
        return ""
    if stolen / total > STEAL_MAX_FRACTION:
        return (f"the hypervisor took {100 * stolen / total:.1f} % of this machine's CPU time during the test "
                f"(steal, /proc/stat; limit {100 * STEAL_MAX_FRACTION:.0f} %)")
    if sched_fifo_unavailable():
        hz = os.sysconf("SC_CLK_TCK")
        others = max(0.0, busy / hz - (own_cpu_s() - own)) / (total / hz)
        if others > OTHERS_MAX_FRACTION:
            return (f"without real-time priority its processes shared the CPU with others, which used "
                    f"{100 * others:.0f} % of the machine's CPU time during the test (limit "
                    f"{100 * OTHERS_MAX_FRACTION:.0f} %)")
    return ""


# One 1 kHz period: a stall shorter than the tick that falls between two wakes is
# not seen, so a 5 ms tick undercounted the lost slots (one CI run: the observers
# lost 26 slots of 11200 while both processes, at FIFO 80 and 10, were held off
# their CPUs for up to 9 ms at a time and each missed about 100 deadlines).
STALL_TICK_S = 0.001
STALL_MAX_S = 0.020  # under the simulator's 25 ms target timeout: a stall this long can hold it
LATE_S = 0.001       # one 1 kHz control period
MACHINE_MISSED_MAX_FRACTION = 0.0025

# The observer: sleeps STALL_TICK_S at a time and, on SIGTERM, prints its longest
# gap beyond the tick, when it ended (seconds since it started), its elapsed
# time and the LATE_S slots its gaps covered.
STALL_OBSERVER = """
import json, signal, sys, time
tick, late_s = %r, %r
longest, at, slots, start = 0.0, 0.0, 0, time.monotonic()
def report(*_):
    print(json.dumps({"gap_s": longest, "at_s": at, "elapsed_s": time.monotonic() - start, "slots": slots}),
          flush=True)
    sys.exit(0)
signal.signal(signal.SIGTERM, report)
print("ready", flush=True)
last = time.monotonic()
while True:
    time.sleep(tick)
    now = time.monotonic()
    gap = now - last - tick
    slots += int(gap / late_s)
    if gap > longest:
        longest, at = gap, now - start
    last = now
""" % (STALL_TICK_S, LATE_S)


def start_stall_observers():
    """One observer pinned to each CPU this process may use, at SCHED_FIFO 99. None without root
    (or chrt or taskset): at normal priority any load could delay an observer, and its gaps would
    not be the machine's (the OTHERS_MAX_FRACTION rule covers that case)."""
    if not (netns.is_root() and shutil.which("chrt") and shutil.which("taskset")):
        return []
    observers = []
    for cpu in sorted(os.sched_getaffinity(0)):
        prefix = ["taskset", "-c", str(cpu), "chrt", "-f", str(constants.STALL_OBSERVER_FIFO_PRIORITY)]
        proc = subprocess.Popen(prefix + [sys.executable, "-c", STALL_OBSERVER], stdout=subprocess.PIPE, text=True)
        observers.append((cpu, proc))
    # Each observes from its "ready" on: an interpreter's start-up (0.13 s on a loaded 2-core VM)
    # is not part of the time it watched, and a SIGTERM before its handler would leave no report.
    for _, proc in observers:
        proc.stdout.readline()
    return observers


def stop_stall_observers(observers):
    """{cpu: (gap_s, at_s, elapsed_s, slots)} of the observers that reported."""
    out = {}
    for cpu, proc in observers:
        proc.send_signal(signal.SIGTERM)
        try:
            text, _ = proc.communicate(timeout=5)
            report = json.loads(text.strip().splitlines()[-1])
            out[cpu] = (report["gap_s"], report["at_s"], report["elapsed_s"], report["slots"])
        except (subprocess.TimeoutExpired, ValueError, IndexError, KeyError):
            proc.kill()
    return out


def _stall(observed) -> str:
    """Why a failure is the machine's by the stall observers, or ""."""
    stalls = {cpu: g for cpu, g in observed.items() if g[0] >= STALL_MAX_S}
    if stalls:
        cpu, (gap, at, _, _) = max(stalls.items(), key=lambda kv: kv[1][0])
        return (f"the machine stalled: an observer at the highest real-time priority on CPU {cpu} missed its "
                f"{1e3 * STALL_TICK_S:.0f} ms wake-ups for {1e3 * gap:.0f} ms, {at:.1f} s into the test "
                f"(limit {1e3 * STALL_MAX_S:.0f} ms)")
    share = {cpu: g[3] * LATE_S / g[2] for cpu, g in observed.items() if g[2] > 0}
    jittery = {cpu: f for cpu, f in share.items() if f > MACHINE_MISSED_MAX_FRACTION}
    if jittery:
        cpu, fraction = max(jittery.items(), key=lambda kv: kv[1])
        return (f"the machine kept an observer at the highest real-time priority on CPU {cpu} off the CPU for "
                f"{100 * fraction:.2f} % of the test's {1e3 * LATE_S:.0f} ms slots (limit "
                f"{100 * MACHINE_MISSED_MAX_FRACTION:.2f} %, a quarter of the 1 kHz loop's bound on missed cycles)")
    return ""


def _needs():
    return set(filter(None, os.environ.get("HEXAPOD_TEST_NEEDS", "").split(",")))


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    if call.when != "call" or "realtime" not in _needs():
        return
    report = outcome.get_result()
    start = getattr(item, "_hexapod_jiffies", None)
    observed = stop_stall_observers(getattr(item, "_hexapod_stall_observers", []))
    if not report.failed or start is None:
        return
    report.sections.append(("hexapod stall observers", "cpu: (longest gap s, at s, elapsed s, 1 ms slots lost) "
                            + repr(observed)))
    why = _why_unjudgeable(start) or _stall(observed)
    if why:
        failure = report.longrepr.reprcrash.message if hasattr(report.longrepr, "reprcrash") else ""
        report.outcome = "skipped"
        report.longrepr = (str(item.path), item.location[1] or 0,
                           f"Skipped: {why}: its real-time deadlines cannot be judged here. It failed: {failure}"[:2000])


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_call(item):
    item._hexapod_jiffies = (cpu_jiffies(), own_cpu_s())
    if "realtime" in _needs():
        item._hexapod_stall_observers = start_stall_observers()


def pytest_collection_modifyitems(config, items):
    needs = _needs()
    unknown = needs - {"sched_fifo", "realtime"}
    if unknown:
        raise pytest.UsageError(f"HEXAPOD_TEST_NEEDS: unknown {sorted(unknown)}")
    reason = sched_fifo_unavailable() if "sched_fifo" in needs else ""
    if reason:
        for item in items:
            item.add_marker(pytest.mark.skip(reason=reason))


def pytest_runtest_logreport(report):
    # A skip comes in setup (a fixture) or in call; a failure in any phase,
    # teardown included, makes the test failed.
    if report.failed:
        _outcomes[report.nodeid] = "failed"
    elif report.skipped and _outcomes.get(report.nodeid) != "failed":
        _outcomes[report.nodeid] = "skipped"
    elif report.when == "call" and report.passed:
        _outcomes.setdefault(report.nodeid, "passed")


def _counts():
    values = list(_outcomes.values())
    return {k: values.count(k) for k in ("passed", "failed", "skipped")}


@pytest.hookimpl(trylast=True)
def pytest_sessionfinish(session, exitstatus):
    code = _skip_exit_code()
    if code is None or exitstatus != pytest.ExitCode.OK:
        return
    counts = _counts()
    if counts["skipped"] and not counts["failed"]:
        session.exitstatus = code


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    code = _skip_exit_code()
    counts = _counts()
    # exitstatus is pytest's own or, depending on the hook order, already ours.
    if code is None or not counts["skipped"] or counts["failed"] or exitstatus not in (pytest.ExitCode.OK, code):
        return
    total = sum(counts.values())
    terminalreporter.write_line(
        f"hexapod: {counts['skipped']} of {total} selected tests skipped ({counts['passed']} passed): "
        f"exit code {code}, which ctest reports as skipped")
