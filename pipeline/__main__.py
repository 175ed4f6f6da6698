"""``python -m pipeline``: the command line of :mod:`pipeline.cli`.

A SIGINT, SIGTERM or SIGHUP while the modules are still being imported ends the process at once with the
signal's exit status (nothing has started yet); a command sets its own handlers once it starts
anything. Every record is closed and every stream flushed when ``main`` returns, so the process ends
there with ``os._exit``: the interpreter's teardown of the numerical and recording SDKs (scipy,
matplotlib, rerun: about 0.3 s) has nothing left to do but costs as much as a stage.
"""

import os
import signal
import sys


def _while_starting(signum: int, frame: object) -> None:
    """SIGINT, SIGTERM or SIGHUP before the command has set its own handlers (while its modules are imported):
    nothing has started, so nothing is left; the process ends as that signal's exit status says."""
    os.write(2, f"interrupted by {signal.Signals(signum).name} while starting: nothing ran\n".encode())
    os._exit(128 + signum)


if __name__ == "__main__":
    for _signal in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(_signal, _while_starting)

from .cli import main  # noqa: E402 (after the handlers: importing the numerical stack takes a while)

if __name__ == "__main__":  # from here Ctrl-C is Python's KeyboardInterrupt, which main() reports
    signal.signal(signal.SIGINT, signal.default_int_handler)

if __name__ == "__main__":  # not when a worker process (multiprocessing's spawn) imports this module
    try:
        code = main()
        sys.stdout.flush()
        sys.stderr.flush()
    except BrokenPipeError:  # the reader went away (`... | head`): what it wanted, it has
        code = 0
    os._exit(code)
