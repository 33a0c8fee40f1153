"""`tools/hexapod export LOG --format mcap`: the log as MCAP, for Foxglove (and any MCAP reader).

Written through the Foxglove SDK (`foxglove.open_mcap`; zstd chunks, indexes and statistics),
never by hand. The same `FoxgloveOutput` feeds `tools/hexapod foxglove`, so a file and a live
session carry the same channels, schemas and scene:

- one channel per LCM channel, under the LCM channel's name (HEXAPOD_STATE, ...), message
  encoding `json`, schema `hexapod.TYPE` in encoding `jsonschema`: the JSON Schema generated at
  build time from lcmtypes/*.lcm (`lcm_jsonschema`). Each message is the LCM message's fields,
  every one, with the same names and values (doubles round-trip exactly); channel metadata
  give the LCM type and its fingerprint;
- /tf (`foxglove.FrameTransform`, 19 per state) and /scene (`foxglove.SceneUpdate`, one per
  state): the robot in 3-D (`scene`).

Times: every message's log time (and publish time) is simulation time in ns: a state's `t`;
for any other message, the `t` of the last state before it in the log (so all channels share
the simulation clock; a message before the first state gets 0). Wall time stays in each
message's `utime` field (us, CLOCK_REALTIME at publish). Events on channels that are not the
project's are counted and left out (they have no schema), as are messages that do not decode
as their channel's type (counted too); `export` prints both.
"""
import json
from dataclasses import dataclass, field
from pathlib import Path

from . import lcm_jsonschema, logread, paths, schema
from .scene import FRAME_TRANSFORM, SCENE_TOPIC, SCENE_UPDATE, TF_TOPIC, Scene, type_schema

SCHEMA_ENCODING = "jsonschema"
MESSAGE_ENCODING = "json"
STATE_CHANNEL = next(name for name, (_, t) in schema.CHANNELS.items() if t == "robot_state_t")


def _dumps(obj) -> bytes:
    return json.dumps(obj, separators=(",", ":"), allow_nan=False).encode()


def _lcm_classes():
    paths.use_generated_types()
    import hexapod  # noqa: F401  (the build's lcm-gen package)
    out = {}
    for _, type_name in schema.CHANNELS.values():
        module = __import__(f"hexapod.{type_name}", fromlist=[type_name])
        out[type_name] = getattr(module, type_name)
    return out


@dataclass
class OutputCounts:
    messages: dict = field(default_factory=dict)        # topic -> messages logged
    unknown_channels: dict = field(default_factory=dict)
    decode_errors: dict = field(default_factory=dict)
    nonfinite: int = 0                                   # doubles written as null

    def add(self, table, key, n=1):
        table[key] = table.get(key, 0) + n


class FoxgloveOutput:
    """The project's channels on a Foxglove SDK context: one JSON channel per LCM channel (with
    its type's JSON Schema) and, with a config, /tf and /scene. `publish(channel, data)` decodes
    one LCM event and logs it (and, for a state, its scene) at simulation time."""

    def __init__(self, context, config=None, keep=lambda name: True, schemas=None):
        import foxglove
        self.context = context
        self.types = schema.message_types()
        self.classes = _lcm_classes()
        schemas = schemas if schemas is not None else lcm_jsonschema.load()
        self.channels = {}
        self.counts = OutputCounts()
        self._nonfinite = lcm_jsonschema.NonFinite()
        self.sim_ns = 0
        for name, (_, type_name) in schema.CHANNELS.items():
            if not keep(name):
                continue
            full = f"hexapod.{type_name}"
            if full not in schemas:
                raise SystemExit(f"no JSON Schema for {full} in {lcm_jsonschema.schema_dir()}: run tools/hexapod build")
            cls = self.classes[type_name]
            self.channels[name] = foxglove.Channel(
                name, message_encoding=MESSAGE_ENCODING, context=context,
                schema=foxglove.Schema(name=full, encoding=SCHEMA_ENCODING, data=schemas[full].encode()),
                metadata={"lcm_type": full, "lcm_fingerprint": cls._get_packed_fingerprint().hex()})
        self.scene = Scene(config) if config is not None else None
        if self.scene is not None:
            self.tf = foxglove.Channel(
                TF_TOPIC, message_encoding=MESSAGE_ENCODING, context=context,
                schema=foxglove.Schema(name=FRAME_TRANSFORM, encoding=SCHEMA_ENCODING,
                                       data=_dumps(type_schema("FrameTransform"))))
            self.scene_channel = foxglove.Channel(
                SCENE_TOPIC, message_encoding=MESSAGE_ENCODING, context=context,
                schema=foxglove.Schema(name=SCENE_UPDATE, encoding=SCHEMA_ENCODING,
                                       data=_dumps(type_schema("SceneUpdate"))))

    def all_channels(self) -> list:
        out = list(self.channels.values())
        if self.scene is not None:
            out += [self.tf, self.scene_channel]
        return out

    def topics(self) -> list:
        out = list(self.channels)
        if self.scene is not None:
            out += [TF_TOPIC, SCENE_TOPIC]
        return out

    def decode(self, channel, data):
        """(type name, decoded message) of an event, or None (not ours, filtered out, or not
        decodable: counted)."""
        entry = schema.CHANNELS.get(channel)
        if entry is None:
            self.counts.add(self.counts.unknown_channels, channel)
            return None
        if channel not in self.channels:
            return None
        type_name = entry[1]
        try:
            msg = self.classes[type_name].decode(data)
        except Exception:  # wrong fingerprint or size: counted, as logread does
            self.counts.add(self.counts.decode_errors, channel)
            return None
        # lcm-gen's Python decodes a boolean array as a one-shot `map` iterator: make it a list.
        for f in self.types[type_name].fields:
            if f.dims:
                value = getattr(msg, f.name)
                if not isinstance(value, (list, tuple)):
                    setattr(msg, f.name, list(value))
        return type_name, msg

    def publish(self, channel, data) -> dict:
        """Logs one LCM event (and, for a state, its scene); returns {topic: messages logged},
        empty if nothing was."""
        decoded = self.decode(channel, data)
        if decoded is None:
            return {}
        type_name, msg = decoded
        if channel == STATE_CHANNEL:
            self.sim_ns = max(0, round(float(msg.t) * 1e9))
        t_ns = self.sim_ns
        before = self._nonfinite.count
        body = lcm_jsonschema.message_dict(self.types[type_name], msg, self._nonfinite)
        self.channels[channel].log(_dumps(body), log_time=t_ns)
        self.counts.add(self.counts.messages, channel)
        logged = {channel: 1}
        if channel == STATE_CHANNEL and self.scene is not None:
            transforms, update = self.scene.messages(msg, t_ns)
            for tf in transforms:
                self.tf.log(_dumps(tf), log_time=t_ns)
            self.scene_channel.log(_dumps(update), log_time=t_ns)
            self.counts.add(self.counts.messages, TF_TOPIC, len(transforms))
            self.counts.add(self.counts.messages, SCENE_TOPIC)
            logged[TF_TOPIC], logged[SCENE_TOPIC] = len(transforms), 1
        self.counts.nonfinite += self._nonfinite.count - before
        return logged


def export_mcap(log, out, *, config=None, keep=lambda name: True, progress=False, scene=True):
    """Writes the MCAP; returns (path, OutputCounts, reader problems)."""
    import foxglove
    from foxglove.mcap import MCAPCompression, MCAPWriteOptions

    log = logread.log_path(log)
    reader = logread.EventReader(log, progress=progress, label="export mcap")
    reader.scan()   # refuses a file that is not a log before anything is written
    cfg = logread.load_config(log, config) if scene else None
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    context = foxglove.Context()
    writer = foxglove.open_mcap(out, allow_overwrite=True, context=context,
                                writer_options=MCAPWriteOptions(compression=MCAPCompression.Zstd,
                                                                profile=""))
    try:
        output = FoxgloveOutput(context, cfg, keep=keep)
        for ev in reader:
            output.publish(ev.channel, ev.data)
        writer.write_metadata("hexapod", {
            "source_log": str(log),
            "config": str(config or logread.run_config_path(log)) if scene else "",
            "time": "log and publish times are simulation time (ns); utime fields are wall time (us)",
            "partial": "; ".join(reader.problems),
        })
    finally:
        writer.close()
    return out, output.counts, list(reader.problems)
