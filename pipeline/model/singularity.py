r"""Dynamic singularities: where the generalized Jacobian J_G loses rank.

The **singularity margin** m(θ) measures the distance from rank loss:

- n = 2: :math:`m = \det J_G(\theta)` [m²/rad²], signed, independent of θ0 (J_G rotates with the
  base); a closed path that keeps one sign of it crosses no dynamic singularity;
- n > 2: :math:`m = \sigma_{min}(J_G(\theta))` [m/rad], the smallest singular value, ≥ 0, so
  only its size can be watched.
"""

from __future__ import annotations

import numpy as np

#: below this |margin| a configuration counts as singular (m²/rad² for n = 2, m/rad for n > 2)
SINGULAR_THRESHOLD = 1e-6


def margin_unit(n: int) -> str:
    """The unit of the singularity margin of an n-joint arm."""
    return "m²/rad²" if n == 2 else "m/rad"


def margin_label(n: int) -> str:
    """What the margin is, in words, for messages and axes."""
    return "det J_G" if n == 2 else "σ_min(J_G)"


def singularity_margin(jacobian: np.ndarray) -> np.ndarray:
    """The margin of Jacobians (..., 2, n): det J_G for n = 2, σ_min(J_G) for n > 2."""
    jacobian = np.asarray(jacobian)
    if jacobian.shape[-1] == 2:  # the 2 × 2 determinant in closed form (LAPACK's batched LU costs ~20× more)
        return jacobian[..., 0, 0] * jacobian[..., 1, 1] - jacobian[..., 0, 1] * jacobian[..., 1, 0]
    return np.linalg.svd(jacobian, compute_uv=False)[..., -1]


def crosses_singularity(margin: np.ndarray, threshold: float = SINGULAR_THRESHOLD) -> bool:
    """Whether margins sampled along a closed path meet or cross a singularity."""
    margin = np.asarray(margin)
    if np.min(np.abs(margin)) < threshold:
        return True
    return bool(np.any(margin > 0) and np.any(margin < 0))
