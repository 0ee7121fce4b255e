"""The plan of a solved cycle: the NLP's solution vector as a :class:`lgrhp_core.plan.Plan`
(CoM state, corner positions, forces and surfaces at every knot, footholds, durations)."""
from __future__ import annotations

import numpy as np

from lgrhp_core import LEFT, RIGHT
from lgrhp_core.plan import Plan
from lgrhp_planner.to.parameters import foot_of_foothold, foothold_surfaces, surface_frame
from lgrhp_planner.to.problem import CycleProblem


def extract_plan(to, xv: np.ndarray, problem: CycleProblem, cost: float) -> Plan:
    sch, b = to.sch, to.builder
    xs = xv[b.variables["x"].slice].reshape(-1, 9)
    T = xv[b.variables["T"].slice]
    ps = xv[b.variables["p"].slice].reshape(-1, 3)
    other = RIGHT if problem.swing_foot == LEFT else LEFT
    surfaces = foothold_surfaces(sch, problem)
    pos = {0: np.asarray(problem.foot_pos_w[problem.swing_foot], dtype=float),
           1: np.asarray(problem.foot_pos_w[other], dtype=float)}
    for s in range(sch.num_steps):
        pos[sch.landing_foothold(s)] = ps[s]
    corners = {j: pos[j] + (surface_frame(surfaces[j]) @ to.corners_sole.T).T for j in pos}
    K = sch.num_knots
    cpos = np.zeros((K, 8, 3))
    cforce = np.zeros((K, 8, 3))
    csurf = -np.ones((K, 2), dtype=int)
    # where each foot is at each interval: the last foothold of that foot that has landed
    for k in range(sch.num_intervals + 1):
        q = min(sch.phase_of_interval(k), sch.num_phases - 1)
        i = k - q * sch.knots_per_phase if k < sch.num_intervals else sch.knots_per_phase - 1
        step, kind = divmod(q, 3)
        for foot in (LEFT, RIGHT):
            parity = 0 if foot == problem.swing_foot else 1
            # latest foothold of this foot already placed at phase q
            placed = [j for j in range(sch.num_footholds)
                      if j % 2 == parity and (j < 2 or (j - 2) < step or ((j - 2) == step and kind == 2))]
            j = max(placed)
            slot = slice(0, 4) if foot == LEFT else slice(4, 8)
            cpos[k, slot] = corners[j]
            if j in sch.contacts(q):
                csurf[k, 0 if foot == LEFT else 1] = surfaces[j].surface_id
                f12 = xv[b.variables[f"f_q{q}_j{j}"].slice].reshape(sch.knots_per_phase, 12)[i]
                cforce[k, slot] = f12.reshape(4, 3)
    times = np.concatenate([[0.0], np.cumsum(np.repeat(T / sch.knots_per_phase, sch.knots_per_phase))])
    order = [0, 1] + [sch.landing_foothold(s) for s in range(sch.num_steps)]
    feet = [foot_of_foothold(problem, j) for j in order]
    return Plan(
        knot_times_s=times, com_pos_w=xs[:, 0:3].copy(), com_vel_w=xs[:, 3:6].copy(), ang_mom_w=xs[:, 6:9].copy(),
        contact_pos_w=cpos, contact_force_w=cforce, contact_surface_ids=csurf, phase_durations_s=T.copy(),
        foot_pos_w=np.array([pos[j] for j in order]), foot_ids=np.array(feet),
        foot_surface_ids=np.array([surfaces[j].surface_id for j in order]),
        knots_per_phase=sch.knots_per_phase, mass_kg=to.mass_kg, swing_foot=problem.swing_foot, cost=cost,
    )
