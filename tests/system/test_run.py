"""`tools/hexapod run` end to end: logger, simulator and controller as real
processes over LCM, each test in a network namespace of its own."""
import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from system_support import OUT, ROOT, config_with, load_log, namespace_or_skip, run, run_command, run_summary

import hexapod  # the build's generated LCM types (system_support puts them on the path)
from hexapod_tools import bench, constants, logread, metrics, netns, rollout

# Start-up (the controller's amplitude ramp-in, 1 s, and the first steps) is left
# out of the speed and height checks, as in test_walking.py.
SETTLE_S = 4.0


def assert_complete(out_dir):
    summary = run_summary(out_dir)
    assert summary["losses"] == [], summary["losses"]
    for channel in (constants.STATE, constants.JOINT_TARGETS, constants.CPG):
        assert summary["messages"][channel]["count"] > 0, channel
    return summary


def assert_every_message_in_the_log(data):
    """Read from the log itself, not from run.json: each state, target and CPG
    message from seq 0 to the last, none missing or repeated."""
    for name in (constants.STATE, constants.JOINT_TARGETS, constants.CPG):
        seq = data.channels[name].seq
        assert len(seq) > 0 and seq[0] == 0, f"{name}: first seq {seq[:1]}"
        assert logread.seq_gaps(data)[name] == [], f"{name}: seq gaps {logread.seq_gaps(data)[name][:5]}"


def walking_window(out_dir, data):
    """The gait metrics of the settled walk (SETTLE_S on) and of the whole run, with the run's config."""
    config = logread.load_config(out_dir / "hexapod.lcmlog")
    m = metrics.gait_metrics(data, config, settle_s=SETTLE_S)
    (segment,) = m["segments"]
    return config, segment, m


def test_lockstep_tripod_walks_forward_with_a_complete_log():
    out = OUT / "lockstep_tripod_10s"
    result = run(out, "--mode", "lockstep", "--gait", "tripod", "--duration", 10, "--quiet")
    assert result.returncode == 0, result.stdout + result.stderr
    assert result.stdout.strip().splitlines()[-1] == f"log: {out / 'hexapod.lcmlog'}"
    assert_complete(out)
    data = load_log(out)
    assert_every_message_in_the_log(data)
    t = data.state.t
    assert t[-1] == pytest.approx(10.0, abs=0.02), "the simulation ran to its end"
    config, m, _ = walking_window(out, data)
    # Lock-step: the controller answered every state (each time the simulation
    # reached, but perhaps the last, which ends the run) with one target for
    # that time, and sent none for a time the simulation never reached.
    period = 1.0 / config["controller"]["rate_hz"]
    ticks = np.unique(np.round(t / period).astype(int))
    answered = np.round(data.targets.t / period).astype(int)
    assert np.array_equal(np.unique(answered), ticks[:-1]) or np.array_equal(np.unique(answered), ticks), \
        f"targets for {len(np.unique(answered))} of {len(ticks)} state times"
    assert len(answered) == len(np.unique(answered)), "one target per tick"
    # The benchmark's lock-step factor is timed from the first target: inside the whole loop's
    # time and over the whole simulated time.
    sim_log = (out / "simulator.log").read_text()
    whole = re.search(r"simulated ([\d.]+) s in ([\d.]+) s wall", sim_log)
    assert whole and float(whole.group(1)) == pytest.approx(10.0, abs=0.02), sim_log
    from_first = bench.lockstep_factor(sim_log)
    assert from_first is not None and from_first >= float(whole.group(1)) / float(whole.group(2)), sim_log
    # Forward, by half the design speed at least (TestEachGait holds it within 15 %).
    ratio = m["forward_speed_m_s"] / m["design_speed_m_s"]
    assert ratio > 0.5, f"forward speed {m['forward_speed_m_s']:.3f} m/s, design {m['design_speed_m_s']:.3f} m/s"


@pytest.mark.parametrize("gait", ["tripod", "ripple"])
def test_a_learned_library_walks_in_real_time_at_the_cost_of_transport_the_learning_found(gait):
    """Issue 16: `run --gait-library FILE` in real time completes with nothing lost, and its log's
    cost of transport is within 5 % of the learning's figure (a 20 s lock-step rollout of the same
    library, judged from 4 s, as learn's final check).

    It can fail. Until 2026-12-24 a real-time target's segment started at the physics step after
    its arrival. In a run whose targets arrived in the second half of the simulator's control
    period (the phase between the two processes' clocks, fixed at their start), every segment sat
    half a period off the grid the logged torques are sampled on. The learned ripple then read
    0.939 against 1.033, 9 % off (docs/simulator.md "Real time"). A run whose targets came in the
    first half agreed even then, so this catches that regression in about half the runs."""
    library = ROOT / "config" / "learned" / f"{gait}_gait_library.txt"
    out = OUT / f"realtime_learned_{gait}"
    result = run(out, "--mode", "realtime", "--gait", gait, "--duration", 30, "--gait-library", library, "--quiet")
    assert result.returncode == 0, result.stdout + result.stderr
    assert_complete(out)
    config = logread.load_config(out / "hexapod.lcmlog")
    _, settled, verdict = metrics.judge_gait(load_log(out), config, gait, 10.0)  # its last 20 s
    assert verdict is not None and verdict["pass"], verdict

    reference, _, _ = rollout.run(gait=gait, duration_s=20.0, gait_library=library)
    _, learned, _ = metrics.judge_gait(reference, config, gait, 4.0)
    ratio = settled["cost_of_transport"] / learned["cost_of_transport"]
    assert abs(ratio - 1) <= 0.05, (f"real time {settled['cost_of_transport']:.4f} against the learning's "
                                    f"{learned['cost_of_transport']:.4f}")


# Missed cycles (deadlines a process skipped after waking late) may be at most
# 1 % of each process's cycles. A skipped deadline is not made up: the process's
# own clock (the controller's CPG time, the simulation time) falls that far
# behind the wall clock, and 1 % of this 10 s run is 0.1 s, a tenth of a gait
# cycle. A missed controller cycle is also a target sent late; the tripod is
# shown to keep its speed within 10 % with 10 % of its targets dropped
# (test_reliability's target_loss_10pct), ten times this share. Late targets
# that trip the watchdog are checked on their own.
MISSED_CYCLES_MAX_FRACTION = 0.01


@pytest.mark.parametrize("rate_hz", [100, 1000])
def test_realtime_overruns_stay_under_one_percent(tmp_path, rate_hz):
    """Real time at rate_hz for 10 s: the robot walks the tripod (distance against the design
    speed, body height), the simulator's watchdog never holds once the controller is up,
    missed cycles and overruns stay under 1 % and the log holds every message. Latency
    figures (wake p99 and the like) are goals of `tools/hexapod bench`, not checked here."""
    out = OUT / f"realtime_{rate_hz}hz"
    # A 1 kHz control period holds one 1 ms physics step (the step must divide it).
    edits = {"controller.rate_hz": float(rate_hz)}
    if rate_hz == 1000:
        edits["simulator.physics_dt_s"] = 0.001
    config = config_with(tmp_path, edits)
    result = run(out, "--mode", "realtime", "--gait", "tripod", "--duration", 10, "--config", config, "--quiet")
    assert result.returncode == 0, result.stdout + result.stderr
    assert_complete(out)
    data = load_log(out)
    assert_every_message_in_the_log(data)
    ctl, sim = data.controller_stats, data.sim_stats
    cycles, overruns, missed = int(np.sum(ctl.cycles)), int(np.sum(ctl.overruns)), int(np.sum(ctl.missed_cycles))
    sim_cycles, sim_missed = int(np.sum(sim.cycles)), int(np.sum(sim.missed_cycles))
    run_config, m, whole = walking_window(out, data)
    forward = m["forward_speed_m_s"] * m["duration_s"]
    design = m["design_speed_m_s"] * m["duration_s"]
    print(f"{rate_hz} Hz: forward {forward:.3f} m in {m['duration_s']:.1f} s (design {design:.3f} m); body height "
          f"{whole['body_height_m']['min']:.4f}-{m['body_height_m']['max']:.4f} m; watchdog {sim.watchdog.tolist()}; "
          f"controller {cycles} cycles, {overruns} overruns, {missed} missed; simulator {sim_cycles} cycles, "
          f"{sim_missed} missed")

    # The watchdog: Waiting until the first target, then Ok to the end, never Holding
    # or Standing (targets late by target_timeout_s, or lost).
    ok = np.flatnonzero(sim.watchdog == hexapod.loop_stats_t.WATCHDOG_OK)
    assert ok.size > 0, f"the simulator never had targets: watchdog {sim.watchdog.tolist()}"
    after = sim.watchdog[ok[0]:]
    held = np.isin(after, [hexapod.loop_stats_t.WATCHDOG_HOLDING, hexapod.loop_stats_t.WATCHDOG_STANDING])
    assert not held.any(), \
        f"the watchdog held at simulation t = {sim.t[ok[0]:][held].tolist()} s: watchdog {sim.watchdog.tolist()}"

    assert missed <= MISSED_CYCLES_MAX_FRACTION * cycles, f"controller missed {missed} of {cycles} cycles"
    assert sim_missed <= MISSED_CYCLES_MAX_FRACTION * sim_cycles, f"simulator missed {sim_missed} of {sim_cycles}"
    assert overruns < 0.01 * cycles

    # It walked: forward over the settled window within 30 % of what the design speed
    # (2 A / (beta T)) gives; generous, since lock-step holds it within 15 % (test_walking)
    # and real time adds late targets.
    assert 0.7 * design <= forward <= 1.3 * design, f"forward {forward:.3f} m, design {design:.3f} m"
    # The body stayed up (above 70 % of the standing height all run, as test_walking's
    # falls) and on its feet (never 5 % above the standing height once walking: no hop).
    stand = run_config["robot"]["stand_height_m"]
    assert whole["body_height_m"]["min"] > 0.7 * stand, whole["body_height_m"]
    assert m["body_height_m"]["max"] < 1.05 * stand, m["body_height_m"]


@pytest.fixture
def namespace():
    """A private network namespace: named as root, rootless otherwise; its
    processes must be started with namespace.cmd()."""
    with namespace_or_skip("hexapod-test") as ns:
        yield ns


def start_run_in(namespace, out, *args):
    env = dict(os.environ, PYTHONPATH=str(ROOT / "tools"))
    cmd = namespace.cmd(*run_command(out, *args))
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)


PUBLISH_COMMAND = """
import sys, time
sys.path.insert(0, sys.argv[1])
import lcm, hexapod
msg = hexapod.gait_command_t()
msg.utime = int(time.time() * 1e6)
msg.gait = "wave"
msg.period = 0.0
msg.transition_s = 1.0
lcm.LCM(sys.argv[2]).publish(sys.argv[3], msg.encode())
"""


def run_with_a_command_from_python(namespace, out, duration_s, after_s, script, channel):
    """A real-time tripod run of duration_s, and `script` publishing one command on `channel`
    from another Python process after_s into it; the run must end well."""
    from hexapod_tools import paths
    url = netns.PRIVATE_URL
    proc = start_run_in(namespace, out, "--mode", "realtime", "--gait", "tripod", "--duration", duration_s,
                        "--lcm-url", url, "--quiet")
    time.sleep(after_s)
    types = str(paths.build_dir() / "lcmtypes" / "python")
    subprocess.run(namespace.cmd(sys.executable, "-c", script, types, url, channel), check=True, timeout=20)
    output, _ = proc.communicate(timeout=120)
    assert proc.returncode == 0, output


def test_a_gait_command_from_python_changes_the_gait(namespace):
    out = OUT / "gait_command"
    run_with_a_command_from_python(namespace, out, 8, 4.0, PUBLISH_COMMAND, constants.GAIT_COMMAND)
    data = load_log(out)
    assert len(data.commands.log_utime) == 1, "the command is in the log"
    gait = data.targets.gait
    changed = np.flatnonzero(gait == 2)  # WAVE
    assert changed.size > 0, "the targets never switched to wave"
    assert np.all(gait[: changed[0]] == 0), "tripod until the command"
    assert data.targets.log_utime[changed[0]] >= data.commands.log_utime[0], "no change before the command"
    assert "gait command: wave" in (out / "controller.log").read_text()


PUBLISH_COMMAND_V2 = """
import sys, time
sys.path.insert(0, sys.argv[1])
import lcm, hexapod
msg = hexapod.gait_command_v2_t()
msg.utime = int(time.time() * 1e6)
msg.seq = 0
msg.gait = hexapod.gait_command_v2_t.KEEP_GAIT
msg.stride_scale = 1.0
msg.steering = hexapod.gait_command_v2_t.STEER_TURN_RATE
msg.turn_rate_rad_s = 0.08
lcm.LCM(sys.argv[2]).publish(sys.argv[3], msg.encode())
"""


def test_a_version_two_command_from_python_turns_the_robot(namespace):
    """issue 15: the new command type, sent from Python as the old one is, on its own channel:
    the robot holds its heading until the command and turns at the commanded rate after it."""
    from hexapod_tools import metrics
    out = OUT / "gait_command_v2"
    run_with_a_command_from_python(namespace, out, 14, 3.0, PUBLISH_COMMAND_V2, constants.GAIT_COMMAND_V2)
    data = load_log(out)
    assert len(data.commands_v2.log_utime) == 1, "the command is in the log"
    assert "gait command v2 (seq 0)" in (out / "controller.log").read_text()
    t = np.asarray(data.state.t)
    _, _, yaw = metrics.quat_to_rpy(np.asarray(data.state.body_quat))
    yaw = np.unwrap(yaw)
    # Real time: the states' clock is the simulator's; the command came about 3 s in.
    after = t >= t[-1] - 6.0
    rate = np.polyfit(t[after], yaw[after], 1)[0]
    assert abs(rate / 0.08 - 1) <= 0.15, rate
    assert abs(yaw[t <= 2.0][-1] - yaw[0]) < 0.02, "no turn before the command"


PUBLISH_LEG_COMMAND = """
import sys, time
sys.path.insert(0, sys.argv[1])
import lcm, hexapod
msg = hexapod.leg_command_t()
msg.utime = int(time.time() * 1e6)
msg.leg_index = 4  # leg 5, right middle
msg.action = hexapod.leg_command_t.ACTION_LIMP
lcm.LCM(sys.argv[2]).publish(sys.argv[3], msg.encode())
"""


def test_a_leg_command_from_python_makes_the_leg_limp_and_the_robot_walk_on_five_legs(namespace):
    """issue 15, item 4: one leg_command_t from Python reaches both processes of a live run: the
    simulator's leg 5 gets no torque from then on, and the controller walks the five-leg gait
    (its CPG offsets leave the tripod's), and the robot keeps walking."""
    out = OUT / "leg_command"
    run_with_a_command_from_python(namespace, out, 10, 4.0, PUBLISH_LEG_COMMAND, constants.LEG_COMMAND)
    data = load_log(out)
    assert len(data.leg_commands.log_utime) == 1, "the command is in the log"
    assert "leg command (seq 0): leg 5 limp: the five-leg gait" in (out / "controller.log").read_text()
    assert "leg command (seq 0): leg 5 limp" in (out / "simulator.log").read_text()
    sent = data.leg_commands.log_utime[0]
    tau = np.asarray(data.state.tau)[:, 8:10]  # leg 5's hip and knee (joint 2 (leg - 1) + 0, 1)
    logged = np.asarray(data.state.log_utime)
    working = np.flatnonzero((tau != 0).any(axis=1))
    assert working.size > 0 and working[-1] + 1 < len(tau), "leg 5 never went limp"
    first_limp = working[-1] + 1  # from here to the end, no torque on either joint
    assert logged[first_limp] >= sent, "limp before the command"
    assert (t_limp := float(np.asarray(data.state.t)[first_limp])) > 3.0, t_limp
    alpha = np.asarray(data.cpg.alpha)
    tripod = np.asarray(data.cpg.alpha)[0]
    assert not np.allclose(alpha[-1], tripod), "the controller's offsets left the tripod's"
    t = np.asarray(data.state.t)
    x = np.asarray(data.state.body_pos)[:, 0]
    after = t >= t[first_limp] + 2.0
    assert x[after][-1] - x[after][0] > 0.05, "it walks on five legs"
    assert not run_summary(out)["falls"]["fell"], "no fall"


def test_a_killed_controller_fails_the_run_and_keeps_the_log(namespace):
    out = OUT / "controller_sigkill"
    url = netns.PRIVATE_URL
    proc = start_run_in(namespace, out, "--mode", "realtime", "--gait", "tripod", "--duration", 10,
                        "--lcm-url", url, "--quiet")
    time.sleep(4.0)
    pids = subprocess.run(["pgrep", "-f", f"hexapod-controller .*{out}/config.yaml"],
                          capture_output=True, text=True).stdout.split()
    assert pids, "the controller is running"
    for pid in pids:
        os.kill(int(pid), signal.SIGKILL)
    output, _ = proc.communicate(timeout=120)
    assert proc.returncode != 0
    assert "controller failed (killed by SIGKILL)" in output
    assert output.strip().splitlines()[-1] == f"log: {out / 'hexapod.lcmlog'}"
    data = load_log(out)
    assert not data.partial
    assert data.state.t[-1] > 3.0, "the log up to the kill is kept"
    assert data.targets.t[-1] > 3.0


def test_ten_runs_back_to_back_each_log_every_message():
    for i in range(10):
        out = OUT / f"back_to_back_{i}"
        result = run(out, "--mode", "lockstep", "--gait", "tripod", "--duration", 2, "--quiet")
        assert result.returncode == 0, f"run {i}:\n{result.stdout}{result.stderr}"
        summary = assert_complete(out)
        assert summary["messages"][constants.STATE]["missing"] == 0
