"""The project's LCM schema as data: channels, their types, and each field's shape and unit.

The `.lcm` files in lcmtypes/ are the one place where fields and units are
written down (`double body_pos[3]; // m, ...`: the unit is the comment's text
before its first comma). This module reads them so that the log reader can
decode fixed-size messages in bulk with numpy and the exporter can put units
in column names, without a second copy of the schema to keep in step.
"""
import re
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from . import constants, paths

# channel -> (attribute on LogData, lcm type name)
CHANNELS = {
    constants.STATE: ("state", "robot_state_t"),
    constants.TERRAIN: ("terrain", "terrain_under_feet_t"),
    constants.JOINT_TARGETS: ("targets", "joint_targets_t"),
    constants.CPG: ("cpg", "cpg_state_t"),
    constants.GAIT_COMMAND: ("commands", "gait_command_t"),
    constants.GAIT_COMMAND_V2: ("commands_v2", "gait_command_v2_t"),
    constants.LEG_COMMAND: ("leg_commands", "leg_command_t"),
    constants.CONTROLLER_STATS: ("controller_stats", "loop_stats_t"),
    constants.SIM_STATS: ("sim_stats", "loop_stats_t"),
}

# Units that may appear first in a field comment; anything else is prose, not a unit.
KNOWN_UNITS = {"1", "m", "s", "us", "ns", "rad", "rad/s", "m/s", "N", "N m", "kg", "Hz"}

_NUMPY_BASE = {
    "int8_t": "i1", "int16_t": ">i2", "int32_t": ">i4", "int64_t": ">i8",
    "float": ">f4", "double": ">f8", "boolean": "i1", "byte": "u1",
}

_FIELD = re.compile(r"^\s*(\w+)\s+(\w+)\s*((?:\[\s*\d+\s*\])*)\s*;\s*(?://\s*(.*))?$")
_STRUCT = re.compile(r"^\s*struct\s+(\w+)")


@dataclass(frozen=True)
class Field:
    name: str
    lcm_type: str        # int64_t, double, boolean, string, ...
    dims: tuple          # () for a scalar, (6, 3) for foot_pos
    unit: str            # "" when none is written ("1" means dimensionless)

    @property
    def fixed_size(self) -> bool:
        return self.lcm_type in _NUMPY_BASE


@dataclass(frozen=True)
class MessageType:
    name: str
    fields: tuple

    def numpy_dtype(self):
        """The big-endian record layout of the encoded message after its 8-byte fingerprint,
        or None if the type has a variable-size field (a string)."""
        import numpy as np
        if not all(f.fixed_size for f in self.fields):
            return None
        return np.dtype([(f.name, _NUMPY_BASE[f.lcm_type], f.dims) for f in self.fields])


def parse_lcm(text: str) -> dict:
    """Parses the struct definitions of one .lcm file into {type name: MessageType}."""
    types, current, fields = {}, None, []
    for line in text.splitlines():
        m = _STRUCT.match(line)
        if m:
            current, fields = m.group(1), []
            continue
        if current is None:
            continue
        if line.strip().startswith("}"):
            types[current] = MessageType(current, tuple(fields))
            current = None
            continue
        if line.strip().startswith(("const", "//")):
            continue
        m = _FIELD.match(line)
        if m:
            lcm_type, name, dims_text, comment = m.groups()
            dims = tuple(int(d) for d in re.findall(r"\d+", dims_text))
            unit = (comment or "").split(",")[0].strip()
            fields.append(Field(name, lcm_type, dims, unit if unit in KNOWN_UNITS else ""))
    return types


@lru_cache(maxsize=None)
def message_types(directory: Path = None) -> dict:
    """Every type in lcmtypes/*.lcm; empty if the schema directory is missing."""
    directory = Path(directory) if directory else paths.ROOT / "lcmtypes"
    types = {}
    for path in sorted(directory.glob("*.lcm")):
        types.update(parse_lcm(path.read_text()))
    return types


def unit_suffix(unit: str) -> str:
    """The column-name form of a unit: m/s -> m_per_s, N m -> N_m, 1 -> ''."""
    if unit in ("", "1"):
        return ""
    return unit.replace("/", "_per_").replace(" ", "_")
