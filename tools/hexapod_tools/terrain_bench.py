"""tools/hexapod terrain-bench: each gait over seeded heightfields and over a step up and down,
open loop against sensory feedback, in the style of flygym's terrain benchmark.

Every run is the in-process rollout (hexapod_tools.rollout: a lock-step run's states, bit for bit),
so the figures do not depend on the machine or its load. A run succeeds when the body's centre walks
--distance metres forward of where it started without a fall (a body or leg link on the ground,
run.fall_verdict) and without a stuck leg (one in contact for more than two gait periods without a
break while the robot walks). A leg off the ground for more than two periods (a foot over a hollow
it never reaches) does not fail a run, nor does a missed touchdown (more than 1.5 periods between
two); such runs are counted in their own columns. The table goes into docs/terrain.md between its
terrain-bench markers; the rest of that file is written by hand.
"""
import concurrent.futures as cf
import json
import math
import multiprocessing
import time
from pathlib import Path

import numpy as np

from . import cli, constants, metrics, paths
from .sweep import dump_config, git_state, machine, make_config

describe = ("each gait over seeded heightfields and a step up and down, open loop against feedback "
            "(success rate, speed, heading drift, falls); writes docs/terrain.md's table")

BEGIN = "<!-- terrain-bench:begin -->"
END = "<!-- terrain-bench:end -->"
# The robot walks from t = 0 after its start-up ramp; judged from here.
SETTLE_S = 3.0


def add_arguments(parser):
    parser.add_argument("--gaits", default="tripod,ripple,wave", help="comma-separated gaits (default tripod,ripple,wave)")
    parser.add_argument("--seeds", type=int, default=20, help="heightfield seeds per gait and law (default 20)")
    parser.add_argument("--first-seed", type=int, default=1, help="the first heightfield seed (default 1)")
    parser.add_argument("--rms", type=float, default=0.01, help="heightfield RMS, m (default 0.01)")
    parser.add_argument("--correlation", type=float, default=0.1,
                        help="heightfield Gaussian correlation length, m (default 0.1)")
    parser.add_argument("--step-height", type=float, default=0.03,
                        help="the step case: a block this high, up at x = 0.3 m and down at 0.9 m (default 0.03)")
    parser.add_argument("--distance", type=float, default=3.0, help="metres to walk for a success (default 3)")
    parser.add_argument("--duration", type=float, default=0.0,
                        help="simulated seconds per run (default: the distance at 70%% of the gait's design "
                             "speed, plus the start)")
    parser.add_argument("--laws", default="open_loop,tegotae",
                        help="controller.feedback.law values compared: " + ", ".join(constants.FEEDBACK_LAWS) + " (default open_loop,tegotae)")
    parser.add_argument("--config", default=None, help="base config (default config/hexapod.yaml)")
    parser.add_argument("--jobs", type=int, default=0, help="runs at a time (default: the CPUs allowed)")
    parser.add_argument("--out", default=None, help="also write every run's figures to this JSON file")
    parser.add_argument("--doc", default=str(paths.ROOT / "docs" / "terrain.md"),
                        help="the document whose terrain-bench section is rewritten (default docs/terrain.md); "
                             "'-' prints the table instead")
    cli.add_progress_argument(parser)


def design_speed(config: dict, gait: str) -> float:
    g = config["gait"]
    return 2.0 * g["stride_a_m"] / (g["duty_factor"][gait] * g["period_s"])


def cases(args) -> list:
    """(name, terrain edits) for each terrain: the step case, then one heightfield per seed."""
    out = [("step", {"terrain.kind": "steps", "terrain.steps_pattern": "blocks",
                     "terrain.steps_height_m": args.step_height, "terrain.steps_first_m": 0.3,
                     "terrain.steps_spacing_m": 0.6, "terrain.steps_count": 2})]
    for seed in range(args.first_seed, args.first_seed + args.seeds):
        out.append((f"field-{seed}", {"terrain.kind": "heightfield", "terrain.heightfield_rms_m": args.rms,
                                      "terrain.heightfield_correlation_m": args.correlation,
                                      "terrain.heightfield_seed": seed, "terrain.heightfield_flat_until_m": 0.3}))
    return out


def judge(data, summary, config: dict, gait: str, distance: float) -> dict:
    """A run's figures: reached (the body's centre walked `distance` forward of its start), fell,
    stuck legs, speed and heading drift over the walk from SETTLE_S to where it reached the distance
    (or the run's end)."""
    st = data.state
    t = np.asarray(st.fields["t"], dtype=float)
    pos = np.asarray(st.fields["body_pos"], dtype=float)
    quat = np.asarray(st.fields["body_quat"], dtype=float)
    contact = np.asarray(st.fields["contact"], dtype=bool)
    w, x, y, z = quat.T
    yaw = np.unwrap(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))
    forward = pos[:, 0] - pos[0, 0]
    beyond = np.flatnonzero(forward >= distance)
    end = int(beyond[0]) if beyond.size else t.size - 1
    start = min(int(np.searchsorted(t, SETTLE_S)), end)
    period = config["gait"]["period_s"]
    stuck, off_ground, missed = [], [], []
    per_cycle = []  # every touchdown counted: a bounce or a graze is one more
    cycles = (t[end] - t[start]) / period
    for leg in range(6):
        c = contact[start:end + 1, leg]
        tw = t[start:end + 1]
        if _longest_run(c, tw) > 2.0 * period + 1e-9:
            stuck.append(leg + 1)
        if _longest_run(~c, tw) > 2.0 * period + 1e-9:
            off_ground.append(leg + 1)
        rises, _ = metrics.contact_edges(c, tw)
        marks = np.concatenate(([t[start]], rises, [t[end]]))
        if np.max(np.diff(marks)) > 1.5 * period + 1e-9:
            missed.append(leg + 1)
        per_cycle.append(rises.size / cycles if cycles >= 1.0 else None)
    walked = float(np.hypot(pos[end, 0] - pos[start, 0], pos[end, 1] - pos[start, 1]))
    span = float(t[end] - t[start])
    fell = bool(summary["fell"])
    reached = bool(beyond.size)
    return {"reached": reached, "fell": fell, "stuck_legs": stuck, "off_ground_legs": off_ground, "missed_touchdown_legs": missed,
            "touchdowns_per_cycle": max((v for v in per_cycle if v is not None), default=None),
            "success": reached and not fell and not stuck and bool(summary["completed"]),
            "speed_m_s": walked / span if span > 0 else None,
            "speed_over_design": (walked / span / design_speed(config, gait)) if span > 0 else None,
            "heading_drift_deg_per_m": (abs(math.degrees(yaw[end] - yaw[start])) / walked) if walked > 0.05 else None,
            "t_reached_s": float(t[end]) if reached else None, "completed": bool(summary["completed"]),
            "stopped": summary.get("stopped")}


def _longest_run(flags, t) -> float:
    """The longest run of True flags (0 if none), between its edges as the gait metrics place them
    (metrics.contact_runs)."""
    starts, ends, _ = metrics.contact_runs(flags, t)
    return float(np.max(ends - starts)) if starts.size else 0.0


def _one(job):
    from . import rollout
    name, gait, law, config_path, duration, distance = job
    try:
        data, summary, config = rollout.run(config=config_path, gait=gait, duration_s=duration)
    except (ValueError, RuntimeError) as err:
        return job, {"success": False, "error": str(err)}
    return job, judge(data, summary, config, gait, distance)


def _fmt(v, spec):
    return "n/a" if v is None else format(v, spec)


def table(results: dict, gaits, laws, names) -> list:
    """Markdown rows: per gait and terrain class, each law's success rate and mean figures."""
    fields = [f"{law}: success" for law in laws] + [f"{law}: speed / design" for law in laws] + \
        [f"{law}: drift deg/m" for law in laws] + [f"{law}: falls" for law in laws] + \
        [f"{law}: off the ground" for law in laws] + [f"{law}: missed a touchdown" for law in laws] + \
        [f"{law}: touchdowns per leg per cycle, worst (mean, max)" for law in laws]
    lines = ["| gait | terrain | " + " | ".join(fields) + " |", "|---|---|" + "---|" * len(fields)]
    for gait in gaits:
        for label, chosen in (("step up and down", [n for n in names if n == "step"]),
                              ("heightfields", [n for n in names if n.startswith("field-")])):
            if not chosen:
                continue
            cells = {k: [] for k in ("success", "speed", "drift", "falls", "off", "missed", "per_cycle")}
            for law in laws:
                runs = [results[(n, gait, law)] for n in chosen]
                ok = sum(1 for r in runs if r.get("success"))
                cells["success"].append(f"{ok} / {len(runs)} ({100.0 * ok / len(runs):.0f} %)")
                sp = [r["speed_over_design"] for r in runs if r.get("speed_over_design") is not None]
                dr = [r["heading_drift_deg_per_m"] for r in runs if r.get("heading_drift_deg_per_m") is not None]
                cells["speed"].append(_fmt(float(np.mean(sp)) if sp else None, ".2f"))
                cells["drift"].append(_fmt(float(np.mean(dr)) if dr else None, ".2f") +
                                      (f" (max {max(dr):.2f})" if len(dr) > 1 else ""))
                cells["falls"].append(str(sum(1 for r in runs if r.get("fell"))))
                cells["off"].append(str(sum(1 for r in runs if r.get("off_ground_legs"))))
                cells["missed"].append(str(sum(1 for r in runs if r.get("missed_touchdown_legs"))))
                pc = [r["touchdowns_per_cycle"] for r in runs if r.get("touchdowns_per_cycle") is not None]
                cells["per_cycle"].append(_fmt(float(np.mean(pc)) if pc else None, ".2f") +
                                          (f" ({max(pc):.2f})" if len(pc) > 1 else ""))
            lines.append(f"| {gait} | {label} | " + " | ".join(cells["success"] + cells["speed"] + cells["drift"] +
                                                             cells["falls"] + cells["off"] + cells["missed"] +
                                                             cells["per_cycle"]) + " |")
    return lines


def failures(results: dict) -> list:
    out = []
    for (name, gait, law), r in sorted(results.items()):
        if r.get("success"):
            continue
        why = r.get("error") or ", ".join(filter(None, [
            "fell" if r.get("fell") else None,
            f"stuck legs {r['stuck_legs']}" if r.get("stuck_legs") else None,
            None if r.get("reached") else "did not reach the distance",
            None if r.get("completed", True) else f"stopped: {r.get('stopped')}"]))
        out.append(f"- {gait}, {law}, {name}: {why}")
    return out


def run(args) -> int:
    import yaml
    gaits = [g for g in args.gaits.split(",") if g]
    laws = [law for law in args.laws.split(",") if law]
    for g in gaits:
        if g not in ("tripod", "ripple", "wave"):
            raise ValueError(f"--gaits: {g!r} is not tripod, ripple or wave")
    for law in laws:
        if law not in constants.FEEDBACK_LAWS:
            raise ValueError(f"--laws: {law!r} is not one of {', '.join(constants.FEEDBACK_LAWS)}")
    if args.seeds < 0 or args.distance <= 0:
        raise ValueError("--seeds must be >= 0 and --distance > 0")
    base_path = Path(args.config) if args.config else paths.default_config()
    base = yaml.safe_load(base_path.read_text())
    work = Path(paths.ROOT / "build" / "terrain-bench")
    work.mkdir(parents=True, exist_ok=True)
    named = cases(args)
    jobs = []
    for name, edits in named:
        for gait in gaits:
            duration = args.duration or (1.5 + SETTLE_S + args.distance / (0.7 * design_speed(base, gait)))
            for law in laws:
                config_path = work / f"{name}-{gait}-{law}.yaml"
                dump_config(make_config(base, {**edits, "controller.feedback.law": law}), config_path)
                jobs.append((name, gait, law, str(config_path), duration, args.distance))
    workers = args.jobs or len(__import__("os").sched_getaffinity(0))
    started = time.monotonic()
    results = {}
    bar = cli.progress_bar(len(jobs), "terrain-bench", cli.progress_enabled(args.progress), unit="runs")
    with cf.ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("fork")) as pool:
        for job, result in pool.map(_one, jobs):
            results[(job[0], job[1], job[2])] = result
            bar.update(1)
    bar.close()
    wall = time.monotonic() - started
    names = [n for n, _ in named]
    meta = {"machine": machine(), "git": git_state(), "wall_s": wall, "runs": len(jobs)}
    command = (f"tools/hexapod terrain-bench --gaits {','.join(gaits)} --seeds {args.seeds} --first-seed "
               f"{args.first_seed} --rms {args.rms:g} --correlation {args.correlation:g} --step-height "
               f"{args.step_height:g} --distance {args.distance:g} --laws {','.join(laws)}"
               + (f" --duration {args.duration:g}" if args.duration else ""))
    section = [BEGIN, "", "Written by `tools/hexapod terrain-bench` (tools/hexapod_tools/terrain_bench.py); "
               "run it again rather than edit this section:", "", "```", command, "```", "",
               f"- commit {meta['git']['commit']}{' (uncommitted changes)' if meta['git']['dirty'] else ''}; "
               f"{meta['machine']['cpu']}, {meta['runs']} in-process rollouts in {wall / 60:.1f} min by wall clock "
               "(the figures are the lock-step run's states and do not depend on the machine)",
               f"- success: the body walks {args.distance:g} m forward of its start without a fall and without a "
               "stuck leg (none in contact for more than two gait periods without a break); *off the ground*: runs in which a leg "
               "touched nothing for more than two periods (a foot over a hollow; not a failure); *missed a touchdown*: runs in "
               "which a leg went more than 1.5 periods between touchdowns (not a failure either); *touchdowns per leg per "
               "cycle*: every touchdown counted, the worst leg's, so a bounce or a graze shows (1 is one a step); speed and drift over the walk "
               f"from {SETTLE_S:g} s to where it reached the distance; drift is |yaw change| per metre walked",
               f"- heightfields: {args.seeds} seeds from {args.first_seed}, RMS {args.rms * 100:g} cm, correlation "
               f"length {args.correlation * 100:g} cm, flat until x = 0.3 m; the step: a block "
               f"{args.step_height * 100:g} cm high from x = 0.3 m to 0.9 m (up, then down)", ""]
    section += table(results, gaits, laws, names)
    fails = failures(results)
    section += ["", "Runs that failed:" if fails else "No run failed.", ""] + fails + ["", END]
    if args.out:
        Path(args.out).write_text(json.dumps({"meta": meta, "command": command, "results": [
            {"terrain": k[0], "gait": k[1], "law": k[2], **v} for k, v in sorted(results.items())]}, indent=1))
    if args.doc == "-":
        print("\n".join(section))
    else:
        doc = Path(args.doc)
        text = doc.read_text() if doc.exists() else ""
        if BEGIN in text and END in text:
            text = text[:text.index(BEGIN)] + "\n".join(section) + text[text.index(END) + len(END):]
        else:
            text = text.rstrip("\n") + "\n\n## Terrain benchmark\n\n" + "\n".join(section) + "\n"
        doc.write_text(text)
        print(f"terrain-bench: wrote {doc} ({len(jobs)} runs, {wall:.0f} s)")
    for line in table(results, gaits, laws, names):
        print(line)
    return 0


main = cli.command_main("terrain-bench", run)
