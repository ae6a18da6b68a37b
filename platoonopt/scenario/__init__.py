"""Scenarios: what is simulated, and the SUMO files that simulate it.

- :mod:`~platoonopt.scenario.spec`: :class:`Scenario` and its TOML files (``load_scenario``);
- :mod:`~platoonopt.scenario.corridor`: generated corridors (the single junction, I-210's cascade);
- :mod:`~platoonopt.scenario.network`: a user's own ``.net.xml`` and its junctions;
- :mod:`~platoonopt.scenario.demand`: seeded O-D demand and the vehicle types;
- :mod:`~platoonopt.scenario.build`: writing the SUMO inputs (``build_scenario``);
- :mod:`~platoonopt.scenario.built`: :class:`BuiltScenario`, those inputs and every junction's
  detectors and zones, which the executor runs.
"""

from __future__ import annotations

from platoonopt._compat import lazy_exports

_EXPORTS = {
    **dict.fromkeys(
        (
            "DemandSpec",
            "FlowSpec",
            "MAX_FLOW_VPH",
            "NetFile",
            "Scenario",
            "build_scenario",
            "load_scenario",
            "shipped_scenarios",
        ),
        "platoonopt.scenario.spec",
    ),
    **dict.fromkeys(("MAX_LANES", "MAX_LENGTH_M", "MAX_SPEED_LIMIT_MPS"), "platoonopt.scenario.toml_table"),
    **dict.fromkeys(("BuiltScenario", "JunctionLayout", "ZoneSegment"), "platoonopt.scenario.built"),
    "scenarios_dir": "platoonopt.resources",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
