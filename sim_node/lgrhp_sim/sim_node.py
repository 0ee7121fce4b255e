"""The MuJoCo Talos simulator node (``lgrhp-sim``): a thin rclpy shell around TalosSim.

Terrain: the ``terrain_file`` parameter if set, else the first message of the latched
``/lgrhp/terrain`` topic.

Publishes, stamped with the simulated time t, ``/lgrhp/robot_state`` every control period and
the others every ``auxiliary_period_s``:

- ``/lgrhp/robot_state`` (lgrhp_msgs/RobotState): joint names, positions, velocities and applied
  torques in Pinocchio's order, the base pose (position, quaternion xyzw) in the world and its
  twist in the base frame: the controller's input, one message per control period;
- ``/clock`` (rosgraph_msgs/Clock): t;
- ``/lgrhp/joint_states`` (sensor_msgs/JointState): joint names in Pinocchio's order, position
  [rad], velocity [rad/s], effort = the torque applied over the last control period [N m]
  (after clipping to the effort limits);
- ``/lgrhp/base_state`` (nav_msgs/Odometry): frame_id ``world``, child_frame_id the base link;
  pose = the base in the world; twist = the base's linear and angular velocity expressed in the
  BASE frame (the child frame, as Odometry defines it, and Pinocchio's free-flyer velocity);
- ``/lgrhp/foot_wrenches/left`` and ``/right`` (geometry_msgs/WrenchStamped): the contact
  wrench on the foot in the sole frame it is expressed in (frame_id ``left_sole_link`` /
  ``right_sole_link``, the config's ``robot.sole_frames``): force and torque about the sole
  frame's origin, in its axes (z along the sole's normal);
- ``/lgrhp/sim/real_time_factor`` (std_msgs/Float64): simulated / wall time over the last
  ``rtf_log_period_s`` (also logged, and over the whole run at exit).

Subscribes ``/lgrhp/joint_command`` (lgrhp_msgs/JointCommand): every actuated joint once, by
name; header.stamp = the simulated time the command is for. A malformed command (unknown,
missing or repeated joint name, arrays of another length, NaN, negative gain) is logged and
ignored; the previous command stays.

Parameters:

- ``mode``: ``synchronized`` (default; deterministic: after publishing the state at t the
  simulator steps only once the command stamped t has arrived; older commands are dropped)
  or ``realtime`` (paced to the wall clock, always using the latest command). A synchronized
  command stamped for a later tick is held until the simulation reaches that tick (a controller
  with a command latency sends one period ahead, so that it computes while the simulator
  steps). In both modes the simulation starts with the first command; until then the start
  state is republished every ``republish_period_s`` (so late subscribers get it too).
- ``control_period_s`` (0.002): the state is published, and commands are taken, every period
  (a whole number of ``sim.timestep_s`` steps).
- ``duration_s`` (0 = forever): the node exits (code 0) after this much simulated time.
- ``terrain_file`` (''), ``rtf_log_period_s`` (5.0), ``republish_period_s`` (0.5),
  ``wait_for_recorder_s`` (0: do not wait; else the start state is first published once a
  node named ``recorder`` subscribes to every topic of the simulator, or after this long),
  ``auxiliary_period_s`` (0.02: ``/clock``, joint states, base state and foot wrenches are
  published at this period, ``/lgrhp/robot_state`` every control period).
"""
from __future__ import annotations

import array
import collections
import gc
import sys
import time

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from lgrhp_core import LEFT, RIGHT
from lgrhp_core.config import load_config
from lgrhp_core.terrain import Terrain, TerrainError
from lgrhp_msgs.msg import JointCommand, RobotState
from lgrhp_msgs.msg import Terrain as TerrainMsg
from lgrhp_ros import topics, wire
from lgrhp_ros.conversions import stamp_to_s, terrain_from_msg
from lgrhp_ros.executor import lean_node_options
from lgrhp_ros.runtime import RECORDER_NODE, declare_parameters, run_node, subscriber_names
from lgrhp_sim.mujoco_model import sim_config

MODES = ("synchronized", "realtime")


class CommandError(ValueError):
    """A JointCommand that cannot be applied; the message says why."""


class CommandMapper:
    """Maps JointCommand fields (by name) onto arrays in the simulator's joint order."""

    FIELDS = wire.COMMAND_FIELDS

    def __init__(self, joint_names: list[str]) -> None:
        self.joint_names = list(joint_names)
        self.index = {n: i for i, n in enumerate(self.joint_names)}
        self._names: list[str] | None = None
        self._perm: np.ndarray | None = None

    def from_bytes(self, data, layout: wire.FixedLayout) -> tuple[float, tuple[np.ndarray, ...]]:
        """(stamp [s], (effort_ff, position, velocity, kp, kd)) of a command's CDR bytes; raises
        CommandError."""
        decoded = layout.decode(data)
        if decoded is None:  # other names, order or sizes: the message, by name
            from rclpy.serialization import deserialize_message

            try:
                msg = deserialize_message(bytes(data), JointCommand)
            except Exception as exc:  # noqa: BLE001 - bytes from a raw publisher: not a JointCommand
                raise CommandError(f"not a JointCommand ({exc})") from None
            return stamp_to_s(msg.header.stamp), self.arrays(msg)
        sec, nanosec, arrays = decoded
        values = np.array([arrays[f] for f in self.FIELDS])
        self._check(values)
        return sec + 1e-9 * nanosec, tuple(values)

    def arrays(self, msg) -> tuple[np.ndarray, ...]:
        """(effort_ff, position, velocity, kp, kd), each (nj,) in joint order; raises CommandError."""
        names = list(msg.name)
        if names != self._names:
            # a new name order: check and cache its permutation (controllers keep one order)
            unknown = [n for n in names if n not in self.index]
            if unknown:
                raise CommandError(f"unknown joint name(s) {unknown}")
            if len(set(names)) != len(names):
                raise CommandError("a joint name appears twice")
            missing = [n for n in self.joint_names if n not in set(names)]
            if missing:
                raise CommandError(f"joint(s) {missing} have no command")
            self._names, self._perm = names, np.array([self.index[n] for n in names], dtype=int)
            if np.array_equal(self._perm, np.arange(len(names))):
                self._perm = slice(None)  # the simulator's own order (the controller's): no gather
        n = len(names)
        values = np.empty((len(self.FIELDS), n))
        for k, field in enumerate(self.FIELDS):
            column = getattr(msg, field)
            if len(column) != n:
                raise CommandError(f"{field} has {len(column)} values for {n} joint names")
            values[k, self._perm] = column       # (float64 arrays: one buffer copy each)
        self._check(values)
        return tuple(values)

    def _check(self, values: np.ndarray) -> None:
        """Raises CommandError unless the (5, nj) command is finite with gains >= 0."""
        if not np.all(np.isfinite(values)):
            bad = [f for f, row in zip(self.FIELDS, values) if not np.all(np.isfinite(row))]
            raise CommandError(f"{', '.join(bad)} hold(s) NaN or infinite values")
        if np.any(values[3:] < 0):
            raise CommandError("kp and kd must be >= 0")


class SimNode(Node):
    def __init__(self) -> None:
        # no parameter / type-description services: every waitable of the node costs the
        # executor time on each of the 500 commands per second
        super().__init__("sim", **lean_node_options())
        p = declare_parameters(self, extra={"control_period_s": float(load_config()["controller"]["control_period_s"])})
        self.control_period_s = float(p["control_period_s"])
        self.mode, self.duration_s, terrain_file = p["mode"], float(p["duration_s"]), p["terrain_file"]
        self.rtf_log_period_s, self.auxiliary_period_s = float(p["rtf_log_period_s"]), float(p["auxiliary_period_s"])
        self.next_auxiliary_s = -1.0
        republish_period_s = float(p["republish_period_s"])
        if self.mode not in MODES:
            self.get_logger().error(f"unknown mode {self.mode!r}; expected one of {', '.join(MODES)}")
            raise SystemExit(2)
        dt = float(sim_config()["timestep_s"])
        self.steps_per_period = int(round(self.control_period_s / dt))
        if self.steps_per_period < 1 or abs(self.steps_per_period * dt - self.control_period_s) > 1e-9:
            self.get_logger().error(f"control_period_s {self.control_period_s} is not a whole number of "
                                    f"simulation steps of {dt} s")
            raise SystemExit(2)
        self.sim = None
        self.terrain_name = None
        self.mapper = None
        self.started = False          # first command received
        self.fall_logged = False
        self.malformed = 0
        self.stale = 0
        self.ahead = collections.deque()  # synchronized: (stamp, command) for later ticks, in order
        reliable = topics.stream_qos()

        def publisher(msg_type, topic):
            # without the default QoS-event handlers: they are waitables the executor polls on
            # every command (the command subscription keeps its incompatible-QoS warnings)
            return self.create_publisher(msg_type, topic, reliable,
                                         event_callbacks=PublisherEventCallbacks(use_default_callbacks=False))

        self.pub_state = publisher(RobotState, topics.ROBOT_STATE)
        self.pub_clock = publisher(Clock, topics.CLOCK)
        self.pub_joints = publisher(JointState, topics.JOINT_STATES)
        self.pub_base = publisher(Odometry, topics.BASE_STATE)
        self.pub_wrench = {f: publisher(WrenchStamped, t) for f, t in topics.FOOT_WRENCHES.items()}
        self.pub_rtf = publisher(Float64, topics.REAL_TIME_FACTOR)
        # raw: a command in the simulator's joint order is read off its bytes (lgrhp_ros.wire)
        self.create_subscription(JointCommand, topics.JOINT_COMMAND, self.on_command, reliable, raw=True)
        self._msgs = {"clock": Clock(), "joints": JointState(), "base": Odometry(),
                      "wrench": {LEFT: WrenchStamped(), RIGHT: WrenchStamped()}}
        self._time_msg = Time
        self._feet = (LEFT, RIGHT)
        self.republish_timer = self.create_timer(republish_period_s, self.republish_until_started)
        # the first state (which starts the controller, hence the run) waits for the recorder
        self.wait_for_recorder_s = float(p["wait_for_recorder_s"])
        self.announced = False
        self.wait_timer = self.create_timer(0.05, self.announce_when_recorded) if self.wait_for_recorder_s > 0 else None
        if terrain_file:
            try:
                self.build(Terrain.load(terrain_file))
            except (TerrainError, ValueError) as exc:
                self.get_logger().error(f"invalid terrain: {exc}")
                raise SystemExit(2) from None
        else:
            self.create_subscription(TerrainMsg, topics.TERRAIN, self.on_terrain, topics.latched_qos())
            self.get_logger().info(f"waiting for the terrain on {topics.TERRAIN}")
        self.realtime_timer = None
        self.push_force_n = [float(f) for f in p["push_force_n"]]
        self.push_start_s, self.push_duration_s = float(p["push_start_s"]), float(p["push_duration_s"])
        self.pushing = False
        if len(self.push_force_n) != 3 or not np.all(np.isfinite(self.push_force_n)):
            self.get_logger().error(f"push_force_n must be 3 finite numbers, got {self.push_force_n}")
            raise SystemExit(2)

    # --- set-up ------------------------------------------------------------------------
    def on_terrain(self, msg) -> None:
        if self.sim is not None and msg.name == self.terrain_name:
            return
        try:
            terrain = terrain_from_msg(msg)
        except TerrainError as exc:
            self.get_logger().error(f"invalid terrain message: {exc}; waiting for a valid one")
            return
        if self.sim is None:
            self.build(terrain)
            return
        # a new episode: the world is rebuilt with the robot on its start footholds, and the
        # clock goes on (simulated time never runs backwards in one graph)
        t = self.sim.time_s
        # the old world's MuJoCo model and data sit in reference cycles: collected now, or the
        # simulator grows by ~3 MB per episode (25 rebuilds: 158 -> 216 MB without, 183 MB with)
        self.sim = None
        gc.collect()
        self.build(terrain)
        self.sim.data.time = t
        self.fall_logged = False
        self.get_logger().info(f"new episode at t = {t:.3f} s: terrain {terrain.name}")
        if self.started:
            self.publish_state()  # the synchronized loop goes on from the new world's state

    def build(self, terrain) -> None:
        from lgrhp_sim.simulator import TalosSim

        t0 = time.perf_counter()
        self.sim = TalosSim(terrain)
        self.terrain_name = terrain.name
        self.mapper = CommandMapper(self.sim.joint_names)
        # a command naming the joints in the simulator's order (the controller's) is read off its bytes
        self.command_layout = wire.joint_command_layout(self.sim.joint_names)
        base_link = self.sim.model.body(1).name
        js = self._msgs["joints"]
        js.name = list(self.sim.joint_names)
        self.state_layout = wire.robot_state_layout(self.sim.joint_names)  # every state is published as its bytes
        base = self._msgs["base"]
        base.header.frame_id, base.child_frame_id = "world", base_link
        sole_frames = load_config()["robot"]["sole_frames"]
        for foot, w in self._msgs["wrench"].items():
            w.header.frame_id = sole_frames["left" if foot == LEFT else "right"]
        self.get_logger().info(
            f"MuJoCo Talos on terrain {terrain.name or '(unnamed)'} ({len(terrain.surfaces)} surfaces) "
            f"built in {time.perf_counter() - t0:.2f} s; mode {self.mode}, control period "
            f"{self.control_period_s * 1e3:.1f} ms ({self.steps_per_period} steps); waiting for the first command")
        self.built_at = time.monotonic()
        self.announce_when_recorded()

    def recorder_listens(self) -> bool:
        """A node named 'recorder' subscribes to every topic the simulator publishes, and to the commands."""
        names = [pub.topic_name for pub in (self.pub_state, self.pub_joints, self.pub_base, self.pub_clock,
                                            *self.pub_wrench.values())] + [topics.JOINT_COMMAND]
        return all(RECORDER_NODE in subscriber_names(self, t) for t in names)

    def announce_when_recorded(self) -> None:
        """Publish the start state once the recorder listens (or wait_for_recorder_s passed):
        DDS discovery can take seconds, and the run must be recorded from its first tick."""
        if self.sim is None or self.announced:
            return
        if self.wait_for_recorder_s > 0 and not self.recorder_listens():
            if time.monotonic() - self.built_at < self.wait_for_recorder_s:
                return
            self.get_logger().warning(f"no recorder on the state topics after {self.wait_for_recorder_s:.1f} s: starting anyway")
        self.announced = True
        if self.wait_timer is not None:
            self.wait_timer.cancel()
        self.publish_state()

    # --- state out ---------------------------------------------------------------------
    def publish_state(self) -> None:
        sim, msgs = self.sim, self._msgs
        t = sim.time_s
        sec = int(t)
        stamp = self._time_msg(sec=sec, nanosec=int(round((t - sec) * 1e9)))
        if stamp.nanosec >= 1_000_000_000:
            stamp = self._time_msg(sec=sec + 1, nanosec=stamp.nanosec - 1_000_000_000)
        q, v = sim.state()
        torques = sim.applied_torques()
        self.pub_state.publish(self.state_layout.encode(stamp.sec, stamp.nanosec, dict(zip(
            wire.STATE_FIELDS, (q[7:], v[6:], torques, q[:7], v[:6])))))
        # the controller takes robot_state only; the standard messages follow at
        # auxiliary_period_s (every control period they would cost the loop ~0.3 ms)
        if t < self.next_auxiliary_s - 1e-9:
            return
        self.next_auxiliary_s = t + self.auxiliary_period_s
        js = msgs["joints"]
        js.header.stamp = stamp
        # array('d') is taken as is by the message setters (no per-element checks)
        js.position, js.velocity, js.effort = (array.array("d", x.tobytes()) for x in (q[7:], v[6:], torques))
        self.pub_joints.publish(js)
        base = msgs["base"]
        base.header.stamp = stamp
        p, o = base.pose.pose.position, base.pose.pose.orientation
        p.x, p.y, p.z = float(q[0]), float(q[1]), float(q[2])
        o.x, o.y, o.z, o.w = float(q[3]), float(q[4]), float(q[5]), float(q[6])
        lin, ang = base.twist.twist.linear, base.twist.twist.angular
        lin.x, lin.y, lin.z = float(v[0]), float(v[1]), float(v[2])
        ang.x, ang.y, ang.z = float(v[3]), float(v[4]), float(v[5])
        self.pub_base.publish(base)
        msgs["clock"].clock = stamp
        self.pub_clock.publish(msgs["clock"])
        wrenches = sim.foot_wrenches(in_sole_frame=True)
        for foot in self._feet:
            w, ws = wrenches[foot], msgs["wrench"][foot]
            ws.header.stamp = stamp
            f, tq = ws.wrench.force, ws.wrench.torque
            f.x, f.y, f.z = float(w[0]), float(w[1]), float(w[2])
            tq.x, tq.y, tq.z = float(w[3]), float(w[4]), float(w[5])
            self.pub_wrench[foot].publish(ws)

    def republish_until_started(self) -> None:
        if self.sim is not None and self.announced and not self.started:
            self.next_auxiliary_s = -1.0  # every topic, for late subscribers
            self.publish_state()

    # --- commands in ---------------------------------------------------------------------
    def on_command(self, data: bytes) -> None:
        if self.sim is None:
            return
        try:
            stamp_s, command = self.mapper.from_bytes(data, self.command_layout)
        except CommandError as exc:
            self.malformed += 1
            self.get_logger().warning(f"ignored a malformed joint command: {exc}")
            return
        if self.mode == "synchronized":
            # half a step of slack: stamps are rounded to nanoseconds
            slack = 0.5 * self.sim.model.opt.timestep
            if stamp_s < self.sim.time_s - slack:
                self.stale += 1
                return
            # commands for a later tick (a controller with a command latency sends ahead)
            # are held until the simulation gets there; each one due steps one period
            if stamp_s > self.sim.time_s + slack:
                self.ahead.append((stamp_s, command))
            else:
                self.ahead.appendleft((stamp_s, command))  # due now: before any held for later
            while self.ahead and self.ahead[0][0] <= self.sim.time_s + slack:
                stamp_s, command = self.ahead.popleft()
                if stamp_s < self.sim.time_s - slack:
                    self.stale += 1
                    continue
                self.sim.set_command(*command, checked=True)
                self.start_clock()
                self.advance(self.steps_per_period)
        else:
            self.sim.set_command(*command, checked=True)
            if not self.started:
                self.start_clock()
                self.realtime_timer = self.create_timer(self.control_period_s, self.realtime_tick)

    # --- stepping ----------------------------------------------------------------------
    def start_clock(self) -> None:
        if self.started:
            return
        self.started = True
        self.republish_timer.cancel()
        now = time.perf_counter()
        self.wall_start = self.window_wall = now
        self.sim_start = self.window_sim = self.sim.time_s
        self.get_logger().info("first command received: simulating")

    def advance(self, n_steps: int) -> None:
        if self.push_start_s >= 0:
            self._update_push()
        self.sim.step(n_steps)
        self.publish_state()
        if not self.fall_logged and self.sim.fallen():
            self.fall_logged = True
            q, _ = self.sim.state()
            self.get_logger().warning(f"the robot fell at t = {self.sim.time_s:.3f} s (base height {q[2]:.3f} m)")
        now = time.perf_counter()
        if now - self.window_wall >= self.rtf_log_period_s:
            rtf = (self.sim.time_s - self.window_sim) / (now - self.window_wall)
            self.pub_rtf.publish(Float64(data=float(rtf)))
            self.get_logger().info(f"t = {self.sim.time_s:.2f} s, real-time factor {rtf:.2f}")
            self.window_wall, self.window_sim = now, self.sim.time_s
        if self.duration_s > 0 and self.sim.time_s >= self.duration_s - 1e-9:
            self.get_logger().info(f"simulated {self.sim.time_s:.3f} s (duration_s): stopping")
            raise SystemExit(0)

    def _update_push(self) -> None:
        """Hold the push over [push_start_s, push_start_s + push_duration_s) of simulated time."""
        t = self.sim.time_s
        on = self.push_start_s - 1e-9 <= t < self.push_start_s + self.push_duration_s - 1e-9
        if on != self.pushing:
            self.pushing = on
            self.sim.push_base(self.push_force_n if on else [0.0, 0.0, 0.0])
            self.get_logger().info(f"t = {t:.3f} s: push {'of ' + str(self.push_force_n) + ' N on the base' if on else 'ends'}")

    def realtime_tick(self) -> None:
        # steps owed to the wall clock, whole control periods; after a stall (e.g. the
        # machine was busy) at most 10 periods are caught up at once
        lag_s = (time.perf_counter() - self.wall_start) - (self.sim.time_s - self.sim_start)
        periods = int(lag_s / self.control_period_s + 1e-9)
        if periods >= 1:
            self.advance(self.steps_per_period * min(periods, 10))

    def close(self) -> None:
        if self.sim is None:
            return
        if self.started:
            wall = time.perf_counter() - self.wall_start
            sim_s = self.sim.time_s - self.sim_start
            rtf = sim_s / wall if wall > 0 else float("nan")
            text = (f"simulated {sim_s:.3f} s in {wall:.3f} s wall: real-time factor {rtf:.2f}"
                    f" ({self.malformed} malformed, {self.stale} stale commands ignored)")
        else:
            text = "stopped before the first command"
        if self.context.ok():
            self.get_logger().info(text)
        else:   # after SIGINT / SIGTERM the context is gone, and with it the logger's /rosout
            print(f"[sim] {text}", file=sys.stderr, flush=True)


def main(args: list[str] | None = None) -> None:
    sys.exit(run_node(SimNode, args, lean=True))
