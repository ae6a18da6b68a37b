"""Learning environments on the closed loop: Gymnasium (``platoonopt/Junction-v0``,
``platoonopt/I210-v0``) and a PettingZoo parallel environment with one agent per junction.

Importing this package registers the Gymnasium ids (``gymnasium.make("platoonopt/Junction-v0")``
after ``import platoonopt.envs``, or ``gymnasium.make("platoonopt.envs:platoonopt/Junction-v0")``).
It needs the ``envs`` extra (``pip install "platoonopt[envs]"``): Gymnasium and PettingZoo.
See docs/design/learning-envs.md.
"""

from __future__ import annotations

import gymnasium

from platoonopt.envs.features import FEATURES
from platoonopt.envs.gym_env import CoordinationEnv
from platoonopt.envs.parallel_env import CoordinationParallelEnv

#: Gymnasium id -> the scenario it runs
ENV_SCENARIOS = {"platoonopt/Junction-v0": "single-junction", "platoonopt/I210-v0": "i210"}

for _env_id, _scenario in ENV_SCENARIOS.items():
    if _env_id not in gymnasium.registry:
        gymnasium.register(
            id=_env_id, entry_point="platoonopt.envs.gym_env:CoordinationEnv", kwargs={"scenario": _scenario}
        )

__all__ = ["ENV_SCENARIOS", "FEATURES", "CoordinationEnv", "CoordinationParallelEnv"]
