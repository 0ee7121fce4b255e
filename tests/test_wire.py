"""The fixed-layout CDR codec of the 500 Hz messages (lgrhp_ros.wire) against rclpy's own
serialisation: what it encodes rclpy decodes to the same message, what rclpy serialises it
decodes to the same numbers, and any other message it refuses (the typed path takes it)."""
from __future__ import annotations

import array

import numpy as np
import pytest

STATE_FIELDS = ("joint_position", "joint_velocity", "joint_effort", "base_pose", "base_twist")


def _state(names, values: dict, sec=0, nanosec=0, frame_id="world"):
    from lgrhp_msgs.msg import RobotState

    msg = RobotState()
    msg.header.frame_id, msg.header.stamp.sec, msg.header.stamp.nanosec = frame_id, sec, nanosec
    msg.joint_names = list(names)
    for field, v in values.items():
        setattr(msg, field, array.array("d", np.asarray(v, float).tobytes()))
    return msg


@pytest.fixture
def layout():
    from lgrhp_ros.wire import FixedLayout

    # names of uneven lengths: the strings' alignment padding differs from name to name
    names = [f"joint_{i}" + "x" * (i % 5) for i in range(12)]
    sizes = dict(zip(STATE_FIELDS, (12, 12, 12, 7, 6)))
    return names, sizes, FixedLayout(_state(names, {f: np.zeros(n) for f, n in sizes.items()}), STATE_FIELDS)


def test_encoded_bytes_are_the_message_rclpy_reads(layout):
    from rclpy.serialization import deserialize_message, serialize_message

    from lgrhp_msgs.msg import RobotState

    names, sizes, codec = layout
    rng = np.random.default_rng(3)
    values = {f: rng.normal(size=n) for f, n in sizes.items()}
    data = codec.encode(12, 345_678_901, values)
    assert deserialize_message(data, RobotState) == _state(names, values, 12, 345_678_901)
    assert len(data) == len(serialize_message(_state(names, values)))


def test_rclpy_serialised_bytes_decode_to_the_same_numbers(layout):
    from rclpy.serialization import serialize_message

    names, sizes, codec = layout
    rng = np.random.default_rng(4)
    values = {f: rng.normal(size=n) for f, n in sizes.items()}
    sec, nanosec, arrays = codec.decode(serialize_message(_state(names, values, 7, 999)))
    assert (sec, nanosec) == (7, 999)
    for field, v in values.items():
        np.testing.assert_array_equal(arrays[field], v)
    # a NaN is a value like any other here: the node's own checks refuse it
    values["joint_position"][3] = np.nan
    assert np.isnan(codec.decode(serialize_message(_state(names, values)))[2]["joint_position"][3])


def test_another_message_of_the_type_is_refused(layout):
    from rclpy.serialization import serialize_message

    names, sizes, codec = layout
    values = {f: np.ones(n) for f, n in sizes.items()}
    swapped = [names[1], names[0], *names[2:]]  # same bytes count, other order
    renamed = [names[0][:-1] + "Y", *names[1:]] if names[0][-1] != "Y" else names
    short = dict(values, base_twist=np.ones(5))
    for other in (_state(swapped, values), _state(renamed, values), _state(names, values, frame_id="odom"),
                  _state(names, short), _state(names[:-1], {**values, **{f: np.ones(11) for f in STATE_FIELDS[:3]}})):
        assert codec.decode(serialize_message(other)) is None
    assert codec.decode(b"\x00\x01\x00\x00") is None


def test_a_field_type_without_a_fixed_layout_is_refused():
    from sensor_msgs.msg import Image

    from lgrhp_ros.wire import FixedLayout

    with pytest.raises(ValueError, match="no fixed CDR layout"):
        FixedLayout(Image(), ("data",))
