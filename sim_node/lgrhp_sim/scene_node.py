"""scene_node (``lgrhp-scene``): the run in 3D, for Foxglove (live, and in the recorded bag).

Every ``1 / rate_hz`` seconds (simulated time) it draws the scene of :mod:`lgrhp_sim.scene`
from what the graph publishes: the terrain (/lgrhp/terrain), the robot posed from the measured
state (/lgrhp/joint_states, /lgrhp/base_state), the plan whose step is executing (/lgrhp/plan:
CoM path, footholds), the measured foot forces (/lgrhp/foot_wrenches/*) and the cycle's status
(/lgrhp/cycle_report), and publishes it

- as ``visualization_msgs/MarkerArray`` on /lgrhp/markers (frame ``world``): the recorder
  keeps it, so a bag opened in Foxglove shows the walk in its 3D panel;
- with ``view_port`` > 0 (``./lgrhp run --view``), also as Foxglove ``SceneUpdate`` messages on
  the channel /lgrhp/scene of a Foxglove WebSocket server on 127.0.0.1:``view_port``
  (foxglove-sdk): open Foxglove, "Open connection", ``ws://127.0.0.1:<port>``.

Parameters (defaults: the configuration's ``nodes.scene``): ``rate_hz``, ``view_port``.
"""
from __future__ import annotations

import sys

import numpy as np
from geometry_msgs.msg import Point, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from lgrhp_core import LEFT, RIGHT
from lgrhp_msgs.msg import CentroidalPlan, CycleReport
from lgrhp_msgs.msg import Terrain as TerrainMsg
from lgrhp_ros import topics
from lgrhp_ros.conversions import PlanMessageError, plan_from_msg, quat_xyzw, report_from_msg, stamp_to_s, terrain_from_msg
from lgrhp_ros.executor import lean_node_options
from lgrhp_ros.runtime import SCENE_NODE, declare_parameters, run_node
from lgrhp_sim import scene

#: the Foxglove channel of the live view
SCENE_CHANNEL = "/lgrhp/scene"
WORLD_FRAME = "world"

_MARKER_TYPES = {"triangles": Marker.TRIANGLE_LIST, "lines": Marker.LINE_LIST, "line_strip": Marker.LINE_STRIP,
                 "spheres": Marker.SPHERE_LIST, "box": Marker.CUBE, "cylinder": Marker.CYLINDER,
                 "arrow": Marker.ARROW, "text": Marker.TEXT_VIEW_FACING}


def to_marker(p: scene.Primitive, marker_id: int, stamp) -> Marker:
    m = Marker()
    m.header.frame_id, m.header.stamp = WORLD_FRAME, stamp
    m.ns, m.id, m.type, m.action = p.name, marker_id, _MARKER_TYPES[p.kind], Marker.ADD
    m.color = ColorRGBA(r=float(p.rgba[0]), g=float(p.rgba[1]), b=float(p.rgba[2]), a=float(p.rgba[3]))
    x, y, z, w = quat_xyzw(p.rotation)
    m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w = x, y, z, w
    m.pose.position.x, m.pose.position.y, m.pose.position.z = (float(v) for v in p.position)
    if p.kind in ("triangles", "box", "cylinder", "arrow"):
        m.scale.x, m.scale.y, m.scale.z = (float(v) for v in (p.size if p.kind != "triangles" else (1.0, 1.0, 1.0)))
    else:  # lines, spheres, text: scale.x is the width / diameter, text uses scale.z
        m.scale.x = m.scale.y = m.scale.z = float(p.size[0])
    m.points = [Point(x=float(a), y=float(b), z=float(c)) for a, b, c in p.points]
    m.text = p.text
    return m


def to_scene_entity(p: scene.Primitive, timestamp):
    """The primitive as a Foxglove SceneEntity (foxglove-sdk's message types)."""
    from foxglove.messages import (
        ArrowPrimitive,
        Color,
        CubePrimitive,
        CylinderPrimitive,
        LinePrimitive,
        LinePrimitiveLineType,
        Point3,
        Pose,
        Quaternion,
        SceneEntity,
        SpherePrimitive,
        TextPrimitive,
        TriangleListPrimitive,
        Vector3,
    )

    color = Color(r=p.rgba[0], g=p.rgba[1], b=p.rgba[2], a=p.rgba[3])
    x, y, z, w = quat_xyzw(p.rotation)
    pose = Pose(position=Vector3(x=float(p.position[0]), y=float(p.position[1]), z=float(p.position[2])),
                orientation=Quaternion(x=x, y=y, z=z, w=w))
    points = [Point3(x=float(a), y=float(b), z=float(c)) for a, b, c in p.points]
    size = Vector3(x=float(p.size[0]), y=float(p.size[1]), z=float(p.size[2]))
    kinds = {}
    if p.kind == "triangles":
        kinds["triangles"] = [TriangleListPrimitive(points=points, color=color)]
    elif p.kind in ("lines", "line_strip"):
        line_type = LinePrimitiveLineType.LineList if p.kind == "lines" else LinePrimitiveLineType.LineStrip
        kinds["lines"] = [LinePrimitive(type=line_type, thickness=float(p.size[0]), scale_invariant=False,
                                        points=points, color=color)]
    elif p.kind == "spheres":
        d = float(p.size[0])
        kinds["spheres"] = [SpherePrimitive(pose=Pose(position=Vector3(x=float(a), y=float(b), z=float(c)),
                                                      orientation=Quaternion(x=0, y=0, z=0, w=1)),
                                            size=Vector3(x=d, y=d, z=d), color=color) for a, b, c in p.points]
    elif p.kind == "box":
        kinds["cubes"] = [CubePrimitive(pose=pose, size=size, color=color)]
    elif p.kind == "cylinder":
        kinds["cylinders"] = [CylinderPrimitive(pose=pose, size=size, bottom_scale=1.0, top_scale=1.0, color=color)]
    elif p.kind == "arrow":
        tail, head = np.asarray(p.points[0]), np.asarray(p.points[1])
        length = float(np.linalg.norm(head - tail))
        ax, ay, az, aw = quat_xyzw(_x_towards(head - tail))
        kinds["arrows"] = [ArrowPrimitive(
            pose=Pose(position=Vector3(x=float(tail[0]), y=float(tail[1]), z=float(tail[2])),
                      orientation=Quaternion(x=ax, y=ay, z=az, w=aw)),
            shaft_length=0.8 * length, shaft_diameter=float(p.size[0]), head_length=0.2 * length,
            head_diameter=float(p.size[1]), color=color)]
    elif p.kind == "text":
        kinds["texts"] = [TextPrimitive(pose=pose, billboard=True, font_size=14.0, scale_invariant=True, color=color,
                                        text=p.text)]
    return SceneEntity(timestamp=timestamp, frame_id=WORLD_FRAME, id=p.name, **kinds)


def _x_towards(direction: np.ndarray) -> np.ndarray:
    """A rotation whose x axis points along ``direction`` (Foxglove arrows point along x)."""
    x = direction / max(np.linalg.norm(direction), 1e-12)
    helper = np.array([0.0, 0.0, 1.0]) if abs(x[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    y = np.cross(helper, x)
    y /= np.linalg.norm(y)
    return np.column_stack([x, y, np.cross(x, y)])


class SceneNode(Node):
    def __init__(self) -> None:
        # no parameter services: the lean executor spins it (its 200 state messages per second
        # through rclpy's executor took CPU the simulator and the controller needed)
        super().__init__(SCENE_NODE, **lean_node_options())
        p = declare_parameters(self)
        self.figure = scene.RobotFigure()
        names = self.figure.model.names
        self._q_index = {names[j]: self.figure.model.joints[j].idx_q for j in range(2, self.figure.model.njoints)}
        self.q = None
        self._base = None
        self.terrain = None
        self._terrain_prims: list = []
        self._terrain_markers: list = []  # the terrain's markers, built once per terrain (it does not move)
        self.plans: list = []            # [(start_time_s, Plan)] by start time
        self.reports: dict = {}
        self.wrenches = {LEFT: np.zeros(6), RIGHT: np.zeros(6)}
        self.published = 0
        latched, cycle = topics.latched_qos(), topics.CYCLE_DEPTH
        self.pub = self.create_publisher(MarkerArray, topics.MARKERS, 10)
        self.create_subscription(TerrainMsg, topics.TERRAIN, self._on_terrain, latched)
        self.create_subscription(JointState, topics.JOINT_STATES, self._on_joints, 10)
        self.create_subscription(Odometry, topics.BASE_STATE, self._on_base, 10)
        self.create_subscription(CentroidalPlan, topics.PLAN, self._on_plan, cycle)
        self.create_subscription(CycleReport, topics.CYCLE_REPORT, self._on_report, cycle)
        for foot, topic in topics.FOOT_WRENCHES.items():
            self.create_subscription(WrenchStamped, topic, lambda msg, f=foot: self._on_wrench(f, msg), 10)
        self.server = self.channel = None
        if int(p["view_port"]) > 0:
            import foxglove
            from foxglove.channels import SceneUpdateChannel

            try:
                self.server = foxglove.start_server(name="lgrhp", host="127.0.0.1", port=int(p["view_port"]))
            except Exception as exc:  # noqa: BLE001 - foxglove raises its own error types
                self.get_logger().error(f"live view: cannot serve on 127.0.0.1:{p['view_port']} ({exc}): the port is "
                                        "in use or not allowed; choose another view_port")
                raise SystemExit(2) from None
            self.channel = SceneUpdateChannel(SCENE_CHANNEL)
            self.get_logger().info(f"live view: Foxglove WebSocket server on ws://127.0.0.1:{self.server.port} "
                                   f"(channel {SCENE_CHANNEL})")
        self.create_timer(1.0 / float(p["rate_hz"]), self.draw)

    # --- inputs -------------------------------------------------------------------------
    def _on_terrain(self, msg) -> None:
        try:
            self.terrain = terrain_from_msg(msg)
        except ValueError as exc:
            self.get_logger().error(f"invalid terrain message, not drawn: {exc}")
            return
        self._terrain_prims = scene.terrain_primitives(self.terrain)
        self._terrain_markers = [to_marker(p, i, self.get_clock().now().to_msg()) for i, p in enumerate(self._terrain_prims)]
        self.plans, self.reports = [], {}

    def _on_joints(self, msg) -> None:
        if self._base is None:
            return
        q = np.concatenate([self._base, self.figure.talos.q_reference[7:]])
        for name, value in zip(msg.name, msg.position):
            i = self._q_index.get(name)
            if i is not None:
                q[i] = value
        if np.all(np.isfinite(q)):
            self.q = q

    def _on_base(self, msg) -> None:
        p, o = msg.pose.pose.position, msg.pose.pose.orientation
        self._base = np.array([p.x, p.y, p.z, o.x, o.y, o.z, o.w])

    def _on_plan(self, msg) -> None:
        try:
            plan = plan_from_msg(msg)
        except PlanMessageError as exc:
            self.get_logger().warning(f"plan not drawn: {exc}")
            return
        self.plans.append((stamp_to_s(msg.start_time), int(msg.cycle), plan))
        self.plans.sort(key=lambda e: e[0])
        del self.plans[:-4]  # the executing one and the next are all that is drawn

    def _on_report(self, msg) -> None:
        report = report_from_msg(msg)
        self.reports[report.cycle] = report

    def _on_wrench(self, foot: int, msg) -> None:
        f, t = msg.wrench.force, msg.wrench.torque
        self.wrenches[foot] = np.array([f.x, f.y, f.z, t.x, t.y, t.z])

    # --- output ------------------------------------------------------------------------
    def primitives(self) -> list:
        now_s = self.get_clock().now().nanoseconds * 1e-9
        prims = list(self._terrain_prims)
        executing = scene.executing_plan(self.plans, now_s)
        cycle = executing[0] if executing else None
        if executing and self.terrain is not None:
            prims += scene.plan_primitives(executing[1], self.terrain)
        if self.q is not None:
            prims += self.figure.primitives(self.q)
            soles = {f: (self.figure.data.oMf[fid].translation.copy(), self.figure.data.oMf[fid].rotation.copy())
                     for f, fid in self.figure.talos.sole_frame_ids.items()}
            prims += scene.force_primitives(soles, self.wrenches)
            prims.append(scene.status_primitive(scene.status_text(self.reports.get(cycle) if cycle is not None else None),
                                                self.q[:3]))
        return prims

    def draw(self) -> None:
        if self.terrain is None:
            return
        prims = self.primitives()
        stamp = self.get_clock().now().to_msg()
        n = len(self._terrain_markers)  # the primitives start with the terrain's
        for marker in self._terrain_markers:
            marker.header.stamp = stamp
        self.pub.publish(MarkerArray(markers=self._terrain_markers
                                     + [to_marker(p, n + i, stamp) for i, p in enumerate(prims[n:])]))
        if self.channel is not None:
            from foxglove.messages import SceneUpdate, Timestamp

            ts = Timestamp(sec=int(stamp.sec), nsec=int(stamp.nanosec))
            self.channel.log(SceneUpdate(entities=[to_scene_entity(p, ts) for p in prims]))
        self.published += 1

    def close(self) -> None:
        if self.server is not None:
            self.server.stop()


#: the scene wakes at most once per this period [s] (its inputs come at 50 Hz, it draws at 10 Hz)
BATCH_PERIOD_S = 0.02


def main(args: list[str] | None = None) -> None:
    sys.exit(run_node(SceneNode, args, lean=True, batch_period_s=BATCH_PERIOD_S))
