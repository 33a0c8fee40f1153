"""`tools/hexapod run`: logger, then simulator, then controller, on one LCM URL.

The run's directory holds the LCM log, a copy of the config used and every
process's output. After the run, the log is checked for every message sent on
every channel (no seq gaps, and as many messages as each process says it sent).
"""
import argparse
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from datetime import datetime
from pathlib import Path

from . import constants, netns, paths

describe = "Start the logger, the simulator and the controller on one LCM URL; log and check the run."

TOUR_SCHEDULE = "0:tripod,8:ripple,16:wave,24:tripod"
TOUR_DURATION_S = 30.0
DEFAULT_DURATION_S = 10.0
MARK_CHANNEL = constants.RUN_MARK
LOG_NAME = "hexapod.lcmlog"
# lcm-logger 1.3.1 keeps LCM's default subscription queue of 30 messages: when
# its thread is kept off the CPU for a few milliseconds while a lock-step run
# streams thousands of messages a second, the queue overflows and messages are
# dropped inside the logger (the kernel's UDP counters show no loss). The
# queue is made deep (logger_queue_prefix, below) for every user; real-time
# priority for the logger, as root, keeps it ahead of the burst as well, and
# the completeness check below still catches any loss.
_CAN_CHRT = os.geteuid() == 0 and shutil.which("chrt") is not None
LOGGER_PREFIX = ["chrt", "-f", str(constants.LOGGER_FIFO_PRIORITY)] if _CAN_CHRT else []
# In lock-step the simulator and the controller run SCHED_FIFO too, one step
# below the logger. At normal priority, under a real-time logger that
# preempts them on each of the three messages a tick, the whole stack ran 28x
# real time; as FIFO they are not delayed by anything else on the machine:
# 31x. (With the logger at their priority or below it ran 38x, but while two
# lock-step runs shared the machine the logger starved for ~20 ms and lost 70
# messages of each channel: speed is not worth a hole in the log.) They block
# every tick waiting for each other, so they cannot starve the machine.
#
# Without root the logger cannot be put ahead, so the two producers are put
# behind everything instead: SCHED_IDLE, which any user may choose. They then
# run only while no other task wants the CPU, so they cannot outrun the
# logger however loaded the machine is. Measured as an unprivileged user at a
# load average of 10: at normal priority two 20 s tripod runs lost 16 and 17
# states; as SCHED_IDLE four runs lost none (4.5-5.9x real time under that
# load; on a quiet machine idle CPU is there for them).
if _CAN_CHRT:
    LOCKSTEP_PREFIX = ["chrt", "-f", str(constants.LOCKSTEP_FIFO_PRIORITY)]
elif shutil.which("chrt") is not None:
    LOCKSTEP_PREFIX = ["chrt", "--idle", "0"]
else:
    LOCKSTEP_PREFIX = []
LOCKSTEP_LOGGER_PREFIX = ["chrt", "-f", str(constants.LOCKSTEP_LOGGER_FIFO_PRIORITY)] if _CAN_CHRT else []
# lcm-logger's receive queue, in messages, raised from LCM's fixed 30 by a
# library preloaded into it (tools/logger_queue/lcm_logger_queue.c says why):
# 20000 messages are about 6600 control periods, over a minute of simulated
# time, and at most ~14 MB of the largest message (HEXAPOD_STATE, 718 bytes)
# with LCM's per-message overhead.
LOGGER_QUEUE_MESSAGES = 20000


def logger_queue_prefix() -> list:
    """`env LD_PRELOAD=... HEXAPOD_LOGGER_QUEUE=N` for lcm-logger, or [] when the
    build has no such library (built before it existed): then the logger keeps
    LCM's queue of 30, and the run's completeness check still reports any loss."""
    library = paths.build_dir() / "lib" / "liblcm_logger_queue.so"
    messages = os.environ.get("HEXAPOD_LOGGER_QUEUE", str(LOGGER_QUEUE_MESSAGES))  # "0": LCM's 30
    if not library.exists() or messages == "0":
        return []
    return ["env", f"LD_PRELOAD={library}", f"HEXAPOD_LOGGER_QUEUE={messages}"]


def build_info(exe, timeout_s=30.0):
    """What `exe --build-info` says about the build it is: the one JSON object it prints, e.g.
    {"isa": "x86-64-v3", "march": "x86-64-v3", "compiler": ..., "build_type": ..., "flags": ...}
    ("isa" is "native" and "march" the CPU GCC resolved for a -march=native build). None when
    the executable does not answer with one (built before the flag existed): unknown, not an error."""
    try:
        out = subprocess.run([str(exe), "--build-info"], capture_output=True, text=True, timeout=timeout_s)
    except (OSError, subprocess.TimeoutExpired):
        return None
    if out.returncode != 0:
        return None
    for line in out.stdout.splitlines():
        if line.strip().startswith("{"):
            try:
                info = json.loads(line)
            except ValueError:
                return None
            return info if isinstance(info, dict) else None
    return None


def device_interrupts_per_cpu(text=None) -> dict:
    """Device interrupts served per CPU so far, from /proc/interrupts (its
    numbered lines: the per-CPU timer, IPIs and the like are not devices)."""
    if text is None:
        try:
            text = Path("/proc/interrupts").read_text()
        except OSError:
            return {}
    lines = text.splitlines()
    if not lines:
        return {}
    cpus = [int(w[3:]) for w in lines[0].split() if w.startswith("CPU") and w[3:].isdigit()]
    counts = dict.fromkeys(cpus, 0)
    for line in lines[1:]:
        words = line.split()
        if not words or not words[0].endswith(":") or not words[0][:-1].isdigit():
            continue
        for cpu, word in zip(cpus, words[1:]):
            if not word.isdigit():
                break
            counts[cpu] += int(word)
    return counts


def lockstep_cpus(allowed, irqs):
    """(the CPU for the simulator and the controller, the logger's CPU), or
    None with fewer than two CPUs. In lock-step the simulator and the
    controller never run at once: each waits for the other's message. On one
    CPU, the one that serves the fewest device interrupts, each hand-over wakes
    a process on the CPU that is already awake; on two, every hand-over is a
    wake-up across CPUs, which on a VM is an interrupt to a halted virtual CPU.
    The logger, whom nobody waits for, takes its copies on the other CPU.
    (Lock-step tripod, 20 s, the simulator's wall time, 3 runs each on the
    AMD EPYC VM, 2026-12-24: 0.24-0.30 s so, 0.37-0.41 s with the simulator
    alone on one CPU and the controller and logger on the other. Before, on
    the Intel VM: 31x unpinned, 41x that split, logger on the simulator's
    CPU 39x.)"""
    allowed = sorted(allowed)
    if len(allowed) < 2:
        return None
    by_quiet = sorted(allowed, key=lambda cpu: (irqs.get(cpu, 0), cpu))
    return by_quiet[0], by_quiet[1]


def udp_counters(pid) -> dict:
    """The kernel's UDP counters (InDatagrams, RcvbufErrors, ...) of the network
    namespace process `pid` is in, from /proc/PID/net/snmp; {} if unreadable. A
    loss the counters do not show happened inside a receiving process."""
    try:
        lines = [line.split() for line in Path(f"/proc/{pid}/net/snmp").read_text().splitlines()
                 if line.startswith("Udp:")]
        return {k: int(v) for k, v in zip(lines[0][1:], lines[1][1:])}
    except (OSError, IndexError, ValueError):
        return {}


def pin_prefix(cpu):
    return ["taskset", "-c", str(cpu)] if cpu is not None and shutil.which("taskset") else []
# A simulator that held its command (watchdog) or refused the controller's
# targets for more than this share of the run did not walk the controller's
# gait, and the run fails; any hold or refusal below it is a warning. 1 %: the
# real-time runs' bound on missed cycles (tests/system/test_run.py), 10
# control periods of a 10 s run. 10 % target loss (--drop-targets 0.1
# --drop-seed 7, system.target_loss_10pct) holds for 0.40 % of a 10 s tripod
# (a hold needs target_timeout_s without a target), 40 % loss for 13 %.
HELD_OR_REJECTED_LIMIT = 0.01

# The simulator's end-of-run line on falls and holds (simulator/src/sim_node.cpp, fallLine).
FALL_LINE = re.compile(
    r"hexapod-simulator: ground contacts of the body and leg links: (?P<link_steps>\d+) of (?P<steps>\d+) "
    r"physics steps \(body (?P<body_steps>\d+)\), first at t = (?P<first>none|\S+ s), "
    r"body first at t = (?P<body_first>none|\S+ s), body's lowest point z = (?P<lowest>\S+) m; "
    r"watchdog held (?P<held_steps>\d+) of \d+ steps")
# Its line of target counts (simulator/app/main.cpp).
TARGETS_LINE = re.compile(r"hexapod-simulator: simulated .* (?P<accepted>\d+) targets accepted, (?P<rejected>\d+) rejected")


def parse_fall_line(text):
    """The simulator's end-of-run ground-contact line as a dict, or None when the text has none
    (the simulator did not end cleanly, or was built before it printed one)."""
    found = None
    for line in text.splitlines():
        m = FALL_LINE.search(line)
        if m:
            found = m
    if found is None:
        return None

    def when(v):
        return None if v == "none" else float(v.split()[0])

    link_steps = int(found["link_steps"])
    return {
        "fell": link_steps > 0,
        "link_contact_steps": link_steps,
        "body_contact_steps": int(found["body_steps"]),
        "steps": int(found["steps"]),
        "first_contact_t_s": when(found["first"]),
        "body_first_contact_t_s": when(found["body_first"]),
        "body_lowest_z_m": float(found["lowest"]),
        "held_steps": int(found["held_steps"]),
    }


def fall_verdict(falls):
    """The failure message for a run whose body or leg links touched the ground, or None. A fall
    fails the run: its metrics are of a robot on the ground, not of a walk, and a script that
    checks the exit code must not take it for one (the log is kept to look at)."""
    if not falls or not falls["fell"]:
        return None
    detail = (f"body or leg links on the ground in {falls['link_contact_steps']} of {falls['steps']} physics steps, "
              f"the body's lowest point z = {falls['body_lowest_z_m']:.4f} m")
    if falls["body_first_contact_t_s"] is not None:
        first = falls["first_contact_t_s"]
        if first is not None and first < falls["body_first_contact_t_s"]:
            detail += f"; a leg link first, at t = {first:.3f} s"
        return f"the body touched the ground at t = {falls['body_first_contact_t_s']:.3f} s: the robot fell ({detail})"
    return (f"a thigh or shank touched the ground at t = {falls['first_contact_t_s']:.3f} s: the robot fell "
            f"(the body stayed off it; {detail})")


def target_verdicts(accepted, rejected, held_steps, steps, limit=HELD_OR_REJECTED_LIMIT):
    """(record, warnings, failures) for the simulator's refused targets and watchdog holds: a share
    above `limit` fails the run, any below it is a warning. `held_steps` or `steps` None: unknown."""
    received = accepted + rejected
    record = {"accepted": accepted, "rejected": rejected,
              "rejected_fraction": rejected / received if received else 0.0,
              "held_steps": held_steps, "steps": steps,
              "held_fraction": held_steps / steps if held_steps is not None and steps else None,
              "limit_fraction": limit}
    warnings, failures = [], []
    if rejected:
        msg = (f"the simulator rejected {rejected} of {received} targets "
               f"({100 * record['rejected_fraction']:.2f} %, limit {100 * limit:g} %)")
        (failures if record["rejected_fraction"] > limit else warnings).append(msg)
    if held_steps:
        msg = (f"the simulator's watchdog held the joints' command for {held_steps} of {steps} physics steps "
               f"({100 * record['held_fraction']:.2f} %, limit {100 * limit:g} %): they did not follow the controller")
        (failures if record["held_fraction"] > limit else warnings).append(msg)
    return record, warnings, failures


CHANNELS_BY_PROCESS = {
    "simulator": [constants.STATE, constants.SIM_STATS],
    "controller": [constants.JOINT_TARGETS, constants.CPG, constants.CONTROLLER_STATS],
}


def add_arguments(parser):
    parser.add_argument("--gait", choices=["tripod", "ripple", "wave", "stand"],
                        help="walk one gait (default: a tour of all three with transitions)")
    parser.add_argument("--schedule", help='gait changes, steering and leg failures in simulated time, e.g. '
                        '"0:tripod,10:ripple,20:wave", "0:tripod,2:turn=0.05,30:heading=0" (docs/steering.md) or '
                        '"0:tripod,5:limp=2,12:restore=2" (docs/leg-failure.md)')
    parser.add_argument("--turn-rate", type=float, metavar="RAD_S",
                        help="hold this turn rate from the start (positive turns left; docs/steering.md), "
                             "as a schedule's 0:turn=RAD_S")
    parser.add_argument("--period", type=float, default=0.0, help="gait period in seconds (default: the config's)")
    parser.add_argument("--duration", type=float,
                        help=f"seconds to run (default {DEFAULT_DURATION_S:g}; the tour: {TOUR_DURATION_S:g})")
    parser.add_argument("--mode", choices=["realtime", "lockstep"], default="realtime",
                        help="realtime (default: the real system) or lockstep (deterministic, fast)")
    parser.add_argument("--lcm-url", help="LCM URL for all processes (default: a network private to the run)")
    parser.add_argument("--config", type=Path, default=paths.default_config(), help="config file")
    parser.add_argument("--gait-library", type=Path, help="trained gait library (default: train at start-up)")
    parser.add_argument("--out", type=Path, help="run directory (default: runs/<date>-<time>)")
    parser.add_argument("--quiet", action="store_true", help="no progress lines")
    parser.add_argument("--drop-targets", type=float, default=0.0, metavar="FRACTION",
                        help="fault injection: the simulator drops this share of the targets on receipt "
                             "(seeded; see hexapod-simulator --help)")
    parser.add_argument("--drop-seed", type=int, default=0, help="seed of --drop-targets (default 0)")
    # Set when the run re-executes itself inside the namespace it made.
    parser.add_argument("--netns", help=argparse.SUPPRESS)
    # For the two-host test: the controller runs in another network namespace
    # (another "host" joined by a veth pair) while the rest runs here.
    parser.add_argument("--controller-netns", help=argparse.SUPPRESS)


def say(msg):
    print(f"run: {msg}", flush=True)


class RunFailed(Exception):
    pass


def plan(args):
    """Resolves the defaults: the tour when neither --gait nor --schedule is given."""
    if args.schedule and args.gait:
        raise RunFailed("give --gait or --schedule, not both")
    schedule = args.schedule
    if not schedule and not args.gait:
        schedule = TOUR_SCHEDULE
    duration = args.duration
    if duration is None:
        duration = TOUR_DURATION_S if schedule == TOUR_SCHEDULE else DEFAULT_DURATION_S
    if duration <= 0:
        raise RunFailed("--duration must be > 0")
    return with_turn_rate(schedule, getattr(args, "turn_rate", None)), duration


def with_turn_rate(schedule, turn_rate):
    """The schedule with a turn rate held from t = 0: joined to its entry at 0, or a new entry
    before its first; alone, a schedule of its own beside --gait. None: unchanged."""
    if turn_rate is None:
        return schedule
    if not math.isfinite(turn_rate):
        raise RunFailed("--turn-rate must be a finite number of rad/s")
    item = f"turn={turn_rate!r}"
    if not schedule:
        return f"0:{item}"
    first, sep, rest = schedule.partition(",")
    try:
        at_zero = float(first.split(":", 1)[0]) == 0.0
    except ValueError:
        at_zero = False  # the controller names the bad entry
    if not at_zero:
        return f"0:{item},{schedule}"
    if any(word in first for word in ("turn=", "heading=", "straight")):
        raise RunFailed(f"--turn-rate and the schedule's first entry '{first}' both steer")
    return f"{first}:{item}{sep}{rest}"


def main(args) -> int:
    if args.netns is None and args.lcm_url is None:
        if netns.can_make_namespace():
            return run_in_private_namespace()
        if not netns.has_multicast_route():
            say(netns.NO_ROUTE_HELP)
            return 1
        args.lcm_url = netns.host_private_url()
    if args.lcm_url is None:
        args.lcm_url = netns.PRIVATE_URL
    try:
        return Run(args).execute()
    except RunFailed as err:
        say(f"error: {err}")
        return 1


def run_in_private_namespace() -> int:
    """Re-runs this command inside a network namespace made for it."""
    name = netns.unique_name("hexapod-run")
    try:
        netns.create(name)
    except RuntimeError as err:
        say(f"could not make a private network namespace: {err}")
        return 1
    try:
        cmd = ["ip", "netns", "exec", name, sys.executable, "-m", "hexapod_tools", "run",
               *sys.argv[2:], "--netns", name]
        child = subprocess.Popen(cmd)
        while True:
            try:
                return child.wait()
            except KeyboardInterrupt:
                child.send_signal(signal.SIGINT)
    finally:
        netns.delete(name)


class Process:
    def __init__(self, name, cmd, out_dir):
        self.name = name
        self.cmd = [str(c) for c in cmd]
        self.log_path = out_dir / f"{name}.log"
        self.log = open(self.log_path, "w")
        self.proc = subprocess.Popen(self.cmd, stdout=self.log, stderr=subprocess.STDOUT,
                                     start_new_session=True)

        self.peak_rss_kb = None  # wait4's ru_maxrss, includes the forked Python
        self.peak_hwm_kb = None  # the process's own peak, from /proc (VmHWM)
        self.rss_samples = []  # (seconds since start, resident kB)
        self.started = time.monotonic()

    def poll(self):
        """Reaps the process with wait4, which also gives its peak resident memory."""
        if self.proc.returncode is None:
            pid, status, usage = os.wait4(self.proc.pid, os.WNOHANG)
            if pid == self.proc.pid:
                self.proc.returncode = os.waitstatus_to_exitcode(status)
                self.peak_rss_kb = usage.ru_maxrss
        return self.proc.returncode

    def sample_rss(self):
        """Resident memory now, and the process's own peak (VmHWM). wait4's
        ru_maxrss would also count the forked Python before exec (~15 MB)."""
        try:
            for line in open(f"/proc/{self.proc.pid}/status"):
                if line.startswith("VmRSS:"):
                    self.rss_samples.append((round(time.monotonic() - self.started, 2), int(line.split()[1])))
                elif line.startswith("VmHWM:"):
                    self.peak_hwm_kb = max(self.peak_hwm_kb or 0, int(line.split()[1]))
        except OSError:
            pass

    def stop(self, sig=signal.SIGTERM, timeout=10.0):
        if self.poll() is None:
            self.proc.send_signal(sig)
            deadline = time.monotonic() + timeout
            while self.poll() is None:
                if time.monotonic() > deadline:
                    self.proc.kill()
                    deadline = time.monotonic() + timeout
                time.sleep(0.01)
        self.log.close()
        return self.proc.returncode

    def describe_exit(self):
        code = self.proc.returncode
        if code is None:
            return "still running"
        if code < 0:
            return f"killed by {signal.Signals(-code).name}"
        return f"exit code {code}"

    def sent_counts(self):
        """The 'sent CHANNEL=N ...' line a process prints when it ends cleanly."""
        text = self.log_path.read_text(errors="replace")
        counts = {}
        for line in text.splitlines():
            if re.match(rf"^{self.name}: sent ", line):
                counts.update({k: int(v) for k, v in re.findall(r"(HEXAPOD_[A-Z0-9_]+)=(\d+)", line)})
        return counts

    def tail(self, lines=5):
        text = self.log_path.read_text(errors="replace").strip().splitlines()
        return "\n".join("    " + line for line in text[-lines:])


class Progress:
    """Follows HEXAPOD_STATE to print where the robot is, every couple of seconds."""

    def __init__(self, url, quiet):
        import lcm
        paths.use_generated_types()
        import hexapod
        self.lcm = lcm.LCM(url)
        self.robot_state_t = hexapod.robot_state_t
        self.latest = None
        self.quiet = quiet
        # Decoding every state in Python takes CPU from the processes on a
        # 2-core machine; a quiet run only publishes its marks.
        if not quiet:
            self.lcm.subscribe(constants.STATE, self.on_state)
        self.stop_flag = False
        self.thread = None
        if not quiet:
            self.thread = threading.Thread(target=self.loop, daemon=True)
            self.thread.start()

    def on_state(self, channel, data):
        try:
            self.latest = self.robot_state_t.decode(data)
        except ValueError:
            pass

    def loop(self):
        while not self.stop_flag:
            self.lcm.handle_timeout(100)

    def line(self, duration):
        s = self.latest
        if s is None:
            return "waiting for the first HEXAPOD_STATE"
        return (f"t = {s.t:6.2f} / {duration:g} s   x = {s.body_pos[0]:+.3f} m   "
                f"height = {s.body_pos[2]:.3f} m   feet down = {sum(bool(c) for c in s.contact)}")

    def publish_mark(self, text):
        self.lcm.publish(MARK_CHANNEL, text.encode())

    def close(self):
        self.stop_flag = True
        if self.thread is not None:
            self.thread.join(timeout=1.0)


def log_contains(path: Path, needle: bytes) -> bool:
    try:
        with open(path, "rb") as f:
            return needle in f.read()
    except FileNotFoundError:
        return False


class Run:
    def __init__(self, args):
        self.args = args
        self.schedule, self.duration = plan(args)
        stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
        self.out = args.out or (paths.ROOT / "runs" / f"{stamp}-{args.mode}")
        self.out.mkdir(parents=True, exist_ok=True)
        self.log_path = self.out / LOG_NAME
        if self.log_path.exists():
            self.log_path.unlink()
        self.processes = {}
        self.controller_options = []
        self.builds = {}
        self.cpus = None  # lock-step: (the simulator's and the controller's CPU, the logger's)
        self.mark_id = f"{os.getpid()}-{time.time_ns()}"

    def execute(self) -> int:
        args = self.args
        if not args.config.exists():
            raise RunFailed(f"config file not found: {args.config}")
        shutil.copyfile(args.config, self.out / "config.yaml")
        simulator = paths.executable("hexapod-simulator")
        controller = paths.executable("hexapod-controller")
        # Asked before the run, so the record is of the binaries that ran.
        self.builds = {"controller": build_info(controller), "simulator": build_info(simulator)}
        url = args.lcm_url
        where = f"network namespace {args.netns}" if args.netns else "this host"
        what = f"schedule {self.schedule}" if self.schedule else f"gait {args.gait}"
        say(f"{args.mode}, {self.duration:g} s, {what}, LCM {url} ({where})")
        say(f"run directory {self.out}")

        self.cpus = lockstep_cpus(os.sched_getaffinity(0), device_interrupts_per_cpu()) if args.mode == "lockstep" else None
        if self.cpus:
            say(f"CPUs: simulator and controller {self.cpus[0]}, logger {self.cpus[1]}")
        progress = Progress(url, args.quiet)
        failed = []
        try:
            self.start_logger(url, progress)
            common = ["--mode", args.mode, "--lcm-url", url, "--config", self.out / "config.yaml"]
            # Real time: the processes ask for their own priorities.
            prefix = LOCKSTEP_PREFIX if args.mode == "lockstep" else []
            sim_cpu = ctl_cpu = self.cpus[0] if self.cpus else None
            self.processes["simulator"] = Process(
                "simulator", [*pin_prefix(sim_cpu), *prefix, simulator, *common, "--duration", self.duration, *self.fault_options()],
                self.out)
            # With --gait, a schedule is the --turn-rate's alone (with_turn_rate).
            options = (["--gait", args.gait] if args.gait else []) + (["--schedule", self.schedule] if self.schedule else [])
            if args.period:
                options += ["--period", str(args.period)]
            if args.gait_library:
                options += ["--gait-library", str(args.gait_library)]
            self.controller_options = options
            ctl = [*pin_prefix(ctl_cpu), *prefix, controller, *common, *options]
            if args.mode == "realtime":
                ctl += ["--duration", self.duration]
            if args.controller_netns:
                ctl = ["ip", "netns", "exec", args.controller_netns, *ctl]
            self.processes["controller"] = Process("controller", ctl, self.out)
            failed = self.supervise(progress)
        except KeyboardInterrupt:
            say("interrupted: stopping every process")
            failed = ["interrupted"]
        finally:
            self.stop_all(progress, failed)
            progress.close()
        return self.check_and_summarise(failed)

    def fault_options(self):
        if not self.args.drop_targets:
            return []
        return ["--drop-targets", self.args.drop_targets, "--drop-seed", self.args.drop_seed]

    def start_logger(self, url, progress):
        prefix = LOCKSTEP_LOGGER_PREFIX if self.args.mode == "lockstep" else LOGGER_PREFIX
        if self.cpus:
            prefix = [*pin_prefix(self.cpus[1]), *prefix]
        queue = logger_queue_prefix()
        if not queue:
            say("logger: LCM's receive queue of 30 messages (no deep queue: "
                f"{paths.build_dir() / 'lib' / 'liblcm_logger_queue.so'} is missing or HEXAPOD_LOGGER_QUEUE=0)")
        prefix = [*prefix, *queue]
        logger = Process("logger", [*prefix, "lcm-logger", "--lcm-url", url, "-f", self.log_path], self.out)
        self.processes["logger"] = logger
        deadline = time.monotonic() + 15.0
        mark = f"start {self.mark_id}"
        while not log_contains(self.log_path, mark.encode()):
            if logger.poll() is not None:
                raise RunFailed(f"lcm-logger ended at start ({logger.describe_exit()}):\n{logger.tail()}")
            if time.monotonic() > deadline:
                raise RunFailed("lcm-logger did not record a probe message within 15 s")
            progress.publish_mark(mark)
            time.sleep(0.05)
        self.udp_at_start = udp_counters(logger.proc.pid)
        say("logger ready")

    def supervise(self, progress):
        sim, ctl = self.processes["simulator"], self.processes["controller"]
        started = time.monotonic()
        last_print = last_sample = 0.0
        # Real time runs at 1x; lock-step far faster, so its limit is generous.
        limit = self.duration * (1.5 if self.args.mode == "realtime" else 10.0) + 30.0
        while True:
            now = time.monotonic()
            if now - last_print >= 2.0:
                if not self.args.quiet:
                    say(progress.line(self.duration))
                last_print = now
            # Every pass (20 Hz): a lock-step run can be over in half a second,
            # and the peak (VmHWM) can only be read while the process lives.
            if now - last_sample >= 0.05:
                sim.sample_rss()
                ctl.sample_rss()
                last_sample = now
            sim_code, ctl_code = sim.poll(), ctl.poll()
            if ctl_code not in (None, 0):
                return [f"controller failed ({ctl.describe_exit()})"]
            if sim_code not in (None, 0):
                return [f"simulator failed ({sim.describe_exit()})"]
            # Lock-step ends with the simulator; the controller is then told to stop.
            if sim_code == 0 and (self.args.mode == "lockstep" or ctl_code == 0):
                return []
            if ctl_code == 0 and self.args.mode == "lockstep":
                return ["the controller stopped before the simulator"]
            if now - started > limit:
                return [f"the run did not finish within {limit:.0f} s"]
            time.sleep(0.05)

    def stop_all(self, progress, failed):
        sim = self.processes.get("simulator")
        ctl = self.processes.get("controller")
        for proc in (ctl, sim):
            if proc is None:
                continue
            code = proc.stop(signal.SIGTERM)
            if code not in (0, None) and not any(proc.name in f for f in failed):
                failed.append(f"{proc.name} failed ({proc.describe_exit()})")
        logger = self.processes.get("logger")
        if logger is None:
            return
        # Everything before the end mark is on disk once the mark is.
        mark = f"end {self.mark_id}"
        deadline = time.monotonic() + 10.0
        while logger.poll() is None and not log_contains(self.log_path, mark.encode()):
            if time.monotonic() > deadline:
                failed.append("lcm-logger did not record the end mark")
                break
            progress.publish_mark(mark)
            time.sleep(0.1)
        self.udp_at_end = udp_counters(logger.proc.pid)
        logger.stop(signal.SIGINT)

    def check_and_summarise(self, failed) -> int:
        from . import logread, metrics
        for name, proc in self.processes.items():
            if name != "logger" and proc.proc.returncode not in (0, None):
                say(f"{name}: {proc.describe_exit()}; its last lines:\n{proc.tail()}")
        if not self.log_path.exists():
            say("error: no log was written")
            say(f"log: {self.log_path}")
            return 1
        data = logread.read_log(self.log_path, progress=False)
        losses = []
        if data.partial:
            losses.append(f"the log is partial: {data.error}")
        for channel, gaps in logread.seq_gaps(data).items():
            for after, nxt in gaps:
                losses.append(f"{channel}: seq {after} is followed by {nxt} ({nxt - after - 1} missing)")
        counts = logread.channel_counts(data)
        for name, channels in CHANNELS_BY_PROCESS.items():
            proc = self.processes.get(name)
            sent = proc.sent_counts() if proc else {}
            for channel in channels:
                logged = counts.get(channel, {})
                if logged.get("count", 0) and logged.get("first") != 0:
                    losses.append(f"{channel}: the log starts at seq {logged['first']}, not 0")
                if channel in sent:
                    if sent[channel] != logged.get("count", 0):
                        losses.append(f"{channel}: {name} sent {sent[channel]}, the log holds {logged.get('count', 0)}")
                elif proc is not None and proc.proc.returncode == 0:
                    losses.append(f"{channel}: {name} did not report how many it sent")
        start, end = getattr(self, "udp_at_start", {}), getattr(self, "udp_at_end", {})
        udp = {k: end[k] - start[k] for k in ("RcvbufErrors", "InErrors") if k in start and k in end}
        if losses and udp:
            # Namespace-wide: every receiver of the run's URL (the run's own progress listener too).
            losses.append(f"kernel: {udp.get('RcvbufErrors', 0)} datagrams dropped at a full receive buffer, "
                          f"{udp.get('InErrors', 0)} receive errors in all, in the run's network namespace")
        summary = self.summary(data, metrics, counts, losses, failed)
        summary["udp_receive_errors"] = udp or None
        (self.out / "run.json").write_text(json.dumps(summary, indent=2, sort_keys=True) + "\n")
        self.print_summary(summary)
        print(f"log: {self.log_path}")
        return 1 if failed or losses or summary["check_failures"] else 0

    def behaviour_checks(self, data):
        """(falls, targets, warnings, failures): whether the robot fell and whether the simulator
        followed the controller, from the simulator's end-of-run lines and the log's last
        HEXAPOD_SIM_STATS (its counts since start)."""
        sim = self.processes.get("simulator")
        text = sim.log_path.read_text(errors="replace") if sim else ""
        falls = parse_fall_line(text)
        warnings, failures = [], []
        if sim and falls is None:
            warnings.append("the simulator did not report its ground contacts and holds (no end-of-run line): "
                            "falls and holds are not checked")
        verdict = fall_verdict(falls)
        if verdict:
            failures.append(verdict)
        stats = data.channels.get(constants.SIM_STATS)
        if stats is not None and stats.count:
            accepted, rejected = int(stats.messages_received[-1]), int(stats.rejected_messages[-1])
        else:
            m = None
            for line in text.splitlines():
                m = TARGETS_LINE.search(line) or m
            accepted, rejected = (int(m["accepted"]), int(m["rejected"])) if m else (0, 0)
        held = falls["held_steps"] if falls else None
        steps = falls["steps"] if falls else None
        targets, w, f = target_verdicts(accepted, rejected, held, steps)
        return falls, targets, warnings + w, failures + f

    def summary(self, data, metrics, counts, losses, failed):
        import yaml
        config = yaml.safe_load((self.out / "config.yaml").read_text())
        m = metrics.gait_metrics(data, config)
        falls, targets, warnings, check_failures = self.behaviour_checks(data)
        return {
            "mode": self.args.mode,
            "duration_s": self.duration,
            "schedule": self.schedule,
            "gait": self.args.gait,
            "lcm_url": self.args.lcm_url,
            "metrics": m,
            "messages": counts,
            "losses": losses,
            "failures": failed,
            # The body or leg links on the ground (the simulator's counts), and the targets it
            # refused or held; check_failures make the run fail, warnings do not.
            "falls": falls,
            "targets": targets,
            "warnings": warnings,
            "check_failures": check_failures,
            # What replay --check needs to re-run the controller as it ran here.
            "controller_options": self.controller_options,
            # replay --check compares the controller's with its own: the replay rule depends on it.
            "build": self.builds,
            "processes": {
                name: {"exit": p.describe_exit(), "peak_rss_kb": p.peak_hwm_kb, "ru_maxrss_kb": p.peak_rss_kb,
                       "rss_samples_kb": p.rss_samples}
                for name, p in self.processes.items()
            },
        }

    def print_summary(self, s):
        m = s["metrics"]
        say("summary:")
        print(f"  distance      {m.get('distance_m', float('nan')):.3f} m")
        print(f"  mean speed    {m.get('forward_speed_m_s', float('nan')):.3f} m/s")
        gaits = ", ".join(seg.get("gait", "?") for seg in m.get("segments", [])) or "none"
        print(f"  gaits         {gaits}")
        total = sum(c.get("count", 0) for c in s["messages"].values())
        print(f"  messages      {total} logged on {len(s['messages'])} channels")
        rss = ", ".join(f"{n} {p['peak_rss_kb'] / 1024:.1f} MB" for n, p in s["processes"].items()
                        if p["peak_rss_kb"] and n != "logger")
        if rss:
            print(f"  peak memory   {rss}")
        if s["losses"]:
            print(f"  losses        {len(s['losses'])}:")
            for loss in s["losses"]:
                print(f"    {loss}")
        else:
            print("  losses        none: every message sent is in the log")
        falls = s.get("falls")
        if falls:
            print(f"  ground        body and leg links on the ground in {falls['link_contact_steps']} of "
                  f"{falls['steps']} physics steps; the body's lowest point z = {falls['body_lowest_z_m']:.4f} m")
        for warning in s.get("warnings", []):
            print(f"  WARNING       {warning}")
        for failure in s["failures"] + s.get("check_failures", []):
            print(f"  FAILED        {failure}")
