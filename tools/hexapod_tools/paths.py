"""Where the project's pieces are: the build tree, the executables, the generated types."""
import os
import sys
from pathlib import Path

ROOT = Path(os.environ.get("HEXAPOD_ROOT", Path(__file__).resolve().parents[2]))


def build_dir() -> Path:
    return Path(os.environ.get("HEXAPOD_BUILD_DIR", ROOT / "build" / "release"))


def bin_dir() -> Path:
    return build_dir() / "bin"


def rollout_module():
    """The build's pybind11 module of the in-process rollout (simulator/python/rollout_module.cpp)."""
    import importlib
    import sys
    where = build_dir() / "python"
    if not any(where.glob("hexapod_rollout*.so")):
        raise SystemExit(f"the hexapod_rollout module is not built (nothing in {where}): run tools/hexapod build "
                         "(tools/hexapod setup installs pybind11 into the virtual environment)")
    if str(where) not in sys.path:
        sys.path.insert(0, str(where))
    return importlib.import_module("hexapod_rollout")


def executable(name: str) -> Path:
    path = bin_dir() / name
    if not path.exists():
        raise SystemExit(f"{name} is not built ({path} is missing): run tools/hexapod build")
    return path


def types_jar() -> Path:
    return build_dir() / "lcmtypes" / "hexapod_types.jar"


def default_config() -> Path:
    return ROOT / "config" / "hexapod.yaml"


def use_generated_types() -> None:
    """Makes `import hexapod` find the lcm-gen Python package of the build."""
    python_dir = build_dir() / "lcmtypes" / "python"
    if not (python_dir / "hexapod" / "__init__.py").exists():
        raise SystemExit(f"the generated Python types are missing ({python_dir}): run tools/hexapod build")
    if str(python_dir) not in sys.path:
        sys.path.insert(0, str(python_dir))
