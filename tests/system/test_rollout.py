"""The in-process rollout (hexapod-rollout, simulator/include/hexapod/sim/rollout.hpp) against a
lock-step run over LCM (`tools/hexapod run --mode lockstep`, three processes): the same config,
gait or schedule and duration give the same states, every field bit for bit."""
import json
import subprocess
import time

import numpy as np
import pytest

import yaml

from system_support import OUT, config_with, load_log, run
from hexapod_tools import metrics, paths, rollout as in_process

FIELDS = ("body_pos", "body_quat", "body_vel", "body_omega", "q", "qd", "tau", "foot_pos", "grf", "contact")
DOUBLES_PER_STATE = 92  # rollout_main.cpp


def log_rows(out):
    """The logged states as the rollout writes them, one row per control period (a lock-step
    simulator that waits for a target republishes its state with the same t: the first counts)."""
    s = load_log(out).state
    t = np.asarray(s.t, dtype=float)
    _, first = np.unique(t, return_index=True)
    parts = [t[first, None]] + [np.asarray(getattr(s, f))[first].reshape(len(first), -1).astype(float) for f in FIELDS]
    return np.hstack(parts)


def rollout(tmp_path, *args):
    states = tmp_path / "states.bin"
    start = time.monotonic()
    r = subprocess.run([str(paths.executable("hexapod-rollout")), "--states", str(states), *map(str, args)],
                       capture_output=True, text=True, timeout=120)
    wall = time.monotonic() - start
    assert r.returncode == 0, r.stdout + r.stderr
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    return np.fromfile(states).reshape(-1, DOUBLES_PER_STATE), summary, wall


def first_difference(a, b):
    """(state index, field) of the first difference, or None."""
    if a.shape != b.shape:
        return ("shape", a.shape, b.shape)
    rows = np.flatnonzero(~(a == b).all(axis=1))
    if rows.size == 0:
        return None
    columns = np.flatnonzero(a[rows[0]] != b[rows[0]])
    return (int(rows[0]), int(columns[0]))


CASES = [
    ("tripod", ["--gait", "tripod"], 20),   # issue 16: "the same 20 s tripod"
    ("ripple", ["--gait", "ripple"], 8),
    ("wave", ["--gait", "wave"], 8),
    ("schedule", ["--schedule", "0:tripod,3:ripple,6:wave,9:tripod"], 11),
    # A leg failure goes to the simulator over HEXAPOD_LEG_COMMAND before the tick's targets;
    # the rollout applies it at the same tick (issue 15, item 4).
    ("leg_failure", ["--schedule", "0:tripod,2:limp=2,5:restore=2,6:lock=5,8:restore=5"], 10),
]


@pytest.mark.parametrize("name,args,duration", CASES, ids=[c[0] for c in CASES])
def test_a_rollout_gives_the_states_of_a_lockstep_run_over_lcm(tmp_path, name, args, duration):
    out = OUT / f"rollout_{name}"
    start = time.monotonic()
    result = run(out, "--mode", "lockstep", *args, "--duration", duration, "--quiet")
    lcm_wall = time.monotonic() - start
    assert result.returncode == 0, result.stdout + result.stderr
    logged = log_rows(out)
    rolled, summary, wall = rollout(tmp_path, *args, "--duration", duration)
    print(f"{name}: {len(rolled)} states; rollout {summary['wall_s']:.3f} s in-process "
          f"({wall:.3f} s with start-up) against {lcm_wall:.2f} s for the lock-step run over LCM")
    assert summary["completed"] and summary["control_periods"] == round(duration * 100)
    assert len(logged) == summary["control_periods"] + 1
    assert first_difference(rolled, logged) is None, first_difference(rolled, logged)


@pytest.mark.parametrize("name,args,duration", [CASES[2], CASES[3]], ids=["wave", "schedule"])
def test_python_judges_a_rollout_as_it_judges_the_lockstep_log(name, args, duration):
    """hexapod_tools.rollout: the module's states, targets and CPG as a LogData give the gait
    metrics of the run's log, every settled segment's to the last bit, and the same verdict."""
    out = OUT / f"rollout_{name}"   # the run of the test above
    if not (out / "hexapod.lcmlog").exists():
        result = run(out, "--mode", "lockstep", *args, "--duration", duration, "--quiet")
        assert result.returncode == 0, result.stdout + result.stderr
    config = yaml.safe_load((out / "config.yaml").read_text())
    logged = metrics.gait_metrics(load_log(out), config, settle_s=4)["segments"]
    kwargs = {"gait": args[1]} if args[0] == "--gait" else {"schedule": args[1]}
    data, summary, _ = in_process.run(out / "config.yaml", duration_s=duration, **kwargs)
    rolled = metrics.gait_metrics(data, config, settle_s=4)["segments"]
    assert summary["completed"] and len(rolled) == len(logged) >= 1
    assert rolled == logged
    for a, b in zip(rolled, logged):
        assert metrics.judge_walk(a) == metrics.judge_walk(b)


def test_on_steps_the_rollout_gives_the_terrain_messages_of_the_lockstep_run(tmp_path):
    """HEXAPOD_TERRAIN over LCM (the simulator node, one with each state, its seq and utime) and
    the module's terrain rows (rollout.log_data) are the same, every field bit for bit."""
    config = config_with(tmp_path, {"terrain.kind": "steps"})
    out = OUT / "rollout_steps_terrain"
    result = run(out, "--mode", "lockstep", "--gait", "tripod", "--duration", 3, "--config", config, "--quiet")
    assert result.returncode == 0, result.stdout + result.stderr
    log = load_log(out)
    st, tr = log.state, log.terrain
    assert len(tr) == len(st) and np.array_equal(tr.seq, st.seq) and np.array_equal(tr.utime, st.utime)
    _, first = np.unique(np.asarray(st.t), return_index=True)  # a republished state repeats its t
    data, summary, _ = in_process.run(config, gait="tripod", duration_s=3)
    assert summary["completed"] and len(data.terrain) == len(first) == 301
    for field in ("t", "kind", "height", "normal", "clearance"):
        assert np.array_equal(tr.fields[field][first], data.terrain.fields[field]), field
    assert np.isclose(tr.height, 0.03, atol=1e-9).any(), "the fore feet reached the block's tread"


def test_the_comparison_sees_a_changed_config(tmp_path):
    """The check on a case built to fail: the rollout with one gain changed is compared with the
    shipped config's lock-step run, and differs."""
    out = OUT / "rollout_tripod_changed"
    result = run(out, "--mode", "lockstep", "--gait", "tripod", "--duration", 3, "--quiet")
    assert result.returncode == 0, result.stdout + result.stderr
    changed = config_with(tmp_path, {"joint_control.hip_kd_n_m_s_per_rad": 2.6})
    rolled, _, _ = rollout(tmp_path, "--gait", "tripod", "--duration", 3, "--config", changed)
    assert first_difference(rolled, log_rows(out)) is not None


def test_bad_input_exits_2_with_a_message(tmp_path):
    exe = str(paths.executable("hexapod-rollout"))
    for args, message in ((["--gait", "gallop"], "--gait"), (["--schedule", "0:tripod,x:wave"], "schedule"),
                          (["--duration", "-1"], "--duration"), (["--config", str(tmp_path / "none.yaml")], "none.yaml")):
        r = subprocess.run([exe, *args], capture_output=True, text=True, timeout=60)
        assert r.returncode == 2 and message in r.stderr and "Traceback" not in r.stderr, (args, r.stderr)
