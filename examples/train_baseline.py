"""A fault classifier on a sweep dataset's stored indicators, operating points held out.

Usage::

    gearcosim sweep examples/sweep_baseline.toml --out baseline
    python examples/train_baseline.py baseline [--label fault_kind]

Reads ``runs.parquet`` with plain pandas, takes the condition indicators and spectrum
lines of every mesh as features and the fault kind as the label, and trains a random
forest (scikit-learn: ``pip install gearcosim[ml]``).  It prints the accuracy on each
operating point (input speed and load) held out in turn while the classifier learns from
the others, their mean, and the accuracy on the dataset's own test split.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

import numpy as np
import pandas as pd

#: Feature columns: per-mesh indicators and spectrum lines (gearcore.dataset.store.signature_columns).
FEATURE = re.compile(r"^\w+\.(rms_\w+|crest_factor|kurtosis|fm0|fm4|m6a|m8a|na4|er|slf|ser|gmf\d+[+-]?\d*_\w+"
                     r"|shaft\dx_\w+)$")
OPERATING_POINT = ["system.input_speed_rpm", "load.torque_N_m"]


def features(runs: pd.DataFrame) -> list:
    """The feature columns present in the runs table."""
    return [c for c in runs.columns if FEATURE.match(c)]


def evaluate(path, label: str = "fault_kind", seed: int = 0) -> dict:
    """Leave-one-operating-point-out accuracy and the test-split accuracy.

    Returns
    -------
    dict
        ``folds`` (operating point -> accuracy), ``mean`` (their mean), ``test`` (accuracy
        on the ``split == "test"`` runs after training on ``train``; None without both),
        ``features`` (the columns used), ``runs`` (the ok runs used).
    """
    from sklearn.ensemble import RandomForestClassifier

    runs = pd.read_parquet(Path(path) / "runs.parquet")
    runs = runs[runs["status"] == "ok"].reset_index(drop=True)
    cols = features(runs)
    if not cols:
        raise SystemExit(f"{path}: no indicator columns (are the runs long enough for a signature?)")
    x = runs[cols].astype(float).fillna(0.0).to_numpy()
    y = runs[label].astype(str).to_numpy()
    points = runs[OPERATING_POINT].astype(float).apply(tuple, axis=1)

    def fit(train):
        return RandomForestClassifier(n_estimators=200, random_state=seed).fit(x[train], y[train])

    folds = {}
    for p in sorted(set(points)):
        test = (points == p).to_numpy()
        if test.all():
            continue
        folds[p] = float(np.mean(fit(~test).predict(x[test]) == y[test]))
    test_acc = None
    if {"train", "test"} <= set(runs["split"]):
        tr, te = (runs["split"] == "train").to_numpy(), (runs["split"] == "test").to_numpy()
        test_acc = float(np.mean(fit(tr).predict(x[te]) == y[te]))
    return {"folds": folds, "mean": float(np.mean(list(folds.values()))) if folds else float("nan"),
            "test": test_acc, "features": cols, "runs": int(len(runs))}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dataset")
    ap.add_argument("--label", default="fault_kind")
    args = ap.parse_args(argv)
    r = evaluate(args.dataset, args.label)
    print(f"{r['runs']} runs, {len(r['features'])} features, label {args.label}")
    for (rpm, torque), acc in r["folds"].items():
        print(f"held out {rpm:.0f} rpm, {torque:g} N.m: accuracy {acc:.3f}")
    print(f"mean accuracy, operating points held out: {r['mean']:.3f}")
    if r["test"] is not None:
        print(f"accuracy on the dataset's test split: {r['test']:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
