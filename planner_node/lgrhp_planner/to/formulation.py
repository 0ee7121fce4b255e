"""Formulations: the pieces put together for a horizon and a terminal cost, compiled once
into a CasADi solver; each cycle only sets parameters, bounds and the initial guess.

This module only composes: the variable sets (:mod:`.variables`), constraint families
(:mod:`.constraints`) and costs (:mod:`.costs`) make the NLP; the problem becomes its inputs in
:mod:`.parameters`, its initial guess in :mod:`.guess`, the solution a plan in :mod:`.extract`;
the solver and its options are :mod:`.solver_options`, the deadline :mod:`.deadline`.
To add a constraint: a function in :mod:`.constraints` that adds rows to the builder, one call
in :meth:`CompiledTO._build`, and a residual in :mod:`lgrhp_planner.checker`."""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

import casadi as ca
import numpy as np

from lgrhp_core.config import load_config
from lgrhp_core.margins import contact_margins
from lgrhp_core.methods import BASELINE, LGRHP, formulation_id
from lgrhp_core.plan import Plan
from lgrhp_core.talos import load_talos
from lgrhp_planner.kinematics import load_polytope
from lgrhp_planner.to import constraints as con
from lgrhp_planner.to import costs, extract, guess, parameters, solver_options, variables
from lgrhp_planner.to.deadline import STOPPED_STATUS, DeadlineCallback
from lgrhp_planner.to.nlp import NlpBuilder
from lgrhp_planner.to.problem import CycleProblem
from lgrhp_planner.to.schedule import Schedule
from lgrhp_planner.to.stages import stage_ordered

CONVERGED_STATUSES = {"Solve_Succeeded", "Solved_To_Acceptable_Level"}


@dataclass(frozen=True)
class Formulation:
    """``num_steps`` planned steps; ``terminal`` 'goal' (baseline) or 'local_objective' (LG-RHP);
    ``solver`` 'ipopt' (with ``linear_solver``) or 'fatrop' (the NLP in stage order,
    :mod:`.stages`); the factories below take it from the config's ``planner.solver``."""

    num_steps: int
    terminal: str
    solver: str = "ipopt"
    linear_solver: str = "mumps"

    @property
    def solver_name(self) -> str:
        """As the cycle reports give it: 'ipopt/mumps', 'fatrop'."""
        return f"{self.solver}/{self.linear_solver}" if self.solver == "ipopt" else self.solver

    @property
    def name(self) -> str:
        return formulation_id(LGRHP if self.terminal == "local_objective" else BASELINE, self.num_steps - 1)

    def build(self) -> "CompiledTO":
        return CompiledTO(self)

    def built(self) -> "CompiledTO":
        """This formulation built once per process (pool workers solve many terrains with it)."""
        if self not in _BUILT:
            _BUILT[self] = self.build()
        return _BUILT[self]


_BUILT: dict = {}


def com_height_settings(planner_cfg: dict) -> dict:
    """``planner.com_height``, checked: nominal_m > 0 [m], weight >= 0, single_support_only,
    reference 'mean' or 'lowest' (of the footholds in contact), and below_only. Raises ConfigError naming the key."""
    from lgrhp_core.config import ConfigError

    given = dict(planner_cfg.get("com_height") or {})
    out = {"nominal_m": float(given.pop("nominal_m", 0.8)), "weight": float(given.pop("weight", 0.0)),
           "single_support_only": bool(given.pop("single_support_only", False)),
           "reference": str(given.pop("reference", "mean")), "below_only": bool(given.pop("below_only", False))}
    if given:
        raise ConfigError(f"planner.com_height: unknown keys {sorted(given)}")
    if not (out["nominal_m"] > 0.0 and np.isfinite(out["nominal_m"])):
        raise ConfigError(f"planner.com_height.nominal_m = {out['nominal_m']} must be a positive height [m]")
    if not (out["weight"] >= 0.0 and np.isfinite(out["weight"])):
        raise ConfigError(f"planner.com_height.weight = {out['weight']} must be finite and >= 0")
    if out["reference"] not in ("mean", "lowest"):
        raise ConfigError(f"planner.com_height.reference = {out['reference']!r} is neither 'mean' nor 'lowest'")
    return out


def baseline(prediction_steps: int, **kw) -> Formulation:
    """The executed step plus ``prediction_steps`` steps of prediction horizon, goal terminal cost."""
    kw.setdefault("solver", str(load_config()["planner"]["solver"]))
    return Formulation(1 + prediction_steps, "goal", **kw)


def lgrhp(**kw) -> Formulation:
    """One step, terminal cost toward the oracle's local objective."""
    kw.setdefault("solver", str(load_config()["planner"]["solver"]))
    return Formulation(1, "local_objective", **kw)


@dataclass
class SolveResult:
    plan: Plan | None
    converged: bool
    solver_status: str
    iterations: int
    cost: float
    solve_time_s: float
    message: str = ""
    raw: dict | None = None
    stopped_at_deadline: bool = False  # the wall-time limit stopped the solver before it converged


class CompiledTO:
    """The NLP of a formulation, built and compiled once."""

    def __init__(self, form: Formulation) -> None:
        cfg = load_config()
        pc = cfg["planner"]
        talos = load_talos()
        self.form = form
        self.mass_kg = talos.mass_kg
        margins = contact_margins(cfg)
        self.foot_corners_sole = talos.foot.corners_sole.copy()
        self.foot_corners_sole[:, 2] = 0.0  # corners on the surface; the sole centre is the foothold
        # the forces act at the corners inset by the CoP margin (lgrhp_core.margins); the whole
        # foot (its real corners) must fit on its patch
        self.corners_sole = margins.contact_points_sole(self.foot_corners_sole)
        self.gravity = np.array(cfg["contact"]["gravity_mps2"], dtype=float)
        self.mu = margins.planned_friction_coefficient
        self.cfg = pc
        self.sch = Schedule(form.num_steps, int(pc["knots_per_phase"]))
        self.poly = load_polytope()
        self._build()

    # --- construction ------------------------------------------------------------------
    def _build(self) -> None:
        sch, pc, b = self.sch, self.cfg, NlpBuilder()
        bound = float(pc["angular_momentum_bound"])
        force_limit = float(load_config()["contact"]["force_component_limit_n"])
        x = variables.centroidal_states(b, sch, bound)
        forces = variables.contact_forces(b, sch, force_limit)
        T = variables.phase_durations(b, sch)
        p = variables.footholds(b, sch)

        x0 = b.parameter("x0", (9,))
        p_start = b.parameter("p_start", (3, 2))
        rot_flat = b.parameter("rotations", (9, sch.num_footholds))
        mirror_v = b.parameter("mirror", (sch.num_footholds,))
        offsets_v = b.parameter("offsets", (sch.num_steps,))
        edge_a_v = b.parameter("edge_a", (12, sch.num_steps))
        edge_b_v = b.parameter("edge_b", (4, sch.num_steps))

        rotations = {j: ca.reshape(rot_flat[:, j], 3, 3) for j in range(sch.num_footholds)}
        mirror = {j: mirror_v[j] for j in range(sch.num_footholds)}
        foot_pos = {0: p_start[:, 0], 1: p_start[:, 1]}
        offsets, edges_a, edges_b = {}, {}, {}
        for s in range(sch.num_steps):
            j = sch.landing_foothold(s)
            foot_pos[j] = p[:, s]
            offsets[j] = offsets_v[s]
            edges_a[j] = ca.reshape(edge_a_v[:, s], 4, 3)
            edges_b[j] = edge_b_v[:, s]
        corners = {j: con.corner_positions(foot_pos[j], rotations[j], self.corners_sole) for j in foot_pos}

        con.initial_state(b, x, x0)
        acc = con.centroidal_dynamics(b, sch, x, forces, T, corners, self.mass_kg, self.gravity, bound)
        con.friction_cone(b, sch, forces, rotations, self.mu)
        con.unilateral(b, forces, rotations)
        con.foothold_on_surface(b, sch, p, rotations, offsets, edges_a, edges_b, self.foot_corners_sole,
                                float(pc["foot_edge_margin_m"]))
        reach = pc["step_reach_m"]
        con.step_reachability(b, sch, foot_pos, rotations, mirror,
                              np.array([reach["x"][0], reach["y"][0], reach["z"][0]]),
                              np.array([reach["x"][1], reach["y"][1], reach["z"][1]]))
        con.com_kinematics(b, sch, x, foot_pos, rotations, mirror, self.poly.A,
                           self.poly.b + float(pc.get("com_polytope_slack_m", 0.0)))
        costs.running_cost(b, sch, x, T, acc)
        height = com_height_settings(pc)
        costs.com_height_cost(b, sch, x, T, foot_pos, height["nominal_m"], height["weight"],
                              height["single_support_only"], height["reference"], height["below_only"])
        if self.form.terminal == "goal":
            goal = b.parameter("goal", (9,))
            costs.goal_terminal_cost(b, x, goal, float(pc["goal_weight"]))
        elif self.form.terminal == "local_objective":
            target = b.parameter("target_state", (9,))
            target_contact = b.parameter("target_contact", (3,))
            costs.local_objective_terminal_cost(b, x, p, target, target_contact, float(pc["local_objective_weight"]))
        else:
            raise ValueError(f"unknown terminal cost {self.form.terminal!r}")

        self.builder = b
        xv, pv, gv, fv = b.vectors()
        self.lbx, self.ubx, self.lbg, self.ubg = b.bounds()
        self._x_sym, self._p_sym, self._g_sym, self._f_sym = xv, pv, gv, fv
        self.forces_keys = list(forces)
        self.deadline = DeadlineCallback(xv.numel(), gv.numel())
        # fatrop solves the same NLP in stage order; every other method sees the builder's order
        self.stages = stage_ordered(b, sch) if self.form.solver == "fatrop" else None
        self._stage_lbg_ubg = self.stages.constraint_bounds(self.lbg, self.ubg) if self.stages else None
        nlp = self.stages.nlp if self.stages else {"x": xv, "p": pv, "g": gv, "f": fv}
        self.solver = solver_options.make_solver(self.form, nlp, self.cfg, self.deadline, self.stages)
        # planner.ipopt.dual_warm_start: a warm-started cycle also reuses the multipliers
        self.warm_solver = (solver_options.make_solver(self.form, nlp, self.cfg, self.deadline, warm=True)
                            if self.form.solver == "ipopt" and bool(self.cfg["ipopt"].get("dual_warm_start", False))
                            else None)

    @property
    def num_variables(self) -> int:
        return self.builder.num_variables

    @property
    def num_constraints(self) -> int:
        return self.builder.num_constraints

    # --- per cycle ---------------------------------------------------------------------
    def duration_bounds(self, problem: CycleProblem, eps: float | None = None) -> np.ndarray:
        return parameters.duration_bounds(self.sch, problem, eps)

    def parameters(self, problem: CycleProblem) -> np.ndarray:
        return parameters.parameter_vector(self, problem)

    def nominal_guess(self, problem: CycleProblem, duration_bounds: np.ndarray) -> np.ndarray:
        return guess.nominal_guess(self, problem, duration_bounds)

    def variable_bounds(self, duration_bounds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(lbx, ubx) of a cycle: the builder's, with the durations boxed to ``duration_bounds``."""
        lbx, ubx = self.lbx.copy(), self.ubx.copy()
        sl = self.builder.variables["T"].slice
        lbx[sl], ubx[sl] = duration_bounds[:, 0], duration_bounds[:, 1]
        return lbx, ubx

    def solve(self, problem: CycleProblem, eps: float | None = None, warm_start: SolveResult | None = None,
              surface_ids: dict | None = None, wall_limit_s: float | None = None,
              max_iterations: int | None = None, clock: Callable[[], float] = time.perf_counter) -> SolveResult:
        """Solve one cycle. ``wall_limit_s``: stop after this much time on ``clock`` (the time left
        to the cycle's deadline; the wall clock unless told, see :mod:`.deadline`), on which
        ``solve_time_s`` is read too; a solve stopped there is not converged and has
        ``stopped_at_deadline``. ``max_iterations``: stop after this many iterations, if fewer than
        the solver's own limit (not converged, not ``stopped_at_deadline``)."""
        problem.validate()
        bounds = self.duration_bounds(problem, eps)
        params = self.parameters(problem)
        lbx, ubx = self.variable_bounds(bounds)
        warm = warm_start is not None and warm_start.raw is not None and warm_start.converged
        x_init = guess.shifted_guess(self, warm_start, problem) if warm else self.nominal_guess(problem, bounds)
        x_init = np.clip(x_init, lbx, ubx)
        solver, duals = self.solver, {}
        if warm and self.warm_solver is not None:
            solver, duals = self.warm_solver, {"lam_x0": warm_start.raw["lam_x"], "lam_g0": warm_start.raw["lam_g"]}
        t0 = clock()
        self.deadline.clock = clock
        self.deadline.deadline = t0 + wall_limit_s if wall_limit_s is not None else float("inf")
        iteration_limit = max_iterations if max_iterations is not None else float("inf")
        self.deadline.iteration_limit, self.deadline.calls = iteration_limit, 0
        try:
            sol = self._call(solver, x_init, params, lbx, ubx, duals)
        finally:
            self.deadline.deadline = self.deadline.iteration_limit = float("inf")
            self.deadline.clock = time.perf_counter
        at_iteration_limit = self.deadline.calls > iteration_limit
        elapsed = clock() - t0
        stats = solver.stats()
        status = str(stats.get("return_status", "unknown"))
        if self.form.solver == "fatrop":  # fatrop's status is a number, 0 when it converged
            status = "Solve_Succeeded" if stats.get("success", False) else f"fatrop_return_flag_{status}"
        converged = bool(stats.get("success", False)) and status in CONVERGED_STATUSES
        raw = {"x": sol["x"], "p": params, "lam_g": sol["lam_g"], "lam_x": sol["lam_x"]}
        result = SolveResult(plan=None, converged=converged, solver_status=status,
                             iterations=int(stats.get("iter_count", -1)), cost=float(sol["f"]),
                             solve_time_s=elapsed, raw=raw,
                             stopped_at_deadline=status == STOPPED_STATUS and not at_iteration_limit)
        if converged:
            result.plan = self.extract_plan(raw["x"], problem, float(sol["f"]))
        elif at_iteration_limit:
            result.message = f"stopped at the iteration limit ({max_iterations})"
        elif result.stopped_at_deadline:
            result.message = f"stopped at the deadline ({wall_limit_s:.3f} s) after {result.iterations} iterations"
        else:
            result.message = f"{self.form.solver} returned {status}"
        return result

    def _call(self, solver, x_init, params, lbx, ubx, duals: dict) -> dict:
        """One solver call on vectors in the builder's order; the solution in the builder's order."""
        if self.stages is None:
            sol = solver(x0=x_init, p=params, lbx=lbx, ubx=ubx, lbg=self.lbg, ubg=self.ubg, **duals)
            return {k: np.array(sol[k]).ravel() for k in ("x", "lam_x", "lam_g")} | {"f": float(sol["f"])}
        st, (lbg, ubg) = self.stages, self._stage_lbg_ubg
        sol = solver(x0=st.to_stage_order(x_init), p=params, lbx=st.to_stage_order(lbx), ubx=st.to_stage_order(ubx),
                     lbg=lbg, ubg=ubg)
        return {"x": st.from_stage_order(np.array(sol["x"])), "lam_x": st.from_stage_order(np.array(sol["lam_x"])),
                "lam_g": st.multipliers_from_stage_order(np.array(sol["lam_g"])), "f": float(sol["f"])}

    def extract_plan(self, xv: np.ndarray, problem: CycleProblem, cost: float) -> Plan:
        return extract.extract_plan(self, xv, problem, cost)
