"""The recorder node: records every topic of the graph into one bag per run.

Topics are discovered at run time (every ``discovery_period_s``), custom types included;
messages are stored as received (serialized CDR, no decode). QoS follows the publishers:
a topic whose publishers are all transient-local (latched) is subscribed transient-local,
one with a best-effort publisher best-effort. A topic whose type cannot be resolved is
logged once and skipped; the recorder keeps running.

Parameters (defaults: the configuration's ``nodes.recorder``): ``output_dir``, ``bag_name``
('' = ``run_<UTC time>``), ``discovery_period_s``, ``flush_period_s``, ``chunk_size_bytes``,
``realtime_priority`` (SCHED_FIFO when permitted, below the controller's: beside a real-time
controller a normal-priority recorder lost runs of up to 140 messages of the 500 Hz topics,
:func:`lgrhp_ros.runtime.use_realtime_priority`).
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from lgrhp_bags.msgdefs import UnknownMessageTypeError, full_definition, message_class
from lgrhp_bags.writer import BagWriter
from lgrhp_ros.executor import lean_node_options
from lgrhp_ros.runtime import RECORDER_NODE, declare_parameters, run_node, use_realtime_priority


def offered_qos_yaml(profiles) -> str:
    """The publishers' own QoS profiles, as rosbag2 writes ``offered_qos_profiles``: a YAML list,
    one entry per publisher of the topic."""
    return "".join(qos_yaml(p) for p in profiles)


def qos_yaml(profile) -> str:
    """One QoS profile as an entry of rosbag2's ``offered_qos_profiles`` list."""
    return (
        f"- history: {int(profile.history)}\n  depth: {int(profile.depth)}\n"
        f"  reliability: {int(profile.reliability)}\n  durability: {int(profile.durability)}\n"
        "  deadline:\n    sec: 2147483647\n    nsec: 4294967295\n"
        "  lifespan:\n    sec: 2147483647\n    nsec: 4294967295\n"
        f"  liveliness: {int(profile.liveliness)}\n"
        "  liveliness_lease_duration:\n    sec: 2147483647\n    nsec: 4294967295\n"
        "  avoid_ros_namespace_conventions: false\n"
    )


class Recorder(Node):
    def __init__(self) -> None:
        # no parameter services, so that the lean executor can spin it (1500 messages/s at 500 Hz)
        super().__init__(RECORDER_NODE, **lean_node_options())
        p = declare_parameters(self)
        name = p["bag_name"] or time.strftime("run_%Y%m%d_%H%M%S", time.gmtime())
        period, flush = float(p["discovery_period_s"]), float(p["flush_period_s"])
        self.writer = BagWriter(Path(p["output_dir"]) / name, chunk_size_bytes=int(p["chunk_size_bytes"]))
        self._subs = {}
        self._rejected: set[str] = set()
        scheduling = use_realtime_priority(int(p["realtime_priority"]))
        self.get_logger().info(f"recording into {self.writer.folder} ({scheduling})")
        self.discover()
        self.create_timer(period, self.discover)
        self.create_timer(flush, self.writer.flush)

    def _qos_for(self, topic: str):
        pubs = self.get_publishers_info_by_topic(topic)
        if not pubs:
            return None
        latched = all(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in pubs)
        best_effort = any(p.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for p in pubs)
        return QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=1000,
            reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)

    def discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self._subs or topic in self._rejected:
                continue
            type_name = types[0]
            try:
                cls = message_class(type_name)
                definition = full_definition(type_name)
            except UnknownMessageTypeError as exc:
                self.get_logger().error(f"not recording topic {topic}: {exc}")
                self._rejected.add(topic)
                continue
            qos = self._qos_for(topic)
            if qos is None:
                continue  # only subscribers so far: wait for a publisher to learn its QoS
            offered = [p.qos_profile for p in self.get_publishers_info_by_topic(topic)]
            self.writer.add_topic(topic, type_name, offered_qos_yaml(offered), definition)
            # without QoS event handlers: the QoS is the publishers' own, and each handler is
            # one more waitable per wake-up at ~1700 messages/s
            self._subs[topic] = self.create_subscription(
                cls, topic, lambda data, t=topic: self.writer.write(t, data), qos, raw=True,
                event_callbacks=SubscriptionEventCallbacks(use_default_callbacks=False))
            self.get_logger().info(f"recording {topic} [{type_name}]")

    def close(self) -> None:
        folder = self.writer.close()
        print(f"bag written: {folder}", file=sys.stderr, flush=True)


#: the recorder wakes at most once per this period [s] and takes the messages that came meanwhile
#: (5 of each 500 Hz topic; the subscriptions keep 1000): waking for each message cost it more
#: than writing it
BATCH_PERIOD_S = 0.01


def main(args: list[str] | None = None) -> None:
    sys.exit(run_node(Recorder, args, lean=True, batch_period_s=BATCH_PERIOD_S))
