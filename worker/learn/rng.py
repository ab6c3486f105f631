"""Side streams of torch's RNG: draws that must not move the training stream."""

from collections.abc import Iterator
from contextlib import contextmanager

import torch


@contextmanager
def isolated_rng(device: torch.device, seed: int) -> Iterator[None]:
    """Run a block on a torch RNG stream seeded with ``seed`` and restore the training stream afterwards.

    Used where a draw's count depends on something other than the seed (how often metrics are flushed,
    which depends on the machine's speed: drill seed 42 once gave 58 % and 80 %), or where one algorithm
    draws what its peer does not (CL-SAC's projection head, which would shift BC's mini-batches).
    """
    devices = [device] if device.type == "cuda" else []
    with torch.random.fork_rng(devices=devices):
        torch.manual_seed(seed)
        yield
