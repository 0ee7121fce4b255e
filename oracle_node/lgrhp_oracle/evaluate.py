"""Evaluation of LG-RHP against the baseline on held-out terrains (``./lgrhp evaluate``).

Each test terrain (seed % 5 == 4, or the terrain files given) is walked by LG-RHP with the
family's trained oracle and by the baseline (1-step PH on CS1, 2-step PH on CS2), both in
online mode (late cycles are TIMEOUT and the episode goes on; a FAILED cycle ends it).
Printed: cycle-wise ONLINE / TIMEOUT / FAILED rates, mean compute time against mean budget,
episodic outcome; written as JSON next to the checkpoints.

This is the first part of the paper's evaluation (Tables I, II, V); the confidence intervals
of consecutive online cycles (Table III), offline rates and plots are still to come.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from lgrhp_core.cycle import FAILED, ONLINE, TIMEOUT


def summarize(episodes: list) -> dict:
    reports = [r for ep in episodes for r in ep.reports]
    n = max(1, len(reports))
    total = np.array([r.total_time_s for r in reports]) if reports else np.zeros(1)
    budget = np.array([r.time_budget_s for r in reports]) if reports else np.ones(1)
    return {
        "cycles": len(reports),
        "online_rate": sum(r.status == ONLINE for r in reports) / n,
        "timeout_rate": sum(r.status == TIMEOUT for r in reports) / n,
        "fail_rate": sum(r.status == FAILED for r in reports) / n,
        "mean_compute_s": float(total.mean()), "mean_budget_s": float(budget.mean()),
        "mean_oracle_s": float(np.mean([r.oracle_time_s for r in reports])) if reports else 0.0,
        "episodes": len(episodes),
        "episodes_all_online": sum(all(r.status == ONLINE for r in ep.reports) and not ep.failed for ep in episodes),
        "episodes_failed": sum(ep.failed for ep in episodes),
    }


def main(argv: list[str] | None = None) -> int:
    from tqdm import tqdm

    from lgrhp_core.terrain import Terrain
    from lgrhp_core.terrain_gen import generate_terrain
    from lgrhp_oracle.datagen import is_test_seed
    from lgrhp_oracle.model import load_oracle
    from lgrhp_oracle.predict import oracle_provider
    from lgrhp_oracle.train import CHECKPOINT_DIR
    from lgrhp_planner.rhp import RhpLoop
    from lgrhp_planner.to.formulation import baseline, lgrhp

    parser = argparse.ArgumentParser(prog="./lgrhp evaluate", description=__doc__.split("\n\n")[0])
    parser.add_argument("terrains", nargs="*", type=Path, help="terrain files (default: the held-out seeds)")
    parser.add_argument("--cs1", type=int, default=100, help="CS1 seeds 0..N-1 (the test ones are used)")
    parser.add_argument("--cs2", type=int, default=100)
    parser.add_argument("--limit", type=int, default=0, help="at most this many terrains per family (0: all)")
    parser.add_argument("--max-cycles", type=int, default=28)
    parser.add_argument("--checkpoints", type=Path, default=CHECKPOINT_DIR)
    args = parser.parse_args(argv)
    if args.terrains:
        terrains = [Terrain.load(p) for p in args.terrains]
    else:
        terrains = []
        for family, n in (("CS1", args.cs1), ("CS2", args.cs2)):
            seeds = [s for s in range(n) if is_test_seed(s)]
            terrains += [generate_terrain(family, s) for s in (seeds[: args.limit] if args.limit else seeds)]
    to_lg, to_b1, to_b2 = lgrhp().build(), baseline(1).build(), baseline(2).build()
    results: dict = {}
    episodes: dict = {}
    for terrain in tqdm(terrains, desc="terrains", unit="terrain"):
        family = terrain.family if terrain.family in ("CS1", "CS2") else "CS1"
        oracle = load_oracle(args.checkpoints / f"oracle_{family}.pt", family=family)
        base = to_b1 if family == "CS1" else to_b2
        for name, loop in (("lgrhp", RhpLoop(to_lg.form, oracle_provider(oracle, terrain), online=True, compiled=to_lg)),
                           (base.form.name, RhpLoop(base.form, online=True, compiled=base))):
            ep = loop.run_episode(terrain, max_cycles=args.max_cycles)
            episodes.setdefault((family, name), []).append(ep)
    for (family, name), eps in sorted(episodes.items()):
        results[f"{family}/{name}"] = summarize(eps)
    print("| family | method | cycles | online | timeout | fail | mean compute / mean budget | mean oracle | episodes all online | episodes failed |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for key, r in results.items():
        family, name = key.split("/")
        print(f"| {family} | {name} | {r['cycles']} | {100 * r['online_rate']:.1f}% | {100 * r['timeout_rate']:.1f}% | "
              f"{100 * r['fail_rate']:.1f}% | {r['mean_compute_s']:.3f} / {r['mean_budget_s']:.3f} s "
              f"({100 * r['mean_compute_s'] / r['mean_budget_s']:.1f}%) | {1000 * r['mean_oracle_s']:.2f} ms | "
              f"{r['episodes_all_online']}/{r['episodes']} | {r['episodes_failed']}/{r['episodes']} |")
    (args.checkpoints / "evaluation.json").write_text(json.dumps(results, indent=1) + "\n")
    return 0
