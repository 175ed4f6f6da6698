"""Signals during a run: SIGINT, SIGTERM and SIGHUP end it as :class:`~pipeline.errors.RunInterrupted`;
while the run's records are finished, further signals are noted and the records still complete.

Python ignores SIGXFSZ, so a file-size limit (``ulimit -f``) or a full disk makes a write fail
with an ``OSError``; run.mcap's writer names the file in it and the runner ends the run there.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType

from ..errors import RunInterrupted

ENDING = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


def _raise(signum: int, frame: FrameType | None) -> None:
    raise RunInterrupted(signum)


@contextmanager
def signals_end_the_run() -> Iterator[None]:
    """Within the block, an ending signal raises :class:`RunInterrupted` (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.signal(s, _raise) for s in ENDING}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


@contextmanager
def signals_deferred(received: list[int]) -> Iterator[None]:
    """Within the block, ending signals are appended to ``received`` instead of interrupting."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.signal(s, lambda signum, frame: received.append(signum)) for s in ENDING}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
