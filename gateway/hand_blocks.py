"""The msgpack `hands` map read as one NumPy block when its bytes match a known layout exactly.

Reference clients pack every joint the same way: a map `{p: [3 float64], q: [4 float64], r: float64}`,
optionally `flags: 0..15` last, and the whole `hands` map is then the same bytes at every frame but for
the float payloads (and the flag values). Such a map is checked byte for byte against its template
(every map and array header, every key, every 0xcb float64 marker; a flag must be a positive fixint
below 16) and its floats are gathered and byte-swapped in three array operations, without a Python float
per number. A match implies exactly what the strict decode (codec) accepts, with the same values; any
other layout (ints, float32, other key orders, mixed flags) returns None and takes the strict decode.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from itertools import permutations

import numpy as np

from gateway.joints import JOINT_SETS

_F64 = b"\xcb"  # msgpack float64 marker; 8 big-endian payload bytes follow


def _str(s: str) -> bytes:
    return bytes([0xA0 | len(s)]) + s.encode()


def _array(n: int) -> bytes:
    return bytes([0x90 | n]) if n < 16 else b"\xdc" + n.to_bytes(2, "big")


@dataclass(frozen=True)
class _Layout:
    """One byte layout of a `hands` map: its structural bytes, where the floats and the flags sit."""

    mask: np.ndarray  # uint8, 0xff on structural bytes, 0xf0 on a flag's byte, 0 on float payloads
    template: bytes  # what the masked bytes must equal
    floats: np.ndarray  # (n, 64) intp: per joint row, the payload bytes of its 8 values in native byte order
    flags: np.ndarray | None  # intp index of each joint's flag byte
    counts: tuple[tuple[str, int], ...]


def _layout(sides: tuple[str, ...], n: int, flags: bool) -> tuple[bytes, _Layout]:
    out, mask, floats, flag_at = bytearray(), bytearray(), [], []

    def fixed(b: bytes) -> None:
        out.extend(b)
        mask.extend(b"\xff" * len(b))

    def number() -> None:
        fixed(_F64)
        floats.extend(range(len(out), len(out) + 8))
        out.extend(bytes(8))
        mask.extend(bytes(8))

    fixed(bytes([0x80 | len(sides)]))
    for side in sides:
        fixed(_str(side) + b"\x81" + _str("joints") + _array(n))
        for _ in range(n):
            fixed(bytes([0x84 if flags else 0x83]) + _str("p") + _array(3))
            for _ in range(3):
                number()
            fixed(_str("q") + _array(4))
            for _ in range(4):
                number()
            fixed(_str("r"))
            number()
            if flags:
                fixed(_str("flags"))
                flag_at.append(len(out))
                out.append(0)
                mask.append(0xF0)
    index = np.array(floats, dtype=np.intp).reshape(-1, 8)
    if sys.byteorder == "little":  # each value's 8 bytes reversed: the gathered block is native float64 at once
        index = index[:, ::-1]
    return bytes(out), _Layout(np.frombuffer(bytes(mask), np.uint8), bytes(out),
                               np.ascontiguousarray(index).reshape(-1, 64),
                               np.array(flag_at, dtype=np.intp) if flags else None,
                               tuple((side, n) for side in sides))


def _layouts() -> dict[int, list[_Layout]]:
    by_length: dict[int, list[_Layout]] = {}
    for n in sorted({count for count, _ in JOINT_SETS.values()}):
        for k in (1, 2):
            for sides in permutations(("left", "right"), k):
                for flags in (False, True):
                    raw, layout = _layout(sides, n, flags)
                    by_length.setdefault(len(raw), []).append(layout)
    return by_length


_LAYOUTS = _layouts()
_ALL_VALID = np.full(max(count for count, _ in JOINT_SETS.values()) * 2, 15, dtype=np.int64)  # flags omitted
_ALL_VALID.flags.writeable = False  # shared by every frame that omits its flags (the recorder keeps references)


def read(raw: bytes | memoryview) -> tuple[np.ndarray, np.ndarray, tuple[tuple[str, int], ...]] | None:
    """(rows (n, 8) float64, flags (n,) int64, per side its joint count) of a `hands` map, or None."""
    layouts = _LAYOUTS.get(len(raw))
    if layouts is None:
        return None
    b = np.frombuffer(raw, np.uint8)
    for i, layout in enumerate(layouts):
        if (b & layout.mask).tobytes() != layout.template:
            continue
        if i:  # a client keeps its layout: try this one first next time
            layouts.insert(0, layouts.pop(i))
        rows = b[layout.floats].view(np.float64)
        flags = _ALL_VALID[:len(rows)] if layout.flags is None else b[layout.flags].astype(np.int64)
        return rows, flags, layout.counts
    return None
