"""The receding-horizon loop through physics in one process (``./lgrhp physics``): planner,
oracle, whole-body controller and MuJoCo without the middleware.

The graph's loop, step for step: the controller's schedule (:class:`lgrhp_controller.tracking.
PlanSchedule`) announces each step boundary; at the boundary of step k the cycle k+1 is planned
from the measured state (:func:`lgrhp_planner.online.start_from_step`, the plans' prediction when
the measured start has no solution, as the planner node does), warm-started from the solution of
two cycles before; the controller (:class:`lgrhp_controller.tsid.WholeBodyController`, Python
tick) tracks the plan with the graph's control period and actuation latency; the simulator
(:class:`lgrhp_sim.simulator.TalosSim`) steps. What it leaves out is time: the simulator waits
while a cycle is planned, and a cycle's compute time is not charged (every converged plan is in
time). So it judges the plans by physics alone, for any method, also those too slow for the
graph (the 3-step-PH ground truth), and a result here that the graph does not reproduce is
the graph's timing.

Outcomes are sensitive: two runs of one window in two processes have differed by rounding at
the last bit in the controller's tick after about 1.8 s, and from then on the two walks differ;
a window that walks in one run can fall in the next (seen on CS2 seed 34: 3, 8 and 12 of 12
steps). A single run per window therefore samples a walk probability. ``--trials N`` runs each
window N times: trial 0 as is, trial k > 0 with the base starting at a small random velocity
(:data:`TRIAL_BASE_SPEED_MPS` per horizontal axis, seeded by k), below what the state estimate
of a real robot resolves. The table gives per window how many trials walked it.

``./lgrhp bag replay`` uses the same loop with a bag's recorded plans instead of a planner.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from lgrhp_core import LEFT, RIGHT
from lgrhp_core.config import PATCH_ENV, config_patch, patch_prefix
from lgrhp_core.margins import contact_margins as plan_margins
from lgrhp_offline import contact_margins as margins

#: [m/s] the standard deviation of the initial base velocity (x, y) of trials k > 0
TRIAL_BASE_SPEED_MPS = 0.002
#: [s] a fall counts as with a limb on the terrain when a link other than the feet touched it in
#: this last stretch before the fall (a cause or the collapse itself: the trace tells which)
LIMB_BEFORE_FALL_S = 1.0


@dataclass
class PhysicsResult:
    """``fell_at_s``: when the robot fell (the controller's criterion: its CoM that far from the
    reference, ``controller.fall_com_error_m``), None if
    it did not; ``steps``: steps started; ``reports``: the cycles' reports (a planner's loop);
    ``failed``: why the schedule gave the episode up ('' if not); ``lines``: the diagnostics;
    ``limb_contacts``: {(robot body, terrain geom): when it first touched} for the links other
    than the feet (:meth:`lgrhp_sim.simulator.TalosSim.limb_terrain_contacts`);
    ``limb_contacts_last``: the same contacts, when they were last seen."""

    fell_at_s: float | None
    steps: int
    end_s: float
    failed: str = ""
    reports: list = field(default_factory=list)
    lines: list = field(default_factory=list)
    plans: dict = field(default_factory=dict)
    limb_contacts: dict = field(default_factory=dict)
    limb_contacts_last: dict = field(default_factory=dict)


def _foot_line(name: str, normal_n: float, cop: np.ndarray, friction_ratio: float, mu: float) -> str:
    return f"{name} {normal_n:.0f} N cop ({1000 * cop[0]:.0f}, {1000 * cop[1]:.0f}) mm use {friction_ratio / mu:.2f}"


def moment_about(point_w: np.ndarray, points_w: np.ndarray, forces_w: np.ndarray) -> np.ndarray:
    """The moment about ``point_w`` (3,) of forces ``forces_w`` (n, 3) acting at ``points_w``
    (n, 3), world frame [N m]."""
    return np.cross(np.asarray(points_w) - point_w, forces_w).sum(axis=0)


def diagnostics(t: float, ref, out, wbc, sim, soles: dict, mu: float, sole_height_m: float,
                sole_half_m: np.ndarray) -> str:
    """One line of what the controller and the simulator do at time t: the QP's status, the CoM
    error (measured - planned) [mm] and its velocity's [mm/s], the QP joint nearest its URDF limit
    [rad], the torque nearest its limit (a share of it), and per loaded foot the measured, the plan's and the QP's normal
    force, centre of pressure in the sole frame [mm] and friction use |f_t| / (mu f_n) against the
    world's mu, and each stance sole's tilt from its planned orientation [deg]; then the moment of
    the contact forces about the CoM [N m], world frame, that the plan asks for (its angular
    momentum rate), that the plan's own forces make at their inset points (the two agree when the
    reference is consistent) and that the QP's forces make: where the QP's differs, the whole
    body's motion (a swinging leg, the torso) needs a moment the centroidal plan did not
    budget, and the QP's CoP moves by it."""
    q = wbc._qr  # the QP model's configuration of this tick
    room = np.minimum(q[7:] - wbc.q_lower_qp, wbc.q_upper_qp - q[7:])
    names = list(wbc.qp_model.names)[2:]
    near = int(np.argmin(room))
    tau_share = np.abs(out.tau[wbc.active]) / wbc.tau_max_qp
    busiest = int(np.argmax(tau_share))
    err = 1000 * (out.com_w - ref.com_pos_w)
    # the velocity error drives the QP's CoM feedback as much as the position error does
    vel_err = 1000 * (wbc.centroidal_state(*sim.state())[3:6] - ref.com_vel_w)
    parts = [f"t {t:6.3f} c{ref.cycle} {out.qp_status.replace('PROXQP_', '')} CoM err ({err[0]:.0f}, {err[1]:.0f}, "
             f"{err[2]:.0f}) mm ({vel_err[0]:.0f}, {vel_err[1]:.0f}, {vel_err[2]:.0f}) mm/s; "
             f"nearest limit {names[near]} {room[near]:.3f} rad; torque {names[busiest]} "
             f"{tau_share[busiest]:.2f}"]
    wrenches = sim.foot_wrenches(in_sole_frame=True)
    # the plan's force points: the sole's corners inset by the plans' CoP margin
    plan_points = plan_margins().contact_points_sole(wbc.talos.foot.corners_sole)
    for foot in (LEFT, RIGHT):
        measured = margins.measured_foot_series([(t, wrenches[foot])], sole_half_m, sole_height_m, wbc.weight_n)
        if len(measured.t):  # loaded
            parts.append(_foot_line(f"{'LR'[foot]} measured", measured.normal_n[0], measured.cop[0],
                                    measured.friction_ratio[0], mu))
        plan_foot = ref.feet.get(foot)
        if plan_foot is not None and plan_foot.in_contact:
            # a sole not flat on its surface loads one edge whatever the QP asks
            tilt = math.degrees(math.acos(np.clip(soles[foot][1][:, 2] @ np.asarray(plan_foot.rot_w)[:, 2], -1.0, 1.0)))
            parts.append(f"{'LR'[foot]} tilt {tilt:.1f} deg")
            plan_sole = np.asarray(plan_foot.corner_forces_w) @ soles[foot][1]  # (4, 3) in the sole frame
            fz = plan_sole[:, 2].sum()
            if fz >= margins.LOADED_FRACTION * wbc.weight_n:
                cop = plan_sole[:, 2] @ plan_points[:, :2] / fz
                parts.append(_foot_line(f"{'LR'[foot]} plan", fz, cop, math.hypot(*plan_sole.sum(axis=0)[:2]) / fz, mu))
        if foot in out.forces:
            forces_sole = out.forces[foot] @ soles[foot][1]  # (4, 3) in the sole frame
            fz = forces_sole[:, 2].sum()
            if fz >= margins.LOADED_FRACTION * wbc.weight_n:
                cop = forces_sole[:, 2] @ wbc.corners_sole[:, :2] / fz
                parts.append(_foot_line(f"{'LR'[foot]} QP", fz, cop, math.hypot(*forces_sole.sum(axis=0)[:2]) / fz, mu))
    qp_moment = sum((moment_about(out.com_w, position_w + wbc.corners_sole @ rotation_w.T, out.forces[foot])
                     for foot, (position_w, rotation_w) in soles.items() if foot in out.forces), np.zeros(3))
    plan_moment = np.asarray(ref.ang_mom_rate_w)
    # the plan's own forces at their inset points on the measured soles, about the plan's CoM
    plan_force_moment = sum((moment_about(ref.com_pos_w, soles[foot][0] + plan_points @ soles[foot][1].T,
                                          np.asarray(f.corner_forces_w))
                             for foot, f in ref.feet.items() if f.in_contact and foot in soles), np.zeros(3))
    parts.append(f"moment about the CoM plan ({plan_moment[0]:.0f}, {plan_moment[1]:.0f}, {plan_moment[2]:.0f}) "
                 f"plan's forces ({plan_force_moment[0]:.0f}, {plan_force_moment[1]:.0f}, {plan_force_moment[2]:.0f}) "
                 f"QP ({qp_moment[0]:.0f}, {qp_moment[1]:.0f}, {qp_moment[2]:.0f}) N m")
    return " | ".join(parts)


#: a step boundary's request: (the schedule's StepEvent, the measured StepStart) -> None; the
#: callee offers the cycle's plan (``schedule.offer_plan``) or its verdict (``offer_report``)
PlanSource = Callable[[object, object], None]


class PhysicsLoop:
    """MuJoCo Talos, the whole-body controller and the controller's schedule on ``terrain`` for
    ``expected_cycles`` steps. :meth:`run` calls ``source(event, step_start)`` at every boundary
    that asks for a cycle (see :data:`PlanSource`)."""

    def __init__(self, terrain, expected_cycles: int, trial: int = 0) -> None:
        from lgrhp_controller.reference import TouchDown, force_ramp_from_load
        from lgrhp_controller.tracking import PlanSchedule
        from lgrhp_controller.tsid import WholeBodyController
        from lgrhp_core.config import load_config
        from lgrhp_sim.simulator import TalosSim

        cfg = load_config()["controller"]
        self.terrain = terrain
        self.sim = TalosSim(terrain)
        if trial > 0:  # a nudge below what a state estimate resolves (see the module doc)
            q, v = self.sim.state()
            v[0:2] += np.random.default_rng(trial).normal(0.0, TRIAL_BASE_SPEED_MPS, 2)
            self.sim.reset(q, v)
        self.wbc = WholeBodyController()
        self.wbc.tick_mode = "python"  # the QP's forces are read from its solution
        self.wbc.prepare()
        foot, loop = self.wbc.talos.foot, cfg["loop"]
        self.sole_height_m = foot.sole_to_box_bottom_m
        self.sole_half_m = margins.sole_half_size()
        self.schedule = PlanSchedule(
            self.wbc.weight_n, foot.sole_to_box_bottom_m, float(cfg["force_ramp_s"]), float(cfg["swing_clearance_m"]),
            terrain, expected_cycles, True, float(loop["standing_budget_s"]), float(loop["fallback_stand_s"]),
            int(loop["max_attempts"]), float(loop["verdict_timeout_s"]), float(cfg["landing_depth_m"]),
            (foot.length_m / 2, foot.width_m / 2), TouchDown.from_config(cfg), force_ramp_from_load(cfg))
        self.period_s = float(cfg["control_period_s"])
        self.steps_per_period = int(round(self.period_s / self.sim.model.opt.timestep))
        self.latency = int(cfg["command_latency_periods"])
        self.fall_com_error_m = float(cfg["fall_com_error_m"])
        self.final_stand_s = 1.0
        self.mu = margins.world_friction_coefficient()

    def _step_start(self, t: float, ev, q, v, soles: dict):
        from lgrhp_core.cycle import StepStart

        x = self.wbc.centroidal_state(q, v)
        return StepStart(t, ev.mode, ev.executed_cycle, ev.plan_cycle, ev.swing_foot, ev.deadline_s, x,
                         {f: p for f, (p, _) in soles.items()}, {f: r for f, (_, r) in soles.items()},
                         dict(ev.surface_ids), ev.reason)

    def run(self, source: PlanSource, until_s: float, from_s: float = np.inf, every_s: float = 0.05,
            log: Callable[[str], None] = print) -> PhysicsResult:
        """Simulate until ``until_s`` [s], the robot falls, or the schedule is done (and the robot
        stood a second); diagnostics every ``every_s`` from ``from_s`` through ``log``."""
        from lgrhp_controller.tsid import QpInfeasible
        from lgrhp_core.cycle import EXECUTING

        sim, wbc, schedule = self.sim, self.wbc, self.schedule
        every = max(1, int(round(every_s / self.period_s)))
        pending: list = []  # commands computed, not yet applied (the actuation latency)
        result = PhysicsResult(None, 0, 0.0)
        last_tau = np.zeros(wbc.na)
        done_since = None
        tick = 0
        while tick * self.period_s < until_s:
            t = tick * self.period_s
            q, v = sim.state()
            soles, com = wbc.update_state(q, v)
            ref = schedule.reference(t, soles, com)
            for _ in range(2):  # answer the boundaries that ask for a cycle, then ask again
                events, schedule.events[:] = list(schedule.events), []
                for ev in events:
                    result.steps += ev.mode == EXECUTING
                    if ev.plan_cycle >= 0:
                        source(ev, self._step_start(t, ev, q, v, soles))
                if ref is None:
                    ref = schedule.reference(t, soles, com)
            if ref is None:
                result.lines.append(f"t {t:.3f}: no plan and no verdict for the step due now; stopping")
                log(result.lines[-1])
                break
            try:
                out = wbc.compute(q, v, ref, state_updated=True)
                last_tau, dv = out.tau, out.dv
            except QpInfeasible as exc:
                out, dv = None, np.zeros(wbc.nv)
                result.lines.append(f"t {t:.3f}: {exc}")
                log(result.lines[-1])
            position, velocity = wbc.joint_targets(q, v, dv, (1 + self.latency) * self.period_s)
            pending.append((last_tau, position, velocity))
            if tick == 0 or len(pending) > self.latency:  # the first state's command also fills the latency
                sim.set_command(*(pending[0] if tick == 0 else pending.pop(0)), wbc.joint_kp, wbc.joint_kd)
            for contact in sim.limb_terrain_contacts():
                result.limb_contacts_last[contact] = t
                if contact not in result.limb_contacts:
                    result.limb_contacts[contact] = t
                    if t >= from_s:
                        result.lines.append(f"t {t:.3f}: {contact[0]} touches {contact[1]}")
                        log(result.lines[-1])
            if out is not None and t >= from_s and tick % every == 0:
                result.lines.append(diagnostics(t, ref, out, wbc, sim, soles, self.mu, self.sole_height_m,
                                                 self.sole_half_m))
                log(result.lines[-1])
            error_m = math.dist(com, ref.com_pos_w)
            if error_m > self.fall_com_error_m:  # the controller's criterion, as in the graph
                result.fell_at_s = t
                result.lines.append(f"t {t:.3f}: the robot fell (CoM {error_m:.2f} m from its reference)")
                log(result.lines[-1])
                break
            if schedule.done:
                done_since = t if done_since is None else done_since
                if t - done_since >= self.final_stand_s:
                    break
            sim.step(self.steps_per_period)
            tick += 1
        result.end_s = tick * self.period_s
        result.failed = schedule.failed
        return result


def recorded_plan_source(schedule, plans: list) -> PlanSource:
    """Offer each boundary the recorded plan of its cycle and start time (``plans``: [(cycle,
    start [s], Plan)]), as if it had been ready."""
    def source(ev, _step) -> None:
        for cycle, start_s, plan in plans:
            if ev.plan_cycle == cycle and abs(start_s - ev.deadline_s) < 0.01:
                schedule.offer_plan(plan, cycle, ev.deadline_s, ev.deadline_s, ev.deadline_s)
    return source


def planner_source(schedule, terrain, loop, result: PhysicsResult, log: Callable[[str], None] = print) -> PlanSource:
    """Plan each cycle with the RHP loop ``loop`` (:class:`lgrhp_planner.rhp.RhpLoop`, offline:
    no budget) from the measured step start, as the planner node does: from the plans'
    prediction when the measured start has no solution; warm start from two cycles before."""
    from lgrhp_core.cycle import EXECUTING, FAILED
    from lgrhp_planner.online import StartError, start_from_step

    results: dict = {}

    def source(ev, step) -> None:
        cycle = ev.plan_cycle
        executing = result.plans.get(ev.executed_cycle) if ev.mode == EXECUTING else None
        previous = result.plans.get(cycle - 1)
        try:
            start = start_from_step(step, terrain, executing)
            report, solved = loop.run_cycle(terrain, start, results.get(cycle - 2))
            if report.status == FAILED:
                predicted = start_from_step(step, terrain, executing, predicted=True, previous=previous)
                report, solved = loop.run_cycle(terrain, predicted, results.get(cycle - 2))
                report.message = "from the predicted start: " + report.message
        except StartError as exc:
            schedule.offer_report(cycle, FAILED, ev.deadline_s, str(exc))
            log(f"t {step.stamp_s:.3f}: cycle {cycle}: {exc}")
            return
        result.reports.append(report)
        results[cycle] = solved
        if solved is not None and solved.converged:
            result.plans[cycle] = solved.plan
            schedule.offer_plan(solved.plan, cycle, ev.deadline_s, ev.deadline_s, ev.deadline_s)
        else:
            schedule.offer_report(cycle, FAILED, ev.deadline_s, report.message)
        log(f"t {step.stamp_s:.3f}: cycle {cycle} {report.status_name} ({report.solver_status}, {report.iterations} it, "
            f"{report.solve_time_s:.2f} s)")
    return source


def replay(bag: str | Path, until_s: float | None = None, from_s: float = 0.0, every_s: float = 0.05,
           log: Callable[[str], None] = print) -> PhysicsResult:
    """``./lgrhp bag replay``: the bag's terrain and the plans the controller executed
    (:func:`lgrhp_offline.contact_margins.executed_plans`) through :class:`PhysicsLoop`, each
    offered at its step's start. The recorded plans were made from the recorded run's states, and
    the replay does not plan again: it follows the run for a few steps (a fall's), not a whole
    episode. Diagnostics every ``every_s`` from ``from_s``; stops at ``until_s`` (default: the
    last executed plan's end + 1 s)."""
    bag = Path(bag)
    terrain = bag_terrain(bag)
    plans = margins.executed_plans(bag)
    if not plans:
        raise ValueError(f"{bag}: no executed plan recorded (a run without the controller?)")
    end_s = until_s if until_s is not None else plans[-1][1] + plans[-1][2].executed_duration_s + 1.0
    loop = PhysicsLoop(terrain, len(plans))
    return loop.run(recorded_plan_source(loop.schedule, plans), end_s, from_s, every_s, log)


def bag_terrain(bag: Path):
    """The terrain recorded in ``bag``."""
    from rclpy.serialization import deserialize_message

    from lgrhp_bags.reader import BagReader
    from lgrhp_msgs.msg import Terrain as TerrainMsg
    from lgrhp_ros import topics
    from lgrhp_ros.conversions import terrain_from_msg

    for m in BagReader(bag).messages(topics=[topics.TERRAIN]):
        return terrain_from_msg(deserialize_message(m.data, TerrainMsg))
    raise ValueError(f"{bag}: no terrain recorded")


def walk(terrain, method: str = "lgrhp", prediction_steps: int = 1, cycles: int | None = None,
         checkpoints: Path | None = None, from_s: float = np.inf, every_s: float = 0.05,
         log: Callable[[str], None] = print, trial: int = 0) -> PhysicsResult:
    """Walk ``cycles`` steps of ``terrain`` (default: its episode) with ``method`` (``lgrhp``: the
    oracle of the terrain's family from ``checkpoints``; ``baseline``: ``prediction_steps`` steps
    of PH; the ground truth is the baseline with 3) through :class:`PhysicsLoop` (``trial``: see
    the module doc)."""
    from lgrhp_core.methods import LGRHP
    from lgrhp_planner.rhp import RhpLoop
    from lgrhp_planner.to.formulation import baseline, lgrhp

    cycles = min(cycles or terrain.episode_steps, len(terrain.sequence) - 2)
    provider = None
    if method == LGRHP:
        import torch

        from lgrhp_oracle.model import CHECKPOINT_DIR, checkpoint_for_terrain, load_oracle, oracle_family
        from lgrhp_oracle.predict import oracle_provider

        torch.set_num_threads(1)
        oracle = load_oracle(checkpoint_for_terrain(terrain.family, checkpoints or CHECKPOINT_DIR),
                             family=oracle_family(terrain.family))
        provider = oracle_provider(oracle, terrain)
    form = lgrhp() if method == LGRHP else baseline(prediction_steps)
    loop = RhpLoop(form, objective_provider=provider, online=False)
    physics = PhysicsLoop(terrain, cycles, trial)
    result = PhysicsResult(None, 0, 0.0)
    source = planner_source(physics.schedule, terrain, loop, result, log)
    run = physics.run(source, until_s=1e9, from_s=from_s, every_s=every_s, log=log)
    run.reports, run.plans = result.reports, result.plans
    return run


def episode_task(task: tuple) -> dict:
    """One terrain walked through physics (a worker's task): ``(family, seed, method,
    prediction_steps, checkpoints, cycles, trial)`` -> its row (see :func:`main`)."""
    import os
    import time

    os.environ.setdefault("MUJOCO_GL", "egl")
    from lgrhp_core.terrain_gen import episode_window, generate_terrain

    family, seed, method, steps, checkpoints, cycles, trial = task
    terrain = generate_terrain(family, seed)
    first, length = episode_window(terrain)
    t0 = time.perf_counter()
    run = walk(terrain, method, steps, cycles, checkpoints=Path(checkpoints) if checkpoints else None,
               log=lambda _line: None, trial=trial)
    walked = run.steps - (run.fell_at_s is not None or bool(run.failed))  # the step in progress was not walked
    return {"family": family, "seed": seed, "trial": trial, "terrain": terrain.name, "method": method,
            "prediction_steps": steps,
            "steps_walked": max(walked, 0),
            "episode_steps": min(cycles or terrain.episode_steps, terrain.episode_steps, len(terrain.sequence) - 2),
            "window_end": min(first + length, cycles or first + length),
            "fell": run.fell_at_s is not None, "fell_at_s": run.fell_at_s,
            "failed": run.failed, "cycles": len(run.reports),
            "limb_contacts": [[t, body, geom] for (body, geom), t in sorted(run.limb_contacts.items(), key=lambda kv: kv[1])],
            "limb_contacts_last": [[t, body, geom] for (body, geom), t in
                                   sorted(run.limb_contacts_last.items(), key=lambda kv: kv[1])],
            "failed_cycles": sum(r.status_name == "FAILED" for r in run.reports), "wall_s": time.perf_counter() - t0}


def _window_walked(row: dict) -> bool:
    return row["steps_walked"] >= row["window_end"]


def table(rows: list[dict]) -> str:
    """Markdown: per family and method, windows walked and falls over all runs (a window with N
    trials counts N times) and the windows every trial walked; then per window its trials."""
    lines = ["| family | method | windows | trials | runs | window walked | whole episode walked | fell | "
             "windows walked in every trial | failed cycles | a limb touched the terrain (fell) | "
             "fell with a limb on the terrain in its last second |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    groups: dict = {}
    for r in rows:
        groups.setdefault((r["family"], _method_name(r)), {}).setdefault(r["seed"], []).append(r)
    for (family, method), windows in sorted(groups.items()):
        rs = [r for trials in windows.values() for r in trials]
        n_trials = sorted({len(t) for t in windows.values()})
        lines.append(f"| {family} | {method} | {len(windows)} | {'/'.join(map(str, n_trials))} | {len(rs)} | "
                     f"{sum(map(_window_walked, rs))} | {sum(r['steps_walked'] >= r['episode_steps'] for r in rs)} | "
                     f"{sum(r['fell'] for r in rs)} | {sum(all(map(_window_walked, t)) for t in windows.values())} | "
                     f"{sum(r['failed_cycles'] for r in rs)} | {sum(_limb_touched(r) for r in rs)} "
                     f"({sum(_limb_touched(r) and r['fell'] for r in rs)}) | {_limb_before_falls(rs)} |")
    lines += ["", "| terrain | method | trials walking the window (to step) | steps walked per trial | "
              "fell at [s] | failed cycles | first limb on the terrain [s] | wall [s] |",
              "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for (family, method), windows in sorted(groups.items()):
        for seed in sorted(windows):
            trials = sorted(windows[seed], key=lambda r: r.get("trial", 0))
            first = trials[0]
            fell = ", ".join(f"{r['fell_at_s']:.2f}" if r["fell"] else "-" for r in trials)
            lines.append(f"| {first['terrain']} | {method} | {sum(map(_window_walked, trials))}/{len(trials)} "
                         f"({first['window_end']}) | {', '.join(str(r['steps_walked']) for r in trials)} of "
                         f"{first['episode_steps']} | {fell} | {sum(r['failed_cycles'] for r in trials)} | "
                         f"{', '.join(_first_limb(r) for r in trials)} | {sum(r['wall_s'] for r in trials):.0f} |")
    return "\n".join(lines)


def _limb_touched(row: dict) -> bool:
    """A link other than the feet touched the terrain, before the fall if the robot fell (rows
    of older runs have no record: False)."""
    first = [t for t, _body, _geom in row.get("limb_contacts", [])]
    return bool(first) and (not row["fell"] or min(first) <= row["fell_at_s"])


def _limb_before_falls(rows: list[dict]) -> str:
    """How many of the runs fell within :data:`LIMB_BEFORE_FALL_S` of a link (not a foot) last
    touching the terrain ('?' when a row predates the record)."""
    if any(r["fell"] and "limb_contacts_last" not in r for r in rows):
        return "?"
    return str(sum(r["fell"] and any(r["fell_at_s"] - LIMB_BEFORE_FALL_S <= t <= r["fell_at_s"]
                                     for t, _body, _geom in r["limb_contacts_last"]) for r in rows))


def _first_limb(row: dict) -> str:
    if "limb_contacts" not in row:
        return "?"
    if not row["limb_contacts"]:
        return "-"
    t, body, geom = row["limb_contacts"][0]
    return f"{t:.2f} ({body.removesuffix('_link')} on {geom})"


def _method_name(row: dict) -> str:
    from lgrhp_core.methods import display_name

    return display_name(row["method"], row["prediction_steps"])


def main(argv: list[str] | None = None) -> int:
    """``./lgrhp physics``: held-out terrains walked through physics in one process each (see the
    module doc); the rows go to ``--out``/physics.json as they finish (a rerun skips the runs it
    has), the table to physics.md."""
    import argparse
    import json
    import os

    from tqdm import tqdm

    from lgrhp_core.methods import PLANNER_METHODS
    from lgrhp_offline.executors import add_executor_arguments, make_executor

    parser = argparse.ArgumentParser(prog="./lgrhp physics", description=__doc__.split("\n\n")[0])
    parser.add_argument("--family", default="CS2", choices=["flat", "CS1", "CS2", "CS2-any"])
    parser.add_argument("--seeds", type=int, nargs="+", default=[4, 9, 14, 19, 24, 29, 34, 39, 44, 49])
    parser.add_argument("--method", default="lgrhp", choices=PLANNER_METHODS)
    parser.add_argument("--prediction-steps", type=int, default=2, help="the baseline's PH (3: the ground truth)")
    parser.add_argument("--checkpoints", type=Path, help="the oracles' folder (default: the committed ones)")
    parser.add_argument("--cycles", type=int, help="walk this many steps (default: the episode)")
    parser.add_argument("--trials", type=int, default=1,
                        help="runs per window: trial 0 as is, the others nudged (see the module doc)")
    parser.add_argument("--out", type=Path, required=True, help="folder of physics.json and physics.md")
    add_executor_arguments(parser, os.cpu_count() or 1)
    args = parser.parse_args(argv)
    if args.trials < 1:
        parser.error(f"--trials must be at least 1, got {args.trials}")
    args.out.mkdir(parents=True, exist_ok=True)
    store = args.out / "physics.json"
    rows = json.loads(store.read_text()) if store.exists() else []
    # a folder holds the runs of one configuration: resuming it under another patch would mix them
    patch = config_patch()
    made_with = {r.get("config_patch", "") for r in rows}
    if made_with and made_with != {patch}:
        parser.error(f"{store} holds runs made with {PATCH_ENV}={' or '.join(map(repr, sorted(made_with)))}, "
                     f"this run has {patch!r}: use another --out (or delete {store})")
    steps = args.prediction_steps if args.method != "lgrhp" else 1
    have = {(r["family"], r["seed"], r["method"], r["prediction_steps"], r.get("trial", 0)) for r in rows}
    tasks = [(args.family, s, args.method, steps, str(args.checkpoints) if args.checkpoints else None, args.cycles, k)
             for k in range(args.trials) for s in args.seeds if (args.family, s, args.method, steps, k) not in have]
    for row in tqdm(make_executor(args.workers, args.scheduler, spawn=True).map_unordered(episode_task, tasks),
                    total=len(tasks), desc="physics runs", unit="run"):
        rows.append({**row, "config_patch": patch})
        store.write_text(json.dumps(rows, indent=1) + "\n")
    text = table(rows)
    command = f"{patch_prefix()}./lgrhp physics {' '.join(argv or [])}"
    (args.out / "physics.md").write_text(f"`{command}`\n\n{text}\n")
    print(text)
    return 0
