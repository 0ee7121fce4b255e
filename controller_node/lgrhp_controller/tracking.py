"""Which plan is tracked when: the controller's side of the receding-horizon loop (plain Python).

Every plan comes for one cycle with the simulated time its step starts (the cycle's deadline)
and the time it became usable. The schedule keeps one step boundary at a time, the deadline of
the next cycle, and announces each boundary as a :class:`StepEvent` (the node adds the measured
state and publishes it as ``/lgrhp/step_start``):

- run start: STANDING, cycle 0 to plan, deadline = now + ``standing_budget_s``; the robot stands;
- a boundary with a valid plan for the next cycle (start time = the boundary, ready no later):
  EXECUTING, the step starts, and the cycle after it is to be planned by the step's end;
- a boundary without one (none came, it came late, the cycle FAILED or timed out): FALLBACK, the
  one defined fallback: both feet stay on the ground, the CoM is held above the middle of the
  feet; after ``fallback_stand_s`` of standing, STANDING again: the same cycle is planned from
  the measured standing state. After ``max_attempts`` fallbacks in a row on one cycle the
  episode has failed (:attr:`PlanSchedule.failed`) and the robot stands.

Synchronized mode: at a boundary without a plan the schedule waits (:meth:`reference` returns
None, the controller withholds its command, the synchronized simulator waits) until the
planner's verdict on that cycle comes: its plan, or its TIMEOUT / FAILED report, or nothing for
``verdict_timeout_s`` of wall time (a planner that died). Whether the plan was in time is read
from its ready time (its compute time charged as simulated time), so the verdicts do not depend
on how fast the machine simulates. Realtime mode never waits: what has not arrived by the
boundary is late.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from lgrhp_controller.reference import CentroidalReference, PlanReference, TouchDown, standing_reference
from lgrhp_core import LEFT, RIGHT
from lgrhp_core.cycle import EXECUTING, FALLBACK, ONLINE, STANDING, STATUS_NAMES
from lgrhp_core.plan import Plan

#: two simulated times closer than this are the same instant (stamps are whole nanoseconds) [s]
SAME_TIME_S = 1e-6


@dataclass
class StepRecord:
    """One executed step: ``landing_error_m`` = |measured - planned| landing sole position."""

    cycle: int
    start_time_s: float
    end_time_s: float
    landing_error_m: float


@dataclass
class StepEvent:
    """A step boundary to announce (lgrhp_msgs/StepStart without the measured state)."""

    mode: int
    executed_cycle: int
    plan_cycle: int
    swing_foot: int
    deadline_s: float
    surface_ids: dict[int, int]
    reason: str = ""


@dataclass
class _Offered:
    plan: Plan
    start_time_s: float
    ready_time_s: float


@dataclass
class PlanSchedule:
    """``terrain``: the run's terrain (its contact sequence says which foot swings in which cycle
    and where the feet start); ``expected_cycles``: the episode's steps."""

    weight_n: float
    sole_height_m: float
    force_ramp_s: float
    swing_clearance_m: float
    terrain: object
    expected_cycles: int
    synchronized: bool = True
    standing_budget_s: float = 1.3
    fallback_stand_s: float = 1.0
    max_attempts: int = 3
    verdict_timeout_s: float = 10.0
    landing_depth_m: float = 0.0
    foot_half_size_m: tuple[float, float] = (0.105, 0.065)
    touch_down: TouchDown = field(default_factory=TouchDown)
    force_ramp_from_load: bool = False   # controller.force_ramp_from: load (True) or bound
    current: PlanReference | None = None
    next_cycle: int = 0
    boundary_s: float | None = None      # when the next cycle's step is due (its deadline)
    steps: list[StepRecord] = field(default_factory=list)
    events: list[StepEvent] = field(default_factory=list)
    failed: str = ""                     # why the episode failed ('' while it has not)
    attempts: int = 0
    _offered: dict = field(default_factory=dict)   # cycle -> _Offered
    _verdicts: dict = field(default_factory=dict)  # (cycle, deadline [ns]) -> why it has no plan
    _stand_until_s: float | None = None
    _standing: CentroidalReference | None = None
    _started: bool = False
    _waiting_since: float | None = None
    _surfaces: dict = field(default_factory=dict)

    # --- the planner's answers ---------------------------------------------------------
    def swing_foot_of(self, cycle: int) -> int:
        return int(self.terrain.sequence[2 + cycle][0])

    def offer_plan(self, plan: Plan, cycle: int, start_time_s: float, ready_time_s: float, now_s: float) -> str:
        """Take a plan for the next step; returns why it was refused ('' if taken)."""
        if self.boundary_s is None or cycle != self.next_cycle or abs(start_time_s - self.boundary_s) > SAME_TIME_S:
            due = f"cycle {self.next_cycle} at {self.boundary_s:.3f} s" if self.boundary_s is not None else "no step"
            return f"plan of cycle {cycle} starting at {start_time_s:.3f} s is not for the next step ({due} is due)"
        if plan.swing_foot != self.swing_foot_of(cycle):
            return f"plan of cycle {cycle} swings foot {plan.swing_foot}, the terrain's sequence foot {self.swing_foot_of(cycle)}"
        if not self.synchronized and now_s > start_time_s + SAME_TIME_S:
            return f"plan of cycle {cycle} arrived at {now_s:.3f} s, after its step's start at {start_time_s:.3f} s"
        self._offered[cycle] = _Offered(plan, start_time_s, ready_time_s)
        return ""

    def offer_report(self, cycle: int, status: int, deadline_s: float, message: str) -> None:
        """A cycle report: TIMEOUT / FAILED settle that the cycle has no plan in time."""
        if status != ONLINE:
            self._verdicts[(cycle, round(deadline_s * 1e9))] = f"{STATUS_NAMES.get(status, status)}: {message}"

    # --- per tick ----------------------------------------------------------------------
    def reference(self, t: float, sole_poses: dict, com_w: np.ndarray) -> CentroidalReference | None:
        """The reference at simulated time t; ``sole_poses`` {foot: (pos, rot)} and ``com_w``
        measured now. None: wait (synchronized mode, the next cycle's verdict has not come)."""
        if not self._started:
            self._started = True
            self._surfaces = {int(f): int(sid) for f, sid in self.terrain.sequence[:2]}
            self._ask(STANDING, -1, 0, t + self.standing_budget_s)
        if self.current is not None and t >= self.current.end_time_s - SAME_TIME_S:
            self._finish_step(sole_poses)
        if self.current is None and self.boundary_s is not None and t >= self.boundary_s - SAME_TIME_S:
            if not self._at_boundary(t, sole_poses):
                return None
        if self.current is None and self._stand_until_s is not None and t >= self._stand_until_s:
            self._stand_until_s = None
            self._ask(STANDING, -1, self.next_cycle, t + self.standing_budget_s)
        if self.current is not None:
            return self.current.at(t, sole_poses)
        if self._standing is None:
            self._standing = standing_reference(self._stand_com(sole_poses, com_w), sole_poses, self.weight_n)
        return self._standing

    def _ask(self, mode: int, executed: int, cycle: int, deadline_s: float, reason: str = "") -> None:
        """Announce a boundary; ``cycle`` (if < expected_cycles) is to be planned by ``deadline_s``."""
        plan_cycle = cycle if 0 <= cycle < self.expected_cycles else -1
        swing = self.swing_foot_of(plan_cycle) if plan_cycle >= 0 else 0
        self.events.append(StepEvent(mode, executed, plan_cycle, swing, deadline_s, dict(self._surfaces), reason))
        self.boundary_s = deadline_s if plan_cycle >= 0 else None

    def _at_boundary(self, t: float, sole_poses: dict) -> bool:
        """The next cycle's step is due: start it, or fall back. False: wait for the verdict."""
        cycle, boundary = self.next_cycle, self.boundary_s
        offered = self._offered.get(cycle)
        verdict = self._verdicts.get((cycle, round(boundary * 1e9)))
        if offered is not None and abs(offered.start_time_s - boundary) > SAME_TIME_S:
            offered = None  # for an earlier attempt of this cycle
        if offered is None and verdict is None and self.synchronized:
            now = time.monotonic()
            if self._waiting_since is None:
                self._waiting_since = now
            if now - self._waiting_since < self.verdict_timeout_s:
                return False
            verdict = f"no answer from the planner within {self.verdict_timeout_s:.0f} s (wall)"
        self._waiting_since = None
        self._offered.pop(cycle, None)
        if offered is not None and offered.ready_time_s <= offered.start_time_s + SAME_TIME_S:
            plan = offered.plan
            self.current = PlanReference(plan, cycle, boundary, sole_poses, self.sole_height_m, self.weight_n,
                                         self.force_ramp_s, self.swing_clearance_m, self.landing_depth_m, self.terrain,
                                         self.foot_half_size_m, self.touch_down, self.force_ramp_from_load)
            self._standing = None
            self.attempts = 0
            self.next_cycle = cycle + 1
            self._ask(EXECUTING, cycle, cycle + 1, boundary + plan.executed_duration_s)
            return True
        if offered is not None:
            reason = f"plan ready at {offered.ready_time_s:.3f} s, after its start at {offered.start_time_s:.3f} s"
        else:
            reason = verdict or f"no plan by {boundary:.3f} s"
        self.attempts += 1
        self._standing = None  # hold the CoM above the feet where they are now
        self.events.append(StepEvent(FALLBACK, cycle, -1, self.swing_foot_of(cycle), boundary, dict(self._surfaces), reason))
        self.boundary_s = None
        if self.attempts >= self.max_attempts:
            self.failed = f"cycle {cycle} had no valid plan at {self.attempts} step starts in a row (last: {reason})"
        else:
            self._stand_until_s = t + self.fallback_stand_s
        return True

    def _stand_com(self, sole_poses: dict, com_w: np.ndarray) -> np.ndarray:
        """Standing CoM: above the middle of the feet at the height it has now."""
        mid = 0.5 * (sole_poses[LEFT][0] + sole_poses[RIGHT][0])
        if self.steps or self.attempts:
            return np.array([mid[0], mid[1], com_w[2]])
        return np.asarray(com_w, float).copy()

    def _finish_step(self, sole_poses: dict) -> None:
        cur = self.current
        measured = sole_poses[cur.swing_foot][0]
        self.steps.append(StepRecord(cur.cycle, cur.t0, cur.end_time_s, float(np.linalg.norm(measured - cur.landing[0]))))
        self._surfaces[cur.swing_foot] = int(cur.plan.foot_surface_ids[2])
        self.current = None

    @property
    def done(self) -> bool:
        """Every step walked, or the episode failed; nothing executes."""
        return self.current is None and (self.next_cycle >= self.expected_cycles or bool(self.failed))

    @property
    def waiting(self) -> bool:
        """Synchronized: held at a boundary for the planner's verdict."""
        return self._waiting_since is not None
