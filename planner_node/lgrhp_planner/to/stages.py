"""The TO in stage order, for a solver that exploits the optimal-control structure (fatrop).

The builder's NLP couples every knot through two variable sets: the phase durations T (every
interval's time step) and the footholds p (every corner position of a landed foot). A
structure-exploiting solver wants instead, for stages k = 0 .. N (N = the number of intervals):

    state  s_k = [x_k (9), T_k (3S), p_k (3S)],   control u_k = the corner forces of interval k,
    gap-closing rows  s_{k+1} - F_k(s_k, u_k) = 0,   path rows that read s_k and u_k only,

and a Lagrangian Hessian that is block-diagonal by stage. This module derives that NLP from
the builder's, without touching a constraint family: every stage gets its own copy of T and p
(stage 0's copy is the original symbol) tied to the next stage's by T_{k+1} - T_k = 0 and
p_{k+1} - p_k = 0; each constraint row and cost term is assigned to the one stage whose states
and controls it reads and has T and p replaced by that stage's copies. A row or term that reads
two stages cannot be put in stage order, and building fails with its family's name.

Vectors map between the two orders with :meth:`StageOrderedNlp.to_stage_order` (variables,
bounds, guesses) and :meth:`StageOrderedNlp.from_stage_order` (solutions: each original
variable from its first copy).
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from lgrhp_planner.to.nlp import NlpBuilder
from lgrhp_planner.to.schedule import Schedule

#: the constraint family whose rows are x_{k+1} - F(x_k, u_k) (one 9-row block per interval)
DYNAMICS_FAMILY = "dynamics"
#: variable sets shared by every knot, copied into every stage's state
GLOBAL_SETS = ("T", "p")


@dataclass
class StageOrderedNlp:
    """The NLP {"x", "p", "g", "f"} in stage order and how it maps to the builder's.

    ``x_src[i]``: the builder's variable behind stage-ordered variable i (copies repeat it);
    ``x_first[j]``: the first stage-ordered copy of the builder's variable j;
    ``g_src[r]``: the builder's row behind stage-ordered row r, -1 for a copy row (bounds 0);
    ``nx``, ``nu``, ``ng``: per stage (length N + 1), fatrop's ``structure_detection: manual``.
    """

    nlp: dict
    x_src: np.ndarray
    x_first: np.ndarray
    g_src: np.ndarray
    nx: list
    nu: list
    ng: list

    @property
    def horizon(self) -> int:
        return len(self.nx) - 1

    def to_stage_order(self, v: np.ndarray) -> np.ndarray:
        """A vector over the builder's variables (bounds, a guess) in stage order."""
        return np.asarray(v, dtype=float)[self.x_src]

    def from_stage_order(self, v: np.ndarray) -> np.ndarray:
        """A stage-ordered solution over the builder's variables."""
        return np.asarray(v, dtype=float).ravel()[self.x_first]

    def constraint_bounds(self, lbg: np.ndarray, ubg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The builder's row bounds in stage order (copy rows: equalities)."""
        lo, hi = np.zeros(len(self.g_src)), np.zeros(len(self.g_src))
        rows = self.g_src >= 0
        lo[rows], hi[rows] = np.asarray(lbg)[self.g_src[rows]], np.asarray(ubg)[self.g_src[rows]]
        return lo, hi

    def multipliers_from_stage_order(self, lam_g: np.ndarray) -> np.ndarray:
        """Row multipliers over the builder's rows (copy rows dropped)."""
        lam_g = np.asarray(lam_g, dtype=float).ravel()
        out = np.zeros(int(self.g_src.max()) + 1)
        rows = self.g_src >= 0
        out[self.g_src[rows]] = lam_g[rows]
        return out


def _variable_stages(b: NlpBuilder, sch: Schedule) -> tuple[np.ndarray, np.ndarray]:
    """Per builder variable: its stage (-1 for T and p) and whether it is a control."""
    stage = np.full(b.num_variables, -1, dtype=int)
    control = np.zeros(b.num_variables, dtype=bool)
    blk = b.variables["x"]
    stage[blk.slice] = np.repeat(np.arange(sch.num_knots), 9)
    for name, blk in b.variables.items():
        if name.startswith("f_q"):
            q = int(name[3:].split("_j")[0])
            stage[blk.slice] = q * sch.knots_per_phase + np.repeat(np.arange(sch.knots_per_phase), 12)
            control[blk.slice] = True
    unassigned = [n for n, blk in b.variables.items() if n not in GLOBAL_SETS and (stage[blk.slice] < 0).any()]
    if unassigned:
        raise ValueError(f"variable sets without a stage: {unassigned}")
    return stage, control


def _row_stage(cols: np.ndarray, var_stage: np.ndarray, what: str) -> int:
    stages = {int(s) for s in var_stage[cols] if s >= 0}
    if len(stages) > 1:
        raise ValueError(f"{what} reads the states or controls of stages {sorted(stages)}: not stage-ordered")
    return stages.pop() if stages else 0


def stage_ordered(b: NlpBuilder, sch: Schedule) -> StageOrderedNlp:
    """The builder's NLP in stage order (see the module docstring)."""
    x, p, g, _ = b.vectors()
    var_stage, is_control = _variable_stages(b, sch)
    n_stages = sch.num_knots
    glob = np.concatenate([np.arange(b.num_variables)[b.variables[n].slice] for n in GLOBAL_SETS])
    glob_sym = ca.vertcat(*[x[int(i)] for i in glob])
    copies = [glob_sym] + [ca.SX.sym(f"global_k{k}", len(glob)) for k in range(1, n_stages)]

    # the stage-ordered decision vector: [x_k, T_k, p_k, u_k] per stage
    x_src, x_parts, nx, nu = [], [], [], []
    for k in range(n_stages):
        states = np.flatnonzero((var_stage == k) & ~is_control)
        controls = np.flatnonzero((var_stage == k) & is_control)
        x_src += [states, glob, controls]
        x_parts += [x[states.tolist()], copies[k], x[controls.tolist()]]
        nx.append(len(states) + len(glob))
        nu.append(len(controls))
    x_src = np.concatenate(x_src).astype(int)
    _, x_first = np.unique(x_src, return_index=True)  # every builder variable's first copy

    # rows: which stage, and the gap-closing ones
    jac_t = ca.jacobian_sparsity(g, x).T  # column r: the variables row r reads
    colind, col = np.array(jac_t.colind()), np.array(jac_t.row())
    family_of_row = np.empty(g.numel(), dtype=object)
    for family in b.constraints:
        family_of_row[b.family_rows(family)] = family
    gap_rows = {k: [] for k in range(n_stages - 1)}
    path_rows = {k: [] for k in range(n_stages)}
    for r in range(g.numel()):
        cols = col[colind[r]:colind[r + 1]]
        if family_of_row[r] == DYNAMICS_FAMILY:  # x_{k+1} - F(x_k, u_k): stage k
            stages = var_stage[cols]
            gap_rows[int(stages[stages >= 0].min())].append(r)
        else:
            path_rows[_row_stage(cols, var_stage, f"a row of {family_of_row[r]!r}")].append(r)

    g_parts, g_src = [], []
    for k in range(n_stages):
        if k < n_stages - 1:
            rows = gap_rows[k]
            if len(rows) != nx[k + 1] - len(glob):
                raise ValueError(f"stage {k}: {len(rows)} gap-closing rows for {nx[k + 1] - len(glob)} states")
            g_parts.append(ca.substitute(g[rows], glob_sym, copies[k]))
            g_parts.append(copies[k + 1] - copies[k])
            g_src += rows + [-1] * len(glob)
        rows = path_rows[k]
        g_parts.append(ca.substitute(g[rows], glob_sym, copies[k]) if rows else ca.SX(0, 1))
        g_src += rows
    ng = [len(path_rows[k]) for k in range(n_stages)]

    f = 0
    for name, terms in b.cost_terms.items():
        for term in terms:
            cols = np.array(ca.jacobian_sparsity(term, x).get_col(), dtype=int)
            k = _row_stage(cols, var_stage, f"a term of the cost {name!r}")
            f += ca.substitute(term, glob_sym, copies[k])
    nlp = {"x": ca.vertcat(*x_parts), "p": p, "g": ca.vertcat(*g_parts), "f": f}
    return StageOrderedNlp(nlp, x_src, x_first, np.array(g_src, dtype=int), nx, nu, ng)
