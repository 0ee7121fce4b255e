"""Custom messages cross process boundaries over (loopback-only) DDS."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

PEER = str(Path(__file__).with_name("dds_peer.py"))


def test_custom_message_between_processes(processes, ros_env):
    echo = processes.start("echo", [sys.executable, PEER, "echo", "/test/reports", "5"])
    pub = processes.start("publish", [sys.executable, PEER, "publish", "/test/reports", "5"])
    assert echo.wait(timeout=60) == 0, echo.log_path.read_text()
    assert pub.wait(timeout=30) == 0, pub.log_path.read_text()
    lines = [line for line in echo.log_path.read_text().splitlines() if line and line[0].isdigit()]
    assert lines[:5] == [f"{i} 1 cycle {i}" for i in range(5)]


def test_other_domain_does_not_receive(processes, ros_env):
    other = dict(ros_env, ROS_DOMAIN_ID=str((int(ros_env["ROS_DOMAIN_ID"]) + 100) % 200 + 1))
    echo = processes.start("echo", [sys.executable, PEER, "echo", "/test/reports", "1"], env=other)
    pub = processes.start("publish", [sys.executable, PEER, "publish", "/test/reports", "1"])
    # the publisher waits for a subscriber that, on another domain, never appears
    try:
        pub.wait(timeout=4)
    except subprocess.TimeoutExpired:
        pass
    processes.stop(echo)
    assert not [line for line in echo.log_path.read_text().splitlines() if line[:1].isdigit()]
