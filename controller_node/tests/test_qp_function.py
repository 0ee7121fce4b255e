"""The compiled QP function: the structural zeros it assumes are zeros of Pinocchio's terms, the
compiled and the interpreted function agree, and a missing compiler falls back to the
interpreted one (the QP's solution is checked against the rigid-body dynamics in
test_controller.py)."""
from __future__ import annotations

import tempfile
from pathlib import Path

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from lgrhp_controller import qp_function
from lgrhp_controller.reference import standing_reference
from lgrhp_controller.tsid import WholeBodyController
from lgrhp_core import LEFT, RIGHT


@pytest.fixture(scope="module")
def wbc():
    return WholeBodyController()


def _random_state(wbc, rng):
    q = wbc.talos.q_reference.copy()
    q[7:] += rng.normal(0, 0.1, wbc.na)
    q[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(*rng.normal(0, 0.1, 3))).coeffs()
    return q, rng.normal(0, 0.3, wbc.nv)


def test_jacobian_and_mass_matrix_zeros_are_structural(wbc):
    """What the function drops (outside the kinematic tree's pattern) is zero in Pinocchio's terms."""
    model, data = wbc.qp_model, wbc.qp_model.createData()
    rng = np.random.default_rng(3)
    mass_pattern = np.array(ca.DM(qp_function.mass_matrix_sparsity(model), 1))  # dense 0/1
    for _ in range(3):
        q, v = _random_state(wbc, rng)
        qr, vr = q[wbc.q_map], v[wbc.v_map]
        pin.computeAllTerms(model, data, qr, vr)
        pin.updateFramePlacements(model, data)
        mass = np.triu(data.M) + np.triu(data.M, 1).T
        assert np.all(mass[mass_pattern == 0] == 0.0)
        assert (mass_pattern == 0).sum() >= 2 * 6 * 6  # at least the two legs do not couple: a real saving
        for frame_id in (wbc.base_id, *wbc.sole_ids.values()):
            jac = pin.getFrameJacobian(model, data, frame_id, pin.LOCAL_WORLD_ALIGNED)
            pattern = np.array(ca.DM(qp_function.jacobian_sparsity(model, model.frames[frame_id].parentJoint), 1))
            assert np.all(jac[pattern == 0] == 0.0)
            assert np.all(np.abs(jac[:, pattern.any(axis=0)]).sum(axis=0) > 0)  # and no column kept for nothing


def _qp(wbc, function: qp_function.QpFunction, q, v, ref) -> dict:
    """The QP's matrices from ``function`` for this state (the controller's own inputs)."""
    wbc._qp_functions[function.stance] = function
    captured = {}
    solve = wbc._solve

    def spy(key, *matrices):
        captured.update(zip(qp_function.OUTPUTS, (np.array(m) for m in matrices)))
        return solve(key, *matrices)

    wbc._solve = spy
    try:
        wbc.compute(q, v, ref)
    finally:
        wbc._solve = solve
        del wbc._qp_functions[function.stance]
    return captured


@pytest.mark.parametrize("stance", qp_function.CONTACT_MODES)
def test_compiled_and_interpreted_functions_agree(wbc, stance):
    rng = np.random.default_rng(7)
    q, v = _random_state(wbc, rng)
    soles, com = wbc.update_state(q, v)
    ref = standing_reference(com + rng.normal(0, 0.02, 3), soles, wbc.weight_n)
    ref.com_vel_w, ref.ang_mom_w = rng.normal(0, 0.1, 3), rng.normal(0, 1.0, 3)
    for foot in (LEFT, RIGHT):
        if foot not in stance:
            ref.feet[foot].in_contact = False
            ref.feet[foot].pos_w = ref.feet[foot].pos_w + [0.03, 0.0, 0.05]
            ref.feet[foot].vel_w = rng.normal(0, 0.2, 6)
    compiled = qp_function.QpFunction(wbc, stance, "compiled")
    interpreted = qp_function.QpFunction(wbc, stance, "interpreted")
    assert compiled.mode == "compiled" and interpreted.mode == "interpreted"
    a, b = _qp(wbc, compiled, q, v, ref), _qp(wbc, interpreted, q, v, ref)
    n = wbc.nv_qp + 12 * len(stance)
    assert a["h"].shape == (n, n) and a["c_in"].shape == (21 * len(stance) + 2 * (wbc.nv_qp - 6), n)
    for name in qp_function.OUTPUTS:
        np.testing.assert_allclose(a[name], b[name], rtol=1e-12, atol=1e-9, err_msg=name)
    np.testing.assert_allclose(a["h"], a["h"].T, atol=1e-9)  # H symmetric, as ProxSuite assumes


def test_no_compiler_falls_back_to_the_interpreted_function(wbc, tmp_path, monkeypatch):
    monkeypatch.setenv("LGRHP_CACHE_DIR", str(tmp_path))  # nothing cached: it has to compile
    monkeypatch.setenv("CC", str(tmp_path / "no-such-compiler"))
    lines = []
    function = qp_function.QpFunction(wbc, (LEFT,), "compiled", log=lines.append)
    assert function.mode == "interpreted"
    assert any("no C compiler" in line and "interpreted" in line for line in lines)
    assert not list(tmp_path.rglob("*.so")) and not list(tmp_path.rglob("*.part"))
    with pytest.raises(ValueError, match="qp_function"):
        qp_function.QpFunction(wbc, (LEFT,), "jit")


def test_a_damaged_cached_library_is_set_aside(wbc, tmp_path, monkeypatch):
    """A cached library that does not load is moved to *.broken and built again (here no compiler
    is found, so the function then runs interpreted; nothing damaged is loaded)."""
    monkeypatch.setenv("LGRHP_CACHE_DIR", str(tmp_path))
    function, _ = qp_function.build(wbc, (RIGHT,))
    with tempfile.TemporaryDirectory() as tmp:
        _, library = qp_function.generate(function, Path(tmp))
    library.parent.mkdir(parents=True)
    library.write_bytes(b"\x7fELF truncated")
    monkeypatch.setenv("CC", str(tmp_path / "no-such-compiler"))
    lines = []
    qp = qp_function.QpFunction(wbc, (RIGHT,), "compiled", log=lines.append)
    assert qp.mode == "interpreted"
    assert library.with_suffix(".broken").read_bytes() == b"\x7fELF truncated" and not library.exists()
    assert any("does not load" in line for line in lines) and any("no C compiler" in line for line in lines)


def test_joint_limit_rows_keep_a_joint_inside_its_range(wbc):
    """A left ankle 0.01 rad from its dorsiflexion limit and moving toward it: the rows bound its
    acceleration so that it stops margin_rad inside the range within the horizon, and the QP's
    solution keeps to them (both feet standing, the CoM asked to move)."""
    q, v = wbc.talos.q_reference.copy(), np.zeros(wbc.nv)
    names = wbc.joint_names
    ankle = names.index("leg_left_5_joint")
    q[7 + ankle] = wbc.model.lowerPositionLimit[7 + ankle] + 0.01
    v[6 + ankle] = -0.5
    soles, com = wbc.update_state(q, v)
    ref = standing_reference(com + [0.05, 0.0, -0.05], soles, wbc.weight_n)
    function = qp_function.QpFunction(wbc, (LEFT, RIGHT), "compiled")
    qp = _qp(wbc, function, q, v, ref)
    rows = slice(21 * 2 + wbc.nv_qp - 6, None)
    qp_ankle = list(wbc.qp_model.names)[2:].index("leg_left_5_joint")
    T, m = wbc.joint_limit_horizon_s, wbc.joint_limit_margin_rad
    lower = wbc.q_lower_qp[qp_ankle]
    expected_lower = 2 / T**2 * (lower + m - q[7 + ankle] - T * v[6 + ankle])
    assert qp["l_in"][rows][qp_ankle] == pytest.approx(expected_lower, rel=1e-9)
    assert qp["c_in"][rows][qp_ankle, 6 + qp_ankle] == 1.0 and np.count_nonzero(qp["c_in"][rows][qp_ankle]) == 1
    out = wbc.compute(q, v, ref)
    dv = out.dv[6 + ankle]
    assert dv >= expected_lower - 1e-6  # the QP decelerates the ankle at least this hard
    assert q[7 + ankle] + T * v[6 + ankle] + 0.5 * T**2 * dv >= lower + m - 1e-6


def test_an_unknown_contact_margins_mode_is_refused(monkeypatch):
    import json

    from lgrhp_core.config import ConfigError, load_config

    monkeypatch.setenv("LGRHP_CONFIG_PATCH", json.dumps({"controller": {"contact_margins": "edges"}}))
    load_config.cache_clear()
    try:
        with pytest.raises(ConfigError, match="controller.contact_margins = 'edges' is neither 'plan' nor 'sole'"):
            WholeBodyController()
    finally:
        monkeypatch.delenv("LGRHP_CONFIG_PATCH")
        load_config.cache_clear()


def test_the_friction_pyramid_is_the_plans_or_the_largest_inside_the_world_s_cone():
    """controller.friction_pyramid: plan keeps the plans' mu; world the largest 4-facet pyramid
    inside the simulator's elliptic cone (each diagonal, sqrt(2) mu, on the cone), times the
    friction share; anything else is refused naming the key."""
    from lgrhp_controller.tsid import controller_friction_coefficient
    from lgrhp_core.config import ConfigError

    cfg = {"contact": {"friction_use_max": 0.9}, "sim": {"friction_coefficient": 0.5}}
    assert controller_friction_coefficient({}, cfg, 0.27) == 0.27
    assert controller_friction_coefficient({"friction_pyramid": "plan"}, cfg, 0.27) == 0.27
    mu = controller_friction_coefficient({"friction_pyramid": "world"}, cfg, 0.27)
    assert np.hypot(mu, mu) == pytest.approx(0.9 * 0.5)  # a corner force's diagonal reaches the cone's share
    with pytest.raises(ConfigError, match="controller.friction_pyramid = 'cone' is neither 'plan' nor 'world'"):
        controller_friction_coefficient({"friction_pyramid": "cone"}, cfg, 0.27)
