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


def random_ellipses(start, plane, count, seed, largest_log_axis=0.0):
    """``count`` ellipses through random starts on ``plane`` (the other joints of ``start`` held), with
    log-uniform semi-axes in [e⁻³, e^largest_log_axis] rad and a random orientation."""
    from pipeline.loops import EllipseLoop

    rng = np.random.default_rng(seed)
    loops = []
    for _ in range(count):
        at = list(start)
        at[plane[0]], at[plane[1]] = rng.uniform(-np.pi, np.pi, 2)
        a, b = np.exp(rng.uniform(-3, largest_log_axis, 2))
        loops.append(EllipseLoop(tuple(at), plane, a, b, rng.uniform(-np.pi, np.pi)))
    return loops
