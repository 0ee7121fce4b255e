"""Contact surfaces (planar convex quadrilaterals), terrains, validation and the terrain file.

Conventions (world frame, z up, x the walking direction):

- A surface has 4 vertices ordered counter-clockwise seen from above (along +normal).
  Generated patches start at the rear-right corner: v0 rear-right, v1 front-right,
  v2 front-left, v3 rear-left; r1 = v1 - v0 and r2 = v3 - v0 are its borders, and a point
  of the patch is p = v0 + a1 r1 + a2 r2 with a1, a2 in [0, 1] (exactly so for parallelograms).
- A terrain is a list of surfaces plus the contact sequence: entries 0 and 1 are where the
  two feet start, entry k >= 2 is the landing surface of step k-1; feet alternate.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from lgrhp_core import FOOT_NAMES, LEFT, RIGHT

TERRAIN_FORMAT = "lgrhp-terrain"
TERRAIN_FORMAT_VERSION = 1

# Tolerances [m] for validation: vertices closer than this are one; a vertex further than
# this from the plane of the others makes the patch non-planar.
VERTEX_MERGE_TOL_M = 1e-6
PLANARITY_TOL_M = 1e-6
MIN_AREA_M2 = 1e-6


class TerrainError(ValueError):
    """Base class of all terrain faults; the message names the surface and the fault."""


class NonFiniteVertexError(TerrainError):
    pass


class DegenerateSurfaceError(TerrainError):
    pass


class NonPlanarSurfaceError(TerrainError):
    pass


class VertexOrderError(TerrainError):
    pass


class NonConvexSurfaceError(TerrainError):
    pass


class ContactSequenceError(TerrainError):
    pass


class TerrainFileError(TerrainError):
    pass


def _fault(cls: type[TerrainError], surface_id: int | None, text: str) -> TerrainError:
    where = f"surface {surface_id}" if surface_id is not None else "surface"
    return cls(f"{where}: {text}")


def validate_vertices(vertices_w: np.ndarray, surface_id: int | None = None) -> None:
    """Raise the TerrainError subclass that names the first fault of a patch, or return.

    ``vertices_w``: (4, 3) [m], world frame. Faults are checked in this order: shape and
    finiteness, degeneracy (repeated or collinear vertices, zero area), planarity,
    ordering (clockwise or self-intersecting), convexity.
    """
    v = np.asarray(vertices_w, dtype=float)
    if v.shape != (4, 3):
        raise _fault(DegenerateSurfaceError, surface_id, f"needs 4 vertices of 3 coordinates, got shape {v.shape}")
    if not np.all(np.isfinite(v)):
        bad = sorted({int(i) for i in np.argwhere(~np.isfinite(v))[:, 0]})
        raise _fault(NonFiniteVertexError, surface_id, f"vertex {bad} has a NaN or infinite coordinate")
    for i in range(4):
        for j in range(i + 1, 4):
            if np.linalg.norm(v[i] - v[j]) < VERTEX_MERGE_TOL_M:
                raise _fault(DegenerateSurfaceError, surface_id, f"vertices {i} and {j} coincide")
    # Newell's normal: robust for any polygon; its length is twice the (projected) area.
    newell = np.zeros(3)
    for i in range(4):
        a, b = v[i], v[(i + 1) % 4]
        newell += np.array([(a[1] - b[1]) * (a[2] + b[2]), (a[2] - b[2]) * (a[0] + b[0]), (a[0] - b[0]) * (a[1] + b[1])])
    # area of the best triangle: catches all-collinear vertices even when Newell's area cancels
    tri = max(np.linalg.norm(np.cross(v[j] - v[i], v[k] - v[i])) / 2 for i, j, k in ((0, 1, 2), (0, 1, 3), (0, 2, 3), (1, 2, 3)))
    if tri < MIN_AREA_M2:
        raise _fault(DegenerateSurfaceError, surface_id, "vertices are collinear (zero area)")
    if np.linalg.norm(newell) < 1e-12:
        raise _fault(VertexOrderError, surface_id, "vertices are ordered as a self-intersecting (bow-tie) polygon")
    n = newell / np.linalg.norm(newell)
    centre = v.mean(axis=0)
    off_plane = np.abs((v - centre) @ n)
    if off_plane.max() > PLANARITY_TOL_M:
        i = int(off_plane.argmax())
        raise _fault(NonPlanarSurfaceError, surface_id, f"vertex {i} is {off_plane[i]:.3g} m off the plane of the patch")
    turns = np.array([np.dot(np.cross(v[(i + 1) % 4] - v[i], v[(i + 2) % 4] - v[(i + 1) % 4]), n) for i in range(4)])
    area_scale = np.linalg.norm(newell)
    if np.sum(turns < -1e-9 * area_scale) >= 2:
        raise _fault(VertexOrderError, surface_id, "vertices are ordered as a self-intersecting (bow-tie) polygon")
    if n[2] <= 0.0:
        raise _fault(VertexOrderError, surface_id,
                     "vertices are ordered clockwise seen from above (or the patch faces down); "
                     "order them counter-clockwise around the upward normal")
    if np.any(turns < -1e-9 * area_scale):
        i = int(np.argmin(turns))
        raise _fault(NonConvexSurfaceError, surface_id, f"the patch is not convex (reflex angle at vertex {(i + 1) % 4})")
    if np.any(np.abs(turns) <= 1e-9 * area_scale):
        i = int(np.argmin(np.abs(turns)))
        raise _fault(DegenerateSurfaceError, surface_id, f"vertex {(i + 1) % 4} lies on the line of its neighbours")


@dataclass(frozen=True)
class ContactSurface:
    """A validated patch. ``vertices_w`` (4, 3) [m] world frame, counter-clockwise from above."""

    vertices_w: np.ndarray
    surface_id: int = 0

    def __post_init__(self) -> None:
        v = np.array(self.vertices_w, dtype=float)
        validate_vertices(v, self.surface_id)
        v.setflags(write=False)
        object.__setattr__(self, "vertices_w", v)

    @property
    def normal_w(self) -> np.ndarray:
        """Unit normal (3,), z > 0."""
        n = np.cross(self.vertices_w[1] - self.vertices_w[0], self.vertices_w[3] - self.vertices_w[0])
        return n / np.linalg.norm(n)

    @property
    def offset_m(self) -> float:
        """normal_w . p = offset_m on the plane."""
        return float(self.normal_w @ self.vertices_w.mean(axis=0))

    @property
    def centre_w(self) -> np.ndarray:
        return self.vertices_w.mean(axis=0)

    @property
    def slope_deg(self) -> float:
        return float(np.degrees(np.arccos(np.clip(self.normal_w[2], -1.0, 1.0))))

    @property
    def borders_w(self) -> tuple[np.ndarray, np.ndarray]:
        """(r1, r2) = (v1 - v0, v3 - v0), each (3,)."""
        return self.vertices_w[1] - self.vertices_w[0], self.vertices_w[3] - self.vertices_w[0]

    def edge_halfspaces(self) -> tuple[np.ndarray, np.ndarray]:
        """In-plane edge inequalities ``A p <= b`` (A (4, 3), b (4,)) of the patch's interior.

        Together with the plane equality normal_w . p = offset_m they describe the patch.
        Row i is the outward in-plane normal of edge v_i -> v_{i+1}.
        """
        n = self.normal_w
        rows, rhs = [], []
        for i in range(4):
            edge = self.vertices_w[(i + 1) % 4] - self.vertices_w[i]
            out = np.cross(edge, n)
            out /= np.linalg.norm(out)
            rows.append(out)
            rhs.append(out @ self.vertices_w[i])
        return np.array(rows), np.array(rhs)

    def point_from_coords(self, a1: float, a2: float) -> np.ndarray:
        """p = v0 + a1 r1 + a2 r2 (3,)."""
        r1, r2 = self.borders_w
        return self.vertices_w[0] + a1 * r1 + a2 * r2

    def coords_from_point(self, p_w: np.ndarray) -> tuple[float, float]:
        """(a1, a2) of the point of the patch plane closest to ``p_w`` (least squares)."""
        r1, r2 = self.borders_w
        basis = np.stack([r1, r2], axis=1)
        sol, *_ = np.linalg.lstsq(basis, np.asarray(p_w, dtype=float) - self.vertices_w[0], rcond=None)
        return float(sol[0]), float(sol[1])

    def contains(self, p_w: np.ndarray, tol_m: float = 1e-6) -> bool:
        """Whether ``p_w`` lies on the patch (within ``tol_m`` of the plane and inside the edges)."""
        p = np.asarray(p_w, dtype=float)
        if abs(self.normal_w @ p - self.offset_m) > tol_m:
            return False
        a, b = self.edge_halfspaces()
        return bool(np.all(a @ p <= b + tol_m))


@dataclass
class Terrain:
    """Surfaces plus the contact sequence ``[(foot, surface_id), ...]`` (see module doc)."""

    surfaces: list[ContactSurface]
    sequence: list[tuple[int, int]]
    goal_com_pos_w: np.ndarray = field(default_factory=lambda: np.array([30.0, 0.0, 0.8]))
    name: str = ""
    family: str = "custom"
    seed: int = 0
    # Steps an episode walks; the sequence may hold more (surfaces for the prediction
    # horizon). None: all steps of the sequence.
    episode_steps: int | None = None

    def __post_init__(self) -> None:
        self.goal_com_pos_w = np.asarray(self.goal_com_pos_w, dtype=float)
        if self.episode_steps is None:
            self.episode_steps = self.num_steps
        self.validate()

    def validate(self) -> None:
        """Raise a TerrainError naming the fault, or return. Surfaces validate on construction."""
        for i, s in enumerate(self.surfaces):
            if s.surface_id != i:
                raise _fault(ContactSequenceError, i, f"has id {s.surface_id}, expected its index {i}")
        if self.goal_com_pos_w.shape != (3,) or not np.all(np.isfinite(self.goal_com_pos_w)):
            raise ContactSequenceError(f"goal_com_pos_w must be 3 finite numbers, got {self.goal_com_pos_w}")
        if len(self.sequence) < 2:
            raise ContactSequenceError("the contact sequence needs at least the two start surfaces")
        for k, (foot, sid) in enumerate(self.sequence):
            if foot not in (LEFT, RIGHT):
                raise ContactSequenceError(f"sequence entry {k}: unknown foot {foot!r}")
            if not 0 <= sid < len(self.surfaces):
                raise ContactSequenceError(f"sequence entry {k}: surface {sid} does not exist ({len(self.surfaces)} surfaces)")
            if k >= 1 and foot == self.sequence[k - 1][0]:
                raise ContactSequenceError(f"sequence entry {k}: foot {FOOT_NAMES[foot]} steps twice in a row; "
                                           "feet must alternate")
        if not 0 <= self.episode_steps <= self.num_steps:
            raise ContactSequenceError(f"episode_steps {self.episode_steps} is outside 0..{self.num_steps} "
                                       "(the steps of the sequence)")

    @property
    def num_steps(self) -> int:
        return len(self.sequence) - 2

    def surface(self, surface_id: int) -> ContactSurface:
        return self.surfaces[surface_id]

    def max_height_m(self, xy: np.ndarray) -> float:
        """The highest surface above any of the points ``xy`` (N, 2) [m], world frame; -inf where
        no surface covers a point. Surfaces are convex polygons seen from above (counter-clockwise)."""
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        best = np.full(len(xy), -np.inf)
        for surf in self.surfaces:
            v = surf.vertices_w[:, :2]
            edges = np.roll(v, -1, axis=0) - v
            rel = xy[:, None, :] - v[None, :, :]  # (N, 4, 2)
            inside = np.all(edges[None, :, 0] * rel[..., 1] - edges[None, :, 1] * rel[..., 0] >= -1e-12, axis=1)
            n = surf.normal_w
            z = (surf.offset_m - xy @ n[:2]) / n[2]
            best = np.where(inside, np.maximum(best, z), best)
        return float(best.max())

    def edge_rises_m(self, surface_id: int, probe_m: float = 0.02, samples: int = 5) -> np.ndarray:
        """(4,) [m] per edge of the surface (row i: edge v_i -> v_{i+1}, as :meth:`ContactSurface.
        edge_halfspaces`) how far the terrain just beyond it (``probe_m`` outside, at ``samples``
        points along the edge) rises above the edge: 0 where it is lower or there is no surface.
        A foot near an edge whose neighbour rises puts its shin over that neighbour's wall."""
        cache = self.__dict__.setdefault("_edge_rises", {})
        if surface_id not in cache:
            surf = self.surfaces[surface_id]
            out_w, _ = surf.edge_halfspaces()
            rises = np.zeros(4)
            for i in range(4):
                a, b = surf.vertices_w[i], surf.vertices_w[(i + 1) % 4]
                out_xy = out_w[i, :2] / np.linalg.norm(out_w[i, :2])
                for frac in np.linspace(0.05, 0.95, samples):  # not the corners: their neighbours are diagonal
                    point = a + frac * (b - a)
                    rises[i] = max(rises[i], self.max_height_m(point[:2] + probe_m * out_xy) - point[2])
            cache[surface_id] = rises
        return cache[surface_id].copy()

    def step_surface(self, step: int) -> tuple[int, ContactSurface]:
        """(foot, surface) of step ``step`` (1-based: step 1 is the first step taken)."""
        foot, sid = self.sequence[step + 1]
        return foot, self.surfaces[sid]

    # --- file format -------------------------------------------------------------------
    def to_dict(self) -> dict:
        return {
            "format": TERRAIN_FORMAT,
            "format_version": TERRAIN_FORMAT_VERSION,
            "name": self.name,
            "family": self.family,
            "seed": int(self.seed),
            "episode_steps": int(self.episode_steps),
            "goal_com_pos_w": [float(x) for x in self.goal_com_pos_w],
            "surfaces": [{"id": s.surface_id, "vertices_w": s.vertices_w.tolist()} for s in self.surfaces],
            "sequence": [{"foot": FOOT_NAMES[f], "surface": int(sid)} for f, sid in self.sequence],
        }

    @classmethod
    def from_dict(cls, d: dict, source: str = "terrain") -> "Terrain":
        def need(obj: dict, key: str, where: str):
            if not isinstance(obj, dict) or key not in obj:
                raise TerrainFileError(f"{source}: missing key '{key}' in {where}")
            return obj[key]

        if need(d, "format", "the top level") != TERRAIN_FORMAT:
            raise TerrainFileError(f"{source}: 'format' is {d['format']!r}, expected {TERRAIN_FORMAT!r}")
        version = need(d, "format_version", "the top level")
        if version != TERRAIN_FORMAT_VERSION:
            raise TerrainFileError(f"{source}: format_version {version} is not supported "
                                   f"(this reader knows {TERRAIN_FORMAT_VERSION})")
        surfaces = []
        for i, s in enumerate(need(d, "surfaces", "the top level")):
            sid = need(s, "id", f"surfaces[{i}]")
            verts = need(s, "vertices_w", f"surfaces[{i}]")
            try:
                arr = np.array(verts, dtype=float)
            except (TypeError, ValueError) as exc:
                raise TerrainFileError(f"{source}: surfaces[{i}].vertices_w is not a 4 x 3 array of numbers") from exc
            try:
                surfaces.append(ContactSurface(arr, int(sid)))
            except TerrainError as exc:
                raise type(exc)(f"{source}: {exc}") from None
        feet = {v: k for k, v in FOOT_NAMES.items()}
        sequence = []
        for k, e in enumerate(need(d, "sequence", "the top level")):
            foot = need(e, "foot", f"sequence[{k}]")
            if foot not in feet:
                raise TerrainFileError(f"{source}: sequence[{k}].foot is {foot!r}, expected 'left' or 'right'")
            sequence.append((feet[foot], int(need(e, "surface", f"sequence[{k}]"))))
        try:
            return cls(
                surfaces=surfaces,
                sequence=sequence,
                goal_com_pos_w=np.array(need(d, "goal_com_pos_w", "the top level"), dtype=float),
                name=str(d.get("name", "")),
                family=str(d.get("family", "custom")),
                seed=int(d.get("seed", 0)),
                episode_steps=d.get("episode_steps"),
            )
        except TerrainError as exc:
            raise type(exc)(f"{source}: {exc}") from None

    def save(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps(self.to_dict(), indent=1) + "\n")

    @classmethod
    def load(cls, path: str | Path) -> "Terrain":
        path = Path(path)
        try:
            text = path.read_text()
        except OSError as exc:
            raise TerrainFileError(f"{path}: cannot read terrain file: {exc.strerror}") from None
        try:
            d = json.loads(text)
        except json.JSONDecodeError as exc:
            raise TerrainFileError(f"{path}: not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})") from None
        return cls.from_dict(d, source=str(path))


def make_surfaces(vertex_sets: Sequence[np.ndarray]) -> list[ContactSurface]:
    """ContactSurfaces numbered by their position in ``vertex_sets``."""
    return [ContactSurface(np.asarray(v, dtype=float), i) for i, v in enumerate(vertex_sets)]
