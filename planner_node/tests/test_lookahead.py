"""LG-RHP with the next-step check (lgrhp_planner.lookahead): which candidate it keeps, and that
reusing the check's solve plans exactly what a plain loop plans."""
from __future__ import annotations

import contextlib

import numpy as np
import pytest

from lgrhp_core.cycle import FAILED, ONLINE, LocalObjective
from lgrhp_core.terrain_gen import generate_terrain
from lgrhp_planner.lookahead import CheckedLoop
from lgrhp_planner.rhp import RhpLoop

TERRAIN = generate_terrain("CS1", 3)
CYCLES = 4


@pytest.fixture(scope="module")
def objectives(baseline1_to):
    """Cycle -> a feasible objective: the 1-step PH's executed step (its end state, landing, durations)."""
    ep = RhpLoop(baseline1_to.form, online=False, compiled=baseline1_to).run_episode(TERRAIN, max_cycles=CYCLES)
    assert not ep.failed, ep.stop_reason
    return {s.cycle: LocalObjective(p.state(p.executed_end_knot), p.foot_pos_w[2].copy(), p.phase_durations_s[:3].copy())
            for s, p in zip(ep.starts, ep.plans)}


def _shifted(objective: LocalObjective, dy_m: float) -> LocalObjective:
    x = objective.target_state.copy()
    x[1] += dy_m
    return LocalObjective(x, objective.contact_pos_w.copy(), objective.phase_durations_s.copy())


def _poisoned_cycle_1(objectives: dict):
    """(poisoned objective, candidate provider): cycle 1's first candidate aims 4 cm to the side
    and its second is the feasible one; a cycle-2 start nearer the poisoned target gets none."""
    poisoned = _shifted(objectives[1], 0.04)

    def candidates(start):
        if start.cycle == 2 and (np.linalg.norm(start.x0[:3] - poisoned.target_state[:3])
                                 < np.linalg.norm(start.x0[:3] - objectives[1].target_state[:3])):
            return [], 0.0
        first = poisoned if start.cycle == 1 else objectives[start.cycle]
        return [first, objectives[start.cycle]], 1e-4

    return poisoned, candidates


@contextlib.contextmanager
def _counting(loop):
    """Counts the loop's TO solves (a list with one entry per solve)."""
    calls = []
    solve = loop.to.solve

    def counted(*args, **kwargs):
        calls.append(1)
        return solve(*args, **kwargs)

    loop.to.solve = counted
    try:
        yield calls
    finally:
        del loop.to.solve


def test_a_candidate_whose_next_step_fails_is_passed_over(lgrhp_to, objectives):
    # cycle 1's first candidate aims 4 cm to the side; a start that ends there gets no objective,
    # so its next-step check fails, and the second candidate (the feasible one) must be kept
    poisoned, candidates = _poisoned_cycle_1(objectives)
    loop = CheckedLoop(lgrhp_to.form, candidates, online=False, compiled=lgrhp_to, budget_fraction=100.0,
                       fallback_prediction_steps=0)
    with _counting(loop) as calls:
        ep = loop.run_episode(TERRAIN, max_cycles=CYCLES)
    assert [r.status for r in ep.reports] == [ONLINE] * CYCLES, ep.stop_reason
    assert "objective 2 of 2 passed the next-step check (2 tried)" in ep.reports[1].message
    assert "objective 1 of 2 passed" in ep.reports[0].message and "objective 1 of 2 passed" in ep.reports[2].message
    assert (loop.checks, loop.rejected) == (4, 1)
    # cycle 1 executed the feasible candidate, not the poisoned one
    end = ep.plans[1].state(ep.plans[1].executed_end_knot)
    assert np.linalg.norm(end[:3] - objectives[1].target_state[:3]) < np.linalg.norm(end[:3] - poisoned.target_state[:3])
    # solves: cycle 0 and its check; cycle 1 reuses the check, its check gets no objective, then the
    # second candidate and its check; cycle 2 reuses it and checks cycle 3; cycle 3 reuses that
    assert len(calls) == 5
    # the reused solves are charged once: cycle 3 made none
    assert ep.reports[3].solve_time_s == 0.0 and ep.reports[2].solve_time_s > 0.0


def test_reusing_the_check_plans_what_a_plain_loop_plans(lgrhp_to, objectives):
    checked = CheckedLoop(lgrhp_to.form, lambda s: ([objectives[s.cycle]], 0.0), online=False, compiled=lgrhp_to,
                          budget_fraction=100.0, fallback_prediction_steps=0)
    plain = RhpLoop(lgrhp_to.form, lambda s: (objectives[s.cycle], 0.0), online=False, compiled=lgrhp_to)
    a, b = checked.run_episode(TERRAIN, max_cycles=CYCLES), plain.run_episode(TERRAIN, max_cycles=CYCLES)
    assert not a.failed and not b.failed
    for pa, pb in zip(a.plans, b.plans):
        np.testing.assert_allclose(pa.com_pos_w, pb.com_pos_w, atol=1e-9)
    assert checked.rejected == 0


def test_no_candidate_is_a_failed_cycle(lgrhp_to):
    loop = CheckedLoop(lgrhp_to.form, lambda s: ([], 0.0), online=False, compiled=lgrhp_to, fallback_prediction_steps=0)
    ep = loop.run_episode(TERRAIN, max_cycles=CYCLES)
    assert len(ep.reports) == 1 and ep.reports[0].status == FAILED
    assert "no local objective" in ep.reports[0].message


def test_no_share_of_the_budget_left_is_plain_lgrhp(lgrhp_to, objectives):
    # budget_fraction 0: no check and no second candidate; every cycle keeps its first candidate
    def candidates(start):
        return [_shifted(objectives[start.cycle], 0.02), objectives[start.cycle]], 0.0

    loop = CheckedLoop(lgrhp_to.form, candidates, online=False, compiled=lgrhp_to, budget_fraction=0.0,
                       fallback_prediction_steps=0)
    with _counting(loop) as calls:
        ep = loop.run_episode(TERRAIN, max_cycles=CYCLES)
    assert not ep.failed and (loop.checks, loop.rejected) == (0, 0) and len(calls) == CYCLES
    assert all("no candidate passed the next-step check" in r.message for r in ep.reports[:-1])


def test_the_fallback_plans_a_cycle_whose_objective_fails_the_check(lgrhp_to, baseline1_to, objectives):
    # as in the first test, cycle 1's oracle objective leads where the next cycle gets no objective;
    # with the 1-step PH as fallback, cycle 1 executes the PH's step, not the ensemble's second candidate
    _, candidates = _poisoned_cycle_1(objectives)
    loop = CheckedLoop(lgrhp_to.form, candidates, online=False, compiled=lgrhp_to, budget_fraction=100.0,
                       fallback_prediction_steps=1, fallback_budget_fraction=100.0)
    ep = loop.run_episode(TERRAIN, max_cycles=CYCLES)
    assert [r.status for r in ep.reports] == [ONLINE] * CYCLES, ep.stop_reason
    assert "objective 1 of 2 did not pass; the fallback (baseline_ph1) converged" in ep.reports[1].message
    assert (loop.fallbacks, ep.reports[1].horizon_steps) == (1, 2)
    assert ep.reports[1].solve_time_s > 0.0
    # its step is the 1-step PH's own plan from that start; the LG-RHP cycle two later did not
    # warm-start from it (another NLP): it converged from the nominal guess
    own = RhpLoop(baseline1_to.form, online=False, compiled=baseline1_to).run_cycle(TERRAIN, ep.starts[1], None)[1]
    np.testing.assert_allclose(ep.plans[1].com_pos_w, own.plan.com_pos_w, atol=1e-6)
    assert ep.plans[3] is not None and ep.reports[3].method == lgrhp_to.form.name
    # with no share of the budget for it, the fallback is skipped and the second candidate kept
    loop = CheckedLoop(lgrhp_to.form, candidates, online=False, compiled=lgrhp_to, budget_fraction=100.0,
                       fallback_prediction_steps=1, fallback_budget_fraction=0.0)
    ep = loop.run_episode(TERRAIN, max_cycles=CYCLES)
    assert "objective 2 of 2 passed the next-step check (2 tried)" in ep.reports[1].message and loop.fallbacks == 0
    assert ep.reports[1].message.endswith("; the fallback (baseline_ph1): no time left for the TO (0.000 s to the deadline)")


def test_a_check_two_steps_deep_sees_a_dead_end_one_step_does_not(lgrhp_to, objectives):
    # cycle 0's first candidate aims 4 cm to the side; from there cycle 1 converges (its objective
    # aims 3 cm to the side as well), but the start of cycle 2 it leads to gets no objective
    poisoned0, poisoned1 = _shifted(objectives[0], 0.04), _shifted(objectives[1], 0.03)

    def nearer(start, a: LocalObjective, b: LocalObjective) -> bool:
        return np.linalg.norm(start.x0[:3] - a.target_state[:3]) < np.linalg.norm(start.x0[:3] - b.target_state[:3])

    def candidates(start):
        if start.cycle == 0:
            return [poisoned0, objectives[0]], 1e-4
        if start.cycle == 1 and nearer(start, poisoned0, objectives[0]):
            return [poisoned1], 1e-4
        if start.cycle == 2 and nearer(start, poisoned1, objectives[1]):
            return [], 1e-4
        return [objectives[start.cycle]], 1e-4

    shallow = CheckedLoop(lgrhp_to.form, candidates, online=False, compiled=lgrhp_to, budget_fraction=100.0, depth=1,
                          fallback_prediction_steps=0)
    ep = shallow.run_episode(TERRAIN, max_cycles=CYCLES)
    assert "objective 1 of 2 passed the next-step check" in ep.reports[0].message
    assert [r.status for r in ep.reports][-1] == FAILED and len(ep.reports) == 3, ep.stop_reason
    deep = CheckedLoop(lgrhp_to.form, candidates, online=False, compiled=lgrhp_to, budget_fraction=100.0, depth=2,
                       fallback_prediction_steps=0)
    ep = deep.run_episode(TERRAIN, max_cycles=CYCLES)
    assert [r.status for r in ep.reports] == [ONLINE] * CYCLES, ep.stop_reason
    assert "objective 2 of 2 passed the next-step check (2 tried)" in ep.reports[0].message
    assert deep.rejected == 1
    with pytest.raises(ValueError, match="depth"):
        CheckedLoop(lgrhp_to.form, candidates, compiled=lgrhp_to, depth=0)
