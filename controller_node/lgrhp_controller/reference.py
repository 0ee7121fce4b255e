"""What the controller tracks at a given time: references read off a centroidal plan.

A plan's executed step (its first 3 phases: pre-swing, swing, landing) is tracked from the
simulated time it starts (``start_time_s``). The centroidal references are interpolated at
the knots: CoM position and velocity with cubic Hermite pieces, the CoM acceleration and the
rate of angular momentum from the plan's piecewise-constant forces (the TO's forward Euler
dynamics), the angular momentum linearly. The swing foot follows a min-jerk path from its
lift-off pose to the planned landing, rising first and coming down from above
(:class:`SwingTrajectory`). With a :class:`TouchDown` wait, a foot still above its landing
surface at the planned touch-down keeps coming down, unloaded, until it meets it.

All positions and vectors are in the world frame.
"""
from __future__ import annotations

import bisect
from dataclasses import dataclass

import numpy as np

from lgrhp_core import LEFT, RIGHT
from lgrhp_core.config import ConfigError
from lgrhp_core.plan import Plan


def _read_only_zeros(*shape: int) -> np.ndarray:
    """A zero array that no reference may change (one shared by every tick's references)."""
    zeros = np.zeros(shape)
    zeros.setflags(write=False)
    return zeros


_ZERO_TWIST = _read_only_zeros(6)
_ZERO_FORCES = _read_only_zeros(4, 3)


@dataclass(frozen=True)
class TouchDown:
    """When a landing foot is loaded (``controller.touch_down``). ``max_wait_s`` 0: at the plan's
    touch-down time, wherever the foot is. Otherwise a foot whose measured sole is more than
    ``gap_m`` above its landing pose (along the landing surface's normal) at that time keeps
    descending at ``descent_speed_mps``, in swing and unloaded, until it is within ``gap_m`` or
    ``max_wait_s`` has passed; its force bound ramps up from then. The QP would otherwise give
    the plan's load to a foot in the air, and the robot drops onto it."""

    max_wait_s: float = 0.0
    gap_m: float = 0.005
    descent_speed_mps: float = 0.1

    @classmethod
    def from_config(cls, controller_cfg: dict) -> TouchDown:
        return cls(**{key: float(value) for key, value in controller_cfg["touch_down"].items()})


def force_ramp_from_load(controller_cfg: dict) -> bool:
    """``controller.force_ramp_from``: ``load`` (True; a foot's force bound ramps between zero and
    the plan's load on it) or ``bound`` (between zero and the QP's bound, 2 x the weight)."""
    choice = controller_cfg.get("force_ramp_from", "bound")
    if choice not in ("load", "bound"):
        raise ConfigError(f"controller.force_ramp_from = {choice!r} is neither 'load' nor 'bound'")
    return choice == "load"


@dataclass
class FootReference:
    """Desired sole-frame motion of one foot. ``in_contact``: a stance foot (a contact
    constraint), else it swings along pos/vel/acc. ``max_normal_force_n``: the force ramp's
    bound on the foot's total normal force. ``corner_forces_w`` (4, 3): the plan's forces."""

    in_contact: bool
    pos_w: np.ndarray
    rot_w: np.ndarray
    vel_w: np.ndarray
    acc_w: np.ndarray
    max_normal_force_n: float
    corner_forces_w: np.ndarray


@dataclass
class CentroidalReference:
    com_pos_w: np.ndarray
    com_vel_w: np.ndarray
    com_acc_w: np.ndarray
    ang_mom_w: np.ndarray
    ang_mom_rate_w: np.ndarray
    feet: dict[int, FootReference]
    cycle: int = -1


def min_jerk(s: float) -> tuple[float, float, float]:
    """(value, d/ds, d2/ds2) of the min-jerk blend 10 s^3 - 15 s^4 + 6 s^5 on [0, 1]."""
    s = min(max(s, 0.0), 1.0)
    return (10 * s**3 - 15 * s**4 + 6 * s**5, 30 * s**2 - 60 * s**3 + 30 * s**4, 60 * s - 180 * s**2 + 120 * s**3)


def foot_rotation_from_corners(corners_w: np.ndarray) -> np.ndarray:
    """Sole rotation (3, 3) from the 4 plan corners (front-left, rear-left, rear-right, front-right)."""
    x = corners_w[0] + corners_w[3] - corners_w[1] - corners_w[2]
    y = corners_w[0] + corners_w[1] - corners_w[2] - corners_w[3]
    z = np.cross(x, y)
    z /= np.linalg.norm(z)
    x -= (x @ z) * z
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def _warped_min_jerk(s: float, begin: float, end: float) -> tuple[float, float, float]:
    """Min-jerk blend run between phases ``begin`` and ``end`` of s in [0, 1] (0 before,
    1 after), with its first and second derivatives with respect to s."""
    span = end - begin
    b, db, ddb = min_jerk((s - begin) / span)
    if s <= begin or s >= end:
        return b, 0.0, 0.0
    return b, db / span, ddb / span**2


class SwingTrajectory:
    """Sole pose from (p0, R0) at t0 to (p1, R1) at t1 over ``apex_z`` = the higher end +
    ``clearance_m``: the foot first rises (to the apex by 35% of the swing), moves across and
    turns between 15% and 85%, and comes down onto the landing from above, so that it clears
    the edges of tilted patches near both ends instead of cutting through them."""

    RISE = 0.35          # fraction of the swing to reach (and to leave) the apex height
    ACROSS = (0.15, 0.85)  # fraction of the swing in which the foot moves horizontally and turns

    def __init__(self, p0, rot0, p1, rot1, t0: float, t1: float, clearance_m: float,
                 ground_under_path_m: float = -np.inf) -> None:
        import pinocchio as pin

        self.p0, self.p1 = np.asarray(p0, float), np.asarray(p1, float)
        self.rot0 = np.asarray(rot0, float)
        self.omega_local = pin.log3(self.rot0.T @ np.asarray(rot1, float))  # rotation vector R0 -> R1
        omega_w = self.rot0 @ self.omega_local  # constant axis: world angular velocity along it
        self._delta = self.p1 - self.p0
        self._delta_and_omega = np.concatenate((self._delta, omega_w))  # (6,)
        self._exp3 = pin.exp3
        self.t0, self.duration = t0, max(t1 - t0, 1e-3)
        self.apex_z = max(self.p0[2], self.p1[2], ground_under_path_m) + clearance_m

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(pos (3,), rot (3, 3), linear+angular velocity (6,), acceleration (6,)) at time t."""
        T = self.duration
        s = min(max((t - self.t0) / T, 0.0), 1.0)
        b, db, ddb = _warped_min_jerk(s, *self.ACROSS)
        pos = self.p0 + b * self._delta
        # the horizontal motion and the turn share the blend: [delta, omega_w] scaled, z set below
        vel = (db / T) * self._delta_and_omega
        acc = (ddb / T**2) * self._delta_and_omega
        if s <= 0.5:  # rise from the lift-off height
            r, dr, ddr = _warped_min_jerk(s, 0.0, self.RISE)
            base, height = self.p0[2], self.apex_z - self.p0[2]
        else:  # come down to the landing height (time reversed)
            r, dr, ddr = _warped_min_jerk(1.0 - s, 0.0, self.RISE)
            base, height, dr = self.p1[2], self.apex_z - self.p1[2], -dr
        pos[2] = base + height * r
        vel[2] = height * dr / T
        acc[2] = height * ddr / T**2
        rot = self.rot0 @ self._exp3(b * self.omega_local)
        return pos, rot, vel, acc


def footprint_path(p0: np.ndarray, p1: np.ndarray, half_size_m: tuple[float, float], samples: int = 21) -> np.ndarray:
    """(M, 2) points covering the sole's rectangle (axis-aligned, a little enlarged) along the
    straight xy path from p0 to p1: where the swinging foot must clear the ground."""
    hx, hy = half_size_m[0] + 0.02, half_size_m[1] + 0.02
    offsets = np.array([[dx, dy] for dx in (-hx, 0.0, hx) for dy in (-hy, 0.0, hy)])
    centres = (np.asarray(p0, float)[:2]
               + np.linspace(0, 1, samples)[:, None] * (np.asarray(p1, float)[:2] - np.asarray(p0, float)[:2]))
    return (centres[:, None, :] + offsets[None]).reshape(-1, 2)


class PlanReference:
    """References of a plan's executed step, started at ``start_time_s`` of simulated time.

    ``lift_off_sole_w``: {foot: (pos (3,), rot (3, 3))} the measured sole poses at the start
    (the swing starts from where the foot really is). With the ``terrain``, the swing's apex
    clears the highest surface under the foot's path (a ridge between two patches can be higher
    than both footholds), not only the higher foothold. Sole targets are the plan's foot
    positions (the sole centre on the surface) raised by the sole height ``sole_height_m``.
    """

    def __init__(self, plan: Plan, cycle: int, start_time_s: float, lift_off_sole_w: dict, sole_height_m: float,
                 weight_n: float, ramp_s: float, clearance_m: float, landing_depth_m: float = 0.0,
                 terrain=None, foot_half_size_m: tuple[float, float] = (0.105, 0.065),
                 touch_down: TouchDown = TouchDown(), ramp_from_load: bool = False) -> None:
        self.plan, self.cycle, self.t0 = plan, cycle, float(start_time_s)
        self.ramp_from_load = ramp_from_load
        self.touch_down = touch_down
        self.touched_down_s: float | None = None  # when the landing foot was loaded (since the start)
        self._waited = False
        self.mass = plan.mass_kg
        self.gravity = np.array([0.0, 0.0, -9.81])
        self.durations = np.asarray(plan.phase_durations_s[:3], float)
        self.end_knot = plan.executed_end_knot
        self.duration_s = float(self.durations.sum())
        self.swing_foot = int(plan.swing_foot)
        self.weight_n, self.ramp_s = weight_n, ramp_s
        self.stance_poses = dict(lift_off_sole_w)
        k_land = self.end_knot
        slot = slice(0, 4) if self.swing_foot == LEFT else slice(4, 8)
        land_rot = foot_rotation_from_corners(plan.contact_pos_w[k_land, slot])
        land_pos = plan.foot_pos_w[2] + land_rot[:, 2] * sole_height_m
        self.landing = (land_pos, land_rot)
        p0, r0 = lift_off_sole_w[self.swing_foot]
        self._lift_off_s = float(self.durations[0])  # since the plan's start
        self._touch_down_s = float(self.durations[0] + self.durations[1])
        t_lift, t_land = self.t0 + self._lift_off_s, self.t0 + self._touch_down_s
        # the swing aims landing_depth_m into the surface: a foot that ends a hair early or high
        # still touches down by the schedule's end instead of hovering while it is given weight
        ground = terrain.max_height_m(footprint_path(p0, land_pos, foot_half_size_m)) if terrain is not None else -np.inf
        self._swing_end = land_pos - landing_depth_m * land_rot[:, 2]
        self.swing = SwingTrajectory(p0, r0, self._swing_end, land_rot, t_lift, t_land,
                                     clearance_m, ground + sole_height_m)
        # per knot interval: total force and its moment about the world origin, so that the rate
        # of angular momentum about the CoM c is moment - c x force (no per-tick (8, 3) products)
        self._force_sum = plan.contact_force_w.sum(axis=1)  # (K, 3)
        self._moment_sum = np.cross(plan.contact_pos_w, plan.contact_force_w).sum(axis=1)  # (K, 3)
        # per knot interval k: the cubic Hermite piece of the CoM in powers of s = (tau - t_k) / dt_k,
        # com = [1, s, s^2, s^3] @ coefficients[k] (4, 3); and the angular momentum's slope
        self._knot_times = [float(t) for t in plan.knot_times_s]
        dts = np.diff(plan.knot_times_s)[:, None]
        c0, c1 = plan.com_pos_w[:-1], plan.com_pos_w[1:]
        dv0, dv1 = dts * plan.com_vel_w[:-1], dts * plan.com_vel_w[1:]
        self._com_coefficients = np.stack((c0, dv0, 3 * (c1 - c0) - 2 * dv0 - dv1, 2 * (c0 - c1) + dv0 + dv1), axis=1)
        self._ang_mom_step = np.diff(plan.ang_mom_w, axis=0)

    @property
    def end_time_s(self) -> float:
        return self.t0 + self.duration_s

    def _knot_interval(self, tau: float) -> tuple[int, float, float]:
        """(interval k, its start time, its length) holding time tau since the plan start."""
        times = self._knot_times
        k = min(max(bisect.bisect_right(times, tau) - 1, 0), self.end_knot - 1)
        return k, times[k], times[k + 1] - times[k]

    def at(self, t: float, sole_poses: dict | None = None) -> CentroidalReference:
        """The reference at simulated time t; ``sole_poses`` {foot: (pos, rot)} measured now (the
        touch-down wait needs the landing foot's)."""
        plan = self.plan
        tau = min(max(t - self.t0, 0.0), self.duration_s)
        k, tk, dt = self._knot_interval(tau)
        s = (tau - tk) / dt
        # the cubic Hermite piece on the knot positions and velocities, and its derivative
        coefficients = self._com_coefficients[k]
        com = np.array((1.0, s, s * s, s * s * s)) @ coefficients
        com_vel = np.array((0.0, 1.0 / dt, 2.0 * s / dt, 3.0 * s * s / dt)) @ coefficients
        forces = plan.contact_force_w[k]  # (8, 3) over interval k
        f = self._force_sum[k]
        com_acc = f / self.mass + self.gravity
        # sum_i (p_i - c) x f_i = sum_i p_i x f_i - c x sum_i f_i
        ang_rate = self._moment_sum[k] - np.array([com[1] * f[2] - com[2] * f[1], com[2] * f[0] - com[0] * f[2],
                                                   com[0] * f[1] - com[1] * f[0]])
        ang = plan.ang_mom_w[k] + s * self._ang_mom_step[k]
        return CentroidalReference(com, com_vel, com_acc, ang, ang_rate, self._feet(t, tau, forces, sole_poses),
                                   self.cycle)

    def _still_above(self, tau: float, sole_poses: dict | None) -> bool:
        """The landing foot has not met its surface yet (the touch-down wait; see :class:`TouchDown`)."""
        if self.touched_down_s is not None:
            return False
        wait = self.touch_down
        if wait.max_wait_s > 0.0 and sole_poses is not None and tau - self._touch_down_s < wait.max_wait_s:
            pos, rot = self.landing
            if float((sole_poses[self.swing_foot][0] - pos) @ rot[:, 2]) > wait.gap_m:
                self._waited = True
                return True
        # on time: the plan's touch-down; after a wait: now
        self.touched_down_s = tau if self._waited else self._touch_down_s
        return False

    def _feet(self, t: float, tau: float, forces: np.ndarray, sole_poses: dict | None = None) -> dict[int, FootReference]:
        t_lift, t_land = self._lift_off_s, self._touch_down_s
        full = 2.0 * self.weight_n
        feet = {}
        for foot in (LEFT, RIGHT):
            f = forces[0:4] if foot == LEFT else forces[4:8]
            if foot != self.swing_foot:
                pos, rot = self.stance_poses[foot]
                feet[foot] = FootReference(True, pos, rot, _ZERO_TWIST, _ZERO_TWIST, full, f)
            elif tau < t_lift:  # pre-swing: force bound ramps down before lift-off
                pos, rot = self.stance_poses[foot]
                bound = self._ramp_start_n(f, rot) * min(1.0, max(0.0, (t_lift - tau) / self.ramp_s))
                feet[foot] = FootReference(True, pos, rot, _ZERO_TWIST, _ZERO_TWIST, bound, f)
            elif tau < t_land:
                pos, rot, vel, acc = self.swing.at(t)
                feet[foot] = FootReference(False, pos, rot, vel, acc, 0.0, _ZERO_FORCES)
            elif self._still_above(tau, sole_poses):  # late: keep coming down, unloaded
                rot = self.landing[1]
                speed = self.touch_down.descent_speed_mps
                pos = self._swing_end - rot[:, 2] * speed * (tau - t_land)
                feet[foot] = FootReference(False, pos, rot, np.concatenate((-speed * rot[:, 2], np.zeros(3))),
                                           _ZERO_TWIST, 0.0, _ZERO_FORCES)
            else:  # landing: force bound ramps up after touch-down
                pos, rot = self.landing
                fraction = (tau - self.touched_down_s) / self.ramp_s
                bound = full if fraction >= 1.0 else self._ramp_start_n(f, rot) * max(0.0, fraction)
                feet[foot] = FootReference(True, pos, rot, _ZERO_TWIST, _ZERO_TWIST, bound, f)
        return feet

    def _ramp_start_n(self, corner_forces_w: np.ndarray, rot: np.ndarray) -> float:
        """Where a foot's force bound ramps from [N]: the QP's bound of 2 x the weight (the bound
        bites only in the ramp's last ~10 ms), or with ``ramp_from_load`` the plan's normal load on
        the foot now (its load leaves over the whole ramp: tried, more falls, because the load
        moved early to the other foot makes a moment about the CoM the plan did not ask for)."""
        full = 2.0 * self.weight_n
        if not self.ramp_from_load:
            return full
        return min(full, max(0.0, float((np.asarray(corner_forces_w) @ rot[:, 2]).sum())))

    def final_stance(self) -> dict:
        """Sole poses of both feet after the step (the next plan's lift-off poses)."""
        poses = dict(self.stance_poses)
        poses[self.swing_foot] = self.landing
        return poses


def standing_reference(com_pos_w: np.ndarray, sole_poses: dict, weight_n: float) -> CentroidalReference:
    """Stand still: CoM held at ``com_pos_w``, both feet in contact, the weight shared."""
    share = np.tile([0.0, 0.0, weight_n / 8], (4, 1))
    feet = {foot: FootReference(True, pos, rot, np.zeros(6), np.zeros(6), 2.0 * weight_n, share)
            for foot, (pos, rot) in sole_poses.items()}
    zero = np.zeros(3)
    return CentroidalReference(np.asarray(com_pos_w, float), zero, zero, zero, zero, feet)
