"""Issue 9 end to end: what the system does when things go wrong.

Each test runs real processes (lcm-logger, hexapod-simulator, hexapod-controller)
in a network namespace of its own. Run as a script inside such a namespace,
this file is also the tests' publisher (`python test_reliability.py MODE URL ...`):
the test process itself stays outside the namespace.
"""
import contextlib
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import numpy as np  # noqa: E402
import yaml  # noqa: E402

from system_support import OUT, ROOT, load_log, namespace_or_skip, run, run_summary  # noqa: E402

from hexapod_tools import constants, netns, paths  # noqa: E402

URL = netns.PRIVATE_URL
WATCHDOG = {"waiting": 0, "ok": 1, "holding": 2, "standing": 3}
STATE_FIELDS = ("t", "body_pos", "body_quat", "body_vel", "body_omega", "q", "qd", "tau",
                "foot_pos", "grf", "contact")


# ---------------------------------------------------------------- harness

class Proc:
    """A process in the namespace, its output in OUT_DIR/NAME.log. `ip netns
    exec` execs the program, so the pid is the program's own."""

    def __init__(self, ns, name, out_dir, *cmd, prefix=()):
        self.name = name
        self.log_path = out_dir / f"{name}.log"
        self.log = open(self.log_path, "w")
        self.proc = subprocess.Popen(ns.cmd(*prefix, *cmd), stdout=self.log, stderr=subprocess.STDOUT)

    def stop(self, sig=signal.SIGTERM, timeout=20):
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.log.close()
        return self.proc.returncode

    def text(self):
        return self.log_path.read_text(errors="replace")


def helper(ns, mode, *args, timeout=60):
    """Runs this file in the namespace as a publisher; returns its JSON output."""
    env = dict(os.environ, PYTHONPATH=str(ROOT / "tools"))
    result = subprocess.run(ns.cmd(sys.executable, __file__, mode, URL, *args), capture_output=True,
                            text=True, timeout=timeout, env=env)
    assert result.returncode == 0, result.stdout + result.stderr
    return json.loads(result.stdout.strip().splitlines()[-1])


def start_helper(ns, mode, *args):
    env = dict(os.environ, PYTHONPATH=str(ROOT / "tools"))
    return subprocess.Popen(ns.cmd(sys.executable, __file__, mode, URL, *args), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)


def start_logger(ns, out_dir):
    out_dir.mkdir(parents=True, exist_ok=True)
    log = out_dir / "hexapod.lcmlog"
    if log.exists():
        log.unlink()
    # Real-time priority for the logger where it can be had (root): on a loaded
    # machine a normal-priority logger drops bursts of a fast lock-step run.
    prefix = ("chrt", "-f", str(constants.LOGGER_FIFO_PRIORITY)) if netns.is_root() and shutil.which("chrt") else ()
    logger = Proc(ns, "logger", out_dir, "lcm-logger", "--lcm-url", URL, "-f", log, prefix=prefix)
    helper(ns, "mark", log, f"start {os.getpid()} {time.time_ns()}")
    return logger


def stop_logger(ns, logger, out_dir):
    helper(ns, "mark", out_dir / "hexapod.lcmlog", f"end {os.getpid()} {time.time_ns()}")
    logger.stop(signal.SIGINT)


@contextlib.contextmanager
def logged_namespace(out_dir):
    """A namespace of its own with lcm-logger writing OUT_DIR/hexapod.lcmlog.
    The body stops its processes; the logger is then closed, and the
    namespace deleted however the body ends."""
    ns = namespace_or_skip("hexapod-rel")
    try:
        logger = start_logger(ns, out_dir)
        yield ns
        stop_logger(ns, logger, out_dir)
    finally:
        ns.delete()


def simulator_cmd(*args):
    return [paths.executable("hexapod-simulator"), "--lcm-url", URL, *args]


def controller_cmd(*args):
    return [paths.executable("hexapod-controller"), "--lcm-url", URL, *args]


def unique_by_t(channel):
    """Row indices of the first message of each t (lock-step re-publishes a state with the same t)."""
    _, first = np.unique(channel.t, return_index=True)
    return np.sort(first)


def common_ticks(x, y, period=0.01):
    """Indices into x and y of the first message of each tick that both hold.
    Only rows whose seq is plausible (forged messages carry seq 0 or 10**12)."""
    def firsts(ch):
        idx = unique_by_t(ch)
        idx = idx[(ch.seq[idx] < 10**9) & ((ch.seq[idx] > 0) | (ch.t[idx] == 0))]
        return {int(round(ch.t[i] / period)): i for i in idx if np.isfinite(ch.t[i])}
    fx, fy = firsts(x), firsts(y)
    keys = sorted(set(fx) & set(fy))
    return np.array([fx[k] for k in keys], dtype=int), np.array([fy[k] for k in keys], dtype=int)


def max_step(q):
    """Largest per-tick change of any joint target, rad."""
    return float(np.max(np.abs(np.diff(q, axis=0)))) if len(q) > 1 else 0.0


# ---------------------------------------------------------------- 1. controller loss

KILL_AT_S, RESTART_AT_S, END_S = 6.0, 9.0, 16.0


def controller_loss_run():
    out = OUT / "reliability_controller_loss"
    with logged_namespace(out) as ns:
        sim = Proc(ns, "simulator", out, *simulator_cmd("--mode", "realtime", "--duration", END_S))
        started = time.monotonic()
        ctl = Proc(ns, "controller", out, *controller_cmd("--mode", "realtime", "--gait", "tripod"))
        time.sleep(max(0.0, KILL_AT_S - (time.monotonic() - started)))
        ctl.proc.kill()  # SIGKILL, mid-walk
        ctl.proc.wait()
        ctl.log.close()
        time.sleep(max(0.0, RESTART_AT_S - (time.monotonic() - started)))
        ctl2 = Proc(ns, "controller_restarted", out, *controller_cmd("--mode", "realtime", "--gait", "tripod"))
        sim.proc.wait(timeout=END_S + 60)
        ctl2.stop()
        sim.stop()
    return out, sim, ctl, ctl2


def test_controller_killed_mid_walk_then_restarted():
    out, sim, ctl, ctl2 = controller_loss_run()
    assert sim.proc.returncode == 0, sim.text()
    assert ctl.proc.returncode == -signal.SIGKILL
    data = load_log(out)
    state, targets, stats = data.state, data.targets, data.sim_stats
    period = 0.01

    # The two sessions: the restarted controller's seq starts again from 0.
    restart = np.flatnonzero(np.diff(targets.seq) < 0)
    assert len(restart) == 1, "one restart in the targets"
    first2 = restart[0] + 1
    last1 = restart[0]
    assert targets.seq[first2] == 0 and targets.t[first2] == 0.0

    # After the last target the simulator holds, then stands (the log's order of
    # the messages picks the stats after the kill; a 3 s gap separates them).
    holding = np.flatnonzero((stats.watchdog == WATCHDOG["holding"]) & (stats.log_utime > targets.log_utime[last1]))
    standing = np.flatnonzero((stats.watchdog == WATCHDOG["standing"]) & (stats.log_utime > targets.log_utime[last1]))
    assert len(holding) and len(standing), "the watchdog went to holding, then standing"
    assert standing[0] > holding[0], "holding before standing"
    # How long after the last target it held, as the simulator measured it (its
    # arrival stamp of the last target to its watchdog's decision), not from the
    # logger's receive times, which add the logger's own scheduling. It must not
    # hold before target_timeout_s, and must hold within issue 9's 3 control
    # periods. The test is RUN_SERIAL (label realtime) and the simulator runs
    # SCHED_FIFO where it can (it wakes 50 us after the watchdog's deadline,
    # sim_node.cpp); the 5 ms between the 25 ms timeout and the bound is 100
    # times that. At normal priority (a rootless namespace) a loaded 2-core
    # machine can delay a wake-up by a CFS period or two (12 ms each on 2 CPUs),
    # so the bound there is 3 periods plus 4 such periods.
    sim_cfg = yaml.safe_load(paths.default_config().read_text())["simulator"]
    timeout_ms, ramp_after_ms = 1e3 * sim_cfg["target_timeout_s"], 1e3 * sim_cfg["hold_before_ramp_s"]
    realtime_priority = "SCHED_FIFO priority" in sim.text()
    bound_ms = 3 * period * 1e3 + (0.0 if realtime_priority else 4 * 12.0)

    def watchdog_line(what, at_t):
        """(t, ms without a target) of the simulator's log line for this transition at about at_t."""
        lines = [(float(t), float(ms)) for t, ms in re.findall(
            rf"t=([\d.]+) s: watchdog: {what} \(no target for ([\d.]+) ms\)", sim.text())]
        assert lines, f"no '{what}' line in the simulator's log"
        return min(lines, key=lambda line: abs(line[0] - at_t))

    _, hold_ms = watchdog_line("holding the last command", float(stats.t[holding[0]]))
    _, stand_ms = watchdog_line("ramping to the standing pose", float(stats.t[standing[0]]))
    # The watchdog holds strictly after target_timeout_s (watchdog.hpp: now - last > timeout);
    # the log prints milliseconds to 3 decimals, so a hold less than 0.5 us after the timeout
    # reads as 25.000 (one CI run: a last target stamped at a physics step's wake, held at the
    # wake 5 steps on).
    assert timeout_ms <= hold_ms <= bound_ms, f"held {hold_ms:.3f} ms after the last target (bound {bound_ms:.0f} ms)"
    assert stand_ms > timeout_ms + ramp_after_ms, f"ramped to stand {stand_ms:.1f} ms after the last target"

    # The body never drops below half its standing height (standing = before the first target).
    before = state.log_utime < targets.log_utime[0]
    stand_z = float(np.median(state.body_pos[before, 2]))
    after_kill = state.log_utime > targets.log_utime[last1]
    min_fraction = float(np.min(state.body_pos[after_kill, 2]) / stand_z)
    assert min_fraction > 0.5, f"body down to {min_fraction:.3f} of its standing height"
    assert np.min(state.body_pos[:, 2]) > 0.5 * stand_z

    # The restart is accepted as a new session, from the standing pose, with no
    # jump above the transition bound: 1.25 x the gait's own largest steady step
    # (tests/motion/controller_test.cpp), measured on the restarted session's
    # steady walk (controller time >= transition 1 s + 2 s).
    q2, t2 = targets.q[first2:], targets.t[first2:]
    steady = t2 >= 3.0
    assert np.count_nonzero(steady) > 200, "the restarted controller walked for long enough"
    bound = 1.25 * max_step(q2[steady])
    m = re.search(r"targets again .*first target ([\d.]+) rad from the command", sim.text())
    assert m, sim.text()
    first_jump = float(m.group(1))
    ramp_step = max_step(q2[~steady])
    assert first_jump <= bound, f"first target {first_jump:.4f} rad from the command, bound {bound:.4f}"
    assert ramp_step <= bound
    # Walking resumes: forward again, watchdog Ok at the end.
    late = state.log_utime > targets.log_utime[first2] + 3e6
    speed = np.polyfit(state.t[late], state.body_pos[late, 0], 1)[0]
    assert speed > 0.05, f"speed after the restart {speed:.3f} m/s"
    assert stats.watchdog[-1] == WATCHDOG["ok"]
    assert "2 controller session(s)" in sim.text()
    print(f"hold after {hold_ms:.1f} ms (bound {bound_ms:.0f} ms), stand after {stand_ms:.1f} ms; "
          f"min height {min_fraction:.3f} of standing ({stand_z:.4f} m); "
          f"first target {first_jump:.5f} rad from the command, largest ramp-in step {ramp_step:.5f} rad, "
          f"bound {bound:.5f} rad (steady step {bound / 1.25:.5f}); speed after restart {speed:.3f} m/s")


# ---------------------------------------------------------------- 2. invalid messages on a live run

LOCKSTEP_S = 8.0


def lockstep_run(name, inject):
    out = OUT / name
    with logged_namespace(out) as ns:
        sim = Proc(ns, "simulator", out, *simulator_cmd("--mode", "lockstep", "--duration", LOCKSTEP_S))
        injector = start_helper(ns, "inject") if inject else None
        if injector:
            time.sleep(1.0)  # subscribed before the controller starts
        ctl = Proc(ns, "controller", out, *controller_cmd("--mode", "lockstep", "--gait", "tripod"))
        sim.proc.wait(timeout=180)
        injected = None
        if injector:
            stdout, stderr = injector.communicate(timeout=60)
            assert injector.returncode == 0, stdout + stderr
            injected = json.loads(stdout.strip().splitlines()[-1])
        ctl.stop()
        sim.stop()
    return out, sim, ctl, injected


def test_invalid_and_wrong_type_messages_on_a_live_lockstep_run_change_nothing():
    clean_out, clean_sim, clean_ctl, _ = lockstep_run("reliability_lockstep_clean", inject=False)
    dirty_out, dirty_sim, dirty_ctl, injected = lockstep_run("reliability_lockstep_injected", inject=True)
    for p in (clean_sim, clean_ctl, dirty_sim, dirty_ctl):
        assert p.proc.returncode == 0, p.text()
    clean, dirty = load_log(clean_out), load_log(dirty_out)
    # The garbage went out while the robot was walking (between the first and last state).
    assert dirty.state.t[-1] == clean.state.t[-1] == LOCKSTEP_S
    assert injected["sent_at_state_t"] > 0.5 and injected["sent_at_state_t"] < LOCKSTEP_S - 1.0
    # Bit-identical robot states and targets, tick by tick, on every tick both
    # logs hold (a logger on a loaded machine may miss a few messages; the
    # processes' own state is what is compared, not the logger's).
    ticks = round(LOCKSTEP_S / 0.01) + 1
    a, b = common_ticks(clean.state, dirty.state)
    assert len(a) >= 0.9 * ticks, f"only {len(a)} of {ticks} ticks in both logs"
    for f in STATE_FIELDS:
        x, y = getattr(clean.state, f)[a], getattr(dirty.state, f)[b]
        assert x.tobytes() == y.tobytes(), f"state field {f} differs"
    ta, tb = common_ticks(clean.targets, dirty.targets)
    assert len(ta) >= 0.9 * (ticks - 1)
    assert clean.targets.q[ta].tobytes() == dirty.targets.q[tb].tobytes()
    assert np.all(dirty.targets.gait == 0), "the gait never changed"
    # Each case counted where it arrived; none in the clean run.
    sim_stats, ctl_stats = dirty.sim_stats, dirty.controller_stats
    assert sim_stats.rejected_messages[-1] == injected["targets_invalid"]
    assert sim_stats.wrong_type_messages[-1] == injected["targets_wrong_type"]
    assert ctl_stats.rejected_messages[-1] == injected["states_invalid"] + injected["commands_invalid"]
    assert ctl_stats.wrong_type_messages[-1] == injected["states_wrong_type"] + injected["commands_wrong_type"]
    assert clean.sim_stats.rejected_messages[-1] == clean.sim_stats.wrong_type_messages[-1] == 0
    assert clean.controller_stats.rejected_messages[-1] == clean.controller_stats.wrong_type_messages[-1] == 0
    print(f"injected {injected}; {len(a)} of {ticks} states and {len(ta)} targets bit-identical")


def inject(url):
    """Publishes every invalid case once the run is at t >= 1 s; never a valid message."""
    import lcm
    paths.use_generated_types()
    import hexapod
    lc = lcm.LCM(url)
    latest = {}

    def on_state(channel, data):
        latest["state"] = hexapod.robot_state_t.decode(data)
        latest["state_raw"] = data

    def on_target(channel, data):
        try:
            latest["target"] = hexapod.joint_targets_t.decode(data)
        except ValueError:
            pass

    lc.subscribe(constants.STATE, on_state)
    lc.subscribe(constants.JOINT_TARGETS, on_target)
    deadline = time.monotonic() + 90
    while not ("state" in latest and "target" in latest and latest["state"].t >= 1.0):
        lc.handle_timeout(50)
        if time.monotonic() > deadline:
            raise SystemExit("no walking run to inject into")
    state, target, state_raw = latest["state"], latest["target"], latest["state_raw"]
    now = state.t
    big = 10**12  # a seq far ahead: only ever with a field that fails

    def tgt(**kw):
        m = hexapod.joint_targets_t.decode(target.encode())
        m.seq, m.t = big, now
        for k, v in kw.items():
            setattr(m, k, v)
        return m.encode()

    def q_with(j, v, field="q"):
        values = list(getattr(target, field))
        values[j] = v
        return values

    targets_invalid = [
        tgt(q=q_with(0, float("nan"))),          # NaN in q
        tgt(qd=q_with(3, float("inf"), "qd")),   # Inf in qd
        tgt(t=float("nan")),                     # NaN in t
        tgt(q=q_with(1, 10.0)),                  # outside the joint limits
        tgt(seq=0),                              # seq backwards
        tgt(t=0.0),                              # t backwards
        tgt(t=target.t),                         # stale: the last tick's time (or older)
        tgt(t=now + 5.0),                        # ahead of the simulation (lock-step)
    ]
    cmd = hexapod.gait_command_t()
    cmd.gait, cmd.period, cmd.transition_s = "ripple", 0.0, 1.0
    targets_wrong = [cmd.encode(), os.urandom(40), target.encode()[:60]]

    def st(**kw):
        m = hexapod.robot_state_t.decode(state_raw)
        m.contact = list(m.contact)  # lcm-gen 1.3.1 decodes a boolean array as a map
        m.seq, m.t = big, now + 0.01
        for k, v in kw.items():
            setattr(m, k, v)
        return m.encode()

    states_invalid = [st(body_pos=[0.0, float("nan"), 0.2]), st(seq=0), st(t=0.0)]
    states_wrong = [target.encode(), os.urandom(64)]

    def command(gait, period=0.0, transition=1.0):
        c = hexapod.gait_command_t()
        c.utime, c.gait, c.period, c.transition_s = int(time.time() * 1e6), gait, period, transition
        return c.encode()

    commands_invalid = [command("gallop"), command("ripple", period=float("nan")),
                        command("ripple", transition=float("inf"))]
    commands_wrong = [state_raw]
    for payload in targets_invalid + targets_wrong:
        lc.publish(constants.JOINT_TARGETS, payload)
    for payload in states_invalid + states_wrong:
        lc.publish(constants.STATE, payload)
    for payload in commands_invalid + commands_wrong:
        lc.publish(constants.GAIT_COMMAND, payload)
    print(json.dumps({"sent_at_state_t": now, "targets_invalid": len(targets_invalid),
                      "targets_wrong_type": len(targets_wrong), "states_invalid": len(states_invalid),
                      "states_wrong_type": len(states_wrong), "commands_invalid": len(commands_invalid),
                      "commands_wrong_type": len(commands_wrong)}))


# ---------------------------------------------------------------- 3. message loss

def lockstep_speed(name, *extra):
    out = OUT / name
    result = run(out, "--mode", "lockstep", "--gait", "tripod", "--duration", 10, "--quiet", *extra)
    assert result.returncode == 0, result.stdout + result.stderr
    assert run_summary(out)["losses"] == []
    data = load_log(out)
    t, x = data.state.t, data.state.body_pos[:, 0]
    late = t > 4.0
    return float(np.polyfit(t[late], x[late], 1)[0]), out, data


def test_ten_percent_target_loss_still_walks_within_ten_percent_of_the_speed():
    v0, _, _ = lockstep_speed("reliability_loss_0")
    v10, out, data = lockstep_speed("reliability_loss_10", "--drop-targets", 0.1, "--drop-seed", 7)
    sim_log = (out / "simulator.log").read_text()
    dropped = int(re.search(r"(\d+) dropped \(fault injection\)", sim_log).group(1))
    ticks = len(unique_by_t(data.targets))
    assert 0.07 * ticks < dropped < 0.13 * ticks, f"{dropped} of {ticks} dropped"
    assert data.state.t[-1] == 10.0, "no stall: every tick advanced"
    assert np.min(data.state.body_pos[:, 2]) > 0.5 * data.state.body_pos[0, 2], "no fall"
    print(f"speed 0 %: {v0:.4f} m/s, 10 %: {v10:.4f} m/s ({(v10 / v0 - 1) * 100:+.2f} %), "
          f"{dropped} of {ticks} targets dropped")
    assert v0 > 0.05
    assert abs(v10 - v0) <= 0.1 * v0


# ---------------------------------------------------------------- 6. no root needed, command rate limit

def unprivileged_run():
    out = OUT / "reliability_unprivileged"
    nobody = ["setpriv", "--reuid=nobody", "--regid=nogroup", "--clear-groups"]
    # The checkout may sit where nobody cannot read (a home directory): the
    # executables and the config go into a world-readable folder first.
    shared = Path(tempfile.mkdtemp(prefix="hexapod-nobody-"))
    shared.chmod(0o755)
    for name in ("hexapod-simulator", "hexapod-controller"):
        shutil.copy2(paths.executable(name), shared / name)
    config = shared / "hexapod.yaml"
    shutil.copy(paths.default_config(), config)
    config.chmod(0o644)
    as_nobody = lambda name, *args: [str(shared / name), "--lcm-url", URL, "--config", str(config), *args]  # noqa: E731
    try:
        with logged_namespace(out) as ns:
            sim = Proc(ns, "simulator", out, *as_nobody("hexapod-simulator", "--mode", "realtime", "--duration", 6),
                       prefix=nobody)
            ctl = Proc(ns, "controller", out,
                       *as_nobody("hexapod-controller", "--mode", "realtime", "--duration", 5, "--gait", "tripod"),
                       prefix=nobody)
            burst = helper(ns, "burst", 20, 2.0)
            ctl.proc.wait(timeout=120)
            sim.proc.wait(timeout=120)
            ctl.stop()
            sim.stop()
        return out, sim, ctl, burst
    finally:
        shutil.rmtree(shared, ignore_errors=True)


_UNPRIVILEGED = {}


def unprivileged():
    if not netns.is_root():
        import pytest
        pytest.skip("needs root: the run starts the simulator and controller as nobody (setpriv --reuid=nobody)")
    if not _UNPRIVILEGED:
        _UNPRIVILEGED["run"] = unprivileged_run()
    return _UNPRIVILEGED["run"]


def test_processes_run_as_nobody_and_carry_on_without_realtime_priority():
    out, sim, ctl, _ = unprivileged()
    for p, prefix in ((sim, "hexapod-simulator: "), (ctl, "controller: ")):
        assert p.proc.returncode == 0, p.text()
        refused = [line for line in p.text().splitlines() if "refused" in line and "rejected" not in line]
        assert len(refused) == 1, p.text()
        assert refused[0].startswith(prefix) and "SCHED_FIFO refused" in refused[0]
    data = load_log(out)
    assert data.state.t[-1] > 4.0 and len(data.targets.t) > 300


def test_a_burst_of_gait_commands_is_mostly_refused():
    out, sim, ctl, burst = unprivileged()
    data = load_log(out)
    sent = burst["sent"]
    assert len(data.commands.log_utime) == sent == 20
    accepted = ctl.text().count("gait command: ")
    rejected = int(data.controller_stats.rejected_messages[-1])
    # The controller accepts a command at most every gait_command_min_interval_s of
    # its own clock. How many of the burst that lets through depends on how long
    # the burst took to arrive, which is wall time: the sender's own measure of
    # its burst (a few ms unloaded) sets the bound, plus one for the first command
    # and one for arrivals that an interval boundary splits, or that the receive
    # path delays (the controller runs at normal priority here, as nobody).
    interval = yaml.safe_load(paths.default_config().read_text())["controller"]["gait_command_min_interval_s"]
    allowed = 2 + int(burst["seconds"] // interval)
    assert 1 <= accepted <= allowed, f"{accepted} accepted of a {burst['seconds'] * 1e3:.1f} ms burst: {ctl.text()}"
    assert accepted < sent / 2, "mostly refused"
    # Every command is either taken or counted as refused (this run sends nothing invalid).
    assert rejected == sent - accepted, f"{rejected} refused, {accepted} accepted of {sent}"
    assert "too many gait commands (rate limit)" in ctl.text()
    # What was taken took effect: the burst starts with ripple, and the walk is tripod before.
    assert re.search(r"gait command: ripple", ctl.text()), ctl.text()
    assert np.any(data.targets.gait == 1), "the targets never switched to ripple"
    print(f"burst of {burst['sent']} in {burst['seconds'] * 1e3:.1f} ms: {accepted} accepted, {rejected} refused")


def burst(url, count, wait_s):
    import lcm
    paths.use_generated_types()
    import hexapod
    lc = lcm.LCM(url)
    time.sleep(float(wait_s))
    t0 = time.monotonic()
    for i in range(int(count)):
        c = hexapod.gait_command_t()
        c.utime, c.gait, c.period, c.transition_s = int(time.time() * 1e6), ("ripple", "tripod")[i % 2], 0.0, 1.0
        lc.publish(constants.GAIT_COMMAND, c.encode())
    print(json.dumps({"sent": int(count), "seconds": time.monotonic() - t0}))


def mark(url, log, text):
    """Publishes a mark until the logger has written it: the logger is ready (or done)."""
    import lcm
    lc = lcm.LCM(url)
    deadline = time.monotonic() + 15
    while True:
        lc.publish(constants.RUN_MARK, text.encode())
        time.sleep(0.05)
        try:
            if text.encode() in Path(log).read_bytes():
                break
        except FileNotFoundError:
            pass
        if time.monotonic() > deadline:
            raise SystemExit("the logger did not record the mark")
    print(json.dumps({"mark": text}))


if __name__ == "__main__":
    mode, url, *rest = sys.argv[1:]
    {"inject": inject, "burst": burst, "mark": mark}[mode](url, *rest)
