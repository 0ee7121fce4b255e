"""The inputs of one cycle's TO: start state, feet, surfaces of the steps, objective."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from lgrhp_core import LEFT, RIGHT
from lgrhp_core.terrain import ContactSurface


@dataclass(frozen=True)
class LocalObjective:
    """The oracle's output in the world frame: x* (9,) = [c, c_dot, L], p* (3,), T* (3,)."""

    target_state: np.ndarray
    contact_pos_w: np.ndarray
    phase_durations_s: np.ndarray

    def validate(self, surface: ContactSurface, duration_bounds: np.ndarray, tol_m: float = 0.02) -> None:
        """Raise ValueError naming the fault: NaN, a contact off the target surface, durations
        outside the TO's bounds ((3, 2) [lo, hi] per phase)."""
        for name, arr, n in (("target state", self.target_state, 9), ("contact", self.contact_pos_w, 3),
                             ("phase durations", self.phase_durations_s, 3)):
            a = np.asarray(arr, dtype=float)
            if a.shape != (n,):
                raise ValueError(f"local objective: {name} has shape {a.shape}, expected ({n},)")
            if not np.all(np.isfinite(a)):
                raise ValueError(f"local objective: {name} has NaN or infinite values: {a}")
        if not surface.contains(self.contact_pos_w, tol_m=tol_m):
            raise ValueError(f"local objective: contact {np.round(self.contact_pos_w, 3)} is not on surface {surface.surface_id}")
        lo, hi = duration_bounds[:, 0], duration_bounds[:, 1]
        t = np.asarray(self.phase_durations_s)
        if np.any(t < lo - 1e-6) or np.any(t > hi + 1e-6):  # the solver may relax bounds by ~1e-8
            raise ValueError(f"local objective: phase durations {np.round(t, 3)} outside the bounds {duration_bounds.tolist()}")


@dataclass
class CycleProblem:
    """One cycle: plan ``len(step_surfaces)`` steps from ``x0``.

    ``x0`` (9,) world frame; ``foot_pos_w`` {LEFT, RIGHT: (3,)} sole centres and
    ``foot_surfaces`` {LEFT, RIGHT: ContactSurface} they stand on; ``swing_foot`` the foot
    that moves in step 0 (feet then alternate); ``step_surfaces`` the landing surface of each
    planned step; ``goal_state`` (9,) the baseline's terminal target; ``objective`` the
    LG-RHP local objective (None for the baseline).
    """

    x0: np.ndarray
    foot_pos_w: dict[int, np.ndarray]
    foot_surfaces: dict[int, ContactSurface]
    swing_foot: int
    step_surfaces: list[ContactSurface]
    goal_state: np.ndarray = field(default_factory=lambda: np.zeros(9))
    objective: LocalObjective | None = None

    def foot_of_step(self, step: int) -> int:
        return self.swing_foot if step % 2 == 0 else (RIGHT if self.swing_foot == LEFT else LEFT)

    def validate(self) -> None:
        x0 = np.asarray(self.x0, dtype=float)
        if x0.shape != (9,) or not np.all(np.isfinite(x0)):
            raise ValueError(f"start state must be 9 finite numbers, got {x0}")
        for foot, p in self.foot_pos_w.items():
            if not np.all(np.isfinite(p)):
                raise ValueError(f"foot {foot} position is not finite: {p}")
