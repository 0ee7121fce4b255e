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


def com_height_cost(b: NlpBuilder, sch: Schedule, x, T, foot_pos: dict, nominal_m: float, weight: float,
                    single_support_only: bool = False, reference: str = "mean", below_only: bool = False) -> None:
    """weight sum_k tau_k (c_z,k - z_feet,k - nominal_m)^2: the CoM kept near a nominal height above
    the mean height of the footholds in contact at knot k (world z; each interval's right knot).
    ``below_only``: only a CoM below the nominal height costs (min(0, .)^2, a floor rather than a
    target: a step down may still lower the CoM toward the lower foot's reach).

    Without it the plans' CoM sits wherever the kinematic polytopes allow, down to 0.51 m above a
    sole (0.88 m standing), and the robot meets such a crouch with 110-137 deg of knee flexion, a
    forward-pitched torso and its hip-pitch torque at the limit (traced CS2 falls)."""
    if weight <= 0.0:
        return
    for k in range(sch.num_intervals):
        q = sch.phase_of_interval(k)
        feet = sch.contacts(q)
        if single_support_only and len(feet) > 1:
            continue
        if reference == "lowest" and len(feet) == 2:
            # the lower foothold's height, smoothed where the two are level: min(a, b) =
            # (a + b - |a - b|) / 2 with |d| ~ sqrt(d^2 + 1 mm^2)
            a, c = foot_pos[feet[0]][2], foot_pos[feet[1]][2]
            z_feet = 0.5 * (a + c - ca.sqrt((a - c) ** 2 + 1e-6))
        else:
            z_feet = sum(foot_pos[j][2] for j in feet) / len(feet)
        tau = T[q] / sch.knots_per_phase
        excess = x[2, k + 1] - z_feet - nominal_m
        if below_only:
            excess = ca.fmin(excess, 0.0)
        b.add_cost("com_height", weight * tau * excess ** 2)


def goal_terminal_cost(b: NlpBuilder, x, goal_state, weight: float) -> None:
    """weight |x_T - x_goal|^2 (baseline)."""
    b.add_cost("terminal_goal", weight * ca.sumsqr(x[:, -1] - goal_state))


def local_objective_terminal_cost(b: NlpBuilder, x, p, target_state, target_contact, weight: float) -> None:
    """weight (|x_T - x*|^2 + |p_1 - p*|^2) (LG-RHP)."""
    b.add_cost("terminal_local_objective",
               weight * (ca.sumsqr(x[:, -1] - target_state) + ca.sumsqr(p[:, 0] - target_contact)))
