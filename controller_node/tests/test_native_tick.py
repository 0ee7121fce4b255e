"""The compiled tick (lgrhp_controller/native/tick.cpp) against the Python tick: the same
kinematics, the same QP, the same torques, tick after tick through a plan's step (the two
ProxSuite solvers warm-start from their own histories, so the torques agree to the solver's
tolerance); and the Python tick when no C++ compiler is found."""
from __future__ import annotations

import numpy as np
import pytest

from lgrhp_controller.reference import PlanReference
from lgrhp_controller.tsid import WholeBodyController
from lgrhp_core import LEFT, RIGHT


@pytest.fixture(scope="module")
def step():
    """A terrain and the first plan of the 1-step-PH baseline on it (no oracle needed)."""
    from lgrhp_core.terrain_gen import generate_terrain
    from lgrhp_planner.rhp import RhpLoop
    from lgrhp_planner.to.formulation import baseline

    terrain = generate_terrain("CS1", 3)
    episode = RhpLoop(baseline(1), online=False).run_episode(terrain, max_cycles=1)
    assert not episode.failed
    return terrain, episode.plans[0]


def test_the_compiled_tick_gives_the_python_ticks_torques(step):
    terrain, plan = step
    python, native = WholeBodyController(), WholeBodyController()
    python.tick_mode = "python"
    python.prepare()
    native.prepare()
    assert native.tick_mode == "native" and native._native is not None, "the compiled tick was not built (./lgrhp setup)"
    q0 = python.talos.q_reference.copy()
    soles, com = python.update_state(q0, np.zeros(python.nv))
    reference = PlanReference(plan, 0, 0.0, soles, python.talos.foot.sole_to_box_bottom_m, python.weight_n, 0.05, 0.06,
                              terrain=terrain)
    stances = set()
    joints = np.arange(python.na)
    for t in np.arange(0.0, reference.duration_s, 0.004):  # every other tick of the step: stance, swing, landing
        q, v = q0.copy(), np.zeros(python.nv)
        q[7:] += 0.01 * np.sin(3.0 * t + joints)
        v[6:] = 0.05 * np.cos(2.0 * t + joints)
        (soles_p, com_p), (soles_n, com_n) = python.update_state(q, v), native.update_state(q, v)
        np.testing.assert_allclose(com_n, com_p, atol=1e-12)
        for foot in (LEFT, RIGHT):
            np.testing.assert_allclose(soles_n[foot][0], soles_p[foot][0], atol=1e-12)
            np.testing.assert_allclose(soles_n[foot][1], soles_p[foot][1], atol=1e-12)
        ref = reference.at(t)
        a, b = python.compute(q, v, ref, state_updated=True), native.compute(q, v, ref, state_updated=True)
        assert a.qp_status == b.qp_status == "PROXQP_SOLVED", (t, a.qp_status, b.qp_status)
        np.testing.assert_allclose(b.tau, a.tau, atol=1e-4, err_msg=f"t = {t:.3f} s")  # N m; solver tolerance 1e-6
        np.testing.assert_allclose(b.dv, a.dv, atol=1e-5, err_msg=f"t = {t:.3f} s")
        assert set(b.forces) == set(a.forces)
        for foot in a.forces:
            np.testing.assert_allclose(b.forces[foot], a.forces[foot], atol=1e-3)  # N, of ~450 N per foot
        for got, want in ((b.com_w, a.com_w), (b.ang_mom_w, a.ang_mom_w), (b.sole_pos_w[LEFT], a.sole_pos_w[LEFT]),
                          (b.sole_pos_w[RIGHT], a.sole_pos_w[RIGHT])):
            np.testing.assert_allclose(got, want, atol=1e-12)
        stances.add(tuple(sorted(a.forces)))
    assert stances == {(LEFT, RIGHT), (plan_stance_foot(plan),)}  # both contact modes of the step ran


def plan_stance_foot(plan) -> int:
    return RIGHT if int(plan.swing_foot) == LEFT else LEFT


def test_no_cxx_compiler_falls_back_to_the_python_tick(tmp_path, monkeypatch):
    from lgrhp_controller import native_tick

    monkeypatch.setattr(native_tick, "cache_dir", lambda: tmp_path)  # nothing cached: it has to compile
    monkeypatch.setenv("CXX", str(tmp_path / "no-such-compiler"))
    wbc = WholeBodyController()
    lines = []
    wbc.log = lines.append
    wbc.prepare()
    assert wbc.tick_mode == "python" and wbc._native is None
    assert any("no C++ compiler" in line and "runs in Python" in line for line in lines), lines
    assert not list(tmp_path.rglob("*.so")) and not list(tmp_path.rglob("*.part"))
