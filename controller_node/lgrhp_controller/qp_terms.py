"""The inverse-dynamics QP of one control tick, as its matrices (ProxSuite's dense form):

    min 1/2 x^T H x + g^T x   s.t.   A x = b,   l <= C x <= u,   x = [dv (nv), f (12 per stance foot)]

Each task (:mod:`lgrhp_controller.tasks`) and constraint (:mod:`lgrhp_controller.constraints`)
writes its own rows; :meth:`lgrhp_controller.tsid.WholeBodyController.compute` composes them.
Row layout: A = [floating-base dynamics (6); rigid contact (6 per stance foot)], C = [friction
and normal force (21 per stance foot); torque limits (na)].
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: rows of one stance foot in C: 4 pyramid facets and the unilateral force per corner, then
#: the foot's total normal force
FOOT_FORCE_ROWS = 21
INFINITY = 1e20


@dataclass
class QpTerms:
    nv: int                     # acceleration variables
    stance: tuple               # the stance feet, in force-variable order
    h: np.ndarray               # (n, n)
    g: np.ndarray               # (n,)
    eq_a: np.ndarray            # (6 + 6 s, n)
    eq_b: np.ndarray
    c_in: np.ndarray            # (21 s + na, n)
    l_in: np.ndarray
    u_in: np.ndarray
    contact_jac: np.ndarray     # (12 s, nv): the corner points' Jacobians, stacked
    # weighted least-squares task rows |jac dv - target|^2, stacked into (h, g) by :meth:`add_tasks`
    task_jacs: list = field(default_factory=list)
    task_targets: list = field(default_factory=list)
    task_weights: list = field(default_factory=list)

    @classmethod
    def empty(cls, nv: int, stance: tuple) -> "QpTerms":
        s, na = len(stance), nv - 6
        n = nv + 12 * s
        n_in = FOOT_FORCE_ROWS * s + na
        return cls(nv, stance, np.zeros((n, n)), np.zeros(n), np.zeros((6 + 6 * s, n)), np.zeros(6 + 6 * s),
                   np.zeros((n_in, n)), np.full(n_in, -INFINITY), np.zeros(n_in), np.zeros((12 * s, nv)))

    @property
    def diagonal(self) -> np.ndarray:
        """A writable view of H's diagonal."""
        return self.h.reshape(-1)[:: self.h.shape[0] + 1]

    def force_columns(self, i: int) -> slice:
        """The 12 force variables of the i-th stance foot."""
        return slice(self.nv + 12 * i, self.nv + 12 * i + 12)

    def add_task(self, jac: np.ndarray, target: np.ndarray, weight: float) -> None:
        """A task on the accelerations: weight |jac dv - target|^2 (jac (k, nv), target (k,))."""
        self.task_jacs.append(jac)
        self.task_targets.append(target)
        self.task_weights.append(np.full(len(target), weight))

    def add_tasks(self) -> None:
        """Stack the tasks into (H, g) in one product (not one per task)."""
        jac = np.concatenate(self.task_jacs)
        weights = np.concatenate(self.task_weights)
        nv = self.nv
        self.h[:nv, :nv] += jac.T @ (weights[:, None] * jac)
        self.g[:nv] -= jac.T @ (weights * np.concatenate(self.task_targets))

    def contact_rows(self) -> slice:
        """The rows of C that keep the forces in their cones (all but the torque limits)."""
        return slice(0, FOOT_FORCE_ROWS * len(self.stance))
