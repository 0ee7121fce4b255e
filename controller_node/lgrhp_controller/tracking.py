"""Which plan is tracked when: the controller's plan schedule (plain Python, no ROS).

Plans arrive by cycle. The first starts once the robot has stood for ``settle_s``; each next
one starts when the previous executed step ends (simulated time), from the measured sole
poses. At a step boundary without the next plan:

- synchronized mode: :meth:`PlanSchedule.reference` returns None, the controller sends no
  command, and the synchronized simulator waits (simulated time stops until the plan comes);
- realtime mode (or once no more plans will come): the robot stands on its feet with the CoM
  held above them, and a plan that comes later starts when it arrives.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from lgrhp_core.plan import Plan
from lgrhp_controller.reference import CentroidalReference, PlanReference, standing_reference


@dataclass
class StepRecord:
    """One executed step: ``landing_error_m`` = |measured - planned| landing sole position."""

    cycle: int
    start_time_s: float
    end_time_s: float
    landing_error_m: float


@dataclass
class PlanSchedule:
    weight_n: float
    sole_height_m: float
    force_ramp_s: float
    swing_clearance_m: float
    settle_s: float = 0.5
    landing_depth_m: float = 0.0
    terrain: object = None  # lgrhp_core.terrain.Terrain, for the swing's clearance
    foot_half_size_m: tuple[float, float] = (0.105, 0.065)
    synchronized: bool = True
    plans: dict[int, Plan] = field(default_factory=dict)
    current: PlanReference | None = None
    next_cycle: int = 0
    no_more_plans: bool = False
    steps: list[StepRecord] = field(default_factory=list)
    _standing: CentroidalReference | None = None

    def add_plan(self, plan: Plan, cycle: int) -> None:
        if cycle >= self.next_cycle:
            self.plans[cycle] = plan

    def reference(self, t: float, sole_poses: dict, com_w: np.ndarray) -> CentroidalReference | None:
        """The reference at simulated time t; ``sole_poses`` {foot: (pos, rot)} and ``com_w``
        measured now. None: wait (synchronized mode, the next plan has not come yet)."""
        if self.current is not None and t >= self.current.end_time_s:
            self._finish_step(sole_poses)
        if self.current is None and t >= self.settle_s:
            plan = self.plans.pop(self.next_cycle, None)
            if plan is not None:
                start = self.steps[-1].end_time_s if self.steps and self._standing is None else t
                self.current = PlanReference(plan, self.next_cycle, start, sole_poses, self.sole_height_m,
                                             self.weight_n, self.force_ramp_s, self.swing_clearance_m,
                                             self.landing_depth_m, self.terrain, self.foot_half_size_m)
                self._standing = None
                self.next_cycle += 1
            elif self.synchronized and not self.no_more_plans and self.steps:
                return None
        if self.current is not None:
            return self.current.at(t)
        if self._standing is None:
            self._standing = standing_reference(self._stand_com(sole_poses, com_w), sole_poses, self.weight_n)
        return self._standing

    def _stand_com(self, sole_poses: dict, com_w: np.ndarray) -> np.ndarray:
        """Standing CoM: above the middle of the feet at the height the last step ended with."""
        mid = 0.5 * (sole_poses[0][0] + sole_poses[1][0])
        if self.steps:
            return np.array([mid[0], mid[1], com_w[2]])
        return np.asarray(com_w, float).copy()

    def _finish_step(self, sole_poses: dict) -> None:
        cur = self.current
        measured = sole_poses[cur.swing_foot][0]
        self.steps.append(StepRecord(cur.cycle, cur.t0, cur.end_time_s, float(np.linalg.norm(measured - cur.landing[0]))))
        self.current = None

    @property
    def done(self) -> bool:
        """No plan being tracked, none queued, and none to come."""
        return self.no_more_plans and self.current is None and not self.plans
