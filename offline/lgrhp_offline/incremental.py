"""The incremental training scheme (``./lgrhp incremental``), the paper's Table VI.

Iteration 0 is the oracle trained on the ground-truth data set (``./lgrhp train``). Each
iteration i:

1. rolls out LG-RHP with oracle i, offline, on every training terrain of the family (the
   evaluated episode: from the ground truth's start of the episode window,
   :func:`lgrhp_core.terrain_gen.episode_window`) and records the episodic success rate;
2. for each failed episode, restarts from the LG-RHP rollout's state 1, 2 and 3 cycles before
   the failed cycle and computes recovery cycles with the 3-step-PH baseline (the ground
   truth's planner) until the state is back on the ground-truth trajectory (CoM position
   within ``BACK_ON_TRACK_POS_M``, velocity within ``BACK_ON_TRACK_VEL_MPS`` of the ground
   truth's start of the same cycle) or ``MAX_RECOVERY_CYCLES`` cycles are planned;
3. trains oracle i+1 from scratch on the ground-truth data plus every recovery so far.

It stops when an iteration's success rate does not improve on the best so far (or after
``--iterations``); the best oracle becomes ``data/checkpoints/oracle_<family>.pt``.
Everything lands in ``data/incremental/<family>/iter_XX/`` (checkpoint, one JSON per rollout,
one recovery shard per terrain), so an interrupted run resumes where it stopped.
"""
from __future__ import annotations

import argparse
import json
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lgrhp_offline.datagen import DATA_DIR, episode_samples, write_shard
from lgrhp_offline.executors import add_executor_arguments
from lgrhp_offline.paths import INCREMENTAL_DIR
from lgrhp_offline.results import publish
from lgrhp_offline.rollouts import training_seeds, window_rollout
from lgrhp_oracle.model import CHECKPOINT_DIR, checkpoint_path

BACK_ON_TRACK_POS_M = 0.02
BACK_ON_TRACK_VEL_MPS = 0.05
MAX_RECOVERY_CYCLES = 5
RECOVERY_STARTS_BEFORE_FAILURE = (1, 2, 3)


@dataclass(frozen=True)
class RolloutTask:
    family: str
    seed: int
    checkpoint: str
    iteration_dir: str
    data_dir: str


def back_on_track(x0: np.ndarray, ground_truth_x0: np.ndarray) -> bool:
    return (np.linalg.norm(x0[0:3] - ground_truth_x0[0:3]) < BACK_ON_TRACK_POS_M
            and np.linalg.norm(x0[3:6] - ground_truth_x0[3:6]) < BACK_ON_TRACK_VEL_MPS)


def recovery_episode(terrain, start, ground_truth: dict, loop):
    """Baseline cycles from ``start`` until back on the ground truth; an Episode."""
    from lgrhp_planner.rhp import Episode, RhpLoop

    episode, history = Episode(), []
    while len(episode.reports) < MAX_RECOVERY_CYCLES and start.cycle < terrain.episode_steps:
        report, result = loop.run_cycle(terrain, start, history[-2] if len(history) >= 2 else None)
        episode.starts.append(start)
        episode.reports.append(report)
        episode.plans.append(result.plan if result is not None and result.converged else None)
        history.append(result)
        if episode.plans[-1] is None:
            episode.stop_reason = "the baseline failed too"
            break
        start = RhpLoop.next_start(start, episode.plans[-1])
        gt = ground_truth.get(start.cycle)
        if gt is None or back_on_track(start.x0, gt.x0):
            episode.stop_reason = "back on the ground truth"
            break
    return episode


def rollout_and_recover(task: RolloutTask) -> tuple[dict, dict | None]:
    """One training terrain: the LG-RHP rollout and, if it failed, its recovery cycles.
    Returns (summary, the recovery samples' columns or None); the caller writes them
    (:func:`_finish`). The worker reads the checkpoint and the data set from their paths."""
    from lgrhp_planner.rhp import RhpLoop
    from lgrhp_planner.to.formulation import baseline

    t0 = time.time()
    terrain, ground_truth, summary, episode = window_rollout(task.family, task.seed, Path(task.checkpoint),
                                                             Path(task.data_dir))
    if episode is None:
        return summary, None
    cols = None
    if episode.failed:
        base = baseline(3).built()
        loop = RhpLoop(base.form, online=False, compiled=base)
        failed_at = len(episode.reports) - 1
        recoveries = []
        for back in RECOVERY_STARTS_BEFORE_FAILURE:
            if failed_at - back < 0:
                break
            rec = recovery_episode(terrain, episode.starts[failed_at - back], ground_truth, loop)
            recoveries.append(rec)
        parts = [episode_samples(terrain, rec) for rec in recoveries]
        cols = {k: [v for p in parts for v in p[k]] for k in parts[0]} if parts else None
        summary.update(recovery_samples=len(cols["cycle"]) if cols else 0,
                       recovery_stops=[rec.stop_reason for rec in recoveries])
    summary["wall_s"] = time.time() - t0
    return summary, cols


def _finish(it_dir: Path, summary: dict, cols: dict | None) -> dict:
    seed = int(summary["seed"])
    if cols and cols["cycle"]:
        write_shard(it_dir / "recovery" / f"shard_{seed:05d}.npz", cols)
    out = it_dir / "rollouts" / f"{seed:05d}.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(summary) + "\n")  # written last: its presence marks the task done
    return summary


def train_iteration(family: str, data_dir: Path, family_dir: Path, iteration: int, epochs: int) -> Path:
    """Oracle ``iteration`` from the ground truth plus the recoveries of iterations < it."""
    from lgrhp_offline.train import load_samples, samples_from_shards, train
    from lgrhp_oracle.model import manifest_hash

    it_dir = family_dir / f"iter_{iteration:02d}"
    ckpt = it_dir / "oracle.pt"
    if ckpt.exists():
        return ckpt
    x, y, groups = load_samples(data_dir, family)
    shards = sorted(p for i in range(iteration) for p in (family_dir / f"iter_{i:02d}" / "recovery").glob("shard_*.npz"))
    manifest = {"base_data_manifest_hash": manifest_hash(data_dir / "manifest.json"),
                "recovery_shards": [str(p.relative_to(family_dir)) for p in shards], "ground_truth_samples": int(len(y))}
    if shards:
        xr, yr, gr = samples_from_shards(shards)
        x, y, groups = np.concatenate([x, xr]), np.concatenate([y, yr]), np.concatenate([groups, gr])
    manifest["samples"] = int(len(y))
    it_dir.mkdir(parents=True, exist_ok=True)
    (it_dir / "manifest.json").write_text(json.dumps(manifest, indent=1) + "\n")
    oracle, _ = train(x, y, groups, family, it_dir / "manifest.json", epochs=epochs)
    oracle.metadata["incremental_iteration"] = iteration
    oracle.metadata["mirror_augmented"] = True
    oracle.save(ckpt)
    return ckpt


def run_iteration(family: str, data_dir: Path, it_dir: Path, workers: int, limit: int = 0,
                  scheduler: str | None = None) -> dict:
    from tqdm import tqdm

    from lgrhp_offline.executors import make_executor

    seeds = training_seeds(data_dir, family)
    seeds = seeds[:limit] if limit else seeds
    done = {int(p.stem) for p in (it_dir / "rollouts").glob("*.json")}
    tasks = [RolloutTask(family, s, str(it_dir / "oracle.pt"), str(it_dir), str(data_dir)) for s in seeds if s not in done]
    with tqdm(total=len(seeds), initial=len(seeds) - len(tasks), desc=f"{family} {it_dir.name}", unit="terrain") as bar:
        for summary, cols in make_executor(workers, scheduler, spawn=True).map_unordered(rollout_and_recover, tasks):
            _finish(it_dir, summary, cols)
            bar.update(1)
    rollouts = [json.loads(p.read_text()) for p in sorted((it_dir / "rollouts").glob("*.json"))]
    rolled = [r for r in rollouts if "success" in r]
    return {"iteration": int(it_dir.name.split("_")[1]), "terrains": len(rolled),
            "episodes_succeeded": sum(r["success"] for r in rolled),
            "success_rate": sum(r["success"] for r in rolled) / max(1, len(rolled)),
            "recovery_samples": sum(r.get("recovery_samples", 0) for r in rolled),
            "skipped": len(rollouts) - len(rolled)}


def write_table(family_dir: Path, rows: list[dict]) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lines = ["| iteration | training terrains | episodes succeeded | success rate | recovery samples added |",
             "| --- | --- | --- | --- | --- |"]
    lines += [f"| {r['iteration']} | {r['terrains']} | {r['episodes_succeeded']} | {100 * r['success_rate']:.1f}% | "
              f"{r['recovery_samples']} |" for r in rows]
    table = "\n".join(lines)
    (family_dir / "table_vi.md").write_text(table + "\n")
    publish(f"incremental-{family_dir.name}", table, f"./lgrhp incremental --families {family_dir.name}", family_dir)
    (family_dir / "table_vi.json").write_text(json.dumps(rows, indent=1) + "\n")
    fig, ax = plt.subplots(figsize=(5, 3))
    ax.plot([r["iteration"] for r in rows], [100 * r["success_rate"] for r in rows], "o-")
    ax.set_xlabel("incremental training iteration")
    ax.set_ylabel("episodic success on training terrains [%]")
    ax.set_title(family_dir.name)
    ax.grid(True)
    fig.tight_layout()
    fig.savefig(family_dir / "table_vi.png", dpi=120)
    plt.close(fig)
    return table


def main(argv: list[str] | None = None) -> int:
    import os

    parser = argparse.ArgumentParser(prog="./lgrhp incremental", description=__doc__.split("\n\n")[0])
    parser.add_argument("--families", nargs="+", default=["CS2-any", "CS1"])
    parser.add_argument("--iterations", type=int, default=4, help="at most this many retrainings")
    parser.add_argument("--epochs", type=int, default=300)
    parser.add_argument("--limit", type=int, default=0, help="only the first N training terrains (0: all)")
    add_executor_arguments(parser, os.cpu_count() or 1)
    parser.add_argument("--data", type=Path, default=DATA_DIR)
    parser.add_argument("--out", type=Path, default=INCREMENTAL_DIR)
    parser.add_argument("--checkpoints", type=Path, default=CHECKPOINT_DIR)
    args = parser.parse_args(argv)
    for family in args.families:
        family_dir = args.out / family
        first = family_dir / "iter_00" / "oracle.pt"
        if not first.exists():
            first.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy(checkpoint_path(family, args.checkpoints), first)
        rows: list[dict] = []
        for iteration in range(args.iterations + 1):
            it_dir = family_dir / f"iter_{iteration:02d}"
            train_iteration(family, args.data, family_dir, iteration, args.epochs)
            rows.append(run_iteration(family, args.data, it_dir, args.workers, args.limit, args.scheduler))
            print(write_table(family_dir, rows), flush=True)
            best = max(rows[:-1], key=lambda r: r["success_rate"], default=None)
            if best is not None and rows[-1]["success_rate"] <= best["success_rate"]:
                break  # no improvement
            if rows[-1]["recovery_samples"] == 0:
                break  # nothing left to learn from
        best = max(rows, key=lambda r: r["success_rate"])
        chosen = family_dir / f"iter_{best['iteration']:02d}" / "oracle.pt"
        if best["iteration"] > 0:
            shutil.copy(chosen, checkpoint_path(family, args.checkpoints))
            from lgrhp_oracle.model import load_oracle

            meta = load_oracle(chosen).metadata
            checkpoint_path(family, args.checkpoints, ".json").write_text(json.dumps(meta, indent=1) + "\n")
        print(f"{family}: best iteration {best['iteration']} ({100 * best['success_rate']:.1f}% of training episodes); "
              f"oracle: {checkpoint_path(family, args.checkpoints)}")
    return 0
