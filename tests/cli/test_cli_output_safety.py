"""Outputs never replace what is not a regular file, never go through a symbolic link, never
over an FMU the command reads, and a failed or doubly interrupted write leaves the previous
result and no temporary file (gearcore/base/outputs.py)."""

from __future__ import annotations

import errno
import os
import signal
import stat
import threading
import zipfile
from pathlib import Path

import numpy as np
import pytest

from gearcore.base import interrupt
from gearcore.app.cli import main

ROOT = Path(__file__).resolve().parents[2]
SPEC = ROOT / "examples" / "seed004_stage2_chipped.toml"


def _one_line(capsys, status, argv, *needles):
    assert main(argv) == status
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("gearcosim: error: "), err
    for n in needles:
        assert n in err[0], err[0]


def _node(tmp_path, kind):
    path = tmp_path / f"out_{kind}.csv"
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "symlink":
        target = tmp_path / "precious.txt"
        target.write_text("keep me\n")
        path.symlink_to(target)
    return path


@pytest.mark.parametrize("kind, needle", [("fifo", "a FIFO"), ("symlink", "symbolic link")])
def test_special_files_are_never_replaced(capsys, tmp_path, kind, needle):
    path = _node(tmp_path, kind)
    before = os.lstat(path)
    _one_line(capsys, 2, ["tvms", str(SPEC), "--out", str(path)], "--out", needle)
    after = os.lstat(path)
    assert stat.S_IFMT(after.st_mode) == stat.S_IFMT(before.st_mode) and after.st_ino == before.st_ino
    if kind == "symlink":
        assert (tmp_path / "precious.txt").read_text() == "keep me\n"


def test_a_device_is_never_replaced(capsys, tmp_path):
    # a null device of the test's own (as root the old code replaced the node given, so the
    # test must never name the system's /dev/null)
    node = tmp_path / "null"
    try:
        os.mknod(node, 0o666 | stat.S_IFCHR, os.makedev(1, 3))
    except PermissionError:
        pytest.skip("making a device node needs root (CAP_MKNOD)")
    _one_line(capsys, 2, ["tvms", str(SPEC), "--out", str(node)], "--out", "a device")
    assert stat.S_ISCHR(os.lstat(node).st_mode)


def test_export_ssp_through_a_symlink_is_refused(capsys, tmp_path):
    target = tmp_path / "precious.ssp"
    target.write_bytes(b"keep")
    link = tmp_path / "out.ssp"
    link.symlink_to(target)
    _one_line(capsys, 2, ["export-ssp", "two_stage_spur", "--out", str(link)], "symbolic link")
    assert target.read_bytes() == b"keep"


def test_an_fmu_the_command_reads_is_not_an_output(capsys, tmp_path, monkeypatch):
    from gearcore.fmi import build

    monkeypatch.setattr(build, "DEFAULT_FMU_DIR", tmp_path)
    fmu = tmp_path / "GearcoreShaft.fmu"
    fmu.write_bytes(b"PK an FMU")
    for argv in (["run", "two_stage_spur", "--engine", "fmi", "--duration", "0.01", "--out", str(fmu)],
                 ["export-ssp", "two_stage_spur", "--out", str(fmu)]):
        _one_line(capsys, 2, argv, "--out", "is the input")
        assert fmu.read_bytes() == b"PK an FMU"


def _full_disk(*args, **kwargs):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


def test_a_full_disk_is_one_line_and_leaves_no_part_file(capsys, tmp_path, monkeypatch):
    out = tmp_path / "r.csv"
    out.write_text("previous\n")
    (tmp_path / "r.json").write_text("{}\n")
    monkeypatch.setattr(np, "savetxt", _full_disk)
    _one_line(capsys, 2, ["run", "two_stage_spur", "--duration", "0.005", "--out", str(out)],
              "No space left on device")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.csv", "r.json"]
    assert out.read_text() == "previous\n"
    _one_line(capsys, 2, ["tvms", str(SPEC), "--out", str(out)], "No space left on device")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.csv", "r.json"]


def test_export_ssp_on_a_full_disk_keeps_the_previous_archive(capsys, tmp_path, monkeypatch):
    from gearcore.fmi import ssp

    out = tmp_path / "s.ssp"
    out.write_bytes(b"previous")
    monkeypatch.setattr(ssp, "build_all", lambda d: None)
    monkeypatch.setattr(ssp, "system_structure", lambda *a: b"<ssd/>")
    monkeypatch.setattr(zipfile.ZipFile, "writestr", _full_disk)
    _one_line(capsys, 2, ["export-ssp", "two_stage_spur", "--out", str(out)], "No space left on device")
    assert out.read_bytes() == b"previous" and [p.name for p in tmp_path.iterdir()] == ["s.ssp"]


def test_complete_results_and_sidecars_have_one_mode(tmp_path):
    assert main(["run", "two_stage_spur", "--duration", "0.005", "--out", str(tmp_path / "r.csv")]) == 0
    mask = os.umask(0)
    os.umask(mask)
    for name in ("r.csv", "r.json"):
        assert stat.S_IMODE(os.stat(tmp_path / name).st_mode) == 0o644 & ~mask, name


def test_a_second_signal_waits_until_a_result_is_in_place():
    # a second Ctrl-C that arrived just before the signal mask ran its Python handler inside
    # the block that renames the CSV and then its JSON: KeyboardInterrupt between the two
    from gearcore.base.outputs import deferred_signals

    done = []
    with interrupt.handled():
        handler = signal.getsignal(signal.SIGINT)
        handler(signal.SIGINT, None)                    # the first: recorded
        assert interrupt.requested() == "SIGINT"
        with pytest.raises(KeyboardInterrupt):
            with deferred_signals():
                done.append("csv")
                handler(signal.SIGINT, None)            # the second, run inside the block
                done.append("json")                     # still reached
        assert done == ["csv", "json"]


def test_plot_file_names_stay_inside_the_folder(tmp_path):
    # a component named "/abs/path" or "../x" names a signal, and the plot files after it
    from gearcore.dynamics.result import SimulationResult
    from gearcore.app.report import plot_result

    out = tmp_path / "r.csv"
    assert main(["run", "two_stage_spur", "--duration", "0.3", "--out", str(out)]) == 0
    result = SimulationResult.from_csv(out)
    some = next(iter(result.signals.values()))
    escape = tmp_path / "outside"
    for name in (f"{escape}/abs.a_measured", "../../escape.w_measured", ".hidden.a_measured"):
        result.signals[name] = some
        plots = tmp_path / "plots"
        files = plot_result(result, plots, signal=name, settle=0.0)
        assert files and all(Path(f).resolve().parent == plots.resolve() for f in files), files
        assert all(not Path(f).name.startswith(".") for f in files)
    assert not escape.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["plots", "r.csv", "r.json"]


def test_concurrent_builds_and_a_corrupted_fmu(tmp_path):
    from gearcore.fmi.build import build_fmu

    results, errors = [], []

    def build():
        try:
            results.append(build_fmu("Shaft", tmp_path))
        except BaseException as exc:  # noqa: BLE001 - the test reports any
            errors.append(repr(exc))

    threads = [threading.Thread(target=build) for _ in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors and sorted(b for _, b in results) == [False, False, True], (errors, results)
    assert not list(tmp_path.glob("*.part"))
    fmu = tmp_path / "GearcoreShaft.fmu"
    good = fmu.read_bytes()
    fmu.write_bytes(good[: len(good) // 2])               # truncated by a full disk, or replaced
    assert build_fmu("Shaft", tmp_path) == (fmu, True)    # rebuilt, not "up to date"
    assert fmu.read_bytes() == good


def test_a_second_ctrl_c_in_the_fmi_engine_does_not_blame_an_fmu(monkeypatch):
    # the second signal's KeyboardInterrupt is raised in whatever runs: inside an FMU's Python
    # code pythonfmu turns it into that FMU's failure, which the result then named as the cause
    from gearcore.fmi import steploop
    from gearcore.scenario import run_scenario

    run_samples, calls = steploop.run_samples, []

    def interrupted(*args):  # the master's compiled steps, a chunk of samples a call
        calls.append(args[5])
        if len(calls) == 5:
            handler = signal.getsignal(signal.SIGINT)
            handler(signal.SIGINT, None)                 # the first Ctrl-C: recorded
            try:
                handler(signal.SIGINT, None)             # the second, inside the FMU's code
            except KeyboardInterrupt:
                pass                                     # pythonfmu: fmi2Fatal
            return 0, args[5], steploop.STEP, 0          # so the FMU's step failed
        return run_samples(*args)

    monkeypatch.setattr(steploop, "run_samples", interrupted)
    with interrupt.handled():
        result = run_scenario("two_stage_spur", "healthy", "fmi", 0.002)
    assert len(calls) == 5, calls  # the run went through the patched loop and stopped there
    assert result.partial and result.message.startswith("interrupted at t ="), result.message
    assert "FMU" not in result.message
