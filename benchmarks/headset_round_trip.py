"""Does the scripted expert survive the round trip? Recorded-demo success through the gateway vs the expert direct.

For each task, the simulated headset records `--episodes` demonstrations through a private `dexlab gateway`
(real WebSocket on loopback, the gateway's own simulated robot, episodes committed to the database), and
the same seeds are replayed by the scripted expert acting on the simulation directly: the peer measured in
the same run. Success of the recorded demos is read back from the database (the robot's own success
event), not from the headset's view.

    .venv/bin/python benchmarks/headset_round_trip.py --episodes 20 [--tasks bottle ball drill] [--faults] [--fast]
        [--background-training N [--training-nice N]]

Real time (default) streams at `--rate` Hz while the gateway steps the robot at its control rate, as a real
operator would; `--fast` is the lock-step mode (one control step per frame). `--faults` adds the stream
faults a real headset shows: 10 ms send jitter, 2% dropped and 2% reordered frames, 0.1 tracking-loss
bursts a second. `--background-training N` runs N SAC training jobs (real `dexlab worker` processes) for the
whole measurement, as on a server where operators record while training runs; the expert-direct peer runs
under the same load.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import time
from contextlib import nullcontext
from pathlib import Path

from background_training import background_training
from expert_success import run as run_expert_directly
from private_gateway import private_gateway

FAULTS = {"jitter_s": 0.01, "drop": 0.02, "reorder": 0.02, "tracking_loss": 0.1}


def _recorded(dataset: str) -> tuple[int, int, int]:
    """(episodes, successful, complete) stored for `dataset`, from the database."""
    from sqlalchemy import select

    from backend.db.engine import session_scope
    from backend.db.models import Dataset, Episode

    with session_scope() as session:
        episodes = session.scalars(select(Episode).join(Dataset).where(Dataset.name == dataset)).all()
        return len(episodes), sum(bool(e.sim_success) for e in episodes), sum(e.status == "complete" for e in episodes)


def main() -> None:
    import worker.sim

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=20, help="Demonstrations per task (seeds 0..N-1).")
    ap.add_argument("--tasks", nargs="+", default=list(worker.sim.TASKS), choices=worker.sim.TASKS)
    ap.add_argument("--rate", type=float, default=60.0, help="Hand frames per second (real time).")
    ap.add_argument("--fast", action="store_true", help="Lock-step mode instead of real time.")
    ap.add_argument("--faults", action="store_true", help="Jitter, drops, reordering and tracking loss.")
    ap.add_argument("--background-training", type=int, default=0, metavar="N",
                    help="SAC training jobs (one `dexlab worker` each) running during the measurement.")
    ap.add_argument("--training-nice", type=int, default=0, metavar="N",
                    help="Start those workers N nice levels lower than `dexlab worker` puts itself.")
    args = ap.parse_args()

    from gateway.headset import Faults, Headset, HeadsetOptions

    with private_gateway(prefix="dexlab-roundtrip-") as gateway, (
            background_training(args.background_training, Path(os.environ["DEXLAB_DATA_DIR"]),
                                nice=args.training_nice)
            if args.background_training else nullcontext()) as training:
        for task in args.tasks:
            steps_before = training.steps() if training else []
            direct_rate, _, direct_s = run_expert_directly(task, args.episodes)
            dataset = f"roundtrip-{task}"
            opts = HeadsetOptions(url=gateway.base_url, token=gateway.token, task=task, dataset=dataset,
                                  episodes=args.episodes, rate_hz=args.rate, fast=args.fast,
                                  faults=Faults(**FAULTS) if args.faults else Faults())
            start = time.perf_counter()
            summary = asyncio.run(Headset(opts).run())
            stored, successful, complete = _recorded(dataset)
            recorded_rate = successful / max(stored, 1)
            print(json.dumps({
                "task": task, "episodes": args.episodes, "faults": args.faults,
                "mode": "lockstep" if args.fast else f"realtime {args.rate:g} Hz",
                "recorded_success": round(recorded_rate, 3),
                "direct_success": round(direct_rate, 3), "ratio": round(recorded_rate / max(direct_rate, 1e-9), 3),
                "stored": stored, "complete": complete, "headset_says_success": round(summary.success_rate, 3),
                "frames_sent": summary.frames_sent, "errors": dict(summary.errors),
                "seconds": round(time.perf_counter() - start, 1), "direct_seconds": round(direct_s, 1),
                "background_training": args.background_training, "training_nice": args.training_nice,
                "load_1min": round(os.getloadavg()[0], 2),
                "training_steps": [b - a for a, b in zip(steps_before, training.steps() if training else [],
                                                         strict=True)],
            }), flush=True)


if __name__ == "__main__":
    main()
