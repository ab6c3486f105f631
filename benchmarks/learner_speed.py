"""SAC learner throughput: dexlab's SAC (and CL-SAC) against Stable-Baselines3's SAC, side by side.

Both learners get identical networks (2 x 256 actor and twin critics), batch size, optimiser settings,
auto-tuned temperature and a replay buffer pre-filled with the same random transitions; the timed
region is N gradient updates including batch sampling. Rounds alternate between the two so that load
from other processes hits both alike; the table reports medians over rounds.

    .venv/bin/python benchmarks/learner_speed.py       # 1 thread, batch 256 and 512 (add --threads 1 2)
"""

import argparse
import json
import os
import statistics
import sys
import time

import numpy as np

OBS_DIM, ACT_DIM = 20, 8


def _ours(algo: str, batch: int, fill: int, device, hidden: list[int]):
    import torch

    from worker.learn.buffers import ReplayBuffer
    from worker.learn.cl_sac import CLSAC
    from worker.learn.config import config_object, resolve_config
    from worker.learn.sac import SAC

    overrides = (
        {"batch_size": batch, "hidden_sizes": hidden, "expert_batch_size": batch}
        if algo == "cl-sac"
        else {"batch_size": batch, "hidden_sizes": hidden}
    )
    cfg = config_object(resolve_config(algo, "paper", overrides))
    agent = (CLSAC if algo == "cl-sac" else SAC)(cfg, OBS_DIM, ACT_DIM, device)
    rng = np.random.default_rng(0)
    replay = ReplayBuffer(fill, OBS_DIM, ACT_DIM, device)
    replay.extend(*_random_transitions(rng, fill))
    demos = ReplayBuffer(1500, OBS_DIM, ACT_DIM, device)
    demos.extend(*_random_transitions(rng, 1500))

    def run(n: int) -> None:
        for _ in range(n):
            expert = demos.sample_unique(batch) if agent.needs_expert_batch else None
            agent.update(replay.sample(batch), expert)
        if device.type == "cuda":
            torch.cuda.synchronize()

    return run


def _random_transitions(rng, n: int):
    obs = rng.normal(size=(n, OBS_DIM)).astype(np.float32)
    return (
        obs,
        rng.uniform(-1, 1, (n, ACT_DIM)).astype(np.float32),
        rng.normal(size=n).astype(np.float32),
        rng.normal(size=(n, OBS_DIM)).astype(np.float32),
        (rng.random(n) < 0.01).astype(np.float32),
    )


def _sb3(batch: int, fill: int, device, hidden: list[int]):
    import gymnasium as gym
    import torch
    from stable_baselines3 import SAC
    from stable_baselines3.common.logger import configure

    class Dummy(gym.Env):
        observation_space = gym.spaces.Box(-np.inf, np.inf, (OBS_DIM,), np.float32)
        action_space = gym.spaces.Box(-1.0, 1.0, (ACT_DIM,), np.float32)

    model = SAC(
        "MlpPolicy",
        Dummy(),
        learning_rate=7.3e-4,
        buffer_size=fill,
        batch_size=batch,
        tau=0.005,
        gamma=0.98,
        ent_coef="auto",
        learning_starts=0,
        policy_kwargs={"net_arch": hidden},
        device=device,
        seed=0,
    )
    model.set_logger(configure(None, []))
    obs, act, rew, nxt, done = _random_transitions(np.random.default_rng(0), fill)
    for i in range(fill):
        model.replay_buffer.add(
            obs[i : i + 1], nxt[i : i + 1], act[i : i + 1], rew[i : i + 1], done[i : i + 1], [{}]
        )

    def run(n: int) -> None:
        model.train(gradient_steps=n, batch_size=batch)
        if device.type == "cuda":
            torch.cuda.synchronize()

    return run


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--batch-size", type=int, nargs="+", default=[256, 512])
    p.add_argument("--threads", type=int, nargs="+", default=[1], help="torch threads (each value runs both)")
    p.add_argument("--updates", type=int, default=50, help="gradient updates per timed round")
    p.add_argument("--rounds", type=int, default=7, help="alternating rounds per learner (median reported)")
    p.add_argument("--device", default="auto", help="auto picks CUDA when present")
    p.add_argument("--hidden", type=int, nargs="+", default=[256, 256])
    p.add_argument("--fill", type=int, default=20_000, help="transitions pre-filled in each replay buffer")
    p.add_argument("--no-cl", action="store_true", help="skip the CL-SAC row")
    args = p.parse_args(argv)
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    import torch

    from worker.learn.runner import pick_device

    torch.manual_seed(0)
    device = pick_device(args.device)
    rows = []
    for threads in args.threads:
        torch.set_num_threads(threads)
        for batch in args.batch_size:
            rows.append(_measure(args, device, threads, batch))
    print(
        f"device={device} hidden={args.hidden} updates/round={args.updates} rounds={args.rounds} "
        f"torch={torch.__version__} (median gradient updates per second)"
    )
    names = list(rows[0]["updates_per_s"])
    print(f"{'threads':>7} | {'batch':>5} | " + " | ".join(f"{n:>13}" for n in names) + " | dexlab/SB3")
    for row in rows:
        cells = " | ".join(f"{row['updates_per_s'][n]:>9.1f} u/s" for n in names)
        print(f"{row['threads']:>7} | {row['batch_size']:>5} | {cells} | {row['ratio_sac_vs_sb3']:>9.2f}x")
    print(
        json.dumps({"benchmark": "learner_speed", "device": str(device), "hidden": args.hidden, "rows": rows})
    )
    return 0


def _measure(args, device, threads: int, batch: int) -> dict:
    learners = {
        "dexlab SAC": _ours("sac", batch, args.fill, device, args.hidden),
        "SB3 SAC": _sb3(batch, args.fill, device, args.hidden),
    }
    if not args.no_cl:
        learners["dexlab CL-SAC"] = _ours("cl-sac", batch, args.fill, device, args.hidden)
    for run in learners.values():
        run(10)  # warm-up
    rates: dict[str, list[float]] = {name: [] for name in learners}
    for _ in range(args.rounds):
        for name, run in learners.items():
            t = time.perf_counter()
            run(args.updates)
            rates[name].append(args.updates / (time.perf_counter() - t))
    med = {name: statistics.median(r) for name, r in rates.items()}
    return {
        "threads": threads,
        "batch_size": batch,
        "updates_per_s": med,
        "all_rounds": rates,
        "ratio_sac_vs_sb3": med["dexlab SAC"] / med["SB3 SAC"],
    }


if __name__ == "__main__":
    raise SystemExit(main())
