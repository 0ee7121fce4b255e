"""Terrain validation faults, generated families, and the terrain file format."""
from __future__ import annotations

import json

import numpy as np
import pytest

from lgrhp_core import LEFT, RIGHT
from lgrhp_core.terrain import (
    ContactSequenceError,
    ContactSurface,
    DegenerateSurfaceError,
    NonConvexSurfaceError,
    NonFiniteVertexError,
    NonPlanarSurfaceError,
    Terrain,
    TerrainError,
    TerrainFileError,
    VertexOrderError,
)
from lgrhp_core.terrain_gen import generate_terrain

SQUARE = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=float)


def test_valid_square():
    s = ContactSurface(SQUARE, 3)
    np.testing.assert_allclose(s.normal_w, [0, 0, 1])
    assert s.slope_deg == 0 and s.contains([0.5, 0.5, 0]) and not s.contains([1.5, 0.5, 0])
    a, b = s.edge_halfspaces()
    assert np.all(a @ np.array([0.5, 0.5, 0.0]) < b)


@pytest.mark.parametrize("vertices, error, words", [
    (SQUARE[[0, 3, 2, 1]], VertexOrderError, "clockwise"),
    (SQUARE[[0, 2, 1, 3]], VertexOrderError, "self-intersecting"),
    (np.array([[0, 0, 0], [1, 0, 0], [0.3, 0.3, 0], [0, 1, 0]]), NonConvexSurfaceError, "not convex"),
    (np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0.2], [0, 1, 0]]), NonPlanarSurfaceError, "off the plane"),
    (np.array([[0, 0, 0], [1, 0, 0], [1, 0, 0], [0, 1, 0]]), DegenerateSurfaceError, "coincide"),
    (np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0]]), DegenerateSurfaceError, "collinear"),
    (np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [1, 1, 0]]), DegenerateSurfaceError, "line of its neighbours"),
    (np.array([[0, 0, 0], [1, 0, np.nan], [1, 1, 0], [0, 1, 0]]), NonFiniteVertexError, "NaN"),
    (SQUARE[:3], DegenerateSurfaceError, "4 vertices"),
])
def test_each_fault_has_its_own_error(vertices, error, words):
    with pytest.raises(error) as info:
        ContactSurface(vertices, 7)
    assert "surface 7" in str(info.value) and words in str(info.value)


def test_sequence_faults():
    surfaces = [ContactSurface(SQUARE, 0), ContactSurface(SQUARE + [0, -1.0, 0], 1)]
    with pytest.raises(ContactSequenceError, match="does not exist"):
        Terrain(surfaces, [(LEFT, 0), (RIGHT, 5)])
    with pytest.raises(ContactSequenceError, match="twice in a row"):
        Terrain(surfaces, [(LEFT, 0), (LEFT, 1)])
    with pytest.raises(ContactSequenceError, match="expected its index"):
        Terrain([ContactSurface(SQUARE, 4)], [(LEFT, 0), (RIGHT, 0)])


@pytest.mark.parametrize("family, lo, hi", [("flat", 0, 0), ("CS1", 5, 12), ("CS2", 5, 25)])
@pytest.mark.parametrize("seed", range(5))
def test_generated_families_valid_and_in_range(family, lo, hi, seed):
    t = generate_terrain(family, seed)
    t.validate()
    slopes = np.array([s.slope_deg for s in t.surfaces])
    start = [sid for _, sid in t.sequence[:2]]
    assert np.allclose(slopes[start], 0.0)
    rest = np.delete(slopes, start)
    assert np.all(rest >= lo - 1e-9) and np.all(rest <= hi + 1e-9)
    if family == "CS2":
        large = [i for i, s in enumerate(slopes) if s >= 17]
        assert len(large) == 1 and slopes[large[0]] <= 25 + 1e-9
        step_surfaces = [sid for _, sid in t.sequence[2: 2 + t.episode_steps]]
        assert large[0] in step_surfaces
    if family == "CS1":
        assert np.all(rest < 17)
    assert [f for f, _ in t.sequence[:4]] == [LEFT, RIGHT, LEFT, RIGHT]


def test_generation_is_seeded():
    a, b, c = generate_terrain("CS1", 4), generate_terrain("CS1", 4), generate_terrain("CS1", 5)
    assert a.to_dict() == b.to_dict() and a.to_dict() != c.to_dict()


@pytest.mark.parametrize("family", ["flat", "CS1", "CS2"])
def test_save_load_round_trip_exact(tmp_path, family):
    t = generate_terrain(family, 11)
    t.save(tmp_path / "t.json")
    back = Terrain.load(tmp_path / "t.json")
    assert back.to_dict() == t.to_dict()
    for s, r in zip(t.surfaces, back.surfaces):
        assert np.array_equal(s.vertices_w, r.vertices_w)
    assert back.sequence == t.sequence and back.episode_steps == t.episode_steps


def test_file_faults_name_the_problem(tmp_path):
    path = tmp_path / "bad.json"
    path.write_text("{not json")
    with pytest.raises(TerrainFileError, match="not valid JSON"):
        Terrain.load(path)
    with pytest.raises(TerrainFileError, match="cannot read"):
        Terrain.load(tmp_path / "missing.json")
    d = generate_terrain("CS1", 1).to_dict()
    d["format_version"] = 99
    path.write_text(json.dumps(d))
    with pytest.raises(TerrainFileError, match="format_version 99"):
        Terrain.load(path)
    d = generate_terrain("CS1", 1).to_dict()
    del d["surfaces"][2]["vertices_w"]
    path.write_text(json.dumps(d))
    with pytest.raises(TerrainFileError, match=r"missing key 'vertices_w' in surfaces\[2\]"):
        Terrain.load(path)
    d = generate_terrain("CS1", 1).to_dict()
    d["surfaces"][3]["vertices_w"][2][2] += 0.3
    path.write_text(json.dumps(d))
    with pytest.raises(NonPlanarSurfaceError, match="surface 3"):
        Terrain.load(path)
    d = generate_terrain("CS1", 1).to_dict()
    d["sequence"][4]["foot"] = "middle"
    path.write_text(json.dumps(d))
    with pytest.raises(TerrainFileError, match=r"sequence\[4\].foot"):
        Terrain.load(path)


def test_coords_round_trip():
    t = generate_terrain("CS1", 2)
    rng = np.random.default_rng(0)
    for s in t.surfaces:
        a1, a2 = rng.uniform(0, 1, 2)
        p = s.point_from_coords(a1, a2)
        assert s.contains(p, tol_m=1e-9)
        np.testing.assert_allclose(s.coords_from_point(p), (a1, a2), atol=1e-12)


def test_terrain_error_is_value_error():
    assert issubclass(TerrainError, ValueError)
def test_max_height_over_points():
    from lgrhp_core.terrain_gen import generate_terrain

    terrain = generate_terrain("CS1", 2)
    surf = terrain.surface(5)
    c = surf.centre_w
    assert terrain.max_height_m(c[None, :2]) == pytest.approx(c[2], abs=1e-9)
    # several points: the highest wins; a point off every patch counts as -inf
    inner = 0.7 * (surf.vertices_w - c) + c
    assert terrain.max_height_m(inner[:, :2]) == pytest.approx(inner[:, 2].max(), abs=1e-9)
    assert terrain.max_height_m(np.array([[-5.0, 0.3]])) == -np.inf
    assert generate_terrain("flat", 0).max_height_m(np.array([[0.1, 0.2], [1.0, -0.4]])) == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("foot", [LEFT, RIGHT])
def test_downhill_direction_seen_from_the_foot(foot):
    """A patch tilted about x leans to -y: inward for the left foot (its column is at y > 0),
    outward for the right one; tilted about y it leans forward, about -y backward."""
    from lgrhp_core.terrain_gen import downhill_direction, tilted_patch

    terrain = generate_terrain("CS2", 0)
    step_index = next(i for i in range(3, len(terrain.sequence)) if terrain.sequence[i][0] == foot)
    sid = terrain.sequence[step_index][1]
    centre = terrain.surface(sid).centre_w[:2]
    side = "inward" if foot == LEFT else "outward"
    expected = {0.0: (side, -90.0 if foot == LEFT else 90.0), np.pi: ({"inward": "outward", "outward": "inward"}[side], None),
                np.pi / 2: ("forward", 0.0), -np.pi / 2: ("backward", None)}
    for axis_angle, (direction, azimuth) in expected.items():
        terrain.surfaces[sid] = tilted_patch(tuple(centre), 0.575, 1.0, np.radians(20.0), axis_angle, sid)
        got_azimuth, got = downhill_direction(terrain, step_index)
        assert got == direction, (axis_angle, got_azimuth)
        if azimuth is not None:
            assert got_azimuth == pytest.approx(azimuth, abs=1e-9)


def test_edge_rises_measure_how_far_the_neighbour_beyond_each_edge_rises():
    """A flat patch with a patch 10 cm higher ahead of it (and one 5 cm lower to its left): its
    front edge rises 0.10, the others 0; from the higher patch, nothing rises."""
    low = SQUARE
    ahead = SQUARE + [1.0, 0.0, 0.1]
    left = SQUARE + [0.0, 1.0, -0.05]
    terrain = Terrain([ContactSurface(low, 0), ContactSurface(ahead, 1), ContactSurface(left, 2)],
                      [(LEFT, 2), (RIGHT, 0), (LEFT, 1)])
    # edges v_i -> v_{i+1} counter-clockwise: 0 rear-right (y = 0), 1 front (x = 1), 2 left (y = 1), 3 rear (x = 0)
    np.testing.assert_allclose(terrain.edge_rises_m(0), [0.0, 0.1, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(terrain.edge_rises_m(1), [0.0, 0.0, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(terrain.edge_rises_m(2), [0.05, 0.0, 0.0, 0.0], atol=1e-9)  # the low patch is higher
