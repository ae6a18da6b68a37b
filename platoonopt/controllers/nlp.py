"""The reference speed profile: the same problem as the QP, with the exact fuel polynomial (CasADi/IPOPT).

Same horizon, dynamics, bounds, jerk limit and terminal condition as
:class:`platoonopt.controllers.qp.SpeedProfileQP`; the stage cost is the FuelModel rate itself
(paper eq. ``Eq.fuel_rate``, c0 kept, acceleration terms kept), integrated over each step by
Simpson's rule (exact for the cubic polynomial in v along a constant-acceleration step).

SUMO's rate is not smooth: ``max(poly/3.6, 0)`` and zero below the coasting deceleration. IPOPT
needs derivatives, so the NLP uses smooth stand-ins: ``max(x, 0) ≈ (x + sqrt(x² + ε²))/2`` with
ε = ``clamp_smoothing_mg_s`` and the cut as a logistic factor ``σ((a − a_cut(v)) / w)`` with
w = ``cut_width_mps2``; a_cut(v) is the FuelModel's coasting threshold, linear in v over the
operating range (checked). Reported fuel is always re-evaluated with the exact, non-smooth model.

A cost model with its own smooth rate (``smooth_rate_milli_s``: the electric truck of
:class:`~platoonopt.consumption.PlatoonEnergy`, whose battery rate switches between propulsion and
recuperation where the wheel power crosses zero) is planned on that rate instead, in Wh.
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

from platoonopt.controllers.qp import ProfileLimits, SpeedProfile


class SpeedProfileNLP:
    """IPOPT on the exact (smoothed) fuel rate; built once, re-solved with new parameters."""

    def __init__(
        self,
        fuel_model: object,
        limits: ProfileLimits,
        n_steps: int = 40,
        clamp_smoothing_mg_s: float = 1.0,
        cut_width_mps2: float = 0.01,
    ) -> None:
        self.fuel_model, self.limits, self.n = fuel_model, limits, int(n_steps)
        smooth = getattr(fuel_model, "smooth_rate_milli_s", None)
        if smooth is None:
            rate = _polynomial_rate(fuel_model, limits, clamp_smoothing_mg_s, cut_width_mps2)
        else:

            def rate(v: ca.MX, a: ca.MX) -> ca.MX:
                return smooth(v, a, clamp_smoothing_mg_s, ca.sqrt)

        n = self.n
        opti = ca.Opti()
        v, a, p = opti.variable(n + 1), opti.variable(n), opti.variable(n + 1)
        par = {k: opti.parameter() for k in ("v0", "dist", "dt", "v_end", "v_lo", "v_hi")}
        dt = par["dt"]
        opti.subject_to(v[0] == par["v0"])
        opti.subject_to(p[0] == 0)
        opti.subject_to(v[1:] == v[:-1] + a * dt)
        opti.subject_to(p[1:] == p[:-1] + v[:-1] * dt + 0.5 * a * dt * dt)
        opti.subject_to(p[n] == par["dist"])
        opti.subject_to(v[n] == par["v_end"])
        opti.subject_to(opti.bounded(par["v_lo"], v[1:], par["v_hi"]))
        opti.subject_to(opti.bounded(-limits.decel_mps2, a, limits.accel_mps2))
        opti.subject_to(opti.bounded(-limits.jerk_mps3 * dt, a[1:] - a[:-1], limits.jerk_mps3 * dt))
        mid = v[:-1] + 0.5 * a * dt
        cost = dt / 6.0 * ca.sum1(rate(v[:-1], a) + 4 * rate(mid, a) + rate(v[1:], a)) / 1000.0
        opti.minimize(cost)
        opti.solver(
            "ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes", "tol": 1e-9, "max_iter": 3000}
        )
        self._opti, self._v, self._a, self._p, self._par = opti, v, a, p, par

    def solve(
        self,
        dist_m: float,
        duration_s: float,
        speed_mps: float,
        end_speed_mps: float,
        initial: SpeedProfile | None = None,
    ) -> SpeedProfile:
        """Plan ``dist_m`` in exactly ``duration_s``; ``initial`` (e.g. the QP's profile) seeds IPOPT."""
        start = time.perf_counter()
        n, lim, opti = self.n, self.limits, self._opti
        dt = duration_s / n
        values = {
            "v0": speed_mps,
            "dist": dist_m,
            "dt": dt,
            "v_end": end_speed_mps,
            "v_lo": min(lim.v_min_mps, speed_mps),
            "v_hi": max(lim.v_cap_mps, speed_mps),
        }
        for k, val in values.items():
            opti.set_value(self._par[k], val)
        if initial is not None and initial.ok:
            opti.set_initial(self._v, initial.speed_mps)
            opti.set_initial(self._a, initial.accel_mps2)
            opti.set_initial(self._p, initial.position_m)
        else:
            opti.set_initial(self._v, np.full(n + 1, dist_m / duration_s))
            opti.set_initial(self._a, np.zeros(n))
            opti.set_initial(self._p, np.linspace(0.0, dist_m, n + 1))
        t = dt * np.arange(n + 1)
        try:
            sol = opti.solve()
        except RuntimeError as exc:
            nan = np.full(n + 1, np.nan)
            return SpeedProfile(t, nan, nan, nan[:-1], f"ipopt: {exc}", time.perf_counter() - start)
        v = np.asarray(sol.value(self._v), dtype=float).ravel()
        a = np.asarray(sol.value(self._a), dtype=float).ravel()
        p = np.asarray(sol.value(self._p), dtype=float).ravel()
        return SpeedProfile(t, p, v, a, "solved", time.perf_counter() - start)


def _polynomial_rate(fuel_model: object, limits: ProfileLimits, smoothing_mg_s: float, cut_width_mps2: float):  # noqa: ANN202
    """The HBEFA rate as a CasADi expression of (v, a): smoothed clamp, logistic coasting cut."""
    v_lo, v_hi = limits.v_min_mps, limits.v_cap_mps
    cut_lo, cut_hi, cut_mid = (
        float(fuel_model.coasting_decel_mps2(v))  # type: ignore[attr-defined]
        for v in (v_lo, v_hi, 0.5 * (v_lo + v_hi))
    )
    slope = (cut_hi - cut_lo) / (v_hi - v_lo)
    if abs(cut_lo + slope * 0.5 * (v_hi - v_lo) - cut_mid) > 1e-9:
        raise ValueError("coasting threshold is not linear in speed over the operating range")
    c = fuel_model.coefficients_g_h  # type: ignore[attr-defined]

    def rate(v: ca.MX, a: ca.MX) -> ca.MX:
        poly = (c[0] + c[1] * v * a + c[2] * v * a * a + c[3] * v + c[4] * v * v + c[5] * v * v * v) / 3.6
        pos = 0.5 * (poly + ca.sqrt(poly * poly + smoothing_mg_s**2))
        if not getattr(fuel_model, "coasting_cut", True):
            return pos
        cut = cut_lo + slope * (v - v_lo)
        return pos / (1 + ca.exp(-(a - cut) / cut_width_mps2))

    return rate
