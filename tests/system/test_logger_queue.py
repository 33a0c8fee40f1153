"""lcm-logger loses nothing of a lock-step run while it is kept off the CPU:
its receive queue is deep (tools/logger_queue), so a logger that falls behind
catches up instead of dropping. The starvation is made, not waited for: the
logger of this run is stopped again and again (SIGSTOP/SIGCONT) for as long as the
run takes to send about 200 messages, which
any user may do to their own process.

The control case is the same run with LCM's own queue of 30
(HEXAPOD_LOGGER_QUEUE=0): it must lose messages, or the pauses did not starve
the logger and the first test showed nothing."""
import os
import signal
import subprocess
import threading
import time
from pathlib import Path

from system_support import OUT, run, run_summary


def loggers_of(log_path: Path) -> list:
    """The pids of lcm-logger processes writing `log_path` (not another test's)."""
    pids = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            argv = (entry / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if argv and argv[0].endswith(b"lcm-logger") and str(log_path).encode() in argv:
            pids.append(int(entry.name))
    return pids


# Each pause holds back about BURST_MESSAGES messages at the speed the run
# has, measured from the log's growth while the logger runs, and never more
# than MAX_PAUSE_S: far more than LCM's queue of 30 (which overflows when the
# logger drains them at once), and less than the kernel's receive buffer holds
# (2 MB asked; ~1700 datagrams of this size) even if the stack speeds up to
# the 40x of a quiet machine during the pause (12000 messages a second). A
# fixed 40 ms pause did not overflow LCM's queue while a CI run and a build
# slowed the stack to a few times real time; a 1 s pause after a slow start
# overflowed the kernel's buffer (428 datagrams, RcvbufErrors).
BURST_MESSAGES = 200
MEAN_LOGGED_BYTES = 400    # a logged state, target and CPG message with its event header, on average
MAX_PAUSE_S = 0.1
MIN_RATE_B_PER_S = 50e3    # below this the run is starting or ending: no pause


def starve(log_path: Path, done: threading.Event, running_s=0.100):
    while not done.is_set():
        size = log_path.stat().st_size if log_path.exists() else 0
        time.sleep(running_s)
        rate = ((log_path.stat().st_size if log_path.exists() else 0) - size) / running_s
        if rate < MIN_RATE_B_PER_S:
            continue
        pids = loggers_of(log_path)
        for pid in pids:
            os.kill(pid, signal.SIGSTOP)
        time.sleep(min(MAX_PAUSE_S, max(0.02, BURST_MESSAGES * MEAN_LOGGED_BYTES / rate)))
        for pid in pids:
            os.kill(pid, signal.SIGCONT)


def starved_run(out: Path, queue=None):
    env_before = os.environ.get("HEXAPOD_LOGGER_QUEUE")
    if queue is not None:
        os.environ["HEXAPOD_LOGGER_QUEUE"] = str(queue)
    done = threading.Event()
    pauser = threading.Thread(target=starve, args=(out / "hexapod.lcmlog", done), daemon=True)
    pauser.start()
    try:
        return run(out, "--mode", "lockstep", "--gait", "tripod", "--duration", 10, "--quiet")
    finally:
        done.set()
        pauser.join()
        for pid in loggers_of(out / "hexapod.lcmlog"):   # never leave one stopped
            os.kill(pid, signal.SIGCONT)
        if queue is not None:
            if env_before is None:
                os.environ.pop("HEXAPOD_LOGGER_QUEUE")
            else:
                os.environ["HEXAPOD_LOGGER_QUEUE"] = env_before


FALLBACK_NOTICE = "LCM's receive queue of 30 messages"


def losses(out: Path) -> list:
    return run_summary(out)["losses"]


def test_a_starved_logger_with_the_deep_queue_loses_nothing():
    out = OUT / "logger_queue_deep"
    result = starved_run(out)
    assert result.returncode == 0, result.stdout + result.stderr
    assert not losses(out), losses(out)
    assert FALLBACK_NOTICE not in result.stdout


def test_run_says_when_the_logger_keeps_lcms_queue_of_30(monkeypatch):
    """A build without the queue library (or HEXAPOD_LOGGER_QUEUE=0) still runs,
    but says so: a wrapper build that lacked lib/ once lost 13 messages a
    channel in CI with nothing in the output to say why."""
    monkeypatch.setenv("HEXAPOD_LOGGER_QUEUE", "0")
    result = run(OUT / "logger_queue_notice", "--mode", "lockstep", "--gait", "tripod", "--duration", 1, "--quiet")
    assert FALLBACK_NOTICE in result.stdout, result.stdout


# Whether a pause overflows LCM's queue of 30 depends on how the logger's two threads are
# scheduled when it resumes: on the faster stack of 2026-12-24 about one control run in three
# lost nothing. The control has to show that the pauses can starve that queue, so it is the
# same run up to CONTROL_ATTEMPTS times, and one that loses is enough; the deep-queue run above
# is held to every run losing nothing.
CONTROL_ATTEMPTS = 3


def test_the_control_with_lcms_queue_of_30_does_lose_messages():
    outputs = []
    for attempt in range(CONTROL_ATTEMPTS):
        out = OUT / f"logger_queue_lcm_default_{attempt}"
        result = starved_run(out, queue=0)
        if result.returncode != 0 and losses(out):
            print(f"the control lost messages in attempt {attempt + 1} of {CONTROL_ATTEMPTS}: {losses(out)}")
            return
        outputs.append(result.stdout)
    raise AssertionError(f"the pauses did not make LCM's own queue overflow in {CONTROL_ATTEMPTS} runs: the "
                         "deep-queue test shows nothing\n" + outputs[-1])
