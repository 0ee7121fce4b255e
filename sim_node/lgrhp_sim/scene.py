"""The 3D scene of a run, as plain primitives (no ROS): terrain, robot, plan, forces, status.

The scene node (``lgrhp_sim.scene_node``) turns it into ``visualization_msgs/MarkerArray``
(recorded into the bag, so Foxglove's 3D panel shows a recorded walk) and, with ``./lgrhp run
--view``, into Foxglove ``SceneUpdate`` messages served live over a WebSocket.

Everything is in the world frame. The robot is drawn as its kinematic tree posed by Pinocchio
from the measured configuration: a segment from each joint to its parent joint, a sphere at
each joint, a box per foot at its sole frame (the foot's size from the model's foot corners).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from lgrhp_core import LEFT, RIGHT

#: [r, g, b, a] colours
TERRAIN_RGBA = (0.62, 0.64, 0.58, 1.0)
ROBOT_RGBA = (0.25, 0.25, 0.28, 1.0)
JOINT_RGBA = (0.85, 0.85, 0.88, 1.0)
FOOT_RGBA = {LEFT: (0.1, 0.4, 1.0, 0.9), RIGHT: (0.9, 0.2, 0.3, 0.9)}
COM_PATH_RGBA = (1.0, 0.55, 0.0, 1.0)
FORCE_RGBA = (0.1, 0.8, 0.2, 1.0)


@dataclass
class Primitive:
    """One drawable: ``kind`` 'triangles' (points (3T, 3)), 'lines' (segment pairs (2S, 3)),
    'line_strip' (points (N, 3)), 'spheres' (centres (N, 3), ``size`` diameter), 'box' /
    'cylinder' (``position``, ``rotation`` (3, 3), ``size`` (3,) full extents), 'arrow'
    (points (2, 3): tail, head; ``size`` shaft diameter), 'text' (``position``, ``text``)."""

    name: str
    kind: str
    rgba: tuple
    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    size: np.ndarray = field(default_factory=lambda: np.array([0.02, 0.02, 0.02]))
    position: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    text: str = ""


def frame_with_z(normal: np.ndarray) -> np.ndarray:
    """A rotation (3, 3) whose z axis is ``normal``."""
    z = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    x = np.array([1.0, 0.0, 0.0]) - z[0] * z
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def terrain_primitives(terrain) -> list[Primitive]:
    """Each surface (a convex polygon) as a fan of triangles."""
    tris = []
    for s in terrain.surfaces:
        v = np.asarray(s.vertices_w, dtype=float)
        for i in range(1, len(v) - 1):
            tris += [v[0], v[i], v[i + 1]]
    return [Primitive("terrain", "triangles", TERRAIN_RGBA, points=np.array(tris).reshape(-1, 3))]


class RobotFigure:
    """Talos's kinematic tree posed by Pinocchio (one model, shared with TO and controller)."""

    def __init__(self) -> None:
        import pinocchio as pin

        from lgrhp_core.talos import load_talos

        self.pin = pin
        self.talos = load_talos()
        self.model = self.talos.model
        self.data = self.model.createData()
        corners = self.talos.foot.corners_sole
        self.foot_size = np.array([np.ptp(corners[:, 0]), np.ptp(corners[:, 1]), 0.02])

    def primitives(self, q: np.ndarray) -> list[Primitive]:
        """``q`` (nq,) in Pinocchio's order: base position, quaternion x y z w, joints."""
        pin, m, d = self.pin, self.model, self.data
        pin.forwardKinematics(m, d, q)
        pin.updateFramePlacements(m, d)
        origins = np.array([d.oMi[i].translation for i in range(m.njoints)])
        segments = []
        for i in range(2, m.njoints):  # 0: universe, 1: the free flyer (the base)
            segments += [origins[m.parents[i]], origins[i]]
        out = [Primitive("robot_links", "lines", ROBOT_RGBA, points=np.array(segments), size=np.array([0.035] * 3)),
               Primitive("robot_joints", "spheres", JOINT_RGBA, points=origins[1:], size=np.array([0.06] * 3))]
        for foot, fid in self.talos.sole_frame_ids.items():
            sole = d.oMf[fid]
            centre = sole.translation + sole.rotation @ np.array([0.0, 0.0, 0.01])
            out.append(Primitive(f"foot_{'left' if foot == LEFT else 'right'}", "box", ROBOT_RGBA,
                                 position=centre, rotation=sole.rotation.copy(), size=self.foot_size))
        return out


def executing_plan(plans: list, t_s: float):
    """(cycle, Plan) of the plan whose executed step started last at or before ``t_s`` (None before
    the first). ``plans``: [(start_time_s, cycle, Plan)] sorted by start time."""
    current = None
    for start_s, cycle, plan in plans:
        if start_s > t_s + 1e-9:
            break
        current = (cycle, plan)
    return current


def plan_primitives(plan, terrain) -> list[Primitive]:
    """The planned CoM path and the footholds of every planned step."""
    out = [Primitive("com_path", "line_strip", COM_PATH_RGBA, points=np.asarray(plan.com_pos_w, dtype=float),
                     size=np.array([0.015] * 3))]
    for i, (p, foot) in enumerate(zip(plan.foot_pos_w[2:], plan.foot_ids[2:])):
        surface = terrain.surfaces[int(plan.foot_surface_ids[2 + i])]
        out.append(Primitive(f"foothold_{i}", "cylinder", FOOT_RGBA[int(foot)],
                             position=np.asarray(p) + 0.005 * surface.normal_w, rotation=frame_with_z(surface.normal_w),
                             size=np.array([0.14, 0.14, 0.008])))
    return out


def force_primitives(soles: dict, wrenches: dict, newtons_per_m: float = 1000.0) -> list[Primitive]:
    """An arrow per loaded foot from its centre of pressure. ``soles`` {foot: (position (3,),
    rotation (3, 3))}, ``wrenches`` {foot: (6,) force, torque in that sole frame}."""
    out = []
    for foot, (pos, rot) in soles.items():
        w = wrenches.get(foot)
        if w is None or w[2] < 20.0:  # swinging (or grazing): no arrow
            continue
        cop = pos + rot @ np.array([-w[4] / w[2], w[3] / w[2], 0.0])
        out.append(Primitive(f"force_{'left' if foot == LEFT else 'right'}", "arrow", FORCE_RGBA,
                             points=np.array([cop, cop + rot @ w[:3] / newtons_per_m]), size=np.array([0.02, 0.04, 0.06])))
    return out


def status_text(report) -> str:
    """One line for a cycle report (lgrhp_core.cycle.CycleReport), or the standing start."""
    if report is None:
        return "standing: planning cycle 0"
    share = f" ({100 * report.total_time_s / report.time_budget_s:.1f}%)" if report.time_budget_s > 0 else ""
    return (f"cycle {report.cycle} {report.status_name}: "
            f"{report.total_time_s:.3f} s of {report.time_budget_s:.2f} s{share}")


def status_primitive(text: str, base_w: np.ndarray) -> Primitive:
    return Primitive("status", "text", (1.0, 1.0, 1.0, 1.0), position=np.asarray(base_w) + np.array([0.0, 0.0, 0.9]),
                     size=np.array([0.1] * 3), text=text)
