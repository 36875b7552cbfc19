"""PyBullet's C library prints "pybullet build time" (stderr) on import and "argv[0]=" (stdout)
on every connect, which would interleave with tables and progress lines. Importing it through
this module, and connecting through `harness.sim.physics.new_client`, drops that chatter."""

from __future__ import annotations

import contextlib
import os
import sys


@contextlib.contextmanager
def _fd_silenced(stream):
    try:
        fd = stream.fileno()
    except (AttributeError, OSError, ValueError):  # stream replaced (pytest capture, notebooks)
        yield
        return
    stream.flush()
    saved = os.dup(fd)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), fd)
        yield
    finally:
        os.dup2(saved, fd)
        os.close(saved)


@contextlib.contextmanager
def c_stdout_silenced():
    """Redirect file descriptors 1 and 2 to /dev/null for the duration (C-level prints too)."""
    with _fd_silenced(sys.stdout), _fd_silenced(sys.stderr):
        yield


with c_stdout_silenced():
    import pybullet  # noqa: E402
    from pybullet_utils import bullet_client  # noqa: E402

__all__ = ["bullet_client", "c_stdout_silenced", "pybullet"]
