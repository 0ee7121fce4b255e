"""``./lgrhp run --summary-json FILE``: the printed summary of a run as JSON, for scripts.

Schema (``"schema": 1``); every number is finite or ``null`` (never NaN), times in seconds,
distances in metres:

- ``verdict``: ``"succeeded"`` or ``"failed"``; ``problems``: why it failed (empty if it
  succeeded); ``exit_status``: the status ``./lgrhp run`` exits with (0 succeeded, 1 the run
  failed: a fall, an episode that did not walk every step; 2 bad arguments or input, refused before
  the graph started; another value: the launcher's, a node failed).
- ``bag``, ``run_dir``: where the bag and the logs are; ``domain_id``: the run's ROS domain.
- ``terrain``: ``{"file": path}`` or ``{"family": name, "seed": n}``; ``method``,
  ``prediction_steps`` (the baseline's PH), ``sim_mode`` (``null`` with ``--no-sim``).
- ``cycles``: ``asked`` (steps to walk), ``planned``, ``online`` (on time), ``timeout``,
  ``failed``, ``compute_over_budget_mean`` / ``_max`` (a cycle's compute time / its budget).
- ``steps_walked``, ``executed_steps`` and ``fallbacks`` (the controller's step starts), ``fell``
  (the controller's verdict: its fall criterion on the recorded tracking, or its log's fall line),
  all ``null`` with ``--no-sim``.
- ``tracking``: ``com_rms_m``, ``com_max_m``, ``landing_error_max_m``, ``controller_tick_mean_s``
  (``null`` with ``--no-sim``); ``sim_time_s`` and ``real_time_factor`` (simulated over wall time, the whole run's from the
  simulator's log).
"""
from __future__ import annotations

import json
import math
from pathlib import Path

SCHEMA_VERSION = 1


def finite(value):
    """``value`` with every non-finite float (NaN, inf) replaced by None, through dicts and lists."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite(v) for v in value]
    return value


def run_summary(args, bag: Path, run_dir: Path, domain_id: int | None, cycles: int, problems: list[str],
                exit_status: int, outcome: dict | None = None) -> dict:
    """The JSON summary (see the module doc) of a finished run (``outcome``: the bag's
    :func:`lgrhp_offline.analysis.run_outcome` if already read)."""
    from lgrhp_bags.reader import BagError
    from lgrhp_offline.analysis import run_outcome

    terrain = {"file": str(Path(args.terrain).resolve())} if args.terrain else {"family": args.family, "seed": args.seed}
    out = {
        "schema": SCHEMA_VERSION, "verdict": "failed" if problems else "succeeded", "problems": list(problems),
        "exit_status": exit_status, "bag": str(bag) if bag.exists() else None, "run_dir": str(run_dir),
        "domain_id": domain_id, "terrain": terrain, "method": args.method,
        "prediction_steps": args.prediction_steps if args.method != "lgrhp" else None,
        "sim_mode": None if args.no_sim else args.sim_mode,
        "cycles": {"asked": cycles, "planned": 0, "online": 0, "timeout": 0, "failed": 0,
                   "compute_over_budget_mean": None, "compute_over_budget_max": None},
        "steps_walked": None, "executed_steps": None, "fallbacks": None, "fell": None, "tracking": None,
        "sim_time_s": None, "real_time_factor": None,
    }
    if not bag.exists():
        return finite(out)
    try:
        outcome = outcome or run_outcome(bag, run_dir, closed_loop=not args.no_sim)
        reports = outcome["reports"]
        ratios = [r.total_time_s / r.time_budget_s for r in reports if r.time_budget_s > 0]
        out["cycles"].update(planned=len(reports), online=sum(r.status_name == "ONLINE" for r in reports),
                             timeout=sum(r.status_name == "TIMEOUT" for r in reports),
                             failed=sum(r.status_name == "FAILED" for r in reports),
                             compute_over_budget_mean=sum(ratios) / len(ratios) if ratios else None,
                             compute_over_budget_max=max(ratios) if ratios else None)
        if outcome["loop"] is not None:
            loop, tracking = outcome["loop"], outcome["tracking"]
            landings = [e for _, e in tracking["landing_errors_m"]]
            out.update(steps_walked=tracking["steps_walked"], executed_steps=loop["executed"],
                       fallbacks=len(loop["fallbacks"]), fell=tracking["fell"],
                       sim_time_s=tracking["sim_time_s"], real_time_factor=tracking["real_time_factor"],
                       tracking={"com_rms_m": tracking["com_rms_m"], "com_max_m": tracking["com_max_m"],
                                 "landing_error_max_m": max(landings) if landings else None,
                                 "controller_tick_mean_s": tracking["qp_time_mean_s"]})
    except BagError as exc:
        out["problems"].append(f"the bag cannot be read: {exc}")
        out["verdict"] = "failed"
    return finite(out)


def write_summary(path: str | Path, summary: dict) -> None:
    """Write ``summary`` to ``path`` (strict JSON: a NaN left in it is an error, not a token)."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text(json.dumps(summary, indent=1, allow_nan=False) + "\n")
