"""Per-vehicle fuel ledger: SUMO's own fuel every step, split by zone, with the platooning saving η.

Every step the executor reads ``vehicle.getFuelConsumption`` (mg/s over the last step) for every
vehicle in the network and books ``rate × step_length`` here, exactly as SUMO's emission device sums
it: nothing in the step a vehicle is inserted (it did not move), and for the step a vehicle leaves
the network in -- when it can no longer be queried -- its previous step's fuel once more.

Zones: each junction has a *coordination zone* (from its D1 detectors to the junction, both
approaches) and a *cruising zone* (D2 after it along the mainline). The ledger keeps each vehicle's
cumulative fuel and, when the vehicle crosses a zone boundary (an induction loop, see
:mod:`platoonopt.sumo.boundaries`), opens or closes an interval of that cumulative fuel. The step
in which the crossing happens is split at SUMO's interpolated crossing time, so zone fuel does not
jump by a whole step at the boundaries. Per junction, fuel in each of its two zones is the sum of
its intervals (zones of different junctions may overlap). Each vehicle's fuel is also split into
exactly one of: coordination zone (any junction), else cruising zone (any junction), else elsewhere,
by the union of its intervals (cumulative fuel is non-decreasing in time, so interval arithmetic on
it is arithmetic on time).

How η is applied (SUMO does not model drag reduction): SUMO's fuel is always recorded unchanged as
*raw* fuel. A trailing platoon member that is *platooned* at the end of a step -- SUMO reports the
member directly ahead on its lane is its predecessor in the platoon, within ``r2_m`` bumper to bumper
-- is credited ``η × raw`` for that step, so its *effective* fuel is ``(1 − η) × raw`` for the step.
Platoon leaders, members still catching up or further than ``r2_m`` back, and every other vehicle
have effective = raw. Credits accumulate like fuel and are split into the same zones, so zone splits
hold for both raw and effective fuel. This departs from the paper only in that the paper applies η
over the whole cruising distance D2 (ΔF2 = −η·θ·D2) while here it applies only while the gap really
is at most ``r2_m``, anywhere in the network.

Battery energy (electric powertrain): the executor also reads ``vehicle.getElectricityConsumption``
(Wh/s over the last step) and books it with :meth:`FuelLedger.book_energy` by the same rules, per
vehicle only. It is negative while a vehicle recuperates, so it has no zone split (zone intervals
need a non-decreasing cumulative), and it gets no η credit: SUMO's Energy model lowers the energy of
a drafting truck through the drag-reduced band types its platoon manager switches it to
(:mod:`platoonopt.scenario.drafting`). In that mode the closed loop builds the ledger with η = 0,
so no fuel is credited either: every saving is what SUMO computes.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

ELSEWHERE, COORDINATION, CRUISE = 0, 1, 2
ZONE_NAMES: tuple[str, str, str] = ("elsewhere", "d1", "d2")


def zone_index(kind: int, junction_index: int) -> int:
    """Index of one junction's COORDINATION or CRUISE zone among all zones (two per junction)."""
    return 2 * junction_index + kind - 1


class FuelLedger:
    """Cumulative raw fuel and η credits (mg) per vehicle slot, with zone intervals on them.

    Vehicles get a slot when they first appear (:meth:`add`); per-step calls take numpy arrays of
    slots, so per-step Python work does not loop over vehicles. Per step: :meth:`book_arrivals` (for
    the vehicles gone since the previous step), :meth:`begin_step`, :meth:`mark_platooned`, then
    :meth:`enter` / :meth:`leave` for the boundary crossings of the step.
    """

    def __init__(self, step_length_s: float, eta: float, n_junctions: int, capacity: int = 256) -> None:
        self.step_length_s = float(step_length_s)
        self.eta = float(eta)
        self.n_zones = 2 * n_junctions
        self.slot_of: dict[str, int] = {}
        self.ids: list[str] = []
        cap = max(int(capacity), 16)
        self._cum = np.zeros(cap)  # raw mg so far
        self._cum_saved = np.zeros(cap)  # η credits so far
        self._step = np.zeros(cap)  # the last step's raw mg
        self._step_saved = np.zeros(cap)
        self._cum_wh = np.zeros(cap)  # battery energy so far (Wh, electric powertrain)
        self._step_wh = np.zeros(cap)
        self._open: dict[tuple[int, int], tuple[float, float]] = {}
        self._closed: dict[int, list[tuple[int, float, float, float, float]]] = {}
        self._zone_raw = np.zeros(self.n_zones)
        self._zone_saved = np.zeros(self.n_zones)
        self._saving_now = np.zeros(0, dtype=np.intp)

    # ---------------------------------------------------------------- slots
    def add(self, vehicle_id: str) -> int:
        """The slot of ``vehicle_id``, created on first sight."""
        slot = self.slot_of.get(vehicle_id)
        if slot is not None:
            return slot
        slot = len(self.ids)
        self.slot_of[vehicle_id] = slot
        self.ids.append(vehicle_id)
        if slot >= self._cum.shape[0]:
            for name in ("_cum", "_cum_saved", "_step", "_step_saved", "_cum_wh", "_step_wh"):
                old = getattr(self, name)
                new = np.zeros(2 * old.shape[0])
                new[: old.shape[0]] = old
                setattr(self, name, new)
        return slot

    def slots(self, vehicle_ids: Sequence[str]) -> np.ndarray:
        """Slots of already known vehicles, as an index array."""
        return np.fromiter(map(self.slot_of.__getitem__, vehicle_ids), dtype=np.intp, count=len(vehicle_ids))

    # ---------------------------------------------------------------- one step
    def begin_step(
        self, slots: np.ndarray, rates_mg_s: np.ndarray, departed: np.ndarray | None = None
    ) -> None:
        """Book this step's SUMO fuel rates (mg/s) of every vehicle in the network (``slots``).

        ``departed`` vehicles were inserted in this step and did not move: SUMO's emission device
        books nothing for them, nor does the ledger.
        """
        self._step[slots] = rates_mg_s * self.step_length_s
        if departed is not None and departed.size:
            self._step[departed] = 0.0
        self._cum[slots] += self._step[slots]
        if self._saving_now.size:
            self._step_saved[self._saving_now] = 0.0
            self._saving_now = np.zeros(0, dtype=np.intp)

    def book_energy(
        self, slots: np.ndarray, rates_wh_s: np.ndarray, departed: np.ndarray | None = None
    ) -> None:
        """Book this step's SUMO electricity rates (Wh/s) like :meth:`begin_step` books fuel."""
        self._step_wh[slots] = rates_wh_s * self.step_length_s
        if departed is not None and departed.size:
            self._step_wh[departed] = 0.0
        self._cum_wh[slots] += self._step_wh[slots]

    def mark_platooned(self, slots: np.ndarray) -> None:
        """Credit η of this step's fuel to the trailing platoon members in ``slots``."""
        self._step_saved[slots] = self.eta * self._step[slots]
        self._cum_saved[slots] += self._step_saved[slots]
        self._saving_now = slots

    def book_arrivals(self, slots: np.ndarray) -> None:
        """Vehicles that left the network in the step just made: book their previous step once more.

        SUMO computes a leaving vehicle's fuel for the step it leaves in, but the vehicle can no
        longer be queried; its previous step's fuel stands in for it. Their open zone intervals close.
        """
        self._cum[slots] += self._step[slots]
        self._cum_wh[slots] += self._step_wh[slots]
        for slot in slots.tolist():
            self.close_all(slot)

    def _at(self, slot: int, after_s: float) -> tuple[float, float]:
        """Cumulative (raw, credit) at a moment ``after_s`` before the end of the current step."""
        share = min(max(after_s / self.step_length_s, 0.0), 1.0)
        return (
            self._cum[slot] - share * self._step[slot],
            self._cum_saved[slot] - share * self._step_saved[slot],
        )

    def enter(self, slot: int, zone: int, after_s: float = 0.0) -> bool:
        """``slot`` entered ``zone`` ``after_s`` before the end of this step; False if already inside."""
        key = (slot, zone)
        if key in self._open:
            return False
        self._open[key] = self._at(slot, after_s)
        return True

    def leave(self, slot: int, zone: int, after_s: float = 0.0) -> bool:
        """``slot`` left ``zone`` ``after_s`` before the end of this step; False if it was not inside."""
        start = self._open.pop((slot, zone), None)
        if start is None:
            return False
        end = self._at(slot, after_s)
        self._close(slot, zone, start, end)
        return True

    def inside(self, slot: int, zone: int) -> bool:
        return (slot, zone) in self._open

    def close_all(self, slot: int) -> None:
        """Close every zone interval of ``slot`` now (it left the network, teleported, or the run ended)."""
        for zone in range(self.n_zones):
            start = self._open.pop((slot, zone), None)
            if start is not None:
                self._close(slot, zone, start, (self._cum[slot], self._cum_saved[slot]))

    def finish(self) -> None:
        """Close every open interval (end of the run)."""
        for slot, _zone in list(self._open):
            self.close_all(slot)

    def _close(self, slot: int, zone: int, start: tuple[float, float], end: tuple[float, float]) -> None:
        self._zone_raw[zone] += end[0] - start[0]
        self._zone_saved[zone] += end[1] - start[1]
        self._closed.setdefault(slot, []).append((zone, start[0], end[0], start[1], end[1]))

    # ---------------------------------------------------------------- totals (grams)
    @property
    def n_vehicles(self) -> int:
        return len(self.ids)

    def _classes(self, which: int) -> np.ndarray:
        """mg per slot and class; ``which`` 0: raw, 1: credits. Open intervals count up to now."""
        n = self.n_vehicles
        cum = self._cum if which == 0 else self._cum_saved
        out = np.zeros((n, 3))
        out[:, ELSEWHERE] = cum[:n]
        intervals: dict[int, list[tuple[int, float, float]]] = {}
        for slot, rows in self._closed.items():
            lo, hi = (1, 2) if which == 0 else (3, 4)
            intervals[slot] = [(r[0], r[lo], r[hi]) for r in rows]
        for (slot, zone), start in self._open.items():
            intervals.setdefault(slot, []).append((zone, start[which], float(cum[slot])))
        for slot, rows in intervals.items():
            coord = _union([(a, b) for z, a, b in rows if z % 2 == 0])
            cruise = _union([(a, b) for z, a, b in rows if z % 2 == 1])
            d1 = sum(b - a for a, b in coord)
            d2 = sum(b - a for a, b in cruise) - _overlap(coord, cruise)
            out[slot] = (cum[slot] - d1 - d2, d1, d2)
        return out

    def total_effective_g(self) -> float:
        """Effective fuel (g, η applied) of every vehicle so far, all zones: the run's total."""
        n = self.n_vehicles
        return float(self._cum[:n].sum() - self._cum_saved[:n].sum()) / 1000.0

    def total_energy_wh(self) -> float:
        """Battery energy (Wh) of every vehicle so far, recuperation subtracted."""
        return float(self._cum_wh[: self.n_vehicles].sum())

    def vehicle_energy_wh(self) -> np.ndarray:
        """Battery energy (Wh) per vehicle slot, recuperation subtracted."""
        return self._cum_wh[: self.n_vehicles].copy()

    def vehicle_raw_g(self) -> np.ndarray:
        """Raw fuel (g) per slot and class, shape ``(n_vehicles, 3)`` in :data:`ZONE_NAMES` order."""
        return self._classes(0) / 1000.0

    def vehicle_effective_g(self) -> np.ndarray:
        """Effective fuel (g, η applied) per slot and class, shape ``(n_vehicles, 3)``."""
        return (self._classes(0) - self._classes(1)) / 1000.0

    def vehicle_fuel_g(self) -> tuple[np.ndarray, np.ndarray]:
        """``(vehicle_raw_g(), vehicle_effective_g())``, splitting the raw fuel into classes once."""
        raw_mg = self._classes(0)
        return raw_mg / 1000.0, (raw_mg - self._classes(1)) / 1000.0

    def junction_raw_g(self, kind: int) -> np.ndarray:
        """Raw fuel (g) in the ``kind`` zone (COORDINATION or CRUISE) of each junction, all vehicles."""
        return self._zone_raw[kind - 1 :: 2] / 1000.0

    def junction_effective_g(self, kind: int) -> np.ndarray:
        """Effective fuel (g) in the ``kind`` zone of each junction, all vehicles."""
        return (self._zone_raw[kind - 1 :: 2] - self._zone_saved[kind - 1 :: 2]) / 1000.0


def _union(intervals: list[tuple[float, float]]) -> list[tuple[float, float]]:
    out: list[tuple[float, float]] = []
    for a, b in sorted(intervals):
        if out and a <= out[-1][1]:
            out[-1] = (out[-1][0], max(out[-1][1], b))
        else:
            out.append((a, b))
    return out


def _overlap(xs: list[tuple[float, float]], ys: list[tuple[float, float]]) -> float:
    total = 0.0
    for a, b in xs:
        for c, d in ys:
            total += max(0.0, min(b, d) - max(a, c))
    return total
