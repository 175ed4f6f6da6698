"""The timing law that drives a loop: one cycle of the loop parameter per cycle of time, at rest at its ends."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from .family import TWO_PI


def timing_law(tau: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Loop parameter s(τ) = τ − sin(2πτ)/(2π) and ds/dτ = 1 − cos(2πτ), τ in cycles.

    s advances by exactly 1 per cycle and its rate vanishes at whole cycles, so the joints
    start and stop each cycle at rest and the motion is C^∞ across cycles.
    """
    tau = np.asarray(tau, float)
    return tau - np.sin(TWO_PI * tau) / TWO_PI, 1.0 - np.cos(TWO_PI * tau)


def timing_law_at(tau: float) -> tuple[float, float]:
    """:func:`timing_law` at one τ, on Python floats."""
    return tau - math.sin(TWO_PI * tau) / TWO_PI, 1.0 - math.cos(TWO_PI * tau)
