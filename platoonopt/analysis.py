"""The paper's analytic fuel trade-off of coordinating a follower, and the optimal headway threshold.

Notation (paper, sections "Upper Level Coordination" and "Minimizing Fuel Consumption"): a leader
passes a detector D1 upstream of a junction, a follower passes one (on either branch) h seconds
later. Coordinating costs ΔF1 in the coordination zone (the follower speeds up to meet the leader at
the junction) and saves ΔF2 = −η·θ·D2 while it cruises D2 behind the leader; ΔTC = ΔF1 + ΔF2.

Units: the paper calls the fuel rate mL/s, but the polynomial it uses (eq. ``Eq.fuel_rate``) is
SUMO's HBEFA3 polynomial whose coefficients are in g/h. Every result here is in grams: a rate of
P g/h held for s seconds is P·s/3600 g. All functions are vectorized over headways ``h_s``.

Two variants of ΔF1: ``"paper"`` is the printed equation; ``"complete"`` integrates SUMO's full rate
over the profile the controller really drives (:func:`platoonopt.profile.catch_up_profile`).
Outside the catch-up range both follow the paper's rule: a follower that cannot meet the leader under
the cap V̂f chases at V̂f through the zone and forms no platoon (ΔF2 = 0); a leader already past the
junction (h >= D1/V0) changes nothing (ΔF1 = ΔF2 = 0).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields
from types import MappingProxyType
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import ArrayLike

from platoonopt.arrivals import expected_cost_per_vehicle_g, minimize_on_interval
from platoonopt.errors import ConfigError, check_range
from platoonopt.params import BOUNDS, RunParams
from platoonopt.profile import (
    CatchUpProfile,
    FuelIntegrator,
    catch_up_profile,
    round_trip_fuel_g,
    shortest_time_s,
)

if TYPE_CHECKING:
    import pandas as pd

    from platoonopt.fuel import FuelModel

__all__ = [
    "CatchUpProfile",
    "ThresholdResult",
    "catch_up_profile",
    "catch_up_speed_mps",
    "delta_f1_g",
    "delta_f2_g",
    "delta_tc_g",
    "expected_cost_g",
    "feasible_headway_s",
    "max_headway_s",
    "optimal_threshold",
    "threshold_table",
]

Variant = Literal["paper", "complete"]
VARIANTS: tuple[str, ...] = ("paper", "complete")
_DEFAULTS = RunParams()
MAX_ARRIVAL_RATE_VPH = 36000.0
THRESHOLD_RESOLUTION_S = 1e-9
"""Thresholds are resolved to this (s): a smaller optimum is reported as r = 0 ("never"). Below it the
saving is beyond what doubles can compare in the Poisson mode, and no controller can tell it from 0."""


# ---------------------------------------------------------------------- kinematics
def catch_up_speed_mps(h_s: ArrayLike, d1_m: float, v0_mps: float) -> np.ndarray:
    """The follower's average speed V_f = D1 / (D1/V0 − h) (paper, "Upper Level Coordination").

    Infinite at and beyond h = D1/V0 (the leader is already at the junction).
    """
    h = _headways(h_s)
    t0 = d1_m / v0_mps
    with np.errstate(divide="ignore"):
        return _out(np.where(h < t0, d1_m / np.maximum(t0 - h, 0.0), np.inf), h_s)


def max_headway_s(d1_m: float, v0_mps: float, v_cap_mps: float) -> float:
    """h_max = D1/V0 − D1/V̂f: the largest headway V_f <= V̂f (eq. ``Eq.speed_limit``) can still meet."""
    _check_speeds(v0_mps, v_cap_mps)
    return d1_m / v0_mps - d1_m / v_cap_mps


def feasible_headway_s(
    d1_m: float,
    v0_mps: float,
    v_cap_mps: float,
    *,
    variant: Variant = "complete",
    accel_mps2: float = _DEFAULTS.accel_mps2,
    decel_mps2: float = _DEFAULTS.decel_mps2,
    gap_s: float = 0.0,
) -> float:
    """Largest headway the variant's follower can still meet (arriving ``gap_s`` after the leader).

    ``paper``: h_max. ``complete`` departs from the paper because the follower must also accelerate
    and slow down: D1/V0 + gap − T_min, with T_min the shortest time from V0 back to V0 over D1 under
    the cap at ``accel_mps2``/``decel_mps2``; never beyond D1/V0, where the leader is past.
    """
    _check_variant(variant)
    if variant == "paper":
        return max_headway_s(d1_m, v0_mps, v_cap_mps)
    _check_speeds(v0_mps, v_cap_mps)
    t_min = shortest_time_s(d1_m, v0_mps, v_cap_mps, accel_mps2, decel_mps2)
    return min(d1_m / v0_mps + gap_s - t_min, d1_m / v0_mps)


# ---------------------------------------------------------------------- fuel increments
def delta_f1_g(
    h_s: ArrayLike,
    fuel_model: FuelModel,
    d1_m: float,
    v0_mps: float,
    v_cap_mps: float,
    *,
    variant: Variant = "complete",
    accel_mps2: float = _DEFAULTS.accel_mps2,
    decel_mps2: float = _DEFAULTS.decel_mps2,
    gap_s: float = 0.0,
) -> np.ndarray:
    """ΔF1 (g): the follower's extra fuel in the coordination zone against driving it at V0.

    ``paper`` is the printed equation of "Minimizing Fuel Consumption":
    ΔF1 = s_f·(c3·V_f + c4·V_f² + c5·V_f³) − s_0·(c3·V0 + c4·V0² + c5·V0³), s_f = D1/V_f, s_0 = D1/V0,
    with c0 and the acceleration terms dropped, converted from g/h·s to g; ``gap_s`` is not part of it.
    Beyond h_max, V_f is the cap V̂f (chase; paper eq. ``Eq.speed_limit``).

    ``complete`` departs from the printed equation on purpose: it is the exact integral of SUMO's full
    rate (c0 kept: arriving earlier shortens the time on the road; acceleration terms, clamp and
    coasting cut kept) over :func:`catch_up_profile` — speed up at ``accel_mps2`` from V0, cruise, slow
    down at ``decel_mps2`` to V0 exactly at the junction, arriving at D1/V0 − h + ``gap_s`` — minus the
    uncoordinated f(V0, 0)·D1/V0. Beyond the feasible headway the follower speeds up to V̂f and holds
    it to the junction. Both variants are 0 for h >= D1/V0 (leader past: nothing changes).
    """
    h = _headways(h_s)
    gap = np.full_like(h, gap_s)
    f1, _ = _pair_g(h, gap, fuel_model, d1_m, v0_mps, v_cap_mps, variant, accel_mps2, decel_mps2)
    return _out(np.where(h >= d1_m / v0_mps, 0.0, f1), h_s)


def delta_f2_g(fuel_model: FuelModel, d2_m: float, v0_mps: float, eta: float) -> float:
    """ΔF2 = −η·θ·D2 (g), θ = f(V0, 0)/V0 in g/m (paper, "Minimizing Fuel Consumption").

    The paper calls θ a fuel efficiency in L/km; here it is fuel per metre at V0 with SUMO's full rate
    (c0 included), so that η·θ·D2 is the fuel a trailing truck saves over D2. Same in both variants.
    """
    check_range("eta", eta, 0.0, 1.0, hi_open=True)
    check_range("d2_m", d2_m, 0.0, None, lo_open=True)
    return -eta * fuel_model.theta_g_per_m(v0_mps) * d2_m


def delta_tc_g(
    h_s: ArrayLike,
    fuel_model: FuelModel,
    d1_m: float,
    d2_m: float,
    v0_mps: float,
    v_cap_mps: float,
    eta: float,
    *,
    variant: Variant = "complete",
    accel_mps2: float = _DEFAULTS.accel_mps2,
    decel_mps2: float = _DEFAULTS.decel_mps2,
    gap_s: float = 0.0,
) -> np.ndarray:
    """ΔTC = ΔF1 + ΔF2 (g), paper eq. ``Eq:final_fuel_consumption``; ΔF2 only where a platoon forms.

    A platoon forms for headways up to :func:`feasible_headway_s`; beyond it the follower chases
    without meeting the leader (ΔF2 = 0) and for h >= D1/V0 nothing changes (ΔTC = 0).
    """
    h = _headways(h_s)
    f1, meets = _pair_g(h, np.full_like(h, gap_s), fuel_model, d1_m, v0_mps, v_cap_mps, variant, accel_mps2,
                        decel_mps2)
    tc = f1 + np.where(meets, delta_f2_g(fuel_model, d2_m, v0_mps, eta), 0.0)
    return _out(np.where(h >= d1_m / v0_mps, 0.0, tc), h_s)


def _pair_g(
    h: np.ndarray,
    gap: np.ndarray,
    fuel_model: FuelModel,
    d1_m: float,
    v0_mps: float,
    v_cap_mps: float,
    variant: str,
    a: float,
    b: float,
    integ: FuelIntegrator | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """``(ΔF1_g, meets)`` for followers ``h`` behind the (platoon) leader, without the leader-past rule.

    ``meets`` says whether the follower reaches the junction on time (a platoon forms). A follower
    whose target time has passed (h >= D1/V0 + gap) chases at V̂f.
    """
    _check_variant(variant)
    check_range("d1_m", d1_m, 0.0, None, lo_open=True)
    if variant == "paper":
        _check_speeds(v0_mps, v_cap_mps)
        v_f = catch_up_speed_mps(h, d1_m, v0_mps)
        meets = v_f <= v_cap_mps * (1 + 1e-12)
        return _paper_f1_g(fuel_model, np.minimum(v_f, v_cap_mps), d1_m, v0_mps), meets
    integ = integ if integ is not None else _integrator(fuel_model, v0_mps, v_cap_mps)
    return _complete_f1_g(integ, h, gap, d1_m, v0_mps, v_cap_mps, a, b)


def _paper_f1_g(fuel_model: FuelModel, v_f: np.ndarray, d1_m: float, v0_mps: float) -> np.ndarray:
    """The printed ΔF1 with s = D1/V: the c3 terms cancel (s·c3·V = c3·D1 for both), which is computed
    exactly here as D1·(c4·(V_f − V0) + c5·(V_f² − V0²)) / 3600 g, free of cancellation error."""
    return d1_m * (fuel_model.c4 * (v_f - v0_mps) + fuel_model.c5 * (v_f**2 - v0_mps**2)) / 3600.0


def _integrator(fuel_model: FuelModel, v0_mps: float, v_cap_mps: float) -> FuelIntegrator:
    _check_speeds(v0_mps, v_cap_mps)
    return FuelIntegrator(fuel_model, max(v0_mps, v_cap_mps) * 1.01 + 0.1)


def _complete_f1_g(
    integ: FuelIntegrator,
    h: np.ndarray,
    gap: np.ndarray,
    d1_m: float,
    v0_mps: float,
    v_cap_mps: float,
    a: float,
    b: float,
) -> tuple[np.ndarray, np.ndarray]:
    """``(ΔF1_g, meets)`` of the ``complete`` variant: profile fuel minus f(V0, 0)·D1/V0."""
    time_s = d1_m / v0_mps - h + gap
    fuel, meets = round_trip_fuel_g(integ, time_s, d1_m, v0_mps, v_cap_mps, a, b)
    return fuel - float(integ.cruise_g(v0_mps, d1_m / v0_mps)), meets


# ---------------------------------------------------------------------- optimal threshold
@dataclass(frozen=True)
class ThresholdResult:
    """The headway threshold r that minimizes fuel, and how it was found.

    ``break_even_s`` is r* where ΔTC changes sign (the threshold of a single leader-follower pair);
    ``optimal_threshold_s`` equals it unless an arrival rate was given, in which case it minimizes the
    expected ΔTC per vehicle under Poisson arrivals (:func:`expected_cost_g`). ``case`` (and
    ``break_even_case``) is ``"interior"``, ``"never"`` (r = 0: coordinating never pays) or
    ``"always"`` (r = ``feasible_headway_s``: it pays for every headway that can still meet); an r
    below :data:`THRESHOLD_RESOLUTION_S` is reported as 0.
    ``h_max_s`` is the paper's D1/V0 − D1/V̂f; ``feasible_headway_s`` the variant's own limit, to
    which r is clipped. ``inputs`` holds every input used.
    """

    optimal_threshold_s: float
    case: str
    break_even_s: float
    break_even_case: str
    h_max_s: float
    feasible_headway_s: float
    variant: str
    delta_f2_g: float
    delta_tc_at_zero_g: float
    arrival_rate_vph: float | None = None
    expected_cost_g_per_vehicle: float | None = None
    inputs: Mapping[str, object] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "inputs", MappingProxyType(dict(self.inputs)))

    def as_dict(self) -> dict[str, object]:
        """JSON-ready mapping of every field, inputs flattened into the top level."""
        out = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "inputs"}
        return {**out, **dict(self.inputs)}


def optimal_threshold(
    fuel_model: FuelModel,
    d1_m: float,
    d2_m: float,
    v0_mps: float = _DEFAULTS.v0_mps,
    v_cap_mps: float = _DEFAULTS.v_cap_mps,
    eta: float = _DEFAULTS.eta,
    variant: Variant = "complete",
    accel_mps2: float = _DEFAULTS.accel_mps2,
    decel_mps2: float = _DEFAULTS.decel_mps2,
    arrival_rate_vph: float | None = None,
    *,
    gap_s: float = 0.0,
    max_platoon_size: int = _DEFAULTS.max_platoon_size,
) -> ThresholdResult:
    """The threshold r of the paper's rule "coordinate when t_f − t_l < r" that minimizes fuel.

    Break-even: ΔTC (eq. ``Eq:final_fuel_consumption``) is sampled on 2001 headways in
    [0, feasible_headway_s]; every change of sign from saving to cost is refined by bisection, and the
    root kept is the one minimizing ∫_0^r ΔTC dh — the fuel of a threshold r when arrivals are rare,
    so r* is also the λ → 0 limit of the Poisson mode. No saving anywhere gives r* = 0 ("never"); a
    saving up to the feasible limit gives r* = that limit ("always"); ties go to the smaller r.

    With ``arrival_rate_vph`` (CAVs per hour over both approaches of the junction) the threshold
    minimizes :func:`expected_cost_g` on the same interval (81-point scan, then golden section, with
    r* itself as one more candidate: it is the optimum's λ → 0 limit, however small it is).
    """
    p = _validated(fuel_model, d1_m, d2_m, v0_mps, v_cap_mps, eta, variant, accel_mps2, decel_mps2, gap_s,
                   arrival_rate_vph, max_platoon_size)
    hf = max(feasible_headway_s(d1_m, v0_mps, v_cap_mps, variant=variant, accel_mps2=accel_mps2,
                                decel_mps2=decel_mps2, gap_s=gap_s), 0.0)
    tc = _pair_cost(fuel_model, d1_m, d2_m, v0_mps, v_cap_mps, eta, variant, accel_mps2, decel_mps2, gap_s)
    r_star = _resolved(_break_even(lambda h: tc(h, 1), hf))
    f2 = delta_f2_g(fuel_model, d2_m, v0_mps, eta)
    r_opt, cost = r_star, None
    if arrival_rate_vph is not None:
        lam = arrival_rate_vph / 3600.0
        r_opt, cost = minimize_on_interval(
            lambda r: expected_cost_per_vehicle_g(r, lam, tc, max_platoon_size, d1_m / v0_mps), hf,
            candidates=(r_star,))
        if _resolved(r_opt) == 0.0:
            r_opt, cost = 0.0, 0.0  # no threshold at all: nothing changes
    return ThresholdResult(
        optimal_threshold_s=r_opt, case=_case(r_opt, hf),
        break_even_s=r_star, break_even_case=_case(r_star, hf),
        h_max_s=max_headway_s(d1_m, v0_mps, v_cap_mps), feasible_headway_s=hf, variant=variant,
        delta_f2_g=f2, delta_tc_at_zero_g=float(tc(np.zeros(1), 1)[0]), arrival_rate_vph=arrival_rate_vph,
        expected_cost_g_per_vehicle=cost, inputs=p,
    )


def expected_cost_g(
    threshold_s: float,
    fuel_model: FuelModel,
    d1_m: float,
    d2_m: float,
    v0_mps: float,
    v_cap_mps: float,
    eta: float,
    arrival_rate_vph: float,
    *,
    variant: Variant = "complete",
    accel_mps2: float = _DEFAULTS.accel_mps2,
    decel_mps2: float = _DEFAULTS.decel_mps2,
    gap_s: float = 0.0,
    max_platoon_size: int = _DEFAULTS.max_platoon_size,
    points_per_window: int = 200,
) -> float:
    """Expected ΔTC per vehicle (g) of threshold r under Poisson arrivals; extends the paper.

    The paper analyses one pair. Here CAVs reach the junction's detectors as a Poisson process of
    rate λ, so headways are i.i.d. Exp(λ). A headway below r (and below D1/V0) appends the vehicle to
    the current platoon, up to ``max_platoon_size``; the k-th trailing member targets the platoon
    leader's arrival plus k·``gap_s``, so its cost is the pair ΔTC at the sum S_k of the headways back
    to the leader (ΔF2 only if it meets on time). Platoons form a renewal process, so the cost per
    vehicle is E[Σ_k c(S_k, k)] / E[platoon size], with
    E[Σ_k c] = Σ_k ∫ c(s, k)·λ^k·e^(−λs)·g_k(s) ds, g_k the (k−1)-dimensional volume of
    {h ∈ [0, r)^k : Σh = s}. The g_k are built by repeated windowed integration on a grid of
    ``points_per_window`` steps per r and the integrals by the trapezoid rule: deterministic, with
    error O(1/points²) except at the jump where members stop meeting (O(1/points)).
    """
    _validated(fuel_model, d1_m, d2_m, v0_mps, v_cap_mps, eta, variant, accel_mps2, decel_mps2, gap_s,
               arrival_rate_vph, max_platoon_size)
    r = check_range("threshold_s", threshold_s, 0.0, BOUNDS["threshold_s"].hi)
    tc = _pair_cost(fuel_model, d1_m, d2_m, v0_mps, v_cap_mps, eta, variant, accel_mps2, decel_mps2, gap_s)
    lam = arrival_rate_vph / 3600.0
    return expected_cost_per_vehicle_g(r, lam, tc, max_platoon_size, d1_m / v0_mps, points_per_window)


def threshold_table(
    h_s: ArrayLike,
    fuel_model: FuelModel,
    d1_m: float,
    d2_m: float,
    v0_mps: float,
    v_cap_mps: float,
    eta: float,
    *,
    variant: Variant = "complete",
    accel_mps2: float = _DEFAULTS.accel_mps2,
    decel_mps2: float = _DEFAULTS.decel_mps2,
    gap_s: float = 0.0,
) -> pd.DataFrame:
    """One row per headway: ``headway_s, catch_up_speed_mps, meets, delta_f1_g, delta_f2_g, delta_tc_g``."""
    import pandas as pd

    h = _headways(h_s).ravel()
    kw = dict(variant=variant, accel_mps2=accel_mps2, decel_mps2=decel_mps2, gap_s=gap_s)
    f1 = delta_f1_g(h, fuel_model, d1_m, v0_mps, v_cap_mps, **kw)
    tc = delta_tc_g(h, fuel_model, d1_m, d2_m, v0_mps, v_cap_mps, eta, **kw)
    return pd.DataFrame({
        "headway_s": h,
        "catch_up_speed_mps": catch_up_speed_mps(h, d1_m, v0_mps),
        "meets": h <= feasible_headway_s(d1_m, v0_mps, v_cap_mps, **kw) + 1e-12,
        "delta_f1_g": f1,
        "delta_f2_g": tc - f1,
        "delta_tc_g": tc,
    })


CostFn = Callable[[np.ndarray, int], np.ndarray]


def _pair_cost(fuel_model: FuelModel, d1_m: float, d2_m: float, v0_mps: float, v_cap_mps: float, eta: float,
               variant: str, a: float, b: float, gap_s: float) -> CostFn:
    """c(s, k): ΔTC (g) of the k-th trailing member at total headway s behind its platoon leader."""
    integ = _integrator(fuel_model, v0_mps, v_cap_mps)
    f2 = delta_f2_g(fuel_model, d2_m, v0_mps, eta)

    def cost(s: np.ndarray, k: int) -> np.ndarray:
        s = np.asarray(s, dtype=float)
        f1, meets = _pair_g(s, np.full_like(s, k * gap_s), fuel_model, d1_m, v0_mps, v_cap_mps, variant, a, b,
                            integ)
        return f1 + np.where(meets, f2, 0.0)

    return cost


def _break_even(tc: Callable[[np.ndarray], np.ndarray], hf: float) -> float:
    """The candidate r (0, a saving-to-cost root of ``tc``, or ``hf``) minimizing ∫_0^r tc dh.

    r = 0 is a candidate only when tc(0) >= 0: with tc(0) < 0 the first root (or ``hf``) is strictly
    better however small the saving, so a tiny interior r* is never reported as "never". Among the
    other candidates, values equal up to rounding go to the smaller r.
    """
    if hf <= 0:
        return 0.0
    h = np.linspace(0.0, hf * (1 - 1e-12), 2001)
    y = tc(h)
    phi = np.concatenate([[0.0], np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(h))])
    candidates: list[tuple[float, float]] = [] if y[0] < 0 else [(0.0, 0.0)]
    for i in np.flatnonzero((y[:-1] < 0) & (y[1:] >= 0)):
        root = _bisect_sign_change(tc, float(h[i]), float(h[i + 1]))
        candidates.append((float(root), float(phi[i] + 0.5 * y[i] * (root - h[i]))))
    if y[-1] < 0:
        candidates.append((hf, float(phi[-1])))
    scale = 1e-12 * max(float(np.max(np.abs(phi))), 1e-300)
    best_r, best_phi = candidates[0]
    for r, value in candidates[1:]:
        if value < best_phi - scale:
            best_r, best_phi = r, value
    return float(best_r)


def _bisect_sign_change(tc: Callable[[np.ndarray], np.ndarray], lo: float, hi: float) -> float:
    """The point where ``tc`` turns from < 0 (at ``lo``) to >= 0 (at ``hi``), to float resolution.

    Bisection runs until the midpoint is no longer strictly between the ends, so a root near 0 is
    found to relative (not absolute) precision.
    """
    for _ in range(2200):  # enough to exhaust the doubles between any two finite endpoints
        mid = 0.5 * (lo + hi)
        if not lo < mid < hi:
            break
        lo, hi = (mid, hi) if tc(np.array([mid]))[0] < 0 else (lo, mid)
    return 0.5 * (lo + hi)


def _resolved(r: float) -> float:
    return 0.0 if r < THRESHOLD_RESOLUTION_S else r


def _case(r: float, hf: float) -> str:
    if r <= 0.0:
        return "never"
    return "always" if r >= hf else "interior"


# ---------------------------------------------------------------------- validation
def _validated(fuel_model: FuelModel, d1_m: float, d2_m: float, v0_mps: float, v_cap_mps: float, eta: float,
               variant: str, accel_mps2: float, decel_mps2: float, gap_s: float,
               arrival_rate_vph: float | None, max_platoon_size: int) -> dict[str, object]:
    """Check every input against its range (the ranges of :class:`RunParams`); return them as a mapping."""
    values = dict(d1_m=d1_m, d2_m=d2_m, v0_mps=v0_mps, v_cap_mps=v_cap_mps, eta=eta, accel_mps2=accel_mps2,
                  decel_mps2=decel_mps2)
    for name, value in values.items():
        bound = BOUNDS[name]
        values[name] = check_range(name, value, bound.lo, bound.hi, lo_open=bound.lo_open,
                                   hi_open=bound.hi_open)
    _check_speeds(v0_mps, v_cap_mps)
    _check_variant(variant)
    values["gap_s"] = check_range("gap_s", gap_s, BOUNDS["platoon_gap_s"].lo, BOUNDS["platoon_gap_s"].hi)
    if arrival_rate_vph is not None:
        values["arrival_rate_vph"] = check_range(
            "arrival_rate_vph", arrival_rate_vph, 0.0, MAX_ARRIVAL_RATE_VPH, lo_open=True)
    size = check_range("max_platoon_size", max_platoon_size, 2, BOUNDS["max_platoon_size"].hi)
    if size != int(size):
        raise ConfigError("max_platoon_size", f"expected an integer, got {max_platoon_size!r}")
    return {"emission_class": fuel_model.emission_class, **values, "variant": variant,
            "arrival_rate_vph": arrival_rate_vph, "max_platoon_size": int(size)}


def _check_speeds(v0_mps: float, v_cap_mps: float) -> None:
    check_range("v0_mps", v0_mps, 0.0, None, lo_open=True)
    if not v_cap_mps > v0_mps:
        raise ConfigError("v_cap_mps", f"must exceed v0_mps ({v0_mps:g}), got {v_cap_mps:g}")


def _check_variant(variant: str) -> None:
    if variant not in VARIANTS:
        raise ConfigError("variant", f"{variant!r} is not one of {', '.join(VARIANTS)}")


def _headways(h_s: ArrayLike) -> np.ndarray:
    h = np.asarray(h_s, dtype=float)
    if not np.all(np.isfinite(h)) or np.any(h < 0):
        raise ConfigError("h_s", "headways must be finite and lie in [0, inf) s")
    return h


def _out(values: np.ndarray, like: ArrayLike) -> np.ndarray:
    """Return a float for scalar input, an array otherwise."""
    return float(values) if np.ndim(like) == 0 else np.asarray(values, dtype=float)
