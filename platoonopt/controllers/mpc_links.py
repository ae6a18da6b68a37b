"""What the MPC has told the executor: the speed commands in force and the platoon links.

The executor applies commands and keeps platoons itself (it splits them, or refuses a join); the
MPC keeps a ledger of what it asked for, so that it sends a command only when something changes and
takes the executor's links as they are (:meth:`CommandLedger.sync`). A planned member may defer its
join until it drives close behind its predecessor (``join_gap_m``; see
:class:`~platoonopt.controllers.mpc.MpcController`).

Lazy links. A vehicle's link is taken from the executor the first time it is looked up in a control
period (:class:`Links`), not for every joined vehicle each period: reading a state costs SUMO calls,
and most joined vehicles are platoons far downstream that no decision looks at. This gives the same
links wherever they are read, because the executor never links a vehicle on its own
(:mod:`platoonopt.sumo.platoons`): it only breaks links (splits, leaves, exits) or moves a link
behind a vehicle a ``JoinPlatoon`` was inserted in front of, and a vehicle without a predecessor gets
one only by a ``JoinPlatoon`` of its own, which the ledger sends after looking its link up. So the
link of a vehicle last looked up in an earlier period is, when looked up now, what a look-up in
every period between would have made of it: dropped if it has no predecessor now, else its
predecessor now.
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


class Links(dict[str, str]):
    """vehicle -> predecessor, each vehicle's entry taken from the executor at its first look-up
    in a control period (:meth:`refresh` starts a period)."""

    def __init__(self) -> None:
        super().__init__()
        self._obs: Observation | None = None
        self._fresh: set[str] = set()

    def refresh(self, obs: Observation) -> None:
        """A new control period: each entry is taken from ``obs`` when it is first looked up."""
        self._obs = obs
        self._fresh = set()

    def __reduce__(self) -> tuple:
        """Copies and pickles hold the links only: every entry is taken afresh in the next period."""
        return (Links, (), None, None, iter(dict.items(self)))

    def _take(self, vid: str) -> None:
        if vid in self._fresh:
            return
        self._fresh.add(vid)
        pred = dict.get(self, vid)
        if pred is None or self._obs is None:
            return
        state = self._obs.vehicles.get(vid)
        if state is not None and state.predecessor_id != pred:
            if state.predecessor_id is None:
                dict.__delitem__(self, vid)
            else:
                dict.__setitem__(self, vid, state.predecessor_id)

    def get(self, vid: str, default: str | None = None) -> str | None:  # type: ignore[override]
        self._take(vid)
        return dict.get(self, vid, default)

    def __getitem__(self, vid: str) -> str:
        self._take(vid)
        return dict.__getitem__(self, vid)

    def __contains__(self, vid: object) -> bool:
        if isinstance(vid, str):
            self._take(vid)
        return dict.__contains__(self, vid)

    def pop(self, vid: str, *default: str | None) -> str | None:  # type: ignore[override]
        self._take(vid)
        return dict.pop(self, vid, *default)

    def __delitem__(self, vid: str) -> None:
        self._take(vid)
        dict.__delitem__(self, vid)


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
        self.joined = Links()
        self.speed_set: set[str] = set()
        self.fb_join: dict[str, str | None] = {}
        self.deferred: dict[str, tuple[str, str]] = {}
        self.join_gap_m = join_gap_m

    def sync(self, obs: Observation) -> None:
        """Take the links as the executor keeps them (it splits platoons itself, or refuses a join),
        each when it is first looked up in this period."""
        self.joined.refresh(obs)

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
