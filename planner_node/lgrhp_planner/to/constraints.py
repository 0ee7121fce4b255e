"""Constraint families of the TO. Each function adds one family to the builder; the plan
checker (:mod:`lgrhp_planner.checker`) evaluates the same families on a finished plan."""
from __future__ import annotations

import casadi as ca
import numpy as np

from lgrhp_planner.to.nlp import NlpBuilder
from lgrhp_planner.to.schedule import Schedule


def corner_positions(foot_pos, rotation, corners_sole: np.ndarray):
    """(3, 4) world corners of a foot at ``foot_pos`` (3,) with surface frame ``rotation``."""
    return ca.horzcat(*[foot_pos + ca.mtimes(rotation, ca.DM(c)) for c in corners_sole])


def initial_state(b: NlpBuilder, x, x0) -> None:
    b.constrain("initial_state", x[:, 0] - x0, 0.0, 0.0)


def interval_wrench(forces: list, corners: list, com):
    """Total force (3,) and moment about the CoM (3,) of the given corner forces."""
    total, moment = ca.SX.zeros(3), ca.SX.zeros(3)
    for f12, pts in zip(forces, corners):
        for i in range(4):
            f = f12[3 * i: 3 * i + 3]
            total += f
            moment += ca.cross(pts[:, i] - com, f)
    return total, moment


def centroidal_dynamics(b: NlpBuilder, sch: Schedule, x, forces: dict, T, corners: dict,
                        mass_kg: float, gravity: np.ndarray, momentum_bound: float) -> list:
    """Forward Euler: c+ = c + tau c_dot, c_dot+ = c_dot + tau (F/m + g), L+ = L + tau M.
    Also bounds the angular momentum rate M. Returns the CoM accelerations per interval."""
    accelerations = []
    for k in range(sch.num_intervals):
        q = sch.phase_of_interval(k)
        i = k - q * sch.knots_per_phase
        tau = T[q] / sch.knots_per_phase
        c, cd, L = x[0:3, k], x[3:6, k], x[6:9, k]
        js = sch.contacts(q)
        total, moment = interval_wrench([forces[(q, j)][:, i] for j in js], [corners[j] for j in js], c)
        acc = total / mass_kg + ca.DM(gravity)
        accelerations.append(acc)
        nxt = ca.vertcat(c + tau * cd, cd + tau * acc, L + tau * moment)
        b.constrain("dynamics", x[:, k + 1] - nxt, 0.0, 0.0)
        b.constrain("angular_momentum_rate", moment, -momentum_bound, momentum_bound)
    return accelerations


def friction_cone(b: NlpBuilder, sch: Schedule, forces: dict, rotations: dict, mu: float) -> None:
    """4-facet pyramid in each surface's frame: |f.t1| <= mu f.n, |f.t2| <= mu f.n."""
    for (q, j), f12 in forces.items():
        r = rotations[j]
        t1, t2, n = r[:, 0], r[:, 1], r[:, 2]
        rows = ca.vertcat(*[ca.transpose(a) for a in (t1 - mu * n, -t1 - mu * n, t2 - mu * n, -t2 - mu * n)])
        for i in range(4):
            b.constrain("friction", ca.mtimes(rows, f12[3 * i: 3 * i + 3, :]), -np.inf, 0.0)


def unilateral(b: NlpBuilder, forces: dict, rotations: dict) -> None:
    """Normal force components are non-negative (pushing, never pulling)."""
    for (q, j), f12 in forces.items():
        n = rotations[j][:, 2]
        for i in range(4):
            b.constrain("unilateral", ca.mtimes(ca.transpose(n), f12[3 * i: 3 * i + 3, :]), 0.0, np.inf)


def foothold_on_surface(b: NlpBuilder, sch: Schedule, p, rotations: dict, offsets: dict,
                        edges_a: dict, edges_b: dict, corners_sole: np.ndarray, margin_m: float) -> None:
    """Each landing lies on its pre-assigned surface's plane with all 4 foot corners inside
    the surface's edges."""
    for s in range(sch.num_steps):
        j = sch.landing_foothold(s)
        n = rotations[j][:, 2]
        b.constrain("surface_plane", ca.dot(n, p[:, s]) - offsets[j], 0.0, 0.0)
        pts = corner_positions(p[:, s], rotations[j], corners_sole)
        b.constrain("surface_edges", ca.mtimes(edges_a[j], pts) - ca.repmat(edges_b[j], 1, 4), -np.inf, -margin_m)


def step_reachability(b: NlpBuilder, sch: Schedule, foot_pos: dict, rotations: dict, mirror: dict,
                      reach_lo: np.ndarray, reach_hi: np.ndarray) -> None:
    """Each landing, in the stance foot's surface frame (y mirrored for a right stance foot),
    stays in the reach box of a left stance foot."""
    for s in range(sch.num_steps):
        st, land = sch.stance_foothold(s), sch.landing_foothold(s)
        rel = ca.mtimes(ca.transpose(rotations[st]), foot_pos[land] - foot_pos[st])
        rel = ca.vertcat(rel[0], mirror[st] * rel[1], rel[2])
        b.constrain("step_reach", rel, reach_lo, reach_hi)


def com_kinematics(b: NlpBuilder, sch: Schedule, x, foot_pos: dict, rotations: dict, mirror: dict,
                   poly_a: np.ndarray, poly_b: np.ndarray) -> None:
    """At every knot after the first, the CoM lies in the kinematic polytope of each foot in
    contact during the knot's phase(s), expressed in that foot's surface frame."""
    pairs = set()
    for q in range(sch.num_phases):
        for k in sch.knots_of_phase(q):
            if k == 0:
                continue
            for j in sch.contacts(q):
                pairs.add((k, j))
    for k, j in sorted(pairs):
        rel = ca.mtimes(ca.transpose(rotations[j]), x[0:3, k] - foot_pos[j])
        rel = ca.vertcat(rel[0], mirror[j] * rel[1], rel[2])
        b.constrain("com_kinematics", ca.mtimes(ca.DM(poly_a), rel) - ca.DM(poly_b), -np.inf, 0.0)
