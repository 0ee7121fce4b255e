"""LG-RHP rollouts with an oracle, offline, on a training terrain's episode window (shared by
the incremental scheme and the choice among training seeds)."""
from __future__ import annotations

from pathlib import Path

from lgrhp_offline.datagen import is_test_seed, is_validation_seed, shard_starts


def window_rollout(family: str, seed: int, checkpoint: Path, data_dir: Path, whole_window: bool = False,
                   checked: bool = False):
    """LG-RHP with the oracle ``checkpoint``, offline, on a training terrain's episode window from
    the ground truth's start, as far as the ground truth itself got (``whole_window``: to the
    window's end, as the evaluation walks it). ``checked``: LG-RHP with the next-step check
    (:class:`lgrhp_planner.lookahead.CheckedLoop`; success then also needs every cycle on time).
    Returns (terrain, ground-truth starts {cycle: CycleStart}, summary dict, Episode or None
    when the ground truth never reached the window)."""
    import casadi  # noqa: F401 - first in the worker, as in datagen
    import torch

    from lgrhp_core.cycle import ONLINE
    from lgrhp_core.terrain_gen import episode_window, generate_terrain
    from lgrhp_oracle.model import load_oracle
    from lgrhp_oracle.predict import candidate_provider, oracle_provider
    from lgrhp_planner.lookahead import CheckedLoop
    from lgrhp_planner.rhp import RhpLoop
    from lgrhp_planner.to.formulation import lgrhp

    torch.set_num_threads(1)
    terrain = generate_terrain(family, seed)
    ground_truth = shard_starts(terrain, Path(data_dir) / family / f"shard_{seed:05d}.npz")
    first, count = episode_window(terrain)
    summary = {"family": family, "seed": seed, "window": [first, count]}
    if first not in ground_truth:
        summary.update(skipped=f"the ground truth never reached cycle {first}")
        return terrain, ground_truth, summary, None
    last = first + count if whole_window else min(first + count, max(ground_truth) + 1)  # where the ground truth stopped
    oracle = load_oracle(Path(checkpoint), family=family)
    to = lgrhp().built()
    if checked:
        loop = CheckedLoop(to.form, candidate_provider(oracle, terrain), online=True, compiled=to)
    else:
        loop = RhpLoop(to.form, oracle_provider(oracle, terrain), online=False, compiled=to)
    episode = loop.run_episode(terrain, max_cycles=last, start=ground_truth[first])
    on_time = not checked or all(r.status == ONLINE for r in episode.reports)  # offline: converged is ONLINE
    summary.update(success=not episode.failed and on_time, walked=not episode.failed,
                   cycles=len(episode.reports), stop_reason=episode.stop_reason,
                   ground_truth_walks=first + count - 1 in ground_truth)
    return terrain, ground_truth, summary, episode



def _validation_window(task: tuple) -> dict:
    family, seed, checkpoint, data_dir, checked = task
    return window_rollout(family, seed, Path(checkpoint), Path(data_dir), whole_window=True, checked=checked)[2]


def validation_episodes(checkpoint: Path, family: str, data_dir: Path, workers: int, scheduler: str | None = None,
                        checked: bool = False) -> dict:
    """The oracle's LG-RHP episodes on the validation terrains (training seeds held out by
    :func:`lgrhp_offline.datagen.is_validation_seed`), each walked to the end of its window as the
    evaluation does: {"episodes", "succeeded", "walked" (no cycle failed), "ground_truth_walks"}.
    ``checked``: with the next-step check, whose success also needs every cycle on time."""
    from tqdm import tqdm

    from lgrhp_offline.executors import make_executor

    tasks = [(family, s, str(checkpoint), str(data_dir), checked)
             for s in training_seeds(data_dir, family) if is_validation_seed(s)]
    rolled = []
    with tqdm(total=len(tasks), desc=f"{family} validation episodes", unit="terrain") as bar:
        for summary in make_executor(workers, scheduler, spawn=True).map_unordered(_validation_window, tasks):
            if "success" in summary:
                rolled.append(summary)
            bar.update(1)
    return {"episodes": len(rolled), "succeeded": sum(r["success"] for r in rolled),
            "walked": sum(r["walked"] for r in rolled), "ground_truth_walks": sum(r["ground_truth_walks"] for r in rolled)}


def training_seeds(data_dir: Path, family: str) -> list[int]:
    return sorted(int(p.stem.split("_")[1]) for p in (Path(data_dir) / family).glob("shard_*.npz")
                  if not is_test_seed(int(p.stem.split("_")[1])))

