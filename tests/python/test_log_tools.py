"""report, export, replay and animate on synthetic logs; their command lines' exit codes."""
import csv
import json
import os
import stat
import subprocess
import sys
from pathlib import Path

import lcm
import numpy as np
import pytest
import yaml
from PIL import Image

import synthetic
from hexapod_tools import animate, constants, export, logread, replay, report

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("run")
    truth = synthetic.write_log(d / "hexapod.lcmlog", synthetic.Params(
        schedule=[(0.0, "tripod"), (4.0, "ripple")], duration_s=8.0))
    return d, truth


@pytest.fixture(scope="module")
def reported(run_dir, tmp_path_factory):
    d, _ = run_dir
    out = tmp_path_factory.mktemp("report")
    return out, report.build_report(d / "hexapod.lcmlog", out)


def tool(*args, env=None):
    """Runs `python -m hexapod_tools ARGS` as tools/hexapod does."""
    full_env = dict(os.environ, PYTHONPATH=str(ROOT / "tools"), **(env or {}))
    return subprocess.run([sys.executable, "-m", "hexapod_tools", *map(str, args)],
                          capture_output=True, text=True, env=full_env, timeout=120)


# ---------------------------------------------------------------- report

def test_report_writes_every_figure_and_both_summaries(reported):
    out, summary = reported
    for name in report.FIGURES:
        png = out / name
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
        assert Image.open(png).size[0] >= 600
    assert json.loads((out / "summary.json").read_text()) == json.loads(json.dumps(summary))
    md = (out / "summary.md").read_text()
    for name in report.FIGURES:
        assert f"]({name})" in md


def test_summary_md_shows_measured_and_thesis_values_per_segment(reported):
    out, _ = reported
    md = (out / "summary.md").read_text()
    assert "| tripod 0.0-4.0 s | ripple 4.0-8.0 s |" in md
    assert "| lags, touchdowns (deg) | 0, 180, 0, 180, 0, 180 | 0, 90, 180, 180, 270, 0 |" in md
    assert "| duty factor expected | 0.500 | 0.750 |" in md


def test_report_is_deterministic(run_dir, reported, tmp_path):
    d, _ = run_dir
    first, _ = reported
    report.build_report(d / "hexapod.lcmlog", tmp_path)
    for name in ["summary.json", "summary.md", *report.FIGURES]:
        assert (tmp_path / name).read_bytes() == (first / name).read_bytes(), name


def test_report_of_a_truncated_log_says_partial_and_uses_what_was_read(run_dir, tmp_path):
    d, _ = run_dir
    size = (d / "hexapod.lcmlog").stat().st_size
    cut = tmp_path / "cut" / "hexapod.lcmlog"
    cut.parent.mkdir()
    synthetic.copy_truncated(d / "hexapod.lcmlog", cut, size // 2 + 11)
    result = tool("report", cut, "--out", tmp_path / "rep")
    assert result.returncode == 0, result.stderr
    assert "warning: the log is partial (truncated after event" in result.stdout
    summary = json.loads((tmp_path / "rep" / "summary.json").read_text())
    assert summary["partial"] and summary["error"].startswith("truncated after event")
    assert 3.5 < summary["metrics"]["t_end_s"] < 4.5
    assert "Traceback" not in result.stderr


def test_report_command_errors_are_messages_with_exit_1_and_bad_arguments_exit_2(tmp_path):
    missing = tool("report", tmp_path / "nope.lcmlog")
    assert missing.returncode == 1
    assert "report: error:" in missing.stderr and "no such log" in missing.stderr
    assert "Traceback" not in missing.stderr
    bad = tool("report")
    assert bad.returncode == 2
    bad_number = tool("report", tmp_path / "x", "--start", "soon")
    assert bad_number.returncode == 2


# ---------------------------------------------------------------- export

def test_export_csv_round_trips_every_value_with_units_in_the_column_names(run_dir, tmp_path):
    d, _ = run_dir
    data = logread.read_log(d, progress=False)
    written = export.export_log(d, tmp_path / "csv", "csv", data=data)
    assert {p.name for p in written} == {f"{name}.csv" for name in data.channels}
    with open(tmp_path / "csv" / "HEXAPOD_STATE.csv") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    for col in ("log_utime_us", "utime_us", "seq", "t_s", "body_pos_x_m", "body_quat_w", "body_vel_y_m_per_s",
                "body_omega_z_rad_per_s", "q_3_rad", "qd_11_rad_per_s", "tau_0_N_m", "foot_pos_2_z_m",
                "grf_5_x_N", "contact_4"):
        assert col in header, col
    assert len(header) == 1 + 3 + 3 + 4 + 3 + 3 + 36 + 18 + 18 + 6
    assert len(body) == len(data.state)
    col = {name: i for i, name in enumerate(header)}
    values = np.array([[float(r[col["foot_pos_2_z_m"]]), float(r[col["q_3_rad"]]), float(r[col["t_s"]])]
                       for r in body])
    assert np.array_equal(values[:, 0], data.state.foot_pos[:, 2, 2])      # exact: floats round-trip
    assert np.array_equal(values[:, 1], data.state.q[:, 3])
    assert np.array_equal(values[:, 2], data.state.t)
    assert [r[col["contact_4"]] for r in body[:3]] == ["1" if c else "0" for c in data.state.contact[:3, 4]]
    with open(tmp_path / "csv" / "HEXAPOD_GAIT_COMMAND.csv") as f:
        commands = list(csv.DictReader(f))
    assert [c["gait"] for c in commands] == ["tripod", "ripple"]
    assert "period_s" in commands[0] and "transition_s" in commands[0]     # no "_s_s"


def test_export_npz_holds_one_table_per_channel(run_dir, tmp_path):
    d, _ = run_dir
    data = logread.read_log(d, progress=False)
    (path,) = export.export_log(d, tmp_path / "x.npz", "npz", data=data)
    with np.load(path) as z:
        assert set(z.files) == set(data.channels)
        st = z[constants.STATE]
        assert np.array_equal(st["grf_3_z_N"], data.state.grf[:, 3, 2])
        assert np.array_equal(st["phase_0_rad"] if "phase_0_rad" in st.dtype.names else z[constants.CPG]["phase_0_rad"],
                              data.cpg.phase[:, 0])
        assert list(z[constants.GAIT_COMMAND]["gait"]) == ["tripod", "ripple"]
        assert z[constants.SIM_STATS]["wake_latency_p99_ns"].dtype == np.int64


def test_export_channel_filter_and_command_line(run_dir, tmp_path):
    d, _ = run_dir
    result = tool("export", d, "--format", "csv", "--out", tmp_path / "o", "--channels", "HEXAPOD_(STATE|CPG)",
                  "--progress", "always")
    assert result.returncode == 0, result.stderr
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == ["HEXAPOD_CPG.csv", "HEXAPOD_STATE.csv"]
    assert "export csv" in result.stderr and "100.0%" in result.stderr      # the progress bar
    assert tool("export", d, "--format", "xlsx").returncode == 2


# ---------------------------------------------------------------- replay

def drain(lc):
    while lc.handle_timeout(0) > 0:
        pass


def test_replay_publishes_every_event_in_order_onto_the_given_lcm(run_dir):
    d, _ = run_dir
    lc = lcm.LCM("memq://")
    got = []
    lc.subscribe(".*", lambda channel, data: got.append((channel, data)))
    counts, reader = replay.publish_log(d, lc, speed=0)
    drain(lc)
    logged = [(ev.channel, ev.data) for ev in logread.EventReader(d / "hexapod.lcmlog")]
    assert got == logged
    assert counts[constants.STATE] == 801 and counts["SOMETHING_ELSE"] == 3
    assert not reader.partial


def test_replay_filters_channels_by_a_whole_name_regex(run_dir):
    d, _ = run_dir
    lc = lcm.LCM("memq://")
    got = []
    lc.subscribe(".*", lambda channel, data: got.append(channel))
    counts, _ = replay.publish_log(d, lc, speed=0, channels="HEXAPOD_STATE|HEXAPOD_CPG")
    drain(lc)
    assert set(got) == {constants.STATE, constants.CPG} and len(got) == 2 * 801
    counts, _ = replay.publish_log(d, lc, speed=0, channels="HEXAPOD_STAT")     # a prefix is not a match
    assert counts == {}


def test_replay_paces_by_the_log_timestamps_divided_by_speed(run_dir):
    d, _ = run_dir
    now = [0.0]
    publish_times = []

    class Recorder:
        def publish(self, channel, data):
            publish_times.append(now[0])

    def sleep(s):
        now[0] += s

    replay.publish_log(d, Recorder(), speed=4.0, channels=constants.STATE, sleep=sleep, clock=lambda: now[0])
    assert publish_times[-1] == pytest.approx(8.0 / 4.0, abs=1e-6)
    assert np.diff(publish_times) == pytest.approx(np.full(800, 0.01 / 4.0), abs=1e-6)


def test_replay_check_reports_a_controller_without_the_flag_clearly(tmp_path, run_dir):
    d, _ = run_dir
    fake = tmp_path / "bin" / "hexapod-controller"
    fake.parent.mkdir()
    fake.write_text("#!/bin/sh\necho 'usage: hexapod-controller [--mode M]'\n")
    fake.chmod(fake.stat().st_mode | stat.S_IEXEC)
    result = tool("replay", d, "--check", env={"HEXAPOD_BUILD_DIR": str(tmp_path)})
    assert result.returncode == 1
    assert "has no --check-log option" in result.stderr and "Traceback" not in result.stderr


def test_replay_check_passes_the_controllers_verdict_and_exit_code_on(tmp_path, run_dir):
    d, _ = run_dir
    fake = tmp_path / "bin" / "hexapod-controller"
    fake.parent.mkdir()
    fake.write_text('#!/bin/sh\nif [ "$1" = --help ]; then echo "  --check-log LOG"; exit 0; fi\n'
                    'echo "args: $*"; echo "targets differ first at tick 42"; exit 1\n')
    fake.chmod(fake.stat().st_mode | stat.S_IEXEC)
    result = tool("replay", d, "--check", env={"HEXAPOD_BUILD_DIR": str(tmp_path)})
    assert result.returncode == 1
    assert "targets differ first at tick 42" in result.stdout
    assert f"args: --check-log {d / 'hexapod.lcmlog'} --config {d / 'config.yaml'}" in result.stdout


def test_replay_check_without_a_built_controller_is_a_message(tmp_path, run_dir):
    d, _ = run_dir
    result = tool("replay", d, "--check", env={"HEXAPOD_BUILD_DIR": str(tmp_path / "empty")})
    assert result.returncode == 1 and "hexapod-controller is not built" in result.stderr


# ---------------------------------------------------------------- animate

def test_animate_writes_a_gif_with_the_expected_frame_count(run_dir, tmp_path):
    d, _ = run_dir
    out = tmp_path / "walk.gif"
    n = animate.animate(d, out, fps=10, start=4.0, end=4.5, every=10)
    assert n == 6                                   # states at 4.0, 4.1, ..., 4.5
    gif = Image.open(out)
    assert gif.format == "GIF" and gif.n_frames == 6


def test_animate_frame_selection_defaults_to_real_time():
    t = np.arange(0, 2.0001, 0.01)
    assert len(animate.frame_indices(t, fps=20)) == 41            # every 5th state at 100 Hz
    assert list(animate.frame_indices(t, 1.0, 1.05, every=1)) == [100, 101, 102, 103, 104, 105]


def test_animate_legs_follow_the_kinematics_convention():
    g = animate.Geometry(logread.load_config(config=ROOT / "config" / "hexapod.yaml"))
    pts = g.leg_points(np.zeros(12))
    assert pts[0, 2] == pytest.approx(g.hips[0] + [0, 0, -0.30])   # straight down
    pts = g.leg_points(np.array([0.5, 0.0] * 6))
    assert pts[0, 2, 0] > g.hips[0, 0]                               # positive hip swings the foot forward


def test_animate_turns_a_slopes_frame_into_the_world(run_dir, tmp_path):
    """On a slope the states are in the slope's frame (docs/terrain.md): its x axis rises by the
    pitch, its y axis by the roll, gravity in it is the rotation's transpose of the world's, and
    a log drawn with such a config still animates."""
    flat = logread.load_config(config=ROOT / "config" / "hexapod.yaml")
    assert np.array_equal(animate.slope_to_world(flat), np.eye(3))
    sloped = dict(flat, terrain={"kind": "slope", "slope_pitch_deg": 10.0, "slope_roll_deg": 5.0})
    S = animate.slope_to_world(sloped)
    assert S @ S.T == pytest.approx(np.eye(3))
    assert (S @ [1, 0, 0])[2] == pytest.approx(np.sin(np.radians(10.0)))      # up the slope along +x
    assert (S @ [0, 1, 0])[2] == pytest.approx(np.cos(np.radians(10.0)) * np.sin(np.radians(5.0)))
    g = S.T @ [0, 0, -9.81]   # the simulator's gravity on this slope (sim_model.cpp)
    assert g == pytest.approx([-9.81 * np.sin(np.radians(10.0)),
                               -9.81 * np.cos(np.radians(10.0)) * np.sin(np.radians(5.0)),
                               -9.81 * np.cos(np.radians(10.0)) * np.cos(np.radians(5.0))])
    d, _ = run_dir
    config = tmp_path / "sloped.yaml"
    config.write_text(yaml.safe_dump(sloped))
    assert animate.animate(d, tmp_path / "slope.gif", fps=10, start=4.0, end=4.2, every=10, config_path=config) == 3


def test_animate_rejects_an_unknown_extension_with_a_message(run_dir, tmp_path):
    d, _ = run_dir
    result = tool("animate", d, "--out", tmp_path / "walk.avi")
    assert result.returncode == 1 and "must end in .gif or .mp4" in result.stderr


def test_animate_writes_an_mp4_when_ffmpeg_is_installed(run_dir, tmp_path):
    from matplotlib import animation as mpl_animation
    if not mpl_animation.writers.is_available("ffmpeg"):
        pytest.skip("ffmpeg is not installed")
    out = tmp_path / "walk.mp4"
    assert animate.animate(run_dir[0], out, start=1.0, end=1.2, every=10) == 3
    assert out.read_bytes()[4:8] == b"ftyp"


# ---------------------------------------------------------------- files that are not logs

def fake_controller(directory, marker):
    """A hexapod-controller that leaves `marker` behind if anything starts it."""
    fake = directory / "bin" / "hexapod-controller"
    fake.parent.mkdir(parents=True)
    fake.write_text(f'#!/bin/sh\necho "$*" >> {marker}\n'
                    'if [ "$1" = --help ]; then echo "  --check-log LOG"; exit 0; fi\necho "check: OK"; exit 0\n')
    fake.chmod(fake.stat().st_mode | stat.S_IEXEC)
    return directory


# Each tool's command line, with what it would write; the log goes first.
LOG_TOOLS = {
    "report": lambda log, out: (["report", log, "--out", out / "rep"], out / "rep" / "summary.json"),
    "export": lambda log, out: (["export", log, "--format", "npz", "--out", out / "x.npz"], out / "x.npz"),
    "animate": lambda log, out: (["animate", log, "--out", out / "x.gif", "--start", "1", "--end", "1.2",
                                  "--every", "10"], out / "x.gif"),
    "replay": lambda log, out: (["replay", log, "--lcm-url", "memq://", "--speed", "0"], None),
    "replay --check": lambda log, out: (["replay", log, "--check"], out / "controller-started"),
}


@pytest.fixture(scope="module")
def not_logs(run_dir, tmp_path_factory):
    """{name: (file, what its message must contain)}."""
    d = tmp_path_factory.mktemp("not-logs")
    valid = (run_dir[0] / "hexapod.lcmlog").read_bytes()
    files = {
        "random 3 kB": (np.random.default_rng(13).bytes(3072), "holds no LCM events"),
        "empty": (b"", "holds no LCM events"),
        "text": (b"tripod 10 s, ripple 10 s: walked 2.1 m\n" * 80, "holds no LCM events"),
        "log, then garbage": (valid + np.random.default_rng(8).bytes(3072), None),
    }
    out = {}
    for name, (raw, expect) in files.items():
        path = d / (name.replace(" ", "-").replace(",", "") + ".lcmlog")
        path.write_bytes(raw)
        if name == "log, then garbage":
            expect = f"from byte {len(valid)} of {len(raw)} on: the LCM framing breaks"
        out[name] = (path, expect)
    return out


@pytest.mark.parametrize("what", ["random 3 kB", "empty", "text", "log, then garbage"])
@pytest.mark.parametrize("name", LOG_TOOLS)
def test_every_log_tool_refuses_a_file_that_is_not_an_lcm_log_with_exit_2(not_logs, tmp_path, name, what):
    path, expect = not_logs[what]
    args, written = LOG_TOOLS[name](path, tmp_path)
    result = tool(*args, env={"HEXAPOD_BUILD_DIR": str(fake_controller(tmp_path, tmp_path / "controller-started"))}
                  if name == "replay --check" else None)
    assert result.returncode == 2, result.stdout + result.stderr
    assert f"{name.split()[0]}: error: {path}" in result.stderr and expect in result.stderr, result.stderr
    assert "Traceback" not in result.stderr
    assert written is None or not written.exists()        # refused before any output (or the controller)


@pytest.mark.parametrize("name", ["report", "export", "animate", "replay"])
def test_every_log_tool_still_uses_a_log_cut_short_and_says_so(run_dir, tmp_path, name):
    d, _ = run_dir
    cut = synthetic.copy_truncated(d / "hexapod.lcmlog", tmp_path / "cut.lcmlog",
                                   (d / "hexapod.lcmlog").stat().st_size // 2 + 11)
    args, written = LOG_TOOLS[name](cut, tmp_path)
    result = tool(*args)
    assert result.returncode == 0, result.stderr
    assert "the log is partial (truncated after event" in result.stdout + result.stderr
    assert written is None or written.exists()


def test_replay_publishes_nothing_of_a_log_that_turns_to_garbage(run_dir, tmp_path):
    d, _ = run_dir
    bad = tmp_path / "bad.lcmlog"
    bad.write_bytes((d / "hexapod.lcmlog").read_bytes() + b"not an event\n" * 10)
    published = []

    class Recorder:
        def publish(self, channel, data):
            published.append(channel)

    with pytest.raises(logread.NotALogError, match="framing breaks"):
        replay.publish_log(bad, Recorder(), speed=0)
    assert published == []
