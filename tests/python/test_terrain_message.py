"""The terrain under the feet (issue 15, item 3): the simulator's height function through the
pybind11 module (terrain_height), HEXAPOD_TERRAIN (terrain_under_feet_t) from the in-process
rollout and decoded from a log, and the report and the animation drawing steps and
heightfields (docs/terrain.md, docs/lcm-types.md)."""
import json

import lcm
import numpy as np
import pytest
import yaml

import hexapod
from hexapod_tools import animate, constants, logread, metrics, paths, report, rollout, schema

# A 3 cm block from x = 0.3 m to 0.9 m, each riser 5 mm wide from its edge on.
BLOCK = {"kind": "steps", "steps_pattern": "blocks", "steps_height_m": 0.03, "steps_first_m": 0.3,
         "steps_spacing_m": 0.6, "steps_count": 2, "steps_edge_m": 0.005}
HEIGHTFIELD = {"kind": "heightfield", "heightfield_rms_m": 0.01, "heightfield_correlation_m": 0.1,
               "heightfield_seed": 2, "heightfield_flat_until_m": 0.3}


def config_with(tmp_path, name, **terrain):
    config = yaml.safe_load(paths.default_config().read_text())
    config["terrain"].update(terrain)
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(config, sort_keys=False))
    return path


@pytest.fixture(scope="module")
def configs(tmp_path_factory):
    d = tmp_path_factory.mktemp("terrain_configs")
    return {"block": config_with(d, "block", **BLOCK),
            "stairs": config_with(d, "stairs", **dict(BLOCK, steps_pattern="stairs")),
            "heightfield": config_with(d, "heightfield", **HEIGHTFIELD),
            "slope": config_with(d, "slope", kind="slope", slope_pitch_deg=10.0),
            "flat": paths.default_config()}


def test_the_binding_gives_the_simulators_heights_of_a_steps_terrain(configs):
    # before the first edge, at it, halfway up the riser, on the tread, just past the second
    # edge's riser, behind the robot
    x = np.array([0.0, 0.3, 0.3025, 0.5, 0.8999, 0.9051, 1.5, -1.0])
    y = np.array([0.0, 0.1, -0.2, 0.3, 0.0, 0.0, 0.7, 0.0])
    block = rollout.terrain_height(configs["block"], x, y)
    assert block.shape == x.shape
    assert block[0] == 0.0 and block[1] == 0.0 and block[7] == 0.0, "flat before the first edge"
    assert block[2] == pytest.approx(0.015, abs=1e-12), "the quintic riser is halfway up halfway along"
    assert block[3] == pytest.approx(0.03, abs=1e-15) and block[4] == pytest.approx(0.03, abs=1e-15)
    assert abs(block[5]) < 1e-12 and abs(block[6]) < 1e-12, "the block ends: back down to 0"
    stairs = rollout.terrain_height(configs["stairs"], x, y)
    assert stairs[3] == pytest.approx(0.03, abs=1e-15)
    assert stairs[6] == pytest.approx(0.06, abs=1e-15), "stairs rise at every edge"
    # Steps run across x: the height does not depend on y.
    assert np.array_equal(rollout.terrain_height(configs["block"], 0.5, np.linspace(-2, 2, 9)), np.full(9, block[3]))


def test_the_binding_broadcasts_and_is_zero_on_planar_terrain(configs):
    X, Y = np.meshgrid(np.linspace(-1, 2, 7), np.linspace(-1, 1, 5))
    for kind in ("flat", "slope"):
        assert np.array_equal(rollout.terrain_height(configs[kind], X, Y), np.zeros((5, 7))), kind
    h = rollout.terrain_height(configs["heightfield"], X, Y)
    assert h.shape == (5, 7)
    assert np.all(h[:, X[0] < 0.3] == 0.0), "flat before heightfield_flat_until_m"
    assert np.std(h[:, X[0] > 0.5]) > 1e-3, "a 1 cm RMS field beyond it"
    col = rollout.terrain_height(configs["heightfield"], X[:1, :], Y[:, :1])  # (1, 7) against (5, 1)
    assert np.array_equal(col, h)
    with pytest.raises(ValueError):
        rollout.terrain_height(paths.default_config().parent / "no-such.yaml", 0.0, 0.0)


@pytest.fixture(scope="module")
def block_run(configs):
    return rollout.run(config=configs["block"], gait="tripod", duration_s=4.0)


def test_a_rollout_on_steps_returns_the_terrain_under_each_foot_of_each_state(configs, block_run):
    data, summary, _ = block_run
    assert summary["completed"] and not summary["fell"], summary
    st, tr = data.state, data.terrain
    assert tr.type_name == "terrain_under_feet_t"
    assert len(tr) == len(st) > 300
    assert np.array_equal(tr.seq, st.seq) and np.array_equal(tr.utime, st.utime) and np.array_equal(tr.t, st.t)
    assert np.all(tr.kind == hexapod.terrain_under_feet_t.KIND_STEPS)
    feet = np.asarray(st.foot_pos)
    # The heights are the simulator's surface under each foot tip, bit for bit.
    assert np.array_equal(tr.height, rollout.terrain_height(configs["block"], feet[:, :, 0], feet[:, :, 1]))
    # The robot walked onto the block: some feet stood on its tread, others not yet.
    on_tread = np.isclose(tr.height, 0.03, atol=1e-9)
    assert on_tread.any() and (tr.height == 0.0).any()
    # Where the surface is level the normal is straight up and the clearance is z above it.
    level = np.isclose(tr.normal[:, :, 2], 1.0, atol=0, rtol=0)
    assert level.mean() > 0.9
    assert np.allclose(tr.clearance[level], feet[:, :, 2][level] - tr.height[level], atol=1e-15)
    assert np.allclose(np.linalg.norm(tr.normal, axis=2), 1.0, atol=1e-12)
    # A foot in contact on the tread is in the ground there (the spring's mm), not 3 cm under it.
    stance = np.asarray(st.contact) & on_tread
    assert stance.any()
    assert np.all(np.abs(tr.clearance[stance]) < 0.01)


def test_on_flat_ground_and_slopes_a_rollout_has_no_terrain_messages(configs):
    for kind in ("flat", "slope"):
        data, summary, _ = rollout.run(config=configs[kind], gait="tripod", duration_s=0.5)
        assert len(data.state) == 51 and len(data.terrain) == 0, kind


def write_log(path, data):
    """An LCM log of a rollout's states and terrain messages, in the order the simulator node
    publishes them (each state, then its terrain), encoded with the generated types."""
    log = lcm.EventLog(str(path), "w", overwrite=True)
    st, tr = data.state, data.terrain
    state_fields = [f.name for f in schema.message_types()["robot_state_t"].fields]
    terrain_fields = [f.name for f in schema.message_types()["terrain_under_feet_t"].fields]
    for i in range(len(st)):
        s = hexapod.robot_state_t()
        for name in state_fields:
            v = st.fields[name][i]
            setattr(s, name, v.tolist() if isinstance(v, np.ndarray) else v.item())
        log.write_event(int(st.utime[i]), constants.STATE, s.encode())
        m = hexapod.terrain_under_feet_t()
        for name in terrain_fields:
            v = tr.fields[name][i]
            setattr(m, name, v.tolist() if isinstance(v, np.ndarray) else v.item())
        log.write_event(int(st.utime[i]), constants.TERRAIN, m.encode())
    log.close()


def test_a_log_with_the_terrain_channel_decodes_to_what_the_rollout_returned(block_run, tmp_path):
    data, _, _ = block_run
    path = tmp_path / "hexapod.lcmlog"
    write_log(path, data)
    for bulk in (True, False):
        read = logread.read_log(path, progress=False, bulk=bulk)
        assert not read.partial and not read.unknown_channels, read.error
        tr = read.terrain
        assert len(tr) == len(data.terrain)
        for name in ("seq", "utime", "t", "kind", "height", "normal", "clearance"):
            assert np.array_equal(tr.fields[name], data.terrain.fields[name]), (bulk, name)
    assert logread.seq_gaps(read)[constants.TERRAIN] == []
    counts = logread.channel_counts(read)[constants.TERRAIN]
    assert counts["count"] == len(data.state) and counts["first"] == 0


@pytest.fixture(scope="module")
def heightfield_run(configs):
    data, summary, _ = rollout.run(config=configs["heightfield"], gait="tripod", duration_s=4.0)
    assert summary["completed"], summary
    return data


def test_the_report_draws_the_terrain_of_a_heightfield_run(configs, heightfield_run, tmp_path, monkeypatch):
    calls = []
    real = rollout.terrain_height

    def recorded(config, x, y):
        calls.append((str(config), np.array(x, dtype=float), np.array(y, dtype=float)))
        return real(config, x, y)
    monkeypatch.setattr(rollout, "terrain_height", recorded)
    summary = report.build_report(tmp_path / "hexapod.lcmlog", tmp_path / "report",
                                  config_path=configs["heightfield"], data=heightfield_run)
    assert (tmp_path / "report" / "terrain.png").stat().st_size > 10_000
    assert "terrain.png" in summary["figures"]
    assert summary["channels"][constants.TERRAIN]["count"] == len(heightfield_run.state)
    # The profile is the simulator's height along the body's path, over the x it walked.
    assert [c[0] for c in calls] == [str(configs["heightfield"])]
    xs = calls[0][1]
    body_x = np.asarray(heightfield_run.state.body_pos)[:, 0]
    assert xs.min() <= body_x.min() and xs.max() >= body_x.max() > 0.5
    json.loads((tmp_path / "report" / "summary.json").read_text())


def test_the_report_on_flat_ground_draws_the_plane_without_the_binding(tmp_path, monkeypatch):
    data, _, _ = rollout.run(gait="tripod", duration_s=1.0)
    monkeypatch.setattr(rollout, "terrain_height", lambda *a: pytest.fail("planar terrain needs no height function"))
    report.build_report(tmp_path / "hexapod.lcmlog", tmp_path / "report", config_path=paths.default_config(),
                        data=data)
    assert (tmp_path / "report" / "terrain.png").exists()
    height, clearance, source = metrics.terrain_under_feet(data, np.ones(len(data.state), bool))
    assert np.array_equal(height, np.zeros((len(data.state), 6)))
    assert np.array_equal(clearance, np.asarray(data.state.foot_pos)[:, :, 2])
    assert "no HEXAPOD_TERRAIN" in source


def test_the_animation_draws_the_heightfield_around_the_robot(configs, heightfield_run, tmp_path, monkeypatch):
    calls = []
    real = rollout.terrain_height

    def recorded(config, x, y):
        calls.append((np.array(x, dtype=float), np.array(y, dtype=float)))
        return real(config, x, y)
    monkeypatch.setattr(rollout, "terrain_height", recorded)
    out = tmp_path / "hf.gif"
    n = animate.animate(tmp_path / "hexapod.lcmlog", out, fps=5, start=2.0, end=4.0,
                        config_path=str(configs["heightfield"]), dpi=40, data=heightfield_run)
    assert n == 11 and out.stat().st_size > 5_000
    assert calls, "the ground is drawn from the simulator's height function"
    body = np.asarray(heightfield_run.state.body_pos)
    for x, y in calls:  # each patch is around the body, at the sampling the risers need
        assert x.shape == (animate.PATCH_Y_SAMPLES, animate.PATCH_X_SAMPLES)
        cx, cy = x.mean(), y.mean()
        assert np.min(np.hypot(body[:, 0] - cx, body[:, 1] - cy)) < animate.PATCH_SNAP_M
    assert max(x.max() for x, _ in calls) > 0.6, "the patch follows the robot onto the field"
