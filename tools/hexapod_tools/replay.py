"""`tools/hexapod replay LOG`: republish a log onto an LCM URL, or check it reproduces bit for bit.

    publish_log(log, lcm.LCM(url), speed=1.0, channels="HEXAPOD_.*")

Events are published in log order, paced by the logger's timestamps divided
by --speed (0: as fast as possible), filtered by a regex that must match the
whole channel name. `--check` runs `hexapod-controller --check-log LOG` (the
controller re-runs the logged states in lock-step and compares its targets
with the logged ones bit for bit) and passes its output and exit code on.

A file that is not an LCM log is refused (exit 2) before anything is
published or the controller is started (logread's rule).
"""
import json
import subprocess
import sys
import time
from pathlib import Path


from . import logread, paths
from .progress import Progress, add_argument as add_progress_argument, resolve

describe = "Republish a log onto an LCM URL at a chosen speed; --check re-runs the controller on it."


def add_arguments(parser):
    parser.add_argument("log", help="an LCM log, or a run directory holding hexapod.lcmlog")
    parser.add_argument("--speed", type=float, default=1.0,
                        help="playback speed relative to the log's timestamps; 0 = as fast as possible (default 1)")
    parser.add_argument("--lcm-url", default="", help="LCM URL to publish on (default: LCM's default)")
    parser.add_argument("--channels", help="only channels whose whole name matches this regex (e.g. 'HEXAPOD_(STATE|CPG)')")
    parser.add_argument("--check", action="store_true",
                        help="instead of publishing, run hexapod-controller --check-log on the log and report")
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
    config = config or logread.run_config_path(log)
    cmd = [str(exe), "--check-log", str(log), "--config", str(config), *run_controller_options(log)]
    print("replay: " + " ".join(cmd), flush=True)
    return subprocess.call(cmd)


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
