"""The constraints of the inverse-dynamics QP, one function each. Each takes the QP's terms
(:class:`lgrhp_controller.qp_terms.QpTerms`) and writes its rows (see there for the layout).
"""
from __future__ import annotations

import numpy as np

from lgrhp_controller.qp_terms import FOOT_FORCE_ROWS, INFINITY, QpTerms

_EYE4 = np.eye(4)


def rigid_contact(qp: QpTerms, i: int, sole_terms: tuple, contact_kp: float) -> None:
    """The i-th stance sole does not slide or turn: J dv + J_dot v = -kp v_sole (6 rows)."""
    jac, drift, vel = sole_terms
    rows = slice(6 + 6 * i, 12 + 6 * i)
    qp.eq_a[rows, :qp.nv] = jac
    qp.eq_b[rows] = -drift - contact_kp * vel


def corner_jacobians(qp: QpTerms, i: int, corners_sole: np.ndarray, sole_rot: np.ndarray, jac: np.ndarray) -> None:
    """The i-th stance foot's 4 corner point Jacobians J_lin - [r]x J_ang (r = R c, world), into
    ``qp.contact_jac`` (the forces' map into the dynamics)."""
    r = corners_sole @ sole_rot.T  # (4, 3)
    skews = np.zeros((4, 3, 3))
    skews[:, 0, 1], skews[:, 0, 2], skews[:, 1, 2] = -r[:, 2], r[:, 1], -r[:, 0]
    skews[:, 1, 0], skews[:, 2, 0], skews[:, 2, 1] = r[:, 2], -r[:, 1], r[:, 0]
    qp.contact_jac[12 * i:12 * i + 12] = (jac[None, 0:3] - skews @ jac[3:6]).reshape(12, qp.nv)


def friction_cones(qp: QpTerms, i: int, sole_rot: np.ndarray, mu: float, min_normal_force_n: float,
                   max_normal_force_n: float) -> None:
    """Per corner of the i-th stance foot a 4-facet friction pyramid (<= 0) and a unilateral
    normal force (>= ``min_normal_force_n``), then the foot's total normal force <= the force
    ramp's bound (21 rows). Together they keep the centre of pressure in the sole."""
    normal, t1, t2 = sole_rot[:, 2], sole_rot[:, 0], sole_rot[:, 1]
    block = np.array([t1 - mu * normal, -t1 - mu * normal, t2 - mu * normal, -t2 - mu * normal, normal])
    top = FOOT_FORCE_ROWS * i
    cols = qp.force_columns(i)
    # block diagonal, one 5 x 3 block per corner: kron(I_4, block)
    qp.c_in[top:top + 20, cols] = (_EYE4[:, None, :, None] * block[None, :, None, :]).reshape(20, 12)
    qp.c_in[top + 20, cols] = np.concatenate((normal, normal, normal, normal))
    qp.l_in[top:top + 20] = -INFINITY
    qp.l_in[top + 4:top + 20:5] = min_normal_force_n
    qp.u_in[top:top + 20] = 0.0
    qp.u_in[top + 4:top + 20:5] = INFINITY
    qp.l_in[top + 20] = -INFINITY
    qp.u_in[top + 20] = max(max_normal_force_n, 0.0)


def floating_base_dynamics(qp: QpTerms, mass_matrix: np.ndarray, nle: np.ndarray) -> None:
    """The unactuated rows of M dv + h = S^T tau + Jc^T f: M_b dv - Jc_b^T f = -h_b (6 rows)."""
    nv = qp.nv
    qp.eq_a[:6, :nv] = mass_matrix[:6]
    qp.eq_a[:6, nv:] = -qp.contact_jac[:, :6].T
    qp.eq_b[:6] = -nle[:6]


def torque_limits(qp: QpTerms, mass_matrix: np.ndarray, nle: np.ndarray, tau_max: np.ndarray) -> None:
    """|tau| <= tau_max with tau = M_j dv + h_j - Jc_j^T f, the actuated rows (na rows)."""
    rows = slice(FOOT_FORCE_ROWS * len(qp.stance), None)
    qp.c_in[rows, :qp.nv] = mass_matrix[6:]
    qp.c_in[rows, qp.nv:] = -qp.contact_jac[:, 6:].T
    qp.l_in[rows] = -tau_max - nle[6:]
    qp.u_in[rows] = tau_max - nle[6:]


def joint_torques(qp: QpTerms, mass_matrix: np.ndarray, nle: np.ndarray, x: np.ndarray) -> np.ndarray:
    """tau (na,) of a solution x: the actuated rows of the dynamics."""
    dv, f = x[:qp.nv], x[qp.nv:]
    return mass_matrix[6:] @ dv + nle[6:] - qp.contact_jac[:, 6:].T @ f
