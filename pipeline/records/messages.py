"""Protobuf messages of the pipeline's numeric series (built at import, no protoc needed).

``pipeline.ArmState``: one sample of a motion (plottable fields: ``theta[0]``, ``theta0``, ...).
``pipeline.CycleChange``: Δθ0 of one whole cycle of a motion, at the cycle's end.
``pipeline.SearchIterate``: one iterate of a loop search (the family's parameters in the order
its channel's ``parameters`` metadata names them, ζ, |ζ|, evaluations so far).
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
        ("theta0", _F.TYPE_DOUBLE, False),
        ("ee_x", _F.TYPE_DOUBLE, False),
        ("ee_y", _F.TYPE_DOUBLE, False),
        ("com_x", _F.TYPE_DOUBLE, False),
        ("com_y", _F.TYPE_DOUBLE, False),
        ("momentum_x", _F.TYPE_DOUBLE, False),
        ("momentum_y", _F.TYPE_DOUBLE, False),
        ("angular_momentum_z", _F.TYPE_DOUBLE, False),
        ("reference_x", _F.TYPE_DOUBLE, False),
        ("reference_y", _F.TYPE_DOUBLE, False),
        ("tracking_error", _F.TYPE_DOUBLE, False),
        ("x0_rate", _F.TYPE_DOUBLE, False),
        ("y0_rate", _F.TYPE_DOUBLE, False),
        ("theta0_rate", _F.TYPE_DOUBLE, False),
    ],
    "CycleChange": [
        ("cycle", _F.TYPE_INT64, False),
        ("theta0_change", _F.TYPE_DOUBLE, False),
    ],
    "SearchIterate": [
        ("iteration", _F.TYPE_INT64, False),
        ("params", _F.TYPE_DOUBLE, True),
        ("zeta", _F.TYPE_DOUBLE, False),
        ("abs_zeta", _F.TYPE_DOUBLE, False),
        ("evaluations", _F.TYPE_INT64, False),
    ],
}


def _file() -> descriptor_pb2.FileDescriptorProto:
    proto = descriptor_pb2.FileDescriptorProto(name="pipeline.proto", package="pipeline", syntax="proto3")
    for name, fields in _MESSAGES.items():
        msg = proto.message_type.add(name=name)
        for number, (field, ftype, repeated) in enumerate(fields, 1):
            msg.field.add(
                name=field, number=number, type=ftype, label=_F.LABEL_REPEATED if repeated else _F.LABEL_OPTIONAL
            )
    return proto


_FILE = _file()
_POOL = descriptor_pool.DescriptorPool()
_POOL.Add(_FILE)
ArmState = message_factory.GetMessageClass(_POOL.FindMessageTypeByName("pipeline.ArmState"))
SearchIterate = message_factory.GetMessageClass(_POOL.FindMessageTypeByName("pipeline.SearchIterate"))
CycleChange = message_factory.GetMessageClass(_POOL.FindMessageTypeByName("pipeline.CycleChange"))
FILE_DESCRIPTOR_SET = descriptor_pb2.FileDescriptorSet(file=[_FILE]).SerializeToString()
