"""Loops for tests beyond the note's ellipses."""

import numpy as np

from pipeline.loops import FourierFamily

START = (1.75, -0.15)


def kidney():
    """A Fourier loop (K = 3) through the note's start that is not star-shaped about its centroid."""
    fam = FourierFamily(START, (0, 1), 3)
    cos = np.array([[0.5, 0.0, 0.12], [0.0, 0.18, 0.0]])
    sin = np.array([[0.0, 0.15, 0.0], [0.35, 0.0, -0.1]])
    return fam, np.concatenate([cos.ravel(), sin.ravel()])
