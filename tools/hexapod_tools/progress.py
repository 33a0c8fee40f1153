"""A one-line progress bar on stderr for long reads and exports.

It draws only when asked: `enabled=True` forces it, `enabled=None` ("auto")
draws when the stream is a terminal, `enabled=False` never draws. Redraws are
throttled to ten a second, so calling `update` per event costs little.
"""
import sys
import time

MODES = ("auto", "always", "never")


def resolve(mode, stream=None) -> bool:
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
    raise ValueError(f"progress mode must be one of {MODES}, not {mode!r}")


def add_argument(parser) -> None:
    parser.add_argument("--progress", choices=MODES, default="auto",
                        help="progress bar on stderr: auto (when stderr is a terminal, the default), always, never")


def _human(n: float, unit: str) -> str:
    if unit == "B":
        for scale, name in ((1 << 30, "GB"), (1 << 20, "MB"), (1 << 10, "kB")):
            if n >= scale:
                return f"{n / scale:.1f} {name}"
        return f"{int(n)} B"
    return f"{int(n)} {unit}".rstrip()


class Progress:
    """`with Progress(total, "read x") as bar: bar.update(done)`; `done` is absolute."""

    WIDTH = 30
    MIN_INTERVAL_S = 0.1

    def __init__(self, total, label, enabled="auto", stream=None, unit="B"):
        self.stream = sys.stderr if stream is None else stream
        # A bool is taken as already decided; a mode string (or None) is resolved here.
        self.enabled = enabled if isinstance(enabled, bool) else resolve(enabled or "auto", self.stream)
        self.total = max(0, int(total))
        self.label = label
        self.unit = unit
        self.done = 0
        self._last_draw = 0.0
        self._drawn = False

    def update(self, done) -> None:
        self.done = done
        if not self.enabled:
            return
        now = time.monotonic()
        if now - self._last_draw >= self.MIN_INTERVAL_S:
            self._last_draw = now
            self._draw()

    def _draw(self) -> None:
        frac = min(1.0, self.done / self.total) if self.total else 1.0
        filled = int(round(frac * self.WIDTH))
        bar = "#" * filled + "." * (self.WIDTH - filled)
        text = (f"\r{self.label} {frac * 100:5.1f}% [{bar}] "
                f"{_human(self.done, self.unit)} / {_human(self.total, self.unit)}")
        self.stream.write(text)
        self.stream.flush()
        self._drawn = True

    def close(self) -> None:
        if self.enabled:
            self._draw()
            self.stream.write("\n")
            self.stream.flush()
        self.enabled = False

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False
