"""Proven brackets for the catch-up solver's bisections: where their comparisons are known.

Both bisections of :mod:`platoonopt.analysis.profile` (the cruise speed of a profile, the speed
held for one control period) compare the float evaluation ``f`` of a function that is
non-decreasing on ``[lo, hi]`` in exact arithmetic, and within ``err`` of it there, against a
target. Around the root estimate ``x`` of the function's closed form: if ``f(x − δ) < target −
2·err``, every point at or below ``x − δ`` has ``f < target`` (the exact function is below ``target
− err`` there); likewise above. A bisection that takes these comparisons without evaluating makes
exactly the steps it would make evaluating them, so its result is the same to the last bit, only
cheaper. Each bracket is ``(below, above)``: ``(-inf, inf)`` (nothing known) when the estimate
cannot be confirmed.

The evaluations are spelled out inline (the same floats as :func:`covered_m` and :func:`held_m`):
these run for every coordinated follower every control tick.
"""

from __future__ import annotations

import math


def covered_m(vc: float, d: float, t: float, vs: float, ve: float, a: float, b: float) -> float:
    """Distance covered by the three-phase profile with cruise speed ``vc`` (phases fit in ``t``).

    ``|vc − vs|`` is written ``vs − vc`` when ``vc < vs`` (the same float: rounding is symmetric),
    sparing the ``abs`` calls; the solver's loops inline this expression.
    """
    t1 = (vc - vs) / a if vc >= vs else (vs - vc) / b
    t3 = (ve - vc) / a if ve >= vc else (vc - ve) / b
    return 0.5 * (vs + vc) * t1 + vc * (t - t1 - t3) + 0.5 * (vc + ve) * t3


def held_m(u: float, v: float, period: float, a: float, b: float) -> float:
    """Distance covered in ``period`` from speed ``v`` told to hold ``u`` (changing at ``a`` / ``b``).

    tau = min(|u − v| / |rate|, period), without the abs and min calls (the same floats).
    """
    if u >= v:
        rate, tau = a, (u - v) / a
    else:
        rate, tau = -b, (v - u) / b
    if period < tau:
        tau = period
    return v * tau + 0.5 * rate * tau * tau + (v + rate * tau) * (period - tau)


def cruise_bracket(
    lo: float, hi: float, d: float, t: float, vs: float, ve: float, a: float, b: float
) -> tuple[float, float]:
    """The proven bracket of the cruise-speed bisection of a catch-up profile.

    The covered distance F(v_c) has slope t − t1 − t3 (the cruise time, >= 0 where the phases fit)
    and is quadratic above max(vs, ve) and below min(vs, ve), linear between: the root of the piece
    that holds it is the estimate. Float error of one evaluation: well below 1e-13 · v_max · (t + t1 + t3).
    """
    top, bottom = (ve, vs) if ve >= vs else (vs, ve)
    alpha = 0.5 / a + 0.5 / b
    if top < hi and covered_m(top, d, t, vs, ve, a, b) < d:  # above both: alpha v² − q v + c = 0
        q = t + vs / a + ve / b
        c = vs * vs / (2.0 * a) + ve * ve / (2.0 * b) + d
        disc = q * q - 4.0 * alpha * c
        x = 2.0 * c / (q + math.sqrt(disc)) if disc >= 0.0 and q > 0.0 else hi
    elif bottom > lo and covered_m(bottom, d, t, vs, ve, a, b) > d:  # below both: the larger root
        q = t - vs / b - ve / a
        c = vs * vs / (2.0 * b) + ve * ve / (2.0 * a) - d
        disc = q * q - 4.0 * alpha * c
        x = (math.sqrt(disc) - q) / (2.0 * alpha) if disc >= 0.0 else lo
    else:  # between the two: linear
        if ve >= vs:
            slope, offset = t - (ve - vs) / a, (ve * ve - vs * vs) / (2.0 * a)
        else:
            slope, offset = t - (vs - ve) / b, (vs * vs - ve * ve) / (2.0 * b)
        x = (d - offset) / slope if slope > 0.0 else lo
    if not lo <= x <= hi:
        return -math.inf, math.inf
    v_max = max(top, hi)
    err = 1e-13 * v_max * (abs(t) + 2.0 * v_max / min(a, b)) + 1e-14 * (d + 1.0)
    t1 = abs(x - vs) / (a if x >= vs else b)
    t3 = abs(ve - x) / (a if ve >= x else b)
    cruise = t - t1 - t3
    delta = max(8.0 * err / cruise if cruise > 0.0 else 1e-6, 1e-15 * (1.0 + x))
    low, high = d - 2.0 * err, d + 2.0 * err
    for width in (delta, 1e3 * delta):
        below, above = x - width, x + width
        if below > lo:
            # covered_m(below, ...) >= low: not confirmed
            t1 = (below - vs) / a if below >= vs else (vs - below) / b
            t3 = (ve - below) / a if ve >= below else (below - ve) / b
            if 0.5 * (vs + below) * t1 + below * (t - t1 - t3) + 0.5 * (below + ve) * t3 >= low:
                continue
        if above < hi:
            # covered_m(above, ...) <= high: not confirmed
            t1 = (above - vs) / a if above >= vs else (vs - above) / b
            t3 = (ve - above) / a if ve >= above else (above - ve) / b
            if 0.5 * (vs + above) * t1 + above * (t - t1 - t3) + 0.5 * (above + ve) * t3 <= high:
                continue
        return (below if below > lo else -math.inf), (above if above < hi else math.inf)
    return -math.inf, math.inf


def command_bracket(
    lo: float, hi: float, v: float, target: float, period: float, a: float, b: float
) -> tuple[float, float]:
    """The proven bracket of the held-speed bisection (:func:`held_m` against ``target``).

    Holding u for the period covers v·P + w·P − w²/(2a) for u = v + w >= v and v·P − w·P + w²/(2b)
    for u = v − w < v (slope P − τ >= 0): the root of the quadratic is the estimate.
    """
    dev = target - v * period
    if dev >= 0.0:
        disc = period * period - 2.0 * dev / a
        x = v + 2.0 * dev / (period + math.sqrt(disc)) if disc >= 0.0 else hi
    else:
        disc = period * period + 2.0 * dev / b
        x = v + 2.0 * dev / (period + math.sqrt(disc)) if disc >= 0.0 else lo
    if not lo <= x <= hi:
        return -math.inf, math.inf
    err = 1e-13 * (abs(v) + (a + b) * period) * period + 1e-14 * (abs(target) + 1.0)
    tau = abs(x - v) / (a if x >= v else b)
    slack = period - tau
    delta = max(8.0 * err / slack if slack > 0.0 else 1e-6, 1e-15 * (1.0 + x))
    low, high = target - 2.0 * err, target + 2.0 * err
    for width in (delta, 1e3 * delta):
        below, above = x - width, x + width
        if below > lo and held_m(below, v, period, a, b) >= low:
            continue
        if above < hi and held_m(above, v, period, a, b) <= high:
            continue
        return (below if below > lo else -math.inf), (above if above < hi else math.inf)
    return -math.inf, math.inf
