"""Oracle features: invariant to a rigid translation + yaw of the whole scene; (a1, a2) round trip."""
from __future__ import annotations

import numpy as np
import pytest

from lgrhp_core import LEFT, RIGHT
from lgrhp_core.terrain_gen import generate_terrain
from lgrhp_oracle.features import (
    OUTPUT_SIZE,
    OracleInput,
    decode_outputs,
    input_features,
    input_from_start,
    input_size,
    mirrored_sample,
    output_targets,
    reflect_surfaces,
)


def _cycle_input(seed: int, swing: int = 0) -> tuple[OracleInput, np.ndarray, np.ndarray, np.ndarray]:
    t = generate_terrain("CS1", seed)
    rng = np.random.default_rng(seed)
    (_, ls), (_, rs) = t.sequence[0], t.sequence[1]
    feet = np.array([t.surface(ls).point_from_coords(0.5, 0.1), t.surface(rs).point_from_coords(0.5, 0.9)])
    nxt = np.array([t.surface(sid).vertices_w for _, sid in t.sequence[2:6]])
    inp = OracleInput(swing, rng.normal(size=9) + [0, 0, 0.9, 0, 0, 0, 0, 0, 0], feet,
                      np.array([t.surface(ls).vertices_w, t.surface(rs).vertices_w]), nxt, t.goal_com_pos_w)
    target = rng.normal(size=9)
    contact = t.surface(t.sequence[2][1]).point_from_coords(0.3, 0.2)
    return inp, target, contact, np.array([0.2, 0.9, 0.3])


def _moved(inp: OracleInput, yaw: float, shift: np.ndarray) -> OracleInput:
    rz = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])
    x0 = np.concatenate([rz @ inp.x0[0:3] + shift, rz @ inp.x0[3:6], rz @ inp.x0[6:9]])
    return OracleInput(inp.swing_foot, x0, inp.foot_pos_w @ rz.T + shift, inp.stand_surfaces_w @ rz.T + shift,
                       inp.next_surfaces_w @ rz.T + shift, rz @ inp.goal_com_pos_w + shift)


@pytest.mark.parametrize("seed, swing, yaw", [(1, 0, 0.4), (2, 1, -2.0), (3, 0, np.pi)])
def test_features_invariant_to_translation_and_yaw(seed, swing, yaw):
    inp, target, contact, durations = _cycle_input(seed, swing)
    shift = np.array([4.0, -7.0, 1.5])
    moved = _moved(inp, yaw, shift)
    a = input_features(inp)
    assert a.shape == (input_size(4),)
    np.testing.assert_allclose(input_features(moved), a, atol=1e-9)
    rz = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])
    moved_target = np.concatenate([rz @ target[0:3] + shift, rz @ target[3:6], rz @ target[6:9]])
    out = output_targets(inp, target, contact, durations)
    assert out.shape == (OUTPUT_SIZE,)
    np.testing.assert_allclose(output_targets(moved, moved_target, rz @ contact + shift, durations), out, atol=1e-9)


def test_outputs_round_trip_and_clamp():
    inp, target, contact, durations = _cycle_input(5)
    bounds = np.array([[0.05, 0.5], [0.7, 1.2], [0.05, 0.5]])
    out = output_targets(inp, target, contact, durations)
    np.testing.assert_allclose(out[9:11], [0.3, 0.2], atol=1e-12)
    x, p, t = decode_outputs(inp, out, bounds)
    np.testing.assert_allclose(x, target, atol=1e-12)
    np.testing.assert_allclose(p, contact, atol=1e-12)
    np.testing.assert_allclose(t, durations)
    wild = out.copy()
    wild[9:11] = [1.7, -0.3]
    wild[11:14] = [2.0, 0.1, 0.3]
    _, p, t = decode_outputs(inp, wild, bounds)
    assert inp.target_surface().contains(p, tol_m=1e-9)
    np.testing.assert_allclose(inp.target_surface().coords_from_point(p), (1.0, 0.0), atol=1e-12)
    np.testing.assert_allclose(t, [0.5, 0.7, 0.3])


def _mirrored_terrain(terrain):
    """The terrain reflected y -> -y: every surface mirrored, the feet of the sequence swapped."""
    from lgrhp_core.terrain import ContactSurface, Terrain

    return Terrain([ContactSurface(reflect_surfaces(s.vertices_w), s.surface_id) for s in terrain.surfaces],
                   [(RIGHT if foot == LEFT else LEFT, sid) for foot, sid in terrain.sequence],
                   terrain.goal_com_pos_w * [1, -1, 1], name=terrain.name + "_mirrored", family=terrain.family,
                   episode_steps=terrain.episode_steps)


@pytest.mark.parametrize("seed, swing", [(1, 0), (2, 1)])
def test_mirrored_sample_is_the_reflected_scene(seed, swing):
    inp, target, contact, durations = _cycle_input(seed, swing)
    m_inp, m_target, m_contact, m_durations = mirrored_sample(inp, target, contact, durations)
    # valid surfaces (counter-clockwise from above), the contact on the mirrored target surface
    assert m_inp.target_surface().contains(m_contact, tol_m=1e-9)
    assert m_inp.swing_foot == 1 - swing
    # the contact-foot frame's y axis flips: positions and velocities negate y, L negates x and z
    flip_state = np.array([1, -1, 1, 1, -1, 1, -1, 1, -1])
    a, b = input_features(inp), input_features(m_inp)
    np.testing.assert_allclose(b[2:11], a[2:11] * flip_state, atol=1e-9)
    np.testing.assert_allclose(b[-3:], a[-3:] * [1, -1, 1], atol=1e-9)
    out, m_out = output_targets(inp, target, contact, durations), output_targets(m_inp, m_target, m_contact, m_durations)
    np.testing.assert_allclose(m_out[0:9], out[0:9] * flip_state, atol=1e-9)
    np.testing.assert_allclose(m_out[9:11], [out[9], 1 - out[10]], atol=1e-9)  # v0 is the mirrored rear-left vertex
    np.testing.assert_allclose(m_out[11:14], out[11:14])
    # the mirror of the mirror is the sample itself
    back = mirrored_sample(m_inp, m_target, m_contact, m_durations)
    np.testing.assert_allclose(input_features(back[0]), a, atol=1e-12)
    np.testing.assert_allclose(output_targets(*back), out, atol=1e-12)


def test_ground_truth_of_the_mirrored_terrain_is_the_mirrored_ground_truth():
    """What makes mirror augmentation exact: the TO (with Talos's left/right polytopes) is
    symmetric, so the cycle solved on the mirrored terrain is the mirrored solution."""
    from lgrhp_planner.rhp import RhpLoop, initial_start
    from lgrhp_planner.to.formulation import baseline

    terrain = generate_terrain("CS1", 3)
    mirrored = _mirrored_terrain(terrain)
    compiled = baseline(1).built()
    loop = RhpLoop(compiled.form, online=False, compiled=compiled)
    samples = []
    for t in (terrain, mirrored):
        start = initial_start(t)
        report, result = loop.run_cycle(t, start, None)
        assert result is not None and result.converged, report.message
        plan = result.plan
        samples.append((input_from_start(start, t, 4), plan.state(plan.executed_end_knot), plan.foot_pos_w[2],
                        plan.phase_durations_s[:3]))
    expected = mirrored_sample(*samples[0])
    np.testing.assert_allclose(input_features(samples[1][0]), input_features(expected[0]), atol=1e-9)
    np.testing.assert_allclose(output_targets(*samples[1]), output_targets(*expected), atol=1e-5)
