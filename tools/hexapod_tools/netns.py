"""Private LCM networks for runs and tests.

LCM's UDP multicast needs a multicast route. A run that makes its own network
namespace (root only) gets a loopback with such a route and nothing else: no
packet can leave it, and runs at the same time cannot hear each other.
"""
import contextlib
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


def can_make_namespace() -> bool:
    return os.geteuid() == 0 and shutil.which("ip") is not None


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


@contextlib.contextmanager
def private_network(prefix: str = "hexapod"):
    """Yields (command prefix, LCM URL) for processes that must hear only each
    other: a namespace of their own where that can be made (root), else a
    random host port with ttl=0. The namespace is deleted on exit."""
    if not can_make_namespace():
        yield [], host_private_url()
        return
    name = unique_name(prefix)
    create(name)
    try:
        yield ["ip", "netns", "exec", name], PRIVATE_URL
    finally:
        delete(name)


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
