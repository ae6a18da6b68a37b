"""Fuel and controller time of the threshold rule's re-planning tolerance, on the same seeds.

``replan_tolerance_s`` > 0 keeps a follower's catch-up profile while it stays within that arrival
error of it, instead of re-planning every control period: less work, different commands. This
runs the threshold rule with tolerance 0 (the default) and the given one on I-210 (600 s of demand,
run until every trip is done, as ``platoonopt compare`` runs it) over the seeds, and prints the mean
total fuel and the rule's own time (``controller_wall_s``) per threshold and tolerance, and the
fuel change.

    python benchmarks/replan_tolerance.py [--seeds 3] [--thresholds-s 15,25] [--tolerance-s 0.5]
"""

from __future__ import annotations

import argparse

import platoonopt
from platoonopt.params import DEFAULT_DRAIN_S


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--thresholds-s", default="15,25")
    ap.add_argument("--tolerance-s", type=float, default=0.5)
    ap.add_argument("--duration-s", type=float, default=600.0)
    ap.add_argument("--workers", type=int, default=None)
    args = ap.parse_args()
    thresholds = [float(r) for r in args.thresholds_s.split(",")]
    key = "controller.replan_tolerance_s"
    table = platoonopt.sweep(
        "i210",
        {"controller": ["threshold"], "threshold_s": thresholds, key: [0.0, args.tolerance_s]},
        seeds=args.seeds,
        overrides={"duration_s": args.duration_s, "drain_s": DEFAULT_DRAIN_S},
        workers=args.workers,
    )
    means = table.groupby(["threshold_s", key])[["total_fuel_g", "controller_wall_s"]].mean()
    print(f"i210, {args.duration_s:g} s + drain, seeds 0-{args.seeds - 1}: means over seeds")
    print(f"{'r_s':>6} {'tolerance_s':>11} {'total_fuel_g':>14} {'controller_s':>12} {'fuel change':>12}")
    for r in thresholds:
        base = means.loc[(r, 0.0), "total_fuel_g"]
        for tol in (0.0, args.tolerance_s):
            fuel, wall = means.loc[(r, tol)]
            change = 100.0 * (fuel - base) / base
            print(f"{r:6g} {tol:11g} {fuel:14.1f} {wall:12.2f} {change:+11.3f}%")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
