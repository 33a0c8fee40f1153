"""`tools/hexapod soak`: a long lock-step walk with the gait changing on a schedule.

It builds the schedule (tripod, ripple, wave, tripod, ... every --gait-every
seconds of simulated time), calls `tools/hexapod run` in lock-step, then checks
three things from the log and run.json:

* no fall: the body stays above half its standing height and within 45 degrees
  of level;
* no growth in loop-time percentiles: per process, the median over the last
  tenth of the run of each stats window's compute p50 (p99) is not both 1.5x
  (2x) and 100 us (500 us) above the median over the first tenth after the
  first minute;
* resident memory: each process grows by less than 1 MB (1024 kB) from the
  first sample after the first simulated minute to its largest later sample.

Exit 0 when all three hold, 1 otherwise (or when the run itself failed).

The run uses the given config with `controller.state_timeout_s` raised to
--stall-timeout (30 s): on a shared machine a lock-step process was once
descheduled for 2.5 s in the middle of an hour (not reproducible: the same
schedule re-run passed that tick in 14 ms), and the controller's 2 s lock-step
timeout then ended the run. A stall is reported (the largest window's compute
max) rather than fatal.
"""
import json
import subprocess
import sys
from datetime import datetime
from pathlib import Path

import numpy as np

from . import paths

describe = "Walk for an hour (or --minutes) in lock-step, changing gait every 30 s; check falls, loop times, memory."

GAITS = ["tripod", "ripple", "wave"]
RSS_GROWTH_LIMIT_KB = 1024
# Per percentile: (ratio, floor). The machine is shared, so the p99 of a 1 s
# window moves with other people's load; growth must be both a ratio and an
# absolute step above the floor to count.
PERCENTILE_LIMITS = {"compute_p50_ns": (1.5, 100_000), "compute_p99_ns": (2.0, 500_000)}
FIRST_MINUTE_S = 60.0


def add_arguments(parser):
    parser.add_argument("--minutes", type=float, default=60.0, help="simulated minutes to walk (default 60)")
    parser.add_argument("--gait-every", type=float, default=30.0,
                        help="seconds of simulated time between gait changes (default 30)")
    parser.add_argument("--config", type=Path, default=paths.default_config(), help="config file")
    parser.add_argument("--gait-library", type=Path, help="trained gait library (default: train at start-up)")
    parser.add_argument("--out", type=Path, help="run directory (default: runs/<date>-<time>-soak)")
    parser.add_argument("--stall-timeout", type=float, default=30.0,
                        help="the controller's lock-step state timeout for the soak, s (default 30)")


def schedule(duration_s, every_s):
    entries, t, i = [], 0.0, 0
    while t < duration_s:
        entries.append(f"{t:g}:{GAITS[i % len(GAITS)]}")
        t += every_s
        i += 1
    return ",".join(entries)


def check_fall(data):
    z = data.state.body_pos[:, 2]
    stand = float(z[0])
    w, x, y, _ = data.state.body_quat.T
    up_z = 1.0 - 2.0 * (x * x + y * y)  # world z of the body's up axis
    tilt_deg = float(np.degrees(np.arccos(np.clip(up_z.min(), -1.0, 1.0))))
    min_fraction = float(z.min() / stand)
    ok = min_fraction > 0.5 and tilt_deg < 45.0
    return ok, {"standing_height_m": stand, "min_height_fraction": min_fraction, "max_tilt_deg": tilt_deg,
                "simulated_s": float(data.state.t[-1]), "distance_m": float(data.state.body_pos[-1, 0] - data.state.body_pos[0, 0])}


def check_percentiles(stats, name, t_first_minute_us):
    keep = (stats.cycles > 0) & (stats.log_utime >= t_first_minute_us)
    n = int(np.count_nonzero(keep))
    if n < 20:
        return True, {"windows": n, "note": "too few stats windows to judge"}
    out, ok = {"windows": n}, True
    for field, (ratio, floor) in PERCENTILE_LIMITS.items():
        v = getattr(stats, field)[keep].astype(float)
        tenth = max(1, n // 10)
        first, last = float(np.median(v[:tenth])), float(np.median(v[-tenth:]))
        grew = last > ratio * first and last - first > floor
        ok &= not grew
        out[field] = {"first_tenth_median_us": first / 1e3, "last_tenth_median_us": last / 1e3,
                      "ratio": last / first if first else None}
    out["largest_compute_max_ms"] = float(stats.compute_max_ns[keep].max()) / 1e6
    return ok, out


def check_rss(processes, first_minute_wall_s):
    out, ok = {}, True
    for name in ("simulator", "controller"):
        samples = processes.get(name, {}).get("rss_samples_kb") or []
        later = [(t, kb) for t, kb in samples if t >= first_minute_wall_s]
        if len(later) < 2:
            out[name] = {"note": "too few samples after the first minute", "samples": len(samples)}
            continue
        base = later[0][1]
        growth = max(kb for _, kb in later) - base
        ok &= growth < RSS_GROWTH_LIMIT_KB
        out[name] = {"baseline_kb": base, "baseline_at_s": later[0][0], "last_kb": later[-1][1],
                     "max_growth_kb": growth, "peak_rss_kb": processes[name].get("peak_rss_kb"),
                     "samples": len(samples)}
    return ok, out


def main(args) -> int:
    from . import logread
    duration = args.minutes * 60.0
    if duration <= FIRST_MINUTE_S:
        print("soak: --minutes must be more than 1 (memory is judged after the first minute)")
        return 2
    out = args.out or (paths.ROOT / "runs" / f"{datetime.now().strftime('%Y%m%d-%H%M%S')}-soak")
    sched = schedule(duration, args.gait_every)
    import yaml
    config = yaml.safe_load(Path(args.config).read_text())
    config["controller"]["state_timeout_s"] = float(args.stall_timeout)
    out.mkdir(parents=True, exist_ok=True)
    soak_config = out / "soak-config.yaml"
    soak_config.write_text(yaml.safe_dump(config, sort_keys=False))
    cmd = [sys.executable, "-m", "hexapod_tools", "run", "--mode", "lockstep", "--duration", f"{duration:g}",
           "--schedule", sched, "--out", str(out), "--config", str(soak_config), "--quiet"]
    if args.gait_library:
        cmd += ["--gait-library", str(args.gait_library)]
    print(f"soak: {args.minutes:g} simulated minutes in lock-step, gait change every {args.gait_every:g} s", flush=True)
    code = subprocess.call(cmd)
    if not (out / "run.json").exists():
        print("soak: FAIL: the run wrote no run.json")
        return 1
    summary = json.loads((out / "run.json").read_text())
    data = logread.read_log(out / "hexapod.lcmlog", progress=False)

    results = {}
    fall_ok, results["fall"] = check_fall(data)
    # The log's wall clock where simulated time passed the first minute.
    t_state, u_state = data.state.t, data.state.log_utime
    i = int(np.searchsorted(t_state, FIRST_MINUTE_S))
    first_minute_us = int(u_state[min(i, len(u_state) - 1)])
    perc_ok = True
    results["loop_times"] = {}
    for name, stats in (("simulator", data.sim_stats), ("controller", data.controller_stats)):
        ok, results["loop_times"][name] = check_percentiles(stats, name, first_minute_us)
        perc_ok &= ok
    # rss samples count seconds from each process's start; the processes start
    # just before the first state.
    first_minute_wall_s = (first_minute_us - int(u_state[0])) * 1e-6
    rss_ok, results["memory"] = check_rss(summary["processes"], first_minute_wall_s)
    results["run_exit"] = code
    results["wall_s"] = (int(u_state[-1]) - int(u_state[0])) * 1e-6
    results["pass"] = bool(code == 0 and fall_ok and perc_ok and rss_ok)
    (out / "soak.json").write_text(json.dumps(results, indent=2) + "\n")

    f = results["fall"]
    print(f"soak: simulated {f['simulated_s']:.0f} s in {results['wall_s']:.0f} s wall, walked {f['distance_m']:.1f} m")
    print(f"  no fall        {'ok' if fall_ok else 'FAIL'}: lowest body height {f['min_height_fraction']:.3f} of standing, "
          f"largest tilt {f['max_tilt_deg']:.1f} deg")
    for name, r in results["loop_times"].items():
        if "compute_p99_ns" in r:
            p50, p99 = r["compute_p50_ns"], r["compute_p99_ns"]
            print(f"  loop times     {name}: p50 {p50['first_tenth_median_us']:.1f} -> {p50['last_tenth_median_us']:.1f} us, "
                  f"p99 {p99['first_tenth_median_us']:.1f} -> {p99['last_tenth_median_us']:.1f} us "
                  f"(first vs last tenth, {r['windows']} windows); largest single cycle {r['largest_compute_max_ms']:.1f} ms")
        else:
            print(f"  loop times     {name}: {r.get('note')}")
    print(f"  loop-time growth {'none' if perc_ok else 'FAIL'} (limits: p50 1.5x and +100 us, p99 2x and +500 us)")
    for name, r in results["memory"].items():
        if "max_growth_kb" in r:
            print(f"  memory         {name}: {r['baseline_kb']} kB at {r['baseline_at_s']:.0f} s -> "
                  f"largest growth {r['max_growth_kb']} kB (peak {r['peak_rss_kb']} kB, {r['samples']} samples)")
        else:
            print(f"  memory         {name}: {r['note']}")
    print(f"  memory growth  {'ok' if rss_ok else 'FAIL'} (limit {RSS_GROWTH_LIMIT_KB} kB after the first minute)")
    print(f"soak: {'PASS' if results['pass'] else 'FAIL'}; figures in {out / 'soak.json'}")
    return 0 if results["pass"] else 1
