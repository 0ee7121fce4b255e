"""The NLP solver of a formulation and its options (the config's ``planner.ipopt``)."""
from __future__ import annotations

import casadi as ca


def ipopt_options(form, ipopt_cfg: dict, iteration_callback) -> dict:
    """Ipopt through CasADi: quiet, the formulation's linear solver, LG-RHP's lower iteration cap
    (``lgrhp_max_iter``), a wall-time cap far above any budget, and ``iteration_callback`` (the
    cycle's deadline) called at every iteration."""
    ic = ipopt_cfg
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
            **({"mumps_pivot_order": int(ic["mumps_pivot_order"])} if form.linear_solver == "mumps" else {}),
        },
    }


def make_solver(form, nlp: dict, ipopt_cfg: dict, iteration_callback):
    """``nlp`` = {"x", "p", "g", "f"} (CasADi symbols) compiled into the formulation's solver."""
    if form.solver == "ipopt":
        return ca.nlpsol(f"to_{form.name}", "ipopt", nlp, ipopt_options(form, ipopt_cfg, iteration_callback))
    raise ValueError(f"unknown solver {form.solver!r}")
