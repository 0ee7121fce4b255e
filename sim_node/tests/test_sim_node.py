"""The simulator node in its own process, synchronized mode: time advances only on commands."""
from __future__ import annotations

import time

import numpy as np
from ros_helpers import venv_script, wait_for

from lgrhp_ros import topics


def test_synchronized_sim_steps_only_on_commands(tmp_path, processes, rcl_node):
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    from lgrhp_core.talos import load_talos
    from lgrhp_core.terrain_gen import generate_terrain
    from lgrhp_msgs.msg import JointCommand, RobotState

    terrain_file = tmp_path / "flat.json"
    generate_terrain("flat", 0).save(terrain_file)
    proc = processes.start("sim", [venv_script("lgrhp-sim"), "--ros-args", "-p", f"terrain_file:={terrain_file}",
                                   "-p", "republish_period_s:=0.2"])
    qos = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
    states, joint_states, bases, wrenches = [], [], [], []
    rcl_node.create_subscription(RobotState, topics.ROBOT_STATE, states.append, qos)
    rcl_node.create_subscription(JointState, topics.JOINT_STATES, joint_states.append, qos)
    rcl_node.create_subscription(Odometry, topics.BASE_STATE, bases.append, qos)
    rcl_node.create_subscription(WrenchStamped, "/lgrhp/foot_wrenches/left", wrenches.append, qos)
    pub = rcl_node.create_publisher(JointCommand, topics.JOINT_COMMAND, qos)

    def spin_for(seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            rclpy.spin_once(rcl_node, timeout_sec=0.02)

    def spin_until(predicate, seconds: float, what: str):
        def check():
            rclpy.spin_once(rcl_node, timeout_sec=0.02)
            return predicate()
        return wait_for(check, seconds, period_s=0.0, what=what)

    def stamps() -> list[float]:
        return sorted({m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in states})

    spin_until(lambda: states and pub.get_subscription_count() > 0, 40.0, "the first robot state")
    assert proc.poll() is None
    first = states[0]
    talos = load_talos()
    assert list(first.joint_names) == list(talos.model.names[2:])
    assert np.allclose(first.joint_position, talos.q_reference[7:])
    from lgrhp_sim.simulator import initial_configuration

    assert np.allclose(first.base_pose, initial_configuration(generate_terrain("flat", 0))[:7], atol=1e-6)
    assert np.allclose(first.base_twist, 0.0)
    spin_for(0.6)                                    # republished, but no command: no time passes
    assert stamps() == [0.0] and len(states) >= 2
    assert bases and bases[-1].child_frame_id == "base_link" and bases[-1].header.frame_id == "world"
    assert joint_states and np.allclose(joint_states[-1].position, first.joint_position)
    assert np.allclose([bases[-1].pose.pose.position.z, bases[-1].pose.pose.orientation.w],
                       [first.base_pose[2], first.base_pose[6]])
    assert wrenches and wrenches[-1].wrench.force.z > 0   # the left foot carries weight, along its sole's normal
    assert wrenches[-1].header.frame_id == "left_sole_link"

    names = list(first.joint_names)
    hold = np.array(first.joint_position)

    def command(stamp_s: float, **override) -> JointCommand:
        msg = JointCommand()
        msg.header.stamp.sec, msg.header.stamp.nanosec = int(stamp_s), int(round((stamp_s % 1) * 1e9))
        fields = {"name": names, "effort_ff": [0.0] * len(names), "position": hold.tolist(),
                  "velocity": [0.0] * len(names), "kp": [3000.0] * len(names), "kd": [100.0] * len(names)}
        fields.update(override)
        for key, value in fields.items():
            setattr(msg, key, value)
        return msg

    bad_name = names[:-1] + ["no_such_joint"]
    pub.publish(command(0.0, name=bad_name))
    pub.publish(command(0.0, kd=[100.0] * (len(names) - 1)))
    pub.publish(command(0.0, position=[float("nan")] + hold.tolist()[1:]))
    spin_for(0.5)
    assert stamps() == [0.0] and proc.poll() is None

    pub.publish(command(0.0))
    spin_until(lambda: stamps()[-1] > 0.0, 10.0, "the state after the first command")
    spin_for(0.4)
    assert stamps() == [0.0, 0.002]                  # one control period, then it waits again
    pub.publish(command(0.002))
    pub.publish(command(0.004))                      # back to back: each steps one period
    spin_until(lambda: stamps()[-1] >= 0.006 - 1e-9, 10.0, "two more periods")
    spin_for(0.3)
    assert np.allclose(stamps(), [0.0, 0.002, 0.004, 0.006])
    latest = max(states, key=lambda m: m.header.stamp.nanosec)
    assert np.abs(np.array(latest.joint_effort)).max() > 0.0     # torques are applied and reported
    # a command for a later tick is held until the simulation gets there (a controller with a
    # command latency sends ahead), then applied in turn
    pub.publish(command(0.008))
    spin_for(0.4)
    assert np.allclose(stamps(), [0.0, 0.002, 0.004, 0.006])   # still waits for the command of 0.006
    pub.publish(command(0.006))
    spin_until(lambda: stamps()[-1] >= 0.010 - 1e-9, 10.0, "the held command applied after the missing one")
    spin_for(0.3)
    assert np.allclose(stamps(), [0.0, 0.002, 0.004, 0.006, 0.008, 0.010])

    assert processes.stop(proc) == 0
    log = proc.log_path.read_text()
    assert "malformed joint command" in log and "unknown joint name" in log
    assert "3 malformed" in log
