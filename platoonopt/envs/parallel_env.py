"""The PettingZoo parallel environment: one agent per junction coordinator.

The agents are the scenario's junction ids. A step is one join decision, as in
:class:`~platoonopt.envs.gym_env.CoordinationEnv` (which runs underneath): the agent of the pending
request's junction sees it (``pending`` = 1 in its vector) and its action is applied; every other
agent sees zeros, and its action is ignored. Decisions at different junctions in the same control
instant thus come one step after another without simulated time passing. The reward is shared
(the coordinators cooperate): every agent gets minus the fuel (g, η credited; Wh of battery energy
for the electric powertrain) of all vehicles since the previous step. All agents terminate together
when the run ends.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from platoonopt.envs.gym_env import CoordinationEnv
from platoonopt.results import RunResult
from platoonopt.scenario.spec import Scenario


class CoordinationParallelEnv(ParallelEnv[str, np.ndarray, Any]):
    """Join decisions of each junction's coordinator in ``scenario`` (arguments as
    :class:`~platoonopt.envs.gym_env.CoordinationEnv`)."""

    metadata: dict[str, Any] = {"name": "platoonopt_coordination_v0", "render_modes": []}

    def __init__(
        self,
        scenario: str | Path | Scenario = "i210",
        overrides: Mapping[str, object] | None = None,
        action: str = "join",
        threshold_max_s: float = 60.0,
        controller_params: Mapping[str, object] | None = None,
        render_mode: str | None = None,
    ) -> None:
        self.env = CoordinationEnv(
            scenario, overrides, action, threshold_max_s, controller_params, render_mode
        )
        self.render_mode = render_mode
        self.possible_agents: list[str] = list(self.env.scenario.junction_ids)
        self.agents: list[str] = []
        self.observation_spaces = {a: self.env.observation_space for a in self.possible_agents}
        self.action_spaces = {a: _copy(self.env.action_space) for a in self.possible_agents}
        self._active: str | None = None

    def observation_space(self, agent: str) -> spaces.Space[Any]:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Space[Any]:
        return self.action_spaces[agent]

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, Any]]]:
        obs, info = self.env.reset(seed=seed, options=options)
        self.agents = list(self.possible_agents)
        return self._per_agent(obs), {a: dict(info) for a in self.agents}

    def step(
        self, actions: Mapping[str, Any]
    ) -> tuple[
        dict[str, np.ndarray],
        dict[str, float],
        dict[str, bool],
        dict[str, bool],
        dict[str, dict[str, Any]],
    ]:
        if not self.agents:
            raise RuntimeError("the episode has ended: call reset()")
        active = self._active
        if active is not None and active not in actions:
            raise KeyError(f"the decision at junction {active!r} needs its agent's action")
        action = actions[active] if active is not None else self.action_spaces[self.agents[0]].sample()
        obs, reward, terminated, truncated, info = self.env.step(action)
        agents = self.agents
        observations = self._per_agent(obs)
        rewards = dict.fromkeys(agents, float(reward))
        terminations = dict.fromkeys(agents, bool(terminated))
        truncations = dict.fromkeys(agents, bool(truncated))
        infos = {a: dict(info) for a in agents}
        if terminated or truncated:
            self.agents = []
        return observations, rewards, terminations, truncations, infos

    def result(self) -> RunResult:
        """The finished run's result (after the step that ended the episode)."""
        return self.env.result()

    def close(self) -> None:
        self.env.close()

    def _per_agent(self, obs: np.ndarray) -> dict[str, np.ndarray]:
        episode = self.env.episode
        request = episode.request if episode is not None else None
        self._active = request.event.junction_id if request is not None else None
        zeros = np.zeros_like(obs)
        return {a: (obs if a == self._active else zeros.copy()) for a in self.possible_agents}


def _copy(space: spaces.Space[Any]) -> spaces.Space[Any]:
    """An agent's own action space (each samples from its own generator)."""
    if isinstance(space, spaces.Discrete):
        return spaces.Discrete(int(space.n))
    assert isinstance(space, spaces.Box)
    return spaces.Box(space.low, space.high, dtype=space.dtype)  # type: ignore[arg-type]
