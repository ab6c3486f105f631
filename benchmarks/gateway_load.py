"""Gateway load: N simulated headsets in record-only mode (two hands, no robot) on loopback, beside the floor.

Starts `dexlab gateway` on a private SQLite database and, as its peer, benchmarks/floor_server.py (a bare
`websockets` server that decodes each frame and acks every third: the stack's own floor). Each client
count runs for a bounded time against the floor, then against the gateway, in the same minute; the
line printed per level has the gateway's figures and the floor's (`floor_*`), and `cpu_ratio` =
gateway CPU per frame / floor CPU per frame. Traffic goes only to 127.0.0.1.

    .venv/bin/python benchmarks/gateway_load.py --clients 10,25,50,75,100,150 --seconds 8 [--workers 2]

accepted_fps is stored frames over the streaming window (first frame sent to last frame sent, so
connection setup and the episode saves do not dilute it); send_lag_ms is how far the generator itself
fell behind its schedule (a starved generator, not a slow gateway); gen_cpu_pct is the generator's
own CPU (all its processes); stream_cpu_pct and us_per_frame are the server's CPU from the first frame
sent to the last ack received (sampled every CPU_SAMPLE_S; connection setup and episode saves left out),
per frame sent; loadavg_* is the 1-minute load average.

Overload. Every ack says how late its frame reached the gateway (`age_ms`), and a gateway that falls
behind drops frames older than its overload age and says so with `frames_dropped` (docs/protocol.md
1.10); the clients follow the protocol's advice with gateway.backoff.SendRate (a late ack cuts their
send fraction to 0.9 x their acknowledged rate, a report halves it, fresh acks raise it again;
`--flow-control ignore` to keep sending everything). frames_dropped counts the frames the gateway
reported, client_shed_fps the frames the clients skipped because they were told; frames_lost counts
sent frames that are neither stored nor reported dropped, acked_not_stored acknowledged frames missing
from the database (both must be 0). A client whose connection fails
(keepalive timeout, refused) is counted in clients_failed with its reason, never an unhandled error.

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
from private_gateway import floor_server, private_gateway

MAX_CLIENTS, MAX_SECONDS = 200, 60
STALL_MS = 10.0  # a generator loop overshoot above this is a stall
STALL_SETTLE_S = 0.1  # frames sent this long after a stall count as disturbed (the backlog it left)
CPU_SAMPLE_S = 0.1  # gateway CPU sampling period (for its CPU over the streaming window alone)
SAVE_TIMEOUT_S = 60.0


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

    def leave(self) -> None:
        """One client is ready (or gone: a failed client must not hold the others)."""
        self.waiting -= 1
        if self.waiting == 0:
            self.start_at = max(self.not_before, time.monotonic() + 0.2)
            self.opened.set()

    async def arrive(self) -> float:
        """Wait for the other clients; returns the common start time (monotonic seconds)."""
        self.leave()
        await self.opened.wait()
        return self.start_at


async def _client(url: str, token: str, k: int, rate: float, seconds: float, episode_s: float, hands: dict,
                  out: dict, gate: _StartGate, obey: bool) -> None:
    """One headset; every failure (refused, keepalive timeout, closed) ends up in out["failure"]."""
    from websockets.asyncio.client import connect
    from websockets.exceptions import ConnectionClosed, InvalidHandshake

    from gateway.backoff import SendRate

    sent_at: dict[int, float] = {}
    sent: list[int] = []
    latencies: list[float] = []
    ack_sent: list[float] = []  # send time of each acked frame (to tell stall-disturbed acks apart)
    dropped: list[tuple[int, int, int]] = []
    saved: list[dict] = []
    send_rate = SendRate(rate) if obey else None
    acked, shed, lag, first, last, last_ack = -1, 0, 0.0, None, None, None
    gated = False
    out.update(sent_seqs=np.zeros(0, dtype=np.int64), acked=-1, latencies=np.zeros(0), ack_sent=np.zeros(0),
               episode_ids=[], dropped=[], shed=0, lag=0.0, errors=[])
    try:
        async with connect(url, additional_headers={"Authorization": f"Bearer {token}"}, compression=None,
                           max_size=2**22, open_timeout=60) as ws:
            await ws.send(msgpack.packb({"type": "hello", "protocol": "1.0", "device": f"load-{k}",
                                         "joint_set": "openxr26", "frame": "openxr", "rate_hz": rate}))
            assert msgpack.unpackb(await ws.recv())["type"] == "welcome"
            start_msg = msgpack.packb({"type": "start_episode", "dataset": "load", "task": "bottle",
                                       "control": "none"})
            await ws.send(start_msg)
            assert msgpack.unpackb(await ws.recv())["type"] == "episode_started"
            done = asyncio.Event()
            n = int(seconds * rate)
            per_episode = max(1, int(episode_s * rate)) if episode_s else n  # frames per episode
            episodes = -(-n // per_episode)

            async def reader() -> None:
                nonlocal acked, last_ack
                try:
                    async for raw in ws:
                        msg = msgpack.unpackb(raw)
                        kind = msg["type"]
                        if kind == "ack":
                            now = time.monotonic()
                            acked, last_ack = msg["last_seq"], now
                            t_sent = sent_at.pop(acked)
                            latencies.append(now - t_sent)
                            ack_sent.append(t_sent)
                            if send_rate is not None:
                                send_rate.ack(msg.get("age_ms"), now)
                        elif kind == "frames_dropped":
                            dropped.append((msg["first_seq"], msg["last_seq"], msg["count"]))
                            if send_rate is not None:
                                send_rate.dropped(time.monotonic())
                        elif kind == "episode_saved":
                            saved.append(msg)
                            if len(saved) == episodes:
                                done.set()
                        elif kind == "error":
                            out["errors"].append(msg["code"])
                except ConnectionClosed as exc:
                    out["failure"] = f"reader: {type(exc).__name__}: {exc}"
                finally:
                    done.set()

            task = asyncio.create_task(reader())
            # Headsets are not in phase: client k starts k/N of a period after the common start.
            period = 1.0 / rate
            gated = True
            start = await gate.arrive() + (k * 0.6180339887 % 1.0) * period
            end_msg = msgpack.packb({"type": "end_episode"})
            # The constant part of every frame is packed once; seq and t_client_ns are appended per frame.
            prefix = b"\x84" + msgpack.packb("type") + msgpack.packb("hand_frame") + msgpack.packb("hands") \
                + msgpack.packb(hands) + msgpack.packb("seq")
            t_key = msgpack.packb("t_client_ns")
            try:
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
                    if send_rate is not None and not send_rate.send():
                        shed += 1
                        continue
                    now = time.monotonic()
                    sent_at[seq] = now
                    sent.append(seq)
                    first = now if first is None else first
                    await ws.send(prefix + msgpack.packb(seq) + t_key + msgpack.packb(time.time_ns()))
                last = time.monotonic()
                await ws.send(end_msg)
                await asyncio.wait_for(done.wait(), SAVE_TIMEOUT_S)
                if len(saved) < episodes and "failure" not in out:
                    out["failure"] = f"{len(saved)} of {episodes} episode_saved received"
            finally:
                task.cancel()
                await asyncio.gather(task, return_exceptions=True)
    except (ConnectionClosed, InvalidHandshake, OSError, TimeoutError, AssertionError) as exc:
        out.setdefault("failure", f"{type(exc).__name__}: {exc}"[:200])
    finally:
        if not gated:
            gate.leave()
    out.update(sent_seqs=np.array(sent, dtype=np.int64), acked=acked, latencies=np.array(latencies),
               ack_sent=np.array(ack_sent), episode_ids=[m["episode_id"] for m in saved], first=first,
               last=last, last_ack=last_ack, lag=lag, dropped=dropped, shed=shed)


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
                 start_at: float, obey: bool) -> tuple[list[dict], list[tuple[float, float]]]:
    hands = _hands()
    outs = [{} for _ in ks]
    gate = _StartGate(len(ks), start_at)
    stalls: list[tuple[float, float]] = []
    probe = asyncio.create_task(_lag_probe(stalls))
    await asyncio.gather(*(_client(url, token, k, rate, seconds, episode_s, hands, out, gate, obey)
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


def _stored_seqs(outs: list[dict]) -> list[np.ndarray]:
    """Per client, the hand.seq of every frame the gateway committed."""
    from backend.db.engine import session_scope
    from backend.store.episodes import load_episode_arrays

    with session_scope() as session:
        stored = load_episode_arrays(session, [i for o in outs for i in o["episode_ids"]], ["hand.seq"])
    return [np.concatenate([stored[i]["hand.seq"] for i in o["episode_ids"]] or [np.zeros(0, dtype=np.int64)])
            for o in outs]


def _accounting(outs: list[dict], stored: list[np.ndarray] | None) -> dict:
    """Every sent frame is stored or reported dropped (never both); no acknowledged frame is missing."""
    lost = acked_missing = dropped = dropped_and_stored = accepted = 0
    for i, o in enumerate(outs):
        sent = o["sent_seqs"]
        told = np.zeros(len(sent), dtype=bool)
        for first, last, _ in o["dropped"]:
            told |= (sent >= first) & (sent <= last)
        kept = np.isin(sent, stored[i]) if stored is not None else ~told
        dropped += int(told.sum())
        accepted += int(kept.sum())
        dropped_and_stored += int((kept & told).sum())
        lost += int((~kept & ~told).sum())
        acked_missing += int(((sent <= o["acked"]) & ~kept & ~told).sum())
    return {"accepted": accepted, "frames_dropped": dropped, "frames_lost": lost, "acked_not_stored": acked_missing,
            "dropped_but_stored": dropped_and_stored}


def _level(url: str, token: str, clients: int, rate: float, seconds: float, episode_s: float, pid: int,
           procs: int, obey: bool, floor: bool) -> dict:
    from concurrent.futures import ProcessPoolExecutor

    shards = [list(range(i, clients, procs)) for i in range(min(procs, clients))]
    start_at = time.monotonic() + 1.0  # shards start together unless a shard is still connecting then
    sampler = _CpuSampler(pid)
    sampler.start()
    cpu0, t0 = _cpu_seconds(pid), time.monotonic()
    jobs = [(url, token, ks, rate, seconds, episode_s, start_at, obey) for ks in shards]
    if procs == 1:
        results = [_run_shard(jobs[0])]
    else:
        with ProcessPoolExecutor(len(shards)) as pool:
            results = list(pool.map(_run_shard, jobs))
    wall, cpu = time.monotonic() - t0, _cpu_seconds(pid) - cpu0
    sampler.done.set()
    sampler.join()
    sampler.samples.append((time.monotonic(), _cpu_seconds(pid)))
    all_outs = [o for shard, _, _ in results for o in shard]
    failures = [o["failure"] for o in all_outs if "failure" in o]
    outs = [o for o in all_outs if "failure" not in o]  # a failed client's episode is aborted: not counted
    gen = sum(c for _, c, _ in results)
    if not outs:
        return {"clients": clients, "clients_failed": len(failures), "failures": sorted(set(failures))[:3]}
    first, last = min(o["first"] for o in outs), max(o["last"] for o in outs)
    stalls = sorted((a, b) for _, _, shard_stalls in results for a, b in shard_stalls if b >= first and a <= last)
    counts = _accounting(outs, None if floor else _stored_seqs(outs))
    lat = np.concatenate([o["latencies"] for o in outs]) * 1000
    ack_sent = np.concatenate([o["ack_sent"] for o in outs])
    disturbed = np.zeros(len(lat), dtype=bool)
    for a, b in stalls:
        disturbed |= (ack_sent >= a) & (ack_sent <= b + STALL_SETTLE_S)
    undisturbed = lat[~disturbed]
    stream = last - first  # first frame sent .. last frame sent
    # CPU from past the start burst to the last ack (a server that fell behind works on after the last send;
    # the episode saves start about then), per frame sent in that window
    done = max([last, *(o["last_ack"] for o in outs if o["last_ack"] is not None)])
    stream_cpu = sampler.between(first + STALL_SETTLE_S, done)
    stream_frames = sum(len(o["sent_seqs"]) for o in outs) * (stream - STALL_SETTLE_S) / stream
    stall_ms = [1000 * (b - a) for a, b in stalls]

    def pct(q: float, values: np.ndarray) -> float | None:
        return round(float(np.percentile(values, q)), 2) if len(values) else None

    return {"clients": clients, "episodes": sum(len(o["episode_ids"]) for o in outs),
            "offered_fps": clients * rate, "accepted_fps": round(counts.pop("accepted") / stream, 1),
            "client_shed_fps": round(sum(o["shed"] for o in outs) / stream, 1),
            "p50_ms": pct(50, lat), "p99_ms": pct(99, lat), "max_ms": round(float(lat.max()), 1) if len(lat) else None,
            "send_lag_ms": round(1000 * max(o["lag"] for o in outs), 1),
            "stall_count": len(stalls), "stall_max_ms": round(max(stall_ms, default=0.0), 1),
            "stall_total_ms": round(sum(stall_ms), 1), "p99_undisturbed_ms": pct(99, undisturbed),
            "undisturbed_pct": round(100 * len(undisturbed) / len(lat), 1) if len(lat) else None,
            **counts, "clients_failed": len(failures), "failures": sorted(set(failures))[:3],
            "errors": sum(len(o["errors"]) for o in outs),
            "cpu_pct": round(100 * cpu / wall, 1), "gen_cpu_pct": round(100 * gen / wall, 1),
            "stream_cpu_pct": round(100 * stream_cpu / (done - first - STALL_SETTLE_S), 1),
            "us_per_frame": round(1e6 * stream_cpu / stream_frames, 1),
            "stream_s": round(stream, 2), "wall_s": round(wall, 1)}


FLOOR_KEYS = ("accepted_fps", "p50_ms", "p99_ms", "max_ms", "stall_total_ms", "stream_cpu_pct", "us_per_frame",
              "clients_failed")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clients", default="10,25,50,75,100,150", help="Comma-separated client counts.")
    ap.add_argument("--seconds", type=float, default=15.0,
                    help="Streaming time per level (s); past 11.4 s (1,024 frames) long-episode costs show.")
    ap.add_argument("--rate", type=float, default=90.0, help="Frames per second per headset.")
    ap.add_argument("--episode-seconds", type=float, default=0.0,
                    help="End and start a new episode this often (s), so saves overlap streaming; 0: one episode.")
    ap.add_argument("--workers", type=int, default=1, help="`dexlab gateway --workers N` (processes on one port).")
    ap.add_argument("--gen-procs", type=int, default=1, help="Load-generator processes (clients split over them).")
    ap.add_argument("--flow-control", choices=("obey", "ignore"), default="obey",
                    help="Whether the clients skip frames when the gateway reports `frames_dropped`.")
    ap.add_argument("--no-floor", action="store_true", help="Skip the bare-server peer (no ratios).")
    ap.add_argument("--rounds", type=int, default=1, help="Floor/gateway pairs per level (one line each).")
    args = ap.parse_args()
    levels = [int(c) for c in args.clients.split(",")]
    if max(levels) > MAX_CLIENTS or args.seconds > MAX_SECONDS:
        sys.exit(f"bounded: at most {MAX_CLIENTS} clients and {MAX_SECONDS} s per level")
    from gateway.protocol import PATH

    obey = args.flow_control == "obey"
    run = (args.rate, args.seconds, args.episode_seconds)
    with private_gateway(args.workers, prefix="dexlab-load-") as gateway, \
            floor_server(args.workers) as (floor_url, floor):
        url = gateway.base_url + PATH
        print(f"{os.cpu_count()} cores; {args.rate:.0f} Hz, two hands, msgpack, {args.seconds:g} s per level, "
              f"gateway --workers {args.workers} (floor: the same worker count), {args.gen_procs} generator "
              f"process(es), flow control {args.flow_control}, "
              + (f"a new episode every {args.episode_seconds:g} s" if args.episode_seconds else "one episode each"))
        for clients in levels:
            for round_ in range(args.rounds):  # floor, gateway, floor, gateway, ...: the same minutes for both
                load = os.getloadavg()
                base = {} if args.no_floor else _level(floor_url, gateway.token, clients, *run, floor.pid,
                                                         args.gen_procs, obey, floor=True)
                result = _level(url, gateway.token, clients, *run, gateway.proc.pid, args.gen_procs, obey, floor=False)
                result |= {f"floor_{k}": base.get(k) for k in FLOOR_KEYS if base}
                if base.get("us_per_frame") and result.get("us_per_frame"):
                    result["cpu_ratio"] = round(result["us_per_frame"] / base["us_per_frame"], 2)
                result["round"] = round_
                result["loadavg_before"], result["loadavg_after"] = round(load[0], 2), round(os.getloadavg()[0], 2)
                print(json.dumps(result), flush=True)


if __name__ == "__main__":
    main()
