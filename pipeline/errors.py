"""The exceptions the pipeline raises, each with the exit status the command line returns.

Every one carries a message that names the problem (the file, the joint, the spec key, the
configuration); the command line prints it and exits with the class's ``exit_code``, never
with a traceback.

========================  =========  =====================================================
class                     exit code  meaning
========================  =========  =====================================================
:class:`PipelineError`    2          bad input a user can fix (base class)
:class:`UrdfError`        2          a URDF that is missing, malformed or not a planar arm
:class:`SpecError`        2          an unknown key, a missing key, a wrong type or value
:class:`StageError`       1          a stage could not produce a valid result
:class:`NoLoopFound`      1          the loop search's answer: the family has no loop to run
========================  =========  =====================================================

A signal ends a run with 128 + its number (:class:`RunInterrupted`): 130 for SIGINT (Ctrl-C), 143
for SIGTERM, 129 for SIGHUP.
"""

from __future__ import annotations

EXIT_COMPLETE = 0
EXIT_FAILED_RUN = 1
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130


class PipelineError(Exception):
    """Base class: an error a user can act on (bad input unless a subclass says otherwise)."""

    exit_code = EXIT_BAD_INPUT


class UrdfError(PipelineError):
    """The URDF is missing, malformed, or not a serial planar arm on a free-floating base."""


class SpecError(PipelineError):
    """An experiment spec has an unknown key, a missing key, a wrong type or an impossible value."""


class StageError(PipelineError):
    """A stage could not produce a valid result (no convergence, a dynamic singularity, ...)."""

    exit_code = EXIT_FAILED_RUN


class NoLoopFound(StageError):
    """The loop search's answer is that the family has no loop to run: ``outcome`` is ``"no_root"``
    (no loop reaches the target ζ) or ``"singular"`` (every loop that does meets the singular set or
    leaves the joint limits). A run ends with exit status 1; a sweep task records it as a complete row
    with that outcome (an answer, not an error)."""

    def __init__(self, outcome: str, message: str):
        self.outcome = outcome
        super().__init__(message)


class RunInterrupted(BaseException):
    """A signal (SIGINT, SIGTERM, SIGHUP) ended a run; exit status 128 + the signal's number.

    A ``BaseException`` like ``KeyboardInterrupt``, so that no ``except Exception`` swallows it.
    """

    def __init__(self, signum: int):
        import signal

        self.signum = signum
        self.name = signal.Signals(signum).name
        self.exit_code = 128 + signum
        super().__init__(f"interrupted by {self.name}")
