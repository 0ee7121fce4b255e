"""Talos constants read from the model, and contact-foot frames."""
from __future__ import annotations

import numpy as np

from lgrhp_core import LEFT, RIGHT
from lgrhp_core.frames import ContactFrame
from lgrhp_core.talos import load_talos
from lgrhp_core.terrain_gen import generate_terrain


def test_talos_constants_from_model():
    t = load_talos()
    assert 85.0 < t.mass_kg < 95.0  # talos_reduced is about 90 kg
    assert t.model.nq == 7 + 32 and t.model.nv == 6 + 32
    assert abs(t.foot.length_m - 0.21) < 1e-9 and abs(t.foot.width_m - 0.13) < 1e-9
    corners = t.foot.corners_sole
    assert corners.shape == (4, 3)
    np.testing.assert_allclose(corners[:, :2].mean(axis=0), 0.0, atol=1e-9)
    soles = t.sole_placements(t.q_reference)
    # feet side by side, level, in the reference posture
    assert soles[LEFT].translation[1] > 0.05 and soles[RIGHT].translation[1] < -0.05
    assert abs(soles[LEFT].translation[2] - soles[RIGHT].translation[2]) < 1e-6
    assert 0.6 < t.reference_com_height_m() < 1.0


def test_contact_frame_axes_and_round_trip():
    terrain = generate_terrain("CS1", 3)
    surface = terrain.surfaces[5]
    frame = ContactFrame.on_surface(surface, surface.centre_w)
    r = frame.rotation_w
    np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(r[:, 2], surface.normal_w, atol=1e-12)
    assert np.linalg.det(r) > 0
    p = np.random.default_rng(1).normal(size=(5, 3))
    np.testing.assert_allclose(frame.point_to_world(frame.point_to_frame(p)), p, atol=1e-12)
    # the surface's own vertices lie in the frame's z = 0 plane
    np.testing.assert_allclose(frame.point_to_frame(surface.vertices_w)[:, 2], 0.0, atol=1e-12)


def test_contact_frame_invariant_to_translation_and_yaw():
    from lgrhp_core.terrain import ContactSurface

    terrain = generate_terrain("CS1", 8)
    surface = terrain.surfaces[6]
    yaw = 0.7
    rz = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])
    shift = np.array([3.0, -2.0, 0.5])
    moved = ContactSurface(surface.vertices_w @ rz.T + shift, surface.surface_id)
    point = np.array([0.3, 0.1, 0.9])
    a = ContactFrame.on_surface(surface, surface.centre_w).point_to_frame(point)
    b = ContactFrame.on_surface(moved, moved.centre_w).point_to_frame(rz @ point + shift)
    np.testing.assert_allclose(a, b, atol=1e-12)


def test_the_configuration_takes_a_json_patch_from_the_environment():
    import json
    import os
    import subprocess
    import sys

    code = ("from lgrhp_core.config import load_config as c; "
            "print(c()['contact']['friction_coefficient'], c()['contact']['force_component_limit_n'])")
    env = dict(os.environ, LGRHP_CONFIG_PATCH=json.dumps({"contact": {"friction_coefficient": 0.5}}))
    out = subprocess.run([sys.executable, "-P", "-c", code], env=env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and out.stdout.split() == ["0.5", "400.0"], out.stderr  # merged key by key
    env["LGRHP_CONFIG_PATCH"] = "[1, 2]"
    out = subprocess.run([sys.executable, "-P", "-c", code], env=env, capture_output=True, text=True, timeout=60)
    assert out.returncode != 0 and "LGRHP_CONFIG_PATCH is not a JSON object" in out.stderr
