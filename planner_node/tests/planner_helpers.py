"""Planner test helpers."""
from __future__ import annotations

import json
from typing import Callable

import numpy as np

from lgrhp_core.terrain import Terrain
from lgrhp_core.terrain_gen import generate_terrain, tilted_patch


def terrain_with_step_slope(slope_deg: float, axis_deg: float = 90.0) -> Terrain:
    """A CS1 terrain whose first step lands on a patch of exactly ``slope_deg``."""
    t = generate_terrain("CS1", 0)
    foot, sid = t.sequence[2]
    s = t.surfaces[sid]
    patch = tilted_patch((s.centre_w[0], s.centre_w[1]), 0.575, 1.0, np.radians(slope_deg), np.radians(axis_deg), sid)
    surfaces = list(t.surfaces)
    surfaces[sid] = patch
    return Terrain(surfaces, t.sequence, t.goal_com_pos_w, "step_slope", "CS1", 0, t.episode_steps)


def under_config_patch(monkeypatch, patch: dict, make: Callable[[], object]) -> object:
    """``make()`` with ``patch`` merged into the configuration (LGRHP_CONFIG_PATCH), the
    configuration's cache cleared before and after, so no other test sees the patch."""
    import lgrhp_core.config as config

    monkeypatch.setenv(config.PATCH_ENV, json.dumps(patch))
    config.load_config.cache_clear()
    try:
        return make()
    finally:
        monkeypatch.delenv(config.PATCH_ENV)
        config.load_config.cache_clear()
