r"""A plant: the arm as it really is, when the model's parameters are known only to a few percent.

:func:`perturb_urdf` writes a copy of a URDF in which every body's mass, izz and CoM position are
off by relative errors drawn from normal distributions (standard deviations ``mass``, ``izz``,
``com``; seed ``seed``): :math:`m' = m(1 + \sigma_m\varepsilon)`, :math:`I'_{zz} = I_{zz}(1 +
\sigma_I\varepsilon')`, :math:`c' = c(1 + \sigma_c\varepsilon'')` component by component, each ε an
independent standard normal draw, every factor kept ≥ 0.1 so that no body loses its mass. ixx and
iyy scale with izz, so a physical tensor stays physical. The geometry (joints, end effector) is
the model's: only what identification gets wrong changes.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from ..errors import UrdfError

MIN_FACTOR = 0.1  #: the smallest factor a perturbation may apply


def perturb_urdf(source: Path, out: Path, mass: float, izz: float, *, com: float, seed: int) -> Path:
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
        mass_el, inertia, origin = inertial.find("mass"), inertial.find("inertia"), inertial.find("origin")
        if mass_el is not None:
            mass_el.set("value", repr(float(mass_el.get("value", "0")) * float(factors[0])))
        if inertia is not None:
            for name in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz"):
                if inertia.get(name) is not None:
                    inertia.set(name, repr(float(inertia.get(name, "0")) * float(factors[1])))
        if origin is not None and origin.get("xyz") is not None:
            xyz = np.array([float(v) for v in origin.get("xyz", "0 0 0").split()]) * factors[2:]
            origin.set("xyz", " ".join(repr(float(v)) for v in xyz))
    tree.write(out, encoding="unicode", xml_declaration=True)
    return out
