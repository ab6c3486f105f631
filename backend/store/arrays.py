"""Encode numpy arrays to and from `episode_arrays` rows (raw little-endian bytes, dtype, shape)."""

from __future__ import annotations

import numpy as np

ALLOWED_DTYPES = ("float32", "float64", "int64", "int32", "bool", "uint8")


def encode(array: np.ndarray) -> tuple[str, list[int], bytes]:
    """(dtype name, shape, bytes) of a C-contiguous little-endian copy of `array`."""
    arr = np.asarray(array)
    if arr.dtype.name not in ALLOWED_DTYPES:
        raise ValueError(f"unsupported dtype {arr.dtype.name}; use one of {', '.join(ALLOWED_DTYPES)}")
    arr = np.ascontiguousarray(arr, dtype=arr.dtype.newbyteorder("<"))
    return arr.dtype.name, list(arr.shape), arr.tobytes()


def decode(dtype: str, shape: list[int], data: bytes) -> np.ndarray:
    """The array stored by `encode` (a read-only view on `data`)."""
    if dtype not in ALLOWED_DTYPES:
        raise ValueError(f"unsupported dtype {dtype}")
    return np.frombuffer(data, dtype=np.dtype(dtype).newbyteorder("<")).reshape(shape)
