"""The controller's pieces: references against finite differences (analytic derivatives are
checked numerically, as Crocoddyl does), the QP's solution against the full rigid-body
dynamics (the plan schedule: test_schedule.py)."""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from lgrhp_controller.reference import PlanReference, SwingTrajectory, foot_rotation_from_corners, standing_reference
from lgrhp_controller.tsid import WholeBodyController
from lgrhp_core import LEFT, RIGHT


@pytest.fixture(scope="module")
def wbc():
    return WholeBodyController()


@pytest.fixture(scope="module")
def flat_plan():
    from lgrhp_core.terrain_gen import generate_terrain
    from lgrhp_planner.rhp import RhpLoop
    from lgrhp_planner.to.formulation import baseline

    terrain = generate_terrain("CS1", 3)
    episode = RhpLoop(baseline(1), online=False).run_episode(terrain, max_cycles=1)
    assert not episode.failed
    return episode.plans[0]


def _fd(f, t, h=1e-5):
    return (f(t + h) - f(t - h)) / (2 * h)


def test_swing_trajectory_derivatives_and_ends():
    rot1 = pin.rpy.rpyToMatrix(0.1, -0.15, 0.05)
    traj = SwingTrajectory([0, 0.1, 0.0], np.eye(3), [0.5, 0.12, 0.08], rot1, 1.0, 2.0, clearance_m=0.06)
    for t in np.linspace(1.03, 1.97, 9):  # not on the phase boundaries, where the jerk jumps
        pos, rot, vel, acc = traj.at(t)
        np.testing.assert_allclose(vel[:3], _fd(lambda s: traj.at(s)[0], t), atol=1e-6)
        np.testing.assert_allclose(acc[:3], _fd(lambda s: traj.at(s)[2][:3], t), atol=1e-4)
        # angular velocity: R_dot R^T = [omega]x
        r_dot = _fd(lambda s: traj.at(s)[1], t)
        omega = r_dot @ rot.T
        np.testing.assert_allclose([omega[2, 1], omega[0, 2], omega[1, 0]], vel[3:], atol=1e-6)
    p0, r0, v0, _ = traj.at(1.0)
    p1, r1, v1, _ = traj.at(2.0)
    np.testing.assert_allclose(p0, [0, 0.1, 0.0], atol=1e-12)
    np.testing.assert_allclose(p1, [0.5, 0.12, 0.08], atol=1e-12)
    np.testing.assert_allclose(r1, rot1, atol=1e-12)
    np.testing.assert_allclose(np.r_[v0, v1], 0.0, atol=1e-12)
    assert traj.at(1.5)[0][2] == pytest.approx(0.08 + 0.06, abs=1e-9)  # apex above the higher end


def test_plan_reference_follows_the_plan(flat_plan, wbc):
    plan = flat_plan
    soles = wbc.sole_poses(wbc.talos.q_reference)
    ref = PlanReference(plan, 0, 10.0, soles, wbc.talos.foot.sole_to_box_bottom_m, wbc.weight_n, 0.05, 0.06)
    # at the knots: the plan's CoM state; in between: velocity = d/dt position
    for k in (0, 5, 8, 13, 20):
        r = ref.at(10.0 + plan.knot_times_s[k])
        np.testing.assert_allclose(r.com_pos_w, plan.com_pos_w[k], atol=1e-9)
        np.testing.assert_allclose(r.com_vel_w, plan.com_vel_w[k], atol=1e-9)
        np.testing.assert_allclose(r.ang_mom_w, plan.ang_mom_w[k], atol=1e-9)
    mid = 10.0 + 0.5 * (plan.knot_times_s[3] + plan.knot_times_s[4])
    np.testing.assert_allclose(ref.at(mid).com_vel_w, _fd(lambda s: ref.at(s).com_pos_w, mid), atol=1e-6)
    # the acceleration is the plan's force over the mass plus gravity (forward Euler per interval)
    k = 3
    r = ref.at(10.0 + plan.knot_times_s[k] + 1e-4)
    np.testing.assert_allclose(r.com_acc_w, plan.contact_force_w[k].sum(0) / plan.mass_kg + [0, 0, -9.81], atol=1e-9)
    dt = plan.knot_times_s[k + 1] - plan.knot_times_s[k]
    np.testing.assert_allclose(plan.com_vel_w[k] + dt * r.com_acc_w, plan.com_vel_w[k + 1], atol=1e-6)
    # the angular momentum rate is the plan's contact forces' moment about the reference CoM
    moment = np.cross(plan.contact_pos_w[k] - r.com_pos_w, plan.contact_force_w[k]).sum(0)
    np.testing.assert_allclose(r.ang_mom_rate_w, moment, rtol=1e-9, atol=1e-9)
    # contact schedule: swing foot free during the swing phase, force bound ramps around it
    t_lift = 10.0 + plan.phase_durations_s[0]
    t_land = t_lift + plan.phase_durations_s[1]
    swing = plan.swing_foot
    # halfway through the pre-swing ramp: half the QP's bound of 2 x the weight (controller.force_ramp_from
    # bound), or half the plan's load on the foot (load)
    assert ref.at(t_lift - 0.5 * 0.05).feet[swing].max_normal_force_n == pytest.approx(wbc.weight_n, rel=1e-6)
    ref = PlanReference(plan, 0, 10.0, soles, wbc.talos.foot.sole_to_box_bottom_m, wbc.weight_n, 0.05, 0.06,
                        ramp_from_load=True)
    lifting = ref.at(t_lift - 0.5 * 0.05).feet[swing]
    load_n = float((lifting.corner_forces_w @ lifting.rot_w[:, 2]).sum())
    assert 50.0 < load_n < 0.9 * wbc.weight_n
    assert lifting.max_normal_force_n == pytest.approx(0.5 * load_n, rel=1e-6)
    # (load) after touch-down the landing foot's bound rises from zero to the plan's load over the
    # ramp, then is the QP's bound
    landing = ref.at(t_land + 0.01).feet[swing]
    landed_load_n = float((landing.corner_forces_w @ landing.rot_w[:, 2]).sum())
    assert landing.max_normal_force_n == pytest.approx(0.2 * max(landed_load_n, 0.0), rel=1e-6, abs=1e-9)
    after_ramp = ref.at(t_land + 0.051).feet[swing]
    if plan.phase_durations_s[2] > 0.051:
        assert after_ramp.max_normal_force_n == pytest.approx(2 * wbc.weight_n)
    else:  # the step ends within the ramp (the reference holds its end)
        end_load_n = float((after_ramp.corner_forces_w @ after_ramp.rot_w[:, 2]).sum())
        assert after_ramp.max_normal_force_n == pytest.approx(end_load_n * plan.phase_durations_s[2] / 0.05, rel=1e-6)
    assert not ref.at(0.5 * (t_lift + t_land)).feet[swing].in_contact
    assert ref.at(t_land + 0.01).feet[swing].in_contact
    land_pos, land_rot = ref.landing
    slot = slice(0, 4) if swing == LEFT else slice(4, 8)
    corners = plan.contact_pos_w[plan.executed_end_knot, slot]
    np.testing.assert_allclose(land_rot.T @ (corners.mean(0) - land_pos), [0, 0, -wbc.talos.foot.sole_to_box_bottom_m],
                               atol=1e-6)
    np.testing.assert_allclose(land_rot @ land_rot.T, np.eye(3), atol=1e-12)


def test_foot_rotation_from_corners_recovers_the_sole_frame(wbc):
    rot = pin.rpy.rpyToMatrix(0.12, -0.08, 0.3)
    corners = (rot @ wbc.talos.foot.corners_sole.T).T + [1.0, 2.0, 0.3]
    np.testing.assert_allclose(foot_rotation_from_corners(corners), rot, atol=1e-12)


def test_qp_solution_satisfies_the_rigid_body_dynamics(wbc):
    rng = np.random.default_rng(0)
    q = wbc.talos.q_reference.copy()
    q[7:] += rng.normal(0, 0.02, wbc.na)
    v = rng.normal(0, 0.05, wbc.nv)
    soles = wbc.sole_poses(q)
    com = wbc.talos.com(q)
    for stance in ((LEFT, RIGHT), (LEFT,)):
        ref = standing_reference(com + [0.01, -0.01, -0.01], soles, wbc.weight_n)
        for foot in (LEFT, RIGHT):
            if foot not in stance:
                ref.feet[foot].in_contact = False
        out = wbc.compute(q, v, ref)
        # the QP's model (legs and torso; arms, grippers and head locked at the posture)
        model, qr, vr, dvr = wbc.qp_model, q[wbc.q_map], v[wbc.v_map], out.dv[wbc.v_map]
        m = pin.crba(model, model.createData(), qr)
        m = np.triu(m) + np.triu(m, 1).T
        h = pin.rnea(model, model.createData(), qr, vr, np.zeros(model.nv))
        data = model.createData()
        pin.computeJointJacobians(model, data, qr)
        pin.framesForwardKinematics(model, data, qr)
        generalized = np.zeros(model.nv)
        generalized[6:] = out.tau[~wbc.locked]
        for foot, forces in out.forces.items():
            fid = wbc.sole_ids[foot]
            jac = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            rot = data.oMf[fid].rotation
            for corner, f in zip(wbc.talos.foot.corners_sole, forces):
                r = rot @ corner
                j_point = jac[:3] - pin.skew(r) @ jac[3:]
                generalized += j_point.T @ f
                fn = f @ rot[:, 2]
                assert fn >= -1e-6
                assert np.linalg.norm(f - fn * rot[:, 2]) <= np.sqrt(2) * wbc.mu * fn + 1e-6  # in the pyramid
        assert set(out.forces) == set(stance)
        np.testing.assert_allclose(m @ dvr + h, generalized, atol=1e-4)
        assert np.all(np.abs(out.tau) <= wbc.tau_max + 1e-9)
        # the locked joints: the full model's gravity torque, no acceleration, PD toward the posture
        gravity = pin.computeGeneralizedGravity(wbc.model, wbc.model.createData(), q)[6:]
        np.testing.assert_allclose(out.tau[wbc.locked], np.clip(gravity, -wbc.tau_max, wbc.tau_max)[wbc.locked], atol=1e-9)
        assert np.all(out.dv[6:][wbc.locked] == 0.0) and wbc.locked.sum() == 18
        position, velocity = wbc.joint_targets(q, v, out.dv, 0.002)
        np.testing.assert_allclose(position[wbc.locked], wbc.q_posture[7:][wbc.locked])
        assert np.all(velocity[wbc.locked] == 0.0) and np.all(wbc.joint_kp[wbc.locked] > 0)
        # stance feet do not accelerate (beyond the drift correction of their small velocity)
        pin.forwardKinematics(model, data, qr, vr, dvr)
        for foot in stance:
            acc = pin.getFrameClassicalAcceleration(model, data, wbc.sole_ids[foot], pin.LOCAL_WORLD_ALIGNED).vector
            vel = pin.getFrameVelocity(model, data, wbc.sole_ids[foot], pin.LOCAL_WORLD_ALIGNED).vector
            np.testing.assert_allclose(acc, -wbc.kp["contact_kp"] * vel, atol=1e-5)


def test_swing_clears_the_ground_under_its_path(flat_plan, wbc):
    from lgrhp_controller.reference import footprint_path
    from lgrhp_core.terrain_gen import generate_terrain

    terrain = generate_terrain("CS1", 3)
    soles = wbc.sole_poses(wbc.talos.q_reference)
    ref = PlanReference(flat_plan, 0, 0.0, soles, 0.003, wbc.weight_n, 0.05, 0.06, terrain=terrain)
    swing = ref.swing
    ground = terrain.max_height_m(footprint_path(swing.p0, swing.p1, (0.105, 0.065)))
    assert swing.apex_z == pytest.approx(max(swing.p0[2], swing.p1[2], ground + 0.003) + 0.06)
    mid = swing.t0 + 0.5 * swing.duration
    assert swing.at(mid)[0][2] == pytest.approx(swing.apex_z)
    # the whole middle of the swing stays at the apex height: the foot is up before it moves across
    for frac in (0.35, 0.5, 0.65):
        assert swing.at(swing.t0 + frac * swing.duration)[0][2] == pytest.approx(swing.apex_z)


def test_a_late_landing_foot_keeps_coming_down_and_is_loaded_when_it_meets_the_surface(flat_plan, wbc):
    """controller.touch_down: at the planned touch-down a foot measured 2 cm above its landing pose
    stays in swing, unloaded, descending; once within the gap it is in contact and its force bound
    ramps up from then. Without the wait (max_wait_s 0) it is loaded at the planned time."""
    from lgrhp_controller.reference import TouchDown

    soles = wbc.sole_poses(wbc.talos.q_reference)
    wait = TouchDown(max_wait_s=0.1, gap_m=0.005, descent_speed_mps=0.1)
    refs = {name: PlanReference(flat_plan, 0, 0.0, soles, 0.003, wbc.weight_n, 0.05, 0.06, landing_depth_m=0.01,
                                touch_down=td) for name, td in (("wait", wait), ("plain", TouchDown()))}
    swing = refs["wait"].swing_foot
    t_land = float(sum(flat_plan.phase_durations_s[:2]))
    land_pos, land_rot = refs["wait"].landing
    above = {**soles, swing: (land_pos + 0.02 * land_rot[:, 2], land_rot)}
    on = {**soles, swing: (land_pos, land_rot)}
    assert flat_plan.phase_durations_s[2] > 0.045  # every time below is inside its landing phase
    t = t_land + 0.01
    late = refs["wait"].at(t, above).feet[swing]
    assert not late.in_contact and late.max_normal_force_n == 0.0
    # 10 ms of descent at 0.1 m/s below the swing's end (1 cm into the surface)
    np.testing.assert_allclose(late.pos_w, land_pos - land_rot[:, 2] * (0.01 + 0.1 * 0.01), atol=1e-9)
    np.testing.assert_allclose(late.vel_w[:3], -0.1 * land_rot[:, 2], atol=1e-12)
    plain = refs["plain"].at(t, above).feet[swing]
    assert plain.in_contact and plain.max_normal_force_n == pytest.approx(2 * wbc.weight_n * 0.01 / 0.05)
    # it meets the surface 5 ms later: loaded, the ramp starting then
    met = refs["wait"].at(t + 0.005, on).feet[swing]
    assert met.in_contact and met.max_normal_force_n == 0.0
    assert refs["wait"].at(t + 0.03, on).feet[swing].max_normal_force_n == pytest.approx(2 * wbc.weight_n * 0.025 / 0.05)
    # a foot that never meets it is loaded after max_wait_s
    never = PlanReference(flat_plan, 0, 0.0, soles, 0.003, wbc.weight_n, 0.05, 0.06,
                          touch_down=TouchDown(max_wait_s=0.03, gap_m=0.005, descent_speed_mps=0.1))
    assert not never.at(t_land + 0.02, above).feet[swing].in_contact
    assert never.at(t_land + 0.03, above).feet[swing].in_contact


def test_update_state_then_compute_equals_compute(wbc):
    q = wbc.talos.q_reference.copy()
    v = np.random.default_rng(1).normal(0, 0.05, wbc.nv)
    soles, com = wbc.update_state(q, v)
    np.testing.assert_allclose(com, wbc.talos.com(q), atol=1e-12)
    for foot, (pos, rot) in wbc.sole_poses(q).items():
        np.testing.assert_allclose(soles[foot][0], pos, atol=1e-12)
    ref = standing_reference(com, soles, wbc.weight_n)
    wbc.update_state(q, v)
    a = wbc.compute(q, v, ref, state_updated=True)
    b = wbc.compute(q, v, ref)
    np.testing.assert_allclose(a.tau, b.tau, atol=1e-6)


def test_the_qp_solve_is_capped_and_a_capped_solve_is_not_a_solution():
    """ProxSuite's iteration caps (controller.qp_max_iterations, qp_max_inner_iterations) bound
    every solve; a solve stopped by them is reported as infeasible, never used as torques."""
    from lgrhp_controller.tsid import QpInfeasible

    rng = np.random.default_rng(1)
    capped = WholeBodyController()
    q = capped.talos.q_reference.copy()
    q[7:] += rng.normal(0, 0.03, capped.na)
    v = rng.normal(0, 0.1, capped.nv)
    soles, com = capped.update_state(q, v)
    ref = standing_reference(com + np.array([0.03, -0.02, 0.0]), soles, capped.weight_n)
    normal = WholeBodyController()
    out = normal.compute(q, v, ref)  # the config's caps: solved
    assert "SOLVED" in out.qp_status and np.all(np.isfinite(out.tau))
    capped.cfg = dict(capped.cfg, qp_max_iterations=1, qp_max_inner_iterations=1)
    with pytest.raises(QpInfeasible, match="MAX_ITER"):
        capped.compute(q, v, ref, state_updated=True)


def test_an_unknown_force_ramp_start_is_refused():
    from lgrhp_controller.reference import force_ramp_from_load
    from lgrhp_core.config import ConfigError

    assert force_ramp_from_load({"force_ramp_from": "load"}) and not force_ramp_from_load({"force_ramp_from": "bound"})
    with pytest.raises(ConfigError, match="controller.force_ramp_from = 'peak' is neither 'load' nor 'bound'"):
        force_ramp_from_load({"force_ramp_from": "peak"})
