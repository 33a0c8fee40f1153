"""`tools/hexapod bench`: every performance figure against its goal, into docs/benchmarks.md.

Micro-benchmarks run under Google Benchmark with repetitions; whole-process
figures come from real runs. Each figure is the median over repeated runs with
its spread (min to max). A comparison (the real-time loop against cyclictest)
runs both sides in the same invocation.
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


def add_arguments(parser):
    parser.add_argument("--quick", action="store_true", help="fewer repetitions and shorter runs (about a minute)")
    parser.add_argument("--out", type=Path,
                        help="where to write the table (default docs/benchmarks.md; with --only, nowhere "
                             "unless given, so a partial run does not replace the full table)")
    parser.add_argument("--only", help="regex: run only the rows whose key matches")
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


def google_benchmark(binary, filter_regex, repetitions, extra=()):
    """Runs one Google Benchmark binary; returns {name: [per-repetition rows]}."""
    cmd = [str(paths.executable(binary)), f"--benchmark_filter={filter_regex}",
           f"--benchmark_repetitions={repetitions}", "--benchmark_format=json", *extra]
    out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
    rows = {}
    for b in json.loads(out)["benchmarks"]:
        if b.get("run_type") == "aggregate":
            continue
        rows.setdefault(b["run_name"], []).append(b)
    return rows, " ".join(Path(c).name if i == 0 else c for i, c in enumerate(cmd))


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


def to_ns(row):
    scale = {"ns": 1, "us": 1e3, "ms": 1e6, "s": 1e9}[row["time_unit"]]
    return row["real_time"] * scale


class Bench:
    def __init__(self, args):
        self.quick = args.quick
        self.reps = 3 if args.quick else 7
        self.only = re.compile(args.only) if args.only else None
        self.rows = []  # (key, what, goal, measured, verdict, command)
        self.notes = []
        self.build = build_info()
        self.compared = None  # (build info, Bench) of --compare

    def wanted(self, key):
        return self.only is None or self.only.search(key)

    def add(self, key, what, goal, measured, ok, command):
        verdict = "met" if ok else ("**not met**" if ok is not None else "—")
        self.rows.append((key, what, goal, measured, verdict, command))
        say(f"{what}: {measured} (goal {goal}: {verdict})")

    # -- micro-benchmarks ---------------------------------------------------
    def controller_tick(self):
        rows, cmd = google_benchmark("motion_benchmarks", "BM_ControllerStep/(10|30|50)$", self.reps)
        for rules in (10, 30, 50):
            ns = [to_ns(r) for r in rows.get(f"BM_ControllerStep/{rules}", [])]
            if rules == 30:
                self.add("tick", "controller tick (CPG + 12 DMPs), 30 rules", "≤ 2 µs median",
                         spread(ns, "{:.0f}") + " ns", bool(ns) and statistics.median(ns) <= 2000, cmd)
            else:
                self.add(f"tick{rules}", f"controller tick, {rules} rules", "—", spread(ns, "{:.0f}") + " ns", None, cmd)
        rows, cmd = google_benchmark("bench_control_loop", "BM_ControlLoop", self.reps)
        for name, key, label in (("BM_ControlLoop_RealtimeTick", "loop_rt", "real-time tick"),
                                 ("BM_ControlLoop_LockstepState", "loop_ls", "lock-step state in, targets out")):
            reps = rows.get(name, [])
            allocs = max((r.get("allocs_per_tick", 0) for r in reps), default=None)
            self.add(key, f"controller loop body ({label}: step, encode, publish), allocations per tick",
                     "0 allocations", f"{allocs:g} allocations; {spread([to_ns(r) for r in reps], '{:.0f}')} ns",
                     allocs == 0, cmd)

    def training(self):
        rows, cmd = google_benchmark("motion_benchmarks", "BM_TrainGaitLibrary/30$", self.reps)
        ms = [to_ns(r) / 1e6 for r in rows.get("BM_TrainGaitLibrary/30", [])]
        self.add("train", "training all three gaits at start-up", "≤ 50 ms in all",
                 spread(ms, "{:.1f}") + " ms", bool(ms) and statistics.median(ms) <= 50, cmd)

    def simulator(self):
        rows, cmd = google_benchmark("bench_simulator", "BM_PhysicsStep_WalkingTripod_Cvode", self.reps,
                                     ["--benchmark_min_time=0.5" if self.quick else "--benchmark_min_time=2"])
        reps = next(iter(rows.values()), [])
        rtf = [r["real_time_factor"] for r in reps]
        detail = ""
        if reps:
            r = reps[0]
            detail = (f"; step {r.get('dt_ms', 1):g} ms; per step ODE {r.get('ode_us', 0):.1f} µs, "
                      f"ground force {r.get('ground_us', 0):.1f} µs, control {r.get('control_us', 0):.1f} µs")
        self.add("sim", "simulator, headless, CVODE ground force, walking tripod, one core",
                 "≥ 85× real time", spread(rtf, "{:.1f}") + "×" + detail,
                 bool(rtf) and statistics.median(rtf) >= 85, cmd)

    # -- whole processes ------------------------------------------------------
    def lockstep_stack(self):
        duration = 20
        runs = 2 if self.quick else 3
        factors, rss = [], {"controller": [], "simulator": []}
        cmd = f"tools/hexapod run --mode lockstep --gait tripod --duration {duration}"
        for i in range(runs):
            out = Path(tempfile.mkdtemp(prefix="hexapod-bench-"))
            result = subprocess.run([sys.executable, "-m", "hexapod_tools", "run", "--mode", "lockstep", "--gait",
                                     "tripod", "--duration", str(duration), "--out", str(out), "--quiet"],
                                    capture_output=True, text=True)
            if result.returncode != 0:
                self.notes.append(f"lock-step run {i} failed:\n{result.stdout[-2000:]}")
                continue
            text = (out / "simulator.log").read_text()
            m = re.search(r"simulated ([\d.]+) s in ([\d.]+) s wall", text)
            if m:
                factors.append(float(m.group(1)) / float(m.group(2)))
            summary = json.loads((out / "run.json").read_text())
            for name in rss:
                kb = summary["processes"][name]["peak_rss_kb"]
                if kb:
                    rss[name].append(kb / 1024)
            shutil.rmtree(out, ignore_errors=True)
        self.add("stack", f"whole stack in lock-step over LCM ({duration} s of tripod)", "≥ 30× real time",
                 spread(factors, "{:.1f}") + "×", bool(factors) and statistics.median(factors) >= 30, cmd)
        for name, goal in (("controller", 16), ("simulator", 32)):
            self.add(f"rss_{name}", f"peak resident memory, {name}", f"≤ {goal} MB",
                     spread(rss[name], "{:.1f}") + " MB", bool(rss[name]) and max(rss[name]) <= goal,
                     cmd + " (wait4 ru_maxrss)")

    def realtime_loop(self):
        seconds = 10 if self.quick else 60
        cyclictest = shutil.which("cyclictest")
        with tempfile.TemporaryDirectory() as tmp:
            config = Path(tmp) / "config.yaml"
            text = paths.default_config().read_text()
            config.write_text(re.sub(r"(?m)^(  rate_hz:) *[0-9.]+", r"\1 1000.0", text))
            with netns.private_network("hexapod-bench") as (prefix, url):
                ctl = subprocess.Popen(prefix + [str(paths.executable("hexapod-controller")), "--mode", "realtime",
                                                 "--config", str(config), "--lcm-url", url, "--duration", str(seconds)],
                                       stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
                ct_out = ""
                if cyclictest:
                    loops = seconds * 1000
                    ct = subprocess.run([cyclictest, "-t1", "-p80", "-i1000", f"-l{loops}", "-q", "-m", "-h", "2000"],
                                        capture_output=True, text=True)
                    ct_out = ct.stdout + ct.stderr
                ctl_out, _ = ctl.communicate(timeout=seconds + 60)
        m = re.search(r"wake latency p50 (\d+) us, p99 (\d+) us, max (\d+) us", ctl_out)
        o = re.search(r"(\d+) cycles, (\d+) overruns, (\d+) missed", ctl_out)
        c = re.search(r"# Max Latencies:\s+(\d+)", ct_out)
        ca = re.search(r"# Avg Latencies:\s+(\d+)", ct_out)
        cmd = (f"hexapod-controller --mode realtime (rate_hz 1000) --duration {seconds}, beside "
               f"cyclictest -t1 -p80 -i1000 -l{seconds * 1000} -m -h 2000")
        if not m or not o:
            self.add("rt", "real-time loop at 1 kHz", "p99 ≤ 1.5 × cyclictest p99; overruns 0", "run failed", False, cmd)
            self.notes.append("controller output:\n" + ctl_out[-2000:])
            return
        p99 = int(m.group(2))
        ct_p99 = self.cyclictest_p99(ct_out)
        ref = f"cyclictest p99 {ct_p99} µs (avg {ca.group(1) if ca else '?'}, max {c.group(1) if c else '?'})" if ct_p99 else "cyclictest unavailable"
        ok = ct_p99 is not None and p99 <= 1.5 * max(ct_p99, 1) and int(o.group(2)) == 0
        self.add("rt", f"real-time loop at 1 kHz for {seconds} s", "wake p99 ≤ 1.5 × cyclictest p99; 0 overruns",
                 f"wake p50 {m.group(1)} µs, p99 {p99} µs, max {m.group(3)} µs; {o.group(2)} overruns, "
                 f"{o.group(3)} missed of {o.group(1)}; {ref}", ok, cmd)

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
        values = []
        probe = str(paths.executable("hexapod-lcm-latency"))
        detail = ""
        with netns.private_network("hexapod-lat") as (prefix, url):
            for _ in range(self.reps if not self.quick else 2):
                rx = subprocess.Popen(prefix + [probe, "--role", "receive", "--lcm-url", url, "--count", str(count)],
                                      stdout=subprocess.PIPE, text=True)
                rx.stdout.readline()  # "ready"
                subprocess.run(prefix + [probe, "--role", "send", "--lcm-url", url, "--count", str(count),
                                         "--rate", "1000"], check=True)
                result = json.loads(rx.communicate(timeout=60)[0].strip().splitlines()[-1])
                values.append(result["p99_us"])
                detail = (f"; p50 {result['p50_us']} µs; encode {result['encode_ns']} ns, decode "
                          f"{result['decode_ns']} ns of it; {result['received']}/{result['sent']} received")
        self.add("lcm", "LCM, joint_targets_t from one process to another (1 kHz)", "p99 ≤ 200 µs",
                 spread(values, "{:.0f}") + " µs" + detail, bool(values) and statistics.median(values) <= 200,
                 f"hexapod-lcm-latency --role receive|send --count {count} --rate 1000")

    def write(self, path: Path):
        lines = [
            "# Benchmarks",
            "",
            "Written by `tools/hexapod bench" + (" --quick" if self.quick else "") + "`; run it again to refresh.",
            f"Date: {time.strftime('%Y-%m-%d %H:%M')}. Each figure is the median over repeated runs, "
            "with its spread [min–max] and the number of runs.",
            "",
            "## Machine and versions",
            "",
            f"- {machine()}",
            f"- {versions()}",
            "",
            "## Figures against the goals",
            "",
            f"Build: {describe_build(self.build)}. Every figure in this table is of that build; "
            "real-time factors are simulated time over wall-clock time.",
            "",
            "| what | goal | measured | verdict | command |",
            "|---|---|---|---|---|",
        ]
        for _, what, goal, measured, verdict, cmd in self.rows:
            cell = cmd.replace("|", "\\|")  # a pipe would end the table cell
            lines.append(f"| {what} | {goal} | {measured} | {verdict} | `{cell}` |")
        if self.compared:
            info, other = self.compared
            theirs = {key: measured for key, _, _, measured, _, _ in other.rows}
            lines += ["", f"## The default level against {info.get('isa', 'another build')}", "",
                      "The compute-bound rows again, in the same invocation, with a second build of the same "
                      "commit. Logs replay bit for bit only between builds of one level (docs/determinism.md).",
                      "", f"- left: {describe_build(self.build)}", f"- right: {describe_build(info)}", "",
                      "| what | left | right |", "|---|---|---|"]
            for key, what, _, measured, _, _ in self.rows:
                if key in theirs:
                    lines.append(f"| {what} | {measured} | {theirs[key]} |")
            self.notes += other.notes
        if self.notes:
            lines += ["", "## Notes", ""] + [f"```\n{n}\n```" for n in self.notes]
        path.write_text("\n".join(lines) + "\n")
        say(f"wrote {path}")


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
    return (f"gcc {gcc}; ODE {pkg('libode-dev')}; SUNDIALS {pkg('libsundials-dev')}; LCM {pkg('liblcm-dev')}; "
            f"Eigen {pkg('libeigen3-dev')}; Google Benchmark {pkg('libbenchmark-dev')}")


def main(args) -> int:
    bench = Bench(args)
    steps = [("tick", bench.controller_tick), ("train", bench.training), ("sim", bench.simulator),
             ("stack", bench.lockstep_stack), ("rt", bench.realtime_loop), ("lcm", bench.lcm_latency)]
    for key, step in steps:
        if bench.wanted(key):
            say(f"running {key} ...")
            try:
                step()
            except (subprocess.CalledProcessError, OSError, ValueError, SystemExit) as err:
                bench.notes.append(f"{key} failed: {err}")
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
    out = args.out or (None if args.only else paths.ROOT / "docs" / "benchmarks.md")
    if out:
        bench.write(out)
    return 0
