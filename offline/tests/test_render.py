"""./lgrhp bag render's refusals: what a bag lacks is named (the rendering itself is checked on
the graph's walk in tests/test_closed_loop.py)."""
from __future__ import annotations

import pytest


def test_a_bag_without_robot_states_is_refused_naming_what_is_missing(tmp_path):
    from rclpy.serialization import serialize_message

    from lgrhp_bags.writer import BagWriter
    from lgrhp_core.terrain_gen import generate_terrain
    from lgrhp_offline.render import RenderError, render
    from lgrhp_ros import topics
    from lgrhp_ros.conversions import terrain_to_msg

    writer = BagWriter(tmp_path / "no_sim")
    writer.add_topic(topics.TERRAIN, "lgrhp_msgs/msg/Terrain")
    writer.write(topics.TERRAIN, serialize_message(terrain_to_msg(generate_terrain("flat", 0))), log_time_ns=1)
    writer.close()
    with pytest.raises(RenderError, match=r"without robot states \(/lgrhp/robot_state"):
        render(tmp_path / "no_sim", tmp_path / "out.mp4", progress=False)
    empty = BagWriter(tmp_path / "empty")
    empty.close()
    with pytest.raises(RenderError, match=r"without the terrain \(/lgrhp/terrain\) and robot states"):
        render(tmp_path / "empty", tmp_path / "out.mp4", progress=False)
    assert not (tmp_path / "out.mp4").exists()


def test_a_frame_rate_that_is_not_positive_is_refused(tmp_path):
    from lgrhp_offline.render import render

    with pytest.raises(ValueError, match="fps must be positive"):
        render(tmp_path / "missing", tmp_path / "out.mp4", fps=0, progress=False)


def test_without_a_gl_backend_the_command_says_what_to_install(tmp_path):
    import os
    import subprocess
    from pathlib import Path

    repo = Path(__file__).resolve().parents[2]
    env = dict(os.environ, MUJOCO_GL="no-such-backend")
    run = subprocess.run([str(repo / "lgrhp"), "bag", "render", str(tmp_path / "any"), "--out", str(tmp_path / "x.mp4")],
                         capture_output=True, text=True, env=env, timeout=300)
    assert run.returncode == 2, run.stdout + run.stderr
    assert "no OpenGL context for offscreen rendering (MUJOCO_GL=no-such-backend)" in run.stderr
    assert "MUJOCO_GL=egl" in run.stderr and "Traceback" not in run.stderr
