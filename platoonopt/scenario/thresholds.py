"""Per-junction closed-loop thresholds of a scenario, from its built geometry and its demand.

Each junction's D1 and D2 are the zones of the built network (the cruising zone cut where the
network ends), its truck rate the scenario's flows through either approach over the demand window
times ``cav_ratio``; :func:`platoonopt.analysis.closed_loop.closed_loop_threshold` then gives the
threshold. :meth:`ScenarioThresholds.overrides` turns the result into ``threshold_s.<J>`` parameters,
which is how ``threshold_s = "auto"`` is resolved before a run. With ``by_size``, each junction also
gets its thresholds by platoon position (:mod:`platoonopt.analysis.size_thresholds`), which resolve
``threshold_s_by_size = "auto"`` (:meth:`ScenarioThresholds.size_overrides`). With
``powertrain="electric"`` the model prices battery energy (:func:`platoonopt.scenario.drafting.cost_model`):
the expected cost is then in Wh per truck, and :meth:`ScenarioThresholds.as_dict` names it so.
"""

from __future__ import annotations

import dataclasses
import math
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import MappingProxyType

from platoonopt.errors import ConfigError
from platoonopt.scenario.built import JunctionLayout
from platoonopt.scenario.demand import Flow
from platoonopt.scenario.spec import Scenario

#: The value of ``threshold_s`` (or ``threshold_s.<J>``) that asks for the closed-loop threshold.
AUTO = "auto"


@dataclass(frozen=True)
class JunctionThreshold:
    """The closed-loop threshold of one junction and the inputs it came from."""

    junction_id: str
    optimal_threshold_s: float
    case: str
    expected_cost_g_per_truck: float
    d1_m: float
    d2_m: float
    truck_rate_vph: float
    truck_rate_vph_by_branch: Mapping[str, float] = field(default_factory=dict)
    thresholds_s_by_size: tuple[float, ...] = ()
    expected_cost_g_per_truck_by_size: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "truck_rate_vph_by_branch", MappingProxyType(dict(self.truck_rate_vph_by_branch))
        )
        object.__setattr__(self, "thresholds_s_by_size", tuple(self.thresholds_s_by_size))

    def as_dict(self) -> dict[str, object]:
        return {
            "optimal_threshold_s": self.optimal_threshold_s,
            "case": self.case,
            "expected_cost_g_per_truck": self.expected_cost_g_per_truck,
            "d1_m": self.d1_m,
            "d2_m": self.d2_m,
            "truck_rate_vph": self.truck_rate_vph,
            "truck_rate_vph_by_branch": dict(self.truck_rate_vph_by_branch),
            **(
                {
                    "thresholds_s_by_size": list(self.thresholds_s_by_size),
                    "expected_cost_g_per_truck_by_size": self.expected_cost_g_per_truck_by_size,
                }
                if self.expected_cost_g_per_truck_by_size is not None
                else {}
            ),
        }


@dataclass(frozen=True)
class ScenarioThresholds:
    """Every junction's closed-loop threshold, in junction order."""

    scenario: str
    emission_class: str
    junctions: Mapping[str, JunctionThreshold]
    cost_unit: str = "g"

    def __post_init__(self) -> None:
        object.__setattr__(self, "junctions", MappingProxyType(dict(self.junctions)))

    def overrides(self) -> dict[str, float]:
        """``{"threshold_s.J1": r1, ...}``: parameters that make a run use these thresholds."""
        return {f"threshold_s.{jid}": j.optimal_threshold_s for jid, j in self.junctions.items()}

    def size_overrides(self) -> dict[str, list[float]]:
        """``{"threshold_s_by_size.J1": [r(1), r(2), ...], ...}`` (computed with ``by_size``; a
        junction that never coordinates gets ``[0]``)."""
        return {
            f"threshold_s_by_size.{jid}": [round(r, 2) for r in j.thresholds_s_by_size] or [0.0]
            for jid, j in self.junctions.items()
        }

    def as_dict(self) -> dict[str, object]:
        from platoonopt.consumption import in_cost_unit

        out = {
            "scenario": self.scenario,
            "emission_class": self.emission_class,
            "junctions": {jid: j.as_dict() for jid, j in self.junctions.items()},
        }
        if self.cost_unit != "g":
            out = {**in_cost_unit(out, self.cost_unit), "cost_unit": self.cost_unit}
        return out


def scenario_thresholds(scenario: Scenario, by_size: bool = False) -> ScenarioThresholds:
    """The closed-loop threshold of every junction of ``scenario`` (built once, seed 0, in a
    temporary folder: geometry and flows do not depend on the seed); with ``by_size`` also its
    thresholds by platoon position."""
    from platoonopt.analysis.closed_loop import ClosedLoopJunction, closed_loop_threshold, cross_share
    from platoonopt.analysis.size_thresholds import closed_loop_size_thresholds
    from platoonopt.scenario.build import build, demand_flows, speed_limit_mps
    from platoonopt.scenario.drafting import cost_model
    from platoonopt.scenario.network import read_network

    params = scenario.params
    fuel_model = cost_model(params)
    with tempfile.TemporaryDirectory(prefix="platoonopt-thresholds-") as tmp:
        built = build(scenario, Path(tmp) / "built", seed=0)
        net = read_network(built.net_file)
        flows = demand_flows(scenario, net)
        # A commanded truck drives at most the lane's limit, whatever V̂f says.
        v_cap_mps = min(params.v_cap_mps, speed_limit_mps(scenario, net))
    out: dict[str, JunctionThreshold] = {}
    for layout in built.junctions:
        d1_m, d2_m = zone_lengths_m(layout)
        by_branch = {
            branch: params.cav_ratio
            * sum(mean_rate_vph(f, params.duration_s) for f in flows if edge in f.route)
            for branch, edge in layout.approach_edges.items()
        }
        rate = sum(by_branch.values())
        if rate <= 0.0 or d2_m <= 0.0 or params.max_platoon_size < 2:
            out[layout.junction_id] = JunctionThreshold(
                layout.junction_id,
                0.0,
                "never",
                0.0,
                d1_m,
                d2_m,
                rate,
                by_branch,
                (),
                0.0 if by_size else None,
            )
            continue
        junction = ClosedLoopJunction.from_params(
            params,
            d1_m=d1_m,
            d2_m=d2_m,
            arrival_rate_vph=rate,
            cross_share=cross_share(list(by_branch.values())),
        )
        if v_cap_mps < junction.v_cap_mps and v_cap_mps > junction.v0_mps:
            junction = dataclasses.replace(junction, v_cap_mps=v_cap_mps)
        res = closed_loop_threshold(fuel_model, junction)
        sized = (
            closed_loop_size_thresholds(fuel_model, junction, res.optimal_threshold_s) if by_size else None
        )
        out[layout.junction_id] = JunctionThreshold(
            layout.junction_id,
            res.optimal_threshold_s,
            res.case,
            res.expected_cost_g_per_vehicle,
            d1_m,
            d2_m,
            rate,
            by_branch,
            sized.thresholds_s if sized is not None else (),
            sized.expected_cost_g_per_vehicle if sized is not None else None,
        )
    return ScenarioThresholds(scenario.name, fuel_model.emission_class, out, fuel_model.cost_unit)


def split_auto(overrides: Mapping[str, object]) -> tuple[dict[str, object], tuple[str, ...]]:
    """``(the other overrides, the threshold keys set to "auto")``."""
    auto = tuple(k for k, v in overrides.items() if _is_threshold_key(k) and _is_auto(v))
    return {k: v for k, v in overrides.items() if k not in auto}, auto


def resolve_auto(scenario: Scenario, auto_keys: tuple[str, ...]) -> Scenario:
    """``scenario`` with the junctions of ``auto_keys`` at their closed-loop thresholds.

    ``threshold_s.<J>`` resolves junction J; ``threshold_s`` every junction that has no threshold of
    its own yet (numbers given per junction win). ``threshold_s_by_size`` and
    ``threshold_s_by_size.<J>`` likewise, to the thresholds by platoon position.
    """
    ids = scenario.junction_ids
    params = scenario.params
    wanted: dict[str, set[str]] = {"threshold_s": set(), "threshold_s_by_size": set()}
    for key in auto_keys:
        base, _, jid = key.partition(".")
        if not jid:
            own = (
                params.junction_thresholds_s
                if base == "threshold_s"
                else params.junction_thresholds_s_by_size
            )
            wanted[base].update(j for j in ids if j not in own)
        elif jid not in ids:
            raise ConfigError(key, f"unknown junction {jid!r}; known: {', '.join(ids)}")
        else:
            wanted[base].add(jid)
    if not any(wanted.values()):
        return scenario
    result = scenario_thresholds(scenario, by_size=bool(wanted["threshold_s_by_size"]))
    resolved = (
        {**result.overrides(), **result.size_overrides()}
        if wanted["threshold_s_by_size"]
        else result.overrides()
    )
    chosen = {k: v for k, v in resolved.items() if k.split(".", 1)[1] in wanted[k.split(".", 1)[0]]}
    return replace(scenario, params=params.with_overrides(chosen, junction_ids=ids))


def _is_threshold_key(key: str) -> bool:
    return key.split(".", 1)[0] in ("threshold_s", "threshold_s_by_size")


def _is_auto(value: object) -> bool:
    return isinstance(value, str) and value.strip().lower() == AUTO


def zone_lengths_m(layout: JunctionLayout) -> tuple[float, float]:
    """``(D1, D2)`` (m) as built: the shorter approach's coordination zone and the cruising zone."""
    d1 = min(sum(s.end_m - s.start_m for s in segs) for segs in layout.coordination_zone.values())
    d2 = sum(s.end_m - s.start_m for s in layout.cruise_zone)
    return float(d1), float(d2)


def mean_rate_vph(flow: Flow, window_s: float) -> float:
    """Mean rate (veh/h) of ``flow`` over the demand window [0, ``window_s``] (its slots time-weighted)."""
    if math.isinf(flow.slot_s) or window_s <= 0:
        return float(flow.vph[0]) if flow.vph else 0.0
    total, t = 0.0, 0.0
    for vph in flow.vph:
        if t >= window_s:
            break
        span = min(flow.slot_s, window_s - t)
        total += vph * span
        t += flow.slot_s
    return total / window_s
