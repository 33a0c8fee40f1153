"""One home for each shared constant (issue 17 item 4): channel names, gait ids and
real-time priorities are spelled out once per language, and nothing else in tools/,
tests/ or the C++ sources holds a second copy that could drift.

The homes: tools/hexapod_tools/constants.py (Python: channel names, SCHED_FIFO
priorities of what `run` starts, gait ids read from the generated
joint_targets_t) and common/include/hexapod/channels.hpp (C++: channel names,
the processes' own priorities). Gait ids live in lcmtypes/joint_targets_t.lcm.

Allowed elsewhere, on purpose: prose. A channel name in a comment, a docstring,
a help or error message, or a doc (README.md, docs/, the .lcm comments) is
documentation, not a value a program uses; a string literal that *is* a channel
name, a gait-id table or a priority number is a copy, and fails here.
"""
import ast
import re
from pathlib import Path

import pytest

from hexapod_tools import constants

ROOT = Path(__file__).resolve().parents[2]
PY_HOME = ROOT / "tools" / "hexapod_tools" / "constants.py"
CPP_HOME = ROOT / "common" / "include" / "hexapod" / "channels.hpp"
CHANNEL_NAMES = set(constants.CHANNELS) | {constants.RUN_MARK}
GAIT_NAMES = {"tripod", "ripple", "wave", "stand"}
# Files that still hold a copy, each with the reason it is not moved yet. Keep this short.
KNOWN_CPP_COPIES: set = set()


def python_files():
    for top in ("tools", "tests"):
        for path in sorted((ROOT / top).rglob("*.py")):
            if path != PY_HOME and "__pycache__" not in path.parts:
                yield path


def cpp_files():
    for top in ("common", "controller", "simulator", "tests", "tools"):
        for path in sorted((ROOT / top).rglob("*")):
            if path.suffix in (".cpp", ".hpp", ".h", ".c") and path != CPP_HOME:
                yield path


def rel(path):
    return str(path.relative_to(ROOT))


def string_literals(path):
    """(line, value) of every str or bytes constant in a Python file, f-strings' parts and
    expressions included. Docstrings and messages are constants too, but one is a copy only
    when it is exactly a channel name."""
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Constant) and isinstance(node.value, (str, bytes)):
            value = node.value
            yield node.lineno, value.decode("latin-1") if isinstance(value, bytes) else value


# A channel name quoted inside a string that is itself a program (a script run with -c).
QUOTED_IN_CODE = re.compile(r"""(?:publish|subscribe)\(\s*\\?["'](HEXAPOD_[A-Z0-9_]+)""")


def test_no_python_file_spells_a_channel_name_out():
    copies = [f"{rel(path)}:{line}: {value!r}" for path in python_files()
              for line, value in string_literals(path) if value in CHANNEL_NAMES]
    copies += [f"{rel(path)}:{n}: {line.strip()}" for path in python_files()
               for n, line in enumerate(path.read_text().splitlines(), 1)
               if any(m in CHANNEL_NAMES for m in QUOTED_IN_CODE.findall(line))]
    assert not copies, ("channel names belong in tools/hexapod_tools/constants.py; use constants.STATE etc.:\n"
                        + "\n".join(copies))


def gait_tables(tree):
    """Dict literals that map gait names to ints or ints to gait names: copies of the gait ids."""
    for node in ast.walk(tree):
        if not isinstance(node, ast.Dict):
            continue
        pairs = [(k.value, v.value) for k, v in zip(node.keys, node.values)
                 if isinstance(k, ast.Constant) and isinstance(v, ast.Constant)]
        if any((a in GAIT_NAMES and type(b) is int) or (b in GAIT_NAMES and type(a) is int) for a, b in pairs):
            yield node.lineno


def test_no_python_file_holds_its_own_gait_id_table():
    copies = [f"{rel(path)}:{line}" for path in python_files() for line in gait_tables(ast.parse(path.read_text()))]
    assert not copies, ("gait ids come from the generated types (constants.gait_ids()):\n" + "\n".join(copies))


def test_gait_ids_are_the_generated_types_constants():
    from hexapod import joint_targets_t
    assert constants.gait_ids() == {"tripod": joint_targets_t.TRIPOD, "ripple": joint_targets_t.RIPPLE,
                                    "wave": joint_targets_t.WAVE, "stand": joint_targets_t.STAND}
    assert constants.gait_names() == {v: k for k, v in constants.gait_ids().items()}


def test_no_python_file_holds_a_priority_number_of_its_own():
    chrt = re.compile(r"""["']chrt["']\s*,\s*["']-f["']\s*,\s*["']\d+["']""")
    copies = [f"{rel(path)}:{n}: {line.strip()}" for path in python_files()
              for n, line in enumerate(path.read_text().splitlines(), 1) if chrt.search(line)]
    assert not copies, "SCHED_FIFO priorities belong in constants.py:\n" + "\n".join(copies)


CPP_STRING = re.compile(r'"((?:[^"\\\n]|\\.)*)"')


def cpp_channel_literals(path):
    for n, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
        code = line.split("//", 1)[0]
        for m in CPP_STRING.finditer(code):
            if m.group(1) in CHANNEL_NAMES:
                yield n, m.group(1)


def test_no_cpp_source_spells_a_channel_name_out():
    copies = [f"{rel(path)}:{n}: {value}" for path in cpp_files() if rel(path) not in KNOWN_CPP_COPIES
              for n, value in cpp_channel_literals(path)]
    assert not copies, "channel names belong in common/include/hexapod/channels.hpp:\n" + "\n".join(copies)


def test_each_known_cpp_copy_is_still_a_copy_and_agrees():
    """An exception that is no longer needed is taken off the list; one that is must agree with the home.
    (One test over the list, not one per entry: an empty list is a pass, not a skip.)"""
    for path in sorted(KNOWN_CPP_COPIES):
        found = {value for _, value in cpp_channel_literals(ROOT / path)}
        assert found, f"{path} holds no channel name any more: take it off KNOWN_CPP_COPIES"
        assert found <= set(constants.CHANNELS), \
            f"{path} names a channel the homes do not: {found - set(constants.CHANNELS)}"


def test_the_cpp_home_and_the_python_home_name_the_same_channels():
    cpp = dict(re.findall(r'constexpr const char\* (k\w+) = "([A-Z0-9_]+)";', CPP_HOME.read_text()))
    # A channel not yet in the home is in one of the known copies (and in no other C++ file).
    waiting = {value for path in KNOWN_CPP_COPIES for _, value in cpp_channel_literals(ROOT / path)}
    assert not waiting & set(cpp.values()), f"{waiting & set(cpp.values())} is in the home: drop the copy"
    assert sorted(set(cpp.values()) | waiting) == sorted(constants.CHANNELS), (cpp, waiting, constants.CHANNELS)
    assert len(set(constants.CHANNELS)) == len(constants.CHANNELS)


def test_the_processes_ask_for_named_priorities():
    calls = re.compile(r"\b(requestRealtime|raiseThreadPriority)\(\s*-?\d")
    copies = [f"{rel(path)}:{n}: {line.strip()}" for path in cpp_files() if "tests" not in path.parts
              for n, line in enumerate(path.read_text(errors="replace").splitlines(), 1) if calls.search(line)]
    assert not copies, "priorities belong in common/include/hexapod/channels.hpp:\n" + "\n".join(copies)


def test_the_feedback_laws_are_the_ones_the_config_parser_accepts():
    source = (ROOT / "common" / "src" / "config.cpp").read_text()
    choice = re.search(r'f\.choice\("law", \{([^}]*)\}\)', source)
    assert choice, "config.cpp no longer reads controller.feedback.law with f.choice"
    assert tuple(re.findall(r'"([a-z_]+)"', choice.group(1))) == constants.FEEDBACK_LAWS
