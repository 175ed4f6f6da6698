"""``python -m pipeline``: the command line of :mod:`pipeline.cli`.

Every record is closed and every stream flushed when ``main`` returns, so the process ends there
with ``os._exit``: the interpreter's teardown of the numerical and recording SDKs (scipy,
matplotlib, rerun: about 0.3 s) has nothing left to do but costs as much as a stage.
"""

import os
import sys

from .cli import main

if __name__ == "__main__":  # not when a worker process (multiprocessing's spawn) imports this module
    try:
        code = main()
        sys.stdout.flush()
        sys.stderr.flush()
    except BrokenPipeError:  # the reader went away (`... | head`): what it wanted, it has
        code = 0
    os._exit(code)
