"""`tools/hexapod urdf`: the robot of config/hexapod.yaml as URDF (and MJCF), from robot_model."""
import sys
from pathlib import Path

from . import paths
from .robot_model import RobotModel

describe = "Write the robot of config/hexapod.yaml as URDF (and MJCF): links, joints, limits, masses, inertias."


def add_arguments(parser):
    parser.add_argument("--config", type=Path, default=paths.default_config(), help="config file (default: the shipped one)")
    parser.add_argument("--out", type=Path, help="URDF file to write (default: standard output)")
    parser.add_argument("--mjcf", type=Path, metavar="FILE",
                        help="also write an MJCF of the same robot, floating on a floor, with PD actuators")
    parser.add_argument("--timestep", type=float,
                        help="the MJCF's timestep in seconds (default: the config's simulator.physics_dt_s)")
    parser.add_argument("--integrator", default="implicitfast",
                        choices=["Euler", "implicit", "implicitfast", "RK4"], help="the MJCF's integrator")
    parser.add_argument("--no-mujoco-hints", action="store_true",
                        help="leave out the <mujoco> extension element (MuJoCo's compiler options)")


def main(args) -> int:
    if not args.config.exists():
        print(f"urdf: error: config file not found: {args.config}", file=sys.stderr)
        return 1
    try:
        model = RobotModel.from_config(args.config)
    except (KeyError, TypeError, ValueError) as err:
        print(f"urdf: error: {args.config}: {err}", file=sys.stderr)
        return 1
    text = model.to_urdf(mujoco_hints=not args.no_mujoco_hints)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text)
        print(f"urdf: wrote {args.out} ({len(model.links)} links, {len(model.joints)} joints, "
              f"{model.total_mass_kg:g} kg)", file=sys.stderr)
    else:
        sys.stdout.write(text)
    if args.mjcf:
        args.mjcf.parent.mkdir(parents=True, exist_ok=True)
        args.mjcf.write_text(model.to_mjcf(timestep=args.timestep, integrator=args.integrator))
        print(f"urdf: wrote {args.mjcf} (MJCF)", file=sys.stderr)
    return 0
