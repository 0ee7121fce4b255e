"""The receding-horizon cycle loop with time budgets.

Two ways to run cycles:

- :meth:`RhpLoop.run_episode` (the paper's offline study, ``./lgrhp evaluate``, and the graph's
  ``--no-sim`` planning): each cycle plans from the terminal state of the previous cycle's
  executed step (execution assumed to track the plan). The budget is the duration of the
  previous cycle's executed step (cycle 0: the nominal step); a late cycle still runs to
  convergence, as in the paper, and is counted TIMEOUT after the fact.
- :meth:`RhpLoop.run_cycle` with ``time_left`` (the graph's closed loop, :mod:`lgrhp_planner.online`):
  the oracle wait and the TO get only the time left to the cycle's deadline; a solve that the
  deadline stops, or one that converges after it, is TIMEOUT.

Statuses: ONLINE (converged in time), TIMEOUT (late), FAILED (no solution). Offline mode
(``online=False``) has no deadline: a converged cycle is ONLINE. An episode stops at the first
FAILED cycle or when the terrain's episode steps are walked. Each cycle warm-starts from the
solution of two cycles before (same swing foot), translated to the new start, and from the
nominal guess when there is none.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from lgrhp_core import LEFT, RIGHT
from lgrhp_core.config import load_config
from lgrhp_core.cycle import FAILED, ONLINE, TIMEOUT, CycleReport, CycleStart, LocalObjective, phase_duration_bounds
from lgrhp_core.plan import Plan
from lgrhp_core.stance import initial_start  # noqa: F401  (re-exported: the offline cycle 0)
from lgrhp_core.terrain import Terrain
from lgrhp_planner.to.formulation import CompiledTO, Formulation, SolveResult
from lgrhp_planner.to.problem import CycleProblem, edge_rise_margins

# An objective provider answers a cycle start with (objective or None, oracle time [s]);
# None means no objective could be had (e.g. the oracle rejected the input).
ObjectiveProvider = Callable[[CycleStart], tuple[LocalObjective | None, float]]


@dataclass
class Episode:
    reports: list[CycleReport] = field(default_factory=list)
    plans: list[Plan | None] = field(default_factory=list)
    starts: list[CycleStart] = field(default_factory=list)
    stop_reason: str = ""

    @property
    def failed(self) -> bool:
        return any(r.status == FAILED for r in self.reports)


class RhpLoop:
    """Runs episodes of one method on one terrain.

    ``formulation``: the TO (compiled once, reusable across terrains via ``compiled``);
    ``objective_provider``: required for LG-RHP; ``online``: enforce deadlines;
    ``eps``: LG-RHP's duration box (default from the terrain family); ``clock``: what the TO's
    time is read on, its limit and its solve time (:data:`lgrhp_planner.to.deadline.CLOCKS`; the
    wall clock unless told).
    """

    def __init__(self, formulation: Formulation, objective_provider: ObjectiveProvider | None = None,
                 online: bool = True, eps: float | None = None, compiled: CompiledTO | None = None,
                 clock: Callable[[], float] = time.perf_counter) -> None:
        self.form = formulation
        self.clock = clock
        self.to = compiled if compiled is not None else formulation.build()
        self.provider = objective_provider
        self.online = online
        self.eps = eps
        if formulation.terminal == "local_objective" and objective_provider is None:
            raise ValueError("LG-RHP needs an objective provider (the oracle)")

    def _eps_for(self, terrain: Terrain) -> float | None:
        if self.form.terminal != "local_objective":
            return None
        if self.eps is not None:
            return self.eps
        table = load_config()["planner"]["lgrhp_eps"]
        return float(table.get(terrain.family, table["custom"]))

    def problem(self, terrain: Terrain, start: CycleStart, objective: LocalObjective | None) -> CycleProblem:
        steps = self.to.sch.num_steps
        if len(start.next_surface_ids) < steps:
            raise IndexError(f"terrain {terrain.name} has {len(start.next_surface_ids)} surfaces left, the horizon needs {steps}")
        goal = np.r_[start.goal_com_pos_w, np.zeros(6)]
        landings = start.next_surface_ids[:steps]
        return CycleProblem(
            x0=start.x0, foot_pos_w=start.foot_pos_w,
            foot_surfaces={f: terrain.surface(s) for f, s in start.foot_surface_ids.items()},
            swing_foot=start.swing_foot, step_surfaces=[terrain.surface(s) for s in landings],
            goal_state=goal, objective=objective, step_edge_margins_m=edge_rise_margins(terrain, landings))

    def run_cycle(self, terrain: Terrain, start: CycleStart, warm: SolveResult | None,
                  time_left: Callable[[], float] | None = None,
                  max_iterations: int | None = None) -> tuple[CycleReport, SolveResult | None]:
        """Plan one cycle. ``time_left()`` [s]: the time left to the cycle's deadline, asked after
        the oracle (the TO's wall-time limit) and after the solve (late or not); None: offline,
        the budget is compared with the compute time afterwards (``online``) or not at all.
        ``max_iterations``: the solve's iteration limit, if lower than the solver's own."""
        oracle_time, objective, message = 0.0, None, ""
        result = None
        late = False
        t_start = self.clock()
        try:
            if self.provider is not None and self.form.terminal == "local_objective":
                objective, oracle_time = self.provider(start)
                t_start = self.clock()
                if objective is None:
                    raise ValueError("no local objective for this cycle")
                objective.validate(terrain.surface(start.next_surface_ids[0]), phase_duration_bounds())
            problem = self.problem(terrain, start, objective)
            limit = time_left() if time_left is not None else None
            if limit is not None and limit <= 0:
                late = True
                raise ValueError(f"no time left for the TO ({limit:.3f} s to the deadline)")
            result = self.to.solve(problem, eps=self._eps_for(terrain), warm_start=warm, wall_limit_s=limit,
                                   max_iterations=max_iterations, clock=self.clock)
            message = result.message
        except (ValueError, IndexError) as exc:
            message = str(exc)
        solve_time = result.solve_time_s if result is not None else self.clock() - t_start
        total = oracle_time + solve_time
        if time_left is not None:
            late = late or (result is not None and result.stopped_at_deadline) or time_left() < 0
        else:
            late = self.online and total > start.time_budget_s
        if result is not None and result.converged:
            status = TIMEOUT if late else ONLINE
        else:
            status = TIMEOUT if late and time_left is not None else FAILED
        report = CycleReport(
            cycle=start.cycle, method=self.form.name, horizon_steps=self.to.sch.num_steps, swing_foot=start.swing_foot,
            status=status, time_budget_s=start.time_budget_s, oracle_time_s=oracle_time, solve_time_s=solve_time,
            total_time_s=total, solver=self.form.solver_name,
            solver_status=result.solver_status if result else "not_solved", iterations=result.iterations if result else 0,
            cost=result.cost if result else float("nan"), message=message,
            start_time_s=start.stamp_s, deadline_s=start.deadline_s)
        return report, result

    @staticmethod
    def next_start(start: CycleStart, plan: Plan) -> CycleStart:
        """The state at the end of the executed step, with the swing foot landed."""
        feet = dict(start.foot_pos_w)
        surfaces = dict(start.foot_surface_ids)
        feet[start.swing_foot] = plan.foot_pos_w[2].copy()
        surfaces[start.swing_foot] = int(plan.foot_surface_ids[2])
        other = RIGHT if start.swing_foot == LEFT else LEFT
        return CycleStart(start.cycle + 1, other, plan.state(plan.executed_end_knot), feet, surfaces,
                          start.next_surface_ids[1:], plan.executed_duration_s, start.goal_com_pos_w)

    def run_episode(self, terrain: Terrain, max_cycles: int | None = None, start: CycleStart | None = None,
                    on_cycle: Callable[[CycleReport, Plan | None], None] | None = None) -> Episode:
        episode = Episode()
        start = start or initial_start(terrain)
        cycles = terrain.episode_steps if max_cycles is None else min(max_cycles, terrain.episode_steps)
        history: list[SolveResult | None] = []
        while start.cycle < cycles:
            report, result = self._episode_cycle(terrain, start, history, cycles)
            plan = result.plan if result is not None else None
            episode.reports.append(report)
            episode.plans.append(plan)
            episode.starts.append(start)
            history.append(result)
            if on_cycle is not None:
                on_cycle(report, plan)
            if report.status == FAILED:
                episode.stop_reason = f"cycle {start.cycle} failed: {report.message}"
                return episode
            start = self.next_start(start, plan)
        episode.stop_reason = "walked every step of the episode"
        return episode

    def _episode_cycle(self, terrain: Terrain, start: CycleStart, history: list, cycles: int):
        """One cycle of :meth:`run_episode`, warm-started from two cycles before (``history``: the
        episode's results so far; ``cycles``: where it ends): (report, result)."""
        return self.run_cycle(terrain, start, history[-2] if len(history) >= 2 else None)


def perfect_objective_provider(terrain: Terrain, prediction_steps: int = 3,
                               compiled: CompiledTO | None = None) -> ObjectiveProvider:
    """The ground-truth oracle: solves the long-horizon baseline from the cycle's start state
    and returns its executed step's terminal state, landing and phase durations as (x*, p*, T*).
    Its compute time is not charged (it returns 0 oracle time)."""
    from lgrhp_planner.to.formulation import baseline

    loop = RhpLoop(baseline(prediction_steps), online=False, compiled=compiled)
    cache: dict[int, SolveResult] = {}

    def provide(start: CycleStart):
        warm = cache.get(start.cycle - 2)
        _, result = loop.run_cycle(terrain, start, warm)
        cache[start.cycle] = result
        if result is None or not result.converged:
            return None, 0.0
        plan = result.plan
        return LocalObjective(plan.state(plan.executed_end_knot), plan.foot_pos_w[2].copy(),
                              plan.phase_durations_s[:3].copy()), 0.0

    return provide
