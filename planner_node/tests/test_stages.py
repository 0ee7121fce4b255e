"""The TO in stage order (lgrhp_planner.to.stages) is the same NLP as the builder's, has the
structure fatrop needs, and fatrop's plan of a cycle satisfies every constraint."""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from lgrhp_core.terrain_gen import generate_terrain
from lgrhp_planner.checker import check_plan, violations
from lgrhp_planner.rhp import RhpLoop, initial_start, perfect_objective_provider
from lgrhp_planner.to.formulation import lgrhp
from lgrhp_planner.to.nlp import NlpBuilder
from lgrhp_planner.to.schedule import Schedule
from lgrhp_planner.to.stages import stage_ordered


@pytest.fixture(scope="module")
def fatrop_to():
    return lgrhp(solver="fatrop").build()


@pytest.mark.parametrize("which", ["lgrhp", "baseline1"])
def test_stage_order_is_the_same_nlp(which, lgrhp_to, baseline1_to):
    to = lgrhp_to if which == "lgrhp" else baseline1_to
    so = stage_ordered(to.builder, to.sch)
    rng = np.random.default_rng(3)
    x, p = rng.normal(size=to.builder.num_variables), rng.normal(size=to.builder.num_parameters)
    f0, g0 = ca.Function("o", [to._x_sym, to._p_sym], [to._f_sym, to._g_sym])(x, p)
    f1, g1 = ca.Function("s", [so.nlp["x"], so.nlp["p"]], [so.nlp["f"], so.nlp["g"]])(so.to_stage_order(x), p)
    g0, g1 = np.array(g0).ravel(), np.array(g1).ravel()
    rows = so.g_src >= 0
    assert float(f1) == pytest.approx(float(f0), rel=1e-12)
    assert np.allclose(g1[rows], g0[so.g_src[rows]], rtol=1e-12, atol=1e-9)
    assert np.all(g1[~rows] == 0.0)  # the copies of T and p agree
    assert sorted(so.g_src[rows]) == list(range(to.builder.num_constraints))  # every row, once
    assert np.array_equal(so.from_stage_order(so.to_stage_order(x)), x)
    # stages: one per knot; a state is x_k plus the copies of T and p; controls are the forces
    n_global = to.builder.variables["T"].size + to.builder.variables["p"].size
    assert so.horizon == to.sch.num_intervals
    assert set(so.nx) == {9 + n_global} and so.nu[-1] == 0
    assert sum(so.nx) + sum(so.nu) == len(so.x_src)


def test_stage_order_has_fatrops_structure(lgrhp_to):
    """The Lagrangian's Hessian is block-diagonal by stage, and each gap-closing row has
    coefficient exactly 1 on the next stage's state (fatrop checks both)."""
    so = stage_ordered(lgrhp_to.builder, lgrhp_to.sch)
    x, g, f = so.nlp["x"], so.nlp["g"], so.nlp["f"]
    lam = ca.SX.sym("lam", g.numel())
    hess = ca.hessian(f + ca.dot(lam, g), x)[0].sparsity()
    stage_of = np.concatenate([[k] * (so.nx[k] + so.nu[k]) for k in range(so.horizon + 1)])
    rows, cols = hess.get_triplet()
    assert all(stage_of[r] == stage_of[c] for r, c in zip(rows, cols))
    jac = ca.Function("j", [x, so.nlp["p"]], [ca.jacobian(g, x)])
    rng = np.random.default_rng(0)
    J = np.array(jac(rng.normal(size=x.numel()), rng.normal(size=so.nlp["p"].numel())))
    row0, col0 = 0, 0
    for k in range(so.horizon):
        col_next = col0 + so.nx[k] + so.nu[k]
        block = J[row0:row0 + so.nx[k + 1], col_next:col_next + so.nx[k + 1]]
        assert np.array_equal(block, np.eye(so.nx[k + 1]))
        assert not J[row0:row0 + so.nx[k + 1] + so.ng[k], col_next + so.nx[k + 1]:].any()  # nothing further on
        row0, col0 = row0 + so.nx[k + 1] + so.ng[k], col_next


def test_a_row_reading_two_stages_is_refused():
    sch = Schedule(1, 2)
    b = NlpBuilder()
    x = b.variable("x", (9, sch.num_knots))
    b.variable("T", (sch.num_phases,))
    b.variable("p", (3, 1))
    for k in range(sch.num_intervals):
        b.constrain("dynamics", x[:, k + 1] - x[:, k], 0.0, 0.0)
    b.constrain("smoothness", x[0, 2] - x[0, 0], -1.0, 1.0)
    with pytest.raises(ValueError, match="'smoothness' reads the states or controls of stages \\[0, 2\\]"):
        stage_ordered(b, sch)


def test_fatrop_plans_a_cycle_that_satisfies_every_constraint(fatrop_to, lgrhp_to):
    terrain = generate_terrain("CS1", 0)
    start = initial_start(terrain)
    objective, _ = perfect_objective_provider(terrain, 3)(start)
    loop = RhpLoop(fatrop_to.form, objective_provider=lambda s: (objective, 0.0), compiled=fatrop_to)
    problem = loop.problem(terrain, start, objective)
    report, result = loop.run_cycle(terrain, start, None)
    assert result.converged, result.message
    assert report.solver == "fatrop" and report.status_name == "ONLINE"
    assert violations(check_plan(result.plan, terrain, fatrop_to.duration_bounds(problem, 0.6))) == {}
    # a local solution of the same NLP as Ipopt's, within a fraction of a percent of its cost
    reference = lgrhp_to.solve(problem, 0.6)
    assert reference.converged
    assert result.cost == pytest.approx(reference.cost, rel=1e-2)
    assert np.allclose(result.plan.com_pos_w, reference.plan.com_pos_w, atol=0.02)
