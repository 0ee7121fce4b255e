"""Contact-foot frames: origin at the stance foot, axes aligned with its surface.

The frame of a surface has z = the surface's unit normal and x = its first border
r1 = v1 - v0 (for generated patches: the walking direction, in the plane), y = z x x.
Because both axes come from the surface's geometry, coordinates in this frame are unchanged
when the whole scene is moved by a rigid translation and rotated about the vertical axis.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lgrhp_core.terrain import ContactSurface


@dataclass(frozen=True)
class ContactFrame:
    """``rotation_w`` (3, 3): columns are the frame's x, y, z axes in the world frame;
    ``origin_w`` (3,) [m]."""

    origin_w: np.ndarray
    rotation_w: np.ndarray

    @classmethod
    def on_surface(cls, surface: ContactSurface, origin_w: np.ndarray) -> "ContactFrame":
        z = surface.normal_w
        r1, _ = surface.borders_w
        x = r1 - (r1 @ z) * z
        x /= np.linalg.norm(x)
        y = np.cross(z, x)
        return cls(np.asarray(origin_w, dtype=float), np.column_stack([x, y, z]))

    def point_to_frame(self, p_w: np.ndarray) -> np.ndarray:
        """World points (..., 3) -> frame coordinates (..., 3)."""
        return (np.asarray(p_w) - self.origin_w) @ self.rotation_w

    def point_to_world(self, p_f: np.ndarray) -> np.ndarray:
        return np.asarray(p_f) @ self.rotation_w.T + self.origin_w

    def vector_to_frame(self, v_w: np.ndarray) -> np.ndarray:
        """Free vectors (velocities, momenta) (..., 3): rotation only."""
        return np.asarray(v_w) @ self.rotation_w

    def vector_to_world(self, v_f: np.ndarray) -> np.ndarray:
        return np.asarray(v_f) @ self.rotation_w.T
