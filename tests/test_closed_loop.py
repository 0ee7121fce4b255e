"""The closed loop through the real graph: MuJoCo Talos (lgrhp-sim) and the whole-body
controller (lgrhp-controller) as separate processes over loopback DDS, with the planner,
terrain and recorder for the walks."""
from __future__ import annotations

import re
import signal
import subprocess
import time

import numpy as np
import pytest
from ros_helpers import REPO, venv_script, wait_for

LAUNCHER = str(REPO / "ros_ws" / "launch_graph.sh")


def _base_heights(bag) -> tuple[np.ndarray, np.ndarray]:
    """(t, base height) of every recorded robot state (one per control period)."""
    from rclpy.serialization import deserialize_message

    from lgrhp_bags.reader import BagReader
    from lgrhp_core.ros_conversions import stamp_to_s
    from lgrhp_msgs.msg import RobotState

    msgs = [deserialize_message(m.data, RobotState) for m in BagReader(bag).messages(topics=["/lgrhp/robot_state"])]
    t = np.array([stamp_to_s(m.header.stamp) for m in msgs])
    return t, np.array([m.base_pose[2] for m in msgs])


def test_talos_stands_five_seconds_synchronized(processes, ros_env, tmp_path):
    from lgrhp_core.terrain_gen import generate_terrain

    terrain = tmp_path / "flat.json"
    generate_terrain("flat", 0).save(terrain)
    nodes = {
        "recorder": f"{venv_script('lgrhp-recorder')} --ros-args -p output_dir:={tmp_path / 'bags'} -p bag_name:=stand",
        "sim": f"{venv_script('lgrhp-sim')} --ros-args -p terrain_file:={terrain} -p mode:=synchronized -p duration_s:=5.0 -p wait_for_recorder_s:=20.0",
        "controller": f"{venv_script('lgrhp-controller')} --ros-args -p mode:=synchronized",
    }
    proc = processes.start("launcher", [LAUNCHER, "--run-dir", str(tmp_path / "run"), "--domain-id", ros_env["ROS_DOMAIN_ID"],
                                        *[f"{k}={v}" for k, v in nodes.items()]])
    assert proc.wait(timeout=240) == 0, proc.log_path.read_text()  # the simulator ends the run after 5 s
    t, z = _base_heights(tmp_path / "bags" / "stand")
    assert t[-1] >= 5.0 - 0.0021, "the simulator did not reach 5 s"
    # synchronized: one state per control period, in order (the start state is republished
    # until the first command arrives)
    assert t[0] == 0.0 and np.allclose(np.diff(t[t > 0]), 0.002) and t[t > 0][0] == pytest.approx(0.002)
    assert np.max(np.abs(z - z[0])) < 0.02, f"base height moved by {np.max(np.abs(z - z[0])):.3f} m"


def _run(tmp_path, *extra: str, **popen) -> subprocess.Popen:
    args = [str(REPO / "lgrhp"), "run", "--family", "flat", "--method", "baseline", "--name", "walk",
            "--output-dir", str(tmp_path / "bags"), "--run-dir", str(tmp_path / "run"), *extra]
    return subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True,
                            **popen)


def test_three_step_walk_on_flat_ground_through_the_graph(tmp_path):
    from lgrhp_bags.analysis import bag_report, tracking_summary
    from lgrhp_bags.reader import bag_info

    proc = _run(tmp_path, "--cycles", "3")
    try:
        out, _ = proc.communicate(timeout=600)
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            proc.wait(timeout=60)
    assert proc.returncode == 0, out
    bag = tmp_path / "bags" / "walk"
    info = bag_info(bag)
    assert not info.truncated
    assert info.topics["/lgrhp/plan"].count == 3 and info.topics["/lgrhp/cycle_report"].count == 3
    assert info.topics["/lgrhp/robot_state"].count > 1000  # every 2 ms
    assert info.topics["/lgrhp/joint_states"].count > 100   # every 20 ms
    summary = tracking_summary(bag)
    assert summary["steps_walked"] == 3 and not summary["fell"], summary
    assert summary["com_rms_m"] < 0.03
    assert all(err < 0.03 for _, err in summary["landing_errors_m"])
    text = bag_report(bag, tmp_path / "report")
    assert "steps walked: 3" in text and (tmp_path / "report" / "com_tracking.png").stat().st_size > 10000
    assert "robot fell: no" in out


def test_killing_a_node_mid_run_stops_the_graph(tmp_path):
    from lgrhp_bags.reader import bag_info

    proc = _run(tmp_path, "--cycles", "10")
    lines: list[str] = []
    try:
        pid = None
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline and pid is None:
            line = proc.stdout.readline()
            if not line:
                break
            lines.append(line)
            m = re.search(r"started controller \(pid (\d+)\)", line)
            pid = int(m.group(1)) if m else None
        assert pid is not None, "".join(lines)
        log = tmp_path / "run" / "logs" / "sim.log"
        wait_for(lambda: log.exists() and "first command received" in log.read_text(), 240, what="the simulation to start")
        time.sleep(2.0)
        import os

        os.killpg(pid, signal.SIGKILL)
        out, _ = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            proc.wait(timeout=60)
    out = "".join(lines) + out
    assert proc.returncode == 1, out
    assert re.search(r"node 'controller'.*(failed|exit|killed|status)", out), out
    info = bag_info(tmp_path / "bags" / "walk")
    assert not info.truncated and info.topics["/lgrhp/joint_states"].count > 0
