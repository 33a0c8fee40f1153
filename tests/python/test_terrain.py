"""Slopes (issue 15, item 3; docs/terrain.md): in-process rollouts (the states of a lock-step
run, bit for bit) on `terrain.kind: slope`. The simulator works in the slope's own frame, so
heights, roll and pitch in the states are relative to the slope, and +x is uphill for a positive
pitch. The figures are measured on the simulated robot; none is copied from an earlier run."""
import numpy as np
import pytest

from hexapod_tools import metrics, rollout

import changed_configs

SLOPE_DEG = 10.0
ATTITUDE_DEG = 10.0   # issue 15: roll and pitch relative to the slope under 10 degrees
SETTLED_S = 2.0       # the amplitude ramps in over gait.transition_s (1 s) from the standing pose


def on_slope(tmp_path, pitch_deg, mu):
    return changed_configs.write_changed(tmp_path, {"terrain": {"kind": "slope", "slope_pitch_deg": pitch_deg},
                                                    "ground": {"mu": mu}})


def walk_on(tmp_path, gait, pitch_deg, mu):
    data, summary, config = rollout.run(config=on_slope(tmp_path, pitch_deg, mu), gait=gait, duration_s=20.0)
    assert summary["completed"], summary
    t = np.asarray(data.state.t, dtype=float)
    x = np.asarray(data.state.body_pos, dtype=float)[:, 0]
    roll, pitch, _ = metrics.quat_to_rpy(np.asarray(data.state.body_quat))
    period = config["gait"]["period_s"]
    # Forward progress over each cycle from SETTLED_S on: a slide back is a cycle that loses ground.
    starts = np.arange(SETTLED_S, t[-1] - period + 1e-9, period)
    progress = np.array([np.interp(s + period, t, x) - np.interp(s, t, x) for s in starts])
    return {
        "fell": summary["fell"],
        "worst_cycle_m": float(progress.min()),
        "speed_m_s": float((x[-1] - np.interp(SETTLED_S, t, x)) / (t[-1] - SETTLED_S)),
        "roll_deg": float(np.degrees(np.abs(roll)).max()),
        "pitch_deg": float(np.degrees(np.abs(pitch)).max()),
    }


def report(gait, pitch_deg, mu, r):
    print(f"{gait} on a {pitch_deg:+g} degree slope, mu {mu:g}: {r['speed_m_s']:.4f} m/s forward (+x), "
          f"worst cycle {r['worst_cycle_m']:+.4f} m, fell {r['fell']}, max |roll| {r['roll_deg']:.1f}, "
          f"max |pitch| {r['pitch_deg']:.1f} deg relative to the slope")


# mu 0 is the thesis's unbounded friction, under which no foot can slide; 0.5 is a Coulomb
# limit the feet could slip on (tan 10 degrees is 0.18).
@pytest.mark.parametrize("mu", [0.0, 0.5])
@pytest.mark.parametrize("pitch_deg", [SLOPE_DEG, -SLOPE_DEG], ids=["up", "down"])
def test_tripod_walks_up_and_down_a_10_degree_slope_without_a_fall_or_a_slide_back(tmp_path, pitch_deg, mu):
    r = walk_on(tmp_path, "tripod", pitch_deg, mu)
    report("tripod", pitch_deg, mu, r)
    assert not r["fell"]
    assert r["worst_cycle_m"] > 0, "a cycle slid back"
    assert r["roll_deg"] < ATTITUDE_DEG and r["pitch_deg"] < ATTITUDE_DEG, r


def test_the_slide_check_fails_where_the_friction_cannot_hold_the_slope(tmp_path):
    """Built to fail: mu 0.15 is under tan 10 degrees, so the robot slides down while it walks up."""
    r = walk_on(tmp_path, "tripod", SLOPE_DEG, 0.15)
    report("tripod", SLOPE_DEG, 0.15, r)
    assert r["worst_cycle_m"] < 0


@pytest.mark.parametrize("pitch_deg", [SLOPE_DEG, -SLOPE_DEG], ids=["up", "down"])
def test_ripple_walks_the_slope_too(tmp_path, pitch_deg):
    r = walk_on(tmp_path, "ripple", pitch_deg, 0.5)
    report("ripple", pitch_deg, 0.5, r)
    assert not r["fell"] and r["worst_cycle_m"] > 0
    assert r["roll_deg"] < ATTITUDE_DEG and r["pitch_deg"] < ATTITUDE_DEG, r
