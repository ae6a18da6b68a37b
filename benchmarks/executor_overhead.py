"""Executor overhead: plain ``sumo -c`` vs the closed loop, and ways of reading fuel from libsumo.

Builds one scenario with background traffic (so SUMO has real work), then times, each in its own
process and repeated (best of ``--repeat``):

* ``sumo -c`` on the built ``.sumocfg`` (same seed): the reference;
* the executor with the threshold controller (``platoonopt.sumo.executor.execute`` on the same
  built files, i.e. ``platoonopt run`` without the build step);
* bare libsumo step loops reading every vehicle's fuel each step in different ways: nothing
  (stepping only), the ``vehicle.getFuelConsumption`` wrapper in a Python loop, the compiled
  getter mapped over the id tuple (what the executor does), ``vehicle.subscribe`` with
  ``getAllSubscriptionResults``, one ``edge.getFuelConsumption`` per edge (no per-vehicle split).

Prints wall times and ratios to ``sumo -c`` side by side. Goal: executor / sumo <= 1.15.

    python benchmarks/executor_overhead.py [--scenario i210] [--duration-s 900] [--background-ratio 0.5]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

_PROBE = r"""
import json, sys, time
import numpy as np
import libsumo
from platoonopt.sumo.binaries import sumo_binary
cfg, seed, mode = sys.argv[1], sys.argv[2], sys.argv[3]
t0, c0 = time.perf_counter(), time.process_time()
libsumo.start([str(sumo_binary("sumo")), "-c", cfg, "--seed", seed, "--no-step-log", "true",
               "--no-warnings", "true", "--duration-log.disable", "true"])
V, S, E = libsumo.vehicle, libsumo.simulation, libsumo.edge
raw = libsumo._libsumo.vehicle_getFuelConsumption
edges = [e for e in E.getIDList()]
end = S.getEndTime()
total = 0.0
while S.getTime() < end - 1e-9 and (S.getTime() == 0 or S.getMinExpectedNumber() > 0):
    libsumo.simulationStep()
    if mode == "step":
        continue
    if mode == "getter":
        for v in V.getIDList():
            total += V.getFuelConsumption(v)
    elif mode == "mapped":
        ids = V.getIDList()
        total += np.fromiter(map(raw, ids), dtype=float, count=len(ids)).sum()
    elif mode == "subscribe":
        for v in S.getDepartedIDList():
            V.subscribe(v, [libsumo.VAR_FUELCONSUMPTION])
        total += sum(d[libsumo.VAR_FUELCONSUMPTION] for d in V.getAllSubscriptionResults().values())
    elif mode == "edges":
        total += sum(map(E.getFuelConsumption, edges))
libsumo.close()
wall, cpu = time.perf_counter() - t0, time.process_time() - c0
print(json.dumps({"wall_s": wall, "cpu_s": cpu, "fuel": total}))
"""

_EXECUTOR = r"""
import json, sys, tempfile, time
from pathlib import Path
from platoonopt.scenario import build_scenario, load_scenario
from platoonopt.sumo.executor import execute, resolve_controller
spec = json.loads(sys.argv[1])
scenario = load_scenario(spec["scenario"], spec["overrides"])
seed = spec["seed"]
built = build_scenario(scenario, Path(tempfile.mkdtemp(prefix="platoonopt-bench-")) / "build", seed=seed)
params = scenario.params
controller = resolve_controller(spec["controller"], None, params)
t0, c0 = time.perf_counter(), time.process_time()
result = execute(built, params, controller, seed=seed)
wall, cpu = time.perf_counter() - t0, time.process_time() - c0
s = result.summary
print(json.dumps({"wall_s": wall, "cpu_s": cpu, "controller_s": s["controller_wall_s"],
                  "vehicles": s["vehicles"], "platoons": s["platoons_formed"]}))
"""


def _best(cmd: list[str], repeat: int, key: str = "wall_s") -> dict:
    best: dict | None = None
    for _ in range(repeat):
        out = subprocess.run(cmd, check=True, capture_output=True, text=True)
        data = json.loads(out.stdout.strip().splitlines()[-1])
        if best is None or data[key] < best[key]:
            best = data
    assert best is not None
    return best


def _sumo_times(cfg: Path, seed: int, repeat: int) -> dict:
    """Best wall time of plain ``sumo -c`` and the CPU time of that run."""
    import resource

    from platoonopt.sumo.binaries import sumo_binary, sumo_env

    best = {"wall_s": float("inf"), "cpu_s": float("inf")}
    for _ in range(repeat):
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run(
            [
                str(sumo_binary("sumo")),
                "-c",
                str(cfg),
                "--seed",
                str(seed),
                "--no-step-log",
                "true",
                "--no-warnings",
                "true",
                "--duration-log.disable",
                "true",
            ],
            check=True,
            env=sumo_env(),
            cwd=cfg.parent,
            capture_output=True,
        )
        wall = time.perf_counter() - t0
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
        if wall < best["wall_s"]:
            best = {"wall_s": wall, "cpu_s": cpu}
    return best


def main() -> int:
    from platoonopt.scenario import build_scenario, load_scenario

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="i210")
    ap.add_argument("--duration-s", type=float, default=900.0)
    ap.add_argument("--background-ratio", type=float, default=0.5)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--controller", default="threshold")
    args = ap.parse_args()

    overrides = {"duration_s": args.duration_s, "background_ratio": args.background_ratio}
    scenario = load_scenario(args.scenario, overrides)
    with tempfile.TemporaryDirectory(prefix="platoonopt-bench-") as tmp:
        built = build_scenario(scenario, Path(tmp) / "build", seed=args.seed)
        spec = json.dumps(
            {
                "scenario": args.scenario,
                "overrides": overrides,
                "seed": args.seed,
                "controller": args.controller,
            }
        )
        cfg = built.sumocfg_file
        rows: list[tuple[str, dict, str]] = []
        sumo = _sumo_times(cfg, args.seed, args.repeat)
        rows.append(("sumo -c (subprocess)", sumo, ""))
        ex = _best([sys.executable, "-c", _EXECUTOR, spec], args.repeat)
        rows.append(
            (
                f"executor, {args.controller}",
                ex,
                f"controller.decide {ex['controller_s']:.2f} s, {ex['vehicles']} vehicles, "
                f"{ex['platoons']} platoons",
            )
        )
        probes = {}
        for mode in ("step", "getter", "mapped", "subscribe", "edges"):
            probes[mode] = _best([sys.executable, "-c", _PROBE, str(cfg), str(args.seed), mode], args.repeat)
        labels = {
            "step": "libsumo step loop, no reads",
            "getter": "  + getFuelConsumption wrapper, loop",
            "mapped": "  + compiled getter, map (executor)",
            "subscribe": "  + vehicle.subscribe, all results",
            "edges": "  + edge.getFuelConsumption per edge",
        }
        for mode, data in probes.items():
            rows.append((labels[mode], data, ""))

    print(
        f"{args.scenario}: duration {args.duration_s:g} s, background_ratio {args.background_ratio:g}, "
        f"seed {args.seed}, best wall time of {args.repeat}"
    )
    print(f"{'variant':<40} {'wall s':>7} {'/ sumo':>7} {'cpu s':>7} {'/ sumo':>7}  notes")
    for name, t, note in rows:
        print(
            f"{name:<40} {t['wall_s']:7.3f} {t['wall_s'] / sumo['wall_s']:7.3f} "
            f"{t['cpu_s']:7.3f} {t['cpu_s'] / sumo['cpu_s']:7.3f}  {note}"
        )
    step = probes["step"]
    print(
        "fuel reads relative to the bare libsumo loop (wall / cpu): "
        + ", ".join(
            f"{m} {probes[m]['wall_s'] / step['wall_s']:.3f} / {probes[m]['cpu_s'] / step['cpu_s']:.3f}"
            for m in ("getter", "mapped", "subscribe", "edges")
        )
    )
    print(
        f"executor / sumo -c wall-time ratio: {ex['wall_s'] / sumo['wall_s']:.3f} (goal <= 1.15); "
        f"cpu-time ratio {ex['cpu_s'] / sumo['cpu_s']:.3f}; without the controller's own time "
        f"{(ex['wall_s'] - ex['controller_s']) / sumo['wall_s']:.3f}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
