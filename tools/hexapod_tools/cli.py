"""Command-level error handling shared by the log tools: a message and exit 1, never a traceback.

Bad arguments are argparse's business (exit 2). Set HEXAPOD_TRACEBACK=1 to see
the traceback of an unexpected error while debugging.
"""
import os
import sys


def command_main(name, run):
    """Wraps `run(args) -> int` as a command's `main`."""

    def main(args) -> int:
        try:
            return int(run(args) or 0)
        except KeyboardInterrupt:
            raise
        except SystemExit as err:           # paths.executable and friends exit with a message
            if isinstance(err.code, str):
                print(f"{name}: error: {err.code}", file=sys.stderr)
                return 1
            return int(err.code or 0)
        except BaseException as err:        # noqa: BLE001 - the point is to catch everything
            if os.environ.get("HEXAPOD_TRACEBACK"):
                raise
            text = str(err) or type(err).__name__
            kind = "" if type(err).__name__ in ("LogError", "OSError", "FileNotFoundError") else \
                f" ({type(err).__name__})"
            print(f"{name}: error: {text}{kind}", file=sys.stderr)
            return 1

    return main
