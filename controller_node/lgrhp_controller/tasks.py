"""The cost terms of the inverse-dynamics QP, one function each (weights and gains: the config's
``controller.weights`` and ``controller.gains``). Each takes the QP's terms
(:class:`lgrhp_controller.qp_terms.QpTerms`) and writes its rows from CasADi expressions of the
tick's inputs. Frames: world-aligned at the frame's origin (Pinocchio's LOCAL_WORLD_ALIGNED);
accelerations are of the QP's model. Rotation errors (log maps) come in as inputs, computed with
Pinocchio before the QP function runs (:meth:`lgrhp_controller.tsid.WholeBodyController.compute`).
"""
from __future__ import annotations

from lgrhp_controller.qp_terms import QpTerms


def pd_acceleration(kp: float, error, velocity_error):
    """kp e + 2 sqrt(kp) e_dot: a critically damped PD."""
    return kp * error + 2 * kp**0.5 * velocity_error


def centroidal_momentum(qp: QpTerms, ag, dag_v, mass_kg: float, com_w, com_vel_w, ang_mom_w, ref, kp: dict,
                        w: dict) -> None:
    """The momentum rate toward the plan's: the linear part from a CoM PD on the plan's CoM on top
    of its force-implied acceleration, the angular part a P on the plan's L.
    ``ag`` (6, nv) the centroidal momentum matrix, ``dag_v`` (6,) its drift; ``ref``: the
    reference's ``com_pos_w``, ``com_vel_w``, ``com_acc_w``, ``ang_mom_w``, ``ang_mom_rate_w`` (3,)."""
    com_acc_des = ref.com_acc_w + pd_acceleration(kp["com_kp"], ref.com_pos_w - com_w, ref.com_vel_w - com_vel_w)
    ang_rate_des = ref.ang_mom_rate_w + kp["angular_momentum_kp"] * (ref.ang_mom_w - ang_mom_w)
    qp.add_task(ag[0:3, :], mass_kg * com_acc_des - dag_v[0:3], w["momentum_linear"] / mass_kg**2)
    qp.add_task(ag[3:6, :], ang_rate_des - dag_v[3:6], w["momentum_angular"])


def base_orientation(qp: QpTerms, rotation_error_w, base_terms: tuple, kp: dict, w: dict) -> None:
    """The base upright, its yaw between the feet's yaws: ``rotation_error_w`` (3,) the log of the
    desired base rotation times the measured one's transpose; ``base_terms`` = (J (6, nv),
    J_dot v (6,), velocity (6,)) of the base frame."""
    jac, drift, vel = base_terms
    acc_des = pd_acceleration(kp["base_orientation_kp"], rotation_error_w, -vel[3:6])
    qp.add_task(jac[3:6, :], acc_des - drift[3:6], w["base_orientation"])


def swing_foot(qp: QpTerms, pose_error_w, vel_ref_w, acc_ref_w, sole_terms: tuple, kp: dict, w: dict) -> None:
    """The swing sole's pose (6D) toward the min-jerk swing of the reference: ``pose_error_w`` (6,)
    (position error, log of the rotation error), the reference's velocity and acceleration (6,)."""
    jac, drift, vel = sole_terms
    acc_des = acc_ref_w + pd_acceleration(kp["swing_foot_kp"], pose_error_w, vel_ref_w - vel)
    qp.add_task(jac, acc_des - drift, w["swing_foot"])


def posture(qp: QpTerms, q_error, joint_vel, weights, kp: dict) -> None:
    """Joint accelerations toward the posture (PD on ``q_error`` (na,) = posture - q): diagonal,
    ``weights`` (na,) per joint (the legs free to place the CoM, the torso held)."""
    nv = qp.nv
    qp.add_diagonal(slice(6, nv), weights)
    qp.g[6:nv] -= weights * pd_acceleration(kp["posture_kp"], q_error, -joint_vel)


def acceleration_regularisation(qp: QpTerms, w: dict) -> None:
    qp.add_diagonal(slice(0, qp.nv), w["acceleration_regularisation"])


def force_reference(qp: QpTerms, i: int, corner_forces_w, w: dict) -> None:
    """The i-th stance foot's corner forces toward the plan's (``corner_forces_w`` (12,): 4
    corners' (x, y, z))."""
    cols = qp.force_columns(i)
    qp.add_diagonal(cols, w["force_reference"])
    qp.g[cols] -= w["force_reference"] * corner_forces_w
