"""planner_node (``lgrhp-planner``): the RHP cycles of the graph.

Closed loop (``loop`` = 'closed', the default of ``./lgrhp run``): the controller announces
every step boundary on ``/lgrhp/step_start`` with the robot's measured state. For each one that
asks for a cycle, the planner builds the cycle's start from the measurement
(:mod:`lgrhp_planner.online`), announces it on ``/lgrhp/cycle_start`` (for LG-RHP, and waits for
the oracle's ``/lgrhp/local_objective``), solves the TO with the time left to the cycle's deadline
as its wall-time limit, and publishes ``/lgrhp/plan`` (stamped with its execution start = the
deadline, and the time it became usable) and ``/lgrhp/cycle_report``. Time left:

- ``sim_mode`` 'synchronized': the cycle's budget minus its compute time so far, which is charged
  as simulated time: the plan is usable at stamp + compute time. The compute time is the wall
  time of the wait for the oracle (another node) plus the planner's own work on
  ``synchronized_clock``: 'thread_cpu' (the default), the CPU time of the planning thread, as if
  the planner had a core of its own; 'wall', the wall clock, which on a machine whose cores the
  simulator and the controller share with it also charges the time they took from it (on this
  2-core machine CS1_00009's 1-step-PH iterations took 13-21 ms of wall time in the graph, and
  9-17 ms of the planning thread's CPU time);
- 'realtime': the deadline minus the simulated time now (``/clock``): the wall clock, whatever
  the machine's load.

A plan ready after its deadline is still published and reported TIMEOUT; the controller does
not execute it. The planner subscribes to the step starts only when it is ready (TO built,
terrain received, for LG-RHP the oracle listening), so the controller, which waits for a
listener before its first command, starts the run only then.

Open loop (``loop`` = 'open', ``./lgrhp run --no-sim``): every cycle is chained from the previous
plan's end state as in the paper's offline study (:meth:`RhpLoop.run_episode`), budgets compared
after the fact; ``exit_when_done`` ends the run after the episode.

Bad input (an invalid terrain, a step start with NaN, an unknown surface, a cycle that is not the
next one, a stale step start, a bad objective) is logged; a cycle that cannot be planned is
reported FAILED, so the controller falls back at its deadline; the node keeps running.

Parameters: ``method`` ('lgrhp' | 'baseline'), ``prediction_steps`` (baseline PH length, 1),
``loop`` ('closed' | 'open'), ``sim_mode`` ('synchronized' | 'realtime'), ``synchronized_clock``
('thread_cpu' | 'wall'), ``max_cycles``
(open loop: 0 = the terrain's episode steps), ``eps`` (< 0: the terrain family's),
``oracle_timeout_s`` (open loop: give up waiting for an objective), ``exit_when_done``,
``wait_for_subscribers_s`` (how long to wait for the recorder on the plan/report topics and,
for LG-RHP, for the oracle, before planning).
"""
from __future__ import annotations

import contextlib
import sys
import time

from rclpy.node import Node

from lgrhp_core.cycle import FAILED, TIMEOUT, CycleReport
from lgrhp_core.methods import LGRHP, PLANNER_METHODS
from lgrhp_core.terrain import TerrainError
from lgrhp_msgs.msg import CentroidalPlan
from lgrhp_msgs.msg import CycleReport as CycleReportMsg
from lgrhp_msgs.msg import CycleStart as CycleStartMsg
from lgrhp_msgs.msg import LocalObjective as LocalObjectiveMsg
from lgrhp_msgs.msg import StepStart as StepStartMsg
from lgrhp_msgs.msg import Terrain as TerrainMsg
from lgrhp_planner.online import StartError, start_from_step
from lgrhp_planner.rhp import RhpLoop
from lgrhp_planner.to.deadline import CLOCKS
from lgrhp_planner.to.formulation import baseline, lgrhp
from lgrhp_ros import conversions as conv
from lgrhp_ros import topics
from lgrhp_ros.executor import LeanExecutor, lean_node_options
from lgrhp_ros.runtime import RECORDER_NODE, declare_parameters, run_node, subscriber_names

#: plans are published this long before the time-left limit runs out (DDS delivery) [s]
DELIVERY_MARGIN_S = 0.005


class ChargedTime:
    """The compute time a synchronized cycle has used so far [s], from its creation: the planner
    thread's own work on ``clock`` (:data:`lgrhp_planner.to.deadline.CLOCKS`), plus the wall
    time of the waits inside :meth:`waiting` (for another node, whose work this thread's clock
    does not see)."""

    def __init__(self, clock) -> None:
        self.clock = clock
        self._t0 = clock()
        self._waits_on_clock_s = self._waits_wall_s = 0.0

    def __call__(self) -> float:
        return self.clock() - self._t0 - self._waits_on_clock_s + self._waits_wall_s

    @contextlib.contextmanager
    def waiting(self):
        c0, w0 = self.clock(), time.perf_counter()
        try:
            yield
        finally:
            self._waits_on_clock_s += self.clock() - c0
            self._waits_wall_s += time.perf_counter() - w0


class Planner(Node):
    RESEND_PERIOD_S = 0.5

    def __init__(self) -> None:
        # no parameter services: the node spins on the lean executor (rclpy's took ~1 ms for each
        # of the 50 /clock messages a second, and polls while the oracle answers)
        super().__init__("planner", **lean_node_options())
        self._executor = None
        p = declare_parameters(self)
        self.method, ph, self.loop_mode, self.sim_mode = p["method"], int(p["prediction_steps"]), p["loop"], p["sim_mode"]
        self.online, self.max_cycles, eps = bool(p["online"]), int(p["max_cycles"]), float(p["eps"])
        self.oracle_timeout_s, self.exit_when_done = float(p["oracle_timeout_s"]), bool(p["exit_when_done"])
        self.wait_for_subscribers_s = float(p["wait_for_subscribers_s"])
        clock_name = str(p["synchronized_clock"])
        for name, value, allowed in (("method", self.method, PLANNER_METHODS), ("loop", self.loop_mode, ("closed", "open")),
                                     ("sim_mode", self.sim_mode, ("synchronized", "realtime")),
                                     ("synchronized_clock", clock_name, tuple(CLOCKS))):
            if value not in allowed:
                self.get_logger().error(f"unknown {name} {value!r} (expected one of {', '.join(allowed)})")
                raise SystemExit(2)
        form = lgrhp() if self.method == LGRHP else baseline(ph)
        self.get_logger().info(f"building the {form.name} TO")
        # the TO's time: the planning thread's clock of the synchronized charge, or the wall clock
        self.clock = CLOCKS[clock_name] if self.sim_mode == "synchronized" and self.loop_mode == "closed" else CLOCKS["wall"]
        self._charged = None  # the ChargedTime of the cycle being planned (synchronized)
        self.loop = RhpLoop(form, objective_provider=self._wait_for_objective if self.method == LGRHP else None,
                            online=self.online, eps=eps if eps >= 0 else None, clock=self.clock)
        depth = topics.CYCLE_DEPTH
        self.create_subscription(TerrainMsg, topics.TERRAIN, self._on_terrain, topics.latched_qos())
        self.create_subscription(LocalObjectiveMsg, topics.LOCAL_OBJECTIVE, self._on_objective, depth)
        self.pub_start = self.create_publisher(CycleStartMsg, topics.CYCLE_START, depth)
        self.pub_plan = self.create_publisher(CentroidalPlan, topics.PLAN, depth)
        self.pub_report = self.create_publisher(CycleReportMsg, topics.CYCLE_REPORT, depth)
        self.step_sub = None
        self.pending_terrain = None
        self.terrain = None
        self.pending_steps: list = []
        self.objectives: dict[int, object] = {}
        self.episodes_done = 0
        self._reset_episode()
        self.get_logger().info(f"ready ({form.name}, {self.loop.to.num_variables} variables, "
                               f"{self.loop.to.num_constraints} constraints, {self.loop_mode} loop); waiting for a terrain")

    def _reset_episode(self) -> None:
        self.plans: dict[int, tuple[float, object]] = {}  # cycle -> (start time [s], plan) of the plans published
        self.results: dict[int, object] = {}              # cycle -> SolveResult (warm starts)
        self.last_step_stamp_s = -1.0
        self._time_left = None

    # --- inputs ------------------------------------------------------------------------
    def _on_terrain(self, msg) -> None:
        self.pending_terrain = msg

    def _on_objective(self, msg) -> None:
        self.objectives[int(msg.cycle)] = msg

    def _on_step_start(self, msg) -> None:
        self.pending_steps.append(msg)

    def _now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    # --- the oracle --------------------------------------------------------------------
    def _wait_for_objective(self, start):
        """Announce the cycle and spin until the oracle answers it, or the time left (closed
        loop) or ``oracle_timeout_s`` (open loop) runs out."""
        with self._charged.waiting() if self._charged is not None else contextlib.nullcontext():
            return self._wait_for_objective_wall(start)

    def _wait_for_objective_wall(self, start):
        t0 = time.perf_counter()
        self.objectives.pop(start.cycle, None)
        self.pub_start.publish(self._cycle_start_msg(start))
        last_sent = t0
        while not self._answers(self.objectives.get(start.cycle), start):
            now = time.perf_counter()
            if now - last_sent > self.RESEND_PERIOD_S:
                # an oracle that joined after the announcement (discovery is not instant, and
                # cycle starts are not latched) gets it again; the wait still counts
                self.pub_start.publish(self._cycle_start_msg(start))
                last_sent = now
            left = self._time_left() if self._time_left is not None else self.oracle_timeout_s - (now - t0)
            if left <= 0:
                self.get_logger().error(f"cycle {start.cycle}: no local objective in time")
                return None, time.perf_counter() - t0
            self.spin_once(0.002)
        msg = self.objectives.pop(start.cycle)
        return conv.objective_from_msg(msg), time.perf_counter() - t0

    def _cycle_start_msg(self, start):
        stamp = None if start.stamp_s else self.get_clock().now().to_msg()
        return conv.cycle_start_to_msg(start, stamp, terrain_name=self.terrain.name)

    def _answers(self, objective_msg, start) -> bool:
        """An objective answers this cycle: its cycle, its deadline and the terrain planned on
        (after a new terrain, an oracle that has not taken it yet answers on the old one)."""
        return (objective_msg is not None and objective_msg.deadline == conv.s_to_stamp(start.deadline_s)
                and objective_msg.terrain_name == self.terrain.name)

    # --- outputs -----------------------------------------------------------------------
    def _publish(self, report, plan, start_time_s: float = 0.0) -> None:
        if plan is not None:
            self.pub_plan.publish(conv.plan_to_msg(plan, report.cycle, report.method,
                                                   None if report.ready_time_s else self.get_clock().now().to_msg(),
                                                   start_time_s=start_time_s, ready_time_s=report.ready_time_s))
        self.pub_report.publish(conv.report_to_msg(report, self.get_clock().now().to_msg()))
        line = (f"cycle {report.cycle}: {report.status_name} ({report.solver_status}, {report.iterations} it, "
                f"solve {report.solve_time_s:.3f} s + oracle {report.oracle_time_s:.3f} s / budget {report.time_budget_s:.2f} s)")
        if report.deadline_s:
            line += (f", deadline {report.deadline_s:.3f} s"
                     + (f", ready {report.ready_time_s:.3f} s" if report.ready_time_s else ""))
        if report.status == FAILED:
            self.get_logger().error(line + f": {report.message}")
        elif report.status == TIMEOUT:
            self.get_logger().warning(line + (f": {report.message}" if report.message else ""))
        else:
            self.get_logger().info(line)

    def _failed(self, cycle: int, message: str, start_time_s: float = 0.0, deadline_s: float = 0.0) -> CycleReport:
        return CycleReport(cycle, self.loop.form.name, self.loop.to.sch.num_steps, 0, FAILED, max(deadline_s - start_time_s, 0.0),
                           0.0, 0.0, 0.0, self.loop.form.solver, "not_solved", 0, float("nan"), message,
                           start_time_s=start_time_s, deadline_s=deadline_s)

    # --- start-up ----------------------------------------------------------------------
    def _wait_for_subscribers(self) -> None:
        """Give the recorder up to wait_for_subscribers_s to subscribe to the plan, report
        (and cycle start) topics, so that no cycle goes unrecorded, and, for LG-RHP, the oracle
        to listen to the cycle starts (it subscribes once its checkpoint is ready)."""
        end = time.monotonic() + self.wait_for_subscribers_s
        pubs = [self.pub_plan, self.pub_report] + ([self.pub_start] if self.method == LGRHP else [])
        while time.monotonic() < end and not (all(RECORDER_NODE in subscriber_names(self, p.topic_name) for p in pubs)
                                              and self._oracle_listens()):
            self.spin_once(0.05)

    def _oracle_listens(self) -> bool:
        """LG-RHP: a node other than the recorder listens to the cycle starts (the oracle)."""
        return self.method != LGRHP or bool(subscriber_names(self, topics.CYCLE_START) - {RECORDER_NODE})

    def _take_terrain(self) -> bool:
        msg, self.pending_terrain = self.pending_terrain, None
        try:
            terrain = conv.terrain_from_msg(msg)
        except TerrainError as exc:
            self.get_logger().error(f"invalid terrain '{msg.name}': {exc}")
            self._publish(self._failed(0, f"invalid terrain: {exc}"), None)
            return False
        self.terrain = terrain
        self._reset_episode()
        self._wait_for_subscribers()
        return True

    # --- the loop ----------------------------------------------------------------------
    def step(self) -> bool:
        """Handle a pending terrain or step start; returns False once the node should exit."""
        if self.pending_terrain is not None:
            if not self._take_terrain():
                return True
            if self.loop_mode == "open":
                return self._open_loop_episode()
            if self.step_sub is None:
                self.step_sub = self.create_subscription(StepStartMsg, topics.STEP_START, self._on_step_start, topics.CYCLE_DEPTH)
            self.get_logger().info(f"terrain {self.terrain.name}: planning each step start on {topics.STEP_START}")
        while self.pending_steps and self.pending_terrain is None:
            self._closed_loop_cycle(self.pending_steps.pop(0))
        return True

    def _open_loop_episode(self) -> bool:
        terrain = self.terrain
        self.get_logger().info(f"planning terrain {terrain.name} open loop ({terrain.episode_steps} steps)")
        episode = self.loop.run_episode(terrain, max_cycles=self.max_cycles or None, on_cycle=self._publish)
        self.get_logger().info(f"episode ended: {episode.stop_reason}")
        self.episodes_done += 1
        return not self.exit_when_done

    def _closed_loop_cycle(self, msg) -> None:
        """Plan the cycle a step start asks for, within its deadline."""
        charged = ChargedTime(self.clock)
        cycle, deadline_s, stamp_s = int(msg.plan_cycle), conv.stamp_to_s(msg.deadline), conv.stamp_to_s(msg.header.stamp)
        if self.terrain is None:
            return
        try:
            step = conv.step_start_from_msg(msg)
        except ValueError as exc:
            self.get_logger().error(f"rejected a step start: {exc}")
            if cycle >= 0:
                self._publish(self._failed(cycle, f"bad step start: {exc}", stamp_s, deadline_s), None)
            return
        if step.stamp_s <= self.last_step_stamp_s:
            self.get_logger().error(f"ignored a stale step start (t = {step.stamp_s:.3f} s, the last was "
                                    f"t = {self.last_step_stamp_s:.3f} s)")
            return
        self.last_step_stamp_s = step.stamp_s
        if step.plan_cycle < 0:
            return
        executing = None
        if step.executed_cycle >= 0 and step.mode == 0:
            entry = self.plans.get(step.executed_cycle)
            executing = entry[1] if entry is not None and abs(entry[0] - step.stamp_s) < 0.05 else None
        previous = self.plans.get(cycle - 1, (0.0, None))[1]
        try:
            start = start_from_step(step, self.terrain, executing)
        except StartError as exc:
            self.get_logger().error(f"cycle {cycle}: {exc}")
            self._publish(self._failed(cycle, str(exc), stamp_s, deadline_s), None)
            return
        budget = start.time_budget_s
        if self.sim_mode == "synchronized":
            # compute time is charged as simulated time: the time left is the budget minus it
            self._charged = charged
            self._time_left = lambda: budget - charged() - DELIVERY_MARGIN_S
        else:
            self._time_left = lambda: deadline_s - self._sim_now_s() - DELIVERY_MARGIN_S
        try:
            report, result = self._plan(start, cycle)
            if report.status == FAILED and self._time_left() > 0:
                # the measured start has no solution: try the plans' own prediction of it
                first = f"{report.solver_status} from the measured start"
                predicted = start_from_step(step, self.terrain, executing, predicted=True, previous=previous)
                self.get_logger().warning(f"cycle {cycle}: {first}; planning from the predicted start")
                oracle_s, solve_s = report.oracle_time_s, report.solve_time_s
                report, result = self._plan(predicted, cycle)
                report.oracle_time_s += oracle_s
                report.solve_time_s += solve_s
                report.total_time_s = report.oracle_time_s + report.solve_time_s
                report.message = f"{first}; then from the predicted start" + (f": {report.message}" if report.message else "")
        finally:
            self._time_left = self._charged = None
        compute_s = charged()
        report.ready_time_s = stamp_s + compute_s if self.sim_mode == "synchronized" else self._sim_now_s()
        if report.ready_time_s > deadline_s and report.status != FAILED:
            report.status = TIMEOUT
        self.results[cycle] = result
        plan = result.plan if result is not None and result.converged else None
        if plan is not None:
            self.plans[cycle] = (deadline_s, plan)
        else:
            report.ready_time_s = 0.0
        self._publish(report, plan, start_time_s=deadline_s)

    def _plan(self, start, cycle: int):
        if self.method != LGRHP:  # LG-RHP's goes to the oracle; every method's start is recorded
            self.pub_start.publish(conv.cycle_start_to_msg(start, terrain_name=self.terrain.name))
        if start.deviation_scale < 1.0:
            self.get_logger().info(f"cycle {cycle}: {100 * start.deviation_scale:.0f}% of the measured deviation carried "
                                   f"into the start")
        return self.loop.run_cycle(self.terrain, start, self.results.get(cycle - 2), time_left=self._time_left)

    def _sim_now_s(self) -> float:
        """The simulated time now: the node's clock (``use_sim_time``: the last /clock) after
        taking what has arrived."""
        self.spin_once(0.0)
        return self._now_s()

    def spin_once(self, timeout_s: float) -> None:
        """Take what has arrived and run its callbacks, waiting up to ``timeout_s`` for work."""
        if self._executor is None:
            self._executor = LeanExecutor(self)
        self._executor.spin_once(timeout_s)


def main(args: list[str] | None = None) -> None:
    sys.exit(run_node(Planner, args))
