"""`tools/hexapod run`: logger, then simulator, then controller, on one LCM URL.

The run's directory holds the LCM log, a copy of the config used and every
process's output. After the run, the log is checked for every message sent on
every channel (no seq gaps, and as many messages as each process says it sent).
"""
import argparse
import json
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

from . import netns, paths

describe = "Start the logger, the simulator and the controller on one LCM URL; log and check the run."

TOUR_SCHEDULE = "0:tripod,8:ripple,16:wave,24:tripod"
TOUR_DURATION_S = 30.0
DEFAULT_DURATION_S = 10.0
MARK_CHANNEL = "HEXAPOD_RUN_MARK"
LOG_NAME = "hexapod.lcmlog"
# lcm-logger 1.3.1 keeps LCM's default subscription queue of 30 messages: when
# its thread is kept off the CPU for a few milliseconds while a lock-step run
# streams thousands of messages a second, the queue overflows and messages are
# dropped inside the logger (the kernel's UDP counters show no loss). Real-time
# priority for the logger keeps it ahead of the burst; without root the
# completeness check below still catches any loss.
_CAN_CHRT = os.geteuid() == 0 and shutil.which("chrt") is not None
LOGGER_PREFIX = ["chrt", "-f", "20"] if _CAN_CHRT else []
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
    LOCKSTEP_PREFIX = ["chrt", "-f", "30"]
elif shutil.which("chrt") is not None:
    LOCKSTEP_PREFIX = ["chrt", "--idle", "0"]
else:
    LOCKSTEP_PREFIX = []
LOCKSTEP_LOGGER_PREFIX = ["chrt", "-f", "31"] if _CAN_CHRT else []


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
    """(the simulator's CPU, the CPU for the controller and the logger), or
    None with fewer than two CPUs. The simulator's physics is most of a tick,
    so it gets the CPU that serves the fewest device interrupts to itself; the
    controller and the logger, which only wake for messages, share another.
    (Lock-step tripod, 20 s: 31x unpinned, 41x so; logger on the simulator's
    CPU 39x.)"""
    allowed = sorted(allowed)
    if len(allowed) < 2:
        return None
    by_quiet = sorted(allowed, key=lambda cpu: (irqs.get(cpu, 0), cpu))
    return by_quiet[0], by_quiet[1]


def pin_prefix(cpu):
    return ["taskset", "-c", str(cpu)] if cpu is not None and shutil.which("taskset") else []
CHANNELS_BY_PROCESS = {
    "simulator": ["HEXAPOD_STATE", "HEXAPOD_SIM_STATS"],
    "controller": ["HEXAPOD_JOINT_TARGETS", "HEXAPOD_CPG", "HEXAPOD_CONTROLLER_STATS"],
}


def add_arguments(parser):
    parser.add_argument("--gait", choices=["tripod", "ripple", "wave", "stand"],
                        help="walk one gait (default: a tour of all three with transitions)")
    parser.add_argument("--schedule", help='gait changes in simulated time, e.g. "0:tripod,10:ripple,20:wave"')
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
    return schedule, duration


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
                counts.update({k: int(v) for k, v in re.findall(r"(HEXAPOD_[A-Z_]+)=(\d+)", line)})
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
            self.lcm.subscribe("HEXAPOD_STATE", self.on_state)
        self.stop_flag = False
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
        self.cpus = None  # lock-step: (the simulator's CPU, the controller's and the logger's)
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
            say(f"CPUs: simulator {self.cpus[0]}, controller and logger {self.cpus[1]}")
        progress = Progress(url, args.quiet)
        failed = []
        try:
            self.start_logger(url, progress)
            common = ["--mode", args.mode, "--lcm-url", url, "--config", self.out / "config.yaml"]
            # Real time: the processes ask for their own priorities.
            prefix = LOCKSTEP_PREFIX if args.mode == "lockstep" else []
            sim_cpu, ctl_cpu = self.cpus or (None, None)
            self.processes["simulator"] = Process(
                "simulator", [*pin_prefix(sim_cpu), *prefix, simulator, *common, "--duration", self.duration, *self.fault_options()],
                self.out)
            options = ["--schedule", self.schedule] if self.schedule else ["--gait", args.gait]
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
        summary = self.summary(data, metrics, counts, losses, failed)
        (self.out / "run.json").write_text(json.dumps(summary, indent=2, sort_keys=True) + "\n")
        self.print_summary(summary)
        print(f"log: {self.log_path}")
        return 1 if failed or losses else 0

    def summary(self, data, metrics, counts, losses, failed):
        import yaml
        config = yaml.safe_load((self.out / "config.yaml").read_text())
        m = metrics.gait_metrics(data, config)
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
        for failure in s["failures"]:
            print(f"  FAILED        {failure}")
