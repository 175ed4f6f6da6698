r"""The elliptical loop family of Eq. (8).

Through the start configuration :math:`(\theta_{10}, \theta_{20})`, with semi-axes a, b [rad]
and tilt φ [rad] of the a-axis from the θ1 axis, for t ∈ [0, 1]:

.. math::
    \theta_1 &= \theta_{10} + a\cos\phi\,(\cos 2\pi t - 1) - b\sin\phi\,\sin 2\pi t \\
    \theta_2 &= \theta_{20} + a\sin\phi\,(\cos 2\pi t - 1) + b\cos\phi\,\sin 2\pi t

The centre is :math:`c = \theta_0 - a\,u` with :math:`u = (\cos\phi, \sin\phi)`,
:math:`v = (-\sin\phi, \cos\phi)`, and :math:`\theta(t) = c + a\cos(2\pi t)\,u + b\sin(2\pi t)\,v`:
the loop starts at the start configuration and runs counter-clockwise in the (θ_p, θ_q) plane.
For an arm with n > 2 joints the loop lies in the plane of two chosen joints ``plane = (p, q)``;
the other joints stay at their start values. The enclosed area is πab [rad²].
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

TWO_PI = 2.0 * np.pi


@dataclass(frozen=True)
class EllipticalLoop:
    """One member of the family of Eq. (8)."""

    start: tuple[float, ...]  #: joint angles at t = 0 (all n joints), rad
    a: float  #: semi-axis along u, rad
    b: float  #: semi-axis along v, rad
    phi: float  #: angle of the a-axis from the θ_p axis, rad
    plane: tuple[int, int] = (0, 1)  #: the two joints the loop moves

    @property
    def area(self) -> float:
        """π a b, rad²."""
        return float(np.pi * self.a * self.b)

    def with_params(self, a: float, b: float, phi: float) -> "EllipticalLoop":
        return replace(self, a=float(a), b=float(b), phi=float(phi))

    @property
    def axes(self) -> tuple[np.ndarray, np.ndarray]:
        """Unit vectors u = (cos φ, sin φ) and v = (−sin φ, cos φ) of the semi-axes a and b."""
        u = np.array([np.cos(self.phi), np.sin(self.phi)])
        v = np.array([-np.sin(self.phi), np.cos(self.phi)])
        return u, v

    def _embed(self, plane_points: np.ndarray) -> np.ndarray:
        out = np.broadcast_to(np.asarray(self.start, float), plane_points.shape[:-1] + (len(self.start),)).copy()
        p, q = self.plane
        out[..., p] = plane_points[..., 0]
        out[..., q] = plane_points[..., 1]
        return out

    @property
    def center(self) -> np.ndarray:
        """Centre of the ellipse in the (θ_p, θ_q) plane, rad."""
        u, _ = self.axes
        return np.array([self.start[self.plane[0]], self.start[self.plane[1]]]) - self.a * u

    def plane_points(self, t) -> np.ndarray:
        """Points (..., 2) of the loop in its (θ_p, θ_q) plane at parameters t (...)."""
        t = np.asarray(t, float)[..., None]
        u, v = self.axes
        return self.center + self.a * np.cos(TWO_PI * t) * u + self.b * np.sin(TWO_PI * t) * v

    def points(self, t) -> np.ndarray:
        """Joint angles (..., n) on the loop at t (...), Eq. (8)."""
        return self._embed(self.plane_points(t))

    def plane_tangent(self, t) -> np.ndarray:
        """dθ/dt (..., 2) in the loop plane [rad per unit t]."""
        t = np.asarray(t, float)[..., None]
        u, v = self.axes
        return TWO_PI * (-self.a * np.sin(TWO_PI * t) * u + self.b * np.cos(TWO_PI * t) * v)

    def tangent(self, t) -> np.ndarray:
        """dθ/dt (..., n): zero for the joints outside the loop plane."""
        out = np.zeros(np.shape(t) + (len(self.start),))
        p, q = self.plane
        tan = self.plane_tangent(t)
        out[..., p], out[..., q] = tan[..., 0], tan[..., 1]
        return out

    def interior_points(self, r, s) -> np.ndarray:
        """Joint angles (..., n) at the point c + r (a cos 2πs u + b sin 2πs v), r ∈ [0, 1]."""
        r = np.asarray(r, float)[..., None]
        s = np.asarray(s, float)[..., None]
        u, v = self.axes
        plane = self.center + r * (self.a * np.cos(TWO_PI * s) * u + self.b * np.sin(TWO_PI * s) * v)
        return self._embed(plane)

    def parameter_derivatives(self, t) -> tuple[np.ndarray, np.ndarray]:
        r"""∂θ/∂a (with b = A/a, so the area stays fixed) and ∂θ/∂φ, each (..., 2) in the plane.

        From Eq. (8): ∂θ/∂a|_b = (cos 2πt − 1) u, ∂θ/∂b = sin 2πt v, and a db + b da = 0 gives
        db/da = −b/a.  ∂θ/∂φ = a (cos 2πt − 1) v − b sin 2πt u.
        """
        t = np.asarray(t, float)[..., None]
        u, v = self.axes
        c1, s1 = np.cos(TWO_PI * t) - 1.0, np.sin(TWO_PI * t)
        d_a = c1 * u - (self.b / self.a) * s1 * v
        d_phi = self.a * c1 * v - self.b * s1 * u
        return d_a, d_phi
