"""`tools/hexapod export LOG --format csv|npz|mcap`: one table per channel, units in the column names;
or MCAP for Foxglove (`mcap_export`: JSON messages with JSON Schemas from the .lcm files, and the
robot as a 3-D scene).

Columns are the message fields flattened: `body_pos_x_m`, `body_quat_w`,
`q_3_rad`, `foot_pos_2_z_m`, `grf_0_z_N`, `tau_5_N_m`, `body_vel_x_m_per_s`,
`contact_4`, plus `log_utime_us` (the logger's timestamp of the event). Axes of
length 3 are named x, y, z, the quaternion w, x, y, z, others by index (legs
0..5, joints 0..11). Units come from lcmtypes/*.lcm; dimensionless fields
have none. CSV writes one file per channel (CHANNEL.csv) in a directory, with
floats written to round-trip exactly; NPZ writes one structured array per
channel, keyed by channel name.
"""
import csv
from pathlib import Path

import numpy as np

from . import logread, schema
from .cli import add_progress_argument, progress_bar, progress_enabled

describe = ("Write a log's channels as tables (CSV files in a directory, or one NPZ), units in column names; "
            "or as MCAP for Foxglove (JSON Schemas from the .lcm files, and a 3-D scene).")
FORMATS = ("csv", "npz", "mcap")


def add_arguments(parser):
    parser.add_argument("log", help="an LCM log, or a run directory holding hexapod.lcmlog")
    parser.add_argument("--format", choices=FORMATS, default="csv", help="csv (default), npz or mcap")
    parser.add_argument("--out", help="csv: directory (default: export/ next to the log); "
                                      "npz: file (default: hexapod.npz next to the log); "
                                      "mcap: file (default: hexapod.mcap next to the log)")
    parser.add_argument("--channels", help="only channels whose whole name matches this regex")
    parser.add_argument("--config", help="mcap: the robot's geometry for the 3-D scene "
                                         "(default: config.yaml next to the log, else config/hexapod.yaml)")
    parser.add_argument("--no-scene", action="store_true", help="mcap: leave out /tf and /scene")
    add_progress_argument(parser)


def _axis_names(field_name, size):
    if field_name == "body_quat" and size == 4:
        return ["w", "x", "y", "z"]
    if size == 3:
        return ["x", "y", "z"]
    return [str(i) for i in range(size)]


def column_names(field: schema.Field) -> list:
    """Flattened column names of one field, in C order, with its unit appended."""
    names = [field.name]
    for size in field.dims:
        names = [f"{n}_{a}" for n in names for a in _axis_names(field.name, size)]
    suffix = schema.unit_suffix(field.unit)
    if suffix and not field.name.endswith("_" + suffix):
        names = [f"{n}_{suffix}" for n in names]
    return names


def channel_table(channel) -> dict:
    """{column name: 1-D array} of a decoded channel, in field order, log_utime_us first."""
    mtype = schema.message_types()[channel.type_name]
    table = {"log_utime_us": np.asarray(channel.log_utime, dtype=np.int64)}
    n = len(channel)
    for f in mtype.fields:
        values = channel.fields[f.name].reshape(n, int(np.prod(f.dims)) if f.dims else 1)
        for k, name in enumerate(column_names(f)):
            table[name] = values[:, k]
    return table


def _cell(v):
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    if isinstance(v, (bool, np.bool_)):
        return "1" if v else "0"
    if isinstance(v, (np.integer,)):
        return str(int(v))
    return str(v)


def write_csv(data, out_dir, keep=lambda name: True, progress=False) -> list:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    channels = [ch for name, ch in data.channels.items() if keep(name)]
    total = sum(len(ch) for ch in channels)
    written, done = [], 0
    with progress_bar(total, "export csv", progress_enabled(progress), unit="rows") as bar:
        for ch in channels:
            table = channel_table(ch)
            path = out_dir / f"{ch.name}.csv"
            columns = list(table.values())
            with open(path, "w", newline="") as f:
                w = csv.writer(f)
                w.writerow(table.keys())
                for i in range(len(ch)):
                    w.writerow([_cell(col[i]) for col in columns])
                    if i % 1000 == 0:
                        bar.update(done + i - bar.n)
            done += len(ch)
            bar.update(done - bar.n)
            written.append(path)
    return written


def _structured(table) -> np.ndarray:
    cols = list(table.items())
    dtype = []
    for name, col in cols:
        if col.dtype == object:
            width = max([len(str(v)) for v in col] + [1])
            dtype.append((name, f"U{width}"))
        else:
            dtype.append((name, col.dtype))
    n = len(cols[0][1]) if cols else 0
    arr = np.zeros(n, dtype=dtype)
    for name, col in cols:
        arr[name] = col.astype(str) if col.dtype == object else col
    return arr


def write_npz(data, out_file, keep=lambda name: True, progress=False) -> list:
    out_file = Path(out_file)
    out_file.parent.mkdir(parents=True, exist_ok=True)
    channels = [ch for name, ch in data.channels.items() if keep(name)]
    arrays = {}
    with progress_bar(len(channels), "export npz", progress_enabled(progress), unit="channels") as bar:
        for i, ch in enumerate(channels):
            arrays[ch.name] = _structured(channel_table(ch))
            bar.update(1)
    np.savez(out_file, **arrays)
    return [out_file]


def export_log(log, out=None, fmt="csv", channels=None, progress=False, data=None, config=None,
               scene=True) -> list:
    """Writes the tables (or the MCAP) and returns the paths written. `channels` is a regex on
    channel names."""
    log = logread.log_path(log)
    if fmt not in FORMATS:
        raise ValueError(f"format must be one of {', '.join(FORMATS)}, not {fmt!r}")
    if fmt == "mcap":
        from . import mcap_export
        path, _, _ = mcap_export.export_mcap(log, out or log.parent / "hexapod.mcap", config=config,
                                             keep=logread.channel_filter(channels), progress=progress, scene=scene)
        return [path]
    if data is None:
        data = logread.read_log(log, progress=progress)
    keep = logread.channel_filter(channels)
    if fmt == "csv":
        return write_csv(data, out or log.parent / "export", keep, progress)
    return write_npz(data, out or log.parent / "hexapod.npz", keep, progress)


def run_mcap(args, log) -> int:
    from . import mcap_export
    path, counts, problems = mcap_export.export_mcap(
        log, args.out or log.parent / "hexapod.mcap", config=args.config,
        keep=logread.channel_filter(args.channels), progress=args.progress, scene=not args.no_scene)
    if problems:
        print(f"export: warning: the log is partial ({'; '.join(problems)}); exporting what was read")
    for name, n in sorted(counts.unknown_channels.items()):
        print(f"export: warning: {n} event(s) on {name}, not a project channel, left out (no schema)")
    for name, n in sorted(counts.decode_errors.items()):
        print(f"export: warning: {n} message(s) on {name} did not decode, left out")
    if counts.nonfinite:
        print(f"export: warning: {counts.nonfinite} non-finite value(s) written as null (JSON has no NaN)")
    total = sum(counts.messages.values())
    print(f"export: {total} messages on {len(counts.messages)} channels "
          f"({', '.join(f'{k} {v}' for k, v in counts.messages.items())})")
    print(f"export: {path}")
    return 0


def run(args) -> int:
    log = logread.log_path(args.log)
    if args.format == "mcap":
        return run_mcap(args, log)
    data = logread.read_log(log, progress=args.progress)
    if data.partial:
        print(f"export: warning: the log is partial ({data.error}); exporting what was read")
    written = export_log(log, args.out, args.format, args.channels, args.progress, data=data)
    for path in written:
        print(f"export: {path}")
    return 0


main = logread.command_main("export", run)
