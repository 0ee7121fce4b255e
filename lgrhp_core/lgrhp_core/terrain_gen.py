"""Seeded generators of the terrain families of docs/design.md.

Two columns of patches (left y in [0, W], right y in [-W, 0]), each patch L long in x.
Patch k of a column is centred at x = k L; the start patches (k = 0) are flat, every other
patch is tilted about a random horizontal axis by a slope drawn from the family's range,
its plane passing through its centre at z = 0. Feet alternate, left first: step 2j-1 puts
the left foot on left patch j, step 2j the right foot on right patch j.

- flat: all patches flat.
- CS1: moderate slopes, 5-12 deg.
- CS2: moderate slopes with one large 17-25 deg slope at a step drawn from large_slope_step,
  tilted about the lateral axis so that it runs downhill forward (the paper's case).
- CS2-any: the same with the large slope tilted about a random horizontal axis. A seed gives the
  same random draws in both (CS2 overrides the large slope's axis after drawing it), so CS2 and
  CS2-any terrains of one seed differ only in the large slope's direction.
"""
from __future__ import annotations

import numpy as np

from lgrhp_core import LEFT, RIGHT
from lgrhp_core.config import load_config
from lgrhp_core.terrain import ContactSurface, Terrain

FAMILIES = ("flat", "CS1", "CS2", "CS2-any")
#: axis angles (from +x) of the large slope per ``large_slope_downhill``: a tilt about +y by a
#: positive slope leans the normal toward +x, i.e. lowers the front edge
LARGE_SLOPE_AXIS_RAD = {"forward": np.pi / 2}

# Extra patches beyond the last step so that a 3-step prediction horizon always has surfaces.
PREDICTION_MARGIN_STEPS = 4


def tilted_patch(centre_xy: tuple[float, float], length_m: float, width_m: float,
                 slope_rad: float, axis_angle_rad: float, surface_id: int) -> ContactSurface:
    """A patch whose projection is the axis-aligned rectangle around ``centre_xy``, tilted by
    ``slope_rad`` about the horizontal axis at angle ``axis_angle_rad`` from x, through its
    centre at z = 0. Vertices: rear-right, front-right, front-left, rear-left."""
    cx, cy = centre_xy
    axis = np.array([np.cos(axis_angle_rad), np.sin(axis_angle_rad), 0.0])
    # Rodrigues: rotate e_z about axis by slope
    ez = np.array([0.0, 0.0, 1.0])
    n = ez * np.cos(slope_rad) + np.cross(axis, ez) * np.sin(slope_rad) + axis * (axis @ ez) * (1 - np.cos(slope_rad))
    hx, hy = length_m / 2, width_m / 2
    xy = np.array([[cx - hx, cy - hy], [cx + hx, cy - hy], [cx + hx, cy + hy], [cx - hx, cy + hy]])
    z = -(n[0] * (xy[:, 0] - cx) + n[1] * (xy[:, 1] - cy)) / n[2]
    return ContactSurface(np.column_stack([xy, z]), surface_id)


def generate_terrain(family: str, seed: int, num_steps: int | None = None,
                     com_height_m: float = 0.8) -> Terrain:
    """A seeded terrain of ``family`` (:data:`FAMILIES`) with ``num_steps`` steps (the
    family's default when None). The goal is ``goal_distance_m`` ahead at ``com_height_m``."""
    cfg = load_config()["terrain"]
    if family not in cfg["families"]:
        raise ValueError(f"unknown terrain family {family!r}; known: {', '.join(cfg['families'])}")
    fam = cfg["families"][family]
    steps = int(num_steps if num_steps is not None else fam["num_steps"])
    if steps < 1:
        raise ValueError(f"num_steps must be >= 1, got {steps}")
    rng = np.random.default_rng(seed)
    length, width = float(cfg["patch_length_m"]), float(cfg["patch_width_m"])
    lo, hi = np.radians(fam["slope_deg"])
    large_step = None
    if "large_slope_deg" in fam:
        a, b = fam["large_slope_step"]
        large_step = int(rng.integers(a, min(b, steps) + 1))

    total_steps = steps + PREDICTION_MARGIN_STEPS
    patches_per_column = (total_steps + 1) // 2 + 1
    surfaces: list[ContactSurface] = []
    index: dict[tuple[int, int], int] = {}
    for k in range(patches_per_column):
        for foot, cy in ((LEFT, width / 2), (RIGHT, -width / 2)):
            step = 2 * k - 1 if foot == LEFT else 2 * k
            slope = 0.0
            if k > 0:
                slope = float(rng.uniform(lo, hi))
                if step == large_step:
                    slope = float(np.radians(rng.uniform(*fam["large_slope_deg"])))
            axis_angle = float(rng.uniform(0.0, 2 * np.pi)) if k > 0 else 0.0
            if step == large_step and "large_slope_downhill" in fam:
                axis_angle = float(LARGE_SLOPE_AXIS_RAD[fam["large_slope_downhill"]])
            index[(foot, k)] = len(surfaces)
            surfaces.append(tilted_patch((k * length, cy), length, width, slope, axis_angle, len(surfaces)))
    sequence = [(LEFT, index[(LEFT, 0)]), (RIGHT, index[(RIGHT, 0)])]
    for step in range(1, total_steps + 1):
        foot = LEFT if step % 2 == 1 else RIGHT
        k = (step + 1) // 2
        sequence.append((foot, index[(foot, k)]))
    return Terrain(
        surfaces=surfaces,
        sequence=sequence,
        goal_com_pos_w=np.array([float(cfg["goal_distance_m"]), 0.0, com_height_m]),
        name=f"{family}_{seed:05d}",
        family=family,
        seed=seed,
        episode_steps=steps,
    )


def episode_window(terrain: Terrain) -> tuple[int, int]:
    """(first cycle, number of cycles) of the episode that is evaluated on a terrain.

    CS2: the ``window_cycles`` cycles around the landing on the large slope, starting
    ``window_cycles_before`` cycles before it (the paper's "6 cycles around the large
    slope"); every other family: the whole episode from cycle 0. Cycle c lands on
    ``terrain.sequence[2 + c]``.
    """
    fam = load_config()["terrain"]["families"].get(terrain.family, {})
    if "large_slope_deg" not in fam:
        return 0, terrain.episode_steps
    first = max(0, large_slope_cycle(terrain) - int(fam["window_cycles_before"]))
    return first, min(int(fam["window_cycles"]), terrain.episode_steps - first)


def large_slope_cycle(terrain: Terrain) -> int:
    """The cycle whose step lands on the steepest surface of the episode (cycle c lands on
    ``terrain.sequence[2 + c]``)."""
    landing_slopes = [terrain.surface(sid).slope_deg for _, sid in terrain.sequence[2:2 + terrain.episode_steps]]
    return int(np.argmax(landing_slopes))


# Downhill directions of a slope relative to the foot that stands on it; the bins are 90 deg wide.
DOWNHILL_DIRECTIONS = ("forward", "inward", "backward", "outward")


def downhill_direction(terrain: Terrain, step_index: int) -> tuple[float, str]:
    """Where the surface of ``terrain.sequence[step_index]`` slopes down, seen from its foot:
    (azimuth [deg] of the downhill direction from +x, positive towards the foot's outside, i.e.
    away from the other foot's column; its bin in :data:`DOWNHILL_DIRECTIONS`).

    Why it matters: on a slope steeper than atan(mu) the contact force cannot be vertical, so
    while that foot stands alone the CoM is pushed downhill; outward is away from the other foot.
    """
    foot, sid = terrain.sequence[step_index]
    n = terrain.surface(sid).normal_w  # leans towards the downhill side
    outward = 1.0 if foot == LEFT else -1.0  # left column at y > 0
    azimuth = float(np.degrees(np.arctan2(outward * n[1], n[0])))
    bins = {"forward": abs(azimuth) < 45.0, "outward": 45.0 <= azimuth < 135.0,
            "inward": -135.0 < azimuth <= -45.0}
    return azimuth, next((name for name, inside in bins.items() if inside), "backward")


def cycle_start_surfaces(terrain: Terrain, cycle: int) -> tuple[dict[int, int], list[int]]:
    """(surface id under each foot, the surfaces still to step on) at the start of ``cycle``
    when every step so far landed on its pre-assigned surface."""
    placed = terrain.sequence[:2 + cycle]
    under = {foot: sid for foot, sid in placed}  # the last placement of each foot wins
    return under, [sid for _, sid in terrain.sequence[2 + cycle:]]
