"""Formulations: the pieces put together for a horizon and a terminal cost, compiled once
into a CasADi solver; each cycle only sets parameters, bounds and the initial guess."""
from __future__ import annotations

import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from lgrhp_core import LEFT, RIGHT
from lgrhp_core.config import load_config
from lgrhp_core.cycle import phase_duration_bounds
from lgrhp_core.frames import ContactFrame
from lgrhp_core.talos import load_talos
from lgrhp_core.terrain import ContactSurface
from lgrhp_planner.kinematics import load_polytope
from lgrhp_planner.to import constraints as con
from lgrhp_planner.to import costs, variables
from lgrhp_planner.to.deadline import STOPPED_STATUS, DeadlineCallback
from lgrhp_planner.to.nlp import NlpBuilder
from lgrhp_planner.to.problem import CycleProblem
from lgrhp_planner.to.schedule import Schedule
from lgrhp_core.plan import Plan

CONVERGED_STATUSES = {"Solve_Succeeded", "Solved_To_Acceptable_Level"}


@dataclass(frozen=True)
class Formulation:
    """``num_steps`` planned steps; ``terminal`` 'goal' (baseline) or 'local_objective' (LG-RHP)."""

    num_steps: int
    terminal: str
    solver: str = "ipopt"
    linear_solver: str = "mumps"

    @property
    def name(self) -> str:
        return "lgrhp" if self.terminal == "local_objective" else f"baseline_ph{self.num_steps - 1}"

    def build(self) -> "CompiledTO":
        return CompiledTO(self)

    def built(self) -> "CompiledTO":
        """This formulation built once per process (pool workers solve many terrains with it)."""
        if self not in _BUILT:
            _BUILT[self] = self.build()
        return _BUILT[self]


_BUILT: dict = {}


def baseline(prediction_steps: int, **kw) -> Formulation:
    """The executed step plus ``prediction_steps`` steps of prediction horizon, goal terminal cost."""
    return Formulation(1 + prediction_steps, "goal", **kw)


def lgrhp(**kw) -> Formulation:
    """One step, terminal cost toward the oracle's local objective."""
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


def surface_frame(surface: ContactSurface) -> np.ndarray:
    return ContactFrame.on_surface(surface, surface.centre_w).rotation_w


class CompiledTO:
    """The NLP of a formulation, built and compiled once."""

    def __init__(self, form: Formulation) -> None:
        cfg = load_config()
        pc = cfg["planner"]
        talos = load_talos()
        self.form = form
        self.mass_kg = talos.mass_kg
        self.corners_sole = talos.foot.corners_sole.copy()
        self.corners_sole[:, 2] = 0.0  # corners on the surface; the sole centre is the foothold
        self.gravity = np.array(cfg["contact"]["gravity_mps2"], dtype=float)
        self.mu = float(cfg["contact"]["friction_coefficient"])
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
        con.foothold_on_surface(b, sch, p, rotations, offsets, edges_a, edges_b, self.corners_sole,
                                float(pc["foot_edge_margin_m"]))
        reach = pc["step_reach_m"]
        con.step_reachability(b, sch, foot_pos, rotations, mirror,
                              np.array([reach["x"][0], reach["y"][0], reach["z"][0]]),
                              np.array([reach["x"][1], reach["y"][1], reach["z"][1]]))
        con.com_kinematics(b, sch, x, foot_pos, rotations, mirror, self.poly.A, self.poly.b)
        costs.running_cost(b, sch, x, T, acc)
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
        self.solver = self._make_solver(xv, pv, gv, fv)

    def _make_solver(self, xv, pv, gv, fv):
        nlp = {"x": xv, "p": pv, "g": gv, "f": fv}
        ic = self.cfg["ipopt"]
        self.deadline = DeadlineCallback(xv.numel(), gv.numel())
        if self.form.solver == "ipopt":
            opts = {
                "print_time": False,
                "iteration_callback": self.deadline,
                "ipopt": {
                    "print_level": 0, "sb": "yes",
                    "linear_solver": self.form.linear_solver,
                    "tol": float(ic["tol"]),
                    "max_iter": int(ic["lgrhp_max_iter"] if self.form.terminal == "local_objective" else ic["max_iter"]),
                    "max_wall_time": float(ic["wall_time_cap_s"]),
                    "mu_strategy": "adaptive",
                    **({"mumps_pivot_order": int(ic["mumps_pivot_order"])} if self.form.linear_solver == "mumps" else {}),
                },
            }
            return ca.nlpsol(f"to_{self.form.name}", "ipopt", nlp, opts)
        raise ValueError(f"unknown solver {self.form.solver!r}")

    @property
    def num_variables(self) -> int:
        return self.builder.num_variables

    @property
    def num_constraints(self) -> int:
        return self.builder.num_constraints

    # --- per cycle ---------------------------------------------------------------------
    def duration_bounds(self, problem: CycleProblem, eps: float | None = None) -> np.ndarray:
        """(3S, 2) [lo, hi] per phase: the TO's bounds, for LG-RHP intersected with
        (1 - eps) T* .. (1 + eps) T* on the executed step."""
        base = phase_duration_bounds(self.sch.num_steps)
        if problem.objective is not None and eps is not None:
            t = np.clip(np.asarray(problem.objective.phase_durations_s, dtype=float), base[:3, 0], base[:3, 1])
            lo = np.maximum(base[:3, 0], (1 - eps) * t)
            hi = np.minimum(base[:3, 1], (1 + eps) * t)
            if np.any(lo > hi):
                raise ValueError(f"local objective durations {np.round(t, 3)} leave no feasible box with eps={eps}")
            base[:3] = np.column_stack([lo, hi])
        return base

    def _foot_of_foothold(self, problem: CycleProblem, j: int) -> int:
        other = RIGHT if problem.swing_foot == LEFT else LEFT
        return problem.swing_foot if j % 2 == 0 else other

    def _surfaces(self, problem: CycleProblem) -> dict[int, ContactSurface]:
        other = RIGHT if problem.swing_foot == LEFT else LEFT
        out = {0: problem.foot_surfaces[problem.swing_foot], 1: problem.foot_surfaces[other]}
        for s, surf in enumerate(problem.step_surfaces):
            out[self.sch.landing_foothold(s)] = surf
        return out

    def parameters(self, problem: CycleProblem) -> np.ndarray:
        sch = self.sch
        if len(problem.step_surfaces) != sch.num_steps:
            raise ValueError(f"{self.form.name} plans {sch.num_steps} steps, got {len(problem.step_surfaces)} surfaces")
        other = RIGHT if problem.swing_foot == LEFT else LEFT
        surfaces = self._surfaces(problem)
        values = {
            "x0": np.asarray(problem.x0, dtype=float),
            "p_start": np.column_stack([problem.foot_pos_w[problem.swing_foot], problem.foot_pos_w[other]]).ravel(order="F"),
            "rotations": np.column_stack([surface_frame(surfaces[j]).ravel(order="F") for j in range(sch.num_footholds)]).ravel(order="F"),
            "mirror": np.array([1.0 if self._foot_of_foothold(problem, j) == LEFT else -1.0 for j in range(sch.num_footholds)]),
            "offsets": np.array([surfaces[sch.landing_foothold(s)].offset_m for s in range(sch.num_steps)]),
        }
        ea, eb = [], []
        for s in range(sch.num_steps):
            a, bb = surfaces[sch.landing_foothold(s)].edge_halfspaces()
            ea.append(a.ravel(order="F"))
            eb.append(bb)
        values["edge_a"] = np.column_stack(ea).ravel(order="F")
        values["edge_b"] = np.column_stack(eb).ravel(order="F")
        if self.form.terminal == "goal":
            values["goal"] = np.asarray(problem.goal_state, dtype=float)
        else:
            if problem.objective is None:
                raise ValueError("LG-RHP needs a local objective")
            values["target_state"] = np.asarray(problem.objective.target_state, dtype=float)
            values["target_contact"] = np.asarray(problem.objective.contact_pos_w, dtype=float)
        out = np.zeros(self.builder.num_parameters)
        for name, block in self.builder.parameters.items():
            out[block.slice] = values[name]
        return out

    def nominal_guess(self, problem: CycleProblem, duration_bounds: np.ndarray) -> np.ndarray:
        """CoM over the feet at nominal height, nominal durations, forces m g split over the
        corners in contact (the authors' random cold start fails under Ipopt)."""
        sch, b = self.sch, self.builder
        guess = np.zeros(b.num_variables)
        nominal = np.array(self.cfg["nominal_phase_durations_s"] * sch.num_steps, dtype=float)
        T = np.clip(nominal, duration_bounds[:, 0], duration_bounds[:, 1])
        surfaces = self._surfaces(problem)
        other = RIGHT if problem.swing_foot == LEFT else LEFT
        pos = {0: np.asarray(problem.foot_pos_w[problem.swing_foot]), 1: np.asarray(problem.foot_pos_w[other])}
        for s in range(sch.num_steps):
            j = sch.landing_foothold(s)
            surf = surfaces[j]
            side = 1.0 if self._foot_of_foothold(problem, j) == LEFT else -1.0
            if problem.objective is not None and s == 0:
                target = np.asarray(problem.objective.contact_pos_w)
            else:
                # mid-patch along x, a stance width (0.2 m) beside the other foot
                target = np.array([surf.centre_w[0], pos[j - 1][1] + side * 0.2, 0.0])
            a1, a2 = surf.coords_from_point(target)
            pos[j] = surf.point_from_coords(np.clip(a1, 0.2, 0.8), np.clip(a2, 0.1, 0.9))
        height = float(np.asarray(problem.x0)[2] - 0.5 * (pos[0][2] + pos[1][2]))
        # CoM way-points: start, then over the mid-feet at the end of each step
        t_knots = np.concatenate([[0.0], np.cumsum(np.repeat(T / sch.knots_per_phase, sch.knots_per_phase))])
        t_way = np.concatenate([[0.0], np.cumsum(T.reshape(-1, 3).sum(axis=1))])
        way = [np.asarray(problem.x0)[:3]]
        for s in range(sch.num_steps):
            mid = 0.5 * (pos[s + 1] + pos[s + 2])
            way.append(mid + np.array([0, 0, height]))
        way = np.array(way)
        if problem.objective is not None:
            way[-1] = np.asarray(problem.objective.target_state)[:3]
        c = np.column_stack([np.interp(t_knots, t_way, way[:, i]) for i in range(3)])
        cd = np.gradient(c, t_knots, axis=0)
        xs = np.column_stack([c, cd, np.zeros((sch.num_knots, 3))])
        guess[b.variables["x"].slice] = xs.ravel()  # (9, K) column-major == (K, 9) row-major
        guess[b.variables["T"].slice] = T
        guess[b.variables["p"].slice] = np.column_stack([pos[sch.landing_foothold(s)] for s in range(sch.num_steps)]).ravel(order="F")
        for (q, j) in self.forces_keys:
            n_feet = len(sch.contacts(q))
            f = np.zeros((12, sch.knots_per_phase))
            f[2::3, :] = self.mass_kg * -self.gravity[2] / (4 * n_feet)
            guess[b.variables[f"f_q{q}_j{j}"].slice] = f.ravel(order="F")
        return guess

    def shifted_guess(self, previous: "SolveResult", problem: CycleProblem) -> np.ndarray:
        """A previous solution of the same formulation (same swing foot), translated so that
        its start CoM is this cycle's start CoM."""
        b = self.builder
        guess = previous.raw["x"].copy()
        prev_x0 = previous.raw["p"][b.parameters["x0"].slice]
        delta = np.asarray(problem.x0)[:3] - prev_x0[:3]
        xs = guess[b.variables["x"].slice].reshape(-1, 9)
        xs[:, :3] += delta
        guess[b.variables["x"].slice] = xs.ravel()
        ps = guess[b.variables["p"].slice].reshape(-1, 3)
        ps += delta
        guess[b.variables["p"].slice] = ps.ravel()
        return guess

    def solve(self, problem: CycleProblem, eps: float | None = None, warm_start: SolveResult | None = None,
              surface_ids: dict | None = None, wall_limit_s: float | None = None) -> SolveResult:
        """Solve one cycle. ``wall_limit_s``: stop after this much wall time (the time left to the
        cycle's deadline); a solve stopped there is not converged and has ``stopped_at_deadline``."""
        problem.validate()
        bounds = self.duration_bounds(problem, eps)
        params = self.parameters(problem)
        lbx, ubx = self.lbx.copy(), self.ubx.copy()
        sl = self.builder.variables["T"].slice
        lbx[sl], ubx[sl] = bounds[:, 0], bounds[:, 1]
        if warm_start is not None and warm_start.raw is not None and warm_start.converged:
            x_init = self.shifted_guess(warm_start, problem)
        else:
            x_init = self.nominal_guess(problem, bounds)
        x_init = np.clip(x_init, lbx, ubx)
        t0 = time.perf_counter()
        self.deadline.deadline = t0 + wall_limit_s if wall_limit_s is not None else float("inf")
        try:
            sol = self.solver(x0=x_init, p=params, lbx=lbx, ubx=ubx, lbg=self.lbg, ubg=self.ubg)
        finally:
            self.deadline.deadline = float("inf")
        elapsed = time.perf_counter() - t0
        stats = self.solver.stats()
        status = str(stats.get("return_status", "unknown"))
        converged = bool(stats.get("success", False)) and status in CONVERGED_STATUSES
        raw = {"x": np.array(sol["x"]).ravel(), "p": params, "lam_g": np.array(sol["lam_g"]).ravel(),
               "lam_x": np.array(sol["lam_x"]).ravel()}
        result = SolveResult(plan=None, converged=converged, solver_status=status,
                             iterations=int(stats.get("iter_count", -1)), cost=float(sol["f"]),
                             solve_time_s=elapsed, raw=raw, stopped_at_deadline=status == STOPPED_STATUS)
        if converged:
            result.plan = self.extract_plan(raw["x"], problem, float(sol["f"]))
        elif result.stopped_at_deadline:
            result.message = f"stopped at the deadline ({wall_limit_s:.3f} s) after {result.iterations} iterations"
        else:
            result.message = f"{self.form.solver} returned {status}"
        return result

    def extract_plan(self, xv: np.ndarray, problem: CycleProblem, cost: float) -> Plan:
        sch, b = self.sch, self.builder
        xs = xv[b.variables["x"].slice].reshape(-1, 9)
        T = xv[b.variables["T"].slice]
        ps = xv[b.variables["p"].slice].reshape(-1, 3)
        other = RIGHT if problem.swing_foot == LEFT else LEFT
        surfaces = self._surfaces(problem)
        pos = {0: np.asarray(problem.foot_pos_w[problem.swing_foot], dtype=float),
               1: np.asarray(problem.foot_pos_w[other], dtype=float)}
        for s in range(sch.num_steps):
            pos[sch.landing_foothold(s)] = ps[s]
        corners = {j: pos[j] + (surface_frame(surfaces[j]) @ self.corners_sole.T).T for j in pos}
        K = sch.num_knots
        cpos = np.zeros((K, 8, 3))
        cforce = np.zeros((K, 8, 3))
        csurf = -np.ones((K, 2), dtype=int)
        # where each foot is at each interval: the last foothold of that foot that has landed
        for k in range(sch.num_intervals + 1):
            q = min(sch.phase_of_interval(k), sch.num_phases - 1)
            i = k - q * sch.knots_per_phase if k < sch.num_intervals else sch.knots_per_phase - 1
            step, kind = divmod(q, 3)
            for foot in (LEFT, RIGHT):
                parity = 0 if foot == problem.swing_foot else 1
                # latest foothold of this foot already placed at phase q
                placed = [j for j in range(sch.num_footholds) if j % 2 == parity and (j < 2 or (j - 2) < step or ((j - 2) == step and kind == 2))]
                j = max(placed)
                slot = slice(0, 4) if foot == LEFT else slice(4, 8)
                cpos[k, slot] = corners[j]
                if j in sch.contacts(q):
                    csurf[k, 0 if foot == LEFT else 1] = surfaces[j].surface_id
                    f12 = xv[b.variables[f"f_q{q}_j{j}"].slice].reshape(sch.knots_per_phase, 12)[i]
                    cforce[k, slot] = f12.reshape(4, 3)
        times = np.concatenate([[0.0], np.cumsum(np.repeat(T / sch.knots_per_phase, sch.knots_per_phase))])
        order = [0, 1] + [sch.landing_foothold(s) for s in range(sch.num_steps)]
        feet = [self._foot_of_foothold(problem, j) for j in order]
        return Plan(
            knot_times_s=times, com_pos_w=xs[:, 0:3].copy(), com_vel_w=xs[:, 3:6].copy(), ang_mom_w=xs[:, 6:9].copy(),
            contact_pos_w=cpos, contact_force_w=cforce, contact_surface_ids=csurf, phase_durations_s=T.copy(),
            foot_pos_w=np.array([pos[j] for j in order]), foot_ids=np.array(feet),
            foot_surface_ids=np.array([surfaces[j].surface_id for j in order]),
            knots_per_phase=sch.knots_per_phase, mass_kg=self.mass_kg, swing_foot=problem.swing_foot, cost=cost,
        )
