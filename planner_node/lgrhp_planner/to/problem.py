"""The inputs of one cycle's TO: start state, feet, surfaces of the steps, objective."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from lgrhp_core import LEFT, RIGHT
from lgrhp_core.cycle import LocalObjective
from lgrhp_core.terrain import ContactSurface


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
