"""The schema in three languages: one message, filled by the rule in
tests/common/lcm_vectors.hpp, encodes to identical bytes in C++, Python and
Java, and decoding the bytes of one type as another fails cleanly."""
import subprocess

import pytest

from hexapod_tools import paths

import hexapod  # the lcm-gen package of the build

TYPES = ["joint_targets_t", "robot_state_t", "cpg_state_t", "gait_command_t", "gait_command_v2_t", "leg_command_t", "loop_stats_t",
         "terrain_under_feet_t"]


class VectorFill:
    """Python side of the rule: fields in declaration order, counter k = 1, 2, ..."""

    def __init__(self):
        self.k = 0

    def value(self, default):
        self.k += 1
        if isinstance(default, bool):
            return self.k % 2 == 1
        if isinstance(default, float):
            return self.k + 0.25
        if isinstance(default, int):
            return self.k % 100
        if isinstance(default, str):
            return f"s{self.k}"
        raise TypeError(f"unexpected field default {default!r}")

    def fill(self, default):
        if isinstance(default, list):
            return [self.fill(d) for d in default]
        return self.value(default)


def python_vector(name):
    msg = getattr(hexapod, name)()
    fill = VectorFill()
    for field in msg.__slots__:
        setattr(msg, field, fill.fill(getattr(msg, field)))
    return msg


def lines_of(cmd):
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return dict(line.split(" ", 1) for line in out.strip().splitlines())


@pytest.fixture(scope="module")
def cpp_vectors():
    return lines_of([str(paths.executable("hexapod_lcm_vectors"))])


@pytest.fixture(scope="module")
def java_vectors():
    classpath = ":".join([str(paths.build_dir() / "tests" / "java"), str(paths.types_jar()),
                          "/usr/share/java/lcm.jar"])
    return lines_of(["java", "-cp", classpath, "LcmVectors"])


@pytest.mark.parametrize("name", TYPES)
def test_cpp_python_and_java_encode_identical_bytes(name, cpp_vectors, java_vectors):
    py_hex = python_vector(name).encode().hex()
    assert cpp_vectors[name] == py_hex
    assert java_vectors[name] == py_hex


@pytest.mark.parametrize("name", TYPES)
def test_cpp_bytes_decode_in_python_to_the_rule(name, cpp_vectors):
    decoded = getattr(hexapod, name).decode(bytes.fromhex(cpp_vectors[name]))
    expected = python_vector(name)
    # lcm-gen 1.3.1 decodes boolean arrays to a map object under Python 3.
    as_lists = lambda v: [as_lists(x) for x in v] if isinstance(v, (list, tuple, map)) else v
    for field in expected.__slots__:
        assert as_lists(getattr(decoded, field)) == getattr(expected, field), field


@pytest.mark.parametrize("name", TYPES)
def test_decoding_as_another_type_raises(name, cpp_vectors):
    data = bytes.fromhex(cpp_vectors[name])
    for other in TYPES:
        if other != name:
            with pytest.raises(ValueError):
                getattr(hexapod, other).decode(data)
