"""Per-vehicle fuel ledger: SUMO's own fuel every step, split by zone, with the platooning saving η.

Every step the executor reads ``vehicle.getFuelConsumption`` (mg/s over the last step) for every
vehicle in the network and books ``rate × step_length`` here, exactly as SUMO's emission device sums
it: nothing in the step a vehicle is inserted (it did not move), and for the step a vehicle leaves
the network in -- when it can no longer be queried -- its previous step's fuel once more.

Zones: each junction has a *coordination zone* (from its D1 detectors to the junction, both
approaches) and a *cruising zone* (D2 after it along the mainline). Per junction, fuel in each of its
two zones is kept on its own (zones of different junctions may overlap). Each vehicle's fuel is also
split into exactly one of: coordination zone (any junction), else cruising zone (any junction), else
elsewhere. A step in which a vehicle crosses a zone boundary is split between the two sides in
proportion to the distance driven on each (SUMO moves a vehicle ``v × step`` per step), so zone
fuel does not jump by a whole step at the boundaries.

How η is applied (SUMO does not model drag reduction): SUMO's fuel is always recorded unchanged as
*raw* fuel. A trailing platoon member that is *platooned* at the end of a step -- SUMO reports the
member directly ahead on its lane is its predecessor in the platoon, within ``r2_m`` bumper to bumper
-- is credited ``η × raw`` for that step, so its *effective* fuel is ``(1 − η) × raw`` for the step.
Platoon leaders, members still catching up or further than ``r2_m`` back, and every other vehicle
have effective = raw. The saving is booked in the zones the step's fuel is booked in, so zone
splits hold for both raw and effective fuel. This departs from the paper only in that the paper
applies η over the whole cruising distance D2 (ΔF2 = −η·θ·D2) while here it applies only while the
gap really is at most ``r2_m``, anywhere in the network.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

ELSEWHERE, COORDINATION, CRUISE = 0, 1, 2
ZONE_NAMES: tuple[str, str, str] = ("elsewhere", "d1", "d2")
_EMPTY = np.zeros(0, dtype=np.intp)


def zone_index(kind: int, junction_index: int) -> int:
    """Index of one junction's COORDINATION or CRUISE zone among all zones (two per junction)."""
    return 2 * junction_index + kind - 1


class FuelLedger:
    """Accumulates raw and effective fuel (mg) per vehicle slot, per zone and per junction.

    Vehicles get a slot when they first appear (:meth:`add`); per-step calls take numpy arrays of
    slots, so per-step Python work does not loop over vehicles. A step is booked as
    :meth:`begin_step` (all vehicles' rates), :meth:`skip_departures`, :meth:`mark_platooned`,
    :meth:`set_members` (vehicles inside each zone), :meth:`crossings` / :meth:`set_inside_fraction`
    (boundary steps), then :meth:`end_step`. :meth:`book_arrivals` runs before the next step.
    """

    def __init__(self, step_length_s: float, eta: float, n_junctions: int, capacity: int = 256) -> None:
        self.step_length_s = float(step_length_s)
        self.eta = float(eta)
        self.n_zones = 2 * n_junctions
        self.slot_of: dict[str, int] = {}
        self.ids: list[str] = []
        self._coord = np.arange(0, self.n_zones, 2)
        self._cruise = np.arange(1, self.n_zones, 2)
        self._alloc(max(int(capacity), 16))
        self._junction_raw = np.zeros(self.n_zones)  # mg per zone index
        self._junction_saved = np.zeros(self.n_zones)
        self._platooned = _EMPTY
        self._prev_members: list[np.ndarray] = [_EMPTY] * self.n_zones
        self._members: list[list[np.ndarray]] = [[] for _ in range(self.n_zones)]
        self._exiting: list[np.ndarray] = [_EMPTY] * self.n_zones
        self._step_no = 0

    def _alloc(self, cap: int, old: FuelLedger | None = None) -> None:
        per_slot = {
            "_raw": np.zeros((cap, 3)),  # mg per vehicle and class (ZONE_NAMES order)
            "_saved": np.zeros((cap, 3)),  # mg credited by η
            "_step": np.zeros(cap),  # this step's raw mg per slot
            "_step_saved": np.zeros(cap),
            "_last_class": np.zeros(cap, dtype=np.int8),
            "_present": np.full(cap, -1, dtype=np.int64),  # step number the slot was last in the network
        }
        per_zone = {
            "_inside": np.zeros((self.n_zones, cap), dtype=bool),
            "_was_inside": np.zeros((self.n_zones, cap), dtype=bool),
            "_weight": np.zeros((self.n_zones, cap)),
        }
        for name, arr in per_slot.items():
            if old is not None:
                prev = getattr(self, name)
                arr[: prev.shape[0]] = prev
            setattr(self, name, arr)
        for name, arr in per_zone.items():
            if old is not None:
                prev = getattr(self, name)
                arr[:, : prev.shape[1]] = prev
            setattr(self, name, arr)

    # ---------------------------------------------------------------- slots
    def add(self, vehicle_id: str) -> int:
        """The slot of ``vehicle_id``, created on first sight."""
        slot = self.slot_of.get(vehicle_id)
        if slot is not None:
            return slot
        slot = len(self.ids)
        self.slot_of[vehicle_id] = slot
        self.ids.append(vehicle_id)
        if slot >= self._step.shape[0]:
            self._alloc(2 * self._step.shape[0], old=self)
        return slot

    def slots(self, vehicle_ids: Sequence[str]) -> np.ndarray:
        """Slots of already known vehicles, as an index array."""
        return np.fromiter(map(self.slot_of.__getitem__, vehicle_ids), dtype=np.intp, count=len(vehicle_ids))

    # ---------------------------------------------------------------- one step
    def begin_step(self, slots: np.ndarray, rates_mg_s: np.ndarray) -> None:
        """Book this step's SUMO fuel rates (mg/s) of every vehicle in the network (``slots``)."""
        self._step_no += 1
        self._step[slots] = rates_mg_s * self.step_length_s
        self._present[slots] = self._step_no

    def skip_departures(self, slots: np.ndarray) -> None:
        """Vehicles inserted in this step did not move: SUMO's emission device books nothing for them."""
        self._step[slots] = 0.0

    def book_arrivals(self, slots: np.ndarray) -> None:
        """Vehicles that left the network in the step just made: book their previous step once more.

        SUMO computes a leaving vehicle's fuel for the step it leaves in, but the vehicle can no
        longer be queried; its previous step's fuel, in the class it was in then, stands in for it.
        """
        self._raw[slots, self._last_class[slots]] += self._step[slots]

    def mark_platooned(self, slots: np.ndarray) -> None:
        """Credit η of this step's fuel to the trailing platoon members in ``slots``."""
        self._platooned = slots
        self._step_saved[slots] = self.eta * self._step[slots]

    def set_members(self, zone: int, slots: np.ndarray) -> None:
        """Vehicles in ``slots`` are inside zone ``zone`` (see :func:`zone_index`) at the end of the step."""
        if slots.size:
            self._inside[zone, slots] = True
            self._weight[zone, slots] = 1.0
            self._members[zone].append(slots)

    def _current(self, z: int) -> np.ndarray:
        parts = self._members[z]
        if len(parts) > 1:
            self._members[z] = parts = [np.concatenate(parts)]
        return parts[0] if parts else _EMPTY

    def crossings(self) -> list[tuple[int, np.ndarray, np.ndarray]]:
        """``(zone, entered, left)``: slots that entered / left each zone in this step.

        Vehicles that left the network are not counted as leaving. Call :meth:`set_inside_fraction`
        for the others, else entering counts the whole step inside and leaving none of it.
        """
        out = []
        for z in range(self.n_zones):
            now = self._current(z)
            prev = self._prev_members[z]
            entered = now[~self._was_inside[z, now]] if now.size else now
            left = (
                prev[~self._inside[z, prev] & (self._present[prev] == self._step_no)] if prev.size else prev
            )
            self._exiting[z] = left
            if entered.size or left.size:
                out.append((z, entered, left))
        return out

    def set_inside_fraction(self, zone: int, slots: np.ndarray, fraction: np.ndarray) -> None:
        """The share of this step's distance each vehicle in ``slots`` drove inside ``zone``."""
        self._weight[zone, slots] = np.clip(fraction, 0.0, 1.0)

    def end_step(self, slots: np.ndarray) -> None:
        """Add the step to the zone totals of each junction and to each vehicle's classes."""
        step, saved = self._step, self._step_saved
        has_saving = self._platooned.size > 0
        touched: list[np.ndarray] = []
        for z in range(self.n_zones):
            now = self._current(z)
            left = self._exiting[z]
            booked = np.concatenate([now, left]) if left.size else now
            if booked.size:
                w = self._weight[z, booked]
                self._junction_raw[z] += float(w @ step[booked])
                if has_saving:
                    self._junction_saved[z] += float(w @ saved[booked])
                touched.append(booked)
        self._raw[slots, ELSEWHERE] += step[slots]
        self._last_class[slots] = ELSEWHERE
        if touched:
            zs = np.unique(np.concatenate(touched))
            d1 = self._weight[self._coord][:, zs].max(axis=0)
            d2 = np.minimum(self._weight[self._cruise][:, zs].max(axis=0), 1.0 - d1)
            for k, share in ((COORDINATION, d1), (CRUISE, d2)):
                self._raw[zs, k] += share * step[zs]
                self._raw[zs, ELSEWHERE] -= share * step[zs]
            self._last_class[zs] = np.where(d1 >= 0.5, COORDINATION, np.where(d2 >= 0.5, CRUISE, ELSEWHERE))
        if has_saving:
            p = self._platooned
            self._saved[p, ELSEWHERE] += saved[p]
            if touched:
                ps = np.intersect1d(p, zs)
                if ps.size:
                    d1p = self._weight[self._coord][:, ps].max(axis=0)
                    d2p = np.minimum(self._weight[self._cruise][:, ps].max(axis=0), 1.0 - d1p)
                    for k, share in ((COORDINATION, d1p), (CRUISE, d2p)):
                        self._saved[ps, k] += share * saved[ps]
                        self._saved[ps, ELSEWHERE] -= share * saved[ps]
            saved[p] = 0.0
            self._platooned = _EMPTY
        for z in range(self.n_zones):
            now = self._current(z)
            prev = self._prev_members[z]
            self._was_inside[z, prev] = False
            self._was_inside[z, now] = True
            self._inside[z, now] = False
            self._weight[z, now] = 0.0
            self._weight[z, self._exiting[z]] = 0.0
            self._prev_members[z] = now
            self._members[z] = []
            self._exiting[z] = _EMPTY

    # ---------------------------------------------------------------- totals (grams)
    @property
    def n_vehicles(self) -> int:
        return len(self.ids)

    def vehicle_raw_g(self) -> np.ndarray:
        """Raw fuel (g) per slot and class, shape ``(n_vehicles, 3)`` in :data:`ZONE_NAMES` order."""
        return self._raw[: self.n_vehicles] / 1000.0

    def vehicle_effective_g(self) -> np.ndarray:
        """Effective fuel (g, η applied) per slot and class, shape ``(n_vehicles, 3)``."""
        n = self.n_vehicles
        return (self._raw[:n] - self._saved[:n]) / 1000.0

    def junction_raw_g(self, kind: int) -> np.ndarray:
        """Raw fuel (g) in the ``kind`` zone (COORDINATION or CRUISE) of each junction, all vehicles."""
        return self._junction_raw[kind - 1 :: 2] / 1000.0

    def junction_effective_g(self, kind: int) -> np.ndarray:
        """Effective fuel (g) in the ``kind`` zone of each junction, all vehicles."""
        return (self._junction_raw[kind - 1 :: 2] - self._junction_saved[kind - 1 :: 2]) / 1000.0
