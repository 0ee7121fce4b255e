"""Replay a recorded run's physics in one process (``./lgrhp bag replay BAG``), to trace a fall.

The bag's terrain and the plans the controller executed (:func:`lgrhp_offline.contact_margins.
executed_plans`) go through the controller's own schedule (:class:`lgrhp_controller.tracking.
PlanSchedule`), whole-body controller (:class:`lgrhp_controller.tsid.WholeBodyController`) and
the MuJoCo simulator (:class:`lgrhp_sim.simulator.TalosSim`), with the graph's control period
and actuation latency, but without the middleware: each plan is offered at its step's start as
if it had been ready. It is the run again up to the timing of its messages, not bit for bit
(the graph's state messages are rounded to the wire's precision), and what the graph run does
not show is printed every ``--every`` seconds of simulated time:

- the QP's status and the CoM error (measured - planned) [mm];
- the QP joint nearest its URDF limit and how near [rad]: a joint the QP drives into its range
  is held there by MuJoCo, and the contact forces then differ from the QP's;
- per loaded foot, the measured (MuJoCo) and the QP's normal force, centre of pressure in the
  sole frame [mm] and friction use |f_t| / (mu f_n) against the world's mu;
- the joint whose torque is nearest its effort limit, as a share of it.

The configuration (``LGRHP_CONFIG_PATCH``) applies as in the graph, so a change to the
controller can be tried on a recorded fall in seconds; ``controller.tick`` is forced to
``python`` (the same torques as the compiled tick, and its QP's forces are readable).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lgrhp_core import LEFT, RIGHT


@dataclass
class ReplayResult:
    """``fell_at_s``: the simulated time the robot fell (the simulator's or the controller's
    criterion), None if it did not; ``steps``: plans started; ``lines``: the printed diagnostics."""

    fell_at_s: float | None
    steps: int
    end_s: float
    lines: list


def _terrain(bag: Path):
    from rclpy.serialization import deserialize_message

    from lgrhp_bags.reader import BagReader
    from lgrhp_msgs.msg import Terrain as TerrainMsg
    from lgrhp_ros import topics
    from lgrhp_ros.conversions import terrain_from_msg

    for m in BagReader(bag).messages(topics=[topics.TERRAIN]):
        return terrain_from_msg(deserialize_message(m.data, TerrainMsg))
    raise ValueError(f"{bag}: no terrain recorded")


def _foot_line(name: str, force: np.ndarray, cop: np.ndarray, mu: float) -> str:
    return (f"{name} {force[2]:.0f} N cop ({1000 * cop[0]:.0f}, {1000 * cop[1]:.0f}) mm "
            f"use {math.hypot(force[0], force[1]) / force[2] / mu:.2f}")


def diagnostics(t: float, ref, out, wbc, sim, soles: dict, mu: float, sole_height_m: float, weight_n: float) -> str:
    """One line of what the controller and the simulator do at time t (see the module doc)."""
    q = wbc._qr  # the QP model's configuration of this tick
    lower, upper = wbc.q_lower_qp, wbc.q_upper_qp
    room = np.minimum(q[7:] - lower, upper - q[7:])
    names = list(wbc.qp_model.names)[2:]
    near = int(np.argmin(room))
    tau_share = np.abs(out.tau[wbc.active]) / wbc.tau_max_qp
    busiest = int(np.argmax(tau_share))
    err = 1000 * (out.com_w - ref.com_pos_w)
    parts = [f"t {t:6.3f} c{ref.cycle} {out.qp_status.replace('PROXQP_', '')} CoM err ({err[0]:.0f}, {err[1]:.0f}, "
             f"{err[2]:.0f}) mm; nearest limit {names[near]} {room[near]:.3f} rad; torque {names[busiest]} "
             f"{tau_share[busiest]:.2f}"]
    wrenches = sim.foot_wrenches(in_sole_frame=True)
    for foot in (LEFT, RIGHT):
        w = wrenches[foot]
        if w[2] >= 0.1 * weight_n:
            cop = np.array([(-w[4] - sole_height_m * w[0]) / w[2], (w[3] - sole_height_m * w[1]) / w[2]])
            parts.append(_foot_line(f"{'LR'[foot]} measured", w[:3], cop, mu))
        if foot in out.forces:
            forces_sole = out.forces[foot] @ soles[foot][1]  # (4, 3) in the sole frame
            fz = forces_sole[:, 2].sum()
            if fz >= 0.1 * weight_n:
                cop = forces_sole[:, 2] @ wbc.corners_sole[:, :2] / fz
                parts.append(_foot_line(f"{'LR'[foot]} QP", forces_sole.sum(axis=0), cop, mu))
    return " | ".join(parts)


def replay(bag: str | Path, until_s: float | None = None, from_s: float = 0.0, every_s: float = 0.05,
           log=print) -> ReplayResult:
    """Re-simulate ``bag`` up to ``until_s`` (default: the last executed plan's end + 1 s),
    printing diagnostics every ``every_s`` from ``from_s`` through ``log``."""
    import os

    from lgrhp_controller.tracking import PlanSchedule
    from lgrhp_controller.tsid import QpInfeasible, WholeBodyController
    from lgrhp_core.config import load_config
    from lgrhp_core.cycle import EXECUTING
    from lgrhp_offline.contact_margins import executed_plans, world_friction_coefficient
    from lgrhp_sim.simulator import TalosSim

    bag = Path(bag)
    os.environ.setdefault("MUJOCO_GL", "egl")
    terrain = _terrain(bag)
    plans = executed_plans(bag)
    if not plans:
        raise ValueError(f"{bag}: no executed plan recorded (a run without the controller?)")
    cfg = load_config()["controller"]
    end_s = until_s if until_s is not None else plans[-1][1] + plans[-1][2].executed_duration_s + 1.0
    sim = TalosSim(terrain)
    wbc = WholeBodyController()
    wbc.tick_mode = "python"  # the QP's forces are read from its solution
    wbc.prepare()
    foot, loop = wbc.talos.foot, cfg["loop"]
    schedule = PlanSchedule(wbc.weight_n, foot.sole_to_box_bottom_m, float(cfg["force_ramp_s"]),
                            float(cfg["swing_clearance_m"]), terrain, len(plans), True,
                            float(loop["standing_budget_s"]), float(loop["fallback_stand_s"]), int(loop["max_attempts"]),
                            float(loop["verdict_timeout_s"]), float(cfg["landing_depth_m"]),
                            (foot.length_m / 2, foot.width_m / 2))
    period_s = float(cfg["control_period_s"])
    steps_per_period = int(round(period_s / sim.model.opt.timestep))
    latency = int(cfg["command_latency_periods"])
    every = max(1, int(round(every_s / period_s)))
    fall_com_error_m = float(cfg["fall_com_error_m"])
    mu = world_friction_coefficient()
    pending: list = []  # commands computed, not yet applied (the actuation latency)
    lines, started, fell_at = [], 0, None
    tick = 0
    last_tau = np.zeros(wbc.na)
    while tick * period_s < end_s:
        t = tick * period_s
        q, v = sim.state()
        soles, com = wbc.update_state(q, v)
        ref = schedule.reference(t, soles, com)
        for _ in range(2):  # offer the recorded plan of a step that is due, then ask again
            for ev in schedule.events:
                for cycle, start_s, plan in plans:
                    if ev.plan_cycle == cycle and abs(start_s - ev.deadline_s) < 0.01:
                        schedule.offer_plan(plan, cycle, ev.deadline_s, ev.deadline_s, t)
                started += ev.mode == EXECUTING
            schedule.events.clear()
            if ref is None:
                ref = schedule.reference(t, soles, com)
        if ref is None:
            lines.append(f"t {t:.3f}: no recorded plan for the step due now; stopping")
            log(lines[-1])
            break
        try:
            out = wbc.compute(q, v, ref, state_updated=True)
            last_tau, dv = out.tau, out.dv
        except QpInfeasible as exc:
            out, dv = None, np.zeros(wbc.nv)
            lines.append(f"t {t:.3f}: {exc}")
            log(lines[-1])
        position, velocity = wbc.joint_targets(q, v, dv, (1 + latency) * period_s)
        pending.append((last_tau, position, velocity))
        if tick == 0 or len(pending) > latency:  # the first state's command also fills the latency
            sim.set_command(*pending[0] if tick == 0 else pending.pop(0), wbc.joint_kp, wbc.joint_kd)
        if out is not None and t >= from_s and tick % every == 0:
            lines.append(diagnostics(t, ref, out, wbc, sim, soles, mu, foot.sole_to_box_bottom_m, wbc.weight_n))
            log(lines[-1])
        if sim.fallen() or math.dist(com, ref.com_pos_w) > fall_com_error_m:
            fell_at = t
            lines.append(f"t {t:.3f}: the robot fell (CoM {math.dist(com, ref.com_pos_w):.2f} m from its reference)")
            log(lines[-1])
            break
        sim.step(steps_per_period)
        tick += 1
    return ReplayResult(fell_at, started, tick * period_s, lines)
