"""`tools/hexapod export LOG --format mcap`, read back with the `mcap` library.

On a real lock-step run (and on a synthetic log with every channel): each MCAP channel carries
its JSON Schema (the build's, for the LCM channels), every message validates against it
(`jsonschema`), the counts equal the LCM log's (counted with lcm.EventLog, not the exporter's
reader), every message's JSON rebuilds the LCM message to the very bytes logged, log times are
simulation time, and the /tf transforms composed from the world down put each foot where
HEXAPOD_STATE.foot_pos says within 1e-9 m, with the links where the leg kinematics put them.
"""
import json
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import jsonschema
import lcm
import numpy as np
import pytest
from mcap.reader import make_reader

import synthetic
from hexapod_tools import animate, constants, lcm_jsonschema, logread, scene, schema

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests" / "system"))

FOOT_TOLERANCE_M = 1e-9
TYPES = schema.message_types()


def tool(*args):
    return subprocess.run([sys.executable, "-m", "hexapod_tools", *map(str, args)], capture_output=True, text=True,
                          timeout=600)


def lcm_class(type_name):
    return getattr(__import__(f"hexapod.{type_name}", fromlist=[type_name]), type_name)


def read_mcap(path):
    """{topic: [(log_time, publish_time, dict)]} in file order, the schemas by topic, the summary."""
    messages, schemas = defaultdict(list), {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        for sch, channel, msg in reader.iter_messages(log_time_order=False):
            schemas[channel.topic] = (sch, channel)
            messages[channel.topic].append((msg.log_time, msg.publish_time, json.loads(msg.data)))
    return messages, schemas, summary


def lcm_events(log):
    """{channel: [payload]} as lcm.EventLog reads the log."""
    out = defaultdict(list)
    for ev in lcm.EventLog(str(log), "r"):
        out[ev.channel].append(ev.data)
    return out


def check_export(log, mcap_path):
    messages, schemas, summary = read_mcap(mcap_path)
    events = lcm_events(log)
    built = lcm_jsonschema.load()

    # The channels and their schemas.
    for topic, (sch, channel) in schemas.items():
        assert channel.message_encoding == "json" and sch.encoding == "jsonschema", topic
        jsonschema.Draft202012Validator.check_schema(json.loads(sch.data))
        if topic in schema.CHANNELS:
            assert sch.name == f"hexapod.{schema.CHANNELS[topic][1]}"
            assert sch.data.decode() == built[sch.name]
            assert channel.metadata["lcm_fingerprint"] == lcm_class(
                schema.CHANNELS[topic][1])._get_packed_fingerprint().hex()
    assert schemas[scene.TF_TOPIC][0].name == "foxglove.FrameTransform"
    assert schemas[scene.SCENE_TOPIC][0].name == "foxglove.SceneUpdate"

    # Every message validates against its channel's schema.
    for topic, items in messages.items():
        validator = jsonschema.Draft202012Validator(json.loads(schemas[topic][0].data))
        for _, _, body in items:
            validator.validate(body)

    # The counts are the LCM log's, channel by channel; the statistics record agrees.
    for name in schema.CHANNELS:
        assert len(messages.get(name, [])) == len(events.get(name, [])), name
    assert set(messages) - set(schema.CHANNELS) == {scene.TF_TOPIC, scene.SCENE_TOPIC}, "nothing else"
    stats = {summary.channels[cid].topic: n for cid, n in summary.statistics.channel_message_counts.items()}
    assert stats == {k: len(v) for k, v in messages.items()}

    # Every value round-trips: the JSON rebuilds the logged LCM bytes exactly.
    for name, (_, type_name) in schema.CHANNELS.items():
        cls = lcm_class(type_name)
        for (_, _, body), data in zip(messages.get(name, []), events.get(name, [])):
            rebuilt = cls()
            for field, value in lcm_jsonschema.dict_to_lcm_values(TYPES[type_name], body).items():
                setattr(rebuilt, field, value)
            assert rebuilt.encode() == data, name

    # Times: a state at its t; everything else at the t of the last state before it.
    states = messages[constants.STATE]
    for log_time, publish_time, body in states:
        assert log_time == publish_time == round(body["t"] * 1e9)
    order = []   # (topic, log_time) in the log's event order
    for ev in lcm.EventLog(str(log), "r"):
        order.append(ev.channel)
    sim_ns, cursor, expected = 0, defaultdict(int), defaultdict(list)
    for channel in order:
        if channel not in schema.CHANNELS:
            continue
        i = cursor[channel]
        cursor[channel] += 1
        if channel == constants.STATE:
            sim_ns = round(messages[channel][i][2]["t"] * 1e9)
        expected[channel].append(sim_ns)
    for name in schema.CHANNELS:
        assert [t for t, _, _ in messages.get(name, [])] == expected[name], name
    return messages


def compose(transforms):
    """World poses (position, rotation matrix) of every frame from FrameTransform dicts."""
    by_child = {tf["child_frame_id"]: tf for tf in transforms}
    poses = {"world": (np.zeros(3), np.eye(3))}

    def pose(frame):
        if frame not in poses:
            tf = by_child[frame]
            p, r = pose(tf["parent_frame_id"])
            t, q = tf["translation"], tf["rotation"]
            rq = animate.rotation([q["w"], q["x"], q["y"], q["z"]])
            poses[frame] = (p + r @ np.array([t["x"], t["y"], t["z"]]), r @ rq)
        return poses[frame]

    for frame in by_child:
        pose(frame)
    return poses


def check_scene(messages, config):
    states = messages[constants.STATE]
    tfs = defaultdict(list)
    for log_time, _, tf in messages[scene.TF_TOPIC]:
        tfs[log_time].append(tf)
    updates = {log_time: u for log_time, _, u in messages[scene.SCENE_TOPIC]}
    geometry = animate.Geometry(config)
    worst_foot = 0.0
    for log_time, _, state in states:
        transforms = tfs[log_time][-19:]   # a repeated state time: the last state's
        assert len(transforms) == 19
        stamp = transforms[0]["timestamp"]
        assert stamp["sec"] * 10 ** 9 + stamp["nsec"] == log_time
        poses = compose(transforms)
        body_r = animate.rotation(state["body_quat"])
        body_p = np.array(state["body_pos"])
        assert np.allclose(poses["body"][0], body_p, atol=1e-15, rtol=0)
        links = geometry.leg_points(np.array(state["q"]))   # hip, knee, foot in the body frame (kinematics)
        for leg in range(6):
            foot = np.array([state["foot_pos"][leg][k] for k in "xyz"])
            got = poses[scene.leg_frame(leg, "foot")][0]
            worst_foot = max(worst_foot, float(np.max(np.abs(got - foot))))
            for link, k in (("thigh", 0), ("shank", 1)):
                assert np.allclose(poses[scene.leg_frame(leg, link)][0], body_p + body_r @ links[leg][k],
                                   atol=1e-12, rtol=0), (leg, link)
            # The foot frame is parallel to the world.
            assert np.allclose(poses[scene.leg_frame(leg, "foot")][1], np.eye(3), atol=1e-12)
        update = updates[log_time]
        entities = {e["id"]: e for e in update["entities"]}
        assert set(entities) == {"body", "legs", "feet", "ground_forces", "ground"}
        spheres = entities["feet"]["spheres"]
        assert [[s["pose"]["position"][k] for k in "xyz"] for s in spheres] == \
            [[p[k] for k in "xyz"] for p in state["foot_pos"]]
        forces = [np.linalg.norm([f[k] for k in "xyz"]) for f in state["grf"]]
        assert len(entities["ground_forces"]["arrows"]) == sum(1 for f in forces if f > 1e-9)
        assert [c["color"] == scene.CONTACT_COLOR for c in spheres] == state["contact"]
    assert worst_foot <= FOOT_TOLERANCE_M, worst_foot
    return worst_foot


@pytest.fixture(scope="module")
def synthetic_log(tmp_path_factory):
    d = tmp_path_factory.mktemp("synthetic")
    synthetic.write_log(d / "hexapod.lcmlog", synthetic.Params(schedule=[(0.0, "tripod"), (2.0, "wave")],
                                                               duration_s=4.0))
    return d


def test_a_synthetic_log_with_every_channel_exports_whole_and_exact(synthetic_log, tmp_path):
    out = tmp_path / "s.mcap"
    result = tool("export", synthetic_log, "--format", "mcap", "--out", out)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "SOMETHING_ELSE, not a project channel, left out" in result.stdout
    assert result.stdout.strip().splitlines()[-1] == f"export: {out}"
    messages = check_export(synthetic_log / "hexapod.lcmlog", out)
    assert all(len(messages[name]) > 0 for name in schema.CHANNELS), {k: len(v) for k, v in messages.items()}
    check_scene(messages, logread.load_config(synthetic_log))


def test_csv_stays_the_default_and_a_file_that_is_not_a_log_is_refused(synthetic_log, tmp_path):
    result = tool("export", synthetic_log, "--out", tmp_path / "csv")
    assert result.returncode == 0 and (tmp_path / "csv" / "HEXAPOD_STATE.csv").exists(), result.stderr
    junk = tmp_path / "junk.lcmlog"
    junk.write_bytes(b"not a log at all" * 10)
    refused = tool("export", junk, "--format", "mcap", "--out", tmp_path / "j.mcap")
    assert refused.returncode == 2 and "not an LCM log" in refused.stderr and not (tmp_path / "j.mcap").exists()


def test_channels_and_no_scene_select_what_is_written(synthetic_log, tmp_path):
    out = tmp_path / "f.mcap"
    result = tool("export", synthetic_log, "--format", "mcap", "--out", out, "--channels", "HEXAPOD_(STATE|CPG)",
                  "--no-scene")
    assert result.returncode == 0, result.stderr
    messages, _, _ = read_mcap(out)
    assert set(messages) == {constants.STATE, constants.CPG}


def test_the_scene_schemas_name_only_fields_that_the_foxglove_sdk_types_have():
    """Each field of the JSON Schemas in scene.TYPES is accepted by the Foxglove SDK's class of
    the same type (an unknown keyword argument would be refused), and every argument of the SDK's
    class is in the schema."""
    import inspect
    import re
    import foxglove.messages as fm
    stub = (Path(fm.__file__).parents[1] / "_foxglove_py" / "messages.pyi").read_text()
    for name, fields in scene.TYPES.items():
        if name in ("Time", "Duration"):
            continue
        cls = getattr(fm, name)
        def default(spec):
            if isinstance(spec, str):
                return None                     # a nested message: the SDK's default
            if isinstance(spec, list):
                return []
            if spec.get("contentEncoding") == "base64":
                return b""
            return {"number": 0.0, "integer": 0, "boolean": False, "string": ""}[spec["type"]]
        cls(**{f: default(spec) for f, spec in fields if not (isinstance(spec, list) and isinstance(spec[0], tuple))})
        block = stub.split(f"\nclass {name}:", 1)[1].split("\nclass ", 1)[0]
        args = re.findall(r"(\w+):\s", block.split("def __new__(", 1)[1].split(") ->", 1)[0])
        assert sorted(args) == sorted(f for f, _ in fields), name
    assert inspect.isclass(fm.SceneUpdate)


@pytest.fixture(scope="module")
def lockstep_run():
    from system_support import OUT, run
    out = OUT / "mcap_export_lockstep"
    result = run(out, "--mode", "lockstep", "--schedule", "0:tripod,2:wave", "--duration", 4, "--quiet")
    assert result.returncode == 0, result.stdout + result.stderr
    return out


def test_an_mcap_of_a_real_lockstep_run_reads_back_whole_exact_and_with_the_feet_in_place(lockstep_run, tmp_path):
    out = tmp_path / "run.mcap"
    result = tool("export", lockstep_run, "--format", "mcap", "--out", out)
    assert result.returncode == 0, result.stdout + result.stderr
    messages = check_export(lockstep_run / "hexapod.lcmlog", out)
    for name in (constants.STATE, constants.JOINT_TARGETS, constants.CPG, constants.SIM_STATS):
        assert len(messages[name]) > 0, name
    worst = check_scene(messages, logread.load_config(lockstep_run))
    print(f"{len(messages[constants.STATE])} states; worst foot frame vs foot_pos {worst:.3g} m")
    # In lock-step the controller's t is the simulation time: a target's log time is its own t.
    for log_time, _, target in messages[constants.JOINT_TARGETS]:
        assert log_time == round(target["t"] * 1e9)
