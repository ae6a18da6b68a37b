"""Network-level coordination (``mpc-network``): junction k pairs its zone knowing the platoons
formed upstream and the road their members share through k+1, k+2, ...

The per-junction MPC (:class:`~platoonopt.controllers.mpc.MpcController`) plans each junction's
coordination zone on its own. ``mpc-network`` couples the zones of the cascade in two ways:

- **Platoons formed upstream arrive as units.** A platoon coordinated at k−1 reaches k's detectors
  member by member; those not yet detected (its *tail*, read from the executor's links) are not in
  k's zone, but they come along whenever the detected member ahead of them joins a platoon. The
  per-junction pairing ignores them: it plans joins the executor then refuses ("platoon full") and
  slots that the tail occupies. Here every zone vehicle carries its tail
  (``PairingVehicle.tail``): the pairing's DP counts it toward the platoon size, places the next
  member behind it and the next platoon after it, and prices its maneuver for the whole unit; a
  platoon arriving intact is kept (its links cost no maneuver) unless a better one exists, and a
  lone truck may join it.
- **Platoon value across the cascade** (``cascade_share``). A trailing member may be credited for
  the road it shares with its predecessor beyond D2, up to the cascade horizon (the end of the last
  junction's cruising zone, :func:`~platoonopt.controllers.cascade.cascade_horizon_m`), weighted by
  ``cascade_share``: a pair that splits at the next off-ramp is then worth the road to the diverge,
  one that stays to the corridor's end the whole remaining road. Measured on I-210 it buys on-time
  platoons with leader delays whose travel time costs more fuel than the longer platoons save, so
  the default weight is 0 (``docs/design/network-coordination.md`` has the numbers).

Routes are known from each vehicle's first detection. Everything else -- QP profiles, kept plans,
closing after the junction, the fallback rule -- is the per-junction MPC's. The hindsight
counterpart, with the full cascade value, is :mod:`platoonopt.experiments.network_bound`.
"""

from __future__ import annotations

import dataclasses

from platoonopt.controllers.base import (
    ControlContext,
    JunctionInfo,
    Observation,
    VehicleState,
    register_controller,
)
from platoonopt.controllers.cascade import cascade_horizons_m
from platoonopt.controllers.maneuver import ArrivalTable
from platoonopt.controllers.mpc import MpcController
from platoonopt.controllers.mpc_zone import Anchor
from platoonopt.controllers.pairing import PairingResult, PairingSettings, PairingVehicle
from platoonopt.errors import check_range

#: Weight of the shared road beyond D2 (see ``cascade_share``).
DEFAULT_CASCADE_SHARE = 0.0


class NetworkMpcController(MpcController):
    """The MPC whose junctions pair upstream platoons as units and may value platoons across the cascade.

    Args:
        cascade_share: weight (0-1) of the shared road beyond D2 and up to the cascade horizon, the
            share of it a platoon is expected to stay intact (0: D2 only, as the per-junction MPC;
            1: every platoon lasts as long as its members' routes run together).
        **mpc: the :class:`~platoonopt.controllers.mpc.MpcController` arguments.
    """

    name = "mpc-network"

    def __init__(self, cascade_share: float = DEFAULT_CASCADE_SHARE, **mpc: object) -> None:
        self.cascade_share = check_range("cascade_share", cascade_share, 0, 1)
        super().__init__(**mpc)  # type: ignore[arg-type]

    def reset(self, context: ControlContext) -> None:
        self._horizons_m = cascade_horizons_m(context.junctions)
        super().reset(context)

    def _zone_vehicles(
        self, jid: str, zone: list[VehicleState], obs: Observation, anchor: Anchor | None
    ) -> tuple[list[PairingVehicle], dict[str, ArrivalTable]]:
        """The per-junction pairing vehicles, each with the tail of its platoon not yet in the zone."""
        vehicles, tables = super()._zone_vehicles(jid, zone, obs, anchor)
        tails = platoon_tails(obs, {s.vehicle_id for s in zone}, self.max_platoon_size - 1)
        return [
            dataclasses.replace(v, tail=tails[v.vehicle_id]) if tails.get(v.vehicle_id) else v
            for v in vehicles
        ], tables

    def _window_allowed(self, zone: list[VehicleState], obs: Observation) -> bool:
        """The window only where no zone vehicle has a tail (its boundary vehicle carries none)."""
        return not platoon_tails(obs, {s.vehicle_id for s in zone}, self.max_platoon_size - 1)

    def _solve_zone(self, jid: str, vehicles: list[PairingVehicle], now_s: float) -> PairingResult | None:
        """The pairing with the tails; where they leave no feasible plan (a vehicle detected next
        cannot wait for a tail to pass), the per-junction pairing without them."""
        plan = super()._solve_zone(jid, vehicles, now_s)
        if plan is None and any(v.tail for v in vehicles):
            plan = super()._solve_zone(jid, [dataclasses.replace(v, tail=0) for v in vehicles], now_s)
        return plan

    def _pairing_settings(self, fuel: object, info: JunctionInfo) -> PairingSettings:
        """The per-junction settings valuing the shared road up to the junction's cascade horizon."""
        settings = super()._pairing_settings(fuel, info)
        return network_settings(settings, self._horizons_m[info.junction_id], self.cascade_share)


def platoon_tails(obs: Observation, zone_ids: set[str], limit: int) -> dict[str, int]:
    """Zone vehicle -> how many members of its platoon drive right behind it outside the zone (not
    yet detected), following the executor's links; they come along when it joins a platoon."""
    follower = {s.predecessor_id: vid for vid, s in obs.vehicles.items() if s.predecessor_id is not None}
    tails = {}
    for vid in zone_ids:
        count, behind = 0, follower.get(vid)
        while behind is not None and behind not in zone_ids and count < limit:
            count, behind = count + 1, follower.get(behind)
        if count:
            tails[vid] = count
    return tails


def network_settings(settings: PairingSettings, horizon_m: float, share: float = 1.0) -> PairingSettings:
    """``settings`` valuing the shared road up to ``horizon_m`` after the junction, beyond D2 with
    weight ``share``."""
    return dataclasses.replace(settings, horizon_m=horizon_m, horizon_share=share)


register_controller("mpc-network", NetworkMpcController)
