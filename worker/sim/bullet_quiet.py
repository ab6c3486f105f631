"""pybullet's native noise kept off the terminal: its build-time banner and the `argv[0]=` of every connect.

The C library writes them with printf/fprintf straight to file descriptors 2 and 1, below Python's
`sys.stdout`/`sys.stderr`, so only pointing those descriptors at /dev/null around the native call
silences them. Importing this module imports pybullet that way (`worker.sim` imports it first); each
connect is wrapped in `silenced((1,))`: only stdout, for the call alone (milliseconds), under a lock, so
log lines (stderr) of other threads are never lost.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import sys
import threading
from collections.abc import Iterator

_LIBC = ctypes.CDLL(None)
_LOCK = threading.Lock()


@contextlib.contextmanager
def silenced(fds: tuple[int, ...]) -> Iterator[None]:
    """Send what native code writes to these file descriptors to /dev/null while the block runs."""
    with _LOCK:
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(Exception):  # a replaced or closed stream has nothing of ours to flush
                stream.flush()
        _LIBC.fflush(None)
        saved = [os.dup(fd) for fd in fds]
        devnull = os.open(os.devnull, os.O_WRONLY)
        try:
            for fd in fds:
                os.dup2(devnull, fd)
            yield
        finally:
            _LIBC.fflush(None)  # C-buffered output of the call goes to /dev/null too, not to the terminal later
            for fd, copy in zip(fds, saved, strict=True):
                os.dup2(copy, fd)
                os.close(copy)
            os.close(devnull)


with silenced((2,)):  # "pybullet build time: ..." on the first import
    import pybullet  # noqa: F401
