"""Replaying a bag like ``ros2 bag play``: the original timing scaled by a rate factor,
optionally only some topics. Topics recorded as latched are republished latched.

As a node (``lgrhp-bag-player``; defaults: the configuration's ``nodes.bag_player``): parameters
``bag`` (path), ``rate``, ``topics`` (list, empty = all), ``start_delay_s`` (lets subscribers
discover the publishers first). It plays the bag once and exits (2 for a bag it cannot read).
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from lgrhp_bags.msgdefs import UnknownMessageTypeError, message_class
from lgrhp_bags.reader import BagError, BagReader, bag_channels
from lgrhp_ros.runtime import declare_parameters, run_node


def _is_latched(qos_yaml: str) -> bool:
    # rclpy's DurabilityPolicy.TRANSIENT_LOCAL == 1
    return "durability: 1" in qos_yaml or "durability: transient_local" in qos_yaml


def play(node, bag: Path, rate: float = 1.0, topics: list[str] | None = None,
         start_delay_s: float = 1.0, log=print) -> int:
    """Republish ``bag`` through ``node``; returns the number of messages published."""
    if rate <= 0:
        raise ValueError(f"rate must be > 0, got {rate}")
    reader = BagReader(bag)
    publishers = {}
    for topic, (type_name, qos_yaml) in bag_channels(reader, topics).items():
        try:
            cls = message_class(type_name)
        except UnknownMessageTypeError as exc:
            log(f"skipping topic {topic}: {exc}")
            continue
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL if _is_latched(qos_yaml) else DurabilityPolicy.VOLATILE)
        publishers[topic] = node.create_publisher(cls, topic, qos)
    end = time.monotonic() + start_delay_s
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    # streamed: one message in memory at a time, whatever the bag's size
    sent, t0_bag, t0_wall = 0, None, None
    for m in reader.messages(topics=topics or None, log_time_order=True):
        pub = publishers.get(m.topic)
        if pub is None:
            continue
        if t0_bag is None:
            t0_bag, t0_wall = m.log_time_ns, time.monotonic()
        due = t0_wall + (m.log_time_ns - t0_bag) / 1e9 / rate
        while (wait := due - time.monotonic()) > 0:
            rclpy.spin_once(node, timeout_sec=min(wait, 0.05))
        pub.publish(m.data)
        sent += 1
    if reader.truncated:
        log(f"warning: {reader.path} is truncated ({reader.truncation_error}); played its complete chunks")
    return sent


class Player(Node):
    def __init__(self) -> None:
        super().__init__("bag_player")
        p = declare_parameters(self)
        self.bag, self.rate, self.start_delay_s = Path(p["bag"]), float(p["rate"]), float(p["start_delay_s"])
        self.topics = [t for t in p["topics"] if t]

    def step(self) -> bool:
        """Play the bag (spinning the node meanwhile); False: done, the node exits."""
        try:
            sent = play(self, self.bag, self.rate, self.topics, self.start_delay_s, log=self.get_logger().info)
        except BagError as exc:
            self.get_logger().error(str(exc))
            raise SystemExit(2) from None
        self.get_logger().info(f"played {sent} messages from {self.bag}")
        return False


def main(args: list[str] | None = None) -> None:
    sys.exit(run_node(Player, args))
