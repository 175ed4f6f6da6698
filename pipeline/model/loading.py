"""Loading a validated URDF into Pinocchio: the root joint, the locked joints, the end effectors, the
joints' slots in q and v. Shared by the planar and the spatial model."""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator, Sequence

import numpy as np
import pinocchio as pin

from ..errors import UrdfError
from .urdf import ArmDescription


@contextlib.contextmanager
def quiet_stderr() -> Iterator[None]:
    """Silence C++ warnings the URDF parser prints for harmless things (a massless link)."""
    fd = os.dup(2)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 2)
        yield
    finally:
        os.dup2(fd, 2)
        os.close(fd)


def build_model(description: ArmDescription, root: pin.JointModel) -> pin.Model:
    """Pinocchio's model of the URDF on the ``root`` joint, with the locked joints frozen at their values
    (``buildReducedModel``: their child bodies merged into their parents)."""
    try:
        with quiet_stderr():
            model = pin.buildModelFromUrdf(str(description.path), root)
    except (RuntimeError, ValueError) as exc:
        raise UrdfError(f"{description.path}: Pinocchio could not load it ({exc})") from None
    locked = description.locked
    if not locked:
        return model
    q = pin.neutral(model)
    ids = []
    for name, value in locked.items():
        joint = model.joints[model.getJointId(name)]
        encode_joints(q, np.array([value]), [(joint.idx_q, joint.nq)])
        ids.append(model.getJointId(name))
    return pin.buildReducedModel(model, ids, q)


def encode_joints(q: np.ndarray, theta: np.ndarray, slots: Sequence[tuple[int, int]]) -> None:
    """Write joint values θ (..., n) into Pinocchio configurations q (..., nq), in place.

    A revolute or prismatic joint stores θ; a continuous one (cos θ, sin θ).
    """
    for j, (iq, nq) in enumerate(slots):
        if nq == 1:
            q[..., iq] = theta[..., j]
        else:
            q[..., iq] = np.cos(theta[..., j])
            q[..., iq + 1] = np.sin(theta[..., j])


def joint_slots(model: pin.Model, names: Sequence[str]) -> tuple[list[tuple[int, int]], np.ndarray]:
    """Each joint's (start index, size) in q, and its column in Pinocchio's velocity (the arm's
    depth-first order may differ from Pinocchio's own in a tree)."""
    joints = [model.joints[model.getJointId(name)] for name in names]
    return [(j.idx_q, j.nq) for j in joints], np.array([j.idx_v for j in joints], dtype=int)


def end_effector_names(
    model: pin.Model, description: ArmDescription, end_effector: str | Sequence[str]
) -> tuple[str, ...]:
    """The end effectors' frame names, each a link or joint of the model that a joint moves."""
    urdf = description.path
    names = (end_effector,) if isinstance(end_effector, str) else tuple(end_effector)
    if not names or len(set(names)) != len(names):
        raise UrdfError(f"{urdf}: end effectors must be distinct names, at least one (got {list(names)})")
    for name in names:
        if not model.existFrame(name):
            links = [f.name for f in model.frames if f.type == pin.FrameType.BODY]
            raise UrdfError(f"{urdf}: no link or joint named '{name}' for an end effector (links: {', '.join(links)})")
        description.check_end_effector(name)
    return names


def body_of(description: ArmDescription, joint_names: Sequence[str], frame: str) -> int:
    """The index of the body a link (or a joint's child) belongs to: 0 the base, k + 1 the body joint
    ``joint_names[k]`` moves."""
    joints = {j.name: j for j in description.joints}
    link = joints[frame].child if frame in joints else frame
    mover = description.link_joint(link)
    return 0 if mover is None else 1 + list(joint_names).index(mover)
