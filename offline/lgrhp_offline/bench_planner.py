"""The planner benchmark (``./lgrhp bench planner``): not a test, it prints tables.

1. Methods side by side. On seeded CS1 and CS2 terrains the 3-step-PH baseline is rolled out
   offline (the ground truth). At every cycle's ground-truth start state, each method plans
   that cycle with its own warm start (its solution of two cycles before): the baseline with
   1-, 2- and 3-step PH, and LG-RHP fed the perfect local objective taken from the 3-step
   baseline's own solution of that cycle. Solve time is compared with the cycle's budget (the
   ground truth's previous executed step).
2. Solvers. The LG-RHP TO of the first CS1 cycles solved by each candidate CasADi solver, each
   in a child process with a time cap.

Results are appended per terrain to ``benchmarks/planner_bench.jsonl`` (so a run
resumes where it stopped), then summarised in ``planner_bench.md`` and ``planner_bench.png``.
"""
from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import time
from pathlib import Path

import numpy as np

from lgrhp_core.config import patch_prefix
from lgrhp_offline.paths import BENCHMARK_DIR as OUT_DIR
from lgrhp_offline.results import publish

METHODS = ["baseline_ph1", "baseline_ph2", "baseline_ph3", "lgrhp_perfect"]


def _terrain_list(cs1: int, cs2: int, seed0: int, cs2_family: str = "CS2-any"):
    return [("CS1", seed0 + i) for i in range(cs1)] + [(cs2_family, seed0 + i) for i in range(cs2)]


def bench_terrain(family: str, seed: int, cycles: int, compiled: dict) -> list[dict]:
    """Rows (one per cycle and method) for one terrain."""
    from lgrhp_core.cycle import FAILED, LocalObjective
    from lgrhp_core.terrain_gen import generate_terrain
    from lgrhp_planner.rhp import RhpLoop, initial_start

    terrain = generate_terrain(family, seed)
    loops = {
        "baseline_ph1": RhpLoop(compiled["baseline_ph1"].form, online=True, compiled=compiled["baseline_ph1"]),
        "baseline_ph2": RhpLoop(compiled["baseline_ph2"].form, online=True, compiled=compiled["baseline_ph2"]),
        "baseline_ph3": RhpLoop(compiled["baseline_ph3"].form, online=True, compiled=compiled["baseline_ph3"]),
    }
    objective: dict = {}
    loops["lgrhp_perfect"] = RhpLoop(compiled["lgrhp"].form, objective_provider=lambda s: (objective.get(s.cycle), 0.0),
                                     online=True, compiled=compiled["lgrhp"])
    history = {m: [] for m in METHODS}
    rows = []
    start = initial_start(terrain)
    for cycle in range(min(cycles, terrain.episode_steps)):
        results = {}
        for method in ["baseline_ph3", "baseline_ph2", "baseline_ph1", "lgrhp_perfect"]:
            if method == "lgrhp_perfect" and cycle not in objective:
                continue  # no ground truth for this cycle: nothing to feed LG-RHP
            warm = history[method][-2] if len(history[method]) >= 2 else None
            report, result = loops[method].run_cycle(terrain, start, warm)
            history[method].append(result)
            results[method] = (report, result)
            if method == "baseline_ph3" and result is not None and result.converged:
                plan = result.plan
                objective[cycle] = LocalObjective(plan.state(plan.executed_end_knot), plan.foot_pos_w[2].copy(),
                                                  plan.phase_durations_s[:3].copy())
            rows.append({"family": family, "seed": seed, "cycle": cycle, "method": method, "status": report.status_name,
                         "solve_time_s": report.solve_time_s, "budget_s": report.time_budget_s,
                         "iterations": report.iterations, "solver_status": report.solver_status})
        truth = results["baseline_ph3"][1]
        if truth is None or not truth.converged or results["baseline_ph3"][0].status == FAILED:
            break
        start = RhpLoop.next_start(start, truth.plan)
    return rows


def _solver_child(queue, name: str, plugin: str, options: dict, cycles: int) -> None:
    import os

    import casadi as ca

    # solvers that fail print their whole input; keep the benchmark's output readable
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    os.dup2(devnull, 2)

    from lgrhp_core.terrain_gen import generate_terrain
    from lgrhp_planner.rhp import RhpLoop, initial_start, perfect_objective_provider
    from lgrhp_planner.to import lgrhp

    terrain = generate_terrain("CS1", 0)
    to = lgrhp(solver="ipopt").build()
    provider = perfect_objective_provider(terrain, 3)
    try:
        if plugin == STAGE_ORDERED_FATROP:  # the formulation's own fatrop path (lgrhp_planner.to.stages)
            candidate = lgrhp(solver="fatrop").build()
            solve = _formulation_solve(candidate)
        else:
            nlp = {"x": to._x_sym, "p": to._p_sym, "g": to._g_sym, "f": to._f_sym}
            solve = _raw_solve(to, ca.nlpsol("candidate", plugin, nlp, options))
    except Exception as exc:  # noqa: BLE001 - a solver that cannot take this NLP is a result
        queue.put({"solver": name, "error": str(exc).splitlines()[-1][:160]})
        return
    start = initial_start(terrain)
    from lgrhp_planner.to.formulation import baseline

    truth_loop = RhpLoop(baseline(3), online=False)
    for cycle in range(cycles):
        obj, _ = provider(start)
        loop = RhpLoop(to.form, objective_provider=lambda s: (obj, 0.0), compiled=to)
        prob = loop.problem(terrain, start, obj)
        try:
            queue.put({"solver": name, "cycle": cycle, **solve(prob)})
        except Exception as exc:  # noqa: BLE001
            queue.put({"solver": name, "cycle": cycle, "error": str(exc).splitlines()[-1][:160]})
        _, truth = truth_loop.run_cycle(terrain, start, None)
        start = RhpLoop.next_start(start, truth.plan)
    queue.put({"solver": name, "done": True})


def _raw_solve(to, solver):
    """A candidate CasADi solver on the LG-RHP NLP, from the nominal guess (cold start)."""
    def solve(prob) -> dict:
        bounds = to.duration_bounds(prob, 0.6)
        lbx, ubx = to.variable_bounds(bounds)
        x0 = np.clip(to.nominal_guess(prob, bounds), lbx, ubx)
        t0 = time.perf_counter()
        sol = solver(x0=x0, p=to.parameters(prob), lbx=lbx, ubx=ubx, lbg=to.lbg, ubg=to.ubg)
        stats = solver.stats()
        return {"time_s": time.perf_counter() - t0, "status": str(stats.get("return_status")),
                "success": bool(stats.get("success")), "iterations": int(stats.get("iter_count", -1)),
                "cost": float(sol["f"])}
    return solve


def _formulation_solve(to):
    """A formulation's own solve (``CompiledTO.solve``), from the same nominal guess."""
    def solve(prob) -> dict:
        r = to.solve(prob, 0.6)
        return {"time_s": r.solve_time_s, "status": r.solver_status, "success": r.converged,
                "iterations": r.iterations, "cost": r.cost}
    return solve


#: the candidate that solves the NLP in stage order through the formulation (planner.solver: fatrop)
STAGE_ORDERED_FATROP = "fatrop, stage order"

SOLVERS = {
    "ipopt/mumps (AMD ordering)": ("ipopt", {"print_time": False,
                                            "ipopt": {"print_level": 0, "sb": "yes", "mu_strategy": "adaptive",
                                                      "mumps_pivot_order": 0}}),
    "ipopt/mumps (default ordering)": ("ipopt", {"print_time": False,
                                                "ipopt": {"print_level": 0, "sb": "yes", "mu_strategy": "adaptive"}}),
    "ipopt/spral": ("ipopt", {"print_time": False,
                              "ipopt": {"print_level": 0, "sb": "yes", "mu_strategy": "adaptive", "linear_solver": "spral"}}),
    "sqpmethod/qrqp": ("sqpmethod", {"print_time": False, "print_header": False, "print_iteration": False, "qpsol": "qrqp",
                                     "qpsol_options": {"print_iter": False, "print_header": False, "error_on_fail": False}}),
    "sqpmethod/osqp": ("sqpmethod", {"print_time": False, "print_header": False, "print_iteration": False, "qpsol": "osqp",
                                     "qpsol_options": {"osqp": {"verbose": False}, "error_on_fail": False}}),
    "fatrop (structure detection auto)": ("fatrop", {"print_time": False, "structure_detection": "auto",
                                                     "fatrop": {"print_level": 0}}),
    "fatrop (stage order, explicit structure)": (STAGE_ORDERED_FATROP, {}),
}


def bench_solvers(cycles: int, cap_s: float) -> list[dict]:
    ctx = mp.get_context("spawn")
    rows = []
    for name, (plugin, options) in SOLVERS.items():
        queue = ctx.Queue()
        proc = ctx.Process(target=_solver_child, args=(queue, name, plugin, options, cycles), daemon=True)
        proc.start()
        got, end, finished = [], time.monotonic() + cap_s, False
        while time.monotonic() < end:
            try:
                item = queue.get(timeout=0.5)
            except Exception:  # noqa: BLE001 - queue.Empty
                if not proc.is_alive():
                    break
                continue
            if item.get("done"):
                finished = True
                break
            got.append(item)
            if "error" in item and "cycle" not in item:
                finished = True
                break
        proc.join(timeout=10)
        if proc.is_alive():
            proc.kill()
            proc.join()
        if not finished:
            got.append({"solver": name, "error": f"no answer within the {cap_s:.0f} s cap"})
        rows.extend(got)
        print(f"  {name}: {len([g for g in got if 'time_s' in g])} cycles solved", flush=True)
    return rows


def method_table(rows: list[dict]) -> str:
    lines = ["| family | method | cycles | ONLINE | TIMEOUT | FAILED | median solve [s] | p90 [s] | max [s] | "
             "median solve / budget | p90 / budget | p99 / budget | max / budget | median iterations |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for family in sorted({r["family"] for r in rows}):
        for method in METHODS:
            sel = [r for r in rows if r["family"] == family and r["method"] == method]
            if not sel:
                continue
            t = np.array([r["solve_time_s"] for r in sel])
            ratio = t / np.array([r["budget_s"] for r in sel])
            count = {s: sum(r["status"] == s for r in sel) for s in ("ONLINE", "TIMEOUT", "FAILED")}
            lines.append(f"| {family} | {method} | {len(sel)} | {count['ONLINE']} | {count['TIMEOUT']} | {count['FAILED']} | "
                         f"{np.median(t):.3f} | {np.percentile(t, 90):.3f} | {t.max():.3f} | {100 * np.median(ratio):.1f}% | "
                         f"{100 * np.percentile(ratio, 90):.1f}% | {100 * np.percentile(ratio, 99):.1f}% | "
                         f"{100 * ratio.max():.1f}% | {np.median([r['iterations'] for r in sel]):.0f} |")
    return "\n".join(lines)


def solver_table(rows: list[dict]) -> str:
    lines = ["| solver | cycles converged | median time [s] | max time [s] | median iterations | note |",
             "| --- | --- | --- | --- | --- | --- |"]
    for name in SOLVERS:
        sel = [r for r in rows if r["solver"] == name]
        ok = [r for r in sel if r.get("success")]
        errors = sorted({r["error"] for r in sel if "error" in r})
        failed = sorted({r["status"] for r in sel if "status" in r and not r.get("success")})
        tried = len([r for r in sel if "cycle" in r])
        note = "; ".join(errors + failed)[:150]
        if ok:
            t = np.array([r["time_s"] for r in ok])
            its = np.median([r["iterations"] for r in ok])
            lines.append(f"| {name} | {len(ok)}/{tried} | {np.median(t):.3f} | {t.max():.3f} | {its:.0f} | {note} |")
        else:
            lines.append(f"| {name} | 0/{tried} | - | - | - | {note} |")
    return "\n".join(lines)


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    families = sorted({r["family"] for r in rows})
    fig, axes = plt.subplots(1, len(families), figsize=(5.5 * len(families), 4), sharey=True, squeeze=False)
    for ax, family in zip(axes[0], families):
        data = [[r["solve_time_s"] / r["budget_s"] for r in rows if r["family"] == family and r["method"] == m] for m in METHODS]
        ax.boxplot([d if d else [np.nan] for d in data], tick_labels=[m.replace("_", "\n") for m in METHODS])
        ax.axhline(1.0, color="r", lw=1, ls="--", label="budget")
        ax.axhline(0.2, color="g", lw=1, ls=":", label="20% target")
        ax.set_yscale("log")
        ax.set_title(f"{family}: solve time / time budget")
        ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv: list[str] | None = None) -> int:
    from tqdm import tqdm

    parser = argparse.ArgumentParser(prog="./lgrhp bench planner", description=__doc__.split("\n\n")[0])
    parser.add_argument("--cs1", type=int, default=4, help="CS1 terrains")
    parser.add_argument("--cs2", type=int, default=4, help="large-slope terrains (of --cs2-family)")
    parser.add_argument("--cs2-family", default="CS2-any", choices=["CS2", "CS2-any"],
                        help="the large-slope family (the committed table: CS2-any)")
    parser.add_argument("--seed", type=int, default=100, help="first terrain seed")
    parser.add_argument("--cycles", type=int, default=8, help="cycles per terrain")
    parser.add_argument("--solver-cycles", type=int, default=4, help="cycles for the solver comparison (0: skip)")
    parser.add_argument("--solver-cap", type=float, default=120.0, help="[s] time cap per solver candidate")
    parser.add_argument("--fresh", action="store_true", help="discard previous results instead of resuming")
    parser.add_argument("--out", type=Path, default=OUT_DIR)
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    raw = args.out / "planner_bench.jsonl"
    if args.fresh and raw.exists():
        raw.unlink()
    done = set()
    rows = []
    if raw.exists():
        for line in raw.read_text().splitlines():
            rec = json.loads(line)
            if rec.get("kind") == "terrain":
                done.add((rec["family"], rec["seed"]))
                rows.extend(rec["rows"])
    todo = [t for t in _terrain_list(args.cs1, args.cs2, args.seed, args.cs2_family) if t not in done]
    if todo:
        from lgrhp_planner.to.formulation import baseline, lgrhp

        print("building the TOs ...", flush=True)
        compiled = {"baseline_ph1": baseline(1).build(), "baseline_ph2": baseline(2).build(),
                    "baseline_ph3": baseline(3).build(), "lgrhp": lgrhp().build()}
        sizes = {k: (v.num_variables, v.num_constraints) for k, v in compiled.items()}
        for family, seed in tqdm(todo, desc="terrains", unit="terrain"):
            terrain_rows = bench_terrain(family, seed, args.cycles, compiled)
            rows.extend(terrain_rows)
            with raw.open("a") as f:
                f.write(json.dumps({"kind": "terrain", "family": family, "seed": seed, "rows": terrain_rows,
                                    "sizes": sizes}) + "\n")
    solver_rows = []
    solver_file = args.out / "solver_bench.json"
    if args.solver_cycles > 0:
        if solver_file.exists() and not args.fresh:
            solver_rows = json.loads(solver_file.read_text())
        else:
            print("comparing solvers on the LG-RHP TO ...", flush=True)
            solver_rows = bench_solvers(args.solver_cycles, args.solver_cap)
            solver_file.write_text(json.dumps(solver_rows, indent=1))
    args_suffix = "".join(f" {a}" for a in (argv or []))
    sizes_line = ""
    if raw.exists():
        last = json.loads(raw.read_text().splitlines()[-1])
        sizes_line = "TO sizes (variables, constraints): " + ", ".join(f"{k} {v[0]}/{v[1]}" for k, v in last["sizes"].items())
    text = "\n\n".join(filter(None, [
        "# Planner benchmark",
        f"Regenerate: `{patch_prefix()}./lgrhp bench planner{args_suffix}` (resumes; `--fresh` to redo). "
        f"{time.strftime('%Y-%m-%d')}, this machine (2 cores).",
        sizes_line, "## Methods side by side (cycle-wise, from the 3-step baseline's ground-truth states)", method_table(rows),
        "## Solvers on the LG-RHP TO (perfect objective, CS1 seed 0)" if solver_rows else "",
        solver_table(solver_rows) if solver_rows else ""]))
    (args.out / "planner_bench.md").write_text(text + "\n")
    publish("planner", text, "./lgrhp bench planner", args.out)
    plot(rows, args.out / "planner_bench.png")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
