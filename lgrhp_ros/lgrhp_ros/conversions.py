"""lgrhp_msgs <-> core types. Imports the ROS message modules on first use only."""
from __future__ import annotations

import numpy as np

from lgrhp_core.terrain import TERRAIN_FORMAT_VERSION, ContactSurface, Terrain, TerrainError


def stamp_to_s(stamp) -> float:
    """A builtin_interfaces/Time as seconds."""
    return stamp.sec + 1e-9 * stamp.nanosec


def s_to_stamp(t_s: float):
    """Seconds as a builtin_interfaces/Time (rounded to the nanosecond)."""
    from builtin_interfaces.msg import Time

    sec, nanosec = divmod(int(round(float(t_s) * 1e9)), 1_000_000_000)
    return Time(sec=int(sec), nanosec=int(nanosec))


def point(p) -> "object":
    from geometry_msgs.msg import Point

    return Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))


def vector3(v) -> "object":
    from geometry_msgs.msg import Vector3

    return Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def xyz(msg) -> np.ndarray:
    """A Point or Vector3 message as a (3,) array."""
    return np.array([msg.x, msg.y, msg.z], dtype=float)


def surface_to_msg(surface: ContactSurface):
    from lgrhp_msgs.msg import ContactSurface as ContactSurfaceMsg

    return ContactSurfaceMsg(
        id=surface.surface_id,
        vertices_w=[point(v) for v in surface.vertices_w],
        normal_w=vector3(surface.normal_w),
        offset_m=surface.offset_m,
        slope_deg=surface.slope_deg,
    )


def terrain_to_msg(terrain: Terrain, stamp=None):
    from lgrhp_msgs.msg import Terrain as TerrainMsg

    msg = TerrainMsg()
    msg.header.frame_id = "world"
    if stamp is not None:
        msg.header.stamp = stamp
    msg.format_version = TERRAIN_FORMAT_VERSION
    msg.name = terrain.name
    msg.family = terrain.family
    msg.seed = int(terrain.seed)
    msg.episode_steps = int(terrain.episode_steps)
    msg.surfaces = [surface_to_msg(s) for s in terrain.surfaces]
    msg.sequence_surface_ids = [int(sid) for _, sid in terrain.sequence]
    msg.sequence_feet = [int(f) for f, _ in terrain.sequence]
    msg.goal_com_pos_w = point(terrain.goal_com_pos_w)
    return msg


def terrain_from_msg(msg) -> Terrain:
    """Rebuild and validate a Terrain; raises TerrainError naming the fault."""
    if len(msg.sequence_surface_ids) != len(msg.sequence_feet):
        raise TerrainError(
            f"terrain message: {len(msg.sequence_surface_ids)} sequence surfaces but {len(msg.sequence_feet)} sequence feet")
    surfaces = [ContactSurface(np.array([xyz(v) for v in s.vertices_w]), int(s.id)) for s in msg.surfaces]
    return Terrain(
        surfaces=surfaces,
        sequence=[(int(f), int(sid)) for f, sid in zip(msg.sequence_feet, msg.sequence_surface_ids)],
        goal_com_pos_w=xyz(msg.goal_com_pos_w),
        name=msg.name,
        family=msg.family,
        seed=int(msg.seed),
        episode_steps=int(msg.episode_steps),
    )


# --- cycle data ------------------------------------------------------------------------

def state_to_msg(x):
    from lgrhp_msgs.msg import CentroidalState

    x = np.asarray(x, dtype=float)
    return CentroidalState(com_pos_w=point(x[0:3]), com_vel_w=vector3(x[3:6]), ang_mom_w=vector3(x[6:9]))


def state_from_msg(msg) -> np.ndarray:
    return np.concatenate([xyz(msg.com_pos_w), xyz(msg.com_vel_w), xyz(msg.ang_mom_w)])


def cycle_start_to_msg(start, stamp=None, terrain_name: str = ""):
    from lgrhp_core import LEFT, RIGHT
    from lgrhp_msgs.msg import CycleStart as CycleStartMsg

    msg = CycleStartMsg(cycle=int(start.cycle), swing_foot=int(start.swing_foot), state=state_to_msg(start.x0),
                        left_foot_pos_w=point(start.foot_pos_w[LEFT]), right_foot_pos_w=point(start.foot_pos_w[RIGHT]),
                        left_surface_id=int(start.foot_surface_ids[LEFT]), right_surface_id=int(start.foot_surface_ids[RIGHT]),
                        next_surface_ids=[int(s) for s in start.next_surface_ids], time_budget_s=float(start.time_budget_s),
                        goal_com_pos_w=point(start.goal_com_pos_w), deadline=s_to_stamp(start.deadline_s),
                        deviation_scale=float(start.deviation_scale), terrain_name=terrain_name)
    msg.header.frame_id = "world"
    msg.header.stamp = stamp if stamp is not None else s_to_stamp(start.stamp_s)
    return msg


def cycle_start_from_msg(msg):
    from lgrhp_core import LEFT, RIGHT
    from lgrhp_core.cycle import CycleStart

    return CycleStart(cycle=int(msg.cycle), swing_foot=int(msg.swing_foot), x0=state_from_msg(msg.state),
                      foot_pos_w={LEFT: xyz(msg.left_foot_pos_w), RIGHT: xyz(msg.right_foot_pos_w)},
                      foot_surface_ids={LEFT: int(msg.left_surface_id), RIGHT: int(msg.right_surface_id)},
                      next_surface_ids=[int(s) for s in msg.next_surface_ids], time_budget_s=float(msg.time_budget_s),
                      goal_com_pos_w=xyz(msg.goal_com_pos_w), stamp_s=stamp_to_s(msg.header.stamp),
                      deadline_s=stamp_to_s(msg.deadline), deviation_scale=float(msg.deviation_scale))


def objective_to_msg(cycle: int, swing_foot: int, objective, surface, inference_time_s: float, stamp=None,
                     deadline_s: float = 0.0, terrain_name: str = ""):
    from lgrhp_msgs.msg import LocalObjective as LocalObjectiveMsg

    a1, a2 = surface.coords_from_point(objective.contact_pos_w)
    msg = LocalObjectiveMsg(cycle=int(cycle), swing_foot=int(swing_foot), target_state=state_to_msg(objective.target_state),
                            contact_pos_w=point(objective.contact_pos_w), target_surface_id=int(surface.surface_id),
                            a1=float(a1), a2=float(a2),
                            phase_durations_s=[float(t) for t in objective.phase_durations_s],
                            inference_time_s=float(inference_time_s), deadline=s_to_stamp(deadline_s),
                            terrain_name=terrain_name)
    msg.header.frame_id = "world"
    if stamp is not None:
        msg.header.stamp = stamp
    return msg


def objective_from_msg(msg):
    from lgrhp_core.cycle import LocalObjective

    return LocalObjective(state_from_msg(msg.target_state), xyz(msg.contact_pos_w),
                          np.array(msg.phase_durations_s, dtype=float))


def report_to_msg(report, stamp=None):
    from lgrhp_msgs.msg import CycleReport as CycleReportMsg

    msg = CycleReportMsg(
        cycle=int(report.cycle), method=report.method, horizon_steps=int(report.horizon_steps),
        swing_foot=int(report.swing_foot), status=int(report.status), time_budget_s=float(report.time_budget_s),
        oracle_time_s=float(report.oracle_time_s), solve_time_s=float(report.solve_time_s),
        total_time_s=float(report.total_time_s), solver=report.solver, solver_status=report.solver_status,
        iterations=int(report.iterations), cost=float(report.cost), message=report.message,
        cycle_start_time=s_to_stamp(report.start_time_s), deadline=s_to_stamp(report.deadline_s),
        ready_time=s_to_stamp(report.ready_time_s))
    if stamp is not None:
        msg.header.stamp = stamp
    return msg


def report_from_msg(msg):
    from lgrhp_core.cycle import CycleReport

    return CycleReport(cycle=msg.cycle, method=msg.method, horizon_steps=msg.horizon_steps, swing_foot=msg.swing_foot,
                       status=msg.status, time_budget_s=msg.time_budget_s, oracle_time_s=msg.oracle_time_s,
                       solve_time_s=msg.solve_time_s, total_time_s=msg.total_time_s, solver=msg.solver,
                       solver_status=msg.solver_status, iterations=msg.iterations, cost=msg.cost, message=msg.message,
                       start_time_s=stamp_to_s(msg.cycle_start_time), deadline_s=stamp_to_s(msg.deadline),
                       ready_time_s=stamp_to_s(msg.ready_time))


def plan_to_msg(plan, cycle: int, method: str, stamp=None, start_time_s: float = 0.0, ready_time_s: float = 0.0):
    """``start_time_s``: when its executed step starts (the cycle's deadline), ``ready_time_s``:
    when it became usable (simulated times; the header is stamped with the ready time unless
    ``stamp`` is given)."""
    from lgrhp_msgs.msg import CentroidalPlan

    msg = CentroidalPlan()
    msg.header.frame_id = "world"
    msg.header.stamp = stamp if stamp is not None else s_to_stamp(ready_time_s)
    msg.start_time, msg.ready_time = s_to_stamp(start_time_s), s_to_stamp(ready_time_s)
    msg.cycle, msg.method, msg.swing_foot, msg.mass_kg = int(cycle), method, int(plan.swing_foot), float(plan.mass_kg)
    msg.num_steps, msg.num_executed_steps, msg.knots_per_phase = (int(plan.num_steps), int(plan.num_executed_steps),
                                                                  int(plan.knots_per_phase))
    msg.phase_durations_s = plan.phase_durations_s.astype(float).tolist()
    msg.knot_times_s = plan.knot_times_s.astype(float).tolist()
    msg.com_pos_w = [point(p) for p in plan.com_pos_w]
    msg.com_vel_w = [vector3(v) for v in plan.com_vel_w]
    msg.ang_mom_w = [vector3(v) for v in plan.ang_mom_w]
    msg.num_contact_points = 8
    msg.contact_pos_w = plan.contact_pos_w.astype(float).ravel().tolist()
    msg.contact_force_w = plan.contact_force_w.astype(float).ravel().tolist()
    msg.contact_surface_ids = plan.contact_surface_ids.astype(int).ravel().tolist()
    msg.foot_pos_w = [point(p) for p in plan.foot_pos_w]
    msg.foot_ids = [int(f) for f in plan.foot_ids]
    msg.foot_surface_ids = [int(s) for s in plan.foot_surface_ids]
    msg.cost = float(plan.cost)
    return msg


class PlanMessageError(ValueError):
    """A CentroidalPlan message whose sizes do not match or that holds NaN."""


def plan_from_msg(msg):
    """Rebuild a Plan, checking every array's size and finiteness (raises PlanMessageError)."""
    from lgrhp_core.plan import Plan

    K = len(msg.knot_times_s)
    S = int(msg.num_steps)
    expect = {"phase_durations_s": (len(msg.phase_durations_s), 3 * S),
              "knot_times_s": (K, 3 * S * int(msg.knots_per_phase) + 1),
              "com_pos_w": (len(msg.com_pos_w), K), "com_vel_w": (len(msg.com_vel_w), K), "ang_mom_w": (len(msg.ang_mom_w), K),
              "contact_pos_w": (len(msg.contact_pos_w), K * 8 * 3), "contact_force_w": (len(msg.contact_force_w), K * 8 * 3),
              "contact_surface_ids": (len(msg.contact_surface_ids), K * 2),
              "foot_pos_w": (len(msg.foot_pos_w), 2 + S), "foot_ids": (len(msg.foot_ids), 2 + S),
              "foot_surface_ids": (len(msg.foot_surface_ids), 2 + S)}
    for name, (got, want) in expect.items():
        if got != want:
            raise PlanMessageError(f"plan of cycle {msg.cycle}: {name} has {got} values, expected {want}")
    plan = Plan(
        knot_times_s=np.array(msg.knot_times_s, dtype=float),
        com_pos_w=np.array([xyz(p) for p in msg.com_pos_w]).reshape(K, 3),
        com_vel_w=np.array([xyz(v) for v in msg.com_vel_w]).reshape(K, 3),
        ang_mom_w=np.array([xyz(v) for v in msg.ang_mom_w]).reshape(K, 3),
        contact_pos_w=np.array(msg.contact_pos_w, dtype=float).reshape(K, 8, 3),
        contact_force_w=np.array(msg.contact_force_w, dtype=float).reshape(K, 8, 3),
        contact_surface_ids=np.array(msg.contact_surface_ids, dtype=int).reshape(K, 2),
        phase_durations_s=np.array(msg.phase_durations_s, dtype=float),
        foot_pos_w=np.array([xyz(p) for p in msg.foot_pos_w]).reshape(2 + S, 3),
        foot_ids=np.array(msg.foot_ids, dtype=int), foot_surface_ids=np.array(msg.foot_surface_ids, dtype=int),
        knots_per_phase=int(msg.knots_per_phase), mass_kg=float(msg.mass_kg), swing_foot=int(msg.swing_foot),
        cost=float(msg.cost), num_executed_steps=int(msg.num_executed_steps))
    for name in ("knot_times_s", "com_pos_w", "com_vel_w", "ang_mom_w", "contact_pos_w", "contact_force_w",
                 "phase_durations_s", "foot_pos_w"):
        if not np.all(np.isfinite(getattr(plan, name))):
            raise PlanMessageError(f"plan of cycle {msg.cycle}: {name} holds NaN or infinite values")
    return plan


def step_start_to_msg(step):
    from lgrhp_msgs.msg import StepStart as StepStartMsg

    msg = StepStartMsg(mode=int(step.mode), executed_cycle=int(step.executed_cycle), plan_cycle=int(step.plan_cycle),
                       swing_foot=int(step.swing_foot), deadline=s_to_stamp(step.deadline_s), reason=step.reason,
                       measured=state_to_msg(step.measured_x),
                       left_surface_id=int(step.surface_ids[0]), right_surface_id=int(step.surface_ids[1]))
    msg.header.frame_id = "world"
    msg.header.stamp = s_to_stamp(step.stamp_s)
    for foot, pose in ((0, msg.left_sole_w), (1, msg.right_sole_w)):
        p = step.sole_pos_w[foot]
        pose.position.x, pose.position.y, pose.position.z = (float(v) for v in p)
        qx, qy, qz, qw = quat_xyzw(step.sole_rot_w[foot])
        pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w = qx, qy, qz, qw
    return msg


def step_start_from_msg(msg):
    """Rebuild a StepStart and validate it (ValueError naming the fault: NaN, unknown mode or
    foot, a deadline before its stamp, a zero quaternion)."""
    from lgrhp_core.cycle import StepStart

    rot = {}
    for foot, pose in ((0, msg.left_sole_w), (1, msg.right_sole_w)):
        o = pose.orientation
        quat = np.array([o.x, o.y, o.z, o.w], dtype=float)
        norm = np.linalg.norm(quat)
        if not np.isfinite(norm) or norm < 1e-6:
            raise ValueError(f"step start: sole {foot} orientation is not a rotation ({quat})")
        rot[foot] = _rotation_from_xyzw(quat / norm)
    step = StepStart(stamp_s=stamp_to_s(msg.header.stamp), mode=int(msg.mode), executed_cycle=int(msg.executed_cycle),
                     plan_cycle=int(msg.plan_cycle), swing_foot=int(msg.swing_foot), deadline_s=stamp_to_s(msg.deadline),
                     measured_x=state_from_msg(msg.measured),
                     sole_pos_w={0: xyz(msg.left_sole_w.position), 1: xyz(msg.right_sole_w.position)}, sole_rot_w=rot,
                     surface_ids={0: int(msg.left_surface_id), 1: int(msg.right_surface_id)}, reason=msg.reason)
    step.validate()
    return step


def quat_xyzw(rot) -> tuple[float, float, float, float]:
    """A rotation matrix (3, 3) as a quaternion (x, y, z, w), as ROS messages hold it."""
    import pinocchio as pin

    q = pin.Quaternion(np.asarray(rot, dtype=float))
    return float(q.x), float(q.y), float(q.z), float(q.w)


def _rotation_from_xyzw(quat) -> np.ndarray:
    import pinocchio as pin

    x, y, z, w = (float(v) for v in quat)
    return pin.Quaternion(w, x, y, z).toRotationMatrix()
