"""Single TO solves: one step on flat ground and on a 10 deg patch converge, and the plan
checker finds every residual below tolerance."""
from __future__ import annotations

import numpy as np
import pytest
from planner_helpers import terrain_with_step_slope, under_config_patch

from lgrhp_core.terrain_gen import generate_terrain
from lgrhp_planner.checker import check_plan, violations
from lgrhp_planner.rhp import RhpLoop, initial_start


@pytest.mark.parametrize("terrain", [generate_terrain("flat", 0), terrain_with_step_slope(10.0)], ids=["flat", "10deg"])
def test_one_step_converges_and_checks(terrain, baseline1_to):
    loop = RhpLoop(baseline1_to.form, online=False, compiled=baseline1_to)
    start = initial_start(terrain)
    report, result = loop.run_cycle(terrain, start, None)
    assert result.converged, report.message
    plan = result.plan
    assert violations(check_plan(plan, terrain)) == {}
    landing = terrain.surface(start.next_surface_ids[0])
    assert landing.contains(plan.foot_pos_w[2], tol_m=1e-6)
    if terrain.name == "step_slope":
        assert abs(landing.slope_deg - 10.0) < 1e-9
    # the robot moves toward the goal and stays upright above its feet
    assert plan.com_pos_w[plan.executed_end_knot, 0] > start.x0[0] + 0.1
    assert np.all(plan.com_pos_w[:, 2] > 0.4)
    # a swinging foot carries no force, a standing one carries the weight on average
    swing = plan.contact_surface_ids[:-1] < 0
    assert swing.any(axis=0).sum() >= 1
    total_fz = plan.contact_force_w[:-1, :, 2].sum(axis=1)
    assert abs(total_fz.mean() - plan.mass_kg * 9.81) < 0.3 * plan.mass_kg * 9.81


def test_checker_detects_a_broken_plan(baseline1_to):
    terrain = generate_terrain("flat", 0)
    loop = RhpLoop(baseline1_to.form, online=False, compiled=baseline1_to)
    _, result = loop.run_cycle(terrain, initial_start(terrain), None)
    plan = result.plan
    plan.com_vel_w[5] += 0.1
    plan.contact_force_w[3, 0] = [500.0, 0.0, -10.0]
    plan.contact_pos_w[4, 1, 2] += 0.05
    bad = violations(check_plan(plan, terrain))
    assert {"dynamics", "force_bounds", "unilateral", "friction", "surface_plane"} <= set(bad)


def test_fast_step_computation_keeps_the_solution(lgrhp_to, baseline3_to):
    """Without the residual check of its linear solves (planner.ipopt.fast_step_max_steps) Ipopt
    takes LG-RHP to the same solution in as many iterations; the 3-step PH keeps the check."""
    import casadi as ca

    from lgrhp_planner.rhp import perfect_objective_provider
    from lgrhp_planner.to import solver_options

    def fast_step(to) -> str:
        return solver_options.ipopt_options(to.form, to.cfg["ipopt"], None)["ipopt"]["fast_step_computation"]

    assert (fast_step(lgrhp_to), fast_step(baseline3_to)) == ("yes", "no")
    terrain = generate_terrain("CS1", 0)
    start = initial_start(terrain)
    objective, _ = perfect_objective_provider(terrain, 3, compiled=baseline3_to)(start)
    loop = RhpLoop(lgrhp_to.form, objective_provider=lambda s: (objective, 0.0), compiled=lgrhp_to)
    _, fast = loop.run_cycle(terrain, start, None)
    assert fast.converged
    options = solver_options.ipopt_options(lgrhp_to.form, lgrhp_to.cfg["ipopt"], lgrhp_to.deadline)
    options["ipopt"]["fast_step_computation"] = "no"
    checked_solver = ca.nlpsol("checked", "ipopt", {"x": lgrhp_to._x_sym, "p": lgrhp_to._p_sym, "g": lgrhp_to._g_sym,
                                                    "f": lgrhp_to._f_sym}, options)
    problem = loop.problem(terrain, start, objective)
    bounds = lgrhp_to.duration_bounds(problem, loop._eps_for(terrain))
    lbx, ubx = lgrhp_to.variable_bounds(bounds)
    checked = checked_solver(x0=np.clip(lgrhp_to.nominal_guess(problem, bounds), lbx, ubx), p=lgrhp_to.parameters(problem),
                             lbx=lbx, ubx=ubx, lbg=lgrhp_to.lbg, ubg=lgrhp_to.ubg)
    assert checked_solver.stats()["success"]
    assert abs(checked_solver.stats()["iter_count"] - fast.iterations) <= 1
    assert float(checked["f"]) == pytest.approx(fast.cost, rel=1e-6)
    np.testing.assert_allclose(np.array(checked["x"]).ravel(), fast.raw["x"], atol=1e-3)


def test_the_com_height_cost_lifts_the_plans_crouch(baseline1_to, monkeypatch):
    """planner.com_height (off by default, weight 0): a weight pulls the planned CoM toward
    nominal_m above the footholds in contact; the plan stays valid. Flat ground, one step."""
    from lgrhp_planner.to.formulation import baseline

    terrain = generate_terrain("flat", 0)
    nominal_m = 0.86
    lifted_to = under_config_patch(monkeypatch, {"planner": {"com_height": {"nominal_m": nominal_m, "weight": 3000.0}}},
                                   lambda: baseline(1).build())
    assert "com_height" in lifted_to.builder.costs and "com_height" not in baseline1_to.builder.costs
    heights = []
    for compiled in (baseline1_to, lifted_to):
        _, result = RhpLoop(compiled.form, online=False, compiled=compiled).run_cycle(terrain, initial_start(terrain), None)
        assert result.converged and violations(check_plan(result.plan, terrain)) == {}
        heights.append(result.plan.com_pos_w[:, 2] - result.plan.foot_pos_w[0][2])
    free, lifted = heights
    assert np.abs(lifted - nominal_m).mean() < 0.5 * np.abs(free - nominal_m).mean(), (free.min(), lifted.min())


def test_a_com_height_floor_lifts_a_crouch_and_leaves_a_plan_above_it(baseline1_to, monkeypatch):
    """below_only: a floor. At 0.5 m, under every knot of the free plan, it changes nothing; at
    0.8 m the knots below it are lifted and none is pushed above the free plan's highest."""
    from lgrhp_planner.to.formulation import baseline

    terrain = generate_terrain("flat", 0)
    heights = {}
    for floor_m in (None, 0.5, 0.8):
        compiled = baseline1_to if floor_m is None else under_config_patch(
            monkeypatch, {"planner": {"com_height": {"nominal_m": floor_m, "weight": 3000.0, "below_only": True}}},
            lambda: baseline(1).build())
        _, result = RhpLoop(compiled.form, online=False, compiled=compiled).run_cycle(terrain, initial_start(terrain), None)
        assert result.converged and violations(check_plan(result.plan, terrain)) == {}
        heights[floor_m] = result.plan.com_pos_w[:, 2] - result.plan.foot_pos_w[0][2]
    free = heights[None]
    assert free.min() > 0.5 and free.min() < 0.8  # the free plan crouches below 0.8 m
    np.testing.assert_allclose(heights[0.5], free, atol=2e-3)
    assert heights[0.8].min() > free.min() + 0.02 and heights[0.8].max() < free.max() + 0.02


@pytest.mark.parametrize("given, named", [({"reference": "highest"}, "reference"), ({"weight": -1.0}, "weight"),
                                          ({"nominal_m": 0.0}, "nominal_m"), ({"gain": 1.0}, "unknown keys")])
def test_a_bad_com_height_setting_is_refused_naming_its_key(given, named):
    from lgrhp_core.config import ConfigError
    from lgrhp_planner.to.formulation import com_height_settings

    with pytest.raises(ConfigError, match=named):
        com_height_settings({"com_height": given})


def test_a_rising_neighbour_keeps_the_landing_foot_further_from_that_edge(baseline1_to, monkeypatch):
    """planner.edge_rise_margin: the first landing's patch shortened to 0.35 m (its front edge
    binds the step) with a patch 12 cm higher right ahead of it; the landing foot's corners stay
    foot_edge_margin_m behind that front edge, and min(max_m, per_rise x rise) further with it."""
    from lgrhp_core.terrain import ContactSurface, Terrain

    base = generate_terrain("CS1", 0)
    landing_sid, ahead_sid = base.sequence[2][1], base.sequence[4][1]  # the same foot's next patch is ahead
    v = base.surfaces[landing_sid].vertices_w
    (x0, y0), (y1, z) = v[:, :2].min(axis=0), (v[:, 1].max(), base.surfaces[landing_sid].centre_w[2])
    x1, x2 = x0 + 0.35, base.surfaces[ahead_sid].vertices_w[:, 0].max()

    def flat(xa, xb, height, sid):  # counter-clockwise from above: edge 1 is the front (x = xb)
        return ContactSurface(np.array([[xa, y0, height], [xb, y0, height], [xb, y1, height], [xa, y1, height]]), sid)

    surfaces = list(base.surfaces)
    surfaces[landing_sid], surfaces[ahead_sid] = flat(x0, x1, z, landing_sid), flat(x1, x2, z + 0.12, ahead_sid)
    terrain = Terrain(surfaces, base.sequence, base.goal_com_pos_w, "rising", "CS1", 0, base.episode_steps)
    assert terrain.edge_rises_m(landing_sid)[1] == pytest.approx(0.12)  # the front edge
    a, b = terrain.surface(landing_sid).edge_halfspaces()
    settings, edge_margin = {"per_rise": 0.5, "max_m": 0.05}, 0.03
    extra = min(settings["max_m"], settings["per_rise"] * 0.12)

    def landing_clearance(patch: dict) -> float:
        def solve():
            loop = RhpLoop(baseline1_to.form, online=False, compiled=baseline1_to)
            _, result = loop.run_cycle(terrain, initial_start(terrain), None)
            assert result.converged and violations(check_plan(result.plan, terrain)) == {}
            return result.plan
        plan = under_config_patch(monkeypatch, patch, solve)
        slot = slice(0, 4) if plan.swing_foot == 0 else slice(4, 8)
        corners = plan.contact_pos_w[plan.executed_end_knot, slot]
        return float((b[1] - corners @ a[1]).min())

    common = {"contact": {"cop_margin_m": 0.0}, "planner": {"foot_edge_margin_m": edge_margin}}
    plain = landing_clearance(common)
    kept = landing_clearance({**common, "planner": {**common["planner"], "edge_rise_margin": settings}})
    # without it the toe goes to the plain margin (the step wants the whole patch); with it, no nearer than the sum
    assert plain == pytest.approx(edge_margin, abs=2e-3) and kept >= edge_margin + extra - 1e-4, (plain, kept)
