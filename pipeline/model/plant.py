r"""A plant: the arm as it really is, when the model's parameters are known only to a few percent.

:func:`perturb_urdf` writes a copy of a URDF in which every body's mass, izz and CoM position are
off by relative errors drawn from normal distributions (standard deviations ``mass``, ``izz``,
``com``; seed ``seed``): :math:`m' = m(1 + \sigma_m\varepsilon)`, :math:`I'_{zz} = I_{zz}(1 +
\sigma_I\varepsilon')`, :math:`c' = c(1 + \sigma_c\varepsilon'')` component by component, each ε an
independent standard normal draw, every factor kept ≥ 0.1 so that no body loses its mass. ixx and
iyy scale with izz, so a physical tensor stays physical. The geometry (joints, end effector) is
the model's: only what identification gets wrong changes.

``inertia`` (a spatial arm's full tensors): every tensor I is perturbed through its second moments
:math:`\Sigma = \tfrac12\operatorname{tr}(I)\,\mathbf 1 - I` (the mass distribution's, positive semidefinite
for any rigid body): :math:`\Sigma' = S\Sigma S`, :math:`S = \exp(\sigma E)` with E symmetric of independent
standard normal entries, and :math:`I' = \operatorname{tr}(\Sigma')\,\mathbf 1 - \Sigma'`. S is positive
definite, so Σ' is a mass distribution's and I' a rigid body's tensor (positive definite, the triangle
inequality kept) whose every entry and principal axis moves by about σ. Its draws come after the others of a
link, so a spec without it keeps its plants.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from ..errors import UrdfError

MIN_FACTOR = 0.1  #: the smallest factor a perturbation may apply
_ENTRIES = {"ixx": (0, 0), "iyy": (1, 1), "izz": (2, 2), "ixy": (0, 1), "ixz": (0, 2), "iyz": (1, 2)}


def perturb_tensor(tensor: np.ndarray, sigma: float, rng: np.random.Generator) -> np.ndarray:
    """A rigid body's inertia tensor (3, 3) [kg·m²] with its second moments perturbed by ``sigma`` (module doc)."""
    second = 0.5 * np.trace(tensor) * np.eye(3) - tensor
    draw = rng.standard_normal((3, 3))
    values, vectors = np.linalg.eigh(0.5 * (draw + draw.T))
    scale = (vectors * np.exp(sigma * values)) @ vectors.T
    moved = scale @ second @ scale
    return np.trace(moved) * np.eye(3) - moved


def _tensor_of(inertia: ET.Element) -> np.ndarray:
    get = {name: float(inertia.get(name, "0")) for name in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")}
    return np.array(
        [
            [get["ixx"], get["ixy"], get["ixz"]],
            [get["ixy"], get["iyy"], get["iyz"]],
            [get["ixz"], get["iyz"], get["izz"]],
        ]
    )


def perturb_urdf(
    source: Path, out: Path, mass: float, izz: float, *, com: float, seed: int, inertia: float = 0.0
) -> Path:
    """Write to ``out`` the URDF ``source`` with perturbed inertial parameters; returns ``out``."""
    try:
        tree = ET.parse(source)
    except (ET.ParseError, OSError) as exc:
        raise UrdfError(f"{source}: cannot read it to make the plant ({exc})") from None
    rng = np.random.default_rng(seed)
    for link in tree.getroot().findall("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        factors = np.maximum(MIN_FACTOR, 1.0 + np.array([mass, izz, com, com, com]) * rng.standard_normal(5))
        mass_el, tensor, origin = inertial.find("mass"), inertial.find("inertia"), inertial.find("origin")
        if mass_el is not None:
            mass_el.set("value", repr(float(mass_el.get("value", "0")) * float(factors[0])))
        if tensor is not None:
            for name in _ENTRIES:
                if tensor.get(name) is not None:
                    tensor.set(name, repr(float(tensor.get(name, "0")) * float(factors[1])))
        if origin is not None and origin.get("xyz") is not None:
            xyz = np.array([float(v) for v in origin.get("xyz", "0 0 0").split()]) * factors[2:]
            origin.set("xyz", " ".join(repr(float(v)) for v in xyz))
        if inertia > 0 and tensor is not None:
            moved = perturb_tensor(_tensor_of(tensor), inertia, rng)
            for name, (i, j) in _ENTRIES.items():
                tensor.set(name, repr(float(moved[i, j])))
    tree.write(out, encoding="unicode", xml_declaration=True)
    return out
