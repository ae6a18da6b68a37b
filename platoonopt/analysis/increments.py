"""The paper's fuel increments of coordinating one follower: V_f, h_max, ΔF1, ΔF2 and ΔTC.

Notation (paper, sections "Upper Level Coordination" and "Minimizing Fuel Consumption"): a leader
passes a detector D1 upstream of a junction, a follower passes one (on either branch) h seconds
later. Coordinating costs ΔF1 in the coordination zone (the follower speeds up to meet the leader at
the junction) and saves ΔF2 = −η·θ·D2 while it cruises D2 behind the leader; ΔTC = ΔF1 + ΔF2.

Units: the paper calls the fuel rate mL/s, but the polynomial it uses (eq. ``Eq.fuel_rate``) is
SUMO's HBEFA3 polynomial whose coefficients are in g/h. Every result here is in grams: a rate of
P g/h held for s seconds is P·s/3600 g. All functions are vectorized over headways ``h_s``.

Two variants of ΔF1: ``"paper"`` is the printed equation; ``"complete"`` integrates SUMO's full rate
over the profile the controller really drives (:func:`platoonopt.analysis.profile.catch_up_profile`).
Outside the catch-up range both follow the paper's rule: a follower that cannot meet the leader under
the cap V̂f chases at V̂f through the zone and forms no platoon (ΔF2 = 0); a leader already past the
junction (h >= D1/V0) changes nothing (ΔF1 = ΔF2 = 0).

The optimal threshold built on these increments is in :mod:`platoonopt.analysis.threshold`, which re-exports
every public name of this module.

Any :class:`~platoonopt.consumption.CostModel` can stand for the fuel model: with the electric truck
(:class:`~platoonopt.consumption.PlatoonEnergy`) every result is battery energy in Wh, ΔF1 is the
exact integral of SUMO's Energy model over the same profile (``complete`` only: the printed equation
is the HBEFA3 polynomial's) and ΔF2 = −s·D2 with s the drag-reduced saving per metre at the platoon's
gap, which replaces η·θ (η is then not used).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import ArrayLike

from platoonopt.analysis.arrivals import positionwise_cost
from platoonopt.analysis.profile_fuel import FuelIntegrator, round_trip_fuel_g, shortest_time_s
from platoonopt.errors import ConfigError, check_range
from platoonopt.params import BOUNDS, RunParams

if TYPE_CHECKING:
    from platoonopt.consumption import CostModel as FuelModel

__all__ = [
    "VARIANTS",
    "MemberCost",
    "Variant",
    "catch_up_speed_mps",
    "checked_inputs",
    "delta_f1_g",
    "delta_f2_g",
    "delta_tc_g",
    "feasible_headway_s",
    "max_headway_s",
    "member_cost_fn",
]

Variant = Literal["paper", "complete"]
VARIANTS: tuple[str, ...] = ("paper", "complete")
_DEFAULTS = RunParams()

#: c(s, k): ΔTC (g) of the k-th trailing platoon member at total headway s behind its platoon leader.
MemberCost = Callable[[np.ndarray, int], np.ndarray]


# ---------------------------------------------------------------------- kinematics
def catch_up_speed_mps(h_s: ArrayLike, d1_m: float, v0_mps: float) -> np.ndarray:
    """The follower's average speed V_f = D1 / (D1/V0 − h) (paper, "Upper Level Coordination").

    Infinite at and beyond h = D1/V0 (the leader is already at the junction).
    """
    h = _headways(h_s)
    d1_m, v0_mps = checked_inputs(d1_m=d1_m, v0_mps=v0_mps).values()
    t0 = d1_m / v0_mps
    with np.errstate(divide="ignore"):
        return _out(np.where(h < t0, d1_m / np.maximum(t0 - h, 0.0), np.inf), h_s)


def max_headway_s(d1_m: float, v0_mps: float, v_cap_mps: float) -> float:
    """h_max = D1/V0 − D1/V̂f: the largest headway V_f <= V̂f (eq. ``Eq.speed_limit``) can still meet."""
    d1_m, v0_mps, v_cap_mps = checked_inputs(d1_m=d1_m, v0_mps=v0_mps, v_cap_mps=v_cap_mps).values()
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
    d1_m, v0_mps, v_cap_mps, a, b, gap_s = checked_inputs(
        d1_m=d1_m,
        v0_mps=v0_mps,
        v_cap_mps=v_cap_mps,
        accel_mps2=accel_mps2,
        decel_mps2=decel_mps2,
        gap_s=gap_s,
    ).values()
    t_min = shortest_time_s(d1_m, v0_mps, v_cap_mps, a, b)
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
    coasting cut kept) over :func:`~platoonopt.analysis.profile.catch_up_profile` — speed up at ``accel_mps2``
    from V0, cruise, slow down at ``decel_mps2`` to V0 exactly at the junction, arriving at
    D1/V0 − h + ``gap_s`` — minus the uncoordinated f(V0, 0)·D1/V0. Beyond the feasible headway the
    follower speeds up to V̂f and holds it to the junction. Both variants are 0 for h >= D1/V0
    (leader past: nothing changes).
    """
    h = _headways(h_s)
    _check_variant(variant)
    d1_m, v0_mps, v_cap_mps, a, b, gap_s = checked_inputs(
        d1_m=d1_m,
        v0_mps=v0_mps,
        v_cap_mps=v_cap_mps,
        accel_mps2=accel_mps2,
        decel_mps2=decel_mps2,
        gap_s=gap_s,
    ).values()
    f1, _ = _pair_g(h, np.full_like(h, gap_s), fuel_model, d1_m, v0_mps, v_cap_mps, variant, a, b)
    return _out(np.where(h >= d1_m / v0_mps, 0.0, f1), h_s)


def delta_f2_g(fuel_model: FuelModel, d2_m: float, v0_mps: float, eta: float) -> float:
    """ΔF2 = −η·θ·D2 (g), θ = f(V0, 0)/V0 in g/m (paper, "Minimizing Fuel Consumption").

    The paper calls θ a fuel efficiency in L/km; here it is fuel per metre at V0 with SUMO's full rate
    (c0 included), so that η·θ·D2 is the fuel a trailing truck saves over D2. Same in both variants.
    """
    d2_m, v0_mps, eta = checked_inputs(d2_m=d2_m, v0_mps=v0_mps, eta=eta).values()
    return -fuel_model.platoon_saving_per_m(v0_mps, eta) * d2_m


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
    cost = member_cost_fn(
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
    return _out(np.where(h >= d1_m / v0_mps, 0.0, cost(h, 1)), h_s)


def member_cost_fn(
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
) -> MemberCost:
    """c(s, k): ΔTC (g) of the k-th trailing member at total headway s behind its platoon leader.

    It targets the leader's arrival plus k·``gap_s``; k = 1 is the paper's pair ΔTC. Unlike
    :func:`delta_tc_g` there is no leader-past rule (a chain member whose predecessor is not past
    chases at V̂f when s >= D1/V0). Inputs are validated once; the returned function is cheap.
    """
    _check_variant(variant)
    d1_m, d2_m, v0_mps, v_cap_mps, eta, a, b, gap_s = checked_inputs(
        d1_m=d1_m,
        d2_m=d2_m,
        v0_mps=v0_mps,
        v_cap_mps=v_cap_mps,
        eta=eta,
        accel_mps2=accel_mps2,
        decel_mps2=decel_mps2,
        gap_s=gap_s,
    ).values()
    _check_paper_model(variant, fuel_model)
    integ = FuelIntegrator(fuel_model, max(v0_mps, v_cap_mps) * 1.01 + 0.1)
    # the first follower's saving may include its leader's (the electric truck's drafting)
    f2_first = -fuel_model.platoon_saving_per_m(v0_mps, eta, True) * d2_m
    f2_next = -fuel_model.platoon_saving_per_m(v0_mps, eta, False) * d2_m

    def cost_at(s: np.ndarray, position: tuple) -> np.ndarray:
        k_gap_s, f2 = position  # one value, or one per headway
        gap = np.broadcast_to(np.asarray(k_gap_s, dtype=float), s.shape)
        f1, meets = _pair_g(s, gap, fuel_model, d1_m, v0_mps, v_cap_mps, variant, a, b, integ)
        return f1 + np.where(meets, f2, 0.0)

    return positionwise_cost(cost_at, lambda k: (k * gap_s, f2_first if k == 1 else f2_next))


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
    """``(ΔF1_g, meets)`` for followers ``h`` behind the (platoon) leader, inputs already validated.

    ``meets`` says whether the follower reaches the junction on time (a platoon forms). A follower
    whose target time has passed (h >= D1/V0 + gap) chases at V̂f.
    """
    if variant == "paper":
        _check_paper_model(variant, fuel_model)
        with np.errstate(divide="ignore"):
            v_f = np.where(h < d1_m / v0_mps, d1_m / np.maximum(d1_m / v0_mps - h, 0.0), np.inf)
        meets = v_f <= v_cap_mps * (1 + 1e-12)
        return _paper_f1_g(fuel_model, np.minimum(v_f, v_cap_mps), d1_m, v0_mps), meets
    integ = integ if integ is not None else FuelIntegrator(fuel_model, max(v0_mps, v_cap_mps) * 1.01 + 0.1)
    time_s = d1_m / v0_mps - h + gap
    fuel, meets = round_trip_fuel_g(integ, time_s, d1_m, v0_mps, v_cap_mps, a, b)
    return fuel - float(integ.cruise_g(v0_mps, d1_m / v0_mps)), meets


def _paper_f1_g(fuel_model: FuelModel, v_f: np.ndarray, d1_m: float, v0_mps: float) -> np.ndarray:
    """The printed ΔF1 with s = D1/V: the c3 terms cancel (s·c3·V = c3·D1 for both), which is computed
    exactly here as D1·(c4·(V_f − V0) + c5·(V_f² − V0²)) / 3600 g, free of cancellation error."""
    return d1_m * (fuel_model.c4 * (v_f - v0_mps) + fuel_model.c5 * (v_f**2 - v0_mps**2)) / 3600.0


# ---------------------------------------------------------------------- validation
#: Inputs whose range is that of a differently named run parameter.
_BOUND_NAME = {"gap_s": "platoon_gap_s"}


def checked_inputs(**values: float) -> dict[str, float]:
    """Each named input checked against the range of the :class:`RunParams` field of that name
    (``gap_s``: ``platoon_gap_s``), and ``v_cap_mps`` above ``v0_mps``; returned as floats, in order."""
    out: dict[str, float] = {}
    for name, value in values.items():
        b = BOUNDS[_BOUND_NAME.get(name, name)]
        out[name] = check_range(name, value, b.lo, b.hi, lo_open=b.lo_open, hi_open=b.hi_open)
    if "v0_mps" in out and "v_cap_mps" in out and not out["v_cap_mps"] > out["v0_mps"]:
        raise ConfigError("v_cap_mps", f"must exceed v0_mps ({out['v0_mps']:g}), got {out['v_cap_mps']:g}")
    return out


def _check_paper_model(variant: str, fuel_model: object) -> None:
    """The printed ΔF1 is the HBEFA polynomial's (c4, c5): other cost models take ``complete``."""
    if variant == "paper" and not hasattr(fuel_model, "c5"):
        raise ConfigError(
            "variant", "'paper' is the HBEFA3 polynomial's printed ΔF1; use 'complete' for this model"
        )


def _check_variant(variant: str) -> None:
    if variant not in VARIANTS:
        raise ConfigError("variant", f"{variant!r} is not one of {', '.join(VARIANTS)}")


def _headways(h_s: ArrayLike) -> np.ndarray:
    try:
        h = np.asarray(h_s, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError("h_s", "expected headways in seconds (numbers)") from None
    if not np.all(np.isfinite(h)) or np.any(h < 0):
        raise ConfigError("h_s", "headways must be finite and lie in [0, inf) s")
    return h


def _out(values: np.ndarray, like: ArrayLike) -> np.ndarray:
    """Return a float for scalar input, an array otherwise."""
    return float(values) if np.ndim(like) == 0 else np.asarray(values, dtype=float)
