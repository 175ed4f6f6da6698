"""The model layer: a URDF checked and loaded into Pinocchio as a free-floating arm.

The only layer that talks to Pinocchio (:mod:`pipeline.model.planar`). Everything above works on
numpy arrays of joint angles, through the :class:`~pipeline.model.arm.Arm` protocol, and only the
modules that load an arm import a model: checking a URDF (:mod:`pipeline.model.urdf`) and everything
that names only the protocol run without Pinocchio.
"""
