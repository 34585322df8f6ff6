"""A self-contained package: the wheel, installed into a fresh virtual environment outside the
checkout, runs demo, build-fmus, run --engine fmi and export-ssp from an empty folder.

The venv sees the dependencies (numpy, numba, FMPy ...: no network) of the environment the
tests run in, whether that is a venv of its own (the README's set-up) or the system
interpreter: a ``.pth`` file lists this process's site-packages folders.  (``venv
--system-site-packages`` would not do: made from a venv's interpreter, it shares the *base*
interpreter's packages, not the venv's.)  gearcosim itself comes from the wheel only: the
test checks that the imported gearcore lies in the new venv, not in the checkout.
"""

from __future__ import annotations

import os
import site
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _run(cmd, cwd, env, timeout=900):
    res = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert res.returncode == 0, (cmd, res.stdout[-2000:], res.stderr[-3000:])
    return res


def dependency_folders() -> list:
    """The site-packages folders this process imports from (a venv's own, the base or
    system ones it may share, the user's), the checkout excluded."""
    folders = [Path(p) for p in sys.path if Path(p).name in ("site-packages", "dist-packages")]
    folders += [Path(p) for p in site.getsitepackages()]
    if site.ENABLE_USER_SITE:
        folders.append(Path(site.getusersitepackages()))
    out = []
    for f in folders:
        if f.is_dir() and f not in out and ROOT not in f.parents:
            out.append(f)
    return out


def make_venv(venv: Path, env) -> Path:
    """A venv that imports this environment's dependencies and nothing of the checkout.

    The folders are plain lines of a ``.pth`` file: appended to sys.path after the venv's
    own site-packages, with their own ``.pth`` files left unprocessed, so the editable
    install of the checkout that the outer environment may hold is not picked up.
    """
    # without pip: this process's pip installs into it (pip --python), ensurepip is slow
    _run([sys.executable, "-m", "venv", "--without-pip", str(venv)], venv.parent, env)
    py = venv / "bin" / "python"
    own = _run([str(py), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
               venv.parent, env).stdout.strip()
    (Path(own) / "outer_environment.pth").write_text(
        "".join(f"{f}\n" for f in dependency_folders()), encoding="utf-8")
    return py


@pytest.fixture(scope="module")
def venv(tmp_path_factory):
    """One venv for the module: first checked empty of gearcore, then given the wheel."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH",)}
    d = tmp_path_factory.mktemp("wheel")
    return d / "venv", make_venv(d / "venv", env), env


def test_the_test_venv_sees_the_dependencies_of_this_environment(venv, tmp_path):
    """From a venv's interpreter or the system's: numpy, numba and FMPy import in the new venv
    from where this process imports them, gearcore does not import at all."""
    _, py, env = venv
    code = ("import importlib.util as u, sys; "
            "print(*[getattr(u.find_spec(m), 'origin', None) for m in sys.argv[1:]], sep='\\n')")
    mods = ["numpy", "numba", "fmpy", "gearcore"]
    found = _run([str(py), "-c", code, *mods], tmp_path, env).stdout.split("\n")
    import fmpy
    import numba
    import numpy
    for mod, where in zip((numpy, numba, fmpy), found):
        assert Path(where).resolve() == Path(mod.__file__).resolve(), (mod.__name__, where)
    assert found[3].strip() == "None", found[3]


def test_the_wheel_runs_every_command_outside_the_checkout(venv, tmp_path):
    venv, py, env = venv
    wheels = tmp_path / "wheels"
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(wheels),
          str(ROOT)], tmp_path, env)
    wheel = next(wheels.glob("gearcosim-*.whl"))
    names = zipfile.ZipFile(wheel).namelist()
    assert "gearcore/fmi/slaves/GearcoreGearMesh.py" in names
    assert "gearcore/_systems/two_stage_spur/system.toml" in names
    _run([sys.executable, "-m", "pip", "--python", str(py), "install", "--no-deps", "-q", str(wheel)],
         tmp_path, env)
    work = tmp_path / "empty"
    work.mkdir()
    env = {**env, "XDG_CACHE_HOME": str(tmp_path / "cache")}
    where = _run([str(py), "-c", "import gearcore; print(gearcore.__file__)"], work, env).stdout.strip()
    assert str(venv) in where and str(ROOT) not in where, where
    gc = [str(venv / "bin" / "gearcosim")]
    _run(gc + ["build-fmus", "--out", "fmus"], work, env)
    assert len(list((work / "fmus").glob("*.fmu"))) == 5
    _run(gc + ["run", "two_stage_spur", "--engine", "fmi", "--duration", "0.02", "--out", "r.csv"], work, env)
    assert (work / "r.csv").is_file() and (work / "r.json").is_file()
    _run(gc + ["export-ssp", "two_stage_spur", "--scenario", "chipped", "--out", "ts.ssp"], work, env)
    assert zipfile.is_zipfile(work / "ts.ssp")
    # 0.3 s: the 0.2 s after the 0.1 s settling give 5 Hz bins, fine enough for the 14 Hz
    # sidebands the demo table prints (it needs 2 bins between them); the report needs two
    # revolutions of the 14 Hz faulty shaft
    res = _run(gc + ["demo", "--duration", "0.3", "--out", "demo"], work, env)
    assert (work / "demo" / "report.html").is_file(), res.stdout[-1000:]
