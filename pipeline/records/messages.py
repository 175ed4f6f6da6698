"""Protobuf messages of the pipeline's numeric series (built at import, no protoc needed).

``pipeline.ArmState``: one sample of a motion (plottable fields: ``theta[0]``, ``theta0``, ``ee_z``, ...):
the joints, the base's position (``x0``, ``y0``, ``z0``) and attitude (the quaternion ``qx`` … ``qw``; a
planar base's angle ``theta0`` as integrated, absent for a spatial base), the first end effector, the
CoM, the momentum, the base's velocity (linear ``x0_rate`` …, angular ``omega_x`` … [rad/s]), the tracked
path and its error, and every end effector's position (``end_effectors``: x, y, z of each, in order).
``pipeline.CycleChange``: the base's turn over one whole cycle of a motion, at the cycle's end: Δθ0 of a
planar base (``theta0_change``), the rotation vector [rad] of a spatial one (``rotation_x`` … and its
``angle``).
``pipeline.SearchIterate``: one iterate of a loop search (the family's parameters in the order
its channel's ``parameters`` metadata names them, evaluations so far, and ζ, |ζ| of a planar search
or the residual |log R*ᵀR_net| [rad] and the net rotation's vector [rad] of a spatial one).
The schema written to MCAP is the FileDescriptorSet of this file, so any protobuf reader
(Foxglove, Rerun, ``mcap-protobuf-support``) decodes the messages.
"""

from __future__ import annotations

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

_F = descriptor_pb2.FieldDescriptorProto

_MESSAGES = {
    "ArmState": [
        ("t", _F.TYPE_DOUBLE, False),
        ("theta", _F.TYPE_DOUBLE, True),
        ("theta_rate", _F.TYPE_DOUBLE, True),
        ("x0", _F.TYPE_DOUBLE, False),
        ("y0", _F.TYPE_DOUBLE, False),
        ("z0", _F.TYPE_DOUBLE, False),
        ("qx", _F.TYPE_DOUBLE, False),
        ("qy", _F.TYPE_DOUBLE, False),
        ("qz", _F.TYPE_DOUBLE, False),
        ("qw", _F.TYPE_DOUBLE, False),
        ("theta0", _F.TYPE_DOUBLE, False),
        ("ee_x", _F.TYPE_DOUBLE, False),
        ("ee_y", _F.TYPE_DOUBLE, False),
        ("ee_z", _F.TYPE_DOUBLE, False),
        ("com_x", _F.TYPE_DOUBLE, False),
        ("com_y", _F.TYPE_DOUBLE, False),
        ("com_z", _F.TYPE_DOUBLE, False),
        ("momentum_x", _F.TYPE_DOUBLE, False),
        ("momentum_y", _F.TYPE_DOUBLE, False),
        ("momentum_z", _F.TYPE_DOUBLE, False),
        ("angular_momentum_x", _F.TYPE_DOUBLE, False),
        ("angular_momentum_y", _F.TYPE_DOUBLE, False),
        ("angular_momentum_z", _F.TYPE_DOUBLE, False),
        ("reference_x", _F.TYPE_DOUBLE, False),
        ("reference_y", _F.TYPE_DOUBLE, False),
        ("reference_z", _F.TYPE_DOUBLE, False),
        ("tracking_error", _F.TYPE_DOUBLE, False),
        ("x0_rate", _F.TYPE_DOUBLE, False),
        ("y0_rate", _F.TYPE_DOUBLE, False),
        ("z0_rate", _F.TYPE_DOUBLE, False),
        ("omega_x", _F.TYPE_DOUBLE, False),
        ("omega_y", _F.TYPE_DOUBLE, False),
        ("omega_z", _F.TYPE_DOUBLE, False),
        ("end_effectors", _F.TYPE_DOUBLE, True),
    ],
    "CycleChange": [
        ("cycle", _F.TYPE_INT64, False),
        ("theta0_change", _F.TYPE_DOUBLE, False),
        ("rotation_x", _F.TYPE_DOUBLE, False),
        ("rotation_y", _F.TYPE_DOUBLE, False),
        ("rotation_z", _F.TYPE_DOUBLE, False),
        ("angle", _F.TYPE_DOUBLE, False),
    ],
    "SearchIterate": [
        ("iteration", _F.TYPE_INT64, False),
        ("params", _F.TYPE_DOUBLE, True),
        ("zeta", _F.TYPE_DOUBLE, False),
        ("abs_zeta", _F.TYPE_DOUBLE, False),
        ("evaluations", _F.TYPE_INT64, False),
        ("residual", _F.TYPE_DOUBLE, False),
        ("rotation", _F.TYPE_DOUBLE, True),
    ],
}


def _file() -> descriptor_pb2.FileDescriptorProto:
    proto = descriptor_pb2.FileDescriptorProto(name="pipeline.proto", package="pipeline", syntax="proto3")
    for name, fields in _MESSAGES.items():
        msg = proto.message_type.add(name=name)
        for number, (field, ftype, repeated) in enumerate(fields, 1):
            if repeated:
                msg.field.add(name=field, number=number, type=ftype, label=_F.LABEL_REPEATED)
                continue
            # a scalar with explicit presence (proto3 ``optional``): a reader tells a field not written
            # (a spatial base's theta0) from a zero
            msg.oneof_decl.add(name=f"_{field}")
            msg.field.add(
                name=field,
                number=number,
                type=ftype,
                label=_F.LABEL_OPTIONAL,
                proto3_optional=True,
                oneof_index=len(msg.oneof_decl) - 1,
            )
    return proto


_FILE = _file()
_POOL = descriptor_pool.DescriptorPool()
_POOL.Add(_FILE)
ArmState = message_factory.GetMessageClass(_POOL.FindMessageTypeByName("pipeline.ArmState"))
SearchIterate = message_factory.GetMessageClass(_POOL.FindMessageTypeByName("pipeline.SearchIterate"))
CycleChange = message_factory.GetMessageClass(_POOL.FindMessageTypeByName("pipeline.CycleChange"))
FILE_DESCRIPTOR_SET = descriptor_pb2.FileDescriptorSet(file=[_FILE]).SerializeToString()
