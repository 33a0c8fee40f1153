"""Dispatches `tools/hexapod COMMAND` to the module that implements it.

Each command module has `describe` (one line), `add_arguments(parser)` and
`main(args) -> int`. A command whose issue has not landed yet says so in one
line and exits with code 3.
"""
import argparse
import importlib
import sys

COMMANDS = {
    "run": "run",
    "train": "train",
    "report": "report",
    "replay": "replay",
    "export": "export",
    "animate": "animate",
    "spy": "spy",
    "bench": "bench",
    "soak": "soak",
    "sweep": "sweep",
    "terrain-bench": "terrain_bench",
    "learn": "learn",
    "foxglove": "foxglove",
    "urdf": "urdf",
}

NOT_LANDED_EXIT = 3


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if not argv or argv[0] not in COMMANDS:
        print(f"hexapod: unknown command {argv[0] if argv else '(none)'}; see tools/hexapod --help",
              file=sys.stderr)
        return 2
    name = argv[0]
    try:
        module = importlib.import_module(f"hexapod_tools.{COMMANDS[name]}")
    except ModuleNotFoundError as err:
        if err.name != f"hexapod_tools.{COMMANDS[name]}":
            raise
        print(f"{name}: not available yet (its issue has not landed)")
        return NOT_LANDED_EXIT
    parser = argparse.ArgumentParser(prog=f"tools/hexapod {name}", description=module.describe)
    module.add_arguments(parser)
    args = parser.parse_args(argv[1:])
    try:
        return int(module.main(args) or 0)
    except KeyboardInterrupt:
        print(f"{name}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
