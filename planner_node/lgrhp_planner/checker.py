"""The plan checker: residuals of every constraint family of a finished plan.

It works from the plan and its terrain alone (numpy, independent of the TO's code), so it
checks plans read back from a bag as well as fresh ones. Each residual is the largest
violation in its family, in the family's units (0 = satisfied):

dynamics [m, m/s, kg m^2/s] (forward Euler), friction [N], unilateral [N],
swing_force [N], force_bounds [N], surface_plane [m], surface_edges [m], timing [s],
com_kinematics [m] (CoM polytope rows are unit normals).
"""
from __future__ import annotations

import numpy as np

from lgrhp_core import LEFT, RIGHT
from lgrhp_core.config import load_config
from lgrhp_core.cycle import phase_duration_bounds
from lgrhp_core.frames import ContactFrame
from lgrhp_core.margins import contact_margins
from lgrhp_core.plan import Plan
from lgrhp_core.terrain import Terrain

DEFAULT_TOLERANCES = {
    "dynamics": 1e-5, "friction": 1e-4, "unilateral": 1e-4, "swing_force": 0.0, "force_bounds": 1e-4,
    "surface_plane": 1e-6, "surface_edges": 1e-6, "timing": 1e-6, "com_kinematics": 1e-6,
}


def _frame(surface):
    return ContactFrame.on_surface(surface, surface.centre_w).rotation_w


def check_plan(plan: Plan, terrain: Terrain, duration_bounds: np.ndarray | None = None) -> dict[str, float]:
    """Residual per constraint family (see module doc). ``duration_bounds`` (3S, 2) default
    to the configured double-support / swing bounds."""
    cfg = load_config()
    mu = contact_margins(cfg).planned_friction_coefficient
    g = np.array(cfg["contact"]["gravity_mps2"], dtype=float)
    limit = float(cfg["contact"]["force_component_limit_n"])
    res = {k: 0.0 for k in DEFAULT_TOLERANCES}
    K, nk = plan.num_knots, plan.knots_per_phase
    T = plan.phase_durations_s
    if duration_bounds is None:
        duration_bounds = phase_duration_bounds(plan.num_steps)

    # timing: knot times follow the phase durations, durations within bounds
    tau = np.repeat(T / nk, nk)
    res["timing"] = max(float(np.max(np.abs(np.diff(plan.knot_times_s) - tau))),
                        float(np.max(np.maximum(duration_bounds[:, 0] - T, T - duration_bounds[:, 1]).clip(0))))

    # dynamics
    worst = 0.0
    for k in range(K - 1):
        f = plan.contact_force_w[k]
        c, cd, L = plan.com_pos_w[k], plan.com_vel_w[k], plan.ang_mom_w[k]
        acc = f.sum(axis=0) / plan.mass_kg + g
        moment = np.cross(plan.contact_pos_w[k] - c, f).sum(axis=0)
        pred = np.concatenate([c + tau[k] * cd, cd + tau[k] * acc, L + tau[k] * moment])
        worst = max(worst, float(np.max(np.abs(plan.state(k + 1) - pred))))
    res["dynamics"] = worst

    # forces and contacts
    from lgrhp_planner.kinematics import load_polytope

    poly = load_polytope()
    for k in range(K - 1):
        for foot, slot in ((LEFT, slice(0, 4)), (RIGHT, slice(4, 8))):
            f = plan.contact_force_w[k, slot]
            sid = int(plan.contact_surface_ids[k, 0 if foot == LEFT else 1])
            res["force_bounds"] = max(res["force_bounds"], float(np.max(np.abs(f) - limit).clip(0)))
            if sid < 0:
                res["swing_force"] = max(res["swing_force"], float(np.max(np.abs(f))))
                continue
            surface = terrain.surface(sid)
            r = _frame(surface)
            fn = f @ r[:, 2]
            ft = np.abs(f @ r[:, :2])
            res["unilateral"] = max(res["unilateral"], float(np.max(-fn).clip(0)))
            res["friction"] = max(res["friction"], float(np.max(ft - mu * fn[:, None]).clip(0)))
            pts = plan.contact_pos_w[k, slot]
            res["surface_plane"] = max(res["surface_plane"], float(np.max(np.abs(pts @ surface.normal_w - surface.offset_m))))
            a, b = surface.edge_halfspaces()
            res["surface_edges"] = max(res["surface_edges"], float(np.max(pts @ a.T - b).clip(0)))
            # CoM polytope at both ends of the interval (knot 0 is the given start state)
            centre = pts.mean(axis=0)
            for kk in (k, k + 1):
                if kk == 0:
                    continue
                rel = r.T @ (plan.com_pos_w[kk] - centre)
                rel[1] *= 1.0 if foot == LEFT else -1.0
                res["com_kinematics"] = max(res["com_kinematics"], float(np.max(poly.A @ rel - poly.b).clip(0)))
    return res


def violations(residuals: dict[str, float], tolerances: dict[str, float] | None = None) -> dict[str, float]:
    """The families whose residual exceeds its tolerance."""
    tol = dict(DEFAULT_TOLERANCES, **(tolerances or {}))
    return {k: v for k, v in residuals.items() if v > tol[k]}
