"""Inputs that once gave a traceback or ate the memory or the disk: one line and exit 2,
checked before anything big is allocated, read or written."""

from __future__ import annotations

import os
import shutil
from collections import namedtuple
from pathlib import Path

import pytest

from gearcore.app.cli import main

ROOT = Path(__file__).resolve().parents[2]
SPEC = ROOT / "examples" / "seed004_stage2_chipped.toml"


def _one_line(capsys, argv, *needles):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("gearcosim: error: "), err
    for n in needles:
        assert n in err[0], err[0]


def test_deeply_nested_toml_is_one_line(capsys, tmp_path):
    # tomllib recursed per level: a 2995-line RecursionError
    deep = tmp_path / "deep.toml"
    deep.write_text("a = " + "[" * 5000 + "]" * 5000 + "\n")
    _one_line(capsys, ["tvms", str(deep), "--out", str(tmp_path / "o.csv")], "SPEC", "too deeply")
    (tmp_path / "sys").mkdir()
    (tmp_path / "sys" / "system.toml").write_text(deep.read_text())
    _one_line(capsys, ["run", str(tmp_path / "sys"), "--out", str(tmp_path / "o.csv")], "too deeply")
    big = tmp_path / "big.toml"
    with open(big, "wb") as f:  # sparse: nothing is written, and nothing must be read
        f.truncate(5 << 20)
    _one_line(capsys, ["tvms", str(big), "--out", str(tmp_path / "o.csv")], "SPEC", "at most")


@pytest.mark.parametrize("argv, needle", [
    (["--sample-rate", "1e12"], "1e+12 samples"),          # was a MemoryError
    (["--duration", "1e9"], "2.56e+13 samples"),           # streamed until the disk was full
])
def test_huge_runs_are_refused_before_they_start(capsys, tmp_path, monkeypatch, argv, needle):
    from gearcore.dynamics.reference import ReferenceModel

    def started(*args, **kwargs):  # where the old code went on to fill the memory or the disk
        raise AssertionError("the run started")

    monkeypatch.setattr(ReferenceModel, "simulate", started)
    out = tmp_path / "r.csv"
    _one_line(capsys, ["run", "two_stage_spur", *argv, "--out", str(out)], "--duration x --sample-rate", needle)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("engine", ["reference", "fmi"])
def test_a_result_that_would_not_fit_on_the_disk_is_refused_before_the_run(capsys, tmp_path, monkeypatch,
                                                                            engine):
    from gearcore.dynamics.reference import ReferenceModel
    from gearcore.fmi import build

    def started(*args, **kwargs):  # the old check came with the first chunk, after this
        raise AssertionError("the run started")

    monkeypatch.setattr(ReferenceModel, "simulate", started)
    monkeypatch.setattr(build, "build_all", started)
    usage = namedtuple("usage", "total used free")
    # 1 s at 25.6 kHz of about 60 columns of 17 bytes needs about 26 MB; 1 MB is free
    monkeypatch.setattr(shutil, "disk_usage", lambda p: usage(10**9, 10**9 - 10**6, 10**6))
    out = tmp_path / "r.csv"
    _one_line(capsys, ["run", "two_stage_spur", "--engine", engine, "--duration", "1.0", "--out", str(out)],
              "--out", "GB free")
    assert list(tmp_path.iterdir()) == []


def test_the_space_check_counts_the_columns_the_result_will_have():
    from gearcore.dynamics.reference import ReferenceModel
    from gearcore.dynamics.description import load_description

    model = ReferenceModel(load_description(ROOT / "system_models" / "two_stage_spur").build("healthy", ()))
    short = model.simulate(0.002, 25600.0)
    assert model.result_names() == short.names


def _table_spec(tmp_path, table: Path) -> Path:
    text = SPEC.read_text().split("[[fault]]")[0]
    spec = tmp_path / "t.toml"
    spec.write_text(text + f'[[fault]]\nkind = "table"\nfile = "{table.name}"\n')
    return spec


@pytest.mark.parametrize("make, needle", [
    (lambda p: p.write_bytes(b"\x00\x01\x02PK\x03\x04" * 1000), "header must name"),
    (lambda p: p.write_bytes(b"pinion_angle_rad,mesh_stiffness_N_per_m\n\xff\xfe,1\n"), "not a CSV text file"),
    (lambda p: open(p, "wb").truncate(2 << 30), "at most"),   # 2 GB, sparse: must not be read
])
def test_binary_or_huge_tables_are_one_line(capsys, tmp_path, make, needle):
    table = tmp_path / "fem.csv"
    make(table)
    spec = _table_spec(tmp_path, table)
    _one_line(capsys, ["tvms", str(spec), "--out", str(tmp_path / "o.csv")], "file", needle)


def test_export_osp_into_the_fmu_folder(capsys, tmp_path, monkeypatch):
    # it copied each FMU onto itself: shutil.SameFileError
    from gearcore.fmi import build, osp

    monkeypatch.setattr(osp, "build_all", lambda d: None)
    for kind in build.KINDS:
        (tmp_path / f"Gearcore{kind}.fmu").write_bytes(kind.encode())
    monkeypatch.setattr(build, "DEFAULT_FMU_DIR", tmp_path)
    assert main(["export-osp", "two_stage_spur", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "OspSystemStructure.xml").is_file()
    assert all((tmp_path / f"Gearcore{k}.fmu").read_bytes() == k.encode() for k in build.KINDS)
    assert not list(tmp_path.glob("*.part")) and not list(tmp_path.glob(".*.part"))
