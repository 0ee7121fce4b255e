"""Controller tick time in one process (``./lgrhp bench controller``): the whole-body QP of one
tick, per contact mode: the compiled C++ tick (``controller.tick: native``, one time), and the
Python tick per QP function (compiled C, interpreted SX), split into its parts.

The states are Talos's posture with joint noise and random velocities; the references stand
with both feet or swing one (the tick's work does not depend on where a walk is). Per case, after
``--warmup`` ticks, ``--ticks`` ticks of ``update_state`` + ``compute`` are timed, each part with
``time.perf_counter``: Pinocchio's terms (``update_state``), the QP function (assembly), the
ProxSuite solve, and the rest of ``compute`` (inputs, output). The machine's speed is given by a
pure-Python loop (10^7 additions), so that tables from different days can be compared.
Results: ``benchmarks/controller.{md,json}``. The tick in the running graph (with the middleware):
``./lgrhp bench closed-loop``, or the controller's log line at the end of an episode.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from lgrhp_offline.paths import BENCHMARK_DIR
from lgrhp_offline.results import write_table


def python_loop_s() -> float:
    """Seconds of 10^7 pure-Python additions (best of 3): this machine's speed for Python code."""
    best = np.inf
    for _ in range(3):
        t0, total = time.perf_counter(), 0
        for i in range(10_000_000):
            total += i
        best = min(best, time.perf_counter() - t0)
    return float(best)


def case_inputs(wbc, stance: tuple, seed: int = 0) -> tuple:
    """(q, v, reference) of a case: the posture with joint noise and random velocities, the feet
    of ``stance`` standing, the other swinging 5 cm above its place."""
    import dataclasses

    from lgrhp_controller.reference import standing_reference
    from lgrhp_core import LEFT, RIGHT

    rng = np.random.default_rng(seed)
    q = wbc.talos.q_reference.copy()
    q[7:] += rng.normal(0, 0.02, wbc.na)
    v = rng.normal(0, 0.05, wbc.nv)
    soles, com = wbc.update_state(q, v)
    ref = standing_reference(com, soles, wbc.weight_n)
    feet = dict(ref.feet)
    for foot in (LEFT, RIGHT):
        if foot not in stance:
            feet[foot] = dataclasses.replace(feet[foot], in_contact=False, pos_w=feet[foot].pos_w + [0.02, 0.0, 0.05])
    return q, v, dataclasses.replace(ref, feet=feet)


def _stance_name(stance: tuple) -> str:
    return "both feet" if len(stance) == 2 else f"{('left', 'right')[stance[0]]} foot"


def time_native_case(wbc, stance: tuple, ticks: int, warmup: int, seed: int = 0) -> dict:
    """The compiled tick (``controller.tick: native``; ``wbc`` prepared with it): update_state +
    compute as one time (its parts run in C++, not timed one by one)."""
    q, v, ref = case_inputs(wbc, stance, seed)
    times = []
    for i in range(warmup + ticks):
        t0 = time.perf_counter()
        wbc.update_state(q, v)
        wbc.compute(q, v, ref, state_updated=True)
        if i >= warmup:
            times.append(time.perf_counter() - t0)
    ms = 1e3 * np.array(times)
    nan = float("nan")
    return {"stance": _stance_name(stance), "qp_function": "compiled, C++ tick", "ticks": ticks,
            "median_ms": float(np.median(ms)), "p99_ms": float(np.percentile(ms, 99)), "pinocchio_ms": nan,
            "assembly_ms": nan, "solve_ms": nan, "rest_ms": nan, "qp_variables": wbc.nv_qp + 12 * len(stance)}


def time_case(wbc, stance: tuple, mode: str, ticks: int, warmup: int, seed: int = 0) -> dict:
    """The Python tick with the QP function ``mode``, each part timed."""
    wbc._qp_functions.clear()
    wbc._qps.clear()
    wbc.qp_function_mode = mode
    q, v, ref = case_inputs(wbc, stance, seed)
    parts = {"assembly": 0.0, "solve": 0.0}
    function = wbc._qp_function(stance)  # built before the timing
    assert function.mode == mode, f"the {mode} QP function is not available (it runs {function.mode})"
    solve = wbc._solve

    def timed(part, f):
        def wrapper(*a):
            t0 = time.perf_counter()
            out = f(*a)
            parts[part] += time.perf_counter() - t0
            return out
        return wrapper

    wbc._qp_functions[stance] = _Timed(function, timed("assembly", function.__call__))
    wbc._solve = timed("solve", solve)
    rows = []
    try:
        for i in range(warmup + ticks):
            parts["assembly"] = parts["solve"] = 0.0
            t0 = time.perf_counter()
            wbc.update_state(q, v)
            t1 = time.perf_counter()
            wbc.compute(q, v, ref, state_updated=True)
            t2 = time.perf_counter()
            if i >= warmup:
                rows.append((t2 - t0, t1 - t0, parts["assembly"], parts["solve"]))
    finally:
        wbc._solve = solve
        wbc._qp_functions.clear()
    ms = 1e3 * np.array(rows)
    tick, kinematics, assembly, solve_ms = ms.T
    return {"stance": _stance_name(stance), "qp_function": mode, "ticks": ticks, "median_ms": float(np.median(tick)),
            "p99_ms": float(np.percentile(tick, 99)), "pinocchio_ms": float(np.median(kinematics)),
            "assembly_ms": float(np.median(assembly)), "solve_ms": float(np.median(solve_ms)),
            "rest_ms": float(np.median(tick - kinematics - assembly - solve_ms)),
            "qp_variables": wbc.nv_qp + 12 * len(stance)}


class _Timed:
    """A QP function whose call is timed (its inputs and outputs are the function's own)."""

    def __init__(self, function, call) -> None:
        self.inputs, self.outputs, self.mode, self.stance = function.inputs, function.outputs, function.mode, function.stance
        self._call = call

    def __call__(self):
        return self._call()


def main(argv: list[str] | None = None) -> int:
    from lgrhp_controller.qp_function import CONTACT_MODES
    from lgrhp_controller.tsid import WholeBodyController

    parser = argparse.ArgumentParser(prog="./lgrhp bench controller", description=__doc__.split("\n\n")[0])
    parser.add_argument("--ticks", type=int, default=3000)
    parser.add_argument("--warmup", type=int, default=200)
    parser.add_argument("--modes", nargs="+", default=["compiled", "interpreted"], choices=["compiled", "interpreted"])
    parser.add_argument("--out", type=Path, default=BENCHMARK_DIR)
    args = parser.parse_args(argv)
    loop_s = python_loop_s()
    native = WholeBodyController()
    native.prepare()
    if native._native is None:
        raise SystemExit("the compiled tick is not available (./lgrhp setup builds it)")
    rows = [time_native_case(native, stance, args.ticks, args.warmup) for stance in CONTACT_MODES[:2]]
    wbc = WholeBodyController()  # the Python tick
    rows += [time_case(wbc, stance, mode, args.ticks, args.warmup) for mode in args.modes for stance in CONTACT_MODES[:2]]
    lines = ["# Controller tick in one process (update_state + compute)", "",
             f"Machine: 10^7 pure-Python additions in {loop_s:.2f} s (best of 3).", "",
             "| stance | QP function | QP variables | ticks | median | p99 | Pinocchio terms | QP assembly | solve | rest |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    part = lambda value: "-" if value != value else f"{value:.3f} ms"  # noqa: E731 - NaN: not timed apart
    lines += [f"| {r['stance']} | {r['qp_function']} | {r['qp_variables']} | {r['ticks']} | {r['median_ms']:.3f} ms | "
              f"{r['p99_ms']:.3f} ms | {part(r['pinocchio_ms'])} | {part(r['assembly_ms'])} | {part(r['solve_ms'])} | "
              f"{part(r['rest_ms'])} |" for r in rows]
    table = "\n".join(lines)
    command = "./lgrhp bench controller " + " ".join(argv or [])
    write_table("controller", table, command, args.out, {"python_loop_s": loop_s, "rows": rows})
    return 0
