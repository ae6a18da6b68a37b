"""Electric trucks on SUMO's own drafting physics: does coordination pay, and does r* find where?

The study runs, with ``powertrain=electric`` (SUMO's Energy model; drafting simulated by drag-reduced
gap-band vTypes, ``docs/design/drafting-in-sumo.md``), five cases (:data:`CASES`: one merge at
D2 = 500, 1000, 3000 and 5000 m, and the I-210 cascade), each with no coordination, the threshold
rule over :data:`GRID_S` and at the analytic r* (each junction's closed-loop threshold priced in
battery energy), :data:`SEEDS` seeds, 600 s of demand with every trip driven to its end. The runs
are those of :class:`platoonopt.experiments.validate.CaseRuns`, kept resumably in
``OUT/cases/<case>/``.

Three rules judge the paper's claims on battery energy (``total_energy_wh``), every one seed-paired
with a t interval (:mod:`platoonopt.experiments.verdicts`), and each can come out ``yes`` or ``no``:

- :func:`energy_rises` (D2 = 500 m): the per-seed least-squares slope of energy on r over the grid;
  ``yes``/``no`` when its interval lies above/below zero.
- :func:`interior_optimum` (D2 = 1000 m): with b the interior grid r (neither 0 nor the top) of
  least seed-mean energy, the per-seed differences E(0) − E(b) and E(top) − E(b); ``yes`` when both
  intervals lie above zero (b beats both ends), ``no`` when the better end's lies below zero (an end
  beats every interior r).
- :func:`r_star_finds_best` (every case; the claim at D2 = 1000 m): the per-seed loss
  L = E(r*) − E(best), best the grid r of least seed-mean energy, against the margin
  m = 3 % of the saving E(none) − E(best) (0 when nothing saves); ``yes`` when L's interval lies
  at or below m, ``no`` when it lies above m.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

import numpy as np
import pandas as pd

from platoonopt.errors import ConfigError
from platoonopt.experiments.report import Finding
from platoonopt.experiments.validate import (
    CASES as VALIDATION_CASES,
)
from platoonopt.experiments.validate import (
    LOST_SHARE_TARGET,
    QUICK_GRID_S,
    CaseRuns,
    ValidationCase,
    metric_by_seed,
)
from platoonopt.experiments.verdicts import SLOPE_TEST, Interval, Verdict, fmt_num, sign_verdict, t_interval

__all__ = [
    "CASES",
    "GRID_S",
    "QUESTIONS",
    "SEEDS",
    "CaseData",
    "ElectricStudy",
    "energy_by_seed",
    "energy_rises",
    "interior_optimum",
    "r_star_finds_best",
    "run_study",
    "study_findings",
]

ENERGY_WH = "total_energy_wh"
#: Every run's powertrain.
POWERTRAIN = {"powertrain": "electric"}
#: Threshold grid (s) and seeds of the study.
GRID_S: tuple[float, ...] = QUICK_GRID_S
SEEDS = 3
RISES_CASE = "single-junction-d2-500"
OPTIMUM_CASE = "single-junction-d2-1000"

OPTIMUM_TEST = "seed-paired differences E(0) − E(b) and E(top) − E(b), b the best interior r, t CI"
R_STAR_TEST = (
    f"seed-paired loss E(r*) − E(best r), t CI, against {100 * LOST_SHARE_TARGET:g} % of the saving "
    "E(none) − E(best r)"
)


def _validation_case(name: str) -> ValidationCase:
    return next(c for c in VALIDATION_CASES if c.name == name)


#: The study's cases: validation's single-junction and I-210 cases, plus D2 = 3000 m.
CASES: tuple[ValidationCase, ...] = (
    _validation_case("single-junction-d2-500"),
    _validation_case("single-junction-d2-1000"),
    ValidationCase("single-junction-d2-3000", "single-junction", {"d2_m": 3000.0}, "one merge, D2 = 3000 m"),
    _validation_case("single-junction-d2-5000"),
    _validation_case("i210"),
)


def energy_by_seed(table: pd.DataFrame, r_by_junction: Mapping[str, float]) -> pd.DataFrame:
    """Seeds × policies (``"none"``, each grid r as a float, ``"r*"``) of total battery energy (Wh)."""
    return metric_by_seed(table, ENERGY_WH, GRID_S, r_by_junction)


def _grid(by_seed: pd.DataFrame) -> list[float]:
    return sorted(c for c in by_seed.columns if isinstance(c, float))


def _best(by_seed: pd.DataFrame, candidates: Sequence[float]) -> float:
    means = by_seed[list(candidates)].mean()
    return min(candidates, key=lambda r: (means[r], r))


def _wh(iv: Interval) -> str:
    return iv.text("Wh")


def energy_rises(by_seed: pd.DataFrame) -> Verdict:
    """Does battery energy rise with the threshold? The per-seed slope over the grid decides."""
    grid = _grid(by_seed)
    xs = np.asarray(grid)
    slopes = [float(np.polyfit(xs, by_seed.loc[s, grid].to_numpy(dtype=float), 1)[0]) for s in by_seed.index]
    slope = t_interval(slopes)
    top = t_interval((by_seed[grid[-1]] - by_seed[grid[0]]).to_numpy())
    ours = (
        f"slope of energy on r over {grid[0]:g}–{grid[-1]:g} s: {slope.text('Wh/s')}; "
        f"E({grid[-1]:g} s) − E({grid[0]:g} s): {_wh(top)}"
    )
    return Verdict(sign_verdict(slope, "positive"), ours, SLOPE_TEST, slope.seeds)


def interior_optimum(by_seed: pd.DataFrame) -> Verdict:
    """Is the best threshold interior, beating both ends of the grid on the same seeds?"""
    grid = _grid(by_seed)
    if len(grid) < 3:
        return Verdict("n/a", "fewer than 3 thresholds", OPTIMUM_TEST, 0)
    b = _best(by_seed, grid[1:-1])
    ends = {r: t_interval((by_seed[r] - by_seed[b]).to_numpy()) for r in (grid[0], grid[-1])}
    signs = {r: sign_verdict(iv, "positive") for r, iv in ends.items()}
    nearer = min(ends, key=lambda r: ends[r].mean)
    if "n/a" in signs.values():
        verdict = "n/a"
    elif all(v == "yes" for v in signs.values()):
        verdict = "yes"
    elif signs[nearer] == "no":
        verdict = "no"
    else:
        verdict = "inconclusive"
    overall = _best(by_seed, grid)
    ours = f"best r on the grid {overall:g} s; best interior b = {b:g} s; " + "; ".join(
        f"E({r:g} s) − E(b): {_wh(iv)}" for r, iv in ends.items()
    )
    return Verdict(verdict, ours, OPTIMUM_TEST, min(iv.seeds for iv in ends.values()))


def r_star_finds_best(by_seed: pd.DataFrame, r_star_s: float) -> Verdict:
    """Is the energy at r* within 3 % of the achievable saving of the grid's best, on the same seeds?"""
    grid = _grid(by_seed)
    best = _best(by_seed, grid)
    means = by_seed.mean()
    loss = t_interval((by_seed["r*"] - by_seed[best]).to_numpy())
    saving_wh = max(0.0, float(means["none"] - means[best]))
    margin_wh = LOST_SHARE_TARGET * saving_wh
    if loss.seeds < 2 or np.isnan(loss.low):
        verdict = "n/a"
    elif loss.high <= margin_wh:
        verdict = "yes"
    elif loss.low > margin_wh:
        verdict = "no"
    else:
        verdict = "inconclusive"
    share = f"{100 * loss.mean / saving_wh:.1f} %" if saving_wh > 0 else "undefined (nothing saves)"
    ours = (
        f"r* = {r_star_s:.2f} s, best r = {best:g} s; loss {_wh(loss)}; margin {fmt_num(margin_wh)} Wh "
        f"({100 * LOST_SHARE_TARGET:g} % of the saving {fmt_num(saving_wh)} Wh); lost share {share}"
    )
    return Verdict(verdict, ours, R_STAR_TEST, loss.seeds)


@dataclass(frozen=True)
class CaseData:
    """One case's runs: the case, its analytic r* per junction (s) and its sweep table."""

    case: ValidationCase
    r_by_junction_s: Mapping[str, float]
    table: pd.DataFrame

    @property
    def r_star_s(self) -> float:
        """The largest junction's r* (s), the value the r* runs carry in ``threshold_s``."""
        return max(self.r_by_junction_s.values())

    def by_seed(self) -> pd.DataFrame:
        return energy_by_seed(self.table, self.r_by_junction_s)


#: The three questions, each a rule and the case it is asked of.
CLAIM_RISES = "battery energy rises with the threshold"
CLAIM_OPTIMUM = "an interior optimal threshold (neither 0 nor the grid top) beats both ends"
CLAIM_R_STAR = "the analytic r* finds the simulated optimum"
QUESTIONS: tuple[tuple[str, str], ...] = (
    (CLAIM_RISES, RISES_CASE),
    (CLAIM_OPTIMUM, OPTIMUM_CASE),
    (CLAIM_R_STAR, OPTIMUM_CASE),
)


def study_findings(cases: Mapping[str, CaseData]) -> tuple[Finding, ...]:
    """The three questions (:data:`QUESTIONS`: rises at D2 = 500 m, an interior optimum at 1000 m,
    r* finds it) first, then each rule on every other case; a case not run gives ``n/a``."""
    rules = {
        CLAIM_RISES: (SLOPE_TEST, lambda d: energy_rises(d.by_seed())),
        CLAIM_OPTIMUM: (OPTIMUM_TEST, lambda d: interior_optimum(d.by_seed())),
        CLAIM_R_STAR: (R_STAR_TEST, lambda d: r_star_finds_best(d.by_seed(), d.r_star_s)),
    }
    known = [c.name for c in CASES]
    names = known + [n for n in cases if n not in known]
    asked = list(QUESTIONS) + [(claim, n) for claim, case in QUESTIONS[:2] for n in names if n != case]
    asked += [(CLAIM_R_STAR, n) for n in names if n != OPTIMUM_CASE]
    rows = []
    for claim, name in asked:
        test, rule = rules[claim]
        data = cases.get(name)
        if data is None:
            rows.append(Finding(name, claim, f"{name} was not run", "n/a", test, 0))
        else:
            v = rule(data)
            rows.append(Finding(name, claim, v.ours, v.verdict, v.test, v.seeds))
    return tuple(rows)


@dataclass(frozen=True)
class ElectricStudy:
    """What the study produced: per-case data, the findings, the files written and the wall time."""

    cases: Mapping[str, CaseData]
    findings: tuple[Finding, ...]
    report_path: Path
    figures: tuple[Path, ...]
    wall_time_s: float
    workers: int | str


def run_study(
    out: str | os.PathLike[str],
    *,
    seeds: int = SEEDS,
    cases: Sequence[ValidationCase] = CASES,
    overrides: Mapping[str, object] | None = None,
    workers: int | None = None,
    dask: str | None = None,
    progress: bool = True,
    stream: TextIO | None = None,
) -> ElectricStudy:
    """Run every case into ``out/cases/<case>/`` (saved runs are reused) and write ``report.md``,
    ``findings.csv``, ``runs.csv`` (one row per run, with its case) and ``electric.png``/``.svg``.

    ``cases`` and ``overrides`` (added to every case's parameters, e.g. a shorter ``duration_s``)
    change the study; the report's rows for a case not run are ``n/a``.
    """
    from platoonopt.experiments.electric_report import write_outputs
    from platoonopt.params import DEFAULT_DRAIN_S
    from platoonopt.progress import format_duration
    from platoonopt.sweep.backends import check_workers

    if isinstance(seeds, bool) or not isinstance(seeds, int) or not 3 <= seeds <= 1000:
        raise ConfigError("seeds", f"the electric study uses 3 to 1000 seeds, got {seeds!r}")
    n_workers = check_workers(workers) or os.cpu_count() or 1
    stream = stream or sys.stderr
    folder = Path(out)
    extra = {**(overrides or {}), **POWERTRAIN}
    from platoonopt.sweep.backends import dask_client

    with dask_client(dask) as client:  # an unreachable scheduler fails before any write
        runners = [CaseRuns(c, extra, seeds, GRID_S, workers, client, progress) for c in cases]
        plans = [r.plan() for r in runners]  # every case checked before the first run
        per_case = seeds * (len(GRID_S) + 2)
        total = per_case * len(runners)
        stream.write(f"electric: {total} runs in {len(runners)} cases (drain {DEFAULT_DRAIN_S:g} s)\n")
        start = time.monotonic()
        data: dict[str, CaseData] = {}
        for runner, r_by_junction in zip(runners, plans, strict=True):
            name = runner.case.name
            stream.write(f"electric: {name} ({per_case} runs)\n")
            stream.flush()
            table = runner.table(r_by_junction, folder / "cases" / name)
            data[name] = CaseData(runner.case, r_by_junction, table)
        wall = time.monotonic() - start
    found = study_findings(data)
    shown: int | str = n_workers if dask is None else "dask"
    report, figures = write_outputs(folder, data, found, wall, shown, seeds, overrides)
    stream.write(f"electric: {report} ({format_duration(wall)})\n")
    return ElectricStudy(data, found, report, figures, wall, shown)
