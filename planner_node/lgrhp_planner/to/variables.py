"""Variable sets of the TO. Shapes: states (9, K) knots, forces per phase and foothold
(12, N_k) (4 corners x 3 components, world frame [N]), durations (3S,) [s], footholds (3, S) [m]."""
from __future__ import annotations

import numpy as np

from lgrhp_planner.to.nlp import NlpBuilder
from lgrhp_planner.to.schedule import Schedule


def centroidal_states(b: NlpBuilder, sch: Schedule, momentum_bound: float):
    """x_k = [c, c_dot, L] at each knot; L boxed to +-momentum_bound."""
    lb = np.tile(np.r_[[-np.inf] * 6, [-momentum_bound] * 3], (sch.num_knots, 1)).T
    return b.variable("x", (9, sch.num_knots), lb=lb.T.ravel(), ub=-lb.T.ravel())


def contact_forces(b: NlpBuilder, sch: Schedule, force_limit_n: float) -> dict:
    """{(phase, foothold): (12, N_k)}; only feet in contact get force variables, so a
    swinging foot's force is zero by construction."""
    forces = {}
    for q in range(sch.num_phases):
        for j in sch.contacts(q):
            forces[(q, j)] = b.variable(f"f_q{q}_j{j}", (12, sch.knots_per_phase), lb=-force_limit_n, ub=force_limit_n)
    return forces


def phase_durations(b: NlpBuilder, sch: Schedule):
    """Bounds are set per cycle (solve-time lbx/ubx)."""
    return b.variable("T", (sch.num_phases,), lb=0.0, ub=np.inf)


def footholds(b: NlpBuilder, sch: Schedule):
    """Landing sole centre of each step, world frame."""
    return b.variable("p", (3, sch.num_steps))
