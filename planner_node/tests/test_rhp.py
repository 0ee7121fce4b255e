"""The RHP cycle loop: episodes, budgets, statuses, failure handling."""
from __future__ import annotations

import numpy as np
from planner_helpers import under_config_patch

from lgrhp_core.cycle import FAILED, ONLINE, TIMEOUT
from lgrhp_core.terrain import ContactSurface, Terrain
from lgrhp_core.terrain_gen import generate_terrain
from lgrhp_planner.checker import check_plan, violations
from lgrhp_planner.rhp import RhpLoop, initial_start, perfect_objective_provider

TERRAIN = generate_terrain("CS1", 3)


def test_baseline_walks_six_cs1_cycles_offline(baseline1_to):
    loop = RhpLoop(baseline1_to.form, online=False, compiled=baseline1_to)
    ep = loop.run_episode(TERRAIN, max_cycles=6)
    assert [r.status for r in ep.reports] == [ONLINE] * 6, ep.stop_reason
    for plan in ep.plans:
        assert violations(check_plan(plan, TERRAIN)) == {}
    # each cycle starts where the previous executed step ended, and budgets are those steps
    for prev, start, plan in zip(ep.starts, ep.starts[1:], ep.plans):
        np.testing.assert_allclose(start.x0, plan.state(plan.executed_end_knot))
        assert abs(start.time_budget_s - plan.executed_duration_s) < 1e-12
    assert ep.starts[-1].x0[0] > ep.starts[0].x0[0] + 1.0


def test_lgrhp_with_perfect_objectives_walks(lgrhp_to, baseline3_to):
    provider = perfect_objective_provider(TERRAIN, 3, compiled=baseline3_to)
    loop = RhpLoop(lgrhp_to.form, objective_provider=provider, online=False, compiled=lgrhp_to)
    ep = loop.run_episode(TERRAIN, max_cycles=6)
    assert [r.status for r in ep.reports] == [ONLINE] * 6, ep.stop_reason
    for plan in ep.plans:
        assert plan.num_steps == 1 and violations(check_plan(plan, TERRAIN)) == {}


def test_too_small_budget_gives_timeout_and_goes_on(baseline1_to):
    loop = RhpLoop(baseline1_to.form, online=True, compiled=baseline1_to)
    start = initial_start(TERRAIN)
    start.time_budget_s = 1e-4
    ep = loop.run_episode(TERRAIN, max_cycles=2, start=start)
    assert ep.reports[0].status == TIMEOUT and ep.reports[0].solver_status == "Solve_Succeeded"
    assert ep.reports[0].total_time_s > ep.reports[0].time_budget_s
    assert len(ep.reports) == 2 and ep.reports[1].status != FAILED
    # offline, the same budget is no deadline
    offline = RhpLoop(baseline1_to.form, online=False, compiled=baseline1_to)
    report, _ = offline.run_cycle(TERRAIN, start, None)
    assert report.status == ONLINE


def test_infeasible_surface_fails_and_stops_the_episode(baseline1_to):
    # the third step's patch lifted 1.5 m: out of reach of any step
    surfaces = list(TERRAIN.surfaces)
    _, sid = TERRAIN.sequence[4]
    surfaces[sid] = ContactSurface(TERRAIN.surfaces[sid].vertices_w + [0.0, 0.0, 1.5], sid)
    terrain = Terrain(surfaces, TERRAIN.sequence, TERRAIN.goal_com_pos_w, "lifted", "CS1", 0, TERRAIN.episode_steps)
    loop = RhpLoop(baseline1_to.form, online=False, compiled=baseline1_to)
    ep = loop.run_episode(terrain, max_cycles=6)
    assert ep.failed and ep.reports[-1].status == FAILED
    assert len(ep.reports) <= 3  # the episode stopped at the failure
    assert ep.reports[-1].solver_status not in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    assert "failed" in ep.stop_reason


def test_bad_objective_is_failed_with_a_clear_message(lgrhp_to):
    from lgrhp_core.cycle import LocalObjective

    def nan_oracle(start):
        return LocalObjective(np.full(9, np.nan), np.zeros(3), np.array([0.2, 0.8, 0.2])), 0.001

    def off_surface_oracle(start):
        return LocalObjective(np.r_[0.3, 0, 0.85, np.zeros(6)], np.array([5.0, 5.0, 0.0]), np.array([0.2, 0.8, 0.2])), 0.001

    for oracle, words in ((nan_oracle, "NaN"), (off_surface_oracle, "not on surface")):
        loop = RhpLoop(lgrhp_to.form, objective_provider=oracle, compiled=lgrhp_to)
        ep = loop.run_episode(TERRAIN, max_cycles=3)
        assert len(ep.reports) == 1 and ep.reports[0].status == FAILED and words in ep.reports[0].message


def test_missing_linear_solver_is_failed_not_success():
    """Ipopt answers an unavailable linear solver with Invalid_Option and no exception: the
    loop must judge from the solver's stats and report FAILED."""
    from lgrhp_planner.to.formulation import Formulation

    form = Formulation(2, "goal", linear_solver="ma57")
    loop = RhpLoop(form, online=False)
    report, result = loop.run_cycle(TERRAIN, initial_start(TERRAIN), None)
    assert report.status == FAILED and not result.converged
    assert "Invalid_Option" in report.solver_status and result.plan is None


def test_a_primal_dual_warm_start_gives_the_same_plans(baseline1_to, monkeypatch):
    """planner.ipopt.dual_warm_start: the warm-started cycles (the solution of two cycles before)
    reuse its multipliers too. The TO is not convex, so Ipopt may stop at a neighbouring local
    optimum: every plan is valid and its cost within 0.5% of the primal warm start's."""
    from lgrhp_planner.to.formulation import baseline

    primal_to = under_config_patch(monkeypatch, {"planner": {"ipopt": {"dual_warm_start": False}}}, lambda: baseline(1).build())
    assert primal_to.warm_solver is None and baseline1_to.warm_solver is not None  # the default: on
    primal = RhpLoop(primal_to.form, online=False, compiled=primal_to).run_episode(TERRAIN, max_cycles=5)
    dual = RhpLoop(baseline1_to.form, online=False, compiled=baseline1_to).run_episode(TERRAIN, max_cycles=5)
    assert [r.status for r in dual.reports] == [ONLINE] * 5, dual.stop_reason
    for a, b in zip(primal.plans, dual.plans):
        assert abs(b.cost - a.cost) <= 5e-3 * abs(a.cost)  # (footholds may differ by several cm: a flat optimum)
        assert violations(check_plan(b, TERRAIN)) == {}
