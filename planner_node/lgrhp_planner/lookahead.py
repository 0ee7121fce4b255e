"""LG-RHP with a next-step check (beyond the paper; offline episodes only).

Why: on the large slopes of CS2-any, a learned objective that misses by a few centimetres or
centimetres per second can land the robot in a state from which no next step exists. The step
itself converges; the cycle after it fails, and then even the ground truth's own objective
(the 3-step PH solved from that state) fails there too. The error was in the cycle before.

What: each cycle has several candidate objectives (an ensemble oracle's mean, then each of its
members' own). A candidate is kept when its step converges and the next cycle, planned from that
step's end with the next mean objective, converges too. If no candidate passes, the first that
converged is kept.

Cost: every solve a cycle makes (its candidates and the checks) is charged to that cycle's
compute time. Every solve stops after ``planner.lookahead.max_iter`` iterations (a converged
LG-RHP cycle takes fewer; a failing one would otherwise take the solver's full limit, seconds,
and leave no time for the other candidates). The candidates after the first and all checks get
only what is left of ``planner.lookahead.budget_fraction`` of the cycle's budget: a check that
would make the cycle late is cut short, and the first candidate that converged is kept, as plain
LG-RHP would. Offline the next cycle starts from exactly the state the check planned from, so it
reuses the check's solution instead of solving it again: a check that passes costs nothing extra
over the two cycles.

Fallback (``planner.lookahead.fallback_prediction_steps``, 0: none): when the oracle's own
objective (the first candidate) does not pass, the cycle next solves the baseline with that many
prediction steps (no oracle; its horizon holds the next step), limited in wall time to
``fallback_budget_fraction`` of the budget. If it converges its executed step is the cycle's
plan; if not, the ensemble members' objectives follow. A fallback's solution does not
warm-start a later LG-RHP cycle (another NLP), only a later fallback.

The candidate provider answers a cycle start with (objectives, oracle time [s]); an empty list
means the oracle had none (bad input).
"""
from __future__ import annotations

import dataclasses
import time
from typing import Callable, NamedTuple

import numpy as np

from lgrhp_core.config import load_config
from lgrhp_core.cycle import FAILED, ONLINE, TIMEOUT, CycleReport, CycleStart, LocalObjective
from lgrhp_core.terrain import Terrain
from lgrhp_planner.rhp import Episode, RhpLoop
from lgrhp_planner.to.formulation import CompiledTO, Formulation, SolveResult, baseline

CandidateProvider = Callable[[CycleStart], tuple[list[LocalObjective], float]]


class _Solved(NamedTuple):
    start: CycleStart
    report: CycleReport
    result: SolveResult | None


def _same_start(a: CycleStart, b: CycleStart) -> bool:
    return (a.cycle == b.cycle and a.swing_foot == b.swing_foot and np.array_equal(a.x0, b.x0)
            and all(np.array_equal(a.foot_pos_w[f], b.foot_pos_w[f]) for f in a.foot_pos_w))


class CheckedLoop(RhpLoop):
    """Offline LG-RHP episodes whose objectives pass the next-step check (module docstring).
    ``checks`` / ``rejected`` count the checks made and the candidates they turned down."""

    def __init__(self, formulation: Formulation, candidates: CandidateProvider, online: bool = True,
                 eps: float | None = None, compiled: CompiledTO | None = None,
                 budget_fraction: float | None = None, max_iter: int | None = None,
                 depth: int | None = None, fallback_prediction_steps: int | None = None,
                 fallback_budget_fraction: float | None = None) -> None:
        self._objective: LocalObjective | None = None
        super().__init__(formulation, lambda start: (self._objective, 0.0), online=online, eps=eps, compiled=compiled)
        self.candidates = candidates
        config = load_config()["planner"]["lookahead"]

        def setting(value, name: str):  # an argument given, else the config's planner.lookahead.<name>
            return config[name] if value is None else value

        self.budget_fraction = float(setting(budget_fraction, "budget_fraction"))
        self.max_iter = int(setting(max_iter, "max_iter"))
        self.depth = int(setting(depth, "depth"))
        if self.depth < 1:
            raise ValueError(f"planner.lookahead.depth must be at least 1, got {self.depth}")
        steps = int(setting(fallback_prediction_steps, "fallback_prediction_steps"))
        self.fallback_budget_fraction = float(setting(fallback_budget_fraction, "fallback_budget_fraction"))
        self._fallback = None
        if steps > 0:
            fallback = baseline(steps)
            self._fallback = RhpLoop(fallback, online=online, compiled=fallback.built())
        self._fallback_results: dict[int, SolveResult] = {}  # the fallback's own solutions, by cycle (its warm starts)
        self.checks = 0
        self.rejected = 0
        self.fallbacks = 0  # cycles whose plan is the fallback's
        self._ahead: _Solved | None = None  # the next cycle, solved by the last check that passed

    def _solve_with(self, terrain: Terrain, start: CycleStart, objective: LocalObjective | None,
                    warm: SolveResult | None, seconds_left: float | None = None) -> _Solved:
        """One solve of at most ``max_iter`` iterations; ``seconds_left``: a candidate after the
        first or a check, limited in wall time to that (None: the cycle's first candidate)."""
        self._objective = objective
        time_left = None
        if seconds_left is not None:
            began = time.perf_counter()
            time_left = lambda: seconds_left - (time.perf_counter() - began)  # noqa: E731
        report, result = RhpLoop.run_cycle(self, terrain, start, warm, time_left, self.max_iter)
        return _Solved(start, report, result)

    def _solve_fallback(self, terrain: Terrain, start: CycleStart, left: Callable[[], float]) -> _Solved:
        """The fallback's solve of this cycle, limited to what is left of the cycle's share and to
        ``fallback_budget_fraction`` of its budget."""
        cap_s = self.fallback_budget_fraction * start.time_budget_s
        report, result = self._fallback.run_cycle(terrain, start, self._fallback_results.get(start.cycle - 2),
                                                  lambda: min(left(), cap_s))
        if result is not None and result.converged:
            self._fallback_results[start.cycle] = result
            result = dataclasses.replace(result, raw=None)  # not a warm start for the LG-RHP TO
        return _Solved(start, report, result)

    def _check(self, terrain: Terrain, solved: _Solved, history: list, cycles: int,
               left: Callable[[], float]) -> tuple[bool, _Solved | None, dict]:
        """The next-step check of a converged candidate: the next ``depth`` cycles, each planned
        from the previous one's end with its mean objective, all converge. Returns (passed, the
        next cycle's solve, {"solve", "oracle"} seconds spent). A deeper cycle that finds no time
        left, or lies past the episode's end, is not checked (the levels above it passed)."""
        spent = {"solve": 0.0, "oracle": 0.0}

        def time_left() -> float:  # the cycle's share, less what this check has spent so far
            return left() - spent["solve"] - spent["oracle"]

        chain = [solved]
        for level in range(self.depth):
            if solved.start.cycle + 1 + level >= cycles or (level > 0 and time_left() <= 0):
                break
            nxt = self.next_start(chain[-1].start, chain[-1].result.plan)
            objectives, oracle_s = self.candidates(nxt)
            spent["oracle"] += oracle_s
            self.checks += 1
            if not objectives:
                return False, None, spent
            # warm start: the solution of two cycles before the checked one (same swing foot)
            warm = chain[-2].result if len(chain) >= 2 else (history[-1] if history else None)
            check = self._solve_with(terrain, nxt, objectives[0], warm, time_left())
            spent["solve"] += check.report.solve_time_s
            if check.result is None or not check.result.converged:
                return False, None, spent
            chain.append(check)
        return True, chain[1] if len(chain) > 1 else None, spent

    def run_episode(self, *args, **kwargs) -> Episode:
        """:meth:`RhpLoop.run_episode`, each cycle checked; nothing solved ahead carries over."""
        self._ahead = None
        self._fallback_results = {}
        return super().run_episode(*args, **kwargs)

    def _episode_cycle(self, terrain: Terrain, start: CycleStart, history: list,
                       cycles: int) -> tuple[CycleReport, SolveResult | None]:
        """One checked cycle; sets :attr:`_ahead` to the next cycle its passing check solved (or None)."""
        ahead, self._ahead = self._ahead, None
        warm = history[-2] if len(history) >= 2 else None
        objectives, oracle_time = self.candidates(start)
        solve_time, first, chosen, kept = 0.0, None, None, 0
        how = "no candidate passed the next-step check"
        if not objectives:
            solved = self._solve_with(terrain, start, None, warm)  # the base loop reports "no local objective"
            return solved.report, None
        cap_s = self.budget_fraction * start.time_budget_s

        def left() -> float:
            return cap_s - oracle_time - solve_time

        # the oracle's objective, then the fallback (if any), then the ensemble members' objectives
        attempts = list(enumerate(objectives))
        if self._fallback is not None:
            attempts.insert(1, (-1, None))
        tried, fallback_failed = 0, ""
        for n, (i, objective) in enumerate(attempts):
            if n > 0 and left() <= 0:
                break
            if objective is None:  # the fallback: its horizon holds the next step, it needs no check
                fallback = self._solve_fallback(terrain, start, left)
                solve_time += fallback.report.solve_time_s
                if fallback.result is not None and fallback.result.converged:
                    chosen, how, kept = fallback, f"did not pass; the fallback ({self._fallback.form.name}) converged", 1
                    self.fallbacks += 1
                    break
                fallback_failed = f"; the fallback ({self._fallback.form.name}): {fallback.report.message}"
                continue  # a failed cycle still reports its last LG-RHP solve
            tried = i + 1
            if i == 0 and ahead is not None and _same_start(ahead.start, start):
                solved = ahead  # planned (and charged) by the previous cycle's check
            else:
                solved = self._solve_with(terrain, start, objective, warm, left() if n > 0 else None)
                solve_time += solved.report.solve_time_s
            if solved.result is None or not solved.result.converged:
                continue
            if first is None:
                first, kept = solved, i + 1
            if start.cycle + 1 >= cycles:
                chosen, how, kept = solved, "(the last cycle: no next step to check)", i + 1
                break
            if left() <= 0:
                break  # no time left for a check: the first candidate that converged is kept
            passed, check, spent = self._check(terrain, solved, history, cycles, left)
            solve_time += spent["solve"]
            oracle_time += spent["oracle"]
            if passed:
                chosen, how, kept = solved, "passed the next-step check", i + 1
                self._ahead = check
                break
            self.rejected += 1
        chosen = chosen or first
        base = chosen.report if chosen is not None else solved.report
        total = oracle_time + solve_time
        if chosen is None:
            status = FAILED
        else:
            status = TIMEOUT if self.online and total > start.time_budget_s else ONLINE
        message = (f"{base.message}; objective {kept} of {len(objectives)} {how} ({tried} tried)"
                   if chosen is not None else f"{base.message} ({tried} of {len(objectives)} objectives tried)")
        message += fallback_failed
        report = dataclasses.replace(base, status=status, oracle_time_s=oracle_time, solve_time_s=solve_time,
                                     total_time_s=total, message=message)
        return report, chosen.result if chosen is not None else None
