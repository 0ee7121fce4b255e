"""Contact margins of a recorded run: each loaded foot's centre of pressure (CoP) against its
sole's edges and its friction use against the world's cone, planned (the executed plans'
corner forces) and measured (the simulator's foot wrenches), per executed step.

Definitions (the same for plan and measurement, and the ones the margins in the config use):

- **CoP margin** [m]: the distance from the foot's CoP to the nearest edge of its sole
  rectangle (the URDF's box, ``lgrhp_core.talos``), in the sole frame; negative outside.
- **Friction use**: |f_t| / (mu f_n) of the foot's total force, tangent and normal to its sole,
  with mu the world's friction coefficient (``sim.friction_coefficient``, MuJoCo's); 1 is
  the cone's boundary (the foot slides).
- A foot counts as **loaded** while its normal force is at least ``LOADED_FRACTION`` of the
  robot's weight (below it the CoP of a foot that is landing or lifting off means nothing); a
  measured sample also needs the executed plan to have the foot on the ground then, outside the
  controller's force ramp (``controller.force_ramp_s``) after a touch-down and before a
  lift-off: the impact of a landing foot is not its stance.

Frames: a planned foot's frame is its corners' (centre, x from heel to toe, y to the left);
a measured one is the sole frame the simulator expresses the wrench in
(``/lgrhp/foot_wrenches/*``: force, and torque about the sole frame's origin, which sits
``FootGeometry.sole_to_box_bottom_m`` above the contact plane).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lgrhp_core import FOOT_NAMES, LEFT, RIGHT

#: a foot is loaded from this share of the robot's weight on
LOADED_FRACTION = 0.1


@dataclass
class FootSeries:
    """Samples of one foot: ``t`` (N,) [s] simulated time, ``cop`` (N, 2) [m] sole frame,
    ``normal_n`` (N,) [N], ``friction_ratio`` (N,) |f_t| / f_n, ``margin_m`` (N,)."""

    t: np.ndarray
    cop: np.ndarray
    normal_n: np.ndarray
    friction_ratio: np.ndarray
    margin_m: np.ndarray


@dataclass
class StepMargins:
    """One executed step (cycle): the smallest CoP margins [m] and largest friction uses of its
    loaded feet, planned and measured (NaN: no loaded sample), and which foot and time they were."""

    cycle: int
    start_s: float
    end_s: float
    planned_cop_margin_m: float = float("nan")
    measured_cop_margin_m: float = float("nan")
    planned_friction_use: float = float("nan")
    measured_friction_use: float = float("nan")
    measured_cop_foot: int = -1
    measured_cop_time_s: float = float("nan")
    planned: dict = field(default_factory=dict)   # {foot: FootSeries} over the step's knots
    measured: dict = field(default_factory=dict)  # {foot: FootSeries} over the step's samples


def sole_half_size() -> np.ndarray:
    """(half length, half width) [m] of the sole rectangle, from the Talos model."""
    from lgrhp_core.talos import load_talos

    foot = load_talos().foot
    return np.array([foot.length_m / 2, foot.width_m / 2])


def world_friction_coefficient() -> float:
    """The world's (the simulator's) friction coefficient."""
    from lgrhp_core.config import load_config

    return float(load_config()["sim"]["friction_coefficient"])


def cop_margin(cop: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Distance [m] of each CoP (N, 2) (sole frame, centred) to the nearest edge of the
    rectangle of half sizes ``half`` (2,); negative outside."""
    return np.min(half[None, :] - np.abs(cop), axis=1)


def planned_foot_series(plan, start_s: float, foot: int, half: np.ndarray, weight_n: float) -> FootSeries:
    """The executed step's knots of ``plan`` (lgrhp_core.plan.Plan) for ``foot``, loaded knots
    only. The foot frame comes from its 4 corners (front-left, rear-left, rear-right,
    front-right), so inset contact points give the same frame as the sole's."""
    end = plan.executed_end_knot
    pos = plan.contact_pos_w[:end, 4 * foot:4 * foot + 4]      # (K, 4, 3)
    force = plan.contact_force_w[:end, 4 * foot:4 * foot + 4]  # (K, 4, 3)
    centre = pos.mean(axis=1)
    x_axis = (pos[:, 0] + pos[:, 3] - pos[:, 1] - pos[:, 2]) / 2
    y_axis = (pos[:, 0] + pos[:, 1] - pos[:, 2] - pos[:, 3]) / 2
    x_axis /= np.maximum(np.linalg.norm(x_axis, axis=1, keepdims=True), 1e-12)
    y_axis -= np.sum(y_axis * x_axis, axis=1, keepdims=True) * x_axis
    y_axis /= np.maximum(np.linalg.norm(y_axis, axis=1, keepdims=True), 1e-12)
    normal = np.cross(x_axis, y_axis)
    fn_corner = np.einsum("kij,kj->ki", force, normal)         # (K, 4)
    total = force.sum(axis=1)                                  # (K, 3)
    fn = fn_corner.sum(axis=1)
    loaded = fn >= LOADED_FRACTION * weight_n
    safe = np.where(loaded, fn, 1.0)
    cop_w = np.einsum("ki,kij->kj", fn_corner, pos) / safe[:, None]
    rel = cop_w - centre
    cop = np.stack([np.sum(rel * x_axis, axis=1), np.sum(rel * y_axis, axis=1)], axis=1)
    tangent = total - fn[:, None] * normal
    ratio = np.linalg.norm(tangent, axis=1) / safe
    t = start_s + plan.knot_times_s[:end]
    return FootSeries(t[loaded], cop[loaded], fn[loaded], ratio[loaded], cop_margin(cop[loaded], half))


def measured_foot_series(samples: list[tuple[float, np.ndarray]], half: np.ndarray, sole_height_m: float,
                         weight_n: float) -> FootSeries:
    """Loaded samples of one foot's wrenches [(t, (6,) force, torque about the sole frame's
    origin, sole axes)]."""
    if not samples:
        empty = np.zeros(0)
        return FootSeries(empty, np.zeros((0, 2)), empty, empty, empty)
    t = np.array([s for s, _ in samples])
    w = np.array([v for _, v in samples])
    fx, fy, fz, tx, ty = w[:, 0], w[:, 1], w[:, 2], w[:, 3], w[:, 4]
    loaded = fz >= LOADED_FRACTION * weight_n
    safe = np.where(loaded, fz, 1.0)
    # the CoP on the contact plane, sole_height_m below the origin the torque is taken about
    cop = np.stack([(-ty - sole_height_m * fx) / safe, (tx - sole_height_m * fy) / safe], axis=1)
    ratio = np.hypot(fx, fy) / safe
    return FootSeries(t[loaded], cop[loaded], fz[loaded], ratio[loaded], cop_margin(cop[loaded], half))


def planned_stance_intervals(plan, start_s: float, foot: int, ramp_s: float) -> list[tuple[float, float]]:
    """[(from, to)] [s] of the executed step when ``plan`` has ``foot`` on the ground, less
    ``ramp_s`` after a touch-down and before a lift-off inside the step."""
    end = plan.executed_end_knot
    in_contact = plan.contact_surface_ids[:end, foot] >= 0
    times = start_s + plan.knot_times_s[:end + 1]
    out, k = [], 0
    while k < end:
        if not in_contact[k]:
            k += 1
            continue
        first = k
        while k < end and in_contact[k]:
            k += 1
        a, b = times[first], times[k]
        a += ramp_s if first > 0 else 0.0
        b -= ramp_s if k < end else 0.0
        if b > a:
            out.append((float(a), float(b)))
    return out


def _foot_wrench_samples(bag: Path) -> dict[int, list]:
    from geometry_msgs.msg import WrenchStamped
    from rclpy.serialization import deserialize_message

    from lgrhp_bags.reader import BagReader
    from lgrhp_ros import topics
    from lgrhp_ros.conversions import stamp_to_s

    by_topic = {topic: foot for foot, topic in topics.FOOT_WRENCHES.items()}
    out: dict[int, list] = {LEFT: [], RIGHT: []}
    for m in BagReader(bag).messages(topics=list(by_topic)):
        msg = deserialize_message(m.data, WrenchStamped)
        f, tq = msg.wrench.force, msg.wrench.torque
        out[by_topic[m.topic]].append((stamp_to_s(msg.header.stamp), np.array([f.x, f.y, f.z, tq.x, tq.y, tq.z])))
    return out


def step_starts(bag: str | Path, topic: str | None = None) -> list:
    """The controller's step boundaries as lgrhp_core.cycle.StepStart, in recording order."""
    from rclpy.serialization import deserialize_message

    from lgrhp_bags.reader import BagReader
    from lgrhp_msgs.msg import StepStart as StepStartMsg
    from lgrhp_ros import topics
    from lgrhp_ros.conversions import step_start_from_msg

    return [step_start_from_msg(deserialize_message(m.data, StepStartMsg))
            for m in BagReader(Path(bag)).messages(topics=[topic or topics.STEP_START])]


def executed_plans(bag: Path) -> list[tuple[int, float, object]]:
    """[(cycle, start time [s], Plan)] of the plans the controller executed, in order: a plan
    whose cycle and start time match an EXECUTING step start."""
    from rclpy.serialization import deserialize_message

    from lgrhp_bags.reader import BagReader
    from lgrhp_core.cycle import EXECUTING
    from lgrhp_msgs.msg import CentroidalPlan
    from lgrhp_ros import topics
    from lgrhp_ros.conversions import PlanMessageError, plan_from_msg, stamp_to_s

    starts = [(s.executed_cycle, s.stamp_s) for s in step_starts(bag) if s.mode == EXECUTING]
    plans = []
    for m in BagReader(bag).messages(topics=[topics.PLAN]):
        msg = deserialize_message(m.data, CentroidalPlan)
        try:
            plans.append((int(msg.cycle), stamp_to_s(msg.start_time), plan_from_msg(msg)))
        except PlanMessageError:
            continue  # a malformed plan is never executed
    out = []
    for cycle, t0 in starts:
        match = [p for p in plans if p[0] == cycle and abs(p[1] - t0) < 0.01]
        if match:
            out.append(match[-1])
    return out


def step_margins(bag: str | Path, mu: float | None = None) -> list[StepMargins]:
    """Per executed step, the planned and measured CoP margins and friction uses of the loaded
    feet (see the module's definitions); ``mu`` defaults to the world's (:func:`world_friction_coefficient`)."""
    from lgrhp_core.config import load_config
    from lgrhp_core.talos import load_talos

    bag = Path(bag)
    talos = load_talos()
    mu = world_friction_coefficient() if mu is None else mu
    half = sole_half_size()
    weight_n = talos.mass_kg * 9.81
    wrenches = _foot_wrench_samples(bag)
    ramp_s = float(load_config()["controller"]["force_ramp_s"])
    out = []
    for cycle, t0, plan in executed_plans(bag):
        t1 = t0 + plan.executed_duration_s
        row = StepMargins(cycle=cycle, start_s=t0, end_s=t1)
        for foot in (LEFT, RIGHT):
            row.planned[foot] = planned_foot_series(plan, t0, foot, half, weight_n)
            stance = planned_stance_intervals(plan, t0, foot, ramp_s)
            window = [s for s in wrenches[foot] if t0 <= s[0] < t1 and any(a <= s[0] < b for a, b in stance)]
            row.measured[foot] = measured_foot_series(window, half, talos.foot.sole_to_box_bottom_m, weight_n)
        planned = [s for s in row.planned.values() if len(s.t)]
        measured = [(f, s) for f, s in row.measured.items() if len(s.t)]
        if planned:
            row.planned_cop_margin_m = float(min(s.margin_m.min() for s in planned))
            row.planned_friction_use = float(max(s.friction_ratio.max() for s in planned)) / mu
        if measured:
            foot, worst = min(measured, key=lambda e: e[1].margin_m.min())
            row.measured_cop_margin_m = float(worst.margin_m.min())
            row.measured_cop_foot = foot
            row.measured_cop_time_s = float(worst.t[int(np.argmin(worst.margin_m))])
            row.measured_friction_use = float(max(s.friction_ratio.max() for _, s in measured)) / mu
        out.append(row)
    return out


def margin_minima(rows: list[StepMargins]) -> dict:
    """The run's smallest CoP margins [m] and largest friction uses, planned and measured, and
    the cycle of the smallest measured CoP margin (NaN / -1 where no step had a loaded foot)."""
    def pick(values, fn):
        values = [v for v in values if np.isfinite(v)]
        return float(fn(values)) if values else float("nan")

    measured = [(r.measured_cop_margin_m, r.cycle) for r in rows if np.isfinite(r.measured_cop_margin_m)]
    return {"planned_cop_margin_m": pick([r.planned_cop_margin_m for r in rows], min),
            "measured_cop_margin_m": pick([r.measured_cop_margin_m for r in rows], min),
            "planned_friction_use": pick([r.planned_friction_use for r in rows], max),
            "measured_friction_use": pick([r.measured_friction_use for r in rows], max),
            "worst_cop_cycle": min(measured)[1] if measured else -1}


def format_minima(minima: dict) -> str:
    """One line: the run's smallest CoP margins and largest friction uses."""
    cycle = minima["worst_cop_cycle"]
    return (f"smallest CoP margin [mm]: planned {format_mm(minima['planned_cop_margin_m'])}, measured "
            f"{format_mm(minima['measured_cop_margin_m'])}" + (f" (step {cycle})" if cycle >= 0 else "")
            + f"; largest friction use: planned {format_use(minima['planned_friction_use'])}, measured "
            f"{format_use(minima['measured_friction_use'])}")


def configured_margins() -> dict:
    """The margins the planner and controller keep (config ``contact``): the CoP margin [m] and
    the friction use they allow, as a share of the world's cone (the pyramid's corner)."""
    from lgrhp_core.config import load_config

    contact = load_config()["contact"]
    mu_plan = float(contact["friction_coefficient"]) * float(contact.get("friction_use_max", 1.0))
    # the 4-facet pyramid bounds each tangent component by mu_plan f_n: its corners reach sqrt(2) mu_plan
    return {"cop_margin_m": float(contact.get("cop_margin_m", 0.0)),
            "friction_use_max": float(np.sqrt(2.0) * mu_plan / world_friction_coefficient())}


def format_mm(v: float) -> str:
    """A length [m] in mm with one decimal; '-' for NaN."""
    return f"{1000 * v:.1f}" if np.isfinite(v) else "-"


def format_use(v: float) -> str:
    """A friction use with two decimals; '-' for NaN."""
    return f"{v:.2f}" if np.isfinite(v) else "-"


def margins_table(rows: list[StepMargins]) -> str:
    """Markdown: per executed step the smallest CoP margins and largest friction uses."""
    lines = ["| step (cycle) | start [s] | CoP margin planned [mm] | measured [mm] | (foot, at [s]) | "
             "friction use planned | measured |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        where = (f"{FOOT_NAMES[r.measured_cop_foot]}, {r.measured_cop_time_s:.2f}" if r.measured_cop_foot >= 0 else "-")
        lines.append(f"| {r.cycle} | {r.start_s:.2f} | {format_mm(r.planned_cop_margin_m)} | "
                     f"{format_mm(r.measured_cop_margin_m)} | {where} | {format_use(r.planned_friction_use)} | "
                     f"{format_use(r.measured_friction_use)} |")
    return "\n".join(lines)


def plot_margins(rows: list[StepMargins], out_dir: Path, mu: float, margins: dict | None = None) -> list[Path]:
    """``cop_per_step.png``: per step and stance foot the sole outline (and the configured CoP
    margin, dashed), the planned CoP (orange dots, one per knot) and the measured one (blue);
    ``friction_use.png``: planned and measured friction use against time per foot, with 1
    (sliding) and the configured limit. ``margins``: {"cop_margin_m", "friction_use_max"}."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    half = sole_half_size()
    paths = []
    n = max(len(rows), 1)
    cols = min(n, 7)
    grid_rows = 2 * int(np.ceil(n / cols))
    fig, axes = plt.subplots(grid_rows, cols, figsize=(1.6 * cols, 1.45 * grid_rows), squeeze=False)
    for ax in axes.ravel():
        ax.axis("off")
    for i, r in enumerate(rows):
        for foot in (LEFT, RIGHT):
            ax = axes[2 * (i // cols) + foot, i % cols]
            ax.axis("on")
            ax.add_patch(plt.Rectangle(-half, *(2 * half), fill=False, color="k", lw=0.8))
            if margins and margins.get("cop_margin_m", 0) > 0:
                inner = half - margins["cop_margin_m"]
                ax.add_patch(plt.Rectangle(-inner, *(2 * inner), fill=False, color="k", lw=0.6, ls="--"))
            p, m = r.planned[foot], r.measured[foot]
            ax.plot(m.cop[:, 0], m.cop[:, 1], "-", color="tab:blue", lw=0.8)
            ax.plot(p.cop[:, 0], p.cop[:, 1], ".", color="tab:orange", ms=2.5)
            ax.set_xlim(-1.3 * half[0], 1.3 * half[0])
            ax.set_ylim(-1.6 * half[1], 1.6 * half[1])
            ax.set_aspect("equal")
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_title(f"c{r.cycle} {FOOT_NAMES[foot][0].upper()}", fontsize=7, pad=1)
    fig.suptitle("CoP in the sole (x forward, y left): planned (orange), measured (blue)", fontsize=8)
    fig.tight_layout()
    path = out_dir / "cop_per_step.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    paths.append(path)

    fig, axes = plt.subplots(2, 1, figsize=(8, 4.5), sharex=True)
    for foot, ax in zip((LEFT, RIGHT), axes):
        for r in rows:
            p, m = r.planned[foot], r.measured[foot]
            ax.plot(m.t, m.friction_ratio / mu, "-", color="tab:blue", lw=0.8)
            ax.plot(p.t, p.friction_ratio / mu, ".", color="tab:orange", ms=2.5)
        ax.axhline(1.0, color="r", lw=1, label="the world's cone (slides)")
        if margins and "friction_use_max" in margins:
            ax.axhline(margins["friction_use_max"], color="k", ls="--", lw=0.8, label="the plan's pyramid (corner)")
        ax.set_ylabel(f"{FOOT_NAMES[foot]} |f_t| / (mu f_n)", fontsize=8)
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=7, loc="upper right")
    axes[0].set_title(f"friction use, mu = {mu}: planned (orange), measured (blue)", fontsize=9)
    axes[-1].set_xlabel("simulated time [s]")
    fig.tight_layout()
    path = out_dir / "friction_use.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    paths.append(path)
    return paths
