"""The process that runs one simulation of a sweep: ``python -m platoonopt.sweep_worker``.

It reads a :class:`~platoonopt.sweep.RunSpec` as JSON on stdin, runs the executor and writes a
pickled ``{"status", "result" | "error", ...}`` to the stdout it was started with. SUMO's own
console output is sent to stderr, so it cannot corrupt that payload. The process exits on its own
when the sweep that started it disappears (a killed sweep leaves no simulations running).
"""

from __future__ import annotations

import json
import os
import pickle
import sys
import threading
import time
import traceback


def _exit_when_orphaned(parent_pid: int, poll_s: float = 0.5) -> None:
    while True:
        time.sleep(poll_s)
        if os.getppid() != parent_pid:
            os._exit(3)


def main() -> int:
    payload_fd = os.dup(1)
    os.dup2(2, 1)  # anything written to stdout (C or Python) goes to stderr from here on
    sys.stdout = sys.stderr
    parent_pid = int(os.environ.get("PLATOONOPT_SWEEP_PARENT", os.getppid()))
    if os.getppid() != parent_pid:
        return 3
    threading.Thread(target=_exit_when_orphaned, args=(parent_pid,), daemon=True).start()

    spec = json.loads(sys.stdin.read())
    try:
        from platoonopt.sumo.executor import run

        result = run(
            spec["scenario"],
            spec["controller"],
            seed=int(spec["seed"]),
            overrides=spec["overrides"],
            controller_params=spec["controller_params"] or None,
            baseline=bool(spec["baseline"]),
            progress=False,
        )
        message = {"status": "ok", "result": result}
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
