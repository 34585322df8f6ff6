"""The ``gearcosim tvms`` command: outputs, and one clear line for every bad input.

Bad input must end with exit status 2, a single ``gearcosim: error:`` line on stderr that
names the key, the value and what is allowed, and no traceback.
"""

from __future__ import annotations

import csv
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from gearcore.app.cli import main

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"

BASE = """
[pair]
kind = "spur"
teeth = [19, 31]
module_mm = 3.2
face_width_mm = 38.1
bore_radius_mm = 10.0
"""


def run(tmp_path, text, *extra):
    spec = tmp_path / "spec.toml"
    spec.write_text(text)
    return main(["tvms", str(spec), "--out", str(tmp_path / "out.csv"), *extra])


@pytest.mark.parametrize("name", sorted(p.name for p in EXAMPLES.glob("*.toml")
                                         if not p.name.startswith("sweep_")))  # sweep files: tests/dataset
def test_every_example_runs(tmp_path, capsys, name):
    out = tmp_path / "out.csv"
    assert main(["tvms", str(EXAMPLES / name), "--out", str(out)]) == 0
    line = capsys.readouterr().out.strip()
    assert "mean" in line and "contact ratio" in line
    with out.open() as fh:
        header = next(csv.reader(fh))
    assert header[:3] == ["pinion_angle_rad", "gear_angle_rad", "mesh_stiffness_N_per_m"]


def test_csv_covers_one_revolution_uniformly(tmp_path, capsys):
    assert run(tmp_path, BASE, "--points-per-mesh", "60") == 0
    data = np.loadtxt(tmp_path / "out.csv", delimiter=",", skiprows=1)
    angle = data[:, 0]
    # 19 teeth x 60 samples, uniform step, end point excluded: one revolution exactly
    assert angle.size == 19 * 60
    step = np.diff(angle)
    # rtol 1e-9: the CSV carries 11 significant digits
    assert np.allclose(step, 2 * math.pi / (19 * 60), rtol=1e-9)
    assert math.isclose(angle[-1] + step[0], 2 * math.pi, rel_tol=1e-9)
    # healthy 19/31 pair, eps_alpha 1.6: one or two pairs in contact at every sample, and the
    # stiffness steps with them (the double-contact samples are the stiffer ones)
    pairs = data[:, -1]
    assert set(np.unique(pairs)) == {1.0, 2.0}
    assert data[pairs == 2, 2].min() > data[pairs == 1, 2].max()


def test_plot_is_written(tmp_path, capsys):
    png = tmp_path / "tvms.png"
    text = BASE + '[[fault]]\nkind = "crack"\ngear = "pinion"\ntooth = 3\ndepth_mm = 2.0\n'
    assert run(tmp_path, text, "--plot", str(png)) == 0
    assert png.stat().st_size > 10_000
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    header = (tmp_path / "out.csv").read_text().splitlines()[0]
    assert "healthy_mesh_stiffness_N_per_m" in header


def test_gear_fault_covers_a_gear_revolution(tmp_path, capsys):
    text = BASE + '[[fault]]\nkind = "breakage"\ngear = "gear"\ntooth = 30\n'
    assert run(tmp_path, text, "--points-per-mesh", "20") == 0
    data = np.loadtxt(tmp_path / "out.csv", delimiter=",", skiprows=1)
    assert data.shape[0] == 31 * 20
    # rel_tol 1e-9: the CSV carries 11 significant digits
    assert math.isclose(data[-1, 1] + (data[1, 1] - data[0, 1]), 2 * math.pi, rel_tol=1e-9)


def test_table_fault_from_our_own_csv(tmp_path, capsys):
    assert run(tmp_path, BASE) == 0
    shutil.copy(tmp_path / "out.csv", tmp_path / "fem.csv")
    text = BASE + '[[fault]]\nkind = "table"\nfile = "fem.csv"\ngwma_sigma_deg = 0.5\n'
    assert run(tmp_path, text) == 0
    data = np.loadtxt(tmp_path / "out.csv", delimiter=",", skiprows=1)
    # GWMA keeps the mean of a periodic curve (Gaussian weights sum to one)
    assert math.isclose(data[:, 2].mean(), data[:, 3].mean(), rel_tol=1e-9)
    assert data[:, 2].max() < data[:, 3].max()


BAD = [
    # (spec text, key in the message, words of the allowed part)
    (BASE + "colour = 1\n", "pair.colour", "unknown key"),
    (BASE.replace("teeth = [19, 31]", "teeth = [3, 31]"), "pair.teeth[0]", ">= 5"),
    (BASE.replace("teeth = [19, 31]", 'teeth = "19/31"'), "pair.teeth", "list of two integers"),
    (BASE.replace("teeth = [19, 31]", "teeth = [19.5, 31]"), "pair.teeth[0]", "integer"),
    (BASE.replace("module_mm = 3.2", "module_mm = -3.2"), "pair.module_mm", "> 0"),
    (BASE.replace("face_width_mm = 38.1", "face_width_mm = 0"), "pair.face_width_mm", "> 0"),
    (BASE.replace("bore_radius_mm = 10.0", "bore_radius_mm = -1"), "pair.bore_radius_mm", ">= 0 mm"),
    (BASE.replace("bore_radius_mm = 10.0", "bore_radius_mm = 30"), "pair.bore_radius_mm", "root radius"),
    (BASE.replace('kind = "spur"', 'kind = "worm"'), "pair.kind", "'spur'"),
    (BASE + "addendum_coefficient = 0.45\n", "transverse contact ratio", ">= 1"),
    (BASE + "center_distance_mm = 79.0\n", "pair.center_distance_mm", "zero-backlash"),
    (BASE + "helix_angle_deg = 10\n", "pair.helix_angle_deg", "kind = 'helical'"),
    (BASE + '[material]\nyoungs_modulus_GPa = "steel"\n', "material.youngs_modulus_GPa", "number"),
    (BASE + "[material]\npoisson_ratio = 0.7\n", "material.poisson_ratio", "(0, 0.5)"),
    (BASE + '[[fault]]\nkind = "crack"\ndepth_mm = 9.0\n', "fault[0].depth_mm", "deeper than the tooth"),
    (BASE + '[[fault]]\nkind = "crack"\n', "fault[0].depth_mm", "missing"),
    (BASE + '[[fault]]\nkind = "spall"\nprofile_extent_mm = 9.0\nface_extent_mm = 5\n',
     "fault[0].profile_extent_mm", "larger than the flank"),
    (BASE + '[[fault]]\nkind = "spall"\nprofile_extent_mm = 2.0\nface_extent_mm = 50\n',
     "fault[0].face_extent_mm", "larger than the flank"),
    (BASE + '[[fault]]\nkind = "spall"\nprofile_extent_mm = 2.0\nface_extent_mm = 5\nprofile_center_mm = 3.0\n',
     "fault[0].profile_center_mm", "outside the involute flank"),
    (BASE + '[[fault]]\nkind = "breakage"\ntooth = 19\n', "fault[0].tooth", "does not exist"),
    (BASE + '[[fault]]\nkind = "breakage"\ngear = "gear"\ntooth = 31\n', "fault[0].tooth", "does not exist"),
    (BASE + '[[fault]]\nkind = "breakage"\nface_end_mm = 40\n', "fault[0].face_end_mm", "face width"),
    (BASE + '[[fault]]\nkind = "breakage"\ngear = "wheel"\n', "fault[0].gear", "'pinion'"),
    (BASE + '[[fault]]\nkind = "dent"\n', "fault[0].kind", "'crack'"),
    (BASE + '[[fault]]\nkind = "crack"\ndepth_mm = 1\nwidth_mm = 3\n', "fault[0].width_mm", "unknown key"),
    (BASE + '[[fault]]\nkind = "chipping"\nheight_fraction = 1.5\n', "fault[0].height_fraction", "(0, 1)"),
    (BASE + '[[fault]]\nkind = "chipping"\n', "fault[0].height_mm", "exactly one"),
    (BASE + '[[fault]]\nkind = "table"\nfile = "missing.csv"\n', "fault[0].file", "existing CSV"),
    (BASE + "[stiffness]\nslices = 0\n", "stiffness.slices", "in [1, 2000]"),
    ("[pair\n", "SPEC", "not valid TOML"),
    ("pair = 3\n", "pair", "must be a table"),
    ("[material]\n", "pair", "missing"),
]


@pytest.mark.parametrize("text,key,allowed", BAD, ids=[b[1] + ":" + b[2] for b in BAD])
def test_bad_input_one_line_exit_2(tmp_path, capsys, text, key, allowed, one_error_line):
    assert run(tmp_path, text) == 2
    line = one_error_line()
    assert key in line and allowed in line
    assert " = " in line  # the value is shown
    assert not (tmp_path / "out.csv").exists()


def test_missing_spec_file(tmp_path, capsys, one_error_line):
    assert main(["tvms", str(tmp_path / "nope.toml"), "--out", str(tmp_path / "o.csv")]) == 2
    assert "must be an existing TOML file" in one_error_line()


def test_output_folder_must_exist(tmp_path, capsys, one_error_line):
    assert run(tmp_path, BASE).__class__ is int
    spec = tmp_path / "spec.toml"
    assert main(["tvms", str(spec), "--out", str(tmp_path / "no" / "o.csv")]) == 2
    assert "--out" in one_error_line()


@pytest.mark.parametrize("flag", ["--slices", "--points-per-mesh"])
def test_bad_option_value_exits_2(tmp_path, capsys, flag):
    spec = tmp_path / "spec.toml"
    spec.write_text(BASE)
    with pytest.raises(SystemExit) as exc:
        main(["tvms", str(spec), "--out", str(tmp_path / "o.csv"), flag, "0"])
    assert exc.value.code == 2
    assert "must be an integer > 0" in capsys.readouterr().err


def test_undercut_is_a_warning_not_an_error(tmp_path, capsys):
    # 15 teeth, x = 0: the rack reaches 1.0 m below the pitch line, deeper than the
    # interference depth (z/2) sin^2(20 deg) = 0.877 m, so the pinion is undercut (ISO 21771)
    text = BASE.replace("teeth = [19, 31]", "teeth = [15, 19]")
    assert run(tmp_path, text) == 0
    err = capsys.readouterr().err
    assert "warning" in err and "undercut" in err
