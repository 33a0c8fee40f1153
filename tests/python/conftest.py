"""Shared pytest setup: the tools package and the build's generated LCM types."""
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tools"))

from hexapod_tools import paths  # noqa: E402

paths.use_generated_types()
