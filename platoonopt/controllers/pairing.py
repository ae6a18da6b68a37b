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
programme below enumerates every partition into contiguous blocks and every meeting time on a time
grid of step ``grid_step_s`` (``gap_s`` a multiple of it), with the FIFO coupling "a block's leader
passes no earlier than the previous block's last member" carried in the state (last passage time),
so it returns the exact optimum over that grid: O(n · max_platoon_size · grid) time. Where routes
or start states differ, a cross-branch swap can in principle pay; FIFO is then a stated restriction.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from platoonopt.controllers.downstream import late_member_cost_g, platoon_saving_g, shared_after_junction_m
from platoonopt.controllers.maneuver import ArrivalTable
from platoonopt.errors import ConfigError, check_range


class InfeasiblePairing(RuntimeError):
    """No assignment satisfies every vehicle's window and the FIFO order."""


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

    def __post_init__(self) -> None:
        check_range("gap_s", self.gap_s, 0, None)
        check_range("max_platoon_size", self.max_platoon_size, 1, None)
        check_range("eta", self.eta, 0, 1, hi_open=True)
        check_range("theta_g_per_m", self.theta_g_per_m, 0, None)
        check_range("d2_m", self.d2_m, 0, None)
        check_range("grid_step_s", self.grid_step_s, 0, None, lo_open=True)
        check_range("late_join_s", self.late_join_s, 0, None)
        check_range("value_of_time_g_per_s", self.value_of_time_g_per_s, 0, None)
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
        )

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


@dataclass(frozen=True)
class PairingVehicle:
    """One vehicle to pair: its arrival table (durations from ``now_s``) and route.

    An *anchor* is the last vehicle that already passed the junction (``passed_at_s`` set, no table),
    so that members still approaching can complete its platoon; ``members_ahead`` counts the
    platoon members in front of it. ``committed_to`` names the predecessor the vehicle was already
    told to follow: keeping that link earns ``PairingSettings.keep_bonus_g`` (hysteresis against
    re-planning churn; 0 makes the pairing the pure fuel optimum). ``order_s`` fixes the vehicle's
    place in the FIFO order (its detection time, so the order stays put while vehicles manoeuvre);
    without it, vehicles are ordered by uncoordinated arrival.
    """

    vehicle_id: str
    table: ArrivalTable | None
    route_edges: tuple[str, ...] = ()
    passed_at_s: float | None = None
    members_ahead: int = 0
    committed_to: str | None = None
    order_s: float | None = None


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
    for i, v in enumerate(ordered):
        if v.passed_at_s is not None:
            single[i, 0] = lead[i, 0] = 0.0
            continue
        rel = times - now_s
        member[i] = v.table.delta_fuel_g(rel, tol_s=step / 2)
        base = int(np.argmin(np.abs(rel - v.table.baseline_duration_s)))
        single[i, base] = 0.0
        lead[i] = np.where(rel >= v.table.baseline_duration_s - step / 2, member[i], np.inf)
    follow = np.zeros(n)
    bonus = np.zeros(n)
    earliest = np.array([v.passed_at_s if v.table is None else now_s + v.table.earliest_s for v in ordered])
    for i in range(1, n):
        shared = shared_after_junction_m(ordered[i - 1].route_edges, ordered[i].route_edges, settings)
        follow[i] = platoon_saving_g(shared, settings) + settings.join_cost_g
        if shared <= 0:  # no common road after the junction: i cannot platoon behind i - 1
            member[i] = np.inf
            continue
        if settings.late_join_s > 0 and ordered[i].table is not None:
            f1_earliest = float(ordered[i].table.delta_fuel_g(ordered[i].table.earliest_s))
            late = late_member_cost_g(earliest[i] - times, f1_earliest, shared, settings)
            late[times >= earliest[i] - step / 2] = np.inf
            member[i] = np.minimum(member[i], late)
        if ordered[i].committed_to is not None and ordered[i].committed_to == ordered[i - 1].vehicle_id:
            bonus[i] = settings.keep_bonus_g
            follow[i] -= settings.keep_bonus_g
    if settings.value_of_time_g_per_s > 0:  # price each second of delay against the uncoordinated arrival
        for i, v in enumerate(ordered):
            if v.table is not None:
                delay_g = settings.value_of_time_g_per_s * (times - now_s - v.table.baseline_duration_s)
                member[i] += delay_g
                lead[i] += delay_g
    ahead = np.array([v.members_ahead for v in ordered], dtype=int)
    first_follow = None
    if settings.lead_saving_g_per_m:
        shared_m = [0.0] + [
            shared_after_junction_m(ordered[i - 1].route_edges, ordered[i].route_edges, settings)
            for i in range(1, n)
        ]
        first_follow = follow - settings.lead_saving_g_per_m * np.asarray(shared_m)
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
    )


def solve_grid(grid: PairingGrid, max_platoon_size: int) -> list[tuple[int, int, int]]:
    """Exact DP over contiguous blocks; returns blocks as (first index, size, leader grid index).

    ``best[j][t]``: least cost of placing vehicles 0..j-1 with vehicle j-1 passing at grid time t.
    A block j..j+m-1 with leader at t puts member k at t + k·gap_steps; it may follow a placement
    of 0..j-1 whose last passage is at or before t (prefix minimum of ``best[j]``).

    The blocks are grown one vehicle at a time: when vehicle i is placed, each open block (led by
    an earlier vehicle, i its last member) holds two rows by i's passage time, the prefix cost
    before its leader and the block's cost so far, so every block ending at i is priced by a few
    whole-array operations. A block that is infinite everywhere stays so as it grows, and is
    dropped. Ties go to the block with the earliest leader, as in a scan over leaders in order.
    """
    n, g = grid.single.shape
    gs = grid.gap_steps
    best = np.full((n + 1, g), np.inf)
    size_at = np.zeros((n + 1, g), dtype=int)
    lead_at = np.zeros((n + 1, g), dtype=int)
    prefix_arg = np.zeros((n + 1, g), dtype=int)
    cols = np.arange(g)
    # open blocks, earliest leader first: prefix cost, block cost, members after the leader, size cap
    avail_k = np.empty((0, g))
    block_k = np.empty((0, g))
    ks = np.empty(0, dtype=int)
    room = np.empty(0, dtype=int)
    for i in range(n):
        if i == 0:
            avail = np.zeros(g)
        else:
            avail = np.minimum.accumulate(best[i])
            idx = np.where(best[i] == avail, cols, 0)
            prefix_arg[i] = np.maximum.accumulate(idx)
        # every open block grows by vehicle i, gs grid steps behind its previous last member
        grow = ks + 2 <= room
        avail_k, block_k, ks, room = avail_k[grow], block_k[grow], ks[grow] + 1, room[grow]
        block_cost = avail_k
        if len(ks):
            avail_k = _shifted(avail_k, gs)
            follow = np.full(len(ks), grid.follow[i])
            if grid.first_follow is not None:  # a platoon's first follower also earns its leader's saving
                follow[(ks == 1) & (room == max_platoon_size)] = grid.first_follow[i]
            block_k = _shifted(block_k, gs) + grid.member[i] + follow[:, None]
            block_cost = avail_k + block_k
            live = np.isfinite(block_cost).any(axis=1)
            if not live.all():
                avail_k, block_k, ks, room = avail_k[live], block_k[live], ks[live], room[live]
                block_cost = block_cost[live]
        # candidates for best[i + 1]: the blocks ending at i (earliest leader first), then i alone
        single = avail + grid.single[i] if grid.ahead[i] < max_platoon_size else np.full(g, np.inf)
        if len(ks):
            cand = np.concatenate([block_cost, single[None, :]])
            pick = np.argmin(cand, axis=0)
            value = cand[pick, cols]
            k = np.append(ks, 0)[pick]
        else:
            value, k = single, np.zeros(g, dtype=int)
        found = np.isfinite(value)
        best[i + 1] = value
        size_at[i + 1] = np.where(found, k + 1, 0)
        lead_at[i + 1] = np.where(found, cols - k * gs, 0)
        # i opens a block of its own (led by i), if it may have followers
        cap = max_platoon_size - int(grid.ahead[i])
        if cap >= 2:
            avail_k = np.concatenate([avail_k, avail[None, :]])
            block_k = np.concatenate([block_k, grid.lead[i][None, :]])
            ks, room = np.append(ks, 0), np.append(room, cap)
    if not np.isfinite(best[n]).any():
        raise InfeasiblePairing(f"no FIFO-feasible plan for {n} vehicles")
    blocks: list[tuple[int, int, int]] = []
    j, t = n, int(np.argmin(best[n]))
    while j > 0:
        m, lead_t = int(size_at[j, t]), int(lead_at[j, t])
        blocks.append((j - m, m, lead_t))
        j -= m
        if j > 0:
            t = int(prefix_arg[j, lead_t])
    return blocks[::-1]


def _shifted(rows: np.ndarray, steps: int) -> np.ndarray:
    """``rows`` moved ``steps`` grid steps later (+inf where nothing moves in)."""
    if steps == 0:
        return rows
    out = np.full(rows.shape, np.inf)
    out[:, steps:] = rows[:, :-steps]
    return out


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
    for first, size, lead_t in blocks:
        ids, times, f1, f2, late = [], [], [], [], []
        for k in range(size):
            i, t = first + k, lead_t + k * grid.gap_steps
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
