"""Where the runs of a sweep execute: a local pool of processes, or a ``dask.distributed`` cluster.

Every simulation runs in a fresh ``python -m platoonopt.sweep_worker`` process (libsumo holds one
simulation per process, and a simulation that crashes its process then fails alone). Locally, a
pool of ``workers`` threads each drives one such process at a time; on Dask, each task starts one on
the worker that runs it (Dask workers are daemon processes and may not fork pools of their own, but
may start programs). Results come back as pickles over a pipe, so workers need no shared filesystem.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import os
import pickle
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any, TextIO

from platoonopt.errors import ConfigError


@dataclass(frozen=True)
class Outcome:
    """What one run produced: a RunResult, or the error that stopped it."""

    result: Any | None
    error: str | None
    process_wall_time_s: float


def run_isolated(spec_json: str, live: set[subprocess.Popen] | None = None) -> tuple[int, bytes, str, float]:
    """Run one spec in a fresh worker process; returns (exit code, payload, stderr tail, wall time s).

    ``live``, when given, holds the process while it runs, so that an interrupted sweep can stop it.
    """
    env = dict(os.environ)
    env["PLATOONOPT_SWEEP_PARENT"] = str(os.getpid())
    start = time.perf_counter()
    with tempfile.TemporaryFile() as err:
        proc = subprocess.Popen(
            [sys.executable, "-m", "platoonopt.sweep_worker"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=err,
            env=env,
        )
        if live is not None:
            live.add(proc)
        try:
            payload, _ = proc.communicate(spec_json.encode())
        finally:
            if live is not None:
                live.discard(proc)
        err.seek(0, os.SEEK_END)
        err.seek(max(0, err.tell() - 4000))
        tail = err.read().decode(errors="replace")
    return proc.returncode, payload, tail, time.perf_counter() - start


def decode(returncode: int, payload: bytes, stderr_tail: str, wall_s: float) -> Outcome:
    """Turn a worker's exit status and payload into an :class:`Outcome`."""
    message: dict[str, Any] | None = None
    if payload:
        try:
            message = pickle.loads(payload)
        except Exception as exc:
            return Outcome(None, f"unreadable result from worker: {type(exc).__name__}: {exc}", wall_s)
    if message is None:
        lines = [ln.strip() for ln in stderr_tail.splitlines() if ln.strip()]
        last = lines[-1] if lines else "no output"
        return Outcome(None, f"worker process exited with code {returncode}: {last}"[:2000], wall_s)
    if message.get("status") == "ok":
        return Outcome(message["result"], None, wall_s)
    return Outcome(None, str(message.get("error") or "unknown error"), wall_s)


def execute(
    specs: Sequence[Any], *, workers: int | None = None, dask: Any = None
) -> Iterator[tuple[Any, Outcome]]:
    """Run the specs and yield ``(spec, outcome)`` as each finishes (in completion order)."""
    if not specs:
        return
    if dask is not None:
        yield from _execute_dask(specs, dask)
    else:
        yield from _execute_local(specs, workers or os.cpu_count() or 1)


def _execute_local(specs: Sequence[Any], workers: int) -> Iterator[tuple[Any, Outcome]]:
    pool = concurrent.futures.ThreadPoolExecutor(max_workers=min(workers, len(specs)))
    live: set[subprocess.Popen] = set()
    try:
        futures = {pool.submit(run_isolated, spec.to_json(), live): spec for spec in specs}
        for future in concurrent.futures.as_completed(futures):
            yield futures[future], decode(*future.result())
    finally:
        for future in futures:
            future.cancel()
        _stop(list(live))  # only non-empty when the sweep stops early
        pool.shutdown(wait=True, cancel_futures=True)


def _stop(procs: Sequence[subprocess.Popen], grace_s: float = 5.0) -> None:
    """Ask worker processes to stop (they close SUMO and clean up), then kill the ones that do not."""
    for proc in procs:
        with contextlib.suppress(ProcessLookupError):
            proc.send_signal(signal.SIGTERM)
    deadline = time.monotonic() + grace_s
    for proc in procs:
        try:
            proc.wait(timeout=max(deadline - time.monotonic(), 0.01))
        except subprocess.TimeoutExpired:
            proc.kill()


def _execute_dask(specs: Sequence[Any], dask: Any) -> Iterator[tuple[Any, Outcome]]:
    try:
        import distributed
    except ImportError:  # pragma: no cover - dask[distributed] is a dependency
        raise ConfigError("--dask", "dask.distributed is not installed") from None
    own_client = isinstance(dask, str)
    if own_client:
        try:
            client = distributed.Client(dask, timeout="10s", set_as_default=False)
        except (OSError, TimeoutError) as exc:
            raise ConfigError("--dask", f"cannot connect to scheduler {dask!r}: {exc}") from None
    else:
        client = dask
    try:
        futures = {
            client.submit(run_isolated, spec.to_json(), key=f"platoonopt-run-{spec.run_id}", pure=False): spec
            for spec in specs
        }
        for future in distributed.as_completed(list(futures), loop=client.loop):
            spec = futures[future]
            try:
                outcome = decode(*future.result())
            except Exception as exc:  # the Dask worker itself died or the task was lost
                outcome = Outcome(None, f"dask task failed: {type(exc).__name__}: {exc}"[:2000], float("nan"))
            yield spec, outcome
    finally:
        for future in futures:
            future.cancel()
        if own_client:
            client.close()


class Progress:
    """A one-line progress bar on stderr (a line per finished run when stderr is not a terminal)."""

    def __init__(
        self, total: int, *, done: int = 0, enabled: bool = True, stream: TextIO | None = None
    ) -> None:
        self.total = total
        self.done = done
        self.skipped = done
        self.failed = 0
        self.enabled = enabled and total > 0
        self.stream = stream or sys.stderr
        self.start = time.monotonic()
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        if self.enabled and done:
            self.stream.write(f"sweep: {done} of {total} runs already saved\n")
            self.stream.flush()
        if self.tty:
            self._draw()

    def update(self, ok: bool) -> None:
        self.done += 1
        self.failed += 0 if ok else 1
        self._draw()

    def _draw(self) -> None:
        if not self.enabled:
            return
        width = 30
        filled = int(width * self.done / self.total)
        computed = self.done - self.skipped
        elapsed = time.monotonic() - self.start
        rate = computed / elapsed * 60 if elapsed > 0 and computed else 0.0
        eta = (self.total - self.done) / (rate / 60) if rate else float("nan")
        text = (
            f"sweep [{'#' * filled}{'.' * (width - filled)}] {self.done}/{self.total} runs"
            f"{f' ({self.failed} failed)' if self.failed else ''}  {rate:.1f} runs/min"
            f"  elapsed {_fmt(elapsed)}  eta {_fmt(eta)}"
        )
        self.stream.write(f"\r{text}\x1b[K" if self.tty else f"{text}\n")
        self.stream.flush()

    def close(self) -> None:
        if self.enabled and self.tty:
            self.stream.write("\n")
            self.stream.flush()


def _fmt(seconds: float) -> str:
    if seconds != seconds:
        return "?"
    seconds = int(round(seconds))
    if seconds < 3600:
        return f"{seconds // 60}:{seconds % 60:02d}"
    return f"{seconds // 3600}h{seconds % 3600 // 60:02d}m"
