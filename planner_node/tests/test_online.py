"""The closed loop's planner side without ROS: a cycle's start from the measured state
(lgrhp_planner.online) and the TO stopped at its deadline."""
from __future__ import annotations

import numpy as np
import pytest

from lgrhp_core import LEFT, RIGHT
from lgrhp_core.cycle import EXECUTING, FAILED, ONLINE, STANDING, TIMEOUT, StepStart
from lgrhp_core.talos import load_talos
from lgrhp_core.terrain_gen import generate_terrain
from lgrhp_planner.online import (
    SWING_FOOT_SNAP_M,
    StartError,
    polytope_halfspaces,
    predicted_state,
    start_from_step,
    tracking_error_decay,
)
from lgrhp_planner.rhp import RhpLoop
from lgrhp_planner.to.formulation import baseline

TERRAIN = generate_terrain("CS1", 3)


@pytest.fixture(scope="module")
def first_plan():
    episode = RhpLoop(baseline(1), online=False).run_episode(TERRAIN, max_cycles=1)
    assert not episode.failed
    return episode.starts[0], episode.plans[0]


def _step(mode, plan_cycle, x, soles, surfaces, stamp=1.3, deadline=3.0, executed=0):
    rot = {f: np.eye(3) for f in soles}
    swing = TERRAIN.sequence[2 + plan_cycle][0] if 2 + plan_cycle < len(TERRAIN.sequence) else LEFT
    return StepStart(stamp, mode, executed, plan_cycle, swing, deadline, np.asarray(x, float),
                     soles, rot, surfaces)


def _sole(foothold):
    """The sole frame of a flat foot standing on ``foothold`` (the sole centre on the surface)."""
    return np.asarray(foothold, float) + np.array([0, 0, load_talos().foot.sole_to_box_bottom_m])


def test_the_measured_deviation_moves_the_next_start(first_plan):
    start, plan = first_plan
    stance = plan.swing_foot                 # lands in step 0: the stance foot of cycle 1
    swing = RIGHT if stance == LEFT else LEFT
    deviation = np.array([0.004, -0.003, 0.002, 0.02, -0.01, 0.0, 0.3, -0.2, 0.1])  # L is not carried over
    measured = plan.state(0) + deviation
    soles = {swing: _sole(start.foot_pos_w[swing] + [0.01, 0.005, 0.0]), stance: _sole(start.foot_pos_w[stance])}
    nxt = start_from_step(_step(EXECUTING, 1, measured, soles, dict(start.foot_surface_ids)), TERRAIN, plan)
    end = plan.state(plan.executed_end_knot)
    # the rule itself: the deviation of c and c_dot as the controller's CoM PD leaves it at the
    # step's end, none of L
    phi = tracking_error_decay(plan.executed_duration_s)
    carried = np.r_[phi[0, 0] * deviation[0:3] + phi[0, 1] * deviation[3:6],
                    phi[1, 0] * deviation[0:3] + phi[1, 1] * deviation[3:6]]
    x0, scale = predicted_state(plan, measured)
    assert scale == 1.0
    np.testing.assert_allclose(x0[0:6], end[0:6] + carried, atol=1e-12)
    np.testing.assert_allclose(x0[6:9], end[6:9], atol=1e-12)
    # without feedback (kp = 0) the whole position deviation, and the velocity's drift, remain
    x0_open, _ = predicted_state(plan, measured, com_kp=0.0)
    duration = plan.executed_duration_s
    np.testing.assert_allclose(x0_open[0:6] - end[0:6], np.r_[deviation[0:3] + duration * deviation[3:6], deviation[3:6]],
                               atol=1e-12)
    # in the cycle start, as far as the kinematic polytopes allow
    assert 0.0 <= nxt.deviation_scale <= 1.0
    np.testing.assert_allclose(nxt.x0[0:6], end[0:6] + nxt.deviation_scale * carried, atol=1e-12)
    np.testing.assert_allclose(nxt.x0[6:9], end[6:9], atol=1e-12)
    # the foot that swings next starts where the plan has it while it stands within
    # SWING_FOOT_SNAP_M of there (11 mm here), the landing foot at the plan's landing
    np.testing.assert_allclose(nxt.foot_pos_w[swing], plan.foot_pos_w[1], atol=1e-12)
    np.testing.assert_allclose(nxt.foot_pos_w[stance], plan.foot_pos_w[2])
    assert nxt.foot_surface_ids[stance] == plan.foot_surface_ids[2] and nxt.swing_foot == swing
    assert nxt.next_surface_ids == [sid for _, sid in TERRAIN.sequence[3:]]
    assert (nxt.cycle, nxt.stamp_s, nxt.deadline_s, nxt.time_budget_s) == (1, 1.3, 3.0, pytest.approx(1.7))


def test_a_swing_foot_that_slipped_starts_where_it_is(first_plan):
    start, plan = first_plan
    stance = plan.swing_foot
    swing = RIGHT if stance == LEFT else LEFT
    assert SWING_FOOT_SNAP_M == pytest.approx(0.02)
    for offset, measured_kept in (([0.019, 0.0, 0.0], False), ([0.03, -0.01, 0.0], True)):
        soles = {swing: _sole(plan.foot_pos_w[1] + offset), stance: _sole(start.foot_pos_w[stance])}
        nxt = start_from_step(_step(EXECUTING, 1, plan.state(0), soles, dict(start.foot_surface_ids)), TERRAIN, plan)
        expected = plan.foot_pos_w[1] + offset if measured_kept else plan.foot_pos_w[1]
        np.testing.assert_allclose(nxt.foot_pos_w[swing], expected, atol=1e-9)
        # the second start puts it where the plan has it in any case
        again = start_from_step(_step(EXECUTING, 1, plan.state(0), soles, dict(start.foot_surface_ids)), TERRAIN, plan,
                                predicted=True)
        np.testing.assert_allclose(again.foot_pos_w[swing], plan.foot_pos_w[1], atol=1e-12)


def test_a_deviation_beyond_the_kinematic_polytopes_is_scaled_down(first_plan):
    start, plan = first_plan
    stance = plan.swing_foot
    feet = dict(start.foot_pos_w)
    feet[stance] = plan.foot_pos_w[2]
    surfaces = dict(start.foot_surface_ids)
    surfaces[stance] = int(plan.foot_surface_ids[2])
    limits = [polytope_halfspaces(f, feet[f], TERRAIN.surface(surfaces[f])) for f in (LEFT, RIGHT)]
    big = np.r_[0.0, 0.0, -0.4, np.zeros(6)]  # the CoM 40 cm lower: outside every polytope
    x0, scale = predicted_state(plan, plan.state(0) + big, limits, com_kp=0.0)  # the deviation kept whole
    assert 0.0 <= scale < 1.0
    end = plan.state(plan.executed_end_knot)
    np.testing.assert_allclose(x0[0:6], end[0:6] + scale * big[0:6])
    for a, b in limits:  # the scaled start keeps the margin (to rounding)
        assert np.all(a @ x0[0:3] <= b + 1e-9)


def test_standing_starts_and_bad_step_starts(first_plan):
    start, plan = first_plan
    soles = {f: _sole(p) for f, p in start.foot_pos_w.items()}
    x = np.r_[start.x0[0:3] + [0.01, 0, 0], np.zeros(3), [0.5, 0.5, 0.5]]
    standing = start_from_step(_step(STANDING, 0, x, soles, dict(start.foot_surface_ids), executed=-1), TERRAIN, None)
    np.testing.assert_allclose(standing.x0, np.r_[x[0:6], 0, 0, 0])
    for f in (LEFT, RIGHT):
        np.testing.assert_allclose(standing.foot_pos_w[f], start.foot_pos_w[f], atol=1e-9)
    with pytest.raises(StartError, match="no plan for the executing cycle"):
        start_from_step(_step(EXECUTING, 1, x, soles, dict(start.foot_surface_ids)), TERRAIN, None)
    with pytest.raises(StartError, match="unknown surface 999"):
        start_from_step(_step(STANDING, 0, x, soles, {LEFT: 999, RIGHT: 1}, executed=-1), TERRAIN, None)
    bad = _step(STANDING, 0, x, soles, dict(start.foot_surface_ids), executed=-1)
    bad.swing_foot = 1 - bad.swing_foot
    with pytest.raises(StartError, match="says foot"):
        start_from_step(bad, TERRAIN, None)
    with pytest.raises(StartError, match="beyond the terrain"):
        start_from_step(_step(STANDING, 500, x, soles, dict(start.foot_surface_ids), executed=-1), TERRAIN, None)
    nan = _step(STANDING, 0, np.full(9, np.nan), soles, dict(start.foot_surface_ids), executed=-1)
    with pytest.raises(ValueError, match="NaN"):
        nan.validate()


def test_the_to_stops_at_its_deadline(first_plan):
    start, _ = first_plan
    loop = RhpLoop(baseline(1), online=True)
    report, result = loop.run_cycle(TERRAIN, start, None, time_left=lambda: 0.01)
    assert report.status == TIMEOUT and result.stopped_at_deadline and not result.converged
    assert result.solve_time_s < 0.2 and "deadline" in report.message
    report, _ = loop.run_cycle(TERRAIN, start, None, time_left=lambda: -0.1)  # no time left at all: no solve
    assert report.status == TIMEOUT and report.iterations == 0
    report, result = loop.run_cycle(TERRAIN, start, None, time_left=lambda: 30.0)
    assert report.status == ONLINE and result.converged
    report, _ = loop.run_cycle(TERRAIN, start, None)  # offline: no limit
    assert report.status in (ONLINE, TIMEOUT) and report.status != FAILED


def test_the_to_stops_at_an_iteration_limit(first_plan):
    start, _ = first_plan
    loop = RhpLoop(baseline(1), online=False)
    report, result = loop.run_cycle(TERRAIN, start, None, max_iterations=3)
    assert report.status == FAILED and not result.converged and not result.stopped_at_deadline
    assert result.iterations == 3 and "iteration limit (3)" in report.message
    # the limit is the solve's alone: the next solve runs to convergence
    report, result = loop.run_cycle(TERRAIN, start, None)
    assert report.status == ONLINE and result.iterations > 3


def test_the_predicted_start_puts_the_feet_where_the_plans_put_them(first_plan):
    start, plan = first_plan
    stance = plan.swing_foot
    swing = RIGHT if stance == LEFT else LEFT
    measured = plan.state(0) + np.r_[0.01, 0.0, 0.0, 0.05, 0.0, 0.0, 0.0, 0.0, 0.0]
    soles = {swing: _sole(start.foot_pos_w[swing] + [-0.006, -0.007, 0.0]), stance: _sole(start.foot_pos_w[stance])}
    step = _step(EXECUTING, 1, measured, soles, dict(start.foot_surface_ids))
    nxt = start_from_step(step, TERRAIN, plan, predicted=True)
    np.testing.assert_allclose(nxt.x0, plan.state(plan.executed_end_knot))
    assert nxt.deviation_scale == 0.0
    np.testing.assert_allclose(nxt.foot_pos_w[swing], plan.foot_pos_w[1])
    np.testing.assert_allclose(nxt.foot_pos_w[stance], plan.foot_pos_w[2])
    # standing after a fallback: the measured CoM, the feet of the last executed plan
    standing = _step(STANDING, 1, measured, soles, {swing: start.foot_surface_ids[swing], stance: int(plan.foot_surface_ids[2])},
                     executed=-1)
    nxt = start_from_step(standing, TERRAIN, None, predicted=True, previous=plan)
    np.testing.assert_allclose(nxt.x0[0:6], measured[0:6])
    np.testing.assert_allclose(nxt.foot_pos_w[swing], plan.foot_pos_w[1])
    np.testing.assert_allclose(nxt.foot_pos_w[stance], plan.foot_pos_w[2])


@pytest.mark.parametrize("kp", [4.0, 25.0, 100.0])
def test_the_tracking_error_decay_is_the_pd_s_solution(kp):
    """Phi(t) against the critically damped PD e_ddot = -kp e - 2 sqrt(kp) e_dot integrated
    numerically (scipy), from a position and a velocity error."""
    from scipy.integrate import solve_ivp

    def pd(_t, y):
        return [y[1], -kp * y[0] - 2 * np.sqrt(kp) * y[1]]

    for e0 in ([0.03, 0.0], [0.0, 0.2], [-0.02, 0.1]):
        for t in (0.3, 1.0, 1.7):
            numeric = solve_ivp(pd, (0.0, t), e0, rtol=1e-10, atol=1e-12).y[:, -1]
            np.testing.assert_allclose(tracking_error_decay(t, kp) @ e0, numeric, atol=1e-8)
    np.testing.assert_allclose(tracking_error_decay(0.0, kp), np.eye(2))


def test_the_synchronized_charge_counts_the_planner_threads_own_work_and_the_oracle_wait():
    """On 'thread_cpu' a cycle is charged its thread's CPU time plus the wall time of its waits
    for the oracle: time the thread did not run (another process had the core) is not charged."""
    import time

    from lgrhp_planner.planner_node import ChargedTime
    from lgrhp_planner.to.deadline import CLOCKS

    charged = ChargedTime(CLOCKS["thread_cpu"])
    time.sleep(0.2)  # not running: not charged
    assert charged() < 0.05
    with charged.waiting():  # waiting for another node: its wall time is charged
        time.sleep(0.2)
    assert 0.2 <= charged() < 0.3
    end = time.thread_time() + 0.1
    while time.thread_time() < end:  # the thread's own work
        pass
    assert 0.3 <= charged() < 0.45
    wall = ChargedTime(CLOCKS["wall"])
    time.sleep(0.1)
    assert wall() >= 0.1  # the wall clock charges the sleep


def test_the_to_stops_at_a_deadline_on_the_threads_cpu_clock(first_plan):
    import time

    start, _ = first_plan
    loop = RhpLoop(baseline(1), online=True, clock=time.thread_time)
    report, result = loop.run_cycle(TERRAIN, start, None, time_left=lambda: 0.01)
    assert report.status == TIMEOUT and result.stopped_at_deadline and not result.converged
    assert 0.0 < result.solve_time_s < 0.2
    report, result = loop.run_cycle(TERRAIN, start, None, time_left=lambda: 30.0)  # time enough: solved
    assert report.status == ONLINE and result.converged and result.solve_time_s < 30.0
