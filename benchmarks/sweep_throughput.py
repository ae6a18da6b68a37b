"""Sweep throughput with 1 and 2 local workers: the same small sweep, timed side by side.

    python benchmarks/sweep_throughput.py [--runs N] [--duration-s S]

Prints runs per minute for each and the ratio (goal: 2 workers >= 1.8x one). Each run is a real
single-junction simulation with the threshold policy in its own process; the two sweeps write into
separate temporary folders, so nothing is reused between them.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from platoonopt.sweep import sweep


def timed_sweep(workers: int, runs: int, duration_s: float, out: Path) -> float:
    """Wall time (s) of a sweep of ``runs`` thresholds x 1 seed on ``workers`` processes."""
    thresholds = [round(2.5 * i, 2) for i in range(runs)]
    start = time.perf_counter()
    table = sweep(
        "single-junction",
        {"threshold_s": thresholds},
        controller="threshold",
        overrides={"duration_s": duration_s},
        workers=workers,
        out=out,
    )
    wall = time.perf_counter() - start
    failed = int((table["status"] != "ok").sum())
    if failed:
        raise SystemExit(f"{failed} runs failed: {table['error'].dropna().iloc[0]}")
    return wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=8, help="runs in the sweep (default 8)")
    parser.add_argument("--duration-s", type=float, default=300.0, help="simulated s per run (default 300)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        # Warm the network cache so that neither timing pays for netconvert.
        timed_sweep(1, 1, 30.0, Path(tmp) / "warm")
        one = timed_sweep(1, args.runs, args.duration_s, Path(tmp) / "w1")
        two = timed_sweep(2, args.runs, args.duration_s, Path(tmp) / "w2")
    rate1, rate2 = args.runs / one * 60, args.runs / two * 60
    print(f"sweep of {args.runs} single-junction runs of {args.duration_s:g} s (threshold policy)")
    print(f"1 worker : {one:7.1f} s  {rate1:6.1f} runs/min")
    print(f"2 workers: {two:7.1f} s  {rate2:6.1f} runs/min")
    print(f"ratio 2/1: {rate2 / rate1:.2f}  (goal >= 1.8)")


if __name__ == "__main__":
    main()
