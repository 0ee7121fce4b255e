"""oracle_node (``lgrhp-oracle``): answers each /lgrhp/cycle_start with the /lgrhp/local_objective
of that cycle.

It loads the checkpoint of the terrain's family when a terrain arrives (parameter
``checkpoint_dir``, default the committed ``oracle_node/data/checkpoints``, or an explicit
``checkpoint`` file) and warms it up on the terrain's start state; only then does it subscribe
to the cycle starts, so a planner that waits for a listener knows the oracle is ready. Bad
input (NaN state, unknown surface, no terrain or checkpoint yet) is logged and gets no
objective; the node keeps running. Each objective carries its cycle's deadline (copied from the
cycle start) and the terrain's name, and is stamped with the node's clock (simulated time with
``use_sim_time``). A cycle start for a terrain the node has not received yet (a new episode's,
arriving before its terrain) is held and answered once that terrain is loaded.
It loads torch, never CasADi: the solver is the planner's.
"""
from __future__ import annotations

import sys
from pathlib import Path

import torch
from rclpy.node import Node

from lgrhp_core.stance import initial_start
from lgrhp_core.terrain import TerrainError
from lgrhp_msgs.msg import CycleStart, LocalObjective
from lgrhp_msgs.msg import Terrain as TerrainMsg
from lgrhp_oracle.model import CHECKPOINT_DIR, CheckpointError, checkpoint_for_terrain, load_oracle
from lgrhp_oracle.predict import predict_objective
from lgrhp_ros import conversions as conv
from lgrhp_ros import topics
from lgrhp_ros.executor import lean_node_options
from lgrhp_ros.runtime import declare_parameters, run_node


class OracleNode(Node):
    def __init__(self) -> None:
        # no parameter services: the lean executor spins it (each of the 50 /clock messages a
        # second cost rclpy's executor ~1 ms here)
        super().__init__("oracle", **lean_node_options())
        torch.set_num_threads(1)  # shares the cores with the solver and the simulator
        p = declare_parameters(self)
        self.checkpoint = p["checkpoint"]
        self.checkpoint_dir = Path(p["checkpoint_dir"] or CHECKPOINT_DIR)
        self.terrain, self.oracle = None, None
        self.create_subscription(TerrainMsg, topics.TERRAIN, self._on_terrain, topics.latched_qos())
        # the cycle starts are subscribed once an oracle is loaded and warmed up: the planner
        # (LG-RHP) starts its first cycle's clock only when the oracle listens
        self.start_sub = None
        self.held = None  # the last cycle start for a terrain not loaded yet
        self.pub = self.create_publisher(LocalObjective, topics.LOCAL_OBJECTIVE, topics.CYCLE_DEPTH)
        self.get_logger().info("waiting for a terrain")

    def _on_terrain(self, msg) -> None:
        try:
            terrain = conv.terrain_from_msg(msg)
        except TerrainError as exc:
            self.get_logger().error(f"invalid terrain '{msg.name}': {exc}")
            return
        path = Path(self.checkpoint) if self.checkpoint else checkpoint_for_terrain(terrain.family, self.checkpoint_dir)
        try:
            self.oracle = load_oracle(path, family=None if self.checkpoint else path.stem.removeprefix("oracle_"))
        except CheckpointError as exc:
            self.get_logger().error(str(exc))
            self.oracle = None
            return
        self.terrain = terrain
        try:  # torch's first forward pass is slow: not on the first cycle's clock
            predict_objective(self.oracle, terrain, initial_start(terrain))
        except ValueError as exc:
            self.get_logger().warning(f"warm-up on the terrain's start state: {exc}")
        if self.start_sub is None:
            self.start_sub = self.create_subscription(CycleStart, topics.CYCLE_START, self._on_start, topics.CYCLE_DEPTH)
        family = self.oracle.metadata.get("family")
        self.get_logger().info(f"terrain {terrain.name}: using {path.parent.name}/{path.name} ({family})")
        held, self.held = self.held, None
        if held is not None and held.terrain_name == terrain.name:
            self._on_start(held)

    def _on_start(self, msg) -> None:
        if self.terrain is None or self.oracle is None:
            self.get_logger().error(f"cycle {msg.cycle}: no terrain or no oracle checkpoint yet; no objective")
            return
        if msg.terrain_name and msg.terrain_name != self.terrain.name:
            self.held = msg  # answered when its terrain arrives (the planner resends it meanwhile)
            return
        start = conv.cycle_start_from_msg(msg)
        try:
            objective, elapsed = predict_objective(self.oracle, self.terrain, start)
        except ValueError as exc:
            self.get_logger().error(f"no objective: {exc}")
            return
        surface = self.terrain.surface(start.next_surface_ids[0])
        self.pub.publish(conv.objective_to_msg(start.cycle, start.swing_foot, objective, surface, elapsed,
                                               self.get_clock().now().to_msg(), deadline_s=start.deadline_s,
                                               terrain_name=self.terrain.name))


def main(args: list[str] | None = None) -> None:
    sys.exit(run_node(OracleNode, args, lean=True))
