"""What the MPC has told the executor: the speed commands in force and the platoon links.

The executor applies commands and keeps platoons itself (it splits them, or refuses a join); the
MPC keeps a ledger of what it asked for, so that it sends a command only when something changes and
takes the executor's links as they are (:meth:`CommandLedger.sync`). A planned member may defer its
join until it drives close behind its predecessor (``join_gap_m``; see
:class:`~platoonopt.controllers.mpc.MpcController`).
"""

from __future__ import annotations

from platoonopt.controllers.base import (
    Command,
    JoinPlatoon,
    LeavePlatoon,
    Observation,
    ReleaseSpeed,
    VehicleState,
)


class CommandLedger:
    """Speed commands in force, links sent, links of the fallback rule and deferred joins.

    Attributes:
        joined: vehicle -> the predecessor the executor was told it follows.
        speed_set: vehicles under a speed command.
        fb_join: vehicle -> the predecessor the fallback rule linked it to (``None``: it left).
        deferred: member -> (planned predecessor, junction) of a join deferred until it is in place.
        join_gap_m: leader gap (m) within which a deferred join is made (``None``: join when planned).
    """

    def __init__(self, join_gap_m: float | None) -> None:
        self.joined: dict[str, str] = {}
        self.speed_set: set[str] = set()
        self.fb_join: dict[str, str | None] = {}
        self.deferred: dict[str, tuple[str, str]] = {}
        self.join_gap_m = join_gap_m

    def sync(self, obs: Observation) -> None:
        """Take the links as the executor keeps them (it splits platoons itself, or refuses a join)."""
        for vid in sorted(self.joined):
            state = obs.vehicles.get(vid)
            if state is not None and state.predecessor_id != self.joined[vid]:
                if state.predecessor_id is None:
                    del self.joined[vid]
                else:
                    self.joined[vid] = state.predecessor_id

    def forget(self, vid: str) -> None:
        """Drop a vehicle that left the network."""
        for store in (self.joined, self.fb_join, self.deferred):
            store.pop(vid, None)
        self.speed_set.discard(vid)

    def release(self, vid: str, out: list[Command]) -> None:
        """Hand ``vid``'s speed back to SUMO if it is under a command."""
        if vid in self.speed_set:
            out.append(ReleaseSpeed(vid))
            self.speed_set.discard(vid)

    def set_membership(self, vid: str, pred: str | None, jid: str, out: list[Command]) -> None:
        """Link ``vid`` behind ``pred`` (``None``: alone), only the link in front of it."""
        self.deferred.pop(vid, None)
        if self.joined.get(vid) == pred:
            return
        # only the link in front of vid changes: members planned behind it keep their links
        if pred is None:
            out.append(LeavePlatoon(vid, with_followers=True))
            del self.joined[vid]
        else:
            out.append(JoinPlatoon(vid, pred, jid, with_followers=True))
            self.joined[vid] = pred

    def link(self, vid: str, pred: str | None, state: VehicleState, jid: str, out: list[Command]) -> None:
        """Link a QP member to its planned predecessor, or defer the join until it is in place."""
        near = state.leader_id == pred and (state.leader_gap_m or 0.0) <= (self.join_gap_m or 0.0)
        if pred is None or self.join_gap_m is None or self.joined.get(vid) == pred or near:
            self.set_membership(vid, pred, jid, out)
        else:  # join once in place: a joined member within r1 closes by the CACC law, not this profile
            self.set_membership(vid, None, jid, out)
            self.deferred[vid] = (pred, jid)

    def note_fallback(self, commands: list[Command]) -> None:
        """Record the links the fallback rule asked for."""
        for cmd in commands:
            if isinstance(cmd, JoinPlatoon):
                self.fb_join[cmd.vehicle_id] = cmd.leader_id
            elif isinstance(cmd, LeavePlatoon):
                self.fb_join[cmd.vehicle_id] = None
