"""Traffic demand: O-D tables and flows turned into seeded, explicit SUMO vehicles.

Every O-D flow (veh/h, possibly changing hour by hour) is split into controlled trucks
(``cav_ratio`` of it) and background passenger cars (``background_ratio``). Departures of each
(flow, class) stream are a Poisson process: exponential inter-departure times drawn from a
``numpy.random.Generator`` seeded by ``(seed, stream index, class)``, so changing one share leaves the
other class's departures untouched, and the same seed always writes a byte-identical routes file.
"""

from __future__ import annotations

import csv
import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from platoonopt.energy import SUMO_EMISSION_CLASS, EnergyModel
from platoonopt.errors import ConfigError
from platoonopt.params import RunParams
from platoonopt.scenario.drafting import DRAFTING_BANDS
from platoonopt.scenario.sumo_xml import AttrValue, child, document, element, fixed

CAV_TYPE_ID = "cav"
CACC_TYPE_ID = "cav_cacc"
#: A CACC follower's equilibrium gap at V0, as a fraction of r2.
CACC_GAP_FRACTION = 0.9
#: Time gap (s) SUMO's CACC model keeps behind a leader that is not CACC (it falls back to ACC; SUMO's
#: default ``tauCACCToACC``, which the CACC type leaves as it is): a platoon's first follower.
ACC_HEADWAY_S = 1.0
BACKGROUND_TYPE_ID = "bg"
#: Truck length (m): a tractor with a 53 ft semi-trailer.
TRUCK_LENGTH_M = 16.5
#: SUMO's defaults for the plain truck type, which leaves them as they are: Krauss time gap ``tau`` (s)
#: and the standstill gap ``minGap`` (m). A merging truck needs ``tau·v`` clear behind ``minGap``.
TRUCK_TAU_S = 1.0
TRUCK_MIN_GAP_M = 2.5
#: Largest flow of one O-D pair or stream (veh/h): one vehicle every 0.1 s.
MAX_FLOW_VPH = 36000.0


@dataclass(frozen=True)
class ODTable:
    """Hourly O-D flows: ``flows_vph[(origin, destination)]`` is one flow per time slot (veh/h)."""

    flows_vph: Mapping[tuple[str, str], tuple[float, ...]]
    slot_s: float = 3600.0

    @property
    def span_s(self) -> float:
        n = max((len(v) for v in self.flows_vph.values()), default=0)
        return n * self.slot_s


@dataclass(frozen=True)
class Flow:
    """One stream of vehicles along ``route`` (edge ids); ``vph[k]`` holds in slot ``k`` of ``slot_s``.

    ``label`` names the stream (``"1-7"`` for an O-D pair) in route ids.
    """

    label: str
    route: tuple[str, ...]
    vph: tuple[float, ...]
    slot_s: float = math.inf


@dataclass(frozen=True)
class Departure:
    vehicle_id: str
    type_id: str
    route_id: str
    depart_s: float


def read_od_table(path: Path) -> ODTable:
    """Read a long-format O-D table (``hour,origin,destination,flow_vph``; hours numbered from 1)."""
    where = str(path)
    try:
        with open(path, newline="") as fh:
            rows = list(csv.DictReader(fh))
    except OSError as exc:
        raise ConfigError(where, f"cannot read O-D table: {exc.strerror}") from None
    need = {"hour", "origin", "destination", "flow_vph"}
    if not rows or not need <= set(rows[0]):
        raise ConfigError(where, f"O-D table needs the columns {', '.join(sorted(need))}")
    table: dict[tuple[str, str], dict[int, float]] = {}
    hours: set[int] = set()
    for n, row in enumerate(rows, start=2):
        try:
            hour = int(row["hour"])
            flow = float(row["flow_vph"])
        except (TypeError, ValueError):
            raise ConfigError(f"{where}:{n}", "hour must be an integer and flow_vph a number") from None
        if hour < 1 or not math.isfinite(flow) or not 0 <= flow <= MAX_FLOW_VPH:
            raise ConfigError(f"{where}:{n}", f"hour must be >= 1 and flow_vph in [0, {MAX_FLOW_VPH:g}]")
        key = (row["origin"].strip(), row["destination"].strip())
        if hour in table.setdefault(key, {}):
            raise ConfigError(f"{where}:{n}", f"duplicate entry for hour {hour}, {key[0]} -> {key[1]}")
        table[key][hour] = flow
        hours.add(hour)
    n_slots = max(hours)
    flows = {k: tuple(v.get(h, 0.0) for h in range(1, n_slots + 1)) for k, v in sorted(table.items())}
    return ODTable(flows_vph=flows)


def od_flows(table: ODTable, routes: Mapping[tuple[str, str], tuple[str, ...]]) -> tuple[Flow, ...]:
    """One :class:`Flow` per O-D pair that has a route in ``routes``; other pairs are left out."""
    return tuple(
        Flow(f"{o}-{d}", routes[(o, d)], vph, table.slot_s)
        for (o, d), vph in table.flows_vph.items()
        if (o, d) in routes
    )


def _arrivals(rng: np.random.Generator, rate_per_s: float, t0: float, t1: float) -> np.ndarray:
    """Poisson arrival times in ``[t0, t1)`` (exponential gaps; memoryless, so slots chain exactly)."""
    if rate_per_s <= 0 or t1 <= t0:
        return np.empty(0)
    out = []
    t = t0
    while True:
        n = int(rate_per_s * (t1 - t) + 4 * math.sqrt(rate_per_s * (t1 - t)) + 16)
        times = t + np.cumsum(rng.exponential(1.0 / rate_per_s, n))
        inside = times[times < t1]
        out.append(inside)
        if len(inside) < n:
            return np.concatenate(out)
        t = float(times[-1])


def generate_departures(
    flows: Sequence[Flow], params: RunParams, seed: int
) -> tuple[tuple[Departure, ...], dict[str, tuple[str, ...]]]:
    """Seeded departures of every flow inside ``[0, params.duration_s)`` and the routes they use.

    Returns the departures sorted by time (ties by class, then stream) with ids ``cav<n>``/``bg<n>``
    numbered in that order, and the route id -> edges mapping.
    """
    if seed < 0:
        raise ConfigError("seed", f"must be a non-negative integer, got {seed}")
    end = params.duration_s
    routes: dict[str, tuple[str, ...]] = {}
    raw: list[tuple[float, int, int, str]] = []
    classes = ((0, CAV_TYPE_ID, params.cav_ratio), (1, BACKGROUND_TYPE_ID, params.background_ratio))
    for index, flow in enumerate(flows):
        if not all(math.isfinite(v) and 0 <= v <= MAX_FLOW_VPH for v in flow.vph):
            raise ConfigError(f"flow {flow.label}", f"vph must lie in [0, {MAX_FLOW_VPH:g}], got {flow.vph}")
        route_id = f"r_{flow.label}"
        routes[route_id] = flow.route
        for cls, _type_id, share in classes:
            rng = np.random.default_rng(np.random.SeedSequence([seed, index, cls]))
            for k, vph in enumerate(flow.vph):
                t0 = k * flow.slot_s if math.isfinite(flow.slot_s) else 0.0
                t1 = min((k + 1) * flow.slot_s, end) if math.isfinite(flow.slot_s) else end
                if t0 >= end:
                    break
                for t in _arrivals(rng, vph * share / 3600.0, t0, t1):
                    raw.append((round(float(t), 2), cls, index, route_id))
    raw.sort()
    counters = [0, 0]
    departures = []
    for t, cls, _index, route_id in raw:
        type_id = classes[cls][1]
        departures.append(Departure(f"{type_id}{counters[cls]}", type_id, route_id, t))
        counters[cls] += 1
    return tuple(departures), routes


def truck_powertrain(params: RunParams) -> tuple[dict[str, AttrValue], dict[str, str]]:
    """The truck vTypes' emission attributes and ``<param>`` children for ``params.powertrain``.

    ``hbefa``: ``emissionClass`` = ``cav_emission_class``, no children. ``electric``: SUMO's Energy
    model (``Energy/unknown``) with the mass and road-load parameters of
    :meth:`EnergyModel.electric_truck`.
    """
    if params.powertrain != "electric":
        return {"emissionClass": params.cav_emission_class}, {}
    model = EnergyModel.electric_truck()
    return {"emissionClass": SUMO_EMISSION_CLASS, "mass": model.mass_kg}, model.sumo_params()


def vtype_elements(params: RunParams, speed_limit_mps: float) -> list[ET.Element]:
    """The truck, CACC-follower and background car ``<vType>`` elements.

    Trucks: ``speedFactor = v0 / speed limit`` with no deviation and ``sigma = 0``, so an undisturbed
    truck cruises at exactly V0; ``maxSpeed = v_cap_mps`` so no command can exceed V̂f; no lane changes
    for speed gain (a catching-up follower stays behind the leader it targets). The CACC follower type
    differs only in its car-following model, with a time gap
    ``tau = CACC_GAP_FRACTION * r2_m / v0_mps`` (SUMO's CACC keeps a gap of ``tau * v`` behind a CACC
    predecessor: at V0 that is inside r2 with a margin, so a settled follower counts as platooned however
    its gap rounds). Behind the platoon leader, which drives the plain type, it keeps ``ACC_HEADWAY_S · v``.
    Background cars keep SUMO's passenger defaults (``speedDev`` 0.1, seeded). The trucks' emission
    attributes come from :func:`truck_powertrain`. With the electric powertrain the drafting band
    types of :mod:`platoonopt.scenario.drafting` follow the two truck types.
    """
    emission, sumo_params = truck_powertrain(params)
    truck: dict[str, AttrValue] = {
        "vClass": "truck",
        "length": TRUCK_LENGTH_M,
        "accel": params.accel_mps2,
        "decel": params.decel_mps2,
        "maxSpeed": params.v_cap_mps,
        "speedFactor": params.v0_mps / speed_limit_mps,
        "speedDev": "0",
        "sigma": "0",
        **emission,
        "lcSpeedGain": "0",
        "guiShape": "truck/semitrailer",
    }
    tau_s = CACC_GAP_FRACTION * params.r2_m / params.v0_mps
    plain: dict[str, AttrValue] = {**truck, "carFollowModel": "Krauss"}
    cacc: dict[str, AttrValue] = {**truck, "carFollowModel": "CACC", "tau": tau_s}
    trucks = [element("vType", {"id": CAV_TYPE_ID, **plain}), element("vType", {"id": CACC_TYPE_ID, **cacc})]
    for vtype in trucks:
        for key, value in sumo_params.items():
            child(vtype, "param", {"key": key, "value": value})
    if params.powertrain == "electric":
        trucks += _drafting_vtypes(plain, cacc)
    return [
        *trucks,
        element(
            "vType",
            {
                "id": BACKGROUND_TYPE_ID,
                "vClass": "passenger",
                "emissionClass": params.background_emission_class,
            },
        ),
    ]


def _drafting_vtypes(plain: Mapping[str, AttrValue], cacc: Mapping[str, AttrValue]) -> list[ET.Element]:
    """The gap-band copies of the plain (leader) and CACC (follower) truck types, drag reduced."""
    model = EnergyModel.electric_truck()
    out = []
    for band in DRAFTING_BANDS:
        attrs = plain if band.position == "leader" else cacc
        vtype = element("vType", {"id": band.type_id, **attrs})
        for key, value in model.drafting(band.reduction).sumo_params().items():
            child(vtype, "param", {"key": key, "value": value})
        out.append(vtype)
    return out


def routes_xml(
    departures: Sequence[Departure],
    routes: Mapping[str, tuple[str, ...]],
    params: RunParams,
    speed_limit_mps: float,
    truck_lanes: Mapping[str, int] | None = None,
) -> str:
    """The routes file: vTypes, named routes and one ``<vehicle>`` per departure.

    Trucks enter at their desired speed (insertion waits for room rather than inserting slower) on
    ``truck_lanes[route_id]`` (default: the rightmost lane); background cars on SUMO's best lane at
    the highest safe speed.
    """
    truck_lanes = truck_lanes or {}
    root = element("routes")
    root.extend(vtype_elements(params, speed_limit_mps))
    for route_id, edges in routes.items():
        child(root, "route", {"id": route_id, "edges": " ".join(edges)})
    for d in departures:
        vehicle: dict[str, AttrValue] = {"id": d.vehicle_id, "type": d.type_id, "route": d.route_id}
        vehicle["depart"] = fixed(d.depart_s, 2)
        if d.type_id == CAV_TYPE_ID:
            vehicle |= {"departLane": truck_lanes.get(d.route_id, "first"), "departSpeed": "desired"}
        else:
            vehicle |= {"departLane": "best", "departSpeed": "max"}
        child(root, "vehicle", vehicle)
    return document(root)
