"""FeedDrive-v0 with a random policy: small random force corrections on top of ASMCU, against none.

    python examples/gym_random_policy.py [--duration 2.6] [--scale-N 20] [--seed 0]

Prints each policy's return and its largest tracking error per axis (docs/gym.md). A learned
policy plugs in where ``policy`` is.
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import twin.gym  # noqa: F401 - registers FeedDrive-v0
from twin.sim.simulation import RunConfig


def episode(env: gym.Env, policy, seed: int) -> tuple[float, dict]:
    """The return of one episode of ``policy(observation)`` and its last step's info."""
    obs, _ = env.reset(seed=seed)
    total = 0.0
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        total += reward
        if terminated or truncated:
            return total, info


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--duration", type=float, default=None, help="simulated seconds (default: the trajectory's)")
    p.add_argument("--scale-N", type=float, default=20.0, help="standard deviation of the random force [N]")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    env = gym.make("FeedDrive-v0", base="asmcu", config=RunConfig(duration_s=args.duration))
    rng = np.random.default_rng(args.seed)
    policies = {"zero": lambda obs: np.zeros(2), "random": lambda obs: rng.normal(0.0, args.scale_N, 2)}
    for name, policy in policies.items():
        total, info = episode(env, policy, args.seed)
        errors = ", ".join(f"{axis} {m.max_abs_error_m * 1e6:.3f} um" for axis, m in info["report"].axes.items())
        print(f"{name:6} return {total:12.3f}  {info['status']}  max|e| {errors}")


if __name__ == "__main__":
    main()
