"""A validation case's results table read back: which runs are r*'s, and a metric by seed and policy.

A case's sweep holds the ``none`` runs, the threshold grid (one ``threshold_s`` for every junction)
and the r* run, which sets each junction's threshold (``threshold_s.<J>``). :func:`rstar_rows` tells
the r* runs apart, :func:`saved_r_star` reads the thresholds they ran at, :func:`metric_by_seed`
gives the seeds × policies table the validation's statistics are computed on.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from platoonopt.errors import SimulationError

__all__ = ["metric_by_seed", "rstar_rows", "saved_r_star"]


def metric_by_seed(
    table: pd.DataFrame, metric: str, grid_s: Sequence[float], r_by_junction: Mapping[str, float]
) -> pd.DataFrame:
    """Seeds × policies (``none``, each grid r, ``r*``) of ``metric``."""
    thr = table[table["controller"] == "threshold"]
    per_junction = rstar_rows(thr, [f"threshold_s.{j}" for j in r_by_junction])
    columns: dict[Any, pd.Series] = {"none": _by_seed(table[table["controller"] == "none"], metric)}
    grid_rows = thr[~per_junction]
    at = grid_rows["threshold_s"].astype(float).to_numpy()
    for r in grid_s:
        columns[float(r)] = _by_seed(grid_rows[np.isclose(at, float(r), rtol=0, atol=1e-12)], metric)
    columns["r*"] = _by_seed(thr[per_junction], metric)
    frame = pd.DataFrame(columns)
    if frame.isna().any().any():
        raise SimulationError(f"incomplete runs: {frame.columns[frame.isna().any()].tolist()} miss a seed")
    return frame


def rstar_rows(table: pd.DataFrame, keys: Sequence[str] | None = None) -> pd.Series:
    """Which rows of a case's results table are r*'s: threshold runs that set every per-junction
    threshold of ``keys`` (default: every ``threshold_s.<J>`` column); the grid's set none."""
    keys = [k for k in table.columns if k.startswith("threshold_s.")] if keys is None else list(keys)
    if not keys or not all(k in table.columns for k in keys):  # no per-junction key: no r* run
        return pd.Series(False, index=table.index)
    return table[keys].notna().all(axis=1) & (table["controller"] == "threshold")


def saved_r_star(table: pd.DataFrame) -> dict[str, float]:
    """Junction id -> the r* (s) a case's saved results table ran at."""
    rows = table[rstar_rows(table)]
    return {k.split(".", 1)[1]: float(rows[k].iloc[0]) for k in table.columns if k.startswith("threshold_s.")}


def _by_seed(rows: pd.DataFrame, metric: str) -> pd.Series:
    return rows.drop_duplicates("seed").set_index("seed")[metric].astype(float)
