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


def _big_bag(path, messages: int) -> int:
    """A bag of ``messages`` 1 MB JointStates (zeros: the file stays small, the payload does not)."""
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    w = BagWriter(path)
    w.add_topic("/test/big", "sensor_msgs/msg/JointState")
    data = serialize_message(JointState(position=[0.0] * 131_072))
    for i in range(messages):
        w.write("/test/big", data, log_time_ns=1_000_000_000 + i * 1_000_000)
    w.close()
    return len(data) * messages


def _peak_rss_mb(args: list[str], env: dict) -> tuple[int, float]:
    """(exit status, peak resident memory [MB]) of a process run to its end."""
    import os
    import subprocess

    proc = subprocess.Popen(args, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    return proc.returncode, usage.ru_maxrss / 1024.0


def test_bag_play_streams_so_its_memory_does_not_grow_with_the_bag(ros_env, tmp_path):
    small, large = _big_bag(tmp_path / "small", 10), _big_bag(tmp_path / "large", 120)
    runs = {}
    for name in ("small", "large"):
        args = [sys.executable, "-P", "-m", "lgrhp_cli", "bag", "play", str(tmp_path / name), "--rate", "20",
                "--start-delay", "0.2", "--domain-id", ros_env["ROS_DOMAIN_ID"]]
        runs[name] = _peak_rss_mb(args, ros_env)
    assert runs["small"][0] == 0 and runs["large"][0] == 0, runs
    grew = runs["large"][1] - runs["small"][1]
    # 115 MB more to play, played in the same memory (loading the bag would add the whole payload)
    assert (large - small) / 1e6 > 100 and grew < 25, (runs, (large - small) / 1e6)
