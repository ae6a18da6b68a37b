"""Arrival tables in microseconds: :func:`~platoonopt.controllers.maneuver.arrival_table` with the
fuel integrals that do not depend on the vehicle's state computed once.

Every phase of an arrival maneuver is a ramp at one of two accelerations (``accel_mps2`` up,
``-decel_mps2`` down) or a cruise at a grid speed. The fuel of a ramp from v1 to v2 at acceleration a
is ∫ rate(v, a)/a dv over [v1, v2] = G_a(v2) − G_a(v1), with G_a an antiderivative in speed. So
:class:`ArrivalTabulator` tabulates G_a at the cruise-speed grid (once, at construction) and the
cruise rate there, and a table for a measured (distance, speed) needs G_a only at the start speed: one
call of the fuel model on a few dozen points instead of three calls on thousands.

The integral over each grid interval uses the same 8-point Gauss-Legendre rule in speed that
``arrival_table`` applies to a whole ramp (the two are the same formula: v = v1 + a·t maps the time
nodes onto the speed nodes), so both are exact for the fuel polynomial and agree to rounding wherever
neither SUMO's clamp at zero nor its coasting cut falls inside a ramp; where one does, the piecewise
rule here is the finer quadrature. The fuel model (any :class:`~platoonopt.consumption.CostModel`)
is used only through ``cost_rate_milli_s(v, a)``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from platoonopt.controllers.maneuver import (
    ArrivalTable,
    ManeuverLimits,
    single_option_duration_s,
    single_option_table,
)
from platoonopt.errors import check_range

_GL_NODES, _GL_WEIGHTS = np.polynomial.legendre.leggauss(8)


class ArrivalTabulator:
    """Arrival tables of one :class:`ManeuverLimits` and fuel model, as ``arrival_table`` builds them.

    ``table(dist_m, speed_mps)`` returns the same :class:`ArrivalTable` as
    ``arrival_table(dist_m, speed_mps, limits, fuel_model, n_speeds)``: the same cruise speeds,
    durations and baseline, fuel equal to within the quadrature's rounding (see the module docstring).
    """

    def __init__(self, limits: ManeuverLimits, fuel_model: object, n_speeds: int = 241) -> None:
        self.limits, self.fuel_model = limits, fuel_model
        self._accels = np.array([limits.accel_mps2, -limits.decel_mps2])
        knots = np.linspace(
            limits.v_min_mps, limits.v_cap_mps, int(check_range("n_speeds", n_speeds, 2, None))
        )
        self._knots = knots
        # G_a at the knots: cumulative integrals from v_min, one row per acceleration
        seg = self._integral_g(knots[None, :-1], knots[None, 1:], self._accels[:, None])
        self._g_knots = np.concatenate([np.zeros((2, 1)), np.cumsum(seg, axis=1)], axis=1)
        ve = limits.v_end_mps
        self._speeds = np.unique(np.concatenate([knots, [ve]]))
        self._g_speeds = self._g_at(self._speeds)
        self._g_end = self._g_at(np.array([ve]))[:, 0]
        rate = fuel_model.cost_rate_milli_s(self._speeds, np.zeros_like(self._speeds))  # type: ignore[attr-defined]
        self._cruise_rate = np.asarray(rate, dtype=float)
        self._base = int(np.flatnonzero(self._speeds == ve)[0])

    def _integral_g(self, v_from: np.ndarray, v_to: np.ndarray, accel: np.ndarray) -> np.ndarray:
        """∫ rate(v, a)/a dv over [v_from, v_to] in g (broadcast), by 8-point Gauss-Legendre."""
        v_from, v_to, accel = np.broadcast_arrays(v_from, v_to, accel)
        half = 0.5 * (v_to - v_from)
        v = v_from[..., None] + half[..., None] * (_GL_NODES + 1.0)
        a = np.broadcast_to(accel[..., None], v.shape)
        rate = self.fuel_model.cost_rate_milli_s(np.maximum(v, 0.0), a)  # type: ignore[attr-defined]
        return half / accel * np.sum(_GL_WEIGHTS * rate, axis=-1) / 1000.0

    def _nearest_knot(self, v_mps: np.ndarray) -> np.ndarray:
        knots = self._knots
        return np.clip(np.rint((v_mps - knots[0]) / (knots[1] - knots[0])).astype(int), 0, len(knots) - 1)

    def _g_at(self, v_mps: np.ndarray) -> np.ndarray:
        """G_a at speeds ``v_mps`` (any, also outside the grid): shape (2, len), rows accel and decel."""
        k = self._nearest_knot(v_mps)
        rest = self._integral_g(self._knots[None, k], v_mps[None, :], self._accels[:, None])
        return self._g_knots[:, k] + rest

    def table(self, dist_m: float, speed_mps: float) -> ArrivalTable:
        """The arrival table of a vehicle ``dist_m`` before its junction at ``speed_mps``."""
        return self.tables([dist_m], [speed_mps])[0]

    def tables(self, dists_m: Sequence[float], speeds_mps: Sequence[float]) -> list[ArrivalTable]:
        """The arrival tables of several vehicles, computed together (one call of the fuel model).

        Row i holds the grid speeds and its own start speed (clipped to the grid's range, dropped
        if already on the grid); sorting by duration with ties in increasing speed gives the order
        ``arrival_table`` has (its speeds are sorted and unique, then stably sorted by duration).
        """
        return family_tables((self,), dists_m, speeds_mps)[0]

    @staticmethod
    def _single_option(
        dist_m: float, vs: float, accel: float, v_arrive: float, g_start: np.ndarray, g_arrive: np.ndarray
    ) -> ArrivalTable:
        """The one maneuver of a vehicle too close to change speed fully (``arrival_table``'s)."""
        row = 0 if accel > 0 else 1
        fuel = float(g_arrive[row] - g_start[row])
        return single_option_table(single_option_duration_s(dist_m, vs, accel, v_arrive), fuel, v_arrive)


def _same_grid(tabulators: Sequence[ArrivalTabulator]) -> bool:
    """Whether the tabulators differ at most in their deceleration (then their rows stack)."""
    first = tabulators[0]
    lim = first.limits
    return all(
        t.limits.accel_mps2 == lim.accel_mps2
        and t.limits.v_end_mps == lim.v_end_mps
        and t.limits.v_min_mps == lim.v_min_mps
        and t.limits.v_cap_mps == lim.v_cap_mps
        and t.fuel_model is first.fuel_model
        and np.array_equal(t._speeds, first._speeds)
        and np.array_equal(t._knots, first._knots)
        and np.array_equal(t._cruise_rate, first._cruise_rate)
        and np.array_equal(t._g_knots[0], first._g_knots[0])
        for t in tabulators[1:]
    )


def family_tables(
    tabulators: Sequence[ArrivalTabulator], dists_m: Sequence[float], speeds_mps: Sequence[float]
) -> list[list[ArrivalTable]]:
    """The arrival tables of several vehicles under each tabulator (one list per tabulator), all
    computed together: the rows of every tabulator in one pass and one call of the fuel model.

    Each table equals ``tabulator.tables(dists_m, speeds_mps)``'s to the bit: every row is computed
    by the same elementwise operations, with its own tabulator's deceleration and integrals.
    Tabulators that differ in more than their deceleration are tabulated one by one.
    """
    tabs = tuple(tabulators)
    if len(tabs) > 1 and not _same_grid(tabs):
        return [family_tables((t,), dists_m, speeds_mps)[0] for t in tabs]
    first = tabs[0]
    lim = first.limits
    dist1 = np.asarray(dists_m, dtype=float)
    vs1 = np.asarray(speeds_mps, dtype=float)
    if dist1.shape != vs1.shape or dist1.ndim != 1:
        raise ValueError("dists_m and speeds_mps must be sequences of the same length")
    for name, values in (("dist_m", dist1), ("speed_mps", vs1)):
        if not np.all(values >= 0):  # also catches NaN
            check_range(name, float(values[~(values >= 0)][0]), 0, None)
    n1, m, nt = len(vs1), len(first._speeds), len(tabs)
    if not n1:
        return [[] for _ in tabs]
    # rows of tabulator q are q·n1 .. (q+1)·n1 - 1, one per vehicle
    n = n1 * nt
    dist, vs = np.tile(dist1, nt), np.tile(vs1, nt)
    decel = np.repeat([-t.limits.decel_mps2 for t in tabs], n1)
    vs_c1 = np.clip(vs1, lim.v_min_mps, lim.v_cap_mps)
    vs_c = np.tile(vs_c1, nt)
    # each row: the grid speeds with vs_c inserted in order (a duplicate of a grid speed is dropped)
    at = np.searchsorted(first._speeds, vs_c)
    dup = first._speeds[np.minimum(at, m - 1)] == vs_c
    j = np.arange(m + 1)[None, :]
    pos = at[:, None]
    take = np.where(j < pos, j, np.where(j == pos, m, j - 1))
    extra = take == m
    row_start = (m + 1) * np.arange(n)[:, None]
    flat_take = take + row_start  # take's entries as indices into a row-major (n, m + 1) array

    def row_values(grid_values: np.ndarray, own: np.ndarray) -> np.ndarray:
        """``grid_values`` ((nt, m): one grid row per tabulator) with each row's ``own`` inserted."""
        values = np.empty((nt, n1, m + 1))
        values[:, :, :m] = grid_values[:, None, :]
        values.reshape(n, m + 1)[:, m] = own
        return values.ravel()[flat_take]

    speeds = row_values(np.broadcast_to(first._speeds, (nt, m)), vs_c)
    ve, col = lim.v_end_mps, vs[:, None]
    dcol = decel[:, None]
    up1 = speeds >= col
    t1 = (speeds - col) / np.where(up1, lim.accel_mps2, dcol)
    s1 = 0.5 * (col + speeds) * t1
    up3 = ve >= speeds
    t3 = (ve - speeds) / np.where(up3, lim.accel_mps2, dcol)
    s3 = 0.5 * (speeds + ve) * t3
    s2 = dist[:, None] - s1 - s3
    ok = s2 >= -1e-9
    ok &= ~(extra & dup[:, None])
    counts = ok.sum(axis=1)
    # too close to change speed fully (no row option fits): ramp towards V0 for the distance left
    close = np.flatnonzero(counts == 0)
    up_c = ve >= vs[close]
    accel_c = np.where(up_c, lim.accel_mps2, decel[close])
    v_arrive = np.sqrt(np.maximum(vs[close] ** 2 + 2.0 * accel_c * dist[close], 0.0))
    # G_a at every distinct point, up (shared by the tabulators) and down (each its own), with one
    # call of the fuel model for all of them and the cruise rates; each value is computed as
    # _g_at computes it (the knot's integral plus the Gauss-Legendre rest)
    points = np.concatenate([vs1, vs_c1, v_arrive])
    uniq, inv = np.unique(points, return_inverse=True)
    k = first._nearest_knot(uniq)
    v_from = first._knots[k]
    half = 0.5 * (uniq - v_from)
    v = v_from[:, None] + half[:, None] * (_GL_NODES + 1.0)
    accels = np.array([lim.accel_mps2] + [-t.limits.decel_mps2 for t in tabs])
    n_gl = v.size
    flat_v = np.concatenate([np.tile(np.maximum(v, 0.0).ravel(), nt + 1), vs_c1])
    flat_a = np.concatenate([np.repeat(accels, n_gl), np.zeros(n1)])
    rate = np.asarray(first.fuel_model.cost_rate_milli_s(flat_v, flat_a), dtype=float)  # type: ignore[attr-defined]
    sums = np.sum(_GL_WEIGHTS * rate[: (nt + 1) * n_gl].reshape(nt + 1, *v.shape), axis=-1)
    rest = half / accels[:, None] * sums / 1000.0
    knots_g = np.stack([first._g_knots[0]] + [t._g_knots[1] for t in tabs])
    g_all = knots_g[:, k] + rest  # row 0: up; row 1 + q: down with tabulator q
    row, veh = np.repeat(np.arange(nt), n1), np.tile(np.arange(n1), nt)  # tabulator, vehicle of each row
    g_vs = np.stack([g_all[0, inv[veh]], g_all[1 + row, inv[veh]]])
    g_vsc = np.stack([g_all[0, inv[n1 + veh]], g_all[1 + row, inv[n1 + veh]]])
    at_arrive = inv[2 * n1 :]
    g_arrive = np.stack([g_all[0, at_arrive], g_all[1 + close // n1, at_arrive]])
    done = (nt + 1) * n_gl
    rate_c = np.tile(rate[done:], nt)
    g_up = row_values(np.stack([t._g_speeds[0] for t in tabs]), g_vsc[0])
    g_down = row_values(np.stack([t._g_speeds[1] for t in tabs]), g_vsc[1])
    cruise = row_values(np.broadcast_to(first._cruise_rate, (nt, m)), rate_c)
    g_end = np.repeat(np.stack([t._g_end for t in tabs], axis=1), n1, axis=1)[:, :, None]
    f1 = np.where(up1, g_up - g_vs[0][:, None], g_down - g_vs[1][:, None])
    f3 = np.where(up3, g_end[0] - g_up, g_end[1] - g_down)
    t2 = np.maximum(s2, 0.0) / speeds
    duration = t1 + t2 + t3
    fuel = f1 + f3 + t2 * cruise / 1000.0
    order = np.argsort(np.where(ok, duration, np.inf), axis=1, kind="stable") + row_start
    d_sorted = duration.ravel()[order]
    f_sorted = fuel.ravel()[order]
    v_sorted = speeds.ravel()[order]
    # ve is on the grid: each row's baseline is that grid column (moved by vs_c if inserted before it)
    base = first._base + (at <= first._base)
    out: list[ArrivalTable | None] = [
        ArrivalTable(
            duration_s=d_sorted[i, : counts[i]],
            fuel_g=f_sorted[i, : counts[i]],
            cruise_speed_mps=v_sorted[i, : counts[i]],
            baseline_duration_s=float(duration[i, base[i]]),
            baseline_fuel_g=float(fuel[i, base[i]]),
        )
        if counts[i]
        else None
        for i in range(n)
    ]
    for c, i in enumerate(close):
        out[i] = ArrivalTabulator._single_option(
            float(dist[i]),
            float(vs[i]),
            float(accel_c[c]),
            float(v_arrive[c]),
            g_vs[:, i],
            g_arrive[:, c],
        )
    return [out[q * n1 : (q + 1) * n1] for q in range(nt)]  # type: ignore[misc]
