"""terrain_node (``lgrhp-terrain``): publishes the run's terrain, latched, on /lgrhp/terrain.

Parameters (defaults: the configuration's ``nodes.terrain``): ``terrain_file`` (a terrain JSON
file; wins if set), else ``family`` ('flat', 'CS1', 'CS2') with ``seed`` and ``num_steps``
(0 = the family's). A terrain that fails validation ends the node with an error naming the
surface and the fault.
"""
from __future__ import annotations

import sys

from rclpy.node import Node

from lgrhp_core.terrain import Terrain, TerrainError
from lgrhp_core.terrain_gen import generate_terrain
from lgrhp_msgs.msg import Terrain as TerrainMsg
from lgrhp_ros import topics
from lgrhp_ros.conversions import terrain_to_msg
from lgrhp_ros.runtime import declare_parameters, run_node


def load_terrain(terrain_file: str, family: str, seed: int, num_steps: int) -> Terrain:
    if terrain_file:
        return Terrain.load(terrain_file)
    return generate_terrain(family, seed, num_steps or None)


class TerrainNode(Node):
    def __init__(self) -> None:
        super().__init__("terrain")
        p = declare_parameters(self)
        try:
            self.terrain = load_terrain(p["terrain_file"], p["family"], int(p["seed"]), int(p["num_steps"]))
        except (TerrainError, ValueError) as exc:
            self.get_logger().error(f"invalid terrain: {exc}")
            raise SystemExit(2) from None
        self.publisher = self.create_publisher(TerrainMsg, topics.TERRAIN, topics.latched_qos())
        self.publisher.publish(terrain_to_msg(self.terrain, self.get_clock().now().to_msg()))
        self.get_logger().info(
            f"published terrain {self.terrain.name} ({self.terrain.family}, "
            f"{len(self.terrain.surfaces)} surfaces, {self.terrain.episode_steps} steps)")


def main(args: list[str] | None = None) -> None:
    sys.exit(run_node(TerrainNode, args))
