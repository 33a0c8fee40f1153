"""The log tools on a real lock-step run with gait changes: the report's
numbers are the run's own, replay --check reproduces every target bit for bit
and names the first tick of an altered log, and a log cut mid-event is partial
with nothing before the cut lost."""
import json
import shutil
import subprocess
import sys

import pytest

from system_support import OUT, ROOT, load_log, run, run_summary

from hexapod_tools import constants, logread, replay, report


@pytest.fixture(scope="module")
def lockstep_run():
    out = OUT / "log_tools_run"
    result = run(out, "--mode", "lockstep", "--schedule", "0:tripod,3:wave", "--duration", 6, "--quiet")
    assert result.returncode == 0, result.stdout + result.stderr
    return out


def test_report_writes_every_figure_and_the_runs_numbers(lockstep_run, tmp_path):
    summary = report.build_report(lockstep_run / "hexapod.lcmlog", tmp_path)
    for figure in ("gait_diagram.png", "phases.png", "joints.png", "body.png", "ground_force.png", "loop_timing.png"):
        assert (tmp_path / figure).stat().st_size > 10_000, figure
    assert json.loads((tmp_path / "summary.json").read_text()) == json.loads(json.dumps(summary))
    assert (tmp_path / "summary.md").read_text().startswith("# Report")
    ran = run_summary(lockstep_run)["metrics"]
    for key in ("distance_m", "forward_speed_m_s", "lateral_drift_m", "heading_drift_deg", "cost_of_transport"):
        assert summary["metrics"][key] == ran[key], key
    assert [s["gait"] for s in summary["metrics"]["segments"]] == ["tripod", "wave"]


def test_replay_check_reproduces_the_run_bit_for_bit(lockstep_run, capfd):
    assert replay.check_log(lockstep_run / "hexapod.lcmlog") == 0
    assert "identical, bit for bit" in capfd.readouterr().out


def test_replay_check_names_the_first_tick_that_differs(lockstep_run, tmp_path, capfd):
    """One target changed in the last bit of one joint angle."""
    import lcm
    import hexapod
    source = lockstep_run / "hexapod.lcmlog"
    altered = tmp_path / "hexapod.lcmlog"
    shutil.copy(lockstep_run / "config.yaml", tmp_path / "config.yaml")
    shutil.copy(lockstep_run / "run.json", tmp_path / "run.json")
    reader, writer = lcm.EventLog(str(source), "r"), lcm.EventLog(str(altered), "w", overwrite=True)
    target_seq = 250
    for event in reader:
        data = event.data
        if event.channel == constants.JOINT_TARGETS:
            msg = hexapod.joint_targets_t.decode(data)
            if msg.seq == target_seq:
                msg.q = list(msg.q)
                msg.q[5] = float.fromhex(msg.q[5].hex()) + 1e-12
                data = msg.encode()
        writer.write_event(event.timestamp, event.channel, data)
    writer.close()
    capfd.readouterr()
    assert replay.check_log(altered) == 1
    out = capfd.readouterr().out
    assert f"tick seq {target_seq} " in out and "joint 5" in out, out


def test_a_log_cut_mid_event_is_partial_and_keeps_everything_before_the_cut(lockstep_run, tmp_path):
    source = lockstep_run / "hexapod.lcmlog"
    whole = logread.read_log(source, progress=False)
    cut = tmp_path / "cut.lcmlog"
    data = source.read_bytes()
    cut.write_bytes(data[: len(data) * 2 // 3 + 17])
    part = logread.read_log(cut, progress=False)
    assert part.partial and "truncated" in part.error
    n = len(part.state)
    assert 0 < n < len(whole.state)
    assert (part.state.body_pos == whole.state.body_pos[:n]).all()
    result = subprocess.run([sys.executable, "-m", "hexapod_tools", "report", str(cut), "--out", str(tmp_path / "r")],
                            capture_output=True, text=True, env={"PYTHONPATH": str(ROOT / "tools"),
                                                                  "PATH": "/usr/bin:/bin",
                                                                  **{k: v for k, v in __import__("os").environ.items()
                                                                     if k.startswith("HEXAPOD")}})
    assert result.returncode == 0, result.stderr
    assert "partial" in (result.stdout + result.stderr)
    assert "Traceback" not in result.stderr


def test_lcm_spy_decodes_every_project_channel_of_a_run(lockstep_run):
    """lcm-spy's own lookup (lcm.spy.LCMTypeDatabase over the classpath that
    `tools/hexapod spy` uses) finds a type for every message: no '??'."""
    from hexapod_tools import paths, spy
    classpath = f"{paths.build_dir() / 'tests' / 'java'}:{spy.classpath()}"
    result = subprocess.run(["java", "-cp", classpath, "SpyTypeCheck", str(lockstep_run / "hexapod.lcmlog")],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    decoded = dict(line.split() for line in result.stdout.splitlines() if line.startswith("HEXAPOD_"))
    assert decoded == {
        constants.STATE: "hexapod.robot_state_t",
        constants.JOINT_TARGETS: "hexapod.joint_targets_t",
        constants.CPG: "hexapod.cpg_state_t",
        constants.CONTROLLER_STATS: "hexapod.loop_stats_t",
        constants.SIM_STATS: "hexapod.loop_stats_t",
    }
