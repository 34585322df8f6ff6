"""Mesh stiffness tabulated by an external source (e.g. FEM), resampled and smoothed.

Seed 004 (sec. 3.2) computes the TVMS by refined FEM, resamples it to the simulation
rate and smooths it with a Gaussian-weighted moving average (GWMA) "to mitigate rigid
transitions between double- and single-contact zones".  This module does the same for
a CSV of pinion angle against stiffness.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.ndimage import gaussian_filter1d

from ..base.errors import ParameterError, require

#: Largest stiffness table read, rows and bytes (a revolution at 0.01 deg is 36 000 rows).
MAX_TABLE_ROWS = 1_000_000
MAX_TABLE_BYTES = 64 << 20

ANGLE_COLUMNS = {"pinion_angle_rad": 1.0, "pinion_angle_deg": math.pi / 180.0,
                 "angle_rad": 1.0, "angle_deg": math.pi / 180.0}
STIFFNESS_COLUMNS = {"mesh_stiffness_N_per_m": 1.0, "stiffness_N_per_m": 1.0,
                     "mesh_stiffness_N_per_um": 1e6, "stiffness_N_per_um": 1e6}
SPANS = ("auto", "mesh", "revolution")


def gwma(values: np.ndarray, sigma_samples: float, periodic: bool = True) -> np.ndarray:
    """Gaussian-weighted moving average (seed 004, sec. 3.2).

    Each sample becomes the mean of its neighbours weighted by exp(-k^2 / (2 sigma^2)),
    k the distance in samples; the weights are truncated at 4 sigma and renormalised.
    ``periodic`` wraps the ends, as a curve over a whole revolution is periodic.
    """
    require(isinstance(sigma_samples, (int, float)) and sigma_samples >= 0.0, "sigma_samples",
            sigma_samples, "must be a number >= 0")
    if sigma_samples == 0.0:
        return np.asarray(values, dtype=float).copy()
    return gaussian_filter1d(np.asarray(values, dtype=float), sigma_samples,
                             mode="wrap" if periodic else "nearest", truncate=4.0)


@dataclass(frozen=True)
class TabulatedStiffness:
    """Mesh stiffness given as a table of pinion angle against stiffness.

    Parameters
    ----------
    angle : ndarray
        Pinion angles, rad, strictly increasing, starting at the table's origin.
    stiffness : ndarray
        Mesh stiffness, N/m, >= 0.
    span : {"auto", "mesh", "revolution"}
        What the table covers: one mesh period (repeated over the revolution) or one
        whole pinion revolution; "auto" decides from the last angle.
    smoothing_sigma : float
        GWMA standard deviation as a pinion angle, rad (0: no smoothing).
    source : str
        Where the table came from (file name), for reports.
    path : str, optional
        The CSV file it was read from (absolute), so that an FMU can read the same file.
    """

    angle: np.ndarray
    stiffness: np.ndarray
    span: str = "auto"
    smoothing_sigma: float = 0.0
    source: str = "table"
    path: str | None = None

    kind = "table"

    def __post_init__(self):
        a = np.asarray(self.angle, dtype=float)
        k = np.asarray(self.stiffness, dtype=float)
        require(a.ndim == 1 and a.size >= 4 and a.shape == k.shape, "table", f"{a.size} rows",
                "needs at least 4 rows of angle and stiffness")
        require(bool(np.all(np.isfinite(a)) and np.all(np.diff(a) > 0)), "table.angle",
                "not increasing", "angles must be finite and strictly increasing")
        require(bool(np.all(np.isfinite(k)) and np.all(k >= 0)), "table.stiffness",
                float(np.nanmin(k)) if np.isfinite(k).any() else "nan", "stiffness must be finite and >= 0 N/m")
        require(self.span in SPANS, "span", self.span, f"must be one of {', '.join(SPANS)}")
        require(isinstance(self.smoothing_sigma, (int, float)) and self.smoothing_sigma >= 0,
                "gwma_sigma", self.smoothing_sigma, "must be a number >= 0")

    @classmethod
    def from_csv(cls, path, span: str = "auto", smoothing_sigma: float = 0.0) -> "TabulatedStiffness":
        """Read a CSV with a header naming an angle and a stiffness column.

        Accepted angle columns: pinion_angle_rad, pinion_angle_deg, angle_rad, angle_deg;
        stiffness columns: mesh_stiffness_N_per_m, stiffness_N_per_m, and the same in
        N_per_um.  The CSV written by ``gearcosim tvms`` is accepted as it is.
        """
        p = Path(path)
        if not p.is_file():
            raise ParameterError("file", str(path), "must be an existing CSV file")
        size = p.stat().st_size
        if size > MAX_TABLE_BYTES:  # refused unread: memory stays bounded
            raise ParameterError("file", str(path), f"is {size} bytes; a stiffness table is at most "
                                                    f"{MAX_TABLE_BYTES} bytes ({MAX_TABLE_ROWS} rows)")
        # row by row into floats: memory is the table's numbers, whatever the file holds
        pairs = []
        try:
            with p.open(newline="", encoding="utf-8") as fh:
                reader = csv.reader(fh)
                header = [h.strip() for h in next(reader, [])]
                if not header:
                    raise ParameterError("file", str(path), "is empty; needs a header and rows")
                a_col = next((c for c in header if c in ANGLE_COLUMNS), None)
                k_col = next((c for c in header if c in STIFFNESS_COLUMNS), None)
                if a_col is None or k_col is None:
                    raise ParameterError("file", str(path),
                                         f"header must name an angle column ({', '.join(ANGLE_COLUMNS)}) "
                                         f"and a stiffness column ({', '.join(STIFFNESS_COLUMNS)})")
                ia, ik = header.index(a_col), header.index(k_col)
                for r in reader:
                    if not r:
                        continue
                    if len(pairs) == MAX_TABLE_ROWS:
                        raise ParameterError("file", str(path), f"has more than {MAX_TABLE_ROWS} rows")
                    try:
                        pairs.append((float(r[ia]), float(r[ik])))
                    except (ValueError, IndexError) as exc:
                        raise ParameterError("file", str(path),
                                             f"has a row that is not numeric ({str(exc)[:80]})") from None
        except (UnicodeDecodeError, csv.Error) as exc:  # a binary file: NUL bytes, not UTF-8
            raise ParameterError("file", str(path), f"is not a CSV text file ({type(exc).__name__}: "
                                                    f"{str(exc)[:80]})") from None
        data = np.array(pairs, dtype=float).reshape(-1, 2)
        if data.size == 0:
            raise ParameterError("file", str(path), "has no data rows")
        return cls(data[:, 0] * ANGLE_COLUMNS[a_col], data[:, 1] * STIFFNESS_COLUMNS[k_col],
                   span, smoothing_sigma, source=p.name, path=str(p.resolve()))

    def covered_angle(self) -> float:
        """Pinion angle the table covers: last minus first angle plus one step, rad."""
        step = float(np.median(np.diff(self.angle)))
        return float(self.angle[-1] - self.angle[0]) + step

    def resolved_span(self, teeth: int) -> str:
        """"mesh" or "revolution"; refuses a table that covers neither (within 2 %)."""
        mesh = 2.0 * math.pi / teeth
        covered = self.covered_angle()
        fits = {"mesh": abs(covered - mesh) <= 0.02 * mesh,
                "revolution": abs(covered - 2.0 * math.pi) <= 0.02 * 2.0 * math.pi}
        if self.span != "auto":
            require(fits[self.span], "table.angle", f"covers {math.degrees(covered):.4g} deg",
                    f"span = '{self.span}' needs one "
                    f"{'mesh period' if self.span == 'mesh' else 'revolution'} "
                    f"({math.degrees(mesh if self.span == 'mesh' else 2 * math.pi):.4g} deg) within 2 %")
            return self.span
        for span, ok in fits.items():
            if ok:
                return span
        raise ParameterError("table.angle", f"covers {math.degrees(covered):.4g} deg",
                             f"must cover one mesh period ({math.degrees(mesh):.4g} deg) or one "
                             "revolution (360 deg) within 2 %, counting one angle step past the last row")

    def resample(self, pinion_angle: np.ndarray, teeth: int) -> np.ndarray:
        """Stiffness at the given pinion angles: periodic linear interpolation, then GWMA.

        The table's period is one mesh period 2 pi / z_1 or one revolution 2 pi; its
        angles are taken relative to its first angle.
        """
        period = 2.0 * math.pi / teeth if self.resolved_span(teeth) == "mesh" else 2.0 * math.pi
        a = np.asarray(self.angle, dtype=float) - float(self.angle[0])
        require(a[-1] < period * (1 + 1e-9), "table.angle", float(self.angle[-1]),
                f"table spans more than its period {period:.6g} rad")
        out = np.interp(np.mod(pinion_angle, period), a, np.asarray(self.stiffness, float),
                        period=period)
        if self.smoothing_sigma > 0:
            step = float(pinion_angle[1] - pinion_angle[0])
            out = gwma(out, self.smoothing_sigma / step, periodic=True)
        return out
