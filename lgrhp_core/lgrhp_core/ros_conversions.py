"""lgrhp_msgs <-> core types. Imports the ROS message modules on first use only."""
from __future__ import annotations

import numpy as np

from lgrhp_core.terrain import ContactSurface, Terrain, TerrainError, TERRAIN_FORMAT_VERSION


def stamp_to_s(stamp) -> float:
    """A builtin_interfaces/Time as seconds."""
    return stamp.sec + 1e-9 * stamp.nanosec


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


def cycle_start_to_msg(start, stamp=None):
    from lgrhp_core import LEFT, RIGHT
    from lgrhp_msgs.msg import CycleStart as CycleStartMsg

    msg = CycleStartMsg(cycle=int(start.cycle), swing_foot=int(start.swing_foot), state=state_to_msg(start.x0),
                        left_foot_pos_w=point(start.foot_pos_w[LEFT]), right_foot_pos_w=point(start.foot_pos_w[RIGHT]),
                        left_surface_id=int(start.foot_surface_ids[LEFT]), right_surface_id=int(start.foot_surface_ids[RIGHT]),
                        next_surface_ids=[int(s) for s in start.next_surface_ids], time_budget_s=float(start.time_budget_s),
                        goal_com_pos_w=point(start.goal_com_pos_w))
    msg.header.frame_id = "world"
    if stamp is not None:
        msg.header.stamp = stamp
    return msg


def cycle_start_from_msg(msg):
    from lgrhp_core import LEFT, RIGHT
    from lgrhp_core.cycle import CycleStart

    return CycleStart(cycle=int(msg.cycle), swing_foot=int(msg.swing_foot), x0=state_from_msg(msg.state),
                      foot_pos_w={LEFT: xyz(msg.left_foot_pos_w), RIGHT: xyz(msg.right_foot_pos_w)},
                      foot_surface_ids={LEFT: int(msg.left_surface_id), RIGHT: int(msg.right_surface_id)},
                      next_surface_ids=[int(s) for s in msg.next_surface_ids], time_budget_s=float(msg.time_budget_s),
                      goal_com_pos_w=xyz(msg.goal_com_pos_w))


def objective_to_msg(cycle: int, swing_foot: int, objective, surface, inference_time_s: float, stamp=None):
    from lgrhp_msgs.msg import LocalObjective as LocalObjectiveMsg

    a1, a2 = surface.coords_from_point(objective.contact_pos_w)
    msg = LocalObjectiveMsg(cycle=int(cycle), swing_foot=int(swing_foot), target_state=state_to_msg(objective.target_state),
                            contact_pos_w=point(objective.contact_pos_w), target_surface_id=int(surface.surface_id),
                            a1=float(a1), a2=float(a2),
                            phase_durations_s=[float(t) for t in objective.phase_durations_s],
                            inference_time_s=float(inference_time_s))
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
        iterations=int(report.iterations), cost=float(report.cost), message=report.message)
    if stamp is not None:
        msg.header.stamp = stamp
    return msg


def report_from_msg(msg):
    from lgrhp_core.cycle import CycleReport

    return CycleReport(cycle=msg.cycle, method=msg.method, horizon_steps=msg.horizon_steps, swing_foot=msg.swing_foot,
                       status=msg.status, time_budget_s=msg.time_budget_s, oracle_time_s=msg.oracle_time_s,
                       solve_time_s=msg.solve_time_s, total_time_s=msg.total_time_s, solver=msg.solver,
                       solver_status=msg.solver_status, iterations=msg.iterations, cost=msg.cost, message=msg.message)


def plan_to_msg(plan, cycle: int, method: str, stamp=None):
    from lgrhp_msgs.msg import CentroidalPlan

    msg = CentroidalPlan()
    msg.header.frame_id = "world"
    if stamp is not None:
        msg.header.stamp = stamp
    msg.cycle, msg.method, msg.swing_foot, msg.mass_kg = int(cycle), method, int(plan.swing_foot), float(plan.mass_kg)
    msg.num_steps, msg.num_executed_steps, msg.knots_per_phase = int(plan.num_steps), int(plan.num_executed_steps), int(plan.knots_per_phase)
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
