"""Exact fuel of the catch-up profile under SUMO's rate, and the profile's shortest time.

:class:`FuelIntegrator` integrates SUMO's fuel rate (``FuelModel.rate_mg_s``, with its clamp at zero
and coasting cut), or any :class:`~platoonopt.consumption.CostModel`'s rate (the electric truck's
battery energy, totals then in Wh), exactly over constant-acceleration phases, which is what the profile of
:mod:`platoonopt.analysis.profile` is made of; :func:`round_trip_fuel_g` is that fuel for the round trip
from V0 back to V0 in closed form, vectorized over arrival times.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from platoonopt.analysis.profile import CatchUpProfile, chase_profile
from platoonopt.errors import ConfigError, check_range

if TYPE_CHECKING:
    from platoonopt.consumption import CostModel

#: Values at single speeds an integrator keeps (a search uses a handful; a long series of distinct
#: speeds empties the memo rather than growing it).
_MEMO_SIZE = 1024


class FuelIntegrator:
    """Exact fuel (g) of constant-acceleration phases under SUMO's rate, with clamp and coasting cut.

    For a phase at acceleration a the fuel is ∫ f(v, a) dt = (1/a) ∫ f(v, a) dv. For fixed a, SUMO's
    rate is either the cubic polynomial of eq. ``Eq.fuel_rate`` or exactly zero (clamp, coasting cut).
    The speeds where it switches are located on a 0.005 m/s grid and refined by bisection; between
    them (and at least every 1 m/s) the rate is interpolated exactly by a cubic through four points
    of ``FuelModel.rate_mg_s`` and integrated in closed form, so integrals are exact up to rounding
    and cheap to evaluate for arrays of speeds in ``[0, v_max_mps]``. A cost model whose rate is
    piecewise in another way names its kinks (``wheel_power_kinks_mps(a)``: the electric truck's
    switch between propulsion and recuperation), and pieces also end there. Totals are in the
    model's ``cost_unit`` (g, or Wh), whatever the ``_g`` names say.
    """

    def __init__(self, fuel_model: CostModel, v_max_mps: float) -> None:
        self.fuel_model = fuel_model
        self.v_max_mps = check_range("v_max_mps", v_max_mps, 0.0, None, lo_open=True)
        self._tables: dict[float, tuple[np.ndarray, np.ndarray, tuple[np.ndarray, ...]]] = {}
        # Values at one speed recur in every call of a threshold search (V0 at each end of a round
        # trip, the chase at V̂f): they are computed once, on the path any other speed takes.
        self._at_speed: dict[tuple[str, float, float], np.ndarray] = {}
        self._chases: dict[tuple[float, ...], float] = {}

    def cruise_g(self, v_mps: ArrayLike, duration_s: ArrayLike) -> np.ndarray:
        """Fuel (g) of holding ``v_mps`` for ``duration_s``."""
        return self._cruise_rate(v_mps) * np.asarray(duration_s, dtype=float) / 1000.0

    def _cruise_rate(self, v_mps: ArrayLike) -> np.ndarray:
        if not isinstance(v_mps, float):
            return self.fuel_model.cost_rate_milli_s(v_mps, 0.0)
        key = ("rate", v_mps, 0.0)
        if key not in self._at_speed:
            self._remember()
            self._at_speed[key] = self.fuel_model.cost_rate_milli_s(v_mps, 0.0)
        return self._at_speed[key]

    def phase_g(self, v_from_mps: ArrayLike, v_to_mps: ArrayLike, accel_mps2: float) -> np.ndarray:
        """Fuel (g) of changing speed from ``v_from_mps`` to ``v_to_mps`` at constant ``accel_mps2``."""
        if accel_mps2 == 0:
            raise ConfigError("accel_mps2", "a speed-change phase needs a non-zero acceleration")
        g0 = self.antiderivative(v_from_mps, accel_mps2)
        return (self.antiderivative(v_to_mps, accel_mps2) - g0) / accel_mps2 / 1000.0

    def profile_g(self, profile: CatchUpProfile) -> float:
        """Fuel (g) of a whole :class:`CatchUpProfile`."""
        total = float(self.cruise_g(profile.cruise_speed_mps, profile.cruise_s))
        p = profile
        if p.phase1_s > 0:
            total += float(self.phase_g(p.v_start_mps, p.cruise_speed_mps, p.accel1_mps2))
        if p.phase3_s > 0:
            total += float(self.phase_g(p.cruise_speed_mps, p.final_speed_mps, p.accel3_mps2))
        return total

    def antiderivative(self, v_mps: ArrayLike, accel_mps2: float) -> np.ndarray:
        """∫_0^v rate_mg_s(u, a) du (mg·m/s²) at fixed acceleration a, for speeds in ``[0, v_max_mps]``."""
        if not isinstance(v_mps, float):
            return self._antiderivative(np.asarray(v_mps, dtype=float), float(accel_mps2))
        key = ("antiderivative", v_mps, float(accel_mps2))
        if key not in self._at_speed:
            self._remember()
            self._at_speed[key] = self._antiderivative(np.asarray(v_mps, dtype=float), key[2])
        return self._at_speed[key]

    def _remember(self) -> None:
        """Room for one more value at one speed: the memo is emptied when it holds ``_MEMO_SIZE``."""
        if len(self._at_speed) >= _MEMO_SIZE:
            self._at_speed.clear()

    def _antiderivative(self, v: np.ndarray, a: float) -> np.ndarray:
        vmax = self.v_max_mps
        if v.size:
            lo, hi = v.min(), v.max()  # NaN compares False, as in the checks of each value
            if lo < -1e-9 or hi > vmax * (1 + 1e-9):
                raise ConfigError("v_mps", f"speeds must lie in [0, {vmax:g}] m/s for this integrator")
            x = v if 0.0 <= lo and hi <= vmax else np.clip(v, 0.0, vmax)
        else:
            x = v
        edges, _, columns = self._table(a)
        j = np.searchsorted(edges, x, side="right") - 1
        j = np.minimum(np.maximum(j, 0), len(edges) - 2)
        c0, c1, c2, c3, c4 = (c[j] for c in columns)
        t = x - edges[j]
        return c0 + t * (c1 + t * (c2 + t * (c3 + t * c4)))

    def _table(self, a: float) -> tuple[np.ndarray, np.ndarray, tuple[np.ndarray, ...]]:
        """Piece edges, the (pieces, 5) coefficients and their five columns, contiguous."""
        if a not in self._tables:
            edges, coefs = self._build_table(a)
            self._tables[a] = (edges, coefs, tuple(np.ascontiguousarray(coefs[:, p]) for p in range(5)))
        return self._tables[a]

    def chase_g(self, distance_m: float, v_mps: float, v_cap_mps: float, a: float, b: float) -> float:
        """Fuel (g) of the chase at the cap from ``v_mps`` back to ``v_mps`` over ``distance_m``
        (:func:`~platoonopt.analysis.profile.chase_profile`), computed once per set of arguments."""
        key = (distance_m, v_mps, v_cap_mps, a, b)
        if key not in self._chases:
            profile = chase_profile(distance_m, 0.0, v_mps, v_mps, a, b, v_cap_mps)
            self._chases[key] = self.profile_g(profile)
        return self._chases[key]

    def _build_table(self, a: float) -> tuple[np.ndarray, np.ndarray]:
        """Piece edges and, per piece, the quartic antiderivative in (v − edge): 5 coefficients."""
        rate = self.fuel_model.cost_rate_milli_s
        vmax = self.v_max_mps
        grid = np.linspace(0.0, vmax, max(int(math.ceil(vmax / 0.005)), 2) + 1)
        on = rate(grid, a) > 0.0
        switches = []
        for i in np.flatnonzero(on[1:] != on[:-1]):
            lo, hi = grid[i], grid[i + 1]
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if (rate(mid, a) > 0.0) == on[i] else (lo, mid)
            switches.append(hi)
        kinks = getattr(self.fuel_model, "wheel_power_kinks_mps", None)
        if kinks is not None:
            switches += [v for v in kinks(a) if 0.0 < v < vmax]
        edges = np.unique(np.concatenate([np.linspace(0.0, vmax, int(math.ceil(vmax)) + 1), switches]))
        width = np.diff(edges)
        # Four interior Chebyshev points per piece avoid evaluating exactly at a switch.
        nodes = np.cos((2 * np.arange(4) + 1) * math.pi / 8)[::-1]
        local = 0.5 * width[:, None] * (nodes + 1.0)
        values = rate(edges[:-1, None] + local, a)
        coefs = np.zeros((width.size, 5))
        for k in range(width.size):
            cubic = np.polynomial.polynomial.polyfit(local[k], values[k], 3)
            coefs[k, 1:] = cubic / np.arange(1, 5)
        ends = np.einsum("kp,kp->k", coefs[:, 1:], np.stack([width**p for p in range(1, 5)], axis=1))
        coefs[:, 0] = np.concatenate([[0.0], np.cumsum(ends)[:-1]])
        return edges, coefs


def shortest_time_s(
    distance_m: float, v_mps: float, v_cap_mps: float, accel_mps2: float, decel_mps2: float
) -> float:
    """Shortest time to cover ``distance_m`` starting and ending at ``v_mps`` without exceeding the cap.

    Not in the paper (whose follower changes speed instantly, so its limit is D1/V̂f): speed up at
    ``accel_mps2`` towards the cap, cruise there, slow down at ``decel_mps2``; a triangle below the
    cap when the distance is too short to reach it.
    """
    a, b = accel_mps2, decel_mps2
    ramp = (v_cap_mps**2 - v_mps**2) * (1.0 / (2.0 * a) + 1.0 / (2.0 * b))
    if ramp <= distance_m:
        return (v_cap_mps - v_mps) * (1.0 / a + 1.0 / b) + (distance_m - ramp) / v_cap_mps
    v_peak = math.sqrt(v_mps**2 + 2.0 * distance_m * a * b / (a + b))  # triangle below the cap
    return (v_peak - v_mps) * (1.0 / a + 1.0 / b)


def round_trip_fuel_g(
    integ: FuelIntegrator,
    time_s: ArrayLike,
    distance_m: float,
    v_mps: float,
    v_cap_mps: float,
    accel_mps2: float,
    decel_mps2: float,
) -> tuple[np.ndarray, np.ndarray]:
    """``(fuel_g, meets)`` of :func:`catch_up_profile` from ``v_mps`` back to ``v_mps``, vectorized in time.

    Closed form of the profile for equal start and end speed V: with δ = D − V·T and
    α = (1/a + 1/b)/2 the cruise speed is V ± 2|δ| / (T + sqrt(T² − 4α|δ|)) (faster when δ > 0:
    speed up at a, slow down at b; slower otherwise: slow down at b, speed up at a). ``meets`` is
    False where the vehicle cannot be on time under the cap: the fuel is then that of the chase at V̂f.
    Where it cannot lose enough time (T² < 4α|δ|, a zone shorter than α·V²) it arrives early, meets,
    and burns the fuel of the ``"early"`` profile: slow down to sqrt(V² − D/α) and back, no cruise.
    """
    a, b = accel_mps2, decel_mps2
    t = np.asarray(time_s, dtype=float)
    dev = distance_m - v_mps * t
    abs_dev = np.abs(dev)
    alpha = 0.5 * (1.0 / a + 1.0 / b)
    disc = t * t - 4.0 * alpha * abs_dev
    with np.errstate(invalid="ignore", divide="ignore"):
        u = np.nan_to_num(2.0 * abs_dev / (t + np.sqrt(np.maximum(disc, 0.0))))
    faster = dev >= 0
    vc = np.where(faster, v_mps + u, v_mps - u)
    on_time = (t > 0) & (disc >= 0) & (vc <= v_cap_mps * (1 + 1e-12)) & (vc >= 0)
    early = ~faster & ~on_time  # then D < α·V²: sqrt below is real
    vc_early = math.sqrt(max(v_mps * v_mps - distance_m / alpha, 0.0))
    vc = np.where(on_time, np.clip(vc, 0.0, v_cap_mps), np.where(early, vc_early, v_mps))
    u = np.abs(vc - v_mps)
    t1 = np.where(faster, u / a, u / b)
    t3 = np.where(faster, u / b, u / a)
    cruise = np.where(on_time, np.maximum(t - t1 - t3, 0.0), 0.0)
    # Faster: (v→vc at a) + (vc→v at −b); slower: (v→vc at −b) + (vc→v at a); both equal
    # |ΔG_a/a + ΔG_b/b| with ΔG the antiderivative difference between vc and v at each acceleration.
    change = (integ.antiderivative(vc, a) - integ.antiderivative(v_mps, a)) / a
    change = change + (integ.antiderivative(vc, -b) - integ.antiderivative(v_mps, -b)) / b
    fuel = np.where(faster, change, -change) / 1000.0 + integ.cruise_g(vc, cruise)
    meets = on_time | early
    chase = integ.chase_g(distance_m, v_mps, v_cap_mps, a, b)
    return np.where(meets, fuel, chase), meets
