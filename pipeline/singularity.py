r"""Dynamic singularities: where the generalized Jacobian J_G loses rank.

For n = 2 the measure is det J_G(θ) [m²] (signed; independent of θ0, since J_G rotates with
the base); a loop that keeps one sign of it crosses no dynamic singularity. For n > 2 it is
the smallest singular value σ_min(J_G) [m], which is ≥ 0, so only its size can be watched.
"""

from __future__ import annotations

import numpy as np

from .arm import FreeFloatingArm

#: below this |measure| a configuration counts as singular (m² for n = 2, m for n > 2)
SINGULAR_THRESHOLD = 1e-6


def jacobian_measure(arm: FreeFloatingArm, jacobian: np.ndarray) -> np.ndarray:
    """det J_G (n = 2) or σ_min(J_G) (n > 2) of Jacobians (..., 2, n)."""
    if arm.n == 2:
        return np.linalg.det(jacobian)
    return np.linalg.svd(jacobian, compute_uv=False)[..., -1]


def singularity_measure(arm: FreeFloatingArm, theta) -> np.ndarray:
    """det J_G (n = 2) or σ_min(J_G) (n > 2) at joint angles (..., n)."""
    return jacobian_measure(arm, arm.generalized_jacobian(theta))


def crosses_singularity(measure: np.ndarray, threshold: float = SINGULAR_THRESHOLD) -> bool:
    """Whether samples of the measure along a closed path meet or cross a singularity."""
    measure = np.asarray(measure)
    if np.min(np.abs(measure)) < threshold:
        return True
    return bool(np.any(measure > 0) and np.any(measure < 0))
