"""The cost terms of the inverse-dynamics QP, one function each (weights and gains: the config's
``controller.weights`` and ``controller.gains``). Each takes the QP's terms
(:class:`lgrhp_controller.qp_terms.QpTerms`) and writes its rows. Frames: world-aligned at
the frame's origin (Pinocchio's LOCAL_WORLD_ALIGNED); accelerations are of the QP's model.
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from lgrhp_controller.qp_terms import QpTerms


def pd_acceleration(kp: float, error: np.ndarray, velocity_error: np.ndarray) -> np.ndarray:
    """kp e + 2 sqrt(kp) e_dot: a critically damped PD."""
    return kp * error + 2 * np.sqrt(kp) * velocity_error


def centroidal_momentum(qp: QpTerms, ag: np.ndarray, dag_v: np.ndarray, mass_kg: float, com_w: np.ndarray,
                        com_vel_w: np.ndarray, ang_mom_w: np.ndarray, ref, kp: dict, w: dict) -> None:
    """The momentum rate toward the plan's: the linear part from a CoM PD on the plan's CoM on top
    of its force-implied acceleration, the angular part a P on the plan's L.
    ``ag`` (6, nv) the centroidal momentum matrix, ``dag_v`` (6,) its drift."""
    kp_c = kp["com_kp"]
    com_acc_des = ref.com_acc_w + kp_c * (ref.com_pos_w - com_w) + 2 * np.sqrt(kp_c) * (ref.com_vel_w - com_vel_w)
    ang_rate_des = ref.ang_mom_rate_w + kp["angular_momentum_kp"] * (ref.ang_mom_w - ang_mom_w)
    qp.add_task(ag[0:3], mass_kg * com_acc_des - dag_v[0:3], w["momentum_linear"] / mass_kg**2)
    qp.add_task(ag[3:6], ang_rate_des - dag_v[3:6], w["momentum_angular"])


def base_orientation(qp: QpTerms, base_rot: np.ndarray, base_terms: tuple, sole_rots: dict, kp: dict, w: dict) -> None:
    """The base upright, its yaw between the feet's yaws. ``base_terms`` = (J, J_dot v, velocity)
    of the base frame, ``sole_rots`` {foot: (3, 3)}."""
    heading = sum(rot[:2, 0] for rot in sole_rots.values())
    rot_des = pin.rpy.rpyToMatrix(0.0, 0.0, float(np.arctan2(heading[1], heading[0])))
    jac, drift, vel = base_terms
    err = pin.log3(rot_des @ base_rot.T)  # world-frame rotation error
    qp.add_task(jac[3:6], pd_acceleration(kp["base_orientation_kp"], err, -vel[3:6]) - drift[3:6], w["base_orientation"])


def swing_foot(qp: QpTerms, foot_ref, placement, sole_terms: tuple, kp: dict, w: dict) -> None:
    """The swing sole's pose (6D) toward the min-jerk swing of the reference."""
    jac, drift, vel = sole_terms
    err6 = np.concatenate((foot_ref.pos_w - placement.translation, pin.log3(foot_ref.rot_w @ placement.rotation.T)))
    kp_f = kp["swing_foot_kp"]
    acc_des = foot_ref.acc_w + kp_f * err6 + 2 * np.sqrt(kp_f) * (foot_ref.vel_w - vel)
    qp.add_task(jac, acc_des - drift, w["swing_foot"])


def posture(qp: QpTerms, q_error: np.ndarray, joint_vel: np.ndarray, weights: np.ndarray, kp: dict) -> None:
    """Joint accelerations toward the posture (PD on ``q_error`` (na,) = posture - q): diagonal,
    ``weights`` (na,) per joint (the legs free to place the CoM, the torso held)."""
    nv = qp.nv
    qp.diagonal[6:nv] += weights
    qp.g[6:nv] -= weights * pd_acceleration(kp["posture_kp"], q_error, -joint_vel)


def acceleration_regularisation(qp: QpTerms, w: dict) -> None:
    qp.diagonal[:qp.nv] += w["acceleration_regularisation"]


def force_reference(qp: QpTerms, i: int, corner_forces_w: np.ndarray, w: dict) -> None:
    """The i-th stance foot's corner forces toward the plan's (``corner_forces_w`` (4, 3))."""
    cols = qp.force_columns(i)
    qp.diagonal[cols] += w["force_reference"]
    qp.g[cols] -= w["force_reference"] * corner_forces_w.reshape(12)
