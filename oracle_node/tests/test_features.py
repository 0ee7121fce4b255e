"""Oracle features: invariant to a rigid translation + yaw of the whole scene; (a1, a2) round trip."""
from __future__ import annotations

import numpy as np
import pytest

from lgrhp_core.terrain_gen import generate_terrain
from lgrhp_oracle.features import OUTPUT_SIZE, OracleInput, decode_outputs, input_features, input_size, output_targets


def _cycle_input(seed: int, swing: int = 0) -> tuple[OracleInput, np.ndarray, np.ndarray, np.ndarray]:
    t = generate_terrain("CS1", seed)
    rng = np.random.default_rng(seed)
    (lf, ls), (rf, rs) = t.sequence[0], t.sequence[1]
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
