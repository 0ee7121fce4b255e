"""The inverse-dynamics QP of one control tick, as its matrices (ProxSuite's dense form):

    min 1/2 x^T H x + g^T x   s.t.   A x = b,   l <= C x <= u,   x = [dv (nv), f (12 per stance foot)]

Each task (:mod:`lgrhp_controller.tasks`) and constraint (:mod:`lgrhp_controller.constraints`)
writes its own rows, as CasADi SX expressions of the tick's inputs
(:mod:`lgrhp_controller.qp_function` composes them once per contact mode into one function).
Row layout: A = [floating-base dynamics (6); rigid contact (6 per stance foot)], C = [friction
and normal force (21 per stance foot); torque limits (na); joint position limits (na)].
"""
from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca

#: rows of one stance foot in C: 4 pyramid facets and the unilateral force per corner, then
#: the foot's total normal force
FOOT_FORCE_ROWS = 21
INFINITY = 1e20


@dataclass
class QpTerms:
    nv: int                     # acceleration variables
    stance: tuple               # the stance feet, in force-variable order
    h: ca.SX                    # (n, n)
    g: ca.SX                    # (n,)
    eq_a: ca.SX                 # (6 + 6 s, n)
    eq_b: ca.SX
    c_in: ca.SX                 # (21 s + 2 na, n)
    l_in: ca.SX
    u_in: ca.SX
    contact_jac: ca.SX          # (12 s, nv): the corner points' Jacobians, stacked
    # weighted least-squares task rows |jac dv - target|^2, stacked into (h, g) by :meth:`add_tasks`
    task_jacs: list = field(default_factory=list)
    task_targets: list = field(default_factory=list)
    task_weights: list = field(default_factory=list)

    @classmethod
    def empty(cls, nv: int, stance: tuple) -> "QpTerms":
        """All-zero terms (structural zeros: an entry no term writes costs nothing)."""
        s, na = len(stance), nv - 6
        n = nv + 12 * s
        n_in = FOOT_FORCE_ROWS * s + 2 * na
        return cls(nv, stance, ca.SX(n, n), ca.SX(n, 1), ca.SX(6 + 6 * s, n), ca.SX(6 + 6 * s, 1),
                   ca.SX(n_in, n), ca.SX.zeros(n_in, 1) - INFINITY, ca.SX.zeros(n_in, 1), ca.SX(12 * s, nv))

    def add_diagonal(self, cols: slice, values) -> None:
        """H[i, i] += values for i in ``cols`` (``values`` a scalar or one per column)."""
        size = cols.stop - cols.start
        values = ca.SX(values)
        self.h[cols, cols] += ca.diag(ca.repmat(values, size, 1) if values.numel() == 1 else values)

    def force_columns(self, i: int) -> slice:
        """The 12 force variables of the i-th stance foot."""
        return slice(self.nv + 12 * i, self.nv + 12 * i + 12)

    def add_task(self, jac, target, weight) -> None:
        """A task on the accelerations: weight |jac dv - target|^2 (jac (k, nv), target (k,))."""
        self.task_jacs.append(jac)
        self.task_targets.append(target)
        self.task_weights += [weight] * target.shape[0]

    def add_tasks(self) -> None:
        """Stack the tasks into (H, g)."""
        jac = ca.vertcat(*self.task_jacs)
        weighted = ca.diag(ca.vertcat(*self.task_weights)) @ jac
        nv = self.nv
        self.h[:nv, :nv] += jac.T @ weighted
        self.g[:nv] -= weighted.T @ ca.vertcat(*self.task_targets)

    def torque_rows(self) -> slice:
        return torque_rows(len(self.stance), self.nv - 6)

    def joint_limit_rows(self) -> slice:
        start = FOOT_FORCE_ROWS * len(self.stance) + self.nv - 6
        return slice(start, start + self.nv - 6)


def contact_rows(num_stance_feet: int) -> slice:
    """The rows of C that keep the forces in their cones (all but the torque limits)."""
    return slice(0, FOOT_FORCE_ROWS * num_stance_feet)


def torque_rows(num_stance_feet: int, na: int) -> slice:
    """The rows of C that bound the ``na`` joint torques: tau = C[rows] x + h_j."""
    return slice(FOOT_FORCE_ROWS * num_stance_feet, FOOT_FORCE_ROWS * num_stance_feet + na)
