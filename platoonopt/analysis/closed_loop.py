"""What the closed loop does with the threshold rule at one junction, in closed form.

The paper's ΔTC (eq. ``Eq:final_fuel_consumption``, :mod:`platoonopt.analysis.increments`) stops at the
meeting limit: a follower that cannot meet its leader at the junction forms no platoon and saves
nothing. The executor does more. Such a follower keeps chasing at V̂f after the junction, closes on
its predecessor under the closing law (:mod:`platoonopt.controllers.closing`, then the CACC law of
:mod:`platoonopt.sumo.cacc`) and is platooned for what is left of D2; and every follower, met or
chasing, ends its trip earlier than it would have, which under SUMO's rate saves the fuel of that
time on the road (c0 per second for HBEFA3 heavy-duty trucks). This module models both:

- a coordinated member k places behind its platoon leader at total headway s ends ``k·gap_s`` behind
  it, so it gains T = s − k·gap_s seconds of travel time (:func:`time_gained_s`);
- it gains them as fast as the cap allows: speed up at ``accel_mps2`` when detected, hold V̂f, slow
  down at ``decel_mps2`` once in place; :func:`maneuver_distance_m` is the road this takes (never less
  than D1: the met follower of the paper arrives at the junction exactly on time);
- the maneuver's fuel against driving the same road at V0 (:func:`maneuver_fuel_g`) is the paper's
  complete ΔF1 when the maneuver ends at the junction, and includes the chase after it otherwise;
- the member is platooned, and credited η·θ per metre (paper's ΔF2), for the part of D2 after the
  maneuver ends (:func:`platooned_distance_m`); a chase still open at the end of D2 is released there;
- only where its settled gap is within r2 (:func:`settled_gap_m`): SUMO's CACC model keeps its time gap
  behind a CACC predecessor but falls back to ACC behind the platoon leader, so a first follower
  whose ACC gap exceeds r2 (at high V0) is never platooned and earns no credit;
- a link that joins trucks from the two approaches merges at the junction at the planned spacing
  ``gap_s``; where that leaves less than the secure gap SUMO's lane changer needs, the rear truck (and
  every member behind it) dips in speed to open it (:func:`merge_dip_mps`, :func:`merge_dip_fuel_g`).

Chains under Poisson arrivals and the expected cost per vehicle are those of
:mod:`platoonopt.analysis.arrivals`, with this member cost in place of the paper's.

The fuel model may be any :class:`~platoonopt.consumption.CostModel`: with the electric truck every
result is battery energy in Wh (the ``_g`` names keep the fuel model's), the rate integrated is SUMO's
Energy model (its only time term is the auxiliary power) and the credit per platooned metre is the
drag-reduced saving at the platoon's gap (the first follower's includes its leader's) instead of η·θ.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from platoonopt.analysis.arrivals import (
    MemberCost,
    expected_cost_fn,
    expected_cost_per_vehicle_g,
    minimize_on_interval,
    positionwise_cost,
)
from platoonopt.analysis.increments import checked_inputs
from platoonopt.analysis.profile_fuel import FuelIntegrator, round_trip_fuel_g, shortest_time_s
from platoonopt.errors import ConfigError, check_range
from platoonopt.params import BOUNDS, RunParams

if TYPE_CHECKING:
    from platoonopt.consumption import CostModel as FuelModel

__all__ = [
    "SEARCH_MAX_S",
    "ClosedLoopJunction",
    "ClosedLoopThreshold",
    "closed_loop_cost_g",
    "closed_loop_member_cost_fn",
    "closed_loop_terms",
    "closed_loop_threshold",
    "credited",
    "cross_share",
    "maneuver_distance_m",
    "maneuver_fuel_g",
    "merge_dip_fuel_g",
    "merge_dip_mps",
    "platooned_distance_m",
    "settled_gap_m",
    "time_gained_s",
]

_DEFAULTS = RunParams()
#: Thresholds are searched on [0, SEARCH_MAX_S] (s).
SEARCH_MAX_S = 120.0
#: Relative slack on the maneuver distance, so that the fastest maneuver counts as feasible.
_SLACK = 1e-9


@dataclass(frozen=True)
class ClosedLoopJunction:
    """One junction as the closed loop drives it: geometry, speeds, trucks and their platoon rules.

    ``d1_m`` and ``d2_m`` are the coordination and cruising zones as the built network has them;
    ``arrival_rate_vph`` the controlled trucks per hour over both approaches; ``cross_share`` the
    probability that consecutive trucks come from different approaches (:func:`cross_share`); the rest
    as in :class:`~platoonopt.params.RunParams` (``gap_s`` is ``platoon_gap_s``; ``value_of_time_g_per_s``
    prices each second of travel time gained as that much fuel). Validated on construction.
    """

    d1_m: float
    d2_m: float
    arrival_rate_vph: float
    v0_mps: float = _DEFAULTS.v0_mps
    v_cap_mps: float = _DEFAULTS.v_cap_mps
    eta: float = _DEFAULTS.eta
    accel_mps2: float = _DEFAULTS.accel_mps2
    decel_mps2: float = _DEFAULTS.decel_mps2
    gap_s: float = _DEFAULTS.platoon_gap_s
    max_platoon_size: int = _DEFAULTS.max_platoon_size
    value_of_time_g_per_s: float = 0.0
    r2_m: float = _DEFAULTS.r2_m
    cross_share: float = 0.0

    def __post_init__(self) -> None:
        values = checked_inputs(
            d1_m=self.d1_m,
            d2_m=self.d2_m,
            v0_mps=self.v0_mps,
            v_cap_mps=self.v_cap_mps,
            eta=self.eta,
            accel_mps2=self.accel_mps2,
            decel_mps2=self.decel_mps2,
            gap_s=self.gap_s,
        )
        values["arrival_rate_vph"] = check_range(
            "arrival_rate_vph", self.arrival_rate_vph, 0.0, 36000.0, lo_open=True
        )
        vot = BOUNDS["value_of_time_g_per_s"]
        values["value_of_time_g_per_s"] = check_range(
            "value_of_time_g_per_s", self.value_of_time_g_per_s, vot.lo, vot.hi
        )
        b = BOUNDS["r2_m"]
        values["r2_m"] = check_range("r2_m", self.r2_m, b.lo, b.hi, lo_open=b.lo_open)
        values["cross_share"] = check_range("cross_share", self.cross_share, 0.0, 1.0)
        size = check_range("max_platoon_size", self.max_platoon_size, 2, BOUNDS["max_platoon_size"].hi)
        if size != int(size):
            raise ConfigError("max_platoon_size", f"expected an integer, got {self.max_platoon_size!r}")
        for name, value in {**values, "max_platoon_size": int(size)}.items():
            object.__setattr__(self, name, value)

    @classmethod
    def from_params(
        cls,
        params: RunParams,
        *,
        d1_m: float,
        d2_m: float,
        arrival_rate_vph: float,
        cross_share: float = 0.0,
    ) -> ClosedLoopJunction:
        """A junction of this geometry and truck rate under run parameters ``params``."""
        shared = (
            "v0_mps",
            "v_cap_mps",
            "eta",
            "accel_mps2",
            "decel_mps2",
            "max_platoon_size",
            "value_of_time_g_per_s",
            "r2_m",
        )
        values = {name: getattr(params, name) for name in shared}
        return cls(
            d1_m, d2_m, arrival_rate_vph, gap_s=params.platoon_gap_s, cross_share=cross_share, **values
        )

    @property
    def t0_s(self) -> float:
        """D1/V0 (s): a headway this long or longer leaves the previous truck past the junction."""
        return self.d1_m / self.v0_mps

    def as_dict(self) -> dict[str, float]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


# ---------------------------------------------------------------------- kinematics
def time_gained_s(s_s: ArrayLike, k: int, gap_s: float) -> np.ndarray:
    """T = s − k·gap_s (s): travel time the k-th member at total headway s gains by taking its place.

    The paper's target (eq. ``Eq.leading_arrival_time``) plus the chain's spacing: the member ends
    k·gap_s behind its platoon leader instead of s behind it. Negative when it must fall back.
    """
    return np.asarray(s_s, dtype=float) - k * gap_s


def maneuver_distance_m(time_s: ArrayLike, v0_mps: float, v_cap_mps: float, a: float, b: float) -> np.ndarray:
    """Shortest road (m) on which a truck at V0 gains ``time_s`` under the cap, back at V0 at its end.

    Speed up at a, hold V̂f, slow down at b. The ramps alone gain T_r = d_r/V0 − t_r, with
    d_r = (V̂f² − V0²)(1/2a + 1/2b) and t_r = (V̂f − V0)(1/a + 1/b); beyond that each metre at V̂f gains
    1/V0 − 1/V̂f: X = d_r + (T − T_r)/(1/V0 − 1/V̂f). Below T_r the peak stays under the cap at
    V0 + w, w = sqrt(2·V0·T/α), α = 1/a + 1/b, and X = α·w·(2·V0 + w)/2. Zero for T <= 0. Inverse
    of X/V0 − :func:`~platoonopt.analysis.profile_fuel.shortest_time_s` (not in the paper, whose
    follower changes speed instantly).
    """
    t = np.maximum(np.asarray(time_s, dtype=float), 0.0)
    alpha = 1.0 / a + 1.0 / b
    d_r = (v_cap_mps**2 - v0_mps**2) * alpha / 2.0
    t_r = d_r / v0_mps - (v_cap_mps - v0_mps) * alpha
    w = np.sqrt(2.0 * v0_mps * t / alpha)
    below = alpha * w * (2.0 * v0_mps + w) / 2.0
    at_cap = d_r + (t - t_r) / (1.0 / v0_mps - 1.0 / v_cap_mps)
    return np.where(t <= t_r, below, at_cap)


def maneuver_fuel_g(
    integ: FuelIntegrator,
    time_s: ArrayLike,
    distance_m: ArrayLike,
    d1_m: float,
    v0_mps: float,
    v_cap_mps: float,
    a: float,
    b: float,
) -> np.ndarray:
    """Fuel (g) of gaining ``time_s`` over ``distance_m``, against driving that road at V0.

    The exact integral of SUMO's rate minus f(V0, 0)·X/V0. Where X = D1 (the follower meets its
    leader at the junction) it is the round trip of
    :func:`~platoonopt.analysis.profile_fuel.round_trip_fuel_g`, i.e. the complete ΔF1 of
    :func:`~platoonopt.analysis.increments.delta_f1_g`; beyond D1 the maneuver is the fastest one of
    :func:`maneuver_distance_m` (up at a to V̂f or the peak V0 + w, hold, down at b). The paper's printed
    ΔF1 drops c0, which here is the fuel of the time gained (c0·T for HBEFA3 trucks at constant speed).
    """
    t = np.asarray(time_s, dtype=float)
    x = np.broadcast_to(np.asarray(distance_m, dtype=float), t.shape)
    met = x <= d1_m
    out = np.empty(t.shape)
    if np.any(met):
        fuel, _ = round_trip_fuel_g(integ, d1_m / v0_mps - t[met], d1_m, v0_mps, v_cap_mps, a, b)
        out[met] = fuel
    if np.any(~met):
        out[~met] = _fastest_fuel_g(integ, x[~met], v0_mps, v_cap_mps, a, b)
    return out - integ.cruise_g(v0_mps, x / v0_mps)


def _fastest_fuel_g(
    integ: FuelIntegrator, x: np.ndarray, v0: float, vf: float, a: float, b: float
) -> np.ndarray:
    """Fuel (g) of the fastest drive over ``x`` from V0 back to V0 under the cap: up at a, hold, down at b."""
    alpha = 1.0 / a + 1.0 / b
    peak = np.minimum(np.sqrt(v0 * v0 + 2.0 * x / alpha), vf)
    hold_m = np.maximum(x - (peak**2 - v0**2) * alpha / 2.0, 0.0)
    up = (integ.antiderivative(peak, a) - integ.antiderivative(v0, a)) / a
    down = (integ.antiderivative(peak, -b) - integ.antiderivative(v0, -b)) / b
    return (up + down) / 1000.0 + integ.cruise_g(peak, hold_m / peak)


def platooned_distance_m(distance_m: ArrayLike, d1_m: float, d2_m: float) -> np.ndarray:
    """Platooned road (m) in the cruising zone: D2 minus the part of it the maneuver still uses.

    The paper credits all of D2 (ΔF2 = −η·θ·D2); a follower that closes after the junction is
    platooned only from the end of its maneuver, at D1 + D2 − X.
    """
    return np.clip(d1_m + d2_m - np.asarray(distance_m, dtype=float), 0.0, d2_m)


def settled_gap_m(k: int, v0_mps: float, r2_m: float) -> float:
    """Gap (m) at which the k-th member settles behind its predecessor at V0, as SUMO's car following
    and ``getLeader`` measure it: bumper to bumper net of the follower's minGap, the gap the ledger
    compares with r2. (:func:`platoonopt.scenario.drafting.cacc_bumper_gap_m` adds minGap.)

    The CACC follower type keeps ``tau·v`` with tau = ``CACC_GAP_FRACTION``·r2/V0 behind a CACC
    predecessor (members k >= 2), i.e. 0.9·r2; behind the platoon leader, which is not CACC, SUMO's CACC
    model falls back to ACC and keeps ``ACC_HEADWAY_S``·V0 (member 1). Not in the paper, whose
    platoon saves η at any gap; the ledger credits a member only within r2
    (:mod:`platoonopt.sumo.platoons`).
    """
    from platoonopt.scenario.demand import ACC_HEADWAY_S, CACC_GAP_FRACTION

    return ACC_HEADWAY_S * v0_mps if k == 1 else CACC_GAP_FRACTION * r2_m


def cross_share(rates_vph: Sequence[float]) -> float:
    """Probability that two consecutive trucks come from different approaches: 1 − Σ p_i², p_i each
    approach's share of the trucks (independent Poisson streams). Zero with one approach."""
    rates = np.asarray(rates_vph, dtype=float)
    total = float(rates.sum())
    return 0.0 if total <= 0.0 else float(1.0 - np.sum((rates / total) ** 2))


def merge_dip_mps(v0_mps: float, gap_s: float, a: float, b: float) -> float:
    """Speed dip (m/s) of a truck that merges ``gap_s`` behind a truck from the other approach.

    The pair reaches the junction ``gap_s`` apart (front to front), a bumper gap of
    gap_s·V0 − length − minGap; SUMO's lane changer merges only with the secure gap, about tau·V0 for
    equal speeds (Krauss, the plain truck type), so the rear truck falls back by the difference,
    Δx = tau·V0 + minGap + length − gap_s·V0, i.e. Δt = Δx/V0 of time. Losing Δt with a dip down at
    b and back up at a takes a dip of depth w = sqrt(2·V0·Δt/α), α = 1/a + 1/b (the time a triangular
    dip loses is α·w²/(2·V0)). Zero when the planned spacing already merges cleanly. Not in the paper,
    whose trucks merge without interaction.
    """
    from platoonopt.scenario.demand import TRUCK_LENGTH_M, TRUCK_MIN_GAP_M, TRUCK_TAU_S

    short_m = TRUCK_TAU_S * v0_mps + TRUCK_MIN_GAP_M + TRUCK_LENGTH_M - gap_s * v0_mps
    if short_m <= 0.0:
        return 0.0
    alpha = 1.0 / a + 1.0 / b
    return float(min(np.sqrt(2.0 * short_m / alpha), v0_mps))


def merge_dip_fuel_g(integ: FuelIntegrator, dip_mps: float, v0_mps: float, a: float, b: float) -> float:
    """Fuel (g) of a dip from V0 down at b to V0 − ``dip_mps`` and back up at a, against driving the
    same road at V0 (so the time it loses is paid at the dip's rates)."""
    if dip_mps <= 0.0:
        return 0.0
    low = v0_mps - dip_mps
    down = (integ.antiderivative(v0_mps, -b) - integ.antiderivative(low, -b)) / b
    up = (integ.antiderivative(v0_mps, a) - integ.antiderivative(low, a)) / a
    road_m = (v0_mps**2 - low**2) * (1.0 / a + 1.0 / b) / 2.0
    return float((up + down) / 1000.0 - integ.cruise_g(v0_mps, road_m / v0_mps))


def credited(k: int, v0_mps: float, r2_m: float) -> bool:
    """Whether the k-th member, once settled, is within r2 of its predecessor (earns the η credit)."""
    return settled_gap_m(k, v0_mps, r2_m) <= r2_m


# ---------------------------------------------------------------------- member cost
@dataclass(frozen=True)
class _Terms:
    time_gained_s: np.ndarray
    maneuver_m: np.ndarray
    platooned_m: np.ndarray
    maneuver_g: np.ndarray
    credit_g: np.ndarray
    time_cost_g: np.ndarray
    merge_g: float

    @property
    def cost_g(self) -> np.ndarray:
        return self.maneuver_g + self.credit_g + self.time_cost_g + self.merge_g


@dataclass(frozen=True)
class _JunctionCosts:
    """What every member cost at one junction shares, computed once: the exact integrator, the credit
    per platooned metre of a first and of a later follower, and the fuel of one merge dip."""

    integ: FuelIntegrator
    saving_first: float
    saving_later: float
    dip_g: float

    @classmethod
    def of(cls, fuel_model: FuelModel, j: ClosedLoopJunction) -> _JunctionCosts:
        integ = FuelIntegrator(fuel_model, j.v_cap_mps * 1.01 + 0.1)
        dip_mps = merge_dip_mps(j.v0_mps, j.gap_s, j.accel_mps2, j.decel_mps2)
        return cls(
            integ,
            _saving(fuel_model, j, True),
            _saving(fuel_model, j, False),
            merge_dip_fuel_g(integ, dip_mps, j.v0_mps, j.accel_mps2, j.decel_mps2),
        )


def _position(j: ClosedLoopJunction, c: _JunctionCosts, k: int) -> tuple[float, bool, float, float]:
    """What the k-th member's cost takes from k: k·gap_s, its credit, saving per metre, merge fuel."""
    saving = c.saving_first if k == 1 else c.saving_later
    # Member k dips when any of the k links ahead of it (its own included) merges two approaches.
    merge = (1.0 - (1.0 - j.cross_share) ** k) * c.dip_g
    return k * j.gap_s, credited(k, j.v0_mps, j.r2_m), saving, merge


def _terms(j: ClosedLoopJunction, c: _JunctionCosts, s: np.ndarray, position: tuple) -> _Terms:
    """Every term of a member's cost at total headways ``s`` (validated inputs); ``position`` is
    :func:`_position` of its k, or those four as arrays, one value per headway."""
    v0, vf, a, b = j.v0_mps, j.v_cap_mps, j.accel_mps2, j.decel_mps2
    k_gap_s, is_credited, saving, merge = position
    d_b = (vf**2 - v0**2) / (2.0 * b)
    x_cap = j.d1_m + j.d2_m + d_b  # released at the end of D2 at V̂f, then slows to V0
    t_cap = x_cap / v0 - shortest_time_s(x_cap, v0, vf, a, b)
    t = np.minimum(s - k_gap_s, t_cap)  # time_gained_s
    x = np.maximum(maneuver_distance_m(t, v0, vf, a, b) * (1.0 + _SLACK), j.d1_m)
    x = np.minimum(x, x_cap * (1.0 + _SLACK))
    fuel = maneuver_fuel_g(c.integ, t, x, j.d1_m, v0, vf, a, b)
    plat = platooned_distance_m(x, j.d1_m, j.d2_m) * is_credited
    return _Terms(t, x, plat, fuel, -saving * plat, -j.value_of_time_g_per_s * t, merge)


def closed_loop_member_cost_fn(fuel_model: FuelModel, junction: ClosedLoopJunction) -> MemberCost:
    """c(s, k): fuel (g) the k-th trailing member at total headway s adds by being coordinated.

    The maneuver's fuel (:func:`maneuver_fuel_g`) minus η·θ per platooned metre, minus
    ``value_of_time_g_per_s`` × the travel time it gains (:func:`time_gained_s`; 0 by default); where
    the follower meets its leader at the junction (maneuver distance D1) and is platooned over all of
    D2, at no value of time, it is exactly the complete variant's ΔTC (eq. ``Eq:final_fuel_consumption``).
    """
    shared = _JunctionCosts.of(fuel_model, junction)

    return positionwise_cost(
        lambda s, position: _terms(junction, shared, s, position).cost_g,
        lambda k: _position(junction, shared, k),
    )


def closed_loop_terms(fuel_model: FuelModel, junction: ClosedLoopJunction, s_s: ArrayLike, k: int = 1):
    """One row per headway: ``headway_s, time_gained_s, maneuver_m, platooned_m, maneuver_g, credit_g,
    time_cost_g, merge_g, cost_g`` for the k-th member (a ``pandas.DataFrame``); the split behind
    :func:`closed_loop_cost_g`."""
    import pandas as pd

    s = np.atleast_1d(np.asarray(s_s, dtype=float))
    shared = _JunctionCosts.of(fuel_model, junction)
    t = _terms(junction, shared, s, _position(junction, shared, k))
    return pd.DataFrame(
        {
            "headway_s": s,
            "time_gained_s": t.time_gained_s,
            "maneuver_m": t.maneuver_m,
            "platooned_m": t.platooned_m,
            "maneuver_g": t.maneuver_g,
            "credit_g": t.credit_g,
            "time_cost_g": t.time_cost_g,
            "merge_g": np.full(s.shape, t.merge_g),
            "cost_g": t.cost_g,
        }
    )


def _saving(fuel_model: FuelModel, junction: ClosedLoopJunction, first_follower: bool) -> float:
    """Credit per platooned metre (g/m, or Wh/m): η·θ for fuel, the drafting saving for the electric truck."""
    return fuel_model.platoon_saving_per_m(junction.v0_mps, junction.eta, first_follower)


def closed_loop_cost_g(threshold_s: float, fuel_model: FuelModel, junction: ClosedLoopJunction) -> float:
    """Expected fuel (g) per truck that threshold r adds at the junction (negative: it saves).

    Poisson arrivals at ``junction.arrival_rate_vph``, chains of at most ``max_platoon_size``
    (:func:`~platoonopt.analysis.arrivals.expected_cost_per_vehicle_g`, which extends the paper's
    single pair), each member costing :func:`closed_loop_member_cost_fn`.
    """
    r = check_range("threshold_s", threshold_s, 0.0, BOUNDS["threshold_s"].hi)
    cost = closed_loop_member_cost_fn(fuel_model, junction)
    lam = junction.arrival_rate_vph / 3600.0
    return expected_cost_per_vehicle_g(r, lam, cost, junction.max_platoon_size, junction.t0_s)


# ---------------------------------------------------------------------- optimal threshold
@dataclass(frozen=True)
class ClosedLoopThreshold:
    """The threshold r in [0, :data:`SEARCH_MAX_S`] that minimizes the closed-loop expected fuel.

    ``case`` is ``"never"`` (r = 0), ``"always"`` (r >= D1/V0: every truck joins the one before it)
    or ``"interior"``. ``expected_cost_g_per_vehicle`` is the fuel per truck it adds (negative: saves).
    """

    optimal_threshold_s: float
    case: str
    expected_cost_g_per_vehicle: float
    junction: ClosedLoopJunction
    emission_class: str

    def as_dict(self) -> dict[str, object]:
        """JSON-ready mapping: the result, the emission class and every junction input."""
        return {
            "optimal_threshold_s": self.optimal_threshold_s,
            "case": self.case,
            "expected_cost_g_per_vehicle": self.expected_cost_g_per_vehicle,
            "t0_s": self.junction.t0_s,
            "emission_class": self.emission_class,
            **self.junction.as_dict(),
        }


def closed_loop_threshold(fuel_model: FuelModel, junction: ClosedLoopJunction) -> ClosedLoopThreshold:
    """Minimize :func:`closed_loop_cost_g` over r in [0, :data:`SEARCH_MAX_S`] (81-point scan, then
    golden section; ties to the smaller r). Beyond D1/V0 the cost no longer changes, so an optimum
    there is reported as D1/V0 (``"always"``)."""
    cost = closed_loop_member_cost_fn(fuel_model, junction)
    t0 = junction.t0_s
    expected = expected_cost_fn(junction.arrival_rate_vph / 3600.0, cost, junction.max_platoon_size, t0)
    r, value = minimize_on_interval(expected, SEARCH_MAX_S, candidates=(t0,))
    if value >= 0.0:
        r, value, case = 0.0, 0.0, "never"
    elif r >= t0:
        r, case = t0, "always"
    else:
        case = "interior"
    return ClosedLoopThreshold(
        optimal_threshold_s=float(r),
        case=case,
        expected_cost_g_per_vehicle=float(value),
        junction=junction,
        emission_class=fuel_model.emission_class,
    )
