"""Reproduce the paper's evaluation (Figs. 3, 4a, 4b, 5, 6): sweeps, figures and a findings report.

Each figure is one :class:`Experiment`, run as a resumable :func:`platoonopt.sweep.run.sweep` into
``OUT/sweeps/<key>/`` (an interrupted reproduction continues where it stopped), drawn by
:mod:`platoonopt.plots.paper` as PNG and SVG, and checked by :mod:`platoonopt.experiments.findings`. The
report ``OUT/report.md`` states each finding of the paper, ours beside it, and whether it
reproduced. ``quick`` uses fewer points and shorter simulations, to check everything in minutes
(measured: ``docs/design/reproduce-duration.md``); the full run first times one short pilot run per
scenario and states its expected duration.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import pandas as pd

from platoonopt.errors import ConfigError
from platoonopt.experiments.estimate import estimate_s
from platoonopt.params import DEFAULT_DRAIN_S
from platoonopt.progress import format_duration

THRESHOLDS_FULL_S = (0, 5, 10, 15, 20, 25)
THRESHOLDS_QUICK_S = (0, 10, 20)
THREE_HOURS_S = 3 * 3600.0


@dataclass(frozen=True)
class Experiment:
    """One figure's sweep: the scenario, grids (their union), fixed parameters and seeds."""

    key: str
    title: str
    scenario: str
    grids: tuple[Mapping[str, tuple[Any, ...]], ...]
    overrides: Mapping[str, Any] = field(default_factory=dict)
    seeds: int = 3
    description: str = ""


#: Every run drives each trip that started in its demand window to the end, so that policies are
#: compared on the same completed trips (see ``RunParams.drain_s``).
DRAIN_OVERRIDES = {"drain_s": DEFAULT_DRAIN_S}


def experiments(quick: bool = False, seeds: int = 3) -> tuple[Experiment, ...]:
    """The paper's experiments; ``quick`` keeps every figure but with fewer points and shorter runs."""
    if seeds < 3:
        raise ConfigError("seeds", f"the reproduction uses at least 3 seeds, got {seeds}")
    thr = THRESHOLDS_QUICK_S if quick else THRESHOLDS_FULL_S
    i210_s = 1000.0 if quick else THREE_HOURS_S
    d2s = (500, 1000, 3000, 5000)
    ctl = {"controller": ("threshold",)}
    return (
        Experiment(
            "fig3",
            "Fig. 3: threshold at one junction for four cruising distances D2",
            "single-junction",
            ({**ctl, "d2_m": d2s, "threshold_s": THRESHOLDS_FULL_S},),
            {"duration_s": 600.0 if quick else 3600.0, **DRAIN_OVERRIDES},
            seeds,
            "Single junction (I-210 node-2 demand, CAV share 0.1, D1 = 1000 m); total fuel of all trucks "
            "against the threshold r, one panel per D2.",
        ),
        Experiment(
            "fig4a",
            "Fig. 4a: the same threshold at all five junctions, three D1, against no platooning",
            "i210",
            (
                {**ctl, "d1_m": (500, 1000, 1500), "threshold_s": thr},
                {"controller": ("none",)},
            ),
            {"duration_s": i210_s, **DRAIN_OVERRIDES},
            seeds,
            "I-210 with the same threshold at J1-J5 and D1 in {500, 1000, 1500} m; dashed lines: no "
            "platooning.",
        ),
        Experiment(
            "fig4b",
            "Fig. 4b: CAV share at D1 = 1000 m (share-normalised fuel, read as fuel per CAV)",
            "i210",
            (
                {
                    **ctl,
                    "cav_ratio": (0.05, 0.1, 0.2) if quick else (0.05, 0.1, 0.15, 0.2),
                    "threshold_s": thr,
                },
            ),
            {"duration_s": i210_s, "d1_m": 1000.0, **DRAIN_OVERRIDES},
            seeds,
            "I-210, D1 = 1000 m, the same threshold at J1-J5, for several CAV shares of every O-D flow.",
        ),
        Experiment(
            "fig5",
            "Fig. 5: thresholds at junctions 3 and 4 from 5 to 25 s, the others at 20 s",
            "i210",
            (
                {
                    **ctl,
                    "threshold_s.J3": (5, 15, 25) if quick else (5, 10, 15, 20, 25),
                    "threshold_s.J4": (5, 15, 25) if quick else (5, 10, 15, 20, 25),
                },
            ),
            {"duration_s": i210_s, "threshold_s": 20.0, **DRAIN_OVERRIDES},
            seeds,
            "I-210, thresholds at J1, J2 and J5 fixed at 20 s; mean total fuel per (J3, J4) pair.",
        ),
        Experiment(
            "fig6",
            "Fig. 6: background traffic share 0-0.9 at 1000 s and over 3 hours",
            "i210",
            (
                {
                    **ctl,
                    "duration_s": (1000.0,) if quick else (1000.0, THREE_HOURS_S),
                    "background_ratio": (0.0, 0.1, 0.5) if quick else tuple(i / 10 for i in range(10)),
                    "threshold_s": thr,
                },
            ),
            {"cav_ratio": 0.1, **DRAIN_OVERRIDES},
            seeds,
            "I-210, CAV share 0.1 plus background passenger cars as a share of every O-D flow; change of "
            "total fuel against threshold 0 with the same seed (the same demand).",
        ),
    )


@dataclass(frozen=True)
class Reproduction:
    """What a reproduction produced: per-experiment tables, the findings and the files written."""

    tables: Mapping[str, pd.DataFrame]
    findings: tuple[Any, ...]
    report_path: Path
    figures: tuple[Path, ...]
    wall_time_s: float


def select(exps: Sequence[Experiment], only: Sequence[str] | None) -> tuple[Experiment, ...]:
    if not only:
        return tuple(exps)
    keys = [e.key for e in exps]
    unknown = [k for k in only if k not in keys]
    if unknown:
        raise ConfigError("--only", f"unknown experiment {unknown[0]!r}; known: {', '.join(keys)}")
    return tuple(e for e in exps if e.key in only)


def plan(exps: Sequence[Experiment], out: Path) -> dict[str, tuple[Any, ...]]:
    """The run specs of each experiment (validates every grid before anything runs)."""
    from platoonopt.sweep.plan import plan_sweep

    return {e.key: plan_sweep(e.scenario, list(e.grids), seeds=e.seeds, overrides=e.overrides) for e in exps}


def reproduce(
    out: str | os.PathLike[str],
    *,
    quick: bool = False,
    workers: int | None = None,
    dask: Any = None,
    seeds: int = 3,
    only: Sequence[str] | None = None,
    progress: bool = True,
    stream: TextIO | None = None,
) -> Reproduction:
    """Run the paper's experiments into ``out`` and write figures (PNG, SVG) and ``report.md``.

    Runs already saved under ``out`` are reused. The full run (``quick=False``) times a pilot run per
    scenario first and prints its expected duration (:func:`estimate_reproduction` only does that).
    """
    exps = select(experiments(quick, seeds), only)
    return run_experiments(
        exps,
        out,
        quick=quick,
        workers=workers,
        dask=dask,
        progress=progress,
        estimate=not quick,
        stream=stream,
    )


def estimate_reproduction(
    out: str | os.PathLike[str],
    *,
    quick: bool = False,
    workers: int | None = None,
    seeds: int = 3,
    only: Sequence[str] | None = None,
    stream: TextIO | None = None,
) -> float:
    """The expected wall time (s) of :func:`reproduce` with the same arguments, from pilot runs
    (:func:`estimate_s`); runs nothing else."""
    exps = select(experiments(quick, seeds), only)
    stream = stream or sys.stderr
    specs = _announce(exps, Path(out), quick, stream)
    return _print_estimate(specs, Path(out), _worker_count(workers), stream)


def run_experiments(
    exps: Sequence[Experiment],
    out: str | os.PathLike[str],
    *,
    quick: bool,
    workers: int | None = None,
    dask: Any = None,
    progress: bool = True,
    estimate: bool = False,
    stream: TextIO | None = None,
) -> Reproduction:
    """Run the given experiments (any subset or variant of :func:`experiments`) and report on them;
    with ``estimate``, print the expected wall time first. A scheduler address in ``dask`` is connected
    to before anything is written."""
    from platoonopt.sweep.backends import dask_client

    with dask_client(dask) as client:
        return _run_experiments(exps, out, quick, workers, client, progress, estimate, stream)


def _run_experiments(
    exps: Sequence[Experiment],
    out: str | os.PathLike[str],
    quick: bool,
    workers: int | None,
    dask: Any,
    progress: bool,
    estimate: bool,
    stream: TextIO | None,
) -> Reproduction:
    from platoonopt.experiments.report import write_report

    stream = stream or sys.stderr
    out = Path(out)
    n_workers = _worker_count(workers)
    specs = _announce(exps, out, quick, stream)
    if estimate:
        _print_estimate(specs, out, n_workers, stream)
    start = time.monotonic()
    tables: dict[str, pd.DataFrame] = {}
    found: list[Any] = []
    figures: list[Path] = []
    sections = []
    for exp in exps:
        table, checked, written, section = _run_experiment(
            exp, specs[exp.key], out, workers, dask, progress, stream
        )
        tables[exp.key] = table
        found += checked
        figures += written
        sections.append(section)
    wall = time.monotonic() - start
    report = write_report(
        out, quick, exps, tables, found, sections, wall, n_workers if dask is None else "dask"
    )
    stream.write(f"reproduce: {report} ({format_duration(wall)})\n")
    return Reproduction(tables, tuple(found), report, tuple(figures), wall)


def _worker_count(workers: int | None) -> int:
    from platoonopt.sweep.backends import check_workers

    return check_workers(workers) or os.cpu_count() or 1


def _announce(
    exps: Sequence[Experiment], out: Path, quick: bool, stream: TextIO
) -> dict[str, tuple[Any, ...]]:
    """Plan (and so validate) every experiment and say how many runs they are."""
    specs = plan(exps, out)
    n_runs = sum(len(v) for v in specs.values())
    stream.write(f"reproduce ({'quick' if quick else 'full'}): {n_runs} runs in {len(exps)} experiments\n")
    return specs


def _print_estimate(specs: Mapping[str, Sequence[Any]], out: Path, n_workers: int, stream: TextIO) -> float:
    expected = estimate_s(specs, out, n_workers, stream=stream)
    stream.write(
        f"reproduce: expected wall time about {format_duration(expected)} on {n_workers} workers "
        f"for the runs not yet saved in {out}\n"
    )
    stream.flush()
    return expected


def _run_experiment(
    exp: Experiment,
    specs: Sequence[Any],
    out: Path,
    workers: int | None,
    dask: Any,
    progress: bool,
    stream: TextIO,
) -> tuple[pd.DataFrame, list[Any], list[Path], tuple[str, str, list[str], str]]:
    """One experiment's sweep, figure and findings: (table, findings, figure files, report section)."""
    from platoonopt.experiments.report import params_text
    from platoonopt.plots import paper
    from platoonopt.plots.save import save_figure
    from platoonopt.scenario.spec import load_scenario
    from platoonopt.sweep.run import sweep

    stream.write(f"reproduce: {exp.title} ({len(specs)} runs)\n")
    stream.flush()
    adopted = adopt_shared_runs(specs, out, exp.key)
    if adopted:
        stream.write(f"reproduce: {adopted} runs shared with other experiments\n")
    table = sweep(
        exp.scenario,
        list(exp.grids),
        seeds=exp.seeds,
        overrides=exp.overrides,
        workers=workers,
        dask=dask,
        out=out / "sweeps" / exp.key,
        retry_failed=True,
        progress=progress,
    )
    params = load_scenario(exp.scenario, exp.overrides).params
    extra = (params,) if exp.key == "fig3" else ()
    written = save_figure(getattr(paper, exp.key)(table, *extra), out / exp.key, ("png", "svg"))
    found = finding_checks()[exp.key](table, *extra)
    section = (exp.title, exp.description, [p.name for p in written], params_text(exp, table))
    return table, list(found), written, section


def finding_checks() -> Mapping[str, Any]:
    """Each experiment's key mapped to the function that checks its findings."""
    from platoonopt.experiments import findings, findings_mixed

    return {
        "fig3": findings.fig3,
        "fig4a": findings.fig4a,
        "fig4b": findings.fig4b,
        "fig5": findings_mixed.fig5,
        "fig6": findings_mixed.fig6,
    }


def adopt_shared_runs(specs: Sequence[Any], out: Path, key: str) -> int:
    """Copy into ``sweeps/<key>/runs/`` the successful runs other experiments already made with the
    same run id (e.g. Fig. 4b's CAV share 0.1 is Fig. 4a's D1 = 1000 m); returns how many."""
    import shutil

    from platoonopt.files import atomic_folder
    from platoonopt.sweep.store import SweepStore

    store = SweepStore(out / "sweeps" / key)
    others = (
        [p for p in (out / "sweeps").glob("*/runs") if p.parent.name != key]
        if (out / "sweeps").is_dir()
        else []
    )
    if not others:
        return 0
    count = 0
    with store.locked():
        have = store.load_records(s.run_id for s in specs)
        for spec in specs:
            if spec.run_id in have:
                continue
            for runs in others:
                source = runs / spec.run_id
                record = SweepStore(runs.parent).load_records([spec.run_id]).get(spec.run_id)
                if record is None or record.get("status") != "ok":
                    continue
                with atomic_folder(store.runs / spec.run_id) as tmp:
                    shutil.copytree(source, tmp, dirs_exist_ok=True)
                count += 1
                break
    return count
