"""A plain-text progress bar on stderr for long runs."""

from __future__ import annotations

import sys
import time


class Progress:
    """Shows ``[#####.....]  50 %  t = 0.5 s`` on stderr once a run has taken ``after`` s.

    Parameters
    ----------
    label : str
        Text before the bar.
    total : float or None
        Simulated time of the whole run, s (shown next to the bar); None when not known
        (only the percentage is shown).
    after : float
        Wall time, s, before the bar appears (short runs stay quiet).
    stream : file, optional
        Where to write (default stderr).
    """

    def __init__(self, label: str, total: float | None, after: float = 2.0, stream=None):
        self.label = label
        self.total = total
        self.after = after
        self.stream = stream or sys.stderr
        self.t0 = time.perf_counter()
        self.shown = False

    def __call__(self, fraction: float) -> None:
        if time.perf_counter() - self.t0 < self.after and fraction < 1.0:
            return
        if not self.shown and fraction >= 1.0:
            return
        self.shown = True
        n = int(round(30 * min(max(fraction, 0.0), 1.0)))
        where = "" if self.total is None else f"  t = {fraction * self.total:.3f} s"
        self.stream.write(f"\r{self.label} [{'#' * n}{'.' * (30 - n)}] {100 * fraction:5.1f} %{where}")
        self.stream.flush()

    def close(self) -> None:
        if self.shown:
            self.stream.write("\n")
            self.stream.flush()
