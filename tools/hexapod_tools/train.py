"""`tools/hexapod train`: fit the gait library and save it for the controller."""
import subprocess
from pathlib import Path

from . import paths

describe = "Train the DMPs of tripod, ripple and wave (ELANFIS) and save the gait library."


def add_arguments(parser):
    parser.add_argument("--config", type=Path, default=paths.default_config(), help="config file")
    parser.add_argument("--out", type=Path, default=paths.ROOT / "runs" / "gait_library.txt",
                        help="where to write the library (default: runs/gait_library.txt)")


def main(args) -> int:
    args.out.parent.mkdir(parents=True, exist_ok=True)
    cmd = [str(paths.executable("hexapod-train")), "--config", str(args.config), "--out", str(args.out)]
    code = subprocess.call(cmd)
    if code == 0:
        print(f"train: wrote {args.out}; use it with hexapod-controller --gait-library {args.out}")
    return code
