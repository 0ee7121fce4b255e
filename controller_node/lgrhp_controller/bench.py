"""Closed-loop benchmark (``./lgrhp bench closed-loop``): real-time factor and walking quality.

Cases, each a real graph run (separate processes over loopback DDS, synchronized simulator):

- ``stand``: lgrhp-sim + lgrhp-controller only, Talos standing for ``--stand-seconds``;
- ``walk``: the full graph of ``./lgrhp run`` (terrain, planner, oracle for LG-RHP, sim,
  controller, recorder) walking ``--cycles`` steps of each ``--seeds`` CS1 terrain.

The real-time factor is the simulator's own whole-run figure (simulated / wall time, logged at
exit); walking quality comes from the recorded bag (:mod:`lgrhp_bags.analysis`). Results go to
``controller_node/benchmarks/closed_loop.{md,json}``; run it on an otherwise idle machine.
"""
from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import tempfile
from pathlib import Path

OUT_DIR = Path(__file__).resolve().parents[1] / "benchmarks"


def sim_rtf(log: Path) -> float:
    """The whole-run real-time factor from the simulator's log."""
    found = re.findall(r"simulated [0-9.]+ s in [0-9.]+ s wall: real-time factor ([0-9.]+)", log.read_text())
    return float(found[-1]) if found else float("nan")


def stand(seconds: float, work: Path) -> dict:
    from lgrhp_cli.graph import launch
    from lgrhp_core.terrain_gen import generate_terrain

    terrain = work / "flat.json"
    generate_terrain("flat", 0).save(terrain)
    nodes = {"sim": f"lgrhp-sim --ros-args -p terrain_file:={terrain} -p duration_s:={seconds}",
             "controller": "lgrhp-controller"}
    run = launch(nodes, work / "stand")
    return {"case": "stand (sim + controller)", "exit": run.returncode, "sim_s": seconds,
            "real_time_factor": sim_rtf(work / "stand" / "logs" / "sim.log")}


def walk(seed: int, cycles: int, method: str, work: Path) -> dict:
    from lgrhp_bags.analysis import cycle_reports, tracking_summary

    name = f"walk_CS1_{seed:05d}"
    cmd = [sys.executable, "-P", "-m", "lgrhp_cli", "run", "--family", "CS1", "--seed", str(seed), "--cycles", str(cycles),
           "--method", method, "--name", name, "--output-dir", str(work / "bags"), "--run-dir", str(work / name)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    bag = work / "bags" / name
    summary = tracking_summary(bag) if bag.exists() else {}
    reports = cycle_reports(bag) if bag.exists() else []
    online = sum(r.status == 0 for r in reports)
    landings = [e for _, e in summary.get("landing_errors_m", [])]
    return {"case": f"walk CS1 seed {seed} ({method})", "exit": proc.returncode, "sim_s": summary.get("sim_time_s", 0.0),
            "real_time_factor": sim_rtf(work / name / "logs" / "sim.log"), "steps_walked": summary.get("steps_walked", 0),
            "fell": summary.get("fell"), "com_rms_m": summary.get("com_rms_m"),
            "landing_max_m": max(landings, default=float("nan")), "cycles_online": f"{online}/{len(reports)}",
            "controller_ms": 1000 * summary.get("qp_time_mean_s", float("nan"))}


def main(argv: list[str] | None = None) -> int:
    from tqdm import tqdm

    parser = argparse.ArgumentParser(prog="./lgrhp bench closed-loop", description=__doc__.split("\n\n")[0])
    parser.add_argument("--stand-seconds", type=float, default=10.0)
    parser.add_argument("--seeds", type=int, nargs="*", default=[0, 4, 9, 14])
    parser.add_argument("--cycles", type=int, default=12)
    parser.add_argument("--method", default="lgrhp", choices=["lgrhp", "baseline"])
    parser.add_argument("--out", type=Path, default=OUT_DIR)
    args = parser.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory(prefix="lgrhp-bench-") as tmp:
        work = Path(tmp)
        jobs = [("stand", None)] + [("walk", s) for s in args.seeds]
        for kind, seed in tqdm(jobs, desc="closed-loop runs", unit="run"):
            rows.append(stand(args.stand_seconds, work) if kind == "stand" else walk(seed, args.cycles, args.method, work))
    lines = ["| case | exit | simulated | real-time factor | steps walked | fell | CoM RMS | worst landing | cycles online | controller per tick |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        walkrow = "steps_walked" in r
        lines.append(f"| {r['case']} | {r['exit']} | {r['sim_s']:.1f} s | {r['real_time_factor']:.2f} | "
                     + (f"{r['steps_walked']} | {'yes' if r['fell'] else 'no'} | {1000 * r['com_rms_m']:.1f} mm | "
                        f"{1000 * r['landing_max_m']:.1f} mm | {r['cycles_online']} | {r['controller_ms']:.2f} ms |"
                        if walkrow else "- | - | - | - | - | - |"))
    table = "\n".join(lines)
    print(table)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "closed_loop.md").write_text(f"`./lgrhp bench closed-loop {' '.join(argv or [])}`\n\n{table}\n")
    (args.out / "closed_loop.json").write_text(json.dumps(rows, indent=1) + "\n")
    return 0
