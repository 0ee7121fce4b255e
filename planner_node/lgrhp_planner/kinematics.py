"""CoM kinematic polytopes of Talos, derived from the model (not typed in).

For each foot we sample leg configurations within the joint limits with the base upright
and the sole parallel to the base (ankle roll = -hip roll, ankle pitch = -(hip pitch + knee)),
the rest of the body in the reference posture, and record the CoM in the sole frame. The
polytope is a convex inner set of that cloud with few faces: the support planes of the
cloud's convex hull along fixed directions, shrunk about the centroid until every vertex
lies inside the hull. Stored as ``A c_f <= b`` (c_f = CoM in the sole frame) for the left
foot; the right foot's is its mirror image (y -> -y).

Two such sets are stored. ``inner`` (the planner's default, the one every data set, oracle and
table was made with) shrinks all faces by one common factor, so the tightest direction (the
CoM's highest point above the sole) sets how far every face stays inside the cloud: 5 cm up,
up to 22 cm elsewhere. ``grown`` then moves all faces out by a common distance, freezing each
face when it can go no further, as long as the polytope's vertices stay inside the cloud's
convex hull: still an inner set of the hull, and the bound
Talos's legs actually allow (``planner.com_polytope``; the outward large-slope analysis).

Regenerate the project data with ``./lgrhp polytopes``.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lgrhp_core.share import data_path

DATA_FILE = data_path("lgrhp_planner", "data/com_polytopes.json", Path(__file__).with_name("data") / "com_polytopes.json")
#: the stored polytopes by name (``planner.com_polytope`` in the configuration)
POLYTOPE_FILES = {"inner": DATA_FILE, "grown": DATA_FILE.with_name("com_polytopes_grown.json")}


@dataclass(frozen=True)
class ComPolytope:
    """``A`` (F, 3), ``b`` (F,): CoM c_f in the left sole frame is feasible iff A c_f <= b."""

    A: np.ndarray
    b: np.ndarray

    def mirrored(self) -> "ComPolytope":
        """The right foot's polytope (y -> -y)."""
        return ComPolytope(self.A * np.array([1.0, -1.0, 1.0]), self.b.copy())

    def contains(self, c_f: np.ndarray, tol: float = 1e-9) -> bool:
        return bool(np.all(self.A @ c_f <= self.b + tol))


def sample_com_in_sole_frame(num_samples: int = 20000, seed: int = 0) -> np.ndarray:
    """(M, 3) CoM positions in the left sole frame over sampled flat-foot leg configurations."""
    import pinocchio as pin

    from lgrhp_core import LEFT
    from lgrhp_core.talos import load_talos

    talos = load_talos()
    model, data = talos.model, talos.model.createData()
    rng = np.random.default_rng(seed)
    idx = [model.joints[model.getJointId(f"leg_left_{i}_joint")].idx_q for i in range(1, 7)]
    lo, hi = model.lowerPositionLimit[idx], model.upperPositionLimit[idx]
    sole_id = talos.sole_frame_ids[LEFT]
    points = []
    while len(points) < num_samples:
        q = talos.q_reference.copy()
        roll, pitch, knee = rng.uniform(lo[1:4], hi[1:4])
        ankle_pitch, ankle_roll = -(pitch + knee), -roll
        if not (lo[4] <= ankle_pitch <= hi[4] and lo[5] <= ankle_roll <= hi[5]):
            continue
        q[idx] = [0.0, roll, pitch, knee, ankle_pitch, ankle_roll]
        pin.framesForwardKinematics(model, data, q)
        sole = data.oMf[sole_id]
        com = pin.centerOfMass(model, data, q)
        points.append(sole.rotation.T @ (com - sole.translation))
    return np.array(points)


def _directions(count: int) -> np.ndarray:
    """Unit directions: a Fibonacci sphere plus the 6 axis directions."""
    i = np.arange(count) + 0.5
    phi = np.arccos(1 - 2 * i / count)
    theta = np.pi * (1 + 5 ** 0.5) * i
    fib = np.column_stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)])
    axes = np.vstack([np.eye(3), -np.eye(3)])
    return np.vstack([axes, fib])


class _HullTest:
    """Whether a polytope ``dirs @ c <= b`` lies inside the convex hull of a point cloud."""

    def __init__(self, points: np.ndarray, dirs: np.ndarray) -> None:
        from scipy.spatial import ConvexHull

        self.hull = ConvexHull(points)
        self.centre = points[self.hull.vertices].mean(axis=0)
        self.dirs = dirs
        self.support = (points[self.hull.vertices] @ dirs.T).max(axis=0)

    def inside(self, b: np.ndarray) -> bool:
        from scipy.spatial import HalfspaceIntersection

        v = HalfspaceIntersection(np.column_stack([self.dirs, -b]), self.centre).intersections
        return bool(np.all(v @ self.hull.equations[:, :3].T + self.hull.equations[:, 3] <= 1e-9))


def _bisect(fits, lo: float, hi: float, iterations: int = 40) -> float:
    """The largest t in [lo, hi] with fits(t), fits(lo) being true (fits monotone)."""
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if fits(mid) else (lo, mid)
    return lo


def inner_polytope(points: np.ndarray, num_directions: int = 14) -> ComPolytope:
    """A convex inner set of ``points`` (M, 3) with at most 6 + num_directions faces: the hull's
    support planes along fixed directions, all moved towards the centre by one common factor."""
    t = _HullTest(points, _directions(num_directions))
    c = t.dirs @ t.centre
    scale = _bisect(lambda s: t.inside(c + s * (t.support - c)), 0.0, 1.0)
    return ComPolytope(t.dirs, c + scale * (t.support - c))


def grown_polytope(points: np.ndarray, start: ComPolytope, step_m: float = 1e-3) -> ComPolytope:
    """``start`` (an inner set of ``points``' hull with the same face directions as
    :func:`inner_polytope`) inflated: every face moves out by the same distance, as far as
    the polytope stays inside the hull; a face that cannot move another ``step_m`` is frozen
    and the others go on (no face is favoured by its order)."""
    t = _HullTest(points, start.A)
    b = start.b.copy()
    active = np.ones(len(b), dtype=bool)
    while active.any():
        room = t.support - b

        def fits(d: float) -> bool:
            return t.inside(b + np.where(active, np.minimum(d, room), 0.0))

        d = _bisect(fits, 0.0, float(room[active].max()), iterations=30)
        b = b + np.where(active, np.minimum(d, room), 0.0)
        for i in np.flatnonzero(active):
            trial = b.copy()
            trial[i] = min(b[i] + step_m, t.support[i])
            if trial[i] <= b[i] or not t.inside(trial):
                active[i] = False
    return ComPolytope(start.A, b)


def generate(num_samples: int = 20000, seed: int = 0, files: dict[str, Path] = POLYTOPE_FILES) -> dict[str, dict]:
    """Sample the cloud once and write both polytopes; returns {name: record}."""
    points = sample_com_in_sole_frame(num_samples, seed)
    inner = inner_polytope(points)
    polys = {"inner": inner, "grown": grown_polytope(points, inner)}
    support = (points @ inner.A.T).max(axis=0)
    records = {}
    for name, poly in polys.items():
        records[name] = {
            "description": f"CoM kinematic polytope ({name}) A c <= b, c = CoM in the LEFT sole frame [m]; right foot: y -> -y",
            "command": "./lgrhp polytopes",
            "num_samples": num_samples,
            "seed": seed,
            "sample_bounds_m": {"min": points.min(axis=0).tolist(), "max": points.max(axis=0).tolist()},
            # how far each face stays inside the cloud's extreme point along its normal
            "face_inset_m": (support - poly.b).tolist(),
            "A": poly.A.tolist(),
            "b": poly.b.tolist(),
        }
        files[name].write_text(json.dumps(records[name], indent=1) + "\n")
    return records


def load_polytope(name_or_path: str | Path | None = None) -> ComPolytope:
    """A stored polytope: by name ('inner', 'grown'; default: the configuration's
    ``planner.com_polytope``) or from a file."""
    if name_or_path is None:
        from lgrhp_core.config import load_config

        name_or_path = load_config()["planner"].get("com_polytope", "inner")
    if isinstance(name_or_path, str) and name_or_path in POLYTOPE_FILES:
        path = POLYTOPE_FILES[name_or_path]
    elif isinstance(name_or_path, str) and not name_or_path.endswith(".json"):
        raise ValueError(f"unknown CoM polytope {name_or_path!r} (expected one of {sorted(POLYTOPE_FILES)} or a .json file)")
    else:
        path = Path(name_or_path)
    if not path.exists():
        raise FileNotFoundError(f"CoM polytope data missing: {path} (regenerate with ./lgrhp polytopes)")
    d = json.loads(path.read_text())
    return ComPolytope(np.array(d["A"]), np.array(d["b"]))
