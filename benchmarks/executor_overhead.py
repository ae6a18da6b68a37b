"""Executor overhead: plain ``sumo -c`` vs the closed loop on the same built scenario.

Builds one scenario with background traffic (so SUMO has real work), then times, each in its own
process, alternating the variants round by round and keeping the best of ``--repeat`` rounds (other
work on the machine only ever makes a run slower):

* (a) ``sumo -c`` on the built ``.sumocfg`` (same seed): the reference of the goal;
* (b) ``sumo -c`` with the emissions device on every vehicle (``--device.emissions.probability 1``,
  no output file): SUMO computing the same per-vehicle fuel the executor's ledger reads every step,
  i.e. the least a run with fuel accounting can cost inside SUMO;
* (c) the executor with ``none`` and (d) with the threshold policy
  (``platoonopt.sumo.executor.execute`` on the same built files, i.e. ``platoonopt run`` without the
  build step), each split into SUMO's start, SUMO's steps, the controller's ``decide`` and the rest
  (the executor's own Python work per step and the result tables);
* with ``--probes``: bare libsumo step loops, with no reads and reading every vehicle's fuel every
  step with the compiled getter (what the executor does), to show what the fuel reads alone cost.

Prints wall times and ratios of (c), (d) to (a) and (b), and whether the goal (d) / (a) <= 1.15 is
met.

With ``--whole-process`` it measures what a user sees instead: the ``platoonopt run`` command (its
imports, its own build of the scenario, the closed loop, the result tables and the JSON output)
against ``sumo -c`` on the files ``platoonopt build`` writes for the same scenario, parameters and
seed. Each round runs, per controller (``--controllers``, default none, threshold, mpc), one
``sumo -c`` and one ``platoonopt run`` back to back; the ratio of each pair is taken and the median
over ``--repeat`` rounds (at least 3) is reported, as a Markdown table with the median wall times and
the command's start-up (its wall time outside the simulated run: imports, build, output). Each
round also runs the libsumo floor: a process that steps the same files to the end in one libsumo
call (no Python per step), the least an in-process executor can cost; the table gives each
command's ratio to it beside the ratio to ``sumo -c``. Ratios of
neighbouring processes hold up on a busy machine far better than absolute times, but remain noisy
there. The default case is short (i210, 900 s, background 0.3); ``--case i210-3600`` is the long one.

    python benchmarks/executor_overhead.py [--scenario i210] [--duration-s 900] [--background-ratio 0.5]
    python benchmarks/executor_overhead.py --whole-process [--case i210-3600] [--repeat 3]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

GOAL_RATIO = 1.15

#: Whole-process goals: ``platoonopt run`` / ``sumo -c`` per controller.
PROCESS_GOALS = {"none": 1.05, "threshold": 1.15}

#: Whole-process cases: (scenario, duration_s, background_ratio, seed, threshold_s).
CASES = {
    "i210-900": ("i210", 900.0, 0.3, 2, 15.0),
    "i210-3600": ("i210", 3600.0, 0.3, 2, 15.0),
}

_PROBE = r"""
import json, sys, time
import numpy as np
import libsumo
from platoonopt.sumo.binaries import sumo_binary, sumo_home
sumo_home()
cfg, seed, mode = sys.argv[1], sys.argv[2], sys.argv[3]
t0, c0 = time.perf_counter(), time.process_time()
libsumo.start([str(sumo_binary("sumo")), "-c", cfg, "--seed", seed, "--no-step-log", "true",
               "--no-warnings", "true", "--duration-log.disable", "true"])
S, raw = libsumo.simulation, libsumo._libsumo
fuel, step = raw.vehicle_getFuelConsumption, raw.simulation_step
end = S.getEndTime()
alive, ids, total = {}, (), 0.0
while S.getTime() < end - 1e-9 and (S.getTime() == 0 or S.getMinExpectedNumber() > 0):
    step(0.0)
    if mode == "mapped":
        departed, arrived = S.getDepartedIDList(), S.getArrivedIDList()
        if departed or arrived:
            alive.update(dict.fromkeys(departed))
            for v in arrived:
                alive.pop(v, None)
            ids = tuple(alive)
        total += np.fromiter(map(fuel, ids), dtype=float, count=len(ids)).sum()
libsumo.close()
wall, cpu = time.perf_counter() - t0, time.process_time() - c0
print(json.dumps({"wall_s": wall, "cpu_s": cpu, "fuel": total}))
"""

_EXECUTOR = r"""
import json, sys, tempfile, time
from pathlib import Path
import platoonopt.sumo.backend as backend
import platoonopt.sumo.executor as executor
from platoonopt.scenario.spec import build_scenario, load_scenario
spec = json.loads(sys.argv[1])
scenario = load_scenario(spec["scenario"], spec["overrides"])
params = scenario.params
folder = Path(tempfile.mkdtemp(prefix="platoonopt-bench-"))
built = build_scenario(scenario, folder / "build", seed=spec["seed"])
times = {"start_s": 0.0, "sumo_step_s": 0.0}
open_sumo, step = executor.open_sumo, backend.SumoConnection.step
def timed_open(*args, **kwargs):
    t = time.perf_counter()
    try:
        return open_sumo(*args, **kwargs)
    finally:
        times["start_s"] += time.perf_counter() - t
def timed_step(self):
    t = time.perf_counter()
    step(self)
    times["sumo_step_s"] += time.perf_counter() - t
executor.open_sumo, backend.SumoConnection.step = timed_open, timed_step
controller = executor.resolve_controller(spec["controller"], None, params)
t0, c0 = time.perf_counter(), time.process_time()
result = executor.execute(built, params, controller, seed=spec["seed"])
wall, cpu = time.perf_counter() - t0, time.process_time() - c0
s = result.summary
print(json.dumps({"wall_s": wall, "cpu_s": cpu, "controller_s": s["controller_wall_s"], **times,
                  "vehicles": s["vehicles"], "platoons": s["platoons_formed"]}))
"""


_LIBSUMO_FLOOR = r"""
import sys, time
import libsumo
from platoonopt.sumo.binaries import sumo_binary, sumo_home
sumo_home()
libsumo.start([str(sumo_binary("sumo")), "-c", sys.argv[1], "--seed", sys.argv[2], "--no-step-log", "true",
               "--no-warnings", "true", "--duration-log.disable", "true"])
libsumo.simulation.step(libsumo.simulation.getEndTime())
libsumo.close()
"""


def _run_libsumo_floor(cfg: Path, seed: int) -> dict:
    """Wall time of one process that runs the built files in libsumo to the end in one call:
    the interpreter, the libsumo import and SUMO in-process, with no Python work per step."""
    t0 = time.perf_counter()
    cmd = [sys.executable, "-c", _LIBSUMO_FLOOR, str(cfg), str(seed)]
    subprocess.run(cmd, check=True, capture_output=True)
    return {"wall_s": time.perf_counter() - t0}


def _run_json(cmd: list[str]) -> dict:
    out = subprocess.run(cmd, check=True, capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def _run_sumo(cfg: Path, seed: int, extra: list[str]) -> dict:
    """Wall and CPU time of one plain ``sumo -c`` process."""
    import resource

    from platoonopt.sumo.binaries import sumo_binary, sumo_env

    cmd = [str(sumo_binary("sumo")), "-c", str(cfg), "--seed", str(seed), "--no-step-log", "true"]
    cmd += ["--no-warnings", "true", "--duration-log.disable", "true", *extra]
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, env=sumo_env(), cwd=cfg.parent, capture_output=True)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return {"wall_s": wall, "cpu_s": (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)}


def _platoonopt() -> list[str]:
    """The ``platoonopt`` command of this interpreter's environment."""
    exe = Path(sys.executable).with_name("platoonopt")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "platoonopt"]


def _run_command(case: tuple, controller: str) -> dict:
    """Wall time of one whole ``platoonopt run`` process, and its own simulated-run wall time."""
    scenario, duration_s, background, seed, threshold_s = case
    cmd = [*_platoonopt(), "run", scenario, "--controller", controller, "--threshold-s", str(threshold_s)]
    cmd += ["--set", f"duration_s={duration_s:g}", "--set", f"background_ratio={background:g}"]
    cmd += ["--seed", str(seed), "--quiet", "--json"]
    t0 = time.perf_counter()
    out = subprocess.run(cmd, check=True, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    summary = json.loads(out.stdout)
    return {"wall_s": wall, "startup_s": wall - summary["wall_time_s"]}


def _build_command(case: tuple, folder: Path) -> Path:
    """``platoonopt build`` of ``case`` into ``folder``; returns the ``.sumocfg`` file."""
    scenario, duration_s, background, seed, _ = case
    cmd = [*_platoonopt(), "build", scenario, "--seed", str(seed), "--out", str(folder)]
    cmd += ["--set", f"duration_s={duration_s:g}", "--set", f"background_ratio={background:g}"]
    subprocess.run(cmd, check=True, capture_output=True)
    return next(folder.glob("*.sumocfg"))


def whole_process(case_name: str, controllers: list[str], repeat: int) -> str:
    """Interleaved ``sumo -c`` / ``platoonopt run`` pairs; a Markdown table of median ratios.

    Each pair's ``sumo -c`` is also followed by the libsumo floor (:func:`_run_libsumo_floor`): the
    same files stepped to the end by libsumo in one call, which is what in-process SUMO costs
    before any Python runs per step. Its ratio to ``sumo -c`` is the least any libsumo executor
    can reach; ``run / libsumo`` is the executor's own share beyond it.
    """
    import statistics

    case = CASES[case_name]
    rows: dict[str, list[tuple[float, float, dict]]] = {c: [] for c in controllers}
    floor: list[tuple[float, float]] = []
    sumo_s: list[float] = []
    with tempfile.TemporaryDirectory(prefix="platoonopt-bench-") as tmp:
        cfg = _build_command(case, Path(tmp) / "build")
        for _ in range(repeat):
            for controller in controllers:
                ref = _run_sumo(cfg, case[3], [])
                lib = _run_libsumo_floor(cfg, case[3])
                cmd = _run_command(case, controller)
                sumo_s.append(ref["wall_s"])
                floor.append((lib["wall_s"], lib["wall_s"] / ref["wall_s"]))
                rows[controller].append((cmd["wall_s"] / ref["wall_s"], cmd["wall_s"] / lib["wall_s"], cmd))
                print(
                    f"{controller}: {cmd['wall_s']:.2f} s / sumo -c {ref['wall_s']:.2f} s"
                    f" / libsumo floor {lib['wall_s']:.2f} s",
                    file=sys.stderr,
                )
    scenario, duration_s, background, seed, threshold_s = case
    lines = [
        f"{scenario}, duration_s={duration_s:g}, background_ratio={background:g}, seed {seed}, "
        f"threshold {threshold_s:g} s; median of {repeat} interleaved rounds; "
        f"sumo -c median {statistics.median(sumo_s):.2f} s",
        "",
        "| process | wall s | start-up s | / sumo -c | / libsumo floor | goal (/ sumo -c) |",
        "|---|---:|---:|---:|---:|---:|",
        f"| libsumo floor (one step call, no Python per step) | {statistics.median(w for w, _ in floor):.2f} "
        f"| | {statistics.median(r for _, r in floor):.3f} | 1 | |",
    ]
    for controller, pairs in rows.items():
        ratio = statistics.median(r for r, _, _ in pairs)
        over_floor = statistics.median(r for _, r, _ in pairs)
        wall = statistics.median(d["wall_s"] for _, _, d in pairs)
        startup = statistics.median(d["startup_s"] for _, _, d in pairs)
        goal = PROCESS_GOALS.get(controller)
        mark = "" if goal is None else f"{goal:g} ({'met' if ratio <= goal else 'not met'})"
        lines.append(
            f"| platoonopt run, {controller} | {wall:.2f} | {startup:.2f} | {ratio:.3f} "
            f"| {over_floor:.3f} | {mark} |"
        )
    return "\n".join(lines)


def main() -> int:
    from platoonopt.scenario.spec import build_scenario, load_scenario

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="i210")
    ap.add_argument("--duration-s", type=float, default=900.0)
    ap.add_argument("--background-ratio", type=float, default=0.5)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--repeat", type=int, default=None, help="rounds (default 5; whole process: pairs, >= 3)")
    ap.add_argument("--controller", default="threshold")
    ap.add_argument("--probes", action="store_true", help="also time bare libsumo loops (fuel reads)")
    ap.add_argument("--whole-process", action="store_true", help="platoonopt run vs sumo -c, whole processes")
    ap.add_argument("--case", choices=sorted(CASES), default="i210-900", help="whole-process case")
    ap.add_argument("--controllers", default="none,threshold,mpc", help="whole-process controllers")
    args = ap.parse_args()
    if args.whole_process:
        print(whole_process(args.case, args.controllers.split(","), max(args.repeat or 3, 3)))
        return 0

    args.repeat = args.repeat or 5
    overrides = {"duration_s": args.duration_s, "background_ratio": args.background_ratio}
    scenario = load_scenario(args.scenario, overrides)
    with tempfile.TemporaryDirectory(prefix="platoonopt-bench-") as tmp:
        built = build_scenario(scenario, Path(tmp) / "build", seed=args.seed)
        cfg = built.sumocfg_file

        def spec(controller: str) -> str:
            return json.dumps(
                {
                    "scenario": args.scenario,
                    "overrides": overrides,
                    "seed": args.seed,
                    "controller": controller,
                }
            )

        variants: dict[str, object] = {
            "(a) sumo -c": lambda: _run_sumo(cfg, args.seed, []),
            "(b) sumo -c, emissions device on all": lambda: _run_sumo(
                cfg, args.seed, ["--device.emissions.probability", "1"]
            ),
            "(c) executor, none": lambda: _run_json([sys.executable, "-c", _EXECUTOR, spec("none")]),
            f"(d) executor, {args.controller}": lambda: _run_json(
                [sys.executable, "-c", _EXECUTOR, spec(args.controller)]
            ),
        }
        if args.probes:
            probes = (("step", "libsumo step loop, no reads"), ("mapped", "  + every fuel, mapped"))
            for mode, label in probes:
                variants[label] = lambda mode=mode: _run_json(
                    [sys.executable, "-c", _PROBE, str(cfg), str(args.seed), mode]
                )
        best: dict[str, dict] = {}
        for _ in range(args.repeat):
            for name, fn in variants.items():
                data = fn()  # type: ignore[operator]
                if name not in best or data["wall_s"] < best[name]["wall_s"]:
                    best[name] = data

    names = list(variants)
    a, b = best[names[0]], best[names[1]]
    c, d = best[names[2]], best[names[3]]
    print(
        f"{args.scenario}: duration {args.duration_s:g} s, background_ratio {args.background_ratio:g}, "
        f"seed {args.seed}, {d['vehicles']} vehicles, {d['platoons']} platoons; best of {args.repeat} "
        "alternating rounds"
    )
    print(f"{'variant':<40} {'wall s':>7} {'/ (a)':>6} {'/ (b)':>6} {'cpu s':>7}  split (executor)")
    for name in names:
        t = best[name]
        split = ""
        if "sumo_step_s" in t:
            rest = t["wall_s"] - t["start_s"] - t["sumo_step_s"] - t["controller_s"]
            split = (
                f"start {t['start_s']:.2f}, sumo steps {t['sumo_step_s']:.2f}, "
                f"decide {t['controller_s']:.2f}, rest {rest:.2f}"
            )
        wall = t["wall_s"]
        print(
            f"{name:<40} {wall:7.3f} {wall / a['wall_s']:6.3f} {wall / b['wall_s']:6.3f} "
            f"{t['cpu_s']:7.3f}  {split}"
        )
    ratio = d["wall_s"] / a["wall_s"]
    print(
        f"goal: executor ({args.controller}) / sumo -c <= {GOAL_RATIO:g}: {ratio:.3f} -> "
        f"{'met' if ratio <= GOAL_RATIO else 'NOT met'}; against sumo -c with emissions "
        f"{d['wall_s'] / b['wall_s']:.3f}; none / sumo -c {c['wall_s'] / a['wall_s']:.3f}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
