"""Env steps/s per task on one core, beside bare stepSimulation of the same run, and with 2 processes.

Usage: python benchmarks/sim_speed.py [--steps 2000] [--soft-steps 600]
Random actions (fixed seed), a reset every T = 100 steps (reset time is included in the env figure).
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import time

import numpy as np

import worker.sim

CASES = (("bottle", {}), ("ball", {}), ("ball", {"task_options": {"mode": "compliant"}}), ("drill", {}))


def _label(task: str, options: dict) -> str:
    return task + (f"[{options['task_options']['mode']}]" if options else "")


def env_rate(task: str, options: dict, steps: int) -> tuple[float, float, float]:
    """(env steps/s, bare steps/s, mean reset ms) in this process.

    "Bare" is the same run's time inside stepSimulation alone (the physics of exactly the same scene and
    motion), so bare/env - 1 is the share of time our Python adds on top of the physics.
    """
    env = worker.sim.make_env(task, **options)
    u = env.unwrapped
    physics = [0.0]
    step_simulation = u.client.stepSimulation

    def timed_step() -> None:
        t0 = time.perf_counter()
        step_simulation()
        physics[0] += time.perf_counter() - t0

    u.client.stepSimulation = timed_step
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (steps, 8)).astype(np.float32)
    env.reset(seed=0)
    resets, reset_time = 0, 0.0
    start = time.perf_counter()
    for i in range(steps):
        _, _, terminated, truncated, _ = env.step(actions[i])
        if terminated or truncated:
            t0 = time.perf_counter()
            env.reset(seed=i)
            reset_time += time.perf_counter() - t0
            resets += 1
    env_s = time.perf_counter() - start
    env.close()
    return steps / env_s, steps / physics[0], 1000 * reset_time / max(resets, 1)


def _worker(args: tuple[str, dict, int]) -> float:
    os.sched_setaffinity(0, {os.getpid() % os.cpu_count()})
    return env_rate(*args)[0]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000, help="env steps per rigid measurement")
    parser.add_argument("--soft-steps", type=int, default=600, help="env steps for the soft-body ball")
    args = parser.parse_args()
    os.sched_setaffinity(0, {0})
    print(
        f"{'task':18s} {'env steps/s':>12s} {'bare steps/s':>13s} {'overhead':>9s} {'reset ms':>9s} "
        f"{'2 procs total':>14s}"
    )
    for task, options in CASES:
        soft = task == "ball" and not options
        steps = args.soft_steps if soft else args.steps
        env_sps, bare_sps, reset_ms = env_rate(task, options, steps)
        os.sched_setaffinity(0, set(range(os.cpu_count())))
        with mp.get_context("spawn").Pool(2) as pool:
            pair = sum(pool.map(_worker, [(task, options, steps)] * 2))  # each times its own loop
        os.sched_setaffinity(0, {0})
        print(
            f"{_label(task, options):18s} {env_sps:12.0f} {bare_sps:13.0f} {bare_sps / env_sps - 1:9.1%} "
            f"{reset_ms:9.2f} {pair:14.0f}"
        )


if __name__ == "__main__":
    main()
