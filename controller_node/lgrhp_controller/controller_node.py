"""The controller node (``lgrhp-controller``): a thin rclpy shell around the inverse-dynamics QP
and the plan schedule (:mod:`lgrhp_controller.tracking`, the controller's side of the loop).

Subscribes ``/lgrhp/robot_state`` (the simulator's state, lgrhp_msgs/RobotState), ``/lgrhp/plan``
(a plan is taken only for the next step: its cycle and start time must be the ones due),
``/lgrhp/cycle_report`` (a TIMEOUT / FAILED cycle settles that its step has no plan) and the
latched ``/lgrhp/terrain``. For every state it publishes ``/lgrhp/joint_command`` stamped
``command_latency_periods`` control periods after the state's time, every
``tracking_error_period_s`` a ``/lgrhp/tracking_error``, and at every step boundary a
``/lgrhp/step_start`` with the measured state (the CoM state from Pinocchio on the measured
q, v, both soles' poses and surfaces): the planner plans the next cycle from it.

Walking (``expected_cycles`` > 0): the first command waits until the terrain is there and a
planner listens on ``/lgrhp/step_start`` (the simulator waits with it), at most
``wait_for_planner_s``. ``expected_cycles`` 0: stand only (no planner).

The node exits 0, ending a graph run, when the walk is done and the robot has stood
``final_stand_s`` more, when the episode failed (``max_attempts`` fallbacks in a row) and it
stood, or when the robot fell (the CoM ``controller.fall_com_error_m`` from its reference; a
tracking sample is published at that tick, so the bag shows it). ``./lgrhp run`` reads the
outcome from the bag. Bad input (a plan with NaN or mismatched sizes, a plan for another
cycle or start time, a state with NaN, wrong sizes or an older stamp) is logged and ignored.

Many episodes in one graph (``episodes`` > 1): at the end of an episode (walked or failed, and
stood ``final_stand_s``) the controller announces a STANDING step start with no cycle to plan and
the reason "episode done" (the terrain node then publishes the next terrain), keeps the robot
standing, and starts the next episode when its terrain has come and the measured soles stand on
that terrain's start footholds (the simulator has put the robot there); after the last episode
it exits 0.

Parameters: ``mode`` ('synchronized' | 'realtime'), ``expected_cycles``, ``episodes``, ``final_stand_s``,
``tracking_error_period_s``, ``command_latency_periods``, ``wait_for_planner_s``, ``realtime_priority``
(SCHED_FIFO when permitted, :func:`lgrhp_ros.runtime.use_realtime_priority`), and the loop's
timing ``standing_budget_s``, ``fallback_stand_s``, ``max_attempts``, ``verdict_timeout_s``
(defaults: the config's ``controller.loop``); the fall threshold is the config's
``controller.fall_com_error_m``.
"""
from __future__ import annotations

import math
import sys
import time
from typing import NamedTuple

import numpy as np
from builtin_interfaces.msg import Time
from rclpy.duration import Duration
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.node import Node
from rclpy.serialization import deserialize_message

from lgrhp_controller.reference import TouchDown, force_ramp_from_load, standing_reference
from lgrhp_controller.tracking import PlanSchedule
from lgrhp_controller.tsid import ControlOutput, QpInfeasible, WholeBodyController
from lgrhp_core import LEFT, RIGHT
from lgrhp_core.config import load_config
from lgrhp_core.cycle import EPISODE_DONE, STANDING, STEP_MODE_NAMES, StepStart
from lgrhp_core.stance import initial_feet
from lgrhp_core.terrain import TerrainError
from lgrhp_core.terrain_gen import cycle_start_surfaces
from lgrhp_msgs.msg import CentroidalPlan, CycleReport, JointCommand, RobotState, TrackingError
from lgrhp_msgs.msg import StepStart as StepStartMsg
from lgrhp_msgs.msg import Terrain as TerrainMsg
from lgrhp_ros import conversions as conv
from lgrhp_ros import topics, wire
from lgrhp_ros.executor import lean_node_options
from lgrhp_ros.runtime import OBSERVER_NODES, RECORDER_NODE, declare_parameters, run_node, subscriber_names, use_realtime_priority

#: [s] how long a fallen robot's controller waits for the recorder to acknowledge the fall's sample
FALL_ACK_TIMEOUT_S = 2.0


class MeasuredState(NamedTuple):
    """One robot state: its stamp (sec, nanosec; t [s]) and q (nq,), v (nv,) in Pinocchio's
    conventions and joint order."""

    sec: int
    nanosec: int
    t: float
    q: np.ndarray
    v: np.ndarray


class Controller(Node):
    def __init__(self) -> None:
        # no parameter services: the lean executor spins it (500 state messages per second)
        super().__init__("controller", **lean_node_options())
        cfg = load_config()["controller"]
        # the loop's timing and the command latency: the controller section's values unless set
        p = declare_parameters(self, extra={**cfg["loop"], "command_latency_periods": int(cfg["command_latency_periods"])})
        self.mode = p["mode"]
        if self.mode not in ("synchronized", "realtime"):
            self.get_logger().error(f"unknown mode {self.mode!r} (expected 'synchronized' or 'realtime')")
            raise SystemExit(2)
        self.expected_cycles, self.final_stand_s = int(p["expected_cycles"]), float(p["final_stand_s"])
        self.episodes, self.episodes_done = int(p["episodes"]), 0
        self.terrain_name, self.next_terrain = None, None  # the episode's; a new one waiting for the robot
        self.tracking_period_s, self.wait_for_planner_s = float(p["tracking_error_period_s"]), float(p["wait_for_planner_s"])
        self.wbc = WholeBodyController()
        self.wbc.log = self.get_logger().info
        self.wbc.prepare()  # the QP functions of all contact modes now, not in the walk's first ticks
        cfg = self.wbc.cfg
        # the schedule's settings, read (and refused when wrong) at start-up, not at the first terrain
        self.touch_down, self.force_ramp_from_load = TouchDown.from_config(cfg), force_ramp_from_load(cfg)
        # the loop's timing: the config's values unless set as parameters
        self.loop_cfg = {name: p[name] for name in cfg["loop"]}
        self.fall_com_error_m = float(cfg["fall_com_error_m"])
        self.schedule = None  # built with the terrain
        self.names = self.wbc.joint_names
        self.index = None  # RobotState joint order -> Pinocchio order (None: not checked yet)
        self.state_names = None
        self.q = np.zeros(self.wbc.model.nq)
        self.v = np.zeros(self.wbc.nv)
        self.last_state_t = -1.0
        self.last_tracking_t = -1e9
        self.done_since = None
        self.compute_s, self.publish_s, self.ticks = 0.0, 0.0, 0  # wall time summed over the ticks
        self.cpu_s = 0.0  # the ticks' CPU time (this thread's): wall minus CPU is time the tick waited for a core
        self.waiting_states = []  # synchronized: states held at a step boundary until the planner's verdict
        self.ready = self.expected_cycles == 0
        self.started_wall = time.monotonic()
        # commands are for the state's time plus this many control periods: the controller
        # computes while the synchronized simulator steps (the two run in parallel)
        self.latency_periods = int(p["command_latency_periods"])
        self.period_s = float(cfg["control_period_s"])
        self.period_ns = int(round(self.period_s * 1e9))
        self.last_tau = np.zeros(self.wbc.na)
        qos = topics.stream_qos()
        quiet = PublisherEventCallbacks(use_default_callbacks=False)
        self.pub_cmd = self.create_publisher(JointCommand, topics.JOINT_COMMAND, qos, event_callbacks=quiet)
        # transient local: the recorder gets the samples published before it matched (history_qos)
        self.pub_track = self.create_publisher(TrackingError, topics.TRACKING_ERROR, topics.history_qos(topics.TRACKING_DEPTH),
                                               event_callbacks=quiet)
        self.pub_step = self.create_publisher(StepStartMsg, topics.STEP_START, topics.history_qos(), event_callbacks=quiet)
        # raw: a state in the model's joint order is read off its bytes (lgrhp_ros.wire)
        self.create_subscription(RobotState, topics.ROBOT_STATE, self.on_state, qos, raw=True)
        self.create_subscription(CentroidalPlan, topics.PLAN, self.on_plan, topics.CYCLE_DEPTH)
        self.create_subscription(CycleReport, topics.CYCLE_REPORT, self.on_report, topics.CYCLE_DEPTH)
        self.create_subscription(TerrainMsg, topics.TERRAIN, self.on_terrain, topics.latched_qos())
        # wall-clock timer: a synchronized wait for a planner that never answers ends by its timeout
        self.create_timer(0.2, self._release_waiting)
        # every command is published as its bytes (names, kp and kd fixed); the simulator's
        # states in the model's joint order are read off theirs
        self.cmd_layout = wire.joint_command_layout(self.names, self.wbc.joint_kp, self.wbc.joint_kd)
        self.state_layout = wire.robot_state_layout(self.names)
        self.tracking_msg = TrackingError()
        self.tracking_msg.header.frame_id = "world"
        # the 500 Hz loop ahead of the other nodes on the cores (this thread; the middleware's
        # threads, started before, keep theirs)
        self.scheduling = use_realtime_priority(int(p["realtime_priority"]))
        self.get_logger().info(f"ready ({self.mode}; {len(self.names)} joints; {self.wbc.tick_mode} tick; "
                               f"{self.expected_cycles or 'no'} steps to walk; {self.scheduling}); waiting for the simulator")

    # -- the planner's side ------------------------------------------------------------
    def on_terrain(self, msg) -> None:
        if not self.expected_cycles or msg.name == self.terrain_name:
            return
        if self.terrain_name is not None and self.episodes <= 1:
            return  # one episode: its terrain is taken once
        try:
            terrain = conv.terrain_from_msg(msg)
        except TerrainError as exc:
            self.get_logger().error(f"invalid terrain '{msg.name}': {exc}")
            return
        if self.terrain_name is None:
            self._start_episode(terrain)
        else:
            self.next_terrain = terrain  # started once the robot stands on its start footholds

    def _start_episode(self, terrain) -> None:
        self.terrain_name, self.next_terrain, self.done_since = terrain.name, None, None
        foot = self.wbc.talos.foot
        lc = self.loop_cfg
        cycles = min(self.expected_cycles, terrain.episode_steps, len(terrain.sequence) - 2)
        self.schedule = PlanSchedule(
            self.wbc.weight_n, foot.sole_to_box_bottom_m, float(self.wbc.cfg["force_ramp_s"]),
            float(self.wbc.cfg["swing_clearance_m"]), terrain, cycles, synchronized=self.mode == "synchronized",
            standing_budget_s=float(lc["standing_budget_s"]), fallback_stand_s=float(lc["fallback_stand_s"]),
            max_attempts=int(lc["max_attempts"]), verdict_timeout_s=float(lc["verdict_timeout_s"]),
            landing_depth_m=float(self.wbc.cfg["landing_depth_m"]), foot_half_size_m=(foot.length_m / 2, foot.width_m / 2),
            touch_down=self.touch_down, force_ramp_from_load=self.force_ramp_from_load)

    def on_plan(self, msg) -> None:
        if self.schedule is None:
            return
        try:
            plan = conv.plan_from_msg(msg)
        except conv.PlanMessageError as exc:
            self.get_logger().error(f"rejected the plan of cycle {msg.cycle}: {exc}")
            return
        refused = self.schedule.offer_plan(plan, int(msg.cycle), conv.stamp_to_s(msg.start_time),
                                           conv.stamp_to_s(msg.ready_time), self.last_state_t)
        if refused:
            self.get_logger().warning(f"not executed: {refused}")
        self._release_waiting()  # the synchronized simulator waits for this plan

    def on_report(self, msg) -> None:
        if self.schedule is not None:
            self.schedule.offer_report(int(msg.cycle), int(msg.status), conv.stamp_to_s(msg.deadline), msg.message)
            self._release_waiting()

    def _release_waiting(self) -> None:
        """Answer the states held at a step boundary, in order (with a command latency the
        simulator sends one more state after the one it waits on)."""
        states, self.waiting_states = self.waiting_states, []
        for i, state in enumerate(states):
            self.tick(state)
            if self.waiting_states:  # still waiting: keep this one and the later ones
                self.waiting_states += states[i + 1:]
                return

    def _planner_ready(self) -> bool:
        """Walking starts when the terrain is there and a planner listens for the step starts (and,
        when the graph has a recorder, the recorder too: the first, standing step start would be
        lost to it otherwise, as it subscribes only once it has discovered the topic)."""
        if self.ready:
            return True
        subscribers = subscriber_names(self, topics.STEP_START)
        listens = bool(subscribers - OBSERVER_NODES)
        recorded = RECORDER_NODE in subscribers or RECORDER_NODE not in self.get_node_names()
        if self.schedule is not None and listens and recorded:
            self.ready = True
        elif time.monotonic() - self.started_wall > self.wait_for_planner_s:
            self.get_logger().error(f"no terrain or no planner on {topics.STEP_START} after {self.wait_for_planner_s:.0f} s")
            raise SystemExit(1)
        return self.ready

    # -- state -> command --------------------------------------------------------------
    def _parse_state(self, data: bytes) -> MeasuredState | None:
        """The state in a RobotState's bytes, in Pinocchio's conventions; None (logged) if it is
        not usable. A state naming the joints in the model's order is read off its bytes, any
        other as a message, by name."""
        nq, nv = self.wbc.model.nq, self.wbc.nv
        decoded = self.state_layout.decode(data)
        if decoded is not None:
            sec, nanosec, a = decoded
            q = np.concatenate((a["base_pose"], a["joint_position"]))  # Pinocchio: position, quaternion xyzw
            v = np.concatenate((a["base_twist"], a["joint_velocity"]))  # base frame, as Pinocchio's free flyer
        else:
            try:
                msg = deserialize_message(bytes(data), RobotState)
            except Exception as exc:  # noqa: BLE001 - bytes from a raw publisher: not a RobotState
                self.get_logger().error(f"undecodable robot state ({exc}): no command", throttle_duration_sec=1.0)
                return None
            names = msg.joint_names
            if names != self.state_names:
                try:
                    self.index = np.array([list(names).index(n) for n in self.names])
                except ValueError:
                    self.get_logger().error("robot state does not name every joint of the model", throttle_duration_sec=5.0)
                    return None
                self.state_names = names
            if len(msg.base_pose) != 7 or len(msg.base_twist) != 6 or not (
                    len(msg.joint_position) == len(msg.joint_velocity) == len(names)):
                self.get_logger().error("robot state with arrays of the wrong size: no command", throttle_duration_sec=1.0)
                return None
            sec, nanosec = msg.header.stamp.sec, msg.header.stamp.nanosec
            q, v = np.empty(nq), np.empty(nv)
            q[0:7], q[7:] = msg.base_pose, np.asarray(msg.joint_position)[self.index]
            v[0:6], v[6:] = msg.base_twist, np.asarray(msg.joint_velocity)[self.index]
        if not np.isfinite(q.sum() + v.sum()):  # one NaN or inf anywhere makes the sum non-finite
            self.get_logger().error("state with NaN: no command", throttle_duration_sec=1.0)
            return None
        return MeasuredState(sec, nanosec, sec + 1e-9 * nanosec, q, v)

    def on_state(self, data: bytes) -> None:
        state = self._parse_state(data)
        if state is None:
            return
        if state.t < self.last_state_t:
            self.get_logger().error(f"ignored a stale robot state (t = {state.t:.3f} s after t = {self.last_state_t:.3f} s)",
                                    throttle_duration_sec=1.0)
            return
        if self.waiting_states:
            self.waiting_states.append(state)  # held behind the ones waiting for the planner
            return
        self.tick(state)

    def tick(self, state: MeasuredState) -> None:
        t = state.t
        if not self._planner_ready():
            return
        self.q, self.v = state.q, state.v
        self.last_state_t = max(self.last_state_t, t)
        t0, c0 = time.perf_counter(), time.thread_time()
        wbc = self.wbc
        soles, com = wbc.update_state(self.q, self.v)  # one pass of kinematics for both
        ref = self._reference(t, soles, com)
        if ref is None:
            self.waiting_states.append(state)  # synchronized: the simulator waits for us, we for the planner
            return
        try:
            out = wbc.compute(self.q, self.v, ref, state_updated=True)
        except QpInfeasible as exc:
            self.get_logger().error(f"t = {t:.3f} s: {exc}; repeating the last torques", throttle_duration_sec=1.0)
            tau, dv = self.last_tau, np.zeros(wbc.nv)
            out = None
        else:
            tau, dv = out.tau, out.dv
            self.last_tau = tau
        t1 = time.perf_counter()
        self._command(state, tau, dv)
        compute_s = time.perf_counter() - t0  # the whole tick, state in to command out
        self.cpu_s += time.thread_time() - c0
        self.compute_s += compute_s
        self.publish_s += compute_s - (t1 - t0)
        self.ticks += 1
        # the measured CoM (the QP's model), whether or not the QP solved: a fallen robot's QP may not
        com_error_m = math.dist(com, ref.com_pos_w)
        fell = com_error_m > self.fall_com_error_m
        if out is not None and (fell or t - self.last_tracking_t >= self.tracking_period_s - 1e-9):
            self.last_tracking_t = t
            self._publish_tracking(Time(sec=state.sec, nanosec=state.nanosec), ref, out, compute_s)
        if out is None and not fell:
            return
        if out is None:  # the fall's tracking sample from the measured state (the bag shows it)
            out = ControlOutput(tau, dv, {}, com, wbc.centroidal_state(self.q, self.v)[6:9],
                                {f: p for f, (p, _) in soles.items()}, "NOT_SOLVED")
            self._publish_tracking(Time(sec=state.sec, nanosec=state.nanosec), ref, out, compute_s)
        if fell:
            self.get_logger().error(f"t = {t:.3f} s: the robot fell (CoM {com_error_m:.2f} m "
                                    f"from its reference); stopping")
            # the run's verdict is read from the bag: the fall's sample must reach the recorder
            # before this node stops (without the wait a summary once said "robot fell: no")
            if not self.pub_track.wait_for_all_acked(Duration(seconds=FALL_ACK_TIMEOUT_S)):
                self.get_logger().warning(f"the fall's tracking sample was not acknowledged within "
                                          f"{FALL_ACK_TIMEOUT_S} s")
            raise SystemExit(0)
        self._check_done(t)

    def _reference(self, t: float, soles: dict, com: np.ndarray):
        """The schedule's reference at t; announces the step boundaries it passed."""
        if self.next_terrain is not None and self._stands_at_start(self.next_terrain, soles):
            self.get_logger().info(f"episode {self.episodes_done + 1} of {self.episodes}: terrain {self.next_terrain.name}")
            self._start_episode(self.next_terrain)
        if self.schedule is None:
            return standing_reference(com, soles, self.wbc.weight_n)  # stand only
        ref = self.schedule.reference(t, soles, com)
        if self.schedule.events:
            x = self.wbc.centroidal_state(self.q, self.v)
            for ev in self.schedule.events:
                step = StepStart(t, ev.mode, ev.executed_cycle, ev.plan_cycle, ev.swing_foot, ev.deadline_s, x,
                                 {f: p for f, (p, _) in soles.items()}, {f: r for f, (_, r) in soles.items()},
                                 ev.surface_ids, ev.reason)
                self.pub_step.publish(conv.step_start_to_msg(step))
                line = (f"t = {t:.3f} s: {STEP_MODE_NAMES[ev.mode]}"
                        + (f" cycle {ev.executed_cycle}" if ev.executed_cycle >= 0 else "")
                        + (f"; planning cycle {ev.plan_cycle} by {ev.deadline_s:.3f} s" if ev.plan_cycle >= 0 else "")
                        + (f": {ev.reason}" if ev.reason else ""))
                if ev.reason:
                    self.get_logger().warning(line)
                else:
                    self.get_logger().info(line)
            self.schedule.events.clear()
        return ref

    def _command(self, state: MeasuredState, tau: np.ndarray, dv: np.ndarray) -> None:
        # PD targets where this state's acceleration leads by the end of the period the command is for
        position, velocity = self.wbc.joint_targets(self.q, self.v, dv, (1 + self.latency_periods) * self.period_s)
        arrays = dict(zip(self.cmd_layout.fields, (tau, position, velocity)))
        stamp_ns = state.sec * 1_000_000_000 + state.nanosec
        # the first state also gets the commands for the periods before the latency is filled
        first = self.latency_periods if self.ticks == 0 else 0
        for ahead in range(self.latency_periods - first, self.latency_periods + 1):
            sec, nanosec = divmod(stamp_ns + ahead * self.period_ns, 1_000_000_000)
            self.pub_cmd.publish(self.cmd_layout.encode(sec, nanosec, arrays))

    def _publish_tracking(self, stamp, ref, out, compute_s: float) -> None:
        msg = self.tracking_msg  # reused: building a message costs more than filling it
        msg.header.stamp = stamp
        msg.cycle = int(ref.cycle)
        cur = self.schedule.current if self.schedule is not None else None
        msg.swing_foot = int(cur.swing_foot) if cur is not None else 0
        msg.left_in_contact, msg.right_in_contact = bool(ref.feet[0].in_contact), bool(ref.feet[1].in_contact)
        for field, value in (("com_pos_w", out.com_w), ("com_ref_w", ref.com_pos_w),
                             ("com_pos_err_w", out.com_w - ref.com_pos_w), ("ang_mom_err_w", out.ang_mom_w - ref.ang_mom_w),
                             ("left_foot_pos_w", out.sole_pos_w[0]), ("right_foot_pos_w", out.sole_pos_w[1]),
                             ("left_foot_err_w", out.sole_pos_w[0] - ref.feet[0].pos_w),
                             ("right_foot_err_w", out.sole_pos_w[1] - ref.feet[1].pos_w)):
            vec = getattr(msg, field)
            vec.x, vec.y, vec.z = value.tolist()
        msg.qp_time_s = float(compute_s)
        msg.qp_status = out.qp_status
        self.pub_track.publish(msg)

    def _check_done(self, t: float) -> None:
        sched = self.schedule
        if sched is None or not sched.done:
            return
        if self.done_since is None:
            self.done_since = t
            errors = ", ".join(f"{1000 * s.landing_error_m:.1f}" for s in sched.steps)
            line = (f"walked {len(sched.steps)} of {sched.expected_cycles} steps; landing errors [mm]: {errors}; "
                    f"controller {1000 * self.compute_s / max(1, self.ticks):.2f} ms per tick "
                    f"(of which publishing the command {1000 * self.publish_s / max(1, self.ticks):.2f} ms; "
                    f"on a core {1000 * self.cpu_s / max(1, self.ticks):.2f} ms)")
            if sched.failed:
                self.get_logger().error(f"episode FAILED: {sched.failed}; {line}")
            else:
                self.get_logger().info(f"episode done; {line}")
        elif t - self.done_since >= self.final_stand_s:
            self.episodes_done += 1
            if self.episodes_done >= self.episodes:
                self.get_logger().info("done")
                raise SystemExit(0)
            self._announce_episode_done(t)

    def _announce_episode_done(self, t: float) -> None:
        """A STANDING step start with nothing to plan: the episode is over (the terrain node
        publishes the next terrain). The robot stands until the next episode starts."""
        soles = self.wbc.sole_poses(self.q)
        x = self.wbc.centroidal_state(self.q, self.v)
        surfaces, _ = cycle_start_surfaces(self.schedule.terrain, len(self.schedule.steps))
        step = StepStart(t, STANDING, -1, -1, 0, t, x, {f: p for f, (p, _) in soles.items()},
                         {f: r for f, (_, r) in soles.items()}, surfaces, EPISODE_DONE)
        self.pub_step.publish(conv.step_start_to_msg(step))
        self.get_logger().info(f"t = {t:.3f} s: episode {self.episodes_done} of {self.episodes} done; standing")
        self.schedule = None

    @staticmethod
    def _stands_at_start(terrain, soles: dict) -> bool:
        """The measured soles are on the terrain's start footholds (within 2 cm)."""
        feet, _ = initial_feet(terrain)
        return all(np.linalg.norm(soles[f][0] - feet[f]) < 0.02 for f in (LEFT, RIGHT))


def main(args: list[str] | None = None) -> None:
    sys.exit(run_node(Controller, args, lean=True))
