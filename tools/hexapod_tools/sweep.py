"""`tools/hexapod sweep`: config changes x gaits in lock-step, in parallel, each walk judged
against the walking bounds (metrics.judge_walk), written up as docs/robustness.md.

    tools/hexapod sweep --mode single,random --count 60 --seed 1 --jobs 2

Each run is `tools/hexapod run --mode lockstep` on a config made from the base config by the
case's edits, in an LCM network of its own (a network namespace made for it where that can be
made, with a URL no other run of the sweep uses at the same time), on CPUs of its own. A run
that errors, times out or falls is a fail with its reason, never a crash of the sweep; Ctrl-C
stops the runs under way and writes what is done. Results are appended to OUT/results.jsonl
as they come, so `--resume` goes on where a sweep stopped.
"""
import argparse
import concurrent.futures as cf
import hashlib
import json
import math
import multiprocessing
import os
import platform
import random
import shlex
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

from . import metrics, netns, paths

describe = ("Run a grid or a seeded random sample of config changes x gaits in lock-step, in parallel, "
            "judge each walk against the walking bounds and write docs/robustness.md with a heat map.")

GAITS = ("tripod", "ripple", "wave")
MODES = ("single", "random", "cases")
DEFAULT_SEED = 1
DEFAULT_COUNT = 60
LCM_BASE_PORT = 7667       # inside a run's own namespace: port = base + the worker's slot
HOST_BASE_PORT = 7870      # on the host (no namespace can be made here): the same, further up


# ---------------------------------------------------------------- the envelope (issue 14)

@dataclass(frozen=True)
class Factor:
    """One value of the envelope. `fields` are the config paths it sets: to the value itself, or,
    with scale=True, to the base config's value times it (each field its own base). `extra` are
    edits that go with it. `damping` pairs (kd path, kp path): each kd is set to its base value
    times sqrt(kp / base kp), so the joint's damping ratio kd / (2 sqrt(kp I)) stays the base
    config's as the factor changes kp. `mid` overrides the middle value of --mode single;
    `choices`, when given, are the only values random sampling may take."""
    key: str
    what: str
    fields: tuple
    lo: float
    hi: float
    unit: str = ""
    scale: bool = False
    integer: bool = False
    mid: float = None
    choices: tuple = ()
    extra: tuple = ()           # ((path, value), ...)
    damping: tuple = ()         # ((kd path, kp path), ...)

    def middle(self):
        if self.mid is not None:
            return self.mid
        m = (self.lo + self.hi) / 2.0
        return int(round(m)) if self.integer else m

    def sample(self, rng: random.Random):
        if self.choices:
            return rng.choice(self.choices)
        if self.integer:
            return rng.randint(int(self.lo), int(self.hi))
        if self.scale:      # log-uniform: x0.5 and x2 equally likely
            return float(f"{self.lo * (self.hi / self.lo) ** rng.random():.3g}")
        return float(f"{rng.uniform(self.lo, self.hi):.3g}")

    def label(self, value) -> str:
        if self.scale:
            return f"{self.what} x{value:g}"
        if self.unit == "ms":
            return f"{self.what} {1000 * value:g} ms"
        return f"{self.what} {value:g}{(' ' + self.unit) if self.unit else ''}"


# A whole fraction of the 10 ms control period (the simulator refuses any other step): 10/n ms.
_DT_CHOICES = tuple(0.01 / n for n in range(2, 11))

FACTORS = (
    Factor("mass", "body mass", ("robot.body.mass_kg",), 1.5, 3.0, unit="kg"),
    Factor("ky", "ground Ky", ("ground.ky_n_per_m",), 0.5, 2.0, scale=True),
    Factor("kx", "ground Kx", ("ground.kx_n_per_m",), 0.5, 2.0, scale=True),
    Factor("damp", "ground dampers", ("ground.by_n_s_per_m", "ground.bx_n_s_per_m"), 0.5, 2.0, scale=True),
    Factor("mu", "Coulomb mu", ("ground.mu",), 0.5, 1.0, extra=(("ground.clamp_normal", True),)),
    Factor("kp", "PD kp", ("joint_control.hip_kp_n_m_per_rad", "joint_control.knee_kp_n_m_per_rad"),
           100.0, 300.0, unit="N m/rad",
           damping=(("joint_control.hip_kd_n_m_s_per_rad", "joint_control.hip_kp_n_m_per_rad"),
                    ("joint_control.knee_kd_n_m_s_per_rad", "joint_control.knee_kp_n_m_per_rad"))),
    Factor("period", "gait period", ("gait.period_s",), 0.7, 2.0, unit="s"),
    Factor("stride", "stride A", ("gait.stride_a_m",), 0.03, 0.06, unit="m"),
    Factor("swing", "swing height B", ("gait.swing_height_b_m",), 0.03, 0.06, unit="m"),
    Factor("dt", "physics step", ("simulator.physics_dt_s",), 0.001, 0.005, unit="ms", mid=0.0025,
           choices=_DT_CHOICES),
    Factor("rules", "ELANFIS rules", ("elanfis.rules",), 20, 50, integer=True),
)
FACTOR_BY_KEY = {f.key: f for f in FACTORS}


@dataclass
class Case:
    id: str
    label: str
    values: dict = field(default_factory=dict)      # factor key -> value
    edits: dict = field(default_factory=dict)       # config path -> value (absolute)
    mode: str = "single"


def _fmt_value(v) -> str:
    return f"{v:g}".replace("-", "m").replace(".", "p") if isinstance(v, (int, float)) else str(v)


def factor_edits(base: dict, values: dict) -> dict:
    """The config edits (path -> value) that set each factor in `values` on the base config."""
    edits = {}
    for key, value in values.items():
        f = FACTOR_BY_KEY[key]
        for path in f.fields:
            v = float(f"{get_path(base, path) * value:.6g}") if f.scale else value
            edits[path] = int(v) if f.integer else float(v)
        for path, v in f.extra:
            edits[path] = v
        for kd_path, kp_path in f.damping:
            kd = get_path(base, kd_path) * math.sqrt(edits[kp_path] / get_path(base, kp_path))
            edits[kd_path] = float(f"{kd:.6g}")
    return edits


def single_cases(base: dict, factors=FACTORS) -> list:
    """The shipped config, then each value alone at its envelope's ends and its middle."""
    cases = [Case("shipped", "the base config, unchanged", mode="single")]
    for f in factors:
        for v in (f.lo, f.middle(), f.hi):
            v = int(v) if f.integer else float(v)
            cases.append(Case(f"{f.key}-{_fmt_value(v)}", f.label(v), {f.key: v}, factor_edits(base, {f.key: v}),
                              mode="single"))
    return cases


def random_cases(base: dict, count: int, seed: int, factors=FACTORS) -> list:
    """`count` combinations, every factor drawn at once (uniform; log-uniform for the x0.5-x2
    factors; the physics step from the whole fractions of the control period), seeded."""
    rng = random.Random(seed)
    cases = []
    for k in range(count):
        values = {f.key: f.sample(rng) for f in factors}
        label = ", ".join(FACTOR_BY_KEY[key].label(v) for key, v in values.items())
        cases.append(Case(f"r{seed}-{k + 1:02d}", label, values, factor_edits(base, values), mode="random"))
    return cases


# ---------------------------------------------------------------- config edits

class Verbatim(str):
    """A value from the command line, written into the YAML as the user typed it (off stays
    `off`, not `false`), tagged as YAML would read it, so a choice field gets its word and a
    bool field its bool."""


def _represent_verbatim(dumper, data):
    import yaml
    tag = yaml.resolver.Resolver().resolve(yaml.ScalarNode, str(data), (True, False))
    return dumper.represent_scalar(tag, str(data))


def _dumper():
    import yaml

    class Dumper(yaml.SafeDumper):
        pass

    Dumper.add_representer(Verbatim, _represent_verbatim)
    return Dumper


def get_path(config: dict, path: str):
    node = config
    for key in path.split("."):
        if not isinstance(node, dict) or key not in node:
            raise KeyError(path)
        node = node[key]
    return node


def set_path(config: dict, path: str, value) -> None:
    """Sets an existing field; a path the config does not have is an error (the processes
    refuse unknown fields, and a typo must not run a whole sweep for nothing)."""
    *parents, leaf = path.split(".")
    node = config
    for key in parents:
        if not isinstance(node, dict) or key not in node:
            raise KeyError(path)
        node = node[key]
    if not isinstance(node, dict) or leaf not in node:
        raise KeyError(path)
    node[leaf] = value


def parse_field(text: str):
    """'key=value' -> (key, Verbatim(value)); ValueError with what was wrong."""
    key, sep, value = text.partition("=")
    if not sep or not key.strip() or not value.strip():
        raise ValueError(f"expected key=value, e.g. gait.period_s=1.2, got {text!r}")
    return key.strip(), Verbatim(value.strip())


def parse_compare(text: str):
    """'key=v1,v2[,...]' -> (key, [Verbatim, ...]); ValueError with what was wrong."""
    key, sep, values = text.partition("=")
    items = [v.strip() for v in values.split(",")] if sep else []
    if not key.strip() or len(items) < 2 or any(not v for v in items):
        raise ValueError(f"expected key=value1,value2[,...] (two values or more), e.g. "
                         f"controller.feedback.law=open_loop,tegotae, got {text!r}")
    return key.strip(), [Verbatim(v) for v in items]


def parse_case(text: str):
    """'NAME:key=value;key=value' (or 'NAME:' for the base config) -> Case."""
    name, sep, rest = text.partition(":")
    name = name.strip()
    if not sep or not name or any(c in name for c in " /"):
        raise ValueError(f"expected NAME:key=value[;key=value...] (NAME without spaces or /), got {text!r}")
    edits = dict(parse_field(item) for item in rest.split(";") if item.strip())
    label = ", ".join(f"{k} = {v}" for k, v in edits.items()) or "the base config, unchanged"
    return Case(name, label, {}, edits, mode="cases")


def make_config(base: dict, edits: dict) -> dict:
    import copy
    config = copy.deepcopy(base)
    for path, value in edits.items():
        set_path(config, path, value)
    return config


def dump_config(config: dict, path: Path) -> None:
    import yaml
    path.write_text(yaml.dump(config, Dumper=_dumper(), sort_keys=False))


# ---------------------------------------------------------------- the runs

@dataclass
class Job:
    case: Case
    gait: str
    compare: str            # "" or the value of the --compare field for this run
    dir: str
    edits: dict             # every edit, the case's, --config-field's and --compare's
    duration: float
    settle: float
    timeout: float
    engine: str = "lcm"     # lcm: tools/hexapod run, three processes; rollout: in-process (bit-identical states)
    refine: dict = field(default_factory=dict)  # the gait's learned foot-path refinement (--refine-from), or none

    @property
    def key(self) -> str:
        return f"{self.case.id}|{self.gait}|{self.compare}"


_SLOT = None
_STOP = None
_BASE = None


def _init_worker(slots, stop, cpus_by_slot, base):
    """Each worker process takes one slot for its life: its LCM port and its CPUs."""
    global _SLOT, _STOP, _BASE
    signal.signal(signal.SIGINT, signal.SIG_IGN)      # the sweep's main process handles Ctrl-C
    _SLOT, _STOP, _BASE = slots.get(), stop, base
    cpus = cpus_by_slot[_SLOT % len(cpus_by_slot)]
    try:
        os.sched_setaffinity(0, cpus)
    except (AttributeError, OSError):
        pass


def cpu_sets(jobs: int, allowed=None) -> list:
    """The CPUs of each of `jobs` slots: disjoint shares of the allowed CPUs (one each when there
    are as many jobs as CPUs or more, then shared round-robin)."""
    cpus = sorted(allowed if allowed is not None else os.sched_getaffinity(0))
    if jobs >= len(cpus):
        return [[cpus[k % len(cpus)]] for k in range(jobs)]
    share = len(cpus) // jobs
    return [cpus[k * share:(k + 1) * share] for k in range(jobs)]


def _tail(path: Path, lines=3) -> str:
    try:
        text = path.read_text(errors="replace").strip().splitlines()
    except OSError:
        return ""
    return " | ".join(line.strip() for line in text[-lines:])


def _kill_namespace_pids(ns) -> None:
    """Ends what is left of a run in its own named namespace: only this run's processes are in it."""
    if not isinstance(ns, netns.NamedNamespace):
        return
    out = subprocess.run(["ip", "netns", "pids", ns.name], capture_output=True, text=True)
    for word in out.stdout.split():
        try:
            os.kill(int(word), signal.SIGKILL)
        except (ValueError, OSError):
            pass


def run_job(job: Job) -> dict:
    """Runs one case in one gait (in a worker) and judges it. Never raises: an error is a result."""
    started = time.monotonic()
    out = Path(job.dir)
    result = {"key": job.key, "case": job.case.id, "gait": job.gait, "compare": job.compare, "dir": str(out),
              "status": "fail", "reason": "", "checks": None, "worst": None, "wall_s": None}
    try:
        out.mkdir(parents=True, exist_ok=True)
        config_path = out / "config.in.yaml"
        dump_config(make_config(_BASE, job.edits), config_path)
        if job.engine == "rollout":
            result.update(judge_rollout(job, config_path))
        else:
            code, note = _run(job, out, config_path)
            result.update(judge_run(out, job, code, note))
    except Exception as err:  # noqa: BLE001 - a sweep's run must not crash the sweep
        result.update(status="fail", reason=f"the sweep could not run it: {type(err).__name__}: {err}")
    result["wall_s"] = round(time.monotonic() - started, 2)
    return result


def _run(job: Job, out: Path, config_path: Path):
    """(exit code, note): runs `tools/hexapod run` for the job in a network of its own."""
    cmd = [sys.executable, "-m", "hexapod_tools", "run", "--mode", "lockstep", "--gait", job.gait,
           "--duration", f"{job.duration:g}", "--config", str(config_path), "--out", str(out), "--quiet"]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(paths.ROOT / "tools"),
                                                                      os.environ.get("PYTHONPATH")])),
               HEXAPOD_ROOT=str(paths.ROOT), HEXAPOD_BUILD_DIR=str(paths.build_dir()))
    slot = _SLOT or 0
    ns = None
    if not netns.namespace_unavailable():
        ns = netns.namespace("hexapod-sweep")
        url = f"udpm://{netns.DEFAULT_GROUP}:{LCM_BASE_PORT + slot}?ttl=0&{netns.RECV_BUF}"
        full = ns.cmd(*cmd, "--lcm-url", url)
    else:
        url = f"udpm://{netns.DEFAULT_GROUP}:{HOST_BASE_PORT + slot}?ttl=0&{netns.RECV_BUF}"
        full = [*cmd, "--lcm-url", url]
    note = ""
    try:
        with open(out / "sweep-run.log", "w") as log:
            proc = subprocess.Popen(full, stdout=log, stderr=subprocess.STDOUT, env=env, start_new_session=True)
            deadline = time.monotonic() + job.timeout
            while proc.poll() is None:
                if _STOP is not None and _STOP.is_set():
                    note = "interrupted"
                    break
                if time.monotonic() > deadline:
                    note = f"timeout: the run did not finish within {job.timeout:g} s of wall time"
                    break
                time.sleep(0.1)
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)     # run stops its processes and writes what it has
                try:
                    proc.wait(timeout=30)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()
        return proc.returncode, note
    finally:
        if ns is not None:
            _kill_namespace_pids(ns)
            ns.delete()


def _last_state_time(data):
    return float(data.state.t[-1]) if len(data.state) else None


def judge_run(out: Path, job: Job, code, note) -> dict:
    """status "pass" / "fail" / "interrupted", the reason of a fail, and the checks of
    metrics.judge_walk when the log has a walk to judge (also for a run that errored)."""
    import yaml
    from . import logread
    summary = {}
    if (out / "run.json").exists():
        try:
            summary = json.loads((out / "run.json").read_text())
        except ValueError:
            summary = {}
    errors = []
    if note:
        errors.append(note)
    errors += [f for f in summary.get("failures", []) if f != "interrupted" or not note]
    for name in ("controller", "simulator"):
        proc = (summary.get("processes") or {}).get(name) or {}
        if proc.get("exit") not in (None, "exit code 0", "still running") and (out / f"{name}.log").exists():
            errors.append(f"{name}: {_tail(out / f'{name}.log', 1)}")
    if summary.get("losses"):
        errors.append(f"the log lost messages ({len(summary['losses'])}: {summary['losses'][0]})")
    if code not in (0, None) and not errors and not summary.get("check_failures"):
        errors.append(f"run exited {code}: {_tail(out / 'sweep-run.log')}")
    result = {"checks": None, "worst": None, "t_reached_s": None}
    log = out / "hexapod.lcmlog"
    checks_failed = []
    if log.exists() and log.stat().st_size > 0:
        try:
            data = logread.read_log(log, progress=False)
            config = yaml.safe_load((out / "config.yaml").read_text())
            checks_failed = _judge_walk_data(data, config, job, result, errors)
        except Exception as err:  # noqa: BLE001 - a log that cannot be judged is a fail, with why
            errors.append(f"its log could not be judged: {type(err).__name__}: {err}")
    elif not errors:
        errors.append("no log was written")
    if note == "interrupted":
        return dict(result, status="interrupted", reason="interrupted")
    return _verdict(result, errors, summary.get("check_failures") or [], checks_failed)


def judge_rollout(job: Job, config_path: Path) -> dict:
    """The job in one process (hexapod_tools.rollout: the states of the lock-step run, bit for
    bit), judged as judge_run judges that run's log. A rollout stops where the processes would
    stall (targets or a state the nodes refuse): that is an error, as the stalled run's timeout is."""
    from . import rollout as in_process
    result = {"checks": None, "worst": None, "t_reached_s": None}
    errors, fell = [], []
    try:
        data, summary, config = in_process.run(config_path, gait=job.gait, duration_s=job.duration,
                                               refine={job.gait: job.refine} if job.refine else None)
    except (ValueError, RuntimeError) as err:  # what the controller or simulator process exits 2 on
        return _verdict(result, [f"the rollout refused it: {err}"], [], [])
    if not summary["completed"]:
        errors.append(f"the rollout stopped: {summary['stopped']}")
    from .run import fall_verdict
    if summary["fell"]:
        fell.append(fall_verdict(summary["falls"]))
    checks_failed = _judge_walk_data(data, config, job, result, errors)
    return _verdict(result, errors, fell, checks_failed)


def _judge_walk_data(data, config: dict, job: Job, result: dict, errors: list) -> list:
    """Fills result's checks from the settled walk of job.gait in `data`; returns the failed checks."""
    result["t_reached_s"] = _last_state_time(data)
    _, settled, verdict = metrics.judge_gait(data, config, job.gait, job.settle)
    if settled is None:
        errors.append(f"no {job.gait} walk in the log to judge"
                      + (f" (the states reach t = {result['t_reached_s']:.2f} s)"
                         if result["t_reached_s"] is not None else " (no states)"))
        return []
    result["checks"] = verdict["checks"]
    result["worst"] = verdict["worst"]
    result["touchdowns_per_cycle"] = settled["touchdowns"]["per_cycle"]
    result["chatter_per_leg"] = settled["chatter"]["per_leg"]
    return [c for c in verdict["checks"] if not c["pass"]]


def _verdict(result: dict, errors: list, fell: list, checks_failed: list) -> dict:
    reasons = []
    reasons += fell
    by_name = {c["name"]: c for c in checks_failed}
    if ("height" in by_name or "attitude" in by_name) and not fell:
        parts = [by_name[n]["note"] for n in ("height", "attitude") if n in by_name]
        reasons.append("the robot fell: " + ", ".join(parts))
    reasons += errors
    if not reasons or not (fell or "height" in by_name or "attitude" in by_name):
        # A robot on the ground misses every other bound too: its fall is the reason.
        reasons += [_check_text(c) for c in checks_failed if c["name"] not in ("height", "attitude")]
    if reasons:
        return dict(result, status="fail", reason="; ".join(reasons))
    return dict(result, status="pass", reason="")


def _check_text(c) -> str:
    if c["value"] is None:
        return f"{c['name']} not measured ({c['note']})"
    return f"{c['name']} {c['value']:.3g} > {c['bound']:g} ({c['note']})"


# ---------------------------------------------------------------- the document

def machine() -> dict:
    cpu = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": cpu, "cpus": os.cpu_count(), "cpus_allowed": len(os.sched_getaffinity(0)),
            "kernel": platform.release()}


def build() -> dict:
    from .run import build_info
    info = {"build_dir": str(paths.build_dir())}
    try:
        info["controller"] = build_info(paths.executable("hexapod-controller"))
    except SystemExit as err:
        info["controller"] = None
        info["error"] = str(err.code)
    cache = paths.build_dir() / "CMakeCache.txt"
    if cache.exists():
        for line in cache.read_text(errors="replace").splitlines():
            if line.startswith("CMAKE_HOME_DIRECTORY:"):
                info["source_dir"] = line.split("=", 1)[1]
    return info


def git_state() -> dict:
    def git(*args):
        r = subprocess.run(["git", "-C", str(paths.ROOT), *args], capture_output=True, text=True)
        return r.stdout.strip() if r.returncode == 0 else None
    return {"commit": git("rev-parse", "--short=12", "HEAD"),
            "dirty": bool(git("status", "--porcelain", "--untracked-files=no"))}


def _rel(path) -> str:
    """A path under the project's root as it is written from there; any other as it is."""
    try:
        return str(Path(path).resolve().relative_to(paths.ROOT.resolve()))
    except ValueError:
        return str(path)


def command_line(args) -> str:
    """The command that makes this document again, every option spelled out."""
    parts = ["tools/hexapod", "sweep", "--mode", ",".join(args.modes)]
    if "random" in args.modes:
        parts += ["--count", str(args.count), "--seed", str(args.seed)]
    for case in args.case or []:
        parts += ["--case", case]
    parts += ["--gaits", ",".join(args.gait_list), "--duration", f"{args.duration:g}", "--settle", f"{args.settle:g}"]
    if Path(args.config).resolve() != paths.default_config().resolve():
        parts += ["--config", _rel(args.config)]
    for f in args.config_field or []:
        parts += ["--config-field", f]
    if args.compare:
        parts += ["--compare", args.compare]
    if args.engine != "lcm":
        parts += ["--engine", args.engine]
    for library in getattr(args, "refine_from", None) or []:
        parts += ["--refine-from", _rel(library)]
    parts += ["--run-timeout", f"{args.run_timeout:g}", "--jobs", str(args.jobs)]
    if Path(args.doc).resolve() != (paths.ROOT / "docs" / "robustness.md").resolve():
        parts += ["--doc", _rel(args.doc)]
    return shlex.join(parts)


def _ratio_cell(check) -> str:
    if check is None:
        return "-"
    if check["value"] is None:
        return f"{check['name']} not measured"
    return f"{check['name']} {check['value']:.3g} / {check['bound']:g}"


def _worst(result):
    if not result or not result.get("checks"):
        return None
    return next((c for c in result["checks"] if c["name"] == result["worst"]), None)


def _cell_verdict(result) -> str:
    if result is None:
        return "not run"
    return {"pass": "pass", "fail": "**FAIL**", "interrupted": "interrupted"}[result["status"]]


def _md_escape(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def pass_counts(results: dict, cases: list, gaits, compares) -> dict:
    """{(mode, compare): {gait: (passed, run, total)}}"""
    out = {}
    for mode in dict.fromkeys(c.mode for c in cases):
        mcases = [c for c in cases if c.mode == mode]
        for cmp in compares:
            row = {}
            for gait in gaits:
                rs = [results.get(f"{c.id}|{gait}|{cmp}") for c in mcases]
                done = [r for r in rs if r and r["status"] != "interrupted"]
                row[gait] = (sum(r["status"] == "pass" for r in done), len(done), len(mcases))
            out[(mode, cmp)] = row
    return out


MODE_TITLES = {"single": "Each value alone (--mode single)",
               "random": "Random combinations (--mode random)",
               "cases": "Given cases (--case)"}


def write_document(args, cases, results, meta, interrupted) -> list:
    """Writes args.doc and one heat map per mode beside it (figures/<stem>_<mode>.png). Returns
    the figure paths."""
    doc = Path(args.doc)
    doc.parent.mkdir(parents=True, exist_ok=True)
    fig_dir = doc.parent / "figures"
    compares = args.compare_values or [""]
    cmp_key = args.compare_key
    gaits = args.gait_list
    counts = pass_counts(results, cases, gaits, compares)
    lines = [f"# Robustness: the walking bounds across the issue-14 envelope", "",
             "Written by `tools/hexapod sweep` (tools/hexapod_tools/sweep.py); do not edit by hand: "
             "run the command below again.", ""]
    if args.preamble:
        lines += [args.preamble, ""]
    if args.note:
        lines += [args.note, ""]
    total_runs = len(cases) * len(gaits) * len(compares)
    done = sum(1 for r in results.values() if r["status"] != "interrupted")
    if interrupted:
        lines += [f"**Interrupted:** {done} of {total_runs} runs were done; the rest are marked *not run*.", ""]
    lines += ["```", command_line(args), "```", ""]
    b, g, mach = meta["build"], meta["git"], meta["machine"]
    lines += [
        f"- date: {meta['date']}",
        f"- machine: {mach['cpu']}, {mach['cpus']} CPUs ({mach['cpus_allowed']} allowed), Linux {mach['kernel']}; "
        f"{args.jobs} runs at a time",
        f"- build: `{json.dumps(b.get('controller'), sort_keys=True)}` (`hexapod-controller --build-info`), "
        f"{b['build_dir']}" + (f" from {b['source_dir']}" if b.get("source_dir") else ""),
        (f"- commit: {g['commit']}" + (" (the work tree had uncommitted changes)" if g["dirty"] else ""))
        if g["commit"] else f"- commit: unknown ({paths.ROOT} is not a git checkout)",
        f"- base config: {_rel(args.config)} (sha256 {meta['config_sha']})",
        (f"- each run: `tools/hexapod run --mode lockstep --gait G --duration {args.duration:g}`" if args.engine == "lcm"
         else f"- each run: the in-process rollout (`--engine rollout`: the states of `tools/hexapod run --mode "
              f"lockstep --gait G --duration {args.duration:g}`, bit for bit, tests/system/test_rollout.py)")
        + ", judged over "
        f"t >= {args.settle:g} s (height and attitude over the whole run) by `metrics.judge_walk` "
        f"(docs/tools.md); a run that errors, times out ({args.run_timeout:g} s of wall time) or falls is a fail",
    ]
    for f in FACTORS:
        if f.damping:
            lines.append(f"- {f.what} sets " + " and ".join(f"`{kd}`" for kd, _ in f.damping)
                         + " too, to the base config's x sqrt(kp / its kp): the base config's damping ratio")
    if args.config_field:
        lines.append(f"- every run also sets: {', '.join(f'`{f}`' for f in args.config_field)}")
    for gait, fields in sorted(getattr(args, "refinements", {}).items()):
        lines.append(f"- {gait} walks the learned foot path (`--refine-from`, trained again for every case): "
                     + ", ".join(f"`{k}` {v:g}" for k, v in fields.items()))
    if cmp_key:
        lines.append(f"- every case is run with `{cmp_key}` = " + " and ".join(f"`{v}`" for v in compares)
                     + ", side by side")
    lines.append(f"- wall time: {meta['wall_s'] / 60:.1f} min for {done} runs")
    lines += ["", "## Bounds", "", "| check | value | bound |", "|---|---|---|"]
    whats = {"duty": "largest \\|duty factor - the gait's\\| over the legs",
             "lags": "largest touchdown-lag error against Table 4.1 (deg)",
             "speed": "\\|forward speed / design speed - 1\\|",
             "height": "body sag, 1 - lowest height / standing height (whole run; < bound)",
             "attitude": "largest \\|roll\\| or \\|pitch\\|, deg (whole run; < bound)",
             "touchdowns": "largest touchdowns per leg per cycle"}
    for name, bound in metrics.WALKING_BOUNDS.items():
        lines.append(f"| {name} | {whats[name]} | {bound:g} |")
    lines += ["", "A heat-map cell is value / bound: at or under 1 passes (height and attitude: under 1). "
              "Grey: not measured (the run errored or left nothing to judge).", ""]

    lines += ["## Pass counts", "", "| sweep | " + " | ".join(gaits) + " | all |", "|---|" + "---|" * (len(gaits) + 1)]
    for (mode, cmp), row in counts.items():
        name = f"{mode}" + (f", {cmp_key} = {cmp}" if cmp_key else "")
        cells = [f"{p} / {t}" + (f" ({n} run)" if n != t else "") for p, n, t in row.values()]
        tp = sum(p for p, _, _ in row.values())
        tt = sum(t for _, _, t in row.values())
        lines.append(f"| {name} | " + " | ".join(cells) + f" | {tp} / {tt} ({100 * tp / tt:.0f} %) |")
    lines.append("")
    lines += ["Runs that fail each check (a run can fail several; *run error*: a process failed, the run "
              "timed out or left nothing to judge):", "",
              "| sweep | gait | " + " | ".join(metrics.CHECK_NAMES) + " | run error |",
              "|---|---|" + "---|" * (len(metrics.CHECK_NAMES) + 1)]
    for mode in dict.fromkeys(c.mode for c in cases):
        mcases = [c for c in cases if c.mode == mode]
        for cmp in compares:
            for gait in gaits:
                rs = [results.get(f"{c.id}|{gait}|{cmp}") for c in mcases]
                rs = [r for r in rs if r]
                by = [sum(1 for r in rs if r.get("checks") and any(x["name"] == n and not x["pass"]
                                                                   for x in r["checks"]))
                      for n in metrics.CHECK_NAMES]
                errors = sum(1 for r in rs if r["status"] == "fail" and (
                    not r.get("checks") or any(w in r["reason"] for w in ("timeout", "failed", "lost", "no log",
                                                                          "could not"))))
                name = mode + (f", {cmp_key} = {cmp}" if cmp_key else "")
                lines.append(f"| {name} | {gait} | " + " | ".join(map(str, by)) + f" | {errors} |")
    lines.append("")

    figures = []
    for mode in dict.fromkeys(c.mode for c in cases):
        mcases = [c for c in cases if c.mode == mode]
        fig_path = fig_dir / f"{doc.stem}_{mode}.png"
        heat_map(fig_path, mcases, results, gaits, compares, cmp_key, f"{MODE_TITLES[mode]}: value / bound")
        figures.append(fig_path)
        lines += [f"## {MODE_TITLES[mode]}", "", f"![heat map, {mode}](figures/{fig_path.name})", ""]
        if mode == "random":
            lines += by_factor_table(mcases, results, gaits, compares, cmp_key)
            lines += ["The cases (every value drawn at once):", "", "| case | values |", "|---|---|"]
            lines += [f"| {c.id} | {_md_escape(c.label)} |" for c in mcases]
            lines.append("")
        for gait in gaits:
            lines += [f"### {mode}: {gait}", ""]
            head = ["case"] + (["change"] if mode != "random" else [])
            for cmp in compares:
                prefix = f"{cmp}: " if cmp_key else ""
                head += [f"{prefix}verdict", f"{prefix}worst (value / bound)", f"{prefix}why it failed"]
            lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
            for c in mcases:
                row = [c.id] + ([_md_escape(c.label)] if mode != "random" else [])
                for cmp in compares:
                    r = results.get(f"{c.id}|{gait}|{cmp}")
                    row += [_cell_verdict(r), _ratio_cell(_worst(r)),
                            _md_escape(r["reason"]) if r and r["status"] == "fail" else ""]
                lines.append("| " + " | ".join(row) + " |")
            lines.append("")
    doc.write_text("\n".join(lines))
    return figures


def by_factor_table(cases, results, gaits, compares, cmp_key) -> list:
    """Markdown lines: for each factor, the runs passed among the random cases whose value falls
    in the low, middle and high third of its range (thirds of the log range for the x0.5-x2
    values), all gaits together, per --compare value."""
    def third(f, v):
        if f.scale:
            x = math.log(v / f.lo) / math.log(f.hi / f.lo)
        else:
            x = (v - f.lo) / (f.hi - f.lo)
        return min(2, max(0, int(x * 3)))

    head = ["value"] + [f"{(cmp + ': ') if cmp_key else ''}{t}" for cmp in compares for t in ("low third", "middle", "high third")]
    lines = ["Passed runs by where each value falls in its range (all gaits; passed / run):", "",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for f in FACTORS:
        cells = []
        for cmp in compares:
            counts = [[0, 0] for _ in range(3)]
            for c in cases:
                if f.key not in c.values:
                    continue
                k = third(f, c.values[f.key])
                for gait in gaits:
                    r = results.get(f"{c.id}|{gait}|{cmp}")
                    if r:
                        counts[k][1] += 1
                        counts[k][0] += r["status"] == "pass"
            cells += [f"{p} / {n}" for p, n in counts]
        edges = (f"x{f.lo:g}-x{f.hi:g}" if f.scale else
                 (f"{1000 * f.lo:g}-{1000 * f.hi:g} ms" if f.unit == "ms" else f"{f.lo:g}-{f.hi:g} {f.unit}".strip()))
        lines.append(f"| {f.what} ({edges}) | " + " | ".join(cells) + " |")
    lines.append("")
    return lines


def heat_map(path: Path, cases, results, gaits, compares, cmp_key, title):
    """Cases (rows) x checks of each gait (and --compare value) (columns); colour = value / bound,
    green under 1, red over; a cross on each failed cell; grey where nothing was measured."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    from matplotlib.colors import LinearSegmentedColormap, TwoSlopeNorm

    names = metrics.CHECK_NAMES
    columns = [(g, cmp, n) for cmp in compares for g in gaits for n in names]
    grid = np.full((len(cases), len(columns)), np.nan)
    failed = np.zeros_like(grid, dtype=bool)
    for i, c in enumerate(cases):
        for j, (g, cmp, n) in enumerate(columns):
            r = results.get(f"{c.id}|{g}|{cmp}")
            if not r or not r.get("checks"):
                continue
            check = next(x for x in r["checks"] if x["name"] == n)
            if check["ratio"] is not None:
                grid[i, j] = check["ratio"]
            failed[i, j] = not check["pass"]
    # Green at or under the bound, red over it: a break of colour at 1.
    cmap = LinearSegmentedColormap.from_list(
        "bound", [(0.0, "#1a9850"), (0.5, "#d9ef8b"), (0.5, "#fdae61"), (0.75, "#e34a33"), (1.0, "#7f0000")])
    cmap = cmap.with_extremes(bad="0.8")
    norm = TwoSlopeNorm(vmin=0.0, vcenter=1.0, vmax=3.0)
    height = max(3.0, 0.22 * len(cases) + 1.8)
    width = max(7.0, 0.32 * len(columns) + 3.5)
    fig, ax = plt.subplots(figsize=(width, height))
    im = ax.imshow(np.clip(grid, 0.0, 3.0), cmap=cmap, norm=norm, aspect="auto", interpolation="nearest")
    ys, xs = np.nonzero(failed)
    ax.scatter(xs, ys, marker="x", s=14, c="black", linewidths=0.8)
    ax.set_yticks(range(len(cases)))
    ax.set_yticklabels([c.id for c in cases], fontsize=7)
    ax.set_xticks(range(len(columns)))
    ax.set_xticklabels([n for _, _, n in columns], rotation=90, fontsize=7)
    group = len(names)
    for k in range(1, len(columns) // group):
        ax.axvline(k * group - 0.5, color="white", lw=2.5)
    for k in range(len(columns) // group):
        g, cmp, _ = columns[k * group]
        ax.text(k * group + (group - 1) / 2, -0.8, g + (f"\n{cmp_key}={cmp}" if cmp_key else ""),
                ha="center", va="bottom", fontsize=8)
    ax.set_ylim(len(cases) - 0.5, -0.5)
    cbar = fig.colorbar(im, ax=ax, fraction=0.04, pad=0.02)
    cbar.set_label("value / bound (x: failed; grey: not measured)", fontsize=8)
    cbar.set_ticks([0, 0.5, 1, 2, 3])
    cbar.set_ticklabels(["0", "0.5", "1", "2", ">= 3"])
    ax.set_title(title, fontsize=10, pad=28)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100, metadata={"Software": None})
    plt.close(fig)


# ---------------------------------------------------------------- the command

def add_arguments(parser):
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = ENVELOPE_HELP
    parser.add_argument("--mode", default="single",
                        help="single: each envelope value alone at its two ends and its middle, plus the base "
                             "config; random: --count combinations of all values at once, seeded; cases: only "
                             "the --case cases. Several, comma-separated, e.g. single,random (default single)")
    parser.add_argument("--count", type=int, default=DEFAULT_COUNT,
                        help=f"random combinations for --mode random (default {DEFAULT_COUNT})")
    parser.add_argument("--seed", type=int, default=DEFAULT_SEED, help=f"seed of --mode random (default {DEFAULT_SEED})")
    parser.add_argument("--case", action="append", metavar="NAME:KEY=VALUE[;KEY=VALUE]",
                        help="a case of your own, e.g. 'heavy:robot.body.mass_kg=10' ('NAME:' is the base "
                             "config); repeatable; with --mode cases only these run, else they are added")
    parser.add_argument("--gaits", default=",".join(GAITS), help="comma-separated (default tripod,ripple,wave)")
    parser.add_argument("--duration", type=float, default=20.0, help="simulated seconds per run (default 20)")
    parser.add_argument("--settle", type=float, default=4.0,
                        help="seconds skipped before duty, lags, speed and touchdowns are judged (default 4; "
                             "height and attitude are judged over the whole run)")
    parser.add_argument("--config", type=Path, default=paths.default_config(),
                        help="base config the changes are made to (default config/hexapod.yaml)")
    parser.add_argument("--config-field", action="append", metavar="KEY=VALUE",
                        help="an extra setting for every run, e.g. ground.model=explicit; repeatable. The field "
                             "must exist in the base config")
    parser.add_argument("--compare", metavar="KEY=V1,V2[,...]",
                        help="run every case under each value of one config field, side by side in the document "
                             "and the heat map, e.g. --compare controller.feedback.law=open_loop,tegotae")
    parser.add_argument("--jobs", type=int, default=len(os.sched_getaffinity(0)),
                        help="runs at a time, each on its own CPUs and LCM network (default: every allowed CPU, "
                             f"{len(os.sched_getaffinity(0))} here)")
    parser.add_argument("--engine", choices=("lcm", "rollout"), default="lcm",
                        help="lcm (default): each run is tools/hexapod run --mode lockstep, three processes over "
                             "LCM; rollout: the controller and the simulator in one process (hexapod_rollout), "
                             "the same states bit for bit, about 15 times faster, with no log written")
    parser.add_argument("--refine-from", type=Path, action="append", metavar="LIBRARY",
                        help="walk each gait with the learned foot-path refinement of this gait library (its "
                             "'refine' lines, from tools/hexapod learn), trained again for every case; "
                             "repeatable (one library per gait); needs --engine rollout")
    parser.add_argument("--run-timeout", type=float,
                        help="wall seconds a run may take before it is stopped and failed "
                             "(default 30 + 2 x duration)")
    parser.add_argument("--out", type=Path, help="directory for the runs and results.jsonl (default runs/sweep-<date>)")
    parser.add_argument("--doc", type=Path, default=paths.ROOT / "docs" / "robustness.md",
                        help="document to write (default docs/robustness.md); the heat maps go to "
                             "figures/<doc name>_<mode>.png beside it")
    parser.add_argument("--preamble", default=None,
                        help="a paragraph put at the top of the document (default: says this is the open-loop "
                             "baseline when the base config has no feedback switch)")
    parser.add_argument("--note", help="a paragraph put under the preamble, e.g. what the build was made from")
    parser.add_argument("--resume", action="store_true",
                        help="keep the results already in --out/results.jsonl and run only the rest")
    parser.add_argument("--list", action="store_true", help="print the cases and the runs, run nothing")
    from .cli import add_progress_argument
    add_progress_argument(parser)


ENVELOPE_HELP = """\
The envelope (issue 14), with the config fields each value sets:
  body mass 1.5-3 kg             robot.body.mass_kg
  ground Ky x0.5-x2              ground.ky_n_per_m (times the base config's)
  ground Kx x0.5-x2              ground.kx_n_per_m
  ground dampers x0.5-x2         ground.by_n_s_per_m and ground.bx_n_s_per_m together
  Coulomb mu 0.5-1.0             ground.mu, with ground.clamp_normal: true
  PD kp 100-300 N m/rad          joint_control.hip_kp_n_m_per_rad and knee_kp; hip and knee kd x sqrt(kp / the
                                 config's kp), the config's damping ratio
  gait period 0.7-2.0 s          gait.period_s
  stride A 0.03-0.06 m           gait.stride_a_m
  swing height B 0.03-0.06 m     gait.swing_height_b_m
  physics step 1-5 ms            simulator.physics_dt_s (single: 1, 2.5, 5 ms; random: 10/n ms, n = 2..10,
                                 the whole fractions of the control period the simulator accepts)
  ELANFIS rules 20-50            elanfis.rules
single: the middle is the range's midpoint (x1.25 for the x0.5-x2 values). random: every value
drawn at once, uniform (log-uniform for the x0.5-x2 values), 3 significant digits.

Each run is judged by metrics.judge_walk (docs/tools.md): duty within 0.05, touchdown lags
within 10 deg of Table 4.1, speed within 15 % of design, height above 70 % of standing and
|roll|, |pitch| under 10 deg over the whole run, at most 1.05 touchdowns per leg per cycle.
A run that errors, times out or falls is a fail with its reason. Ctrl-C stops the runs under
way and writes the document with what is done; --resume with the same --out goes on.

Examples:
  tools/hexapod sweep --mode single,random --count 60 --seed 1 --jobs 2
  tools/hexapod sweep --mode random --count 10 --gaits wave --duration 10 --doc /tmp/r.md
  tools/hexapod sweep --mode cases --case shipped: --case heavy:robot.body.mass_kg=3 --gaits tripod
  tools/hexapod sweep --mode single --compare controller.feedback.law=open_loop,tegotae
"""


class Refused(Exception):
    """Bad input: exit 2 with the message."""


def _prepare(args):
    import yaml
    args.modes = [m.strip() for m in args.mode.split(",") if m.strip()]
    bad = [m for m in args.modes if m not in MODES]
    if not args.modes or bad:
        raise Refused(f"--mode: unknown mode {', '.join(bad) or '(none)'}; expected one or more of {', '.join(MODES)}")
    if "cases" in args.modes and not args.case:
        raise Refused("--mode cases needs at least one --case NAME:KEY=VALUE")
    args.gait_list = [g.strip() for g in args.gaits.split(",") if g.strip()]
    bad = [g for g in args.gait_list if g not in GAITS]
    if not args.gait_list or bad:
        raise Refused(f"--gaits: unknown gait {', '.join(bad) or '(none)'}; expected some of {', '.join(GAITS)}")
    if not (args.duration > 0):
        raise Refused("--duration must be > 0")
    if not (0 <= args.settle < args.duration):
        raise Refused(f"--settle must be >= 0 and under --duration ({args.duration:g} s), got {args.settle:g}")
    if args.count < 1:
        raise Refused("--count must be >= 1")
    if args.jobs < 1:
        raise Refused("--jobs must be >= 1")
    if args.run_timeout is None:
        args.run_timeout = 30.0 + 2.0 * args.duration
    args.refinements = {}
    for library in getattr(args, "refine_from", None) or []:
        if not library.exists():
            raise Refused(f"--refine-from: {library} does not exist")
        from .learn import library_refinements
        found = library_refinements(library)
        if not found:
            raise Refused(f"--refine-from: {library} has no 'refine' lines (not a learned gait library)")
        args.refinements.update(found)
    if args.refinements and args.engine != "rollout":
        raise Refused("--refine-from needs --engine rollout (the processes train the config's library)")
    if not (args.run_timeout > 0):
        raise Refused("--run-timeout must be > 0")
    if not args.config.exists():
        raise Refused(f"--config: {args.config} does not exist")
    try:
        base = yaml.safe_load(args.config.read_text())
    except yaml.YAMLError as err:
        raise Refused(f"--config: {args.config} is not YAML: {err}") from None
    if not isinstance(base, dict):
        raise Refused(f"--config: {args.config} is not a config (a YAML mapping)")
    try:
        fixed = dict(parse_field(f) for f in args.config_field or [])
        args.compare_key, args.compare_values = parse_compare(args.compare) if args.compare else (None, [])
        extra_cases = [parse_case(c) for c in args.case or []]
    except ValueError as err:
        raise Refused(str(err)) from None
    cases = []
    for mode in args.modes:
        if mode == "single":
            cases += single_cases(base)
        elif mode == "random":
            cases += random_cases(base, args.count, args.seed)
    if args.case:
        cases += extra_cases
    ids = [c.id for c in cases]
    dup = sorted({i for i in ids if ids.count(i) > 1})
    if dup:
        raise Refused(f"--case: the name {', '.join(dup)} is used twice")
    # Every edit must name a field of the base config: the processes refuse unknown fields.
    every = [(path, "--config-field") for path in fixed] + [(p, f"case {c.id}") for c in cases for p in c.edits]
    if args.compare_key:
        every.append((args.compare_key, "--compare"))
    for path, where in every:
        try:
            current = get_path(base, path)
        except KeyError:
            raise Refused(f"{where}: the field {path!r} is not in the base config {args.config}") from None
        if isinstance(current, dict):
            raise Refused(f"{where}: {path!r} is a section of the config, not a value; name one of its fields: "
                          + ", ".join(f"{path}.{k}" for k in current))
    if args.preamble is None:
        args.preamble = default_preamble(base, args)
    return base, fixed, cases


FEEDBACK_FIELD = "controller.feedback.law"


def default_preamble(base, args) -> str:
    """Says what the controller does with the robot's state in this sweep, when that is the open
    loop: no feedback field in the base config, or its law open_loop (and no --compare of it)."""
    try:
        law = get_path(base, FEEDBACK_FIELD)
    except KeyError:
        law = None
    overridden = any(f.split("=", 1)[0].strip() == FEEDBACK_FIELD for f in args.config_field or [])
    if args.compare_key == FEEDBACK_FIELD or overridden or law not in (None, "open_loop"):
        return ""
    why = (f"the base config has no `{FEEDBACK_FIELD}` field" if law is None
           else f"the base config's `{FEEDBACK_FIELD}` is `open_loop`")
    return ("**This is the open-loop baseline.** The controller is the thesis's open loop: it never reads "
            f"contact, force or attitude from `HEXAPOD_STATE` ({why}). Sensory feedback (issue 14, item 1) is "
            f"measured against it with `--compare {FEEDBACK_FIELD}=open_loop,LAW`.")


def jobs_for(args, base, fixed, cases, out: Path) -> list:
    jobs = []
    for case in cases:
        for gait in args.gait_list:
            for cmp in args.compare_values or [""]:
                # The case's own change wins: a row named "physics step 1 ms" runs at 1 ms
                # whatever --config-field or --compare set for every run.
                edits = dict(fixed)
                if args.compare_key:
                    edits[args.compare_key] = cmp
                edits.update(case.edits)
                name = f"{case.id}-{gait}" + (f"-{cmp}" if cmp else "")
                jobs.append(Job(case, gait, str(cmp), str(out / "runs" / name), edits, args.duration, args.settle,
                                args.run_timeout, args.engine, getattr(args, "refinements", {}).get(gait, {})))
    return jobs


def _line(result, cases_by_id) -> str:
    c = cases_by_id[result["case"]]
    what = f"{result['gait']:6s} {c.id:14s}" + (f" {result['compare']}" if result["compare"] else "")
    if result["status"] == "pass":
        w = _worst(result)
        return f"{what} pass  (worst {_ratio_cell(w)}, {result['wall_s']:.1f} s)"
    if result["status"] == "interrupted":
        return f"{what} interrupted"
    return f"{what} FAIL  {result['reason'][:200]}"


def run(args) -> int:
    from . import logread  # noqa: F401 - the generated types must load before the pool forks
    from .cli import progress_enabled
    try:
        base, fixed, cases = _prepare(args)
    except Refused as err:
        print(f"sweep: error: {err}", file=sys.stderr)
        return 2
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    out = args.out or (paths.ROOT / "runs" / f"sweep-{stamp}")
    jobs = jobs_for(args, base, fixed, cases, out)
    cases_by_id = {c.id: c for c in cases}
    if args.list:
        for c in cases:
            print(f"{c.id:14s} {c.label}")
            for path, v in c.edits.items():
                print(f"{'':14s}   {path} = {v}")
        print(f"{len(cases)} cases x {len(args.gait_list)} gaits"
              + (f" x {len(args.compare_values)} values of {args.compare_key}" if args.compare_key else "")
              + f" = {len(jobs)} runs")
        return 0
    paths.executable("hexapod-controller")
    paths.executable("hexapod-simulator")
    out.mkdir(parents=True, exist_ok=True)
    results_path, state_path = out / "results.jsonl", out / "sweep.json"
    config_sha = hashlib.sha256(args.config.read_bytes()).hexdigest()[:12]
    # What a result depends on besides its case: --resume refuses results made with other settings.
    settings = {"duration": args.duration, "settle": args.settle, "run_timeout": args.run_timeout,
                "config_sha": config_sha, "config_field": sorted(args.config_field or []),
                "compare": args.compare or "", "engine": args.engine, "refine": args.refinements}
    results, wall_before = {}, 0.0
    if args.resume and results_path.exists():
        state = json.loads(state_path.read_text()) if state_path.exists() else {}
        if state.get("settings") != settings:
            print(f"sweep: error: --resume: {out} holds results made with other settings "
                  f"({state.get('settings')}; now {settings}); give another --out", file=sys.stderr)
            return 2
        wall_before = float(state.get("wall_s", 0.0))
        for line in results_path.read_text().splitlines():
            try:
                r = json.loads(line)
            except ValueError:
                continue
            if r.get("status") != "interrupted":
                results[r["key"]] = r
    elif results_path.exists():
        results_path.unlink()
    state_path.write_text(json.dumps({"settings": settings, "wall_s": wall_before}, sort_keys=True) + "\n")
    todo = [j for j in jobs if j.key not in results]
    meta = {"date": datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC"), "machine": machine(),
            "build": build(), "git": git_state(), "config_sha": config_sha}
    where = "a network namespace per run" if not netns.namespace_unavailable() else \
        "the host's loopback, a port per worker (no network namespace can be made here)"
    print(f"sweep: {len(cases)} cases x {len(args.gait_list)} gaits"
          + (f" x {len(args.compare_values)} ({args.compare_key})" if args.compare_key else "")
          + f" = {len(jobs)} runs ({len(jobs) - len(todo)} already done), {args.jobs} at a time; {where}; "
          f"runs in {out}", flush=True)
    from tqdm import tqdm
    bar = tqdm(total=len(jobs), initial=len(jobs) - len(todo), unit="run", desc="sweep",
               disable=not progress_enabled(args.progress), dynamic_ncols=True)
    show = (lambda text: tqdm.write(text)) if not bar.disable else (lambda text: print(text, flush=True))

    def passed():
        return sum(r["status"] == "pass" for r in results.values())

    started = time.monotonic()
    interrupted = False
    ctx = multiprocessing.get_context("fork")
    slots, stop = ctx.Queue(), ctx.Event()
    for k in range(args.jobs):
        slots.put(k)
    executor = cf.ProcessPoolExecutor(max_workers=args.jobs, mp_context=ctx, initializer=_init_worker,
                                      initargs=(slots, stop, cpu_sets(args.jobs), base))
    futures = {}
    sink = open(results_path, "a")

    def record(r):
        results[r["key"]] = r
        sink.write(json.dumps(r, sort_keys=True) + "\n")
        sink.flush()
        show(_line(r, cases_by_id))
        bar.update(1)
        bar.set_postfix_str(f"{passed()} passed")

    try:
        futures = {executor.submit(run_job, j): j for j in todo}
        for fut in cf.as_completed(futures):
            job = futures[fut]
            try:
                r = fut.result()
            except Exception as err:  # noqa: BLE001 - a worker that died is that run's fail
                r = {"key": job.key, "case": job.case.id, "gait": job.gait, "compare": job.compare,
                     "dir": job.dir, "status": "fail", "reason": f"the sweep's worker failed: {err}",
                     "checks": None, "worst": None, "wall_s": None}
            record(r)
    except KeyboardInterrupt:
        interrupted = True
        stop.set()
        show("sweep: interrupted: stopping the runs under way, then writing what is done")
        for fut in futures:
            fut.cancel()
        # The runs under way see the stop, end their processes and return "interrupted"; one
        # that finished first is kept.
        for fut in futures:
            if fut.cancelled() or futures[fut].key in results:
                continue
            try:
                r = fut.result(timeout=90)
            except Exception:  # noqa: BLE001 - nothing to keep from it
                continue
            if r["status"] != "interrupted":
                record(r)
    finally:
        executor.shutdown(wait=True, cancel_futures=True)
        sink.close()
        bar.close()
    meta["wall_s"] = wall_before + time.monotonic() - started
    state_path.write_text(json.dumps({"settings": settings, "wall_s": meta["wall_s"]}, sort_keys=True) + "\n")
    results = {k: v for k, v in results.items() if v["status"] != "interrupted"}
    figures = write_document(args, cases, results, meta, interrupted)
    counts = pass_counts(results, cases, args.gait_list, args.compare_values or [""])
    for (mode, cmp), row in counts.items():
        cells = ", ".join(f"{g} {p}/{t}" for g, (p, n, t) in row.items())
        print(f"sweep: {mode}{(' ' + args.compare_key + '=' + cmp) if cmp else ''}: passed {cells}")
    print(f"sweep: wrote {args.doc} and {', '.join(str(f) for f in figures)}")
    return 130 if interrupted else 0


def main(args) -> int:
    from .cli import command_main
    return command_main("sweep", run)(args)
