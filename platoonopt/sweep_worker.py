"""The process that runs one simulation of a sweep: ``python -m platoonopt.sweep_worker``.

It reads a :class:`~platoonopt.sweep.RunSpec` as JSON on stdin, runs the executor and writes a
pickled ``{"status", "result" | "error", ...}`` to the stdout it was started with. SUMO's own
console output is sent to stderr, so it cannot corrupt that payload. The process exits on its own
when the sweep that started it disappears (a killed sweep leaves no simulations running), and on
SIGINT or SIGTERM it stops the simulation the same way.
"""

from __future__ import annotations

import _thread
import dataclasses
import json
import os
import pickle
import signal
import sys
import threading
import time
import traceback
from typing import Any


def _exit_when_orphaned(parent_pid: int, poll_s: float = 0.5, grace_s: float = 5.0) -> None:
    """Stop the simulation when the sweep process is gone: interrupt the main thread, so that the
    executor closes SUMO and removes its temporary files, and exit hard if that takes too long."""
    while os.getppid() == parent_pid:
        time.sleep(poll_s)
    _thread.interrupt_main()
    time.sleep(grace_s)
    os._exit(3)


def with_controller_stats(result: Any, controller: Any) -> Any:
    """``result`` with the controller's scalar ``stats()`` (solver counters, latencies) in its summary.

    The controller object lives in this process only, so its statistics travel back with the result,
    prefixed ``controller_`` (``controller_latency_ms_p99``, ``controller_failures``, ...).
    """
    stats = getattr(controller, "stats", None)
    if not callable(stats):
        return result
    extra = {
        f"controller_{k}": v
        for k, v in dict(stats()).items()
        if v is None or isinstance(v, bool | int | float | str)
    }
    return dataclasses.replace(result, summary={**dict(result.summary), **extra})


def main() -> int:
    payload_fd = os.dup(1)
    os.dup2(2, 1)  # anything written to stdout (C or Python) goes to stderr from here on
    sys.stdout = sys.stderr
    parent_pid = int(os.environ.get("PLATOONOPT_SWEEP_PARENT", os.getppid()))
    if os.getppid() != parent_pid:
        return 3
    threading.Thread(target=_exit_when_orphaned, args=(parent_pid,), daemon=True).start()
    signal.signal(signal.SIGTERM, signal.default_int_handler)  # SIGTERM unwinds like Ctrl-C

    spec = json.loads(sys.stdin.read())
    try:
        from platoonopt.scenario import load_scenario
        from platoonopt.sumo.executor import resolve_controller, run

        scenario = load_scenario(spec["scenario"], spec["overrides"] or None)
        controller = resolve_controller(
            spec["controller"], spec["controller_params"] or None, scenario.params
        )
        result = run(
            scenario, controller, seed=int(spec["seed"]), baseline=bool(spec["baseline"]), progress=False
        )
        message = {"status": "ok", "result": with_controller_stats(result, controller)}
    except Exception as exc:  # a failed run is data for the sweep, not a crash
        message = {
            "status": "failed",
            "error": f"{type(exc).__name__}: {exc}".splitlines()[0][:2000],
            "traceback": traceback.format_exc()[-8000:],
        }
    with os.fdopen(payload_fd, "wb") as fh:
        pickle.dump(message, fh, protocol=pickle.HIGHEST_PROTOCOL)
    return 0


if __name__ == "__main__":
    sys.exit(main())
