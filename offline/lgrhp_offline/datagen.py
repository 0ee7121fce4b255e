"""The oracle's data set (``./lgrhp datagen``): rollouts of the 3-step-PH baseline RHP.

Terrains are sampled per family from seeds 0..N-1 and split 80% train / 20% test by seed
(seed % 5 == 4 is a test terrain). On each training terrain the 3-step-PH baseline is rolled
out offline (each cycle warm-started from the solution of two cycles before); every executed
cycle becomes one sample: the cycle's inputs in the world frame (start state, both feet and
their surfaces, the next surfaces, the goal) and the solved local objective of its executed
step (x*, p*, T*). Features in the contact-foot frame are computed from these at training
time, so the raw data does not depend on the feature spec.

One compressed shard per terrain (``<out>/<family>/shard_<seed>.npz``) makes the job
resumable: existing shards are skipped (a truncated one, or one of another spec, is set aside
as ``*.broken`` and made again). ``manifest.json`` records seeds, split, versions and
counts. Array shapes per shard with M samples and n = ``NEXT_SURFACES`` next surfaces:
x0 (M, 9), swing_foot (M,), foot_pos_w (M, 2, 3) [left, right], stand_surfaces_w (M, 2, 4, 3)
[left, right], next_surfaces_w (M, n, 4, 3), goal_com_pos_w (M, 3), target_state (M, 9),
target_contact_w (M, 3), target_durations_s (M, 3), time_budget_s (M,), solve_time_s (M,), cycle (M,).
"""
from __future__ import annotations

import argparse
import json
import platform
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lgrhp_offline.paths import DATASET_DIR as DATA_DIR
from lgrhp_oracle.features import NEXT_SURFACES

DATASET_VERSION = 1


def is_test_seed(seed: int) -> bool:
    return seed % 5 == 4


def is_validation_seed(seed: int) -> bool:
    """The terrains held out for validation (early stopping): one in eight training seeds, fixed
    by seed so that a data set grown by more seeds keeps its validation terrains."""
    return seed % 10 == 3


@dataclass(frozen=True)
class TerrainTask:
    family: str
    seed: int
    max_cycles: int


SAMPLE_COLUMNS = ("x0", "swing_foot", "foot_pos_w", "stand_surfaces_w", "next_surfaces_w", "goal_com_pos_w",
                  "target_state", "target_contact_w", "target_durations_s", "time_budget_s", "solve_time_s", "cycle")
#: each column's shape per sample (the spec a shard is checked against)
SAMPLE_SHAPES = {"x0": (9,), "swing_foot": (), "foot_pos_w": (2, 3), "stand_surfaces_w": (2, 4, 3),
                 "next_surfaces_w": (NEXT_SURFACES, 4, 3), "goal_com_pos_w": (3,), "target_state": (9,),
                 "target_contact_w": (3,), "target_durations_s": (3,), "time_budget_s": (), "solve_time_s": (),
                 "cycle": ()}


class ShardError(ValueError):
    """A data shard that cannot be used: unreadable (truncated), or of another spec."""


def read_shard(path: Path) -> dict[str, np.ndarray]:
    """A shard's columns, checked against :data:`SAMPLE_SHAPES`; raises ShardError naming the
    file and what is wrong with it."""
    import zipfile

    path = Path(path)
    try:
        with np.load(path) as d:
            cols = {k: d[k] for k in d.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise ShardError(f"data shard {path} is unreadable (truncated?): {exc}") from None
    missing = [k for k in SAMPLE_COLUMNS if k not in cols]
    if missing:
        raise ShardError(f"data shard {path} is of another spec: no column {', '.join(missing)}")
    rows = {len(v) for v in cols.values()}
    if len(rows) != 1:
        raise ShardError(f"data shard {path} has columns of different lengths {sorted(rows)}")
    if rows.pop() == 0:
        return cols  # every cycle of the rollout failed: no samples, and no shapes to check
    for k, shape in SAMPLE_SHAPES.items():
        if cols[k].shape[1:] != shape:
            raise ShardError(f"data shard {path} is of another spec: {k} has samples of shape {cols[k].shape[1:]}, "
                             f"expected {shape} (next surfaces: {NEXT_SURFACES})")
        if not np.all(np.isfinite(cols[k])):
            raise ShardError(f"data shard {path} has non-finite values in {k}")
    return cols


def finished_shard(path: Path, log=print) -> bool:
    """Whether a shard is there and usable; a broken one is set aside (renamed ``*.broken``, so
    it is made again and nothing is deleted) with a message saying why."""
    if not path.exists():
        return False
    try:
        read_shard(path)
        return True
    except ShardError as exc:
        aside = path.with_name(path.name + ".broken")
        path.rename(aside)
        log(f"{exc}; moved to {aside.name}, the terrain is rolled out again")
        return False


def episode_samples(terrain, episode) -> dict[str, list]:
    """One sample per converged cycle of an episode (lgrhp_planner.rhp.Episode), as columns."""
    from lgrhp_core import LEFT, RIGHT

    cols: dict[str, list] = {k: [] for k in SAMPLE_COLUMNS}
    for start, report, plan in zip(episode.starts, episode.reports, episode.plans):
        if plan is None:
            continue  # a failed cycle has no solution to learn from
        cols["x0"].append(start.x0)
        cols["swing_foot"].append(start.swing_foot)
        cols["foot_pos_w"].append([start.foot_pos_w[LEFT], start.foot_pos_w[RIGHT]])
        cols["stand_surfaces_w"].append([terrain.surface(start.foot_surface_ids[f]).vertices_w for f in (LEFT, RIGHT)])
        cols["next_surfaces_w"].append([terrain.surface(sid).vertices_w for sid in start.next_surface_ids[:NEXT_SURFACES]])
        cols["goal_com_pos_w"].append(start.goal_com_pos_w)
        cols["target_state"].append(plan.state(plan.executed_end_knot))
        cols["target_contact_w"].append(plan.foot_pos_w[2])
        cols["target_durations_s"].append(plan.phase_durations_s[:3])
        cols["time_budget_s"].append(start.time_budget_s)
        cols["solve_time_s"].append(report.solve_time_s)
        cols["cycle"].append(start.cycle)
    return cols


def write_shard(path: Path, cols: dict[str, list]) -> None:
    """Write sample columns atomically (a half-written shard never looks finished)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")  # not matched by shard_*.npz while it is written
    with open(tmp, "wb") as f:
        np.savez_compressed(f, **{k: np.array(v) for k, v in cols.items()})
    tmp.rename(path)


def rollout_terrain(task: TerrainTask) -> tuple[dict, dict[str, list]]:
    """Roll out the ground truth on one terrain; returns (summary, the shard's sample columns):
    the caller writes the shard, so a worker on another machine needs no shared disk."""
    import casadi  # noqa: F401 - imported first in the worker: keeps the solver's threads to itself

    from lgrhp_core.terrain_gen import generate_terrain
    from lgrhp_planner.rhp import RhpLoop
    from lgrhp_planner.to.formulation import baseline

    t0 = time.time()
    terrain = generate_terrain(task.family, task.seed)
    form = baseline(3)
    loop = RhpLoop(form, online=False, compiled=form.built())  # built once per worker, ~3 s saved per terrain
    cycles = min(task.max_cycles, terrain.episode_steps, terrain.num_steps - NEXT_SURFACES + 1)
    episode = loop.run_episode(terrain, max_cycles=cycles)
    cols = episode_samples(terrain, episode)
    return ({"family": task.family, "seed": task.seed, "samples": len(cols["cycle"]), "failed": episode.failed,
             "stop_reason": episode.stop_reason, "wall_s": time.time() - t0}, cols)


#: the families of the data set and their seed counts when neither the command nor the manifest
#: says (CS2-any, beyond the paper, only when asked for)
DEFAULT_SEEDS = {"CS1": 100, "CS2": 100, "CS2-any": 0}


def data_set_families(manifest_path: Path, given: dict[str, int | None]) -> dict[str, int]:
    """{family: seed count}: the given counts, else the manifest's, else :data:`DEFAULT_SEEDS`
    (a run for one family keeps the others' seeds in the manifest)."""
    old = json.loads(manifest_path.read_text()).get("families", {}) if manifest_path.exists() else {}
    out = {}
    for family, default in DEFAULT_SEEDS.items():
        n = given.get(family)
        n = n if n is not None else len(old[family]["seeds"]) if family in old else default
        if n:
            out[family] = n
    return out


def unlisted_shards(out_dir: Path, families: dict[str, int]) -> list[dict]:
    """Summaries of finished shards the manifest does not list (a run killed between two manifest
    writes): they are not rolled out again, so the manifest takes them from the shards."""
    manifest_path = out_dir / "manifest.json"
    listed = json.loads(manifest_path.read_text()).get("terrains", {}) if manifest_path.exists() else {}
    found = []
    for family, n in families.items():
        for seed in range(n):
            shard = out_dir / family / f"shard_{seed:05d}.npz"
            if f"{family}/{seed}" not in listed and shard.exists():
                found.append({"family": family, "seed": seed, "samples": len(read_shard(shard)["cycle"]), "failed": None,
                              "stop_reason": "listed from its shard (the run that made it was stopped)", "wall_s": None})
    return found


def ground_truth_settings() -> dict:
    """The configuration values the ground truth's plans depend on beyond the code (the contact
    margins, friction, CoM polytopes, patch-edge margin, CoM height cost, phase duration bounds): a
    data set is made under one set of them."""
    from lgrhp_core.config import load_config
    from lgrhp_planner.to.formulation import com_height_settings
    from lgrhp_planner.to.problem import edge_rise_settings

    cfg = load_config()
    contact, planner = cfg["contact"], cfg["planner"]
    height = com_height_settings(planner)
    return {"planner.com_height": height if height["weight"] > 0.0 else "off",
            "contact.friction_coefficient": float(contact["friction_coefficient"]),
            "contact.cop_margin_m": float(contact.get("cop_margin_m", 0.0)),
            "contact.friction_use_max": float(contact.get("friction_use_max", 1.0)),
            "planner.com_polytope": str(planner.get("com_polytope", "inner")),
            "planner.com_polytope_slack_m": float(planner.get("com_polytope_slack_m", 0.0)),
            "planner.foot_edge_margin_m": float(planner["foot_edge_margin_m"]),
            "planner.edge_rise_margin": edge_rise_settings(planner),
            "planner.double_support_s": [float(v) for v in planner["double_support_s"]],
            "planner.swing_s": [float(v) for v in planner["swing_s"]]}


#: what a data set made before its manifest recorded the settings was made with
SETTINGS_BEFORE_RECORDED = {"contact.friction_coefficient": 0.3, "contact.cop_margin_m": 0.0,
                            "contact.friction_use_max": 1.0, "planner.com_polytope": "inner",
                            "planner.com_polytope_slack_m": 0.0, "planner.foot_edge_margin_m": 0.0,
                            "planner.edge_rise_margin": {"per_rise": 0.0, "max_m": 0.0},
                            "planner.com_height": "off", "planner.double_support_s": [0.05, 0.5],
                            "planner.swing_s": [0.7, 1.2]}


class DataSetSettingsError(RuntimeError):
    """A data set whose ground truth was made under other settings than the configuration's."""


def check_settings(out_dir: Path, settings: dict) -> None:
    """Refuse to add to the data set in ``out_dir`` when its manifest's ground-truth settings differ
    from ``settings`` (one data set, one ground truth), naming each difference."""
    manifest_path = out_dir / "manifest.json"
    if not manifest_path.exists():
        return
    manifest = json.loads(manifest_path.read_text())
    if not manifest.get("terrains"):
        return
    # a setting the manifest does not record did not exist yet: the value before it existed
    old = {**SETTINGS_BEFORE_RECORDED, **manifest.get("ground_truth_settings", {})}
    differ = [f"{key}: {old.get(key)!r} there, {value!r} now" for key, value in settings.items() if old.get(key) != value]
    if differ:
        raise DataSetSettingsError(f"the data set {out_dir} was made under other settings ({'; '.join(differ)}): "
                                   "give another --out, or the configuration it was made with (LGRHP_CONFIG_PATCH)")


def write_manifest(out_dir: Path, families: dict[str, int], summaries: list[dict]) -> None:
    import casadi

    from lgrhp_planner.kinematics import DATA_FILE

    manifest_path = out_dir / "manifest.json"
    old = json.loads(manifest_path.read_text()) if manifest_path.exists() else {"terrains": {}}
    terrains = old.get("terrains", {})
    for s in summaries:
        terrains[f"{s['family']}/{s['seed']}"] = {k: s[k] for k in ("samples", "failed", "stop_reason", "wall_s")}
    manifest = {
        "dataset_version": DATASET_VERSION,
        "command": "./lgrhp datagen " + " ".join(f"--{f.lower()} {n}" for f, n in families.items()),
        "ground_truth": "baseline RHP with a 3-step prediction horizon, offline, warm start from two cycles before",
        "ground_truth_settings": old.get("ground_truth_settings", ground_truth_settings()) if old.get("terrains")
        else ground_truth_settings(),
        "split": "seed % 5 == 4 -> test (not rolled out here), else train",
        "next_surfaces": NEXT_SURFACES,
        "families": {f: {"seeds": list(range(n)), "test_seeds": [s for s in range(n) if is_test_seed(s)],
                         # training seeds not rolled out yet (an interrupted run: the same command resumes it)
                         "pending_training_seeds": [s for s in range(n) if not is_test_seed(s) and f"{f}/{s}" not in terrains]}
                     for f, n in families.items()},
        "versions": {"python": platform.python_version(), "casadi": casadi.__version__, "numpy": np.__version__,
                     "com_polytopes": DATA_FILE.name},
        "samples": int(sum(v["samples"] for v in terrains.values())),
        "terrains": dict(sorted(terrains.items())),
    }
    manifest_path.write_text(json.dumps(manifest, indent=1) + "\n")


def main(argv: list[str] | None = None) -> int:
    import os

    from tqdm import tqdm

    from lgrhp_offline.executors import add_executor_arguments, make_executor

    parser = argparse.ArgumentParser(prog="./lgrhp datagen", description=__doc__.split("\n\n")[0])
    for family, default in DEFAULT_SEEDS.items():
        parser.add_argument(f"--{family.lower()}", type=int, default=None,
                            help=f"{family} terrain seeds 0..N-1 (80%% train; default: as many as the data set "
                                 f"has, else {default})")
    parser.add_argument("--max-cycles", type=int, default=28)
    add_executor_arguments(parser, os.cpu_count() or 1)
    parser.add_argument("--out", type=Path, default=DATA_DIR)
    args = parser.parse_args(argv)
    try:
        check_settings(args.out, ground_truth_settings())
    except DataSetSettingsError as exc:
        print(f"lgrhp datagen: {exc}")
        return 2
    families = data_set_families(args.out / "manifest.json",
                                 {f: getattr(args, f.lower().replace("-", "_")) for f in DEFAULT_SEEDS})
    tasks = [TerrainTask(f, s, args.max_cycles) for f, n in families.items() for s in range(n)
             if not is_test_seed(s) and not finished_shard(args.out / f / f"shard_{s:05d}.npz")]
    args.out.mkdir(parents=True, exist_ok=True)
    summaries = unlisted_shards(args.out, families)
    samples = 0
    with tqdm(total=len(tasks), desc="terrains", unit="terrain") as bar:
        for summary, cols in make_executor(args.workers, args.scheduler).map_unordered(rollout_terrain, tasks):
            write_shard(args.out / summary["family"] / f"shard_{summary['seed']:05d}.npz", cols)
            summaries.append(summary)
            samples += summary["samples"]
            bar.update(1)
            bar.set_postfix(samples=samples)
            if len(summaries) % 5 == 0:
                write_manifest(args.out, families, summaries)
    write_manifest(args.out, families, summaries)
    manifest = json.loads((args.out / "manifest.json").read_text())
    print(f"data set: {manifest['samples']} samples from {len(manifest['terrains'])} training terrains in {args.out}")
    return 0


def shard_starts(terrain, shard_path: Path) -> dict:
    """The ground truth's cycle starts {cycle: lgrhp_core.cycle.CycleStart} from a terrain's shard."""
    from lgrhp_core import LEFT, RIGHT
    from lgrhp_core.cycle import CycleStart
    from lgrhp_core.terrain_gen import cycle_start_surfaces

    d = read_shard(shard_path)
    starts = {}
    for i, cycle in enumerate(d["cycle"].astype(int)):
        under, upcoming = cycle_start_surfaces(terrain, int(cycle))
        starts[int(cycle)] = CycleStart(int(cycle), int(d["swing_foot"][i]), d["x0"][i].copy(),
                                        {LEFT: d["foot_pos_w"][i, 0].copy(), RIGHT: d["foot_pos_w"][i, 1].copy()},
                                        under, upcoming, float(d["time_budget_s"][i]), d["goal_com_pos_w"][i].copy())
    return starts
