"""Oracle inference time (``./lgrhp bench oracle``): one local objective at a time, as in a cycle.

For each family's committed oracle, the cycle starts of its data set's training terrains (the
ground truth's, read back from the shards) are fed one by one to
:func:`lgrhp_oracle.predict.predict_objective` (features in the contact-foot frame, then the
network; torch on one thread, as the oracle node runs it), after ``--warmup`` calls. Prints the
median, 90th and 99th percentile and the maximum per family. Results: ``benchmarks/oracle.{md,json}``.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from lgrhp_offline.paths import BENCHMARK_DIR
from lgrhp_offline.results import write_table


def starts_of(family: str, data_dir, limit: int):
    """[(terrain, CycleStart)] of up to ``limit`` cycles of the family's data set."""
    from lgrhp_core.terrain_gen import generate_terrain
    from lgrhp_offline.datagen import shard_starts

    out = []
    for shard in sorted((data_dir / family).glob("shard_*.npz")):
        terrain = generate_terrain(family, int(shard.stem.split("_")[1]))
        out += [(terrain, s) for _, s in sorted(shard_starts(terrain, shard).items())]
        if len(out) >= limit:
            break
    return out[:limit]


def time_family(family: str, data_dir, limit: int, warmup: int, checkpoints=None, candidates: bool = False) -> dict:
    """``candidates``: time :func:`lgrhp_oracle.predict.predict_candidates` (every member's objective,
    as ``--methods lgrhp-checked`` asks for them) instead of the one objective."""
    import time

    import torch

    from lgrhp_oracle.model import CHECKPOINT_DIR, checkpoint_path, load_oracle
    from lgrhp_oracle.predict import predict_candidates, predict_objective

    torch.set_num_threads(1)
    oracle = load_oracle(checkpoint_path(family, checkpoints or CHECKPOINT_DIR), family=family)
    predict = predict_candidates if candidates else predict_objective
    cases = starts_of(family, data_dir, limit)
    for terrain, start in cases[:warmup]:
        predict(oracle, terrain, start)
    times = []
    t_all = time.perf_counter()
    for terrain, start in cases:
        _, dt = predict(oracle, terrain, start)
        times.append(dt)
    t_ms = 1e3 * np.array(times)
    return {"family": family, "members": oracle.members, "calls": len(times), "median_ms": float(np.median(t_ms)),
            "p90_ms": float(np.percentile(t_ms, 90)), "p99_ms": float(np.percentile(t_ms, 99)),
            "max_ms": float(t_ms.max()), "wall_s": time.perf_counter() - t_all}


def main(argv: list[str] | None = None) -> int:
    from lgrhp_offline.datagen import DATA_DIR

    parser = argparse.ArgumentParser(prog="./lgrhp bench oracle", description=__doc__.split("\n\n")[0])
    parser.add_argument("--families", nargs="+", default=["CS1", "CS2", "CS2-any"])
    parser.add_argument("--calls", type=int, default=2000, help="cycle starts per family")
    parser.add_argument("--warmup", type=int, default=50)
    parser.add_argument("--data", type=Path, default=DATA_DIR)
    parser.add_argument("--checkpoints", type=Path, help="the oracles' folder (default: the committed ones)")
    parser.add_argument("--candidates", action="store_true",
                        help="time every member's objective (the candidates of --methods lgrhp-checked)")
    parser.add_argument("--out", type=Path, default=BENCHMARK_DIR)
    args = parser.parse_args(argv)
    rows = [time_family(f, args.data, args.calls, args.warmup, args.checkpoints, args.candidates) for f in args.families]
    what = "every member's objective" if args.candidates else "one objective"
    lines = [f"# Oracle inference time per cycle (features + network, one thread; {what})", "",
             "| family | networks | calls | median | p90 | p99 | max |", "| --- | --- | --- | --- | --- | --- | --- |"]
    lines += [f"| {r['family']} | {r['members']} | {r['calls']} | {r['median_ms']:.3f} ms | {r['p90_ms']:.3f} ms | "
              f"{r['p99_ms']:.3f} ms | {r['max_ms']:.3f} ms |" for r in rows]
    table = "\n".join(lines)
    write_table("oracle", table, "./lgrhp bench oracle " + " ".join(argv or []), args.out, {"rows": rows})
    return 0
