"""A cycle's problem as the compiled NLP's inputs: the parameter vector, the phase-duration
bounds, which surface and which foot each foothold of the schedule has.

Footholds j of a schedule (:class:`~.schedule.Schedule`): 0 = the swing foot's start, 1 = the
stance foot, 2 + s = the landing of step s (alternating feet)."""
from __future__ import annotations

import numpy as np

from lgrhp_core import LEFT, RIGHT
from lgrhp_core.cycle import phase_duration_bounds
from lgrhp_core.frames import ContactFrame
from lgrhp_core.terrain import ContactSurface
from lgrhp_planner.to.problem import CycleProblem
from lgrhp_planner.to.schedule import Schedule


def surface_frame(surface: ContactSurface) -> np.ndarray:
    """(3, 3) the contact frame's rotation on a surface (z its normal), world frame."""
    return ContactFrame.on_surface(surface, surface.centre_w).rotation_w


def duration_bounds(sch: Schedule, problem: CycleProblem, eps: float | None = None) -> np.ndarray:
    """(3S, 2) [lo, hi] per phase: the TO's bounds, for LG-RHP intersected with
    (1 - eps) T* .. (1 + eps) T* on the executed step."""
    base = phase_duration_bounds(sch.num_steps)
    if problem.objective is not None and eps is not None:
        t = np.clip(np.asarray(problem.objective.phase_durations_s, dtype=float), base[:3, 0], base[:3, 1])
        lo = np.maximum(base[:3, 0], (1 - eps) * t)
        hi = np.minimum(base[:3, 1], (1 + eps) * t)
        if np.any(lo > hi):
            raise ValueError(f"local objective durations {np.round(t, 3)} leave no feasible box with eps={eps}")
        base[:3] = np.column_stack([lo, hi])
    return base


def foot_of_foothold(problem: CycleProblem, j: int) -> int:
    other = RIGHT if problem.swing_foot == LEFT else LEFT
    return problem.swing_foot if j % 2 == 0 else other


def foothold_surfaces(sch: Schedule, problem: CycleProblem) -> dict[int, ContactSurface]:
    other = RIGHT if problem.swing_foot == LEFT else LEFT
    out = {0: problem.foot_surfaces[problem.swing_foot], 1: problem.foot_surfaces[other]}
    for s, surf in enumerate(problem.step_surfaces):
        out[sch.landing_foothold(s)] = surf
    return out


def parameter_vector(to, problem: CycleProblem) -> np.ndarray:
    """The NLP's parameter vector for ``problem`` (``to``: a :class:`~.formulation.CompiledTO`)."""
    sch = to.sch
    if len(problem.step_surfaces) != sch.num_steps:
        raise ValueError(f"{to.form.name} plans {sch.num_steps} steps, got {len(problem.step_surfaces)} surfaces")
    other = RIGHT if problem.swing_foot == LEFT else LEFT
    surfaces = foothold_surfaces(sch, problem)
    values = {
        "x0": np.asarray(problem.x0, dtype=float),
        "p_start": np.column_stack([problem.foot_pos_w[problem.swing_foot], problem.foot_pos_w[other]]).ravel(order="F"),
        "rotations": np.column_stack([surface_frame(surfaces[j]).ravel(order="F")
                                      for j in range(sch.num_footholds)]).ravel(order="F"),
        "mirror": np.array([1.0 if foot_of_foothold(problem, j) == LEFT else -1.0 for j in range(sch.num_footholds)]),
        "offsets": np.array([surfaces[sch.landing_foothold(s)].offset_m for s in range(sch.num_steps)]),
    }
    ea, eb = [], []
    for s in range(sch.num_steps):
        a, bb = surfaces[sch.landing_foothold(s)].edge_halfspaces()
        if problem.step_edge_margins_m is not None:  # edges whose neighbour rises: the corners stay further in
            bb = bb - np.asarray(problem.step_edge_margins_m[s], dtype=float)
        ea.append(a.ravel(order="F"))
        eb.append(bb)
    values["edge_a"] = np.column_stack(ea).ravel(order="F")
    values["edge_b"] = np.column_stack(eb).ravel(order="F")
    if to.form.terminal == "goal":
        values["goal"] = np.asarray(problem.goal_state, dtype=float)
    else:
        if problem.objective is None:
            raise ValueError("LG-RHP needs a local objective")
        values["target_state"] = np.asarray(problem.objective.target_state, dtype=float)
        values["target_contact"] = np.asarray(problem.objective.contact_pos_w, dtype=float)
    out = np.zeros(to.builder.num_parameters)
    for name, block in to.builder.parameters.items():
        out[block.slice] = values[name]
    return out
