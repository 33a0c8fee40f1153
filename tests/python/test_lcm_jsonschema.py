"""The JSON Schemas generated from lcmtypes/*.lcm (tools/hexapod_tools/lcm_jsonschema.py): what
the build wrote, what they say about each field, that Foxglove can read them, and that the JSON
form of a message round-trips to the same LCM bytes."""
import json
import math
import random
import re
import subprocess
import sys
from pathlib import Path

import jsonschema
import pytest

import hexapod
from hexapod_tools import lcm_jsonschema, paths, schema

ROOT = Path(__file__).resolve().parents[2]
LCM_FILES = sorted((ROOT / "lcmtypes").glob("*.lcm"))
TYPES = schema.message_types()


def generated():
    return lcm_jsonschema.generate(LCM_FILES)


def lcm_class(type_name):
    return getattr(__import__(f"hexapod.{type_name}", fromlist=[type_name]), type_name)


def test_the_build_wrote_one_schema_per_type_and_they_are_the_generators_output():
    built = lcm_jsonschema.load()
    assert set(built) == {f"hexapod.{name}" for name in TYPES}
    for name, s in generated().items():
        assert built[name] == lcm_jsonschema.schema_text(s), f"{name}: the build's schema is stale"


def test_the_generator_runs_on_the_system_python_without_the_venv(tmp_path):
    """What lcmtypes/CMakeLists.txt runs: only the standard library."""
    python = "/usr/bin/python3" if Path("/usr/bin/python3").exists() else sys.executable
    subprocess.run([python, "-B", "-m", "hexapod_tools.lcm_jsonschema", "--out", str(tmp_path), *map(str, LCM_FILES)],
                   check=True, cwd=ROOT / "tools", env={"PATH": "/usr/bin:/bin", "PYTHONPATH": str(ROOT / "tools")})
    assert sorted(p.name for p in tmp_path.glob("*.json")) == sorted(f"hexapod.{n}.json" for n in TYPES)


@pytest.mark.parametrize("type_name", sorted(TYPES))
def test_each_field_has_its_name_order_unit_and_shape(type_name):
    s = generated()[f"hexapod.{type_name}"]
    jsonschema.Draft202012Validator.check_schema(s)
    mtype = TYPES[type_name]
    assert s["title"] == f"hexapod.{type_name}" and s["type"] == "object"
    assert list(s["properties"]) == [f.name for f in mtype.fields]
    assert s["required"] == [f.name for f in mtype.fields] and s["additionalProperties"] is False
    assert s["description"]
    text = (ROOT / "lcmtypes" / f"{type_name}.lcm").read_text()
    for f in mtype.fields:
        p = s["properties"][f.name]
        assert p.get("unit", "") == f.unit, f.name
        comment = re.search(rf"^\s*\w+\s+{f.name}\s*(?:\[\s*\d+\s*\])*\s*;\s*//\s*(.*)$", text, re.M).group(1).strip()
        assert p["description"] == comment
        node = p
        for depth, size in enumerate(f.dims):
            if depth == 0:
                assert node["type"] == "array" and node["minItems"] == node["maxItems"] == size, f.name
                node = node["items"]
            else:
                assert node["type"] == "object" and node["required"] == lcm_jsonschema.axis_names(size)
                node = node["properties"][lcm_jsonschema.axis_names(size)[0]]
        expected = {"double": "number", "float": "number", "boolean": "boolean", "string": "string"}.get(
            f.lcm_type, "integer")
        assert node["type"] == expected, f.name
        if f.lcm_type == "int8_t":
            assert (node["minimum"], node["maximum"]) == (-128, 127)
        if f.lcm_type == "int64_t":
            assert (node["minimum"], node["maximum"]) == (-(1 << 63), (1 << 63) - 1)


def test_the_constants_name_the_values_of_their_field():
    s = generated()
    gait = s["hexapod.joint_targets_t"]["properties"]["gait"]["oneOf"]
    assert {(o["title"], o["const"]) for o in gait} == {
        (n, getattr(hexapod.joint_targets_t, n)) for n in ("TRIPOD", "RIPPLE", "WAVE", "STAND")}
    watchdog = s["hexapod.loop_stats_t"]["properties"]["watchdog"]["oneOf"]
    assert {(o["title"], o["const"]) for o in watchdog} == {
        (n, getattr(hexapod.loop_stats_t, n)) for n in
        ("WATCHDOG_WAITING", "WATCHDOG_OK", "WATCHDOG_HOLDING", "WATCHDOG_STANDING")}
    assert all(o.get("description") for o in watchdog)
    kind = s["hexapod.terrain_under_feet_t"]["properties"]["kind"]["oneOf"]
    assert {(o["title"], o["const"]) for o in kind} == {
        (n, getattr(hexapod.terrain_under_feet_t, n)) for n in ("KIND_STEPS", "KIND_HEIGHTFIELD")}
    # cpg_state_t.gait has no constants of its own: plain integer.
    assert "oneOf" not in s["hexapod.cpg_state_t"]["properties"]["gait"]


def foxglove_readable(node, path="$"):
    """The rules of Foxglove's JSON Schema reader (its parseJsonSchema): an object has
    properties; each property is boolean, string (plain or base64), number, integer, object, an
    array of one of those but not of arrays, or a oneOf of numeric consts; nothing else."""
    assert node.get("type") == "object" and isinstance(node.get("properties"), dict), path
    for name, p in node["properties"].items():
        where = f"{path}.{name}"
        if "oneOf" in p:
            assert all(isinstance(o.get("const"), (int, float)) for o in p["oneOf"]), where
            continue
        kind = p.get("type")
        assert kind in ("boolean", "string", "number", "integer", "object", "array"), where
        if kind == "string":
            assert p.get("contentEncoding") in (None, "base64"), where
        if kind == "object":
            foxglove_readable(p, where)
        if kind == "array":
            item = p["items"]
            assert item.get("type") in ("boolean", "string", "number", "integer", "object"), where
            if item["type"] == "object":
                foxglove_readable(item, where + "[]")


def test_foxglove_can_read_every_schema():
    from hexapod_tools.scene import type_schema
    for s in generated().values():
        foxglove_readable(s)
    foxglove_readable(type_schema("FrameTransform"))
    foxglove_readable(type_schema("SceneUpdate"))


def random_message(type_name, rng):
    msg = lcm_class(type_name)()
    for f in TYPES[type_name].fields:
        def value():
            if f.lcm_type in ("double", "float"):
                return rng.choice([rng.uniform(-1e3, 1e3), rng.random() * 1e-300, -0.0, 1 / 3, 2.0 ** 60])
            if f.lcm_type == "boolean":
                return rng.random() < 0.5
            if f.lcm_type == "string":
                return rng.choice(["tripod", "wave", "ripple", "stand"])
            if f.name in ("gait", "watchdog"):
                return rng.randrange(4)
            if f.name == "action":  # leg_command_t's ACTION_ constants, 0-2
                return rng.randrange(3)
            if f.name == "kind":  # terrain_under_feet_t's KIND_ constants, 2 and 3
                return rng.choice([2, 3])
            lo, hi = {"int8_t": (-128, 127), "int64_t": (-(1 << 63), (1 << 63) - 1)}.get(f.lcm_type, (0, 255))
            return rng.randint(lo, hi)
        if not f.dims:
            setattr(msg, f.name, value())
        elif len(f.dims) == 1:
            setattr(msg, f.name, [value() for _ in range(f.dims[0])])
        else:
            setattr(msg, f.name, [[value() for _ in range(f.dims[1])] for _ in range(f.dims[0])])
    return msg


@pytest.mark.parametrize("type_name", sorted(TYPES))
def test_a_message_round_trips_through_json_to_the_same_lcm_bytes(type_name):
    rng = random.Random(17)
    cls = lcm_class(type_name)
    validator = jsonschema.Draft202012Validator(generated()[f"hexapod.{type_name}"])
    for _ in range(200):
        original = random_message(type_name, rng)
        data = original.encode()
        decoded = cls.decode(data)
        for f in TYPES[type_name].fields:   # lcm-gen decodes boolean arrays as a one-shot map
            if f.dims and not isinstance(getattr(decoded, f.name), (list, tuple)):
                setattr(decoded, f.name, list(getattr(decoded, f.name)))
        text = json.dumps(lcm_jsonschema.message_dict(TYPES[type_name], decoded), allow_nan=False)
        back = json.loads(text)
        validator.validate(back)
        rebuilt = cls()
        for name, v in lcm_jsonschema.dict_to_lcm_values(TYPES[type_name], back).items():
            setattr(rebuilt, name, v)
        assert rebuilt.encode() == data


def test_a_non_finite_double_is_written_as_null_counted_and_does_not_validate():
    msg = random_message("robot_state_t", random.Random(1))
    msg.t = math.nan
    msg.body_pos = [math.inf, 0.0, 0.0]
    counter = lcm_jsonschema.NonFinite()
    d = lcm_jsonschema.message_dict(TYPES["robot_state_t"], msg, counter)
    assert d["t"] is None and d["body_pos"][0] is None and counter.count == 2
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(d, generated()["hexapod.robot_state_t"])


def test_load_says_how_to_get_the_schemas_when_the_build_has_none(tmp_path):
    with pytest.raises(SystemExit, match="tools/hexapod build"):
        lcm_jsonschema.load(tmp_path)
    assert paths.build_dir().exists()
