"""Build steps beyond the metadata in pyproject.toml.

* ``gearcore.fmi.native._fmi2guard`` is the FMI 2.0 guard shim that ``gearcore.fmi.build``
  puts in front of pythonfmu's binary in every FMU.  It is compiled as an
  extension so that ``pip install`` (editable or wheel) builds it; it is never imported.
* The seed systems (``system_models/<name>/system.toml`` and ``README.md``) are copied into
  the built package as ``gearcore/_systems/<name>/``, so that an installed wheel runs them by
  name (:mod:`gearcore.scenario.systems`); a source checkout reads ``system_models/`` itself.
"""

import shutil
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_py import build_py as _build_py


class build_py(_build_py):
    def run(self):
        super().run()
        src = Path(__file__).resolve().parent / "system_models"
        dst = Path(self.build_lib) / "gearcore" / "_systems"
        for folder in sorted(p for p in src.iterdir() if (p / "system.toml").is_file()):
            (dst / folder.name).mkdir(parents=True, exist_ok=True)
            for name in ("system.toml", "README.md"):
                if (folder / name).is_file():
                    shutil.copy2(folder / name, dst / folder.name / name)


setup(
    cmdclass={"build_py": build_py},
    ext_modules=[Extension(
        "gearcore.fmi.native._fmi2guard", ["gearcore/fmi/native/fmi2guard.c", "gearcore/fmi/native/pyruntime.c"],
        libraries=["dl", "pthread", "m"],
        # without a C compiler gearcosim still installs; only building FMUs then fails,
        # naming the missing shim (gearcore.fmi.build.guard_binary)
        optional=True,
        # -fvisibility=hidden: only the EXPORT-marked fmi2* functions leave the binary
        extra_compile_args=["-std=c99", "-fvisibility=hidden", "-Wall", "-Wextra"],
        # -z nodelete: a host may dlclose and reload the FMU binary while instances live
        # (ecos does, once per instance); the shim's bookkeeping must survive that, as
        # pythonfmu's binary, which the shim never closes, does
        extra_link_args=["-Wl,-z,nodelete"],
    )],
)
