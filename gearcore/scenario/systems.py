"""The seed systems shipped with gearcosim, found by name or by folder.

``system_models/<name>/`` of a source checkout holds the system descriptions; an installed
wheel carries copies as package data (``gearcore/_systems/<name>/``, written by setup.py's
build step), so ``gearcosim run two_stage_spur`` and ``gearcosim demo`` work from any folder.
"""

from __future__ import annotations

from pathlib import Path

from ..base.errors import ParameterError

_PACKAGED = Path(__file__).resolve().parents[1] / "_systems"
_CHECKOUT = Path(__file__).resolve().parents[2] / "system_models"


def names() -> list:
    """Names of the shipped systems."""
    for base in (_PACKAGED, _CHECKOUT):
        if base.is_dir():
            return sorted(p.name for p in base.iterdir() if (p / "system.toml").is_file())
    return []


def system_dir(path_or_name, key: str = "SYSTEM_DIR") -> Path:
    """The folder of a system: an existing path as it is, else a shipped system's name."""
    p = Path(path_or_name)
    if p.exists():
        return p
    for base in (_PACKAGED, _CHECKOUT):
        if (base / str(path_or_name) / "system.toml").is_file():
            return base / str(path_or_name)
    raise ParameterError(key, str(path_or_name),
                         f"must be a folder holding system.toml or a shipped system: {', '.join(names())}")
