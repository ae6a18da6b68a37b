"""What a trailing member gains after the junction: the road it shares with its predecessor, the
platoon saving over it, and the price of joining late by chasing.

Used by the optimal pairing (:mod:`platoonopt.controllers.pairing`); each function takes the
junction's :class:`~platoonopt.controllers.pairing_settings.PairingSettings`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

if TYPE_CHECKING:
    from platoonopt.controllers.pairing_settings import PairingSettings


def route_after_junction(route: Sequence[str], downstream_m: Mapping[str, float]) -> tuple[str, ...]:
    """The part of ``route`` on the known edges after the junction, in driving order."""
    return tuple(e for e in route if e in downstream_m)


def shared_downstream_m(
    route_a: Sequence[str], route_b: Sequence[str], downstream_m: Mapping[str, float]
) -> float:
    """Distance (m) after the junction over which two routes run on the same edges.

    The shared stretch ends where one route leaves the other: at the start of the first edge not
    common to both. A vehicle whose route reaches none of the known edges after the junction
    (it leaves before the junction) shares nothing. Unknown routes (empty), or no known edges at
    all, count as running together indefinitely (the caller caps the result at D2).
    """
    if not route_a or not route_b:
        return float("inf")
    a = route_after_junction(route_a, downstream_m)
    b = route_after_junction(route_b, downstream_m)
    if not downstream_m:
        return float("inf")  # nothing known after the junction: no reason to assume they part
    if not a or not b:
        return 0.0  # one of them leaves before (or at) the junction
    common = 0
    while common < len(a) and common < len(b) and a[common] == b[common]:
        common += 1
    if common == 0:
        return 0.0
    if common == len(a) == len(b):
        return float("inf")
    last_start = downstream_m[a[common - 1]]
    later = [d for d in downstream_m.values() if d > last_start]
    return min(later) if later else float("inf")


def chase_distance_m(lag_s: np.ndarray | float, settings: PairingSettings) -> np.ndarray:
    """Distance (m) after the junction a member ``lag_s`` behind its slot drives to close the lag.

    It closes the spatial shortfall lag·V0 at V̂f on a predecessor at V0.
    """
    v0, cap = settings.v0_mps, settings.v_cap_mps
    return cap * np.asarray(lag_s, dtype=float) * v0 / (cap - v0)


def late_member_cost_g(
    lag_s: np.ndarray, delta_f1_earliest_g: float, shared_m: float, settings: PairingSettings
) -> np.ndarray:
    """Cost (g) of a trailing member passing ``lag_s`` after its slot and chasing after the junction.

    The member takes its earliest arrival (``delta_f1_earliest_g``), then chases at V̂f over the
    catch distance x (:func:`chase_distance_m`), which it does not spend platooned: it gives back
    η·θ·x of the ΔF2 the pairing credits for ``shared_m`` and gains ``chase_gain_g_per_m``·x. This
    is the paper's rule for headways beyond its feasible limit (chase at V̂f) priced with the
    platooning it still achieves downstream; +inf where x reaches ``shared_m`` (no platoon) or the
    lag exceeds ``late_join_s``.
    """
    lag = np.asarray(lag_s, dtype=float)
    x = chase_distance_m(lag, settings)
    cost = (
        delta_f1_earliest_g
        - platoon_saving_g(np.minimum(x, shared_m), settings)
        - settings.chase_gain_g_per_m * np.minimum(x, settings.d2_m)
    )
    ok = (lag > 0) & (lag <= settings.late_join_s)
    if not settings.chase_beyond_platoon:
        ok &= x < shared_m
    return np.where(ok, cost, np.inf)


def shared_after_junction_m(
    leader_route: Sequence[str], route: Sequence[str], settings: PairingSettings
) -> float:
    """Distance (m) a member platoons behind a predecessor with ``leader_route``: shared, at most D2.

    With a cascade horizon (``settings.horizon_m`` > D2, the network pairing) the shared road beyond
    D2 and up to the horizon counts too, weighted by ``settings.horizon_share``.
    """
    shared = shared_downstream_m(leader_route, route, settings.downstream_m)
    near = min(settings.d2_m, shared)
    if settings.horizon_m > settings.d2_m:
        near += settings.horizon_share * max(min(shared, settings.horizon_m) - settings.d2_m, 0.0)
    return near


def platoon_saving_g(shared_m: ArrayLike, settings: PairingSettings) -> np.ndarray | float:
    """ΔF2 = −η·θ·s (g, <= 0) of platooning over ``shared_m`` (the paper's −η·θ·D2 with s for D2)."""
    return -settings.member_saving_g_per_m * shared_m


def follow_saving_g(leader_route: Sequence[str], route: Sequence[str], settings: PairingSettings) -> float:
    """ΔF2 (g, <= 0) of a member platooning behind a predecessor with ``leader_route``."""
    return platoon_saving_g(shared_after_junction_m(leader_route, route, settings), settings)
