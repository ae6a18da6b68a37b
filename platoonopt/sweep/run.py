"""Running a sweep plan: every run once, in worker processes or on Dask, saved as it finishes.

:func:`sweep` plans the runs (:func:`platoonopt.sweep.plan.plan_sweep`), skips those an ``out``
folder already holds (:mod:`platoonopt.sweep.store`), executes the rest
(:mod:`platoonopt.sweep.backends`) and returns one table, one row per run.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from platoonopt.progress import Progress
from platoonopt.sweep import backends as sweep_backends
from platoonopt.sweep import store as sweep_store
from platoonopt.sweep.plan import plan_sweep

__all__ = ["sweep"]


def sweep(
    scenario: str | os.PathLike[str],
    grid: Mapping[str, Sequence[Any]] | Sequence[Mapping[str, Sequence[Any]]] | None = None,
    *,
    seeds: int | Sequence[int] = 1,
    controller: str = "none",
    overrides: Mapping[str, Any] | None = None,
    controller_params: Mapping[str, Any] | None = None,
    baseline: bool = False,
    workers: int | None = None,
    dask: Any = None,
    out: str | os.PathLike[str] | None = None,
    retry_failed: bool = False,
    progress: bool = False,
) -> pd.DataFrame:
    """Run every grid point for every seed and return one row per run.

    Args:
        scenario: shipped scenario name (``"single-junction"``, ``"i210"``) or scenario file path.
        grid: key -> values (or a list of such grids); keys as for ``--set``, plus ``controller`` and
            ``controller.<param>``.
        seeds: number of seeds (0..N-1) or the seeds themselves.
        controller: controller of the runs whose grid point does not name one.
        overrides: parameters fixed for every run (``--set``).
        controller_params: controller keyword arguments fixed for every run.
        baseline: also run each simulation's uncoordinated twin (fills ΔF1/ΔF2).
        workers: local processes running at once (default: CPU count); ignored with ``dask``.
        dask: a ``distributed.Client`` or a scheduler address: run on that cluster instead.
        out: folder to save runs in (``runs/<run_id>/``) and write ``results.parquet``/``.csv`` to;
            runs already saved there are not recomputed. ``None``: nothing is written.
        retry_failed: recompute runs recorded as failed (otherwise they are kept as failed).
        progress: draw a progress bar on stderr.

    Returns:
        DataFrame with columns ``run_id, scenario, controller``, one per grid key, ``seed, status,
        error`` and the run summary's metrics; rows in grid order, seeds innermost.
    """
    specs = plan_sweep(
        scenario,
        grid,
        seeds=seeds,
        controller=controller,
        overrides=overrides,
        controller_params=controller_params,
        baseline=baseline,
    )
    workers = sweep_backends.check_workers(workers)
    store = sweep_store.SweepStore(Path(out)) if out is not None else None
    records: dict[str, dict[str, Any]] = {}
    with (
        sweep_backends.dask_client(dask) as dask,
        store.locked() if store is not None else contextlib.nullcontext(),
    ):
        if store is not None:
            store.clean_partial()
            records = store.load_records({s.run_id for s in specs})
            if retry_failed:
                records = {k: r for k, r in records.items() if r.get("status") == "ok"}
        todo = [s for s in specs if s.run_id not in records]
        with Progress(len(specs), label="sweep", done=len(specs) - len(todo), enabled=progress) as bar:
            if len(todo) < len(specs):
                bar.note(f"{len(specs) - len(todo)} of {len(specs)} runs already saved")
            for spec, outcome in sweep_backends.execute(todo, workers=workers, dask=dask):
                record = sweep_store.make_record(spec, outcome)
                if store is not None:
                    store.save_run(spec.run_id, record, outcome.result)
                records[spec.run_id] = record
                bar.update(failed=record["status"] != "ok")
        table = sweep_store.results_table(specs, records)
        if store is not None:
            store.write_table(table)
    return table
