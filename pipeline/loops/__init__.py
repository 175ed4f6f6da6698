"""The loop layer: closed joint paths through a start configuration, in families (pure numpy).

:data:`FAMILIES` maps a spec's ``loop.family`` to its family class; :mod:`pipeline.loops.zeta`
(which needs the model) computes ζ and its gradient for any of them. A family may have capabilities
the generic stages ask for: its ζ = target set traced (:data:`TRACED_SETS`, by the family's name;
the nearest and safest selections need one), members made of another family's loops
(``holds``: the Fourier family holds Eq. (8)'s ellipses, which seed its optimal loop), and its
parameters' derivatives for many loops at once (``parameter_derivatives_many``, a block of starts).
"""

from typing import cast

from ..registry import Registry
from .ellipse import EllipseFamily, EllipseLoop
from .family import AreaChart, FamilyType, LoopFamily, PlaneLoop
from .fourier import FourierFamily, FourierLoop

#: every loop family a spec can name, by ``loop.family``
FAMILIES = Registry("loop family", {cls.name: cast(FamilyType, cls) for cls in (EllipseFamily, FourierFamily)})

#: the families whose ζ = target set can be traced (:class:`~pipeline.loops.ellipse_set.EllipseSet`), by
#: family name: ``member(loop)`` (the family's member standing for a loop of the same start, plane and area,
#: or None), ``trace``, ``trace_block`` and ``choose``
TRACED_SETS = Registry("traced set", {"ellipse": "pipeline.loops.ellipse_set:EllipseSet"})

__all__ = [
    "FAMILIES",
    "TRACED_SETS",
    "AreaChart",
    "EllipseFamily",
    "EllipseLoop",
    "FamilyType",
    "FourierFamily",
    "FourierLoop",
    "LoopFamily",
    "PlaneLoop",
]
