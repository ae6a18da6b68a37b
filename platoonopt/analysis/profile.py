"""The catch-up speed profile a coordinated follower drives, and its exact fuel.

The paper (section "Upper Level Coordination") gives only the follower's *average* speed
V_f = D1 / (D1/V0 − h). A real truck cannot jump to V_f: it accelerates, cruises and slows down
again so that it reaches the junction at the leader's speed at the scheduled time. This module is the
single definition of that profile: :func:`catch_up_profile` is used both by the threshold controller
(re-planned every control tick from the measured state) and by the ``complete`` ΔF1 of
:mod:`platoonopt.analysis.increments`, so the analytic number and the closed loop describe the same motion.

Its exact fuel under SUMO's rate is in :mod:`platoonopt.analysis.profile_fuel`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from platoonopt.analysis.profile_brackets import command_bracket, cruise_bracket, held_m
from platoonopt.errors import ConfigError, check_range

Status = Literal["on_time", "late", "early"]


@dataclass(frozen=True)
class CatchUpProfile:
    """Three constant-acceleration phases: ``v_start -> cruise`` (``accel1_mps2``), cruise, ``cruise -> end``.

    ``status`` is ``"on_time"`` when the profile covers ``distance_m`` in exactly ``time_s`` and ends at
    ``v_end_mps`` without exceeding ``v_cap_mps``. ``"late"`` means that is impossible: the profile is
    then the paper's chase (eq. ``Eq.speed_limit``: keep going at V̂f) — accelerate to the cap and hold it
    to the end of the distance, with no final phase (``final_speed_mps`` is what it reaches).
    ``"early"`` means no profile can lose enough time over ``distance_m``: the zone is too short to
    slow down far enough and back (e.g. a chain member told to arrive several platoon gaps after its
    leader on a short D1, or a follower left a little fast near the junction). The profile then
    loses as much time as it can and still ends at ``v_end_mps``: slow down, speed up again, no cruise,
    arriving before ``time_s``. When not even the change to ``v_end_mps`` fits (in time or distance),
    it is a single phase straight towards ``v_end_mps`` that reaches the end of the distance first.
    Durations in s, speeds in m/s.
    """

    distance_m: float
    time_s: float
    v_start_mps: float
    v_end_mps: float
    cruise_speed_mps: float
    accel1_mps2: float
    accel3_mps2: float
    phase1_s: float
    cruise_s: float
    phase3_s: float
    status: Status

    @property
    def feasible(self) -> bool:
        """True when the profile meets the target time and end speed under the cap."""
        return self.status == "on_time"

    @property
    def duration_s(self) -> float:
        """Time the profile takes to cover ``distance_m`` (equals ``time_s`` when feasible)."""
        return self.phase1_s + self.cruise_s + self.phase3_s

    @property
    def final_speed_mps(self) -> float:
        """Speed at the end of the distance (``v_end_mps`` when feasible)."""
        return self.cruise_speed_mps + self.accel3_mps2 * self.phase3_s

    def speed_at(self, t_s: ArrayLike) -> np.ndarray:
        """Speed (m/s) at time ``t_s`` after the start; after the end, the final speed."""
        t = np.clip(np.asarray(t_s, dtype=float), 0.0, self.duration_s)
        t1, t2 = self.phase1_s, self.phase1_s + self.cruise_s
        v1 = self.v_start_mps + self.accel1_mps2 * np.minimum(t, t1)
        v3 = self.cruise_speed_mps + self.accel3_mps2 * np.maximum(t - t2, 0.0)
        return np.where(t <= t1, v1, np.where(t <= t2, self.cruise_speed_mps, v3))

    def distance_at(self, t_s: ArrayLike) -> np.ndarray:
        """Distance (m) covered by time ``t_s``; beyond the end it continues at the final speed."""
        t = np.asarray(t_s, dtype=float)
        tc = np.clip(t, 0.0, self.duration_s)
        t1, t2 = self.phase1_s, self.phase1_s + self.cruise_s
        a1 = np.minimum(tc, t1)
        d = self.v_start_mps * a1 + 0.5 * self.accel1_mps2 * a1 * a1
        d = d + self.cruise_speed_mps * np.clip(tc - t1, 0.0, self.cruise_s)
        a3 = np.maximum(tc - t2, 0.0)
        d = d + self.cruise_speed_mps * a3 + 0.5 * self.accel3_mps2 * a3 * a3
        return d + self.final_speed_mps * np.maximum(t - self.duration_s, 0.0)

    def sample(self, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
        """``(times_s, speeds_mps)`` every ``dt_s`` from 0 to the end (inclusive, last step may be short)."""
        dt = check_range("dt_s", dt_s, 0.0, None, lo_open=True)
        n = int(math.floor(self.duration_s / dt + 1e-9))
        times = np.arange(n + 1) * dt
        if times[-1] < self.duration_s - 1e-9:
            times = np.append(times, self.duration_s)
        return times, self.speed_at(times)


def catch_up_profile(
    distance_m: float,
    time_s: float,
    v_start_mps: float,
    v_end_mps: float,
    accel_mps2: float,
    decel_mps2: float,
    v_cap_mps: float,
) -> CatchUpProfile:
    """The profile covering ``distance_m`` in ``time_s`` from ``v_start_mps`` to ``v_end_mps``.

    Departs from the paper, which assumes the follower drives the whole zone at the constant average
    speed V_f: here it changes speed at ``accel_mps2`` (speeding up) or ``decel_mps2`` (slowing down,
    a positive number) to a cruise speed v_c, holds it, then changes to the end speed, choosing v_c so
    that position and time match. The covered distance is increasing in v_c wherever the phases fit in
    ``time_s``, so v_c is unique; it is found by bisection to 1e-12 m/s. With v_c capped at
    ``v_cap_mps`` (V̂f) and no way to arrive on time, the result is the paper's chase at V̂f (status
    ``"late"``).
    """
    args = _checked(distance_m, time_s, v_start_mps, v_end_mps, accel_mps2, decel_mps2, v_cap_mps)
    return _solve(*args)


def catch_up_status(
    distance_m: float,
    time_s: float,
    v_start_mps: float,
    v_end_mps: float,
    accel_mps2: float,
    decel_mps2: float,
    v_cap_mps: float,
) -> Status:
    """``catch_up_profile(...).status`` without solving for the cruise speed (no bisection)."""
    args = _checked(distance_m, time_s, v_start_mps, v_end_mps, accel_mps2, decel_mps2, v_cap_mps)
    return _STATUS[_classify(*args)[0]]


def _checked(
    distance_m: float,
    time_s: float,
    v_start_mps: float,
    v_end_mps: float,
    accel_mps2: float,
    decel_mps2: float,
    v_cap_mps: float,
) -> tuple[float, float, float, float, float, float, float]:
    d = check_range("distance_m", distance_m, 0.0, None)
    t = check_range("time_s", time_s, None, None)
    vs = check_range("v_start_mps", v_start_mps, 0.0, None)
    ve = check_range("v_end_mps", v_end_mps, 0.0, None)
    a, b, cap = _limits(accel_mps2, decel_mps2, v_cap_mps)
    if ve > cap:
        raise ConfigError("v_end_mps", f"must not exceed v_cap_mps ({cap:g}), got {ve:g}")
    return d, t, vs, ve, a, b, cap


def _limits(accel_mps2: float, decel_mps2: float, v_cap_mps: float) -> tuple[float, float, float]:
    """The vehicle's limits, checked: accel, decel (positive) and cap, all > 0."""
    return (
        check_range("accel_mps2", accel_mps2, 0.0, None, lo_open=True),
        check_range("decel_mps2", decel_mps2, 0.0, None, lo_open=True),
        check_range("v_cap_mps", v_cap_mps, 0.0, None, lo_open=True),
    )


#: What each case of :func:`_classify` returns as the profile's status.
_STATUS: dict[str, Status] = {"straight": "early", "chase": "late", "latest": "early", "bisect": "on_time"}


def _classify(
    d: float, t: float, vs: float, ve: float, a: float, b: float, cap: float
) -> tuple[str, float, float]:
    """Which kind of profile (validated) inputs lead to, with the admissible cruise speeds ``(lo, hi)``.

    ``"straight"``: not even the speed change to ``ve`` fits in ``t`` but the distance ends first;
    ``"chase"``: no on-time profile under the cap; ``"latest"``: even the slowest profile arrives too
    soon; ``"bisect"``: an on-time cruise speed exists in ``[lo, hi]``.

    Admissible cruise speeds: the two phases fit in ``t`` (t1 + t3 is convex in v_c) and
    0 <= v_c <= cap. The largest v_c >= top = max(vs, ve) whose speed-up (at a) and slow-down (at b)
    phases fit is top + (t − base)/(1/a + 1/b), base = (top − vs)/a + (top − ve)/b; the smallest
    v_c <= min(vs, ve) likewise. Those bounds and the covered distance
    (:func:`~platoonopt.analysis.profile_brackets.covered_m`) are spelled out here with the terms that
    are zero left out (the same floats; tests/analysis/test_profile_floats.py): this runs several
    times per coordinated follower and control tick.
    """
    if ve > vs:
        top, bottom, base = ve, vs, (ve - vs) / a
    else:
        top, bottom, base = vs, (ve if ve < vs else vs), (vs - ve) / b
    if base > t:
        hi, lo = -math.inf, math.inf
    else:
        spare = (t - base) / (1.0 / a + 1.0 / b)
        hi, lo = top + spare, bottom - spare
    if not hi < cap:  # min(cap, hi)
        hi = cap
    if not lo > 0.0:  # max(0.0, lo)
        lo = 0.0
    if t > 0 and hi < lo:  # not even the speed change to v_end fits in time_s: go straight towards it
        r = a if ve >= vs else -b
        if vs * t + 0.5 * r * t * t >= d - 1e-9:
            return "straight", lo, hi
    if t <= 0 or hi < lo:
        return "chase", lo, hi
    # covered_m(hi, ...) < d - 1e-9
    t1 = (hi - vs) / a if hi >= vs else (vs - hi) / b
    t3 = (ve - hi) / a if ve >= hi else (hi - ve) / b
    if 0.5 * (vs + hi) * t1 + hi * (t - t1 - t3) + 0.5 * (hi + ve) * t3 < d - 1e-9:
        return "chase", lo, hi
    # covered_m(lo, ...) > d + 1e-9
    t1 = (lo - vs) / a if lo >= vs else (vs - lo) / b
    t3 = (ve - lo) / a if ve >= lo else (lo - ve) / b
    if 0.5 * (vs + lo) * t1 + lo * (t - t1 - t3) + 0.5 * (lo + ve) * t3 > d + 1e-9:
        return "latest", lo, hi
    return "bisect", lo, hi


def _solve(d: float, t: float, vs: float, ve: float, a: float, b: float, cap: float) -> CatchUpProfile:
    """:func:`catch_up_profile` on validated inputs."""
    kind, lo, hi = _classify(d, t, vs, ve, a, b, cap)
    if kind == "straight":
        r = a if ve >= vs else -b
        tau = _time_to_cover(d, vs, r)
        return _profile(d, t, vs, ve, vs + r * tau, r, 0.0, tau, 0.0, 0.0, "early")
    if kind == "chase":
        return chase_profile(d, t, vs, ve, a, b, cap)
    if kind == "latest":
        return _latest_arrival(d, t, vs, ve, a, b)
    below, above = cruise_bracket(lo, hi, d, t, vs, ve, a, b)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid <= below:
            lo = mid
        elif mid >= above:
            hi = mid
        else:
            # the covered distance at mid (covered_m), inlined: this loop runs every control tick
            t1 = (mid - vs) / a if mid >= vs else (vs - mid) / b
            t3 = (ve - mid) / a if ve >= mid else (mid - ve) / b
            if 0.5 * (vs + mid) * t1 + mid * (t - t1 - t3) + 0.5 * (mid + ve) * t3 < d:
                lo = mid
            else:
                hi = mid
        if hi - lo <= 1e-12:
            break
    vc = 0.5 * (lo + hi)
    # |vc - vs| / rate and ±rate spelled out (the same floats), max(cruise, 0.0) as a comparison
    t1, a1 = ((vc - vs) / a, a) if vc >= vs else ((vs - vc) / b, -b)
    t3, a3 = ((ve - vc) / a, a) if ve >= vc else ((vc - ve) / b, -b)
    cruise = t - t1 - t3
    if 0.0 > cruise:
        cruise = 0.0
    return _profile(d, t, vs, ve, vc, a1, a3, t1, cruise, t3, "on_time")


_new = object.__new__


def _profile(
    d: float,
    t: float,
    vs: float,
    ve: float,
    vc: float,
    a1: float,
    a3: float,
    t1: float,
    cruise: float,
    t3: float,
    status: Status,
) -> CatchUpProfile:
    """``CatchUpProfile(...)`` of these fields, without the frozen class's setattr per field (a
    third of a solve): the same object, equal and of equal hash."""
    p = _new(CatchUpProfile)
    p.__dict__.update(
        distance_m=d,
        time_s=t,
        v_start_mps=vs,
        v_end_mps=ve,
        cruise_speed_mps=vc,
        accel1_mps2=a1,
        accel3_mps2=a3,
        phase1_s=t1,
        cruise_s=cruise,
        phase3_s=t3,
        status=status,
    )
    return p


@dataclass(frozen=True)
class CatchUpPlanner:
    """:func:`catch_up_profile`, :func:`catch_up_status` and :func:`speed_command_mps` with the vehicle's
    limits checked once, for a controller that re-plans every control period.

    The per-call arguments are the caller's to keep in range (distance >= 0, speeds in [0, cap]);
    the results are those of the checked functions to the last bit.
    """

    accel_mps2: float
    decel_mps2: float
    v_cap_mps: float
    period_s: float

    def __post_init__(self) -> None:
        _limits(self.accel_mps2, self.decel_mps2, self.v_cap_mps)
        check_range("period_s", self.period_s, 0.0, None, lo_open=True)

    def profile(
        self, distance_m: float, time_s: float, v_start_mps: float, v_end_mps: float
    ) -> CatchUpProfile:
        """:func:`catch_up_profile` under these limits."""
        return _solve(
            distance_m, time_s, v_start_mps, v_end_mps, self.accel_mps2, self.decel_mps2, self.v_cap_mps
        )

    def status(self, distance_m: float, time_s: float, v_start_mps: float, v_end_mps: float) -> Status:
        """:func:`catch_up_status` under these limits."""
        a, b, cap = self.accel_mps2, self.decel_mps2, self.v_cap_mps
        return _STATUS[_classify(distance_m, time_s, v_start_mps, v_end_mps, a, b, cap)[0]]

    def command_mps(self, profile: CatchUpProfile) -> float:
        """:func:`speed_command_mps` for one period under these limits."""
        return _command_mps(profile, self.period_s, self.accel_mps2, self.decel_mps2, self.v_cap_mps)

    def command_along_mps(self, profile: CatchUpProfile, elapsed_s: float, v_now_mps: float) -> float:
        """The speed to hold from ``v_now_mps`` to cover what ``profile`` covers in the next period
        after ``elapsed_s``: following a profile planned earlier without re-planning it."""
        target = _distance_at_s(profile, elapsed_s + self.period_s) - _distance_at_s(profile, elapsed_s)
        return _hold_speed_mps(
            v_now_mps, target, self.period_s, self.accel_mps2, self.decel_mps2, self.v_cap_mps
        )

    @staticmethod
    def distance_m(profile: CatchUpProfile, t_s: float) -> float:
        """``float(profile.distance_at(t_s))`` for one time, without numpy."""
        return _distance_at_s(profile, t_s)

    @staticmethod
    def speed_mps(profile: CatchUpProfile, t_s: float) -> float:
        """``float(profile.speed_at(t_s))`` for one time, without numpy."""
        p = profile
        t = min(max(t_s, 0.0), p.phase1_s + p.cruise_s + p.phase3_s)
        if t <= p.phase1_s:
            return p.v_start_mps + p.accel1_mps2 * t
        if t <= p.phase1_s + p.cruise_s:
            return p.cruise_speed_mps
        return p.cruise_speed_mps + p.accel3_mps2 * (t - p.phase1_s - p.cruise_s)


def speed_command_mps(
    profile: CatchUpProfile, period_s: float, accel_mps2: float, decel_mps2: float, v_cap_mps: float
) -> float:
    """The speed to hold for the next ``period_s`` so the vehicle covers what ``profile`` covers in it.

    A vehicle told to hold u changes speed towards u at its limits (``accel_mps2`` up, ``decel_mps2``
    down), which is what SUMO does with ``setSpeed``. Inside one phase u is simply the profile's speed
    at the end of the period; across a phase change (e.g. cruise, then slow down) that would start the
    change too early, so u is chosen instead to match the distance, found by bisection between the
    speeds reachable in one period (and within [0, cap]).
    """
    period = check_range("period_s", period_s, 0.0, None, lo_open=True)
    return _command_mps(profile, period, *_limits(accel_mps2, decel_mps2, v_cap_mps))


def _command_mps(profile: CatchUpProfile, period: float, a: float, b: float, v_cap_mps: float) -> float:
    """:func:`speed_command_mps` on validated inputs."""
    return _hold_speed_mps(profile.v_start_mps, _distance_at_s(profile, period), period, a, b, v_cap_mps)


def _hold_speed_mps(v: float, target: float, period: float, a: float, b: float, v_cap_mps: float) -> float:
    """The speed to hold from speed ``v`` so as to cover ``target`` (m) in ``period`` (s).

    The covered distance is :func:`~platoonopt.analysis.profile_brackets.held_m`; ``max``/``min`` are
    spelled out as comparisons (the same floats).
    """
    # Beyond v ± rate·period the held speed is never reached within the period: no further effect.
    lo, hi = v - b * period, v + a * period
    if not lo > 0.0:  # max(0.0, lo)
        lo = 0.0
    if not hi < v_cap_mps:  # min(v_cap_mps, hi)
        hi = v_cap_mps
    if target >= held_m(hi, v, period, a, b):
        return hi
    if target <= held_m(lo, v, period, a, b):
        return lo
    below, above = command_bracket(lo, hi, v, target, period, a, b)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if mid == lo or mid == hi:
            break  # lo and hi are neighbouring floats: no further step changes them
        if mid <= below:
            lo = mid
            continue
        if mid >= above:
            hi = mid
            continue
        # held_m(mid, ...), inlined: this loop runs every control tick
        if mid >= v:
            rate, tau = a, (mid - v) / a
        else:
            rate, tau = -b, (v - mid) / b
        if period < tau:
            tau = period
        if v * tau + 0.5 * rate * tau * tau + (v + rate * tau) * (period - tau) < target:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def _distance_at_s(p: CatchUpProfile, t: float) -> float:
    """``float(p.distance_at(t))`` for one time ``t`` (same arithmetic, without numpy)."""
    duration = p.phase1_s + p.cruise_s + p.phase3_s
    tc = min(max(t, 0.0), duration)
    t1, t2 = p.phase1_s, p.phase1_s + p.cruise_s
    a1 = min(tc, t1)
    d = p.v_start_mps * a1 + 0.5 * p.accel1_mps2 * a1 * a1
    d = d + p.cruise_speed_mps * min(max(tc - t1, 0.0), p.cruise_s)
    a3 = max(tc - t2, 0.0)
    d = d + p.cruise_speed_mps * a3 + 0.5 * p.accel3_mps2 * a3 * a3
    final = p.cruise_speed_mps + p.accel3_mps2 * p.phase3_s
    return d + final * max(t - duration, 0.0)


def _latest_arrival(d: float, t: float, vs: float, ve: float, a: float, b: float) -> CatchUpProfile:
    """The ``"early"`` profile: slow down at ``b`` to v_c, speed up at ``a`` to ``ve``, covering ``d``.

    (vs² − v_c²)/(2b) + (ve² − v_c²)/(2a) = d fixes v_c; no profile ending at ``ve`` is slower over
    ``d``. If even the monotone change from ``vs`` to ``ve`` does not fit in ``d``, head straight for
    ``ve`` instead.
    """
    vc_sq = (vs * vs / (2.0 * b) + ve * ve / (2.0 * a) - d) / (1.0 / (2.0 * a) + 1.0 / (2.0 * b))
    vc = math.sqrt(max(vc_sq, 0.0))
    if vc <= min(vs, ve):
        return _profile(d, t, vs, ve, vc, -b, a, (vs - vc) / b, 0.0, (ve - vc) / a, "early")
    r = a if ve >= vs else -b
    tau = _time_to_cover(d, vs, r)
    return _profile(d, t, vs, ve, vs + r * tau, r, 0.0, tau, 0.0, 0.0, "early")


def _time_to_cover(d: float, v: float, r: float) -> float:
    """Smallest τ >= 0 with v·τ + r·τ²/2 = d (a solution is known to exist)."""
    if abs(r) < 1e-15:
        return d / v
    disc = max(v * v + 2.0 * r * d, 0.0)
    return 2.0 * d / (v + math.sqrt(disc)) if v + math.sqrt(disc) > 0 else 0.0


def chase_profile(d: float, t: float, vs: float, ve: float, a: float, b: float, cap: float) -> CatchUpProfile:
    """The paper's infeasible case: change to V̂f and hold it until ``d`` is covered (no final phase)."""
    r = a if cap >= vs else -b
    d1 = (cap * cap - vs * vs) / (2.0 * r)
    if d1 >= d:  # the distance ends before the cap is reached
        v_end = math.sqrt(max(vs * vs + 2.0 * r * d, 0.0))
        t1 = (v_end - vs) / r if r != 0 else 0.0
        return _profile(d, t, vs, ve, v_end, r, 0.0, t1, 0.0, 0.0, "late")
    return _profile(d, t, vs, ve, cap, r, 0.0, (cap - vs) / r, (d - d1) / cap, 0.0, "late")
