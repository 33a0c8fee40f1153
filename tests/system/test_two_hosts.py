"""Two hosts: the controller in one network namespace, the simulator and the
logger in another, joined by a veth pair, over LCM multicast with ttl=1 — the
way a user puts the controller on the robot's computer and keeps the simulator
and the tools on a desk machine."""
import contextlib
import os
import subprocess
import tempfile
from pathlib import Path

import pytest

from system_support import OUT, ROOT, run_command, run_summary

from hexapod_tools import constants, netns

URL = "udpm://239.255.76.67:7667?ttl=1&recv_buf_size=2097152"
DESK_ADDR, ROBOT_ADDR = "10.213.7.1/24", "10.213.7.2/24"


def sh(*cmd):
    subprocess.run(cmd, check=True, capture_output=True, text=True)


@contextlib.contextmanager
def named_hosts():
    """Root: two named namespaces; run.py enters the robot's with `ip netns exec`."""
    desk, robot = netns.unique_name("hexapod-desk"), netns.unique_name("hexapod-robot")
    veth_desk, veth_robot = f"vd{os.getpid() % 100000}", f"vr{os.getpid() % 100000}"
    try:
        sh("ip", "netns", "add", desk)
        sh("ip", "netns", "add", robot)
        sh("ip", "link", "add", veth_desk, "netns", desk, "type", "veth", "peer", "name", veth_robot,
           "netns", robot)
        # Addresses exist only inside these two namespaces: nothing leaves the machine.
        for ns, dev, addr in ((desk, veth_desk, DESK_ADDR), (robot, veth_robot, ROBOT_ADDR)):
            sh("ip", "-n", ns, "link", "set", "lo", "up")
            sh("ip", "-n", ns, "addr", "add", addr, "dev", dev)
            sh("ip", "-n", ns, "link", "set", dev, "up", "multicast", "on")
            sh("ip", "-n", ns, "route", "add", "224.0.0.0/4", "dev", dev)
        yield ["ip", "netns", "exec", desk], robot, {}
    finally:
        netns.delete(desk)
        netns.delete(robot)


# The desk's holder makes the robot's namespaces, waits until they exist, joins
# the two network namespaces by a veth pair and prints the robot holder's pid.
# The robot gets a user namespace of its own, nested in the desk's: run.py,
# inside the desk's without any capability, may enter it as its owner (the same
# uid, one level up), where it could not enter a sibling in its own user
# namespace; the desk's holder, with its capabilities, configures both.
TWO_HOSTS_SCRIPT = f"""
set -e
ip link set lo up
unshare --user --map-current-user --net sh -c 'exec sleep infinity' &
robot=$!
trap 'kill $robot' EXIT
while [ "$(readlink /proc/$robot/ns/net)" = "$(readlink /proc/self/ns/net)" ]; do sleep 0.01; done
ip link add vd type veth peer name vr netns $robot
ip addr add {DESK_ADDR} dev vd
ip link set vd up multicast on
ip route add 224.0.0.0/4 dev vd
nsenter --target=$robot --net sh -c 'ip link set lo up && ip addr add {ROBOT_ADDR} dev vr &&
  ip link set vr up multicast on && ip route add 224.0.0.0/4 dev vr'
echo ready $robot
read _ || true
"""

# run.py starts the controller with `ip netns exec NAME` (its --controller-netns),
# and a rootless namespace has no name to enter it by. For that one call this
# stand-in for `ip`, first on run.py's PATH, enters the robot's namespace by its
# holder's pid instead; any other use of `ip` is an error, so that it can stand
# in for nothing else.
IP_STAND_IN = """#!/bin/sh
if [ "$1" = netns ] && [ "$2" = exec ] && [ "$3" = "{name}" ]; then
  shift 3
  exec {enter} "$@"
fi
echo "test_two_hosts: the stand-in for ip only enters {name}, not: ip $*" >&2
exit 2
"""


@contextlib.contextmanager
def rootless_hosts():
    """Without root: both namespaces in one user namespace (netns.RootlessNamespace)."""
    with netns.RootlessNamespace("hexapod-desk", script=TWO_HOSTS_SCRIPT) as desk, \
            tempfile.TemporaryDirectory(prefix="hexapod-two-hosts-") as bin_dir:
        robot_pid = int(desk.ready_words[0])
        robot = netns.unique_name("hexapod-robot")
        ip = Path(bin_dir) / "ip"
        ip.write_text(IP_STAND_IN.format(name=robot, enter=" ".join(netns.enter_prefix(robot_pid))))
        ip.chmod(0o755)
        yield desk.prefix, robot, {"PATH": f"{bin_dir}:{os.environ['PATH']}"}


@pytest.fixture
def two_hosts():
    """(command prefix for the desk, the robot's name for --controller-netns, environment)."""
    if netns.can_make_namespace():
        with named_hosts() as hosts:
            yield hosts
        return
    reason = netns.namespace_unavailable()
    if reason:
        pytest.skip(reason)
    with rootless_hosts() as hosts:
        yield hosts


def test_controller_on_another_host_walks_the_robot_with_a_complete_log(two_hosts):
    desk, robot, extra_env = two_hosts
    out = OUT / "two_hosts"
    env = dict(os.environ, PYTHONPATH=str(ROOT / "tools"), **extra_env)
    cmd = [*desk, *run_command(out, "--mode", "lockstep", "--gait", "tripod", "--duration", 10,
                               "--lcm-url", URL, "--controller-netns", robot, "--quiet")]
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=env)
    assert result.returncode == 0, result.stdout + result.stderr
    summary = run_summary(out)
    assert summary["losses"] == []
    assert summary["messages"][constants.JOINT_TARGETS]["count"] >= 1000  # they crossed the veth
    assert summary["metrics"]["forward_speed_m_s"] > 0.05
