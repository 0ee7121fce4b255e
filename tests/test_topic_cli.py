"""./lgrhp topic list | echo | hz on a live domain: the terrain node (a latched lgrhp_msgs topic)
and a publisher at 20 Hz (a standard type)."""
from __future__ import annotations

import re
import subprocess
import sys
import textwrap

from ros_helpers import REPO, venv_script, wait_for

RATE_PUBLISHER = textwrap.dedent("""
    import rclpy
    from std_msgs.msg import Float64
    rclpy.init()
    node = rclpy.create_node("rate_publisher")
    pub = node.create_publisher(Float64, "/test/rate", 10)
    count = [0]
    def tick():
        count[0] += 1
        pub.publish(Float64(data=float(count[0])))
    node.create_timer(0.05, tick)
    rclpy.spin(node)
""")


def _topic(ros_env, *args: str, timeout_s: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run([str(REPO / "lgrhp"), "topic", "--domain-id", ros_env["ROS_DOMAIN_ID"], *args],
                          capture_output=True, text=True, timeout=timeout_s, env=ros_env)


def test_topic_list_echo_and_hz_on_a_live_domain(processes, ros_env):
    processes.start("terrain", [venv_script("lgrhp-terrain"), "--ros-args", "-p", "family:=flat", "-p", "seed:=0"])
    processes.start("rate", [sys.executable, "-c", RATE_PUBLISHER])
    def both_listed():
        out = _topic(ros_env, "list").stdout
        return out if "/test/rate" in out and "/lgrhp/terrain" in out else None

    listing = wait_for(both_listed, 60, period_s=0.5, what="the topics listed")
    assert "/lgrhp/terrain [lgrhp_msgs/msg/Terrain]" in listing and "/test/rate [std_msgs/msg/Float64]" in listing

    echo = _topic(ros_env, "echo", "/lgrhp/terrain", "--count", "1")  # latched: it comes to a late subscriber
    assert echo.returncode == 0, echo.stderr
    assert "name: 'flat_00000'" in echo.stdout and "family: 'flat'" in echo.stdout, echo.stdout
    assert re.search(r"surfaces: \(\d+ items\)", echo.stdout) and echo.stdout.rstrip().endswith("---")

    echo = _topic(ros_env, "echo", "/test/rate", "--count", "2")
    values = [float(v) for v in re.findall(r"^data: ([0-9.]+)$", echo.stdout, flags=re.M)]
    assert len(values) == 2 and values[1] == values[0] + 1, (echo.returncode, echo.stdout, echo.stderr)

    hz = _topic(ros_env, "hz", "/test/rate", "--duration", "4")
    rates = [float(r) for r in re.findall(r"average rate: ([0-9.]+) Hz", hz.stdout)]
    assert rates and 15.0 < rates[-1] < 25.0, hz.stdout


def test_echo_of_an_unknown_topic_lists_those_that_exist(processes, ros_env):
    processes.start("rate", [sys.executable, "-c", RATE_PUBLISHER])
    wait_for(lambda: "/test/rate" in _topic(ros_env, "list").stdout, 60, period_s=0.5, what="the publisher")
    out = subprocess.run([str(REPO / "lgrhp"), "topic", "echo", "/lgrhp/nope", "--domain-id", ros_env["ROS_DOMAIN_ID"]],
                         capture_output=True, text=True, timeout=60, env=ros_env)  # the domain after the subcommand
    assert out.returncode == 2
    assert "unknown topic '/lgrhp/nope'" in out.stderr and "  /test/rate" in out.stderr, out.stderr
