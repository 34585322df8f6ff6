"""Scenario running, above the engines: build a system from its description, check its
operating point, run it on the reference engine or as FMUs, and record the provenance.

This layer sits above :mod:`gearcore.dynamics` and :mod:`gearcore.fmi` (docs/architecture.md,
"Layers"): the engines never import it, and it is the only place that chooses between them.
"""

from __future__ import annotations

import math
import time

from ..signals.analysis import default_settle
from ..dynamics.description import load_description
from ..dynamics.plausibility import check_operating_point
from ..dynamics.reference import ReferenceModel
from ..dynamics.result import SimulationResult
from ..base.errors import ParameterError
from ..base.fields import check_number
from .systems import system_dir as resolve

from ..base.choices import ENGINES  # noqa: E402


def mesh_kinematics(model: ReferenceModel) -> dict:
    """Mesh and shaft frequencies (Hz), tooth counts and tooth faults of every mesh at the
    operating point; each fault as data, ``{"kind", "gear", "tooth"}`` (docs/architecture.md:
    fault identity travels as data, not as a sentence)."""
    out = {}
    for name, stage in model.system.stages.items():
        fp = model.operating_point.speed_of(f"{name}.pinion.phi") / (2.0 * math.pi)
        fg = model.operating_point.speed_of(f"{name}.gear.phi") / (2.0 * math.pi)
        z1, z2 = stage.teeth
        out[name] = {"mesh_frequency_Hz": z1 * fp, "pinion_shaft_Hz": fp, "gear_shaft_Hz": fg,
                     "teeth": [z1, z2],
                     "faults": [{"kind": f.kind, "gear": f.gear, "tooth": int(f.tooth)}
                                for f in stage.stiffness.faults]}
    return out


#: Most output samples of one run (65 min at 25.6 kHz; a CSV of some 50 GB): the bound is
#: checked before anything is allocated or computed.
MAX_SAMPLES = 100_000_000


def check_run_size(duration: float, sample_rate: float) -> int:
    """The samples of a run of ``duration`` s at ``sample_rate`` Hz; refuses a run of more
    than :data:`MAX_SAMPLES` (a ParameterError naming --duration and --sample-rate)."""
    check_number("--duration", duration, "s", min=0.0, min_open=True)
    check_number("--sample-rate", sample_rate, "Hz", min=0.0, min_open=True)
    samples = duration * sample_rate
    if not samples <= MAX_SAMPLES:
        raise ParameterError("--duration x --sample-rate", f"{duration:g} s x {sample_rate:g} Hz",
                             f"gives {samples:.3g} samples; at most {MAX_SAMPLES:.3g} in one run "
                             "(shorten the run or lower the rate)")
    return int(math.ceil(samples))


def run_scenario(system_dir, scenario: str = "healthy", engine: str = "reference",
                 duration: float | None = None, overrides=(), sample_rate: float | None = None,
                 progress=None, fmu_dir=None, steps_per_sample: int | None = None,
                 fmu_files: dict | None = None, sink=None, system=None) -> SimulationResult:
    """Simulate one scenario of a system description.

    Parameters
    ----------
    system_dir : path
        Folder holding ``system.toml``.
    scenario : str
        Scenario name.
    engine : {"reference", "fmi"}
        The monolithic reference engine, or the co-simulation of the system's FMUs
        (built first when missing or stale, into ``fmu_dir``).
    duration : float, optional
        Simulated time, s (default: the description's ``system.duration_s``).
    overrides : sequence of str
        ``KEY=VALUE`` parameter overrides (see :mod:`gearcore.dynamics.description`).
    sample_rate : float, optional
        Output rate, Hz (default: the description's, 25.6 kHz).
    progress : callable, optional
        ``progress(fraction)`` during the run.
    fmu_dir : path, optional
        fmi engine: where the FMUs are built (default ``build/fmus`` of the checkout).
    steps_per_sample : int, optional
        fmi engine: communication steps per output sample (default: see
        :meth:`gearcore.fmi.master.CoSimulation.run`).
    fmu_files : dict, optional
        fmi engine: component name -> your own FMU to run instead of the gearcore one.
    sink : callable, optional
        Streaming: each chunk of samples is passed to it as computed, and the result returned
        holds no samples (see :meth:`gearcore.dynamics.reference.ReferenceModel.simulate`).
        A sink with a ``prepare(names)`` method gets the result's columns before the run
        starts (and before any FMU is built), to refuse an output its disk cannot hold.
    system : System, optional
        The scenario's system with these overrides, already built (``desc.build``): its
        stiffness tables, once computed, are not computed again.

    Examples
    --------
    >>> from gearcore.scenario import run_scenario
    >>> r = run_scenario("system_models/two_stage_spur", "chipped", duration=0.05)
    >>> r.time.size, r.partial, r.info["engine"]
    (1280, False, 'reference')
    >>> f"{r['stage2.dte_m'].mean():.2e} m"    # the chipped stage 2 under 28.4 N.m, 50 ms
    '1.71e-06 m'
    """
    if engine not in ENGINES:
        raise ParameterError("--engine", engine, f"must be one of {', '.join(ENGINES)}")
    desc = load_description(resolve(system_dir))
    defaults = desc.defaults_for(scenario, overrides)
    system = desc.build(scenario, overrides) if system is None else system
    duration = defaults["duration"] if duration is None else duration
    fs = defaults["sample_rate"] if sample_rate is None else sample_rate
    check_run_size(duration, fs)
    t0 = time.perf_counter()
    model = ReferenceModel(system)  # built once: operating point, plausibility, both engines
    check_operating_point(model)
    if hasattr(sink, "prepare"):  # a streamed output is checked against its disk before any work
        sink.prepare(model.result_names())
    if engine == "fmi":
        from ..fmi.build import DEFAULT_FMU_DIR, build_all
        from ..fmi.master import CoSimulation

        fmu_dir = DEFAULT_FMU_DIR if fmu_dir is None else fmu_dir
        build_all(fmu_dir)
        cosim = CoSimulation(system, fmu_dir, fmu_files, reference=model)
        result = cosim.run(duration, fs, steps_per_sample, progress=progress, sink=sink)
    else:
        result = model.simulate(duration, fs, progress=progress, sink=sink)
    result.info.update({
        "system": desc.name, "scenario": scenario, "engine": engine,
        "description": desc.scenarios[scenario].get("description", ""),
        "overrides": list(overrides), "duration_s": duration,
        "settle_s": default_settle(defaults["settle"], duration),
        "default_signal": defaults["signal"], "meshes": mesh_kinematics(model),
        "static_mesh_force_N": dict(zip(model.operating_point.mesh_names,
                                        map(float, model.operating_point.mesh_force))),
        "mean_mesh_stiffness_N_per_m": dict(zip(model.mesh_names, map(float, model.m_mean_k))),
        "run_time_s": time.perf_counter() - t0,
    })
    return result
