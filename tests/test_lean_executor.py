"""The lean executor of the 500 Hz nodes delivers what rclpy's executor delivers."""
from __future__ import annotations

import time

import pytest


def test_lean_executor_runs_timers_subscriptions_and_new_timers(rcl_node):
    import rclpy
    from std_msgs.msg import Float64

    from lgrhp_ros.executor import LeanExecutor, lean_node_options

    # as the sim and controller nodes: no parameter or type-description services
    node = rclpy.create_node("lgrhp_lean_test", **lean_node_options())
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


def _run_batching_listener(publish) -> tuple[list, list]:
    """(the messages a batching listener (batch period 0.03 s, queue depth 1000) received, its
    wake-ups) while ``publish(pub)`` publishes Float64 messages, stopped right after it."""
    import threading

    import rclpy
    from rclpy.executors import ExternalShutdownException
    from std_msgs.msg import Float64

    from lgrhp_ros.executor import LeanExecutor, lean_node_options

    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        listener = rclpy.create_node("lgrhp_batch_listener", context=context, **lean_node_options())
        talker = rclpy.create_node("lgrhp_batch_talker", context=context)
        received = []
        listener.create_subscription(Float64, "/lgrhp_test/batch", lambda m: received.append(m.data), 1000)
        pub = talker.create_publisher(Float64, "/lgrhp_test/batch", 1000)
        executor = LeanExecutor(listener, batch_period_s=0.03)
        wakes = []
        spin_once = executor.spin_once
        executor.spin_once = lambda *a: (wakes.append(1), spin_once(*a))

        def spin():
            try:
                executor.spin()
            except ExternalShutdownException:  # the shutdown came during a wait
                pass

        thread = threading.Thread(target=spin)
        thread.start()
        deadline = time.monotonic() + 10.0
        while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
            time.sleep(0.01)
        wakes.clear()
        publish(pub)
        time.sleep(0.005)  # delivered, but (likely) not taken: the executor sleeps
        rclpy.shutdown(context=context)  # ends spin() as a SIGINT would; what is queued is taken
        thread.join(timeout=5.0)
        assert not thread.is_alive()
        return received, wakes
    finally:
        if context.ok():
            rclpy.shutdown(context=context)


def test_a_batching_executor_wakes_once_per_period_and_loses_no_message(ros_env):
    """The recorder's way of spinning: messages published at ~1 kHz all arrive, in order, with
    one wake-up per batch period instead of one per message, and the ones still queued when
    the node is stopped are taken too."""
    from std_msgs.msg import Float64

    n = 300

    def publish(pub):
        for i in range(n):
            pub.publish(Float64(data=float(i)))
            time.sleep(0.001)

    received, wakes = _run_batching_listener(publish)
    assert received == [float(i) for i in range(n)]  # every message, in order, none twice
    assert len(wakes) < n / 3, f"{len(wakes)} wake-ups for {n} messages"


def test_a_batching_executor_keeps_up_with_more_messages_than_max_taken_per_period(ros_env):
    """Messages coming far faster than ``MAX_TAKEN`` per batch period (about 100 per 10 ms, a
    graph running fast): the queue (depth 1000) never overflows, because a wake-up takes all it
    holds. With ``MAX_TAKEN`` per wake-up most of these 4000 were lost."""
    from std_msgs.msg import Float64

    from lgrhp_ros.executor import MAX_TAKEN

    n, burst = 4000, 100
    assert burst > 3 * MAX_TAKEN  # far more per period than the non-batching limit takes

    def publish(pub):
        for i in range(n):
            pub.publish(Float64(data=float(i)))
            if i % burst == burst - 1:
                time.sleep(0.01)

    received, _ = _run_batching_listener(publish)
    assert received == [float(i) for i in range(n)]
