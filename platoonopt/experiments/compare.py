"""Policy comparison on identical traffic: no control, the threshold rule over a grid, at r*, and the MPC.

:func:`compare` runs, for every seed and on the same built demand, the uncoordinated policy
(``none``), the paper's threshold rule at every threshold of a grid (``threshold_<r>``; the grid point
of least mean total fuel is ``threshold_best``), the threshold rule at the analytic optimum r*
(``threshold_r*``: by default each junction's closed-loop threshold,
:func:`platoonopt.scenario.thresholds.scenario_thresholds`; with ``variant="complete"`` or ``"paper"``
the pair model's :func:`platoonopt.analysis.optimal_threshold` from the scenario's parameters) and
the size-aware threshold rule at each junction's closed-loop thresholds by platoon position
(``threshold_size``, :mod:`platoonopt.analysis.size_thresholds`), the optimizing controller
(``mpc``) and its network-level form (``mpc_network``, :mod:`platoonopt.controllers.mpc_network`).
All simulations go through :func:`platoonopt.sweep.run.sweep` (one
process each, local pool or Dask, resumable with ``out``).

ΔF1/ΔF2 of a policy are its coordination-/cruising-zone fuel minus that of the ``none`` run of the
same seed: that run is the uncoordinated twin (same files, same seed), so nothing runs twice.
``saving_vs_none_pct`` is 100·(F_none − F_policy)/F_none on seed means of total fuel;
``completed_*`` columns do the same over the trips completed in every run of a seed (total fuel over
a fixed window is biased against policies that move vehicles faster, see
:func:`~.tables.completed_fuel_g`). The clairvoyant bound (:mod:`platoonopt.experiments.bound`)
pairs every detection of each ``none`` run in hindsight; its fuel is F_none + min(ΔF1 + ΔF2),
averaged over seeds; the network bound (:mod:`platoonopt.experiments.network_bound`) pairs the same
detections valuing platoons across the cascade of junctions. With ``value_of_time_g_per_s`` > 0
every run also prices the controlled trucks' travel time (``time_cost_g``, beside ``total_fuel_g``;
their sum is ``total_cost_g``), the analytic thresholds minimise that sum, and ``threshold_best`` is
the grid point of least mean cost.
Solver latency and failures come from the controller's ``stats()``, which the sweep worker puts in the
run summary; per policy the table gives the median of the per-run medians and the largest per-run p99.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from platoonopt._compat import make_module_callable
from platoonopt.errors import ConfigError, SimulationError, check_range
from platoonopt.experiments import tables
from platoonopt.experiments.compare_runs import Background, PolicyRuns, slow_first
from platoonopt.experiments.tables import (
    POLICY_BEST,
    POLICY_MPC,
    POLICY_NETWORK,
    POLICY_NONE,
    POLICY_RSTAR,
    POLICY_SIZE,
    threshold_policy,
)
from platoonopt.files import atomic_write_text, jsonable, temporary_folder
from platoonopt.params import BOUNDS, DEFAULT_DRAIN_S
from platoonopt.sweep.backends import check_workers
from platoonopt.sweep.plan import seed_list as seeds_of

__all__ = [
    "POLICY_BEST",
    "POLICY_MPC",
    "POLICY_NETWORK",
    "POLICY_NONE",
    "POLICY_RSTAR",
    "POLICY_SIZE",
    "ComparisonResult",
    "compare",
    "threshold_policy",
]

VARIANTS = ("closed-loop", "complete", "paper")
DEFAULT_GRID_S: tuple[float, ...] = (0.0, 5.0, 10.0, 15.0, 20.0, 25.0)
#: The variant whose r* is each junction's closed-loop threshold (the default).
CLOSED_LOOP = "closed-loop"


@dataclass(frozen=True)
class ComparisonResult:
    """Every policy on the same demand and seeds.

    Attributes:
        scenario: scenario name.
        seeds: the seeds run.
        threshold_grid_s: the threshold grid (s), ascending.
        runs: one row per policy and seed (``policy, controller, threshold_s, seed, run_id``, the run
            metrics, ΔF1/ΔF2 against the same seed's ``none`` run, ``saving_vs_none_pct``).
        summary: one row per policy: seed means, savings, ``above_bound_g``, solver latency.
        bounds: one row per seed: the clairvoyant ΔF1, ΔF2 and fuel bound (g).
        best_threshold_s: the grid threshold of least mean total fuel (ties: the smaller).
        analytic_threshold_s: the analytic optimum r* that ``threshold_r*`` ran at.
        clairvoyant_bound_g: the seed mean of the clairvoyant fuel bound (g); NaN with the electric
            powertrain, whose runs are compared in battery energy (the bound prices HBEFA fuel).
        network_bound_g: the seed mean of the network bound (g): hindsight pairing with platoons
            valued across the cascade of junctions.
        analytic: ``ThresholdResult.as_dict()`` of r*, plus ``poisson_by_junction``: the Poisson
            optimum at each junction's arrival rate measured in the ``none`` runs.
        inputs: scenario, overrides, resolved parameters, seeds, grid, variant.
    """

    scenario: str
    seeds: tuple[int, ...]
    threshold_grid_s: tuple[float, ...]
    runs: pd.DataFrame = field(repr=False)
    summary: pd.DataFrame = field(repr=False)
    bounds: pd.DataFrame = field(repr=False)
    best_threshold_s: float
    analytic_threshold_s: float
    clairvoyant_bound_g: float
    network_bound_g: float = math.nan
    analytic: Mapping[str, Any] = field(default_factory=dict, repr=False)
    inputs: Mapping[str, Any] = field(default_factory=dict, repr=False)

    def policy(self, name: str) -> dict[str, Any]:
        """The summary row of one policy (``none``, ``threshold_10``, ``threshold_best`` ...)."""
        rows = self.summary[self.summary["policy"] == name]
        if rows.empty:
            raise KeyError(f"unknown policy {name!r}; known: {', '.join(self.summary['policy'])}")
        return {str(k): jsonable(v) for k, v in rows.iloc[0].items()}

    @property
    def best_at_grid_top(self) -> bool:
        """Whether the best threshold is the grid's largest (a larger r may do better still)."""
        return len(self.threshold_grid_s) > 1 and self.best_threshold_s == max(self.threshold_grid_s)

    @property
    def analytic_within_one_grid_step(self) -> bool:
        """Whether r* lies between the grid neighbours of the best threshold (open past the grid ends)."""
        grid = list(self.threshold_grid_s)
        i = grid.index(self.best_threshold_s)
        lo = grid[i - 1] if i > 0 else -math.inf
        hi = grid[i + 1] if i + 1 < len(grid) else math.inf
        return bool(lo <= self.analytic_threshold_s <= hi)

    def to_json_dict(self) -> dict[str, Any]:
        """One JSON-ready object: ``policies`` (name -> summary row), thresholds, bound, inputs."""
        names = list(self.summary["policy"])
        policies = {n: {k: v for k, v in self.policy(n).items() if k != "policy"} for n in names}
        return jsonable(
            {
                "scenario": self.scenario,
                "seeds": list(self.seeds),
                "threshold_grid_s": list(self.threshold_grid_s),
                "best_threshold_s": self.best_threshold_s,
                "best_threshold_at_grid_top": self.best_at_grid_top,
                "analytic_threshold_s": self.analytic_threshold_s,
                "analytic_within_one_grid_step": self.analytic_within_one_grid_step,
                "clairvoyant_bound_g": self.clairvoyant_bound_g,
                "network_bound_g": self.network_bound_g,
                "policies": policies,
                "bounds": self.bounds.to_dict(orient="records"),
                "analytic": dict(self.analytic),
                "inputs": dict(self.inputs),
            }
        )

    def to_json(self, indent: int | None = 2) -> str:
        return json.dumps(self.to_json_dict(), indent=indent, allow_nan=False)

    def to_html(self) -> str:
        """One self-contained HTML page: the table, the figures as inline SVG, the parameters and
        what made it (:func:`platoonopt.plots.html.comparison_page`)."""
        from platoonopt.plots.html import comparison_page

        return comparison_page(self)

    def save(self, out: str | os.PathLike[str]) -> Path:
        """Write ``runs``, ``summary``, ``bounds`` (Parquet and CSV) and ``comparison.json`` into
        ``out``, each under a temporary name renamed into place."""
        from platoonopt.sweep.store import write_table_atomic

        folder = Path(out)
        folder.mkdir(parents=True, exist_ok=True)
        for name in ("runs", "summary", "bounds"):
            for suffix in (".parquet", ".csv"):
                write_table_atomic(getattr(self, name), folder / f"{name}{suffix}")
        atomic_write_text(folder / "comparison.json", self.to_json() + "\n")
        return folder


def compare(
    scenario: str | os.PathLike[str],
    *,
    seeds: int | Sequence[int] = 3,
    overrides: Mapping[str, Any] | None = None,
    threshold_grid_s: Sequence[float] = DEFAULT_GRID_S,
    workers: int | None = None,
    dask_address: str | None = None,
    out: str | os.PathLike[str] | None = None,
    variant: str = CLOSED_LOOP,
    progress: bool = False,
) -> ComparisonResult:
    """Run ``none``, the threshold rule over a grid and at r*, and the MPC, on identical demand and seeds.

    Args:
        scenario: shipped scenario name or scenario file.
        seeds: number of seeds (0..N-1) or the seeds themselves; every policy runs every seed.
        overrides: ``--set`` parameters of every run (``duration_s``, ``d2_m`` ...). A per-junction
            threshold (``threshold_s.J3``) keeps applying to its junction in every threshold run.
            ``drain_s`` defaults to :data:`platoonopt.params.DEFAULT_DRAIN_S`: runs go on until every
            vehicle that departed inside ``duration_s`` has arrived.
        threshold_grid_s: thresholds r (s) of the grid.
        workers: local processes at once (default: CPU count).
        dask_address: run on the ``dask.distributed`` scheduler at this address instead.
        out: keep the runs in ``out/sweep/`` (a repeated comparison into ``out`` reuses them) and
            write the tables and ``comparison.json`` to ``out``. ``None``: nothing is written.
        variant: model of r*: ``closed-loop`` (the default: each junction's closed-loop threshold,
            :mod:`platoonopt.analysis.closed_loop`), or the pair model's break-even with ΔF1
            ``complete`` (SUMO's full fuel rate over the catch-up profile) or ``paper`` (printed).
        progress: progress bar on stderr.
    """
    from platoonopt.fuel import FuelModel
    from platoonopt.scenario.drafting import cost_model
    from platoonopt.scenario.spec import load_scenario

    seed_list = seeds_of(seeds)
    grid = _grid(threshold_grid_s)
    if variant not in VARIANTS:
        raise ConfigError("variant", f"expected one of {', '.join(VARIANTS)}, got {variant!r}")
    check_workers(workers)
    if out is not None and Path(out).exists() and not Path(out).is_dir():
        raise ConfigError("out", f"{out} exists and is not a folder")
    overrides = dict(overrides or {})
    # Every trip that starts in the demand window is driven to its end, so that policies are compared
    # on the same completed trips: a fixed window would cut coordinated trucks off after they paid
    # for catching up but before they earned their platoon saving.
    overrides.setdefault("drain_s", DEFAULT_DRAIN_S)
    scen = load_scenario(scenario if isinstance(scenario, str) else Path(scenario), overrides)
    fuel = FuelModel.from_sumo(scen.params.cav_emission_class)  # the clairvoyant bound's
    cost = cost_model(scen.params)  # r*: the electric truck's battery energy in electric mode
    from platoonopt.scenario.thresholds import scenario_thresholds
    from platoonopt.sweep.backends import dask_client

    # r* is worked out here while the runs that do not need it go (compare_runs)
    closed_job = Background(scenario_thresholds, scen, by_size=True)
    with dask_client(dask_address) as client:  # an unreachable scheduler fails before any write
        runs = PolicyRuns(scenario, seed_list, overrides, workers, client, progress)
        sweep_out = Path(out) / "sweep" if out is not None else None
        with temporary_folder(sweep_out, prefix="platoonopt-compare-") as folder:
            first = runs.sweep(slow_first(_fixed_grids(grid, scen.params)), folder)
            _check_failures(first, out)
            closed = closed_job.result()
            if variant == CLOSED_LOOP:
                analytic, per_junction = _closed_loop(closed)
            else:
                analytic, per_junction = _analytic(cost, scen.params, variant).as_dict(), {}
            analytic["by_size"] = closed.size_overrides()
            r_star = float(analytic["optimal_threshold_s"])
            later = _rstar_grids(r_star, per_junction, closed.size_overrides())
            none_rows = first[first["controller"] == "none"].set_index("seed")
            poisson_variant = "complete" if variant == CLOSED_LOOP else variant
            bound_job = Background(_bounds, scen, folder, none_rows, fuel, cost, poisson_variant, seed_list)
            runs.sweep(later, folder)
            table = runs.sweep(_policy_grids(grid, r_star, scen.params, later), folder, progress=False)
            _check_failures(table, out)
            bounds, detections, poisson = bound_job.result()
            table = table.assign(completed_fuel_g=table["run_id"].map(tables.completed_fuel_g(table, folder)))
    runs_table = tables.runs_frame(table, grid, r_star, seed_list)
    by = "total_cost_g" if scen.params.value_of_time_g_per_s > 0 else "total_fuel_g"
    by = tables.ENERGY if tables.ENERGY in runs_table.columns else by  # electric: battery energy
    means = runs_table.groupby("policy", sort=False)[by].mean()
    best = min(grid, key=lambda r: (means[threshold_policy(r)], r))
    bound_g = float(bounds["fuel_bound_g"].mean())
    network_g = float(bounds["network_fuel_bound_g"].mean())
    if by == tables.ENERGY:  # the bounds price HBEFA fuel: they bound nothing in battery energy
        bound_g = network_g = math.nan
    inputs = _inputs(scenario, overrides, scen.params, seed_list, grid, variant)
    result = ComparisonResult(
        scenario=scen.name,
        seeds=seed_list,
        threshold_grid_s=grid,
        runs=runs_table,
        summary=tables.summary_frame(runs_table, best, bound_g, network_g),
        bounds=bounds,
        best_threshold_s=float(best),
        analytic_threshold_s=r_star,
        clairvoyant_bound_g=bound_g,
        network_bound_g=network_g,
        analytic={**analytic, "poisson_by_junction": poisson},
        inputs=inputs,
    )
    if out is not None:
        result.save(out)
    return result


def _inputs(
    scenario: Any,
    overrides: Mapping[str, Any],
    p: Any,
    seeds: Sequence[int],
    grid: Sequence[float],
    variant: str,
) -> dict[str, Any]:
    """What a comparison was run with, as recorded in ``comparison.json``."""
    return {
        "scenario": str(scenario),
        "overrides": {str(k): v for k, v in overrides.items()},
        "params": p.as_dict(),
        "seeds": list(seeds),
        "threshold_grid_s": list(grid),
        "variant": variant,
    }


def _fixed_grids(grid: Sequence[float], p: Any) -> list[dict[str, list[Any]]]:
    """The sweep grids of the policies that do not depend on r*: ``none``, the threshold rule over
    the grid, the MPC and the network MPC."""
    return [
        {"controller": ["none"]},
        {"controller": ["threshold"], "threshold_s": list(grid)},
        {"controller": ["mpc"], "controller.v_min_mps": [p.v_min_mps]},
        {"controller": ["mpc-network"], "controller.v_min_mps": [p.v_min_mps]},
    ]


def _rstar_grids(
    r_star: float, per_junction: Mapping[str, float], by_size: Mapping[str, Sequence[float]]
) -> list[dict[str, list[Any]]]:
    """The sweep grids of the policies at the analytic thresholds: the threshold rule at r*, and
    the size-aware rule at ``by_size`` (``threshold_s_by_size.<J>`` -> r(1), r(2), ...).

    ``per_junction`` (``threshold_s.<J>`` -> r) gives r* its own run with those thresholds, labelled
    by ``r_star`` (their largest); empty when r* is one threshold for every junction (then its
    runs are shared with the grid's when r* is a grid point).
    """
    rstar_run: dict[str, list[Any]] = {"controller": ["threshold"], "threshold_s": [r_star]}
    rstar_run.update({key: [r] for key, r in per_junction.items()})
    sized: dict[str, list[Any]] = {"controller": ["threshold-size"]}
    sized.update({key: [",".join(f"{r:.10g}" for r in table)] for key, table in by_size.items()})
    return [rstar_run, sized]


def _policy_grids(
    grid: Sequence[float], r_star: float, p: Any, rstar_grids: Sequence[dict[str, list[Any]]]
) -> list[dict[str, list[Any]]]:
    """Every policy's sweep grid, in the order of the comparison's tables: ``none``, the threshold
    rule over the grid and at r*, the size-aware rule, the MPC and the network MPC."""
    fixed = _fixed_grids(grid, p)
    return [*fixed[:2], *rstar_grids, *fixed[2:]]


def _closed_loop(result: Any) -> tuple[dict[str, Any], dict[str, float]]:
    """The closed-loop r* of every junction (a ``ScenarioThresholds``): ``(the analytic record,
    per-junction overrides)``.

    The record's ``optimal_threshold_s`` is the largest of them; the overrides are empty when every
    junction has the same r* (then it is one threshold, and its runs are shared with the grid's).
    """
    values = {jid: j.optimal_threshold_s for jid, j in result.junctions.items()}
    cases = sorted({j.case for j in result.junctions.values()})
    record = {
        "variant": CLOSED_LOOP,
        "optimal_threshold_s": max(values.values()),
        "case": "/".join(cases),
        "by_junction": result.as_dict()["junctions"],
    }
    same = max(values.values()) - min(values.values()) <= 1e-9
    return record, {} if same else result.overrides()


def _bounds(
    scen: Any,
    folder: Path,
    none_rows: pd.DataFrame,
    fuel: Any,
    cost: Any,
    poisson_variant: str,
    seeds: tuple[int, ...],
) -> tuple[pd.DataFrame, Mapping[str, int], dict[str, dict[str, Any]]]:
    """The clairvoyant and network bounds of the saved ``none`` runs, the detections per junction
    and the Poisson optima at the measured arrival rates."""
    bounds, detections = tables.bound_frame(scen, folder, none_rows, fuel, seeds)
    return bounds, detections, _poisson_optima(cost, scen.params, poisson_variant, detections, len(seeds))


def _poisson_optima(
    fuel: Any, p: Any, variant: str, detections: Mapping[str, int], n_seeds: int
) -> dict[str, dict[str, Any]]:
    """Per junction: the CAV arrival rate measured in the ``none`` runs and its Poisson optimum r."""
    poisson, scans = {}, {}  # the junctions share one pair model: their scans are priced once
    for jid, count in detections.items():
        rate = count / n_seeds * 3600.0 / p.duration_s
        r_opt = _analytic(fuel, p, variant, rate, scans).optimal_threshold_s if rate > 0 else None
        poisson[jid] = {"arrival_rate_vph": rate, "optimal_threshold_s": r_opt}
    return poisson


def _analytic(
    fuel: Any, p: Any, variant: str, rate_vph: float | None = None, scans: dict | None = None
) -> Any:
    """:func:`platoonopt.analysis.optimal_threshold` for run parameters ``p`` (pair break-even without
    an arrival rate, the Poisson optimum with one)."""
    from platoonopt.analysis.threshold import optimal_threshold

    args = (p.d1_m, p.d2_m, p.v0_mps, p.v_cap_mps, p.eta, variant, p.accel_mps2, p.decel_mps2, rate_vph)
    kw = {"gap_s": p.platoon_gap_s, "max_platoon_size": p.max_platoon_size, "scan_memo": scans}
    return optimal_threshold(fuel, *args, **kw)


def _grid(values: Sequence[float]) -> tuple[float, ...]:
    if isinstance(values, str | bytes) or not isinstance(values, Sequence) or len(values) == 0:
        raise ConfigError("threshold_grid_s", "expected a non-empty list of thresholds (s)")
    b = BOUNDS["threshold_s"]
    grid = tuple(sorted(check_range("threshold_grid_s", v, b.lo, b.hi) for v in values))
    if len(set(grid)) != len(grid):
        raise ConfigError("threshold_grid_s", f"repeated threshold in {list(values)}")
    return grid


def _check_failures(table: pd.DataFrame, out: str | os.PathLike[str] | None) -> None:
    bad = table[table["status"] != "ok"]
    if bad.empty:
        return
    first = bad.iloc[0]
    what = f"{first['controller']} seed {int(first['seed'])}"
    if first["controller"] == "threshold":
        what += f" threshold_s {float(first['threshold_s']):g}"
    again = f"; the runs saved in {out}/sweep are reused by the next compare into {out}" if out else ""
    raise SimulationError(f"{len(bad)} of {len(table)} runs failed; first ({what}): {first['error']}{again}")


make_module_callable(__name__, f"{__name__}:compare")
