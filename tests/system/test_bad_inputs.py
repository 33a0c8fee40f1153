"""Malformed config and gait-library files stop each process with exit code 2
and a message naming the file, the field and what was expected."""
import re
import subprocess

import pytest

from system_support import paths

SHIPPED = paths.default_config().read_text()


def edited(pattern, replacement):
    text, n = re.subn(pattern, replacement, SHIPPED, count=1, flags=re.M)
    assert n == 1, pattern
    return text


CONFIG_CASES = {
    "wrong_type": (edited(r"^  ky_n_per_m: .*$", "  ky_n_per_m: soft"), ["ground.ky_n_per_m", "number"]),
    "missing_field": (edited(r"^  rate_hz: .*\n", ""), ["controller.rate_hz", "missing"]),
    "out_of_range": (edited(r"^  physics_dt_s: .*$", "  physics_dt_s: 5.0"), ["simulator.physics_dt_s", "in ("]),
    "wrong_version": (edited(r"^format_version: .*$", "format_version: 2"), ["format_version", "1"]),
    "truncated": (SHIPPED[: len(SHIPPED) // 3], ["field"]),
    "not_yaml": ("robot: [1, 2\n", ["YAML"]),
}


def run(binary, *args):
    return subprocess.run([str(paths.executable(binary)), *map(str, args)], capture_output=True, text=True,
                          timeout=60)


@pytest.mark.parametrize("binary", ["hexapod-simulator", "hexapod-controller", "hexapod-train"])
@pytest.mark.parametrize("case", sorted(CONFIG_CASES))
def test_a_bad_config_exits_2_naming_file_and_field(tmp_path, binary, case):
    text, expected = CONFIG_CASES[case]
    config = tmp_path / "bad.yaml"
    config.write_text(text)
    extra = ["--out", tmp_path / "lib.txt"] if binary == "hexapod-train" else ["--mode", "lockstep"]
    result = run(binary, "--config", config, *extra)
    assert result.returncode == 2, result.stdout + result.stderr
    message = result.stderr
    assert str(config) in message
    for word in expected:
        assert word in message, message


@pytest.mark.parametrize("binary", ["hexapod-simulator", "hexapod-controller"])
def test_a_missing_config_or_a_bad_option_exits_2(binary):
    assert run(binary, "--config", "/nonexistent/hexapod.yaml").returncode == 2
    assert run(binary, "--mode", "sideways").returncode == 2
    assert run(binary, "--no-such-option", "1").returncode == 2


@pytest.mark.parametrize("value", ["99", "-1", "first"])
def test_a_bad_loop_cpu_exits_2_naming_the_option(value):
    result = run("hexapod-controller", "--loop-cpu", value, "--duration", "1")
    assert result.returncode == 2, result.stdout + result.stderr
    assert "--loop-cpu" in result.stderr, result.stderr


@pytest.fixture(scope="module")
def library(tmp_path_factory):
    path = tmp_path_factory.mktemp("lib") / "gait_library.txt"
    assert run("hexapod-train", "--out", path).returncode == 0
    return path.read_text()


LIBRARY_CASES = {
    "truncated": (lambda t: t[: len(t) // 2], ["line"]),
    "wrong_version": (lambda t: re.sub(r"^hexapod-gait-library \d+", "hexapod-gait-library 7", t, count=1),
                      ["version 7"]),
    "wrong_type": (lambda t: re.sub(r"(?m)^controller\.rate_hz .*$", "controller.rate_hz fast", t, count=1),
                   ["controller.rate_hz"]),
    "mismatching_config": (lambda t: re.sub(r"(?m)^controller\.rate_hz .*$", "controller.rate_hz 250", t, count=1),
                           ["controller.rate_hz: library 250, config 100"]),
    "empty": (lambda t: "", ["header"]),
}


@pytest.mark.parametrize("case", sorted(LIBRARY_CASES))
def test_a_bad_gait_library_exits_2_naming_file_and_field(tmp_path, library, case):
    change, expected = LIBRARY_CASES[case]
    path = tmp_path / "lib.txt"
    path.write_text(change(library))
    result = run("hexapod-controller", "--gait-library", path, "--check-log", "/nonexistent.lcmlog")
    assert result.returncode == 2, result.stdout + result.stderr
    assert str(path) in result.stderr
    for word in expected:
        assert word in result.stderr, result.stderr
