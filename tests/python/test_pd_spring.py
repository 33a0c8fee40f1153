"""joint_control.pd_spring (docs/simulator.md "Joint control"): at the shipped step the
trapezoidal spring walks nearer the 1 ms tight-tolerance reference than either end, in the cost
of transport (what tools/hexapod learn minimises, and what the explicit spring's work inflates)
and in speed. In-process rollouts: deterministic, the states of a lock-step run."""
import functools

import pytest
import yaml

from hexapod_tools import bench, metrics, paths, rollout, sweep

SPRINGS = ("explicit", "trapezoidal", "implicit")


@functools.lru_cache(maxsize=None)  # the wave's reference and springs serve two parameters
def walk(config_path, gait, duration_s=12.0):
    data, _, config = rollout.run(config=config_path, gait=gait, duration_s=duration_s)
    _, settled, _ = metrics.judge_gait(data, config, gait, 4.0)
    return settled


@pytest.fixture(scope="module")
def configs(tmp_path_factory):
    base = yaml.safe_load(paths.default_config().read_text())
    out = tmp_path_factory.mktemp("pd_spring")
    written = {}
    for name, edits in [("reference", bench.REFERENCE_EDITS)] + [(s, {"joint_control.pd_spring": s}) for s in SPRINGS]:
        path = out / f"{name}.yaml"
        sweep.dump_config(sweep.make_config(base, edits), path)
        written[name] = str(path)
    return written


@pytest.mark.parametrize("gait, figure", [("ripple", "cost_of_transport"), ("wave", "cost_of_transport"),
                                          ("wave", "forward_speed_m_s")])
def test_the_trapezoidal_spring_is_nearer_the_reference_than_either_end(configs, gait, figure):
    reference = walk(configs["reference"], gait)[figure]
    errors = {s: abs(walk(configs[s], gait)[figure] / reference - 1.0) for s in SPRINGS}
    print(gait, figure, {s: f"{100 * e:.1f} %" for s, e in errors.items()})
    assert errors["trapezoidal"] < errors["explicit"]
    assert errors["trapezoidal"] < errors["implicit"]
