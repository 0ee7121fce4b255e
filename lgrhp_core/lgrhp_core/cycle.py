"""The data of one RHP cycle, shared by planner, oracle and analysis (mirrors lgrhp_msgs):
the cycle's start, the oracle's local objective, the cycle's report."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lgrhp_core.terrain import ContactSurface

ONLINE, TIMEOUT, FAILED = 0, 1, 2


def phase_duration_bounds(num_steps: int = 1) -> np.ndarray:
    """(3 num_steps, 2) [lo, hi] [s] per phase (pre-swing, swing, landing of each step), from the config."""
    from lgrhp_core.config import load_config

    pc = load_config()["planner"]
    return np.array([pc["double_support_s"], pc["swing_s"], pc["double_support_s"]] * num_steps, dtype=float)
STATUS_NAMES = {ONLINE: "ONLINE", TIMEOUT: "TIMEOUT", FAILED: "FAILED"}


@dataclass
class CycleStart:
    """What a cycle plans from (mirrors lgrhp_msgs/CycleStart)."""

    cycle: int
    swing_foot: int
    x0: np.ndarray
    foot_pos_w: dict[int, np.ndarray]
    foot_surface_ids: dict[int, int]
    next_surface_ids: list[int]
    time_budget_s: float
    goal_com_pos_w: np.ndarray
    # simulated times [s] in the graph's closed loop (0 offline): the measurement the cycle plans
    # from, and its deadline = when its step starts (time_budget_s = deadline_s - stamp_s)
    stamp_s: float = 0.0
    deadline_s: float = 0.0
    # the share of the measured deviation carried into x0 (lgrhp_planner.online; 1 offline)
    deviation_scale: float = 1.0

    def to_dict(self) -> dict:
        """The JSON form (the evaluation's ground-truth cache); the graph's times only when set."""
        d = {"cycle": int(self.cycle), "swing_foot": int(self.swing_foot), "x0": [float(v) for v in self.x0],
             "foot_pos_w": {str(k): [float(x) for x in v] for k, v in self.foot_pos_w.items()},
             "foot_surface_ids": {str(k): int(v) for k, v in self.foot_surface_ids.items()},
             "next_surface_ids": [int(s) for s in self.next_surface_ids], "time_budget_s": float(self.time_budget_s),
             "goal_com_pos_w": [float(v) for v in self.goal_com_pos_w]}
        if self.stamp_s or self.deadline_s or self.deviation_scale != 1.0:
            d.update(stamp_s=float(self.stamp_s), deadline_s=float(self.deadline_s),
                     deviation_scale=float(self.deviation_scale))
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "CycleStart":
        return cls(int(d["cycle"]), int(d["swing_foot"]), np.array(d["x0"], dtype=float),
                   {int(k): np.array(v, dtype=float) for k, v in d["foot_pos_w"].items()},
                   {int(k): int(v) for k, v in d["foot_surface_ids"].items()}, [int(s) for s in d["next_surface_ids"]],
                   float(d["time_budget_s"]), np.array(d["goal_com_pos_w"], dtype=float),
                   float(d.get("stamp_s", 0.0)), float(d.get("deadline_s", 0.0)), float(d.get("deviation_scale", 1.0)))


@dataclass
class CycleReport:
    """Mirrors lgrhp_msgs/CycleReport."""

    cycle: int
    method: str
    horizon_steps: int
    swing_foot: int
    status: int
    time_budget_s: float
    oracle_time_s: float
    solve_time_s: float
    total_time_s: float
    solver: str
    solver_status: str
    iterations: int
    cost: float
    message: str = ""
    # simulated times [s] in the graph's closed loop (0 offline): the cycle's measurement, its
    # deadline (when its step starts) and when its plan became usable (0: no plan)
    start_time_s: float = 0.0
    deadline_s: float = 0.0
    ready_time_s: float = 0.0

    @property
    def status_name(self) -> str:
        return STATUS_NAMES[self.status]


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


EXECUTING, STANDING, FALLBACK = 0, 1, 2
#: the reason of the STANDING step start, with no cycle to plan, that ends an episode when the
#: graph walks several (the terrain node publishes the next terrain on it)
EPISODE_DONE = "episode done"
STEP_MODE_NAMES = {EXECUTING: "EXECUTING", STANDING: "STANDING", FALLBACK: "FALLBACK"}


@dataclass
class StepStart:
    """A step boundary of the controller (mirrors lgrhp_msgs/StepStart): the measured state at
    ``stamp_s`` and what happens next. ``measured_x`` (9,) = [c, c_dot, L] world frame;
    ``sole_pos_w`` {foot: (3,)}, ``sole_rot_w`` {foot: (3, 3)}: the measured sole frames;
    ``surface_ids`` {foot: id}; ``plan_cycle`` -1: nothing to plan."""

    stamp_s: float
    mode: int
    executed_cycle: int
    plan_cycle: int
    swing_foot: int
    deadline_s: float
    measured_x: np.ndarray
    sole_pos_w: dict[int, np.ndarray]
    sole_rot_w: dict[int, np.ndarray]
    surface_ids: dict[int, int]
    reason: str = ""

    @property
    def mode_name(self) -> str:
        return STEP_MODE_NAMES.get(self.mode, str(self.mode))

    def validate(self) -> None:
        """Raise ValueError naming the fault: an unknown mode or foot, NaN, a deadline before the stamp."""
        if self.mode not in STEP_MODE_NAMES:
            raise ValueError(f"step start: unknown mode {self.mode}")
        if self.swing_foot not in (0, 1):
            raise ValueError(f"step start: unknown swing foot {self.swing_foot}")
        arrays = [("measured state", self.measured_x)] + [(f"sole {f}", v) for f, v in self.sole_pos_w.items()] \
            + [(f"sole rotation {f}", v) for f, v in self.sole_rot_w.items()]
        for name, arr in arrays:
            if not np.all(np.isfinite(np.asarray(arr, dtype=float))):
                raise ValueError(f"step start at t = {self.stamp_s:.3f} s: {name} holds NaN or infinite values")
        if not (np.isfinite(self.stamp_s) and np.isfinite(self.deadline_s)):
            raise ValueError("step start: non-finite stamp or deadline")
        if self.plan_cycle >= 0 and self.deadline_s <= self.stamp_s:
            raise ValueError(f"step start: deadline {self.deadline_s:.3f} s is not after its stamp {self.stamp_s:.3f} s")
