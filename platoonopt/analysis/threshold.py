"""The optimal headway threshold of the paper's rule, for one pair and for Poisson arrivals.

Built on the fuel increments of :mod:`platoonopt.analysis.increments` (V_f, h_max, ΔF1 in the ``paper`` and
``complete`` variants, ΔF2, ΔTC), which this module re-exports, so that ``platoonopt.analysis.threshold`` is
the one place to import the analytic model from. The break-even r* is where the pair's ΔTC (paper eq.
``Eq:final_fuel_consumption``) changes sign; the Poisson mode extends the paper: CAVs arrive at rate
λ, headways below r chain into longer platoons (:mod:`platoonopt.analysis.arrivals`), and r minimizes the
expected fuel per vehicle. Results are in grams; see :mod:`platoonopt.analysis.increments` for units.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields
from types import MappingProxyType
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from platoonopt.analysis.arrivals import expected_cost_per_vehicle_g, minimize_on_interval, shared_scan_cost
from platoonopt.analysis.increments import (
    VARIANTS,
    Variant,
    _check_variant,
    _headways,
    catch_up_speed_mps,
    checked_inputs,
    delta_f1_g,
    delta_f2_g,
    delta_tc_g,
    feasible_headway_s,
    max_headway_s,
    member_cost_fn,
)
from platoonopt.analysis.profile import CatchUpProfile, catch_up_profile
from platoonopt.errors import ConfigError, check_range
from platoonopt.params import BOUNDS, RunParams

if TYPE_CHECKING:
    import pandas as pd

    from platoonopt.fuel import FuelModel

__all__ = [
    "MAX_ARRIVAL_RATE_VPH",
    "THRESHOLD_RESOLUTION_S",
    "VARIANTS",
    "CatchUpProfile",
    "ThresholdResult",
    "Variant",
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

_DEFAULTS = RunParams()
MAX_ARRIVAL_RATE_VPH = 36000.0
"""Largest arrival rate of the Poisson mode (CAVs per hour over both approaches: one every 0.1 s)."""
THRESHOLD_RESOLUTION_S = 1e-9
"""Thresholds are resolved to this (s): a smaller optimum is reported as r = 0 ("never"). Below it the
saving is beyond what doubles can compare in the Poisson mode, and no controller can tell it from 0."""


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
    scan_memo: dict | None = None,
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
    Calls at several rates for the same pair model may share one ``scan_memo`` (a dict, e.g. one
    per comparison): their 81-point scans evaluate the same headways, which are then priced once.
    """
    p = _validated(
        fuel_model,
        d1_m,
        d2_m,
        v0_mps,
        v_cap_mps,
        eta,
        variant,
        accel_mps2,
        decel_mps2,
        gap_s,
        arrival_rate_vph,
        max_platoon_size,
    )
    d1_m, d2_m, v0_mps, v_cap_mps, eta, accel_mps2, decel_mps2, gap_s, arrival_rate_vph, max_platoon_size = (
        p[k] for k in _NUMERIC_INPUTS
    )
    hf = max(
        feasible_headway_s(
            d1_m,
            v0_mps,
            v_cap_mps,
            variant=variant,
            accel_mps2=accel_mps2,
            decel_mps2=decel_mps2,
            gap_s=gap_s,
        ),
        0.0,
    )
    tc = member_cost_fn(
        fuel_model,
        d1_m,
        d2_m,
        v0_mps,
        v_cap_mps,
        eta,
        variant=variant,
        accel_mps2=accel_mps2,
        decel_mps2=decel_mps2,
        gap_s=gap_s,
    )
    r_star = _resolved(_break_even(lambda h: tc(h, 1), hf))
    f2 = delta_f2_g(fuel_model, d2_m, v0_mps, eta)
    r_opt, cost = r_star, None
    if arrival_rate_vph is not None:
        lam = arrival_rate_vph / 3600.0
        pair = (fuel_model, variant, d1_m, d2_m, v0_mps, v_cap_mps, eta, accel_mps2, decel_mps2, gap_s)
        shared = shared_scan_cost(pair, tc, scan_memo)  # rates of one pair model share their scans
        r_opt, cost = minimize_on_interval(
            lambda r: expected_cost_per_vehicle_g(r, lam, shared, max_platoon_size, d1_m / v0_mps),
            hf,
            candidates=(r_star,),
        )
        if _resolved(r_opt) == 0.0:
            r_opt, cost = 0.0, 0.0  # no threshold at all: nothing changes
    return ThresholdResult(
        optimal_threshold_s=r_opt,
        case=_case(r_opt, hf),
        break_even_s=r_star,
        break_even_case=_case(r_star, hf),
        h_max_s=max_headway_s(d1_m, v0_mps, v_cap_mps),
        feasible_headway_s=hf,
        variant=variant,
        delta_f2_g=f2,
        delta_tc_at_zero_g=float(tc(np.zeros(1), 1)[0]),
        arrival_rate_vph=arrival_rate_vph,
        expected_cost_g_per_vehicle=cost,
        inputs=p,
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
    p = _validated(
        fuel_model,
        d1_m,
        d2_m,
        v0_mps,
        v_cap_mps,
        eta,
        variant,
        accel_mps2,
        decel_mps2,
        gap_s,
        arrival_rate_vph,
        max_platoon_size,
    )
    d1_m, d2_m, v0_mps, v_cap_mps, eta, accel_mps2, decel_mps2, gap_s, arrival_rate_vph, max_platoon_size = (
        p[k] for k in _NUMERIC_INPUTS
    )
    if arrival_rate_vph is None:
        raise ConfigError("arrival_rate_vph", "the expected cost needs an arrival rate in (0, 36000] CAV/h")
    r = check_range("threshold_s", threshold_s, 0.0, BOUNDS["threshold_s"].hi)
    tc = member_cost_fn(
        fuel_model,
        d1_m,
        d2_m,
        v0_mps,
        v_cap_mps,
        eta,
        variant=variant,
        accel_mps2=accel_mps2,
        decel_mps2=decel_mps2,
        gap_s=gap_s,
    )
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
    return pd.DataFrame(
        {
            "headway_s": h,
            "catch_up_speed_mps": catch_up_speed_mps(h, d1_m, v0_mps),
            "meets": h <= feasible_headway_s(d1_m, v0_mps, v_cap_mps, **kw) + 1e-12,
            "delta_f1_g": f1,
            "delta_f2_g": tc - f1,
            "delta_tc_g": tc,
        }
    )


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
_NUMERIC_INPUTS = (
    "d1_m",
    "d2_m",
    "v0_mps",
    "v_cap_mps",
    "eta",
    "accel_mps2",
    "decel_mps2",
    "gap_s",
    "arrival_rate_vph",
    "max_platoon_size",
)


def _validated(
    fuel_model: FuelModel,
    d1_m: float,
    d2_m: float,
    v0_mps: float,
    v_cap_mps: float,
    eta: float,
    variant: str,
    accel_mps2: float,
    decel_mps2: float,
    gap_s: float,
    arrival_rate_vph: float | None,
    max_platoon_size: int,
) -> dict[str, object]:
    """Check every input against its range (the ranges of :class:`RunParams`); return them as a mapping."""
    _check_variant(variant)
    values: dict[str, object] = dict(
        checked_inputs(
            d1_m=d1_m,
            d2_m=d2_m,
            v0_mps=v0_mps,
            v_cap_mps=v_cap_mps,
            eta=eta,
            accel_mps2=accel_mps2,
            decel_mps2=decel_mps2,
            gap_s=gap_s,
        )
    )
    if arrival_rate_vph is not None:
        arrival_rate_vph = check_range(
            "arrival_rate_vph", arrival_rate_vph, 0.0, MAX_ARRIVAL_RATE_VPH, lo_open=True
        )
    size = check_range("max_platoon_size", max_platoon_size, 2, BOUNDS["max_platoon_size"].hi)
    if size != int(size):
        raise ConfigError("max_platoon_size", f"expected an integer, got {max_platoon_size!r}")
    return {
        "emission_class": fuel_model.emission_class,
        **values,
        "variant": variant,
        "arrival_rate_vph": arrival_rate_vph,
        "max_platoon_size": int(size),
    }
