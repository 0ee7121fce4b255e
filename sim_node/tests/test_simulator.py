"""TalosSim: Pinocchio conventions, joint commands, foot wrenches, standing on a terrain."""
from __future__ import annotations

import numpy as np
import pytest
from test_mujoco_model import random_state


@pytest.fixture(scope="module")
def robot_sim():
    from lgrhp_sim.simulator import TalosSim

    return TalosSim()


@pytest.fixture(scope="module")
def flat_sim(flat_terrain):
    from lgrhp_sim.simulator import TalosSim

    return TalosSim(flat_terrain)


def test_reset_then_state_round_trips(robot_sim):
    from lgrhp_core.talos import load_talos

    rng = np.random.default_rng(0)
    for _ in range(3):
        q, v = random_state(rng, load_talos().model)
        robot_sim.reset(q, v)
        q2, v2 = robot_sim.state()
        # exact up to the rotation of the base velocity into the world frame and back
        assert np.array_equal(q2, q)
        assert np.allclose(v2, v, rtol=0, atol=1e-14)


def test_free_floating_dynamics_and_integration_match_pinocchio(robot_sim):
    """Gravity, contacts, joint friction/damping, limits and actuation off: MuJoCo's forward
    dynamics of a rotated, moving robot equals Pinocchio's ABA, and one step integrates as
    pin.integrate does (to the O(dt^2) of MuJoCo's world-frame position update)."""
    import mujoco
    import pinocchio as pin

    from lgrhp_core.talos import load_talos

    sim = robot_sim
    pm = load_talos().model
    pd = pm.createData()
    off = mujoco.mjtDisableBit
    sim.model.opt.disableflags = int(off.mjDSBL_GRAVITY | off.mjDSBL_CONTACT | off.mjDSBL_DAMPER
                                     | off.mjDSBL_FRICTIONLOSS | off.mjDSBL_LIMIT | off.mjDSBL_ACTUATION)
    saved_gravity = pm.gravity.linear.copy()
    pm.gravity.linear[:] = 0.0
    try:
        rng = np.random.default_rng(1)
        for _ in range(3):
            q, v = random_state(rng, pm)
            sim.reset(q, v)
            a_pin = pin.aba(pm, pd, q, v, np.zeros(pm.nv))
            # MuJoCo's base acceleration is d/dt of its velocity coordinates: the world-frame
            # linear acceleration of the base origin and the body-frame angular acceleration;
            # Pinocchio's is d/dt of the body-frame twist: R^T a_w - omega x v_lin
            rot = pin.Quaternion(q[3:7]).toRotationMatrix()
            qacc = sim.data.qacc
            a_mj = np.empty(pm.nv)
            a_mj[0:3] = rot.T @ qacc[sim._fv:sim._fv + 3] - np.cross(v[3:6], v[0:3])
            a_mj[3:6] = qacc[sim._fv + 3:sim._fv + 6]
            a_mj[6:] = qacc[sim._jv]
            assert np.allclose(a_mj, a_pin, rtol=1e-9, atol=1e-9 * np.abs(a_pin).max())
            dt = sim.model.opt.timestep
            sim.step(1)
            q1, v1 = sim.state()
            step = pin.difference(pm, q, q1)
            assert np.linalg.norm(step) > 1e-3                    # it moved
            err = pin.difference(pm, pin.integrate(pm, q, v1 * dt), q1)
            assert np.linalg.norm(err) < 2e-5
    finally:
        sim.model.opt.disableflags = 0
        pm.gravity.linear[:] = saved_gravity


def test_command_torques_are_the_clipped_pd_law(robot_sim):
    sim = robot_sim
    nj = len(sim.joint_names)
    rng = np.random.default_rng(3)
    q, v = sim.state()
    ff = rng.normal(size=nj) * 5
    pos = q[7:] + rng.normal(size=nj) * 0.2
    vel = rng.normal(size=nj)
    kp, kd = np.full(nj, 300.0), np.full(nj, 10.0)
    sim.set_command(ff, pos, vel, kp, kd)
    sim.step(1)   # the torques of a step come from the state at its start
    expected = np.clip(ff + kp * (pos - q[7:]) + kd * (vel - v[6:]), -sim.effort_limit, sim.effort_limit)
    assert np.allclose(sim.applied_torques(), expected, rtol=0, atol=1e-9)
    assert np.any(np.abs(expected) == sim.effort_limit)      # some joints saturate
    for bad in ([ff[:-1], pos, vel, kp, kd], [ff, pos * np.nan, vel, kp, kd], [ff, pos, vel, -kp, kd]):
        with pytest.raises(ValueError):
            sim.set_command(*bad)
    assert np.array_equal(sim.model.actuator_biasprm[sim._act, 1], -kp)   # previous command kept


def test_initial_configuration_stands_where_the_planner_starts(flat_terrain, cs2_terrain):
    from lgrhp_core.stance import initial_feet
    from lgrhp_core.talos import load_talos
    from lgrhp_sim.simulator import initial_configuration

    talos = load_talos()
    for terrain in (flat_terrain, cs2_terrain):
        q = initial_configuration(terrain)
        feet, _ = initial_feet(terrain)
        for foot, placement in talos.sole_placements(q).items():
            assert np.allclose(placement.translation[:2], feet[foot][:2], atol=1e-9)
            assert placement.translation[2] == pytest.approx(feet[foot][2] + talos.foot.sole_to_box_bottom_m, abs=1e-5)


def test_pd_hold_stands_on_flat_terrain_for_one_second(flat_sim):
    from lgrhp_core import LEFT, RIGHT
    from lgrhp_core.talos import load_talos
    from lgrhp_sim.simulator import initial_configuration

    sim = flat_sim
    q0 = initial_configuration(sim.terrain)
    sim.reset(q0)
    nj = len(sim.joint_names)
    sim.set_command(np.zeros(nj), q0[7:], np.zeros(nj), np.full(nj, 3000.0), np.full(nj, 100.0))
    sim.step(1000)
    q, v = sim.state()
    assert sim.time_s == pytest.approx(1.0)
    assert not sim.fallen()
    assert abs(q[2] - q0[2]) < 0.02
    assert np.abs(v[:6]).max() < 0.2
    w = sim.foot_wrenches()
    weight = load_talos().mass_kg * 9.81
    assert w[LEFT][2] > 0.3 * weight and w[RIGHT][2] > 0.3 * weight
    assert w[LEFT][2] + w[RIGHT][2] == pytest.approx(weight, rel=0.05)
    ref = sim.foot_wrenches_from_contacts()
    for foot in (LEFT, RIGHT):
        assert np.allclose(w[foot], ref[foot], atol=1e-9)
        # the centre of pressure lies under the foot: torque about the sole small against f_z * half-length
        assert np.hypot(w[foot][3], w[foot][4]) < 0.105 * w[foot][2]


def test_fallen(flat_sim):
    from lgrhp_sim.simulator import initial_configuration

    sim = flat_sim
    q = initial_configuration(sim.terrain)
    sim.reset(q)
    assert not sim.fallen()
    import mujoco

    sim.reset(q)
    sim.data.qpos[2] -= 0.25  # the whole robot 0.25 m lower (down a slope): not a fall
    mujoco.mj_forward(sim.model, sim.data)
    assert not sim.fallen()
    sim.reset(q)
    sim.data.qpos[2] -= 0.41  # the base sinks towards the soles (their kinematics not updated: they stay)
    assert sim.fallen()
    tilted = q.copy()
    tilted[3:7] = [np.sin(np.radians(23)), 0.0, 0.0, np.cos(np.radians(23))]   # 46 deg about x
    sim.reset(q)
    sim.data.qpos[3:7] = [tilted[6], tilted[3], tilted[4], tilted[5]]
    assert sim.fallen()


def test_limb_terrain_contacts_name_the_links_other_than_the_feet(flat_sim):
    """Standing: only the feet touch the terrain. The robot 0.45 m lower (its knees and shins
    through the ground): the shins' contacts are named, the feet never."""
    import mujoco

    from lgrhp_sim.simulator import initial_configuration

    sim = flat_sim
    q = initial_configuration(sim.terrain)
    sim.reset(q)
    assert sim.data.ncon >= 4 and sim.limb_terrain_contacts() == []  # the soles only
    sim.data.qpos[2] -= 0.45
    mujoco.mj_forward(sim.model, sim.data)
    contacts = sim.limb_terrain_contacts()
    bodies = {body for body, _geom in contacts}
    assert {"leg_left_4_link", "leg_right_4_link"} & bodies, contacts
    assert not bodies & {"leg_left_6_link", "leg_right_6_link"}
    assert all(geom.startswith("surface_") for _body, geom in contacts)
    sim.reset(q)
