"""Initial guesses of a cycle's NLP: a nominal one (cold start), or a previous solution of the
same formulation shifted to this cycle's start (warm start)."""
from __future__ import annotations

import numpy as np

from lgrhp_core import LEFT, RIGHT
from lgrhp_planner.to.parameters import foot_of_foothold, foothold_surfaces
from lgrhp_planner.to.problem import CycleProblem


def nominal_guess(to, problem: CycleProblem, duration_bounds: np.ndarray) -> np.ndarray:
    """CoM over the feet at nominal height, nominal durations, forces m g split over the
    corners in contact (the authors' random cold start fails under Ipopt)."""
    sch, b = to.sch, to.builder
    guess = np.zeros(b.num_variables)
    nominal = np.array(to.cfg["nominal_phase_durations_s"] * sch.num_steps, dtype=float)
    T = np.clip(nominal, duration_bounds[:, 0], duration_bounds[:, 1])
    surfaces = foothold_surfaces(sch, problem)
    other = RIGHT if problem.swing_foot == LEFT else LEFT
    pos = {0: np.asarray(problem.foot_pos_w[problem.swing_foot]), 1: np.asarray(problem.foot_pos_w[other])}
    for s in range(sch.num_steps):
        j = sch.landing_foothold(s)
        surf = surfaces[j]
        side = 1.0 if foot_of_foothold(problem, j) == LEFT else -1.0
        if problem.objective is not None and s == 0:
            target = np.asarray(problem.objective.contact_pos_w)
        else:
            # mid-patch along x, a stance width (0.2 m) beside the other foot
            target = np.array([surf.centre_w[0], pos[j - 1][1] + side * 0.2, 0.0])
        a1, a2 = surf.coords_from_point(target)
        pos[j] = surf.point_from_coords(np.clip(a1, 0.2, 0.8), np.clip(a2, 0.1, 0.9))
    height = float(np.asarray(problem.x0)[2] - 0.5 * (pos[0][2] + pos[1][2]))
    # CoM way-points: start, then over the mid-feet at the end of each step
    t_knots = np.concatenate([[0.0], np.cumsum(np.repeat(T / sch.knots_per_phase, sch.knots_per_phase))])
    t_way = np.concatenate([[0.0], np.cumsum(T.reshape(-1, 3).sum(axis=1))])
    way = [np.asarray(problem.x0)[:3]]
    for s in range(sch.num_steps):
        mid = 0.5 * (pos[s + 1] + pos[s + 2])
        way.append(mid + np.array([0, 0, height]))
    way = np.array(way)
    if problem.objective is not None:
        way[-1] = np.asarray(problem.objective.target_state)[:3]
    c = np.column_stack([np.interp(t_knots, t_way, way[:, i]) for i in range(3)])
    cd = np.gradient(c, t_knots, axis=0)
    xs = np.column_stack([c, cd, np.zeros((sch.num_knots, 3))])
    guess[b.variables["x"].slice] = xs.ravel()  # (9, K) column-major == (K, 9) row-major
    guess[b.variables["T"].slice] = T
    guess[b.variables["p"].slice] = np.column_stack([pos[sch.landing_foothold(s)] for s in range(sch.num_steps)]).ravel(order="F")
    for (q, j) in to.forces_keys:
        n_feet = len(sch.contacts(q))
        f = np.zeros((12, sch.knots_per_phase))
        f[2::3, :] = to.mass_kg * -to.gravity[2] / (4 * n_feet)
        guess[b.variables[f"f_q{q}_j{j}"].slice] = f.ravel(order="F")
    return guess


def shifted_guess(to, previous, problem: CycleProblem) -> np.ndarray:
    """A previous solution of the same formulation (same swing foot), translated so that
    its start CoM is this cycle's start CoM."""
    b = to.builder
    guess = previous.raw["x"].copy()
    prev_x0 = previous.raw["p"][b.parameters["x0"].slice]
    delta = np.asarray(problem.x0)[:3] - prev_x0[:3]
    xs = guess[b.variables["x"].slice].reshape(-1, 9)
    xs[:, :3] += delta
    guess[b.variables["x"].slice] = xs.ravel()
    ps = guess[b.variables["p"].slice].reshape(-1, 3)
    ps += delta
    guess[b.variables["p"].slice] = ps.ravel()
    return guess
