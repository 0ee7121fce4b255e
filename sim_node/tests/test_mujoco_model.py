"""The MuJoCo Talos model against the Pinocchio model it is built from, and the terrain solids."""
from __future__ import annotations

import numpy as np
import pytest


@pytest.fixture(scope="module")
def robot_sim():
    from lgrhp_sim.simulator import TalosSim

    return TalosSim()


def random_state(rng, model):
    """A Pinocchio (q, v): joints uniform within their limits, a random base pose and twist."""
    q = np.empty(model.nq)
    q[:3] = rng.normal(size=3)
    quat = rng.normal(size=4)
    q[3:7] = quat / np.linalg.norm(quat)
    q[7:] = rng.uniform(model.lowerPositionLimit[7:], model.upperPositionLimit[7:])
    return q, rng.normal(size=model.nv)


def velocity_map(sim, q):
    """T (nv_mj, nv_pin) with v_mujoco = T v_pinocchio: the base's linear velocity turns from
    the base frame into the world frame, joints are matched by name."""
    import pinocchio as pin

    T = np.zeros((sim.model.nv, sim.nv))
    T[sim._fv:sim._fv + 3, 0:3] = pin.Quaternion(q[3:7]).toRotationMatrix()
    T[sim._fv + 3:sim._fv + 6, 3:6] = np.eye(3)
    T[sim._jv, np.arange(6, sim.nv)] = 1.0
    return T


def test_mass_com_and_mass_matrix_match_pinocchio(robot_sim):
    import mujoco
    import pinocchio as pin

    from lgrhp_core.talos import load_talos

    sim, talos = robot_sim, load_talos()
    pm, pd = talos.model, talos.model.createData()
    assert sim.model.body_mass.sum() == pytest.approx(talos.mass_kg, rel=1e-12)
    rng = np.random.default_rng(5)
    for _ in range(5):
        q, _ = random_state(rng, pm)
        sim.reset(q)
        root = sim.model.body_rootid[sim._foot_body[0]]
        assert np.allclose(sim.data.subtree_com[root], pin.centerOfMass(pm, pd, q), rtol=0, atol=1e-12)
        m_mj = np.zeros((sim.model.nv, sim.model.nv))
        mujoco.mj_fullM(sim.model, sim.data, m_mj)
        m_pin = pin.crba(pm, pd, q)
        m_pin = np.triu(m_pin) + np.triu(m_pin, 1).T
        # same kinetic energy: M_pin = T^T M_mj T
        T = velocity_map(sim, q)
        assert np.abs(T.T @ m_mj @ T - m_pin).max() < 1e-9 * np.abs(m_pin).max()


def test_joints_limits_and_sole_sites_match_pinocchio(robot_sim):
    import pinocchio as pin

    from lgrhp_core import LEFT, RIGHT
    from lgrhp_core.talos import load_talos

    sim, talos = robot_sim, load_talos()
    pm = talos.model
    assert sim.joint_names == list(pm.names[2:])
    for i, name in enumerate(sim.joint_names):
        jid = sim.model.joint(name).id
        k = pm.idx_qs[pm.getJointId(name)]
        assert np.allclose(sim.model.jnt_range[jid], [pm.lowerPositionLimit[k], pm.upperPositionLimit[k]], atol=1e-15)
        assert sim.effort_limit[i] == pm.effortLimit[pm.idx_vs[pm.getJointId(name)]]
    q, _ = random_state(np.random.default_rng(2), pm)
    sim.reset(q)
    placements = talos.sole_placements(q)
    for foot, (pos, rot) in sim.sole_placements().items():
        assert foot in (LEFT, RIGHT)
        assert np.allclose(pos, placements[foot].translation, atol=1e-12)
        assert np.allclose(rot, placements[foot].rotation, atol=1e-12)
    assert pin.computeTotalMass(pm) == pytest.approx(sim.model.body_mass.sum(), rel=1e-12)


def test_simulation_options_come_from_the_config(flat_terrain):
    import mujoco

    from lgrhp_core.config import load_config
    from lgrhp_sim.mujoco_model import build_model

    cfg = load_config()["sim"]
    m = build_model(flat_terrain)
    assert m.opt.timestep == cfg["timestep_s"] == 0.001
    assert m.opt.integrator == getattr(mujoco.mjtIntegrator, f"mjINT_{cfg['integrator'].upper()}")
    assert m.opt.solver == getattr(mujoco.mjtSolver, f"mjSOL_{cfg['solver'].upper()}")
    assert m.opt.cone == getattr(mujoco.mjtCone, f"mjCONE_{cfg['cone'].upper()}")
    assert m.opt.impratio == cfg["impratio"] and m.opt.iterations == cfg["iterations"]
    assert np.allclose(m.opt.gravity, load_config()["contact"]["gravity_mps2"])
    assert np.all(m.geom_friction[:, 0] == cfg["friction_coefficient"])


def test_robot_geoms_collide_with_terrain_only(flat_terrain):
    import mujoco

    from lgrhp_sim.mujoco_model import TERRAIN_GEOM_PREFIX, build_model

    m = build_model(flat_terrain)
    terrain = np.array([m.geom(i).name.startswith(TERRAIN_GEOM_PREFIX) for i in range(m.ngeom)])
    assert terrain.sum() == len(flat_terrain.surfaces)

    def collide(a, b):
        return bool((m.geom_contype[a] & m.geom_conaffinity[b]) or (m.geom_contype[b] & m.geom_conaffinity[a]))

    robot = np.flatnonzero(~terrain)
    ground = np.flatnonzero(terrain)
    assert all(collide(r, g) for r in robot for g in ground)
    assert not any(collide(a, b) for a in robot for b in robot)
    assert not any(collide(a, b) for a in ground for b in ground)
    foot_boxes = [i for i in robot if m.geom_type[i] == mujoco.mjtGeom.mjGEOM_BOX
                  and m.body(m.geom_bodyid[i]).name in ("leg_left_6_link", "leg_right_6_link")]
    assert len(foot_boxes) == 2                      # the URDF's box feet stayed boxes


@pytest.mark.parametrize("family", ["flat", "CS2"])
def test_terrain_solids_top_faces_are_the_surfaces(family, flat_terrain, cs2_terrain):
    import mujoco

    from lgrhp_sim.mujoco_model import TERRAIN_GROUP, build_model

    terrain = flat_terrain if family == "flat" else cs2_terrain
    m = build_model(terrain)
    d = mujoco.MjData(m)
    d.qpos[:3] = [0.0, 0.0, -50.0]  # the robot far below, out of the way
    mujoco.mj_forward(m, d)
    groups = np.zeros(6, dtype=np.uint8)
    groups[TERRAIN_GROUP] = 1
    down = np.array([0.0, 0.0, -1.0])
    hit = np.array([-1], dtype=np.int32)
    grid = np.linspace(0.01, 0.99, 5)
    for s in terrain.surfaces:
        for a1 in grid:
            for a2 in grid:
                p = s.point_from_coords(a1, a2)
                start = p + np.array([0.0, 0.0, 2.0])
                dist = mujoco.mj_ray(m, d, start, down, groups, 1, -1, hit)
                assert m.geom(hit[0]).name == f"surface_{s.surface_id}"
                # MuJoCo stores mesh vertices (about the mesh centre) in float32
                assert abs((start[2] - dist) - p[2]) < 1e-7
        # and nothing just outside the patch's footprint belongs to it
        outside = s.point_from_coords(0.5, 1.0) + np.array([0.0, 0.02, 2.0])
        mujoco.mj_ray(m, d, outside, down, groups, 1, -1, hit)
        assert hit[0] == -1 or m.geom(hit[0]).name != f"surface_{s.surface_id}"


def test_cached_model_is_regenerated_when_missing_or_stale(tmp_path, monkeypatch):
    from lgrhp_sim import mujoco_model

    path = tmp_path / "talos.xml"
    monkeypatch.setattr(mujoco_model, "robot_cache_path", lambda: path)
    spec = mujoco_model.load_robot_spec()
    assert path.exists() and spec.compile().nu == 32
    key = path.with_name("talos.xml.key")
    key.write_text("stale\n")
    path.write_text("<mujoco/>")
    assert mujoco_model.load_robot_spec().compile().nu == 32
    assert key.read_text().strip() == mujoco_model._cache_key()
