"""Step overhead of the learning environment: an episode of ``platoonopt/Junction-v0`` (or
``I210-v0``) against the threshold run it reproduces.

An episode whose every action is the threshold r (``action="threshold"``) is the threshold run at r
(same files, seed and numbers; the script checks the total fuel is equal), so the wall time
difference is what the environment adds: pausing the loop at each join decision, the observation
vector, the reward and info. Per case and round, one threshold run (``platoonopt.run``) and one
episode (reset to termination, then ``result()``) run back to back in this process, after one
warm-up of each; the ratio of each pair is taken and the median over ``--repeat`` rounds reported,
with the overhead per decision step. Goal: episode / run <= 1.2.

    python benchmarks/env_overhead.py [--duration-s 600] [--repeat 5] [--seed 2]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import platoonopt
from platoonopt.envs import CoordinationEnv

GOAL_RATIO = 1.2
SCENARIOS = {"platoonopt/Junction-v0": "single-junction", "platoonopt/I210-v0": "i210"}


def threshold_run(scenario: str, seed: int, overrides: dict) -> tuple[float, float]:
    t0 = time.perf_counter()
    result = platoonopt.run(scenario, "threshold", seed=seed, overrides=overrides)
    return time.perf_counter() - t0, float(result.summary["total_fuel_g"])


def episode(scenario: str, seed: int, overrides: dict) -> tuple[float, float, int]:
    env = CoordinationEnv(scenario, overrides=overrides, action="threshold")
    action = np.array([overrides["threshold_s"]], dtype=np.float32)
    t0 = time.perf_counter()
    env.reset(seed=seed)
    steps, terminated = 0, False
    while not terminated:
        _obs, _reward, terminated, _trunc, _info = env.step(action)
        steps += 1
    total = float(env.result().summary["total_fuel_g"])
    wall = time.perf_counter() - t0
    env.close()
    return wall, total, steps


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration-s", type=float, default=600.0)
    ap.add_argument("--threshold-s", type=float, default=15.0)
    ap.add_argument("--seed", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)
    overrides = {"duration_s": args.duration_s, "threshold_s": args.threshold_s}
    rows = []
    for env_id, scenario in SCENARIOS.items():
        threshold_run(scenario, args.seed, overrides)  # warm-up: imports, SUMO's libraries
        episode(scenario, args.seed, overrides)
        ratios, runs, eps = [], [], []
        for _ in range(args.repeat):
            run_s, run_fuel = threshold_run(scenario, args.seed, overrides)
            ep_s, ep_fuel, steps = episode(scenario, args.seed, overrides)
            if ep_fuel != run_fuel:
                raise SystemExit(
                    f"{env_id}: the episode is not the threshold run ({ep_fuel} != {run_fuel} g)"
                )
            ratios.append(ep_s / run_s)
            runs.append(run_s)
            eps.append(ep_s)
        run_s, ep_s = statistics.median(runs), statistics.median(eps)
        rows.append((env_id, steps, run_s, ep_s, statistics.median(ratios), (ep_s - run_s) / steps * 1e3))
    print(
        f"duration_s={args.duration_s:g}, threshold_s={args.threshold_s:g}, seed={args.seed}, "
        f"median of {args.repeat} rounds\n"
    )
    print("| environment | decision steps | threshold run s | episode s | episode / run | overhead ms/step |")
    print("|---|---:|---:|---:|---:|---:|")
    for env_id, steps, run_s, ep_s, ratio, per_step in rows:
        print(f"| {env_id} | {steps} | {run_s:.3f} | {ep_s:.3f} | {ratio:.3f} | {per_step:+.2f} |")
    worst = max(r[4] for r in rows)
    print(
        f"\ngoal episode / run <= {GOAL_RATIO}: {'met' if worst <= GOAL_RATIO else 'NOT met'} "
        f"(worst {worst:.3f})"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
