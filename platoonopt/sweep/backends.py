"""Where the runs of a sweep execute: a local pool of processes, or a ``dask.distributed`` cluster.

Simulations run in ``python -m platoonopt.sweep.worker`` processes, never in the sweep's own
(libsumo holds one simulation per process, and a simulation that crashes its process then takes
only itself down). Locally, each of ``workers`` threads owns one serving worker process
(``--serve``) and feeds it one spec at a time, so the interpreter start-up and imports are paid
once per process, not once per run. A process that dies mid-run (a crash, a kill) fails that run
only, with the end of that run's stderr as the error; the thread starts a fresh process for its next
spec. A process is also replaced after :data:`RUNS_PER_PROCESS` runs, which bounds what a long sweep
can accumulate in one process. On Dask, each task starts a one-shot worker process on the Dask
worker that runs it (Dask workers are daemon processes and may not fork pools of their own, but may
start programs). Results come back as pickles over a pipe, so workers need no shared filesystem.
"""

from __future__ import annotations

import contextlib
import math
import os
import pickle
import queue
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

from platoonopt.errors import ConfigError
from platoonopt.sweep.worker import read_frame, write_frame

#: Runs a local worker process serves before it is replaced by a fresh one.
RUNS_PER_PROCESS = 50
#: Bytes of a run's stderr kept for its error message.
STDERR_TAIL_BYTES = 4000


@dataclass(frozen=True)
class Outcome:
    """What one run produced: a RunResult, or the error that stopped it.

    ``process_wall_time_s`` is the time from handing the spec to a worker process to its answer
    (for a process's first run, including the process start-up); ``worker_pid`` names the local
    process that ran it (``None`` on Dask).
    """

    result: Any | None
    error: str | None
    process_wall_time_s: float
    worker_pid: int | None = None


def check_workers(workers: Any, field: str = "workers") -> int | None:
    """``workers`` (local processes at once) as a positive integer, or ``None`` for the CPU count."""
    if workers is None:
        return None
    number = isinstance(workers, int | float) and not isinstance(workers, bool)
    if not number or not 1 <= workers < math.inf or int(workers) != workers:
        raise ConfigError(field, f"must be a positive integer, got {workers!r}")
    return int(workers)


def _worker_env() -> dict[str, str]:
    env = dict(os.environ)
    env["PLATOONOPT_SWEEP_PARENT"] = str(os.getpid())
    return env


def run_isolated(spec_json: str, live: set[subprocess.Popen] | None = None) -> tuple[int, bytes, str, float]:
    """Run one spec in a fresh one-shot worker process; returns (exit code, payload, stderr tail,
    wall time s).

    ``live``, when given, holds the process while it runs, so that an interrupted sweep can stop it.
    """
    start = time.perf_counter()
    with tempfile.TemporaryFile() as err:
        proc = subprocess.Popen(
            [sys.executable, "-m", "platoonopt.sweep.worker"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=err,
            env=_worker_env(),
        )
        if live is not None:
            live.add(proc)
        try:
            payload, _ = proc.communicate(spec_json.encode())
        finally:
            if live is not None:
                live.discard(proc)
        err.seek(0, os.SEEK_END)
        err.seek(max(0, err.tell() - STDERR_TAIL_BYTES))
        tail = err.read().decode(errors="replace")
    return proc.returncode, payload, tail, time.perf_counter() - start


class WorkerProcess:
    """One serving worker process (``python -m platoonopt.sweep.worker --serve``) and its stderr.

    :meth:`run` hands it one spec and waits for the answer. The process's stderr goes to an
    unnamed temporary file; the parent only reads it at offsets (``pread``), never moving the
    position the worker writes at, and gives each run the part written during that run.
    """

    def __init__(self) -> None:
        self._err = tempfile.TemporaryFile()
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "platoonopt.sweep.worker", "--serve"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=self._err,
            env=_worker_env(),
        )
        self.runs = 0
        self.alive = True

    @property
    def pid(self) -> int:
        return self.proc.pid

    def run(self, spec_json: str) -> tuple[int, bytes, str, float]:
        """Run one spec; returns (exit code, payload, stderr tail, wall time s) as :func:`run_isolated`
        does. The exit code is 0 while the process lives on; if it died during the run, the payload
        is empty, the code is the process's, and the process is not used again."""
        start = time.perf_counter()
        offset = self._stderr_size()
        payload: bytes | None = None
        try:
            write_frame(self.proc.stdin, spec_json.encode())
            payload = read_frame(self.proc.stdout)
        except (OSError, EOFError):  # the pipe broke: the process is gone or going
            payload = None
        returncode = 0
        if payload is None:
            self.alive = False
            returncode = self._reap()
        else:
            self.runs += 1
        tail = self._stderr_tail(offset)
        return returncode, payload or b"", tail, time.perf_counter() - start

    def close(self, grace_s: float = 5.0) -> None:
        """End the process: end of input lets it exit by itself; kill it if it does not in time."""
        self.alive = False
        with contextlib.suppress(OSError):
            self.proc.stdin.close()
        self._reap(grace_s)
        with contextlib.suppress(OSError):
            self.proc.stdout.close()
        self._err.close()

    def _reap(self, grace_s: float = 5.0) -> int:
        try:
            return self.proc.wait(timeout=grace_s)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            return self.proc.wait()

    def _stderr_size(self) -> int:
        return os.fstat(self._err.fileno()).st_size

    def _stderr_tail(self, since: int) -> str:
        end = self._stderr_size()
        begin = max(since, end - STDERR_TAIL_BYTES)
        return os.pread(self._err.fileno(), end - begin, begin).decode(errors="replace")


def decode(
    returncode: int, payload: bytes, stderr_tail: str, wall_s: float, pid: int | None = None
) -> Outcome:
    """Turn a worker's exit status and payload into an :class:`Outcome`."""
    message: dict[str, Any] | None = None
    if payload:
        try:
            message = pickle.loads(payload)
        except Exception as exc:
            return Outcome(None, f"unreadable result from worker: {type(exc).__name__}: {exc}", wall_s, pid)
    if message is None:
        lines = [ln.strip() for ln in stderr_tail.splitlines() if ln.strip()]
        last = lines[-1] if lines else "no output"
        return Outcome(None, f"worker process exited with code {returncode}: {last}"[:2000], wall_s, pid)
    if message.get("status") == "ok":
        return Outcome(message["result"], None, wall_s, pid)
    return Outcome(None, str(message.get("error") or "unknown error"), wall_s, pid)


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


def _execute_local(
    specs: Sequence[Any], workers: int, runs_per_process: int = RUNS_PER_PROCESS
) -> Iterator[tuple[Any, Outcome]]:
    """Run the specs on ``workers`` threads, each feeding its own serving worker process."""
    pool = _LocalPool(runs_per_process)
    todo: queue.SimpleQueue = queue.SimpleQueue()
    for spec in specs:
        todo.put(spec)
    done: queue.SimpleQueue = queue.SimpleQueue()
    threads = [
        threading.Thread(target=pool.drive, args=(todo, done), name=f"sweep-worker-{i}", daemon=True)
        for i in range(min(workers, len(specs)))
    ]
    for thread in threads:
        thread.start()
    finished = False
    try:
        for _ in range(len(specs)):
            spec, outcome, error = done.get()
            if error is not None:
                raise error
            yield spec, outcome
        finished = True
    finally:
        if not finished:  # the sweep stops early: stop the simulations still running
            pool.stop()
        for thread in threads:
            thread.join()


class _LocalPool:
    """The serving worker processes of one local sweep, and the switch that stops them all."""

    def __init__(self, runs_per_process: int) -> None:
        self.runs_per_process = max(1, int(runs_per_process))
        self._lock = threading.Lock()
        self._live: set[WorkerProcess] = set()
        self._stopping = False

    def drive(self, todo: queue.SimpleQueue, done: queue.SimpleQueue) -> None:
        """Thread body: take specs until none are left, run each on this thread's process."""
        worker: WorkerProcess | None = None
        try:
            while not self._stopping:
                try:
                    spec = todo.get_nowait()
                except queue.Empty:
                    break
                if worker is None:
                    worker = self._start()
                    if worker is None:
                        break
                outcome = decode(*worker.run(spec.to_json()), pid=worker.pid)
                done.put((spec, outcome, None))
                if not worker.alive or worker.runs >= self.runs_per_process:
                    self._retire(worker)
                    worker = None
        except BaseException as exc:  # reported to the consuming thread, which raises it
            done.put((None, None, exc))
        finally:
            if worker is not None:
                self._retire(worker)

    def stop(self) -> None:
        """Stop every live process (they close SUMO and clean up); no new ones start."""
        with self._lock:
            self._stopping = True
            procs = [w.proc for w in self._live]
        _stop(procs)

    def _start(self) -> WorkerProcess | None:
        with self._lock:
            if self._stopping:
                return None
            worker = WorkerProcess()
            self._live.add(worker)
            return worker

    def _retire(self, worker: WorkerProcess) -> None:
        worker.close()
        with self._lock:
            self._live.discard(worker)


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


@contextlib.contextmanager
def dask_client(dask: Any) -> Iterator[Any]:
    """The ``distributed.Client`` for ``dask``: connected here for an address (and closed at the end),
    passed through for a client or ``None``. Connecting first means an unreachable scheduler is a
    one-line error before anything is written."""
    if not isinstance(dask, str):
        yield dask
        return
    try:
        import distributed
    except ImportError:  # pragma: no cover - dask[distributed] is a dependency
        raise ConfigError("--dask", "dask.distributed is not installed") from None
    try:
        client = distributed.Client(dask, timeout="10s", set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise ConfigError("--dask", f"cannot connect to scheduler {dask!r}: {exc}") from None
    try:
        yield client
    finally:
        client.close()


def _execute_dask(specs: Sequence[Any], dask: Any) -> Iterator[tuple[Any, Outcome]]:
    import distributed

    with dask_client(dask) as client:
        yield from _gather_dask(specs, client, distributed)


def _gather_dask(specs: Sequence[Any], client: Any, distributed: Any) -> Iterator[tuple[Any, Outcome]]:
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
