"""Interrupts (SIGINT, SIGTERM) turned into a clean stop of a long run.

While :func:`handled` is active, the first SIGINT or SIGTERM only records its name; the
engines look at :func:`requested` between chunks (the reference engine) or samples (the FMU
master) and stop there with a result marked partial, "interrupted by SIGTERM at t = ...".  A
second signal raises KeyboardInterrupt at once.  An interrupt inside an FMU's Python code
would otherwise surface as that FMU's failure.
"""

from __future__ import annotations

import contextlib
import signal

_requested: str | None = None


def requested() -> str | None:
    """Name of the signal received ("SIGINT", "SIGTERM"), or None."""
    return _requested


@contextlib.contextmanager
def handled():
    """Record SIGINT and SIGTERM instead of raising (main thread only; a no-op elsewhere)."""
    global _requested
    _requested = None

    def handler(signum, frame):
        global _requested
        if _requested is not None:
            raise KeyboardInterrupt
        _requested = signal.Signals(signum).name

    try:
        old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    except ValueError:  # not in the main thread
        yield
        return
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)
