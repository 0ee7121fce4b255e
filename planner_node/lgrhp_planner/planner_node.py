"""planner_node: runs the RHP cycle loop in the graph.

It takes the terrain (latched /lgrhp/terrain), announces each cycle's start on
/lgrhp/cycle_start, for LG-RHP waits for the oracle's /lgrhp/local_objective of that cycle
(the wait counts against the budget), solves, and publishes /lgrhp/plan and
/lgrhp/cycle_report. An invalid terrain or a bad objective is logged and reported FAILED;
the node keeps running and plans again when a new terrain arrives.

Parameters: ``method`` ('lgrhp' or 'baseline'), ``prediction_steps`` (baseline PH length, 1),
``online`` (true: enforce deadlines), ``max_cycles`` (0 = the terrain's episode steps),
``eps`` (< 0: the terrain family's), ``oracle_timeout_s`` (10: give up waiting for an
objective), ``exit_when_done`` (false: exit 0 after the first episode, ending a graph run),
``wait_for_subscribers_s`` (0: how long to wait for the recorder on the plan/report topics,
and, for LG-RHP, for the oracle, before the first cycle).
"""
from __future__ import annotations

import sys
import time

TOPIC_TERRAIN = "/lgrhp/terrain"
TOPIC_CYCLE_START = "/lgrhp/cycle_start"
TOPIC_OBJECTIVE = "/lgrhp/local_objective"
TOPIC_PLAN = "/lgrhp/plan"
TOPIC_REPORT = "/lgrhp/cycle_report"


def make_planner():
    import rclpy
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    from lgrhp_core import ros_conversions as conv
    from lgrhp_core.cycle import FAILED, CycleReport
    from lgrhp_core.ros_runtime import RECORDER_NODE, subscriber_names
    from lgrhp_core.terrain import TerrainError
    from lgrhp_msgs.msg import CentroidalPlan, CycleReport as CycleReportMsg, CycleStart as CycleStartMsg
    from lgrhp_msgs.msg import LocalObjective as LocalObjectiveMsg, Terrain as TerrainMsg
    from lgrhp_planner.rhp import RhpLoop
    from lgrhp_planner.to.formulation import baseline, lgrhp

    class Planner(Node):
        RESEND_PERIOD_S = 0.5

        def __init__(self) -> None:
            super().__init__("planner")
            self.method = self.declare_parameter("method", "lgrhp").value
            ph = int(self.declare_parameter("prediction_steps", 1).value)
            self.online = bool(self.declare_parameter("online", True).value)
            self.max_cycles = int(self.declare_parameter("max_cycles", 0).value)
            eps = float(self.declare_parameter("eps", -1.0).value)
            self.oracle_timeout_s = float(self.declare_parameter("oracle_timeout_s", 10.0).value)
            self.exit_when_done = bool(self.declare_parameter("exit_when_done", False).value)
            self.wait_for_subscribers_s = float(self.declare_parameter("wait_for_subscribers_s", 0.0).value)
            if self.method == "lgrhp":
                form = lgrhp()
            elif self.method == "baseline":
                form = baseline(ph)
            else:
                self.get_logger().error(f"unknown method {self.method!r} (expected 'lgrhp' or 'baseline')")
                raise SystemExit(2)
            self.get_logger().info(f"building the {form.name} TO")
            self.loop = RhpLoop(form, objective_provider=self._wait_for_objective if self.method == "lgrhp" else None,
                                online=self.online, eps=eps if eps >= 0 else None)
            latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
            self.create_subscription(TerrainMsg, TOPIC_TERRAIN, self._on_terrain, latched)
            self.create_subscription(LocalObjectiveMsg, TOPIC_OBJECTIVE, self._on_objective, 10)
            self.pub_start = self.create_publisher(CycleStartMsg, TOPIC_CYCLE_START, 10)
            self.pub_plan = self.create_publisher(CentroidalPlan, TOPIC_PLAN, 10)
            self.pub_report = self.create_publisher(CycleReportMsg, TOPIC_REPORT, 10)
            self.pending_terrain = None
            self.objectives: dict[int, object] = {}
            self.episodes_done = 0
            self.get_logger().info(f"ready ({form.name}, {self.loop.to.num_variables} variables, "
                                   f"{self.loop.to.num_constraints} constraints); waiting for a terrain")

        def _on_terrain(self, msg) -> None:
            self.pending_terrain = msg

        def _on_objective(self, msg) -> None:
            self.objectives[int(msg.cycle)] = msg

        def _stamp(self):
            return self.get_clock().now().to_msg()

        def _wait_for_objective(self, start):
            """Announce the cycle and spin until the oracle answers it (or time runs out)."""
            t0 = time.perf_counter()
            self.objectives.pop(start.cycle, None)
            self.pub_start.publish(conv.cycle_start_to_msg(start, self._stamp()))
            last_sent = t0
            while start.cycle not in self.objectives:
                now = time.perf_counter()
                if now - last_sent > self.RESEND_PERIOD_S:
                    # an oracle that joined after the announcement (discovery is not instant, and
                    # cycle starts are not latched) gets it again; the wait still counts
                    self.pub_start.publish(conv.cycle_start_to_msg(start, self._stamp()))
                    last_sent = now
                if now - t0 > self.oracle_timeout_s:
                    self.get_logger().error(f"cycle {start.cycle}: no local objective within {self.oracle_timeout_s} s")
                    return None, time.perf_counter() - t0
                rclpy.spin_once(self, timeout_sec=0.002)
            msg = self.objectives.pop(start.cycle)
            return conv.objective_from_msg(msg), time.perf_counter() - t0

        def _publish(self, report, plan) -> None:
            if plan is not None:
                self.pub_plan.publish(conv.plan_to_msg(plan, report.cycle, report.method, self._stamp()))
            self.pub_report.publish(conv.report_to_msg(report, self._stamp()))
            line = (f"cycle {report.cycle}: {report.status_name} ({report.solver_status}, {report.iterations} it, "
                    f"solve {report.solve_time_s:.3f} s + oracle {report.oracle_time_s:.3f} s / budget {report.time_budget_s:.2f} s)")
            if report.status == FAILED:
                self.get_logger().error(line + f": {report.message}")
            else:
                self.get_logger().info(line)

        def _wait_for_subscribers(self) -> None:
            """Give the recorder up to wait_for_subscribers_s to subscribe to the plan, report
            (and cycle start) topics, so that no cycle goes unrecorded, and, for LG-RHP, the oracle
            to listen to the cycle starts (it subscribes once its checkpoint is ready)."""
            end = time.monotonic() + self.wait_for_subscribers_s
            pubs = [self.pub_plan, self.pub_report] + ([self.pub_start] if self.method == "lgrhp" else [])
            while time.monotonic() < end and not (all(RECORDER_NODE in subscriber_names(self, p.topic_name) for p in pubs)
                                                  and self._oracle_listens()):
                rclpy.spin_once(self, timeout_sec=0.05)

        def _oracle_listens(self) -> bool:
            """LG-RHP: a node other than the recorder listens to the cycle starts (the oracle)."""
            return self.method != "lgrhp" or bool(subscriber_names(self, TOPIC_CYCLE_START) - {RECORDER_NODE})

        def step(self) -> bool:
            """Run an episode if a terrain is pending; returns False once the node should exit."""
            if self.pending_terrain is None:
                return True
            msg, self.pending_terrain = self.pending_terrain, None
            try:
                terrain = conv.terrain_from_msg(msg)
            except TerrainError as exc:
                self.get_logger().error(f"invalid terrain '{msg.name}': {exc}")
                self._publish(CycleReport(0, self.loop.form.name, self.loop.to.sch.num_steps, 0, FAILED, 0.0, 0.0, 0.0, 0.0,
                                          self.loop.form.solver, "not_solved", 0, float("nan"), f"invalid terrain: {exc}"), None)
                return True
            self._wait_for_subscribers()
            self.get_logger().info(f"planning terrain {terrain.name} ({terrain.episode_steps} steps)")
            episode = self.loop.run_episode(terrain, max_cycles=self.max_cycles or None, on_cycle=self._publish)
            self.get_logger().info(f"episode ended: {episode.stop_reason}")
            self.episodes_done += 1
            return not self.exit_when_done

    return Planner()


def main() -> None:
    import rclpy
    from rclpy.executors import ExternalShutdownException

    rclpy.init(args=sys.argv)
    node = None
    try:
        node = make_planner()
        while rclpy.ok():
            rclpy.spin_once(node, timeout_sec=0.05)
            if not node.step():
                break
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except SystemExit as exc:
        sys.exit(int(exc.code or 0))
    finally:
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
