"""JSON Schemas of the LCM types, generated at build time from lcmtypes/*.lcm, and the JSON form
of a message that they describe.

    python3 -m hexapod_tools.lcm_jsonschema --out BUILD/lcmtypes/jsonschema lcmtypes/*.lcm

writes one `hexapod.TYPE.json` per struct (lcmtypes/CMakeLists.txt runs it beside lcm-gen, so
the schemas land in the build tree and are never committed). `tools/hexapod export --format
mcap` and `tools/hexapod foxglove` give each channel its type's schema, with the message
encoding "json", so that Foxglove decodes the messages without a plugin.

What a schema says, read from the `.lcm` file (the one place the fields are written down):
- `title` the LCM type's full name (`hexapod.robot_state_t`), `description` the comment above
  the struct;
- one property per field, all required, no others (`additionalProperties: false`), each with
  the field's comment as `description` and its unit (the comment's text before the first comma,
  when it is a unit: `schema.KNOWN_UNITS`) as `unit`, an annotation keyword that validators and
  Foxglove ignore;
- the JSON type of the LCM type: `integer` with the range of its width for int8_t .. int64_t
  and byte, `number` for float and double, `boolean`, `string`;
- a field that the struct's constants enumerate (`int8_t gait` with `TRIPOD = 0`, ...;
  `watchdog` with `WATCHDOG_OK = 1`, ...) as `oneOf` its constants, each with `title` and
  `const`: Foxglove shows these as named values;
- a fixed-size array as `array` with `minItems` = `maxItems` = its length. Foxglove reads no
  arrays of arrays, so in a 2-D array (`foot_pos[6][3]`) each inner row is an object whose
  keys are the axis names `x`, `y`, `z` (a length other than 3 is keyed "0", "1", ...):
  `foot_pos[2].z` in Foxglove is `foot_pos[2][2]` in LCM.

Numbers are written as Python writes floats (`repr`), so every finite double round-trips
exactly. JSON has no NaN or infinity: such a value is written as null (which the schema,
type number, does not allow) and counted, so that it cannot pass unnoticed.
"""
import argparse
import json
import math
import re
import sys
from pathlib import Path

try:
    from . import schema
except ImportError:  # run as a script from the build, without the package
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from hexapod_tools import schema  # type: ignore

JSON_SCHEMA_DIALECT = "https://json-schema.org/draft/2020-12/schema"

_INTEGER_RANGES = {
    "int8_t": (-(1 << 7), (1 << 7) - 1),
    "int16_t": (-(1 << 15), (1 << 15) - 1),
    "int32_t": (-(1 << 31), (1 << 31) - 1),
    "int64_t": (-(1 << 63), (1 << 63) - 1),
    "byte": (0, 255),
}
_PACKAGE = re.compile(r"^\s*package\s+([\w.]+)\s*;")
_STRUCT = re.compile(r"^\s*struct\s+(\w+)")
_CONST = re.compile(r"^\s*const\s+(\w+)\s+(\w+)\s*=\s*([-+\w.]+)\s*;\s*(?://\s*(.*))?$")
_FIELD = re.compile(r"^\s*(\w+)\s+(\w+)\s*((?:\[\s*\d+\s*\])*)\s*;\s*(?://\s*(.*))?$")


def axis_names(size: int) -> list:
    """Keys of an inner row of a 2-D array: x, y, z for 3, else "0", "1", ..."""
    return ["x", "y", "z"] if size == 3 else [str(i) for i in range(size)]


def parse_lcm_text(text: str) -> list:
    """The structs of one .lcm file with what the JSON Schema needs beyond `schema.parse_lcm`:
    [{name, full_name, description, fields: [(schema.Field, comment)], constants: [(type, name,
    value, comment)]}], in file order."""
    fields_by_type = schema.parse_lcm(text)
    package, structs, current, doc = "", [], None, []
    for line in text.splitlines():
        stripped = line.strip()
        m = _PACKAGE.match(line)
        if m:
            package = m.group(1)
            continue
        m = _STRUCT.match(line)
        if m:
            current = {"name": m.group(1), "full_name": f"{package}.{m.group(1)}" if package else m.group(1),
                       "description": " ".join(doc).strip(), "comments": {}, "constants": []}
            doc = []
            continue
        if current is None:
            if stripped.startswith("//"):
                doc.append(stripped[2:].strip())
            elif not stripped:
                pass
            else:
                doc = []
            continue
        if stripped.startswith("}"):
            mtype = fields_by_type[current["name"]]
            current["fields"] = [(f, current["comments"].get(f.name, "")) for f in mtype.fields]
            del current["comments"]
            structs.append(current)
            current = None
            continue
        m = _CONST.match(line)
        if m:
            ctype, cname, value, comment = m.groups()
            current["constants"].append((ctype, cname, int(value, 0), (comment or "").strip()))
            continue
        m = _FIELD.match(line)
        if m:
            current["comments"][m.group(2)] = (m.group(4) or "").strip()
    return structs


def _scalar(lcm_type: str) -> dict:
    if lcm_type in _INTEGER_RANGES:
        lo, hi = _INTEGER_RANGES[lcm_type]
        return {"type": "integer", "minimum": lo, "maximum": hi}
    if lcm_type in ("double", "float"):
        return {"type": "number"}
    if lcm_type == "boolean":
        return {"type": "boolean"}
    if lcm_type == "string":
        return {"type": "string"}
    raise ValueError(f"LCM type {lcm_type} has no JSON Schema here (nested structs are not used)")


def _enumerating_constants(field, struct) -> list:
    """The struct's constants that name the values of this field: those of its type whose names
    start with the field's name in capitals (WATCHDOG_OK for watchdog), else, when the field is
    the struct's only scalar field of the constants' type and no constant carries a field's
    prefix, all constants of that type (TRIPOD .. STAND for joint_targets_t.gait)."""
    if field.dims or field.lcm_type not in _INTEGER_RANGES:
        return []
    same_type = [c for c in struct["constants"] if c[0] == field.lcm_type]
    prefixed = [c for c in same_type if c[1].startswith(field.name.upper() + "_")]
    if prefixed:
        return prefixed
    fields = [f for f, _ in struct["fields"]]
    alone = sum(1 for f in fields if f.lcm_type == field.lcm_type and not f.dims) == 1
    claimed = any(c[1].startswith(f.name.upper() + "_") for f in fields for c in same_type)
    return same_type if alone and not claimed else []


def _field_schema(field, comment, struct) -> dict:
    item = _scalar(field.lcm_type)
    named = _enumerating_constants(field, struct)
    if named:
        item = dict(item, oneOf=[dict({"title": name, "const": value}, **({"description": text} if text else {}))
                                 for _, name, value, text in named])
    node = item
    dims = list(field.dims)
    # Inner dimensions (all but the outermost) become objects keyed by axis name.
    for size in reversed(dims[1:]):
        keys = axis_names(size)
        node = {"type": "object", "properties": {k: node for k in keys}, "required": keys,
                "additionalProperties": False}
    if dims:
        node = {"type": "array", "items": node, "minItems": dims[0], "maxItems": dims[0]}
    out = dict(node)
    if comment:
        out["description"] = comment
    if field.unit:
        out["unit"] = field.unit
    return out


def struct_schema(struct: dict) -> dict:
    """The JSON Schema of one struct from `parse_lcm_text`."""
    properties = {f.name: _field_schema(f, comment, struct) for f, comment in struct["fields"]}
    out = {
        "$schema": JSON_SCHEMA_DIALECT,
        "title": struct["full_name"],
        "type": "object",
        "properties": properties,
        "required": [f.name for f, _ in struct["fields"]],
        "additionalProperties": False,
    }
    if struct["description"]:
        out["description"] = struct["description"]
    return out


def generate(lcm_files) -> dict:
    """{full type name: JSON Schema} of every struct in the given .lcm files."""
    out = {}
    for path in sorted(Path(p) for p in lcm_files):
        for struct in parse_lcm_text(path.read_text()):
            out[struct["full_name"]] = struct_schema(struct)
    return out


def schema_text(s: dict) -> str:
    """The bytes written to the build tree and into MCAP/WebSocket schema records."""
    return json.dumps(s, indent=1, sort_keys=False) + "\n"


def write(lcm_files, out_dir) -> list:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for name, s in generate(lcm_files).items():
        path = out_dir / f"{name}.json"
        text = schema_text(s)
        if not path.exists() or path.read_text() != text:
            path.write_text(text)
        written.append(path)
    return written


def schema_dir():
    from . import paths
    return paths.build_dir() / "lcmtypes" / "jsonschema"


def load(directory=None) -> dict:
    """{full type name: schema text} from the build tree (what the build generated)."""
    directory = Path(directory) if directory else schema_dir()
    files = sorted(directory.glob("*.json")) if directory.is_dir() else []
    if not files:
        raise SystemExit(f"the JSON Schemas of the LCM types are missing ({directory}): run tools/hexapod build")
    return {p.name[:-len(".json")]: p.read_text() for p in files}


# ---- the JSON form of a message --------------------------------------------------------------

class NonFinite:
    """Counts the non-finite doubles written as null."""

    def __init__(self):
        self.count = 0


def _number(v, nonfinite):
    if isinstance(v, float) and not math.isfinite(v):
        if nonfinite is not None:
            nonfinite.count += 1
        return None
    return v


def field_value(field, value, nonfinite=None):
    """The JSON value of one decoded LCM field (lists of lists for 2-D arrays, as lcm-gen's
    Python types give them)."""
    if not field.dims:
        return _number(value, nonfinite) if field.lcm_type in ("double", "float") else _plain(value)
    numeric = field.lcm_type in ("double", "float")

    def convert(v, depth):
        if depth == len(field.dims):
            return _number(float(v), nonfinite) if numeric else _plain(v)
        items = [convert(x, depth + 1) for x in v]
        if depth == 0:
            return items
        return dict(zip(axis_names(field.dims[depth]), items))

    return convert(value, 0)


def _plain(v):
    if isinstance(v, bool):
        return v
    if isinstance(v, int):
        return int(v)
    if isinstance(v, float):
        return float(v)
    if isinstance(v, (bytes, bytearray)):
        return v.decode("utf-8", "replace")
    return v


def message_dict(mtype, msg, nonfinite=None) -> dict:
    """The JSON form of a decoded message (an lcm-gen object): its fields, in order."""
    return {f.name: field_value(f, getattr(msg, f.name), nonfinite) for f in mtype.fields}


def dict_to_lcm_values(mtype, data) -> dict:
    """The inverse of `message_dict`: {field: value as lcm-gen holds it (lists of lists)}."""
    out = {}
    for f in mtype.fields:
        v = data[f.name]
        if len(f.dims) > 1:
            def back(x, depth):
                if depth == len(f.dims):
                    return x
                items = x if depth == 0 else [x[k] for k in axis_names(f.dims[depth])]
                return [back(i, depth + 1) for i in items]
            v = back(v, 0)
        out[f.name] = v
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="lcm_jsonschema", description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, help="directory for hexapod.TYPE.json")
    parser.add_argument("lcm_files", nargs="+")
    args = parser.parse_args(argv)
    write(args.lcm_files, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
