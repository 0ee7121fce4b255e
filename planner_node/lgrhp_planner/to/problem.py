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
    # per step (4,) [m]: how much further than planner.foot_edge_margin_m the landing foot's corners
    # stay from each edge of its surface (planner.edge_rise_margin); None: no more
    step_edge_margins_m: list[np.ndarray] | None = None

    def foot_of_step(self, step: int) -> int:
        return self.swing_foot if step % 2 == 0 else (RIGHT if self.swing_foot == LEFT else LEFT)

    def validate(self) -> None:
        x0 = np.asarray(self.x0, dtype=float)
        if x0.shape != (9,) or not np.all(np.isfinite(x0)):
            raise ValueError(f"start state must be 9 finite numbers, got {x0}")
        for foot, p in self.foot_pos_w.items():
            if not np.all(np.isfinite(p)):
                raise ValueError(f"foot {foot} position is not finite: {p}")


def edge_rise_settings(planner_cfg: dict) -> dict:
    """``planner.edge_rise_margin`` as {per_rise, max_m} (floats; absent: off)."""
    raw = planner_cfg.get("edge_rise_margin", {})
    settings = {"per_rise": float(raw.get("per_rise", 0.0)), "max_m": float(raw.get("max_m", 0.0))}
    if settings["per_rise"] < 0.0 or settings["max_m"] < 0.0:
        raise ValueError(f"planner.edge_rise_margin = {raw} must not be negative")
    return settings


def edge_rise_margins(terrain, surface_ids) -> list[np.ndarray] | None:
    """Per landing surface (4,) [m] the extra edge margin of ``planner.edge_rise_margin``: at each
    edge min(max_m, per_rise x how far the neighbour beyond it rises); None when it is off."""
    from lgrhp_core.config import load_config

    settings = edge_rise_settings(load_config()["planner"])
    if settings["per_rise"] == 0.0 or settings["max_m"] == 0.0:
        return None
    return [np.minimum(settings["max_m"], settings["per_rise"] * terrain.edge_rises_m(s)) for s in surface_ids]
