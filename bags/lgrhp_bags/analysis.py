"""Summaries of a recorded run, read from its bag."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from lgrhp_bags.reader import BagReader


def cycle_reports(bag: str | Path, topic: str = "/lgrhp/cycle_report") -> list:
    """The run's cycle reports as lgrhp_core.cycle.CycleReport, in recording order."""
    from lgrhp_core.ros_conversions import report_from_msg
    from lgrhp_msgs.msg import CycleReport as CycleReportMsg
    from rclpy.serialization import deserialize_message

    return [report_from_msg(deserialize_message(m.data, CycleReportMsg))
            for m in BagReader(Path(bag)).messages(topics=[topic])]


def report_summary(reports: list) -> str:
    """Cycles planned, ONLINE / TIMEOUT / FAILED counts, compute time against budget."""
    if not reports:
        return "no cycle reports recorded"
    from lgrhp_core.cycle import FAILED, ONLINE, TIMEOUT

    n = len(reports)
    counts = {name: sum(r.status == s for r in reports) for s, name in ((ONLINE, "ONLINE"), (TIMEOUT, "TIMEOUT"), (FAILED, "FAILED"))}
    total = np.array([r.total_time_s for r in reports])
    budget = np.array([r.time_budget_s for r in reports])
    ratio = total / np.where(budget > 0, budget, np.nan)
    lines = [
        f"method {reports[0].method} ({reports[0].horizon_steps}-step horizon, {reports[0].solver})",
        f"cycles planned: {n}   " + "   ".join(f"{k}: {v} ({100 * v / n:.1f}%)" for k, v in counts.items()),
        f"compute time [s]: mean {total.mean():.3f}  median {np.median(total):.3f}  max {total.max():.3f}",
        f"time budget [s]:  mean {budget.mean():.3f}   compute / budget: mean {np.nanmean(ratio) * 100:.1f}%  max {np.nanmax(ratio) * 100:.1f}%",
    ]
    failed = [r for r in reports if r.status == FAILED]
    if failed:
        lines.append(f"first failure: cycle {failed[0].cycle}: {failed[0].message}")
    return "\n".join(lines)
