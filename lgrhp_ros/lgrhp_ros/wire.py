"""The 500 Hz messages as bytes: a fixed-layout CDR codec for RobotState and JointCommand.

Every control period the simulator sends a RobotState and the controller a JointCommand. As
typed rclpy messages each crossing costs Python objects for the 32 joint names and 5 arrays on
both sides, and a conversion to and from C structs, although only the stamp and the numbers
change: the names, their order and the frame id are the same in every message of a run.

:class:`FixedLayout` serialises a template message once (rclpy's own CDR serialisation) and finds
where the stamp and each float64 sequence sit in its bytes. ``encode`` writes a stamp and the
arrays into a copy of the template: the bytes are exactly what rclpy would serialise for the
message with those values, published with ``Publisher.publish(bytes)`` (every subscriber,
typed or raw, receives the same message). ``decode`` reads the stamp and the arrays of received
bytes (a raw subscription) as numpy arrays, after checking that everything else (names, sizes,
frame id) is byte for byte the template's; for any other message it returns None and the caller
takes the typed path (``rclpy.serialization.deserialize_message``) with its checks.

The layout follows the CDR rules (XCDR1, little endian: each primitive aligned to its size from
the start of the payload, strings and sequences as a uint32 length and their elements) for the
field types these messages use; the constructor checks it against rclpy's serialisation of the
template. Alignment padding is zeroed in what ``encode`` writes and not compared by ``decode``
(rclpy's serialiser leaves whatever was in its buffer there).
"""
from __future__ import annotations

import array
import struct

import numpy as np

#: RobotState's float64 arrays, and JointCommand's
STATE_FIELDS = ("joint_position", "joint_velocity", "joint_effort", "base_pose", "base_twist")
COMMAND_FIELDS = ("effort_ff", "position", "velocity", "kp", "kd")

_STAMP = struct.Struct("<iI")  # builtin_interfaces/Time: int32 sec, uint32 nanosec
_ENCAPSULATION = 4  # the CDR header (representation id, options) before the payload
_PRIMITIVE_SIZES = {"boolean": 1, "octet": 1, "uint8": 1, "int8": 1, "uint16": 2, "int16": 2, "uint32": 4,
                    "int32": 4, "float": 4, "uint64": 8, "int64": 8, "double": 8}


def cdr_layout(msg) -> tuple[list[int], dict[str, int], int]:
    """(padding byte positions, {field path: offset of its first byte}, total size) of ``msg``'s
    CDR serialisation. Fields: primitives, strings, sequences of strings and of doubles, nested
    messages; another type raises ValueError. Paths are dotted (``header.stamp``); a sequence's
    offset is that of its first element (after the length)."""
    pos, padding, offsets = _ENCAPSULATION, [], {}

    def align(n: int) -> None:
        nonlocal pos
        while (pos - _ENCAPSULATION) % n:
            padding.append(pos)
            pos += 1

    def string(text: str) -> None:
        nonlocal pos
        align(4)
        pos += 4 + len(text.encode()) + 1  # length (with the NUL), characters, NUL

    def walk(m, prefix: str) -> None:
        nonlocal pos
        for name, kind in m.get_fields_and_field_types().items():
            value, path = getattr(m, name), prefix + name
            if kind in _PRIMITIVE_SIZES:
                align(_PRIMITIVE_SIZES[kind])
                offsets[path] = pos
                pos += _PRIMITIVE_SIZES[kind]
            elif kind == "string":
                offsets[path] = pos
                string(value)
            elif kind == "sequence<string>":
                align(4)
                pos += 4
                offsets[path] = pos
                for text in value:
                    string(text)
            elif kind == "sequence<double>":
                align(4)
                pos += 4
                if len(value):
                    align(8)
                offsets[path] = pos
                pos += 8 * len(value)
            elif "/" in kind and "<" not in kind and "[" not in kind:
                offsets[path] = pos
                walk(value, path + ".")
            else:
                raise ValueError(f"no fixed CDR layout for field {path} of type {kind}")

    walk(msg, "")
    return padding, offsets, pos


class FixedLayout:
    """CDR bytes of messages of ``template``'s type that differ from it only in ``header.stamp``
    and the float64 sequences ``fields`` (each keeping the template's length)."""

    def __init__(self, template, fields: tuple[str, ...]) -> None:
        from rclpy.serialization import serialize_message

        self.msg_type = type(template)
        self.fields = tuple(fields)
        self.sizes = {f: len(getattr(template, f)) for f in self.fields}
        padding, offsets, size = cdr_layout(template)
        blob = np.frombuffer(serialize_message(template), np.uint8).copy()
        if size != len(blob):
            raise ValueError(f"{self.msg_type.__name__}: the CDR layout gives {size} bytes, rclpy serialised {len(blob)}")
        blob[padding] = 0
        self.template = bytearray(blob.tobytes())
        self.stamp_offset = offsets["header.stamp"]
        self.offsets = {f: offsets[f] for f in self.fields}
        # the bytes a message of this layout has as the template has them: all but the stamp,
        # the fields' values and the padding
        checked = np.ones(size, bool)
        checked[padding] = False
        checked[self.stamp_offset:self.stamp_offset + _STAMP.size] = False
        for f in self.fields:
            checked[self.offsets[f]:self.offsets[f] + 8 * self.sizes[f]] = False
        self._checked = np.flatnonzero(checked)
        self._expected = blob[self._checked]

    def encode(self, sec: int, nanosec: int, arrays: dict) -> bytes:
        """The CDR bytes of the template with this stamp and these arrays ({field: (n,) float})."""
        buf = self.template
        _STAMP.pack_into(buf, self.stamp_offset, sec, nanosec)
        for field, values in arrays.items():
            at = self.offsets[field]
            buf[at:at + 8 * self.sizes[field]] = np.ascontiguousarray(values, dtype="<f8").tobytes()
        return bytes(buf)

    def decode(self, data) -> tuple[int, int, dict] | None:
        """(sec, nanosec, {field: (n,) float64 array, read-only}) of the bytes ``data`` of one
        message, or None when it is not of this layout (other names, sizes or frame id)."""
        data = bytes(data)
        if len(data) != len(self.template):
            return None
        if not np.array_equal(np.frombuffer(data, np.uint8)[self._checked], self._expected):
            return None
        sec, nanosec = _STAMP.unpack_from(data, self.stamp_offset)
        arrays = {f: np.frombuffer(data, "<f8", self.sizes[f], self.offsets[f]) for f in self.fields}
        return sec, nanosec, arrays


def _zeros(n: int) -> array.array:
    return array.array("d", bytes(8 * n))


def robot_state_layout(joint_names: list[str], frame_id: str = "world") -> FixedLayout:
    """The layout of a RobotState naming ``joint_names`` in this order (what the simulator sends)."""
    from lgrhp_msgs.msg import RobotState

    template = RobotState()
    template.header.frame_id = frame_id
    template.joint_names = list(joint_names)
    nj = len(joint_names)
    for field, n in zip(STATE_FIELDS, (nj, nj, nj, 7, 6)):
        setattr(template, field, _zeros(n))
    return FixedLayout(template, STATE_FIELDS)


def joint_command_layout(joint_names: list[str], kp=None, kd=None) -> FixedLayout:
    """The layout of a JointCommand naming ``joint_names`` in this order. With ``kp`` and ``kd``
    ((nj,) each) they are part of the template and only effort_ff, position and velocity vary
    (the sender's, whose gains are fixed); without, all five arrays vary (the receiver's)."""
    from lgrhp_msgs.msg import JointCommand

    template = JointCommand()
    template.name = list(joint_names)
    for field in COMMAND_FIELDS:
        setattr(template, field, _zeros(len(joint_names)))
    if kp is None:
        return FixedLayout(template, COMMAND_FIELDS)
    template.kp, template.kd = (array.array("d", np.asarray(g, float).tobytes()) for g in (kp, kd))
    return FixedLayout(template, COMMAND_FIELDS[:3])
