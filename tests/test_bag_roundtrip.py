"""Recording all custom message types through the real recorder process, reading them back
with mcap's ROS 2 decoder and with rosbags, and surviving a SIGKILL of the recorder."""
from __future__ import annotations

import signal
import subprocess
import sys
import time

from msg_fill import Filler, to_plain
from ros_helpers import venv_script, wait_for

CUSTOM_TYPES = ["ContactSurface", "Terrain", "CentroidalState", "CycleStart", "LocalObjective",
                "CentroidalPlan", "CycleReport", "JointCommand", "TrackingError"]


def start_recorder(processes, out_dir, name, **params):
    args = [venv_script("lgrhp-recorder"), "--ros-args", "-p", f"output_dir:={out_dir}", "-p", f"bag_name:={name}"]
    for k, v in params.items():
        args += ["-p", f"{k}:={v}"]
    return processes.start("recorder", args)


def publish_when_recorded(node, publishers, messages, timeout_s=20.0):
    """Wait until the recorder subscribed to every publisher, then publish ``messages``."""
    import rclpy

    wait_for(lambda: all(p.get_subscription_count() > 0 for p in publishers.values()), timeout_s,
             what="the recorder to subscribe to every topic")
    for topic, msg in messages:
        publishers[topic].publish(msg)
        rclpy.spin_once(node, timeout_sec=0.001)


def test_all_custom_types_round_trip_with_mcap_and_rosbags(processes, rcl_node, tmp_path):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    import lgrhp_msgs.msg as m

    rec = start_recorder(processes, tmp_path / "bags", "all_types")
    filler = Filler()
    sent = {}
    publishers = {}
    for name in CUSTOM_TYPES:
        cls = getattr(m, name)
        publishers[f"/test/{name}"] = rcl_node.create_publisher(cls, f"/test/{name}", 10)
        sent[f"/test/{name}"] = [filler.fill(cls()) for _ in range(2)]
    publish_when_recorded(rcl_node, publishers, [(t, msg) for t, msgs in sent.items() for msg in msgs])
    time.sleep(1.0)
    assert processes.stop(rec, signal.SIGINT) == 0, rec.log_path.read_text()

    bag = tmp_path / "bags" / "all_types"
    assert (bag / "metadata.yaml").exists()
    expected = {t: [to_plain(x) for x in msgs] for t, msgs in sent.items()}

    # mcap + mcap_ros2
    got = {}
    with open(bag / "all_types_0.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message, decoded in reader.iter_decoded_messages(topics=list(sent)):
            assert schema.encoding == "ros2msg" and channel.message_encoding == "cdr"
            got.setdefault(channel.topic, []).append(to_plain(decoded))
    assert got == expected

    # rosbags, with the types registered from the bag's own schemas
    store = get_typestore(Stores.ROS2_JAZZY)
    got = {}
    with AnyReader([bag], default_typestore=store) as reader:
        conns = [c for c in reader.connections if c.topic in sent]
        for conn, _, raw in reader.messages(connections=conns):
            got.setdefault(conn.topic, []).append(to_plain(reader.deserialize(raw, conn.msgtype)))
    assert got == expected


def test_sigkill_keeps_complete_chunks(processes, rcl_node, tmp_path):
    from lgrhp_bags.reader import BagReader, bag_info
    from lgrhp_msgs.msg import CycleReport

    rec = start_recorder(processes, tmp_path / "bags", "killed", flush_period_s=0.2, chunk_size_bytes=4096)
    pub = rcl_node.create_publisher(CycleReport, "/test/report", 100)
    reports = [CycleReport(cycle=i, solver_status=f"status {i}", solve_time_s=0.01 * i) for i in range(300)]
    publish_when_recorded(rcl_node, {"/test/report": pub}, [("/test/report", r) for r in reports])
    time.sleep(1.0)  # several flush periods: everything is in complete chunks on disk
    processes.stop(rec, signal.SIGKILL)
    mcap = tmp_path / "bags" / "killed" / "killed_0.mcap"
    assert not (tmp_path / "bags" / "killed" / "metadata.yaml").exists()

    reader = BagReader(mcap)
    cycles = [m.decoded.cycle for m in reader.messages(topics=["/test/report"], decode=True)]
    assert reader.truncated
    assert cycles == list(range(300))

    # cut the file inside its last chunk: the chunks before it still read
    data = mcap.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) - 40])
    reader = BagReader(cut)
    partial = [m.decoded.cycle for m in reader.messages(topics=["/test/report"], decode=True)]
    assert reader.truncated and reader.truncation_error
    assert 0 < len(partial) <= 300 and partial == list(range(len(partial)))

    info = bag_info(cut)
    assert info.truncated and "TRUNCATED" in info.format()
    out = subprocess.run([sys.executable, "-m", "lgrhp_cli", "bag", "info", str(cut)], capture_output=True, text=True)
    assert out.returncode == 0 and "TRUNCATED" in out.stdout and "/test/report" in out.stdout


def test_a_step_start_published_before_the_recorder_subscribed_is_recorded(processes, rcl_node, tmp_path):
    """The controller may publish the first (standing) step start before the recorder's subscription
    is matched; the step starts' history QoS (transient local) delivers it to the recorder anyway."""
    import rclpy
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    from lgrhp_msgs.msg import StepStart
    from lgrhp_ros import topics

    pub = rcl_node.create_publisher(StepStart, topics.STEP_START, topics.history_qos())
    first = StepStart()
    first.executed_cycle, first.plan_cycle = -1, 0
    pub.publish(first)  # nobody listens yet
    rclpy.spin_once(rcl_node, timeout_sec=0.01)
    rec = start_recorder(processes, tmp_path / "bags", "late")
    wait_for(lambda: pub.get_subscription_count() > 0, 20.0, what="the recorder to subscribe to the step starts")
    second = StepStart()
    second.executed_cycle, second.plan_cycle = 0, 1
    pub.publish(second)
    rclpy.spin_once(rcl_node, timeout_sec=0.01)
    time.sleep(1.0)
    assert processes.stop(rec, signal.SIGINT) == 0, rec.log_path.read_text()
    with AnyReader([tmp_path / "bags" / "late"], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        got = [reader.deserialize(raw, conn.msgtype).plan_cycle for conn, _, raw in reader.messages()
               if conn.topic == topics.STEP_START]
    assert got == [0, 1]
