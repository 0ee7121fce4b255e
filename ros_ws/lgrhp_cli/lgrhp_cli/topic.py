"""A look at a live graph from the command line (no ros2cli wheel exists on the registries):
``./lgrhp topic list | echo TOPIC | hz TOPIC [--domain-id N]``. Messages are decoded with their
own Python types (``lgrhp_msgs`` and the standard interfaces, found from the type name the graph
advertises); discovery is loopback-only, as the graph's.
"""
from __future__ import annotations

import argparse
import importlib
import os
import sys
import time

#: [s] how long ``list`` listens for the graph; ``echo`` and ``hz`` look for their topic up to
#: FIND_TOPIC_S (less once it shows up: discovery on a busy machine can take seconds)
DISCOVERY_S = 2.0
FIND_TOPIC_S = 10.0
#: array fields longer than this are shown by their first elements (``--full``: all)
ARRAY_SHOWN = 8


def message_class(type_name: str):
    """The Python class of a ROS 2 type name, e.g. ``lgrhp_msgs/msg/Plan``."""
    package, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.{kind}"), name)


def format_message(msg, full: bool = False, indent: str = "") -> str:
    """A message as YAML-like text, one field per line (nested messages indented)."""
    lines = []
    for field in msg.get_fields_and_field_types():
        value = getattr(msg, field)
        if hasattr(value, "get_fields_and_field_types"):
            lines.append(f"{indent}{field}:")
            lines.append(format_message(value, full, indent + "  "))
            continue
        if isinstance(value, (list, tuple)) or (hasattr(value, "__len__") and not isinstance(value, (str, bytes))):
            items = list(value)
            shown = items if full else items[:ARRAY_SHOWN]
            if shown and hasattr(shown[0], "get_fields_and_field_types"):
                lines.append(f"{indent}{field}: ({len(items)} items)")
                for item in shown:
                    lines.append(f"{indent}- " + format_message(item, full, indent + "  ").lstrip())
            else:
                text = ", ".join(_scalar(v) for v in shown)
                more = f", ... ({len(items) - len(shown)} more)" if len(shown) < len(items) else ""
                lines.append(f"{indent}{field}: [{text}{more}]")
            continue
        lines.append(f"{indent}{field}: {_scalar(value)}")
    return "\n".join(lines)


def _scalar(value) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, str):
        return repr(value)
    return str(value)


def _node(domain_id: int | None):
    """An rclpy node on ``domain_id`` (default $ROS_DOMAIN_ID), loopback discovery."""
    if domain_id is not None:
        os.environ["ROS_DOMAIN_ID"] = str(domain_id)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    import rclpy

    rclpy.init()
    return rclpy.create_node(f"lgrhp_topic_{os.getpid()}")


def _discover(node, seconds: float, topic: str | None = None) -> dict[str, list[str]]:
    """{topic: [type names]} seen within ``seconds`` (sooner once ``topic`` shows up)."""
    import rclpy

    end = time.monotonic() + seconds
    topics: dict = {}
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.1)
        topics = dict(node.get_topic_names_and_types())
        if topic is not None and topic in topics and node.get_publishers_info_by_topic(topic):
            break
    return topics


def _subscriber_qos(node, topic: str):
    """A QoS that matches every publisher of ``topic``: transient local if they all are, best
    effort if any is."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    pubs = node.get_publishers_info_by_topic(topic)
    durability = (DurabilityPolicy.TRANSIENT_LOCAL
                  if pubs and all(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in pubs)
                  else DurabilityPolicy.VOLATILE)
    reliability = (ReliabilityPolicy.BEST_EFFORT
                   if any(p.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for p in pubs)
                   else ReliabilityPolicy.RELIABLE)
    return QoSProfile(depth=10, durability=durability, reliability=reliability)


def _topic_type(node, topic: str) -> str:
    topics = _discover(node, FIND_TOPIC_S, topic)
    if topic not in topics:
        known = "\n  ".join(sorted(topics)) or "(none: is a graph running in this domain?)"
        raise LookupError(f"unknown topic {topic!r} in ROS domain {os.environ.get('ROS_DOMAIN_ID', '0')}; "
                          f"the topics there:\n  {known}")
    return topics[topic][0]


def cmd_list(node, args) -> int:
    topics = _discover(node, args.wait)
    for name in sorted(topics):
        print(f"{name} [{', '.join(topics[name])}]")
    return 0


def cmd_echo(node, args) -> int:
    import rclpy

    type_name = _topic_type(node, args.topic)
    received = [0]

    def show(msg) -> None:
        received[0] += 1
        print(format_message(msg, args.full))
        print("---", flush=True)

    node.create_subscription(message_class(type_name), args.topic, show, _subscriber_qos(node, args.topic))
    while rclpy.ok() and (args.count is None or received[0] < args.count):
        rclpy.spin_once(node, timeout_sec=0.2)
    return 0


def cmd_hz(node, args) -> int:
    """The rate of ``args.topic`` over the last ``--window`` messages, printed every second (as
    ``ros2 topic hz``); receive times on the wall clock."""
    import numpy as np
    import rclpy

    type_name = _topic_type(node, args.topic)
    stamps: list[float] = []
    node.create_subscription(message_class(type_name), args.topic, lambda _msg: stamps.append(time.monotonic()),
                             _subscriber_qos(node, args.topic))
    start = last_print = time.monotonic()
    while rclpy.ok() and (args.duration is None or time.monotonic() - start < args.duration):
        rclpy.spin_once(node, timeout_sec=0.05)
        if time.monotonic() - last_print >= 1.0:
            last_print = time.monotonic()
            gaps = np.diff(stamps[-(args.window + 1):])
            if len(gaps):
                print(f"average rate: {1.0 / gaps.mean():.3f} Hz   min {gaps.min():.4f} s  max {gaps.max():.4f} s  "
                      f"std dev {gaps.std():.5f} s  window {len(gaps) + 1}", flush=True)
            else:
                print("no new messages", flush=True)
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="./lgrhp topic", description=__doc__.split("\n\n")[0])
    parser.add_argument("--domain-id", type=int, help="the graph's ROS domain id (default: $ROS_DOMAIN_ID or 0)")
    # --domain-id before or after the subcommand
    domain = argparse.ArgumentParser(add_help=False)
    domain.add_argument("--domain-id", type=int, default=argparse.SUPPRESS, help=argparse.SUPPRESS)
    sub = parser.add_subparsers(dest="what", required=True)
    listing = sub.add_parser("list", help="the topics and their types", parents=[domain])
    listing.add_argument("--wait", type=float, default=DISCOVERY_S, help="[s] how long to listen for the graph")
    listing.set_defaults(func=cmd_list)
    echo = sub.add_parser("echo", help="print a topic's messages", parents=[domain])
    echo.add_argument("topic")
    echo.add_argument("--count", type=int, help="stop after this many messages")
    echo.add_argument("--full", action="store_true", help=f"every array element (default: the first {ARRAY_SHOWN})")
    echo.set_defaults(func=cmd_echo)
    hz = sub.add_parser("hz", help="a topic's message rate", parents=[domain])
    hz.add_argument("topic")
    hz.add_argument("--window", type=int, default=100, help="messages the rate is computed over")
    hz.add_argument("--duration", type=float, help="[s] stop after this long (default: Ctrl-C)")
    hz.set_defaults(func=cmd_hz)
    args = parser.parse_args(argv)
    if args.domain_id is not None and not 0 <= args.domain_id <= 232:
        parser.error(f"--domain-id {args.domain_id} is not a ROS domain id (0-232)")
    node = _node(args.domain_id)
    try:
        return args.func(node, args)
    except LookupError as exc:
        print(f"./lgrhp topic: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 0
    finally:
        import rclpy

        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
