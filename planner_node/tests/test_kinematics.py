"""The CoM kinematic polytopes: derived from the Talos model (the committed ones reproduce), inner
sets of the reachable CoM cloud, and the grown one contains the inner one."""
from __future__ import annotations

import json

import numpy as np
import pytest
from planner_helpers import under_config_patch
from scipy.spatial import ConvexHull, HalfspaceIntersection

from lgrhp_planner.kinematics import POLYTOPE_FILES, generate, load_polytope


def vertices(poly, interior):
    return HalfspaceIntersection(np.column_stack([poly.A, -poly.b]), interior).intersections


def test_the_committed_polytopes_reproduce_from_the_model_and_lie_inside_what_talos_reaches(tmp_path):
    files = {name: tmp_path / path.name for name, path in POLYTOPE_FILES.items()}
    records = generate(20000, 0, files=files)
    for name, path in POLYTOPE_FILES.items():
        committed = json.loads(path.read_text())
        np.testing.assert_allclose(records[name]["b"], committed["b"], atol=1e-9, err_msg=name)
        np.testing.assert_allclose(records[name]["A"], committed["A"], atol=1e-12, err_msg=name)
    from lgrhp_planner.kinematics import sample_com_in_sole_frame

    cloud = sample_com_in_sole_frame(20000, 0)
    hull = ConvexHull(cloud)
    inner, grown = load_polytope("inner"), load_polytope("grown")
    centre = cloud[hull.vertices].mean(axis=0)
    for poly in (inner, grown):
        v = vertices(poly, centre)
        assert np.all(v @ hull.equations[:, :3].T + hull.equations[:, 3] <= 1e-8)  # every vertex reachable
    assert np.all(grown.b >= inner.b - 1e-12)
    grew_m = grown.b - inner.b
    assert grew_m.max() > 0.1  # the common shrink factor left faces 10-20 cm inside the cloud
    # the inner set's faces are all inset from the cloud's extremes; the grown one touches some
    assert min(records["inner"]["face_inset_m"]) > 0.04 and min(records["grown"]["face_inset_m"]) < 1e-3


def test_a_polytope_is_chosen_by_name_and_an_unknown_name_is_refused(monkeypatch):
    assert np.array_equal(load_polytope().b, load_polytope("inner").b)  # the configuration's default
    chosen = under_config_patch(monkeypatch, {"planner": {"com_polytope": "grown"}}, load_polytope)
    assert np.array_equal(chosen.b, load_polytope("grown").b)
    with pytest.raises(ValueError, match="unknown CoM polytope 'outer'"):
        load_polytope("outer")
