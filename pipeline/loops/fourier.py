r"""The Fourier loop family: K harmonics in each of the loop plane's two joints.

For the joints i ∈ (p, q) of ``plane`` and t ∈ [0, 1],

.. math:: \theta_i(t) = \theta_{i,start} + \sum_{k=1}^{K}
          \big[C_{ik}(\cos 2\pi k t - 1) + S_{ik}\sin 2\pi k t\big],

which passes through the start at t = 0 by construction. Its signed area is

.. math:: A = \tfrac12\oint(\theta_p\,d\theta_q - \theta_q\,d\theta_p)
          = \pi\sum_k k\,(C_{1k} S_{2k} - S_{1k} C_{2k}) \quad [\mathrm{rad}^2].

At K = 1 it holds the ellipse of Eq. (8): C₁₁ = a cos φ, C₂₁ = a sin φ, S₁₁ = −b sin φ,
S₂₁ = b cos φ. Parameters p = (C₁₁ … C₁K, C₂₁ … C₂K, S₁₁ … S₁K, S₂₁ … S₂K), each ∂θ/∂p a single
harmonic. A is homogeneous of degree 2 in p, so the chart x ↦ p(x) = x·√(A₀/A(x)) keeps the
area A₀ exactly; the search steps in x (in radians whatever ``metric`` says: the coefficients
have no natural log scale). The scaling direction has ∂ζ/∂x = 0, so it never moves the search.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from ..errors import SpecError
from ..schema import REQUIRED, key
from .family import TWO_PI, PlaneLoop
from .joint_fourier import loop_size

MIN_SPEC_AREA = 1e-6  #: rad², the smallest |area| a spec's loop may enclose
MIN_AREA_FRACTION = 1e-6  #: a chart point whose area falls below this fraction of A₀ is a collapsed loop


def signed_area(cos: np.ndarray, sin: np.ndarray) -> float:
    """π Σ_k k (C_1k S_2k − S_1k C_2k) for coefficient arrays (2, K), rad²."""
    k = np.arange(1, cos.shape[1] + 1)
    return float(np.pi * np.sum(k * (cos[0] * sin[1] - sin[0] * cos[1])))


@dataclass(frozen=True)
class FourierTable:
    """``[loop]`` keys of ``family = "fourier"``."""

    harmonics: int = key(REQUIRED, ge=1, le=64, doc="K, harmonics per joint")
    cos: tuple[tuple[float, ...], ...] = key(
        REQUIRED,
        ge=-TWO_PI,
        le=TWO_PI,
        doc="[[C_11, …, C_1K], [C_21, …, C_2K], …] [rad], one row per loop joint",
    )
    sin: tuple[tuple[float, ...], ...] = key(
        REQUIRED, ge=-TWO_PI, le=TWO_PI, doc="[[S_11, …, S_1K], [S_21, …, S_2K], …] [rad], one row per loop joint"
    )

    def __post_init__(self) -> None:
        for name in ("cos", "sin"):
            rows = getattr(self, name)
            for i, row in enumerate(rows):
                if len(row) != self.harmonics:
                    raise SpecError(f"loop.{name}[{i}] must have harmonics = {self.harmonics} values (got {len(row)})")
        if len(self.cos) != len(self.sin):
            raise SpecError(f"loop.cos and loop.sin need as many rows (got {len(self.cos)} and {len(self.sin)})")
        if len(self.cos) < 2:
            raise SpecError(f"loop.cos and loop.sin need a row per loop joint, two or more (got {len(self.cos)})")
        if len(self.cos) == 2:
            area = signed_area(np.array(self.cos), np.array(self.sin))
            if abs(area) < MIN_SPEC_AREA:
                raise SpecError(
                    f"loop.cos and loop.sin enclose an area of {area:.3g} rad² (π Σ k (C_1k S_2k − S_1k C_2k)); "
                    f"a loop needs at least {MIN_SPEC_AREA:g} rad² for ζ to be resolved"
                )
            return
        size = loop_size(np.array(self.cos), np.array(self.sin))
        if size < MIN_SPEC_AREA:
            raise SpecError(
                f"loop.cos and loop.sin enclose areas of norm {size:.3g} rad² in the joint planes; a loop needs "
                f"at least {MIN_SPEC_AREA:g} rad² for its net rotation to be resolved"
            )


@dataclass(frozen=True)
class FourierLoop(PlaneLoop):
    """One member of the Fourier family; ``cos`` and ``sin`` are (2, K) coefficient tuples."""

    cos: tuple[tuple[float, ...], ...] = ()
    sin: tuple[tuple[float, ...], ...] = ()

    family: ClassVar[str] = "fourier"

    @property
    def harmonics(self) -> int:
        return len(self.cos[0])

    @property
    def area(self) -> float:
        return signed_area(np.array(self.cos), np.array(self.sin))

    @property
    def params(self) -> np.ndarray:
        return np.concatenate([np.ravel(self.cos), np.ravel(self.sin)])

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return tuple(f"{name}[{i}][{k}]" for name in ("cos", "sin") for i in range(2) for k in range(self.harmonics))

    def make_family(self) -> FourierFamily:
        return FourierFamily(self.start, self.plane, self.harmonics)

    def describe(self) -> dict[str, Any]:
        return {"cos": [list(r) for r in self.cos], "sin": [list(r) for r in self.sin]}

    def _waves(self, t: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.asarray(t, float)[..., None]
        k = np.arange(1, self.harmonics + 1)
        return k, np.cos(TWO_PI * k * t), np.sin(TWO_PI * k * t)

    def plane_points(self, t: ArrayLike) -> np.ndarray:
        _, c, s = self._waves(t)
        cos, sin = np.array(self.cos), np.array(self.sin)
        offset = np.stack([(c - 1.0) @ cos[i] + s @ sin[i] for i in range(2)], -1)
        return self.start_in_plane + offset

    def plane_tangent(self, t: ArrayLike) -> np.ndarray:
        k, c, s = self._waves(t)
        cos, sin = np.array(self.cos), np.array(self.sin)
        return np.stack([TWO_PI * ((-s * k) @ cos[i] + (c * k) @ sin[i]) for i in range(2)], -1)

    def plane_at(self, t: float) -> tuple[float, float, float, float]:
        x, y = self.start[self.plane[0]], self.start[self.plane[1]]
        dx = dy = 0.0
        (c1, c2), (s1, s2) = self.cos, self.sin
        for k in range(self.harmonics):
            w = TWO_PI * (k + 1)
            ck, sk = math.cos(w * t), math.sin(w * t)
            x += c1[k] * (ck - 1.0) + s1[k] * sk
            y += c2[k] * (ck - 1.0) + s2[k] * sk
            dx += w * (-c1[k] * sk + s1[k] * ck)
            dy += w * (-c2[k] * sk + s2[k] * ck)
        return x, y, dx, dy


@dataclass(frozen=True)
class _ScalingChart:
    """x ∈ R^k ↦ p = x √(A₀ / A(x)): every chart point has the area A₀."""

    x0: np.ndarray
    area0: float
    harmonics: int

    def _area(self, x: np.ndarray) -> float:
        half = 2 * self.harmonics
        return signed_area(x[:half].reshape(2, -1), x[half:].reshape(2, -1))

    def _area_gradient(self, x: np.ndarray) -> np.ndarray:
        half, k = 2 * self.harmonics, np.arange(1, self.harmonics + 1)
        c, s = x[:half].reshape(2, -1), x[half:].reshape(2, -1)
        dc = np.pi * k * np.stack([s[1], -s[0]])
        ds = np.pi * k * np.stack([-c[1], c[0]])
        return np.concatenate([dc.ravel(), ds.ravel()])

    def params(self, x: np.ndarray) -> np.ndarray:
        return x * math.sqrt(self.area0 / self._area(x))

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        area = self._area(x)
        scale = math.sqrt(self.area0 / area)
        # d(scale)/dx = −½ scale ∇A / A
        return scale * np.eye(len(x)) - np.outer(x, 0.5 * scale * self._area_gradient(x) / area)

    def valid(self, x: np.ndarray) -> bool:
        return bool(np.all(np.isfinite(x)) and self._area(x) / self.area0 > MIN_AREA_FRACTION)


class FourierFamily:
    """K harmonics per joint through ``start`` in ``plane``: p = (C.ravel(), S.ravel())."""

    name: ClassVar[str] = "fourier"
    Table: ClassVar[type] = FourierTable

    def __init__(self, start: Sequence[float], plane: tuple[int, int], harmonics: int):
        self.start, self.plane = tuple(float(x) for x in start), (int(plane[0]), int(plane[1]))
        self.harmonics = int(harmonics)

    @classmethod
    def from_table(
        cls, table: FourierTable, start: Sequence[float], plane: tuple[int, int]
    ) -> tuple[FourierFamily, np.ndarray]:
        return cls(start, plane, table.harmonics), np.concatenate([np.ravel(table.cos), np.ravel(table.sin)])

    @classmethod
    def from_ellipse(
        cls, start: Sequence[float], plane: tuple[int, int], ellipse: Sequence[float], harmonics: int = 1
    ) -> tuple[FourierFamily, np.ndarray]:
        """The family and the parameters of Eq. (8)'s ellipse (a, b, φ) [rad], higher harmonics zero."""
        a, b, phi = ellipse
        cos, sin = np.zeros((2, harmonics)), np.zeros((2, harmonics))
        cos[:, 0] = a * math.cos(phi), a * math.sin(phi)
        sin[:, 0] = -b * math.sin(phi), b * math.cos(phi)
        return cls(start, plane, harmonics), np.concatenate([cos.ravel(), sin.ravel()])

    def holds(self, loop: PlaneLoop) -> np.ndarray | None:
        """The parameters of ``loop`` (of this start and plane) as a member of the family, or None: a Fourier
        loop of at most K harmonics (the others zero), or an Eq. (8) ellipse (its first harmonic)."""
        d = loop.describe()
        if loop.family == "ellipse":
            return self.from_ellipse(loop.start, loop.plane, (d["a"], d["b"], d["phi"]), self.harmonics)[1]
        if loop.family != self.name or len(d["cos"][0]) > self.harmonics:
            return None
        cos, sin = np.zeros((2, self.harmonics)), np.zeros((2, self.harmonics))
        given = len(d["cos"][0])
        cos[:, :given], sin[:, :given] = d["cos"], d["sin"]
        return np.concatenate([cos.ravel(), sin.ravel()])

    def loop(self, p: np.ndarray) -> FourierLoop:
        half = 2 * self.harmonics
        cos, sin = np.asarray(p[:half], float).reshape(2, -1), np.asarray(p[half:], float).reshape(2, -1)
        return FourierLoop(
            self.start, self.plane, tuple(tuple(r) for r in cos.tolist()), tuple(tuple(r) for r in sin.tolist())
        )

    def parameter_derivatives(self, p: np.ndarray, t: ArrayLike) -> np.ndarray:
        """∂θ/∂C_ik = e_i (cos 2πkt − 1), ∂θ/∂S_ik = e_i sin 2πkt."""
        t = np.asarray(t, float)
        k = np.arange(1, self.harmonics + 1)
        c = np.cos(TWO_PI * k * t[..., None]) - 1.0  # (..., K)
        s = np.sin(TWO_PI * k * t[..., None])
        out = np.zeros((4 * self.harmonics,) + t.shape + (2,))
        for block, wave in enumerate((c, s)):
            for i in range(2):
                for j in range(self.harmonics):
                    out[(2 * block + i) * self.harmonics + j, ..., i] = wave[..., j]
        return out

    def chart(self, p: np.ndarray, metric: str = "log") -> _ScalingChart:
        p = np.asarray(p, float)
        return _ScalingChart(p.copy(), self.loop(p).area, self.harmonics)
