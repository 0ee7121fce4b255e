"""Costs of the TO: the shared running cost, and the two terminal costs that tell the
baseline (goal) and LG-RHP (local objective) apart."""
from __future__ import annotations

import casadi as ca

from lgrhp_planner.to.nlp import NlpBuilder
from lgrhp_planner.to.schedule import Schedule


def running_cost(b: NlpBuilder, sch: Schedule, x, T, accelerations: list) -> None:
    """sum_q tau_q sum_k (|c_ddot_k|^2 + |L_k|^2), one term per interval."""
    for k, acc in enumerate(accelerations):
        tau = T[sch.phase_of_interval(k)] / sch.knots_per_phase
        b.add_cost("running", tau * (ca.sumsqr(acc) + ca.sumsqr(x[6:9, k])))


def goal_terminal_cost(b: NlpBuilder, x, goal_state, weight: float) -> None:
    """weight |x_T - x_goal|^2 (baseline)."""
    b.add_cost("terminal_goal", weight * ca.sumsqr(x[:, -1] - goal_state))


def local_objective_terminal_cost(b: NlpBuilder, x, p, target_state, target_contact, weight: float) -> None:
    """weight (|x_T - x*|^2 + |p_1 - p*|^2) (LG-RHP)."""
    b.add_cost("terminal_local_objective",
               weight * (ca.sumsqr(x[:, -1] - target_state) + ca.sumsqr(p[:, 0] - target_contact)))
