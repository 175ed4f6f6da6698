r"""The Fourier loop family over any set of joints: K harmonics in each of m ≥ 2 joints.

For the joints :math:`j_1 … j_m` of ``joints`` and t ∈ [0, 1],

.. math:: \theta_{j_i}(t) = \theta_{j_i,start} + \sum_{k=1}^{K}
          \big[C_{ik}(\cos 2\pi k t - 1) + S_{ik}\sin 2\pi k t\big],

through the start at t = 0 by construction; the other joints keep their start values. With two
joints this is :class:`~pipeline.loops.fourier.FourierLoop`'s loop; with three or more it is a closed
curve in joint space, which encloses no one area but has one in each joint plane,
:math:`A_{ab} = \pi\sum_k k\,(C_{ak}S_{bk} - S_{ak}C_{bk})` [rad²] (a < b). Their norm
:math:`|A| = (\sum_{a<b} A_{ab}^2)^{1/2}` is the loop's size: the trivial loop (|A| = 0) turns the base
by nothing, so the search keeps |A| fixed, on the chart x ↦ p(x) = x·√(|A|₀ / |A|(x)) (|A| is homogeneous of
degree 2 in p), stepping in x [rad]; the scaling direction changes no loop.

Parameters p = (C.ravel(), S.ravel()) (C and S (m, K)), each ∂θ/∂p a single harmonic in one joint.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from .family import TWO_PI

MIN_SIZE_FRACTION = 1e-6  #: a chart point whose |A| falls below this fraction of |A|₀ is a collapsed loop


def plane_areas(cos: np.ndarray, sin: np.ndarray) -> np.ndarray:
    """The signed areas A_ab (M,) [rad²] of every joint pair a < b of coefficients (m, K), in
    ``itertools.combinations`` order."""
    k = np.arange(1, cos.shape[1] + 1)
    a, b = np.triu_indices(cos.shape[0], 1)
    return np.pi * np.sum(k * (cos[a] * sin[b] - sin[a] * cos[b]), axis=-1)


def loop_size(cos: np.ndarray, sin: np.ndarray) -> float:
    """|A| [rad²]: the norm of the loop's plane areas."""
    return float(np.linalg.norm(plane_areas(cos, sin)))


@dataclass(frozen=True)
class JointFourierLoop:
    """One member of the family: ``cos`` and ``sin`` are (m, K) coefficient tuples of the ``joints``."""

    start: tuple[float, ...]  #: joint values at t = 0 (all n joints)
    joints: tuple[int, ...]  #: 0-based indices of the joints the loop moves
    cos: tuple[tuple[float, ...], ...] = ()
    sin: tuple[tuple[float, ...], ...] = ()

    family: ClassVar[str] = "fourier"

    @property
    def harmonics(self) -> int:
        return len(self.cos[0])

    @property
    def params(self) -> np.ndarray:
        return np.concatenate([np.ravel(self.cos), np.ravel(self.sin)])

    @property
    def parameter_names(self) -> tuple[str, ...]:
        m, k = len(self.joints), self.harmonics
        return tuple(f"{name}[{i}][{j}]" for name in ("cos", "sin") for i in range(m) for j in range(k))

    @property
    def size(self) -> float:
        """|A| [rad²] (module doc)."""
        return loop_size(np.array(self.cos), np.array(self.sin))

    def make_family(self) -> JointFourierFamily:
        return JointFourierFamily(self.start, self.joints, self.harmonics)

    def describe(self) -> dict[str, Any]:
        return {"cos": [list(r) for r in self.cos], "sin": [list(r) for r in self.sin]}

    def _waves(self, t: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.asarray(t, float)[..., None]
        k = np.arange(1, self.harmonics + 1)
        return k, np.cos(TWO_PI * k * t), np.sin(TWO_PI * k * t)

    def joint_values(self, t: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """The moved joints' values (..., m) [rad] and rates θ′ (..., m) [rad per unit t] at t (...)."""
        k, c, s = self._waves(t)
        cos, sin = np.array(self.cos).T, np.array(self.sin).T
        start = np.asarray(self.start, float)[list(self.joints)]
        return start + (c - 1.0) @ cos + s @ sin, TWO_PI * ((-s * k) @ cos + (c * k) @ sin)

    def points(self, t: ArrayLike) -> np.ndarray:
        """Joint values θ(t) (..., n)."""
        _, c, s = self._waves(t)
        out = np.broadcast_to(np.asarray(self.start, float), c.shape[:-1] + (len(self.start),)).copy()
        out[..., list(self.joints)] += (c - 1.0) @ np.array(self.cos).T + s @ np.array(self.sin).T
        return out

    def tangent(self, t: ArrayLike) -> np.ndarray:
        """θ′(t) (..., n): zero for the joints the loop does not move."""
        k, c, s = self._waves(t)
        out = np.zeros(c.shape[:-1] + (len(self.start),))
        out[..., list(self.joints)] = TWO_PI * ((-s * k) @ np.array(self.cos).T + (c * k) @ np.array(self.sin).T)
        return out

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """θ(t) and θ′(t), each (n,), at one t."""
        return self.points(t), self.tangent(t)


@dataclass(frozen=True)
class _SizeChart:
    """x ∈ R^k ↦ p = x √(|A|₀ / |A|(x)): every chart point has the size |A|₀ (module doc)."""

    x0: np.ndarray
    size0: float
    shape: tuple[int, int]  #: (m, K)

    def _split(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        half = self.shape[0] * self.shape[1]
        return x[:half].reshape(self.shape), x[half:].reshape(self.shape)

    def params(self, x: np.ndarray) -> np.ndarray:
        return x * math.sqrt(self.size0 / loop_size(*self._split(x)))

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        cos, sin = self._split(x)
        areas = plane_areas(cos, sin)
        size = float(np.linalg.norm(areas))
        k = np.arange(1, self.shape[1] + 1)
        a, b = np.triu_indices(self.shape[0], 1)
        d_cos, d_sin = np.zeros(self.shape), np.zeros(self.shape)
        for area, i, j in zip(areas, a, b):  # ∂|A|/∂p = Σ A_ab ∂A_ab/∂p / |A|
            d_cos[i] += area * np.pi * k * sin[j]
            d_cos[j] -= area * np.pi * k * sin[i]
            d_sin[i] -= area * np.pi * k * cos[j]
            d_sin[j] += area * np.pi * k * cos[i]
        gradient = np.concatenate([d_cos.ravel(), d_sin.ravel()]) / size
        scale = math.sqrt(self.size0 / size)
        return scale * np.eye(len(x)) - np.outer(x, 0.5 * scale * gradient / size)

    def valid(self, x: np.ndarray) -> bool:
        return bool(np.all(np.isfinite(x)) and loop_size(*self._split(x)) / self.size0 > MIN_SIZE_FRACTION)


class JointFourierFamily:
    """K harmonics per joint through ``start`` in ``joints``: p = (C.ravel(), S.ravel())."""

    name: ClassVar[str] = "fourier"

    def __init__(self, start: Sequence[float], joints: Sequence[int], harmonics: int):
        self.start = tuple(float(x) for x in start)
        self.joints = tuple(int(j) for j in joints)
        self.harmonics = int(harmonics)

    def loop(self, p: np.ndarray) -> JointFourierLoop:
        half = len(self.joints) * self.harmonics
        cos = np.asarray(p[:half], float).reshape(len(self.joints), -1)
        sin = np.asarray(p[half:], float).reshape(len(self.joints), -1)
        return JointFourierLoop(
            self.start, self.joints, tuple(tuple(r) for r in cos.tolist()), tuple(tuple(r) for r in sin.tolist())
        )

    def parameter_derivatives(self, p: np.ndarray, t: ArrayLike) -> np.ndarray:
        """∂θ/∂C_ik = e_i (cos 2πkt − 1), ∂θ/∂S_ik = e_i sin 2πkt: (k, ..., m) in the loop's joints."""
        t = np.asarray(t, float)
        m, harmonics = len(self.joints), self.harmonics
        k = np.arange(1, harmonics + 1)
        waves = (np.cos(TWO_PI * k * t[..., None]) - 1.0, np.sin(TWO_PI * k * t[..., None]))
        out = np.zeros((2 * m * harmonics,) + t.shape + (m,))
        for block, wave in enumerate(waves):
            for i in range(m):
                for j in range(harmonics):
                    out[(block * m + i) * harmonics + j, ..., i] = wave[..., j]
        return out

    def chart(self, p: np.ndarray, metric: str = "log") -> _SizeChart:
        p = np.asarray(p, float)
        loop = self.loop(p)
        return _SizeChart(p.copy(), loop.size, (len(self.joints), self.harmonics))
