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
_deferring = 0      # depth of deferred() blocks
_pending = False    # a second signal arrived inside one
_repeated = False   # a second signal arrived at all


def requested() -> str | None:
    """Name of the signal received ("SIGINT", "SIGTERM"), or None."""
    return _requested


def repeated() -> bool:
    """True once a second signal came (its KeyboardInterrupt may have surfaced as the failure
    of whatever code it hit, an FMU's Python code for one)."""
    return _repeated


@contextlib.contextmanager
def deferred():
    """Hold a second signal's KeyboardInterrupt back until the block ends (a result being put
    in place is then complete); raised at the end if one came."""
    global _deferring, _pending
    _deferring += 1
    try:
        yield
    finally:
        _deferring -= 1
    if not _deferring and _pending:
        _pending = False
        raise KeyboardInterrupt


@contextlib.contextmanager
def handled():
    """Record SIGINT and SIGTERM instead of raising (main thread only; a no-op elsewhere)."""
    global _requested, _pending, _repeated
    _requested, _pending, _repeated = None, False, False

    def handler(signum, frame):
        global _requested, _pending, _repeated
        if _requested is not None:
            _repeated = True
            if _deferring:
                _pending = True
                return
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
