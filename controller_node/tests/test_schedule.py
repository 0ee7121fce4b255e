"""The controller's side of the receding-horizon loop (lgrhp_controller.tracking), without ROS:
which plan runs when, the step starts it announces, the deadline rule and the fallback."""
from __future__ import annotations

import numpy as np
import pytest

from lgrhp_controller.tracking import PlanSchedule
from lgrhp_core.cycle import EXECUTING, FAILED, FALLBACK, STANDING, TIMEOUT

BUDGET_S = 1.3


@pytest.fixture(scope="module")
def episode():
    """A terrain and the plans of its first two cycles (LG-RHP's ground truth is not needed:
    the 1-step-PH baseline, offline)."""
    from lgrhp_core.terrain_gen import generate_terrain
    from lgrhp_planner.rhp import RhpLoop
    from lgrhp_planner.to.formulation import baseline

    terrain = generate_terrain("CS1", 3)
    ep = RhpLoop(baseline(1), online=False).run_episode(terrain, max_cycles=2)
    assert not ep.failed
    return terrain, ep.plans


@pytest.fixture(scope="module")
def robot():
    from lgrhp_core.talos import load_talos

    talos = load_talos()
    placements = talos.sole_placements(talos.q_reference)
    soles = {f: (p.translation.copy(), p.rotation.copy()) for f, p in placements.items()}
    return soles, talos.com(talos.q_reference), talos.mass_kg * 9.81


def _schedule(terrain, robot, synchronized, **kw):
    _, _, weight = robot
    return PlanSchedule(weight, 0.003, 0.05, 0.06, terrain, expected_cycles=2, synchronized=synchronized,
                        standing_budget_s=BUDGET_S, fallback_stand_s=0.5, max_attempts=2, **kw)


def _started(terrain, robot, synchronized, **kw):
    """A schedule past its first tick (the STANDING step start for cycle 0 taken)."""
    soles, com, _ = robot
    sched = _schedule(terrain, robot, synchronized, **kw)
    sched.reference(0.0, soles, com)
    _take(sched)
    return sched


def _take(sched):
    events, sched.events[:] = list(sched.events), []
    return events


@pytest.mark.parametrize("synchronized", [True, False])
def test_each_step_starts_at_its_deadline_and_asks_for_the_next_cycle(episode, robot, synchronized):
    terrain, plans = episode
    soles, com, _ = robot
    sched = _schedule(terrain, robot, synchronized)
    assert sched.reference(0.0, soles, com).cycle == -1  # stands
    (ev,) = _take(sched)
    assert (ev.mode, ev.plan_cycle, ev.deadline_s, ev.swing_foot) == (STANDING, 0, BUDGET_S, terrain.sequence[2][0])
    assert ev.surface_ids == {f: s for f, s in terrain.sequence[:2]}
    # a plan ready at 0.2 s for the step that starts at the deadline: it waits for the deadline
    assert sched.offer_plan(plans[0], 0, BUDGET_S, 0.2, now_s=0.2) == ""
    assert sched.reference(1.0, soles, com).cycle == -1 and not _take(sched)
    ref = sched.reference(BUDGET_S, soles, com)
    assert ref.cycle == 0 and sched.current.t0 == pytest.approx(BUDGET_S)
    (ev,) = _take(sched)
    end = BUDGET_S + plans[0].executed_duration_s
    assert (ev.mode, ev.executed_cycle, ev.plan_cycle, ev.deadline_s) == (EXECUTING, 0, 1, pytest.approx(end))
    assert ev.swing_foot == terrain.sequence[3][0] != terrain.sequence[2][0]
    assert sched.offer_plan(plans[1], 1, end, end - 0.5, now_s=end - 0.5) == ""
    assert sched.reference(end + 0.001, soles, com).cycle == 1 and sched.current.t0 == pytest.approx(end)
    (ev,) = _take(sched)
    assert (ev.mode, ev.executed_cycle, ev.plan_cycle) == (EXECUTING, 1, -1)  # the episode's last step: nothing to plan
    assert ev.surface_ids[plans[0].swing_foot] == plans[0].foot_surface_ids[2]  # the landed foot's new surface
    sched.reference(sched.current.end_time_s + 0.01, soles, com)
    assert sched.done and not sched.failed and [s.cycle for s in sched.steps] == [0, 1]


def test_plans_for_another_step_are_refused(episode, robot):
    terrain, plans = episode
    soles, com, _ = robot
    sched = _schedule(terrain, robot, synchronized=False)
    sched.reference(0.0, soles, com)
    assert "not for the next step" in sched.offer_plan(plans[0], 1, BUDGET_S, 0.1, now_s=0.1)      # wrong cycle
    assert "not for the next step" in sched.offer_plan(plans[0], 0, BUDGET_S + 0.5, 0.1, now_s=0.1)  # wrong start
    assert "swings foot" in sched.offer_plan(plans[1], 0, BUDGET_S, 0.1, now_s=0.1)                 # wrong foot
    assert "after its step's start" in sched.offer_plan(plans[0], 0, BUDGET_S, 1.2, now_s=BUDGET_S + 0.01)  # arrived late


def test_synchronized_waits_for_the_verdict_then_falls_back_on_a_late_plan(episode, robot):
    terrain, plans = episode
    soles, com, _ = robot
    sched = _started(terrain, robot, synchronized=True)
    assert sched.reference(BUDGET_S, soles, com) is None and sched.waiting  # no verdict yet: the simulator waits
    # the compute time, charged as simulated time, made the plan ready after its start
    assert sched.offer_plan(plans[0], 0, BUDGET_S, BUDGET_S + 0.2, now_s=BUDGET_S) == ""
    ref = sched.reference(BUDGET_S, soles, com)
    assert ref is not None and ref.cycle == -1 and sched.current is None  # never executed as if on time
    (ev,) = _take(sched)
    assert ev.mode == FALLBACK and ev.executed_cycle == 0 and "after its start" in ev.reason
    standing = sched.reference(BUDGET_S + 0.1, soles, com)
    assert all(f.in_contact for f in standing.feet.values())  # both feet down
    np.testing.assert_allclose(standing.com_pos_w[:2], 0.5 * (soles[0][0] + soles[1][0])[:2])  # CoM over the support
    # after the fallback stand the same cycle is planned again from the standing state
    sched.reference(BUDGET_S + 0.5, soles, com)
    (ev,) = _take(sched)
    assert (ev.mode, ev.plan_cycle, ev.deadline_s) == (STANDING, 0, pytest.approx(BUDGET_S + 0.5 + BUDGET_S))
    # a FAILED report settles the verdict: no wait, a second fallback fails the episode (max_attempts 2)
    sched.offer_report(0, FAILED, ev.deadline_s, "ipopt returned Infeasible_Problem_Detected")
    assert sched.reference(ev.deadline_s, soles, com) is not None
    (ev2,) = _take(sched)
    assert ev2.mode == FALLBACK and "FAILED" in ev2.reason and "Infeasible" in ev2.reason
    assert sched.failed and sched.done and "2 step starts in a row" in sched.failed


def test_realtime_never_waits(episode, robot):
    terrain, plans = episode
    soles, com, _ = robot
    sched = _started(terrain, robot, synchronized=False)
    sched.offer_report(0, TIMEOUT, BUDGET_S, "stopped at the deadline")
    assert sched.reference(BUDGET_S + 0.001, soles, com).cycle == -1
    (ev,) = _take(sched)
    assert ev.mode == FALLBACK and "TIMEOUT" in ev.reason


def test_a_planner_that_never_answers_ends_the_synchronized_wait(episode, robot):
    terrain, _ = episode
    soles, com, _ = robot
    sched = _schedule(terrain, robot, synchronized=True, verdict_timeout_s=0.05)
    sched.reference(0.0, soles, com)
    assert sched.reference(BUDGET_S, soles, com) is None
    import time

    time.sleep(0.06)
    assert sched.reference(BUDGET_S, soles, com) is not None
    assert "no answer from the planner" in sched.events[-1].reason
