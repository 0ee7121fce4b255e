"""./lgrhp bag play republishes a recorded bag with its timing, rate and topic filter."""
from __future__ import annotations

import sys
import time

from ros_helpers import REPO

from lgrhp_bags.writer import BagWriter

PEER = str(REPO / "tests" / "dds_peer.py")


def _make_bag(path):
    from rclpy.serialization import serialize_message

    from lgrhp_msgs.msg import CycleReport, CycleStart

    w = BagWriter(path)
    w.add_topic("/test/reports", "lgrhp_msgs/msg/CycleReport")
    w.add_topic("/test/starts", "lgrhp_msgs/msg/CycleStart")
    t0 = time.time_ns()
    for i in range(10):
        w.write("/test/reports", serialize_message(CycleReport(cycle=i, status=1, solver_status=f"cycle {i}")),
                log_time_ns=t0 + i * 200_000_000)
        w.write("/test/starts", serialize_message(CycleStart(cycle=i)), log_time_ns=t0 + i * 200_000_000)
    w.close()


def test_bag_play_with_rate_and_filter(processes, ros_env, tmp_path):
    _make_bag(tmp_path / "bag")
    echo = processes.start("echo", [sys.executable, PEER, "echo", "/test/reports", "10"])
    time.sleep(1.0)
    t0 = time.monotonic()
    play = processes.start("play", [sys.executable, "-P", "-m", "lgrhp_cli", "bag", "play", str(tmp_path / "bag"),
                                    "--rate", "2", "--topics", "/test/reports",
                                    "--domain-id", ros_env["ROS_DOMAIN_ID"], "--start-delay", "4"])
    assert play.wait(timeout=60) == 0, play.log_path.read_text()
    elapsed = time.monotonic() - t0
    assert echo.wait(timeout=30) == 0, echo.log_path.read_text()
    lines = [line for line in echo.log_path.read_text().splitlines() if line[:1].isdigit()]
    assert lines == [f"{i} 1 cycle {i}" for i in range(10)]
    assert "played 10 messages" in play.log_path.read_text()  # the other topic was filtered out
    # 9 intervals of 0.2 s at rate 2 take 0.9 s, after the start delay
    assert elapsed >= 4 + 0.9
