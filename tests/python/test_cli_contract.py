"""Every executable keeps the command-line contract (issue 17 item 4): `--help` exits 0
and lists its options; a bad option exits 2 with a message naming it, and runs nothing.

Covers `tools/hexapod` and each of its commands (the Python ones through the parser
they build, so that every option they define must show in the help), and the four
C++ executables of the build under test (HEXAPOD_BUILD_DIR, as paths.py finds them).
"""
import argparse
import importlib
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from hexapod_tools import __main__ as dispatch
from hexapod_tools import paths

ROOT = Path(__file__).resolve().parents[2]
HEXAPOD = ROOT / "tools" / "hexapod"
BAD = "--no-such-option"
# The shell commands of tools/hexapod (handled before Python exists) and the options each documents.
SHELL_COMMANDS = {"setup": [], "build": ["--preset", "--print-bin-dir"], "test": ["--preset", "-L", "-R", "-k"]}
# The C++ executables and the options the tools and the tests pass them.
CPP_OPTIONS = {
    "hexapod-controller": ["--mode", "--lcm-url", "--config", "--gait-library", "--gait", "--period", "--schedule",
                           "--duration", "--loop-cpu", "--random-phases", "--check-log", "--build-info", "--help"],
    "hexapod-simulator": ["--config", "--lcm-url", "--mode", "--duration", "--drop-targets", "--drop-seed",
                          "--build-info", "--help"],
    "hexapod-train": ["--config", "--out", "--build-info", "--help"],
    "hexapod-rollout": ["--config", "--gait", "--schedule", "--duration", "--states", "--build-info", "--help"],
}


def env():
    # The build under test, and no build triggered: tools/hexapod builds before a command unless --help.
    return dict(os.environ, HEXAPOD_BUILD_DIR=str(paths.build_dir()), HEXAPOD_ROOT=str(ROOT))


def run(*cmd, timeout=120):
    return subprocess.run([str(c) for c in cmd], capture_output=True, text=True, timeout=timeout, env=env(),
                          stdin=subprocess.DEVNULL)


def python_options(name):
    """The option strings the command's own parser defines (argparse), as `tools/hexapod` builds it;
    not the internal ones it hides on purpose (help=argparse.SUPPRESS, e.g. run's --netns)."""
    module = importlib.import_module(f"hexapod_tools.{dispatch.COMMANDS[name]}")
    parser = argparse.ArgumentParser(prog=f"tools/hexapod {name}")
    module.add_arguments(parser)
    return [opt for action in parser._actions if action.help != argparse.SUPPRESS for opt in action.option_strings]


def test_the_entry_point_answers_help_and_refuses_an_unknown_command():
    result = run(HEXAPOD, "--help")
    assert result.returncode == 0, result.stderr
    for name in list(SHELL_COMMANDS) + list(dispatch.COMMANDS):
        assert f"  {name} " in result.stdout, f"tools/hexapod --help does not list {name}:\n{result.stdout}"
    result = run(HEXAPOD, "no-such-command")
    assert result.returncode == 2 and "no-such-command" in result.stderr, result.stderr


@pytest.mark.parametrize("name", sorted(dispatch.COMMANDS))
def test_each_python_command_lists_its_options_in_help(name):
    result = run(HEXAPOD, name, "--help")
    assert result.returncode == 0, result.stdout + result.stderr
    assert result.stdout.startswith(f"usage: tools/hexapod {name}"), result.stdout
    missing = [opt for opt in python_options(name) if opt not in result.stdout]
    assert not missing, f"tools/hexapod {name} --help does not mention {missing}:\n{result.stdout}"


@pytest.mark.parametrize("name", sorted(dispatch.COMMANDS))
def test_each_python_command_refuses_a_bad_option_with_exit_2(name):
    # What tools/hexapod execs after its build step (which a bad option must not need).
    result = run(sys.executable, "-m", "hexapod_tools", name, BAD)
    assert result.returncode == 2, result.stdout + result.stderr
    # argparse names what is missing first when a required argument is absent too.
    assert f"tools/hexapod {name}: error:" in result.stderr, result.stderr
    assert BAD in result.stderr or "required" in result.stderr, result.stderr


@pytest.mark.parametrize("name", sorted(SHELL_COMMANDS))
def test_each_shell_command_answers_help_and_refuses_a_bad_option(name):
    result = run(HEXAPOD, name, "--help")
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith(f"usage: tools/hexapod {name}"), result.stdout
    for opt in SHELL_COMMANDS[name]:
        assert opt in result.stdout, f"tools/hexapod {name} --help does not mention {opt}:\n{result.stdout}"
    result = run(HEXAPOD, name, BAD, timeout=30)
    assert result.returncode == 2, result.stdout + result.stderr
    assert BAD in result.stderr, result.stderr


def executable(name):
    path = paths.bin_dir() / name
    if not path.exists():
        pytest.skip(f"{name} is not built ({path})")
    return path


@pytest.mark.parametrize("name", sorted(CPP_OPTIONS))
def test_each_cpp_executable_lists_its_options_in_help(name):
    for flag in ("--help", "-h"):
        result = run(executable(name), flag, timeout=30)
        assert result.returncode == 0, result.stdout + result.stderr
        missing = [opt for opt in CPP_OPTIONS[name] if opt not in result.stdout]
        assert not missing, f"{name} {flag} does not mention {missing}:\n{result.stdout}"
        assert "Exit code" in result.stdout, result.stdout


@pytest.mark.parametrize("name", sorted(CPP_OPTIONS))
@pytest.mark.parametrize("args", [[BAD], [BAD, "1"], ["--config"], ["unexpected-positional"]],
                         ids=["unknown", "unknown-with-value", "missing-value", "positional"])
def test_each_cpp_executable_refuses_bad_input_with_exit_2_and_runs_nothing(name, args):
    result = run(executable(name), *args, timeout=30)
    assert result.returncode == 2, result.stdout + result.stderr
    assert result.stdout == "", f"{name} started work on a bad command line:\n{result.stdout}"
    assert result.stderr.startswith(f"{name}: ") and args[0] in result.stderr, result.stderr


@pytest.mark.parametrize("name", sorted(CPP_OPTIONS))
def test_each_cpp_executable_prints_build_info_first(name):
    # --build-info answers even where the rest of the line would not run.
    result = run(executable(name), "--build-info", BAD, timeout=30)
    assert result.returncode == 0, result.stderr
    assert set(json.loads(result.stdout)) >= {"isa", "march", "compiler", "build_type", "flags"}
