"""The report's numbers against answers known from how the synthetic log was made.

Every expected value below is computed here from synthetic.Params (the robot the
log describes), never by hexapod_tools.metrics, which makes the report's numbers:
comparing the report with metrics.gait_metrics would only show that the report
calls it. Tolerances are docs/tools.md's, as in test_metrics.py.
"""
import math

import numpy as np
import pytest

import synthetic
from hexapod_tools import constants, report

SCHEDULE = [(0.0, "tripod"), (4.0, "ripple")]
DURATION_S = 8.0
# State seqs left out of the log, which the report must count missing; between
# touchdowns and lift-offs (at t = k / 4 - 0.003 s here), so that the contact
# edges, and the lags and periods, are still placed exactly.
DROPPED = (110, 111, 560)
STATS_EVERY_S = 1.0         # synthetic.write_log writes one stats message per channel a second


def lag_error(a, b):
    d = (np.asarray(a, dtype=float) - np.asarray(b, dtype=float) + 180.0) % 360.0 - 180.0
    return float(np.max(np.abs(d)))


@pytest.fixture(scope="module")
def reported(tmp_path_factory):
    d = tmp_path_factory.mktemp("run")
    p = synthetic.Params(schedule=SCHEDULE, duration_s=DURATION_S, drop_state_seqs=DROPPED)
    synthetic.write_log(d / "hexapod.lcmlog", p)
    summary = report.build_report(d / "hexapod.lcmlog", tmp_path_factory.mktemp("report"))
    return d, p, summary


def test_whole_run_motion_is_the_synthetic_robots(reported):
    _, p, summary = reported
    m = summary["metrics"]
    dx, dy = p.speed_m_s * DURATION_S, p.lateral_m_s * DURATION_S
    assert m["gaits"] == ["tripod", "ripple"] and m["gait"] is None
    assert m["duration_s"] == pytest.approx(DURATION_S)
    assert m["forward_speed_m_s"] == pytest.approx(p.speed_m_s, rel=1e-9)
    assert m["distance_m"] == pytest.approx(math.hypot(dx, dy), rel=1e-9)
    assert m["lateral_drift_m"] == pytest.approx(dy, abs=1e-9)
    assert m["heading_drift_deg"] == pytest.approx(p.yaw_rate_deg_s * DURATION_S, abs=1e-6)
    h = m["body_height_m"]
    assert h["min"] == pytest.approx(p.height_m - p.height_amp_m, abs=1e-9)
    assert h["max"] == pytest.approx(p.height_m + p.height_amp_m, abs=1e-9)
    assert h["mean"] == pytest.approx(p.height_m, abs=1e-4)
    assert m["roll_deg"]["max"] == pytest.approx(p.roll_amp_deg, abs=1e-6)
    assert m["roll_deg"]["min"] == pytest.approx(-p.roll_amp_deg, abs=1e-6)
    assert m["pitch_deg"]["max"] == pytest.approx(p.pitch_mean_deg + p.pitch_amp_deg, abs=1e-6)
    assert m["pitch_deg"]["min"] == pytest.approx(p.pitch_mean_deg - p.pitch_amp_deg, abs=1e-6)
    # |tau qd| is tau_n_m * qd_rad_s on each of the 12 joints at every sample.
    power = 12 * p.tau_n_m * p.qd_rad_s
    mass = 2.0 + 6 * (0.5 + 0.5)   # Table 2.1: body, six thighs and shanks
    assert m["mass_kg"] == mass
    assert m["mean_mech_power_w"] == pytest.approx(power, rel=1e-9)
    assert m["cost_of_transport"] == pytest.approx(power / (mass * 9.81 * math.hypot(dx, dy) / DURATION_S), rel=1e-6)


@pytest.mark.parametrize("k", [0, 1])
def test_each_segment_has_its_gaits_duty_factor_lags_period_and_design_speed(reported, k):
    _, p, summary = reported
    start, gait = SCHEDULE[k]
    end = SCHEDULE[k + 1][0] if k + 1 < len(SCHEDULE) else DURATION_S
    s = summary["metrics"]["segments"][k]
    assert s["gait"] == gait
    assert s["t_start_s"] == pytest.approx(start) and s["t_end_s"] == pytest.approx(end)
    assert s["duty_factor"]["per_leg"] == pytest.approx([p.duty[gait]] * 6, abs=0.01)
    assert lag_error(s["phase_lag_deg"]["touchdown"], synthetic.LAGS_DEG[gait]) < 1.0
    assert lag_error(s["phase_lag_deg"]["cpg"], synthetic.LAGS_DEG[gait]) < 1.0
    assert s["period_s"]["touchdown"] == pytest.approx(p.period_s[gait], abs=0.01)
    assert s["period_s"]["cpg"] == pytest.approx(p.period_s[gait], rel=1e-9)
    assert s["design_speed_m_s"] == pytest.approx(2 * p.stride_a_m / (p.duty[gait] * p.period_s[gait]), rel=1e-9)
    # Within a segment the feet slip at slip_m_s whenever two samples in a row are in stance
    # (the feet jump where the next gait starts its phases afresh: that is between segments).
    assert s["foot_slip_m_s"]["mean"] == pytest.approx(p.slip_m_s, rel=1e-6)
    assert s["foot_slip_m_s"]["max"] == pytest.approx(p.slip_m_s, rel=1e-6)


def test_channel_counts_and_loop_timing_are_the_logs(reported):
    d, p, summary = reported
    assert summary["config"] == str(d / "config.yaml")
    steps = int(round(DURATION_S / p.dt_s)) + 1
    windows = int(round(DURATION_S / STATS_EVERY_S))
    state = summary["channels"][constants.STATE]
    assert state["count"] == steps - len(DROPPED)
    assert (state["first"], state["last"]) == (0, steps - 1)
    assert state["missing"] == len(DROPPED)
    assert state["gaps"] == [[109, 112], [559, 561]]
    for name in (constants.JOINT_TARGETS, constants.CPG):
        assert summary["channels"][name]["count"] == steps and summary["channels"][name]["missing"] == 0, name
    for name in (constants.GAIT_COMMAND, constants.GAIT_COMMAND_V2, constants.LEG_COMMAND):  # one of each per gait change
        assert summary["channels"][name]["count"] == len(SCHEDULE), name
    assert summary["channels"]["SOMETHING_ELSE"] == {"count": p.unknown_events, "unknown": True}
    terrain = summary["channels"][constants.TERRAIN]  # one with each state the log holds
    assert terrain["count"] == steps - len(DROPPED) and terrain["gaps"] == state["gaps"]
    assert summary["events"] == (2 * (steps - len(DROPPED)) + 2 * steps + 3 * len(SCHEDULE) + 2 * windows
                                 + p.unknown_events)
    # synthetic.write_log's stats: window j (0, 1, ...) has 1 / dt cycles, j % 2 overruns,
    # wake p99 60 + j us and max 90 + 2 j us, compute p99 80 + 0.5 j us and max 120 us.
    last = windows - 1
    for name in ("controller", "simulator"):
        t = summary["loop_timing"][name]
        assert t["messages"] == windows
        assert t["period_us"] == pytest.approx(1e6 * p.dt_s)
        assert t["cycles"] == windows * int(round(1 / p.dt_s))
        assert t["overruns"] == sum(j % 2 for j in range(windows))
        assert t["overrun_fraction"] == pytest.approx(t["overruns"] / t["cycles"])
        assert t["missed_cycles"] == 0
        assert t["wake_latency_p99_us_max"] == pytest.approx(60.0 + last)
        assert t["wake_latency_max_us"] == pytest.approx(90.0 + 2 * last)
        assert t["compute_p99_us_max"] == pytest.approx(80.0 + 0.5 * last)
        assert t["compute_max_us"] == pytest.approx(120.0)
        assert t["rejected_messages"] == 0 and t["wrong_type_messages"] == 0


def test_a_window_report_measures_only_the_window(reported, tmp_path):
    d, p, _ = reported
    summary = report.build_report(d / "hexapod.lcmlog", tmp_path, t_start=2.0, t_end=6.0)
    m = summary["metrics"]
    assert m["duration_s"] == pytest.approx(4.0)
    assert m["distance_m"] == pytest.approx(math.hypot(4.0 * p.speed_m_s, 4.0 * p.lateral_m_s), rel=1e-9)
    assert m["heading_drift_deg"] == pytest.approx(4.0 * p.yaw_rate_deg_s, abs=1e-6)
    assert [(s["gait"], s["t_start_s"], s["t_end_s"]) for s in m["segments"]] == [
        ("tripod", pytest.approx(2.0), pytest.approx(4.0)), ("ripple", pytest.approx(4.0), pytest.approx(6.0))]


# ---------------------------------------------------------------- every touchdown counts (issue 14)

def _red_pixels(png):
    import matplotlib.image as mpimg
    img = mpimg.imread(png)[:, :, :3]
    return int(np.count_nonzero((img[:, :, 0] > 0.9) & (img[:, :, 1] < 0.2) & (img[:, :, 2] < 0.2)))


@pytest.fixture(scope="module")
def bounced(tmp_path_factory):
    # Ripple with leg 3 losing contact for 20 ms mid-stance and leg 5 touching down for 20 ms
    # mid-swing, every cycle.
    d = tmp_path_factory.mktemp("bounced")
    p = synthetic.Params(dropout_legs=(2,), swing_touch_legs=(4,))
    truth = synthetic.write_log(d / "hexapod.lcmlog", p)
    out = tmp_path_factory.mktemp("bounced_report")
    return p, truth, report.build_report(d / "hexapod.lcmlog", out), out


def test_the_summary_lists_touchdowns_per_cycle_and_chatter_per_leg(bounced):
    p, truth, summary, out = bounced
    (s,) = summary["metrics"]["segments"]
    assert s["touchdowns"]["per_cycle"] == pytest.approx(truth.touchdowns_per_cycle)
    assert [n > 0 for n in s["chatter"]["per_leg"]] == [False, False, True, False, True, False]
    md = (out / "summary.md").read_text()
    row = next(line for line in md.splitlines() if line.startswith("| touchdowns per cycle per leg |"))
    assert row == "| touchdowns per cycle per leg | 1.00, 1.00, 2.00, 1.00, 2.00, 1.00 |"
    verdict = next(line for line in md.splitlines() if line.startswith("| walking bounds"))
    assert "touchdowns 2 (bound 1.05)" in verdict


def test_the_gait_diagram_marks_chatter_in_red_and_a_clean_walk_has_none(bounced, tmp_path):
    _, _, _, out = bounced
    synthetic.write_log(tmp_path / "clean" / "hexapod.lcmlog", synthetic.Params())
    summary = report.build_report(tmp_path / "clean" / "hexapod.lcmlog", tmp_path / "clean_report")
    assert summary["metrics"]["chatter"]["total"] == 0
    assert _red_pixels(out / "gait_diagram.png") > 200
    assert _red_pixels(tmp_path / "clean_report" / "gait_diagram.png") == 0
