"""Arrival maneuvers: how a vehicle reaches its junction at a chosen time, and the fuel that costs.

The optimizing controller prices every candidate arrival time with one maneuver shape, built from
the vehicle's measured state: change speed at the limit rate to a cruise speed, cruise, and change
speed again so as to reach the junction at the junction speed V0 (speeding up at ``accel_mps2``,
slowing at ``decel_mps2``). The uncoordinated maneuver is the one that cruises at V0.

This is the paper's ``complete`` ΔF1 shape (accelerate from V0 to V_f, cruise, slow to the leader's
speed at the junction) generalised to leaders that slow down and to any start state. Since every
maneuver of a vehicle covers the same distance and ends at the same speed at the junction, what it
does afterwards is identical, so the difference in maneuver fuel is exactly its ΔF1 (the c0 time
term included: arriving earlier means less time on the road).

Arrival time is strictly decreasing in the cruise speed V while there is a cruise phase
(dT/dV = -s_cruise / V^2: the ramps' time and distance change as dt = ds / V), so a grid of cruise
speeds gives a monotone table of (arrival time, fuel) that the pairing interpolates. Fuel is the
integral of ``FuelModel.rate_mg_s`` (SUMO's clamp at zero and coasting cut included) over each phase
by 8-point Gauss-Legendre quadrature, exact for the polynomial wherever neither cut is active. The
fuel model is any :class:`~platoonopt.consumption.CostModel` (its ``cost_rate_milli_s``): with the
electric truck every "fuel" here is battery energy in Wh.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from platoonopt.errors import ConfigError, check_range

_GL_NODES, _GL_WEIGHTS = np.polynomial.legendre.leggauss(8)


@dataclass(frozen=True)
class ManeuverLimits:
    """Speed and acceleration limits of a coordinated vehicle.

    Attributes:
        v_min_mps: lowest cruise speed a vehicle may be slowed to (a leader waiting for followers).
        v_cap_mps: highest speed, V̂f (a follower catching up).
        accel_mps2: acceleration used to speed up.
        decel_mps2: deceleration (positive) used to slow down.
        v_end_mps: speed at the junction (the cruise speed V0).
    """

    v_min_mps: float
    v_cap_mps: float
    accel_mps2: float
    decel_mps2: float
    v_end_mps: float

    def __post_init__(self) -> None:
        check_range("v_min_mps", self.v_min_mps, 0, None, lo_open=True)
        check_range("v_cap_mps", self.v_cap_mps, self.v_min_mps, None)
        check_range("accel_mps2", self.accel_mps2, 0, None, lo_open=True)
        check_range("decel_mps2", self.decel_mps2, 0, None, lo_open=True)
        if not self.v_min_mps <= self.v_end_mps <= self.v_cap_mps:
            raise ConfigError(
                "v_end_mps", f"must lie in [v_min_mps, v_cap_mps] = [{self.v_min_mps:g}, {self.v_cap_mps:g}]"
            )


def ramp_fuel_g(
    fuel_model: object, v_start_mps: np.ndarray, accel_mps2: np.ndarray, duration_s: np.ndarray
) -> np.ndarray:
    """Fuel (g) of constant-acceleration phases, vectorized: ∫ rate_mg_s(v0 + a t, a) dt over [0, T]."""
    v_start = np.asarray(v_start_mps, dtype=float)
    accel = np.asarray(accel_mps2, dtype=float)
    duration = np.asarray(duration_s, dtype=float)
    v_start, accel, duration = np.broadcast_arrays(v_start, accel, duration)
    t = 0.5 * duration[..., None] * (_GL_NODES + 1.0)
    speed = np.maximum(v_start[..., None] + accel[..., None] * t, 0.0)
    rate = fuel_model.cost_rate_milli_s(speed, np.broadcast_to(accel[..., None], speed.shape))  # type: ignore[attr-defined]
    return 0.5 * duration * np.sum(_GL_WEIGHTS * rate, axis=-1) / 1000.0


def _ramp(
    v1: np.ndarray, v2: np.ndarray, limits: ManeuverLimits
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(acceleration, duration, distance) of the limit-rate speed change v1 -> v2."""
    accel = np.where(v2 >= v1, limits.accel_mps2, -limits.decel_mps2)
    duration = (v2 - v1) / accel
    return accel, duration, 0.5 * (v1 + v2) * duration


@dataclass(frozen=True, eq=False)
class ArrivalTable:
    """For one vehicle: fuel (g) of reaching the junction after each feasible duration (s from now).

    ``duration_s`` is increasing; ``baseline_*`` is the uncoordinated maneuver (cruise at V0).
    """

    duration_s: np.ndarray
    fuel_g: np.ndarray
    cruise_speed_mps: np.ndarray
    baseline_duration_s: float
    baseline_fuel_g: float

    @property
    def earliest_s(self) -> float:
        return float(self.duration_s[0])

    @property
    def latest_s(self) -> float:
        return float(self.duration_s[-1])

    def delta_fuel_g(self, duration_s: np.ndarray | float, tol_s: float = 0.0) -> np.ndarray:
        """ΔF1 (g) of arriving after ``duration_s``: +inf outside the feasible window widened by ``tol_s``.

        Durations in the widened margin are priced at the nearest feasible duration.
        """
        d = np.asarray(duration_s, dtype=float)
        inside = (d >= self.earliest_s - tol_s - 1e-12) & (d <= self.latest_s + tol_s + 1e-12)
        if len(self.duration_s) == 1:
            fuel = np.full(d.shape, float(self.fuel_g[0]))
        else:
            fuel = np.interp(d, self.duration_s, self.fuel_g)
        return np.where(inside, fuel - self.baseline_fuel_g, np.inf)

    def window(self, durations_s: np.ndarray, tol_s: float = 0.0) -> tuple[int, int]:
        """The slice of sorted ``durations_s`` inside the window widened by ``tol_s``, where
        :meth:`delta_fuel_g` is finite."""
        lo = int(np.searchsorted(durations_s, self.earliest_s - tol_s - 1e-12, side="left"))
        hi = int(np.searchsorted(durations_s, self.latest_s + tol_s + 1e-12, side="right"))
        return lo, max(lo, hi)

    def cruise_speed_for(self, duration_s: float) -> float:
        """The cruise speed of the maneuver that arrives after ``duration_s`` (clipped to the window)."""
        if len(self.duration_s) == 1:
            return float(self.cruise_speed_mps[0])
        return float(np.interp(duration_s, self.duration_s, self.cruise_speed_mps))

    def clip(self, duration_s: float) -> float:
        return float(min(max(duration_s, self.earliest_s), self.latest_s))


def arrival_table(
    dist_m: float, speed_mps: float, limits: ManeuverLimits, fuel_model: object, n_speeds: int = 241
) -> ArrivalTable:
    """Tabulate the three-phase arrival maneuvers of a vehicle ``dist_m`` before its junction.

    Cruise speeds run over ``n_speeds`` points of [v_min, v_cap] plus the current and the junction
    speed. A vehicle too close to change speed fully before the junction (the direct ramp from its
    speed to V0 does not fit) has a single option: ramp towards V0 for the remaining distance.
    """
    check_range("dist_m", dist_m, 0, None)
    check_range("speed_mps", speed_mps, 0, None)
    vs = float(speed_mps)
    ve = limits.v_end_mps
    speeds = np.unique(
        np.concatenate(
            [
                np.linspace(limits.v_min_mps, limits.v_cap_mps, n_speeds),
                [min(max(vs, limits.v_min_mps), limits.v_cap_mps), ve],
            ]
        )
    )
    a1, t1, s1 = _ramp(np.full_like(speeds, vs), speeds, limits)
    a3, t3, s3 = _ramp(speeds, np.full_like(speeds, ve), limits)
    s2 = dist_m - s1 - s3
    ok = s2 >= -1e-9
    if not ok.any():
        return _single_option(dist_m, vs, limits, fuel_model)
    speeds, a1, t1, a3, t3, s2 = (x[ok] for x in (speeds, a1, t1, a3, t3, s2))
    s2 = np.maximum(s2, 0.0)
    t2 = s2 / speeds
    duration = t1 + t2 + t3
    fuel = (
        ramp_fuel_g(fuel_model, np.full_like(speeds, vs), a1, t1)
        + ramp_fuel_g(fuel_model, speeds, a3, t3)
        + t2 * fuel_model.cost_rate_milli_s(speeds, np.zeros_like(speeds)) / 1000.0  # type: ignore[attr-defined]
    )
    base = int(np.flatnonzero(speeds == ve)[0])
    order = np.argsort(duration, kind="stable")
    return ArrivalTable(
        duration_s=duration[order],
        fuel_g=fuel[order],
        cruise_speed_mps=speeds[order],
        baseline_duration_s=float(duration[base]),
        baseline_fuel_g=float(fuel[base]),
    )


def _single_option(dist_m: float, vs: float, limits: ManeuverLimits, fuel_model: object) -> ArrivalTable:
    accel = limits.accel_mps2 if limits.v_end_mps >= vs else -limits.decel_mps2
    v_arrive = float(np.sqrt(max(vs * vs + 2.0 * accel * dist_m, 0.0)))
    duration = single_option_duration_s(dist_m, vs, accel, v_arrive)
    fuel = float(ramp_fuel_g(fuel_model, np.array(vs), np.array(accel), np.array(duration)))
    return single_option_table(duration, fuel, v_arrive)


def single_option_duration_s(dist_m: float, vs: float, accel: float, v_arrive: float) -> float:
    """Duration (s) of the one maneuver of a vehicle too close to change speed fully: constant
    ``accel`` from ``vs`` to ``v_arrive`` over ``dist_m`` (cruising when the two are equal)."""
    return (v_arrive - vs) / accel if v_arrive != vs else dist_m / max(vs, 1e-9)


def single_option_table(duration_s: float, fuel_g: float, v_arrive_mps: float) -> ArrivalTable:
    """The arrival table of that one maneuver: its duration and fuel are also the baseline's."""
    return ArrivalTable(
        duration_s=np.array([duration_s]),
        fuel_g=np.array([fuel_g]),
        cruise_speed_mps=np.array([v_arrive_mps]),
        baseline_duration_s=float(duration_s),
        baseline_fuel_g=fuel_g,
    )


def envelope(*tables: ArrivalTable) -> ArrivalTable:
    """The cheapest of several maneuver families at every duration (their windows' union).

    Used where any of the shapes may be driven, e.g. gentle decelerations (fuel on the polynomial) and
    hard ones (wider reach, fuel cut): fuel at each duration of the union grid is the least over the
    tables whose window holds it. The baseline is the first table's.
    """
    merged = np.sort(np.concatenate([t.duration_s for t in tables]))
    distinct = np.empty(merged.shape, dtype=bool)  # np.unique's mask, without its bookkeeping
    distinct[:1] = True
    np.not_equal(merged[1:], merged[:-1], out=distinct[1:])
    durations = merged[distinct]
    fuel = speed = None
    for t in tables:
        f = t.delta_fuel_g(durations) + t.baseline_fuel_g
        if fuel is None:  # nothing to beat yet: the first table wherever it is finite
            better = np.isfinite(f)
            fuel = f
            speed = np.where(better, np.interp(durations, t.duration_s, t.cruise_speed_mps), 0.0)
            continue
        better = f < fuel
        fuel = np.where(better, f, fuel)
        speed = np.where(better, np.interp(durations, t.duration_s, t.cruise_speed_mps), speed)
    keep = np.isfinite(fuel)
    base = tables[0]
    return ArrivalTable(
        durations[keep], fuel[keep], speed[keep], base.baseline_duration_s, base.baseline_fuel_g
    )
