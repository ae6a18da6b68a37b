"""MPC latency, OSQP object vs cvxpy-DPP per solve, surrogate fuel gap vs IPOPT, MPC/threshold wall time.

Run: ``python benchmarks/mpc_latency.py [--duration-s 900] [--scenario i210] [--rounds 2] [--no-sumo]``;
``--sumo-only --mpc repair_window=0 --mpc repair_window=1`` interleaves MPC variants.
Prints measurements side by side; nothing here is asserted (timing targets live in benchmarks, not in tests).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from platoonopt.controllers.base import (
    ControlContext,
    DetectionEvent,
    JoinPlatoon,
    JunctionInfo,
    JunctionPassage,
    LeavePlatoon,
    Observation,
    ReleaseSpeed,
    SetSpeed,
    VehicleState,
)
from platoonopt.controllers.mpc import MpcController
from platoonopt.controllers.nlp import SpeedProfileNLP
from platoonopt.controllers.qp import CvxpySpeedProfileQP, FuelSurrogate, ProfileLimits, SpeedProfileQP
from platoonopt.fuel import FuelModel
from platoonopt.params import RunParams

P = RunParams()
V0_MPS, V_CAP_MPS, V_MIN_MPS = P.v0_mps, P.v_cap_mps, P.v_min_mps


def synthetic_latency(duration_s: float = 900.0, headway_s: float = 8.0, seed: int = 0) -> dict[str, object]:
    """Closed loop on a point-mass plant: Poisson trucks on two approaches of one junction."""
    rng = np.random.default_rng(seed)
    departs = np.cumsum(rng.exponential(headway_s, size=int(duration_s / headway_s * 2)))
    departs = departs[departs < duration_s - 120]
    trucks = [
        dict(
            id=f"t{i}",
            branch=("main", "ramp")[i % 2],
            depart=float(t),
            pos=-1.0,
            v=V0_MPS,
            target=None,
            pred=None,
        )
        for i, t in enumerate(departs)
    ]
    ctx = ControlContext(
        (JunctionInfo("J1", P.d1_m, P.d2_m, P.threshold_s, {"m0": 0.0}),),
        V0_MPS,
        V_CAP_MPS,
        P.accel_mps2,
        P.decel_mps2,
        P.eta,
        P.step_length_s,
        P.control_period_s,
        FuelModel.from_sumo(P.cav_emission_class),
    )
    ctrl = MpcController()
    ctrl.reset(ctx)
    now, step = 0.0, P.step_length_s
    while now < duration_s:
        dets, passes = [], []
        for _ in range(int(round(P.control_period_s / step))):
            now += step
            for t in trucks:
                if now < t["depart"]:
                    continue
                if t["pos"] < 0:
                    t["pos"] = 0.0
                    dets.append(DetectionEvent(t["id"], "J1", t["branch"], now, V0_MPS, P.d1_m, ("a", "m0")))
                    continue
                target = V0_MPS if t["target"] is None else min(t["target"], V_CAP_MPS)
                new = t["v"] + max(min(target - t["v"], P.accel_mps2 * step), -P.decel_mps2 * step)
                before = t["pos"]
                t["pos"] += 0.5 * (t["v"] + new) * step
                t["v"] = new
                if before < P.d1_m <= t["pos"]:
                    passes.append(JunctionPassage(t["id"], "J1", t["branch"], now))
        states = {
            t["id"]: VehicleState(
                t["id"], t["v"], 0.0, "e", "J1", P.d1_m - t["pos"], predecessor_id=t["pred"]
            )
            for t in trucks
            if 0 <= t["pos"] < P.d1_m
        }
        for cmd in ctrl.decide(Observation(now, tuple(dets), tuple(passes), states)):
            truck = next(t for t in trucks if t["id"] == cmd.vehicle_id)
            if isinstance(cmd, SetSpeed):
                truck["target"] = cmd.speed_mps
            elif isinstance(cmd, ReleaseSpeed):
                truck["target"] = None
            elif isinstance(cmd, JoinPlatoon):  # the links as an executor keeps them
                truck["pred"] = cmd.leader_id
            elif isinstance(cmd, LeavePlatoon):
                truck["pred"] = None
    return ctrl.stats()


def osqp_vs_cvxpy(n_problems: int = 200, seed: int = 0) -> None:
    fuel = FuelModel.from_sumo(P.cav_emission_class)
    limits = ProfileLimits(V_MIN_MPS, V_CAP_MPS, P.accel_mps2, 0.08, 1.0)
    surrogate = FuelSurrogate.fit(fuel, limits)
    print(
        f"surrogate fit ({P.cav_emission_class}, v in [{V_MIN_MPS:.2f}, {V_CAP_MPS:.2f}] m/s, "
        f"a in [-0.08, 0.5] m/s²): rmse {surrogate.rmse_mg_s:.1f} mg/s, "
        f"max {surrogate.max_abs_err_mg_s:.1f} mg/s, mean rate {surrogate.mean_rate_mg_s:.1f} mg/s "
        f"({100 * surrogate.rmse_mg_s / surrogate.mean_rate_mg_s:.2f} %)"
    )
    rng = np.random.default_rng(seed)
    problems = [(1000.0, float(rng.uniform(68.0, 88.0)), V0_MPS, V0_MPS) for _ in range(n_problems)]
    for n_steps in (20, 40):
        qp = SpeedProfileQP(surrogate, limits, n_steps)
        cq = CvxpySpeedProfileQP(surrogate, limits, n_steps)
        first = cq.solve(*problems[0]).solve_time_s
        t_osqp, t_cvx, diff = [], [], 0.0
        for prob in problems:
            a = qp.solve(*prob, key="bench")
            b = cq.solve(*prob)
            t_osqp.append(a.solve_time_s)
            t_cvx.append(b.solve_time_s)
            if a.ok and b.ok:
                diff = max(diff, float(np.max(np.abs(a.speed_mps - b.speed_mps))))
        o_med, o_p99 = 1e3 * np.median(t_osqp), 1e3 * np.percentile(t_osqp, 99)
        c_med, c_p99 = 1e3 * np.median(t_cvx), 1e3 * np.percentile(t_cvx, 99)
        print(
            f"N={n_steps:3d}: OSQP object median {o_med:.3f} ms (p99 {o_p99:.3f}) | cvxpy DPP median "
            f"{c_med:.3f} ms (p99 {c_p99:.3f}, first {1e3 * first:.1f}) | ratio {c_med / o_med:.1f}x | "
            f"max speed diff {diff:.2e} m/s"
        )


def surrogate_gap() -> None:
    print("fuel of the QP profile vs the IPOPT profile, both evaluated with the exact SUMO rate (1000 m):")
    print(
        f"{'class':18s} {'decel':>6s} {'T_s':>6s} {'qp_g':>9s} {'ipopt_g':>9s} {'gap_%':>7s} {'ipopt_ms':>9s}"
    )
    for cls in ("HBEFA3/HDV_D_EU6", "HBEFA3/HDV", "HBEFA3/PC_G_EU4"):
        fuel = FuelModel.from_sumo(cls)
        for decel in (0.08, 1.0):
            limits = ProfileLimits(V_MIN_MPS, V_CAP_MPS, P.accel_mps2, decel, 1.0)
            qp = SpeedProfileQP(FuelSurrogate.fit(fuel, limits), limits, 30)
            nlp = SpeedProfileNLP(fuel, limits, 30)
            for duration in (66.0, 74.56, 90.0):
                q = qp.solve(1000.0, duration, V0_MPS, V0_MPS)
                r = nlp.solve(1000.0, duration, V0_MPS, V0_MPS, initial=q)
                if not (q.ok and r.ok):
                    print(f"{cls:18s} {decel:6.2f} {duration:6.2f}  qp {q.status}, ipopt {r.status[:40]}")
                    continue
                fq, fr = q.fuel_g(fuel), r.fuel_g(fuel)
                print(
                    f"{cls:18s} {decel:6.2f} {duration:6.2f} {fq:9.3f} {fr:9.3f} {100 * (fq - fr) / fr:7.3f} "
                    f"{1e3 * r.solve_time_s:9.1f}"
                )


def sumo_wall_ratio(
    duration_s: float,
    scenario: str = "single-junction",
    rounds: int = 2,
    seed: int = 0,
    variants: tuple[str, ...] = ("",),
    drain: bool = False,
) -> None:
    """Threshold and MPC runs of the same scenario and seed, interleaved ``rounds`` times (the
    machine's load hits both alike); the ratio is of the median wall times. ``variants``: MPC
    keyword settings, each ``name=value[,name=value]`` ("" the defaults), run in turn each round.
    Decision latency is also reported as CPU time of the deciding thread (``time.thread_time``),
    which the machine's load does not inflate."""
    from platoonopt.scenario import load_scenario
    from platoonopt.sumo.executor import run

    overrides: dict[str, float] = {"duration_s": duration_s}
    if drain:  # go on until every vehicle left, as the compare's runs do
        from platoonopt.params import DEFAULT_DRAIN_S

        overrides["drain_s"] = DEFAULT_DRAIN_S
    v_min = load_scenario(scenario, overrides).params.v_min_mps
    names = ["threshold", *(f"mpc {v}".strip() for v in variants)]
    walls: dict[str, list[float]] = {name: [] for name in names}
    cpus: dict[str, list[float]] = {name: [] for name in names}
    for _ in range(rounds):
        for name, variant in zip(names, (None, *variants), strict=True):
            ctrl = "threshold" if variant is None else MpcController(v_min_mps=v_min, **_settings(variant))
            cpu_ms: list[float] = []
            if variant is not None:
                ctrl.decide = _cpu_timed(ctrl.decide, cpu_ms)
            start, cpu0 = time.perf_counter(), time.process_time()
            result = run(scenario, ctrl, seed=seed, overrides=overrides)
            walls[name].append(time.perf_counter() - start)
            cpus[name].append(time.process_time() - cpu0)
            print(
                f"{name:9s} wall {walls[name][-1]:7.2f} s  cpu {cpus[name][-1]:6.2f} s  "
                f"total_fuel_g {result.summary['total_fuel_g']:.1f}  "
                f"platoons {result.summary.get('platoons_formed')}"
            )
            if variant is not None:
                stats = ctrl.stats()
                print(
                    f"          decision latency median {stats['latency_ms_median']:.2f} ms, "
                    f"p99 {stats['latency_ms_p99']:.2f} ms (wall); CPU median "
                    f"{np.median(cpu_ms):.2f} ms, p99 {np.percentile(cpu_ms, 99):.2f} ms over "
                    f"{stats['decisions']} decisions; pairings {stats['pairings']} "
                    f"(windowed {stats['window_pairings']}), plans kept {stats['plans_kept']}, QP solves "
                    f"{stats['solves']}, profiles kept {stats['profiles_kept']}, "
                    f"failures {stats['failures']}, fallbacks {stats['fallbacks']}"
                )
    for name in names[1:]:
        wall = float(np.median(walls[name]) / np.median(walls["threshold"]))
        cpu = float(np.median(cpus[name]) / np.median(cpus["threshold"]))
        print(
            f"{name} / threshold on {scenario} ({duration_s:g} s, seed {seed}, {rounds} rounds): "
            f"wall {wall:.2f}, cpu {cpu:.2f}"
        )


def _settings(variant: str) -> dict[str, float]:
    """``name=value[,name=value]`` as MPC keyword settings (numbers)."""
    out: dict[str, float] = {}
    for item in filter(None, variant.split(",")):
        key, _, value = item.partition("=")
        out[key] = int(value) if value.lstrip("-").isdigit() else float(value)
    return out


def _cpu_timed(decide, cpu_ms: list[float]):
    """``decide`` recording the CPU time (ms) of the calling thread per call into ``cpu_ms``."""

    def timed(observation):
        start = time.thread_time()
        commands = decide(observation)
        cpu_ms.append((time.thread_time() - start) * 1e3)
        return commands

    return timed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--duration-s", type=float, default=900.0)
    parser.add_argument("--no-sumo", action="store_true", help="skip the closed-loop SUMO runs")
    parser.add_argument("--scenario", default="single-junction", help="scenario of the closed-loop runs")
    parser.add_argument("--rounds", type=int, default=2, help="interleaved threshold/MPC rounds")
    parser.add_argument(
        "--mpc",
        action="append",
        default=None,
        help="MPC settings of one variant, name=value[,name=value] (repeat to interleave variants)",
    )
    parser.add_argument("--sumo-only", action="store_true", help="only the closed-loop SUMO runs")
    parser.add_argument("--seed", type=int, default=0, help="seed of the closed-loop runs")
    parser.add_argument("--drain", action="store_true", help="closed-loop runs drain, as the compare's")
    args = parser.parse_args()
    variants = tuple(args.mpc) if args.mpc else ("",)
    if args.sumo_only:
        sumo_wall_ratio(args.duration_s, args.scenario, args.rounds, args.seed, variants, args.drain)
        return
    stats = synthetic_latency(args.duration_s)
    print(
        f"synthetic closed loop ({args.duration_s:g} s, one junction): decision latency median "
        f"{stats['latency_ms_median']:.2f} ms, p99 {stats['latency_ms_p99']:.2f} ms over "
        f"{stats['decisions']} decisions; "
        f"QP median {stats['qp_ms_median']:.3f} ms; solves {stats['solves']}, failures {stats['failures']}, "
        f"fallbacks {stats['fallbacks']}, pairings {stats['pairings']}, plans kept {stats['plans_kept']}"
    )
    osqp_vs_cvxpy()
    surrogate_gap()
    if not args.no_sumo:
        try:
            sumo_wall_ratio(args.duration_s, args.scenario, args.rounds, args.seed, variants, args.drain)
        except Exception as exc:  # report, do not hide: the executor may be mid-change
            print(f"SUMO runs failed: {type(exc).__name__}: {exc}")


if __name__ == "__main__":
    main()
