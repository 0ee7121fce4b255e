"""Filling any rosidl message with distinct deterministic values, and reading messages of any
of the three representations (rclpy, mcap_ros2's decoder, rosbags) into plain Python data,
so that a round trip can be compared field for field."""
from __future__ import annotations

import array
import importlib
import re

import numpy as np

_INT_TYPES = {"octet": (0, 255), "byte": (0, 255), "uint8": (0, 255), "char": (0, 255), "int8": (-128, 127),
              "uint16": (0, 65535), "int16": (-32768, 32767), "uint32": (0, 2**32 - 1), "int32": (-2**31, 2**31 - 1),
              "uint64": (0, 2**64 - 1), "int64": (-2**63, 2**63 - 1)}


def _msg_class(type_str: str):
    pkg, name = type_str.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


class Filler:
    def __init__(self, seed: int = 0) -> None:
        self.counter = seed

    def _scalar(self, t: str):
        self.counter += 1
        c = self.counter
        if t == "boolean":
            return c % 2 == 0
        if t in ("double", "float"):
            # exactly representable in float32 too
            return float(c) + 0.25 * (c % 4) - 1000.0 * (c % 3 == 0)
        if t == "wstring":
            return f"wide {c} é"
        if t == "string":
            return f"text {c}"
        lo, hi = _INT_TYPES[t]
        return lo + (c * 37) % (hi - lo + 1) if hi < 2**32 else c * 1_000_003

    def fill(self, msg):
        for name, t in msg.get_fields_and_field_types().items():
            setattr(msg, name, self._value(t, getattr(msg, name)))
        return msg

    def _value(self, t: str, current):
        m = re.fullmatch(r"sequence<(.+?)(?:, (\d+))?>", t)
        if m:
            return [self._element(m.group(1)) for _ in range(3)]
        m = re.fullmatch(r"(.+)\[(\d+)\]", t)
        if m:
            vals = [self._element(m.group(1)) for _ in range(int(m.group(2)))]
            return vals
        m = re.fullmatch(r"(string|wstring)<(\d+)>", t)
        if m:
            return self._scalar(m.group(1))[: int(m.group(2))]
        return self._element(t)

    def _element(self, t: str):
        if "/" in t:
            return self.fill(_msg_class(t)())
        return self._scalar(t)


def to_plain(obj):
    """rclpy message, mcap_ros2 decoded object or rosbags dataclass -> nested dict/list."""
    if isinstance(obj, (bool, int, float, str)):
        return obj
    if isinstance(obj, bytes):
        return list(obj)
    if isinstance(obj, np.ndarray):
        return [to_plain(x) for x in obj.tolist()]
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, (list, tuple, array.array)):
        return [to_plain(x) for x in obj]
    if hasattr(obj, "get_fields_and_field_types"):
        return {k: to_plain(getattr(obj, k)) for k in obj.get_fields_and_field_types()}
    if hasattr(obj, "__dataclass_fields__"):
        # rosbags lists constants (upper-case by ROS convention) as fields too
        return {k: to_plain(getattr(obj, k)) for k in obj.__dataclass_fields__ if k != "__msgtype__" and not k.isupper()}
    if hasattr(obj, "__slots__"):
        return {k: to_plain(getattr(obj, k)) for k in obj.__slots__}
    if hasattr(obj, "__dict__"):
        return {k: to_plain(v) for k, v in vars(obj).items() if not k.startswith("_")}
    raise TypeError(f"cannot convert {type(obj)}")
