"""Gait metrics on synthetic logs whose answers are known (tolerances as in docs/tools.md)."""
import math
from pathlib import Path

import hexapod
import lcm
import numpy as np
import pytest

import synthetic
from hexapod_tools import constants, logread, metrics


def measure(tmp_path, params=None, **kwargs):
    path = tmp_path / "hexapod.lcmlog"
    truth = synthetic.write_log(path, params)
    data = logread.read_log(path, progress=False)
    return data, metrics.gait_metrics(data, logread.load_config(path), **kwargs), truth


@pytest.fixture(scope="module")
def ripple(tmp_path_factory):
    return measure(tmp_path_factory.mktemp("ripple"))


def lag_error(a, b):
    return np.max(np.abs(metrics.circ_diff_deg(a, b)))


def test_expected_lags_follow_table_4_1():
    assert metrics.expected_lags_deg("tripod") == pytest.approx([0, 180, 0, 180, 0, 180])
    assert metrics.expected_lags_deg("ripple") == pytest.approx([0, 90, 180, 180, 270, 0])
    assert metrics.expected_lags_deg("wave") == pytest.approx([0, 60, 120, 180, 240, 300])
    assert metrics.expected_lags_deg(1) == metrics.expected_lags_deg("ripple")
    assert metrics.expected_lags_deg("stand") is None
    with pytest.raises(ValueError):
        metrics.expected_lags_deg("gallop")


def test_duty_factor_of_each_leg_is_0_75(ripple):
    _, m, truth = ripple
    assert truth.duty == 0.75
    assert m["duty_factor"]["per_leg"] == pytest.approx([0.75] * 6, abs=0.01)
    assert m["duty_factor"]["method"] == ["cycles"] * 6
    assert m["duty_factor"]["expected"] == 0.75


def test_phase_lags_from_touchdowns_and_from_cpg_phases_match_the_known_lags(ripple):
    _, m, truth = ripple
    lags = m["phase_lag_deg"]
    assert lag_error(lags["touchdown"], truth.lags_deg) < 1.0
    assert lag_error(lags["cpg"], truth.lags_deg) < 1.0
    assert lags["expected"] == pytest.approx(truth.lags_deg)
    assert lags["touchdown_max_error"] < 1.0 and lags["cpg_max_error"] < 1.0
    assert lags["cycles"] == 9


def test_the_two_lag_definitions_agree_when_the_lags_are_not_symmetric(tmp_path):
    # Wave lags (60, 120, ...) tell "later" from "earlier": a sign error in either would show.
    p = synthetic.Params(schedule=[(0.0, "wave")], duration_s=12.0)
    _, m, truth = measure(tmp_path, p)
    assert truth.lags_deg == [0, 60, 120, 180, 240, 300]
    assert lag_error(m["phase_lag_deg"]["touchdown"], truth.lags_deg) < 1.0
    assert lag_error(m["phase_lag_deg"]["cpg"], truth.lags_deg) < 1.0
    assert m["duty_factor"]["per_leg"] == pytest.approx([5 / 6] * 6, abs=0.01)


def test_forward_speed_lateral_drift_and_heading_drift(ripple):
    _, m, truth = ripple
    assert m["forward_speed_m_s"] == pytest.approx(truth.speed_m_s, rel=1e-3)
    assert m["lateral_drift_m"] == pytest.approx(truth.lateral_drift_m, abs=1e-6)
    assert m["distance_m"] == pytest.approx(truth.distance_m, rel=1e-6)
    assert m["heading_drift_deg"] == pytest.approx(truth.heading_drift_deg, abs=1e-3)
    assert m["heading_drift_deg_per_m"] == pytest.approx(truth.heading_drift_deg / truth.distance_m, rel=1e-3)


def test_body_height_roll_and_pitch_mean_and_extremes(ripple):
    _, m, truth = ripple
    h = m["body_height_m"]
    assert h["mean"] == pytest.approx(truth.height_mean_m, abs=1e-4)
    assert h["min"] == pytest.approx(truth.height_min_m, abs=1e-9)
    assert h["max"] == pytest.approx(truth.height_max_m, abs=1e-9)
    assert h["min_fraction_of_stand"] == pytest.approx(truth.height_min_m / 0.24, abs=1e-6)
    assert m["roll_deg"]["max"] == pytest.approx(truth.roll_max_deg, abs=1e-6)
    assert m["roll_deg"]["min"] == pytest.approx(truth.roll_min_deg, abs=1e-6)
    assert m["roll_deg"]["mean"] == pytest.approx(0.0, abs=0.01)
    assert m["pitch_deg"]["max"] == pytest.approx(truth.pitch_max_deg, abs=1e-6)
    assert m["pitch_deg"]["min"] == pytest.approx(truth.pitch_min_deg, abs=1e-6)
    assert m["pitch_deg"]["mean"] == pytest.approx(1.0, abs=0.01)


def test_foot_slip_speed_during_stance(ripple):
    _, m, truth = ripple
    assert m["foot_slip_m_s"]["mean"] == pytest.approx(truth.slip_m_s, rel=1e-6)
    assert m["foot_slip_m_s"]["max"] == pytest.approx(truth.slip_m_s, rel=1e-6)


def test_mechanical_cost_of_transport(ripple):
    _, m, truth = ripple
    assert m["mass_kg"] == 8.0
    assert m["mean_mech_power_w"] == pytest.approx(truth.mean_power_w, rel=1e-9)
    assert m["cost_of_transport"] == pytest.approx(truth.cost_of_transport, rel=1e-3)


def test_design_speed_is_stride_over_stance_time(ripple):
    _, m, _ = ripple
    assert m["design_speed_m_s"] == pytest.approx(2 * 0.05 / (0.75 * 1.0), rel=1e-6)


def test_a_window_restricts_every_metric(tmp_path):
    _, m, truth = measure(tmp_path, None, t_start=2.0, t_end=6.0)
    assert m["duration_s"] == pytest.approx(4.0)
    assert m["distance_m"] == pytest.approx(math.hypot(0.4, 0.016), rel=1e-6)
    assert m["heading_drift_deg"] == pytest.approx(1.2, abs=1e-6)
    assert m["duty_factor"]["cycles"] == [3] * 6 or m["duty_factor"]["cycles"] == [4] * 6


def test_a_run_with_transitions_is_reported_per_gait_segment(tmp_path):
    p = synthetic.Params(schedule=[(0.0, "tripod"), (6.0, "wave")], duration_s=13.2)
    _, m, _ = measure(tmp_path, p)
    assert m["gaits"] == ["tripod", "wave"] and m["gait"] is None
    first, second = m["segments"]
    assert first["t_start_s"] == 0.0 and first["t_end_s"] == pytest.approx(6.0)
    assert second["t_start_s"] == pytest.approx(6.0) and second["t_end_s"] == pytest.approx(13.2)
    assert first["duty_factor"]["per_leg"] == pytest.approx([0.5] * 6, abs=0.01)
    assert second["duty_factor"]["per_leg"] == pytest.approx([5 / 6] * 6, abs=0.01)
    assert lag_error(first["phase_lag_deg"]["touchdown"], [0, 180, 0, 180, 0, 180]) < 1.0
    assert lag_error(second["phase_lag_deg"]["touchdown"], [0, 60, 120, 180, 240, 300]) < 1.0
    assert second["phase_lag_deg"]["expected"] == pytest.approx([0, 60, 120, 180, 240, 300])


def test_segments_use_the_states_clock_when_the_controller_clock_is_offset(tmp_path):
    p = synthetic.Params(schedule=[(0.0, "tripod"), (4.0, "ripple")], duration_s=8.0,
                         controller_clock_offset_s=123.4)
    data, m, _ = measure(tmp_path, p)
    assert [s["gait"] for s in m["segments"]] == ["tripod", "ripple"]
    assert m["segments"][1]["t_start_s"] == pytest.approx(4.0, abs=0.01)
    assert lag_error(m["segments"][1]["phase_lag_deg"]["cpg"], [0, 90, 180, 180, 270, 0]) < 1.0


def _clock_case(controller_offset_s, logger_delay_s, states=400, dt=0.005):
    """States every dt of simulation time, logged at that time; a CPG message per state with the
    controller's own t (simulation t + controller_offset_s), logged logger_delay_s after it."""
    t = np.arange(states) * dt
    st_utime = np.round(t * 1e6).astype(np.int64)
    state = logread.Channel(constants.STATE, "robot_state_t", {"t": t}, st_utime)
    cpg = logread.Channel(constants.CPG, "cpg_state_t", {"t": t + controller_offset_s},
                          st_utime + int(round(logger_delay_s * 1e6)))
    return logread.LogData(path=Path("<clocks>"), channels={constants.STATE: state, constants.CPG: cpg}), cpg


@pytest.mark.parametrize("delay_periods", [0.2, 0.6, 0.9, 1.5])
def test_a_slow_lockstep_answer_does_not_move_the_controller_times(delay_periods):
    """In lock-step the controller answers state k with t_k; on a loaded machine the logger sees
    the answer up to two state periods later. The times stay the controller's own, bit for bit
    (an offset rule alone shifted them by that delay once it passed half a period)."""
    data, cpg = _clock_case(0.0, delay_periods * 0.005)
    assert np.array_equal(metrics.channel_time(data, cpg), cpg.t)


def test_an_offset_controller_clock_is_mapped_onto_the_states_clock():
    """The case built for the other branch: a real-time controller whose clock starts 0.3 s after
    the simulator's (own t on the state grid, as 100 Hz and 200 Hz grids coincide)."""
    data, cpg = _clock_case(-0.3, 0.001)
    mapped = metrics.channel_time(data, cpg)
    assert np.allclose(mapped, np.asarray(cpg.t) + 0.3, atol=1.5e-3)


def test_settle_skips_the_start_of_each_segment(tmp_path):
    p = synthetic.Params(schedule=[(0.0, "tripod"), (4.0, "ripple")], duration_s=8.0)
    _, m, _ = measure(tmp_path, p, settle_s=1.5)
    assert m["segments"][1]["t_start_s"] == pytest.approx(5.5)
    assert m["segments"][1]["segment_start_s"] == pytest.approx(4.0)


# ---------------------------------------------------------------- every touchdown counts (issue 14)
# A metric that exists to find a bounce is tried on logs with a bounce in them: the injected
# contacts of synthetic.Params, whose touchdowns per cycle, duty factors and chatter are known
# (synthetic.Truth) without the code under test.

def counts(m):
    return m["touchdowns"]["per_cycle"], m["chatter"]["per_leg"], m["duty_factor"]["per_leg"]


def test_a_clean_walk_has_one_touchdown_per_leg_per_cycle_and_no_chatter(ripple):
    _, m, truth = ripple
    per_cycle, chatter, _ = counts(m)
    assert truth.touchdowns_per_cycle == [1.0] * 6
    assert per_cycle == [1.0] * 6
    assert m["touchdowns"]["per_leg"] == m["touchdowns"]["cycles"] == [9] * 6
    assert m["touchdowns"]["max_per_cycle"] == 1.0
    assert chatter == [0] * 6 and m["chatter"]["total"] == 0
    assert m["chatter"]["threshold_s"] == metrics.CHATTER_S == 0.030


@pytest.mark.parametrize("t0, t1", [(2.0, 8.0), (2.13, 7.61), (2.5, 9.99), (2.77, 8.28), (0.0, 3.4)])
def test_one_touchdown_per_cycle_wherever_the_window_falls(tmp_path_factory, ripple, t0, t1):
    # Cycles are whole cycles of each leg (cut mid-swing), so a window's ends cannot add a
    # touchdown to a clean walk: the 1.05 bound would otherwise fail clean runs by chance.
    data, _, _ = ripple
    m = metrics.gait_metrics(data, logread.load_config(data.path), t0, t1)
    assert m["touchdowns"]["per_cycle"] == [1.0] * 6, m["touchdowns"]
    assert m["duty_factor"]["per_leg"] == pytest.approx([0.75] * 6, abs=0.01)


@pytest.mark.parametrize("case", [
    dict(dropout_legs=(2,)),                        # 20 ms of no contact in the middle of each stance
    dict(swing_touch_legs=(4,)),                    # a 20 ms touchdown in the middle of each swing
    dict(chatter_leg=1),                            # a one-sample blip mid-swing
    dict(dropout_legs=(5,), swing_touch_legs=(5,)),  # both on one leg: three touchdowns a cycle
], ids=["dropout_mid_stance", "touch_in_swing", "one_sample_blip", "dropout_and_touch"])
def test_a_bounce_shows_as_extra_touchdowns_and_chatter(tmp_path, case):
    p = synthetic.Params(**case)
    _, m, truth = measure(tmp_path, p)
    per_cycle, chatter, duty = counts(m)
    bounced = [leg for leg in range(6) if truth.touchdowns_per_cycle[leg] > 1]
    assert bounced, "the case injects no bounce"
    assert per_cycle == pytest.approx(truth.touchdowns_per_cycle, abs=1e-9), per_cycle
    for leg in range(6):
        cycles = m["touchdowns"]["cycles"][leg]
        if leg in bounced:
            assert per_cycle[leg] > 1.05
            # Every short change in the window is counted: at least one per complete cycle.
            assert chatter[leg] >= truth.chatter_per_cycle[leg] * cycles, (leg, chatter)
        else:
            assert per_cycle[leg] == 1.0 and chatter[leg] == 0, (leg, per_cycle, chatter)
    # Duty factor is the time in contact: a dropout takes its 20 ms off, a touch in swing adds it.
    assert duty == pytest.approx(truth.duty_per_leg, abs=0.01)
    # The lags come from the touchdown that begins each step, not from the bounce.
    assert lag_error(m["phase_lag_deg"]["touchdown"], truth.lags_deg) < 1.0
    assert m["touchdowns"]["max_per_cycle"] == pytest.approx(max(truth.touchdowns_per_cycle))


def test_a_contact_change_longer_than_the_chatter_time_is_a_touchdown_but_not_chatter(tmp_path):
    p = synthetic.Params(swing_touch_legs=(3,), swing_touch_s=0.04)
    _, m, truth = measure(tmp_path, p)
    per_cycle, chatter, _ = counts(m)
    assert per_cycle[3] == 2.0 and chatter[3] == 0
    # A shorter chatter time counts the same 40 ms contacts only when they are under it.
    _, m2, _ = measure(tmp_path, p, chatter_s=0.05)
    assert m2["chatter"]["per_leg"][3] >= 9 and m2["chatter"]["contacts_per_leg"][3] == m2["chatter"]["per_leg"][3]


def test_cycles_come_from_the_config_period_when_the_log_has_no_cpg_messages(tmp_path):
    p = synthetic.Params(cpg=False, dropout_legs=(0,))
    data, m, truth = measure(tmp_path, p)
    assert len(data.cpg) == 0
    assert m["touchdowns"]["per_cycle"] == pytest.approx(truth.touchdowns_per_cycle)
    assert m["duty_factor"]["per_leg"] == pytest.approx(truth.duty_per_leg, abs=0.01)
    assert lag_error(m["phase_lag_deg"]["touchdown"], truth.lags_deg) < 1.0


def test_chatter_runs_finds_short_contacts_and_short_gaps_only_inside_the_window():
    t = np.arange(30) * 0.01
    c = np.zeros(30, bool)
    c[0:2] = True      # cut by the window's start: not judged
    c[5] = True        # a 10 ms contact
    c[9:18] = True     # a 90 ms contact (gaps of 30 ms around it: not under 30 ms)...
    c[13] = False      # ...with a 10 ms gap in it
    c[21:23] = True    # a 20 ms contact
    c[29] = True       # cut by the window's end
    runs = metrics.chatter_runs(c, t, 0.03)
    assert [(round(a, 3), round(b, 3), v) for a, b, v in runs] == [
        (0.045, 0.055, True), (0.125, 0.135, False), (0.205, 0.225, True)]
    assert metrics.chatter_runs(c, t, 0.005) == []


# ---------------------------------------------------------------- judging a walk

def test_judge_walk_passes_a_clean_walk_and_fails_the_same_walk_with_a_bounce(tmp_path):
    design = 2 * 0.05 / (0.75 * 1.0)                # the synthetic ripple's design speed
    clean = synthetic.Params(speed_m_s=design)
    _, m, _ = measure(tmp_path / "clean", clean)
    verdict = metrics.judge_walk(m)
    assert verdict["pass"], verdict
    assert [c["name"] for c in verdict["checks"]] == metrics.CHECK_NAMES
    bounced = synthetic.Params(speed_m_s=design, swing_touch_legs=(2,))
    _, mb, _ = measure(tmp_path / "bounced", bounced)
    verdict = metrics.judge_walk(mb)
    assert not verdict["pass"] and verdict["failed"] == ["touchdowns"], verdict
    touch = next(c for c in verdict["checks"] if c["name"] == "touchdowns")
    assert touch["value"] == 2.0 and touch["bound"] == 1.05 and touch["ratio"] == pytest.approx(2.0 / 1.05)
    assert "leg 3" in touch["note"] and verdict["worst"] == "touchdowns"


def _walk(**over):
    m = {"duty_factor": {"per_leg": [0.5] * 6, "expected": 0.5},
         "phase_lag_deg": {"touchdown": [0, 180, 0, 180, 0, 180], "expected": [0, 180, 0, 180, 0, 180],
                           "touchdown_max_error": 0.0},
         "forward_speed_m_s": 0.2, "design_speed_m_s": 0.2,
         "body_height_m": {"min_fraction_of_stand": 0.95}, "roll_deg": {"max_abs": 1.0},
         "pitch_deg": {"max_abs": 1.0}, "touchdowns": {"per_cycle": [1.0] * 6}}
    for path, value in over.items():
        node = m
        *parents, leaf = path.split("__")
        for key in parents:
            node = node[key]
        node[leaf] = value
    return m


@pytest.mark.parametrize("over, failed", [
    ({}, []),
    ({"duty_factor__per_leg": [0.5, 0.5, 0.55, 0.5, 0.5, 0.5]}, []),             # on the bound
    ({"duty_factor__per_leg": [0.5, 0.5, 0.551, 0.5, 0.5, 0.5]}, ["duty"]),
    ({"phase_lag_deg__touchdown_max_error": 10.5}, ["lags"]),
    ({"phase_lag_deg__touchdown_max_error": None}, ["lags"]),                   # a leg never touched down
    ({"forward_speed_m_s": 0.169}, ["speed"]),
    ({"forward_speed_m_s": 0.231}, ["speed"]),
    ({"body_height_m__min_fraction_of_stand": 0.7}, ["height"]),                # must stay above 70 %
    ({"roll_deg__max_abs": 10.0}, ["attitude"]),
    ({"touchdowns__per_cycle": [1.0, 1.0, 1.0, 1.05, 1.0, 1.0]}, []),
    ({"touchdowns__per_cycle": [1.0, 1.0, 1.0, 1.06, 1.0, 1.0]}, ["touchdowns"]),
    ({"touchdowns__per_cycle": [1.0, 1.0, None, 1.0, 1.0, 1.0]}, ["touchdowns"]),
], ids=lambda x: str(x))
def test_judge_walk_bounds(over, failed):
    verdict = metrics.judge_walk(_walk(**over))
    assert verdict["failed"] == failed, verdict
    assert verdict["pass"] == (not failed)
    if failed:
        assert verdict["worst"] == failed[0]


def test_judge_walk_takes_height_and_attitude_from_the_whole_run():
    settled, whole = _walk(), _walk(body_height_m__min_fraction_of_stand=0.5, pitch_deg__max_abs=12.0)
    verdict = metrics.judge_walk(settled, whole)
    assert verdict["failed"] == ["height", "attitude"]
    assert metrics.judge_walk(settled, whole, bounds={"attitude": 15.0, "height": 0.6})["pass"]


def test_no_states_gives_an_error_entry_not_an_exception(tmp_path):
    # A valid log with no state in it (an empty file is not a log: logread refuses it).
    path = tmp_path / "no_states.lcmlog"
    log = lcm.EventLog(str(path), "w", overwrite=True)
    cmd = hexapod.gait_command_t()
    cmd.utime, cmd.gait, cmd.period, cmd.transition_s = synthetic.BASE_UTIME, "ripple", 0.0, 1.0
    log.write_event(synthetic.BASE_UTIME, constants.GAIT_COMMAND, cmd.encode())
    log.close()
    data = logread.read_log(path, progress=False)
    m = metrics.gait_metrics(data, logread.load_config(path))
    assert m["samples"] == 0 and "no states" in m["error"]


def test_quaternion_to_roll_pitch_yaw_round_trip():
    rng = np.random.default_rng(1)
    for roll, pitch, yaw in rng.uniform([-1, -1.2, -3], [1, 1.2, 3], size=(50, 3)):
        r, p, y = metrics.quat_to_rpy([synthetic.quat_from_rpy(roll, pitch, yaw)])
        assert (r[0], p[0], y[0]) == pytest.approx((roll, pitch, yaw), abs=1e-9)


def test_touchdown_times_are_where_each_leg_enters_stance(tmp_path):
    # Leg i's phase is 2 pi (t + offset) / T - lag_i (synthetic.py), so it touches down at
    # t = (k + lag_i / 360) T - offset; an edge is placed between the samples around it.
    p = synthetic.Params(schedule=[(0.0, "wave")], duration_s=6.0)
    data, _, _ = measure(tmp_path, p)
    period = p.period_s["wave"]
    for t0, t1 in ((None, None), (2.0, 4.0)):
        lo, hi = (0.0, p.duration_s) if t0 is None else (t0, t1)
        tds = metrics.touchdown_times(data, t0, t1)
        assert len(tds) == 6
        for leg, lag in enumerate(synthetic.LAGS_DEG["wave"]):
            k = np.arange(-1, p.duration_s / period + 2)
            expected = (k + lag / 360.0) * period - p.time_offset_s
            # A touchdown needs a sample on each side of it inside the window (samples fall on lo and hi).
            expected = expected[(expected > lo) & (expected < hi)]
            assert len(tds[leg]) == len(expected), (leg, tds[leg], expected)
            assert np.max(np.abs(tds[leg] - expected)) <= p.dt_s / 2 + 1e-9, (leg, tds[leg], expected)


@pytest.mark.parametrize("offset_s", [0.001, 0.003, 0.0065, 0.009])
def test_step_touchdowns_are_placed_within_the_sample(tmp_path, offset_s):
    # The synthetic foot descends to the ground at the touchdown (synthetic.py: z = 0.04 sin(pi f)
    # in swing), which falls offset_s before a sample. Read within the sample, each step touchdown
    # is within 0.3 ms of the truth; the edges' midpoints alone are up to dt / 2 = 5 ms off, and
    # the same comparison must fail on them (a case built to fail).
    p = synthetic.Params(schedule=[(0.0, "ripple")], duration_s=6.0, time_offset_s=offset_s)
    data, _, _ = measure(tmp_path, p)
    period = p.period_s["ripple"]
    t, contact = metrics.contact_window(data)
    refined = metrics.step_touchdown_times(data, period)
    midpoints = [leg["steps"][~np.isnan(leg["steps"])] for leg in metrics.contact_metrics(data, t, contact, period)]
    worst = {"refined": 0.0, "midpoint": 0.0}
    for leg, lag in enumerate(synthetic.LAGS_DEG["ripple"]):
        for name, tds in (("refined", refined[leg]), ("midpoint", midpoints[leg])):
            truth = (np.round((tds + offset_s) / period - lag / 360.0) + lag / 360.0) * period - offset_s
            worst[name] = max(worst[name], float(np.max(np.abs(tds - truth))))
    assert worst["refined"] <= 3e-4, worst
    # The truth is offset_s before a sample, the midpoint dt / 2 before it.
    assert worst["midpoint"] == pytest.approx(abs(p.dt_s / 2 - offset_s), abs=1e-6), worst


def test_refine_touchdowns_keeps_the_midpoint_without_two_airborne_samples_or_a_descent():
    t = np.arange(6) * 0.01
    contact = np.array([False, False, True, True, True, True])
    z = np.array([0.004, 0.002, -0.001, -0.001, -0.001, -0.001])
    # Descending at 0.2 m/s from 2 mm at t = 0.01: on the ground at 0.02, the first sample in contact.
    assert metrics.refine_touchdowns([0.015], t, contact, z)[0] == pytest.approx(0.02)
    # Carried on, it would reach the ground after the first sample in contact: clamped to it.
    assert metrics.refine_touchdowns([0.015], t, contact, np.array([0.004, 0.0035, 0, 0, 0, 0]))[0] == 0.02
    # A foot not descending, and a touchdown after the first sample: the midpoint stays.
    assert metrics.refine_touchdowns([0.015], t, contact, np.array([0.001, 0.002, 0, 0, 0, 0]))[0] == 0.015
    early = np.array([False, True, True, True, True, True])
    assert metrics.refine_touchdowns([0.005], t, early, z)[0] == 0.005
