"""A centroidal plan: self-contained (everything the plan checker and the controller need)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Plan:
    """A centroidal plan, world frame. K = num knots, S = steps.

    ``knot_times_s`` (K,), ``com_pos_w``/``com_vel_w``/``ang_mom_w`` (K, 3),
    ``contact_pos_w``/``contact_force_w`` (K, 8, 3) left corners 0-3 then right 4-7, the force
    at knot k acting over interval k (the last knot repeats the last interval),
    ``contact_surface_ids`` (K, 2) [left, right] (-1 in swing), ``phase_durations_s`` (3S,),
    ``foot_pos_w`` (2+S, 3) / ``foot_ids`` (2+S,) / ``foot_surface_ids`` (2+S,): the start
    feet (step-0 swing foot first) then each landing.
    """

    knot_times_s: np.ndarray
    com_pos_w: np.ndarray
    com_vel_w: np.ndarray
    ang_mom_w: np.ndarray
    contact_pos_w: np.ndarray
    contact_force_w: np.ndarray
    contact_surface_ids: np.ndarray
    phase_durations_s: np.ndarray
    foot_pos_w: np.ndarray
    foot_ids: np.ndarray
    foot_surface_ids: np.ndarray
    knots_per_phase: int
    mass_kg: float
    swing_foot: int
    cost: float = float("nan")
    num_executed_steps: int = 1
    extras: dict = field(default_factory=dict)

    @property
    def num_steps(self) -> int:
        return len(self.phase_durations_s) // 3

    @property
    def num_knots(self) -> int:
        return len(self.knot_times_s)

    def state(self, knot: int) -> np.ndarray:
        """x = [c, c_dot, L] (9,) at a knot."""
        return np.concatenate([self.com_pos_w[knot], self.com_vel_w[knot], self.ang_mom_w[knot]])

    @property
    def executed_end_knot(self) -> int:
        return 3 * self.knots_per_phase * self.num_executed_steps

    @property
    def executed_duration_s(self) -> float:
        return float(np.sum(self.phase_durations_s[: 3 * self.num_executed_steps]))
