"""The Talos model: loaded once with Pinocchio from example-robot-data's box-feet URDF.

Every robot constant the project uses (mass, sole frames, foot corners, reference posture)
is read here from the model, so TO, controller and simulator share one source of truth.
"""
from __future__ import annotations

import functools
import importlib.metadata
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lgrhp_core import LEFT, RIGHT
from lgrhp_core.config import load_config


class RobotDataError(RuntimeError):
    """The robot description files cannot be found or do not hold what we expect."""


def example_robot_data_dir() -> Path:
    """The ``share`` folder that holds ``example-robot-data/robots/...`` (the URDFs'
    ``package://example-robot-data`` root).

    example-robot-data 6 ships as a cmeel wheel without a Python module: we locate its
    files through the installed distribution's file list.
    """
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError as exc:
        raise RobotDataError("the 'example-robot-data' package is not installed (run ./lgrhp setup)") from exc
    for f in dist.files or []:
        path = Path(dist.locate_file(f))
        if path.suffix == ".urdf" and "example-robot-data" in path.parts:
            while path.name != "example-robot-data":
                path = path.parent
            return path.parent
    raise RobotDataError("example-robot-data is installed but holds no URDF files")


def talos_file(kind: str, name: str) -> Path:
    """Path of a Talos file, ``kind`` one of 'robots' (URDF), 'srdf', 'meshes'."""
    path = example_robot_data_dir() / "example-robot-data" / "robots" / "talos_data" / kind / name
    if not path.exists():
        raise RobotDataError(f"Talos file not found: {path}")
    return path


@dataclass(frozen=True)
class FootGeometry:
    """Rectangular sole read from the foot link's collision box.

    ``corners_sole`` is (4, 3), the contact points in the sole frame, ordered
    front-left, rear-left, rear-right, front-right (counter-clockwise seen from above).
    ``sole_to_box_bottom_m`` is the height of the sole frame above the box's bottom face.
    """

    length_m: float
    width_m: float
    corners_sole: np.ndarray
    sole_to_box_bottom_m: float


class TalosModel:
    """Talos (talos_reduced, box feet) with a free-flyer base.

    Attributes: ``model`` (pinocchio.Model), ``q_reference`` (nq,) the SRDF reference posture,
    ``mass_kg``, ``sole_frame_ids`` {LEFT, RIGHT: frame id}, ``foot`` (FootGeometry).
    """

    def __init__(self) -> None:
        import pinocchio as pin

        cfg = load_config()["robot"]
        self.urdf_path = talos_file("robots", cfg["urdf"])
        self.srdf_path = talos_file("srdf", cfg["srdf"])
        self.package_dir = example_robot_data_dir()
        self.model = pin.buildModelFromUrdf(str(self.urdf_path), pin.JointModelFreeFlyer())
        self.data = self.model.createData()
        pin.loadReferenceConfigurations(self.model, str(self.srdf_path), False)
        posture = cfg["reference_posture"]
        if posture not in self.model.referenceConfigurations:
            raise RobotDataError(f"SRDF {self.srdf_path.name} has no group state '{posture}'")
        self.q_reference = np.array(self.model.referenceConfigurations[posture])
        self.mass_kg = float(pin.computeTotalMass(self.model))
        self.sole_frame_names = {LEFT: cfg["sole_frames"]["left"], RIGHT: cfg["sole_frames"]["right"]}
        self.foot_link_names = {LEFT: cfg["foot_links"]["left"], RIGHT: cfg["foot_links"]["right"]}
        self.sole_frame_ids = {}
        for foot, name in self.sole_frame_names.items():
            if not self.model.existFrame(name):
                raise RobotDataError(f"URDF {self.urdf_path.name} has no frame '{name}'")
            self.sole_frame_ids[foot] = self.model.getFrameId(name)
        self.foot = self._read_foot_geometry(pin)

    def _read_foot_geometry(self, pin) -> FootGeometry:
        """Foot corners from the left foot link's collision box (the feet are mirror images)."""
        geom = pin.buildGeomFromUrdf(self.model, str(self.urdf_path), pin.COLLISION, package_dirs=[str(self.package_dir)])
        link = self.foot_link_names[LEFT]
        link_frame = self.model.frames[self.model.getFrameId(link)]
        boxes = [g for g in geom.geometryObjects if g.parentFrame == self.model.getFrameId(link)
                 and type(g.geometry).__name__ == "Box"]
        if len(boxes) != 1:
            raise RobotDataError(f"expected one collision box on '{link}', found {len(boxes)}")
        box = boxes[0]
        half = np.array(box.geometry.halfSide)
        sole = self.model.frames[self.sole_frame_ids[LEFT]]
        if sole.parentJoint != link_frame.parentJoint:
            raise RobotDataError(f"sole frame is not attached to the joint of '{link}'")
        # geometry placement is expressed in the parent joint frame
        signs = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]], dtype=float)
        corners = []
        for sx, sy in signs:
            p_joint = box.placement.act(np.array([sx * half[0], sy * half[1], -half[2]]))
            corners.append(sole.placement.actInv(p_joint))
        corners = np.array(corners)
        return FootGeometry(
            length_m=float(2 * half[0]),
            width_m=float(2 * half[1]),
            corners_sole=corners,
            sole_to_box_bottom_m=float(-corners[0, 2]),
        )

    def sole_placements(self, q: np.ndarray) -> dict[int, "object"]:
        """World placements (pinocchio.SE3) of both sole frames at configuration q (nq,)."""
        import pinocchio as pin

        pin.framesForwardKinematics(self.model, self.data, q)
        return {foot: self.data.oMf[fid].copy() for foot, fid in self.sole_frame_ids.items()}

    def com(self, q: np.ndarray) -> np.ndarray:
        """World CoM position (3,) at configuration q (nq,)."""
        import pinocchio as pin

        return np.array(pin.centerOfMass(self.model, self.data, q))

    def reference_com_height_m(self) -> float:
        """Height of the CoM above the soles in the reference posture."""
        soles = self.sole_placements(self.q_reference)
        sole_z = 0.5 * (soles[LEFT].translation[2] + soles[RIGHT].translation[2])
        return float(self.com(self.q_reference)[2] - sole_z)


@functools.lru_cache(maxsize=1)
def load_talos() -> TalosModel:
    """The process-wide Talos model (loaded on first use)."""
    return TalosModel()
