"""Fault datasets: scenario sweeps run on Dask into a labelled, resumable Parquet dataset.

``load_sweep`` reads a sweep file (:mod:`gearcore.dataset.spec`), ``run_sweep`` runs it
(:mod:`gearcore.dataset.run`), ``open_dataset`` reads the result as pandas
(:mod:`gearcore.dataset.store`).
"""

from .run import SweepSummary, execute_run, run_sweep
from .spec import RunSpec, SweepSpec, load_sweep, parse_sweep
from .store import Dataset, export_mat, open_dataset

__all__ = ["Dataset", "export_mat", "RunSpec", "SweepSpec", "SweepSummary", "execute_run", "load_sweep",
           "open_dataset", "parse_sweep", "run_sweep"]
