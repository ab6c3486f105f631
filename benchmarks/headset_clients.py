"""Rates and latencies of the emulated headset clients through one gateway, beside the simulated headset.

Three clients record `--episodes` episodes each through the same private `dexlab gateway` (real time, the
gateway's simulated robot at 24 Hz, episodes committed to the database), one after the other:

- the WebXR page served at /teleop, in headless Chromium with iwer's emulated Quest 3 (hands, msgpack, webxr25);
- the Unity package's protocol core built with Mono (`tests/headsets/csharp/Driver.cs`, msgpack, xrhands, 60 Hz);
- the peer: `dexlab sim-headset` (`gateway.headset.Headset`, msgpack, openxr26, 60 Hz), the project's
  reference client, measured in the same run.

Everything but the ping round trip is read back from the stored episodes (`hand.t_server_ns`,
`hand.t_client_ns`, `hand.stale`, `step.t_server_ns`), the same way for every client. Frame age is the
gateway's own staleness measure: receive time minus capture time, minus the smallest such difference seen
in the episode (so clock offsets cancel).

    .venv/bin/python benchmarks/headset_clients.py --episodes 3
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from private_gateway import REPO, PrivateGateway, free_port, private_gateway

sys.path.insert(0, str(REPO))
from tests.headsets.clients import (  # noqa: E402 - after the checkout is on the path
    build_driver,
    emulated_quest_page,
    enter_and_calibrate,
    open_and_connect,
    reach_path,
    record_reach,
)


def stream_figures(dataset: str) -> dict[str, float]:
    """Per-episode figures of `dataset`, pooled: frames/s, inter-frame interval and frame age percentiles (ms)."""
    from sqlalchemy import select

    from backend.db.engine import reset_engine_cache, session_scope
    from backend.db.models import Dataset, Episode
    from backend.store.episodes import load_episode_arrays

    reset_engine_cache()
    with session_scope() as session:
        ids = list(session.scalars(select(Episode.id).join(Dataset).where(Dataset.name == dataset)))
        arrays = load_episode_arrays(session, ids)
    rates, steps_hz, intervals, ages, stale = [], [], [], [], []
    for a in arrays.values():
        server, client = a["hand.t_server_ns"].astype(np.int64), a["hand.t_client_ns"].astype(np.int64)
        rates.append((len(server) - 1) / ((server[-1] - server[0]) / 1e9))
        step_t = a["step.t_server_ns"].astype(np.int64)
        steps_hz.append((len(step_t) - 1) / ((step_t[-1] - step_t[0]) / 1e9))
        intervals.append(np.diff(server) / 1e6)
        offset = server - client
        ages.append((offset - offset.min()) / 1e6)
        stale.append(a["hand.stale"].astype(bool))
    iv, age = np.concatenate(intervals), np.concatenate(ages)
    return {"episodes": len(arrays), "frames_hz": float(np.mean(rates)), "steps_hz": float(np.mean(steps_hz)),
            "interval_p50": float(np.percentile(iv, 50)), "interval_p95": float(np.percentile(iv, 95)),
            "age_p50": float(np.percentile(age, 50)), "age_p95": float(np.percentile(age, 95)),
            "stale": float(np.concatenate(stale).mean())}


async def ping_rtt_ms(gw: PrivateGateway, n: int = 50) -> float:
    """Median ping -> pong round trip of a bare `websockets` client (msgpack), the peer's round trip."""
    import msgpack
    from websockets.asyncio.client import connect

    async with connect(gw.base_url + "/v1/teleop", additional_headers={"Authorization": f"Bearer {gw.token}"}) as ws:
        await ws.send(msgpack.packb({"type": "hello", "protocol": "1.0", "device": "bench-ping",
                                     "joint_set": "openxr26", "frame": "openxr", "rate_hz": 60}))
        await ws.recv()
        rtts = []
        for _ in range(n):
            t0 = time.perf_counter()
            await ws.send(msgpack.packb({"type": "ping", "t_client_ns": time.time_ns()}))
            await ws.recv()
            rtts.append((time.perf_counter() - t0) * 1e3)
            await asyncio.sleep(0.02)
    return float(np.median(rtts))


def run_sim_headset(gw: PrivateGateway, episodes: int) -> float:
    from gateway.headset import Headset, HeadsetOptions

    opts = HeadsetOptions(url=gw.base_url, token=gw.token, task="bottle", dataset="bench-sim", episodes=episodes,
                          rate_hz=60.0)
    asyncio.run(Headset(opts).run())
    return asyncio.run(ping_rtt_ms(gw))


def run_webxr(gw: PrivateGateway, episodes: int, workdir: Path) -> float:
    """The page, served by a private API on the same database, records `episodes` reaches; its ping RTT (ms)."""
    port = free_port()
    env = {**os.environ, "DEXLAB_GATEWAY_PORT": gw.base_url.rsplit(":", 1)[1]}
    api = subprocess.Popen([sys.executable, "-m", "uvicorn", "backend.api.main:app", "--host", "127.0.0.1", "--port",
                            str(port), "--log-level", "warning"], cwd=REPO, env=env,
                           stdout=open(workdir / "api.log", "wb"), stderr=subprocess.STDOUT)
    try:
        time.sleep(4)
        with emulated_quest_page(f"http://127.0.0.1:{port}", secure=False) as page:
            open_and_connect(page, gw.token, "bench-webxr")
            enter_and_calibrate(page)
            rtts = []
            for _ in range(episodes):
                record_reach(page, hold_s=1.5)
                rtts.append(float(page.inner_text("#s-rtt")))
        return float(np.median(rtts))
    finally:
        api.terminate()
        api.wait(30)


def run_mono(gw: PrivateGateway, episodes: int, workdir: Path) -> float:
    exe = build_driver(workdir)
    script, _, _ = reach_path()
    path = workdir / "path.json"
    path.write_text(json.dumps(script))
    rtts = []
    for _ in range(episodes):
        out = subprocess.run(["mono", str(exe), "--url", gw.base_url + "/v1/teleop", "--token", gw.token,
                              "--dataset", "bench-mono", "--path", str(path)], capture_output=True, text=True,
                             timeout=120, check=True)
        rtts.append(json.loads(out.stdout.strip().splitlines()[-1])["rtt_ms"])
    return float(np.median(rtts))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=3)
    args = parser.parse_args()
    workdir = Path(tempfile.mkdtemp(prefix="dexlab-headset-bench-"))
    rows = {}
    with private_gateway(workers=1) as gw:
        rtt = {"sim-headset (peer)": run_sim_headset(gw, args.episodes),
               "WebXR page (Chromium + iwer)": run_webxr(gw, args.episodes, workdir),
               "Unity core (Mono)": run_mono(gw, args.episodes, workdir)}
        for (name, ms), dataset in zip(rtt.items(), ("bench-sim", "bench-webxr", "bench-mono"), strict=True):
            rows[name] = {**stream_figures(dataset), "rtt_ms": ms}
    peer = rows["sim-headset (peer)"]
    print("| client | episodes | hand frames/s | robot steps/s | frame interval p50 / p95 (ms) | "
          "frame age p50 / p95 (ms) | stale | ping RTT (ms) | frames/s vs peer |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name, r in rows.items():
        print(f"| {name} | {r['episodes']} | {r['frames_hz']:.1f} | {r['steps_hz']:.1f} | "
              f"{r['interval_p50']:.1f} / {r['interval_p95']:.1f} | {r['age_p50']:.1f} / {r['age_p95']:.1f} | "
              f"{100 * r['stale']:.1f}% | {r['rtt_ms']:.1f} | {r['frames_hz'] / peer['frames_hz']:.2f} |")


if __name__ == "__main__":
    main()
