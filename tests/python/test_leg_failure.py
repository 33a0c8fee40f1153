"""Leg failure on the simulator (issue 15, item 4; docs/leg-failure.md): in-process rollouts
(hexapod_tools.rollout, the states of a lock-step run, bit for bit) of schedules that take leg 2
or leg 5 out of service at 5 s, limp or locked, and give it back. The figures are measured on
the simulated robot; none is copied from an earlier run."""
import numpy as np
import pytest

from hexapod_tools import metrics, rollout

import changed_configs

FAIL_AT_S = 5.0
RESTORE_AT_S = 12.0
SPEED_KEPT = 0.5          # issue 15: >= 50 % of the speed before the failure
DRIFT_DEG_PER_M = 5.0     # heading drift under 5 deg/m
LAG_TOL_DEG = 10.0        # the commanded gait's Table 4.1 lags, as the walking tests judge them
CYCLES_TO_RECOVER = 2     # after the restore


def walk(gait, schedule, duration_s):
    data, summary, config = rollout.run(gait=gait, schedule=schedule, duration_s=duration_s)
    assert summary["completed"], summary
    return data, summary, config


def track(data):
    """(t, x, y, heading unwrapped) of the body."""
    st = data.state
    t = np.asarray(st.t, dtype=float)
    pos = np.asarray(st.body_pos, dtype=float)
    _, _, yaw = metrics.quat_to_rpy(np.asarray(st.body_quat))
    return t, pos[:, 0], pos[:, 1], np.unwrap(yaw)


def speed_between(t, x, y, t0, t1):
    k = (t >= t0) & (t <= t1)
    return float(np.hypot(x[k][-1] - x[k][0], y[k][-1] - y[k][0]) / (t[k][-1] - t[k][0]))


def after_failure(data, period):
    """(speed before the failure, speed on five legs, heading drift in deg/m on five legs): the
    speed before over the two cycles up to it, on five legs from two cycles after it (the
    blend to the five-leg gait is one cycle) to the run's end, the drift from the failure on."""
    t, x, y, h = track(data)
    before = speed_between(t, x, y, FAIL_AT_S - 2 * period, FAIL_AT_S)
    on_five = speed_between(t, x, y, FAIL_AT_S + 2 * period, t[-1])
    k = t >= FAIL_AT_S
    distance = float(np.hypot(x[k][-1] - x[k][0], y[k][-1] - y[k][0]))
    drift = float(np.degrees(np.max(np.abs(h[k] - h[k][0])))) / distance
    return before, on_five, drift


@pytest.mark.parametrize("mode", ["limp", "lock"])
@pytest.mark.parametrize("leg", [2, 5])
@pytest.mark.parametrize("gait", ["tripod", "ripple"])
def test_five_legs_keep_half_the_speed_and_the_heading_without_a_fall(gait, leg, mode):
    data, summary, config = walk(gait, f"0:{gait},{FAIL_AT_S:g}:{mode}={leg}", 20.0)
    period = config["gait"]["period_s"]
    before, on_five, drift = after_failure(data, period)
    m = metrics.gait_metrics(data, config)
    print(f"{gait}, leg {leg} {mode} at {FAIL_AT_S:g} s: {before:.3f} -> {on_five:.3f} m/s "
          f"({on_five / before:.2f}), heading drift {drift:.2f} deg/m, fell {summary['fell']}, "
          f"lowest body height {m['body_height_m']['min']:.3f} m, "
          f"roll {m['roll_deg']['max_abs']:.1f} deg, pitch {m['pitch_deg']['max_abs']:.1f} deg (max |.|)")
    # A fall is the body or any leg link on the ground (the failed leg's too: counted conservatively).
    assert not summary["fell"], summary["falls"]
    assert on_five >= SPEED_KEPT * before, (before, on_five)
    assert drift < DRIFT_DEG_PER_M, drift


def lags_after(data, config, gait, t0):
    """The walking bound's touchdown lags from t0 to the run's end (metrics.gait_metrics: each
    leg's circular mean lag against leg 1 over its step touchdowns, against Table 4.1)."""
    (segment,) = metrics.gait_metrics(data, config, t_start=t0)["segments"]
    assert segment["gait"] == gait, segment["gait"]
    return segment["phase_lag_deg"]


@pytest.mark.parametrize("mode", ["limp", "lock"])
@pytest.mark.parametrize("leg", [2, 5])
@pytest.mark.parametrize("gait", ["tripod", "ripple"])
def test_a_restored_leg_walks_the_commanded_lags_again_within_two_cycles(gait, leg, mode):
    data, _, config = walk(gait, f"0:{gait},{FAIL_AT_S:g}:{mode}={leg},{RESTORE_AT_S:g}:restore={leg}", 20.0)
    judged_from = RESTORE_AT_S + CYCLES_TO_RECOVER * config["gait"]["period_s"]
    lags = lags_after(data, config, gait, judged_from)
    print(f"{gait}, leg {leg} {mode}, restored at {RESTORE_AT_S:g} s: from {judged_from:g} s the touchdown lags "
          f"{np.round(lags['touchdown'], 1)} deg against {lags['expected']}, worst error "
          f"{lags['touchdown_max_error']:.1f} deg over {lags['cycles']} cycles")
    assert lags["cycles"] >= 4
    assert lags["touchdown_max_error"] <= LAG_TOL_DEG, lags


@pytest.mark.parametrize("gait", ["tripod", "ripple"])
def test_the_lag_check_fails_while_the_leg_is_still_out(gait):
    """The check above can fail: judged the same way with the leg never restored, the five-leg
    gait's touchdowns miss the commanded gait's lags."""
    data, _, config = walk(gait, f"0:{gait},{FAIL_AT_S:g}:limp=2", 20.0)
    judged_from = RESTORE_AT_S + CYCLES_TO_RECOVER * config["gait"]["period_s"]
    lags = lags_after(data, config, gait, judged_from)
    assert lags["touchdown_max_error"] > LAG_TOL_DEG, lags



# Beyond the shipped config, one value at a time (docs/leg-failure.md, "Beyond the shipped
# config"): none falls, which is asserted; the speed, the drift and the restored lags are
# printed, since some of them miss their bounds there (a finding, reported in the docs).
CHANGED = dict(changed_configs.CHANGED, **{"period 0.7 s": {"gait": {"period_s": 0.7}}})


@pytest.mark.parametrize("change", list(CHANGED))
def test_five_legs_beyond_the_shipped_config_do_not_fall(tmp_path, change):
    config = changed_configs.write_changed(tmp_path, CHANGED[change])
    for gait in ("tripod", "ripple"):
        for mode in ("limp", "lock"):
            data, summary, cfg = rollout.run(config=config, gait=gait, duration_s=20.0,
                                             schedule=f"0:{gait},{FAIL_AT_S:g}:{mode}=2,{RESTORE_AT_S:g}:restore=2")
            assert summary["completed"], summary
            period = cfg["gait"]["period_s"]
            t, x, y, h = track(data)
            before = speed_between(t, x, y, FAIL_AT_S - 2 * period, FAIL_AT_S)
            on_five = speed_between(t, x, y, FAIL_AT_S + 2 * period, RESTORE_AT_S)
            k = (t >= FAIL_AT_S) & (t <= RESTORE_AT_S)
            drift = float(np.degrees(np.max(np.abs(h[k] - h[k][0])))) / float(
                np.hypot(x[k][-1] - x[k][0], y[k][-1] - y[k][0]))
            lags = lags_after(data, cfg, gait, RESTORE_AT_S + CYCLES_TO_RECOVER * period)
            print(f"{change}, {gait}, leg 2 {mode}: speed kept {on_five / before:.2f}, drift {drift:.2f} deg/m, "
                  f"fell {summary['fell']}, restored lag error {lags['touchdown_max_error']:.1f} deg")
            assert not summary["fell"], (gait, mode, summary["falls"])
