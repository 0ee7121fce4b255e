"""Bad messages on the controller's subscribed topics, published by a test node while the
recorder records: each is logged with what was wrong, the controller keeps running and keeps
answering good states, and the recorder keeps every message (the other nodes' bad input:
tests/test_planner_node.py, tests/test_oracle_node.py, sim_node/tests/test_sim_node.py)."""
from __future__ import annotations

import time

from ros_helpers import spin_until as _spin_until
from ros_helpers import venv_script

from lgrhp_ros import topics


def _robot_state(sim, t: float):
    from lgrhp_msgs.msg import RobotState
    from lgrhp_ros.conversions import s_to_stamp

    q, v = sim.state()
    msg = RobotState(joint_names=list(sim.joint_names), base_pose=q[:7].tolist(), base_twist=v[:6].tolist(),
                     joint_position=q[7:].tolist(), joint_velocity=v[6:].tolist(),
                     joint_effort=[0.0] * len(sim.joint_names))
    msg.header.stamp = s_to_stamp(t)
    return msg


def test_the_controller_logs_and_survives_bad_messages_and_the_recorder_keeps_them(processes, rcl_node, tmp_path):
    from lgrhp_bags.reader import bag_info
    from lgrhp_core.stance import initial_start
    from lgrhp_core.terrain_gen import generate_terrain
    from lgrhp_msgs.msg import CentroidalPlan, JointCommand, StepStart
    from lgrhp_msgs.msg import Terrain as TerrainMsg
    from lgrhp_planner.rhp import RhpLoop
    from lgrhp_planner.to.formulation import baseline
    from lgrhp_ros.conversions import plan_to_msg, terrain_to_msg
    from lgrhp_sim.simulator import TalosSim

    terrain = generate_terrain("flat", 0)
    recorder = processes.start("recorder", [venv_script("lgrhp-recorder"), "--ros-args", "-p", f"output_dir:={tmp_path}",
                                            "-p", "bag_name:=bad", "-p", "discovery_period_s:=0.1"])
    controller = processes.start("controller", [venv_script("lgrhp-controller"), "--ros-args", "-p", "mode:=realtime",
                                                "-p", "expected_cycles:=2"])
    commands, steps = [], []
    rcl_node.create_subscription(JointCommand, topics.JOINT_COMMAND, commands.append, 50)
    rcl_node.create_subscription(StepStart, topics.STEP_START, steps.append, 10)  # plays the planner: it listens
    terrain_pub = rcl_node.create_publisher(TerrainMsg, topics.TERRAIN, topics.latched_qos())
    state_pub = rcl_node.create_publisher(type(_robot_state(TalosSim(terrain), 0.0)), topics.ROBOT_STATE, topics.stream_qos())
    plan_pub = rcl_node.create_publisher(CentroidalPlan, topics.PLAN, topics.CYCLE_DEPTH)

    def wait_for_subscribers():
        def ready():
            subs = {p: {i.node_name for i in rcl_node.get_subscriptions_info_by_topic(p.topic_name)}
                    for p in (terrain_pub, state_pub, plan_pub)}
            return all({"controller", "recorder"} <= names for names in subs.values())
        assert _spin_until(rcl_node, ready, 60), (controller.log_path.read_text(), recorder.log_path.read_text())

    wait_for_subscribers()
    published = {topics.TERRAIN: 0, topics.ROBOT_STATE: 0, topics.PLAN: 0}

    def publish(pub, msg):
        pub.publish(msg)
        published[pub.topic_name] += 1
        _spin_until(rcl_node, lambda: False, 0.15)

    # a terrain that fails validation (two coincident vertices), then the good one
    bad_terrain = terrain_to_msg(terrain)
    bad_terrain.surfaces[3].vertices_w[1] = bad_terrain.surfaces[3].vertices_w[0]
    publish(terrain_pub, bad_terrain)
    publish(terrain_pub, terrain_to_msg(terrain))
    sim = TalosSim(terrain)
    publish(state_pub, _robot_state(sim, 0.0))
    assert _spin_until(rcl_node, lambda: commands, 30), controller.log_path.read_text()

    nan_state = _robot_state(sim, 0.002)
    nan_state.joint_position[3] = float("nan")
    short_state = _robot_state(sim, 0.004)
    short_state.joint_velocity = short_state.joint_velocity[:-1]
    unnamed = _robot_state(sim, 0.006)
    unnamed.joint_names = [f"not_a_joint_{i}" for i in range(len(unnamed.joint_names))]
    for msg in (nan_state, short_state, unnamed, _robot_state(sim, 0.008), _robot_state(sim, 0.001)):  # the last: stale
        publish(state_pub, msg)
    # plans: one with NaN and mismatched sizes, one for a cycle that is not the next
    plan = RhpLoop(baseline(1)).run_cycle(terrain, initial_start(terrain), None)[1].plan
    nan_plan = plan_to_msg(plan, 0, "baseline_ph1", start_time_s=1.3)
    nan_plan.com_pos_w[2].x = float("nan")
    short_plan = plan_to_msg(plan, 0, "baseline_ph1", start_time_s=1.3)
    short_plan.knot_times_s = short_plan.knot_times_s[:-1]
    for msg in (nan_plan, short_plan, plan_to_msg(plan, 5, "baseline_ph1", start_time_s=1.3)):
        publish(plan_pub, msg)
    n_commands = len(commands)
    publish(state_pub, _robot_state(sim, 0.010))  # still answers a good state
    assert _spin_until(rcl_node, lambda: len(commands) > n_commands, 10), controller.log_path.read_text()
    assert controller.poll() is None, "the controller must keep running after bad input"

    log = controller.log_path.read_text()
    for what in ("invalid terrain", "state with NaN: no command", "robot state with arrays of the wrong size",
                 "robot state does not name every joint", "ignored a stale robot state", "rejected the plan of cycle 0",
                 "not executed"):
        assert what in log, (what, log[-3000:])
    assert log.count("rejected the plan of cycle 0") == 2
    # every message, bad ones included, is in the bag
    time.sleep(1.0)
    processes.stop(recorder)
    info = bag_info(tmp_path / "bad")
    for topic, count in published.items():
        assert info.topics[topic].count == count, (topic, info.topics[topic].count, count)


def test_the_simulator_waits_out_an_invalid_terrain_message(processes, rcl_node):
    from lgrhp_core.terrain_gen import generate_terrain
    from lgrhp_msgs.msg import Terrain as TerrainMsg
    from lgrhp_ros.conversions import terrain_to_msg

    sim = processes.start("sim", [venv_script("lgrhp-sim"), "--ros-args", "-p", "mode:=synchronized"])
    terrain_pub = rcl_node.create_publisher(TerrainMsg, topics.TERRAIN, topics.latched_qos())
    assert _spin_until(rcl_node, lambda: terrain_pub.get_subscription_count() > 0, 60), sim.log_path.read_text()
    bad = terrain_to_msg(generate_terrain("flat", 0))
    bad.surfaces[1].vertices_w[2] = bad.surfaces[1].vertices_w[1]
    terrain_pub.publish(bad)
    assert _spin_until(rcl_node, lambda: "invalid terrain message" in sim.log_path.read_text(), 20)
    assert sim.poll() is None, "the simulator must keep running after a bad terrain"
    terrain_pub.publish(terrain_to_msg(generate_terrain("flat", 0)))
    assert _spin_until(rcl_node, lambda: "MuJoCo Talos on terrain flat_00000" in sim.log_path.read_text(), 60), \
        sim.log_path.read_text()
