"""Crocoddyl's habit: the automatic derivatives of every constraint family and cost agree
with finite differences at random points."""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from lgrhp_core.terrain_gen import generate_terrain
from lgrhp_planner.rhp import RhpLoop, initial_start


def _random_point(to, rng):
    terrain = generate_terrain("CS1", 5)
    loop = RhpLoop(to.form, objective_provider=(lambda s: (None, 0.0)), compiled=to) if to.form.terminal == "local_objective" \
        else RhpLoop(to.form, compiled=to)
    start = initial_start(terrain)
    from lgrhp_core.cycle import LocalObjective

    objective = LocalObjective(np.r_[0.3, 0.0, 0.85, 0.3, 0, 0, 0, 0, 0], terrain.surface(start.next_surface_ids[0]).centre_w,
                               np.array([0.2, 0.8, 0.2])) if to.form.terminal == "local_objective" else None
    problem = loop.problem(terrain, start, objective)
    bounds = to.duration_bounds(problem)
    x = to.nominal_guess(problem, bounds)
    x = x + rng.normal(scale=0.05, size=x.shape) * np.maximum(np.abs(x), 1.0)
    return x, to.parameters(problem)


def _check_jacobian(fun_expr, x_sym, p_sym, x, p, rng, columns=60):
    f = ca.Function("f", [x_sym, p_sym], [fun_expr])
    jac = ca.Function("j", [x_sym, p_sym], [ca.jacobian(fun_expr, x_sym)])
    J = np.array(jac(x, p).full())
    cols = rng.choice(x.size, size=min(columns, x.size), replace=False)
    h = 1e-6
    for c in cols:
        dx = np.zeros_like(x)
        step = h * max(1.0, abs(x[c]))
        dx[c] = step
        fd = (np.array(f(x + dx, p).full()) - np.array(f(x - dx, p).full())).ravel() / (2 * step)
        scale = np.maximum(1.0, np.abs(J[:, c]))
        np.testing.assert_allclose(J[:, c] / scale, fd / scale, atol=2e-5, err_msg=f"column {c}")


@pytest.mark.parametrize("which", ["lgrhp_to", "baseline1_to"])
def test_constraint_families_match_finite_differences(which, request):
    to = request.getfixturevalue(which)
    rng = np.random.default_rng(0)
    x, p = _random_point(to, rng)
    b = to.builder
    assert set(b.constraints) >= {"initial_state", "dynamics", "friction", "unilateral", "surface_plane", "surface_edges",
                                  "step_reach", "com_kinematics", "angular_momentum_rate"}
    for family in b.constraints:
        rows = b.family_rows(family)
        _check_jacobian(to._g_sym[rows.tolist()], to._x_sym, to._p_sym, x, p, rng)


@pytest.mark.parametrize("which", ["lgrhp_to", "baseline1_to"])
def test_costs_match_finite_differences(which, request):
    to = request.getfixturevalue(which)
    rng = np.random.default_rng(1)
    x, p = _random_point(to, rng)
    for name, expr in to.builder.costs.items():
        _check_jacobian(expr, to._x_sym, to._p_sym, x, p, rng, columns=120)
