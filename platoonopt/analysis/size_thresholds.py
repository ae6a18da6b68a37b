"""Thresholds by platoon position, r(k): the size-aware threshold rule and its optimum.

The paper's rule admits a CAV into the platoon ahead when its headway h to the previous CAV is below
one threshold r. The cost of the k-th trailing member depends on k, through three terms of the
closed-loop member cost (:func:`~platoonopt.analysis.closed_loop.closed_loop_member_cost_fn`):

- its ΔF2 share: it platoons behind k members, and its credit is η·θ per metre it shares;
- the chain's arrival-time drift: it targets the platoon leader's arrival plus k·gap, so its total
  headway behind the leader, s = h_1 + ... + h_k, grows along the chain, and with it the maneuver;
- the size cap: the member at position ``max_platoon_size − 1`` closes its platoon, so the next CAV
  leads a new one whatever its headway.

The size-aware rule gives each position its own threshold: a CAV joins as the k-th trailing member
when h < r(k). Under Poisson arrivals of rate λ the headways are independent, so the chain that
reaches position k at total headway s has density λ^k·e^(−λs)·g_k(s), with g_1 = 1 on [0, r(1)] and
g_k(s) = ∫_{s−r(k)}^{s} g_{k−1}: the renewal-reward cost per vehicle of
:func:`~platoonopt.analysis.arrivals.expected_cost_per_vehicle_g` holds with r(k) in place of r,
J(r) = Σ_k ∫ c(s, k)·λ^k·e^(−λs)·g_k(s) ds / (1 + Σ_k Π_{i<=k} (1 − e^(−λ·r(i)))).

Optimality (first order in r(k)): at an interior optimum the mean cost of the member admitted at the
boundary equals the average cost per vehicle plus the value of the positions it opens. At the last
position there are none: ∫ c(u + r(K), K)·e^(−λu)·g_{K−1}(u) du / ∫ e^(−λu)·g_{K−1}(u) du = J, K =
``max_platoon_size − 1``; for a pair (K = 1, g_0 = δ) this is c(r, 1) = J in closed form. A CAV
whose cost is below zero may still do better as a leader: its rejection starts a new chain, which is
worth J per vehicle. :func:`size_thresholds` minimises J over the vector r(1..K) by coordinate
descent from the single optimum, so the size-aware rule is never worse than the single threshold
within the model.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from platoonopt.analysis.arrivals import MemberCost, member_costs, minimize_on_interval

if TYPE_CHECKING:
    from platoonopt.analysis.closed_loop import ClosedLoopJunction
    from platoonopt.fuel import FuelModel

__all__ = ["ChainModel", "SizeThresholds", "closed_loop_size_thresholds", "size_thresholds"]

#: Grid steps per D1/V0 on which the chain densities are integrated.
POINTS_PER_T0 = 200
#: Coordinate-descent sweeps at most; they stop earlier when a sweep gains less than 1e-9 g.
MAX_SWEEPS = 6


class ChainModel:
    """The expected cost per vehicle J(r(1..K)) of the size-aware rule under Poisson arrivals.

    Args:
        member_cost_g: c(s, k), the cost (g) of the k-th trailing member at total headway s.
        rate_per_s: λ, CAVs per second at the junction.
        max_size: largest platoon, leader included (K = max_size − 1 trailing positions).
        t0_s: D1/V0; a headway this long never joins (the previous CAV is past the junction).

    The member costs are evaluated once, on a grid of ``POINTS_PER_T0`` steps per ``t0_s`` out to
    K·t0; each evaluation of J is then a few array operations.
    """

    def __init__(self, member_cost_g: MemberCost, rate_per_s: float, max_size: int, t0_s: float) -> None:
        self.rate_per_s = float(rate_per_s)
        self.positions = max(int(max_size) - 1, 0)
        self.t0_s = float(t0_s)
        self.step_s = self.t0_s / POINTS_PER_T0
        self.s = np.arange(POINTS_PER_T0 * max(self.positions, 1) + 1) * self.step_s
        lam = self.rate_per_s
        ks = range(1, self.positions + 1)
        costs = member_costs(member_cost_g, [self.s] * self.positions, ks)
        self._weighted = [
            np.asarray(c, dtype=float) * lam**k * np.exp(-lam * self.s)
            for c, k in zip(costs, ks, strict=True)
        ]
        self._cum_first = _cumulative(self._weighted[0], self.step_s) if self._weighted else None
        # The thresholds of the last evaluation and, per position reached, the partial sums after it:
        # a search that varies r(k) alone reuses the work on positions 1..k-1.
        self._last: tuple[list[float], list[tuple[float, np.ndarray, float, float]]] = ([], [])

    def expected_cost_g(self, thresholds_s: Sequence[float]) -> float:
        """J (g per vehicle) of thresholds r(1), r(2), ...; positions past the list use its last entry."""
        r = self._table(thresholds_s)
        if not r or r[0] <= 0.0:
            return 0.0
        lam, s, step = self.rate_per_s, self.s, self.step_s
        states = self._shared_states(r)
        if not states:
            numerator = float(np.interp(r[0], s, self._cum_first))
            survive = -math.expm1(-lam * r[0])
            states.append((numerator, np.minimum(s, r[0]), survive, 1.0 + survive))  # ∫_0^s g_1, exact
        numerator, cum_g, survive, size = states[-1]
        for k in range(len(states) + 1, self.positions + 1):
            rk = r[k - 1]
            if rk <= 0.0 or survive < 1e-15:
                break
            g = cum_g - np.interp(s - rk, s, cum_g, left=0.0)
            numerator += _integral(self._weighted[k - 1] * g, step)
            cum_g = _cumulative(g, step) if k < self.positions else g  # the last is not integrated on
            survive *= -math.expm1(-lam * rk)
            size += survive
            states.append((numerator, cum_g, survive, size))
        self._last = (r, states)
        return numerator / size

    def _shared_states(self, r: list[float]) -> list[tuple[float, np.ndarray, float, float]]:
        """The last evaluation's partial sums for the positions whose thresholds ``r`` shares with it."""
        last_r, last_states = self._last
        same = 0
        while same < min(len(r), len(last_r), len(last_states)) and r[same] == last_r[same]:
            same += 1
        return last_states[:same]

    def _table(self, thresholds_s: Sequence[float]) -> list[float]:
        values = [min(max(float(v), 0.0), self.t0_s) for v in thresholds_s]
        if not values:
            return []
        return (values + [values[-1]] * self.positions)[: self.positions]


@dataclass(frozen=True)
class SizeThresholds:
    """The thresholds r(1..K) (s) that minimise the expected cost per vehicle of the size-aware rule.

    ``thresholds_s[k-1]`` is r(k). ``expected_cost_g_per_vehicle`` is J at them (g, negative: saves),
    ``single_threshold_s`` and ``single_cost_g_per_vehicle`` the single threshold they started from
    and its J; ``gain_g_per_vehicle`` = single − size-aware (>= 0).
    """

    thresholds_s: tuple[float, ...]
    expected_cost_g_per_vehicle: float
    single_threshold_s: float
    single_cost_g_per_vehicle: float

    @property
    def gain_g_per_vehicle(self) -> float:
        return self.single_cost_g_per_vehicle - self.expected_cost_g_per_vehicle

    def as_dict(self) -> dict[str, object]:
        return {
            "thresholds_s_by_size": list(self.thresholds_s),
            "expected_cost_g_per_vehicle": self.expected_cost_g_per_vehicle,
            "single_threshold_s": self.single_threshold_s,
            "single_cost_g_per_vehicle": self.single_cost_g_per_vehicle,
            "gain_g_per_vehicle": self.gain_g_per_vehicle,
        }


def size_thresholds(model: ChainModel, single_threshold_s: float | None = None) -> SizeThresholds:
    """Minimise J over r(1..K), each in [0, D1/V0], by coordinate descent.

    Starts from ``single_threshold_s`` at every position (default: the best single threshold of an
    81-point scan and golden section on [0, D1/V0]); each coordinate is minimised in turn with the
    others held (:func:`~platoonopt.analysis.arrivals.minimize_on_interval`, ties to the smaller r)
    until a sweep gains less than 1e-9 g. A move is kept only when it lowers J, so the result is
    never worse than its start. A threshold at D1/V0 means "always" at that position.
    """
    t0, positions = model.t0_s, model.positions
    if positions == 0:
        return SizeThresholds((), 0.0, 0.0, 0.0)
    if single_threshold_s is None:
        single_threshold_s, _ = minimize_on_interval(lambda r: model.expected_cost_g([r]), t0)
    start = min(max(float(single_threshold_s), 0.0), t0)
    r = [start] * positions
    single = best = model.expected_cost_g(r)
    for _ in range(MAX_SWEEPS):
        before = best
        for k in range(positions):

            def cost_at(value: float, k: int = k) -> float:
                return model.expected_cost_g([*r[:k], value, *r[k + 1 :]])

            value, cost = minimize_on_interval(cost_at, t0, candidates=(r[k], t0))
            if cost < best - 1e-12:
                r[k], best = float(value), float(cost)
        if before - best < 1e-9:
            break
    return SizeThresholds(tuple(float(v) for v in r), float(best), float(start), float(single))


def closed_loop_size_thresholds(
    fuel_model: FuelModel, junction: ClosedLoopJunction, single_threshold_s: float | None = None
) -> SizeThresholds:
    """:func:`size_thresholds` of the closed-loop member cost at ``junction`` (value of time included),
    started from ``single_threshold_s`` (default: the closed-loop threshold,
    :func:`~platoonopt.analysis.closed_loop.closed_loop_threshold`)."""
    from platoonopt.analysis.closed_loop import closed_loop_member_cost_fn, closed_loop_threshold

    if single_threshold_s is None:
        single_threshold_s = closed_loop_threshold(fuel_model, junction).optimal_threshold_s
    model = ChainModel(
        closed_loop_member_cost_fn(fuel_model, junction),
        junction.arrival_rate_vph / 3600.0,
        junction.max_platoon_size,
        junction.t0_s,
    )
    return size_thresholds(model, single_threshold_s)


def _cumulative(y: np.ndarray, step: float) -> np.ndarray:
    """∫_0^s y on the grid (trapezoid), starting at 0."""
    out = np.empty(y.size)
    out[0] = 0.0
    pieces = y[1:] + y[:-1]
    pieces *= 0.5
    pieces *= step
    np.add.accumulate(pieces, out=out[1:])
    return out


def _integral(y: np.ndarray, step: float) -> float:
    pieces = y[1:] + y[:-1]
    pieces *= 0.5
    return float(np.add.reduce(pieces) * step)
