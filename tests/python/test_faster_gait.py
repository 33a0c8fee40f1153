"""A faster tripod walks (issue 14's envelope: gait period 0.7-2.0 s). Below
gait.foot_path.ramp_floor_period_s the lift and touchdown ramps keep their durations in seconds
(docs/motion.md "Faster gaits"); with the ramps as cycle fractions the fore feet land harder, the
impact throws the body up and they touch down twice a cycle. 20 s in-process rollouts (the states
of the lock-step run over LCM, bit for bit: tests/system/test_rollout.py), judged by the walking
bounds that the sweep and `run` use (metrics.judge_gait)."""
import pytest
import yaml

from hexapod_tools import metrics, paths, rollout, sweep

SETTLE_S = 4.0


def _walk(tmp_path, name, edits):
    path = tmp_path / f"{name}.yaml"
    base = yaml.safe_load(paths.default_config().read_text())
    sweep.dump_config(sweep.make_config(base, edits), path)
    data, summary, config = rollout.run(config=path, gait="tripod", duration_s=20)
    assert summary["completed"] and not summary["fell"], summary
    _, settled, verdict = metrics.judge_gait(data, config, "tripod", SETTLE_S)
    return settled, verdict


@pytest.mark.parametrize("period_s", [0.7, 0.85])
def test_a_faster_tripod_meets_every_walking_bound_with_one_touchdown_a_cycle(tmp_path, period_s):
    base = yaml.safe_load(paths.default_config().read_text())
    assert base["gait"]["foot_path"]["ramp_floor_period_s"] > period_s  # the floor is what this tests
    settled, verdict = _walk(tmp_path, "floor", {"gait.period_s": period_s})
    assert verdict["pass"], verdict
    assert max(settled["touchdowns"]["per_cycle"]) <= 1.05


@pytest.mark.parametrize("period_s", [0.7, 0.85])
def test_the_case_built_to_fail_the_ramps_as_fractions_bounce(tmp_path, period_s):
    """The floor turned off (0): the same period with the fractions' faster descent."""
    settled, verdict = _walk(tmp_path, "fractions", {"gait.period_s": period_s,
                                                      "gait.foot_path.ramp_floor_period_s": 0.0})
    assert not verdict["pass"]
    assert max(settled["touchdowns"]["per_cycle"]) >= 1.5, settled["touchdowns"]
