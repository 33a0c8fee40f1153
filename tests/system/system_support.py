"""Helpers for the whole-system tests: paths, a config with edits, a run."""
import os
import subprocess
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tools"))

from hexapod_tools import netns, paths  # noqa: E402

paths.use_generated_types()

OUT = Path(os.environ.get("HEXAPOD_TEST_OUT", ROOT / "build" / "test-runs"))


def config_with(tmp_dir: Path, edits: dict) -> Path:
    """The shipped config with `edits` ({"controller.rate_hz": 1000}) applied."""
    config = yaml.safe_load(paths.default_config().read_text())
    for dotted, value in edits.items():
        node = config
        *parents, leaf = dotted.split(".")
        for key in parents:
            node = node[key]
        assert leaf in node, f"no field {dotted} in the config"
        node[leaf] = value
    path = tmp_dir / "config.yaml"
    path.write_text(yaml.safe_dump(config, sort_keys=False))
    return path


def namespace_or_skip(prefix: str):
    """A private network namespace (netns.Namespace, a context manager): named as root,
    rootless otherwise; its processes must be started with .cmd(). Skips the test, with
    the reason, where neither can be made."""
    import pytest
    reason = netns.namespace_unavailable()
    if reason:
        pytest.skip(reason)
    return netns.namespace(prefix)


def run_command(out_dir: Path, *args) -> list:
    return [sys.executable, "-m", "hexapod_tools", "run", "--out", str(out_dir), *map(str, args)]


def run(out_dir: Path, *args, timeout=240) -> subprocess.CompletedProcess:
    """`tools/hexapod run` on a network private to it. As root the run makes its
    own namespace. Without root it would use a random host port, which needs a
    multicast route and may meet another test's run; so it runs in a rootless
    namespace where there is one, else on the host, else the test is skipped."""
    env = dict(os.environ, PYTHONPATH=str(ROOT / "tools"))
    command = run_command(out_dir, *args)
    if netns.can_make_namespace() or "--lcm-url" in command:
        return subprocess.run(command, capture_output=True, text=True, timeout=timeout, env=env)
    unavailable = netns.namespace_unavailable()
    if not unavailable:
        with netns.namespace("hexapod-sys") as ns:
            return subprocess.run(ns.cmd(*command, "--lcm-url", netns.PRIVATE_URL), capture_output=True,
                                  text=True, timeout=timeout, env=env)
    if not netns.has_multicast_route():
        import pytest
        pytest.skip(f"no multicast route on this host, and {unavailable}")
    return subprocess.run(command, capture_output=True, text=True, timeout=timeout, env=env)


def load_log(out_dir: Path):
    from hexapod_tools import logread
    return logread.read_log(out_dir / "hexapod.lcmlog", progress=False)


def run_summary(out_dir: Path) -> dict:
    import json
    return json.loads((out_dir / "run.json").read_text())
