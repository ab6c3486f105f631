"""Scripted-expert success rate per task over seeded episodes.

Usage: python benchmarks/expert_success.py [--episodes 100] [--tasks bottle ball drill] [--first-seed 0]

``--first-seed 1000042 --episodes 50`` replays the placements of a run with seed 42's final evaluation
(reset seeds run seed + 1,000,000 on): the demonstrator's own success there, the ceiling of a policy
cloned from it (docs/results.md, D10).
"""

from __future__ import annotations

import argparse
import collections
import time

import worker.sim
from worker.sim.expert import ScriptedExpert


def run(task: str, episodes: int, first_seed: int = 0) -> tuple[float, collections.Counter, float]:
    env = worker.sim.make_env(task)
    expert = ScriptedExpert(env)
    outcomes: collections.Counter = collections.Counter()
    start = time.perf_counter()
    for seed in range(first_seed, first_seed + episodes):
        obs, _ = env.reset(seed=seed)
        expert.reset()
        while True:
            obs, _, terminated, truncated, info = env.step(expert.act(obs))
            if terminated or truncated:
                break
        outcomes["success" if info["success"] else "collision" if info["collision"] else "timeout"] += 1
    env.close()
    return outcomes["success"] / episodes, outcomes, time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--tasks", nargs="+", default=list(worker.sim.TASKS), choices=worker.sim.TASKS)
    parser.add_argument("--first-seed", type=int, default=0, help="reset seed of the first episode")
    args = parser.parse_args()
    last = args.first_seed + args.episodes - 1
    for task in args.tasks:
        rate, outcomes, seconds = run(task, args.episodes, args.first_seed)
        print(
            f"{task:7s} success {rate:6.1%} over {args.episodes} seeds ({args.first_seed}..{last})  "
            f"{dict(outcomes)}  {seconds:.1f} s"
        )


if __name__ == "__main__":
    main()
