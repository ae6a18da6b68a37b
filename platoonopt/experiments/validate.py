"""Does the offline answer hold in the closed loop? The analytic threshold against the simulated best.

:func:`validate` runs, for each of a stated set of cases (:data:`CASES`), the uncoordinated policy,
the threshold rule over a grid wide enough to find the simulated optimum (``r = 0 … 80 s``) and the
threshold rule at the analytic r* (each junction's closed-loop threshold,
:func:`platoonopt.scenario.thresholds.scenario_thresholds`), every one on the same seeds, and reports
how much of the achievable threshold saving a user loses by trusting r*:

    lost share = (F(r*) − F(r_best)) / (F(none) − F(r_best)),

with F the seed mean of total fuel (battery energy with the electric powertrain) and r_best the grid
threshold of least F. Where no threshold saves anything (F(r_best) ≥ F(none)) the share is 0 when r*
costs nothing more than the best and undefined (``None``) otherwise.

The simulated optimum's uncertainty is stated as the set of grid thresholds whose seed-paired
difference to r_best has a confidence interval containing zero (``best_r_range_s``: the smallest
and largest of them), and the loss in grams with its seed-paired interval (``lost_g``).

Every case's runs go through :func:`platoonopt.sweep.run.sweep` into ``out/cases/<name>/`` when
``out`` is given: a validation repeated into the same folder reuses them (resumable like ``sweep``).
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

from platoonopt.errors import ConfigError, SimulationError
from platoonopt.experiments.validate_tables import metric_by_seed
from platoonopt.experiments.verdicts import Interval, t_interval
from platoonopt.files import atomic_write_text, jsonable, temporary_folder
from platoonopt.params import DEFAULT_DRAIN_S
from platoonopt.provenance import provenance
from platoonopt.resources import examples_dir
from platoonopt.sweep.backends import check_workers

__all__ = [
    "CASES",
    "FULL_GRID_S",
    "LOST_SHARE_TARGET",
    "QUICK_GRID_S",
    "CaseResult",
    "CaseRuns",
    "ValidationCase",
    "ValidationResult",
    "case_names",
    "metric_by_seed",
    "summarise",
    "validate",
]

#: Threshold grid of a full validation (s): the paper's 5 s steps to 30 s, then wider to 80 s.
FULL_GRID_S: tuple[float, ...] = (0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 40.0, 60.0, 80.0)
#: Threshold grid of ``--quick`` (s).
QUICK_GRID_S: tuple[float, ...] = (0.0, 5.0, 10.0, 20.0, 40.0, 80.0)
#: Seeds of a full and of a quick validation.
FULL_SEEDS, QUICK_SEEDS = 5, 3
#: Simulated demand of every run (s); every trip that starts in it is driven to its end.
DURATION_S = 600.0
#: The lost share a case must not exceed.
LOST_SHARE_TARGET = 0.03


@dataclass(frozen=True)
class ValidationCase:
    """One case: a scenario with its ``--set`` parameters, and what it stands for."""

    name: str
    scenario: str
    overrides: Mapping[str, Any] = field(default_factory=dict)
    description: str = ""

    def scenario_source(self) -> str:
        """The scenario as :func:`~platoonopt.scenario.spec.load_scenario` takes it: a shipped name,
        or a file (``examples/...`` resolves to the examples shipped with the package)."""
        prefix = "examples/"
        if self.scenario.startswith(prefix):
            return str(examples_dir() / self.scenario[len(prefix) :])
        return self.scenario


_PASSENGER_CAR = {
    "cav_emission_class": "HBEFA3/PC_G_EU4",
    "v0_mps": 25.0,
    "v_cap_mps": 33.0,
    "platoon_gap_s": 1.4,
    "d2_m": 1000.0,
}

#: The stated set of cases.
CASES: tuple[ValidationCase, ...] = (
    ValidationCase("single-junction-d2-500", "single-junction", {"d2_m": 500.0}, "one merge, D2 = 500 m"),
    ValidationCase("single-junction-d2-1000", "single-junction", {"d2_m": 1000.0}, "one merge, D2 = 1000 m"),
    ValidationCase("single-junction-d2-5000", "single-junction", {"d2_m": 5000.0}, "one merge, D2 = 5000 m"),
    ValidationCase("i210", "i210", {}, "I-210 cascade of 5 junctions, per-junction r*"),
    ValidationCase(
        "passenger-car",
        "single-junction",
        _PASSENGER_CAR,
        "HBEFA3/PC_G_EU4 at V0 25 m/s, V̂f 33 m/s (above its economical speed), D2 = 1000 m",
    ),
    ValidationCase(
        "custom-network",
        "examples/custom-network/custom.toml",
        {},
        "a user's .net.xml with multi-edge approaches (examples/custom-network)",
    ),
)


def case_names() -> tuple[str, ...]:
    return tuple(c.name for c in CASES)


@dataclass(frozen=True)
class CaseResult:
    """What one case measured: the analytic r*, the simulated best, fuel at each and the lost share.

    ``fuel_*_g`` are seed means of total fuel (Wh of battery energy in ``energy_*`` terms with the
    electric powertrain: ``unit`` says which). ``analytic_r_s`` is the largest junction's r* and
    ``analytic_r_by_junction_s`` each junction's.
    """

    name: str
    description: str
    scenario: str
    unit: str
    seeds: int
    analytic_r_s: float
    analytic_r_by_junction_s: Mapping[str, float]
    best_r_s: float
    best_r_range_s: tuple[float, float]
    fuel_none_g: float
    fuel_best_g: float
    fuel_at_analytic_g: float
    lost_g: Interval
    lost_share: float | None
    fuel_by_threshold_g: Mapping[float, float]

    @property
    def passed(self) -> bool:
        return self.lost_share is not None and self.lost_share <= LOST_SHARE_TARGET

    @property
    def loss_significant(self) -> bool:
        """Whether r* is worse than the best grid threshold beyond the seeds' spread (the seed-paired
        interval of the loss lies above zero). The best of a grid is the minimum of noisy means, so a
        flat optimum gives a positive loss even where r* is as good."""
        return bool(self.lost_g.low > 0.0)

    def as_dict(self) -> dict[str, Any]:
        return jsonable(
            {
                "name": self.name,
                "description": self.description,
                "scenario": self.scenario,
                "unit": self.unit,
                "seeds": self.seeds,
                "analytic_r_s": self.analytic_r_s,
                "analytic_r_by_junction_s": dict(self.analytic_r_by_junction_s),
                "best_r_s": self.best_r_s,
                "best_r_range_s": list(self.best_r_range_s),
                "fuel_none_g": self.fuel_none_g,
                "fuel_best_g": self.fuel_best_g,
                "fuel_at_analytic_g": self.fuel_at_analytic_g,
                "lost_g": {"mean": self.lost_g.mean, "low": self.lost_g.low, "high": self.lost_g.high},
                "lost_share": self.lost_share,
                "passed": self.passed,
                "loss_significant": self.loss_significant,
                "fuel_by_threshold_g": {f"{r:g}": v for r, v in self.fuel_by_threshold_g.items()},
            }
        )


@dataclass(frozen=True)
class ValidationResult:
    """Every case of one validation, with what it was run with."""

    cases: tuple[CaseResult, ...]
    quick: bool
    grid_s: tuple[float, ...]
    seeds: int
    inputs: Mapping[str, Any] = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.cases)

    def to_json_dict(self) -> dict[str, Any]:
        return jsonable(
            {
                "quick": self.quick,
                "grid_s": list(self.grid_s),
                "seeds": self.seeds,
                "lost_share_target": LOST_SHARE_TARGET,
                "passed": self.passed,
                "cases": [c.as_dict() for c in self.cases],
                "inputs": dict(self.inputs),
            }
        )

    def to_json(self) -> str:
        return json.dumps(self.to_json_dict(), indent=2, allow_nan=False)

    def table(self) -> pd.DataFrame:
        """One row per case, as printed by ``platoonopt validate``."""
        rows = []
        for c in self.cases:
            rows.append(
                {
                    "case": c.name,
                    "analytic_r_s": c.analytic_r_s,
                    "best_r_s": c.best_r_s,
                    "best_r_range_s": f"{c.best_r_range_s[0]:g}–{c.best_r_range_s[1]:g}",
                    f"none_{c.unit}": c.fuel_none_g,
                    f"best_{c.unit}": c.fuel_best_g,
                    f"at_r*_{c.unit}": c.fuel_at_analytic_g,
                    "lost_share_%": None if c.lost_share is None else 100.0 * c.lost_share,
                    "passed": c.passed,
                    "loss_significant": c.loss_significant,
                }
            )
        return pd.DataFrame(rows)

    def save(self, out: str | os.PathLike[str]) -> Path:
        """Write ``validation.json`` and ``validation.md`` (the table) into ``out``."""
        from platoonopt.experiments.validate_report import markdown

        folder = Path(out)
        folder.mkdir(parents=True, exist_ok=True)
        atomic_write_text(folder / "validation.json", self.to_json() + "\n")
        atomic_write_text(folder / "validation.md", markdown(self))
        return folder


def validate(
    *,
    quick: bool = False,
    cases: Sequence[str] | None = None,
    seeds: int | None = None,
    overrides: Mapping[str, Any] | None = None,
    workers: int | None = None,
    dask_address: str | None = None,
    out: str | os.PathLike[str] | None = None,
    progress: bool = False,
) -> ValidationResult:
    """Run every case (or those named in ``cases``) and compare the analytic r* with the simulated best.

    Args:
        quick: the grid :data:`QUICK_GRID_S` and :data:`QUICK_SEEDS` seeds instead of
            :data:`FULL_GRID_S` and :data:`FULL_SEEDS`.
        cases: names of :data:`CASES` to run (default: all).
        seeds: number of seeds (0..N-1), at least 2 (the intervals need two); default by ``quick``.
        overrides: ``--set`` parameters added to every case's own (e.g. ``powertrain=electric``).
        workers, dask_address: where the runs go, as for :func:`platoonopt.compare`.
        out: keep the runs in ``out/cases/<name>/`` (reused by a repeated validation into ``out``) and
            write ``validation.json`` and ``validation.md`` there. ``None``: nothing is written.
        progress: progress bar on stderr.
    """
    chosen = _chosen(cases)
    n_seeds = (QUICK_SEEDS if quick else FULL_SEEDS) if seeds is None else seeds
    if isinstance(n_seeds, bool) or not isinstance(n_seeds, int) or not 2 <= n_seeds <= 1000:
        raise ConfigError("seeds", f"expected an integer in [2, 1000], got {n_seeds!r}")
    check_workers(workers)
    if out is not None and Path(out).exists() and not Path(out).is_dir():
        raise ConfigError("out", f"{out} exists and is not a folder")
    grid = QUICK_GRID_S if quick else FULL_GRID_S
    extra = dict(overrides or {})
    # Every case's parameters and r* are checked before the first run, so bad input leaves nothing.
    from platoonopt.sweep.backends import dask_client

    with dask_client(dask_address) as client:  # an unreachable scheduler fails before any write
        runners = [CaseRuns(case, extra, n_seeds, grid, workers, client, progress) for case in chosen]
        plans = [runner.plan() for runner in runners]
        results = []
        for runner, plan in zip(runners, plans, strict=True):
            case_out = Path(out) / "cases" / runner.case.name if out is not None else None
            results.append(runner.run(plan, case_out))
    result = ValidationResult(
        cases=tuple(results),
        quick=quick,
        grid_s=grid,
        seeds=n_seeds,
        inputs={
            "cases": [c.name for c in chosen],
            "overrides": extra,
            "duration_s": DURATION_S,
            "provenance": provenance(),
        },
    )
    if out is not None:
        result.save(out)
    return result


def _chosen(names: Sequence[str] | None) -> tuple[ValidationCase, ...]:
    if names is None:
        return CASES
    known = {c.name: c for c in CASES}
    unknown = [n for n in names if n not in known]
    if unknown or not names:
        what = f"unknown case {unknown[0]!r}" if unknown else "no case given"
        raise ConfigError("cases", f"{what}; known: {', '.join(known)}")
    return tuple(known[n] for n in dict.fromkeys(names))


@dataclass(frozen=True)
class CaseRuns:
    """The runs of one case: its parameters and r* (:meth:`plan`), its sweep (:meth:`table`)."""

    case: ValidationCase
    extra: Mapping[str, Any]
    seeds: int
    grid_s: tuple[float, ...]
    workers: int | None
    dask_address: Any
    progress: bool

    def overrides(self) -> dict[str, Any]:
        merged = {"duration_s": DURATION_S, "drain_s": DEFAULT_DRAIN_S, **self.case.overrides, **self.extra}
        merged["threshold_s"] = 0.0  # every junction's threshold comes from the grid or from r*
        return merged

    def plan(self) -> dict[str, float]:
        """Check the case's parameters and solve its analytic r*: junction -> r (s)."""
        from platoonopt.scenario.spec import load_scenario
        from platoonopt.scenario.thresholds import scenario_thresholds

        scen = load_scenario(self.case.scenario_source(), self.overrides())
        return {j: t.optimal_threshold_s for j, t in scenario_thresholds(scen).junctions.items()}

    def run(self, r_by_junction: Mapping[str, float], out: Path | None) -> CaseResult:
        return summarise(self.case, self.table(r_by_junction, out), self.grid_s, r_by_junction)

    def table(self, r_by_junction: Mapping[str, float], out: Path | None) -> pd.DataFrame:
        """The case's sweep table (``none``, the grid, and r* with per-junction keys); every run ok."""
        from platoonopt.sweep.run import sweep

        r_star = {f"threshold_s.{j}": [r] for j, r in r_by_junction.items()}
        grids = [
            {"controller": ["none"]},
            {"controller": ["threshold"], "threshold_s": list(self.grid_s)},
            {"controller": ["threshold"], "threshold_s": [max(r_by_junction.values())], **r_star},
        ]
        with temporary_folder(out, prefix="platoonopt-validate-") as folder:
            table = sweep(
                self.case.scenario_source(),
                grids,
                seeds=self.seeds,
                overrides=self.overrides(),
                workers=self.workers,
                dask=self.dask_address,
                out=folder,
                progress=self.progress,
            )
        bad = table[table["status"] != "ok"]
        if not bad.empty:
            again = (
                f"; the runs saved in {out} are reused by the next validate into its folder" if out else ""
            )
            first = bad.iloc[0]["error"]
            raise SimulationError(
                f"case {self.case.name}: {len(bad)} of {len(table)} runs failed: {first}{again}"
            )
        return table


def summarise(
    case: ValidationCase, table: pd.DataFrame, grid_s: Sequence[float], r_by_junction: Mapping[str, float]
) -> CaseResult:
    """The case result from its sweep table (``none``, the grid, and the r* run with per-junction keys)."""
    metric = "total_energy_wh" if "total_energy_wh" in table.columns else "total_fuel_g"
    unit = "wh" if metric == "total_energy_wh" else "g"
    by_seed = metric_by_seed(table, metric, grid_s, r_by_junction)
    means = by_seed.mean()
    grid_cols = [float(r) for r in grid_s]
    best = min(grid_cols, key=lambda r: (means[r], r))
    close = [r for r in grid_cols if r == best or _contains_zero(t_interval(by_seed[r] - by_seed[best]))]
    lost = t_interval(by_seed["r*"] - by_seed[best])
    saving = float(means["none"] - means[best])
    lost_mean = float(means["r*"] - means[best])
    if lost_mean <= 0:
        share: float | None = 0.0 if saving <= 0 else lost_mean / saving
    else:
        share = lost_mean / saving if saving > 0 else None
    return CaseResult(
        name=case.name,
        description=case.description,
        scenario=case.scenario,
        unit=unit,
        seeds=len(by_seed),
        analytic_r_s=max(r_by_junction.values()),
        analytic_r_by_junction_s=dict(r_by_junction),
        best_r_s=best,
        best_r_range_s=(min(close), max(close)),
        fuel_none_g=float(means["none"]),
        fuel_best_g=float(means[best]),
        fuel_at_analytic_g=float(means["r*"]),
        lost_g=lost,
        lost_share=share,
        fuel_by_threshold_g={r: float(means[r]) for r in grid_cols},
    )


def _contains_zero(iv: Interval) -> bool:
    if math.isnan(iv.low) or math.isnan(iv.high):
        return iv.mean == 0.0
    return iv.low <= 0.0 <= iv.high
