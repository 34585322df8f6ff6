"""Sweep files: the design (grids, seeded draws), run ids, and bad files (one line, exit 2)."""

from __future__ import annotations

import math

import pytest

from gearcore.app.cli import main
from gearcore.dataset import load_sweep
from gearcore.base.errors import ParameterError

HEAD = """
[sweep]
system = "two_stage_spur"
duration_s = 0.1
"""


def test_grids_are_cartesian_products_and_their_union(sweep_file):
    spec = load_sweep(sweep_file(HEAD + """
        [[grid]]
        scenario = ["healthy"]
        "load.torque_N_m" = [20.0, 30.0]
        "system.input_speed_rpm" = [1500.0, 2000.0, 2896.0]
        [[grid]]
        scenario = ["chipped"]
        "fault[0].height_fraction" = [0.3, 0.6]
        """))
    runs = spec.runs()
    assert len(runs) == 2 * 3 + 2
    assert {r.scenario for r in runs} == {"healthy", "chipped"}
    assert runs[0].overrides == (("load.torque_N_m", 20.0), ("system.input_speed_rpm", 1500.0))
    assert len({r.run_id for r in runs}) == len(runs)
    assert spec.signals == ("stage2.pinion.y_acceleration_m_per_s2",)  # the system's signal


def test_seeded_draws_are_reproducible_in_range_and_crossed_with_the_grid(sweep_file):
    text = HEAD + """
        [grid]
        scenario = ["healthy", "chipped"]
        [random]
        count = 5
        seed = 11
        [random.params]
        "load.torque_N_m" = { uniform = [10.0, 40.0] }
        "stage2.mesh_damping_ratio" = { log_uniform = [0.02, 0.1] }
        "stage2.backlash_um" = { choice = [0.0, 5.0] }
        "motor.kp_N_m_s_per_rad" = { integers = [1, 3] }
        """
    a = load_sweep(sweep_file(text, "a.toml")).points()
    b = load_sweep(sweep_file(text, "b.toml")).points()
    assert a == b and len(a) == 10
    assert [p["load.torque_N_m"] for p in a[:5]] == [p["load.torque_N_m"] for p in a[5:]]
    for p in a:
        assert 10 <= p["load.torque_N_m"] <= 40 and 0.02 <= p["stage2.mesh_damping_ratio"] <= 0.1
        assert p["stage2.backlash_um"] in (0.0, 5.0) and p["motor.kp_N_m_s_per_rad"] in (1, 2, 3)
    other = load_sweep(sweep_file(text.replace("seed = 11", "seed = 12"), "c.toml")).points()
    assert other != a


def test_run_id_is_a_hash_of_the_parameters(sweep_file):
    base = HEAD + '[grid]\n"load.torque_N_m" = [20.0]\n'
    r1 = load_sweep(sweep_file(base, "a.toml")).runs()[0]
    r2 = load_sweep(sweep_file("# a comment\n" + base, "b.toml")).runs()[0]
    assert r1.run_id == r2.run_id and len(r1.run_id) == 16
    for change in (base.replace("0.1", "0.2"), base.replace("20.0", "21.0"),
                   base + "[noise]\nsnr_dB = 10.0\nseed = 1\n",
                   base.replace('duration_s = 0.1', 'duration_s = 0.1\nsample_rate_Hz = 12800.0'),
                   base.replace('duration_s = 0.1', 'duration_s = 0.1\nengine = "fmi"')):
        assert load_sweep(sweep_file(change, "c.toml")).runs()[0].run_id != r1.run_id


def test_every_run_is_built_up_front_and_the_first_bad_one_is_named(sweep_file):
    spec = load_sweep(sweep_file(HEAD + """
        [grid]
        scenario = ["chipped"]
        "fault[0].height_fraction" = [0.3, 1.7, 2.5]
        """))
    with pytest.raises(ParameterError) as exc:
        spec.validate()
    text = str(exc.value)
    assert text.startswith("fault[0].height_fraction = 1.7: ")
    assert "(run 1: scenario = 'chipped', fault[0].height_fraction = 1.7)" in text
    assert "\n" not in text


BAD = [
    ("[grid]\nscenario = ['healthy']\n", "", "sweep = None: missing"),
    ('[sweep]\nsystem = "nope"\nduration_s = 0.1\n[grid]\nscenario = ["healthy"]\n', None,
     "sweep.system = 'nope': no such system; packaged: "),
    ('[sweep]\nsystem = "two_stage_spur"\nduration_s = -1.0\n[grid]\nscenario = ["healthy"]\n', None,
     "sweep.duration_s = -1.0: must be a finite number > 0 s"),
    (HEAD + 'engine = "spice"\n[grid]\nscenario = ["healthy"]\n', None,
     "sweep.engine = 'spice': must be one of reference, fmi"),
    (HEAD + 'colour = 1\n', None, "sweep.colour = 1: unknown key; allowed: "),
    (HEAD + 'signals = ["stage2.nope_m"]\n[grid]\nscenario = ["healthy"]\n', None,
     "sweep.signals = 'stage2.nope_m': no such signal; two_stage_spur has "),
    (HEAD + '[grid]\nscenario = ["rusty"]\n', None, "grid.scenario = 'rusty': unknown; two_stage_spur has "),
    (HEAD + '[grid]\n"load.torque_N_m" = 20.0\n', None, "grid.load.torque_N_m = 20.0: must be a non-empty list"),
    (HEAD, None, "grid = None: the sweep needs a [grid] or a [random] design"),
    (HEAD + '[random]\ncount = 3\n[random.params]\n"load.torque_N_m" = { normal = [1.0, 2.0] }\n', None,
     "random.params.load.torque_N_m = 'normal': unknown distribution; allowed: uniform, log_uniform, choice, integers"),
    (HEAD + '[random]\ncount = 3\n[random.params]\n"load.torque_N_m" = { log_uniform = [0.0, 2.0] }\n', None,
     "random.params.load.torque_N_m.log_uniform = [0.0, 2.0]: must have 0 < low <= high"),
    (HEAD + '[random]\ncount = 0\n[random.params]\n"load.torque_N_m" = { uniform = [1.0, 2.0] }\n', None,
     "random.count = 0: must be >= 1 when random.params are given"),
    (HEAD + '[grid]\nscenario = ["healthy"]\n[noise]\nsnr_dB = "loud"\n', None,
     "noise.snr_dB = 'loud': must be a finite number, dB"),
    (HEAD + '[grid]\n"load.colour" = [1.0]\n', None, "--set = 'load.colour': unknown key for Load; allowed: "),
    (HEAD + '[grid]\nscenario = ["chipped"]\n"fault[0].height_fraction" = [0.5, 3.0]\n', None,
     "fault[0].height_fraction = 3.0: "),
    ("[sweep\n", None, "SWEEP = "),
]


@pytest.mark.parametrize("text,_unused,start", BAD, ids=[b[2][:30] for b in BAD])
def test_bad_sweep_file_one_line_exit_2(tmp_path, sweep_file, one_error_line, text, _unused, start):
    path = sweep_file(text)
    out = tmp_path / "ds"
    assert main(["sweep", str(path), "--out", str(out), "--no-progress"]) == 2
    line = one_error_line()
    assert line.startswith("gearcosim: error: " + start), line
    assert not out.exists()  # nothing ran, nothing written


def test_bad_combination_names_the_run(tmp_path, sweep_file, one_error_line):
    path = sweep_file(HEAD + '[grid]\nscenario = ["chipped"]\n"fault[0].height_fraction" = [0.5, 3.0]\n'
                      '"load.torque_N_m" = [20.0]\n')
    assert main(["sweep", str(path), "--out", str(tmp_path / "ds")]) == 2
    line = one_error_line()
    assert "(run 1: scenario = 'chipped', fault[0].height_fraction = 3.0, load.torque_N_m = 20.0)" in line


def test_noise_seed_is_recorded_per_run(sweep_file):
    spec = load_sweep(sweep_file(HEAD + '[grid]\n"load.torque_N_m" = [20.0, 21.0]\n[noise]\nsnr_dB = 20.0\nseed = 5\n'))
    a, b = spec.runs()
    assert a.noise_snr_dB == 20.0 and a.noise_seed != b.noise_seed
    assert not math.isnan(a.noise_seed)


def test_the_example_sweep_file_is_valid():
    from pathlib import Path

    spec = load_sweep(Path(__file__).resolve().parents[2] / "examples" / "sweep_chip_severity.toml")
    runs = spec.validate()
    assert len(runs) == 2 + 7 * 2 and spec.noise.snr_dB == 30.0
