"""Optimal pairing: which vehicles platoon at a junction, and when each platoon meets there.

Given the controlled vehicles approaching one junction (both branches), choose platoons and their
meeting times to minimise the summed ΔF1 + ΔF2 (paper, "Minimizing Fuel Consumption": ΔTC_k =
ΔF1^k + ΔF2^k) under the cost model (:class:`~platoonopt.consumption.CostModel`; the FuelModel's
fuel in g, or the electric truck's battery energy in Wh):

- ΔF1 of each vehicle is the fuel of its arrival maneuver minus that of cruising on at V0
  (:mod:`platoonopt.controllers.maneuver`, the ``complete`` shape, c0 kept).
- ΔF2 of every trailing member is -η·θ·s, θ = full fuel rate at V0 / V0 (the paper's ΔF2 = -ηθD2),
  where s is the distance it really shares with its predecessor after the junction, capped at D2:
  a truck leaving at the next off-ramp saves only up to there (route-aware; departs from the paper,
  which always counts D2). A vehicle never follows one it shares no road with after the junction.
- A platoon passes the junction as a train: member k at T + k·gap_s. At most ``max_platoon_size``.
- Roles: a vehicle changes its arrival only to form a platoon. A singleton keeps its uncoordinated
  arrival; a platoon leader may be delayed (slowed, never below v_min) but not hastened; followers
  take any arrival their limits allow (never above V̂f). Without this rule the optimiser would also
  change the cruise speed of lone trucks (with HBEFA3/HDV_D_EU6 fuel per metre falls with speed, so
  every truck would cross the zone at V̂f) - a speed policy, not coordination.
- Late joins (``late_join_s`` > 0): a trailing member that cannot reach its slot may still join by
  passing up to ``late_join_s`` after it at its earliest and chasing its predecessor at V̂f after
  the junction, as the paper's rule does beyond its feasible limit; it is then credited only the
  shared distance left after the chase (:func:`late_member_cost_g`). A late member's slot stays
  the train's timing in the DP (its predecessor's slot plus the gap), which is what it chases.

Exactness. The merge is first-in-first-out: vehicles pass the junction in the order of their
uncoordinated arrival (the order the paper's threshold rule also uses). Vehicles on one branch
cannot overtake; across branches, a swap is never needed when every vehicle has the same ΔF1 curve
of its arrival shift and the same route (exchange argument: swapping two crossing assignments does
not raise a cost that is a function of the shift only, and ΔF2 is symmetric). With a fixed passage
order, a platoon is a set of vehicles passing consecutively (another vehicle between two members
would sit inside the platoon), so platoons are contiguous blocks of that order. The dynamic
programme (:func:`~platoonopt.controllers.pairing_dp.solve_grid`) enumerates every partition into
contiguous blocks and every meeting time on a time grid of step ``grid_step_s`` (``gap_s`` a
multiple of it), with the FIFO coupling "a block's leader passes no earlier than the previous
block's last member" carried in the state (last passage time), so it returns the exact optimum over
that grid: O(n · max_platoon_size · grid) time. Where routes
or start states differ, a cross-branch swap can in principle pay; FIFO is then a stated restriction.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from platoonopt.controllers.downstream import late_member_cost_g, platoon_saving_g
from platoonopt.controllers.maneuver import ArrivalTable
from platoonopt.controllers.pairing_dp import InfeasiblePairing, solve_grid
from platoonopt.controllers.pairing_settings import PairingSettings

__all__ = [
    "InfeasiblePairing",
    "PairingGrid",
    "PairingResult",
    "PairingSettings",
    "PairingVehicle",
    "PlannedPlatoon",
    "build_grid",
    "solve_grid",
    "solve_pairing",
]


@dataclass(frozen=True)
class PairingVehicle:
    """One vehicle to pair: its arrival table (durations from ``now_s``) and route.

    An *anchor* is the last vehicle that already passed the junction (``passed_at_s`` set, no table),
    so that members still approaching can complete its platoon; ``members_ahead`` counts the
    platoon members in front of it. ``committed_to`` names the predecessor the vehicle was already
    told to follow: keeping that link earns ``PairingSettings.keep_bonus_g`` (hysteresis against
    re-planning churn; 0 makes the pairing the pure fuel optimum). ``order_s`` fixes the vehicle's
    place in the FIFO order (its detection time, so the order stays put while vehicles manoeuvre);
    without it, vehicles are ordered by uncoordinated arrival. ``credited_m``: the distance after
    the junction over which the vehicle's platooning is already credited (by a platoon formed
    upstream, in the network bound); following only counts beyond it. ``tail``: members of the
    vehicle's platoon right behind it that are not in the pairing (not yet detected): they pass the
    junction behind it at the platoon gap, count toward the platoon size and make its maneuver.
    """

    vehicle_id: str
    table: ArrivalTable | None
    route_edges: tuple[str, ...] = ()
    passed_at_s: float | None = None
    members_ahead: int = 0
    committed_to: str | None = None
    order_s: float | None = None
    credited_m: float = 0.0
    tail: int = 0


@dataclass(frozen=True)
class PlannedPlatoon:
    """A block of vehicles passing the junction in order at ``arrival_s`` (absolute, s)."""

    vehicle_ids: tuple[str, ...]
    arrival_s: tuple[float, ...]
    delta_f1_g: tuple[float, ...]
    delta_f2_g: tuple[float, ...]
    anchored: bool = False
    late_s: tuple[float, ...] = ()

    def lag_s(self, k: int) -> float:
        """How long (s) member ``k`` passes after its slot (> 0: it joins by chasing after the junction)."""
        return self.late_s[k] if self.late_s else 0.0


@dataclass(frozen=True)
class PairingResult:
    platoons: tuple[PlannedPlatoon, ...]
    delta_f1_g: float
    delta_f2_g: float
    step_s: float

    @property
    def delta_g(self) -> float:
        return self.delta_f1_g + self.delta_f2_g

    def assignments(self) -> dict[str, tuple[PlannedPlatoon, int]]:
        """vehicle id -> (its platoon, its position in it)."""
        return {vid: (p, k) for p in self.platoons for k, vid in enumerate(p.vehicle_ids)}


@dataclass(frozen=True, eq=False)
class PairingGrid:
    """The discretised problem the DP (and a brute-force check) solve.

    ``single[i]``, ``lead[i]``, ``member[i]``: ΔF1 (g) of vehicle i passing at each grid time in that
    role (+inf where not allowed); ``follow[i]``: ΔF2 of i behind i-1; ``ahead[i]``: members ahead.
    """

    times_s: np.ndarray
    vehicle_ids: tuple[str, ...]
    single: np.ndarray
    lead: np.ndarray
    member: np.ndarray
    follow: np.ndarray
    ahead: np.ndarray
    gap_steps: int
    anchored: bool = False
    bonus: np.ndarray | None = None
    earliest_s: np.ndarray | None = None  # absolute earliest passage of each vehicle
    first_follow: np.ndarray | None = None  # follow, plus the leader's saving when i is a first follower
    weight: np.ndarray | None = None  # platoon places of each vehicle: 1 + its tail (None: 1 each)

    def weights(self) -> np.ndarray:
        """Platoon places each vehicle takes (itself and its tail)."""
        return np.ones(len(self.vehicle_ids), dtype=int) if self.weight is None else self.weight


def build_grid(now_s: float, vehicles: Sequence[PairingVehicle], settings: PairingSettings) -> PairingGrid:
    """Order ``vehicles`` first-in-first-out and price every role at every grid time."""
    anchors = [v for v in vehicles if v.passed_at_s is not None]
    if len(anchors) > 1:
        raise ValueError("at most one anchor (the last vehicle past the junction) per pairing")
    movers = sorted(
        (v for v in vehicles if v.passed_at_s is None),
        key=lambda v: (
            v.order_s if v.order_s is not None else now_s + v.table.baseline_duration_s,
            v.vehicle_id,
        ),
    )
    ordered = anchors + movers
    step = settings.step_s
    gap_steps = settings.gap_steps
    start = anchors[0].passed_at_s if anchors else now_s + min(v.table.earliest_s for v in movers)
    end = max([now_s + v.table.latest_s for v in movers] + [start])
    end += (settings.max_platoon_size - 1) * settings.gap_s + step
    times = start + step * np.arange(int(np.ceil((end - start) / step)) + 1)
    n, g = len(ordered), len(times)
    single = np.full((n, g), np.inf)
    lead = np.full((n, g), np.inf)
    member = np.full((n, g), np.inf)
    rel = times - now_s  # non-decreasing: each window below is a slice of it
    for i, v in enumerate(ordered):
        if v.passed_at_s is not None:
            single[i, 0] = lead[i, 0] = 0.0
            continue
        _member_row(v.table, rel, step / 2, member[i])
        base = int(np.argmin(np.abs(rel - v.table.baseline_duration_s)))
        single[i, base] = 0.0
        # lead: the member row from the first time no earlier than the baseline (less half a step)
        first = int(np.searchsorted(rel, v.table.baseline_duration_s - step / 2, side="left"))
        lead[i, first:] = member[i, first:]
    follow = np.zeros(n)
    bonus = np.zeros(n)
    earliest = np.array([v.passed_at_s if v.table is None else now_s + v.table.earliest_s for v in ordered])
    shared_m = [0.0] * n
    late_rows: list[int] = []
    late_f1: list[float] = []
    late_credited: list[float] = []
    for i in range(1, n):
        shared = shared_m[i] = settings.shared_after_junction_m(
            ordered[i - 1].route_edges, ordered[i].route_edges
        )
        credited = max(shared - ordered[i].credited_m, 0.0) if ordered[i].credited_m > 0 else shared
        follow[i] = platoon_saving_g(credited, settings) + settings.join_cost_g + settings.member_margin_g
        if shared <= 0:  # no common road after the junction: i cannot platoon behind i - 1
            member[i] = np.inf
            continue
        if settings.late_join_s > 0 and ordered[i].table is not None:
            late_rows.append(i)
            late_f1.append(_delta_f1_earliest_g(ordered[i].table))
            late_credited.append(credited)
        if ordered[i].committed_to is not None and ordered[i].committed_to == ordered[i - 1].vehicle_id:
            bonus[i] = settings.keep_bonus_g
            follow[i] -= settings.keep_bonus_g
    if late_rows:  # every late member's chase priced at once (elementwise, as row by row)
        rows = np.array(late_rows)
        late = late_member_cost_g(
            earliest[rows, None] - times,
            np.array(late_f1)[:, None],  # type: ignore[arg-type]
            np.array(late_credited)[:, None],  # type: ignore[arg-type]
            settings,
        )
        late[times >= earliest[rows, None] - step / 2] = np.inf
        member[rows] = np.minimum(member[rows], late)
    if settings.value_of_time_g_per_s > 0:  # price each second of delay against the uncoordinated arrival
        for i, v in enumerate(ordered):
            if v.table is not None:
                delay_g = settings.value_of_time_g_per_s * (times - now_s - v.table.baseline_duration_s)
                member[i] += delay_g
                lead[i] += delay_g
    ahead = np.array([v.members_ahead for v in ordered], dtype=int)
    weight = np.array([1 + v.tail for v in ordered], dtype=int)
    for i in np.flatnonzero(weight > 1):  # its tail drives the same maneuver behind it
        member[i] *= weight[i]
        lead[i] *= weight[i]
    first_follow = None
    if settings.lead_saving_g_per_m or settings.member_margin_g:
        # a platoon's first follower also earns its leader's saving and carries no member margin
        first_follow = follow - settings.lead_saving_g_per_m * np.asarray(shared_m) - settings.member_margin_g
    return PairingGrid(
        times,
        tuple(v.vehicle_id for v in ordered),
        single,
        lead,
        member,
        follow,
        ahead,
        gap_steps,
        bool(anchors),
        bonus,
        earliest,
        first_follow,
        weight if (weight > 1).any() else None,
    )


def _member_row(table: ArrivalTable, rel_s: np.ndarray, tol_s: float, out: np.ndarray) -> None:
    """``out`` (all +inf) set to ``table.delta_fuel_g(rel_s, tol_s)`` inside the widened window.

    ``rel_s`` is non-decreasing, so the window is one slice of it; ``np.interp`` prices each point
    on its own, so the slice's values are those of the whole row.
    """
    lo, hi = table.window(rel_s, tol_s)
    if lo >= hi:
        return
    if len(table.duration_s) == 1:
        out[lo:hi] = float(table.fuel_g[0]) - table.baseline_fuel_g
    else:
        np.subtract(
            np.interp(rel_s[lo:hi], table.duration_s, table.fuel_g), table.baseline_fuel_g, out=out[lo:hi]
        )


def _delta_f1_earliest_g(table: ArrivalTable) -> float:
    """``table.delta_fuel_g(table.earliest_s)``: the first fuel where the first duration is distinct."""
    if len(table.duration_s) == 1 or table.duration_s[1] > table.duration_s[0]:
        return float(table.fuel_g[0] - table.baseline_fuel_g)
    return float(table.delta_fuel_g(table.earliest_s))


def solve_pairing(
    now_s: float, vehicles: Sequence[PairingVehicle], settings: PairingSettings
) -> PairingResult:
    """The optimal platoons and meeting times for ``vehicles`` approaching one junction at ``now_s``."""
    if not [v for v in vehicles if v.passed_at_s is None]:
        return PairingResult((), 0.0, 0.0, settings.step_s)
    grid = build_grid(now_s, vehicles, settings)
    blocks = solve_grid(grid, settings.max_platoon_size)
    platoons = []
    f1_total = f2_total = 0.0
    weight = grid.weights()
    for first, size, lead_t in blocks:
        ids, times, f1, f2, late = [], [], [], [], []
        t = lead_t
        for k in range(size):
            i = first + k
            if k > 0:
                t += int(weight[i - 1]) * grid.gap_steps
            lag = float(grid.earliest_s[i] - grid.times_s[t]) if k > 0 else 0.0
            late.append(lag if lag > settings.step_s / 2 else 0.0)
            cost = grid.single[i, t] if size == 1 else (grid.lead[i, t] if k == 0 else grid.member[i, t])
            ids.append(grid.vehicle_ids[i])
            times.append(float(grid.times_s[t]))
            f1.append(float(cost))
            first_follower = k == 1 and grid.ahead[first] == 0
            f2.append(float(_follow(grid, i, first_follower) + grid.bonus[i]) if k > 0 else 0.0)
        f1_total += sum(f1)
        f2_total += sum(f2)
        platoons.append(
            PlannedPlatoon(
                tuple(ids), tuple(times), tuple(f1), tuple(f2), grid.anchored and first == 0, tuple(late)
            )
        )
    return PairingResult(tuple(platoons), f1_total, f2_total, settings.step_s)


def _follow(grid: PairingGrid, i: int, first_follower: bool) -> float:
    """ΔF2 of vehicle i behind i − 1; a platoon's first follower also earns its leader's saving."""
    if first_follower and grid.first_follow is not None:
        return float(grid.first_follow[i])
    return float(grid.follow[i])
