"""A deadline (and an iteration limit) inside the solver: Ipopt asks CasADi's
``iteration_callback`` after every iteration, and a non-zero answer stops it
(``User_Requested_Stop``). Ipopt's own ``max_wall_time`` and ``max_iter`` are fixed when the solver
is built, while a cycle's deadline changes every cycle and a next-step check
(:mod:`lgrhp_planner.lookahead`) wants fewer iterations than a cycle's own solve.

The deadline is read on one of :data:`CLOCKS`: the wall clock (offline, and the graph in
realtime mode), or the CPU time of the thread that solves (the synchronized graph: the planner
is charged its own compute, as on a core of its own, not the time the simulator and the
controller of the same machine took from it)."""
from __future__ import annotations

import time

import casadi as ca

STOPPED_STATUS = "User_Requested_Stop"

#: the clocks a solve's time limit and compute time can be read on [s]
CLOCKS = {"wall": time.perf_counter, "thread_cpu": time.thread_time}


class DeadlineCallback(ca.Callback):
    """Stops the solve once :attr:`clock` (one of :data:`CLOCKS`) passes :attr:`deadline` (inf: never), or after
    :attr:`iteration_limit` iterations (:attr:`calls` counts this solve's; the callback is called
    at iteration 0 too).

    ``nx``, ``ng``: the NLP's numbers of variables and constraints (kept for reference; the
    callback reads none of the iterate).
    """

    def __init__(self, nx: int, ng: int) -> None:
        ca.Callback.__init__(self)
        self.nx, self.ng = nx, ng
        self.deadline = float("inf")
        self.clock = time.perf_counter
        self.iteration_limit = float("inf")
        self.calls = 0
        self.construct("deadline", {})

    def get_n_in(self) -> int:
        return ca.nlpsol_n_out()

    def get_n_out(self) -> int:
        return 1

    def get_name_in(self, i: int) -> str:
        return ca.nlpsol_out(i)

    def get_name_out(self, i: int) -> str:
        return "stop"

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        # the deadline needs none of the iterate: empty inputs spare CasADi copying x, g and the
        # multipliers into Python matrices at every iteration (LG-RHP: 0.41 -> 0.14 ms per call)
        return ca.Sparsity(0, 0)

    def eval(self, arg):
        self.calls += 1
        return [1 if self.clock() > self.deadline or self.calls > self.iteration_limit else 0]
