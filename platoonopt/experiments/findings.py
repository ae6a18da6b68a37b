"""The paper's evaluation findings for Figs. 3 and 4, each as a computed check on a reproduction table.

One function per figure takes the experiment's results table (as :func:`platoonopt.sweep.run.sweep`
returns it) and returns :class:`~platoonopt.experiments.report.Finding` rows, judged by the
seed-paired rules of :mod:`platoonopt.experiments.verdicts`. The claims quote the paper's sections
"Threshold-based Control at One Junction" and "Homogeneous Threshold at All Junctions"; Figs. 5 and 6
are in :mod:`platoonopt.experiments.findings_mixed`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

from platoonopt.experiments.report import (
    Finding,
    combine,
    finding,
    interior_minimum,
    paired_change,
    seed_means,
)
from platoonopt.experiments.verdicts import (
    DIFFERENCE_TEST,
    combine_verdicts,
    difference_verdict,
    fmt_num,
    sign_verdict,
    slope_verdict,
    t_interval,
)
from platoonopt.params import RunParams
from platoonopt.sweep.store import ok_runs

TOTAL_FUEL_G = "total_fuel_g"
THRESHOLD_S = "threshold_s"
ARGMIN_TEST = "argmin of the seed means"


def threshold_runs(table: pd.DataFrame) -> pd.DataFrame:
    """The runs of the threshold rule (not the uncoordinated reference runs)."""
    return table[table["controller"].astype(str) == "threshold"]


def _slope(fig: str, claim: str, table: pd.DataFrame, x: str, y: str, expected: str, what: str, unit: str):
    return finding(fig, claim, slope_verdict(table, x, y, expected, what, unit))


# --- Fig. 3 ---------------------------------------------------------------------------------------


def fig3_analytic(table: pd.DataFrame, params: RunParams, thresholds_s: np.ndarray) -> pd.DataFrame:
    """Analytic counterpart of Fig. 3: predicted change of total fuel against threshold 0.

    For each D2, N·E[ΔTC](r) with E[ΔTC] the expected cost per CAV under Poisson arrivals
    (:func:`platoonopt.analysis.threshold.expected_cost_g`, which extends the paper's eq.
    ``Eq:final_fuel_consumption`` from one pair to platoons), N and the arrival rate taken from the
    uncoordinated runs (vehicles per run and per hour). Columns ``d2_m, threshold_s,
    predicted_change_g, optimal_threshold_s, arrival_rate_vph, closed_loop_threshold_s`` (the last:
    :func:`platoonopt.analysis.closed_loop.closed_loop_threshold` at that rate, the toolkit's answer).
    """
    from platoonopt.analysis.closed_loop import ClosedLoopJunction, closed_loop_threshold
    from platoonopt.analysis.threshold import expected_cost_g, optimal_threshold
    from platoonopt.fuel import FuelModel

    fuel = FuelModel.from_sumo(params.cav_emission_class)
    ref = ok_runs(table)
    ref = ref[np.isclose(ref[THRESHOLD_S].astype(float), 0.0)]
    if ref.empty or "vehicles" not in ref.columns:
        return pd.DataFrame(columns=_FIG3_COLUMNS)
    n_vehicles = float(ref["vehicles"].mean())
    rate_vph = n_vehicles / params.duration_s * 3600.0
    kw: dict[str, Any] = dict(
        accel_mps2=params.accel_mps2,
        decel_mps2=params.decel_mps2,
        gap_s=params.platoon_gap_s,
        max_platoon_size=params.max_platoon_size,
    )
    rows = []
    for d2 in sorted(ok_runs(table)["d2_m"].unique()):
        args = (fuel, params.d1_m, float(d2), params.v0_mps, params.v_cap_mps, params.eta)
        best = optimal_threshold(*args, arrival_rate_vph=rate_vph, **kw)
        junction = ClosedLoopJunction.from_params(
            params, d1_m=params.d1_m, d2_m=float(d2), arrival_rate_vph=rate_vph
        )
        closed = closed_loop_threshold(fuel, junction).optimal_threshold_s
        for r in thresholds_s:
            cost = expected_cost_g(float(r), *args, rate_vph, **kw) if r > 0 else 0.0
            rows.append((float(d2), float(r), n_vehicles * cost, best.optimal_threshold_s, rate_vph, closed))
    return pd.DataFrame(rows, columns=_FIG3_COLUMNS)


_FIG3_COLUMNS = [
    "d2_m",
    THRESHOLD_S,
    "predicted_change_g",
    "optimal_threshold_s",
    "arrival_rate_vph",
    "closed_loop_threshold_s",
]


def fig3(table: pd.DataFrame, params: RunParams | None = None) -> list[Finding]:
    fig = "Fig. 3"
    data = threshold_runs(table)
    means = seed_means(data, ["d2_m", THRESHOLD_S], TOTAL_FUEL_G)
    d2s = sorted(means["d2_m"].unique())
    if not d2s:
        return [Finding(fig, "effect of the cruising distance D2", "no successful runs", "n/a")]
    by_d2 = {d: data[data["d2_m"] == d] for d in d2s}
    out = [
        _slope(
            fig,
            f"D2 = {d2s[0]:g} m: total fuel increases with the threshold",
            by_d2[d2s[0]],
            THRESHOLD_S,
            TOTAL_FUEL_G,
            "increases",
            f"D2 = {d2s[0]:g} m: total fuel",
            "g/s",
        )
    ]
    parts = [
        _slope(fig, "", by_d2[d], THRESHOLD_S, TOTAL_FUEL_G, "decreases", f"D2 = {d:g} m: total fuel", "g/s")
        for d in d2s
        if d >= 3000
    ]
    out.append(combine(fig, "D2 = 3000 m and 5000 m: total fuel decreases as the threshold grows", parts))
    if 1000 in d2s:
        mid = means[means["d2_m"] == 1000]
        inside, at = interior_minimum(mid, THRESHOLD_S)
        out.append(
            Finding(
                fig,
                "D2 = 1000 m: fuel first decreases then increases (an optimal threshold exists)",
                f"minimum seed-mean fuel at threshold {at:g} s ({'inside' if inside else 'at the edge of'} "
                f"{fmt_num(mid[THRESHOLD_S].min())}-{fmt_num(mid[THRESHOLD_S].max())} s)",
                "yes" if inside else "no",
                ARGMIN_TEST,
                int(mid["n"].min()),
            )
        )
    if params is not None:
        out.extend(_fig3_vs_analytic(fig, data, means, params))
    return out


def _fig3_vs_analytic(fig: str, data: pd.DataFrame, means: pd.DataFrame, params: RunParams) -> list[Finding]:
    grid = np.sort(means[THRESHOLD_S].unique())
    model = fig3_analytic(data, params, grid)
    claim = "the trends are consistent with eq. ΔTC (ΔF1 dominates for small D2, ΔF2 for large D2)"
    if model.empty:
        return [Finding(fig, claim, "no uncoordinated runs to compare", "n/a", DIFFERENCE_TEST)]
    change = paired_change(data, TOTAL_FUEL_G)
    consistent = [_consistent_in_d2(change, model, d2) for d2 in sorted(model["d2_m"].unique())]
    verdict = combine_verdicts([v for v, _, _ in consistent])
    ours = (
        "; ".join(text for _, text, _ in consistent)
        + " (per threshold r > 0: the simulated change against threshold 0 has the model's sign when "
        "its CI excludes zero on that side)"
    )
    seeds = min((n for _, _, n in consistent), default=0)
    out = [Finding(fig, claim, ours, verdict, DIFFERENCE_TEST + " per (D2, r)", seeds)]
    return [
        *out,
        _fig3_optimum(
            fig,
            means,
            model,
            grid,
            "optimal_threshold_s",
            "the optimal threshold can be calculated from eq. ΔTC",
        ),
        _fig3_optimum(
            fig,
            means,
            model,
            grid,
            "closed_loop_threshold_s",
            "(platoonopt) the closed-loop model's threshold is the simulated optimum",
        ),
    ]


def _consistent_in_d2(change: pd.DataFrame, model: pd.DataFrame, d2: float) -> tuple[str, str, int]:
    """Within one D2: does the simulated change vs threshold 0 have the sign of N·E[ΔTC] at every r > 0?"""
    sim = change[(change["d2_m"] == d2) & (change[THRESHOLD_S] > 0)]
    cells, seeds = [], []
    for r, part in sim.groupby(THRESHOLD_S):
        predicted = model[(model["d2_m"] == d2) & np.isclose(model[THRESHOLD_S], r)]["predicted_change_g"]
        if predicted.empty:
            continue
        interval = t_interval(part.groupby("seed")[f"d_{TOTAL_FUEL_G}"].mean().to_numpy())
        expected = "positive" if float(predicted.iloc[0]) > 0 else "negative"
        cells.append(sign_verdict(interval, expected))
        seeds.append(interval.seeds)
    counts = {v: cells.count(v) for v in ("yes", "no", "inconclusive")}
    text = (
        f"D2 = {d2:g} m: model's sign in {counts['yes']} of {len(cells)} thresholds, the other sign in "
        f"{counts['no']}, undecided in {counts['inconclusive']}"
    )
    return combine_verdicts(cells), text, min(seeds, default=0)


def _fig3_optimum(
    fig: str, means: pd.DataFrame, model: pd.DataFrame, grid: np.ndarray, column: str, claim: str
) -> Finding:
    """Whether the model's optimum (``column`` of ``model``) is within one grid step of the simulated one."""
    step = float(np.min(np.diff(grid))) if len(grid) > 1 else math.inf
    texts, hits = [], 0
    for d2, part in means.groupby("d2_m"):
        sim_opt = float(part[THRESHOLD_S].iloc[int(np.argmin(part["mean"].to_numpy()))])
        ana = float(model[model["d2_m"] == d2][column].iloc[0])
        ana_on_grid = float(np.clip(ana, grid.min(), grid.max()))
        hit = abs(sim_opt - ana_on_grid) <= step + 1e-9
        hits += hit
        texts.append(f"D2 = {d2:g} m: simulated {sim_opt:g} s, analytic {ana:.1f} s")
    n = means["d2_m"].nunique()
    return Finding(
        fig,
        claim,
        "; ".join(texts) + f" (within one grid step of {step:g} s in {hits} of {n})",
        "yes" if hits == n else "partly" if hits else "no",
        ARGMIN_TEST + " against the analytic optimum",
        int(means["n"].min()),
    )


# --- Fig. 4 ---------------------------------------------------------------------------------------


def with_none(runs: pd.DataFrame, none: pd.DataFrame) -> pd.DataFrame:
    """``runs`` joined with the uncoordinated run of the same seed (column ``total_fuel_g_none``).

    Without a controller D1 only moves the detectors, so one uncoordinated run per seed serves every
    D1; when the uncoordinated runs were made per D1, they are matched on D1 too."""
    keys = ["d1_m", "seed"] if "d1_m" in none.columns and none["d1_m"].notna().any() else ["seed"]
    return runs.merge(none[[*keys, TOTAL_FUEL_G]], on=keys, suffixes=("", "_none"))


def fig4a(table: pd.DataFrame) -> list[Finding]:
    fig = "Fig. 4a"
    data = threshold_runs(table)
    d1s = sorted(ok_runs(data)["d1_m"].unique())
    parts = [
        _slope(
            fig,
            "",
            data[data["d1_m"] == d],
            THRESHOLD_S,
            TOTAL_FUEL_G,
            "decreases",
            f"D1 = {d:g} m: total fuel",
            "g/s",
        )
        for d in d1s
    ]
    out = [
        combine(
            fig, "total fuel decreases as the threshold grows (same threshold at all 5 junctions)", parts
        ),
        _below_none(fig, table, data),
    ]
    coordinated = data[data[THRESHOLD_S] > 0]
    out.append(
        _slope(
            fig,
            "a longer D1 decreases total fuel",
            coordinated,
            "d1_m",
            TOTAL_FUEL_G,
            "decreases",
            "total fuel (mean over thresholds > 0)",
            "g/m",
        )
    )
    out.append(
        _slope(
            fig,
            "a longer D1 increases the chance of forming platoons",
            coordinated,
            "d1_m",
            "platoons_formed",
            "increases",
            "platoons formed (mean over thresholds > 0)",
            "per m",
        )
    )
    return out


def _below_none(fig: str, table: pd.DataFrame, data: pd.DataFrame) -> Finding:
    """At the largest threshold, the per-seed saving against no platooning (mean over D1) is positive."""
    claim = "total fuel is significantly less than without platooning"
    none = ok_runs(table[table["controller"].astype(str) == "none"])
    ok = ok_runs(data)
    top = float(ok[THRESHOLD_S].max()) if len(ok) else math.nan
    pairs = with_none(ok[np.isclose(ok[THRESHOLD_S].astype(float), top)], none)
    if pairs.empty:
        return Finding(fig, claim, "no pairs with an uncoordinated run", "n/a")
    saving = (pairs[f"{TOTAL_FUEL_G}_none"] - pairs[TOTAL_FUEL_G]) / pairs[f"{TOTAL_FUEL_G}_none"] * 100
    per_seed = saving.groupby(pairs["seed"]).mean()
    what = f"saving against no platooning at threshold {top:g} s (mean over D1)"
    return finding(fig, claim, difference_verdict(per_seed, "positive", what, "%"))


def fig4b(table: pd.DataFrame) -> list[Finding]:
    fig = "Fig. 4b"
    data = threshold_runs(ok_runs(table)).copy()
    if data.empty:
        return [Finding(fig, "effect of the CAV share", "no successful runs", "n/a")]
    data["fuel_per_cav_g"] = data[TOTAL_FUEL_G] / data["cavs"].where(data["cavs"] > 0)
    coordinated = data[data[THRESHOLD_S] > 0]
    out = [
        _slope(
            fig,
            "share-normalised fuel decreases as the share grows (read as fuel per CAV: the paper's "
            "total fuel × share grows with the share squared and cannot fall)",
            coordinated,
            "cav_ratio",
            "fuel_per_cav_g",
            "decreases",
            "fuel per CAV (mean over thresholds > 0)",
            "g per unit share",
        )
    ]
    change = paired_change(data, TOTAL_FUEL_G)
    change = change[change[THRESHOLD_S] > 0].copy()
    change["saving_pct"] = (
        -change[f"d_{TOTAL_FUEL_G}"] / (change[TOTAL_FUEL_G] - change[f"d_{TOTAL_FUEL_G}"]) * 100
    )
    out.append(
        _slope(
            fig,
            "more platoons provide more benefit (the saving grows with the share)",
            change,
            "cav_ratio",
            "saving_pct",
            "increases",
            "saving vs threshold 0, same seed (%, mean over thresholds > 0)",
            "% per unit share",
        )
    )
    return out
