"""The constraints of the inverse-dynamics QP, one function each. Each takes the QP's terms
(:class:`lgrhp_controller.qp_terms.QpTerms`) and writes its rows (see there for the layout) from
CasADi expressions of the tick's inputs.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from lgrhp_controller.qp_terms import FOOT_FORCE_ROWS, INFINITY, QpTerms


def rigid_contact(qp: QpTerms, i: int, sole_terms: tuple, contact_kp: float) -> None:
    """The i-th stance sole does not slide or turn: J dv + J_dot v = -kp v_sole (6 rows)."""
    jac, drift, vel = sole_terms
    rows = slice(6 + 6 * i, 12 + 6 * i)
    qp.eq_a[rows, :qp.nv] = jac
    qp.eq_b[rows] = -drift - contact_kp * vel


def corner_jacobians(qp: QpTerms, i: int, corners_sole: np.ndarray, sole_rot, jac) -> None:
    """The i-th stance foot's 4 corner point Jacobians J_lin - [r]x J_ang (r = R c, world), into
    ``qp.contact_jac`` (the forces' map into the dynamics). ``corners_sole`` (4, 3) sole frame,
    ``sole_rot`` (3, 3), ``jac`` (6, nv) the sole's."""
    lin, ang = jac[0:3, :], jac[3:6, :]
    for k, corner in enumerate(corners_sole):
        r = sole_rot @ ca.DM(corner)
        qp.contact_jac[12 * i + 3 * k:12 * i + 3 * k + 3, :] = lin - ca.skew(r) @ ang


def friction_cones(qp: QpTerms, i: int, sole_rot, mu: float, min_normal_force_n: float, max_normal_force_n) -> None:
    """Per corner of the i-th stance foot a 4-facet friction pyramid (<= 0) and a unilateral
    normal force (>= ``min_normal_force_n``), then the foot's total normal force <= the force
    ramp's bound (21 rows). Together they keep the centre of pressure in the sole."""
    normal, t1, t2 = sole_rot[:, 2].T, sole_rot[:, 0].T, sole_rot[:, 1].T
    block = ca.vertcat(t1 - mu * normal, -t1 - mu * normal, t2 - mu * normal, -t2 - mu * normal, normal)  # (5, 3)
    top = FOOT_FORCE_ROWS * i
    col0 = qp.nv + 12 * i
    for k in range(4):  # block diagonal, one 5 x 3 block per corner
        qp.c_in[top + 5 * k:top + 5 * k + 5, col0 + 3 * k:col0 + 3 * k + 3] = block
        qp.c_in[top + 20, col0 + 3 * k:col0 + 3 * k + 3] = normal
        qp.l_in[top + 5 * k + 4] = min_normal_force_n
        qp.u_in[top + 5 * k + 4] = INFINITY
    qp.u_in[top + 20] = ca.fmax(max_normal_force_n, 0.0)


def floating_base_dynamics(qp: QpTerms, mass_matrix, nle) -> None:
    """The unactuated rows of M dv + h = S^T tau + Jc^T f: M_b dv - Jc_b^T f = -h_b (6 rows)."""
    nv = qp.nv
    qp.eq_a[:6, :nv] = mass_matrix[:6, :]
    if qp.stance:
        qp.eq_a[:6, nv:] = -qp.contact_jac[:, :6].T
    qp.eq_b[:6] = -nle[:6]


def torque_limits(qp: QpTerms, mass_matrix, nle, tau_max: np.ndarray) -> None:
    """|tau| <= tau_max with tau = M_j dv + h_j - Jc_j^T f, the actuated rows (na rows)."""
    rows = qp.torque_rows()
    qp.c_in[rows, :qp.nv] = mass_matrix[6:, :]
    if qp.stance:
        qp.c_in[rows, qp.nv:] = -qp.contact_jac[:, 6:].T
    qp.l_in[rows] = -ca.DM(tau_max) - nle[6:]
    qp.u_in[rows] = ca.DM(tau_max) - nle[6:]


def joint_position_limits(qp: QpTerms, q_joints, v_joints, lower, upper, margin_rad, horizon_s) -> None:
    """Each joint's acceleration keeps it ``margin_rad`` inside its URDF range over the next
    ``horizon_s`` (q + v T + dv T^2 / 2 within the range, as TSID's joint bounds do): MuJoCo
    enforces the range, and a joint the QP drives into it (an ankle at its dorsiflexion limit)
    makes the simulator's contact forces differ from the QP's, the foot rolls (na rows).
    ``q_joints``, ``v_joints`` (na,) the QP's joints; ``lower``, ``upper`` (na,) their range."""
    rows = qp.joint_limit_rows()
    na = qp.nv - 6
    qp.c_in[rows, 6:qp.nv] = ca.DM.eye(na)
    scale = 2.0 / (horizon_s * horizon_s)
    qp.l_in[rows] = scale * (ca.DM(lower) + margin_rad - q_joints - horizon_s * v_joints)
    qp.u_in[rows] = scale * (ca.DM(upper) - margin_rad - q_joints - horizon_s * v_joints)
