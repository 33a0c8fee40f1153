"""Shared by the commands: error handling (a message and exit 1, never a traceback) and the --progress bar (tqdm).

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


PROGRESS_MODES = ("auto", "always", "never")


def add_progress_argument(parser) -> None:
    parser.add_argument("--progress", choices=PROGRESS_MODES, default="auto",
                        help="progress bar on stderr: auto (when stderr is a terminal, the default), always, never")


def progress_enabled(mode, stream=None) -> bool:
    """Turns a --progress value (auto | always | never, or a bool) into on/off.

    True means "auto" (draw on a terminal); "always" forces it on; False or
    "never" turns it off.
    """
    stream = sys.stderr if stream is None else stream
    if mode in (False, None, "never"):
        return False
    if mode == "always":
        return True
    if mode in (True, "auto"):
        isatty = getattr(stream, "isatty", None)
        return bool(isatty and isatty())
    raise ValueError(f"progress mode must be one of {PROGRESS_MODES}, not {mode!r}")


def progress_bar(total, label, enabled, unit="B", stream=None):
    """A tqdm bar on stderr, drawn only when `enabled` (see progress_enabled).

    Bytes are shown in kB/MB; the percentage keeps one decimal, so that a long
    log visibly moves. tqdm throttles its redraws (mininterval), so updating it
    per event costs little.
    """
    from tqdm import tqdm
    counts = "{n_fmt}B/{total_fmt}B" if unit == "B" else "{n_fmt}/{total_fmt} " + unit
    return tqdm(total=max(0, int(total)), desc=label, disable=not enabled, file=sys.stderr if stream is None else stream,
                unit="B" if unit == "B" else " " + unit, unit_scale=unit == "B", unit_divisor=1024, mininterval=0.1,
                dynamic_ncols=True,
                bar_format="{desc}: {percentage:5.1f}%|{bar}| " + counts + " [{elapsed}<{remaining}, {rate_fmt}]")
