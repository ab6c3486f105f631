"""Env steps per second for each task, against bare stepSimulation of the same scene, and with 2 processes.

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
    """(env steps/s, bare physics-equivalent steps/s, mean reset ms) in this process."""
    env = worker.sim.make_env(task, **options)
    u = env.unwrapped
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
    env.reset(seed=0)
    start = time.perf_counter()
    for i in range(steps):
        if i % 100 == 0:
            env.step(actions[i])  # re-aim the motors now and then, so the arm keeps moving
        for _ in range(u.substeps):
            u.client.stepSimulation()
    bare_s = time.perf_counter() - start
    env.close()
    return steps / env_s, steps / bare_s, 1000 * reset_time / max(resets, 1)


def _worker(args: tuple[str, dict, int]) -> float:
    os.sched_setaffinity(0, {os.getpid() % os.cpu_count()})
    return env_rate(*args)[0]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000, help="env steps per rigid measurement")
    parser.add_argument("--soft-steps", type=int, default=600, help="env steps for the soft-body ball")
    args = parser.parse_args()
    os.sched_setaffinity(0, {0})
    print(f"{'task':18s} {'env steps/s':>12s} {'bare steps/s':>13s} {'overhead':>9s} {'reset ms':>9s} "
          f"{'2 procs total':>14s}")
    for task, options in CASES:
        soft = task == "ball" and not options
        steps = args.soft_steps if soft else args.steps
        env_sps, bare_sps, reset_ms = env_rate(task, options, steps)
        os.sched_setaffinity(0, set(range(os.cpu_count())))
        with mp.get_context("spawn").Pool(2) as pool:
            t0 = time.perf_counter()
            pool.map(_worker, [(task, options, steps)] * 2)
            pair = 2 * steps / (time.perf_counter() - t0)
        os.sched_setaffinity(0, {0})
        print(f"{_label(task, options):18s} {env_sps:12.0f} {bare_sps:13.0f} {bare_sps / env_sps - 1:9.1%} "
              f"{reset_ms:9.2f} {pair:14.0f}")


if __name__ == "__main__":
    main()
