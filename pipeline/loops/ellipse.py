r"""The elliptical loop family of Eq. (8).

Through the start configuration :math:`(\theta_{10}, \theta_{20})`, with semi-axes a, b [rad]
and tilt φ [rad] of the a-axis from the θ_p axis, for t ∈ [0, 1]:

.. math::
    \theta_1 &= \theta_{10} + a\cos\phi\,(\cos 2\pi t - 1) - b\sin\phi\,\sin 2\pi t \\
    \theta_2 &= \theta_{20} + a\sin\phi\,(\cos 2\pi t - 1) + b\cos\phi\,\sin 2\pi t

The centre is :math:`c = \theta_0 - a\,u` with :math:`u = (\cos\phi, \sin\phi)`,
:math:`v = (-\sin\phi, \cos\phi)`, and :math:`\theta(t) = c + a\cos(2\pi t)\,u + b\sin(2\pi t)\,v`:
the loop runs counter-clockwise and encloses the signed area πab [rad²].

Parameters p = (a, b, φ). The search keeps the area (a db + b da = 0, the note's constraint)
on the chart x = (ln a, φ) (``metric = "log"``, the natural coordinate: d ln a = −d ln b) or
x = (a, φ) (``metric = "radians"``, Eq. 10 as printed), with b = ab₀/a.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from ..errors import SpecError
from ..schema import ANGLE_BOUND, REQUIRED, key
from ..serialize import Entry
from ..words import counted, finite
from .family import TWO_PI, PlaneLoop

MIN_AXIS = 1e-6  #: rad; a semi-axis below this is a collapsed ellipse
#: rad; the smallest semi-axis a spec may give: ζ of a loop scales with its area, and below this
#: it would sink under the search tolerance without the loop being holonomic
MIN_SPEC_AXIS = 1e-3
#: |ln a| beyond this leaves one axis below MIN_AXIS for any area a spec allows (and e^x overflows past 709)
LOG_AXIS_BOUND = 700.0


@dataclass(frozen=True)
class EllipseTable:
    """``[loop]`` keys of ``family = "ellipse"`` (Eq. 8, 14)."""

    a: float = key(REQUIRED, ge=MIN_SPEC_AXIS, le=math.pi, doc="semi-axis along u = (cos φ, sin φ) [rad]")
    b: float = key(REQUIRED, ge=MIN_SPEC_AXIS, le=math.pi, doc="semi-axis along v = (−sin φ, cos φ) [rad]")
    phi: float = key(REQUIRED, ge=-ANGLE_BOUND, le=ANGLE_BOUND, doc="angle of the a-axis from the θ_p axis [rad]")
    area: float | None = key(
        None, gt=0, le=math.pi**3, doc="the loop's area πab [rad²]: a and b scaled by one factor to it (b/a kept)"
    )

    def axes(self) -> tuple[float, float]:
        """(a, b) [rad]: as given, or scaled by √(area / πab) to the given area."""
        if self.area is None:
            return self.a, self.b
        scale = math.sqrt(self.area / (math.pi * self.a * self.b))
        a, b = self.a * scale, self.b * scale
        if max(a, b) > math.pi or min(a, b) < MIN_SPEC_AXIS:
            raise SpecError(
                f"loop.area = {self.area:g} rad² makes the semi-axes a = {a:.4g}, b = {b:.4g} rad (b/a = "
                f"{self.b / self.a:.4g} kept): each must lie in [{MIN_SPEC_AXIS:g}, π]; choose a smaller area or "
                "a rounder ellipse"
            )
        return a, b


@dataclass(frozen=True)
class EllipseLoop(PlaneLoop):
    """One member of the family of Eq. (8)."""

    a: float = 0.0  #: semi-axis along u, rad
    b: float = 0.0  #: semi-axis along v, rad
    phi: float = 0.0  #: angle of the a-axis from the θ_p axis, rad

    family: ClassVar[str] = "ellipse"

    def with_params(self, a: float, b: float, phi: float) -> EllipseLoop:
        return replace(self, a=float(a), b=float(b), phi=float(phi))

    @property
    def area(self) -> float:
        """π a b, rad²."""
        return float(np.pi * self.a * self.b)

    @property
    def params(self) -> np.ndarray:
        return np.array([self.a, self.b, self.phi])

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return ("a", "b", "phi")

    def make_family(self) -> EllipseFamily:
        return EllipseFamily(self.start, self.plane)

    def describe(self) -> dict[str, Any]:
        return {"a": self.a, "b": self.b, "phi": self.phi}

    @property
    def simple(self) -> bool:
        """An ellipse never crosses itself."""
        return True

    @property
    def axes(self) -> tuple[np.ndarray, np.ndarray]:
        """Unit vectors u = (cos φ, sin φ) and v = (−sin φ, cos φ) of the semi-axes a and b."""
        u = np.array([np.cos(self.phi), np.sin(self.phi)])
        return u, np.array([-u[1], u[0]])

    @property
    def center(self) -> np.ndarray:
        """Centre of the ellipse in the (θ_p, θ_q) plane, rad."""
        return self.start_in_plane - self.a * self.axes[0]

    def plane_points(self, t: ArrayLike) -> np.ndarray:
        t = np.asarray(t, float)[..., None]
        u, v = self.axes
        return self.center + self.a * np.cos(TWO_PI * t) * u + self.b * np.sin(TWO_PI * t) * v

    @staticmethod
    def plane_points_many(loops: Sequence[EllipseLoop], t: ArrayLike) -> np.ndarray:
        """:meth:`plane_points` (R, N, 2) of R ellipses at t (N,), the same numbers in one pass."""
        a, b, ux, uy, cos, sin = _many(loops, t)
        start = np.array([(loop.start[loop.plane[0]], loop.start[loop.plane[1]]) for loop in loops])
        cx, cy = start[:, 0:1] - a * ux, start[:, 1:2] - a * uy  # the centre c = s − a u
        # c + a cos(2πt) u + b sin(2πt) v, v = (−u_y, u_x): plane_points's products, a component at a time
        ac, bs = a * cos, b * sin
        return np.stack([cx + ac * ux + bs * -uy, cy + ac * uy + bs * ux], -1)

    @staticmethod
    def plane_tangent_many(loops: Sequence[EllipseLoop], t: ArrayLike) -> np.ndarray:
        """:meth:`plane_tangent` (R, N, 2) of R ellipses at t (N,), the same numbers in one pass."""
        a, b, ux, uy, cos, sin = _many(loops, t)
        a_s, bc = -a * sin, b * cos
        return np.stack([TWO_PI * (a_s * ux + bc * -uy), TWO_PI * (a_s * uy + bc * ux)], -1)

    def plane_tangent(self, t: ArrayLike) -> np.ndarray:
        t = np.asarray(t, float)[..., None]
        u, v = self.axes
        return TWO_PI * (-self.a * np.sin(TWO_PI * t) * u + self.b * np.cos(TWO_PI * t) * v)

    def plane_at(self, t: float) -> tuple[float, float, float, float]:
        cs, sn = math.cos(TWO_PI * t), math.sin(TWO_PI * t)
        ux, uy = math.cos(self.phi), math.sin(self.phi)
        x0, y0 = self.start[self.plane[0]], self.start[self.plane[1]]
        a, b = self.a, self.b
        return (
            x0 + a * ux * (cs - 1.0) - b * uy * sn,
            y0 + a * uy * (cs - 1.0) + b * ux * sn,
            TWO_PI * (-a * ux * sn - b * uy * cs),
            TWO_PI * (-a * uy * sn + b * ux * cs),
        )


def _many(loops: Sequence[EllipseLoop], t: ArrayLike) -> tuple[np.ndarray, ...]:
    """a, b, u = (cos φ, sin φ) by component, each (R, 1), and cos 2πt, sin 2πt (1, N) of R ellipses:
    (R, N) products, one per component (an (R, N, 2) broadcast would run numpy's inner loop two
    numbers at a time)."""
    a, b, phi = (np.array([getattr(loop, name) for loop in loops])[:, None] for name in ("a", "b", "phi"))
    w = TWO_PI * np.asarray(t, float)[None, :]
    return a, b, np.cos(phi), np.sin(phi), np.cos(w), np.sin(w)


def ellipse_derivatives(a: np.ndarray, b: np.ndarray, phi: np.ndarray, t: np.ndarray) -> np.ndarray:
    r""":meth:`EllipseFamily.parameter_derivatives` (R, 3, ..., 2) of R ellipses (a, b, φ each (R,)) at t (...)."""
    shape = (len(a),) + (1,) * t.ndim
    ux, uy = np.cos(phi).reshape(shape), np.sin(phi).reshape(shape)  # u; v = (−u_y, u_x)
    a, b = a.reshape(shape), b.reshape(shape)
    c1, s1 = np.cos(TWO_PI * t) - 1.0, np.sin(TWO_PI * t)
    ac, bs = a * c1, b * s1  # the products a component at a time, each over (R, ...)
    by_a = np.stack([c1 * ux, c1 * uy], -1)
    by_b = np.stack([s1 * -uy, s1 * ux], -1)
    by_phi = np.stack([ac * -uy - bs * ux, ac * ux - bs * uy], -1)
    return np.stack([by_a, by_b, by_phi], 1)


@dataclass(frozen=True)
class _EllipseChart:
    """x = (ln a, φ) or (a, φ); b = ab₀ / a keeps the area."""

    x0: np.ndarray
    product: float  #: a·b, rad²
    log: bool

    def params(self, x: np.ndarray) -> np.ndarray:
        a = math.exp(x[0]) if self.log else float(x[0])
        return np.array([a, self.product / a if a else math.inf, float(x[1])])

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        a, b, _ = self.params(x)
        da = a if self.log else 1.0  # da/dx0
        return np.array([[da, 0.0], [-b / a * da, 0.0], [0.0, 1.0]])

    def valid(self, x: np.ndarray) -> bool:
        """False where the loop collapses: an axis below :data:`MIN_AXIS` (the other one then far
        beyond any joint range, e^x₀ past floating point included), or a non-finite coordinate."""
        x0, x1 = float(x[0]), float(x[1])  # on Python floats: a search asks this at every step
        if not (math.isfinite(x0) and math.isfinite(x1)) or (not self.log and x0 <= 0):
            return False
        if self.log and abs(x0) > LOG_AXIS_BOUND:
            return False
        a = math.exp(x0) if self.log else x0
        b = self.product / a
        return math.isfinite(a) and math.isfinite(b) and min(a, b) >= MIN_AXIS


class EllipseFamily:
    """Eq. (8) through ``start`` in ``plane``: p = (a, b, φ)."""

    name: ClassVar[str] = "ellipse"
    Table: ClassVar[type] = EllipseTable

    def __init__(self, start: Sequence[float], plane: tuple[int, int] = (0, 1)):
        self.start, self.plane = tuple(float(x) for x in start), (int(plane[0]), int(plane[1]))

    @classmethod
    def from_table(
        cls, table: EllipseTable, start: Sequence[float], plane: tuple[int, int]
    ) -> tuple[EllipseFamily, np.ndarray]:
        return cls(start, plane), np.array([*table.axes(), table.phi])

    def loop(self, p: np.ndarray) -> EllipseLoop:
        return EllipseLoop(self.start, self.plane, float(p[0]), float(p[1]), float(p[2]))

    def parameter_derivatives(self, p: np.ndarray, t: ArrayLike) -> np.ndarray:
        r"""∂θ/∂a = (cos 2πt − 1) u, ∂θ/∂b = sin 2πt v, ∂θ/∂φ = a (cos 2πt − 1) v − b sin 2πt u."""
        a, b, phi = (np.array([float(x)]) for x in p)
        return ellipse_derivatives(a, b, phi, np.asarray(t, float))[0]

    def chart(self, p: np.ndarray, metric: str = "log") -> _EllipseChart:
        a, b, phi = (float(x) for x in p)
        log = metric == "log"
        return _EllipseChart(np.array([math.log(a) if log else a, phi]), a * b, log)

    def holds(self, loop: PlaneLoop) -> np.ndarray | None:
        """The parameters (a, b, φ) of ``loop`` (of this start and plane) as a member of the family, or None
        where it is none (a loop of another shape)."""
        if loop.family != self.name:
            return None
        d = loop.describe()
        return np.array([d["a"], d["b"], d["phi"]])

    @staticmethod
    def parameter_derivatives_many(params: np.ndarray, t: np.ndarray) -> np.ndarray:
        """:meth:`parameter_derivatives` (R, 3, ..., 2) of R ellipses' parameters (R, 3) at t (...), in one pass."""
        a, b, phi = np.asarray(params, float).T
        return ellipse_derivatives(a, b, phi, np.asarray(t, float))


@dataclass(frozen=True)
class CurvePoint:
    """One traced loop: an ellipse through the start with the family's area and ζ = target."""

    a: float  #: rad
    b: float  #: rad
    phi: float  #: rad, in (−π, π]
    zeta: float  #: rad
    clearance: float  #: rad, from the dynamic singular set (0: it meets or crosses it; inf: its plane holds none)
    encloses_curvature_zero: bool
    within_limits: bool  #: every joint stays inside its URDF limits along the loop
    branch: int

    @property
    def x(self) -> np.ndarray:
        """Chart coordinates (ln a, φ)."""
        return np.array([math.log(self.a), self.phi])

    JSON: ClassVar[tuple[Entry, ...]] = (
        "a",
        "b",
        "phi",
        "zeta",
        ("clearance", lambda p: finite(p.clearance)),
        "encloses_curvature_zero",
        "within_limits",
        "branch",
    )


@dataclass
class ZetaCurve:
    """The traced set ζ = target of one constant-area ellipse family (:mod:`pipeline.loops.ellipse_set`)."""

    target: float  #: rad
    product: float  #: a·b of every traced ellipse, rad² (area π a b)
    aspect: tuple[float, float]  #: bounds on b/a
    branches: list[list[CurvePoint]] = field(default_factory=list)
    scan_u: np.ndarray = field(default_factory=lambda: np.zeros(0))  #: (U,) ln a of the scan rows
    scan_phi: np.ndarray = field(default_factory=lambda: np.zeros(0))  #: (P,) φ of the scan columns
    scan_zeta: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))  #: (U, P) ζ on the scan grid
    njev: int = 0  #: gradients of ζ the tracing took
    start: tuple[float, ...] = ()  #: the configuration every traced loop passes through, rad
    plane: tuple[int, int] = (0, 1)  #: the joints they move

    family: ClassVar[str] = "ellipse"  #: the family whose set this is

    @property
    def points(self) -> list[CurvePoint]:
        return [p for branch in self.branches for p in branch]

    def loop_of(self, point: CurvePoint) -> EllipseLoop:
        """The loop of a traced point."""
        return EllipseLoop(self.start, self.plane, point.a, point.b, point.phi)

    def chart_point(self, loop: PlaneLoop) -> tuple[float, float] | None:
        """(a, φ) [rad] of a loop of the family (φ in (−π, π]), where the curve's map can mark it; None for a
        loop of another family."""
        if not isinstance(loop, EllipseLoop):
            return None
        return loop.a, math.pi - (math.pi - loop.phi) % (2 * math.pi)

    @property
    def described(self) -> str:
        """What was traced, in words."""
        return (
            f"traced b/a ∈ [{self.aspect[0]:g}, {self.aspect[1]:g}] and all φ at area "
            f"{math.pi * self.product:.5g} rad²: {counted(len(self.branches), 'branch')}, "
            f"{counted(len(self.points), 'loop')}"
        )

    @property
    def unreached(self) -> str:
        """Why no loop was traced: the family's ζ at this area does not reach the target."""
        lo, hi = float(self.scan_zeta.min()), float(self.scan_zeta.max())
        return (
            f"no loop of the ellipse family reaches ζ = {self.target:g} "
            f"rad: at area {math.pi * self.product:.5g} rad² its loops give ζ from {lo:.3g} to {hi:.3g} rad "
            f"(b/a in [{self.aspect[0]:g}, {self.aspect[1]:g}]); choose a search.target_zeta in that "
            "range or a larger loop"
        )

    JSON: ClassVar[tuple[Entry, ...]] = (
        "target",
        "aspect",
        ("area", lambda c: math.pi * c.product),
        ("branches", lambda c: len(c.branches)),
        ("gradient_evaluations", "njev"),
        "points",
    )
