r"""The connection of one joint plane as a trigonometric polynomial, and ζ of loops of one shape
through any start from it.

With the other joints held, the plane's connection g_c(θ_p, θ_q) (c = p, q) [rad/rad] is smooth and
2π-periodic in both angles (every joint is revolute); for the arms here it is analytic and its
Fourier coefficients fall geometrically (on the note's arm by about 40 every two modes). Sampled on
a grid of :data:`GRID`² points, its discrete Fourier coefficients ĝ_c(m) for |m_p|, |m_q| ≤ K give

.. math:: g^K_c(θ) = \sum_{|m|_\infty \le K} \hat g_c(m)\, e^{i m·θ}, \qquad
          |g_c - g^K_c| \le \sum_{|m|_\infty > K} |\hat g_c(m)| \;(+\text{aliasing})

K is the least of :data:`MODES` whose tail is at most :data:`TAIL` · max|g_c|. The bound kept
(:attr:`PlaneSpectrum.bound`, per component) is the larger of the tail and ten times the largest error
met at :data:`CHECK_POINTS` random points against the model (which also sees the aliasing).

ζ of a loop through the start s, its nodes s + o_j and plane tangents t_j (j < N, the trapezoid rule
of :func:`~pipeline.loops.ellipse_set.ellipse_zeta`), is then a trigonometric polynomial in s:

.. math:: ζ^K(s) = \frac1N \sum_j g^K(s + o_j)·t_j = \sum_m e^{i m·s} \sum_c \hat g_c(m) M_c(m),
          \qquad M_c(m) = \frac1N \sum_j t_{jc}\, e^{i m·o_j}

and |ζ − ζ^K| ≤ Σ_c bound_c · (1/N) Σ_j |t_jc|. A scan of many loops of one shape
(:class:`LoopSpectrum`) through many starts is then two matrix products, where the table lookups it
replaces read every node of every loop.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..model.configurations import plane_configurations
from ..model.planar import PlanarArm

GRID = 128  #: samples per angle of the plane's connection (its discrete coefficients reach ±63)
MODES = (4, 6, 8, 10, 12, 16, 20, 24)  #: the mode counts K tried, the least that meets TAIL kept (at most 24:
#: a scan family's coefficients are then 768 × 49 × 49 complex numbers, 30 MB; an arm whose tail is
#: larger there gets a wider bound, so more of its scan from the model)
TAIL = 1e-7  #: the largest tail of the coefficients left out, relative to max|g_c|
CHECK_POINTS = 4096  #: random points where the polynomial is checked against the model
LOOP_SHAPES = 4  #: scans of so many loop families are kept (:meth:`PlaneSpectrum.loops`)
EPS = float(np.finfo(float).eps)


class PlaneSpectrum:
    """The connection (g_p, g_q) of ``arm`` on the plane ``plane`` through ``start`` (its other joints) as
    a trigonometric polynomial of K modes per angle and sign (:attr:`modes`), within :attr:`bound`."""

    def __init__(self, arm: PlanarArm, start: Sequence[float], plane: tuple[int, int], grid: int = GRID):
        self.plane, self.start = plane, np.asarray(start, float)
        axis = 2 * math.pi * np.arange(grid) / grid
        points = np.stack(np.meshgrid(axis, axis, indexing="ij"), -1).reshape(-1, 2)
        g = self._exact(arm, points).reshape(grid, grid, 2)
        spectrum = np.fft.fft2(g, axes=(0, 1)) / grid**2  # ĝ_c(m) at m = fftfreq · grid
        m = np.rint(np.fft.fftfreq(grid, 1 / grid)).astype(int)
        order = np.maximum.outer(np.abs(m), np.abs(m))  # |m|∞ of each coefficient
        size = np.abs(spectrum)
        scale = np.abs(g).max(axis=(0, 1))
        usable = [k for k in MODES if k < grid // 2]
        for k in usable:
            tail = np.array([size[..., c][order > k].sum() for c in (0, 1)])
            if np.all(tail <= TAIL * scale) or k == usable[-1]:
                break
        self.modes = k  #: K: modes −K … K per angle
        keep = np.concatenate([np.arange(0, k + 1), np.arange(grid - k, grid)])  # m = 0 … K, −K … −1
        box = spectrum[np.ix_(keep, keep)]  # (2K+1, 2K+1, 2), modes in the order of :attr:`m`
        self.m = m[keep].astype(float)  #: the modes of each axis of :attr:`coefficients`
        self.coefficients = np.ascontiguousarray(box.transpose(2, 0, 1))  #: ĝ_c(m_p, m_q), (2, 2K+1, 2K+1)
        rounding = 4 * (2 * k + 1) ** 2 * EPS * np.abs(self.coefficients).sum(axis=(1, 2))
        check = np.random.default_rng(0).uniform(-math.pi, math.pi, (CHECK_POINTS, 2))
        met = np.abs(self(check) - self._exact(arm, check)).max(axis=0)
        self.bound = np.maximum(tail + rounding, 10 * met)  #: (2,) [rad/rad], |g_c − g^K_c| at most
        self._loops: dict[bytes, LoopSpectrum] = {}

    def _exact(self, arm: PlanarArm, points: np.ndarray) -> np.ndarray:
        return arm.connection(plane_configurations(self.start, self.plane, points))[..., list(self.plane)]

    def _waves(self, angles: np.ndarray) -> np.ndarray:
        """e^{i m θ} (..., 2K+1) of angles (...)."""
        return np.exp(1j * angles[..., None] * self.m)

    def __call__(self, points: np.ndarray) -> np.ndarray:
        """g^K (..., 2) at plane points (..., 2) [rad]."""
        ep, eq = self._waves(points[..., 0]), self._waves(points[..., 1])
        return np.einsum("...a,cab,...b->...c", ep, self.coefficients, eq).real

    def loops(self, offsets: np.ndarray, tangents: np.ndarray) -> LoopSpectrum:
        """ζ^K of L loops of one shape each through any start: their nodes' offsets o (L, N, 2) [rad] from
        the start and plane tangents θ′ (L, N, 2) [rad] (ζ = mean over the nodes of g · θ′). Kept for the
        next loops of the same nodes (an atlas's blocks scan one family)."""
        key = offsets.tobytes() + tangents.tobytes()
        if key not in self._loops:
            if len(self._loops) >= LOOP_SHAPES:
                self._loops.pop(next(iter(self._loops)))
            self._loops[key] = self._spectrum_of(offsets, tangents)
        return self._loops[key]

    def _spectrum_of(self, offsets: np.ndarray, tangents: np.ndarray) -> LoopSpectrum:
        nodes = offsets.shape[1]
        ep, eq = self._waves(offsets[..., 0]), self._waves(offsets[..., 1])  # (L, N, 2K+1)
        weights = np.einsum("ljc,lja,ljb->lcab", tangents.astype(complex), ep, eq) / nodes  # M_c(m), (L, 2, A, B)
        coefficients = np.einsum("lcab,cab->lab", weights, self.coefficients)
        spread = np.abs(tangents).mean(axis=1)  # (1/N) Σ_j |θ′_jc|, (L, 2)
        rounding = 8 * coefficients[0].size * EPS * np.abs(coefficients).sum(axis=(1, 2))
        # ζ is real, so Ẑ(−m) is the conjugate of Ẑ(m): the modes m_q < 0 are those m_q > 0 counted twice
        k = self.modes
        half = coefficients[:, :, : k + 1] * np.where(self.m[: k + 1] > 0, 2.0, 1.0)
        return LoopSpectrum(self, half, spread @ self.bound + rounding)


class LoopSpectrum:
    """ζ^K of loops of one shape through any start (:meth:`PlaneSpectrum.loops`)."""

    def __init__(self, plane: PlaneSpectrum, half: np.ndarray, bound: np.ndarray):
        self._plane = plane
        loops, a, b = half.shape
        #: Ẑ(m) = Σ_c ĝ_c(m) M_c(m) at m_q ≥ 0, those above 0 doubled, (L, 2K+1, K+1) as (K+1, L (2K+1))
        self._half = np.ascontiguousarray(half.reshape(loops * a, b).T)
        self._shape = (loops, a)
        self.bound = bound  #: (L,) [rad]: |ζ − ζ^K| at most, for every start

    def __call__(self, starts: np.ndarray) -> np.ndarray:
        """ζ^K (S, L) [rad] of the loops through plane starts (S, 2) [rad]: Re Σ_m Ẑ(m) e^{i m_p s_p} e^{i m_q s_q},
        over m_q ≥ 0."""
        k = self._plane.modes
        ep, eq = self._plane._waves(starts[:, 0]), self._plane._waves(starts[:, 1])[:, : k + 1]  # (S, A), (S, K+1)
        along_q = (eq @ self._half).reshape(len(starts), *self._shape)  # (S, L, A)
        return np.matmul(along_q, ep[:, :, None])[..., 0].real  # a matrix-vector product per start
