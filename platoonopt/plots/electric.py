"""The electric study's figure: battery energy against the threshold, one panel per case."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from platoonopt.experiments.verdicts import CONFIDENCE, t_interval

__all__ = ["energy_change_figure"]


def energy_change_figure(cases: Mapping[str, tuple[pd.DataFrame, float]]) -> Figure:
    """Per case, E(r) − E(none) on the same seed (kWh) over the grid, with the r* runs beside it.

    ``cases`` maps a case's name to (seeds × policies of energy in Wh, as
    :func:`platoonopt.experiments.electric.energy_by_seed` returns it; r* in s). Points are means
    over seeds; bars their t intervals.
    """
    n = max(len(cases), 1)
    cols = 2 if n > 1 else 1
    rows = int(np.ceil(n / cols))
    fig = Figure(figsize=(5.5 * cols, 3.6 * rows), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False).ravel()
    for ax, (name, (frame, r_star_s)) in zip(axes, cases.items(), strict=False):
        grid = sorted(c for c in frame.columns if isinstance(c, float))
        ivs = [t_interval((frame[r] - frame["none"]).to_numpy() / 1000.0) for r in grid]
        _errorbar(ax, grid, ivs, "o-", "C0", "threshold rule on the grid")
        star = t_interval((frame["r*"] - frame["none"]).to_numpy() / 1000.0)
        _errorbar(ax, [r_star_s], [star], "D", "C3", f"analytic r* = {r_star_s:.1f} s")
        ax.axhline(0.0, color="0.6", lw=0.8)
        ax.set_title(name)
        ax.set_xlabel("threshold r (s)")
        ax.set_ylabel("E − E(none), battery (kWh)")
        ax.legend(fontsize="small")
    for ax in axes[len(cases) :]:
        ax.set_visible(False)
    fig.suptitle(
        f"Electric trucks: battery energy against no coordination, same seed "
        f"(mean, {CONFIDENCE:.0%} t interval over seeds)"
    )
    return fig


def _errorbar(ax, xs, ivs, fmt: str, color: str, label: str) -> None:
    means = np.array([iv.mean for iv in ivs])
    low = np.array([iv.low for iv in ivs])
    high = np.array([iv.high for iv in ivs])
    err = np.vstack([np.nan_to_num(means - low), np.nan_to_num(high - means)])
    ax.errorbar(xs, means, yerr=err, fmt=fmt, color=color, capsize=3, label=label)
