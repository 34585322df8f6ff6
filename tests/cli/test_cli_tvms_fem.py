"""``gearcosim tvms --method fem|both`` and ``gearcosim tvms-study``: outputs and one clear
line for every input the finite elements cannot take."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from gearcore.app.cli import main

BASE = """
[pair]
kind = "spur"
teeth = [19, 31]
module_mm = 3.2
face_width_mm = 38.1
bore_radius_mm = 17.5
[stiffness]
points_per_mesh = 16
mesh_periods = 2
torque_N_m = 100.0
"""


@pytest.fixture(autouse=True)
def private_cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path_factory.getbasetemp() / "xdg-cache"))


def run(tmp_path, text, *extra):
    spec = tmp_path / "spec.toml"
    spec.write_text(text)
    return main(["tvms", str(spec), "--out", str(tmp_path / "out.csv"), *extra])


def test_both_methods_side_by_side(tmp_path, capsys):
    assert run(tmp_path, BASE, "--method", "both", "--plot", str(tmp_path / "k.png")) == 0
    out = capsys.readouterr().out
    assert "[pe: potential energy]" in out and "[fem: finite elements (rfem, plane strain, T = 100 N.m)]" in out
    assert "difference from pe" in out
    with (tmp_path / "out.csv").open() as fh:
        header = next(csv.reader(fh))
    assert header == ["pinion_angle_rad", "gear_angle_rad", "pe_mesh_stiffness_N_per_m",
                      "fem_mesh_stiffness_N_per_m"]
    data = np.loadtxt(tmp_path / "out.csv", delimiter=",", skiprows=1)
    assert data.shape == (32, 4) and np.all(data[:, 3] > 0)
    assert (tmp_path / "k.png").stat().st_size > 10_000


def test_the_spec_selects_the_method_and_the_options_override_it(tmp_path, capsys):
    text = BASE + 'method = "fem"\nfem_load = "rfem"\n'
    assert run(tmp_path, text) == 0
    assert "[fem: finite elements (rfem," in capsys.readouterr().out
    assert run(tmp_path, text, "--fem-load", "cfem", "--torque", "50") == 0
    assert "(cfem, plane strain, T = 50 N.m)" in capsys.readouterr().out


@pytest.mark.parametrize("extra_spec, args, words", [
    ("", ["--method", "fem", "--torque", "-3"], "--torque = -3.0: must be a number > 0"),
    ('element_size_mm = 1.0\n', ["--method", "fem"], "stiffness.element_size_mm = 1.0: must be <= m_n / 10"),
    ('method = "fea"\n', [], "stiffness.method = 'fea': must be one of"),
    ('fem_plane = "axisym"\n', [], "stiffness.fem_plane = 'axisym'"),
    ('[[fault]]\nkind = "crack"\ngear = "pinion"\ntooth = 0\ndepth_mm = 1.0\ndepth_profile = "linear"\n',
     ["--method", "fem"], "fault[0].depth_profile = 'linear': the finite-element method cuts cracks of uniform depth only"),
])
def test_bad_finite_element_input_is_one_line(tmp_path, one_error_line, extra_spec, args, words):
    assert run(tmp_path, BASE + extra_spec, *args) == 2
    assert words in one_error_line()


def test_a_crack_on_a_bevel_pair_is_refused_by_the_finite_elements(tmp_path, one_error_line):
    bevel = ('[pair]\nkind = "bevel"\nteeth = [18, 36]\nmodule_mm = 4.25\nface_width_mm = 27.66\n'
             'bore_radius_mm = [12.0, 25.0]\n[[fault]]\nkind = "crack"\ngear = "pinion"\ntooth = 0\n'
             'depth_mm = 1.0\n')
    assert run(tmp_path, bevel, "--method", "fem") == 2
    assert "fault[0].kind = 'crack': the finite-element method takes breakage and spalls on a bevel pair" \
        in one_error_line()


def test_study_prints_its_table_and_writes_its_figure(tmp_path, capsys):
    assert main(["tvms-study", "--study", "torque", "--out", str(tmp_path / "st"),
                 "--points-per-mesh", "16"]) == 0
    out = capsys.readouterr().out
    assert "study torque" in out and "100 N.m" in out
    rows = [ln for ln in out.splitlines() if ln.startswith(("6 N.m", "100 N.m"))]
    lo, hi = (float(r.split()[2]) for r in rows)
    assert hi > lo  # seed 004 Fig. 14: stiffer at higher torque
    assert (tmp_path / "st" / "tvms_torque.png").is_file()
