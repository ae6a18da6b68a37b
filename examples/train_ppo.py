"""Train a join policy with PPO (Stable-Baselines3) and compare it with the threshold rule and the MPC.

Trains on ``platoonopt/Junction-v0`` (one step per join decision; reward minus the fuel of all
vehicles between decisions, scaled by its running spread; every run goes on until each trip that
started is done, ``drain_s``) with training seeds 100, 101, ... in turn, then runs the learned
policy (deterministic) on held-out seeds and prints one Markdown table of total fuel per
controller: no coordination, the learned policy, joining at every decision, the threshold rule at
the closed-loop optimum r* (``threshold_s=auto``) and the MPC, each on the same built scenario and
seed. Needs the ``rl`` extra (``pip install -e ".[rl]"``: Stable-Baselines3 brings PyTorch).

    python examples/train_ppo.py [--timesteps 16384] [--duration-s 600] [--eval-seeds 1,2,3]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

import platoonopt
from platoonopt.envs import CoordinationEnv
from platoonopt.params import DEFAULT_DRAIN_S

TRAIN_SEED0 = 100  # training seeds are TRAIN_SEED0, TRAIN_SEED0 + 1, ...; keep the held-out ones below


class TrainingSeeds(gym.Wrapper):
    """Resets with the next training seed."""

    def __init__(self, env: gym.Env, first_seed: int) -> None:
        super().__init__(env)
        self.next_seed = first_seed

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        self.next_seed += 1
        return self.env.reset(seed=self.next_seed - 1, options=options)


def policy_fuel(decide: Callable[[np.ndarray], int], overrides: dict[str, object], seed: int) -> dict:
    """One episode on ``seed`` with ``decide(observation) -> 1 (join) / 0``: the run's fuel."""
    env = CoordinationEnv("single-junction", overrides=overrides)
    obs, _ = env.reset(seed=seed)
    terminated, joins, steps = False, 0, 0
    while not terminated:
        action = int(decide(obs))
        joins += action
        steps += 1
        obs, _reward, terminated, _trunc, _info = env.step(action)
    s = env.result().summary
    env.close()
    return {
        "fuel_g": s["total_fuel_g"],
        "platoons": s["platoons_formed"],
        "join_share": joins / max(steps, 1),
    }


def rule_fuel(controller: str, overrides: dict[str, object], seed: int) -> dict[str, float]:
    s = platoonopt.run("single-junction", controller, seed=seed, overrides=overrides).summary
    return {"fuel_g": s["total_fuel_g"], "platoons": s["platoons_formed"]}


def _seeds(text: str) -> list[int]:
    try:
        seeds = [int(x) for x in text.split(",") if x.strip()]
    except ValueError:
        seeds = []
    if not seeds or any(not 0 <= s < TRAIN_SEED0 for s in seeds):
        raise argparse.ArgumentTypeError(f"expected seeds in [0, {TRAIN_SEED0}) separated by commas")
    return seeds


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--timesteps", type=int, default=16384, help="decision steps of training (>= 64)")
    ap.add_argument("--duration-s", type=float, default=600.0, help="simulated s per episode (60..3600)")
    ap.add_argument("--eval-seeds", type=_seeds, default=[1, 2, 3], help="held-out seeds, below 100")
    ap.add_argument("--seed", type=int, default=0, help="PPO's seed")
    args = ap.parse_args(argv)
    if args.timesteps < 64:
        ap.error("--timesteps: expected at least 64")
    if not 60.0 <= args.duration_s <= 3600.0:
        ap.error("--duration-s: expected a value in [60, 3600]")
    try:
        from stable_baselines3 import PPO
        from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize
    except ModuleNotFoundError:
        print('train_ppo.py: needs Stable-Baselines3: pip install -e ".[rl]"', file=sys.stderr)
        return 2

    overrides = {"duration_s": args.duration_s, "drain_s": DEFAULT_DRAIN_S}  # every trip ends
    seeds = TrainingSeeds(CoordinationEnv("single-junction", overrides=overrides), TRAIN_SEED0)
    # one environment (libsumo: one simulation per process); rewards scaled by their running spread
    env = VecNormalize(DummyVecEnv([lambda: seeds]), norm_obs=False, norm_reward=True, gamma=0.99)
    model = PPO(
        "MlpPolicy",
        env,
        n_steps=min(512, args.timesteps),
        batch_size=64,
        n_epochs=10,
        gamma=0.99,
        ent_coef=0.01,
        seed=args.seed,
        device="cpu",
    )
    t0 = time.perf_counter()
    model.learn(total_timesteps=args.timesteps)
    train_s = time.perf_counter() - t0
    env.close()
    episodes = seeds.next_seed - TRAIN_SEED0

    def learned(obs: np.ndarray) -> int:
        return int(model.predict(obs, deterministic=True)[0])

    rows: dict[str, list[dict[str, float]]] = {
        "none": [],
        "learned (PPO)": [],
        "join every request": [],
        "threshold r*": [],
        "mpc": [],
    }
    for seed in args.eval_seeds:
        rows["none"].append(rule_fuel("none", overrides, seed))
        rows["learned (PPO)"].append(policy_fuel(learned, overrides, seed))
        rows["join every request"].append(policy_fuel(lambda obs: 1, overrides, seed))
        rows["threshold r*"].append(rule_fuel("threshold", {**overrides, "threshold_s": "auto"}, seed))
        rows["mpc"].append(rule_fuel("mpc", overrides, seed))

    base = [r["fuel_g"] for r in rows["none"]]
    seeds = ", ".join(map(str, args.eval_seeds))
    print(
        f"single-junction, duration_s={args.duration_s:g}, PPO {args.timesteps} decision steps "
        f"({episodes} episodes, {train_s:.0f} s), held-out seeds {seeds}\n"
    )
    print("| controller | total fuel g (mean) | saving vs none % (mean) | platoons (mean) | per seed g |")
    print("|---|---:|---:|---:|---|")
    for name, results in rows.items():
        fuel = [r["fuel_g"] for r in results]
        saving = [100.0 * (b - f) / b for b, f in zip(base, fuel, strict=True)]
        per_seed = ", ".join(f"{f:.0f}" for f in fuel)
        platoons = statistics.mean(r["platoons"] for r in results)
        print(
            f"| {name} | {statistics.mean(fuel):.0f} | {statistics.mean(saving):.2f} | {platoons:.1f} "
            f"| {per_seed} |"
        )
    share = statistics.mean(r["join_share"] for r in rows["learned (PPO)"])
    print(f"\nthe learned policy answered 'join' to {100 * share:.0f}% of its decisions")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
