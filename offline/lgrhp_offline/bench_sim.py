"""Simulator speed: MuJoCo's step time for Talos alone, and the real-time factor of the
``lgrhp-sim`` node in synchronized mode answered by a trivial controller (a PD hold of the start
posture for every joint state, stamped with the state's time).

    ./lgrhp bench sim [--sim-seconds 10]
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def step_time_us(terrain, seconds: float = 2.0) -> float:
    """Median wall time [us] of one 1 ms MuJoCo step, Talos standing under a PD hold."""
    from lgrhp_sim.simulator import TalosSim

    sim = TalosSim(terrain)
    q0, _ = sim.state()
    nj = len(sim.joint_names)
    sim.set_command(np.zeros(nj), q0[7:], np.zeros(nj), np.full(nj, 3000.0), np.full(nj, 100.0))
    sim.step(200)
    n = int(seconds / sim.model.opt.timestep / 10)
    times = []
    for _ in range(10):
        t0 = time.perf_counter()
        sim.step(n)
        times.append((time.perf_counter() - t0) / n)
    return 1e6 * float(np.median(times))


def node_rtf(terrain_file: Path, sim_seconds: float, log_dir: Path) -> str:
    """Run lgrhp-sim (synchronized) against an echo controller in this process; return the
    node's final real-time-factor line."""
    import rclpy

    from lgrhp_msgs.msg import JointCommand, RobotState
    from lgrhp_ros import topics
    from lgrhp_ros.env import DomainIdLease, ros_environment

    with DomainIdLease() as lease:
        env = ros_environment(lease.domain_id, log_dir)
        os.environ.update(env)
        log = open(log_dir / "sim.log", "wb")
        proc = subprocess.Popen([str(Path(sys.prefix) / "bin" / "lgrhp-sim"), "--ros-args",
                                 "-p", f"terrain_file:={terrain_file}", "-p", f"duration_s:={sim_seconds}"],
                                env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        try:
            rclpy.init()
            node = rclpy.create_node("echo_controller", start_parameter_services=False)
            qos = topics.stream_qos()
            pub = node.create_publisher(JointCommand, topics.JOINT_COMMAND, qos)
            hold = {}

            def on_state(msg):
                if not hold:
                    n = len(msg.joint_names)
                    hold["msg"] = JointCommand(name=list(msg.joint_names), effort_ff=[0.0] * n, position=list(msg.joint_position),
                                               velocity=[0.0] * n, kp=[3000.0] * n, kd=[100.0] * n)
                cmd = hold["msg"]
                cmd.header.stamp = msg.header.stamp
                pub.publish(cmd)

            node.create_subscription(RobotState, topics.ROBOT_STATE, on_state, qos)
            while proc.poll() is None:
                rclpy.spin_once(node, timeout_sec=0.1)
            node.destroy_node()
            rclpy.shutdown()
        finally:
            if proc.poll() is None:
                proc.kill()
            proc.wait()
    lines = (log_dir / "sim.log").read_text().splitlines()
    return next((line for line in reversed(lines) if "real-time factor" in line), "(no report)")


def main(argv: list[str] | None = None) -> int:
    from lgrhp_core.terrain_gen import generate_terrain

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sim-seconds", type=float, default=10.0)
    args = parser.parse_args(argv)
    flat = generate_terrain("flat", 0)
    for terrain in (flat, generate_terrain("CS2-any", 0)):
        print(f"MuJoCo step, {terrain.name} ({len(terrain.surfaces)} surfaces): {step_time_us(terrain):.0f} us")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        flat.save(tmp / "flat.json")
        print("lgrhp-sim + echo controller:", node_rtf(tmp / "flat.json", args.sim_seconds, tmp))
    return 0
