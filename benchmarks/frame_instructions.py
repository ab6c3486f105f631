"""Instructions per frame of the gateway's and the floor's in-process work, counted by callgrind (load-immune).

Runs gateway_frame_cost.py's two loops (floor: msgpack.unpackb + an ack every third frame; gateway:
`Connection.receive` of a record-only episode) on FRAMES frames inside one `functools.reduce` call, so
that `--toggle-collect=functools_reduce` counts that loop alone. Instructions per frame are the
difference between two frame counts, divided by the difference:

    for n in 100 400; do for side in floor gateway; do PYTHONHASHSEED=0 valgrind --tool=callgrind \
      --collect-atstart=no --toggle-collect=functools_reduce --callgrind-out-file=/dev/null \
      .venv/bin/python benchmarks/frame_instructions.py $side $n 2>&1 | grep Collected; done; done

The connection's clock is frozen, so that no frame ever looks late on a starved machine (a late frame
takes the flow-control path, which would make the count depend on the load). Instruction counts do not
see the kernel or cache misses: NumPy's small-array calls cost more time per instruction than
msgpack's decoder, so read them beside gateway_frame_cost.py's CPU times.
"""

from __future__ import annotations

import asyncio
import functools
import sys
import time

from gateway_frame_cost import _floor, _frames, _gateway, record_only_connection

WARM_FRAMES = 300


def main() -> None:
    side, frames = sys.argv[1], int(sys.argv[2])
    loop = asyncio.new_event_loop()
    now = time.time_ns()  # the connection's frozen clock
    conn, writer = loop.run_until_complete(record_only_connection(clock=lambda: now))
    t0 = time.time_ns()

    def work(raws: list[bytes]) -> object:
        return _floor(raws) if side == "floor" else _gateway(conn, raws)

    loop.run_until_complete(work(_frames(WARM_FRAMES, 0, t0)))
    raws = _frames(frames, WARM_FRAMES, t0)
    functools.reduce(lambda _, __: loop.run_until_complete(work(raws)), [None], None)  # the counted region
    assert not conn.closed
    if side == "gateway":
        assert conn.episode.recorder.num_frames == WARM_FRAMES + frames
    writer.cancel()
    loop.run_until_complete(asyncio.gather(writer, return_exceptions=True))
    loop.close()


if __name__ == "__main__":
    main()
