"""Two hosts: the controller in one network namespace, the simulator and the
logger in another, joined by a veth pair, over LCM multicast with ttl=1 — the
way a user puts the controller on the robot's computer and keeps the simulator
and the tools on a desk machine."""
import os
import subprocess
import sys

import pytest

from system_support import OUT, ROOT, run_command, run_summary

from hexapod_tools import netns

URL = "udpm://239.255.76.67:7667?ttl=1&recv_buf_size=2097152"


def sh(*cmd):
    subprocess.run(cmd, check=True, capture_output=True, text=True)


@pytest.fixture
def two_hosts():
    if not netns.can_make_namespace():
        pytest.skip("needs root to make network namespaces")
    desk, robot = netns.unique_name("hexapod-desk"), netns.unique_name("hexapod-robot")
    veth_desk, veth_robot = f"vd{os.getpid() % 100000}", f"vr{os.getpid() % 100000}"
    try:
        sh("ip", "netns", "add", desk)
        sh("ip", "netns", "add", robot)
        sh("ip", "link", "add", veth_desk, "netns", desk, "type", "veth", "peer", "name", veth_robot,
           "netns", robot)
        # Addresses exist only inside these two namespaces: nothing leaves the machine.
        for ns, dev, addr in ((desk, veth_desk, "10.213.7.1/24"), (robot, veth_robot, "10.213.7.2/24")):
            sh("ip", "-n", ns, "link", "set", "lo", "up")
            sh("ip", "-n", ns, "addr", "add", addr, "dev", dev)
            sh("ip", "-n", ns, "link", "set", dev, "up", "multicast", "on")
            sh("ip", "-n", ns, "route", "add", "224.0.0.0/4", "dev", dev)
        yield desk, robot
    finally:
        netns.delete(desk)
        netns.delete(robot)


def test_controller_on_another_host_walks_the_robot_with_a_complete_log(two_hosts):
    desk, robot = two_hosts
    out = OUT / "two_hosts"
    env = dict(os.environ, PYTHONPATH=str(ROOT / "tools"))
    cmd = ["ip", "netns", "exec", desk, *run_command(out, "--mode", "lockstep", "--gait", "tripod", "--duration", 10,
                                                     "--lcm-url", URL, "--controller-netns", robot, "--quiet")]
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=env)
    assert result.returncode == 0, result.stdout + result.stderr
    summary = run_summary(out)
    assert summary["losses"] == []
    assert summary["messages"]["HEXAPOD_JOINT_TARGETS"]["count"] >= 1000  # they crossed the veth
    assert summary["metrics"]["forward_speed_m_s"] > 0.05
