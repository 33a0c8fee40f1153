"""`tools/hexapod replay LOG`: republish a log onto an LCM URL, or check it reproduces bit for bit.

    publish_log(log, lcm.LCM(url), speed=1.0, channels="HEXAPOD_.*")

Events are published in log order, paced by the logger's timestamps divided
by --speed (0: as fast as possible), filtered by a regex that must match the
whole channel name. `--check` runs `hexapod-controller --check-log LOG` (the
controller re-runs the logged states in lock-step and compares its targets
with the logged ones bit for bit) and passes its output and exit code on.

A file that is not an LCM log is refused (exit 2) before anything is
published or the controller is started (logread's rule). Before a check,
the build that recorded the log (run.json's "build" entry, from
`--build-info`) is compared with the controller that checks it: a different
instruction level is named, because bit-identical replay is guaranteed only
between builds of the same commit at the same instruction level.
"""
import json
import subprocess
import sys
import time
from pathlib import Path


from . import logread, paths
from . import run as run_module
from .cli import add_progress_argument

describe = "Republish a log onto an LCM URL at a chosen speed; --check re-runs the controller on it."


def add_arguments(parser):
    parser.add_argument("log", help="an LCM log, or a run directory holding hexapod.lcmlog")
    parser.add_argument("--speed", type=float, default=1.0,
                        help="playback speed relative to the log's timestamps; 0 = as fast as possible (default 1)")
    parser.add_argument("--lcm-url", default="", help="LCM URL to publish on (default: LCM's default)")
    parser.add_argument("--channels", help="only channels whose whole name matches this regex (e.g. 'HEXAPOD_(STATE|CPG)')")
    parser.add_argument("--check", action="store_true",
                        help="instead of publishing, run hexapod-controller --check-log on the log and report; "
                             "says so first when the log's build (run.json) is of another instruction level")
    parser.add_argument("--config", help="--check: config of the run (default: config.yaml next to the log)")
    add_progress_argument(parser)


def publish_log(log, lc, speed=1.0, channels=None, progress=False, sleep=time.sleep, clock=time.monotonic):
    """Publishes the log's events on `lc` (an lcm.LCM); returns (counts per channel, reader).

    The reader's `partial` and `problems` say whether the log was cut short; the
    events before the cut are published. `sleep` and `clock` are injectable for tests.
    """
    if speed < 0:
        raise ValueError("--speed must be >= 0")
    keep = logread.channel_filter(channels)
    # Framing is checked to the end first: a subscriber cannot take back what was published
    # before the reader finds that the rest of the file is not a log.
    logread.check(log)
    reader = logread.EventReader(log, progress=progress, label="replay")
    counts = {}
    first_ts = start = None
    for ev in reader:
        if not keep(ev.channel):
            continue
        if speed > 0:
            if first_ts is None:
                first_ts, start = ev.timestamp, clock()
            due = start + (ev.timestamp - first_ts) / 1e6 / speed
            wait = due - clock()
            if wait > 0:
                sleep(wait)
        lc.publish(ev.channel, ev.data)
        counts[ev.channel] = counts.get(ev.channel, 0) + 1
    return counts, reader


def controller_supports_check(exe) -> bool:
    try:
        out = subprocess.run([str(exe), "--help"], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired):
        return False
    return "--check-log" in (out.stdout + out.stderr)


def run_controller_options(log) -> list:
    """The gait, schedule and period the controller of a `run` was started with
    (from run.json beside the log), so the check starts the same controller."""
    summary = Path(log).with_name("run.json")
    if not summary.is_file():
        return []
    try:
        return [str(a) for a in json.loads(summary.read_text()).get("controller_options", [])]
    except (OSError, ValueError):
        return []


REPLAY_RULE = ("bit-identical replay is guaranteed only between builds of the same commit at the same "
               "instruction level (docs/determinism.md)")


def describe_build(info) -> str:
    """The instruction level of a --build-info record, e.g. "x86-64-v3" or "native (icelake-server)"."""
    isa, march = info.get("isa") or "?", info.get("march")
    if march and march != isa:
        return f"{isa} ({march})"
    return isa


def same_level(a, b) -> bool:
    return (a.get("isa"), a.get("march")) == (b.get("isa"), b.get("march"))


def recorded_build(log):
    """(the --build-info of the controller that recorded the log, from run.json beside it, or None;
    why it is unknown when it is None)."""
    summary = Path(log).with_name("run.json")
    if not summary.is_file():
        return None, "there is no run.json beside the log"
    try:
        record = json.loads(summary.read_text())
    except (OSError, ValueError) as err:
        return None, f"{summary} does not parse ({err})"
    build = record.get("build") if isinstance(record, dict) else None
    if not isinstance(build, dict):
        return None, f"{summary} has no build entry (recorded before runs kept one)"
    info = build.get("controller")
    if not isinstance(info, dict) or not info.get("isa"):
        return None, "the controller that recorded it had no --build-info"
    return info, ""


def build_note(recorded, why_unknown, mine):
    """(the note to print before the check, or None; what to repeat if the check fails)."""
    if mine is None:
        this = "this controller does not say which it is (it has no --build-info: rebuild it with tools/hexapod build)"
    else:
        this = f"this controller is {describe_build(mine)}"
    if recorded is None:
        return (f"the instruction level this log was recorded at is unknown ({why_unknown}); {this}: {REPLAY_RULE}",
                "the log's instruction level is unknown: if it was recorded by a build at another level, "
                "that alone can explain the difference")
    if mine is None:
        return (f"this log was recorded by a controller built for {describe_build(recorded)}; {this}: "
                f"{REPLAY_RULE}",
                "this controller's instruction level is unknown: if it differs from the log's "
                f"({describe_build(recorded)}), that alone can explain the difference")
    if same_level(recorded, mine):
        return None, None
    return (f"this log was recorded by a controller built for {describe_build(recorded)}; {this}: {REPLAY_RULE}",
            f"likely cause: the log was recorded at another instruction level ({describe_build(recorded)}, "
            f"checked by {describe_build(mine)}); {REPLAY_RULE}")


def check_log(log, config=None) -> int:
    """Runs the controller's bit-for-bit check of a lock-step log; returns its exit code."""
    log = logread.log_path(log)
    if not log.is_file():
        raise logread.LogError(f"{log}: no such log")
    # The controller's own reader (lcm 1.3.1) reads junk as a log without events.
    reader = logread.check(log)
    exe = paths.executable("hexapod-controller")
    if not controller_supports_check(exe):
        print(f"replay: error: {exe} has no --check-log option (rebuild the controller: tools/hexapod build)",
              file=sys.stderr)
        return 1
    if reader.partial:
        print(f"replay: warning: the log is partial ({'; '.join(reader.problems)})", flush=True)
    recorded, why_unknown = recorded_build(log)
    note, on_failure = build_note(recorded, why_unknown, run_module.build_info(exe))
    if note:
        print(f"replay: note: {note}", flush=True)
    config = config or logread.run_config_path(log)
    cmd = [str(exe), "--check-log", str(log), "--config", str(config), *run_controller_options(log)]
    print("replay: " + " ".join(cmd), flush=True)
    code = subprocess.call(cmd)
    if code == 1 and on_failure:       # 1: the controller's verdict FAIL (2: it could not read the log)
        print(f"replay: the check failed; {on_failure}", flush=True)
    return code


def run(args) -> int:
    if args.check:
        return check_log(args.log, args.config)
    import lcm
    if args.speed < 0:
        print("replay: error: --speed must be >= 0", file=sys.stderr)
        return 2
    lc = lcm.LCM(args.lcm_url) if args.lcm_url else lcm.LCM()
    counts, reader = publish_log(args.log, lc, args.speed, args.channels, args.progress)
    total = sum(counts.values())
    print(f"replay: published {total} messages on {len(counts)} channels"
          + "".join(f"\n  {name}: {n}" for name, n in sorted(counts.items())))
    if reader.partial:
        print(f"replay: warning: the log is partial ({'; '.join(reader.problems)}); "
              "published what was read", file=sys.stderr)
    return 0


main = logread.command_main("replay", run)
