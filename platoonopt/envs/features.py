"""What a junction coordinator sees at one join decision, as a fixed-length vector.

A decision is a :class:`~platoonopt.controllers.threshold.JoinRequest`: a CAV was just detected D1
upstream of a junction, and it may follow the previous CAV detected there. The vector holds only
what the coordinator knows at that instant (detections, headways, platoon states, the states of the
two trucks), each scaled to about [0, 1] by the run's own lengths and speeds, in the order of
:data:`FEATURES`; each entry is clipped to its bound.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from platoonopt.controllers.base import ControlContext, Observation
from platoonopt.controllers.downstream import shared_downstream_m
from platoonopt.controllers.threshold import JoinRequest

#: (name, upper bound) of each entry; every lower bound is 0.
FEATURES: tuple[tuple[str, float], ...] = (
    ("pending", 1.0),  # 1: a decision is asked for; 0: none (the vector is then all zeros)
    ("headway_frac", 1.0),  # headway to the previous CAV / D1/V0 (below 1, else no decision)
    ("follower_speed_rel", 3.0),  # follower's speed at its detection / V0
    ("leader_speed_rel", 3.0),  # the vehicle to follow: its speed now / V0 (0 when gone)
    ("leader_dist_frac", 1.5),  # its distance to the junction / D1 (0 when past it)
    ("follower_ramp", 1.0),  # 1: the follower comes from the on-ramp
    ("leader_ramp", 1.0),  # 1: the vehicle to follow came from the on-ramp
    ("member_frac", 1.0),  # place in the platoon if it follows / largest platoon size
    ("meet_speed_rel", 5.0),  # mean speed that meets the scheduled arrival / V̂f (> 1: cannot)
    ("shared_frac", 5.0),  # how far both routes run together after the junction / D2 (5: to the end)
    ("zone_cavs", 5.0),  # CAVs detected at the junction and not past it (nor gone) / 10
    ("network_cavs", 5.0),  # CAVs in the network now / 50 (how much fuel the next interval burns)
    ("junction_frac", 1.0),  # the junction's index / (number of junctions − 1)
    ("time_frac", 2.0),  # observation time / the run's duration
)
N_FEATURES = len(FEATURES)
HIGH = np.array([hi for _name, hi in FEATURES], dtype=np.float32)


@dataclass
class DetectionMemory:
    """Branch and route of every CAV detected so far, until it leaves the network, and per junction
    the CAVs detected there that have not passed it yet (from the observations' events alone: no
    vehicle state is read)."""

    branch: dict[str, str] = field(default_factory=dict)
    route: dict[str, tuple[str, ...]] = field(default_factory=dict)
    approaching: dict[str, set[str]] = field(default_factory=dict)

    def update(self, obs: Observation) -> None:
        for event in obs.detections:
            self.branch[event.vehicle_id] = event.branch
            self.route[event.vehicle_id] = event.route_edges
            self.approaching.setdefault(event.junction_id, set()).add(event.vehicle_id)
        for passage in obs.passages:
            self.approaching.get(passage.junction_id, set()).discard(passage.vehicle_id)
        for v in obs.exited:
            self.branch.pop(v, None)
            self.route.pop(v, None)
            for waiting in self.approaching.values():
                waiting.discard(v)


def features(
    request: JoinRequest | None,
    obs: Observation,
    ctx: ControlContext,
    memory: DetectionMemory,
    duration_s: float,
) -> np.ndarray:
    """The observation vector of ``request`` (all zeros for ``None``: no decision asked)."""
    out = np.zeros(N_FEATURES, dtype=np.float32)
    if request is None:
        return out
    event = request.event
    index = next(i for i, j in enumerate(ctx.junctions) if j.junction_id == event.junction_id)
    info = ctx.junctions[index]
    traverse_s = info.d1_m / ctx.v0_mps
    leader = obs.vehicles.get(request.leader_id) if request.leader_id in obs.vehicles else None
    leader_dist_m = 0.0
    if leader is not None and leader.junction_id == event.junction_id:
        leader_dist_m = leader.dist_to_junction_m or 0.0
    left_s = max(request.target_time_s - event.time_s, 1e-3)
    zone_cavs = len(memory.approaching.get(event.junction_id, ()))
    values = (
        1.0,
        request.headway_s / traverse_s,
        event.speed_mps / ctx.v0_mps,
        (leader.speed_mps / ctx.v0_mps) if leader is not None else 0.0,
        leader_dist_m / info.d1_m,
        float(event.branch == "ramp"),
        float(memory.branch.get(request.leader_id) == "ramp"),
        request.member_index / max(ctx.max_platoon_size, 1),
        event.dist_to_junction_m / left_s / ctx.v_cap_mps,
        min(
            shared_downstream_m(
                event.route_edges, memory.route.get(request.leader_id, ()), info.downstream_m
            ),
            1e9,
        )
        / max(info.d2_m, 1.0),
        zone_cavs / 10.0,
        len(obs.vehicles) / 50.0,
        index / max(len(ctx.junctions) - 1, 1),
        obs.time_s / max(duration_s, 1.0),
    )
    out[:] = values
    np.clip(out, 0.0, HIGH, out=out)
    return out
