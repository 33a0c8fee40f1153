"""The in-process rollout from Python (issue 16, item 1): the pybind11 module that CMake builds
(simulator/python/rollout_module.cpp) gives the states hexapod-rollout writes, bit for bit, and
those are a lock-step run's over LCM (tests/system/test_rollout.py). Bad input is a ValueError
that names it."""
import subprocess

import numpy as np
import pytest

from hexapod_tools import paths


@pytest.fixture(scope="module")
def module():
    return paths.rollout_module()


@pytest.mark.parametrize("kwargs,args", [({"gait": "wave", "duration_s": 4}, ["--gait", "wave", "--duration", "4"]),
                                         ({"schedule": "0:tripod,2:ripple", "duration_s": 4},
                                          ["--schedule", "0:tripod,2:ripple", "--duration", "4"])],
                         ids=["wave", "schedule"])
def test_python_gets_the_states_of_the_command_line_rollout(module, tmp_path, kwargs, args):
    out = module.rollout(**kwargs)
    assert out["completed"] and out["control_periods"] == 400 and out["stopped"] == "" and not out["fell"]
    states = out["states"]
    assert states.shape == (401, 92) and states.dtype == np.float64
    assert np.array_equal(states[:, 0], np.arange(401) * 0.01)  # t: exact multiples of the period
    path = tmp_path / "states.bin"
    r = subprocess.run([str(paths.executable("hexapod-rollout")), *args, "--states", str(path)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert np.array_equal(states, np.fromfile(path).reshape(-1, 92))
    # The body walked forward and the feet stayed under it.
    assert states[-1, 1] - states[0, 1] > 0.3


def test_the_columns_and_a_run_without_states(module):
    assert module.STATE_COLUMNS == ["t", "body_pos", "body_quat", "body_vel", "body_omega", "q", "qd", "tau",
                                    "foot_pos", "grf", "contact"]
    out = module.rollout(gait="tripod", duration_s=1, keep_states=False)
    assert out["completed"] and out["control_periods"] == 100 and out["states"].shape == (0, 92)


@pytest.mark.parametrize("kwargs,message", [({"gait": "gallop"}, "gallop"),
                                            ({"schedule": "0:tripod,x:wave"}, "x:wave"),
                                            ({"duration_s": -1.0}, "duration_s"),
                                            ({"config": "/no/such/config.yaml"}, "/no/such/config.yaml")])
def test_bad_input_is_a_value_error_that_names_it(module, kwargs, message):
    with pytest.raises(ValueError, match=message.replace(".", r"\.")):
        module.rollout(**kwargs)
