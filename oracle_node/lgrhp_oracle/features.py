"""The oracle's inputs and outputs in the contact-foot frame (feature spec version 1).

Frame: origin at the stance foot (the foot that does not swing in the cycle), axes of its
surface (:class:`lgrhp_core.frames.ContactFrame`): features do not change when the whole
scene is translated and rotated about the vertical.

Input (``input_size``): swing foot one-hot (2: left, right), x0 = [c, c_dot, L] (9), the left
and right foot positions (6), the 2 standing surfaces and the next ``num_next`` surfaces as 4
vertices each (12 per surface), the goal CoM position (3).
Output (14): x* (9) in the frame, (a1, a2) of p* on the target surface (the first next
surface: p* = v0 + a1 (v1 - v0) + a2 (v3 - v0)), T* (3) [s].

Training data is doubled by the left/right reflection of every sample (:func:`mirrored_sample`).
"""
from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np

from lgrhp_core import LEFT, RIGHT
from lgrhp_core.frames import ContactFrame
from lgrhp_core.terrain import ContactSurface

FEATURE_SPEC_VERSION = 1
#: surfaces ahead the oracle sees: the landing surface plus 3 more (the PH of the ground-truth planner)
NEXT_SURFACES = 4
OUTPUT_SIZE = 14


def input_size(num_next: int) -> int:
    return 2 + 9 + 6 + 12 * (2 + num_next) + 3


@dataclass(frozen=True)
class OracleInput:
    """One cycle's inputs in the world frame. ``stand_surfaces_w`` (2, 4, 3) [left, right],
    ``next_surfaces_w`` (n, 4, 3), ``foot_pos_w`` (2, 3) [left, right]."""

    swing_foot: int
    x0: np.ndarray
    foot_pos_w: np.ndarray
    stand_surfaces_w: np.ndarray
    next_surfaces_w: np.ndarray
    goal_com_pos_w: np.ndarray
    # the terrain's already validated surfaces [left, right, target], when known: building and
    # validating them again was most of the inference time
    surfaces: tuple[ContactSurface, ...] | None = field(default=None, compare=False)

    def frame(self) -> ContactFrame:
        return self._frame

    def target_surface(self) -> ContactSurface:
        return self._target

    @functools.cached_property
    def _frame(self) -> ContactFrame:
        stance = RIGHT if self.swing_foot == LEFT else LEFT
        surface = self.surfaces[stance] if self.surfaces else ContactSurface(self.stand_surfaces_w[stance])
        return ContactFrame.on_surface(surface, self.foot_pos_w[stance])

    @functools.cached_property
    def _target(self) -> ContactSurface:
        return self.surfaces[2] if self.surfaces else ContactSurface(self.next_surfaces_w[0])


def input_features(inp: OracleInput) -> np.ndarray:
    """(input_size,) features of one cycle."""
    f = inp.frame()
    x0 = np.asarray(inp.x0, dtype=float)
    one_hot = np.eye(2)[inp.swing_foot]
    surfaces = np.concatenate([inp.stand_surfaces_w, inp.next_surfaces_w], axis=0)
    return np.concatenate([
        one_hot,
        f.point_to_frame(x0[0:3]), f.vector_to_frame(x0[3:6]), f.vector_to_frame(x0[6:9]),
        f.point_to_frame(inp.foot_pos_w).ravel(),
        f.point_to_frame(surfaces).ravel(),
        f.point_to_frame(inp.goal_com_pos_w),
    ])


def output_targets(inp: OracleInput, target_state: np.ndarray, contact_w: np.ndarray, durations_s: np.ndarray) -> np.ndarray:
    """(14,) training targets from a world-frame local objective."""
    f = inp.frame()
    x = np.asarray(target_state, dtype=float)
    a1, a2 = inp.target_surface().coords_from_point(contact_w)
    return np.concatenate([f.point_to_frame(x[0:3]), f.vector_to_frame(x[3:6]), f.vector_to_frame(x[6:9]),
                           [a1, a2], np.asarray(durations_s, dtype=float)])


def decode_outputs(inp: OracleInput, out: np.ndarray, duration_bounds: np.ndarray):
    """World-frame (x*, p*, T*) from a network output, with a1, a2 clamped to [0, 1] and
    durations to ``duration_bounds`` (3, 2)."""
    f = inp.frame()
    out = np.asarray(out, dtype=float)
    x = np.concatenate([f.point_to_world(out[0:3]), f.vector_to_world(out[3:6]), f.vector_to_world(out[6:9])])
    a1, a2 = np.clip(out[9:11], 0.0, 1.0)
    contact = inp.target_surface().point_from_coords(a1, a2)
    durations = np.clip(out[11:14], duration_bounds[:, 0], duration_bounds[:, 1])
    return x, contact, durations


# Reflection y -> -y of world-frame quantities: positions and velocities flip y; the angular
# momentum is a pseudo-vector (L -> det(R) R L), so its x and z flip instead.
_REFLECT_VECTOR = np.array([1.0, -1.0, 1.0])
_REFLECT_STATE = np.array([1.0, -1.0, 1.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0])
# After the reflection the vertices run clockwise; reversed from the old rear-left vertex they are
# again counter-clockwise and start rear-right, as the terrain generator orders them.
_REFLECTED_VERTEX_ORDER = [3, 2, 1, 0]


def reflect_surfaces(vertices_w: np.ndarray) -> np.ndarray:
    """Surfaces (..., 4, 3) reflected y -> -y, in the generator's vertex order."""
    return (np.asarray(vertices_w, dtype=float) * _REFLECT_VECTOR)[..., _REFLECTED_VERTEX_ORDER, :]


def mirrored_sample(inp: OracleInput, target_state: np.ndarray, contact_w: np.ndarray, durations_s: np.ndarray):
    """The left/right mirror image of a world-frame sample: (OracleInput, target_state (9,),
    contact_w (3,), durations_s (3,)) of the scene reflected y -> -y, the feet swapped.

    Talos, its CoM polytopes (the right foot's is the left's mirror image) and the TO are
    left/right symmetric, so the mirror image of a ground-truth cycle is the ground truth's
    cycle on the mirrored terrain: an exact extra sample."""
    swap = [RIGHT, LEFT]
    mirrored = OracleInput(
        swing_foot=RIGHT if inp.swing_foot == LEFT else LEFT,
        x0=np.asarray(inp.x0, dtype=float) * _REFLECT_STATE,
        foot_pos_w=np.asarray(inp.foot_pos_w, dtype=float)[swap] * _REFLECT_VECTOR,
        stand_surfaces_w=reflect_surfaces(np.asarray(inp.stand_surfaces_w)[swap]),
        next_surfaces_w=reflect_surfaces(inp.next_surfaces_w),
        goal_com_pos_w=np.asarray(inp.goal_com_pos_w, dtype=float) * _REFLECT_VECTOR)
    return (mirrored, np.asarray(target_state, dtype=float) * _REFLECT_STATE,
            np.asarray(contact_w, dtype=float) * _REFLECT_VECTOR, np.asarray(durations_s, dtype=float).copy())


def input_from_start(start, terrain, num_next: int) -> OracleInput:
    """The OracleInput of a cycle start (lgrhp_core.cycle.CycleStart) on a terrain; raises
    ValueError naming the fault (NaN state, unknown surface, too few next surfaces)."""
    x0 = np.asarray(start.x0, dtype=float)
    if x0.shape != (9,) or not np.all(np.isfinite(x0)):
        raise ValueError(f"cycle {start.cycle}: start state is not 9 finite numbers: {x0}")
    for foot in (LEFT, RIGHT):
        if not np.all(np.isfinite(start.foot_pos_w[foot])):
            raise ValueError(f"cycle {start.cycle}: foot position is not finite")
    ids = [start.foot_surface_ids[LEFT], start.foot_surface_ids[RIGHT], *start.next_surface_ids[:num_next]]
    for sid in ids:
        if not 0 <= sid < len(terrain.surfaces):
            raise ValueError(f"cycle {start.cycle}: unknown surface {sid} (terrain {terrain.name} has {len(terrain.surfaces)})")
    if len(start.next_surface_ids) < num_next:
        raise ValueError(f"cycle {start.cycle}: {len(start.next_surface_ids)} next surfaces, the oracle needs {num_next}")
    surfaces = [terrain.surface(s) for s in ids]
    return OracleInput(int(start.swing_foot), x0, np.array([start.foot_pos_w[LEFT], start.foot_pos_w[RIGHT]], dtype=float),
                       np.array([s.vertices_w for s in surfaces[:2]]), np.array([s.vertices_w for s in surfaces[2:]]),
                       np.asarray(start.goal_com_pos_w, dtype=float), surfaces=tuple(surfaces[:3]))
