"""The comparison of policies as a person reads it: table cells, caption, notes and figures.

Shared by the terminal table and Markdown of ``platoonopt compare`` and its HTML page
(:mod:`platoonopt.plots.html`). Figures import matplotlib only when drawn.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: Table columns: (summary key, header, format of a value).
SUMMARY_COLUMNS: tuple[tuple[str, str, str], ...] = (
    ("threshold_s", "r_s", "{:.2f}"),
    ("total_fuel_g", "fuel_g", "{:.0f}"),
    ("saving_vs_none_pct", "saving_%", "{:+.2f}"),
    ("completed_saving_vs_none_pct", "done_sav_%", "{:+.2f}"),
    ("delta_f1_g", "ΔF1_g", "{:+.0f}"),
    ("delta_f2_g", "ΔF2_g", "{:+.0f}"),
    ("platoons_formed", "platoons", "{:.1f}"),
    ("platooned_km", "plat_km", "{:.1f}"),
    ("mean_travel_time_s", "travel_s", "{:.1f}"),
    ("latency_ms_median", "lat_med_ms", "{:.2f}"),
    ("latency_ms_p99", "lat_p99_ms", "{:.1f}"),
    ("solver_failures", "failures", "{:.0f}"),
    ("collisions", "collisions", "{:.1f}"),
)
#: Columns added after fuel when travel time has a value (``value_of_time_g_per_s`` > 0).
TIME_COST_COLUMNS: tuple[tuple[str, str, str], ...] = (
    ("time_cost_g", "time_cost_g", "{:.0f}"),
    ("total_cost_g", "cost_g", "{:.0f}"),
    ("cost_saving_vs_none_pct", "cost_sav_%", "{:+.2f}"),
)
#: Columns added after the fuel saving when the trucks are electric.
ENERGY_COLUMNS: tuple[tuple[str, str, str], ...] = (
    ("total_energy_wh", "energy_wh", "{:.0f}"),
    ("energy_saving_vs_none_pct", "e_sav_%", "{:+.2f}"),
)


def caption(result: Any) -> str:
    p = result.inputs["params"]
    seeds = ", ".join(str(s) for s in result.seeds)
    return (
        f"{result.scenario} · seeds {seeds} · {p['duration_s']:g} s simulated · D1 {p['d1_m']:g} m, "
        f"D2 {p['d2_m']:g} m · CAV share {p['cav_ratio']:g} · means over seeds"
    )


def table_cells(result: Any) -> tuple[list[str], list[list[str]]]:
    """The header and one row of formatted cells per policy (energy beside fuel for electric trucks)."""
    columns = SUMMARY_COLUMNS
    if "total_energy_wh" in result.summary.columns:
        columns = (*SUMMARY_COLUMNS[:3], *ENERGY_COLUMNS, *SUMMARY_COLUMNS[3:])
    if value_of_time(result) > 0:
        columns = (*columns[:3], *TIME_COST_COLUMNS, *columns[3:])
    rows = [
        [str(r["policy"]), *(cell(r[key], fmt) for key, _, fmt in columns)]
        for r in result.summary.to_dict(orient="records")
    ]
    return ["policy", *(h for _, h, _ in columns)], rows


def notes(result: Any) -> list[str]:
    """The lines under the table: the clairvoyant bound, the best threshold against r*."""
    none_g = result.policy("none")["total_fuel_g"]
    bound = result.clairvoyant_bound_g
    mpc_gap, best_gap = (result.policy(n)["above_bound_g"] for n in ("mpc", "threshold_best"))
    a = result.analytic
    agree = "yes" if result.analytic_within_one_grid_step else "no"
    bound_line = (
        f"clairvoyant bound: {bound:.0f} g ({100 * (none_g - bound) / none_g:+.2f} % vs none); "
        f"mpc is {mpc_gap:+.0f} g from it, threshold_best {best_gap:+.0f} g"
        if none_g
        else "clairvoyant bound: none (it bounds fuel, and no vehicle burned any); compare energy_wh"
    )
    network = getattr(result, "network_bound_g", math.nan)
    network_line = []
    if none_g and not math.isnan(network) and "mpc_network" in set(result.summary["policy"]):
        gap = result.policy("mpc_network")["above_network_bound_g"]
        network_line = [
            f"network bound: {network:.0f} g ({100 * (none_g - network) / none_g:+.2f} % vs none); "
            f"mpc_network is {gap:+.0f} g from it"
        ]
    return [
        bound_line,
        *network_line,
        f"best threshold on the grid: {result.best_threshold_s:g} s; analytic r* ({a['variant']}, "
        f"{a['case']}): {result.analytic_threshold_s:.2f} s; within one grid step: {agree}",
        *(
            ["the best threshold is the grid's largest: a larger r may save more (widen --grid-s)"]
            if result.best_at_grid_top
            else []
        ),
        *(
            [
                f"time_cost_g = {value_of_time(result):g} g/s × the controlled trucks' travel time; "
                "cost_g = fuel_g + time_cost_g, which threshold_best and the analytic thresholds minimise"
            ]
            if value_of_time(result) > 0
            else []
        ),
        "saving_% compares total fuel over the window; done_sav_% only the trips completed under every "
        "policy (a fixed window charges policies that move vehicles faster for the extra distance)",
    ]


def value_of_time(result: Any) -> float:
    """The comparison's ``value_of_time_g_per_s`` (0 when its parameters do not set it)."""
    return float(result.inputs.get("params", {}).get("value_of_time_g_per_s", 0.0))


def cell(value: Any, fmt: str) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    return fmt.format(value)


def fuel_figure(result: Any) -> Figure:
    """Total fuel of every policy (seed mean, bar; seed standard deviation, whisker), with the
    clairvoyant bound as a line."""
    import matplotlib.pyplot as plt

    summary = result.summary
    fig, ax = plt.subplots(figsize=(8, 3.6))
    electric = "total_energy_wh" in summary.columns
    kg = summary["total_energy_wh" if electric else "total_fuel_g"] / 1000.0  # kWh with the battery
    spread = summary["total_fuel_std_g"].fillna(0.0) / 1000.0 if "total_fuel_std_g" in summary else None
    if electric:
        spread = None
    ax.bar(summary["policy"].astype(str), kg, yerr=spread, color="#4c72b0", capsize=3)
    bound_kg = result.clairvoyant_bound_g / 1000.0
    low = float(kg.min())
    if not math.isnan(bound_kg):  # no bound in battery energy
        ax.axhline(bound_kg, color="#c44e52", linestyle="--", label="clairvoyant bound")
        low = min(low, bound_kg)
    ax.set_ylim(low * 0.97, float(kg.max()) * 1.01)
    ax.set_ylabel("battery energy (kWh)" if electric else "total fuel (kg)")
    seeds = f"{len(result.seeds)} seed" + ("s" if len(result.seeds) != 1 else "")
    what = "Total battery energy" if electric else "Total truck fuel"
    ax.set_title(f"{what} per policy, {result.scenario}, mean over {seeds}")
    ax.tick_params(axis="x", labelrotation=45)
    if not math.isnan(bound_kg):
        ax.legend(loc="upper right")
    fig.tight_layout()
    return fig


def zone_split_figure(result: Any) -> Figure:
    """ΔF1 (coordination zone) and ΔF2 (cruising zone) of every policy against ``none`` (g)."""
    import matplotlib.pyplot as plt
    import numpy as np

    summary = result.summary
    x = np.arange(len(summary))
    fig, ax = plt.subplots(figsize=(8, 3.6))
    ax.bar(x - 0.2, summary["delta_f1_g"], width=0.4, label="ΔF1, coordination zone", color="#dd8452")
    ax.bar(x + 0.2, summary["delta_f2_g"], width=0.4, label="ΔF2, cruising zone", color="#55a868")
    ax.axhline(0.0, color="#333", linewidth=0.8)
    ax.set_xticks(x, summary["policy"].astype(str), rotation=45)
    ax.set_ylabel("fuel against none (g)")
    ax.set_title("Where fuel changes: catching up (ΔF1) and platooning (ΔF2)")
    ax.legend()
    fig.tight_layout()
    return fig
