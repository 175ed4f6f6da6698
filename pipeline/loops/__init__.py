"""The loop layer: closed joint paths through a start configuration, in families (pure numpy).

:data:`FAMILIES` maps a spec's ``loop.family`` to its family class; :mod:`pipeline.loops.zeta`
(which needs the model) computes ζ and its gradient for any of them.
"""

from typing import cast

from .ellipse import EllipseFamily, EllipseLoop
from .family import AreaChart, FamilyType, LoopFamily, PlaneLoop
from .fourier import FourierFamily, FourierLoop

#: every loop family a spec can name, by ``loop.family``
FAMILIES: dict[str, FamilyType] = {cls.name: cast(FamilyType, cls) for cls in (EllipseFamily, FourierFamily)}

__all__ = [
    "FAMILIES",
    "AreaChart",
    "EllipseFamily",
    "EllipseLoop",
    "FamilyType",
    "FourierFamily",
    "FourierLoop",
    "LoopFamily",
    "PlaneLoop",
]
