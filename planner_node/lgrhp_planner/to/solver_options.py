"""The NLP solver of a formulation and its options (the config's ``planner.ipopt`` and
``planner.fatrop``)."""
from __future__ import annotations

import casadi as ca


def ipopt_options(form, ipopt_cfg: dict, iteration_callback) -> dict:
    """Ipopt through CasADi: quiet, the formulation's linear solver, LG-RHP's lower iteration cap
    (``lgrhp_max_iter``), a wall-time cap far above any budget, ``iteration_callback`` (the
    cycle's deadline) called at every iteration, and no residual check of the linear solves on
    TOs of at most ``fast_step_max_steps`` steps."""
    ic = ipopt_cfg
    fast_step = form.num_steps <= int(ic["fast_step_max_steps"])
    return {
        "print_time": False,
        "iteration_callback": iteration_callback,
        "ipopt": {
            "print_level": 0, "sb": "yes",
            "linear_solver": form.linear_solver,
            "tol": float(ic["tol"]),
            "max_iter": int(ic["lgrhp_max_iter"] if form.terminal == "local_objective" else ic["max_iter"]),
            "max_wall_time": float(ic["wall_time_cap_s"]),
            "mu_strategy": "adaptive",
            "nlp_scaling_method": str(ic["nlp_scaling_method"]),
            **({"mumps_pivot_order": int(ic["mumps_pivot_order"])} if form.linear_solver == "mumps" else {}),
            "fast_step_computation": "yes" if fast_step else "no",
        },
    }


def warm_start_options(ipopt_cfg: dict) -> dict:
    """Ipopt's primal-dual warm start: start from the given point and multipliers, pushed only
    ``warm_start_push`` inside the bounds, with a small initial barrier (``warm_start_mu_init``)
    since the start is near a solution."""
    push = float(ipopt_cfg["warm_start_push"])
    return {"warm_start_init_point": "yes", "warm_start_bound_push": push, "warm_start_bound_frac": push,
            "warm_start_slack_bound_push": push, "warm_start_slack_bound_frac": push,
            "warm_start_mult_bound_push": push, "mu_init": float(ipopt_cfg["warm_start_mu_init"])}


def fatrop_options(form, fatrop_cfg: dict, stages) -> dict:
    """Fatrop through CasADi on the stage-ordered NLP (``stages``, :mod:`.stages`), its structure
    given explicitly. Fatrop does not call CasADi's ``iteration_callback``: the cycle's deadline
    is checked only once the solve returns, so its iteration cap is what bounds a solve."""
    fc = fatrop_cfg
    return {
        "print_time": False,
        "structure_detection": "manual", "N": stages.horizon, "nx": stages.nx, "nu": stages.nu, "ng": stages.ng,
        "fatrop": {"print_level": 0, "tol": float(fc["tol"]),
                   "max_iter": int(fc["lgrhp_max_iter"] if form.terminal == "local_objective" else fc["max_iter"])},
    }


def make_solver(form, nlp: dict, planner_cfg: dict, iteration_callback, stages=None, warm: bool = False):
    """``nlp`` = {"x", "p", "g", "f"} (CasADi symbols) compiled into the formulation's solver;
    ``warm``: the variant that takes multipliers (``lam_x0``, ``lam_g0``) as well (Ipopt only);
    ``stages``: the stage-ordered NLP's structure (fatrop only)."""
    if form.solver == "ipopt":
        ipopt_cfg = planner_cfg["ipopt"]
        options = ipopt_options(form, ipopt_cfg, iteration_callback)
        if warm:
            options["ipopt"].update(warm_start_options(ipopt_cfg))
        return ca.nlpsol(f"to_{form.name}{'_warm' if warm else ''}", "ipopt", nlp, options)
    if form.solver == "fatrop":
        if stages is None:
            raise ValueError("fatrop needs the NLP in stage order (lgrhp_planner.to.stages)")
        return ca.nlpsol(f"to_{form.name}_fatrop", "fatrop", nlp, fatrop_options(form, planner_cfg["fatrop"], stages))
    raise ValueError(f"unknown solver {form.solver!r} (planner.solver: ipopt or fatrop)")
