"""The terrain node publishes a latched Terrain that a late subscriber still receives."""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from lgrhp_ros import topics


def test_late_subscriber_gets_latched_terrain(tmp_path):
    import os
    import subprocess

    import rclpy

    from lgrhp_core.terrain_gen import generate_terrain
    from lgrhp_msgs.msg import Terrain as TerrainMsg
    from lgrhp_ros.conversions import terrain_from_msg
    from lgrhp_ros.env import DomainIdLease, ros_environment

    with DomainIdLease() as lease:
        env = ros_environment(lease.domain_id, tmp_path / "logs")
        node_proc = subprocess.Popen([str(Path(sys.prefix) / "bin" / "lgrhp-terrain"), "--ros-args",
                                      "-p", "family:=CS2", "-p", "seed:=7"], env=env, start_new_session=True,
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        saved = dict(os.environ)
        os.environ.update(env)
        try:
            time.sleep(2.0)  # the terrain is published before this subscriber exists
            rclpy.init()
            node = rclpy.create_node("terrain_listener")
            got = []
            qos = topics.latched_qos()
            node.create_subscription(TerrainMsg, topics.TERRAIN, got.append, qos)
            end = time.monotonic() + 20
            while not got and time.monotonic() < end:
                rclpy.spin_once(node, timeout_sec=0.1)
            node.destroy_node()
            rclpy.shutdown()
        finally:
            os.environ.clear()
            os.environ.update(saved)
            node_proc.terminate()
            node_proc.wait(timeout=20)
    assert got, "no terrain received"
    back = terrain_from_msg(got[0])
    expected = generate_terrain("CS2", 7)
    assert back.sequence == expected.sequence and back.family == "CS2" and back.episode_steps == expected.episode_steps
    for a, b in zip(back.surfaces, expected.surfaces):
        assert np.array_equal(a.vertices_w, b.vertices_w)
    assert abs(got[0].surfaces[3].slope_deg - expected.surfaces[3].slope_deg) < 1e-12
