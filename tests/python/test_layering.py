"""The physics and the control cores build without LCM (issue 16, item 1): the message
mapping lives in the nodes. Every source of hexapod_sim_core, hexapod_motion and
hexapod_rollout, and every project header they include (transitively), names neither LCM nor a
generated message type, and the executables linked to them alone do not load liblcm."""
import re
import subprocess
from pathlib import Path

import pytest

from hexapod_tools import paths

ROOT = Path(__file__).resolve().parents[2]
INCLUDE_DIRS = [ROOT / "common" / "include", ROOT / "simulator" / "include", ROOT / "controller" / "motion" / "include"]
INCLUDE = re.compile(r'^\s*#\s*include\s*[<"]([^>"]+)[>"]', re.M)
# LCM itself, or a type generated from lcmtypes/*.lcm (hexapod/robot_state_t.hpp, ...).
LCM_HEADER = re.compile(r"^(lcm/|hexapod/\w+_t\.hpp$)")


def cmake_sources(cmake: Path, target: str) -> list:
    text = cmake.read_text()
    m = re.search(rf"add_library\({target}\s+([^)]*)\)", text)
    if m and "${" in m.group(1):  # add_library(hexapod_motion ${HEXAPOD_MOTION_SOURCES})
        var = re.search(r"\$\{(\w+)\}", m.group(1)).group(1)
        m = re.search(rf"set\({var}\s+([^)]*)\)", text)
    assert m, f"no sources for {target} in {cmake}"
    return [cmake.parent / s for s in m.group(1).split() if s.endswith(".cpp")]


def lcm_includes(source: Path) -> list:
    """(file, header) of every LCM header in the include closure of `source` over the project's
    own headers (system headers are not followed)."""
    seen, todo, found = set(), [source], []
    while todo:
        f = todo.pop()
        if f in seen:
            continue
        seen.add(f)
        for name in INCLUDE.findall(f.read_text()):
            if LCM_HEADER.match(name):
                found.append((f.relative_to(ROOT).as_posix() if f.is_relative_to(ROOT) else f.name, name))
                continue
            for d in [f.parent] + INCLUDE_DIRS:
                if (d / name).is_file():
                    todo.append((d / name).resolve())
                    break
    return found


CORES = [(ROOT / "simulator" / "CMakeLists.txt", "hexapod_sim_core"),
         (ROOT / "controller" / "motion" / "CMakeLists.txt", "hexapod_motion"),
         (ROOT / "simulator" / "CMakeLists.txt", "hexapod_rollout")]


@pytest.mark.parametrize("cmake,target", CORES, ids=[t for _, t in CORES])
def test_a_core_includes_no_lcm(cmake, target):
    sources = cmake_sources(cmake, target)
    assert sources and all(f.is_file() for f in sources), sources
    found = [hit for s in sources for hit in lcm_includes(s)]
    assert found == [], f"{target} includes LCM headers: {found}"


def test_the_include_check_finds_an_lcm_header(tmp_path):
    """The check on a case built to fail: a core header that includes a message type."""
    header = tmp_path / "core.hpp"
    header.write_text('#pragma once\n#include <hexapod/robot_state_t.hpp>\n')
    source = tmp_path / "core.cpp"
    source.write_text('#include "core.hpp"\n#include <array>\n')
    assert lcm_includes(source) == [("core.hpp", "hexapod/robot_state_t.hpp")]


@pytest.mark.parametrize("name", ["hexapod-sim-replay", "hexapod-rollout"])
def test_an_executable_on_the_cores_alone_loads_no_lcm(name):
    exe = paths.executable(name)  # hexapod_sim_core (and hexapod_motion) only
    if not exe.exists():
        pytest.fail(f"{exe} is not built: run tools/hexapod build")
    libs = subprocess.run(["ldd", str(exe)], capture_output=True, text=True, check=True).stdout
    assert "libode" in libs, libs  # it is the physics
    assert "liblcm" not in libs, libs
