"""Gateway load: N simulated headsets in record-only mode (two hands, no robot) on loopback.

Starts `dexlab gateway` on a private SQLite database, runs each client count for a bounded time, and
reports accepted frames/s, p50/p99 ack latency, frames lost (every acknowledged frame must be in the
database) and the gateway's CPU. Traffic goes only to 127.0.0.1.

    .venv/bin/python benchmarks/gateway_load.py --clients 25,50,75,100 --seconds 15 [--workers 2] [--gen-procs 2]

accepted_fps is stored frames over the streaming window (first frame sent to last frame sent, so
connection setup and the episode saves do not dilute it); send_lag_ms is how far the generator itself
fell behind its schedule (a starved generator, not a slow gateway); gen_cpu_pct is the generator's
own CPU (all its processes); gateway_stream_cpu_pct and gateway_us_per_frame are the gateway's CPU
over the streaming window alone (sampled every CPU_SAMPLE_S; connection setup and episode saves left
out), the steadier figure for comparing gateway builds; loadavg_* is the 1-minute load average.

Machine stalls. Each generator process runs a loop-lag probe (a task that sleeps 1 ms and records the
overshoot). The shared 2-vCPU dev VM is sometimes paused for 30-200 ms (on some days one or two a
second at a fixed 500 ms phase, on others a few a minute). A pause hits the gateway and the generator
at the same instant for the same length, and also two processes that only sleep; the guest's tick
accounting does not advance during one: the whole VM is paused, and neither process causes them. After
one, the generator sends its overdue frames at once (each timed from its real send; it yields between
them, so acks are timed as they arrive, not after every client's backlog): p99_ms includes the gateway
draining that backlog and every ack whose round trip spans a pause. stall_count/stall_max_ms/
stall_total_ms are the generator's stalls over STALL_MS; p99_undisturbed_ms is the p99 over the acks of
frames sent outside every disturbed window (a stall, from its start to STALL_SETTLE_S after its end),
undisturbed_pct the share of acks it keeps. p99_ms, the bar's number, is over every ack, unfiltered.
"""

from __future__ import annotations

import argparse
import asyncio
import gc
import json
import os
import sys
import threading
import time
from pathlib import Path

import msgpack
import numpy as np
from private_gateway import private_gateway

MAX_CLIENTS, MAX_SECONDS = 200, 60
STALL_MS = 10.0  # a generator loop overshoot above this is a stall
STALL_SETTLE_S = 0.1  # frames sent this long after a stall count as disturbed (the backlog it left)
CPU_SAMPLE_S = 0.1  # gateway CPU sampling period (for its CPU over the streaming window alone)


def _hands() -> dict:
    from gateway.hand_model import hand_rows

    out = {}
    for side, x in (("left", -0.2), ("right", 0.2)):
        rows = hand_rows(np.array([x, 1.1, -0.4]), np.array([0.0, 0.0, 0.0, 1.0]), 0.3, 0.5)
        out[side] = {"joints": [{"p": r[:3].tolist(), "q": r[3:7].tolist(), "r": float(r[7])} for r in rows]}
    return out


class _StartGate:
    """Holds every client of a shard until all are connected and in their episode, then starts them together."""

    def __init__(self, clients: int, not_before: float) -> None:
        self.waiting, self.not_before = clients, not_before
        self.opened = asyncio.Event()
        self.start_at = 0.0

    async def arrive(self) -> float:
        """Wait for the other clients; returns the common start time (monotonic seconds)."""
        self.waiting -= 1
        if self.waiting == 0:
            self.start_at = max(self.not_before, time.monotonic() + 0.2)
            self.opened.set()
        await self.opened.wait()
        return self.start_at


async def _client(url: str, token: str, k: int, rate: float, seconds: float, episode_s: float, hands: dict,
                  out: dict, gate: _StartGate) -> None:
    from websockets.asyncio.client import connect

    sent_at: dict[int, float] = {}
    latencies: list[float] = []
    ack_sent: list[float] = []  # send time of each acked frame (to tell stall-disturbed acks apart)
    acked = -1
    async with connect(url, additional_headers={"Authorization": f"Bearer {token}"}, compression=None,
                       max_size=2**22) as ws:
        await ws.send(msgpack.packb({"type": "hello", "protocol": "1.0", "device": f"load-{k}",
                                     "joint_set": "openxr26", "frame": "openxr", "rate_hz": rate}))
        assert msgpack.unpackb(await ws.recv())["type"] == "welcome"
        await ws.send(msgpack.packb({"type": "start_episode", "dataset": "load", "task": "bottle",
                                     "control": "none"}))
        assert msgpack.unpackb(await ws.recv())["type"] == "episode_started"
        done = asyncio.Event()
        saved: list[dict] = []

        async def reader() -> None:
            nonlocal acked
            async for raw in ws:
                msg = msgpack.unpackb(raw)
                if msg["type"] == "ack":
                    now = time.monotonic()
                    acked = msg["last_seq"]
                    t_sent = sent_at.pop(acked)
                    latencies.append(now - t_sent)
                    ack_sent.append(t_sent)
                elif msg["type"] == "episode_saved":
                    saved.append(msg)
                    if len(saved) == episodes:
                        done.set()
                elif msg["type"] == "error":
                    out.setdefault("errors", []).append(msg["code"])

        task = asyncio.create_task(reader())
        # Headsets are not in phase: client k starts k/N of a period after the common start.
        period = 1.0 / rate
        start = await gate.arrive() + (k * 0.6180339887 % 1.0) * period
        n = int(seconds * rate)
        per_episode = max(1, int(episode_s * rate)) if episode_s else n  # frames per episode
        episodes = -(-n // per_episode)
        end_msg = msgpack.packb({"type": "end_episode"})
        start_msg = msgpack.packb({"type": "start_episode", "dataset": "load", "task": "bottle", "control": "none"})
        # The constant part of every frame is packed once; seq and t_client_ns are appended per frame.
        prefix = b"\x84" + msgpack.packb("type") + msgpack.packb("hand_frame") + msgpack.packb("hands") \
            + msgpack.packb(hands) + msgpack.packb("seq")
        t_key = msgpack.packb("t_client_ns")
        lag = 0.0
        for seq in range(n):
            delay = start + seq * period - time.monotonic()
            if delay > 0:
                await asyncio.sleep(delay)
            else:  # behind (after a stall): still yield, so the readers time acks as they arrive, not
                lag = max(lag, -delay)  # after every client has sent its whole backlog
                await asyncio.sleep(0)
            if seq and seq % per_episode == 0:  # back-to-back episodes: the save overlaps everyone's stream
                await ws.send(end_msg)
                await ws.send(start_msg)
            sent_at[seq] = now = time.monotonic()
            if seq == 0:
                first = now
            await ws.send(prefix + msgpack.packb(seq) + t_key + msgpack.packb(time.time_ns()))
        last = time.monotonic()
        await ws.send(msgpack.packb({"type": "end_episode"}))
        await asyncio.wait_for(done.wait(), 60)
        task.cancel()
    out.update(sent=n, acked=acked, latencies=np.array(latencies), ack_sent=np.array(ack_sent),
               episode_ids=[m["episode_id"] for m in saved], first=first, last=last, lag=lag)


def _cpu_seconds(pid: int) -> float:
    """CPU time of `pid` and its child processes that are alive (gateway workers)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except FileNotFoundError:
        return 0.0
    own = (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    try:
        children = Path(f"/proc/{pid}/task/{pid}/children").read_text().split()
    except FileNotFoundError:
        children = []
    return own + sum(_cpu_seconds(int(c)) for c in children)


async def _lag_probe(stalls: list[tuple[float, float]]) -> None:
    """Sleep 1 ms at a time; record (start, end) of every overshoot above STALL_MS (monotonic seconds)."""
    while True:
        t = time.monotonic()
        await asyncio.sleep(0.001)
        end = time.monotonic()
        if (end - t - 0.001) * 1000 > STALL_MS:
            stalls.append((t, end))


async def _shard(url: str, token: str, ks: list[int], rate: float, seconds: float, episode_s: float,
                 start_at: float) -> tuple[list[dict], list[tuple[float, float]]]:
    hands = _hands()
    outs = [{} for _ in ks]
    gate = _StartGate(len(ks), start_at)
    stalls: list[tuple[float, float]] = []
    probe = asyncio.create_task(_lag_probe(stalls))
    await asyncio.gather(*(_client(url, token, k, rate, seconds, episode_s, hands, out, gate)
                           for k, out in zip(ks, outs, strict=True)))
    probe.cancel()
    return outs, stalls


def _run_shard(args: tuple) -> tuple[list[dict], float, list[tuple[float, float]]]:
    """One generator process: its clients' results, its own CPU seconds and its loop stalls."""
    cpu0 = time.process_time()
    # The generator must not stall itself: no cyclic-GC pauses during one bounded level.
    gc.collect()
    gc.freeze()
    gc.disable()
    try:
        outs, stalls = asyncio.run(_shard(*args))
    finally:
        gc.enable()
        gc.unfreeze()
    return outs, time.process_time() - cpu0, stalls


class _CpuSampler(threading.Thread):
    """Samples the gateway's CPU seconds every CPU_SAMPLE_S, to read its CPU over the streaming window."""

    def __init__(self, pid: int) -> None:
        super().__init__(daemon=True)
        self.pid, self.samples, self.done = pid, [(time.monotonic(), _cpu_seconds(pid))], threading.Event()

    def run(self) -> None:
        while not self.done.wait(CPU_SAMPLE_S):
            self.samples.append((time.monotonic(), _cpu_seconds(self.pid)))

    def between(self, t0: float, t1: float) -> float:
        """Gateway CPU seconds from t0 to t1 (monotonic), interpolated between samples."""
        times, cpus = zip(*self.samples, strict=True)
        return float(np.interp(t1, times, cpus) - np.interp(t0, times, cpus))


def _level(url: str, token: str, clients: int, rate: float, seconds: float, episode_s: float, pid: int,
           procs: int) -> dict:
    from concurrent.futures import ProcessPoolExecutor

    shards = [list(range(i, clients, procs)) for i in range(min(procs, clients))]
    start_at = time.monotonic() + 1.0  # shards start together unless a shard is still connecting then
    sampler = _CpuSampler(pid)
    sampler.start()
    cpu0, t0 = _cpu_seconds(pid), time.monotonic()
    if procs == 1:
        results = [_run_shard((url, token, shards[0], rate, seconds, episode_s, start_at))]
    else:
        with ProcessPoolExecutor(len(shards)) as pool:
            results = list(pool.map(_run_shard, [(url, token, ks, rate, seconds, episode_s, start_at)
                                                         for ks in shards]))
    wall, cpu = time.monotonic() - t0, _cpu_seconds(pid) - cpu0
    sampler.done.set()
    sampler.join()
    sampler.samples.append((time.monotonic(), _cpu_seconds(pid)))
    outs = [o for shard, _, _ in results for o in shard]
    gen = sum(c for _, c, _ in results)
    first, last = min(o["first"] for o in outs), max(o["last"] for o in outs)
    stalls = sorted((a, b) for _, _, shard_stalls in results for a, b in shard_stalls if b >= first and a <= last)
    from backend.db.engine import session_scope
    from backend.store.episodes import load_episode_arrays

    with session_scope() as session:
        stored = load_episode_arrays(session, [i for o in outs for i in o["episode_ids"]], ["hand.seq"])
    seqs = [np.concatenate([stored[i]["hand.seq"] for i in o["episode_ids"]]) for o in outs]  # per client
    lost = sum(o["sent"] - len(s) for o, s in zip(outs, seqs, strict=True))
    acked_missing = sum(int((s <= o["acked"]).sum() != o["acked"] + 1) for o, s in zip(outs, seqs, strict=True))
    lat = np.concatenate([o["latencies"] for o in outs]) * 1000
    ack_sent = np.concatenate([o["ack_sent"] for o in outs])
    disturbed = np.zeros(len(lat), dtype=bool)
    for a, b in stalls:
        disturbed |= (ack_sent >= a) & (ack_sent <= b + STALL_SETTLE_S)
    undisturbed = lat[~disturbed]
    accepted = sum(len(s) for s in seqs)
    stream = last - first  # first frame sent .. last frame sent
    stream_cpu = sampler.between(first + STALL_SETTLE_S, last)  # past the start burst, before the saves
    stream_frames = accepted * (stream - STALL_SETTLE_S) / stream
    stall_ms = [1000 * (b - a) for a, b in stalls]
    return {"clients": clients, "episodes": sum(len(o["episode_ids"]) for o in outs),
            "offered_fps": clients * rate, "accepted_fps": round(accepted / stream, 1),
            "p50_ms": round(float(np.percentile(lat, 50)), 2), "p99_ms": round(float(np.percentile(lat, 99)), 2),
            "max_ms": round(float(lat.max()), 1), "send_lag_ms": round(1000 * max(o["lag"] for o in outs), 1),
            "stall_count": len(stalls), "stall_max_ms": round(max(stall_ms, default=0.0), 1),
            "stall_total_ms": round(sum(stall_ms), 1),
            "p99_undisturbed_ms": round(float(np.percentile(undisturbed, 99)), 2) if len(undisturbed) else None,
            "undisturbed_pct": round(100 * len(undisturbed) / len(lat), 1),
            "frames_lost": lost, "acked_not_stored": acked_missing,
            "errors": sum(len(o.get("errors", [])) for o in outs),
            "gateway_cpu_pct": round(100 * cpu / wall, 1), "gen_cpu_pct": round(100 * gen / wall, 1),
            "gateway_stream_cpu_pct": round(100 * stream_cpu / (stream - STALL_SETTLE_S), 1),
            "gateway_us_per_frame": round(1e6 * stream_cpu / stream_frames, 1),
            "stream_s": round(stream, 2), "wall_s": round(wall, 1)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clients", default="25,50,75,100", help="Comma-separated client counts.")
    ap.add_argument("--seconds", type=float, default=15.0,
                    help="Streaming time per level (s); past 11.4 s (1,024 frames) long-episode costs show.")
    ap.add_argument("--rate", type=float, default=90.0, help="Frames per second per headset.")
    ap.add_argument("--episode-seconds", type=float, default=0.0,
                    help="End and start a new episode this often (s), so saves overlap streaming; 0: one episode.")
    ap.add_argument("--workers", type=int, default=1, help="`dexlab gateway --workers N` (processes on one port).")
    ap.add_argument("--gen-procs", type=int, default=1, help="Load-generator processes (clients split over them).")
    args = ap.parse_args()
    levels = [int(c) for c in args.clients.split(",")]
    if max(levels) > MAX_CLIENTS or args.seconds > MAX_SECONDS:
        sys.exit(f"bounded: at most {MAX_CLIENTS} clients and {MAX_SECONDS} s per level")
    from gateway.protocol import PATH

    with private_gateway(args.workers, prefix="dexlab-load-") as gateway:
        url = gateway.base_url + PATH
        print(f"{os.cpu_count()} cores; {args.rate:.0f} Hz, two hands, msgpack, {args.seconds:g} s per level, "
              f"gateway --workers {args.workers}, {args.gen_procs} generator process(es), "
              + (f"a new episode every {args.episode_seconds:g} s" if args.episode_seconds else "one episode each"))
        for clients in levels:
            load = os.getloadavg()
            result = _level(url, gateway.token, clients, args.rate, args.seconds, args.episode_seconds,
                            gateway.proc.pid, args.gen_procs)
            result["loadavg_before"], result["loadavg_after"] = round(load[0], 2), round(os.getloadavg()[0], 2)
            print(json.dumps(result), flush=True)


if __name__ == "__main__":
    main()
