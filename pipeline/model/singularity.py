r"""Dynamic singularities: where the generalized Jacobian J_G loses rank.

The **singularity margin** m(θ) measures the distance from rank loss:

- J_G square (n = 2 with one end effector, n = 4 with two, …): :math:`m = \det J_G(\theta)`
  [m²/rad² for 2 × 2, (m/rad)^n in general], signed, independent of θ0 (J_G rotates with the
  base); a closed path that keeps one sign of it crosses no dynamic singularity;
- otherwise: :math:`m = \sigma_{min}(J_G(\theta))` [m/rad], the smallest singular value of the
  (stacked, 2k × n) J_G, ≥ 0, so only its size can be watched.
"""

from __future__ import annotations

import numpy as np

#: below this |margin| a configuration counts as singular (m²/rad² for n = 2, m/rad for n > 2)
SINGULAR_THRESHOLD = 1e-6


_POWERS = {2: "²", 3: "³", 4: "⁴", 5: "⁵", 6: "⁶", 7: "⁷", 8: "⁸", 9: "⁹"}


def margin_unit(n: int, rows: int = 2) -> str:
    """The unit of the singularity margin of an n-joint arm whose J_G has ``rows`` rows (two per end effector)."""
    if rows != n:
        return "m/rad"
    power = _POWERS.get(n, f"^{n}")
    return f"m{power}/rad{power}"


def margin_label(n: int, rows: int = 2) -> str:
    """What the margin is, in words, for messages, axes and results.json."""
    return "det J_G" if rows == n else "σ_min(J_G)"


def singularity_margin(jacobian: np.ndarray) -> np.ndarray:
    """The margin of Jacobians (..., 2k, n): det J_G where J_G is square, σ_min(J_G) otherwise."""
    jacobian = np.asarray(jacobian)
    if jacobian.shape[-2:] == (2, 2):  # the 2 × 2 determinant in closed form (LAPACK's batched LU costs ~20× more)
        return jacobian[..., 0, 0] * jacobian[..., 1, 1] - jacobian[..., 0, 1] * jacobian[..., 1, 0]
    if jacobian.shape[-2] == jacobian.shape[-1]:
        return np.linalg.det(jacobian)
    return np.linalg.svd(jacobian, compute_uv=False)[..., -1]


def crosses_singularity(margin: np.ndarray, threshold: float = SINGULAR_THRESHOLD) -> bool:
    """Whether margins sampled along a closed path meet or cross a singularity."""
    return bool(crossings(np.asarray(margin)[None], threshold)[0])


def crossings(margins: np.ndarray, threshold: float = SINGULAR_THRESHOLD) -> np.ndarray:
    """:func:`crosses_singularity` of M paths at once, from their margins (M, S): (M,) bool."""
    return (np.min(np.abs(margins), axis=1) < threshold) | (np.any(margins > 0, axis=1) & np.any(margins < 0, axis=1))
