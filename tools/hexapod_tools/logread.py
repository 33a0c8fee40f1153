"""Reads an LCM event log of the project into numpy arrays, one table per channel.

    data = read_log("runs/x/hexapod.lcmlog")
    data.state.t, data.state.body_pos          # (N,), (N, 3)
    data.targets.q, data.cpg.phase             # (M, 12), (K, 6)
    data.partial, data.error                   # True, "truncated after event ..."
    seq_gaps(data), channel_counts(data)

The event framing (sync word, event number, timestamp, channel and data
lengths, big-endian) is parsed here rather than by `lcm.EventLog`: lcm 1.3.1's
reader crashes the interpreter (SIGSEGV) on an event whose data length is
corrupt, and stops silently at a truncated event. This reader checks every
header against the file, so a truncated log ends with a message saying how far
the read got, a corrupt stretch is skipped to the next valid event and
reported, and everything read before is kept. Messages are decoded with the
generated LCM types' fingerprints; fixed-size types are decoded in bulk with
numpy, from the layout in lcmtypes/*.lcm (tests check both paths agree).

What is a log (every tool reads through here, so they all apply one rule):
- refused (NotALogError, exit 2 from every tool): an empty file; a file whose
  first bytes are not an event header's sync word 0xEDA1DA01; a file that
  yields no event; a file whose framing breaks at some byte with no valid
  event after it, unless the break is a cut (below). The message gives the
  byte offset of the break and how many events precede it.
- kept, with `partial` and a problem naming the byte offsets: a log that
  ends inside an event (the break starts with a sync word, or a piece of
  one, and the event it announces runs past the end of the file: how a log
  ends when its logger is killed or its disk fills), and a corrupt stretch
  followed by valid events (skipped to the next event).
A refused file is not reported as "0 events": junk read as an empty run
would look like a run in which nothing was logged.
"""
import mmap
import os
import re
import struct
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import cli, constants, paths, schema
from .cli import progress_bar, progress_enabled

SYNC = 0xEDA1DA01
_HEADER = struct.Struct(">IqqII")   # sync, event number, timestamp (us), channel length, data length
HEADER_SIZE = _HEADER.size
MAX_CHANNEL_LENGTH = 256
_SYNC_BYTES = struct.pack(">I", SYNC)


class LogError(Exception):
    """A log that cannot be read at all (missing, not a file)."""


class NotALogError(LogError):
    """The file is there but is not an LCM log (see the module's rule): bad input."""


# Bad input, as argparse and a bad config file exit; a missing file stays a plain error (1).
EXIT_NOT_A_LOG = 2


@dataclass
class Event:
    eventnum: int
    timestamp: int      # us, as written by the logger
    channel: str
    data: bytes
    offset: int         # byte offset of the event's header in the file


class EventReader:
    """Iterates the events of a log file, never raising on bad bytes.

    After iteration, `partial` says whether anything was skipped or cut, and
    `problems` lists what, with byte offsets. `events` counts events read and
    `offset` is where reading stopped.
    """

    def __init__(self, path, progress=False, label=None):
        self.path = Path(path)
        if self.path.is_dir():
            self.path = self.path / "hexapod.lcmlog"
        if not self.path.exists():
            raise LogError(f"{self.path}: no such log")
        if not self.path.is_file():
            raise LogError(f"{self.path}: not a file")
        self.size = self.path.stat().st_size
        # The cheap refusals come first, so that a tool fails before it starts any work.
        if self.size == 0:
            raise NotALogError(f"{self.path}: the file is empty: it holds no LCM events")
        with open(self.path, "rb") as f:
            head = f.read(4)
        if head != _SYNC_BYTES[:len(head)]:
            raise NotALogError(
                f"{self.path}: not an LCM log: it holds no LCM events (it starts with bytes {head.hex(' ')}, "
                f"not the sync word {_SYNC_BYTES.hex(' ')} of an LCM event header)")
        self.events = 0
        self.offset = 0
        self.problems = []
        self.truncated = False
        self._progress_enabled = progress_enabled(progress)
        self._label = label or f"read {self.path.name}"

    @property
    def partial(self) -> bool:
        return bool(self.problems)

    def _valid_header(self, buf, pos, lookahead=True):
        """(channel length, data length, eventnum, timestamp) if a plausible event starts at pos,
        "short" if the file ends inside it, None if the bytes are not an event header.
        lookahead=False does not ask for a sync word right after the event."""
        if pos + HEADER_SIZE > self.size:
            return "short"
        sync, num, ts, clen, dlen = _HEADER.unpack_from(buf, pos)
        if sync != SYNC or not 0 < clen <= MAX_CHANNEL_LENGTH or dlen > 0x7FFFFFFF:
            return None
        end = pos + HEADER_SIZE + clen + dlen
        if end > self.size:
            return "short"
        # The next event must start right after this one (or the file must end there);
        # this catches a corrupt length that still fits inside the file.
        if lookahead and end + 4 <= self.size and buf[end:end + 4] != _SYNC_BYTES:
            return None
        return clen, dlen, num, ts

    def _resync(self, buf, pos):
        """The offset of the next valid event header after pos, or None."""
        search = pos + 1
        while True:
            found = buf.find(_SYNC_BYTES, search)
            if found < 0:
                return None
            if isinstance(self._valid_header(buf, found), tuple):
                return found
            search = found + 1

    def _is_cut(self, buf, pos, header):
        """Whether the bytes from pos to the end are the start of an event cut short by the end
        of the file, rather than bytes that are no event at all."""
        rest = self.size - pos
        if rest < 4:
            return buf[pos:self.size] == _SYNC_BYTES[:rest]
        return header == "short" and buf[pos:pos + 4] == _SYNC_BYTES

    def _refuse(self, what):
        raise NotALogError(f"{self.path}: not an LCM log: it holds no LCM events ({what})")

    def __iter__(self):
        return self._read(events=True)

    def scan(self):
        """Walks the framing without copying any message; raises NotALogError as iteration
        would. Returns self, with `events`, `problems` and `partial` filled in."""
        for _ in self._read(events=False):
            pass
        return self

    def _read(self, events):
        self.events, self.offset, self.problems, self.truncated = 0, 0, [], False
        progress = progress_bar(self.size, self._label, self._progress_enabled and events)
        try:
            with open(self.path, "rb") as f, mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as buf:
                yield from self._frames(buf, events, progress)
        finally:
            progress.close()

    def _at_the_end(self, buf, pos, header):
        """No valid event follows pos: the last event's header (to keep it), or None for a cut
        (recorded as a problem); raises NotALogError when the rest is not a log."""
        # A header whose only fault is what follows it is then the last event before junk:
        # the break is at its end, and the event is kept.
        if header is None:
            last = self._valid_header(buf, pos, lookahead=False)
            if isinstance(last, tuple):
                return last
        if not self._is_cut(buf, pos, header):
            if self.events == 0:
                self._refuse(f"the LCM framing breaks at byte {pos} of {self.size}, and no valid event header follows")
            raise NotALogError(
                f"{self.path}: not an LCM log from byte {pos} of {self.size} on: the LCM framing breaks there, "
                f"after event {self.events}, and no valid event follows (the first {pos} bytes hold "
                f"{self.events} events: `head -c {pos}` keeps them)")
        if self.events == 0:
            self._refuse(f"it ends inside its first event, at byte {self.size}")
        self.truncated = True
        self.problems.append(f"truncated after event {self.events} at byte {pos} of {self.size}")
        return None

    def _frames(self, buf, events, progress):
        pos = 0
        while pos < self.size:
            header = self._valid_header(buf, pos)
            if not isinstance(header, tuple):
                # A valid event further on means these bytes are damaged; none means the log
                # ends here: cut short inside an event, or not a log from here on.
                nxt = self._resync(buf, pos)
                if nxt is not None:
                    self.problems.append(f"corrupt bytes {pos}..{nxt} skipped after event {self.events}")
                    pos = nxt
                    continue
                header = self._at_the_end(buf, pos, header)
                if header is None:
                    break
            clen, dlen, num, ts = header
            start = pos + HEADER_SIZE
            if events:
                try:
                    channel = bytes(buf[start:start + clen]).decode("utf-8")
                except UnicodeDecodeError:
                    channel = bytes(buf[start:start + clen]).decode("utf-8", "replace")
                data = bytes(buf[start + clen:start + clen + dlen])
                yield Event(num, ts, channel, data, pos)
            else:
                yield None
            pos = start + clen + dlen
            self.events += 1
            self.offset = pos
            if self.events % 2000 == 0:
                progress.update(pos - progress.n)
        self.offset = pos
        progress.update(self.offset - progress.n)


def check(path) -> EventReader:
    """Applies the module's rule to a log without decoding it (for tools that hand the file to
    another program, or must refuse it before they publish anything). Raises NotALogError;
    returns the reader, whose `problems` say whether the log is partial."""
    return EventReader(path, progress=False).scan()


def command_main(name, run):
    """cli.command_main for a log tool: a file that is not an LCM log is bad input, exit 2,
    with the reader's message naming the problem."""
    def guarded(args):
        try:
            return run(args)
        except NotALogError as err:
            print(f"{name}: error: {err}", file=sys.stderr)
            return EXIT_NOT_A_LOG
    return cli.command_main(name, guarded)


class Channel:
    """One channel's messages as arrays: `ch.t`, `ch.body_pos`, ..., plus `ch.log_utime`
    (the logger's timestamp of each event, us). Arrays are indexed by message."""

    def __init__(self, name, type_name, fields, log_utime):
        self.name = name
        self.type_name = type_name
        self.fields = fields
        self.log_utime = log_utime

    def __getattr__(self, key):
        fields = self.__dict__.get("fields")
        if fields is not None and key in fields:
            return fields[key]
        raise AttributeError(f"channel {self.__dict__.get('name')} has no field {key!r}")

    def __len__(self):
        return len(self.log_utime)

    @property
    def count(self) -> int:
        return len(self.log_utime)

    def field_names(self):
        return list(self.fields)


@dataclass
class LogData:
    path: Path
    channels: dict                      # channel name -> Channel (every project channel, maybe empty)
    unknown_channels: dict = field(default_factory=dict)   # name -> event count
    decode_errors: dict = field(default_factory=dict)      # name -> messages that did not decode
    problems: list = field(default_factory=list)
    events: int = 0
    bytes_read: int = 0
    size: int = 0

    @property
    def partial(self) -> bool:
        return bool(self.problems)

    @property
    def error(self) -> str:
        return "; ".join(self.problems)

    def __getattr__(self, key):
        channels = self.__dict__.get("channels")
        if channels is not None:
            for name, (attr, _) in schema.CHANNELS.items():
                if attr == key:
                    return channels[name]
        raise AttributeError(key)


def _lcm_class(type_name):
    paths.use_generated_types()
    import hexapod  # noqa: F401  (the lcm-gen package of the build)
    module = __import__(f"hexapod.{type_name}", fromlist=[type_name])
    return getattr(module, type_name)


def _empty_fields(mtype):
    out = {}
    for f in mtype.fields:
        if f.lcm_type == "boolean":
            dtype = bool
        elif f.lcm_type == "string":
            dtype = object
        else:
            dtype = np.dtype(schema._NUMPY_BASE[f.lcm_type]).newbyteorder("=")
        out[f.name] = np.zeros((0,) + f.dims, dtype=dtype)
    return out


def _decode_bulk(payloads, mtype, fingerprint):
    """Fixed-size messages in one numpy call; returns (fields, bad indices) or None."""
    dtype = mtype.numpy_dtype()
    if dtype is None:
        return None
    size = 8 + dtype.itemsize
    good = [i for i, p in enumerate(payloads) if len(p) == size and p[:8] == fingerprint]
    good_set = set(good)
    bad = [i for i in range(len(payloads)) if i not in good_set] if len(good) != len(payloads) else []
    joined = b"".join(payloads[i][8:] for i in good)
    records = np.frombuffer(joined, dtype=dtype, count=len(good))
    fields = {}
    for f in mtype.fields:
        col = records[f.name]
        fields[f.name] = col.astype(bool) if f.lcm_type == "boolean" else col.astype(col.dtype.newbyteorder("="))
    return fields, bad


def _decode_each(payloads, mtype, cls):
    """Message by message with the generated type: the reference decoder, and the one for strings."""
    columns = {f.name: [] for f in mtype.fields}
    bad = []
    for i, p in enumerate(payloads):
        try:
            msg = cls.decode(p)
            values = [getattr(msg, f.name) for f in mtype.fields]
        except Exception:  # a corrupt payload: counted, not fatal
            bad.append(i)
            continue
        for f, v in zip(mtype.fields, values):
            columns[f.name].append(list(v) if f.dims and not isinstance(v, (list, tuple)) else v)
    fields = _empty_fields(mtype)
    for f in mtype.fields:
        if columns[f.name]:
            dtype = fields[f.name].dtype
            fields[f.name] = np.array(columns[f.name], dtype=dtype).reshape((-1,) + f.dims)
    return fields, bad


def read_log(path, progress=True, bulk=True) -> LogData:
    """Decodes every project channel of a log (or of a run directory's hexapod.lcmlog).

    progress: True/"auto" draws a bar on stderr when it is a terminal, "always"
    forces it, False/"never" turns it off. bulk=False decodes message by
    message with the generated types (slow; for tests). A truncated or corrupt
    log gives `partial` and `error` and keeps every event read before the cut.
    Raises LogError when the file cannot be opened, NotALogError when it is
    not an LCM log (the module's rule).
    """
    reader = EventReader(path, progress=progress)
    payloads = {name: [] for name in schema.CHANNELS}
    stamps = {name: [] for name in schema.CHANNELS}
    unknown = {}
    for ev in reader:
        bucket = payloads.get(ev.channel)
        if bucket is None:
            unknown[ev.channel] = unknown.get(ev.channel, 0) + 1
            continue
        bucket.append(ev.data)
        stamps[ev.channel].append(ev.timestamp)

    types = schema.message_types()
    channels, decode_errors = {}, {}
    for name, (_, type_name) in schema.CHANNELS.items():
        mtype = types.get(type_name)
        if mtype is None:
            raise LogError(f"the schema for {type_name} is missing from {paths.ROOT / 'lcmtypes'}")
        cls = _lcm_class(type_name)
        plist = payloads[name]
        result = _decode_bulk(plist, mtype, cls._get_packed_fingerprint()) if bulk else None
        if result is None:
            result = _decode_each(plist, mtype, cls)
        fields, bad = result
        ts = np.array(stamps[name], dtype=np.int64)
        if bad:
            decode_errors[name] = len(bad)
            ts = np.delete(ts, bad)
        channels[name] = Channel(name, type_name, fields, ts)

    problems = list(reader.problems)
    for name, n in decode_errors.items():
        problems.append(f"{n} message(s) on {name} did not decode as {schema.CHANNELS[name][1]}")
    return LogData(path=reader.path, channels=channels, unknown_channels=unknown,
                   decode_errors=decode_errors, problems=problems, events=reader.events,
                   bytes_read=reader.offset, size=reader.size)


def seq_gaps(data: LogData) -> dict:
    """{channel: [(after_seq, next_seq), ...]} wherever seq does not go up by exactly one; not for
    the channels several senders share (constants.SHARED_CHANNELS)."""
    gaps = {}
    for name, ch in data.channels.items():
        if "seq" not in ch.fields or name in constants.SHARED_CHANNELS:
            continue
        seq = ch.seq
        jumps = np.nonzero(np.diff(seq) != 1)[0]
        gaps[name] = [(int(seq[i]), int(seq[i + 1])) for i in jumps]
    return gaps


def channel_counts(data: LogData) -> dict:
    """Per channel: count, first and last seq, missing (messages absent between first and last)
    and gaps. Channels without seq (gait commands) have only count. Unknown channels are listed
    with "unknown": True."""
    gaps = seq_gaps(data)
    out = {}
    for name, ch in data.channels.items():
        row = {"count": ch.count}
        if name in gaps:
            seq = ch.seq
            row["first"] = int(seq[0]) if len(seq) else None
            row["last"] = int(seq[-1]) if len(seq) else None
            row["missing"] = int(sum(max(0, b - a - 1) for a, b in gaps[name]))
            row["gaps"] = [list(g) for g in gaps[name]]
        out[name] = row
    for name, n in sorted(data.unknown_channels.items()):
        out[name] = {"count": n, "unknown": True}
    return out


message_counts = channel_counts


def channel_filter(regex):
    """A predicate on channel names: the regex must match the whole name (as LCM subscriptions do)."""
    if not regex:
        return lambda name: True
    pattern = re.compile(regex)
    return lambda name: pattern.fullmatch(name) is not None


def log_path(path) -> Path:
    """A log file, or a run directory holding hexapod.lcmlog."""
    path = Path(path)
    return path / "hexapod.lcmlog" if path.is_dir() else path


def run_config_path(log) -> Path:
    """config.yaml next to the log (written by `run`), else the project's default config."""
    candidate = log_path(log).parent / "config.yaml"
    return candidate if candidate.exists() else paths.default_config()


def load_config(log=None, config=None) -> dict:
    import yaml
    path = Path(config) if config else run_config_path(log)
    with open(path) as f:
        return yaml.safe_load(f)


def file_size(path) -> int:
    return os.path.getsize(path)
