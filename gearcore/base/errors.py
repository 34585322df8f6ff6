"""Exceptions and warnings raised by gearcore.

Every input problem is reported as one line naming the parameter, the value and what is
allowed, so a command-line front end can print it as it is.
"""

from __future__ import annotations


class GearcoreError(Exception):
    """Base class of every error gearcore raises on purpose."""


class InputError(GearcoreError, ValueError):
    """Bad input described by a ready one-line message (parameter, value, what is allowed)."""


class ParameterError(InputError):
    """A parameter is missing, of the wrong type or outside its allowed range.

    Parameters
    ----------
    name : str
        Name of the parameter (for file input, the dotted key, e.g. ``pair.teeth``).
    value : object
        The offending value as given.
    allowed : str
        What would have been accepted.
    """

    def __init__(self, name: str, value: object, allowed: str):
        self.name = name
        self.value = value
        self.allowed = allowed
        super().__init__(self._text())

    def _text(self) -> str:
        return f"{self.name} = {self.value!r}: {self.allowed}"

    def renamed(self, name: str) -> "ParameterError":
        """Return the same error reported under another parameter name."""
        return ParameterError(name, self.value, self.allowed)


class StepRefused(GearcoreError):
    """A communication step a co-simulated body cannot take; its state is left as it was, so
    the step may be retried smaller."""


class GeometryWarning(UserWarning):
    """A gear geometry that is valid but worth a second look (undercut, thin tip)."""


def mm(length_m: float) -> str:
    """A length in m written in mm for messages (people read gear sizes in mm)."""
    return f"{length_m * 1e3:.5g} mm"


def require(condition: bool, name: str, value: object, allowed: str) -> None:
    """Raise :class:`ParameterError` unless ``condition`` holds."""
    if not condition:
        raise ParameterError(name, value, allowed)

