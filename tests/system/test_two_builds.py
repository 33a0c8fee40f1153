"""Two builds of the same commit, made from two copies of the source at paths
of different lengths (as two clones would be), with the default preset's
flags: a lock-step run gives the same states and targets bit for bit in both,
and a log recorded by one passes `replay --check` with the other (issue 13).

The second build holds only the two processes; it takes about a minute on two
cores, which is why this is one system test and not part of every unit run.
"""
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from system_support import OUT, ROOT, run

from hexapod_tools import constants, paths


# What a clone does not have: build trees, the venv, caches, run outputs.
NOT_SOURCE = {".git", "build", ".venv", ".cache", "runs", "__pycache__"}


def copy_source(dest: Path) -> None:
    """The tracked and new files of the working tree, as a clone would have
    them; in a tree that is not a git checkout (an export), every file but
    the build trees, the venv and the caches."""
    listed = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
                            cwd=ROOT, capture_output=True)
    if listed.returncode == 0:
        names = [n.decode() for n in listed.stdout.split(b"\0") if n]
    else:
        names = [str(p.relative_to(ROOT)) for p in ROOT.rglob("*")
                 if p.is_file() and not NOT_SOURCE.intersection(p.relative_to(ROOT).parts)]
    for name in names:
        src = ROOT / name
        if src.is_file():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / name)


def default_preset_cache() -> dict:
    """The cache values that decide the arithmetic, as the default preset sets them."""
    presets = json.loads((ROOT / "CMakePresets.json").read_text())
    release = next(p for p in presets["configurePresets"] if p["name"] == "release")
    return release["cacheVariables"]


@pytest.fixture(scope="module")
def second_build():
    # A path whose length differs from the first clone's by an odd number of
    # bytes, so that every string and allocation made from it shifts.
    root = OUT / ("second_clone_" + "x" * (len(str(ROOT)) % 7 + 3)) / "hexapod"
    shutil.rmtree(root.parent, ignore_errors=True)
    copy_source(root)
    build = root / "build" / "release"
    cache = [f"-D{k}={v}" for k, v in default_preset_cache().items()]
    configure = ["cmake", "-S", str(root), "-B", str(build), "-G", "Ninja", *cache,
                 "-DHEXAPOD_BUILD_TESTS=OFF", "-DHEXAPOD_BUILD_BENCHMARKS=OFF"]
    for step in (configure, ["cmake", "--build", str(build), "--target", "hexapod-controller", "hexapod-simulator", "lcm_logger_queue",
                             "hexapod_lcmtypes_python"]):
        result = subprocess.run(step, capture_output=True, text=True)
        assert result.returncode == 0, " ".join(step) + "\n" + result.stdout[-4000:] + result.stderr[-4000:]
    return build


def lockstep(out: Path, build: Path):
    env_build = os.environ.get("HEXAPOD_BUILD_DIR")
    os.environ["HEXAPOD_BUILD_DIR"] = str(build)
    try:
        result = run(out, "--mode", "lockstep", "--gait", "tripod", "--duration", 5, "--quiet")
    finally:
        if env_build is None:
            os.environ.pop("HEXAPOD_BUILD_DIR")
        else:
            os.environ["HEXAPOD_BUILD_DIR"] = env_build
    assert result.returncode == 0, result.stdout + result.stderr
    return out / "hexapod.lcmlog"


def physics(log: Path, channel: str) -> list:
    """The channel's payloads without their wall clock and sequence number, each once. Both
    message types start with the type's 8-byte fingerprint, then `int64_t utime` and `int64_t
    seq` (lcmtypes/*.lcm), so bytes 8..24 are the only ones that may differ between builds.
    A lock-step simulator that waited 0.1 s for targets publishes its state again (same t, new
    seq; sim_node.cpp), which a loaded machine does at different ticks in the two runs: such a
    repeat is the same physics and counts once. States or targets of two ticks never have
    equal bytes (t differs)."""
    import lcm
    payloads, seen = [], set()
    for event in lcm.EventLog(str(log), "r"):
        if event.channel != channel:
            continue
        payload = event.data[:8] + event.data[24:]
        if payload not in seen:
            seen.add(payload)
            payloads.append(payload)
    return payloads


def test_a_second_clone_walks_the_same_run_bit_for_bit(second_build):
    first = lockstep(OUT / "two_builds_first", paths.build_dir())
    second = lockstep(OUT / "two_builds_second", second_build)
    for channel in (constants.STATE, constants.JOINT_TARGETS):
        a, b = physics(first, channel), physics(second, channel)
        assert len(a) > 400, channel  # 5 s at 100 Hz
        assert len(a) == len(b), channel
        first_diff = next((i for i, (x, y) in enumerate(zip(a, b)) if x != y), None)
        assert first_diff is None, f"{channel}: message {first_diff} differs between the two builds"


def test_a_log_of_one_build_passes_replay_check_with_the_other(second_build):
    log = lockstep(OUT / "two_builds_replayed", paths.build_dir())
    env = dict(os.environ, HEXAPOD_BUILD_DIR=str(second_build), PYTHONPATH=str(ROOT / "tools"))
    result = subprocess.run([sys.executable, "-m", "hexapod_tools", "replay", "--check", str(log)],
                            capture_output=True, text=True, env=env, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "identical, bit for bit" in result.stdout
