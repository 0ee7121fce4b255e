"""Running an rclpy node as a process: init, spin until SIGINT/SIGTERM, clean shutdown.

Every node's console script calls :func:`run_node`, so all of them accept the usual
``--ros-args -p name:=value`` arguments and stop the same way.
"""
from __future__ import annotations

import sys
from typing import Callable


#: the recorder node's name: nodes that must not start before it listens look for it
RECORDER_NODE = "recorder"


def subscriber_names(node, topic: str) -> set[str]:
    """Names of the nodes subscribed to ``topic``, as ``node``'s DDS participant has discovered
    them (discovery is per pair of processes and can lag seconds behind a node's start)."""
    return {info.node_name for info in node.get_subscriptions_info_by_topic(topic)}


def run_node(make_node: Callable[[], "object"], args: list[str] | None = None, lean: bool = False) -> int:
    """Create the node with ``make_node()`` after rclpy.init, spin it, and return an exit code.

    ``lean``: spin with :class:`lgrhp_core.lean_executor.LeanExecutor` (the 500 Hz nodes)
    instead of rclpy's single-threaded executor.

    The node may define ``close()``: it is called once on the way out (after SIGINT or
    SIGTERM too), before the context shuts down, e.g. to finalise a file.
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException

    rclpy.init(args=sys.argv if args is None else args)
    node = None
    code = 0
    try:
        node = make_node()
        if lean:
            from lgrhp_core.lean_executor import LeanExecutor

            LeanExecutor(node).spin()
        else:
            rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except SystemExit as exc:
        code = int(exc.code or 0)
    finally:
        if node is not None:
            close = getattr(node, "close", None)
            if close is not None:
                close()
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return code
