"""`tools/hexapod bench`: every performance figure against its goal, into docs/benchmarks.md.

Micro-benchmarks run under Google Benchmark with repetitions; whole-process figures come from
real runs. Each figure is the median over repeated runs with its spread (min to max). A
comparison (the real-time loop against cyclictest, the simulator against MuJoCo, the whole
stack against the simulator alone) runs both sides in the same invocation.

Labels (issue 18, item 4):
- A **real-time factor** is simulated time over elapsed **wall-clock** time. Google Benchmark's
  rate counters divide by CPU time unless a benchmark says UseRealTime; the factors here are
  computed from each repetition's wall-clock `real_time` instead, the CPU-time figure beside.
- **Times** of micro-benchmarks are wall clock (Google Benchmark's `real_time`).
- The command column shows what ran: a benchmark's MinTime set in its source (which
  `--benchmark_min_time` does not override) is read back from the run's name.
- Every figure names the build it measured (the build column and its key under the table).
- `bench` exits 1 when a goal is not met (or a step failed), 0 when every goal is met.

`--only KEY_REGEX --merge` re-measures some rows and keeps the others from the last full run
(docs/benchmarks.json), each row with the date and load it was measured under.
"""
import json
import os
import platform
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from . import netns, paths

describe = "Run the benchmarks and write docs/benchmarks.md (figures beside their goals)."

GAITS = ("tripod", "ripple", "wave")
# Issue 18, item 2: a default step counts only if, against the 1 ms tight-tolerance reference,
# every gait keeps these.
# The cost of transport is what tools/hexapod learn minimises and reports against a 25 % goal
# (issue 16); a step that moves it by more than the learning's own 5 % speed tolerance would let
# the integrator's error pass for a learned saving. The explicit PD spring does work on the joints
# that depends on the step (docs/simulator.md "Joint control"), which speed, duty and lags miss.
ACCURACY_BOUNDS = {"speed": 0.02, "duty": 0.02, "lags_deg": 5.0, "cost_of_transport": 0.05}
REFERENCE_EDITS = {"simulator.physics_dt_s": 0.001, "ground.cvode_rtol": 1.0e-6, "ground.cvode_atol_m": 1.0e-9}
MUJOCO_RATIO_GOAL = 1.5
NULL_SINK = "NullSink: the bytes are dropped, no LCM"
MEMORY_SAMPLING = ("VmHWM, the kernel's peak resident set of the process (/proc/PID/status), read every "
                   "50 ms while it runs; the last read before it exits is the figure")


def add_arguments(parser):
    parser.add_argument("--quick", action="store_true", help="fewer repetitions and shorter runs (a few minutes)")
    parser.add_argument("--out", type=Path,
                        help="where to write the table (default docs/benchmarks.md; with --only, nowhere "
                             "unless given or --merge, so a partial run does not replace the full table)")
    parser.add_argument("--only", help="regex: run only the steps whose key matches (tick, train, sim, stack, "
                                       "rollout, accuracy, mujoco, rt, lcm)")
    parser.add_argument("--merge", action="store_true",
                        help="with --only: keep the other rows from the last run (docs/benchmarks.json) and "
                             "rewrite docs/benchmarks.md with both, each row dated")
    parser.add_argument("--note", action="append", default=[], metavar="TEXT",
                        help="a paragraph for the document, above the table (e.g. what else ran on the machine); "
                             "repeatable; with --merge, added to the notes kept")
    parser.add_argument("--compare", metavar="PRESET_OR_BUILD_DIR",
                        help="also run the compute-bound rows (tick, train, sim, stack) with another build, "
                             "e.g. native (build/native: tools/hexapod build --preset native), and write "
                             "both side by side")


def say(msg):
    print(f"bench: {msg}", flush=True)


def spread(values, fmt="{:.3g}"):
    """'median [min-max] (n)'."""
    if not values:
        return "n/a"
    med = statistics.median(values)
    if len(values) == 1:
        return fmt.format(med)
    return f"{fmt.format(med)} [{fmt.format(min(values))}–{fmt.format(max(values))}] (n={len(values)})"


def google_benchmark(binary, filter_regex, repetitions, extra=(), prefix=()):
    """Runs one Google Benchmark binary (after `prefix`, e.g. taskset); returns ({name:
    [per-repetition rows]}, the command)."""
    cmd = [*prefix, str(paths.executable(binary)), f"--benchmark_filter={filter_regex}",
           f"--benchmark_repetitions={repetitions}", "--benchmark_format=json", *extra]
    out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
    rows = {}
    for b in json.loads(out)["benchmarks"]:
        if b.get("run_type") == "aggregate":
            continue
        rows.setdefault(base_name(b["run_name"]), []).append(b)
    return rows, " ".join(Path(c).name if i == len(prefix) else c for i, c in enumerate(cmd))


def base_name(run_name: str) -> str:
    """A run's name without the settings Google Benchmark appends (/min_time:1.000, /real_time)."""
    return re.sub(r"/(min_time|real_time|repeats|iterations|process_time|manual_time)(:[^/]*)?", "", run_name)


def min_time_note(reps, default="0.5 s, Google Benchmark's default") -> str:
    """What MinTime ran: read from the run's name (set in the source), else the default."""
    for r in reps:
        m = re.search(r"/min_time:([\d.]+)", r.get("run_name", ""))
        if m:
            return f"MinTime {float(m.group(1)):g} s (set in the source)"
    return f"MinTime {default}"


def build_info(build_dir=None) -> dict:
    """The instruction level and flags a build's controller reports (--build-info)."""
    exe = (Path(build_dir) / "bin" if build_dir else paths.bin_dir()) / "hexapod-controller"
    try:
        out = subprocess.run([str(exe), "--build-info"], capture_output=True, text=True, timeout=10)
        return json.loads(out.stdout.strip().splitlines()[-1])
    except (OSError, ValueError, IndexError, subprocess.TimeoutExpired):
        return {}


def describe_build(info: dict) -> str:
    if not info:
        return "unknown build (no --build-info)"
    march = info["march"] if info["march"] == info["isa"] else f"{info['isa']} ({info['march']})"
    return f"{march}, {info['compiler']}, `{info['flags']}`"


def compare_build_dir(name: str) -> Path:
    path = Path(name)
    if not path.is_dir():
        path = paths.ROOT / "build" / name
    if not (path / "bin" / "hexapod-controller").exists():
        raise SystemExit(f"bench: --compare {name}: no build at {path} (build it: tools/hexapod build --preset {name})")
    return path


def to_ns(row, field="real_time"):
    scale = {"ns": 1, "us": 1e3, "ms": 1e6, "s": 1e9}[row["time_unit"]]
    return row[field] * scale


def load_average() -> str:
    try:
        return " ".join(Path("/proc/loadavg").read_text().split()[:3])
    except OSError:
        return "?"


def cpu_jiffies():
    """(stolen, total) jiffies of all CPUs since boot (/proc/stat), as tests/system/conftest.py."""
    try:
        with open("/proc/stat") as f:
            fields = [int(v) for v in f.readline().split()[1:]]
        return fields[7], sum(fields[:8])
    except (OSError, ValueError, IndexError):
        return 0, 0


def verdict_text(ok) -> str:
    return "met" if ok else ("**not met**" if ok is not None else "—")


# ------------------------------------------------------------------------------ the accuracy check
def accuracy_checks(test: dict, ref: dict) -> list:
    """Issue 18, item 2: one gait's settled metrics at the default step (`test`) against the 1 ms
    tight-tolerance reference (`ref`), both segments of metrics.gait_metrics. Returns
    [{"name", "what", "value", "bound", "pass", "text"}]: speed within 2 %, each leg's duty
    factor within 0.02, each leg's touchdown lag within 5 deg, each leg's touchdowns per cycle
    unchanged, and the mechanical cost of transport within 5 % (ACCURACY_BOUNDS)."""
    from .metrics import circ_diff_deg
    out = []

    def add(name, what, value, bound, ok, text):
        out.append({"name": name, "what": what, "value": value, "bound": bound, "pass": bool(ok), "text": text})

    v, vr = test.get("forward_speed_m_s"), ref.get("forward_speed_m_s")
    if v is None or not vr:
        add("speed", "|speed / reference - 1|", None, ACCURACY_BOUNDS["speed"], False, "no speed measured")
    else:
        e = abs(v / vr - 1.0)
        add("speed", "|speed / reference - 1|", e, ACCURACY_BOUNDS["speed"], e <= ACCURACY_BOUNDS["speed"],
            f"{v:.4f} vs {vr:.4f} m/s ({100 * (v / vr - 1):+.2f} %)")
    d, dr = (test.get("duty_factor") or {}).get("per_leg"), (ref.get("duty_factor") or {}).get("per_leg")
    if not d or not dr or any(x is None for x in d + dr):
        add("duty", "largest |duty - reference|", None, ACCURACY_BOUNDS["duty"], False, "a duty factor not measured")
    else:
        errs = [abs(a - b) for a, b in zip(d, dr)]
        k = max(range(len(errs)), key=errs.__getitem__)
        add("duty", "largest |duty - reference|", max(errs), ACCURACY_BOUNDS["duty"],
            max(errs) <= ACCURACY_BOUNDS["duty"], f"leg {k + 1}: {d[k]:.3f} vs {dr[k]:.3f}")
    lag, lagr = (test.get("phase_lag_deg") or {}).get("touchdown"), (ref.get("phase_lag_deg") or {}).get("touchdown")
    if not lag or not lagr or any(x is None for x in lag + lagr):
        add("lags", "largest touchdown-lag difference (deg)", None, ACCURACY_BOUNDS["lags_deg"], False,
            "a leg without touchdown lags")
    else:
        diffs = [abs(float(x)) for x in circ_diff_deg(lag, lagr)]
        k = max(range(len(diffs)), key=diffs.__getitem__)
        add("lags", "largest touchdown-lag difference (deg)", max(diffs), ACCURACY_BOUNDS["lags_deg"],
            max(diffs) <= ACCURACY_BOUNDS["lags_deg"], f"leg {k + 1}: {lag[k]:.1f} vs {lagr[k]:.1f} deg")
    tpc, tpcr = (test.get("touchdowns") or {}).get("per_cycle"), (ref.get("touchdowns") or {}).get("per_cycle")
    if not tpc or not tpcr or any(x is None for x in tpc + tpcr):
        add("touchdowns", "touchdowns per cycle, per leg", None, 0.0, False, "a leg without a complete cycle")
    else:
        diffs = [abs(a - b) for a, b in zip(tpc, tpcr)]
        add("touchdowns", "touchdowns per cycle, per leg", max(diffs), 0.0, max(diffs) < 1e-9,
            " ".join(f"{a:.2f}" for a in tpc) + " vs " + " ".join(f"{b:.2f}" for b in tpcr))
    c, cr = test.get("cost_of_transport"), ref.get("cost_of_transport")
    bound = ACCURACY_BOUNDS["cost_of_transport"]
    if c is None or not cr:
        add("cot", "|cost of transport / reference - 1|", None, bound, False, "no cost of transport measured")
    else:
        e = abs(c / cr - 1.0)
        add("cot", "|cost of transport / reference - 1|", e, bound, e <= bound,
            f"{c:.3f} vs {cr:.3f} ({100 * (c / cr - 1):+.1f} %)")
    return out


def accuracy_table(results: dict) -> list:
    """Markdown lines: per gait, each check's figure at the default step against the reference."""
    lines = ["| gait | speed (default vs 1 ms) | duty, worst leg | touchdown lag, worst leg | touchdowns per cycle, legs 1-6 "
             "| cost of transport | verdict |",
             "|---|---|---|---|---|---|---|"]
    for gait, r in results.items():
        if r.get("error"):
            lines.append(f"| {gait} | {r['error']} | | | | | **not met** |")
            continue
        by = {c["name"]: c for c in r["checks"]}

        def cell(name):
            c = by.get(name)
            if c is None:
                return "n/a"
            return c["text"] + ("" if c["pass"] else " **✗**")
        ok = all(c["pass"] for c in r["checks"])
        lines.append(f"| {gait} | {cell('speed')} | {cell('duty')} | {cell('lags')} | {cell('touchdowns')} | "
                     f"{cell('cot')} | {verdict_text(ok)} |")
    return lines


# ------------------------------------------------------------------------------ the document
def render(doc: dict) -> str:
    """docs/benchmarks.md from a document: {"command", "date", "machine", "versions", "builds":
    {key: text}, "rows": [row], "sections": [(title, [lines])], "comparison": None or {...},
    "notes": [text], "preamble": [lines]}. A row: {"key", "what", "goal", "measured", "verdict",
    "command", "build", "when"} ("when": date and load average of its measurement). Pure: the
    test of the table generator gives it fixed inputs."""
    lines = ["# Benchmarks", "",
             f"Written by `{doc['command']}`; run `tools/hexapod bench` again to refresh "
             "(`--only KEY --merge` re-measures some rows and keeps the others).",
             f"Date: {doc['date']}. Each figure is the median over repeated runs, with its spread [min–max] "
             "and the number of runs.", "",
             "## Machine and versions", "",
             f"- {doc['machine']}", f"- {doc['versions']}", ""]
    lines += list(doc.get("preamble") or [])
    lines += ["## Figures against the goals", "",
              "Real-time factors are simulated time over **wall-clock** time (CPU-time factors beside them where "
              "shown). Micro-benchmark times are wall clock. `when` is the date and the load average (1, 5, 15 "
              "min) at the start of the row's measurement: a machine with a load above its 2 cores slows "
              "the wall-clock figures and the latencies.", "",
              "| what | goal | measured | verdict | command | build | when |",
              "|---|---|---|---|---|---|---|"]
    for r in doc["rows"]:
        cells = [r["what"], r["goal"], r["measured"], r["verdict"], f"`{r['command']}`", r.get("build", ""),
                 r.get("when", "")]
        lines.append("| " + " | ".join(_cell(c) for c in cells) + " |")
    if doc.get("builds"):
        lines += ["", "Builds:"] + [f"- **{k}**: {v}" for k, v in doc["builds"].items()]
    unmet = [r["what"] for r in doc["rows"] if r["verdict"] == "**not met**"]
    lines += ["", f"Goals not met: {len(unmet)}" + (": " + "; ".join(unmet) if unmet else "") +
              (". `tools/hexapod bench` exits 1." if unmet else ". `tools/hexapod bench` exits 0.")]
    for title, body in doc.get("sections") or []:
        lines += ["", f"## {title}", ""] + list(body)
    comp = doc.get("comparison")
    if comp:
        lines += ["", f"## The default level against {comp['name']}", "",
                  "The compute-bound rows again, in the same invocation, with a second build of the same "
                  "commit. Logs replay bit for bit only between builds of one level (docs/determinism.md).",
                  "", f"- left: {comp['left']}", f"- right: {comp['right']}", "",
                  "| what | left | right |", "|---|---|---|"]
        if comp.get("date"):
            lines[-3:-3] = [f"- measured: {comp['date']} (both columns)"]
        theirs, ours = comp["rows"], comp.get("left_rows") or {}
        for r in doc["rows"]:
            if r["key"] in theirs:
                left = ours.get(r["key"], r["measured"])
                lines.append(f"| {_cell(r['what'])} | {_cell(left)} | {_cell(theirs[r['key']])} |")
    if doc.get("notes"):
        lines += ["", "## Notes", ""] + [f"```\n{n}\n```" for n in doc["notes"]]
    return "\n".join(lines) + "\n"


def _cell(text) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")   # a pipe would end the table cell


def exit_code(rows, failed_steps=()) -> int:
    """1 when any goal is not met or a step failed, else 0."""
    return 1 if failed_steps or any(r["verdict"] == "**not met**" for r in rows) else 0


# ------------------------------------------------------------------------------ the measurements

def lockstep_factor(simulator_log: str):
    """The lock-step real-time factor of a hexapod-simulator log, timed from its first target.

    As hexapod-sim-replay is timed around its loop: before the first target the simulator waits
    for the controller to come up and subscribe, and a state sent before then is re-sent 0.1 s
    later, up to half of a 20 s run's wall time. None if the log lacks either line.
    """
    simulated = re.search(r"simulated ([\d.]+) s in ([\d.]+) s wall", simulator_log)
    stepping = re.search(r"lock-step from the first target: ([\d.]+) s wall", simulator_log)
    if not simulated or not stepping or float(stepping.group(1)) <= 0:
        return None
    return float(simulated.group(1)) / float(stepping.group(1))


class Bench:
    def __init__(self, args):
        self.quick = args.quick
        self.reps = 3 if args.quick else 7
        self.only = re.compile(args.only) if args.only else None
        self.rows = []
        self.sections = {}
        self.notes = []
        self.failed = []
        self.build = build_info()
        self.build_key = "B1"
        self.compared = None  # (build info, Bench) of --compare
        self.tripod_logs = []  # (run directory) of the lock-step tripod runs, kept for the MuJoCo row
        self.tmp = Path(tempfile.mkdtemp(prefix="hexapod-bench-"))
        self.accuracy_ok = None
        self.when = ""

    def wanted(self, key):
        return self.only is None or self.only.search(key)

    def add(self, key, what, goal, measured, ok, command, build=None):
        row = {"key": key, "what": what, "goal": goal, "measured": measured, "verdict": verdict_text(ok),
               "command": command, "build": build or self.build_key, "when": self.when}
        self.rows.append(row)
        say(f"{what}: {measured} (goal {goal}: {row['verdict']})")

    def start(self, key):
        self.when = f"{time.strftime('%Y-%m-%d %H:%M')}, load {load_average()}"

    # -- micro-benchmarks ---------------------------------------------------
    def controller_tick(self):
        rows, cmd = google_benchmark("motion_benchmarks", "BM_ControllerStep(DuringTransition)?/(10|30|50)$", self.reps)
        for rules in (10, 30, 50):
            reps = rows.get(f"BM_ControllerStep/{rules}", [])
            ns = [to_ns(r) for r in reps]
            cpu = [to_ns(r, "cpu_time") for r in reps]
            measured = spread(ns, "{:.0f}") + f" ns wall (CPU {spread(cpu, '{:.0f}')} ns); {min_time_note(reps)}"
            if rules == 30:
                self.add("tick", "controller tick (CPG + 12 DMPs), steady walking, 30 rules", "≤ 2 µs median",
                         measured, bool(ns) and statistics.median(ns) <= 2000, cmd)
            else:
                self.add(f"tick{rules}", f"controller tick, steady walking, {rules} rules", "—", measured, None, cmd)
        reps = rows.get("BM_ControllerStepDuringTransition/30", [])
        ns = [to_ns(r) for r in reps]
        cpu = [to_ns(r, "cpu_time") for r in reps]
        self.add("tick_transition", "controller tick during a gait transition (two gaits' forcing terms "
                 "blended; a new 10 s transition every 100 ticks), 30 rules", "≤ 2 µs median",
                 spread(ns, "{:.0f}") + f" ns wall (CPU {spread(cpu, '{:.0f}')} ns); {min_time_note(reps)}",
                 bool(ns) and statistics.median(ns) <= 2000, cmd)
        rows, cmd = google_benchmark("bench_control_loop", "BM_ControlLoop", self.reps)
        for name, key, label in (
                ("BM_ControlLoop_RealtimeTick", "loop_rt", "real-time tick: step, encode, publish"),
                ("BM_ControlLoop_LockstepState", "loop_ls", "lock-step: state in, step, targets out"),
                ("BM_ControlLoop_RealtimeTickDuringTransition", "loop_transition",
                 "real-time tick during a gait transition")):
            reps = rows.get(name, [])
            allocs = max((r.get("allocs_per_tick", 0) for r in reps), default=None)
            self.add(key, f"controller loop body ({label}; publish to a {NULL_SINK}), allocations per tick",
                     "0 allocations",
                     ("n/a" if allocs is None else f"{allocs:g} allocations") +
                     f"; {spread([to_ns(r) for r in reps], '{:.0f}')} ns wall; {min_time_note(reps)}",
                     allocs == 0, cmd)

    def training(self):
        rows, cmd = google_benchmark("motion_benchmarks", "BM_TrainGaitLibrary/30$", self.reps)
        reps = rows.get("BM_TrainGaitLibrary/30", [])
        ms = [to_ns(r) / 1e6 for r in reps]
        self.add("train", "training all three gaits at start-up", "≤ 50 ms in all",
                 spread(ms, "{:.1f}") + f" ms wall; {min_time_note(reps)}",
                 bool(ms) and statistics.median(ms) <= 50, cmd)

    def simulator(self):
        rows, cmd = google_benchmark("bench_simulator", "BM_PhysicsStep_WalkingTripod_Cvode", self.reps)
        reps = next(iter(rows.values()), [])
        # One iteration is one physics step: the factor is the step over its wall-clock time.
        wall = [r["dt_ms"] * 1e-3 / (to_ns(r) * 1e-9) for r in reps if r.get("dt_ms")]
        cpu = [r["dt_ms"] * 1e-3 / (to_ns(r, "cpu_time") * 1e-9) for r in reps if r.get("dt_ms")]
        detail = ""
        if reps:
            r = reps[0]
            detail = (f"; step {r.get('dt_ms', 1):g} ms; per step ODE {r.get('ode_us', 0):.1f} µs, "
                      f"ground force {r.get('ground_us', 0):.1f} µs, control {r.get('control_us', 0):.1f} µs")
        self.add("sim", "simulator, headless, CVODE ground force, walking tripod (in-process controller), one core",
                 "≥ 85× real time", spread(wall, "{:.1f}") + f"× by wall clock (CPU time: {spread(cpu, '{:.1f}')}×)"
                 + detail + f"; {min_time_note(reps)}",
                 bool(wall) and statistics.median(wall) >= 85, cmd + f" ({min_time_note(reps)})")

    # -- the in-process rollout (issue 16) ---------------------------------------
    ROLLOUT_SCRIPT = ("import sys, time, json; sys.path.insert(0, sys.argv[1]); import hexapod_rollout as m; "
                      "n = int(sys.argv[2]); out = []\n"
                      "for _ in range(n):\n"
                      "    t0 = time.perf_counter(); r = m.rollout(gait='tripod', duration_s=20.0, keep_states=False)\n"
                      "    out.append(time.perf_counter() - t0); assert r['completed']\n"
                      "print(json.dumps(out))")

    def rollouts(self):
        """One 20 s rollout on one pinned core against the simulator alone (the sim row's benchmark)
        measured right before it on the same core; rollouts per second on 1 and 2 worker
        processes; and a small search on the process pool and on Ray."""
        from . import mujoco_bench
        cpu = mujoco_bench.quiet_cpu()
        module_dir = str(paths.build_dir() / "python")
        taskset = ["taskset", "-c", str(cpu)] if shutil.which("taskset") else []
        def simulator_alone():
            rows, cmd = google_benchmark("bench_simulator", "BM_PhysicsStep_WalkingTripod_Cvode", self.reps,
                                         prefix=taskset)
            reps = next(iter(rows.values()), [])
            return [r["dt_ms"] * 1e-3 / (to_ns(r) * 1e-9) for r in reps if r.get("dt_ms")], cmd

        # The simulator alone right before and right after the rollouts, on the same core: a
        # VM's speed drifts by 5-10 % over a minute here, and one side measured alone would
        # carry that drift into the ratio.
        alone, sim_cmd = simulator_alone()
        n = 3 if self.quick else 5
        out = subprocess.run(taskset + [sys.executable, "-c", self.ROLLOUT_SCRIPT, module_dir, str(n)],
                             capture_output=True, text=True, check=True, timeout=600).stdout
        walls = json.loads(out.strip().splitlines()[-1])
        factors = [20.0 / w for w in walls]
        alone += simulator_alone()[0]
        ratio = statistics.median(factors) / statistics.median(alone) if alone and factors else None
        self.add("rollout", "in-process 20 s tripod rollout (hexapod_rollout.rollout: training, controller and "
                 "simulator, no LCM), start-up included, one pinned core, against the simulator alone "
                 "(bench_simulator's walking tripod) on the same core just before and after",
                 "≥ 0.9× the simulator alone",
                 f"{spread(factors, '{:.1f}')}× real time by wall clock against {spread(alone, '{:.1f}')}× alone: "
                 f"{ratio:.2f}×" if ratio else "n/a", ratio is not None and ratio >= 0.9,
                 f"taskset -c {cpu} python: hexapod_rollout.rollout(gait='tripod', duration_s=20) x{n}; {sim_cmd}")
        # Rollouts per second: 4 per worker (2 quick), on a pool of 1 and of 2 worker processes,
        # each pool size measured 3 times (2 quick), alternating, and the best kept: what the
        # cores can do. Two pinned workers need the whole VM, and any other task on it
        # for a second or two (seen here: 1.41x to 2.00x in three runs of one build) lowers
        # one measurement, never raises it.
        per_s = {}
        allowed = sorted(os.sched_getaffinity(0))
        pools = sorted({1, min(2, len(allowed))})
        per_worker = 2 if self.quick else 4
        for _ in range(2 if self.quick else 3):
            for workers in pools:
                t0 = time.perf_counter()
                procs = [subprocess.Popen((["taskset", "-c", str(allowed[k % len(allowed)])] if taskset else [])
                                          + [sys.executable, "-c", self.ROLLOUT_SCRIPT, module_dir, str(per_worker)],
                                          stdout=subprocess.PIPE, text=True) for k in range(workers)]
                for proc in procs:
                    proc.communicate(timeout=600)
                per_s.setdefault(workers, []).append(workers * per_worker / (time.perf_counter() - t0))
        best = {workers: max(v) for workers, v in per_s.items()}
        scaling = best.get(2, 0) / best[1] if 2 in best else None
        shown = {w: ", ".join(f"{x:.2f}" for x in v) for w, v in per_s.items()}
        self.add("rollout_scaling", "20 s tripod rollouts per second of wall time, on 1 and on 2 worker "
                 "processes (each pinned to its own core, start-up included), the best of "
                 f"{len(per_s[1])} alternating measurements each", "scaling ≥ 1.8× on 2 cores",
                 f"1 core {best[1]:.2f}/s (of {shown[1]})" + (
                     f", 2 cores {best[2]:.2f}/s (of {shown[2]}): {scaling:.2f}×" if scaling else
                     " (one core allowed: no scaling measured)"),
                 scaling is not None and scaling >= 1.8, "python: hexapod_rollout.rollout(...) on 1 and 2 processes")
        # The same small search on both backends (tools/hexapod learn).
        from . import learn
        import argparse
        import yaml
        times, results = {}, {}
        for backend_name in learn.BACKENDS:
            args = argparse.Namespace(config=paths.default_config(), generations=2, population=4, sigma=0.15,
                                      duration=8.0, settle=2.0, envelope=0, envelope_seed=7, resume=False, start_from=None,
                                      backend=backend_name, jobs=len(allowed), ray_address=None)
            t0 = time.perf_counter()
            backend = learn.make_backend(args)
            try:
                configs = learn.envelope_configs(yaml.safe_load(args.config.read_text()), 0, 7,
                                                 self.tmp / f"learn-{backend_name}" / "configs")
                refs, _ = learn.shipped_references(backend, "tripod", configs, args.duration, args.settle)
                results[backend_name] = learn.search(args, backend, self.tmp / f"learn-{backend_name}", "cma", 1,
                                                     "tripod", configs, refs, False)
            finally:
                backend.close()
            times[backend_name] = time.perf_counter() - t0
        same = results["pool"]["best"] == results["ray"]["best"]
        self.add("learn_backends", f"tools/hexapod learn, 2 generations of 4 candidates (9 rollouts of 8 s), "
                 f"{len(allowed)} workers: process pool against a local Ray cluster, start-up included",
                 "the same best parameters",
                 f"pool {times['pool']:.1f} s, Ray {times['ray']:.1f} s wall; best parameters "
                 + ("identical" if same else "DIFFERENT"), same,
                 "learn.search(..., backend pool | ray) (tests/python/test_learn.py checks the same)")

    # -- whole processes ------------------------------------------------------
    def lockstep_run(self, gait, duration, config, out):
        """A `tools/hexapod run --mode lockstep`; returns (exit code, out dir)."""
        result = subprocess.run([sys.executable, "-m", "hexapod_tools", "run", "--mode", "lockstep", "--gait",
                                 gait, "--duration", f"{duration:g}", "--config", str(config), "--out", str(out),
                                 "--quiet"], capture_output=True, text=True)
        if result.returncode != 0:
            self.notes.append(f"lock-step {gait} run in {out} exited {result.returncode}:\n{result.stdout[-2000:]}")
        return result.returncode

    def lockstep_stack(self):
        from . import mujoco_bench
        duration = 20
        runs = 3
        factors, alone, rss = [], [], {"controller": [], "simulator": []}
        overhead_us = []
        cmd = f"tools/hexapod run --mode lockstep --gait tripod --duration {duration}"
        cpu = mujoco_bench.quiet_cpu()
        for i in range(runs):
            out = self.tmp / f"stack-{i}"
            if self.lockstep_run("tripod", duration, paths.default_config(), out) != 0:
                continue
            factor = lockstep_factor((out / "simulator.log").read_text())
            if factor is not None:
                factors.append(factor)
            summary = json.loads((out / "run.json").read_text())
            for name in rss:
                kb = summary["processes"][name]["peak_rss_kb"]
                if kb:
                    rss[name].append(kb / 1024)
            self.tripod_logs.append(out)
            # The simulator alone on this run's own targets, right after it.
            try:
                from . import logread
                import yaml
                config = yaml.safe_load((out / "config.yaml").read_text())
                stream = mujoco_bench.targets_from_log(logread.read_log(out / "hexapod.lcmlog", progress=False),
                                                       1.0 / float(config["controller"]["rate_hz"]))
                targets = out / "targets.bin"
                mujoco_bench.write_targets(stream, targets)
                r = mujoco_bench.sim_replay(targets, out / "config.yaml", cpu, repeat=1)
                alone.append(r["rtf_wall"][0])
                if factor is not None:
                    period = 1.0 / float(config["controller"]["rate_hz"])
                    overhead_us.append(1e6 * period * (1.0 / factors[-1] - 1.0 / alone[-1]))
            except (OSError, ValueError, subprocess.CalledProcessError) as err:
                self.notes.append(f"simulator-alone replay of {out} failed: {err}")
        self.add("stack", f"whole stack in lock-step over LCM ({duration} s of tripod)", "≥ 30× real time",
                 spread(factors, "{:.1f}") + "× by wall clock (the simulator's own wall time from its first target)",
                 bool(factors) and statistics.median(factors) >= 30, cmd)
        ratios = [f / a for f, a in zip(factors, alone)]
        self.add("stack_vs_sim", "whole stack in lock-step against the simulator alone on the same run's targets "
                 "(hexapod-sim-replay, no LCM), each pair in the same run",
                 "≥ 50 % of the simulator alone",
                 f"{spread([100 * r for r in ratios], '{:.0f}')} %; simulator alone {spread(alone, '{:.1f}')}×; "
                 f"the rest, per 10 ms tick: {spread(overhead_us, '{:.0f}')} µs of wall time outside the physics "
                 "(the LCM round trip: state out, the controller's tick, targets back, the logger's copy of both)",
                 bool(ratios) and statistics.median(ratios) >= 0.5,
                 cmd + "; hexapod-sim-replay --targets RUN/targets.bin --config RUN/config.yaml")
        for name, goal in (("controller", 16), ("simulator", 32)):
            self.add(f"rss_{name}", f"peak resident memory, {name}, lock-step", f"≤ {goal} MB",
                     spread(rss[name], "{:.1f}") + f" MB ({MEMORY_SAMPLING})",
                     bool(rss[name]) and max(rss[name]) <= goal, cmd)

    def accuracy(self):
        """Issue 18, item 2: every gait at the default step against the 1 ms tight-tolerance reference."""
        import yaml
        from . import logread, metrics, sweep
        duration, settle = (12.0, 4.0) if self.quick else (20.0, 4.0)
        base = yaml.safe_load(paths.default_config().read_text())
        ref_cfg = self.tmp / "reference.yaml"
        sweep.dump_config(sweep.make_config(base, REFERENCE_EDITS), ref_cfg)
        results = {}
        for gait in GAITS:
            segs = {}
            for label, cfg in (("default", paths.default_config()), ("reference", ref_cfg)):
                out = self.tmp / f"accuracy-{gait}-{label}"
                code = self.lockstep_run(gait, duration, cfg, out)
                log = out / "hexapod.lcmlog"
                if not log.exists():
                    segs[label] = {"error": f"the {label} run wrote no log (exit {code})"}
                    continue
                config = yaml.safe_load((out / "config.yaml").read_text())
                m = metrics.gait_metrics(logread.read_log(log, progress=False), config, settle_s=settle)
                seg = next((s for s in m.get("segments", []) if s.get("gait") == gait), None)
                segs[label] = seg if seg is not None else {"error": f"no {gait} walk in the {label} log"}
            err = segs["default"].get("error") or segs["reference"].get("error")
            results[gait] = {"error": err} if err else {"checks": accuracy_checks(segs["default"], segs["reference"])}
        ok = all(not r.get("error") and all(c["pass"] for c in r["checks"]) for r in results.values())
        self.accuracy_ok = ok
        dt = base["simulator"]["physics_dt_s"]
        failing = [f"{g}: {c['name']} ({c['text']})" for g, r in results.items() for c in r.get("checks", [])
                   if not c["pass"]] + [f"{g}: {r['error']}" for g, r in results.items() if r.get("error")]
        self.add("accuracy", f"accuracy of the default step ({1e3 * dt:g} ms) against 1 ms at rtol 1e-6 / atol "
                 "1e-9 m, tripod, ripple and wave (table below)",
                 "speed within 2 %, duty within 0.02, touchdown lags within 5°, touchdowns per cycle unchanged, "
                 "cost of transport within 5 %",
                 "all three gaits pass" if ok else "fails: " + "; ".join(failing), ok,
                 f"tools/hexapod run --mode lockstep --gait G --duration {duration:g} (and --config with "
                 f"simulator.physics_dt_s 0.001, ground.cvode_rtol 1e-6, ground.cvode_atol_m 1e-9); "
                 f"metrics.gait_metrics settle {settle:g} s")
        self.sections["accuracy"] = (
            "Accuracy of the default step, per gait",
            [f"Each gait walked {duration:g} s in lock-step at the shipped config (step {1e3 * dt:g} ms, the "
             f"{base['joint_control']['pd_spring']} PD spring, CVODE "
             f"rtol {base['ground']['cvode_rtol']:g}, atol {base['ground']['cvode_atol_m']:g} m) and at the "
             "reference (1 ms, rtol 1e-6, atol 1e-9 m, the same spring); the project's metrics (`metrics.gait_metrics`, "
             f"settled from {settle:g} s) of both, side by side. Bounds: speed 2 %, duty 0.02 per leg, "
             "touchdown lag 5° per leg, touchdowns per cycle equal per leg, mechanical cost of transport 5 % "
             "(what the learning minimises: docs/learning.md). The MuJoCo row counts only if this passes.",
             ""] + accuracy_table(results))

    def mujoco(self):
        from . import mujoco_bench
        reps = 3 if self.quick else 5
        if not self.tripod_logs:
            out = self.tmp / "mujoco-tripod"
            if self.lockstep_run("tripod", 20, paths.default_config(), out) != 0:
                raise RuntimeError("the lock-step tripod run for the MuJoCo comparison failed")
            self.tripod_logs.append(out)
        run = self.tripod_logs[0]
        r = mujoco_bench.compare(run / "hexapod.lcmlog", run / "config.yaml", reps=reps, log=say)
        cmd = ("tools/hexapod run --mode lockstep --gait tripod --duration 20; its targets through "
               "hexapod-sim-replay and mujoco.rollout, alternating, on CPU "
               f"{r['cpu']} (taskset / sched_setaffinity)")
        what = ("simulator against MuJoCo, same robot, same targets, equal accuracy "
                "(real-time factors by wall clock, one pinned core, the same run)")
        if r.get("error"):
            self.add("mujoco", what, f"ratio ≥ {MUJOCO_RATIO_GOAL}", r["error"], False, cmd, "B1 and M")
            return
        sim = statistics.median(r["sim_rtf_wall"])
        c, s = r["chosen"], r.get("strict")
        text = (f"simulator at {1e3 * r['sim_dt_s']:g} ms: {spread(r['sim_rtf_wall'], '{:.0f}')}× "
                f"(CPU time {spread(r['sim_rtf_cpu'], '{:.0f}')}×); MuJoCo {mujoco_bench.mujoco_version()}, "
                f"{c['variant']} at {1e3 * c['step_s']:.4g} ms ({100 * c['error']:+.2f} % of its 1 ms distance): "
                f"{spread(c['rtf_wall'], '{:.0f}')}× (CPU time {spread(c['rtf_cpu'], '{:.0f}')}×); "
                f"**ratio {c['ratio']:.2f}**")
        if s is not None and s is not c:
            text += (f". Strict rule (every smaller step within 2 % too): {s['variant']} at "
                     f"{1e3 * s['step_s']:.4g} ms, {spread(s['rtf_wall'], '{:.0f}')}×, ratio {s['ratio']:.2f}")
        text += (f". Distances over {r['seconds']:g} s: simulator {r['sim_distance_m']:.3f} m (its replay equals "
                 f"the logged run to {r['replay_vs_log_max_m']:.2g} m), MuJoCo {c['reference_distance_m']:.3f} m "
                 "at 1 ms")
        ok = c["ratio"] >= MUJOCO_RATIO_GOAL
        if self.accuracy_ok is False:
            text += "; the accuracy check failed, so the default step does not count"
            ok = False
        elif self.accuracy_ok is None:
            text += "; the accuracy check did not run in this invocation"
        self.add("mujoco", what, f"ratio ≥ {MUJOCO_RATIO_GOAL}, at a default step that passes the accuracy check",
                 text, ok, cmd, "B1 and M")
        self.sections["mujoco"] = (
            "The simulator against MuJoCo",
            [f"Same robot (`robot_model.RobotModel.to_mjcf`, from `config/hexapod.yaml`: the ODE model's links, "
             "masses, inertias, hinges, limits and link boxes, a 5 mm sphere per foot), same targets (the "
             f"{r['ticks']} joint targets of a logged lock-step tripod run, interpolated as the simulator "
             "interpolates them), the config's PD gains and torque limit. MuJoCo's ground is its default soft "
             "contact, not the Table 2.2 spring-damper, so each side is held to its own 1 ms run. "
             "**Real-time factor by wall clock** = simulated seconds over the elapsed wall-clock seconds of the "
             "loop that advances the physics (`hexapod-sim-replay`: steady_clock around its replay loop; "
             "MuJoCo: `time.perf_counter` around `mujoco.rollout.rollout` over a precomputed control stream), "
             "on one CPU, both sides alternating in one invocation; model building excluded. The CPU-time "
             "factor is the same over the thread's CPU time: on a loaded machine the two differ by the time "
             "other processes held the core.", "",
             "MuJoCo's search (distance against the same variant at 1 ms; real-time factor of one run; the "
             "issue's rule takes the largest step within 2 % — **chosen** — and the strict rule the largest "
             "below which every step is within 2 %):", ""] + mujoco_bench.search_table(r)
            + ["", f"Timed side by side ({reps} alternating runs each, CPU {r['cpu']}); the row above takes the "
               "fastest variant under each rule:", ""] + mujoco_bench.timed_table(r))

    def realtime_loop(self):
        seconds = 10 if self.quick else 60
        runs = 3
        cyclictest = shutil.which("cyclictest")
        text = paths.default_config().read_text()
        config = self.tmp / "realtime-1khz.yaml"
        # 1 kHz control, and the simulator's step with it (it must divide the control period).
        text = re.sub(r"(?m)^(  rate_hz:) *[0-9.]+", r"\g<1> 1000.0", text)
        text = re.sub(r"(?m)^(  physics_dt_s:) *[0-9.]+", r"\g<1> 0.001", text)
        config.write_text(text)
        per_run = []
        for i in range(runs):
            out = self.tmp / f"realtime-{i}"
            s0 = cpu_jiffies()
            run = subprocess.Popen([sys.executable, "-m", "hexapod_tools", "run", "--mode", "realtime", "--gait",
                                    "tripod", "--duration", str(seconds), "--config", str(config), "--out",
                                    str(out), "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                   text=True)
            ct_out = ""
            if cyclictest:
                ct = subprocess.run([cyclictest, "-t1", "-p80", "-i1000", f"-l{seconds * 1000}", "-q", "-m", "-h",
                                     "2000"], capture_output=True, text=True)
                ct_out = ct.stdout + ct.stderr
            run_out, _ = run.communicate(timeout=seconds * 3 + 120)
            s1 = cpu_jiffies()
            steal = (s1[0] - s0[0]) / max(s1[1] - s0[1], 1)
            ctl = (out / "controller.log").read_text(errors="replace") if (out / "controller.log").exists() else ""
            m = re.search(r"wake latency p50 (\d+) us, p99 (\d+) us, max (\d+) us", ctl)
            o = re.search(r"(\d+) cycles, (\d+) overruns, (\d+) missed", ctl)
            summary = json.loads((out / "run.json").read_text()) if (out / "run.json").exists() else {}
            rss = {n: (p.get("peak_rss_kb") or 0) / 1024 for n, p in (summary.get("processes") or {}).items()}
            if not m or not o:
                self.notes.append(f"real-time run {i} gave no latency line:\n{run_out[-1500:]}\n{ctl[-1500:]}")
                continue
            per_run.append({"p50": int(m.group(1)), "p99": int(m.group(2)), "max": int(m.group(3)),
                            "cycles": int(o.group(1)), "overruns": int(o.group(2)), "missed": int(o.group(3)),
                            "ct_p99": self.cyclictest_p99(ct_out), "ct_max": _int(r"# Max Latencies:\s+(\d+)", ct_out),
                            "steal": steal, "rss": rss, "exit": run.returncode})
        cmd = (f"tools/hexapod run --mode realtime --gait tripod --duration {seconds} (controller.rate_hz 1000, "
               f"simulator.physics_dt_s 0.001), beside cyclictest -t1 -p80 -i1000 -l{seconds * 1000} -m -h 2000; "
               f"{runs} runs")
        if not per_run:
            self.add("rt", "real-time loop at 1 kHz, simulator running", "wake p99 ≤ 1.5 × cyclictest p99; 0 overruns",
                     "every run failed", False, cmd)
            return
        p99 = [r["p99"] for r in per_run]
        ct = [r["ct_p99"] for r in per_run if r["ct_p99"] is not None]
        missed = [r["missed"] for r in per_run]
        cycles = [r["cycles"] for r in per_run]
        overruns = sum(r["overruns"] for r in per_run)
        steal_text = "/".join(f"{100 * r['steal']:.1f}" for r in per_run)
        ok = (bool(ct) and len(ct) == len(per_run) and all(r["p99"] <= 1.5 * max(r["ct_p99"], 1) for r in per_run)
              and overruns == 0 and all(r["missed"] <= 0.01 * r["cycles"] for r in per_run))
        self.add("rt", f"real-time loop at 1 kHz for {seconds} s, the simulator running beside it "
                 "(whole stack, real time)",
                 "in every run: wake p99 ≤ 1.5 × cyclictest p99 of the same time; 0 overruns; missed cycles ≤ 1 %",
                 f"wake p50 {spread([r['p50'] for r in per_run], '{:.0f}')} µs, p99 {spread(p99, '{:.0f}')} µs, "
                 f"max {spread([r['max'] for r in per_run], '{:.0f}')} µs; {overruns} overruns; missed "
                 f"{'/'.join(str(x) for x in missed)} of {'/'.join(str(c) for c in cycles)} cycles; cyclictest "
                 f"p99 {spread(ct, '{:.0f}')} µs, max {spread([r['ct_max'] for r in per_run if r['ct_max']], '{:.0f}')}"
                 f" µs; steal {steal_text} %", ok, cmd)
        for name, goal in (("controller", 16), ("simulator", 32)):
            mb = [r["rss"].get(name, 0) for r in per_run if r["rss"].get(name)]
            self.add(f"rss_rt_{name}", f"peak resident memory, {name}, real time at 1 kHz", f"≤ {goal} MB",
                     spread(mb, "{:.1f}") + f" MB ({MEMORY_SAMPLING})", bool(mb) and max(mb) <= goal, cmd)

    @staticmethod
    def cyclictest_p99(text):
        """The 99th percentile from cyclictest's -h histogram (1 us buckets)."""
        hist = re.findall(r"^(\d{6})\s+(\d+)", text, re.M)
        if hist:
            counts = [(int(b), int(n)) for b, n in hist]
            total = sum(n for _, n in counts)
            seen = 0
            for bucket, n in counts:
                seen += n
                if seen >= 0.99 * total:
                    return bucket
        return None

    def lcm_latency(self):
        count = 5000 if self.quick else 20000
        values, lost, detail = [], [], ""
        probe = str(paths.executable("hexapod-lcm-latency"))
        with netns.private_network("hexapod-lat") as (prefix, url):
            for _ in range(self.reps if not self.quick else 2):
                rx = subprocess.Popen(prefix + [probe, "--role", "receive", "--lcm-url", url, "--count", str(count)],
                                      stdout=subprocess.PIPE, text=True)
                rx.stdout.readline()  # "ready"
                subprocess.run(prefix + [probe, "--role", "send", "--lcm-url", url, "--count", str(count),
                                         "--rate", "1000"], check=True)
                result = json.loads(rx.communicate(timeout=60)[0].strip().splitlines()[-1])
                values.append(result["p99_us"])
                lost.append(result["sent"] - result["received"])
                detail = (f"; p50 {result['p50_us']} µs; encode {result['encode_ns']} ns, decode "
                          f"{result['decode_ns']} ns of it")
        self.add("lcm", "LCM, joint_targets_t from one process to another (1 kHz)", "p99 ≤ 200 µs; none lost",
                 spread(values, "{:.0f}") + " µs" + detail + f"; lost {'/'.join(str(x) for x in lost)} of "
                 f"{count} per run", bool(values) and statistics.median(values) <= 200 and not any(lost),
                 f"hexapod-lcm-latency --role receive|send --count {count} --rate 1000")

    def document(self, command) -> dict:
        builds = {self.build_key: describe_build(self.build) + " (every project executable: the benchmarks, "
                  "hexapod-simulator, hexapod-controller, hexapod-sim-replay, hexapod-lcm-latency)"}
        if any(r["build"] != self.build_key for r in self.rows):
            from .mujoco_bench import mujoco_version
            builds["M"] = (f"MuJoCo {mujoco_version()}, the PyPI wheel in .venv, as its maintainers built it "
                           "(its compile flags are not reported by the wheel)")
        comp = None
        if self.compared:
            info, other = self.compared
            theirs = {r["key"]: r["measured"] for r in other.rows}
            comp = {"name": info.get("isa", "another build"), "left": describe_build(self.build),
                    "right": describe_build(info), "rows": theirs, "date": time.strftime("%Y-%m-%d %H:%M"),
                    "left_rows": {r["key"]: r["measured"] for r in self.rows if r["key"] in theirs}}
            self.notes += other.notes
        return {"command": command, "date": time.strftime("%Y-%m-%d %H:%M"), "machine": machine(),
                "versions": versions(), "builds": builds, "rows": self.rows,
                "sections": [self.sections[k] for k in ("accuracy", "mujoco") if k in self.sections],
                "comparison": comp, "notes": self.notes}


def _int(pattern, text):
    m = re.search(pattern, text)
    return int(m.group(1)) if m else None


def machine():
    cpu = "?"
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    mem = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30
    return f"{cpu}, {os.cpu_count()} cores, {mem:.0f} GiB, Linux {platform.release()}"


def versions():
    def pkg(name):
        out = subprocess.run(["dpkg-query", "-W", "-f=${Version}", name], capture_output=True, text=True)
        return out.stdout.strip() or "?"
    gcc = subprocess.run(["gcc", "-dumpfullversion"], capture_output=True, text=True).stdout.strip()
    from .mujoco_bench import mujoco_version
    return (f"gcc {gcc}; ODE {pkg('libode-dev')}; SUNDIALS {pkg('libsundials-dev')}; LCM {pkg('liblcm-dev')}; "
            f"Eigen {pkg('libeigen3-dev')}; Google Benchmark {pkg('libbenchmark-dev')}; MuJoCo {mujoco_version()}")


def merge_rows(old_rows, new_rows) -> list:
    """The old document's rows with those of the keys measured now replaced (in the old order,
    new keys at the end)."""
    new = {r["key"]: r for r in new_rows}
    out = [new.pop(r["key"], r) for r in old_rows]
    return out + [r for r in new_rows if r["key"] in new]


def merge_document(old: dict, doc: dict, command: str) -> None:
    """--merge: the last document's rows, sections, notes and comparison, with what was
    measured now in their place."""
    doc["rows"] = merge_rows(old.get("rows", []), doc["rows"])
    titles = {t for t, _ in doc["sections"]}
    doc["sections"] = [tuple(s) for s in old.get("sections", []) if s[0] not in titles] + doc["sections"]
    doc["notes"] = old.get("notes", []) + doc["notes"]
    doc["preamble"] = old.get("preamble", []) + doc["preamble"]
    doc["builds"] = dict(old.get("builds", {}), **doc["builds"])
    if doc["comparison"] is None and old.get("comparison"):
        # A comparison stays with the figures it was measured beside.
        kept = dict(old["comparison"])
        if "left_rows" not in kept:
            kept["left_rows"] = {r["key"]: r["measured"] for r in old.get("rows", []) if r["key"] in kept["rows"]}
        doc["comparison"] = kept
    doc["command"] = f"{old.get('command', 'tools/hexapod bench')}` and `{command} --merge"


def main(args) -> int:
    bench = Bench(args)
    steps = [("tick", bench.controller_tick), ("train", bench.training), ("sim", bench.simulator),
             ("stack", bench.lockstep_stack), ("rollout", bench.rollouts), ("accuracy", bench.accuracy),
             ("mujoco", bench.mujoco),
             ("rt", bench.realtime_loop), ("lcm", bench.lcm_latency)]
    for key, step in steps:
        if bench.wanted(key):
            say(f"running {key} ...")
            bench.start(key)
            try:
                step()
            except (subprocess.CalledProcessError, subprocess.TimeoutExpired, OSError, ValueError, RuntimeError,
                    KeyError, SystemExit) as err:
                bench.notes.append(f"{key} failed: {err}")
                bench.failed.append(key)
                say(f"{key} failed: {err}")
    if args.compare:
        other_dir = compare_build_dir(args.compare)
        saved = os.environ.get("HEXAPOD_BUILD_DIR")
        os.environ["HEXAPOD_BUILD_DIR"] = str(other_dir)
        try:
            other = Bench(args)
            say(f"the same compute-bound rows with {describe_build(other.build)}")
            for key, step in steps[:4]:
                if other.wanted(key):
                    say(f"running {key} ({args.compare}) ...")
                    other.start(key)
                    try:
                        step.__func__(other)
                    except (subprocess.CalledProcessError, OSError, ValueError, SystemExit) as err:
                        other.notes.append(f"{key} ({args.compare}) failed: {err}")
            bench.compared = (other.build, other)
        finally:
            if saved is None:
                os.environ.pop("HEXAPOD_BUILD_DIR")
            else:
                os.environ["HEXAPOD_BUILD_DIR"] = saved
    command = "tools/hexapod bench" + (" --quick" if args.quick else "") + (f" --only '{args.only}'" if args.only else "")
    doc = bench.document(command)
    doc["preamble"] = [line for note in args.note for line in (note, "")]
    default_md = paths.ROOT / "docs" / "benchmarks.md"
    sidecar = default_md.with_suffix(".json")
    if args.merge and args.only:
        if sidecar.exists():
            old = json.loads(sidecar.read_text())
            merge_document(old, doc, command)
        out = args.out or default_md
    else:
        out = args.out or (None if args.only else default_md)
    if out:
        out.write_text(render(doc))
        if out == default_md:
            sidecar.write_text(json.dumps(doc, indent=1, ensure_ascii=False) + "\n")
        say(f"wrote {out}")
    shutil.rmtree(bench.tmp, ignore_errors=True)
    code = exit_code(doc["rows"] if args.merge else bench.rows, bench.failed)
    if code:
        say("a goal is not met (or a step failed): exit 1")
    return code
