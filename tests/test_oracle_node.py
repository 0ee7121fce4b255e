"""oracle_node in its own process answers cycle starts over DDS, and survives bad input."""
from __future__ import annotations

import numpy as np
from ros_helpers import spin_until as _spin_until
from ros_helpers import venv_script

from lgrhp_ros import topics


def _checkpoint(path):
    """A valid checkpoint of an untrained network: the node's I/O does not depend on training."""
    from lgrhp_oracle.features import FEATURE_SPEC_VERSION, NEXT_SURFACES, OUTPUT_SIZE, input_size
    from lgrhp_oracle.model import Oracle, make_network

    n = input_size(NEXT_SURFACES)
    Oracle(make_network(n), np.zeros(n), np.ones(n), np.r_[np.zeros(9), 0.5, 0.5, 0.2, 0.9, 0.2], np.ones(OUTPUT_SIZE),
           {"feature_spec_version": FEATURE_SPEC_VERSION, "family": "CS1", "input_size": n}).save(path)


def test_oracle_node_answers_each_cycle(processes, rcl_node, tmp_path):

    from lgrhp_core.terrain_gen import generate_terrain
    from lgrhp_msgs.msg import CycleStart, LocalObjective
    from lgrhp_msgs.msg import Terrain as TerrainMsg
    from lgrhp_planner.rhp import initial_start
    from lgrhp_ros.conversions import cycle_start_to_msg, terrain_to_msg, xyz

    _checkpoint(tmp_path / "oracle.pt")
    oracle = processes.start("oracle", [venv_script("lgrhp-oracle"), "--ros-args", "-p", f"checkpoint:={tmp_path / 'oracle.pt'}"])
    answers = []
    rcl_node.create_subscription(LocalObjective, topics.LOCAL_OBJECTIVE, answers.append, 10)
    latched = topics.latched_qos()
    terrain_pub = rcl_node.create_publisher(TerrainMsg, topics.TERRAIN, latched)
    start_pub = rcl_node.create_publisher(CycleStart, topics.CYCLE_START, 10)
    terrain = generate_terrain("CS1", 4)
    terrain_pub.publish(terrain_to_msg(terrain))  # latched: the node gets it whenever it comes up
    # the node listens to cycle starts only once its oracle is loaded and warmed up for the terrain
    assert _spin_until(rcl_node, lambda: start_pub.get_subscription_count() > 0, 60), oracle.log_path.read_text()

    start = initial_start(terrain)
    start.cycle = 3
    start_pub.publish(cycle_start_to_msg(start))
    assert _spin_until(rcl_node, lambda: answers, 30), oracle.log_path.read_text()
    obj = answers[0]
    assert obj.cycle == 3 and obj.swing_foot == start.swing_foot
    target = terrain.surface(start.next_surface_ids[0])
    assert obj.target_surface_id == target.surface_id and target.contains(xyz(obj.contact_pos_w), tol_m=1e-6)
    assert 0 <= obj.a1 <= 1 and 0 <= obj.a2 <= 1 and 0 < obj.inference_time_s < 0.1
    assert 0.05 - 1e-9 <= obj.phase_durations_s[0] <= 0.5 + 1e-9 and 0.7 - 1e-9 <= obj.phase_durations_s[1] <= 1.2 + 1e-9

    answers.clear()
    bad = cycle_start_to_msg(start)
    bad.cycle = 4
    bad.state.com_pos_w.z = float("nan")
    start_pub.publish(bad)
    assert not _spin_until(rcl_node, lambda: answers, 2.0)
    assert oracle.poll() is None
    assert "start state is not 9 finite numbers" in oracle.log_path.read_text()
    start.cycle = 5
    start_pub.publish(cycle_start_to_msg(start))
    assert _spin_until(rcl_node, lambda: answers, 30) and answers[0].cycle == 5

    answers.clear()
    unknown = cycle_start_to_msg(start)
    unknown.cycle = 6
    unknown.next_surface_ids[0] = 999
    start_pub.publish(unknown)
    assert not _spin_until(rcl_node, lambda: answers, 2.0)
    assert oracle.poll() is None and "unknown surface 999" in oracle.log_path.read_text()

    # a new episode: its first cycle start arrives before its terrain. The oracle holds it and
    # answers once that terrain is there, on it (not on the old one)
    answers.clear()
    nxt = generate_terrain("CS1", 9)
    early = initial_start(nxt)
    start_pub.publish(cycle_start_to_msg(early, terrain_name=nxt.name))
    assert not _spin_until(rcl_node, lambda: answers, 1.5)
    terrain_pub.publish(terrain_to_msg(nxt))
    assert _spin_until(rcl_node, lambda: answers, 30), oracle.log_path.read_text()
    assert answers[0].terrain_name == nxt.name and answers[0].cycle == early.cycle
    assert nxt.surface(early.next_surface_ids[0]).contains(xyz(answers[0].contact_pos_w), tol_m=1e-6)

    # a terrain that fails validation: logged, the oracle keeps the one it has
    answers.clear()
    broken = terrain_to_msg(generate_terrain("CS1", 14))
    broken.surfaces[2].vertices_w[2] = broken.surfaces[2].vertices_w[1]
    terrain_pub.publish(broken)
    assert not _spin_until(rcl_node, lambda: answers, 1.0)
    start_pub.publish(cycle_start_to_msg(early, terrain_name=nxt.name))
    assert _spin_until(rcl_node, lambda: answers, 30) and answers[0].terrain_name == nxt.name
    assert oracle.poll() is None and "invalid terrain 'CS1_00014'" in oracle.log_path.read_text()
