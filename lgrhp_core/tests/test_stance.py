"""Start footholds shared by planner and simulator."""
from __future__ import annotations

import numpy as np


def test_initial_feet_stand_on_the_start_surfaces_at_the_reference_spacing():
    from lgrhp_core import LEFT, RIGHT
    from lgrhp_core.stance import initial_feet
    from lgrhp_core.talos import load_talos
    from lgrhp_core.terrain_gen import generate_terrain

    talos = load_talos()
    soles = talos.sole_placements(talos.q_reference)
    spacing = abs(soles[LEFT].translation[1] - soles[RIGHT].translation[1])
    for family in ("flat", "CS1", "CS2"):
        terrain = generate_terrain(family, 3)
        feet, surfaces = initial_feet(terrain)
        assert surfaces == {foot: sid for foot, sid in terrain.sequence[:2]}
        for foot in (LEFT, RIGHT):
            surface = terrain.surface(surfaces[foot])
            assert surface.contains(feet[foot], tol_m=1e-9)
            assert feet[foot][0] == surface.centre_w[0]
        assert np.isclose(feet[LEFT][1] - feet[RIGHT][1], spacing)
        assert np.isclose(feet[LEFT][1] + feet[RIGHT][1], 0.0)
