"""The controller node (``lgrhp-controller``): a thin rclpy shell around the inverse-dynamics QP.

Subscribes ``/lgrhp/robot_state`` (the simulator's state, lgrhp_msgs/RobotState),
``/lgrhp/plan`` (centroidal plans, queued by cycle), ``/lgrhp/cycle_report`` (a FAILED cycle
means no more plans) and the latched ``/lgrhp/terrain`` (swings clear the ground under their
path). For every state it publishes ``/lgrhp/joint_command`` stamped ``command_latency_periods``
control periods after the state's time (torques + the joint PD of the controller), and every
``tracking_error_period_s`` a ``/lgrhp/tracking_error``. A plan with NaN or mismatched sizes
is logged and ignored (the plans already queued are kept).

Parameters: ``mode`` ('synchronized' | 'realtime': see lgrhp_controller.tracking),
``expected_cycles`` (0: unknown; else the node exits 0 once that many steps are walked and
the robot stood ``final_stand_s`` more), ``settle_s`` (0.5: stand this long before the first
step), ``tracking_error_period_s`` (0.01), ``command_latency_periods`` (the config's: the command
answering the state at t is for t + this many control periods, so that in synchronized mode
the controller computes while the simulator steps), ``fall_com_error_m`` (0.2: a CoM this far from the
plan means the robot fell; the node logs it and exits 0, ending a graph run).
"""
from __future__ import annotations

import time

import numpy as np

TOPIC_ROBOT_STATE = "/lgrhp/robot_state"
TOPIC_PLAN = "/lgrhp/plan"
TOPIC_REPORT = "/lgrhp/cycle_report"
TOPIC_COMMAND = "/lgrhp/joint_command"
TOPIC_TRACKING = "/lgrhp/tracking_error"
TOPIC_TERRAIN = "/lgrhp/terrain"


def make_controller():
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rclpy.event_handler import PublisherEventCallbacks
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    from lgrhp_core import ros_conversions as conv
    from lgrhp_core.cycle import FAILED
    from lgrhp_controller.tracking import PlanSchedule
    from lgrhp_controller.tsid import QpInfeasible, WholeBodyController
    from lgrhp_core.terrain import TerrainError
    from lgrhp_msgs.msg import CentroidalPlan, CycleReport, JointCommand, RobotState, Terrain as TerrainMsg, TrackingError

    class Controller(Node):
        def __init__(self) -> None:
            # no parameter services: the lean executor spins it (500 state messages per second)
            super().__init__("controller", start_parameter_services=False, parameter_overrides=[
                Parameter("start_type_description_service", value=False)])
            self.mode = self.declare_parameter("mode", "synchronized").value
            if self.mode not in ("synchronized", "realtime"):
                self.get_logger().error(f"unknown mode {self.mode!r} (expected 'synchronized' or 'realtime')")
                raise SystemExit(2)
            self.expected_cycles = int(self.declare_parameter("expected_cycles", 0).value)
            self.final_stand_s = float(self.declare_parameter("final_stand_s", 1.0).value)
            settle_s = float(self.declare_parameter("settle_s", 0.5).value)
            self.tracking_period_s = float(self.declare_parameter("tracking_error_period_s", 0.01).value)
            self.wbc = WholeBodyController()
            cfg = self.wbc.cfg
            foot = self.wbc.talos.foot
            self.schedule = PlanSchedule(self.wbc.weight_n, self.wbc.talos.foot.sole_to_box_bottom_m,
                                         float(cfg["force_ramp_s"]), float(cfg["swing_clearance_m"]), settle_s,
                                         float(cfg["landing_depth_m"]), synchronized=self.mode == "synchronized",
                                         foot_half_size_m=(foot.length_m / 2, foot.width_m / 2))
            self.names = self.wbc.joint_names
            self.index = None  # RobotState joint order -> Pinocchio order (None: not checked yet)
            self.state_names = None
            self.q = np.zeros(self.wbc.model.nq)
            self.v = np.zeros(self.wbc.nv)
            self.last_tracking_t = -1e9
            self.done_since = None
            self.compute_s, self.ticks = 0.0, 0
            self.fallen_logged = False
            self.fall_com_error_m = float(self.declare_parameter("fall_com_error_m", 0.2).value)
            self.waiting_states = []  # synchronized: states held at a step boundary until the next plan
            # commands are for the state's time plus this many control periods: the controller
            # computes while the synchronized simulator steps (the two run in parallel)
            self.latency_periods = int(self.declare_parameter(
                "command_latency_periods", int(self.wbc.cfg["command_latency_periods"])).value)
            self.period_s = float(self.wbc.cfg["control_period_s"])
            self.period_ns = int(round(self.period_s * 1e9))
            self.last_tau = np.zeros(self.wbc.na)
            qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
            quiet = PublisherEventCallbacks(use_default_callbacks=False)
            self.pub_cmd = self.create_publisher(JointCommand, TOPIC_COMMAND, qos, event_callbacks=quiet)
            self.pub_track = self.create_publisher(TrackingError, TOPIC_TRACKING, qos, event_callbacks=quiet)
            self.create_subscription(RobotState, TOPIC_ROBOT_STATE, self.tick, qos)
            self.create_subscription(CentroidalPlan, TOPIC_PLAN, self.on_plan, 10)
            self.create_subscription(CycleReport, TOPIC_REPORT, self.on_report, 10)
            latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
            self.create_subscription(TerrainMsg, TOPIC_TERRAIN, self.on_terrain, latched)
            self.cmd = JointCommand()
            self.cmd.name = list(self.names)
            self.cmd.kp = self.wbc.joint_kp.tolist()
            self.cmd.kd = self.wbc.joint_kd.tolist()
            self.get_logger().info(f"ready ({self.mode}; {len(self.names)} joints); waiting for the simulator")
            self._conv, self._failed = conv, FAILED
            self._qp_error = QpInfeasible
            self.tracking_msg = TrackingError()
            self.tracking_msg.header.frame_id = "world"

        # -- plans -------------------------------------------------------------------------
        def on_terrain(self, msg) -> None:
            try:
                self.schedule.terrain = self._conv.terrain_from_msg(msg)
            except TerrainError as exc:
                self.get_logger().error(f"invalid terrain '{msg.name}': {exc}; swings clear only their footholds")

        def on_plan(self, msg) -> None:
            try:
                plan = self._conv.plan_from_msg(msg)
            except self._conv.PlanMessageError as exc:
                self.get_logger().error(f"rejected the plan of cycle {msg.cycle}: {exc}; the previous plans are kept")
                return
            self.schedule.add_plan(plan, int(msg.cycle))
            self._release_waiting()  # the synchronized simulator waits for this plan

        def on_report(self, msg) -> None:
            if msg.status == self._failed:
                self.get_logger().warning(f"cycle {msg.cycle} FAILED in the planner: walking stops after the queued steps")
                self.schedule.no_more_plans = True
            if self.expected_cycles and msg.cycle + 1 >= self.expected_cycles:
                self.schedule.no_more_plans = True
            if self.schedule.no_more_plans:
                self._release_waiting()  # stop waiting: stand

        def _release_waiting(self) -> None:
            """Answer the states held at a step boundary, in order (with a command latency the
            simulator sends one more state after the one it waits on)."""
            states, self.waiting_states = self.waiting_states, []
            for i, state in enumerate(states):
                self.tick(state)
                if self.waiting_states:  # still no plan: keep this one and the later ones
                    self.waiting_states += states[i + 1:]
                    return

        # -- state -> command --------------------------------------------------------------
        def _read_state(self, msg) -> bool:
            names = msg.joint_names
            if names != self.state_names:
                try:
                    self.index = np.array([list(names).index(n) for n in self.names])
                except ValueError:
                    self.get_logger().error("robot state does not name every joint of the model", throttle_duration_sec=5.0)
                    return False
                self.state_names = names
            if len(msg.base_pose) != 7 or len(msg.base_twist) != 6 or not (
                    len(msg.joint_position) == len(msg.joint_velocity) == len(names)):
                self.get_logger().error("robot state with arrays of the wrong size: no command", throttle_duration_sec=1.0)
                return False
            self.q[0:7] = msg.base_pose  # Pinocchio: position, quaternion xyzw
            self.q[7:] = np.asarray(msg.joint_position)[self.index]
            self.v[0:6] = msg.base_twist  # base frame, as Pinocchio's free flyer
            self.v[6:] = np.asarray(msg.joint_velocity)[self.index]
            if not np.isfinite(self.q.sum() + self.v.sum()):  # one NaN or inf anywhere makes the sum non-finite
                self.get_logger().error("state with NaN: no command", throttle_duration_sec=1.0)
                return False
            return True

        def tick(self, state) -> None:
            if not self._read_state(state):
                return
            t = self._conv.stamp_to_s(state.header.stamp)
            t0 = time.perf_counter()
            wbc = self.wbc
            soles, com = wbc.update_state(self.q, self.v)  # one pass of kinematics for both
            ref = self.schedule.reference(t, soles, com)
            if ref is None:
                self.waiting_states.append(state)  # synchronized: the simulator waits for us, we for the plan
                return
            try:
                out = wbc.compute(self.q, self.v, ref, state_updated=True)
            except self._qp_error as exc:
                self.get_logger().error(f"t = {t:.3f} s: {exc}; repeating the last torques", throttle_duration_sec=1.0)
                tau, dv = self.last_tau, np.zeros(wbc.nv)
                out = None
            else:
                tau, dv = out.tau, out.dv
                self.last_tau = tau
                if np.linalg.norm(out.com_w - ref.com_pos_w) > self.fall_com_error_m and not self.fallen_logged:
                    self.fallen_logged = True
                    self.get_logger().error(f"t = {t:.3f} s: the robot fell (CoM {np.linalg.norm(out.com_w - ref.com_pos_w):.2f} m "
                                            f"from the plan); stopping")
                    raise SystemExit(0)
            cmd = self.cmd
            cmd.effort_ff = tau.tolist()
            # PD targets where this state's acceleration leads by the end of the period the command is for
            position, velocity = wbc.joint_targets(self.q, self.v, dv, (1 + self.latency_periods) * self.period_s)
            cmd.position, cmd.velocity = position.tolist(), velocity.tolist()
            stamp_ns = state.header.stamp.sec * 1_000_000_000 + state.header.stamp.nanosec
            # the first state also gets the commands for the periods before the latency is filled
            first = self.latency_periods if self.ticks == 0 else 0
            for ahead in range(self.latency_periods - first, self.latency_periods + 1):
                cmd_ns = stamp_ns + ahead * self.period_ns
                cmd.header.stamp.sec, cmd.header.stamp.nanosec = divmod(cmd_ns, 1_000_000_000)
                self.pub_cmd.publish(cmd)
            compute_s = time.perf_counter() - t0
            self.compute_s += compute_s
            self.ticks += 1
            if out is not None and t - self.last_tracking_t >= self.tracking_period_s - 1e-9:
                self.last_tracking_t = t
                self._publish_tracking(state.header.stamp, ref, out, compute_s)
            self._check_done(t)

        def _publish_tracking(self, stamp, ref, out, compute_s: float) -> None:
            msg = self.tracking_msg  # reused: building a message costs more than filling it
            msg.header.stamp = stamp
            msg.cycle = int(ref.cycle)
            cur = self.schedule.current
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
            if not self.expected_cycles or len(self.schedule.steps) < self.expected_cycles and not self.schedule.done:
                return
            if self.schedule.current is not None:
                return
            if self.done_since is None:
                self.done_since = t
                steps = self.schedule.steps
                errors = ", ".join(f"{1000 * s.landing_error_m:.1f}" for s in steps)
                self.get_logger().info(f"walked {len(steps)} steps; landing errors [mm]: {errors}; "
                                       f"controller {1000 * self.compute_s / max(1, self.ticks):.2f} ms per tick")
            elif t - self.done_since >= self.final_stand_s:
                self.get_logger().info("done")
                raise SystemExit(0)

    return Controller()


def main() -> None:
    import sys

    from lgrhp_core.ros_runtime import run_node

    sys.exit(run_node(make_controller, lean=True))
