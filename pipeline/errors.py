"""The exceptions the pipeline raises for bad input and failed physics.

Every one carries a message that names the problem (the file, the joint, the spec key, the
configuration); the command line prints it and exits non-zero, never with a traceback.
"""


class PipelineError(Exception):
    """Base class: an error a user can act on."""


class UrdfError(PipelineError):
    """The URDF is missing, malformed, or not a serial planar arm on a free-floating base."""


class SpecError(PipelineError):
    """An experiment spec has an unknown key, a missing key, a wrong type or an impossible value."""


class StageError(PipelineError):
    """A stage could not produce a valid result (no convergence, a dynamic singularity, ...)."""
