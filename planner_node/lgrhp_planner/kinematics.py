"""CoM kinematic polytopes of Talos, derived from the model (not typed in).

For each foot we sample leg configurations within the joint limits with the base upright
and the sole parallel to the base (ankle roll = -hip roll, ankle pitch = -(hip pitch + knee)),
the rest of the body in the reference posture, and record the CoM in the sole frame. The
polytope is a convex inner set of that cloud with few faces: the support planes of the
cloud's convex hull along fixed directions, shrunk about the centroid until every vertex
lies inside the hull. Stored as ``A c_f <= b`` (c_f = CoM in the sole frame) for the left
foot; the right foot's is its mirror image (y -> -y).

Regenerate the project data with ``./lgrhp polytopes``.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

DATA_FILE = Path(__file__).with_name("data") / "com_polytopes.json"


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


def inner_polytope(points: np.ndarray, num_directions: int = 14) -> ComPolytope:
    """A convex inner set of ``points`` (M, 3) with at most 6 + num_directions faces."""
    from scipy.spatial import ConvexHull, HalfspaceIntersection

    hull = ConvexHull(points)
    centre = points[hull.vertices].mean(axis=0)
    dirs = _directions(num_directions)
    support = (points[hull.vertices] @ dirs.T).max(axis=0)

    def vertices(scale: float) -> np.ndarray:
        b = dirs @ centre + scale * (support - dirs @ centre)
        hs = HalfspaceIntersection(np.column_stack([dirs, -b]), centre)
        return hs.intersections

    def inside(v: np.ndarray) -> bool:
        return bool(np.all(v @ hull.equations[:, :3].T + hull.equations[:, 3] <= 1e-9))

    lo, hi = 0.0, 1.0
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if inside(vertices(mid)) else (lo, mid)
    b = dirs @ centre + lo * (support - dirs @ centre)
    return ComPolytope(dirs, b)


def generate(num_samples: int = 20000, seed: int = 0, path: Path = DATA_FILE) -> dict:
    points = sample_com_in_sole_frame(num_samples, seed)
    poly = inner_polytope(points)
    record = {
        "description": "CoM kinematic polytope A c <= b, c = CoM in the LEFT sole frame [m]; right foot: y -> -y",
        "command": "./lgrhp polytopes",
        "num_samples": num_samples,
        "seed": seed,
        "sample_bounds_m": {"min": points.min(axis=0).tolist(), "max": points.max(axis=0).tolist()},
        "A": poly.A.tolist(),
        "b": poly.b.tolist(),
    }
    path.write_text(json.dumps(record, indent=1) + "\n")
    return record


def load_polytope(path: Path = DATA_FILE) -> ComPolytope:
    if not path.exists():
        raise FileNotFoundError(f"CoM polytope data missing: {path} (regenerate with ./lgrhp polytopes)")
    d = json.loads(path.read_text())
    return ComPolytope(np.array(d["A"]), np.array(d["b"]))
