"""The lean executor of the 500 Hz nodes delivers what rclpy's executor delivers."""
from __future__ import annotations

import time

import pytest


def test_lean_executor_runs_timers_subscriptions_and_new_timers(rcl_node):
    import rclpy
    from rclpy.parameter import Parameter
    from std_msgs.msg import Float64

    from lgrhp_ros.executor import LeanExecutor

    # as the sim and controller nodes: no parameter or type-description services
    node = rclpy.create_node("lgrhp_lean_test", start_parameter_services=False, parameter_overrides=[
        Parameter("start_type_description_service", value=False)])
    pub = node.create_publisher(Float64, "/lgrhp_test/lean", 10)
    received, late_ticks = [], []
    count = iter(range(1000))
    node.create_timer(0.01, lambda: pub.publish(Float64(data=float(next(count)))))

    def on_message(msg):
        received.append(msg.data)
        if len(received) == 5:  # a timer created inside a callback is picked up too
            node.create_timer(0.01, lambda: late_ticks.append(1))

    node.create_subscription(Float64, "/lgrhp_test/lean", on_message, 10)
    executor = LeanExecutor(node)
    deadline = time.monotonic() + 20.0
    while (len(received) < 20 or len(late_ticks) < 3) and time.monotonic() < deadline:
        executor.spin_once(0.05)
    assert len(received) >= 20
    assert received == sorted(received) and len(set(received)) == len(received)  # in order, none twice
    assert len(late_ticks) >= 3
    node.destroy_node()


def test_lean_executor_refuses_a_node_with_services(rcl_node):
    from lgrhp_ros.executor import LeanExecutor

    # rcl_node has rclpy's parameter services, which the lean executor would never answer
    with pytest.raises(ValueError, match="services"):
        LeanExecutor(rcl_node)
