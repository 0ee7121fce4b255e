"""planner_node in its own process: plans for a terrain sent over DDS, reports bad input as
FAILED and keeps running."""
from __future__ import annotations

import time

import numpy as np
import pytest
from ros_helpers import venv_script

from lgrhp_ros import topics


def _spin_until(node, predicate, timeout_s, what):
    import rclpy

    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
        if predicate():
            return
    raise AssertionError(f"timed out waiting for {what}")


def _latched(node, msg_type, topic):

    qos = topics.latched_qos()
    return node.create_publisher(msg_type, topic, qos)


def test_baseline_planner_node_plans_and_survives_a_bad_terrain(processes, rcl_node):
    from lgrhp_core.cycle import FAILED, ONLINE, TIMEOUT
    from lgrhp_core.terrain_gen import generate_terrain
    from lgrhp_msgs.msg import CentroidalPlan, CycleReport
    from lgrhp_msgs.msg import Terrain as TerrainMsg
    from lgrhp_planner.checker import check_plan, violations
    from lgrhp_ros.conversions import plan_from_msg, terrain_to_msg

    planner = processes.start("planner", [venv_script("lgrhp-planner"), "--ros-args", "-p", "method:=baseline",
                                          "-p", "loop:=open", "-p", "prediction_steps:=1", "-p", "max_cycles:=2"])
    plans, reports = [], []
    rcl_node.create_subscription(CentroidalPlan, topics.PLAN, plans.append, 10)
    rcl_node.create_subscription(CycleReport, topics.CYCLE_REPORT, reports.append, 10)
    terrain = generate_terrain("CS1", 2)
    pub = _latched(rcl_node, TerrainMsg, topics.TERRAIN)
    _spin_until(rcl_node, lambda: pub.get_subscription_count() > 0 and rcl_node.count_publishers(topics.CYCLE_REPORT) > 0,
                60, "the planner to start")
    pub.publish(terrain_to_msg(terrain))
    _spin_until(rcl_node, lambda: len(reports) >= 2 and len(plans) >= 2, 120, "two cycles")
    assert [r.status for r in reports] in ([ONLINE, ONLINE], [ONLINE, TIMEOUT], [TIMEOUT, ONLINE], [TIMEOUT, TIMEOUT])
    assert [r.cycle for r in reports] == [0, 1] and all(r.method == "baseline_ph1" for r in reports)
    for msg in plans:
        plan = plan_from_msg(msg)
        assert plan.num_steps == 2 and violations(check_plan(plan, terrain)) == {}

    bad = terrain_to_msg(terrain)
    bad.surfaces[3].vertices_w[2].z = float("nan")
    reports.clear()
    pub.publish(bad)
    _spin_until(rcl_node, lambda: reports, 60, "a report on the bad terrain")
    assert reports[0].status == FAILED and "invalid terrain" in reports[0].message and "surface 3" in reports[0].message
    time.sleep(1.0)
    assert planner.poll() is None, "the planner must keep running after bad input"


def test_lgrhp_planner_node_rejects_a_nan_objective(processes, rcl_node):
    from lgrhp_core.cycle import FAILED
    from lgrhp_core.terrain_gen import generate_terrain
    from lgrhp_msgs.msg import CycleReport, CycleStart, LocalObjective
    from lgrhp_msgs.msg import Terrain as TerrainMsg
    from lgrhp_ros.conversions import terrain_to_msg

    planner = processes.start("planner", [venv_script("lgrhp-planner"), "--ros-args", "-p", "method:=lgrhp", "-p", "loop:=open"])
    starts, reports = [], []
    rcl_node.create_subscription(CycleStart, topics.CYCLE_START, starts.append, 10)
    rcl_node.create_subscription(CycleReport, topics.CYCLE_REPORT, reports.append, 10)
    answer = rcl_node.create_publisher(LocalObjective, topics.LOCAL_OBJECTIVE, 10)
    pub = _latched(rcl_node, TerrainMsg, topics.TERRAIN)
    _spin_until(rcl_node, lambda: pub.get_subscription_count() > 0 and answer.get_subscription_count() > 0, 60, "the planner")
    pub.publish(terrain_to_msg(generate_terrain("CS1", 1)))
    _spin_until(rcl_node, lambda: starts, 60, "a cycle start")
    assert starts[0].cycle == 0 and starts[0].time_budget_s > 0 and starts[0].terrain_name == "CS1_00001"
    obj = LocalObjective(cycle=starts[0].cycle, swing_foot=starts[0].swing_foot, terrain_name=starts[0].terrain_name)
    obj.target_state.com_pos_w.x = float("nan")
    obj.phase_durations_s = [0.2, 0.8, 0.2]
    answer.publish(obj)
    _spin_until(rcl_node, lambda: reports, 60, "a report")
    assert reports[0].status == FAILED and "NaN" in reports[0].message
    assert reports[0].oracle_time_s > 0
    time.sleep(1.0)
    assert planner.poll() is None


def test_closed_loop_planner_plans_step_starts_and_rejects_bad_ones(processes, rcl_node):
    from lgrhp_core.cycle import FAILED, STANDING, StepStart
    from lgrhp_core.stance import initial_start
    from lgrhp_core.talos import load_talos
    from lgrhp_core.terrain_gen import generate_terrain
    from lgrhp_msgs.msg import CentroidalPlan, CycleReport
    from lgrhp_msgs.msg import StepStart as StepStartMsg
    from lgrhp_msgs.msg import Terrain as TerrainMsg
    from lgrhp_ros.conversions import plan_from_msg, stamp_to_s, step_start_to_msg, terrain_to_msg

    planner = processes.start("planner", [venv_script("lgrhp-planner"), "--ros-args", "-p", "method:=baseline",
                                          "-p", "sim_mode:=synchronized"])
    plans, reports = [], []
    rcl_node.create_subscription(CentroidalPlan, topics.PLAN, plans.append, 10)
    rcl_node.create_subscription(CycleReport, topics.CYCLE_REPORT, reports.append, 10)
    steps = rcl_node.create_publisher(StepStartMsg, topics.STEP_START, 10)
    terrain = generate_terrain("flat", 0)
    pub = _latched(rcl_node, TerrainMsg, topics.TERRAIN)
    _spin_until(rcl_node, lambda: pub.get_subscription_count() > 0, 60, "the planner to start")
    pub.publish(terrain_to_msg(terrain))
    # the planner listens for step starts only once it is ready for them
    _spin_until(rcl_node, lambda: steps.get_subscription_count() > 0, 60, "the planner to subscribe to the step starts")
    start = initial_start(terrain)
    sole_up = np.array([0, 0, load_talos().foot.sole_to_box_bottom_m])
    soles = {f: p + sole_up for f, p in start.foot_pos_w.items()}

    def step_start(stamp, deadline, x=start.x0):
        return step_start_to_msg(StepStart(stamp, STANDING, -1, 0, start.swing_foot, deadline, x, soles,
                                           {f: np.eye(3) for f in soles}, dict(start.foot_surface_ids)))

    bad = step_start(0.5, 1.8, np.full(9, np.nan))
    steps.publish(bad)
    _spin_until(rcl_node, lambda: reports, 60, "a report on the NaN step start")
    assert reports[0].status == FAILED and "NaN" in reports[0].message and not plans
    assert stamp_to_s(reports[0].deadline) == pytest.approx(1.8)
    steps.publish(step_start(1.0, 2.3))
    _spin_until(rcl_node, lambda: plans and len(reports) >= 2, 60, "a plan for the standing start")
    plan, report = plans[0], reports[1]
    assert report.status != FAILED and plan.cycle == 0
    assert stamp_to_s(plan.start_time) == pytest.approx(2.3) and plan.start_time == report.deadline
    # synchronized: ready = the measurement's time + the compute time, charged as simulated time
    assert stamp_to_s(plan.ready_time) == pytest.approx(1.0 + report.total_time_s, abs=0.05)
    np.testing.assert_allclose(plan_from_msg(plan).state(0)[0:3], start.x0[0:3], atol=1e-6)
    steps.publish(step_start(0.8, 2.0))  # older than the last one: stale
    time.sleep(2.0)
    rclpy_spin_briefly(rcl_node)
    assert len(reports) == 2 and len(plans) == 1, "a stale step start must not be planned"
    assert planner.poll() is None, "the planner must keep running after bad input"
    assert "stale step start" in planner.log_path.read_text()


def rclpy_spin_briefly(node, seconds: float = 0.5) -> None:
    import rclpy

    end = time.monotonic() + seconds
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
