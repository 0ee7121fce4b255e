"""The start of a closed-loop cycle, from the robot's measured state (plain Python, no ROS).

The controller announces every step boundary with a :class:`lgrhp_core.cycle.StepStart`: the
measured centroidal state and sole poses at t_k, when step k (the plan of cycle k) starts
executing. Cycle k+1 is planned from it, while step k executes; its step starts at the end of
step k, t_k + duration of step k, which is its deadline. At t_k both feet are on the ground:

- the foot that swings in cycle k+1 (it landed in step k-1) starts where the executing plan has
  it, unless its measured sole (brought down to its surface's plane) is more than
  ``SWING_FOOT_SNAP_M`` from there (it slipped, or was pushed): then where it really is. In the
  TO that foot only bounds the pre-swing CoM (its kinematic polytope) and carries the pre-swing
  forces; the controller lifts it from its measured pose either way. A few mm matter: the plans
  leave the CoM at the front of that foot's polytope at lift-off, and a foot measured 7-9 mm
  behind and inside its planned spot (CS1 seed 9, cycle 3, in the graph) made the start
  infeasible. Ipopt took 190-500 iterations to say so before the second start (below) solved in
  61-73, and the baseline missed its deadline;
- the foot that lands in step k starts at plan k's landing (it is still to land);
- the CoM position and velocity at the end of step k are plan k's corrected by the deviation
  measured at t_k as the controller's CoM feedback leaves it after the step's duration T_k: the
  controller tracks c_k with a critically damped PD (``controller.gains.com_kp``), under which a
  deviation (e, e_dot) decays as (e + (e_dot + w e) t) exp(-w t), w = sqrt(kp)
  (:func:`tracking_error_decay`), so c(k+1, 0) = c_k(T_k) + Phi(T_k) (c_measured(t_k) - c_k(0))
  per axis, for c and c_dot together. Carrying the whole deviation over instead put every start
  a few cm off the state the robot reached: the controller had removed the deviation by the
  step's end, the next step's reference jumped by it, and the deviation measured at the next
  boundary was the same jump with the opposite sign (3-4 cm at every step boundary of a CS2
  window, alternating). The propagated deviation is carried as far as the TO's kinematic
  polytopes allow: it is scaled down (``deviation_scale`` < 1) where it would put the start CoM, or where
  its velocity takes it in ``LOOKAHEAD_S``, less than ``POLYTOPE_MARGIN_M`` inside the polytope of
  either foot. The polytopes are a convex inner set of what Talos reaches; a start beyond them
  leaves the TO no feasible first knots (the knots right after the start are fixed by it);
- the angular momentum is plan k's at T_k. The measured centroidal angular momentum is mostly
  the swing leg's own motion (0.5-1.5 kg m^2/s at a step boundary on flat ground, where every
  plan has |L| < 0.01) and the controller does not steer it (its angular-momentum task has a
  small weight): the next plan cannot use it, and it lies far outside the oracle's data. It is
  still measured and recorded in the StepStart.

A STANDING step start (the start of a run, the end of a fallback stand) plans from the measured
standing state itself: both soles measured, the measured CoM position and velocity, L = 0.

The measured start can still leave the TO without a solution where the plan's own prediction
has one: the kinematic polytopes are a conservative inner set, and feet that stand 6-8 mm from
their planned spots can make the two start feet's polytopes too thin for any CoM path (seen on
CS1 seed 29, where every start from the measured feet, standing ones included, was infeasible
and every start from the planned feet solved). ``predicted=True`` gives the second start, which
the planner tries when the first fails and time is left: the feet where the plans put them,
the CoM as predicted by the executing plan (EXECUTING) or measured (STANDING).
"""
from __future__ import annotations

import functools

import numpy as np

from lgrhp_core import LEFT, RIGHT
from lgrhp_core.cycle import EXECUTING, STANDING, CycleStart, StepStart
from lgrhp_core.plan import Plan
from lgrhp_core.talos import load_talos
from lgrhp_core.terrain import Terrain

#: the CoM's lookahead along its start velocity, and the margin inside the polytopes (see above)
LOOKAHEAD_S = 0.05   # the shortest pre-swing (config planner.double_support_s)
POLYTOPE_MARGIN_M = 0.01
#: the measured swing foot replaces the plan's one beyond this distance [m] (see above); the
#: landing errors of a tracked step are 2-10 mm, a slip or a push moves a foot by centimetres
SWING_FOOT_SNAP_M = 0.02


class StartError(ValueError):
    """A step start that no cycle can be planned from; the message says why."""


def foothold_from_sole(sole_pos_w: np.ndarray, sole_rot_w: np.ndarray, surface) -> np.ndarray:
    """The TO's foothold (the sole centre on the surface, (3,) world) of a measured sole frame:
    down by the sole height along the sole's z axis, then projected onto the surface plane."""
    p = np.asarray(sole_pos_w, float) - np.asarray(sole_rot_w, float)[:, 2] * load_talos().foot.sole_to_box_bottom_m
    n = surface.normal_w
    return p - (n @ p - surface.offset_m) * n


@functools.lru_cache(maxsize=1)
def _com_kp() -> float:
    from lgrhp_core.config import load_config

    return float(load_config()["controller"]["gains"]["com_kp"])


def tracking_error_decay(duration_s: float, com_kp: float | None = None) -> np.ndarray:
    """Phi (2, 2): [e, e_dot](t) = Phi [e, e_dot](0) of a CoM tracking error under the controller's
    critically damped PD, e_ddot = -kp e - 2 sqrt(kp) e_dot (``com_kp`` [1/s^2], default
    ``controller.gains.com_kp``), after ``duration_s`` [s]; per axis."""
    w = np.sqrt(_com_kp() if com_kp is None else com_kp)
    t = float(duration_s)
    return np.exp(-w * t) * np.array([[1.0 + w * t, t], [-w * w * t, 1.0 - w * t]])


def propagated_deviation(deviation: np.ndarray, duration_s: float, com_kp: float | None = None) -> np.ndarray:
    """(6,): a CoM deviation [c - c_ref, c_dot - c_ref_dot] (6,) after ``duration_s`` of the
    controller's CoM feedback (:func:`tracking_error_decay`, per axis)."""
    return (tracking_error_decay(duration_s, com_kp) @ np.asarray(deviation, float).reshape(2, 3)).ravel()


def predicted_state(plan: Plan, measured_x: np.ndarray, limits=None, com_kp: float | None = None
                    ) -> tuple[np.ndarray, float]:
    """(x(k+1, 0) (9,), scale): the plan's executed-step end state, its CoM position and velocity
    moved by ``scale`` times the measured deviation from the plan's start state (measured_x (9,)
    at the plan's start) as the controller's CoM feedback leaves it at the step's end
    (:func:`tracking_error_decay` over the plan's executed duration). ``limits``: [(A (m, 3),
    b (m,))] half-spaces A c <= b the start CoM and its lookahead must keep
    (:func:`polytope_halfspaces`); scale is the largest in [0, 1] that keeps them (1 without limits)."""
    x = plan.state(plan.executed_end_knot)
    dev = propagated_deviation(np.asarray(measured_x, float)[0:6] - plan.state(0)[0:6], plan.executed_duration_s,
                               com_kp)
    scale = 1.0
    for a, b in limits or []:
        for c, dc in ((x[0:3], dev[0:3]), (x[0:3] + LOOKAHEAD_S * x[3:6], dev[0:3] + LOOKAHEAD_S * dev[3:6])):
            # c + s dc keeps a row while s slope <= room; a row the plan itself is already beyond
            # (its CoM on the way out of the rear foot's polytope, which the TO's short pre-swing
            # allows) does not limit it
            room, slope = b - a @ c, a @ dc
            grows = (slope > 1e-12) & (room >= 0.0)
            if grows.any():
                scale = min(scale, float(np.min(room[grows] / slope[grows])))
    x[0:6] += scale * dev
    return x, scale


@functools.lru_cache(maxsize=1)
def _polytope():
    """The CoM polytope, read once per process (every closed-loop cycle uses it)."""
    from lgrhp_planner.kinematics import load_polytope

    return load_polytope()


def polytope_halfspaces(foot: int, foot_pos_w: np.ndarray, surface) -> tuple[np.ndarray, np.ndarray]:
    """The TO's CoM polytope of a foot (lgrhp_planner.to.constraints.com_kinematics) as world
    half-spaces A c <= b (A (m, 3), b (m,)), ``POLYTOPE_MARGIN_M`` inside (rows are unit normals)."""
    from lgrhp_core.frames import ContactFrame

    poly = _polytope()
    rot = ContactFrame.on_surface(surface, surface.centre_w).rotation_w
    mirror = np.diag([1.0, 1.0 if foot == LEFT else -1.0, 1.0])
    a = poly.A @ mirror @ rot.T
    return a, poly.b - POLYTOPE_MARGIN_M + a @ np.asarray(foot_pos_w, float)


def start_from_step(step: StepStart, terrain: Terrain, executing: Plan | None, predicted: bool = False,
                    previous: Plan | None = None) -> CycleStart:
    """The CycleStart of ``step.plan_cycle``. ``executing``: the plan whose step starts at
    ``step`` (EXECUTING); None for a STANDING step start. ``predicted``: the feet where the plans
    put them (``previous``: the last executed plan, for a STANDING start; none: the terrain's
    start feet) and, for EXECUTING, the CoM state of the plan's end. Raises StartError."""
    cycle = step.plan_cycle
    if cycle < 0:
        raise StartError("the step start asks for no cycle")
    if 2 + cycle >= len(terrain.sequence):
        raise StartError(f"cycle {cycle} is beyond the terrain's contact sequence ({len(terrain.sequence) - 2} steps)")
    swing, landing_surface = terrain.sequence[2 + cycle]
    if swing != step.swing_foot:
        raise StartError(f"cycle {cycle}: the step start says foot {step.swing_foot} swings, the terrain's "
                         f"sequence says {swing}")
    stance = RIGHT if swing == LEFT else LEFT
    for foot, sid in step.surface_ids.items():
        if not 0 <= sid < len(terrain.surfaces):
            raise StartError(f"step start: foot {foot} stands on unknown surface {sid}")
    feet = {f: foothold_from_sole(step.sole_pos_w[f], step.sole_rot_w[f], terrain.surface(step.surface_ids[f]))
            for f in (LEFT, RIGHT)}
    surfaces = dict(step.surface_ids)
    if step.mode == EXECUTING:
        if executing is None:
            raise StartError(f"cycle {cycle}: no plan for the executing cycle {step.executed_cycle}")
        if executing.swing_foot != stance:
            raise StartError(f"cycle {cycle}: the executing plan swings foot {executing.swing_foot}, expected {stance}")
        feet[stance] = executing.foot_pos_w[2].copy()
        surfaces[stance] = int(executing.foot_surface_ids[2])
        planned_swing = executing.foot_pos_w[1]
        if predicted or (surfaces[swing] == int(executing.foot_surface_ids[1])
                         and np.linalg.norm(feet[swing] - planned_swing) <= SWING_FOOT_SNAP_M):
            feet[swing] = planned_swing.copy()
        if predicted:
            x0, scale = executing.state(executing.executed_end_knot), 0.0
        else:
            limits = [polytope_halfspaces(f, feet[f], terrain.surface(surfaces[f])) for f in (LEFT, RIGHT)]
            x0, scale = predicted_state(executing, step.measured_x, limits)
    elif step.mode == STANDING:
        x0, scale = np.r_[np.asarray(step.measured_x, float)[0:6], np.zeros(3)], 1.0
        if predicted and previous is not None:
            feet = {int(previous.foot_ids[1]): previous.foot_pos_w[1].copy(),
                    int(previous.foot_ids[2]): previous.foot_pos_w[2].copy()}
        elif predicted:
            from lgrhp_core.stance import initial_feet

            feet = initial_feet(terrain)[0]
    else:
        raise StartError(f"a {step.mode_name} step start asks for no cycle")
    if surfaces[stance] != terrain.sequence[1 + cycle][1]:
        raise StartError(f"cycle {cycle}: the stance foot stands on surface {surfaces[stance]}, the terrain's "
                         f"sequence has it on {terrain.sequence[1 + cycle][1]}")
    next_ids = [sid for _, sid in terrain.sequence[2 + cycle:]]
    return CycleStart(cycle, swing, x0, feet, surfaces, next_ids, step.deadline_s - step.stamp_s,
                      terrain.goal_com_pos_w.copy(), stamp_s=step.stamp_s, deadline_s=step.deadline_s,
                      deviation_scale=scale)
