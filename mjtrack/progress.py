"""A one-line progress bar with frames per second and time left, on an injected stream."""

from __future__ import annotations

import sys
import time


class Progress:
    """Progress over ``total`` items, redrawn in place at most ten times a second.

    Parameters
    ----------
    label : str
    total : int
    stream : text stream, optional
        Where to draw (standard error by default); None draws nothing.
    """

    def __init__(self, label: str, total: int, stream=sys.stderr):
        self.label, self.total, self.stream = label, max(total, 1), stream
        self.start = time.perf_counter()
        self._last = 0.0
        self.done = 0
        isatty = getattr(stream, "isatty", None)
        self._live = bool(isatty and isatty())  # redraw in place only on a terminal

    def update(self, done: int | None = None, total: int | None = None) -> None:
        """One more item done (or ``done`` in all), of ``total`` where that has changed."""
        self.done = self.done + 1 if done is None else done
        if total is not None:
            self.total = max(total, 1)
        now = time.perf_counter()
        if (
            self.stream is None
            or not self._live
            or (now - self._last < 0.1 and self.done < self.total)
        ):
            return
        self._last = now
        self._draw(now)

    def _draw(self, now: float) -> None:
        elapsed = now - self.start
        rate = self.done / elapsed if elapsed > 0 else 0.0
        left = (self.total - self.done) / rate if rate > 0 else 0.0
        width = 24
        filled = int(width * self.done / self.total)
        bar = "#" * filled + "-" * (width - filled)
        self.stream.write(
            f"\r{self.label} [{bar}] {self.done}/{self.total} {rate:5.1f}/s {left:4.0f} s left "
        )
        self.stream.flush()

    def close(self) -> None:
        """Finish the line (off a terminal: write the final state once)."""
        if self.stream is not None:
            if not self._live:
                self._draw(time.perf_counter())
            self.stream.write("\n")
            self.stream.flush()
