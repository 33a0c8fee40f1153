"""Steering on the simulator (issue 15, item 1; docs/steering.md): in-process rollouts
(hexapod_tools.rollout, the controller and the simulator with no LCM) of schedules that carry
turn rates, headings and strides. The figures are measured on the simulated robot; none is
copied from an earlier run."""
import math

import numpy as np
import pytest
import yaml

from hexapod_tools import metrics, paths, rollout

import changed_configs
from changed_configs import CHANGED

TRACKING = 0.15       # issue 15: a commanded turn rate within 15 %
HEADING_DEG = 5.0     # a 90 degree turn within 5 degrees
SQUARE_M = 0.15       # a 1 m square returns within 15 cm
BACKWARD = 0.8        # backwards at >= 80 % of the forward design speed
RATES = (0.03, 0.06)  # rad/s, both directions, and zero; the shipped tripod saturates at about 0.11, ripple at 0.09


def walk(gait, schedule, duration_s, config=None):
    data, summary, cfg = rollout.run(config=config, gait=gait, schedule=schedule, duration_s=duration_s)
    assert summary["completed"], summary
    return data, cfg


def heading(data):
    """(t, the body's heading in rad, unwrapped)."""
    _, _, yaw = metrics.quat_to_rpy(np.asarray(data.state.body_quat))
    return np.asarray(data.state.t, dtype=float), np.unwrap(yaw)


def yaw_rate(gait, rate, config=None):
    """The steady yaw rate (a line through the heading from 12 s to 32 s) under a turn-rate
    command from 2 s."""
    data, _ = walk(gait, f"0:{gait},2:turn={rate}", 32.0, config)
    t, h = heading(data)
    w = t >= 12.0
    return float(np.polyfit(t[w], h[w], 1)[0])


def tracking_error(measured, rate):
    """Relative error against a non-zero rate; against zero, the drift over the smallest rate."""
    return abs(measured / rate - 1.0) if rate else abs(measured) / RATES[0]


@pytest.mark.parametrize("gait", ["tripod", "ripple"])
@pytest.mark.parametrize("rate", [0.0, RATES[0], -RATES[0], RATES[1], -RATES[1]])
def test_a_commanded_turn_rate_is_tracked_within_15_percent(gait, rate):
    measured = yaw_rate(gait, rate)
    print(f"{gait}: turn {rate:+.3f} rad/s commanded, {measured:+.4f} measured")
    assert tracking_error(measured, rate) <= TRACKING, (gait, rate, measured)


def test_the_tracking_check_fails_without_the_heading_feedback(tmp_path):
    """The check on a case built to fail: with heading_gain_per_rad 0 the strides stay equal,
    so a commanded turn is not followed and the same check reports it."""
    config = yaml.safe_load(paths.default_config().read_text())
    config["controller"]["steering"]["heading_gain_per_rad"] = 0.0
    path = tmp_path / "no_gain.yaml"
    path.write_text(yaml.safe_dump(config, sort_keys=False))
    measured = yaw_rate("tripod", RATES[1], path)
    assert tracking_error(measured, RATES[1]) > TRACKING, measured


@pytest.mark.parametrize("gait", ["tripod", "ripple"])
def test_a_90_degree_turn_by_heading_ends_within_5_degrees(gait):
    data, _ = walk(gait, f"0:{gait},2:heading=90", 40.0)
    t, h = heading(data)
    last = np.degrees(h[t >= 35.0])
    print(f"{gait}: heading over the last 5 s {last.min():.2f} to {last.max():.2f} deg")
    assert np.all(np.abs(last - 90.0) <= HEADING_DEG), (last.min(), last.max())


# The square: four times a corner (stride 0, turn on the spot to the next heading, 18 s at
# max_turn_rate_rad_s 0.1 rad/s) then a side (stride 1 for `walk_s`); its corners are where each
# corner starts. A side is the walk plus what the turn on the spot moves the body.
SQUARES = {"tripod": 6.8, "ripple": 10.0}  # walk_s for about 1 m sides at each gait's speed


@pytest.mark.parametrize("gait", sorted(SQUARES))
def test_a_square_of_1_m_sides_by_headings_returns_within_15_cm(gait):
    walk_s, turn_s, t0 = SQUARES[gait], 18.0, 3.0
    entries, t = [f"0:{gait}:heading=0"], t0
    for k in range(4):
        entries += [f"{t:g}:stride=0:heading={90 * (k + 1)}", f"{t + turn_s:g}:stride=1"]
        t += turn_s + walk_s
    data, _ = walk(gait, ",".join(entries), t + 0.5)
    st_t = np.asarray(data.state.t)
    corners = np.asarray(data.state.body_pos)[[np.flatnonzero(st_t >= t0 + k * (turn_s + walk_s) - 1e-9)[0]
                                               for k in range(5)], :2]
    sides = np.hypot(*np.diff(corners, axis=0).T)
    miss = float(np.hypot(*(corners[-1] - corners[0])))
    print(f"{gait}: sides {np.round(sides, 3).tolist()} m, back {100 * miss:.1f} cm from the start")
    assert np.all(np.abs(sides - 1.0) <= 0.1), sides
    assert miss <= SQUARE_M, miss


# Walking backwards walks each gait's backward DMPs, trained on the mirrored foot path (the foot
# moving forward in stance) with the backward walk's own lift timing (gait.foot_path.backward),
# and blended from the forward ones as the stride scale passes 0 (docs/steering.md). It is held
# to the forward walking bounds (issue 15: duty, lags; issue 14: touchdowns per cycle), judged
# by the same metrics.judge_walk as forward walking, and to the stance's height and attitude.
BACKWARD_CHECKS = ("duty", "lags", "touchdowns", "height", "attitude")


def backward_walk(gait, config=None):
    data, cfg = walk(gait, f"0:{gait},0.5:stride=-1", 20.0, config)
    _, settled, verdict = metrics.judge_gait(data, cfg, gait, 6.0)  # height, attitude: the whole run
    speed, design = settled["forward_speed_m_s"], settled["design_speed_m_s"]
    checks = {c["name"]: c for c in verdict["checks"]}
    print(f"{gait}: backwards at {speed:+.4f} m/s, design {design:.4f}; "
          + ", ".join(f"{n} {checks[n]['value']:.3f} ({checks[n]['note']})" for n in BACKWARD_CHECKS))
    return speed, design, checks


@pytest.mark.parametrize("gait", ["tripod", "ripple"])
def test_walking_backwards_reaches_80_percent_of_the_design_speed_without_a_fall(gait):
    speed, design, checks = backward_walk(gait)
    assert speed < 0 and -speed >= BACKWARD * design, (speed, design)
    failed = {n: (checks[n]["value"], checks[n]["bound"], checks[n]["note"]) for n in BACKWARD_CHECKS
              if not checks[n]["pass"]}
    assert not failed, failed


def test_the_backward_check_fails_with_the_forward_lift_timing(tmp_path):
    """The check on a case built to fail: the mirrored path with the forward walk's lift timing
    (gait.foot_path.backward set to the forward values, no shift) lands the tripod's hind feet
    nearly unloaded, and they bounce off as the other tripod lifts: the same checks report it."""
    config = yaml.safe_load(paths.default_config().read_text())
    shape = config["gait"]["foot_path"]
    shape["backward"] = {"surface_offset_fraction": shape["surface_offset_fraction"],
                         "lift_ramp_cycle_fraction": shape["lift_ramp_cycle_fraction"],
                         "stance_shift_m": 0.0}
    path = tmp_path / "forward_timing.yaml"
    path.write_text(yaml.safe_dump(config, sort_keys=False))
    _, _, checks = backward_walk("tripod", path)
    assert not checks["touchdowns"]["pass"], checks["touchdowns"]


# Tuned for a range, not a point: the same gain tracks the same rate on other grounds, masses,
# gains and periods, since the differential is fed back from the heading (docs/steering.md).
@pytest.mark.parametrize("change", sorted(CHANGED))
def test_the_turn_rate_is_tracked_beyond_the_shipped_config(tmp_path, change):
    measured = yaw_rate("tripod", RATES[1], changed_configs.write_changed(tmp_path, CHANGED[change]))
    print(f"{change}: turn {RATES[1]} rad/s commanded, {measured:+.4f} measured")
    assert tracking_error(measured, RATES[1]) <= TRACKING, (change, measured)


def test_run_turn_rate_joins_the_schedule_at_its_start():
    from hexapod_tools import run
    assert run.with_turn_rate("", 0.05) == "0:turn=0.05"               # with --gait: a schedule of its own
    assert run.with_turn_rate("0:tripod,8:ripple", -0.02) == "0:tripod:turn=-0.02,8:ripple"
    assert run.with_turn_rate("2:ripple", 0.1) == "0:turn=0.1,2:ripple"
    assert run.with_turn_rate("0:tripod", None) == "0:tripod"
    for schedule, rate in (("0:tripod:heading=90", 0.1), ("0:tripod", float("nan"))):
        with pytest.raises(run.RunFailed):
            run.with_turn_rate(schedule, rate)
