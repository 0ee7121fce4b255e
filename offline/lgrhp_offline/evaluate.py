"""Evaluation of LG-RHP against the baseline on held-out terrains (``./lgrhp evaluate``).

Each test terrain (seed % 5 == 4 of the generated families, or the terrain files given) is
walked by LG-RHP with the family's trained oracle and by the baseline (1-step PH on CS1,
2-step PH on CS2), one after the other in one process, on the same episode:

- CS1 (and other families): the whole episode from the start (up to ``--max-cycles``);
- CS2: the 6 cycles around the large slope (:func:`lgrhp_core.terrain_gen.episode_window`),
  starting from the ground truth's (3-step-PH baseline, offline) state at the window's first
  cycle, cached in ``<out>/ground_truth/``.

With ``--methods ... ground-truth`` the 3-step-PH baseline (the data set's ground truth) walks each episode
too: too slow to be online, its offline episodic success is the ceiling an oracle trained on it
can reach (on CS2 some windows cannot be walked by it either), and Table V then also gives each
method's success on the episodes the ground truth walks. ``lgrhp-perfect`` is LG-RHP fed, each
cycle, the ground truth's objective solved from that cycle's start: the ceiling of any oracle.
On CS2 the episodes are also counted by where the large slope runs downhill, seen from its
foot (forward, inward, backward, outward: :func:`lgrhp_core.terrain_gen.downhill_direction`).

Online and offline: a late cycle still runs to convergence and the episode goes on (as in the
paper), so the offline episode (no deadlines) is the same sequence of solves; one rollout
gives both. Offline, a converged cycle succeeds; online it must also finish within its budget.

Tables (printed as markdown and written to ``<out>/tables.md``, ``results.json``):
I/IV cycle-wise online and offline rates, II mean compute (oracle + TO) against mean budget,
III mean and 95% confidence interval of the consecutive online cycles from an episode's start,
V episodic success (every cycle online) / timeout (converged throughout, some late) / fail.
Per-cycle and per-episode rows go to ``cycles.csv`` and ``episodes.csv``; plots of compute
time against budget per cycle, of the success rates per method and, on CS2, of the success per
downhill direction to ``*.png``.
"""
from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import numpy as np

from lgrhp_core import methods
from lgrhp_core.config import load_config
from lgrhp_core.cycle import FAILED, ONLINE, TIMEOUT, CycleStart
from lgrhp_core.methods import display_name
from lgrhp_core.terrain_gen import DOWNHILL_DIRECTIONS, downhill_direction, generate_terrain, large_slope_cycle
from lgrhp_offline.paths import EVALUATION_DIR
from lgrhp_offline.results import publish

STATUS_NAMES = {ONLINE: "ONLINE", TIMEOUT: "TIMEOUT", FAILED: "FAILED"}
#: the display names (result keys, table rows) of the ceiling and of LG-RHP
GROUND_TRUTH = display_name(methods.GROUND_TRUTH)
LG_RHP = display_name(methods.LGRHP)


def consecutive_online(episode) -> int:
    """Cycles computed online from the episode's first cycle until the first late or failed one."""
    n = 0
    for r in episode.reports:
        if r.status != ONLINE:
            break
        n += 1
    return n


def mean_ci95(values) -> tuple[float, float, float]:
    """(mean, low, high) of the 95% confidence interval of the mean (Student t)."""
    from scipy import stats

    v = np.asarray(values, dtype=float)
    if len(v) == 0:
        return float("nan"), float("nan"), float("nan")
    if len(v) == 1 or np.all(v == v[0]):
        return float(v.mean()), float(v.mean()), float(v.mean())
    low, high = stats.t.interval(0.95, len(v) - 1, loc=v.mean(), scale=stats.sem(v))
    return float(v.mean()), float(low), float(high)


def episode_outcome(episode) -> str:
    if episode.failed:
        return "fail"
    return "success" if all(r.status == ONLINE for r in episode.reports) else "timeout"


def summarize(episodes: list) -> dict:
    """The tables' numbers for one (family, method)."""
    reports = [r for ep in episodes for r in ep.reports]
    n = max(1, len(reports))
    total = np.array([r.total_time_s for r in reports] or [np.nan])
    budget = np.array([r.time_budget_s for r in reports] or [np.nan])
    outcomes = [episode_outcome(ep) for ep in episodes]
    mean, low, high = mean_ci95([consecutive_online(ep) for ep in episodes])
    return {
        "cycles": len(reports),
        "online_rate": sum(r.status == ONLINE for r in reports) / n,
        "timeout_rate": sum(r.status == TIMEOUT for r in reports) / n,
        "fail_rate": sum(r.status == FAILED for r in reports) / n,
        "offline_success_rate": sum(r.status != FAILED for r in reports) / n,
        "offline_fail_rate": sum(r.status == FAILED for r in reports) / n,
        "mean_compute_s": float(total.mean()), "mean_budget_s": float(budget.mean()),
        "mean_oracle_s": float(np.mean([r.oracle_time_s for r in reports])) if reports else 0.0,
        "max_oracle_s": float(np.max([r.oracle_time_s for r in reports])) if reports else 0.0,
        "consecutive_online_mean": mean, "consecutive_online_ci95": [low, high],
        "episodes": len(episodes),
        "episode_success_rate": outcomes.count("success") / max(1, len(episodes)),
        "episode_timeout_rate": outcomes.count("timeout") / max(1, len(episodes)),
        "episode_fail_rate": outcomes.count("fail") / max(1, len(episodes)),
    }


def format_tables(results: dict, episode_rows: list[dict] = ()) -> str:
    pct = lambda v: f"{100 * v:.1f}%"  # noqa: E731
    rows = [(key.split("/"), r) for key, r in results.items()]
    out = ["Tables I / IV: cycle-wise rates (online: converged within budget; offline: converged)", "",
           "| family | method | cycles | online | timeout | fail | offline success | offline fail |",
           "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    out += [f"| {f} | {m} | {r['cycles']} | {pct(r['online_rate'])} | {pct(r['timeout_rate'])} | {pct(r['fail_rate'])} | "
            f"{pct(r['offline_success_rate'])} | {pct(r['offline_fail_rate'])} |" for (f, m), r in rows]
    out += ["", "Table II: mean compute time (oracle + TO) against mean budget", "",
            "| family | method | mean compute | mean budget | ratio | mean oracle | max oracle |",
            "| --- | --- | --- | --- | --- | --- | --- |"]
    out += [f"| {f} | {m} | {r['mean_compute_s']:.3f} s | {r['mean_budget_s']:.3f} s | "
            f"{pct(r['mean_compute_s'] / r['mean_budget_s'])} | {1000 * r['mean_oracle_s']:.2f} ms | "
            f"{1000 * r['max_oracle_s']:.2f} ms |" for (f, m), r in rows]
    out += ["", "Table III: consecutive online cycles from an episode's start (mean, 95% CI)", "",
            "| family | method | episodes | mean | 95% CI |", "| --- | --- | --- | --- | --- |"]
    out += [f"| {f} | {m} | {r['episodes']} | {r['consecutive_online_mean']:.2f} | "
            f"[{r['consecutive_online_ci95'][0]:.2f}, {r['consecutive_online_ci95'][1]:.2f}] |" for (f, m), r in rows]
    out += ["", "Table V: episodic outcome (success: every cycle online; timeout: none failed, some late; fail)", "",
            "| family | method | episodes | success | timeout | fail |", "| --- | --- | --- | --- | --- | --- |"]
    out += [f"| {f} | {m} | {r['episodes']} | {pct(r['episode_success_rate'])} | {pct(r['episode_timeout_rate'])} | "
            f"{pct(r['episode_fail_rate'])} |" for (f, m), r in rows]
    walkable = [(f, m, r) for (f, m), r in rows if "walkable_episodes" in r]
    if walkable:
        out += ["", f"Table V on the episodes the {GROUND_TRUTH} walks offline (the ceiling of an oracle trained on it)", "",
                "| family | method | episodes | success | offline success (every cycle converged) |",
                "| --- | --- | --- | --- | --- |"]
        out += [f"| {f} | {m} | {r['walkable_episodes']} | {pct(r['walkable_success_rate'])} | "
                f"{pct(r['walkable_offline_success_rate'])} |" for f, m, r in walkable]
    by_direction = success_by_downhill(episode_rows)
    if by_direction:
        out += ["", "Table V by where the large slope runs downhill, seen from its foot (episodes succeeded / episodes;",
                "outward: away from the other foot; in brackets: the episodes without a failed cycle)", "",
                "| family | method | " + " | ".join(DOWNHILL_DIRECTIONS) + " |",
                "| --- | --- | " + " | ".join("---" for _ in DOWNHILL_DIRECTIONS) + " |"]
        out += [f"| {f} | {m} | " + " | ".join(f"{c['success']}/{c['episodes']} ({c['walked']})"
                                              for c in counts.values()) + " |"
                for (f, m), counts in by_direction.items()]
    return "\n".join(out)


def add_large_slope_columns(episode_rows: list[dict], terrains: list) -> None:
    """Give every episode row the steepest landing's slope and downhill direction
    (``large_slope_deg``, ``downhill_azimuth_deg``, ``downhill_direction``) when its terrain is of
    a family with a large slope (CS2, CS2-any); blank otherwise. A row whose terrain is not in
    ``terrains`` (kept from an earlier run by ``--merge``) has its generated terrain made again
    from its name (``<family>_<seed>``)."""
    families = load_config()["terrain"]["families"]
    geometry = {}
    known = {t.name for t in terrains}
    regenerated = []
    for row in episode_rows:
        name, family = row["terrain"], row["family"]
        if name in known or "large_slope_deg" not in families.get(family, {}):
            continue
        prefix, _, seed = name.rpartition("_")
        if prefix == family and seed.isdigit():
            regenerated.append(generate_terrain(family, int(seed)))
            known.add(name)
    for terrain in [*terrains, *regenerated]:
        if "large_slope_deg" in families.get(terrain.family, {}):
            step_index = 2 + large_slope_cycle(terrain)
            azimuth, direction = downhill_direction(terrain, step_index)
            geometry[terrain.name] = (round(terrain.surface(terrain.sequence[step_index][1]).slope_deg, 2),
                                      round(azimuth, 1), direction)
    for row in episode_rows:
        row["large_slope_deg"], row["downhill_azimuth_deg"], row["downhill_direction"] = geometry.get(row["terrain"],
                                                                                                       ("", "", ""))


def success_by_downhill(episode_rows) -> dict:
    """{(family, method): {direction: {"episodes", "success", "walked"}}} over the rows with a
    ``downhill_direction`` (``walked``: no failed cycle); empty when there are none."""
    table: dict = {}
    for row in episode_rows:
        direction = row.get("downhill_direction", "")
        if not direction:
            continue
        counts = table.setdefault((row["family"], row["method"]),
                                  {d: {"episodes": 0, "success": 0, "walked": 0} for d in DOWNHILL_DIRECTIONS})
        counts[direction]["episodes"] += 1
        counts[direction]["success"] += row["outcome"] == "success"
        counts[direction]["walked"] += row["outcome"] != "fail"
    return table


def add_walkable_rates(results: dict, episode_rows: list[dict]) -> None:
    """Per (family, method): success rates on the episodes (terrains) the ground truth walks
    without a failed cycle, when the ground truth was evaluated."""
    walked = {(r["family"], r["terrain"]) for r in episode_rows if r["method"] == GROUND_TRUTH and r["outcome"] != "fail"}
    with_truth = {r["family"] for r in episode_rows if r["method"] == GROUND_TRUTH}
    for key, res in results.items():
        family, method = key.split("/")
        for stale in ("walkable_episodes", "walkable_success_rate", "walkable_offline_success_rate"):
            res.pop(stale, None)  # merged from an earlier run's results.json
        if family not in with_truth:
            continue
        rows = [r for r in episode_rows if r["family"] == family and r["method"] == method and (family, r["terrain"]) in walked]
        res["walkable_episodes"] = len(rows)
        res["walkable_success_rate"] = sum(r["outcome"] == "success" for r in rows) / max(1, len(rows))
        res["walkable_offline_success_rate"] = sum(r["outcome"] != "fail" for r in rows) / max(1, len(rows))


def window_start(terrain, first_cycle: int, cache_dir: Path, ground_truth_to) -> CycleStart | None:
    """The ground truth's start of ``first_cycle`` (None when the ground truth fails before it);
    ``ground_truth_to()`` gives the compiled 3-step-PH TO (built only when not cached)."""
    from lgrhp_planner.rhp import RhpLoop, initial_start

    if first_cycle == 0:
        return initial_start(terrain)
    cache = cache_dir / f"{terrain.name}_cycle{first_cycle:02d}.json"
    if cache.exists():
        d = json.loads(cache.read_text())
        return CycleStart.from_dict(d) if d else None
    compiled = ground_truth_to()
    loop = RhpLoop(compiled.form, online=False, compiled=compiled)
    episode = loop.run_episode(terrain, max_cycles=first_cycle)
    start = None if episode.failed else RhpLoop.next_start(episode.starts[-1], episode.plans[-1])
    cache_dir.mkdir(parents=True, exist_ok=True)
    cache.write_text(json.dumps(start.to_dict() if start else {}) + "\n")
    return start


def evaluate_terrain(task: tuple) -> dict:
    """One terrain, each method: ``task`` = (terrain as a dict, checkpoints dir, out dir,
    max cycles, methods: a subset of :data:`lgrhp_core.methods.EVALUATED_METHODS`). Returns the episodes per method, their
    table rows, or ``skipped``."""
    import torch

    from lgrhp_core.terrain import Terrain
    from lgrhp_core.terrain_gen import episode_window
    from lgrhp_oracle.model import checkpoint_path, load_oracle, oracle_family
    from lgrhp_oracle.predict import candidate_provider, oracle_provider
    from lgrhp_planner.lookahead import CheckedLoop
    from lgrhp_planner.rhp import RhpLoop, perfect_objective_provider
    from lgrhp_planner.to.formulation import baseline, lgrhp

    torch.set_num_threads(1)
    terrain_dict, checkpoints, out, max_cycles, wanted = task
    terrain = Terrain.from_dict(terrain_dict)
    # the tables' family: the terrain's own, or CS1's for a flat or custom terrain (as its oracle)
    family = terrain.family if terrain.family in methods.PAPER_BASELINE_PREDICTION_STEPS else oracle_family(terrain.family)
    first, count = episode_window(terrain)
    last = first + min(count, max_cycles)
    start = window_start(terrain, first, Path(out) / "ground_truth", baseline(3).built)
    result = {"family": family, "terrain": terrain.name, "skipped": start is None, "episodes": {},
              "episode_rows": [], "cycle_rows": []}
    if start is None:
        return result
    loops = []
    to_lg = lgrhp().built() if {methods.LGRHP, methods.LGRHP_PERFECT, methods.LGRHP_CHECKED} & set(wanted) else None
    if {methods.LGRHP, methods.LGRHP_CHECKED} & set(wanted):
        oracle = load_oracle(checkpoint_path(oracle_family(family), checkpoints), family=oracle_family(family))
    if methods.LGRHP in wanted:
        loops.append((LG_RHP, RhpLoop(to_lg.form, oracle_provider(oracle, terrain), online=True, compiled=to_lg)))
    if methods.LGRHP_CHECKED in wanted:
        checked = CheckedLoop(to_lg.form, candidate_provider(oracle, terrain), online=True, compiled=to_lg)
        loops.append((display_name(methods.LGRHP_CHECKED), checked))
    if methods.BASELINE in wanted:
        steps = methods.paper_baseline_steps(family)
        base = baseline(steps).built()
        loops.append((display_name(methods.BASELINE, steps), RhpLoop(base.form, online=True, compiled=base)))
    if methods.GROUND_TRUTH in wanted or methods.LGRHP_PERFECT in wanted:
        truth = baseline(methods.GROUND_TRUTH_PREDICTION_STEPS).built()
    if methods.GROUND_TRUTH in wanted:
        loops.append((GROUND_TRUTH, RhpLoop(truth.form, online=True, compiled=truth)))
    if methods.LGRHP_PERFECT in wanted:
        provider = perfect_objective_provider(terrain, methods.GROUND_TRUTH_PREDICTION_STEPS, compiled=truth)
        loops.append((display_name(methods.LGRHP_PERFECT), RhpLoop(to_lg.form, provider, online=True, compiled=to_lg)))
    for name, loop in loops:
        ep = loop.run_episode(terrain, max_cycles=last, start=start)
        result["episodes"][name] = ep
        result["episode_rows"].append({"family": family, "terrain": terrain.name, "method": name, "first_cycle": first,
                                       "cycles": len(ep.reports), "outcome": episode_outcome(ep),
                                       "consecutive_online": consecutive_online(ep), "stop_reason": ep.stop_reason})
        result["cycle_rows"] += [{"family": family, "terrain": terrain.name, "method": name, "cycle": r.cycle,
                                  "status": STATUS_NAMES[r.status], "time_budget_s": r.time_budget_s,
                                  "oracle_time_s": r.oracle_time_s, "solve_time_s": r.solve_time_s,
                                  "total_time_s": r.total_time_s, "iterations": r.iterations,
                                  "message": r.message} for r in ep.reports]
    return result


def write_csv(path: Path, rows: list[dict]) -> None:
    """Every row's columns, in the order they first appear (rows merged from an older file may
    lack a newer column: empty there)."""
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(dict.fromkeys(k for row in rows for k in row)), restval="")
        writer.writeheader()
        writer.writerows(rows)


def plot(out_dir: Path, cycle_rows: list[dict], results: dict, episode_rows: list[dict] = ()) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    families = sorted({r["family"] for r in cycle_rows})
    fig, axes = plt.subplots(1, len(families), figsize=(6 * len(families), 4.5), squeeze=False)
    for ax, family in zip(axes[0], families):
        method_names = sorted({r["method"] for r in cycle_rows if r["family"] == family})
        for method, marker in zip(method_names, "o^sv"):
            rows = [r for r in cycle_rows if r["family"] == family and r["method"] == method]
            ax.scatter([r["time_budget_s"] for r in rows], [r["total_time_s"] for r in rows], s=12, marker=marker,
                       label=method, alpha=0.6)
        lim = max(r["time_budget_s"] for r in cycle_rows if r["family"] == family) * 1.1
        diagonal = np.linspace(0.2, lim, 50)  # log axis: no zero
        ax.plot(diagonal, diagonal, "k--", lw=1, label="compute = budget")
        ax.set_yscale("log")
        ax.set_xlabel("time budget [s]")
        ax.set_ylabel("compute time, oracle + TO [s]")
        ax.set_title(f"{family}: every cycle")
        ax.legend(fontsize=8)
        ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(out_dir / "compute_vs_budget.png", dpi=120)
    plt.close(fig)

    keys = list(results)
    metrics = [("online_rate", "cycles online"), ("offline_success_rate", "cycles converged"),
               ("episode_success_rate", "episodes all online"), ("episode_fail_rate", "episodes failed")]
    fig, ax = plt.subplots(figsize=(max(6, 1.6 * len(keys)), 4))
    width = 0.8 / len(metrics)
    for i, (metric, label) in enumerate(metrics):
        ax.bar(np.arange(len(keys)) + i * width, [100 * results[k][metric] for k in keys], width, label=label)
    ax.set_xticks(np.arange(len(keys)) + 0.4 - width / 2, [k.replace("/", "\n") for k in keys], fontsize=8)
    ax.set_ylabel("%")
    _save_percent_bars(plt, fig, ax, out_dir / "success_rates.png")

    by_direction = success_by_downhill(episode_rows)
    if not by_direction:
        return
    fig, ax = plt.subplots(figsize=(7, 4))
    width = 0.8 / len(by_direction)
    for i, ((family, method), counts) in enumerate(by_direction.items()):
        at = np.arange(len(DOWNHILL_DIRECTIONS)) + i * width
        walked = [100 * c["walked"] / max(1, c["episodes"]) for c in counts.values()]
        bars = ax.bar(at, walked, width, alpha=0.3)  # light: no failed cycle (offline success)
        ax.bar(at, [100 * c["success"] / max(1, c["episodes"]) for c in counts.values()], width,
               color=bars.patches[0].get_facecolor()[:3], label=f"{family} {method}")
    episodes = next(iter(by_direction.values()))
    ax.set_xticks(np.arange(len(DOWNHILL_DIRECTIONS)) + 0.4 - width / 2,
                  [f"{d}\n({episodes[d]['episodes']} episodes)" for d in DOWNHILL_DIRECTIONS])
    ax.set_xlabel("where the large slope runs downhill, seen from its foot")
    ax.set_ylabel("episodes all online (dark) / without a failed cycle (light) [%]", fontsize=8)
    _save_percent_bars(plt, fig, ax, out_dir / "success_by_downhill.png")


def _save_percent_bars(plt, fig, ax, path: Path) -> None:
    ax.set_ylim(0, 105)
    ax.legend(fontsize=8)
    ax.grid(True, axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    from tqdm import tqdm

    from lgrhp_core.terrain import Terrain
    from lgrhp_core.terrain_gen import generate_terrain
    from lgrhp_offline.datagen import is_test_seed
    from lgrhp_offline.executors import add_executor_arguments, make_executor
    from lgrhp_oracle.model import CHECKPOINT_DIR

    parser = argparse.ArgumentParser(prog="./lgrhp evaluate", description=__doc__.split("\n\n")[0])
    parser.add_argument("terrains", nargs="*", type=Path, help="terrain files (default: the held-out seeds)")
    parser.add_argument("--cs1", type=int, default=100, help="CS1 seeds 0..N-1 (the test ones are used)")
    parser.add_argument("--cs2", type=int, default=100)
    parser.add_argument("--cs2-any", type=int, default=200, help="CS2-any seeds 0..N-1 (the test ones are used)")
    parser.add_argument("--families", nargs="+", default=["CS1", "CS2", "CS2-any"])
    parser.add_argument("--limit", type=int, default=0, help="at most this many terrains per family (0: all)")
    parser.add_argument("--max-cycles", type=int, default=28)
    parser.add_argument("--checkpoints", type=Path, default=CHECKPOINT_DIR)
    parser.add_argument("--out", type=Path, default=EVALUATION_DIR)
    add_executor_arguments(parser, 1,
                           "terrains evaluated in parallel (the committed tables use 1: two workers on 2 cores "
                           "finish twice as fast but measured ~20%% longer solve times)")
    parser.add_argument("--methods", nargs="+", choices=methods.EVALUATED_METHODS,
                        default=[methods.LGRHP, methods.BASELINE],
                        help=f"ground-truth: the {GROUND_TRUTH} as well (the ceiling; ~10 s per cycle); "
                             "lgrhp-perfect: LG-RHP fed the ground truth's objective each cycle (the oracle's ceiling)")
    parser.add_argument("--merge", action="store_true",
                        help="keep the results of the other families and methods already in <out>")
    parser.add_argument("--replot", action="store_true", help="only redraw the plots from <out>/cycles.csv and results.json")
    args = parser.parse_args(argv)
    if args.replot:
        with open(args.out / "cycles.csv") as f:
            rows = [{k: (float(v) if k.endswith("_s") else v) for k, v in r.items()} for r in csv.DictReader(f)]
        with open(args.out / "episodes.csv") as f:
            episode_rows = list(csv.DictReader(f))
        plot(args.out, rows, json.loads((args.out / "results.json").read_text())["results"], episode_rows)
        return 0
    if args.terrains:
        terrains = [Terrain.load(p) for p in args.terrains]
    else:
        terrains = []
        for family, n in (("CS1", args.cs1), ("CS2", args.cs2), ("CS2-any", args.cs2_any)):
            if family in args.families:
                seeds = [s for s in range(n) if is_test_seed(s)]
                terrains += [generate_terrain(family, s) for s in (seeds[: args.limit] if args.limit else seeds)]
    args.out.mkdir(parents=True, exist_ok=True)
    tasks = [(t.to_dict(), str(args.checkpoints), str(args.out), args.max_cycles, tuple(args.methods)) for t in terrains]
    # per terrain, in the given order (the tables do not depend on which worker finished first)
    by_name = {}
    with tqdm(total=len(tasks), desc="terrains", unit="terrain") as bar:
        for result in make_executor(args.workers, args.scheduler, spawn=True).map_unordered(evaluate_terrain, tasks):
            by_name[result["terrain"]] = result
            bar.update(1)
    episodes: dict = {}
    cycle_rows, episode_rows, skipped = [], [], []
    for terrain in terrains:
        result = by_name[terrain.name]
        if result["skipped"]:
            skipped.append(terrain.name)
            continue
        for name, ep in result["episodes"].items():
            episodes.setdefault(f"{result['family']}/{name}", []).append(ep)
        episode_rows += result["episode_rows"]
        cycle_rows += result["cycle_rows"]
    results = {key: summarize(eps) for key, eps in sorted(episodes.items())}
    command = "./lgrhp evaluate " + " ".join(argv or [])
    if args.merge and (args.out / "results.json").exists():
        # keep the other (family, method) results of an earlier run (e.g. re-evaluating CS2's LG-RHP alone)
        evaluated = {(row["family"], row["method"]) for row in episode_rows}
        old = json.loads((args.out / "results.json").read_text())
        results = dict(sorted({**{k: v for k, v in old["results"].items() if tuple(k.split("/")) not in evaluated},
                               **results}.items()))
        for name, rows in (("cycles.csv", cycle_rows), ("episodes.csv", episode_rows)):
            with open(args.out / name) as f:
                kept = [r for r in csv.DictReader(f) if (r["family"], r["method"]) not in evaluated]
            rows[:0] = [{k: (float(v) if k.endswith("_s") else v) for k, v in r.items()} for r in kept]
        command = f"{old.get('command', '')}; then {command}"
    add_walkable_rates(results, episode_rows)
    add_large_slope_columns(episode_rows, terrains)
    tables = format_tables(results, episode_rows)
    print(tables)
    if skipped:
        print(f"\nskipped (the ground truth failed before the episode window): {', '.join(skipped)}")
    (args.out / "tables.md").write_text(tables + "\n")
    publish("evaluation", tables, command, args.out)
    (args.out / "results.json").write_text(json.dumps({"command": command,
                                                       "terrains": len(terrains), "skipped": skipped,
                                                       "results": results}, indent=1) + "\n")
    if cycle_rows:
        write_csv(args.out / "cycles.csv", cycle_rows)
        write_csv(args.out / "episodes.csv", episode_rows)
        plot(args.out, cycle_rows, results, episode_rows)
    print(f"\nwrote {args.out}/(tables.md, results.json, cycles.csv, episodes.csv, *.png)")
    return 0
