"""How a comparison's simulations run beside its analysis, so that neither waits for the other.

A comparison needs three kinds of work: simulations (in worker processes or on Dask), the analytic
thresholds r* the ``threshold_r*`` and ``threshold_size`` runs are made at, and the hindsight bounds
priced on the ``none`` runs' detections. Done one after the other, the analysis leaves the workers
idle before the first run and after the last. Here:

1. the runs that need no r* (``none``, the threshold grid, the MPCs; the longest first) start at
   once, while this process works out r* (:class:`Background`);
2. the runs at r* follow, while this process prices the bounds on the saved ``none`` runs;
3. the table of every run is read back from the sweep folder, in the order of the policies.

Every run is independent of when it runs, so the numbers are those of running the phases in turn.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Generic, TypeVar

import pandas as pd

T = TypeVar("T")

#: Controllers whose runs take longest: queued first, so that no long run is left for the end.
SLOW_CONTROLLERS = ("mpc-network", "mpc")


class Background(Generic[T]):
    """``fn(*args, **kwargs)`` on a daemon thread; :meth:`result` waits and returns it or raises.

    A daemon thread: a comparison interrupted while its analysis runs exits at once.
    """

    def __init__(self, fn: Callable[..., T], *args: Any, **kwargs: Any) -> None:
        self._value: T | None = None
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, args=(fn, args, kwargs), daemon=True)
        self._thread.start()

    def _run(self, fn: Callable[..., T], args: tuple[Any, ...], kwargs: dict[str, Any]) -> None:
        try:
            self._value = fn(*args, **kwargs)
        except BaseException as exc:  # re-raised in the thread that asks for the result
            self._error = exc

    def result(self) -> T:
        self._thread.join()
        if self._error is not None:
            raise self._error
        return self._value  # type: ignore[return-value]


@dataclass(frozen=True)
class PolicyRuns:
    """How a comparison's simulations run: scenario, seeds, fixed parameters, where and how shown."""

    scenario: str | os.PathLike[str]
    seeds: tuple[int, ...]
    overrides: Mapping[str, Any]
    workers: int | None
    dask_address: Any
    progress: bool

    def sweep(
        self, grids: Sequence[Mapping[str, Sequence[Any]]], folder: Path, *, progress: bool | None = None
    ) -> pd.DataFrame:
        """Every run of ``grids`` (those not yet saved in ``folder`` are run); one row per run."""
        from platoonopt.sweep.run import sweep

        return sweep(
            self.scenario,
            list(grids),
            seeds=self.seeds,
            overrides=self.overrides,
            workers=self.workers,
            dask=self.dask_address,
            out=folder,
            progress=self.progress if progress is None else progress,
        )


def slow_first(grids: Sequence[Mapping[str, Sequence[Any]]]) -> list[Mapping[str, Sequence[Any]]]:
    """``grids`` with the slow controllers' grids first (in :data:`SLOW_CONTROLLERS` order)."""

    def rank(grid: Mapping[str, Sequence[Any]]) -> int:
        names = list(grid.get("controller", ()))
        for i, name in enumerate(SLOW_CONTROLLERS):
            if name in names:
                return i
        return len(SLOW_CONTROLLERS)

    return sorted(grids, key=rank)
