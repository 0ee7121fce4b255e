"""Where the robot stands at the start of an episode, shared by planner, oracle and simulator."""
from __future__ import annotations

import numpy as np

from lgrhp_core import LEFT, RIGHT
from lgrhp_core.talos import load_talos
from lgrhp_core.terrain import Terrain


def initial_feet(terrain: Terrain) -> tuple[dict[int, np.ndarray], dict[int, int]]:
    """The start footholds: ({LEFT, RIGHT: sole centre (3,) [m] world}, {LEFT, RIGHT: surface id}).

    Each foot stands on its start surface (sequence entries 0 and 1) at the surface centre's x,
    at y = +-half the reference posture's sole spacing (about the start surfaces' shared edge
    line y = 0), with z on the surface plane.
    """
    talos = load_talos()
    soles = talos.sole_placements(talos.q_reference)
    half_width = 0.5 * abs(soles[LEFT].translation[1] - soles[RIGHT].translation[1])
    feet, surfaces = {}, {}
    for foot, sid in terrain.sequence[:2]:
        surf = terrain.surface(sid)
        side = 1.0 if foot == LEFT else -1.0
        guess = np.array([surf.centre_w[0], side * half_width, 0.0])
        guess[2] = (surf.offset_m - surf.normal_w[:2] @ guess[:2]) / surf.normal_w[2]
        feet[foot], surfaces[foot] = guess, sid
    return feet, surfaces


def initial_start(terrain: Terrain):
    """The CycleStart of cycle 0 offline: both feet on their start surfaces (:func:`initial_feet`),
    the CoM above their midpoint at the reference height, at rest; the budget is the nominal step."""
    from lgrhp_core.config import load_config
    from lgrhp_core.cycle import CycleStart

    talos = load_talos()
    feet, surfaces = initial_feet(terrain)
    mid = 0.5 * (feet[LEFT] + feet[RIGHT])
    x0 = np.r_[mid + np.array([0, 0, talos.reference_com_height_m()]), np.zeros(6)]
    first_foot = terrain.sequence[2][0] if len(terrain.sequence) > 2 else LEFT
    nominal = float(sum(load_config()["planner"]["nominal_phase_durations_s"]))
    return CycleStart(0, first_foot, x0, feet, surfaces, [sid for _, sid in terrain.sequence[2:]], nominal,
                      terrain.goal_com_pos_w.copy())
