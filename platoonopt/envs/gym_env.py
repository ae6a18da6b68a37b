"""The Gymnasium environment: one step per join decision of the junction coordinators.

``platoonopt/Junction-v0`` runs the single-junction scenario, ``platoonopt/I210-v0`` the I-210
corridor (one agent deciding for all its junctions; the PettingZoo environment of
:mod:`platoonopt.envs.parallel_env` has one agent per junction). An episode is one closed-loop SUMO
run of the scenario (``reset(seed=...)`` builds its demand from the seed and restarts SUMO). Each step
answers one :class:`~platoonopt.controllers.threshold.JoinRequest`: a CAV just detected D1 upstream of
a junction that may follow the previous CAV detected there.

* observation: :func:`platoonopt.envs.features.features` (headway, speeds, branches, platoon place,
  the speed that meets the scheduled arrival, shared route after the junction, ...);
* action: ``action="join"`` (default) ``Discrete(2)``, 1 = follow; ``action="threshold"`` a
  threshold ``Box([0, threshold_max_s])`` for this decision: follow when the headway is below it;
* reward: minus the fuel (g, η credited to platooned trailing trucks) of all vehicles between this
  decision and the next one; with the electric powertrain minus the battery energy (Wh), SUMO's
  drafting physics (no η credit). The rewards of an episode add up to minus the run's total after
  the first decision (``info["fuel_g"]`` at reset is the fuel before it).

The episode ends with the run (``terminated``); the vector is then all zeros. A run without any
decision gives a reset observation of zeros and ends at the first step, with reward 0.
:meth:`CoordinationEnv.result` is the finished run's :class:`~platoonopt.results.RunResult`, as
:func:`platoonopt.run` gives it.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from platoonopt.controllers.threshold import ThresholdController
from platoonopt.envs.episode import Episode
from platoonopt.envs.features import HIGH
from platoonopt.errors import ConfigError
from platoonopt.results import RunResult
from platoonopt.scenario.spec import Scenario, load_scenario

ACTIONS = ("join", "threshold")
#: Largest seed drawn for a reset without one (SUMO's --seed is a 32-bit integer).
MAX_SEED = 2**31 - 2


class CoordinationEnv(gym.Env[np.ndarray, Any]):
    """Join decisions at the junctions of ``scenario``, one per step.

    Args:
        scenario: a shipped name (``"single-junction"``, ``"i210"``), a ``.toml`` path or a loaded
            :class:`~platoonopt.scenario.Scenario`.
        overrides: parameter overrides (``duration_s``, ``d1_m``, ...; validated like ``--set``).
        action: ``"join"`` (Discrete(2)) or ``"threshold"`` (a Box threshold per decision).
        threshold_max_s: the upper end of the ``"threshold"`` action (s).
        controller_params: keyword arguments of the threshold rule that steers the followers
            (``platoon_gap_s``, ``max_platoon_size``, ``closing_time_s``).
    """

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(
        self,
        scenario: str | Path | Scenario = "single-junction",
        overrides: Mapping[str, object] | None = None,
        action: str = "join",
        threshold_max_s: float = 60.0,
        controller_params: Mapping[str, object] | None = None,
        render_mode: str | None = None,
    ) -> None:
        if action not in ACTIONS:
            raise ConfigError("action", f"expected one of {', '.join(ACTIONS)}, got {action!r}")
        if not 0.0 < float(threshold_max_s) <= 3600.0:
            raise ConfigError("threshold_max_s", f"expected a value in (0, 3600], got {threshold_max_s!r}")
        if render_mode is not None:
            raise ConfigError("render_mode", f"no render modes, got {render_mode!r}")
        if isinstance(scenario, Scenario):
            self.scenario = scenario.with_overrides(dict(overrides)) if overrides else scenario
        else:
            self.scenario = load_scenario(scenario, dict(overrides) if overrides else None)
        self.action_mode = action
        self.threshold_max_s = float(threshold_max_s)
        self.controller_params = dict(controller_params or {})
        if "threshold_s" in self.controller_params:
            raise ConfigError("controller_params", "threshold_s is the agent's decision, not a parameter")
        ThresholdController(**self.controller_params)  # bad parameters fail here, not at reset
        self.render_mode = render_mode
        self.observation_space = spaces.Box(0.0, HIGH, dtype=np.float32)
        if action == "join":
            self.action_space: spaces.Space[Any] = spaces.Discrete(2)
        else:
            self.action_space = spaces.Box(0.0, self.threshold_max_s, shape=(1,), dtype=np.float32)
        self.episode: Episode | None = None
        self._last_fuel = 0.0
        self._terminated = False

    # ------------------------------------------------------------------ gymnasium API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        run_seed = int(seed) if seed is not None else int(self.np_random.integers(0, MAX_SEED))
        self._close_episode()
        self.episode = None
        controller = ThresholdController(**self.controller_params)
        controller.name = "agent"  # the run's result names who decided
        self.episode = Episode(self.scenario, controller, run_seed)
        self._last_fuel = self._consumed()
        self._terminated = False
        return self.episode.features(), self._info(run_seed=run_seed)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        episode = self.episode
        if episode is None:
            raise RuntimeError("call reset() before step()")
        if self._terminated:
            raise RuntimeError("the episode has ended: call reset()")
        if episode.request is not None:  # else a run without any decision: it is over already
            episode.answer(self.follows(action))
        now = self._consumed()
        reward = -(now - self._last_fuel)
        self._last_fuel = now
        self._terminated = episode.request is None
        return episode.features(), float(reward), self._terminated, False, self._info()

    def close(self) -> None:
        self._close_episode()
        super().close()

    # ------------------------------------------------------------------ the run
    def follows(self, action: Any) -> bool:
        """Whether ``action`` makes the pending request's CAV follow."""
        if self.action_mode == "join":
            return int(np.asarray(action).reshape(())) == 1
        request = self.episode.request if self.episode is not None else None
        threshold_s = float(np.asarray(action, dtype=float).reshape(-1)[0])
        return request is not None and request.headway_s < threshold_s

    def result(self) -> RunResult:
        """The finished run's result (after the step that ended the episode)."""
        if self.episode is None or self.episode.result is None:
            raise RuntimeError("no finished episode: step until terminated")
        return self.episode.result

    def _consumed(self) -> float:
        assert self.episode is not None
        if self.scenario.params.powertrain == "electric":
            return self.episode.energy_wh()
        return self.episode.fuel_g()

    def _info(self, **extra: Any) -> dict[str, Any]:
        episode = self.episode
        assert episode is not None
        info: dict[str, Any] = {"time_s": float(episode.loop.time_s), **extra}
        info["fuel_g"] = episode.fuel_g()
        if self.scenario.params.powertrain == "electric":
            info["energy_wh"] = episode.energy_wh()
        request = episode.request
        if request is not None:
            info["junction_id"] = request.event.junction_id
            info["vehicle_id"] = request.event.vehicle_id
            info["headway_s"] = float(request.headway_s)
        return info

    def _close_episode(self) -> None:
        if self.episode is not None and not self.episode.done:
            self.episode.close()
