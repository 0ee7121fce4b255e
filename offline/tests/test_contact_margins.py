"""The contact-margin analysis (lgrhp_offline.contact_margins): a plan's corner forces and the
wrench they make about the sole frame's origin give the same centre of pressure and friction
use, on a tilted, yawed foot; margins and minima as defined."""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from lgrhp_core import LEFT, RIGHT
from lgrhp_core.plan import Plan
from lgrhp_offline import contact_margins as cm

HALF = np.array([0.105, 0.065])
SOLE_HEIGHT = 0.003
WEIGHT = 900.0


def _foot_corners(centre, rot, half=HALF):
    """(4, 3) world corners front-left, rear-left, rear-right, front-right of a sole."""
    signs = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]], float)
    return np.array([centre + rot @ np.array([sx * half[0], sy * half[1], 0.0]) for sx, sy in signs])


def _one_knot_plan(left_corners, left_forces, right_corners, right_forces) -> Plan:
    """A plan whose executed step is 3 phases of 1 knot, the same forces at every knot."""
    k = 4
    pos = np.tile(np.concatenate([left_corners, right_corners])[None], (k, 1, 1))
    force = np.tile(np.concatenate([left_forces, right_forces])[None], (k, 1, 1))
    return Plan(knot_times_s=np.array([0.0, 0.1, 0.9, 1.0]), com_pos_w=np.zeros((k, 3)), com_vel_w=np.zeros((k, 3)),
                ang_mom_w=np.zeros((k, 3)), contact_pos_w=pos, contact_force_w=force,
                contact_surface_ids=np.zeros((k, 2), int), phase_durations_s=np.array([0.1, 0.8, 0.1]),
                foot_pos_w=np.zeros((3, 3)), foot_ids=np.array([0, 1, 0]), foot_surface_ids=np.zeros(3, int),
                knots_per_phase=1, mass_kg=90.0, swing_foot=LEFT)


def test_planned_and_measured_centre_of_pressure_and_friction_agree():
    rng = np.random.default_rng(3)
    rot = pin.rpy.rpyToMatrix(0.15, -0.25, 0.4)  # a tilted, yawed sole
    centre = np.array([0.3, -0.1, 0.05])
    corners = _foot_corners(centre, rot)
    normal = rot[:, 2]
    # corner forces: normal loads and tangential components of either sign
    loads = np.array([120.0, 60.0, 200.0, 20.0])
    forces = np.array([n * normal + rot @ np.array([*rng.uniform(-0.2, 0.2, 2) * n, 0.0]) for n in loads])
    plan = _one_knot_plan(corners, forces, corners, np.zeros((4, 3)))
    planned = cm.planned_foot_series(plan, 10.0, LEFT, HALF, WEIGHT)
    assert len(planned.t) == 3 and planned.t[0] == pytest.approx(10.0)
    # the CoP in the sole frame is the load-weighted mean of the corners
    corners_sole = (rot.T @ (corners - centre).T).T[:, :2]
    expected_cop = loads @ corners_sole / loads.sum()
    np.testing.assert_allclose(planned.cop[0], expected_cop, atol=1e-12)
    np.testing.assert_allclose(planned.normal_n[0], loads.sum(), rtol=1e-12)
    total_sole = rot.T @ forces.sum(axis=0)
    assert planned.friction_ratio[0] == pytest.approx(np.hypot(*total_sole[:2]) / total_sole[2], rel=1e-12)
    assert planned.margin_m[0] == pytest.approx(np.min(HALF - np.abs(expected_cop)))
    # the same forces as the simulator reports them: force and torque about the sole frame's
    # origin (SOLE_HEIGHT above the contact plane), sole axes
    origin = centre + SOLE_HEIGHT * normal
    torque_w = sum(np.cross(c - origin, f) for c, f in zip(corners, forces))
    wrench = np.concatenate([rot.T @ forces.sum(axis=0), rot.T @ torque_w])
    measured = cm.measured_foot_series([(10.0, wrench), (10.02, 0.05 * wrench)], HALF, SOLE_HEIGHT, WEIGHT)
    assert len(measured.t) == 1  # the lightly loaded sample is not counted
    np.testing.assert_allclose(measured.cop[0], expected_cop, atol=1e-12)
    assert measured.friction_ratio[0] == pytest.approx(planned.friction_ratio[0], rel=1e-12)
    # the unloaded right foot has no loaded knot
    assert len(cm.planned_foot_series(plan, 10.0, RIGHT, HALF, WEIGHT).t) == 0


def test_margins_of_a_centre_of_pressure_on_and_outside_the_edge():
    cops = np.array([[0.0, 0.0], [0.105, 0.0], [0.0, -0.07], [0.05, 0.05]])
    np.testing.assert_allclose(cm.cop_margin(cops, HALF), [0.065, 0.0, -0.005, 0.015], atol=1e-12)


def test_minima_over_steps():
    rows = [cm.StepMargins(0, 0.0, 1.0, 0.02, 0.01, 0.3, 0.4), cm.StepMargins(1, 1.0, 2.0, 0.015, -0.002, 0.5, 0.9),
            cm.StepMargins(2, 2.0, 3.0)]
    minima = cm.margin_minima(rows)
    assert minima == {"planned_cop_margin_m": 0.015, "measured_cop_margin_m": -0.002, "planned_friction_use": 0.5,
                      "measured_friction_use": 0.9, "worst_cop_cycle": 1}
    assert "| 1 | 1.00 | 15.0 | -2.0 |" in cm.margins_table(rows)
    empty = cm.margin_minima([])
    assert np.isnan(empty["measured_cop_margin_m"]) and empty["worst_cop_cycle"] == -1
