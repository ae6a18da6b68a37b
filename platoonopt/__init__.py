"""platoonopt: coordinated truck platooning at highway junctions, evaluated in closed-loop SUMO.

The public API is re-exported here and imported lazily, so ``import platoonopt`` stays cheap and
does not load SUMO or the solvers until they are used.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

#: public name -> module that defines it
_EXPORTS: dict[str, str] = {
    "ConfigError": "platoonopt.errors",
    "RunParams": "platoonopt.params",
    "FuelModel": "platoonopt.fuel",
    "make_controller": "platoonopt.controllers.base",
    "controller_names": "platoonopt.controllers.base",
    "Controller": "platoonopt.controllers.base",
    "Scenario": "platoonopt.scenario",
    "load_scenario": "platoonopt.scenario",
    "build_scenario": "platoonopt.scenario",
    "run": "platoonopt.sumo.executor",
    "RunResult": "platoonopt.results",
    "compare": "platoonopt.compare",
    "sweep": "platoonopt.sweep",
}

__all__ = ["__version__", *_EXPORTS]


def __getattr__(name: str) -> Any:
    try:
        module = _EXPORTS[name]
    except KeyError:
        raise AttributeError(f"module 'platoonopt' has no attribute {name!r}") from None
    return getattr(importlib.import_module(module), name)
