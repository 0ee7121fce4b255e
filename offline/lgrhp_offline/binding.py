"""What binds when the ground truth cannot walk a large slope (``./lgrhp binding``).

For each held-out CS2-any window whose large slope runs outward and which the 3-step-PH ground
truth fails (the evaluation's ``episodes.csv``), the ground truth is rolled out again from its
window start to the cycle that fails, and that cycle is solved again under each relaxation of
one bound at a time (the configuration patched through ``LGRHP_CONFIG_PATCH``, each in a process
of its own), and with a longer horizon. A relaxation after which the failing cycle converges is
a bound that binds there. Results: ``<evaluation>/binding_outward.{md,json}`` and the page
``docs/results.md``. Resumable: each (window, relaxation) is one JSON file in ``binding/``.
"""
from __future__ import annotations

import argparse
import csv
import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

from lgrhp_offline.paths import EVALUATION_DIR
from lgrhp_offline.results import publish

#: one bound relaxed at a time: (configuration patch, prediction steps of the ground truth)
RELAXATIONS = {
    "as configured": ({}, 3),
    "friction 0.3 -> 0.5 (the simulator's)": ({"contact": {"friction_coefficient": 0.5}}, 3),
    "CoM polytopes 5 cm looser": ({"planner": {"com_polytope_slack_m": 0.05}}, 3),
    "step reach 0.2 m wider": ({"planner": {"step_reach_m": {"x": [-0.7, 0.9], "y": [-0.65, -0.05], "z": [-0.5, 0.5]}}}, 3),
    "swing 0.7-1.2 s -> 0.4-1.2 s": ({"planner": {"swing_s": [0.4, 1.2]}}, 3),
    "double support 0.05-0.5 s -> 0.02-1.0 s": ({"planner": {"double_support_s": [0.02, 1.0]}}, 3),
    "edge margin 3 cm -> 0": ({"planner": {"foot_edge_margin_m": 0.0}}, 3),
    "|L|, |L_dot| <= 5 -> 20": ({"planner": {"angular_momentum_bound": 20.0}}, 3),
    "horizon 3 -> 4 steps": ({}, 4),
    "no wall-time cap (30 s -> 300 s)": ({"planner": {"ipopt": {"wall_time_cap_s": 300.0}}}, 3),
    # bounds Talos allows (not one at a time): faces as far out as its reachable CoM hull allows
    "CoM polytopes grown to the reachable hull": ({"planner": {"com_polytope": "grown"}}, 3),
    "Talos's bounds (grown polytopes, friction 0.5, edge margin 0)": (
        {"planner": {"com_polytope": "grown", "foot_edge_margin_m": 0.0}, "contact": {"friction_coefficient": 0.5}}, 3),
}


def outward_failures(episodes_csv: Path, family: str = "CS2-any") -> list[dict]:
    with episodes_csv.open() as f:
        return [r for r in csv.DictReader(f) if r["family"] == family and r["method"].startswith("ground truth")
                and r["outcome"] == "fail" and r["downhill_direction"] == "outward"]


def failing_start(family: str, seed: int, ground_truth_dir: Path, cache: Path) -> dict | None:
    """The ground truth's start of the cycle it fails in the window (None: it no longer fails)."""
    from lgrhp_core.cycle import FAILED
    from lgrhp_core.terrain_gen import episode_window, generate_terrain
    from lgrhp_offline.evaluate import window_start
    from lgrhp_planner.rhp import RhpLoop
    from lgrhp_planner.to.formulation import baseline

    if cache.exists():
        return json.loads(cache.read_text()) or None
    terrain = generate_terrain(family, seed)
    first, count = episode_window(terrain)
    start = window_start(terrain, first, ground_truth_dir, baseline(3).built)  # the evaluation's, cached
    episode = RhpLoop(baseline(3), online=False).run_episode(terrain, max_cycles=first + count, start=start)
    failed = [(s, r) for s, r in zip(episode.starts, episode.reports) if r.status == FAILED]
    out = {"start": failed[0][0].to_dict(), "status": failed[0][1].solver_status} if failed else {}
    cache.parent.mkdir(parents=True, exist_ok=True)
    cache.write_text(json.dumps(out) + "\n")
    return out or None


def solve_once(family: str, seed: int, start: dict, steps: int) -> dict:
    """One cycle of the ground truth (``steps``-step PH) from ``start``, under this process's
    configuration (run in a process with ``LGRHP_CONFIG_PATCH`` set)."""
    from lgrhp_core.cycle import CycleStart
    from lgrhp_core.terrain_gen import generate_terrain
    from lgrhp_planner.rhp import RhpLoop
    from lgrhp_planner.to.formulation import baseline

    terrain = generate_terrain(family, seed)
    report, result = RhpLoop(baseline(steps), online=False).run_cycle(terrain, CycleStart.from_dict(start), None)
    return {"converged": bool(result is not None and result.converged), "solver_status": report.solver_status,
            "iterations": report.iterations, "solve_time_s": round(report.solve_time_s, 2)}


def run_relaxation(family: str, seed: int, start: dict, name: str) -> dict:
    patch, steps = RELAXATIONS[name]
    env = dict(os.environ, LGRHP_CONFIG_PATCH=json.dumps(patch))
    code = ("import json, sys; from lgrhp_offline.binding import solve_once; "
            "a = json.loads(sys.stdin.read()); print(json.dumps(solve_once(*a)))")
    out = subprocess.run([sys.executable, "-P", "-c", code], input=json.dumps([family, seed, start, steps]),
                         capture_output=True, text=True, env=env, timeout=900)
    if out.returncode != 0:
        return {"converged": False, "solver_status": "error", "error": out.stderr.strip().splitlines()[-1:]}
    return json.loads(out.stdout.strip().splitlines()[-1])


def format_table(rows: list[dict], names: list[str]) -> str:
    header = "| window | large slope | failing cycle (as evaluated) | " + " | ".join(names[1:]) + " |"
    rule = "| --- | --- | --- | " + " | ".join("---" for _ in names[1:]) + " |"
    lines = ["A cell: the ground truth's failing cycle solved again with that one bound relaxed: converged "
             "(iterations) or the solver's status.", "", header, rule]
    for r in rows:
        cells = []
        for name in names[1:]:
            v = r["relaxations"].get(name)
            cells.append("-" if v is None else (f"**converged** ({v['iterations']})" if v["converged"] else v["solver_status"]))
        lines.append(f"| {r['terrain']} | {r['large_slope_deg']} deg | cycle {r['cycle']}: "
                     f"{r['relaxations']['as configured']['solver_status']} | " + " | ".join(cells) + " |")
    counts = {n: sum(bool(r["relaxations"].get(n, {}).get("converged")) for r in rows) for n in names[1:]}
    lines += ["", "Windows whose failing cycle converges with the bound relaxed: "
              + ", ".join(f"{n}: {c} of {len(rows)}" for n, c in counts.items()) + "."]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    from tqdm import tqdm

    parser = argparse.ArgumentParser(prog="./lgrhp binding", description=__doc__.split("\n\n")[0])
    parser.add_argument("--evaluation", type=Path, default=EVALUATION_DIR)
    parser.add_argument("--limit", type=int, default=0, help="only the first N windows (0: all)")
    parser.add_argument("--relaxations", nargs="+", choices=list(RELAXATIONS), default=list(RELAXATIONS))
    args = parser.parse_args(argv)
    names = ["as configured"] + [n for n in args.relaxations if n != "as configured"]
    windows = outward_failures(args.evaluation / "episodes.csv")
    windows = windows[: args.limit] if args.limit else windows
    work = args.evaluation / "binding"
    rows = []
    with tqdm(total=len(windows) * len(names), desc="relaxed cycles", unit="solve") as bar:
        for w in windows:
            seed = int(w["terrain"].rsplit("_", 1)[1])
            found = failing_start(w["family"], seed, args.evaluation / "ground_truth", work / f"{w['terrain']}_start.json")
            row = {"terrain": w["terrain"], "large_slope_deg": w["large_slope_deg"], "relaxations": {}}
            if found is None:
                bar.update(len(names))
                continue
            row["cycle"] = found["start"]["cycle"]
            for name in names:
                cache = work / f"{w['terrain']}_{hashlib.sha1(name.encode()).hexdigest()[:8]}.json"
                done = json.loads(cache.read_text()) if cache.exists() else None
                if done is None or done.get("relaxation") != name:
                    done = {"relaxation": name, **run_relaxation(w["family"], seed, found["start"], name)}
                    cache.write_text(json.dumps(done) + "\n")
                row["relaxations"][name] = done
                bar.update(1)
            rows.append(row)
    text = format_table(rows, names)
    print(text)
    (args.evaluation / "binding_outward.json").write_text(json.dumps(rows, indent=1) + "\n")
    (args.evaluation / "binding_outward.md").write_text(text + "\n")
    publish("binding", text, "./lgrhp binding" + (f" {' '.join(argv)}" if argv else ""), args.evaluation)
    return 0
