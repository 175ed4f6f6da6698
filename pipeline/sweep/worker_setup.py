"""A Dask preload for a sweep's local workers: Ctrl-C is the sweep's to handle, not theirs.

A Ctrl-C at a terminal reaches the whole process group, the local cluster's worker processes with
the sweep. The sweep ends itself (``interrupted``, its rows kept) and closes the cluster; a worker
that took the SIGINT as well would print its own KeyboardInterrupt traceback on the way. Every
worker process (a restarted one too) loads this module when it starts and ignores SIGINT.
"""

import logging
import signal
from typing import Any


def dask_setup(worker: Any) -> None:
    """Dask's preload hook, run in the worker process's main thread before it takes tasks; its
    connections closing as the cluster ends are not news either (Dask's INFO lines, below ERROR)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    logging.getLogger("distributed").setLevel(logging.ERROR)
