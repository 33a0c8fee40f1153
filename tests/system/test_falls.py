"""A fall is a fall (issue 14, item 5), end to end through `tools/hexapod run`.

The simulator collides the body and the leg links with the ground and counts the
steps in which they touch it; `run` puts the counts in run.json and fails the run
when the robot fell, or when the simulator held its command or refused targets
for more than HELD_OR_REJECTED_LIMIT of the run. Each run's verdict is checked
against the log itself: the collision boxes are rebuilt from each logged state
(body pose and joint angles) and their lowest points found, independently of
the simulator's own count.
"""
import math

import numpy as np
import pytest

from system_support import OUT, config_with, load_log, run, run_summary

from hexapod_tools import constants, run as run_tool

# Deterministic lock-step runs, short enough for a shared 2-core machine.
DURATION_S = 10


def _rotation(quat):
    w, x, y, z = quat
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def _box_lowest_z(centre_z, axes_z, half):
    return centre_z - sum(abs(a) * h for a, h in zip(axes_z, half))


def lowest_points(data, config):
    """Per logged state: (the body box's lowest point, the lowest point of any collision box, how far
    these kinematics put a foot from the logged one), m. The boxes are the simulator's
    (simulator/src/sim_world.cpp): the body, each thigh, and each shank's upper half (its lower half
    is the foot's, SimModel::shank_contact_margin_m). The links are placed from the body's pose and
    the joint angles; ODE's hinges hold its links there only to its step's constraint error, which
    the third array measures (at most 1.4e-4 m in the shipped tripod, 9e-5 m with the slower
    touchdown ramp it had before 2026-12-24; 2-10 mm in the 0.8 s tripod,
    whose joints are driven at the 20 N m limit: 5000 rad/s^2 on a shank moves it about
    alpha h^2 r / 2 = 9 mm in a 5 ms step, which ODE's first-order step does not follow)."""
    r = config["robot"]
    body = [r["body"]["length_m"], r["body"]["width_m"], r["body"]["thickness_m"]]
    l1, l2 = r["thigh"]["length_m"], r["shank"]["length_m"]
    margin = 0.5 * l2
    hips = [(r["hip_x_m"][leg % 3], r["hip_y_m"] if leg < 3 else -r["hip_y_m"], r["hip_z_m"]) for leg in range(6)]
    st = data.channels[constants.STATE]
    body_low, any_low, error = [], [], []
    for pos, quat, q, feet in zip(st.body_pos, st.body_quat, st.q, st.foot_pos):
        R = _rotation(quat)
        lows = [_box_lowest_z(pos[2], R[2], [0.5 * v for v in body])]
        err = 0.0
        for leg in range(6):
            a1, a2 = q[2 * leg], q[2 * leg] + q[2 * leg + 1]
            hip = np.array(hips[leg])

            def frame(a):  # (direction hip to tip, the link's x, y, z axes), body frame
                d = np.array([math.sin(a), 0.0, -math.cos(a)])
                return d, [np.array([math.cos(a), 0.0, math.sin(a)]), np.array([0.0, 1.0, 0.0]), -d]

            d1, ax1 = frame(a1)
            d2, ax2 = frame(a2)
            knee = hip + l1 * d1
            foot = R @ (knee + l2 * d2) + pos
            err = max(err, float(np.abs(foot - np.asarray(feet[leg])).max()))
            for centre, axes, half in (
                    (hip + 0.5 * l1 * d1, ax1, [0.5 * r["thigh"]["width_m"], 0.5 * r["thigh"]["thickness_m"], 0.5 * l1]),
                    (knee + 0.5 * (l2 - margin) * d2, ax2,
                     [0.5 * r["shank"]["width_m"], 0.5 * r["shank"]["thickness_m"], 0.5 * (l2 - margin)])):
                world_z = (R @ centre + pos)[2]
                lows.append(_box_lowest_z(world_z, [(R @ a)[2] for a in axes], half))
        body_low.append(lows[0])
        any_low.append(min(lows))
        error.append(err)
    error = np.array(error)
    return np.array(body_low), np.array(any_low), error


def deepest_m(data):
    """How deep the robot's whole weight sinks one contact point of the ground's ky (Table 2.2), m:
    20 mm, as a foot that carried the whole robot would. A body that slams down on a corner goes
    deeper than its static share (13 mm in the 0.8 s tripod); one that passes through the ground
    does not stop (-0.21 m in the 0.8 s tripod before the links collided)."""
    import yaml
    config = yaml.safe_load((data.path.parent / "config.yaml").read_text())
    r = config["robot"]
    mass = r["body"]["mass_kg"] + 6 * (r["thigh"]["mass_kg"] + r["shank"]["mass_kg"])
    return mass * config["simulator"]["gravity_m_per_s2"] / config["ground"]["ky_n_per_m"]


def checked_run(name, *args, edits=None):
    out = OUT / f"falls_{name}"
    extra = []
    if edits:
        config_dir = OUT / f"falls_{name}_config"
        config_dir.mkdir(parents=True, exist_ok=True)
        extra = ["--config", config_with(config_dir, edits)]
    result = run(out, "--mode", "lockstep", "--gait", "tripod", "--duration", DURATION_S, "--quiet", *args, *extra)
    record = run_summary(out)
    data = load_log(out)
    return result, record, data, out


def assert_the_verdict_matches_the_log(record, data):
    """The simulator tests for contacts at each step's start, which is the previous step's end; every
    logged state but the last is one. So a box below the ground in a logged state must have been
    counted, and a run with nothing counted has no box below the ground in any logged state: the body
    (its pose is logged) to 1e-7 m, a leg link to the kinematics' error in that state + 1e-7 m."""
    import yaml
    config = yaml.safe_load((data.path.parent / "config.yaml").read_text())
    body_low, any_low, error = lowest_points(data, config)
    falls = record["falls"]
    slack = error + 1e-7
    under = (body_low < -1e-7) | (any_low < -slack)
    below = np.nonzero(under[:-1])[0]
    t = data.channels[constants.STATE].t
    print(f"log: lowest collision-box point {any_low.min():.5f} m, body's {body_low.min():.5f} m, "
          f"kinematics within {error.max():.1e} m of the logged feet; run.json: {falls}")
    if len(below):
        assert falls["fell"], f"a collision box was {-any_low[below[0]]:.4f} m below the ground at t = {t[below[0]]:.3f} s"
        assert falls["first_contact_t_s"] <= t[below[0]] + 1e-9
    if not falls["fell"]:
        assert not under[:-1].any()
    # The simulator's lowest body point is over every physics step, the log's over every other one.
    assert falls["body_lowest_z_m"] <= body_low.min() + 1e-5  # the line prints it to 10 um
    return body_low, any_low, error


def test_the_shipped_tripod_walks_without_touching_the_ground_and_is_not_flagged():
    result, record, data, _ = checked_run("shipped_tripod")
    assert result.returncode == 0, result.stdout + result.stderr
    falls = record["falls"]
    assert falls is not None, "the simulator printed no ground-contact line"
    assert not falls["fell"] and falls["link_contact_steps"] == 0 and falls["body_contact_steps"] == 0
    assert falls["first_contact_t_s"] is None
    assert falls["steps"] == round(DURATION_S / 0.005)
    assert record["targets"]["rejected"] == 0 and record["targets"]["held_steps"] == 0
    assert record["warnings"] == [] and record["check_failures"] == []
    assert "the robot fell" not in result.stdout
    body_low, any_low, error = assert_the_verdict_matches_the_log(record, data)
    assert error.max() < 1e-3  # the kinematics are right: a mistake would be centimetres
    assert any_low.min() > 0.01  # the shanks' boxes stay clear of the ground in stance


def test_joints_too_weak_to_carry_the_robot_make_it_fall_onto_its_knees_and_the_run_fails():
    """At a torque limit of 0.2 N m (standing needs about 1.2 N m at each knee) the robot folds
    onto its knees and shanks within half a second: a fall, whatever the gait does."""
    result, record, data, _ = checked_run("weak_joints", edits={"joint_control.torque_limit_n_m": 0.2})
    assert result.returncode != 0, result.stdout + result.stderr
    falls = record["falls"]
    assert falls["fell"] and falls["link_contact_steps"] > 0
    assert falls["first_contact_t_s"] < 1.0
    assert "touched the ground at t = " in result.stdout and "the robot fell" in result.stdout
    assert any("the robot fell" in f for f in record["check_failures"])
    body_low, any_low, _ = assert_the_verdict_matches_the_log(record, data)
    # On the ground, not through it.
    assert any_low.min() >= -deepest_m(data)
    assert data.channels[constants.STATE].body_pos[-1][2] > 0


def test_the_faster_tripod_of_issue_14_is_flagged_as_the_log_shows_it():
    """gait.period_s 0.8: in issue 14 the body sank to z = -0.025 m through the ground and `run`
    said nothing. Measured here (with other items of issue 14 in progress): a leg link touches the
    ground at 0.43 s and the body at 0.64-0.86 s, the body's lowest point -8 to -13 mm. Whether the
    gait falls at 0.8 s is the gait's business (issue 14, item 4); this test holds the flag to what
    the log shows, and to the body's stopping on the ground when it falls."""
    result, record, data, _ = checked_run("period_0.8", edits={"gait.period_s": 0.8})
    falls = record["falls"]
    body_low, any_low, _ = assert_the_verdict_matches_the_log(record, data)
    if falls["fell"]:
        assert result.returncode != 0, result.stdout
        assert "the robot fell" in result.stdout
        # With the links on the ground the body no longer passes through it (-0.025 m in the issue,
        # -0.21 m here before the links collided).
        assert body_low.min() >= -deepest_m(data)
    else:
        assert result.returncode == 0, result.stdout + result.stderr


def test_a_simulator_that_held_the_command_for_more_than_the_limit_fails_the_run():
    """40 % of the targets lost on the wire: the watchdog holds the last command for 13 % of the run."""
    result, record, _, out = checked_run("held", "--drop-targets", 0.4, "--drop-seed", 7)
    assert result.returncode != 0, result.stdout + result.stderr
    line = run_tool.parse_fall_line((out / "simulator.log").read_text())
    held = record["targets"]["held_steps"]
    assert held == line["held_steps"] and held > run_tool.HELD_OR_REJECTED_LIMIT * line["steps"]
    message = f"held the joints' command for {held} of {line['steps']} physics steps"
    assert message in result.stdout
    assert any(message in f for f in record["check_failures"])


def test_refused_targets_over_the_limit_fail_and_under_it_warn():
    """The counts of issue 14's run at gait.period_s 0.8 (1378 of 1637 targets refused)."""
    record, warnings, failures = run_tool.target_verdicts(259, 1378, 0, 3274)
    assert failures == ["the simulator rejected 1378 of 1637 targets (84.18 %, limit 1 %)"] and warnings == []
    assert record["rejected_fraction"] == pytest.approx(1378 / 1637)
    record, warnings, failures = run_tool.target_verdicts(995, 5, 0, 2000)
    assert failures == [] and len(warnings) == 1 and "rejected 5 of 1000" in warnings[0]
    record, warnings, failures = run_tool.target_verdicts(1000, 0, 30, 2000)  # 1.5 % held
    assert len(failures) == 1 and "30 of 2000 physics steps" in failures[0]
    record, warnings, failures = run_tool.target_verdicts(1000, 0, 20, 2000)  # 1.0 %: at the limit, not over
    assert failures == [] and len(warnings) == 1
    assert run_tool.target_verdicts(1000, 0, 0, 2000)[1:] == ([], [])


def test_the_fall_line_is_read_and_a_missing_one_is_none():
    line = ("hexapod-simulator: ground contacts of the body and leg links: 1058 of 2000 physics steps (body 20), "
            "first at t = 0.430 s, body first at t = 0.855 s, body's lowest point z = -0.00766 m; "
            "watchdog held 4 of 2000 steps")
    falls = run_tool.parse_fall_line("other output\n" + line + "\n")
    assert falls == {"fell": True, "link_contact_steps": 1058, "body_contact_steps": 20, "steps": 2000,
                     "first_contact_t_s": 0.43, "body_first_contact_t_s": 0.855, "body_lowest_z_m": -0.00766,
                     "held_steps": 4}
    assert run_tool.fall_verdict(falls).startswith("the body touched the ground at t = 0.855 s: the robot fell")
    none = line.replace("1058 of", "0 of").replace("(body 20)", "(body 0)").replace("0.430 s", "none") \
        .replace("0.855 s", "none")
    assert run_tool.parse_fall_line(none)["first_contact_t_s"] is None
    assert run_tool.fall_verdict(run_tool.parse_fall_line(none)) is None
    assert run_tool.parse_fall_line("hexapod-simulator: simulated 10 s\n") is None
