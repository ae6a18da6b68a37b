"""The solver's hot paths give the floats of the straightforward formulas they spell out.

The references below are the catch-up solver as first written (bounds from ``max``/``min``,
distances with ``abs``, bisections that evaluate every comparison, profiles built by the frozen
class's constructor); the module's versions leave out zero terms and calls, take the comparisons
its proven brackets know (:mod:`platoonopt.analysis.profile_brackets`) and build profiles without
the per-field setattr. Bisections and
threshold runs depend on every bit (tests/sumo/test_recorded_numbers.py), so the comparison is
exact, on random inputs over every case (negative and zero times, speeds at and above the cap).
"""

from __future__ import annotations

import dataclasses
import math
import random

from platoonopt.analysis import profile as P
from platoonopt.analysis import profile_brackets as B


def _largest_speed(vs: float, ve: float, a: float, b: float, t: float) -> float:
    top = max(vs, ve)
    base = (top - vs) / a + (top - ve) / b
    return -math.inf if base > t else top + (t - base) / (1.0 / a + 1.0 / b)


def _smallest_speed(vs: float, ve: float, a: float, b: float, t: float) -> float:
    bottom = min(vs, ve)
    base = (vs - bottom) / b + (ve - bottom) / a
    return math.inf if base > t else bottom - (t - base) / (1.0 / a + 1.0 / b)


def _covered_m(vc: float, d: float, t: float, vs: float, ve: float, a: float, b: float) -> float:
    t1 = abs(vc - vs) / (a if vc >= vs else b)
    t3 = abs(ve - vc) / (a if ve >= vc else b)
    return 0.5 * (vs + vc) * t1 + vc * (t - t1 - t3) + 0.5 * (vc + ve) * t3


def _classify(d: float, t: float, vs: float, ve: float, a: float, b: float, cap: float) -> tuple:
    hi = min(cap, _largest_speed(vs, ve, a, b, t))
    lo = max(0.0, _smallest_speed(vs, ve, a, b, t))
    if t > 0 and hi < lo:
        r = a if ve >= vs else -b
        if vs * t + 0.5 * r * t * t >= d - 1e-9:
            return "straight", lo, hi
    if t <= 0 or hi < lo or _covered_m(hi, d, t, vs, ve, a, b) < d - 1e-9:
        return "chase", lo, hi
    if _covered_m(lo, d, t, vs, ve, a, b) > d + 1e-9:
        return "latest", lo, hi
    return "bisect", lo, hi


def _hold_speed_mps(v: float, target: float, period: float, a: float, b: float, cap: float) -> float:
    def covered(u: float) -> float:
        rate = a if u >= v else -b
        tau = min(abs(u - v) / abs(rate), period)
        return v * tau + 0.5 * rate * tau * tau + (v + rate * tau) * (period - tau)

    lo, hi = max(0.0, v - b * period), min(cap, v + a * period)
    if target >= covered(hi):
        return hi
    if target <= covered(lo):
        return lo
    for _ in range(60):  # every comparison evaluated: no bracket
        mid = 0.5 * (lo + hi)
        if mid == lo or mid == hi:
            break
        if covered(mid) < target:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def _solve(d: float, t: float, vs: float, ve: float, a: float, b: float, cap: float) -> P.CatchUpProfile:
    kind, lo, hi = _classify(d, t, vs, ve, a, b, cap)
    if kind != "bisect":
        return P._solve(d, t, vs, ve, a, b, cap)  # no bisection: closed forms
    for _ in range(200):  # every comparison evaluated: no bracket
        mid = 0.5 * (lo + hi)
        if _covered_m(mid, d, t, vs, ve, a, b) < d:
            lo = mid
        else:
            hi = mid
        if hi - lo <= 1e-12:
            break
    vc = 0.5 * (lo + hi)
    r1 = a if vc >= vs else b
    r3 = a if ve >= vc else b
    t1, t3 = abs(vc - vs) / r1, abs(ve - vc) / r3
    s1 = 1.0 if vc >= vs else -1.0
    s3 = 1.0 if ve >= vc else -1.0
    return P.CatchUpProfile(d, t, vs, ve, vc, s1 * r1, s3 * r3, t1, max(t - t1 - t3, 0.0), t3, "on_time")


def _bits(profile: P.CatchUpProfile) -> tuple:
    return tuple(v.hex() if isinstance(v, float) else v for v in dataclasses.astuple(profile))


def _cases(n: int, seed: int) -> list[tuple[float, ...]]:
    rng = random.Random(seed)
    out = []
    for _ in range(n):
        a, b = rng.choice([(0.5, 1.0), (1.0, 2.0), (rng.uniform(0.1, 3.0), rng.uniform(0.1, 3.0))])
        cap = rng.choice([17.8816, rng.uniform(5.0, 40.0)])
        d = rng.choice([0.0, rng.uniform(0.0, 3000.0), rng.uniform(0.0, 50.0)])
        t = rng.choice([rng.uniform(-5.0, 300.0), rng.uniform(0.0, 20.0), 0.0])
        vs = rng.choice([0.0, cap, rng.uniform(0.0, cap)])
        ve = rng.choice([13.4112, vs, cap, rng.uniform(0.0, cap)])
        out.append((d, t, vs, ve, a, b, cap))
    return out


def test_classification_is_that_of_the_plain_formulas() -> None:
    for args in _cases(20000, 1):
        assert P._classify(*args) == _classify(*args), args


def test_covered_distance_is_that_of_the_plain_formula() -> None:
    for d, t, vs, ve, a, b, cap in _cases(5000, 2):
        for vc in (0.0, vs, ve, cap, 0.5 * (vs + cap)):
            assert B.covered_m(vc, d, t, vs, ve, a, b) == _covered_m(vc, d, t, vs, ve, a, b)


def test_held_speed_is_that_of_the_plain_bisection() -> None:
    rng = random.Random(3)
    for _d, _t, _vs, _ve, a, b, cap in _cases(5000, 3):
        period = rng.choice([0.5, 1.0, 2.0])
        v = rng.choice([0.0, cap, rng.uniform(0.0, cap)])
        for target in (rng.uniform(max(v - 3.0, 0.0) * period, (v + 3.0) * period), v * period):
            assert P._hold_speed_mps(v, target, period, a, b, cap) == _hold_speed_mps(
                v, target, period, a, b, cap
            )


def test_profile_is_that_of_the_plain_bisection() -> None:
    for args in _cases(20000, 4):
        fast, plain = P._solve(*args), _solve(*args)
        assert _bits(fast) == _bits(plain), args
        assert fast == plain and hash(fast) == hash(plain) and repr(fast) == repr(plain)
