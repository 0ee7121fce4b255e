"""Publishes the run's terrain, latched, on /lgrhp/terrain.

Parameters: ``terrain_file`` (a terrain JSON file; wins if set), else ``family``
('flat', 'CS1', 'CS2'; default CS1) with ``seed`` (0) and ``num_steps`` (0 = family default).
A terrain that fails validation ends the node with an error naming the surface and fault.
"""
from __future__ import annotations

import sys

TERRAIN_TOPIC = "/lgrhp/terrain"


def load_terrain(terrain_file: str, family: str, seed: int, num_steps: int):
    from lgrhp_core.terrain import Terrain
    from lgrhp_core.terrain_gen import generate_terrain

    if terrain_file:
        return Terrain.load(terrain_file)
    return generate_terrain(family, seed, num_steps or None)


def make_terrain_node():
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    from lgrhp_core.ros_conversions import terrain_to_msg
    from lgrhp_core.terrain import TerrainError
    from lgrhp_msgs.msg import Terrain as TerrainMsg

    class TerrainNode(Node):
        def __init__(self) -> None:
            super().__init__("terrain")
            terrain_file = self.declare_parameter("terrain_file", "").value
            family = self.declare_parameter("family", "CS1").value
            seed = int(self.declare_parameter("seed", 0).value)
            num_steps = int(self.declare_parameter("num_steps", 0).value)
            try:
                self.terrain = load_terrain(terrain_file, family, seed, num_steps)
            except (TerrainError, ValueError) as exc:
                self.get_logger().error(f"invalid terrain: {exc}")
                raise SystemExit(2) from None
            latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                 durability=DurabilityPolicy.TRANSIENT_LOCAL)
            self.publisher = self.create_publisher(TerrainMsg, TERRAIN_TOPIC, latched)
            self.publisher.publish(terrain_to_msg(self.terrain, self.get_clock().now().to_msg()))
            self.get_logger().info(
                f"published terrain {self.terrain.name} ({self.terrain.family}, "
                f"{len(self.terrain.surfaces)} surfaces, {self.terrain.episode_steps} steps)")

    return TerrainNode()


def main() -> None:
    from lgrhp_core.ros_runtime import run_node

    sys.exit(run_node(make_terrain_node))
