"""Closed-loop benchmark (``./lgrhp bench closed-loop``): the receding-horizon loop through the
real graph, per mode, method and held-out terrain.

Cases, each a real graph run (separate processes over loopback DDS):

- ``stand``: lgrhp-sim + lgrhp-controller only, Talos standing for ``--stand-seconds``;
- CS1: the full 28-step episode on each ``--cs1-seeds`` held-out terrain;
- CS2: the 12-step episode on each ``--cs2-seeds`` held-out terrain (default: the first
  ``--cs2`` held-out terrains whose ground truth walks their window in the offline evaluation),
  judged over the large slope: its window (3 cycles before the landing on it, it, 2 after) walked;

for each ``--modes`` (synchronized, realtime) and ``--methods`` (LG-RHP; the baseline with the
paper's prediction horizon: 1 step on CS1, 2 on CS2). Per run: cycles planned and on time,
deadlines missed, fallbacks, steps walked, fell, CoM RMS, worst landing error, the simulator's
real-time factor, the controller's wall time per tick (in brackets, from its log: publishing the
command, the tick's CPU time, the rest of the wall time the tick waited for a core, whether its
loop ran SCHED_FIFO, ``nodes.controller.realtime_priority``, or normal, and whether its tick ran
compiled, ``controller.tick: native``, or in Python); next to
it the on-time rate of ``./lgrhp evaluate``'s offline rollout on the same terrain
(``oracle_node/data/evaluation/cycles.csv``), and the machine's speed just before the run (10^7
pure-Python additions, as ``./lgrhp bench controller``: on a shared machine it changes by the
hour, and the timings with it).

Results: ``benchmarks/closed_loop.{md,json}``. Each finished run is stored at
once, so an interrupted benchmark resumes where it stopped (``--fresh`` starts over). Run it on
an otherwise idle machine: the real-time factor and the compute times are timings.
"""
from __future__ import annotations

import argparse
import contextlib
import csv
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from lgrhp_core.config import PATCH_ENV, config_patch, patch_prefix
from lgrhp_core.methods import PLANNER_METHODS, display_name, paper_baseline_steps
from lgrhp_offline.analysis import sim_rtf
from lgrhp_offline.contact_margins import format_mm, format_use, margin_minima, step_margins
from lgrhp_offline.paths import BENCHMARK_DIR as OUT_DIR
from lgrhp_offline.paths import EVALUATION_DIR
from lgrhp_offline.results import publish

CS1_HELD_OUT = [4, 9, 14, 19, 24, 29, 34, 39]


def offline_method(method: str, family: str) -> str:
    """The evaluation's name of a method on a family (the paper's baseline per family)."""
    return display_name(method, paper_baseline_steps(family))


def controller_tick_ms(log: Path) -> tuple[float, float, float]:
    """(wall time per tick, of which publishing the command, the tick's CPU time) [ms] from the
    controller's log (NaN where an older log does not say)."""
    found = (re.findall(r"controller ([0-9.]+) ms per tick(?: \(of which publishing the command ([0-9.]+) ms"
                        r"(?:; on a core ([0-9.]+) ms)?\))?", log.read_text()) if log.exists() else [])
    if not found:
        return float("nan"), float("nan"), float("nan")
    return tuple(float(value) if value else float("nan") for value in found[-1])


def controller_setup(log: Path) -> tuple[str, str]:
    """(how the controller's loop was scheduled: "SCHED_FIFO priority 50", "normal scheduling
    (...)"; its tick: "native" (C++) or "python") from its log's ready line ("" where an older log
    does not say)."""
    text = log.read_text() if log.exists() else ""
    scheduling = re.findall(r"steps to walk; ([^)]*(?:\([^)]*\))?)\); waiting for the simulator", text)
    tick = re.findall(r"; (native|python) tick; ", text)
    return (scheduling[-1] if scheduling else ""), (tick[-1] if tick else "")


def offline_rates(path: Path = EVALUATION_DIR / "cycles.csv") -> dict:
    """{(terrain name, offline method): (online cycles, cycles)} of the offline evaluation."""
    out: dict = {}
    if not path.exists():
        return out
    with path.open() as f:
        for row in csv.DictReader(f):
            key = (row["terrain"], row["method"])
            on, n = out.get(key, (0, 0))
            out[key] = (on + (row["status"] == "ONLINE"), n + 1)
    return out


def ground_truth_verdicts(path: Path = EVALUATION_DIR / "episodes.csv") -> dict[str, bool]:
    """{terrain name: whether the 3-step-PH ground truth walks its window offline} over the
    terrains the offline evaluation rolled the ground truth out on."""
    if not path.exists():
        return {}
    with path.open() as f:
        return {r["terrain"]: r["outcome"] != "fail" for r in csv.DictReader(f) if r["method"].startswith("ground truth")}


def walkable_cs2_seeds(family: str, verdicts: dict[str, bool]) -> list[int]:
    """Held-out seeds of a CS2 family whose window the 3-step-PH ground truth walks offline
    (``verdicts``: :func:`ground_truth_verdicts`)."""
    return sorted(int(name.split("_")[1]) for name, walks in verdicts.items()
                  if walks and name.rsplit("_", 1)[0] == family)


def stand(seconds: float, work: Path) -> dict:
    from lgrhp_core.terrain_gen import generate_terrain
    from lgrhp_ros.launch import launch

    terrain = work / "flat.json"
    generate_terrain("flat", 0).save(terrain)
    nodes = {"sim": f"lgrhp-sim --ros-args -p terrain_file:={terrain} -p duration_s:={seconds}",
             "controller": "lgrhp-controller"}
    run = launch(nodes, work / "stand")
    return {"case": "stand", "exit": run.returncode, "sim_s": seconds,
            "real_time_factor": sim_rtf(work / "stand" / "logs" / "sim.log")}


#: the longest one benchmark run may take [s of wall time] (a CS1 walk takes 40-90 s)
RUN_WALL_LIMIT_S = 900


def _run_with_limit(cmd: list[str], limit_s: float) -> subprocess.CompletedProcess:
    """Run ``cmd`` (its own process group); after ``limit_s`` of wall time (a run that hangs, as
    a controller once did after a fall) the group gets SIGTERM (the launcher stops its nodes) and
    the result says so, with exit code 124. The run is stopped with this process: on Ctrl-C or
    SIGTERM here (its group gets SIGTERM), and when this process dies (PR_SET_PDEATHSIG)."""
    from lgrhp_ros.launch import sigterm_when_the_parent_dies

    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                            preexec_fn=sigterm_when_the_parent_dies)
    try:
        out, err = proc.communicate(timeout=limit_s)
    except BaseException as exc:  # noqa: BLE001 - the run is stopped whatever ended the wait
        if not isinstance(exc, subprocess.TimeoutExpired):
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGTERM)
            proc.wait(timeout=60)
            raise
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            out, err = proc.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            out, err = proc.communicate()
        stopped = f"\nrun STOPPED: still running after {limit_s:.0f} s of wall time"
        return subprocess.CompletedProcess(cmd, 124, (out or "") + stopped, err)
    return subprocess.CompletedProcess(cmd, proc.returncode, out, err)


def walk(family: str, seed: int, method: str, mode: str, work: Path) -> dict:
    """One ./lgrhp run of the whole episode, summarised from its bag."""
    from lgrhp_core.terrain_gen import episode_window, generate_terrain
    from lgrhp_offline.analysis import node_cpu_times, run_outcome
    from lgrhp_offline.bench_controller import python_loop_s

    name = f"{family}_{seed:05d}_{method}_{mode}"
    machine_s = python_loop_s()  # the machine's speed just before the run (it changes by the hour)
    cmd = [sys.executable, "-P", "-m", "lgrhp_cli", "run", "--family", family, "--seed", str(seed), "--cycles", "0",
           "--method", method, "--prediction-steps", str(paper_baseline_steps(family)), "--sim-mode", mode,
           "--name", name, "--output-dir", str(work / "bags"), "--run-dir", str(work / name)]
    proc = _run_with_limit(cmd, RUN_WALL_LIMIT_S)
    bag = work / "bags" / name
    # the tracking with the controller's fall verdict (its log's fall line too)
    outcome = run_outcome(bag, work / name) if bag.exists() else None
    summary = outcome["tracking"] if outcome else {}
    minima = margin_minima(step_margins(bag)) if bag.exists() else margin_minima([])
    loop = outcome["loop"] if outcome else {"planned": 0, "on_time": 0, "timeouts": 0, "failed": 0, "fallbacks": []}
    landings = [e for _, e in summary.get("landing_errors_m", [])]
    terrain = generate_terrain(family, seed)
    first, length = episode_window(terrain)
    window_end = first + length  # CS1: the whole episode
    verdict = proc.stdout.strip().splitlines()[-1] if proc.stdout.strip() else proc.stderr[-300:]
    verdict = verdict.split("; bag: ")[0]  # the bag was in a temporary folder
    return {"case": name, "family": family, "seed": seed, "terrain": terrain.name, "method": method, "mode": mode,
            "exit": proc.returncode, "verdict": verdict, "sim_s": summary.get("sim_time_s", 0.0),
            "real_time_factor": sim_rtf(work / name / "logs" / "sim.log"),
            "controller_tick_ms": controller_tick_ms(work / name / "logs" / "controller.log"),
            **dict(zip(("controller_scheduling", "controller_tick"), controller_setup(work / name / "logs" / "controller.log"))),
            "node_cpu_s": {node: cpu for node, (cpu, _) in node_cpu_times(work / name / "logs").items()},
            "machine_probe_s": machine_s,
            "cycles": loop["planned"], "on_time": loop["on_time"], "deadlines_missed": loop["timeouts"],
            "failed_cycles": loop["failed"], "fallbacks": len(loop["fallbacks"]),
            "fallback_reasons": [why for _, _, why in loop["fallbacks"]][:5],
            "steps_walked": summary.get("steps_walked", 0), "episode_steps": terrain.episode_steps,
            "window_end": window_end, "fell": bool(summary.get("fell")),
            "com_rms_m": summary.get("com_rms_m", float("nan")),
            "landing_max_m": max(landings, default=float("nan")), "contact_minima": minima}


def crossed(r: dict) -> bool:
    """Every step of the evaluated window walked (CS2: over the large slope and 2 steps beyond;
    CS1: the whole episode); a robot that fell walks no further steps."""
    return r["steps_walked"] >= r["window_end"]


def _pct(a: int, b: int) -> str:
    return f"{100 * a / b:.1f}%" if b else "-"


def table(rows: list[dict], offline: dict) -> str:
    lines = ["| terrain | method | mode | exit | cycles on time | deadlines missed | fallbacks | steps walked | "
             "window walked | fell | CoM RMS | worst landing | CoP margin planned / measured (step) | friction use planned / "
             "measured | real-time factor | controller tick (publishing; on a core) | offline on time | machine |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        if r["case"] == "stand":
            lines.append(f"| stand (sim + controller) | - | synchronized | {r['exit']} | - | - | - | - | - | - | - | - | - | - | "
                         f"{r['real_time_factor']:.2f} | - | - | - |")
            continue
        on, n = offline.get((r["terrain"], offline_method(r["method"], r["family"])), (0, 0))
        tick, publish, cpu = (list(r.get("controller_tick_ms", ())) + [float("nan")] * 3)[:3]
        details = "; ".join([f"{value:.2f} ms" for value in (publish, cpu) if value == value]
                            + [_short_scheduling(r.get("controller_scheduling", ""))] * bool(r.get("controller_scheduling"))
                            + [f"{r.get('controller_tick')} tick"] * bool(r.get("controller_tick")))
        tick_text = "-" if tick != tick else f"{tick:.2f} ms" + (f" ({details})" if details else "")
        lines.append(
            f"| {r['terrain']} | {r['method']} | {r['mode']} | {r['exit']} | {r['on_time']}/{r['cycles']} | "
            f"{r['deadlines_missed']} | {r['fallbacks']} | {r['steps_walked']}/{r['episode_steps']} | "
            f"{'yes' if crossed(r) else 'no'} | {'YES' if r['fell'] else 'no'} | {format_mm(r['com_rms_m'])} mm | "
            f"{format_mm(r['landing_max_m'])} mm | {_margins_text(r.get('contact_minima'))} | "
            f"{r['real_time_factor']:.2f} | {tick_text} | {_pct(on, n)} | "
            f"{_machine(r)} |")
    return "\n".join(lines)


def _margins_text(minima: dict | None) -> str:
    """"12.1 / -0.5 mm (3) | 0.42 / 1.10": the run's smallest CoP margins, planned and measured,
    the step of the measured one, and its largest friction uses (older runs: -)."""
    if not minima:
        return "- | -"
    step = f" ({minima['worst_cop_cycle']})" if minima.get("worst_cop_cycle", -1) >= 0 else ""
    return (f"{format_mm(minima['planned_cop_margin_m'])} / {format_mm(minima['measured_cop_margin_m'])} mm{step} | "
            f"{format_use(minima['planned_friction_use'])} / {format_use(minima['measured_friction_use'])}")


def _short_scheduling(scheduling: str) -> str:
    """"SCHED_FIFO priority 50" -> "FIFO 50"; normal scheduling -> "normal"."""
    found = re.match(r"SCHED_FIFO priority (\d+)", scheduling)
    return f"FIFO {found.group(1)}" if found else "normal"


def _machine(run: dict) -> str:
    """The machine's speed before the run: 10^7 pure-Python additions [s] (older runs: -)."""
    return f"{run['machine_probe_s']:.2f} s" if run.get("machine_probe_s") else "-"


def _of_ground_truths(rs: list[dict], ground_truth: dict[str, bool]) -> str:
    """Of the runs whose terrain the ground truth walks offline: window walked / window walked
    and no fall in the whole run ("-" without offline ground-truth rollouts of these terrains)."""
    if not any(r["terrain"] in ground_truth for r in rs):
        return "- | -"
    walkable = [r for r in rs if ground_truth.get(r["terrain"])]
    return (f"{sum(crossed(r) for r in walkable)}/{len(walkable)} | "
            f"{sum(crossed(r) and not r['fell'] for r in walkable)}/{len(walkable)}")


def totals(rows: list[dict], offline: dict, ground_truth: dict[str, bool] | None = None) -> str:
    """Per family, method and mode: on-time rate against the offline one on the same terrains,
    episodes walked, windows crossed (over all, and over the terrains ``ground_truth``, {terrain:
    walked offline}, says the ground truth walks), falls."""
    ground_truth = ground_truth or {}
    lines = ["| family | method | mode | runs | cycles on time (graph) | offline on time, same terrains | "
             "deadlines missed | fallbacks | whole episode walked | window walked | "
             "window walked, of those the ground truth walks offline | and no fall in the run | fell | "
             "fell with every cycle on time | smallest CoP margin planned / measured | largest friction use planned / measured |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    groups: dict = {}
    for r in rows:
        if r["case"] != "stand":
            groups.setdefault((r["family"], r["method"], r["mode"]), []).append(r)
    for (family, method, mode), rs in sorted(groups.items()):
        on, n = sum(r["on_time"] for r in rs), sum(r["cycles"] for r in rs)
        off = [offline.get((r["terrain"], offline_method(method, family)), (0, 0)) for r in rs]
        off_on, off_n = sum(a for a, _ in off), sum(b for _, b in off)
        walked = sum(r["steps_walked"] >= r["episode_steps"] and not r["fell"] for r in rs)
        lines.append(f"| {family} | {method} | {mode} | {len(rs)} | {_pct(on, n)} ({on}/{n}) | {_pct(off_on, off_n)} | "
                     f"{sum(r['deadlines_missed'] for r in rs)} | {sum(r['fallbacks'] for r in rs)} | {walked}/{len(rs)} | "
                     f"{sum(crossed(r) for r in rs)}/{len(rs)} | {_of_ground_truths(rs, ground_truth)} | "
                     f"{sum(r['fell'] for r in rs)}/{len(rs)} | "
                     f"{sum(r['fell'] and r['on_time'] == r['cycles'] for r in rs)}/{len(rs)} | "
                     f"{_group_margins([r.get('contact_minima') for r in rs])} |")
    return "\n".join(lines)


def _group_margins(minima: list) -> str:
    """The smallest CoP margins and largest friction uses over a group of runs (planned /
    measured), from the runs that recorded them."""

    minima = [m for m in minima if m]
    if not minima:
        return "- | -"

    def pick(key, fn):
        values = [m[key] for m in minima if m[key] == m[key]]
        return fn(values) if values else float("nan")

    return (f"{format_mm(pick('planned_cop_margin_m', min))} / {format_mm(pick('measured_cop_margin_m', min))} mm | "
            f"{format_use(pick('planned_friction_use', max))} / {format_use(pick('measured_friction_use', max))}")


def cpu_table(rows: list[dict]) -> str:
    """Per family, method and mode: each node's CPU time per simulated second (all its threads,
    start-up included), the median over the runs that logged it; the graph's total against the
    machine's cores is what bounds its real-time factor."""
    groups: dict = {}
    for r in rows:
        if r["case"] != "stand" and r.get("node_cpu_s") and r.get("sim_s"):
            groups.setdefault((r["family"], r["method"], r["mode"]), []).append(r)
    if not groups:
        return "(no run logged its nodes' CPU time)"
    nodes = sorted({n for rs in groups.values() for r in rs for n in r["node_cpu_s"]})
    lines = ["| family | method | mode | runs | " + " | ".join(nodes) + " | total | real-time factor |",
             "| --- | --- | --- | --- | " + " | ".join("---" for _ in nodes) + " | --- | --- |"]
    for (family, method, mode), rs in sorted(groups.items()):
        per_s = [{n: cpu / r["sim_s"] for n, cpu in r["node_cpu_s"].items()} for r in rs]
        cells = [f"{np.median([p[n] for p in per_s if n in p]):.2f}" if any(n in p for p in per_s) else "-" for n in nodes]
        total = np.median([sum(p.values()) for p in per_s])
        rtf = np.median([r["real_time_factor"] for r in rs])
        lines.append(f"| {family} | {method} | {mode} | {len(rs)} | " + " | ".join(cells) + f" | {total:.2f} | {rtf:.2f} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    from tqdm import tqdm

    parser = argparse.ArgumentParser(prog="./lgrhp bench closed-loop", description=__doc__.split("\n\n")[0])
    parser.add_argument("--stand-seconds", type=float, default=10.0)
    parser.add_argument("--cs1-seeds", type=int, nargs="*", default=CS1_HELD_OUT)
    parser.add_argument("--cs2", type=int, default=10,
                        help="the first N held-out terrains of --cs2-family the ground truth walks")
    parser.add_argument("--cs2-seeds", type=int, nargs="*", help="these seeds instead")
    parser.add_argument("--cs2-family", default="CS2", choices=["CS2", "CS2-any"],
                        help="the large-slope family (the committed table: CS2-any)")
    parser.add_argument("--methods", nargs="+", default=list(PLANNER_METHODS), choices=PLANNER_METHODS)
    parser.add_argument("--modes", nargs="+", default=["synchronized", "realtime"], choices=["synchronized", "realtime"])
    parser.add_argument("--out", type=Path, default=OUT_DIR)
    parser.add_argument("--fresh", action="store_true", help="forget the stored runs and start over")
    parser.add_argument("--redo", action="store_true", help="run the selected cases again, keep the other stored runs")
    args = parser.parse_args(argv)
    verdicts = ground_truth_verdicts()
    cs2 = args.cs2_seeds if args.cs2_seeds is not None else walkable_cs2_seeds(args.cs2_family, verdicts)[:args.cs2]
    jobs = [("stand", None, None, None)]
    for method in args.methods:
        for mode in args.modes:
            jobs += [("CS1", s, method, mode) for s in args.cs1_seeds] + [(args.cs2_family, s, method, mode) for s in cs2]
    args.out.mkdir(parents=True, exist_ok=True)
    store = args.out / "closed_loop.json"
    done = {} if args.fresh or not store.exists() else {r["case"]: r for r in json.loads(store.read_text())}
    # a folder holds the runs of one configuration: resuming it under another patch would mix them
    made_with = {r.get("config_patch", "") for r in done.values()}
    if made_with and made_with != {config_patch()}:
        parser.error(f"{store} holds runs made with {PATCH_ENV}={' or '.join(map(repr, sorted(made_with)))}, "
                     f"this run has {config_patch()!r}: use another --out or --fresh")
    with tempfile.TemporaryDirectory(prefix="lgrhp-bench-") as tmp:
        work = Path(tmp)
        for family, seed, method, mode in tqdm(jobs, desc="closed-loop runs", unit="run"):
            case = "stand" if family == "stand" else f"{family}_{seed:05d}_{method}_{mode}"
            if case in done and not args.redo:
                continue
            done[case] = stand(args.stand_seconds, work) if family == "stand" else walk(family, seed, method, mode, work)
            done[case]["config_patch"] = config_patch()
            store.write_text(json.dumps(list(done.values()), indent=1) + "\n")
    order = {("stand" if f == "stand" else f"{f}_{s:05d}_{m}_{mo}"): i for i, (f, s, m, mo) in enumerate(jobs)}
    rows = sorted((r for r in done.values() if r["case"] in order), key=lambda r: order[r["case"]])
    offline = offline_rates()
    command = f"{patch_prefix()}./lgrhp bench closed-loop {' '.join(argv or [])}".strip()
    text = (f"`{command}`\n\n## Totals\n\n{totals(rows, offline, verdicts)}\n\n"
            f"## CPU time per simulated second, by node [s/s]\n\n{cpu_table(rows)}\n\n"
            f"## Runs\n\n{table(rows, offline)}\n")
    print(text)
    (args.out / "closed_loop.md").write_text(text)
    publish("closed-loop", text, command, args.out)
    return 0
