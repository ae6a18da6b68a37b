"""The platoon manager's records: roles, platoons, per-vehicle membership; join refusal, route divergence."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field


class Role(enum.Enum):
    ALONE = "alone"
    LEADER = "leader"
    JOINING = "joining"  # assigned behind a predecessor, not yet within r1 of it
    FOLLOWER = "follower"  # CACC follower type


@dataclass
class Platoon:
    """One platoon: ``members`` in driving order, leader first; statistics for the results."""

    platoon_id: int
    junction_id: str
    members: list[str]
    created_s: float
    split_from: int | None = None
    formed_s: float | None = None  # first time a follower was platooned
    ended_s: float | None = None
    ever_platooned: set[str] = field(default_factory=set)
    max_members: int = 0

    @property
    def size(self) -> int:
        """Leader plus every member that was platooned in it at some time."""
        return 1 + len(self.ever_platooned) if self.ever_platooned else 0


@dataclass
class Member:
    """One controlled vehicle's role, platoon and CACC state in the platoon manager."""

    role: Role = Role.ALONE
    platoon: Platoon | None = None
    lost_since_s: float | None = None
    platooned: bool = False
    gap_m: float | None = None
    platooned_m: float = 0.0
    lane_limit_mps: float = 0.0  # a CACC follower's lane speed limit (its desired speed = factor × this)
    desired_mps: float = 0.0  # a CACC follower's desired speed
    last_platoon_id: int | None = None
    last_role: Role = Role.ALONE
    #: (route index, predecessor) at which the routes were last found not to diverge: routes are
    #: fixed, so the answer only changes with either
    routes_agree_at: tuple[int, str] | None = None


def routes_diverged(route_f: tuple[str, ...], index_f: int, route_p: tuple[str, ...]) -> bool:
    """Whether the predecessor does not take the edge the follower takes after its current edge.

    Undecided (False) while the follower is on an edge the predecessor's remaining route does not use,
    e.g. on the on-ramp before the merge.
    """
    if index_f < 0 or index_f >= len(route_f):
        return False
    current = route_f[index_f]
    try:
        k = route_p.index(current)
    except ValueError:
        return False
    next_f = route_f[index_f + 1] if index_f + 1 < len(route_f) else None
    next_p = route_p[k + 1] if k + 1 < len(route_p) else None
    return next_f != next_p


def join_refusal(
    leader_platoon: Platoon | None,
    follower_platoon: Platoon | None,
    follower: str,
    leader: str,
    moving: list[str],
    with_followers: bool,
    max_size: int,
) -> str | None:
    """Why ``moving`` (``follower`` first) cannot go behind ``leader``, or ``None`` if it can.

    ``leader_platoon`` / ``follower_platoon`` are the platoons the two are in now (``None``: alone).
    """
    if leader_platoon is not None and leader in moving:
        return "behind it in its own platoon"
    if leader_platoon is not None and follower in leader_platoon.members and not with_followers:
        return "already in that platoon"
    staying = len(leader_platoon.members) if leader_platoon is not None else 1
    if leader_platoon is not None and leader_platoon is follower_platoon:
        staying -= len(moving)
    return "platoon full" if staying + len(moving) > max_size else None
