"""The fixed inputs of the optimal pairing at one junction (:mod:`platoonopt.controllers.pairing`):
platoon rules, the platoon saving per metre, D2 and the road after the merge, late joins, the value
of time, and the network pairing's cascade horizon.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from platoonopt.controllers.downstream import shared_after_junction_m
from platoonopt.errors import ConfigError, check_range


@dataclass(frozen=True)
class PairingSettings:
    """Fixed inputs of the pairing at one junction.

    Attributes:
        gap_s: arrival spacing of consecutive platoon members at the junction.
        max_platoon_size: largest platoon, leader included.
        eta: fuel fraction a trailing member saves.
        theta_g_per_m: fuel per metre at V0 of a lone truck (g/m).
        d2_m: cruising distance after the junction over which platooning counts.
        downstream_m: edge id after the merge -> distance (m) of its start from the junction.
        grid_step_s: target time resolution of meeting times (made to divide ``gap_s``).
        keep_bonus_g: cost credit for keeping a link a vehicle is already committed to.
        late_join_s: largest lag (s) behind its slot at which a trailing member may still join by
            chasing (0: members must meet their slot). See :func:`late_member_cost_g`.
        v0_mps, v_cap_mps: cruise speed and V̂f, used to price late joins.
        chase_gain_g_per_m: fuel per metre at V0 minus that at V̂f (constant speed), what chasing
            saves per metre driven (negative where fuel per metre rises with speed).
        value_of_time_g_per_s: grams of fuel a second of delay is worth: a leader or member passing
            the junction t seconds after its uncoordinated arrival costs this × t more (t < 0: less).
            Time a late member gains by chasing after the junction is not counted.
        saving_g_per_m: what a trailing member saves per platooned metre; ``None``: η·θ.
        lead_saving_g_per_m: what a platoon's first member saves per metre while its first follower
            drafts it, credited to that follower (0 with the paper's ΔF2).
        join_cost_g: fixed cost of every trailing member (0 with the paper's model).
        member_margin_g: robustness margin charged to every trailing member behind another member
            (not a platoon's first follower): such a join is planned only when its predicted saving
            exceeds this bound on the model's error (0: the plain model; see
            :data:`~platoonopt.controllers.mpc.ELECTRIC_MEMBER_MARGIN_WH`).
        horizon_m, horizon_share: the network pairing's cascade horizon (m after the junction) and the
            weight of the shared road between D2 and it (:func:`~.downstream.shared_after_junction_m`);
            0: only D2 counts.

    With the electric truck (:class:`~platoonopt.consumption.PlatoonEnergy`) every ``_g`` value is in
    Wh and the savings are the drag-reduced ones at the platoon's gap (η is not used).
    """

    gap_s: float
    max_platoon_size: int
    eta: float
    theta_g_per_m: float
    d2_m: float
    downstream_m: Mapping[str, float] = field(default_factory=dict)
    grid_step_s: float = 0.1
    keep_bonus_g: float = 0.0
    late_join_s: float = 0.0
    v0_mps: float = 0.0
    v_cap_mps: float = 0.0
    chase_gain_g_per_m: float = 0.0
    chase_beyond_platoon: bool = False
    saving_g_per_m: float | None = None
    lead_saving_g_per_m: float = 0.0
    join_cost_g: float = 0.0
    value_of_time_g_per_s: float = 0.0
    horizon_m: float = 0.0
    horizon_share: float = 1.0
    member_margin_g: float = 0.0

    def __post_init__(self) -> None:
        check_range("gap_s", self.gap_s, 0, None)
        check_range("max_platoon_size", self.max_platoon_size, 1, None)
        check_range("eta", self.eta, 0, 1, hi_open=True)
        check_range("theta_g_per_m", self.theta_g_per_m, 0, None)
        check_range("d2_m", self.d2_m, 0, None)
        check_range("grid_step_s", self.grid_step_s, 0, None, lo_open=True)
        check_range("late_join_s", self.late_join_s, 0, None)
        check_range("value_of_time_g_per_s", self.value_of_time_g_per_s, 0, None)
        check_range("horizon_m", self.horizon_m, 0, None)
        check_range("horizon_share", self.horizon_share, 0, 1)
        check_range("member_margin_g", self.member_margin_g, 0, None)
        if self.late_join_s > 0 and not 0 < self.v0_mps < self.v_cap_mps:
            raise ConfigError(
                "v_cap_mps",
                f"late joins need 0 < v0_mps < v_cap_mps, got {self.v0_mps:g}, {self.v_cap_mps:g}",
            )

    @classmethod
    def for_junction(
        cls,
        fuel_model: object,
        d2_m: float,
        downstream_m: Mapping[str, float],
        *,
        gap_s: float,
        max_platoon_size: int,
        eta: float,
        v0_mps: float,
        v_cap_mps: float,
        grid_step_s: float = 0.1,
        keep_bonus_g: float = 0.0,
        late_join_s: float = 0.0,
        chase_beyond_platoon: bool = False,
        value_of_time_g_per_s: float = 0.0,
        member_margin_g: float = 0.0,
    ) -> PairingSettings:
        """Settings of one junction with θ, the savings and the chase gain taken from ``fuel_model``
        (a :class:`~platoonopt.consumption.CostModel`).

        Late joins are off where V̂f is not above V0 (nothing can chase).
        """
        per_m = fuel_model.cost_per_m(np.array([v0_mps, v_cap_mps]))  # type: ignore[attr-defined]
        member = fuel_model.platoon_saving_per_m(v0_mps, eta, False)  # type: ignore[attr-defined]
        first = fuel_model.platoon_saving_per_m(v0_mps, eta, True)  # type: ignore[attr-defined]
        return cls(
            gap_s,
            max_platoon_size,
            eta,
            float(fuel_model.cost_per_m(v0_mps)),  # type: ignore[attr-defined]
            d2_m,
            dict(downstream_m),
            grid_step_s,
            keep_bonus_g,
            late_join_s if v_cap_mps > v0_mps else 0.0,
            v0_mps,
            v_cap_mps,
            float(per_m[0] - per_m[1]),
            chase_beyond_platoon,
            member,
            first - member,
            float(fuel_model.join_cost(v0_mps)),  # type: ignore[attr-defined]
            value_of_time_g_per_s,
            member_margin_g=member_margin_g,
        )

    @cached_property
    def _shared_m(self) -> dict[tuple[tuple[str, ...], tuple[str, ...]], float]:
        return {}

    def shared_after_junction_m(self, leader_route: Sequence[str], route: Sequence[str]) -> float:
        """:func:`~platoonopt.controllers.downstream.shared_after_junction_m` of two routes under these
        settings, computed once per pair of routes."""
        key = (tuple(leader_route), tuple(route))
        shared = self._shared_m.get(key)
        if shared is None:
            shared = self._shared_m[key] = shared_after_junction_m(leader_route, route, self)
        return shared

    @property
    def member_saving_g_per_m(self) -> float:
        """Saving per platooned metre of a trailing member: ``saving_g_per_m``, else η·θ."""
        return self.eta * self.theta_g_per_m if self.saving_g_per_m is None else self.saving_g_per_m

    @property
    def gap_steps(self) -> int:
        return int(round(self.gap_s / self.grid_step_s)) if self.gap_s > 0 else 0

    @property
    def step_s(self) -> float:
        """The grid step actually used: ``gap_s / gap_steps`` (or ``grid_step_s`` if gap is 0)."""
        return self.gap_s / max(self.gap_steps, 1) if self.gap_s > 0 else self.grid_step_s
