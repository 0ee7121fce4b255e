"""Summaries of a recorded run, read from its bag."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from lgrhp_bags.reader import BagReader
from lgrhp_offline.contact_margins import step_starts
from lgrhp_ros import topics


def cycle_reports(bag: str | Path, topic: str = topics.CYCLE_REPORT) -> list:
    """The run's cycle reports as lgrhp_core.cycle.CycleReport, in recording order."""
    from rclpy.serialization import deserialize_message

    from lgrhp_msgs.msg import CycleReport as CycleReportMsg
    from lgrhp_ros.conversions import report_from_msg

    return [report_from_msg(deserialize_message(m.data, CycleReportMsg))
            for m in BagReader(Path(bag)).messages(topics=[topic])]


def report_summary(reports: list) -> str:
    """Cycles planned, ONLINE / TIMEOUT / FAILED counts, compute time against budget."""
    if not reports:
        return "no cycle reports recorded"
    from lgrhp_core.cycle import FAILED, ONLINE, TIMEOUT

    n = len(reports)
    counts = {name: sum(r.status == s for r in reports)
              for s, name in ((ONLINE, "ONLINE"), (TIMEOUT, "TIMEOUT"), (FAILED, "FAILED"))}
    total = np.array([r.total_time_s for r in reports])
    budget = np.array([r.time_budget_s for r in reports])
    ratio = total / np.where(budget > 0, budget, np.nan)
    lines = [
        f"method {reports[0].method} ({reports[0].horizon_steps}-step horizon, {reports[0].solver})",
        f"cycles planned: {n}   " + "   ".join(f"{k}: {v} ({100 * v / n:.1f}%)" for k, v in counts.items()),
        f"compute time [s]: mean {total.mean():.3f}  median {np.median(total):.3f}  max {total.max():.3f}",
        f"time budget [s]:  mean {budget.mean():.3f}   compute / budget: mean {np.nanmean(ratio) * 100:.1f}%  "
        f"max {np.nanmax(ratio) * 100:.1f}%",
    ]
    failed = [r for r in reports if r.status == FAILED]
    if failed:
        lines.append(f"first failure: cycle {failed[0].cycle}: {failed[0].message}")
    return "\n".join(lines)


def loop_summary(bag: str | Path, reports: list | None = None) -> dict:
    """The closed loop's outcome per planned cycle: ``cycles`` [{cycle, status, deadline_s,
    ready_time_s, executed}], and the counts: ``planned``, ``on_time`` (ONLINE), ``timeouts``,
    ``failed``, ``executed`` steps, ``fallbacks`` [(t, cycle, reason)]. ``reports``: the bag's
    cycle reports if already read."""
    from lgrhp_core.cycle import EXECUTING, FAILED, FALLBACK, ONLINE, TIMEOUT

    reports = cycle_reports(bag) if reports is None else reports
    steps = step_starts(bag)
    executed_at = {}
    for s in steps:
        if s.mode == EXECUTING:
            executed_at.setdefault(s.executed_cycle, []).append(s.stamp_s)
    rows = []
    for r in reports:
        ran = any(abs(t - r.deadline_s) < 0.01 for t in executed_at.get(r.cycle, [])) if r.deadline_s else False
        rows.append({"cycle": r.cycle, "status": r.status_name, "budget_s": r.time_budget_s, "compute_s": r.total_time_s,
                     "deadline_s": r.deadline_s, "ready_time_s": r.ready_time_s, "executed": ran})
    return {
        "cycles": rows, "planned": len(reports),
        "on_time": sum(r.status == ONLINE for r in reports), "timeouts": sum(r.status == TIMEOUT for r in reports),
        "failed": sum(r.status == FAILED for r in reports), "executed": sum(s.mode == EXECUTING for s in steps),
        "fallbacks": [(s.stamp_s, s.executed_cycle, s.reason) for s in steps if s.mode == FALLBACK],
    }


def format_loop(summary: dict) -> str:
    n = summary["planned"]
    if not n:
        return "closed loop: no cycle planned"
    lines = [f"closed loop: {summary['on_time']} of {n} cycles on time ({100 * summary['on_time'] / n:.1f}%), "
             f"{summary['timeouts']} missed their deadline, {summary['failed']} failed; "
             f"{summary['executed']} steps executed, {len(summary['fallbacks'])} fallbacks"]
    lines += [f"  fallback at t = {t:.3f} s (cycle {c}): {why}" for t, c, why in summary["fallbacks"][:10]]
    return "\n".join(lines)


def fall_com_error_m() -> float:
    """The controller's fall criterion (config ``controller.fall_com_error_m``)."""
    from lgrhp_core.config import load_config

    return float(load_config()["controller"]["fall_com_error_m"])


def _messages(bag: str | Path, topic: str, msg_type):
    from rclpy.serialization import deserialize_message

    return [(m.log_time_ns, deserialize_message(m.data, msg_type)) for m in BagReader(Path(bag)).messages(topics=[topic])]


def _xyz(v) -> list[float]:
    return [v.x, v.y, v.z]


def tracking_series(bag: str | Path) -> dict[str, np.ndarray]:
    """The controller's /lgrhp/tracking_error samples as arrays (N = samples): ``t`` (N,) [s]
    simulated time, ``cycle`` (N,), ``swing_foot`` (N,), ``com``/``com_ref``/``com_err``/``ang_mom_err``
    (N, 3), ``foot_err`` (N, 2, 3) [left, right], ``contact`` (N, 2), ``qp_time_s`` (N,)."""
    from lgrhp_msgs.msg import TrackingError
    from lgrhp_ros.conversions import stamp_to_s

    rows = [m for _, m in _messages(bag, topics.TRACKING_ERROR, TrackingError)]
    return {
        "t": np.array([stamp_to_s(m.header.stamp) for m in rows]),
        "cycle": np.array([m.cycle for m in rows], dtype=int),
        "swing_foot": np.array([m.swing_foot for m in rows], dtype=int),
        "com": np.array([_xyz(m.com_pos_w) for m in rows]).reshape(-1, 3),
        "com_ref": np.array([_xyz(m.com_ref_w) for m in rows]).reshape(-1, 3),
        "com_err": np.array([_xyz(m.com_pos_err_w) for m in rows]).reshape(-1, 3),
        "ang_mom_err": np.array([_xyz(m.ang_mom_err_w) for m in rows]).reshape(-1, 3),
        "foot_err": np.array([[_xyz(m.left_foot_err_w), _xyz(m.right_foot_err_w)] for m in rows]).reshape(-1, 2, 3),
        "contact": np.array([[m.left_in_contact, m.right_in_contact] for m in rows], dtype=bool).reshape(-1, 2),
        "qp_time_s": np.array([m.qp_time_s for m in rows]),
    }


def landing_errors(series: dict) -> list[tuple[int, float]]:
    """[(cycle, |landing error| [m])] per walked step: the swing sole's distance from its planned
    landing at the last sample of the step (the end of its landing phase)."""
    out = []
    cycles = series["cycle"]
    for c in sorted(set(cycles[cycles >= 0].tolist())):
        last = np.flatnonzero(cycles == c)[-1]
        nxt = last + 1
        if nxt >= len(cycles) or cycles[nxt] == c:
            continue  # the step was not finished when the run ended
        foot = series["swing_foot"][last]
        out.append((int(c), float(np.linalg.norm(series["foot_err"][last, foot]))))
    return out


def tracking_summary(bag: str | Path) -> dict:
    """Walked steps, CoM tracking RMS, landing errors, whether the robot fell, controller time,
    and the simulator's last real-time factor."""
    from std_msgs.msg import Float64

    s = tracking_series(bag)
    walking = s["cycle"] >= 0
    com_err = np.linalg.norm(s["com_err"], axis=1)
    landings = landing_errors(s)
    rtf = _messages(bag, topics.REAL_TIME_FACTOR, Float64)
    return {
        "samples": int(len(s["t"])),
        "steps_walked": len(landings),
        "com_rms_m": float(np.sqrt(np.mean(com_err[walking] ** 2))) if walking.any() else float("nan"),
        "com_max_m": float(com_err[walking].max()) if walking.any() else float("nan"),
        "landing_errors_m": landings,
        "fell": bool((com_err > fall_com_error_m()).any()),
        "qp_time_mean_s": float(s["qp_time_s"].mean()) if len(s["t"]) else float("nan"),
        "sim_time_s": float(s["t"][-1]) if len(s["t"]) else 0.0,
        "real_time_factor": float(rtf[-1][1].data) if rtf else float("nan"),
    }


def run_outcome(bag: str | Path, run_dir: str | Path | None = None, closed_loop: bool = True) -> dict:
    """What a finished run did, read once from its bag: ``reports`` (the cycle reports), ``loop``
    (:func:`loop_summary`; None without the simulator) and ``tracking`` (:func:`tracking_summary`).
    With the run's folder ``run_dir``, ``tracking`` takes the controller's fall verdict from its log
    (:func:`controller_fell`) and the simulator's whole-run real-time factor (:func:`sim_rtf`; the
    bag's is the last window's, if any). Raises lgrhp_bags.reader.BagError for an unreadable bag."""
    reports = cycle_reports(bag)
    tracking = tracking_summary(bag)
    if run_dir is not None:
        tracking["fell"] = tracking["fell"] or controller_fell(run_dir)
        whole_run_rtf = sim_rtf(Path(run_dir) / "logs" / "sim.log")
        if np.isfinite(whole_run_rtf):
            tracking["real_time_factor"] = whole_run_rtf
    return {"reports": reports, "loop": loop_summary(bag, reports) if closed_loop else None, "tracking": tracking}


def controller_fell(run_dir: str | Path) -> bool:
    """Whether a run's controller log (``run_dir``/logs/controller.log) says the robot fell: the
    controller stops on its own fall criterion."""
    log = Path(run_dir) / "logs" / "controller.log"
    return log.exists() and "the robot fell" in log.read_text(errors="replace")


def sim_rtf(log: str | Path) -> float:
    """The whole-run real-time factor from the simulator's log (NaN if it does not say)."""
    log = Path(log)
    found = (re.findall(r"simulated [0-9.]+ s in [0-9.]+ s wall: real-time factor ([0-9.]+)", log.read_text())
             if log.exists() else [])
    return float(found[-1]) if found else float("nan")


def node_cpu_times(logs: str | Path) -> dict[str, tuple[float, float]]:
    """{node: (CPU time [s], wall time [s])} of a graph run, from the line each node writes to
    its log on the way out (``lgrhp_ros.runtime.CPU_LINE``); nodes that did not write it (killed)
    are missing."""
    from lgrhp_ros.runtime import CPU_LINE_PATTERN

    times = {}
    for log in sorted(Path(logs).glob("*.log")):
        for name, cpu_s, wall_s in CPU_LINE_PATTERN.findall(log.read_text(errors="replace")):
            times[name] = (float(cpu_s), float(wall_s))
    return times


def format_node_cpu(times: dict[str, tuple[float, float]], sim_time_s: float | None = None) -> str:
    """One line: each node's CPU time, the total, and how many cores that kept busy."""
    if not times:
        return "CPU time per node: not in the logs"
    parts = ", ".join(f"{name} {cpu:.1f}" for name, (cpu, _) in sorted(times.items(), key=lambda e: -e[1][0]))
    total = sum(cpu for cpu, _ in times.values())
    wall = max((w for _, w in times.values() if np.isfinite(w)), default=float("nan"))
    line = f"CPU time per node [s]: {parts}; total {total:.1f} s"
    if np.isfinite(wall) and wall > 0:
        line += f" in {wall:.1f} s wall ({total / wall:.2f} cores busy)"
    if sim_time_s:
        line += f", {total / sim_time_s:.2f} s per simulated second"
    return line


def _finite(value: float, spec: str) -> str:
    """``value`` formatted, or "-" when it is not a number (nothing was measured)."""
    return format(value, spec) if np.isfinite(value) else "-"


def format_tracking(summary: dict) -> str:
    if not summary["samples"]:
        return "no tracking errors recorded (no controller in this run)"
    land = summary["landing_errors_m"]
    worst = max((e for _, e in land), default=float("nan"))
    return "\n".join([
        f"steps walked: {summary['steps_walked']}   robot fell: {'YES' if summary['fell'] else 'no'}   "
        f"simulated {summary['sim_time_s']:.2f} s, real-time factor {_finite(summary['real_time_factor'], '.2f')}",
        f"CoM tracking: RMS {_finite(1000 * summary['com_rms_m'], '.1f')} mm, "
        f"max {_finite(1000 * summary['com_max_m'], '.1f')} mm",
        "foot landing error [mm]: " + (", ".join(f"{1000 * e:.1f}" for _, e in land) or "-")
        + (f"   (worst {1000 * worst:.1f})" if land else ""),
        f"controller: {1000 * summary['qp_time_mean_s']:.2f} ms per tick (wall)",
    ])


def bag_report(bag: str | Path, out_dir: str | Path) -> str:
    """The paper-style tables of a run and its plots (planned against tracked CoM, landing error
    per step, compute time against budget per cycle, and per step the stance feet's centre of
    pressure in their soles and their friction use, :mod:`lgrhp_offline.contact_margins`)
    written to ``out_dir``; returns the text."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    reports = cycle_reports(bag)
    names = {0: "ONLINE", 1: "TIMEOUT", 2: "FAILED"}
    lines = ["## Cycles", "", report_summary(reports), "",
             "| cycle | status | budget [s] | oracle [s] | solve [s] | total [s] | total / budget | iterations |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    lines += [f"| {r.cycle} | {names.get(r.status, r.status)} | {r.time_budget_s:.3f} | {r.oracle_time_s:.4f} | "
              f"{r.solve_time_s:.3f} | {r.total_time_s:.3f} | {100 * r.total_time_s / max(r.time_budget_s, 1e-9):.1f}% | "
              f"{r.iterations} |" for r in reports]
    loop = loop_summary(bag, reports)
    if any(row["deadline_s"] for row in loop["cycles"]):
        lines += ["", "## Closed loop", "", format_loop(loop), "",
                  "| cycle | status | deadline [s] | plan ready [s] | executed |", "| --- | --- | --- | --- | --- |"]
        lines += [f"| {row['cycle']} | {row['status']} | {row['deadline_s']:.3f} | "
                  f"{row['ready_time_s']:.3f} | {'yes' if row['executed'] else 'no'} |" for row in loop["cycles"]]
    summary = tracking_summary(bag)
    lines += ["", "## Tracking", "", format_tracking(summary)]
    if summary["landing_errors_m"]:
        lines += ["", "| step (cycle) | landing error [mm] |", "| --- | --- |"]
        lines += [f"| {c} | {1000 * e:.1f} |" for c, e in summary["landing_errors_m"]]
    from lgrhp_offline import contact_margins

    margins = contact_margins.step_margins(bag)
    mu = contact_margins.world_friction_coefficient()
    if margins:
        minima = contact_margins.margin_minima(margins)
        lines += ["", "## Contact margins", "",
                  f"Per executed step, over the loaded feet (normal force >= {contact_margins.LOADED_FRACTION:.0%} of the "
                  f"weight): the centre of pressure's distance to the sole's nearest edge, and the friction use "
                  f"|f_t| / (mu f_n) against the world's mu = {mu} (1: the foot slides). Planned: the executed "
                  f"plans' corner forces; measured: the simulator's foot wrenches.", "",
                  contact_margins.format_minima(minima), "", contact_margins.margins_table(margins)]
    text = "\n".join(lines)
    (out_dir / "report.md").write_text(text + "\n")
    if margins:
        contact_margins.plot_margins(margins, out_dir, mu, contact_margins.configured_margins())

    s = tracking_series(bag)
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for i, (ax, axis) in enumerate(zip(axes, "xyz")):
        ax.plot(s["t"], s["com_ref"][:, i], "k--", lw=1, label="planned")
        ax.plot(s["t"], s["com"][:, i], lw=1.2, label="tracked")
        ax.set_ylabel(f"CoM {axis} [m]")
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("simulated time [s]")
    fig.tight_layout()
    fig.savefig(out_dir / "com_tracking.png", dpi=120)
    plt.close(fig)

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 3.5))
    land = summary["landing_errors_m"]
    ax1.bar([c for c, _ in land], [1000 * e for _, e in land])
    ax1.axhline(30, color="r", ls="--", lw=1, label="3 cm target")
    ax1.set_xlabel("step (cycle)")
    ax1.set_ylabel("foot landing error [mm]")
    ax1.legend(fontsize=8)
    ax2.bar([r.cycle - 0.2 for r in reports], [r.time_budget_s for r in reports], 0.4, label="budget")
    ax2.bar([r.cycle + 0.2 for r in reports], [r.total_time_s for r in reports], 0.4, label="compute (oracle + TO)")
    ax2.set_xlabel("cycle")
    ax2.set_ylabel("[s]")
    ax2.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out_dir / "steps_and_cycles.png", dpi=120)
    plt.close(fig)
    return text
