"""MuJoCo Talos behind Pinocchio's conventions (no ROS here).

Everything crossing this interface uses Pinocchio's free-flyer conventions, so a controller
built on ``lgrhp_core.talos.load_talos().model`` reads and commands the simulator directly:

- q (nq = 39,): base position in the world [m] (3), base orientation quaternion x, y, z, w (4),
  joint positions [rad] in Pinocchio's joint order (:attr:`TalosSim.joint_names`).
- v (nv = 38,): base linear velocity of the base origin expressed in the BASE frame [m/s] (3),
  base angular velocity in the base frame [rad/s] (3), joint velocities [rad/s].

MuJoCo stores the quaternion as w, x, y, z and its free-joint linear velocity in the WORLD
frame (angular velocity in the body frame, like Pinocchio); joints are matched by name, since
MuJoCo orders them by its body tree, not like Pinocchio.
"""
from __future__ import annotations

import numpy as np

from lgrhp_core import LEFT, RIGHT
from lgrhp_core.stance import initial_feet
from lgrhp_core.talos import load_talos
from lgrhp_core.terrain import Terrain
from lgrhp_sim.mujoco_model import TERRAIN_GROUP, build_model, sim_config

# Start surfaces must be horizontal to this tolerance for the half-sitting posture to stand on
# them flat (generated terrains' start patches are exactly flat).
START_SURFACE_NORMAL_TOL = 1e-9


def initial_configuration(terrain: Terrain) -> np.ndarray:
    """Pinocchio configuration q (nq,) of the SRDF half-sitting posture standing on the start
    surfaces of ``terrain``: the base is translated so that the sole frames are at the start
    footholds of :func:`lgrhp_core.stance.initial_feet` (the planner's start state) in x and y,
    and raised so that the foot boxes' bottom faces touch the surface (the sole frames sit
    ``talos.foot.sole_to_box_bottom_m`` = 3 mm above it: contact without penetration).

    Raises ValueError if a start surface is not horizontal.
    """
    talos = load_talos()
    feet, surfaces = initial_feet(terrain)
    for foot, sid in surfaces.items():
        n = terrain.surface(sid).normal_w
        if abs(n[2] - 1.0) > START_SURFACE_NORMAL_TOL:
            raise ValueError(f"start surface {sid} is tilted ({terrain.surface(sid).slope_deg:.3g} deg): "
                             "the half-sitting posture needs horizontal start surfaces")
    q = talos.q_reference.copy()
    soles = talos.sole_placements(q)
    delta = {foot: feet[foot] - soles[foot].translation for foot in (LEFT, RIGHT)}
    shift = 0.5 * (delta[LEFT] + delta[RIGHT])
    # both soles are at the same height in the reference posture: the higher surface decides
    shift[2] = max(delta[LEFT][2], delta[RIGHT][2]) + talos.foot.sole_to_box_bottom_m
    q[:3] += shift
    return q


class TalosSim:
    """Talos in MuJoCo on an optional terrain (robot alone when None: nothing to stand on).

    Starts at :func:`initial_configuration` of the terrain (the reference posture when there is
    none), at rest, with a zero command (no torque). Attributes: ``model``, ``data`` (MuJoCo),
    ``joint_names`` (Pinocchio order), ``effort_limit`` ((nj,) [N m], joint_names order),
    ``terrain``.
    """

    def __init__(self, terrain: Terrain | None = None) -> None:
        import mujoco

        self._mj = mujoco
        talos = load_talos()
        pm = talos.model
        cfg = sim_config()
        self.terrain = terrain
        self.model = build_model(terrain)
        self.data = mujoco.MjData(self.model)
        self.joint_names: list[str] = list(pm.names[2:])
        self.nq, self.nv = int(pm.nq), int(pm.nv)
        m = self.model

        def ids(kind, names):
            out = np.array([mujoco.mj_name2id(m, kind, n) for n in names], dtype=int)
            missing = [n for n, i in zip(names, out) if i < 0]
            if missing:
                raise RuntimeError(f"MuJoCo model lacks {kind.name} {missing}")
            return out

        jid = ids(mujoco.mjtObj.mjOBJ_JOINT, self.joint_names)
        self._jq = m.jnt_qposadr[jid].copy()
        self._jv = m.jnt_dofadr[jid].copy()
        self._act = ids(mujoco.mjtObj.mjOBJ_ACTUATOR, self.joint_names)
        root = ids(mujoco.mjtObj.mjOBJ_JOINT, [pm.names[1]])[0]
        self._fq, self._fv = int(m.jnt_qposadr[root]), int(m.jnt_dofadr[root])
        self.effort_limit = m.actuator_forcerange[self._act, 1].copy()
        # feet: sole sites, and which geoms belong to which foot (-1: none)
        self._site = {foot: int(ids(mujoco.mjtObj.mjOBJ_SITE, [talos.sole_frame_names[foot]])[0])
                      for foot in (LEFT, RIGHT)}
        self._foot_body = {foot: int(m.site_bodyid[sid]) for foot, sid in self._site.items()}
        self._root_body = int(m.body_rootid[self._foot_body[LEFT]])
        self._geom_foot = np.full(m.ngeom, -1, dtype=int)
        for foot, body in self._foot_body.items():
            self._geom_foot[m.geom_bodyid == body] = foot
        # robot geoms other than the feet, and the terrain's (for the limbs' terrain contacts)
        robot_root = int(m.body_rootid[self._foot_body[LEFT]])
        self._limb_geom = (m.body_rootid[m.geom_bodyid] == robot_root) & (self._geom_foot < 0)
        self._terrain_geom = m.geom_group == TERRAIN_GROUP
        self._fall_drop_m = float(cfg["fall_base_drop_m"])
        self._fall_cos_tilt = float(np.cos(np.radians(cfg["fall_tilt_deg"])))
        # preallocated scratch (the contact loop runs every control period)
        self._rot = np.zeros(9)
        self._cforce = np.zeros(6)
        q0 = initial_configuration(terrain) if terrain is not None else talos.q_reference.copy()
        self.reset(q0)

    # --- state -------------------------------------------------------------------------
    @property
    def time_s(self) -> float:
        """Simulated time [s] since the last reset."""
        return float(self.data.time)

    def reset(self, q_pin: np.ndarray, v_pin: np.ndarray | None = None) -> None:
        """Set the state from Pinocchio's q (nq,) and v (nv,) (zero when None), time 0, command
        zero; the start height for :meth:`fallen` is the base height of ``q_pin``."""
        mj = self._mj
        q = np.asarray(q_pin, dtype=float)
        v = np.zeros(self.nv) if v_pin is None else np.asarray(v_pin, dtype=float)
        if q.shape != (self.nq,) or v.shape != (self.nv,):
            raise ValueError(f"reset needs q ({self.nq},) and v ({self.nv},), got {q.shape} and {v.shape}")
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
            raise ValueError("reset: q or v holds NaN or infinite values")
        d, fq, fv = self.data, self._fq, self._fv
        mj.mj_resetData(self.model, d)
        self.model.actuator_biasprm[self._act, :3] = 0.0
        d.qpos[fq:fq + 3] = q[0:3]
        d.qpos[fq + 3] = q[6]                 # w
        d.qpos[fq + 4:fq + 7] = q[3:6]        # x, y, z
        d.qpos[self._jq] = q[7:]
        mj.mju_quat2Mat(self._rot, d.qpos[fq + 3:fq + 7])
        rot = self._rot.reshape(3, 3)
        d.qvel[fv:fv + 3] = rot @ v[0:3]      # base frame -> world frame
        d.qvel[fv + 3:fv + 6] = v[3:6]        # body frame in both
        d.qvel[self._jv] = v[6:]
        mj.mj_forward(self.model, d)
        self._start_height_m = float(q[2]) - self._higher_sole_z()  # base height above the soles

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """(q (nq,), v (nv,)) in Pinocchio's conventions (see the module doc)."""
        d, fq, fv = self.data, self._fq, self._fv
        q = np.empty(self.nq)
        v = np.empty(self.nv)
        q[0:3] = d.qpos[fq:fq + 3]
        q[3:6] = d.qpos[fq + 4:fq + 7]
        q[6] = d.qpos[fq + 3]
        q[7:] = d.qpos[self._jq]
        self._mj.mju_quat2Mat(self._rot, d.qpos[fq + 3:fq + 7])
        v[0:3] = self._rot.reshape(3, 3).T @ d.qvel[fv:fv + 3]   # world frame -> base frame
        v[3:6] = d.qvel[fv + 3:fv + 6]
        v[6:] = d.qvel[self._jv]
        return q, v

    def step(self, n_steps: int = 1) -> None:
        """Advance ``n_steps`` simulation steps (``sim.timestep_s`` each) under the current command."""
        self._mj.mj_step(self.model, self.data, nstep=int(n_steps))

    # --- command -----------------------------------------------------------------------
    def set_command(self, effort_ff, position, velocity, kp, kd, checked: bool = False) -> None:
        """Hold the joint command until the next one: every step each joint gets
        tau = effort_ff + kp (position - q) + kd (velocity - q_dot), clipped to its effort limit.

        All arguments (nj,) in :attr:`joint_names` order: [N m], [rad], [rad/s], [N m/rad],
        [N m s/rad]. MuJoCo evaluates tau itself every step (ctrl = effort_ff, the PD terms in
        the actuator's affine bias) and, with ``implicitfast``, integrates the kd term
        implicitly, so stiff damping on light links stays stable at 1 ms (the implicit step
        keeps using kd while a joint saturates: a saturated joint is damped slightly more than
        its clipped torque alone would). Raises ValueError
        (and keeps the previous command) on a wrong length, a non-finite value or a negative gain;
        ``checked``: the caller has checked (float arrays of the right length, finite, gains >= 0).
        """
        if checked:
            self._apply(effort_ff, position, velocity, kp, kd)
            return
        n = len(self.joint_names)
        try:
            values = np.array([effort_ff, position, velocity, kp, kd], dtype=float)
        except ValueError:
            values = None   # ragged
        if values is None or values.shape != (5, n):
            raise ValueError(f"the five command arrays must each have {n} values (joint_names order)")
        if not np.all(np.isfinite(values)):
            raise ValueError("the command holds NaN or infinite values")
        ff, pos, vel, kp, kd = values
        if np.any(kp < 0) or np.any(kd < 0):
            raise ValueError("kp and kd must be >= 0")
        self._apply(ff, pos, vel, kp, kd)

    def _apply(self, ff, pos, vel, kp, kd) -> None:
        self.data.ctrl[self._act] = ff
        bias = self.model.actuator_biasprm
        bias[self._act, 0] = kp * pos + kd * vel
        bias[self._act, 1] = -kp
        bias[self._act, 2] = -kd

    def push_base(self, force_w) -> None:
        """An external force (3,) [N], world axes, on the base link at its centre of mass, held
        until the next call (zero ends the push): MuJoCo's ``xfrc_applied`` of the root body.
        The foot wrenches (contacts only) do not include it."""
        force = np.asarray(force_w, dtype=float)
        if force.shape != (3,) or not np.all(np.isfinite(force)):
            raise ValueError(f"push_base needs a finite 3D force, got {force_w!r}")
        self.data.xfrc_applied[self._root_body, :3] = force
        self.data.xfrc_applied[self._root_body, 3:] = 0.0

    def applied_torques(self) -> np.ndarray:
        """Joint torques (nj,) [N m] applied in the last step (after clipping), joint_names order."""
        return self.data.actuator_force[self._act].copy()

    # --- contacts ----------------------------------------------------------------------
    def foot_wrenches(self, in_sole_frame: bool = False) -> dict[int, np.ndarray]:
        """Measured contact wrench on each foot {LEFT, RIGHT: (6,)}: the force the terrain applies
        on the foot [N] and its torque about the foot's sole site [N m], in world axes (or, with
        ``in_sole_frame``, in the sole frame's axes), from the contact forces of the last step's
        constraint solution.

        MuJoCo's ``mj_rnePostConstraint`` sums every constraint force acting on a body into
        ``cfrc_ext`` (torque, force; world axes, about the subtree CoM of the body's root): for a
        foot body these are exactly its terrain contacts (robot geoms never touch each other, no
        other external forces are applied), without a Python loop over contacts.
        """
        mj, m, d = self._mj, self.model, self.data
        mj.mj_rnePostConstraint(m, d)
        out = {}
        for foot, site in self._site.items():
            body = self._foot_body[foot]
            torque, force = d.cfrc_ext[body, :3], d.cfrc_ext[body, 3:]
            # move the reference point from the subtree CoM c to the sole site p:
            # torque_p = torque_c + (c - p) x force
            r = d.subtree_com[self._root_body] - d.site_xpos[site]
            w = np.empty(6)
            w[:3] = force
            w[3] = torque[0] + r[1] * force[2] - r[2] * force[1]
            w[4] = torque[1] + r[2] * force[0] - r[0] * force[2]
            w[5] = torque[2] + r[0] * force[1] - r[1] * force[0]
            if in_sole_frame:
                rot = d.site_xmat[site].reshape(3, 3)  # sole axes in the world
                w[:3], w[3:] = rot.T @ w[:3], rot.T @ w[3:]
            out[foot] = w
        return out

    def foot_wrenches_from_contacts(self) -> dict[int, np.ndarray]:
        """:meth:`foot_wrenches` summed contact by contact (``mj_contactForce``); slower, kept
        as the reference the fast version is tested against."""
        mj, m, d = self._mj, self.model, self.data
        out = {LEFT: np.zeros(6), RIGHT: np.zeros(6)}
        for i in range(d.ncon):
            con = d.contact[i]
            g1, g2 = con.geom
            f1, f2 = self._geom_foot[g1], self._geom_foot[g2]
            if f1 < 0 and f2 < 0:
                continue
            mj.mj_contactForce(m, d, i, self._cforce)
            frame = con.frame.reshape(3, 3)        # rows: normal (geom1 -> geom2), tangents
            # the contact force acts on geom2 along +normal, on geom1 opposite
            f_w = frame.T @ self._cforce[:3]
            t_w = frame.T @ self._cforce[3:]
            for foot, sign in ((f1, -1.0), (f2, 1.0)):
                if foot >= 0:
                    arm = con.pos - d.site_xpos[self._site[foot]]
                    w = out[foot]
                    w[:3] += sign * f_w
                    w[3:] += sign * (np.cross(arm, f_w) + t_w)
        return out

    def limb_terrain_contacts(self) -> list[tuple[str, str]]:
        """(robot body, terrain geom) names of the current contacts between the terrain and a
        robot link other than the feet (a shin on a neighbouring patch's side, a knee on the
        ground): the centroidal plans do not model them, so each one is worth knowing."""
        d = self.data
        if d.ncon == 0:
            return []
        geoms = d.contact.geom[: d.ncon]
        hit = (self._limb_geom[geoms[:, 0]] & self._terrain_geom[geoms[:, 1]]) | (
            self._limb_geom[geoms[:, 1]] & self._terrain_geom[geoms[:, 0]])
        if not hit.any():
            return []
        mj, m = self._mj, self.model
        out = set()
        for g1, g2 in geoms[hit]:
            limb, ground = (g1, g2) if self._limb_geom[g1] else (g2, g1)
            out.add((mj.mj_id2name(m, mj.mjtObj.mjOBJ_BODY, int(m.geom_bodyid[limb])),
                     mj.mj_id2name(m, mj.mjtObj.mjOBJ_GEOM, int(ground))))
        return sorted(out)

    def _higher_sole_z(self) -> float:
        return float(max(self.data.site_xpos[s][2] for s in self._site.values()))

    def sole_placements(self) -> dict[int, tuple[np.ndarray, np.ndarray]]:
        """{LEFT, RIGHT: (position (3,), rotation (3, 3))} of the sole sites in the world."""
        d = self.data
        return {foot: (d.site_xpos[s].copy(), d.site_xmat[s].reshape(3, 3).copy()) for foot, s in self._site.items()}

    def fallen(self) -> bool:
        """Whether the base came more than ``sim.fall_base_drop_m`` closer to the soles than at the
        start (measured from the higher sole: plans lower the CoM by up to ~0.25 m and walk up
        and down slopes, so the world height alone says little) or its z axis tilted more than
        ``sim.fall_tilt_deg`` from the vertical."""
        d, fq = self.data, self._fq
        if d.qpos[fq + 2] - self._higher_sole_z() < self._start_height_m - self._fall_drop_m:
            return True
        w, x, y, z = d.qpos[fq + 3:fq + 7]
        # z-z entry of the rotation matrix of a unit quaternion: cos(tilt)
        cos_tilt = 1.0 - 2.0 * (x * x + y * y) / (w * w + x * x + y * y + z * z)
        return bool(cos_tilt < self._fall_cos_tilt)

    initial_configuration = staticmethod(initial_configuration)
