"""ros2msg definitions as rosbag2 writes them, and the writer's metadata.yaml."""
from __future__ import annotations

import yaml

from lgrhp_bags.msgdefs import SEPARATOR, UnknownMessageTypeError, full_definition, normalize_type
from lgrhp_bags.reader import bag_info
from lgrhp_bags.writer import BagWriter


def test_full_definition_concatenates_dependencies():
    text = full_definition("lgrhp_msgs/msg/CycleStart")
    first = text.split(SEPARATOR)[0]
    assert "uint32 cycle" in first and "CentroidalState state" in first
    deps = [block.split("\n", 2)[1] for block in text.split(SEPARATOR)[1:]]
    assert set(deps) == {"MSG: std_msgs/Header", "MSG: builtin_interfaces/Time", "MSG: lgrhp_msgs/CentroidalState",
                         "MSG: geometry_msgs/Point", "MSG: geometry_msgs/Vector3"}
    assert len(deps) == len(set(deps))


def test_unknown_type_is_a_clear_error():
    try:
        full_definition("no_such_pkg/msg/Thing")
    except UnknownMessageTypeError as exc:
        assert "no_such_pkg/msg/Thing" in str(exc)
    else:
        raise AssertionError("expected UnknownMessageTypeError")
    assert normalize_type("std_msgs/Header") == "std_msgs/msg/Header"


def test_writer_metadata_and_info(tmp_path):
    from rclpy.serialization import serialize_message

    from lgrhp_msgs.msg import CycleReport

    w = BagWriter(tmp_path / "b")
    w.add_topic("/r", "lgrhp_msgs/msg/CycleReport")
    for i in range(5):
        w.write("/r", serialize_message(CycleReport(cycle=i)), log_time_ns=1_000_000_000 + i * 10_000_000)
    w.close()
    meta = yaml.safe_load((tmp_path / "b" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["message_count"] == 5 and meta["storage_identifier"] == "mcap"
    assert meta["topics_with_message_count"][0]["topic_metadata"]["type"] == "lgrhp_msgs/msg/CycleReport"
    info = bag_info(tmp_path / "b")
    assert info.message_count == 5 and not info.truncated and abs(info.duration_s - 0.04) < 1e-9


def test_info_of_a_closed_bag_comes_from_its_summary_and_agrees_with_a_scan(tmp_path):
    from rclpy.serialization import serialize_message

    from lgrhp_bags.reader import BagReader
    from lgrhp_msgs.msg import CycleReport

    w = BagWriter(tmp_path / "b", chunk_size_bytes=256)
    w.add_topic("/r", "lgrhp_msgs/msg/CycleReport")
    w.add_topic("/s", "lgrhp_msgs/msg/CycleReport")
    w.add_topic("/never", "lgrhp_msgs/msg/CycleReport")
    for i in range(40):
        w.write("/r" if i % 4 else "/s", serialize_message(CycleReport(cycle=i)), log_time_ns=2_000_000_000 + i * 1_000_000)
    w.close()
    assert BagReader(tmp_path / "b").summary().statistics.message_count == 40
    fast, scanned = bag_info(tmp_path / "b"), bag_info(tmp_path / "b", scan=True)
    assert (fast.message_count, fast.start_ns, fast.end_ns, fast.truncated) == (40, 2_000_000_000, 2_039_000_000, False)
    assert {t: (i.type_name, i.count) for t, i in fast.topics.items()} == \
        {t: (i.type_name, i.count) for t, i in scanned.topics.items()} == \
        {"/r": ("lgrhp_msgs/msg/CycleReport", 30), "/s": ("lgrhp_msgs/msg/CycleReport", 10)}
