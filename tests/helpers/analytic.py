"""Analytic answers several test modules use: thresholds by value of time, synthetic sweep rows."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from platoonopt.analysis.closed_loop import ClosedLoopJunction, closed_loop_threshold
from platoonopt.analysis.size_thresholds import closed_loop_size_thresholds


def thresholds_by_value_of_time(
    fuel_model: Any, junction: Mapping[str, Any], values_g_per_s=(0.0, 0.5)
) -> dict[float, tuple[float, tuple[float, ...]]]:
    """value of time -> (the closed-loop threshold r*, the thresholds by position r(k)) at ``junction``
    (keyword arguments of :class:`ClosedLoopJunction`)."""
    out = {}
    for vot in values_g_per_s:
        j = ClosedLoopJunction(**junction, value_of_time_g_per_s=vot)
        single = closed_loop_threshold(fuel_model, j).optimal_threshold_s
        out[vot] = (single, closed_loop_size_thresholds(fuel_model, j, single).thresholds_s)
    return out


def policy_row(policy: object, seed: int, r_star_s: float) -> dict[str, Any]:
    """The sweep-table columns of one run of ``validate``'s plan: ``policy`` is ``"none"``, a grid
    threshold (s) or ``"r*"`` (the threshold run with its per-junction key, junction J1)."""
    row: dict[str, Any] = {"seed": seed, "status": "ok", "threshold_s.J1": math.nan}
    if policy == "none":
        row.update(controller="none", threshold_s=math.nan)
    elif policy == "r*":
        row.update(controller="threshold", threshold_s=r_star_s, **{"threshold_s.J1": r_star_s})
    else:
        row.update(controller="threshold", threshold_s=float(policy))
    return row
