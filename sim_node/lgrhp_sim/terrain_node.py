"""terrain_node (``lgrhp-terrain``): publishes the run's terrain, latched, on /lgrhp/terrain.

Parameters (defaults: the configuration's ``nodes.terrain``): ``terrain_file`` (a terrain JSON
file; wins if set), else ``family`` ('flat', 'CS1', 'CS2', 'CS2-any') with ``seed`` and
``num_steps`` (0 = the family's). A terrain that fails validation ends the node with an error
naming the surface and the fault.

Many episodes in one graph (``episodes`` > 1, generated terrains only): episode i is the terrain
of seed ``seed + i``. The next terrain is published when the episode is over: ``advance_on``
'report' (no robot, the open loop): its last cycle (``episode_cycles``; 0 = the terrain's
episode steps) or a FAILED one is reported on /lgrhp/cycle_report; 'walked' (with the
simulator): the controller announces "episode done" on /lgrhp/step_start. After the last
episode the node exits 0, which ends a graph run.
"""
from __future__ import annotations

import sys

from rclpy.node import Node

from lgrhp_core.cycle import EPISODE_DONE, FAILED
from lgrhp_core.terrain import Terrain, TerrainError
from lgrhp_core.terrain_gen import generate_terrain
from lgrhp_msgs.msg import CycleReport, StepStart
from lgrhp_msgs.msg import Terrain as TerrainMsg
from lgrhp_ros import topics
from lgrhp_ros.conversions import terrain_to_msg
from lgrhp_ros.executor import lean_node_options
from lgrhp_ros.runtime import TERRAIN_NODE, declare_parameters, run_node

#: after the last episode's last report: let the recorder take it before the graph stops [s]
LAST_REPORT_GRACE_S = 1.0


def load_terrain(terrain_file: str, family: str, seed: int, num_steps: int) -> Terrain:
    if terrain_file:
        return Terrain.load(terrain_file)
    return generate_terrain(family, seed, num_steps or None)


class TerrainNode(Node):
    def __init__(self) -> None:
        # no parameter services: the lean executor spins it, waking at most every BATCH_PERIOD_S
        # (while walking it only hears the 50 Hz /clock, which cost rclpy's executor ~1 ms each)
        super().__init__(TERRAIN_NODE, **lean_node_options())
        p = declare_parameters(self)
        self.file, self.family, self.seed, self.num_steps = p["terrain_file"], p["family"], int(p["seed"]), int(p["num_steps"])
        self.episodes, self.episode_cycles = int(p["episodes"]), int(p["episode_cycles"])
        if p["advance_on"] not in ("report", "walked"):
            self.get_logger().error(f"unknown advance_on {p['advance_on']!r} (expected 'report' or 'walked')")
            raise SystemExit(2)
        if self.episodes > 1 and self.file:
            self.get_logger().error("episodes > 1 needs a generated terrain (family, seed), not a terrain file")
            raise SystemExit(2)
        self.publisher = self.create_publisher(TerrainMsg, topics.TERRAIN, topics.latched_qos())
        self.episode = -1
        self.done = False
        self._publish_next()
        if self.episodes > 1 and p["advance_on"] == "report":
            self.create_subscription(CycleReport, topics.CYCLE_REPORT, self._on_report, topics.CYCLE_DEPTH)
        elif self.episodes > 1:
            self.create_subscription(StepStart, topics.STEP_START, self._on_step_start, topics.CYCLE_DEPTH)

    def _publish_next(self) -> None:
        self.episode += 1
        try:
            self.terrain = load_terrain(self.file, self.family, self.seed + self.episode, self.num_steps)
        except (TerrainError, ValueError) as exc:
            self.get_logger().error(f"invalid terrain: {exc}")
            raise SystemExit(2) from None
        self.last_cycle = (self.episode_cycles or self.terrain.episode_steps) - 1
        self.publisher.publish(terrain_to_msg(self.terrain, self.get_clock().now().to_msg()))
        of = f", episode {self.episode + 1} of {self.episodes}" if self.episodes > 1 else ""
        self.get_logger().info(f"published terrain {self.terrain.name} ({self.terrain.family}, "
                               f"{len(self.terrain.surfaces)} surfaces, {self.terrain.episode_steps} steps){of}")

    def _on_report(self, msg) -> None:
        if not (int(msg.cycle) >= self.last_cycle or int(msg.status) == FAILED):
            return
        self._episode_over()

    def _on_step_start(self, msg) -> None:
        if msg.reason == EPISODE_DONE:
            self._episode_over()

    def _episode_over(self) -> None:
        if self.done:
            return
        if self.episode + 1 < self.episodes:
            self._publish_next()
            return
        self.done = True
        self.get_logger().info(f"the last of {self.episodes} episodes is done")
        self.create_timer(LAST_REPORT_GRACE_S, self._finish)

    def _finish(self) -> None:
        raise SystemExit(0)


#: the terrain node wakes at most once per this period [s]: the next episode's terrain can wait
BATCH_PERIOD_S = 0.05


def main(args: list[str] | None = None) -> None:
    sys.exit(run_node(TerrainNode, args, lean=True, batch_period_s=BATCH_PERIOD_S))
