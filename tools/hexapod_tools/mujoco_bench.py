"""The simulator against MuJoCo on the same robot and the same joint targets (issue 18, item 1).

- **Targets.** A logged lock-step tripod run's HEXAPOD_JOINT_TARGETS, one per control tick
  (the one the simulator accepted: the first at each tick's time). The controller is open loop
  (`controller.feedback.law: open_loop`), so the targets do not depend on the physics that
  walked them, and both simulators can be fed the same stream.
- **Interpolation.** MuJoCo's commands are the simulator's: at every physics step's start the
  cubic of simulator/src/interpolation.cpp (Hermite, or zero-velocity cubic, per
  `joint_control.interpolation`) from the command at the tick to the tick's target, reached one
  control period later (`command_stream` reproduces Simulation::setTargets and evaluate).
- **The robot.** robot_model.RobotModel.to_mjcf: the ODE model's links, masses, inertias,
  hinges and limits, the link boxes, a 5 mm sphere at each foot, and one PD actuator per joint
  with the config's kp, kd and torque limit. The ground is MuJoCo's default soft contact, not
  the simulator's Table 2.2 spring-damper: the two robots walk alike, not identically, which
  is why each is judged against its own 1 ms run.
- **Accuracy.** For each MuJoCo integrator (Euler, implicitfast, implicit, RK4; Euler also with
  the damper in the joints, VARIANTS) the distance the body travels over the replay at each
  step that divides the control period, against the same variant at 1 ms. A variant's step is
  the largest within 2 % and not diverged (the issue's rule); the "strict" step is the largest
  below which every step tried is within 2 % too (an error that crosses zero can put one large
  step inside the bound by luck). MuJoCo's "best" is the variant with the highest real-time
  factor at its step; both rules are reported.
- **Timing.** Wall clock (`time.perf_counter`) around `mujoco.rollout.rollout` over the whole
  precomputed control stream (one thread, this process pinned to one CPU); the simulator:
  `hexapod-sim-replay` (tests/bench/sim_replay.cpp) on the same CPU, which times its replay loop
  by steady_clock. **Real-time factor by wall clock** = simulated seconds / elapsed wall-clock
  seconds of the loop that advances the physics, model building and file reading excluded.
  MuJoCo's command stream is computed before its timed part (12 cubics a step, numpy); the
  simulator evaluates its cubics inside its timed loop.
"""
from __future__ import annotations

import json
import math
import os
import shutil
import statistics
import subprocess
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import paths
from .robot_model import RobotModel

# (integrator, where the PD's damper is): "actuator" is the PD in the actuator, clamped as the
# simulator clamps it; "joint" puts kd in the joint's damping, which Euler treats implicitly
# (an actuator's velocity bias it treats explicitly, and at kd 2.5 on these light links that
# is unstable above ~1 ms, as the simulator's explicit damper was).
VARIANTS = (("Euler", "joint"), ("Euler", "actuator"), ("implicitfast", "actuator"), ("implicit", "actuator"),
            ("RK4", "actuator"))
DISTANCE_TOLERANCE = 0.02          # |distance / the integrator's 1 ms distance - 1|
REFERENCE_STEP_S = 0.001
# Steps tried: the control period over these (each then starts on a tick, as the simulator's do).
STEP_DIVISORS = (10, 8, 6, 5, 4, 3, 2, 1)


@dataclass
class TargetStream:
    t: np.ndarray       # (N,) tick times, s
    q: np.ndarray       # (N, 12)
    qd: np.ndarray      # (N, 12)
    period_s: float

    @property
    def seconds(self) -> float:
        return len(self.t) * self.period_s


def targets_from_log(data, period_s: float) -> TargetStream:
    """The targets the lock-step simulator applied: the first message at each tick's time (a
    repeat at the same t is stale, and the simulator refuses it), which must be tick k's k T,
    up to the last state (the controller's answer to the final state is never applied)."""
    tg = data.targets
    t = np.asarray(tg.t, dtype=float)
    if t.size == 0:
        raise ValueError("the log holds no joint targets")
    keep = np.concatenate([[True], np.diff(t) > 1e-9])
    if len(data.state):
        keep &= t < float(np.max(data.state.t)) - 1e-9
    t, q, qd = t[keep], np.asarray(tg.q, dtype=float)[keep], np.asarray(tg.qd, dtype=float)[keep]
    k = np.arange(t.size)
    if np.max(np.abs(t - k * period_s)) > 1e-6:
        bad = int(np.argmax(np.abs(t - k * period_s) > 1e-6))
        raise ValueError(f"target {bad} has t = {t[bad]:.6f} s, not the tick's {bad * period_s:.6f} s: "
                         "not a lock-step run from t = 0")
    return TargetStream(t, q, qd, period_s)


def write_targets(stream: TargetStream, path: Path) -> None:
    """hexapod-sim-replay's input: 25 little-endian doubles a tick (t, q[12], qd[12])."""
    rec = np.concatenate([stream.t[:, None], stream.q, stream.qd], axis=1).astype("<f8")
    rec.tofile(path)


def command_stream(stream: TargetStream, stand_q, h: float, interpolation: str = "hermite"):
    """(q_cmd, qd_cmd), (n_steps, 12): the commanded joints at the start of every physics step
    of length h, as the simulator computes them (Simulation::setTargets at each tick, then
    evaluate() at each step's time; interpolation.cpp)."""
    T = stream.period_s
    spt = int(round(T / h))
    if spt < 1 or abs(spt * h - T) > 1e-12:
        raise ValueError(f"the step {h} s does not divide the control period {T} s")
    n_ticks = len(stream.t)
    zero_v = interpolation == "zero_velocity_cubic"
    # The segments, in order: each starts from the previous one evaluated at its start.
    c = np.zeros((n_ticks, 4, 12))
    t0 = np.zeros(n_ticks)
    prev_c = np.zeros((4, 12))
    prev_c[0] = stand_q                 # the hold at the standing pose (holdSegment)
    prev_t0, prev_dur = 0.0, 0.0
    for k in range(n_ticks):
        t = (k * spt) * h               # Simulation::time(): steps * physics_dt_s
        q0, v0 = _evaluate(prev_c, prev_t0, prev_dur, t)
        q1, v1 = stream.q[k], stream.qd[k]
        if zero_v:
            v0 = np.zeros(12)
            v1 = np.zeros(12)
        dq = q1 - q0
        c[k, 0], c[k, 1] = q0, v0
        c[k, 2] = (3 * dq - (2 * v0 + v1) * T) / (T * T)
        c[k, 3] = (-2 * dq + (v0 + v1) * T) / (T * T * T)
        t0[k] = t
        prev_c, prev_t0, prev_dur = c[k], t, T
    steps = np.arange(n_ticks * spt)
    tick = steps // spt
    ts = steps * h
    s = np.clip(ts - t0[tick], 0.0, T)[:, None]
    cc = c[tick]
    q = cc[:, 0] + s * (cc[:, 1] + s * (cc[:, 2] + s * cc[:, 3]))
    qd = cc[:, 1] + s * (2 * cc[:, 2] + 3 * s * cc[:, 3])
    return q, qd


def _evaluate(c, t0, duration, t):
    """interpolation.cpp's evaluate() for all 12 joints of one segment."""
    s = max(0.0, t - t0)
    if s > duration + 1e-9:
        s = duration
        return c[0] + s * (c[1] + s * (c[2] + s * c[3])), np.zeros(12)
    s = min(s, duration)
    return c[0] + s * (c[1] + s * (c[2] + s * c[3])), c[1] + s * (2 * c[2] + 3 * s * c[3])


# ---------------------------------------------------------------------- MuJoCo
class MujocoReplay:
    """The MJCF robot (one model per damper placement), replayable at any step and integrator."""

    def __init__(self, config: dict, stream: TargetStream):
        import mujoco
        from mujoco import rollout
        self.mujoco, self.rollout = mujoco, rollout
        self.robot = RobotModel.from_config(config)
        self.config = config
        self.stream = stream
        self.interpolation = config.get("joint_control", {}).get("interpolation", "hermite")
        self.models = {}
        self._controls = {}

    def model(self, damping: str):
        if damping not in self.models:
            m = self.mujoco.MjModel.from_xml_string(self.robot.to_mjcf(timestep=REFERENCE_STEP_S, damping=damping))
            self.models[damping] = (m, self.mujoco.MjData(m))
        return self.models[damping]

    def controls(self, h: float) -> np.ndarray:
        key = round(h, 12)
        if key not in self._controls:
            q, qd = command_stream(self.stream, self.robot.stand_q, h, self.interpolation)
            self._controls[key] = np.ascontiguousarray(self.robot.ctrl_from_targets(q, qd)[None, :, :])
        return self._controls[key]

    def run(self, h: float, integrator: str, damping: str = "actuator"):
        """Replays the whole stream: (distance travelled in x (m), wall seconds, ok)."""
        mj = self.mujoco
        m, d = self.model(damping)
        m.opt.timestep = h
        m.opt.integrator = getattr(mj.mjtIntegrator, f"mjINT_{integrator.upper()}")
        mj.mj_resetDataKeyframe(m, d, 0)
        spec = mj.mjtState.mjSTATE_FULLPHYSICS
        init = np.empty(mj.mj_stateSize(m, spec))
        mj.mj_getState(m, d, init, spec)
        ctrl = self.controls(h)
        nstep = ctrl.shape[1]
        state = np.empty((1, nstep, init.size))
        t0 = time.perf_counter()
        self.rollout.rollout(m, d, init[None, :], ctrl, state=state)
        wall = time.perf_counter() - t0
        # FULLPHYSICS: time, then qpos (the free joint's x, y, z, then its quaternion).
        x0 = init[1]
        s = state[0]
        finite = bool(np.all(np.isfinite(s[:, 1:8])))
        if not finite:
            return float("nan"), wall, False
        w, qx, qy, qz = s[:, 4], s[:, 5], s[:, 6], s[:, 7]
        yaw = np.degrees(np.arctan2(2 * (w * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz)))
        # Diverged or fell: the body below half its start height, or turned more than 30 degrees
        # (the 1 ms runs hold their heading within 2).
        ok = bool(s[:, 3].min() > 0.5 * self.robot.body_start_z_m and np.abs(yaw).max() < 30.0)
        return float(s[-1, 1] - x0), wall, ok

    def search(self, variants=VARIANTS, divisors=STEP_DIVISORS, log=print):
        """Per variant: its 1 ms distance, then each step's distance, error and real-time factor;
        its chosen step (the issue's rule) and its strict step (see the module's doc)."""
        T = self.stream.period_s
        out = {}
        for integ, damping in variants:
            name = variant_name(integ, damping)
            ref_dist, ref_wall, ref_ok = self.run(REFERENCE_STEP_S, integ, damping)
            rows = []
            for n in divisors:
                h = T / n
                if abs(h - REFERENCE_STEP_S) < 1e-12:
                    dist, wall, ok = ref_dist, ref_wall, ref_ok
                else:
                    dist, wall, ok = self.run(h, integ, damping)
                err = (dist / ref_dist - 1.0) if ref_ok and ok and ref_dist else float("nan")
                passed = bool(ok and ref_ok and abs(err) <= DISTANCE_TOLERANCE)
                rows.append({"step_s": h, "distance_m": dist, "error": err, "ok": ok, "pass": passed,
                             "rtf_wall": self.stream.seconds / wall})
                log(f"MuJoCo {name} at {1e3 * h:.4g} ms: distance {dist:.4f} m "
                    f"({100 * err:+.2f} % of 1 ms), {self.stream.seconds / wall:.0f}x real time"
                    + ("" if ok else " (diverged, fell or turned)"))
            passing = [r for r in rows if r["pass"]]
            chosen = max(passing, key=lambda r: r["step_s"]) if passing else None
            strict = None
            for r in sorted(rows, key=lambda r: r["step_s"]):
                if not r["pass"]:
                    break
                strict = r
            out[name] = {"integrator": integ, "damping": damping, "reference_distance_m": ref_dist,
                         "reference_ok": ref_ok, "steps": rows, "chosen": chosen, "strict": strict}
        return out


def variant_name(integrator: str, damping: str) -> str:
    return integrator if damping == "actuator" else f"{integrator}, damper in the joints"


def best_variant(search: dict, rule: str = "chosen"):
    """(variant name, its row under `rule`): the highest real-time factor among the variants'
    steps ("chosen": the issue's rule; "strict")."""
    rows = [(name, s[rule]) for name, s in search.items() if s[rule]]
    if not rows:
        return None, None
    return max(rows, key=lambda x: x[1]["rtf_wall"])


# ---------------------------------------------------------------------- pinning and the simulator
def quiet_cpu():
    """The allowed CPU that serves the fewest device interrupts (run.lockstep_cpus's choice)."""
    from .run import device_interrupts_per_cpu
    allowed = sorted(os.sched_getaffinity(0))
    irqs = device_interrupts_per_cpu()
    return min(allowed, key=lambda c: (irqs.get(c, 0), c))


class pinned:
    """Pins this process (and only while inside) to one CPU."""

    def __init__(self, cpu):
        self.cpu = cpu

    def __enter__(self):
        self.saved = os.sched_getaffinity(0)
        os.sched_setaffinity(0, {self.cpu})

    def __exit__(self, *exc):
        os.sched_setaffinity(0, self.saved)


def sim_replay(targets_path: Path, config_path: Path, cpu, repeat=1, states_path=None, commands_path=None) -> dict:
    """hexapod-sim-replay on `cpu` (None: anywhere): its JSON line."""
    exe = paths.executable("hexapod-sim-replay")
    cmd = ([*(["taskset", "-c", str(cpu)] if cpu is not None and shutil.which("taskset") else [])]
           + [str(exe), "--targets", str(targets_path), "--config", str(config_path), "--repeat", str(repeat)])
    if states_path:
        cmd += ["--states", str(states_path)]
    if commands_path:
        cmd += ["--commands", str(commands_path)]
    out = subprocess.run(cmd, capture_output=True, text=True, check=True, timeout=600)
    return json.loads(out.stdout.strip().splitlines()[-1])


def compare(log_path: Path, config_path: Path, reps: int = 5, log=print) -> dict:
    """The whole comparison for one logged lock-step tripod run. Returns a dict with both sides'
    wall-clock real-time factors (median of `reps` alternating runs on one pinned CPU), the
    ratio, MuJoCo's search and choice, and the replay's agreement with the log."""
    import yaml
    from . import logread
    config = yaml.safe_load(Path(config_path).read_text())
    data = logread.read_log(log_path, progress=False)
    period = 1.0 / float(config["controller"]["rate_hz"])
    stream = targets_from_log(data, period)
    cpu = quiet_cpu()
    result = {"cpu": cpu, "ticks": len(stream.t), "seconds": stream.seconds, "log": str(log_path)}
    with tempfile.TemporaryDirectory() as tmp:
        targets = Path(tmp) / "targets.bin"
        states = Path(tmp) / "states.bin"
        write_targets(stream, targets)
        # The replay reproduces the logged run (same targets, same physics): its body after each
        # tick against the log's state at the tick's end.
        first = sim_replay(targets, config_path, cpu, repeat=1, states_path=states)
        body = np.fromfile(states, dtype="<f8").reshape(-1, 3)
        st = data.state
        st_t = np.asarray(st.t, dtype=float)
        ends = (np.arange(len(stream.t)) + 1) * period
        idx = np.searchsorted(st_t, ends - 1e-9)
        usable = idx < st_t.size
        usable[usable] &= np.abs(st_t[idx[usable]] - ends[usable]) < 1e-9
        dev = np.abs(np.asarray(st.body_pos, dtype=float)[idx[usable]] - body[usable])
        result["replay_vs_log_max_m"] = float(dev.max()) if dev.size else None
        result["replay_vs_log_ticks"] = int(usable.sum())
        result["sim_distance_m"] = first["end_body_pos"][0] - first["start_body_pos"][0]
        result["sim_dt_s"] = first["dt_s"]
        log(f"simulator replay: {result['replay_vs_log_ticks']} ticks held against the log, largest body "
            f"difference {result['replay_vs_log_max_m']:.3g} m; distance {result['sim_distance_m']:.4f} m")

        mj = MujocoReplay(config, stream)
        # MuJoCo writes MUJOCO_LOG.TXT into the working directory when a run diverges.
        cwd = os.getcwd()
        os.chdir(tmp)
        try:
            with pinned(cpu):
                search = mj.search(log=log)
        finally:
            os.chdir(cwd)
        result["search"] = search
        # Timed side by side: every variant at its step under each rule, and the simulator,
        # alternating, on the same CPU; the best variant under a rule is the fastest by median.
        timed = {}
        for name, sv in search.items():
            for rule in ("chosen", "strict"):
                row = sv[rule]
                if row is None:
                    continue
                timed.setdefault((name, row["step_s"]), {
                    "variant": name, "integrator": sv["integrator"], "damping": sv["damping"],
                    "step_s": row["step_s"], "error": row["error"], "distance_m": row["distance_m"],
                    "reference_distance_m": sv["reference_distance_m"], "rtf_wall": [], "rtf_cpu": [],
                    "rules": []})["rules"].append(rule)
        if not any("chosen" in e["rules"] for e in timed.values()):
            result["error"] = "no MuJoCo integrator kept its tripod within 2 % of its 1 ms distance"
            return result
        for entry in timed.values():
            mj.controls(entry["step_s"])      # precomputed, outside the timing
        sim_rtf, sim_cpu_rtf = [], []
        for _ in range(reps):
            for entry in timed.values():
                with pinned(cpu):
                    c0 = time.thread_time()
                    _, wall, _ = mj.run(entry["step_s"], entry["integrator"], entry["damping"])
                    cpu_s = time.thread_time() - c0
                entry["rtf_wall"].append(stream.seconds / wall)
                entry["rtf_cpu"].append(stream.seconds / max(cpu_s, 1e-9))
            r = sim_replay(targets, config_path, cpu, repeat=1)
            sim_rtf.append(r["rtf_wall"][0])
            sim_cpu_rtf.append(r["rtf_cpu"][0])
            result["sim_ode_us_per_step"] = r["ode_us_per_step"]
            result["sim_ground_us_per_step"] = r["ground_us_per_step"]
        result["sim_rtf_wall"] = sim_rtf
        result["sim_rtf_cpu"] = sim_cpu_rtf
        for entry in timed.values():
            entry["ratio"] = statistics.median(sim_rtf) / statistics.median(entry["rtf_wall"])
            log(f"simulator {statistics.median(sim_rtf):.1f}x, MuJoCo ({entry['variant']}, "
                f"{1e3 * entry['step_s']:.4g} ms; {' and '.join(entry['rules'])}) "
                f"{statistics.median(entry['rtf_wall']):.1f}x real time by wall clock: ratio {entry['ratio']:.2f}")
        result["timed"] = list(timed.values())
        for rule in ("chosen", "strict"):
            entries = [e for e in timed.values() if rule in e["rules"]]
            if entries:
                result[rule] = max(entries, key=lambda e: statistics.median(e["rtf_wall"]))
    return result


def timed_table(result: dict) -> list:
    """Markdown lines: every timed MuJoCo variant against the simulator, medians of the runs."""
    timed = result.get("timed") or []
    if not timed:
        return []
    lines = ["| MuJoCo variant | step | rule | distance vs its 1 ms | real time, wall clock | real time, CPU time | "
             "simulator / MuJoCo, wall clock |", "|---|---|---|---|---|---|---|"]
    for e in sorted(timed, key=lambda e: -statistics.median(e["rtf_wall"])):
        best = [rule for rule in ("chosen", "strict") if result.get(rule) is e]
        rules = ", ".join(e["rules"]) + (f" (best: {', '.join(best)})" if best else "")
        lines.append(f"| {e['variant']} | {1e3 * e['step_s']:.4g} ms | {rules} | {100 * e['error']:+.2f} % | "
                     f"{_spread(e['rtf_wall'])}× | {_spread(e['rtf_cpu'])}× | {e['ratio']:.2f} |")
    lines.append(f"| **the simulator** (hexapod-sim-replay) | {1e3 * result['sim_dt_s']:g} ms | its default | — | "
                 f"{_spread(result['sim_rtf_wall'])}× | {_spread(result['sim_rtf_cpu'])}× | — |")
    return lines


def _spread(values):
    med = statistics.median(values)
    return f"{med:.0f}" if len(values) == 1 else f"{med:.0f} [{min(values):.0f}–{max(values):.0f}] (n={len(values)})"


def mujoco_version() -> str:
    try:
        import mujoco
        return mujoco.__version__
    except ImportError:
        return "not installed"


def search_table(result: dict) -> list:
    """Markdown lines: MuJoCo's distance error and speed per variant and step."""
    search = result.get("search") or {}
    if not search:
        return []
    steps = [r["step_s"] for r in next(iter(search.values()))["steps"]]
    lines = ["| MuJoCo integrator | 1 ms distance | " + " | ".join(f"{1e3 * h:.4g} ms" for h in steps) + " |",
             "|---|---|" + "---|" * len(steps)]
    for name, s in search.items():
        cells = []
        for r in s["steps"]:
            if not r["ok"]:
                cells.append(f"diverged, fell or turned ({r['rtf_wall']:.0f}×)")
            else:
                marks = [w for w, rule in (("chosen", "chosen"), ("strict", "strict")) if s[rule] is r]
                mark = f" **{' and '.join(marks)}**" if marks else ""
                cells.append(f"{100 * r['error']:+.2f} %, {r['rtf_wall']:.0f}×{mark}")
        ref = f"{s['reference_distance_m']:.4f} m" if s["reference_ok"] else "diverged"
        lines.append(f"| {name} | {ref} | " + " | ".join(cells) + " |")
    return lines

