"""What a sweep adds to a simulated run: the rig's channels and the descriptive columns.

- :func:`shaft_channels`: each shaft's integrated angle and once-per-revolution tachometer
  pulse, from the engine's shaft speeds (the test bench's encoder and key-phasor);
- :func:`apply_transfer`: the housing's transfer path from the gear centre to the sensor;
- :func:`operating_conditions`: speed, load and every component value that differs from
  the system's default, as columns;
- :func:`stiffness_severity`: a severity common to every fault kind, the drop of the mean
  and of the minimum (single-contact) mesh stiffness against the same stage without faults.

The models and their sources are in docs/datasets.md.
"""

from __future__ import annotations

import copy
import functools
import math

import numpy as np

#: Suffix of the engine's shaft speed signals.
SPEED = ".speed_rad_per_s"
ANGLE = ".angle_rad"
TACHO = ".tacho_pulse"


def shaft_channels(time: np.ndarray, signals: dict) -> dict:
    """Angle and tachometer pulse of every shaft with a speed signal.

    The angle is the trapezoidal integral of the speed from 0 rad at the first sample
    (the engine's angle state starts at 0); the pulse is 1 at the first sample of each new
    revolution (the angle crossing a multiple of 2 pi), 0 elsewhere, as a once-per-rev
    key-phasor read at the sample rate.

    Parameters
    ----------
    time : array
        Sample times, s.
    signals : dict
        The run's signals; every ``<body>.speed_rad_per_s`` gives ``<body>.angle_rad`` and
        ``<body>.tacho_pulse``.

    Returns
    -------
    dict
        Name -> float64 array, in the order of the speed signals.
    """
    t = np.asarray(time, dtype=float)
    out = {}
    for name, w in signals.items():
        if not name.endswith(SPEED):
            continue
        body = name[: -len(SPEED)]
        w = np.asarray(w, dtype=float)
        angle = np.concatenate(([0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) * np.diff(t))))
        rev = np.floor(angle / (2.0 * math.pi))
        pulse = np.zeros_like(angle)
        pulse[1:][np.diff(rev) != 0] = 1.0
        out[body + ANGLE] = angle
        out[body + TACHO] = pulse
    return out


def apply_transfer(x: np.ndarray, fs: float, modes: dict) -> np.ndarray:
    """The signal at the sensor: the sum of the modes' resonators driven by ``x``.

    Each mode is :func:`scipy.signal.iirpeak` at its frequency with ``Q = 1 / (2 zeta)``
    (unit gain at resonance), scaled by its residue.
    """
    from scipy import signal

    x = np.asarray(x, dtype=float)
    y = np.zeros_like(x)
    for f, z, r in zip(modes["frequency_Hz"], modes["damping_ratio"], modes["residue"]):
        b, a = signal.iirpeak(f, 1.0 / (2.0 * z), fs=fs)
        y += r * signal.lfilter(b, a, x)
    return y


def _flatten(tables: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in tables.items():
        if isinstance(v, dict):
            out.update(_flatten(v, f"{prefix}{k}."))
        elif not isinstance(v, list) and k not in ("type", "name", "description"):
            out[f"{prefix}{k}"] = v
    return out


def _effective_data(desc, scenario: str, set_texts) -> dict:
    """The description's data with the scenario's and the run's non-fault overrides."""
    from ..dynamics.description import _apply_override, parse_override

    data = copy.deepcopy(desc.data)
    sets = dict(desc.scenarios[scenario].get("set", {}))
    for text in set_texts:
        k, v = parse_override(text)
        sets[k] = v
    for k, v in sets.items():
        if not k.startswith("fault["):
            _apply_override(data, [], k, v)
    return data


def operating_conditions(desc, scenario: str, set_texts) -> dict:
    """Columns of the run's operating conditions, named by their ``--set`` keys.

    Always ``system.input_speed_rpm`` and the ``torque_N_m`` of every Load component;
    besides, every component or system value that differs from the description's default
    (a scenario's ``set`` or a run's override).
    """
    data = _effective_data(desc, scenario, set_texts)
    new = _flatten({"system": data["system"], **data["components"]})
    old = _flatten({"system": desc.data["system"], **desc.data["components"]})
    out = {"system.input_speed_rpm": new.get("system.input_speed_rpm")}
    for name, comp in data["components"].items():
        if comp.get("type") == "Load":
            out[f"{name}.torque_N_m"] = comp.get("torque_N_m", 0.0)
    for k, v in new.items():
        if k not in old or old[k] != v:
            out[k] = v
    return out


@functools.lru_cache(maxsize=32)
def _healthy_tables(system_dir: str, system_hash: str, scenario: str, set_texts: tuple) -> dict:
    """Stage -> (mean, min) stiffness of the stages without faults (cached per worker:
    the runs of a severity sweep share it)."""
    from ..dynamics.description import _build_system, load_description
    from ..dynamics.components import GearStage

    desc = load_description(system_dir)
    system = _build_system(_effective_data(desc, scenario, set_texts), [], desc.path)
    return {n: (float(np.mean(c.table.stiffness)), float(np.min(c.table.stiffness)))
            for n, c in system.components.items() if isinstance(c, GearStage)}


def stiffness_severity(system, system_dir: str, system_hash: str, scenario: str, set_texts) -> dict:
    """Severity columns of every faulty stage and their maxima over the stages.

    ``severity.<stage>.mean_stiffness_drop``: 1 - mean k / mean k of the same stage
    without faults; ``severity.<stage>.min_stiffness_drop``: the same for the minimum
    (the single-contact stiffness of a spur pair); ``severity.mean_stiffness_drop`` and
    ``severity.min_stiffness_drop``: the largest over the stages (0 for a healthy run).
    """
    from ..dynamics.components import GearStage

    # the fault overrides do not change the healthy stage: one cache entry per operating point
    healthy = _healthy_tables(str(system_dir), system_hash, scenario,
                              tuple(t for t in set_texts if not t.strip().startswith("fault[")))
    out = {"severity.mean_stiffness_drop": 0.0, "severity.min_stiffness_drop": 0.0}
    for n, c in system.components.items():
        if not isinstance(c, GearStage) or not c.stiffness.faults:
            continue
        k = c.table.stiffness
        mean_h, min_h = healthy[n]
        d_mean = 1.0 - float(np.mean(k)) / mean_h
        d_min = 1.0 - float(np.min(k)) / min_h
        out[f"severity.{n}.mean_stiffness_drop"] = d_mean
        out[f"severity.{n}.min_stiffness_drop"] = d_min
        out["severity.mean_stiffness_drop"] = max(out["severity.mean_stiffness_drop"], d_mean)
        out["severity.min_stiffness_drop"] = max(out["severity.min_stiffness_drop"], d_min)
    return out
