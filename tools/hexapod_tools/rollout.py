"""The in-process rollout (the pybind11 module, simulator/python/rollout_module.cpp) as the
tools see a run: its states, targets and CPG messages as a logread.LogData, so that the gait
metrics and the walking bounds (metrics.gait_metrics, metrics.judge_walk) judge it exactly as
they judge the log of the same lock-step run over LCM (tests/python/test_rollout_binding.py)."""
from pathlib import Path

import numpy as np
import yaml

from . import logread, paths, schema

# The columns of the module's arrays (rollout_rows.hpp, rollout_module.cpp), as (field, shape).
STATE_LAYOUT = (("t", ()), ("body_pos", (3,)), ("body_quat", (4,)), ("body_vel", (3,)), ("body_omega", (3,)),
                ("q", (12,)), ("qd", (12,)), ("tau", (12,)), ("foot_pos", (6, 3)), ("grf", (6, 3)),
                ("contact", (6,)))
TARGET_LAYOUT = (("t", ()), ("q", (12,)), ("qd", (12,)), ("gait", ()))
TERRAIN_LAYOUT = (("t", ()), ("height", (6,)), ("normal", (6, 3)), ("clearance", (6,)))
CPG_LAYOUT = (("t", ()), ("phase", (6,)), ("alpha", (6,)), ("omega", (6,)), ("gait", ()), ("duty_factor", ()))
INTEGER_FIELDS = {"gait": np.int8}
BOOL_FIELDS = {"contact"}


def _fields(rows: np.ndarray, layout) -> dict:
    out, c = {}, 0
    for name, shape in layout:
        width = int(np.prod(shape)) if shape else 1
        block = rows[:, c:c + width]
        c += width
        value = block.reshape((len(rows),) + shape) if shape else block[:, 0]
        if name in BOOL_FIELDS:
            value = value != 0.0
        elif name in INTEGER_FIELDS:
            value = value.astype(INTEGER_FIELDS[name])
        out[name] = np.ascontiguousarray(value)
    assert c == rows.shape[1], (c, rows.shape)
    return out


def log_data(result: dict) -> logread.LogData:
    """The module's result as a LogData with HEXAPOD_STATE, _JOINT_TARGETS and _CPG, and on
    steps and heightfields HEXAPOD_TERRAIN (the terrain under the feet of each state, with the
    state's seq and utime, as the simulator node publishes it). The messages of one tick share
    its simulation time; their logger stamps (log_utime) are that time in microseconds, the
    targets and the CPG 1 us after the state, as the logger sees a lock-step tick."""
    channels = {}
    for name, (attr, type_name) in schema.CHANNELS.items():
        rows, layout, after = {"state": (result["states"], STATE_LAYOUT, 0),
                               "terrain": (result.get("terrain"), TERRAIN_LAYOUT, 0),
                               "targets": (result.get("targets"), TARGET_LAYOUT, 1),
                               "cpg": (result.get("cpg"), CPG_LAYOUT, 1)}.get(attr, (None, None, 0))
        if rows is None or len(rows) == 0:
            channels[name] = logread.Channel(name, type_name, {}, np.zeros(0, dtype=np.int64))
            continue
        fields = _fields(np.asarray(rows, dtype=float), layout)
        fields["seq"] = np.arange(len(rows), dtype=np.int64)
        stamps = np.round(fields["t"] * 1e6).astype(np.int64) + after
        fields["utime"] = stamps
        if attr == "terrain":
            fields["kind"] = np.full(len(rows), result["terrain_kind"], dtype=np.int8)
        channels[name] = logread.Channel(name, type_name, fields, stamps)
    return logread.LogData(path=Path("<rollout>"), channels=channels)


def run(config=None, gait=None, schedule="", duration_s=20.0, refine=None, gait_library=None):
    """One rollout: (LogData, the module's summary without its arrays, the config as a dict).
    refine: {gait: {field: value}}, the learned foot-path refinements the library is trained
    with (FootPathRefinement); gait_library: a library file to load instead of training."""
    module = paths.rollout_module()
    config_path = str(config or paths.default_config())
    result = module.rollout(config=config_path, gait=gait, schedule=schedule, duration_s=float(duration_s),
                            refine=refine, gait_library=str(gait_library or ""))
    summary = {k: v for k, v in result.items() if k not in ("states", "targets", "cpg", "terrain")}
    return log_data(result), summary, yaml.safe_load(Path(config_path).read_text())


def terrain_height(config, x, y) -> np.ndarray:
    """The simulator's own terrain height h(x, y), m, for a config file's terrain section (the
    pybind11 module's terrain_height: hexapod::sim::Terrain, not a copy of its formula); x and
    y broadcast. 0 on flat ground and on a slope (simulated in its own frame)."""
    module = paths.rollout_module()
    return module.terrain_height(str(config or paths.default_config()), np.asarray(x, dtype=float),
                                 np.asarray(y, dtype=float))
