"""Private LCM networks for runs and tests.

LCM's UDP multicast needs a multicast route. A run that makes its own network
namespace gets a loopback with such a route and nothing else: no packet can
leave it, and runs at the same time cannot hear each other.

Two ways to make one:
- as root, a named namespace (`ip netns add`), entered with `ip netns exec`;
- without root, where the kernel allows unprivileged user namespaces, a
  rootless one: a holder process made by `unshare --user --net` keeps it alive
  and the processes of a run enter it with `nsenter`. There is no name to
  enter it by, so every process must be started through `Namespace.cmd()`.
"""
import contextlib
import functools
import os
import random
import shutil
import subprocess

DEFAULT_GROUP = "239.255.76.67"
# A receive buffer of 2 MB holds most of a second of a 1 kHz run's traffic, so
# a subscriber (the logger above all) that is kept off the CPU for a moment
# does not lose messages. The kernel caps it at net.core.rmem_max.
RECV_BUF = "recv_buf_size=2097152"
PRIVATE_URL = f"udpm://{DEFAULT_GROUP}:7667?ttl=0&{RECV_BUF}"


def is_root() -> bool:
    """Root of the machine, not only of a user namespace: a user namespace's
    mapped root can make neither a named namespace (/run/netns is the host's)
    nor SCHED_FIFO threads, nor become another user."""
    if os.geteuid() != 0:
        return False
    try:
        uid_map = open("/proc/self/uid_map").read().split()
    except OSError:
        return True
    # The initial user namespace maps every uid to itself.
    return uid_map[:3] == ["0", "0", "4294967295"]


def can_make_namespace() -> bool:
    """Whether a named namespace can be made (`create`, `ip netns exec`)."""
    return is_root() and shutil.which("ip") is not None


def create(name: str) -> None:
    """Creates namespace `name` with a multicast-capable loopback."""
    steps = [
        ["ip", "netns", "add", name],
        ["ip", "-n", name, "link", "set", "lo", "up"],
        ["ip", "-n", name, "link", "set", "lo", "multicast", "on"],
        ["ip", "-n", name, "route", "add", "224.0.0.0/4", "dev", "lo"],
    ]
    for step in steps:
        result = subprocess.run(step, capture_output=True, text=True)
        if result.returncode != 0:
            delete(name)
            raise RuntimeError(f"{' '.join(step)} failed: {result.stderr.strip()}")


def delete(name: str) -> None:
    subprocess.run(["ip", "netns", "delete", name], capture_output=True)


class Namespace:
    """A private network namespace with a multicast-capable loopback.
    `cmd(*args)` is the command that runs args inside it; like `ip netns exec`,
    `nsenter` execs the program, so a Popen's pid is the program's own. Use it
    as a context manager, or call delete()."""

    name: str
    prefix: list

    def cmd(self, *args) -> list:
        return [*self.prefix, *map(str, args)]

    def delete(self) -> None:
        raise NotImplementedError

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.delete()


class NamedNamespace(Namespace):
    """Root's way: `ip netns add NAME`."""

    def __init__(self, prefix: str = "hexapod"):
        self.name = unique_name(prefix)
        create(self.name)
        self.prefix = ["ip", "netns", "exec", self.name]

    def delete(self) -> None:
        delete(self.name)


# Runs in the new namespaces as the holder. `--keep-caps` gives it the
# capabilities it has there (CAP_NET_ADMIN for `ip`), and it then waits on its
# stdin: when the Python process that made it ends, however it ends, the pipe
# closes and the holder goes, so no namespace outlives its test.
_HOLDER_SCRIPT = ("ip link set lo up && ip link set lo multicast on && "
                  "ip route add 224.0.0.0/4 dev lo && echo ready && read _")


class RootlessNamespace(Namespace):
    """Without root: `unshare --user --net` makes a user namespace that maps
    the caller to itself (so the processes inside see their own uid, not a
    mapped root, and take the unprivileged paths) and a network namespace owned
    by it. Entering needs the holder's pid; `--preserve-credentials` keeps the
    caller's uid and groups, and exec drops the namespace's capabilities."""

    def __init__(self, prefix: str = "hexapod", script: str = _HOLDER_SCRIPT):
        """`script` (sh) sets the namespace up, prints a line starting with
        "ready" and then reads its stdin; the rest of that line is kept in
        `ready_words` (a script that makes more namespaces names their holders)."""
        self.name = unique_name(prefix)
        self.holder = subprocess.Popen(
            ["unshare", "--user", "--map-current-user", "--keep-caps", "--net", "sh", "-c", script],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        words = self.holder.stdout.readline().split()
        if words[:1] != ["ready"]:
            self.holder.stdin.close()
            error = self.holder.stderr.read().strip()
            self.holder.wait()
            raise RuntimeError(f"a rootless network namespace (unshare --user --net) failed: "
                               f"{error or f'exit code {self.holder.returncode}'}")
        self.ready_words = words[1:]
        self.holder.stdout.close()
        self.holder.stderr.close()
        self.prefix = enter_prefix(self.holder.pid)

    def delete(self) -> None:
        # Processes still inside keep the namespace until they end, as with
        # `ip netns delete`.
        if self.holder.poll() is None:
            self.holder.stdin.close()
            try:
                self.holder.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.holder.kill()
                self.holder.wait()


def enter_prefix(pid: int) -> list:
    """The command prefix that enters the user and network namespaces of `pid`
    (a rootless namespace's holder, or a process it started in another one)."""
    return ["nsenter", f"--target={pid}", "--user", "--net", "--preserve-credentials", "--"]


@functools.lru_cache(maxsize=None)
def rootless_unavailable() -> str:
    """Why a rootless namespace cannot be made here, or "" if it can. Tried
    once, for real: the sysctls say little on kernels with other limits
    (AppArmor's restrict_unprivileged_userns, seccomp in a container)."""
    missing = [tool for tool in ("unshare", "nsenter", "ip") if shutil.which(tool) is None]
    if missing:
        return f"{', '.join(missing)} not installed"
    for path, what in (("/proc/sys/kernel/unprivileged_userns_clone", "kernel.unprivileged_userns_clone"),
                       ("/proc/sys/user/max_user_namespaces", "user.max_user_namespaces")):
        try:
            if open(path).read().strip() == "0":
                return f"unprivileged user namespaces are disabled ({what} = 0)"
        except OSError:
            pass
    try:
        RootlessNamespace("hexapod-probe").delete()
    except (OSError, RuntimeError) as err:
        return str(err)
    return ""


def namespace_unavailable() -> str:
    """"" if `namespace()` can make a namespace here, else why not, as a skip reason."""
    if can_make_namespace():
        return ""
    if is_root():
        return "needs `ip` (iproute2) to make a network namespace"
    reason = rootless_unavailable()
    if not reason:
        return ""
    return f"needs root, or unprivileged user namespaces, to make a network namespace: {reason}"


def namespace(prefix: str = "hexapod") -> Namespace:
    """A new private namespace: a named one as root, else a rootless one.
    Raises RuntimeError when neither can be made (see namespace_unavailable)."""
    if can_make_namespace():
        return NamedNamespace(prefix)
    reason = namespace_unavailable()
    if reason:
        raise RuntimeError(reason)
    return RootlessNamespace(prefix)


@contextlib.contextmanager
def private_network(prefix: str = "hexapod"):
    """Yields (command prefix, LCM URL) for processes that must hear only each
    other: a namespace of their own where that can be made (as root, or
    rootless), else a random host port with ttl=0. The namespace is deleted on
    exit."""
    if namespace_unavailable():
        yield [], host_private_url()
        return
    with namespace(prefix) as ns:
        yield ns.prefix, PRIVATE_URL


def unique_name(prefix: str = "hexapod") -> str:
    return f"{prefix}-{os.getpid()}-{random.randrange(1 << 30):x}"


def has_multicast_route(group: str = DEFAULT_GROUP) -> bool:
    if shutil.which("ip") is None:
        return False
    result = subprocess.run(["ip", "route", "get", group], capture_output=True, text=True)
    return result.returncode == 0


def host_private_url() -> str:
    """A URL on the host that no other run is likely to share: a random port, ttl=0."""
    return f"udpm://{DEFAULT_GROUP}:{random.randrange(7700, 7999)}?ttl=0&{RECV_BUF}"


NO_ROUTE_HELP = (
    "LCM multicast needs a route and this run cannot make a private network namespace "
    "(that needs root). Either run as root, or add a loopback multicast route once:\n"
    "  sudo ip link set lo multicast on && sudo ip route add 224.0.0.0/4 dev lo\n"
    "or pass --lcm-url with a URL that works here."
)
