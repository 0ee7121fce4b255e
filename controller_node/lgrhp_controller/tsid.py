"""Task-space inverse dynamics for Talos (the approach of TSID), one QP per control tick.

Decision variables x = [dv (nv), f (12 per stance foot)]: the generalised acceleration and
the 3D forces at the 4 sole corners of each stance foot (world frame), as in the centroidal
plan. The joint torques follow from the actuated rows of the dynamics and are bounded.

Equalities: the floating-base rows of  M dv + h = J_c^T f  (6), and each stance foot's sole
acceleration  J dv + J_dot v = -kd v_foot  (6 per foot: a contact that does not slide or turn).
Inequalities: per corner a friction pyramid and a unilateral force (together the centre of
pressure stays in the sole rectangle), each foot's total normal force below the force ramp's
bound, and |tau| below the URDF's effort limits.
Cost (weighted least squares, weights and gains in the config's ``controller`` section):
centroidal momentum rate (CoM PD on the plan's CoM and the plan's force-implied acceleration;
angular momentum P on the plan's L), the swing sole's pose (PD on the min-jerk swing), the base
orientation (upright, yaw following the feet), a posture (the SRDF half_sitting), the corner
forces toward the plan's, and a small acceleration regularisation.

Solved with ProxSuite's dense ProxQP; one solver per contact mode (both feet, left, right), so
each keeps its dimensions and warm start.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lgrhp_core import LEFT, RIGHT
from lgrhp_core.config import load_config
from lgrhp_core.talos import load_talos
from lgrhp_controller.reference import CentroidalReference


@dataclass
class ControlOutput:
    """tau (na,) joint torques; dv (nv,); forces {foot: (4, 3)} world frame; the measured
    CoM (3,), angular momentum about the CoM (3,) and sole positions {foot: (3,)}."""

    tau: np.ndarray
    dv: np.ndarray
    forces: dict
    com_w: np.ndarray
    ang_mom_w: np.ndarray
    sole_pos_w: dict
    qp_status: str


class QpInfeasible(RuntimeError):
    """The inverse-dynamics QP has no solution at this state."""


class WholeBodyController:
    """Inverse dynamics of the Pinocchio Talos model (``lgrhp_core.talos``), joints in Pinocchio order.

    The interface is the whole robot: ``compute`` takes q (nq,), v (nv,) of the full model and
    returns a torque for every joint. The QP itself runs on ``qp_model``, the legs and torso
    (Pinocchio's reduced model with the arms, grippers and head locked at the posture, the
    config's ``locked_joints``): those joints are held by the simulator's joint PD
    (``joint_kp``, ``joint_kd``) around the posture, their feed-forward torque the gravity
    torque of the full model. 38 -> 20 DoF: at 500 Hz the QP, not the robot, costs the time,
    and the arms barely move while walking.
    """

    def __init__(self) -> None:
        import pinocchio as pin

        cfg = load_config()
        self.cfg = cfg["controller"]
        self.talos = load_talos()
        self.model = self.talos.model  # the full robot
        self.full_data = self.model.createData()
        self.nv, self.na = self.model.nv, self.model.nv - 6
        self.mass_kg = self.talos.mass_kg
        self.weight_n = self.mass_kg * 9.81
        self.mu = float(cfg["contact"]["friction_coefficient"])
        self.tau_max = np.array(self.model.effortLimit[6:])
        self.corners_sole = self.talos.foot.corners_sole.copy()
        self.q_posture = self.talos.q_reference.copy()
        self.joint_names = [self.model.names[i] for i in range(2, self.model.njoints)]
        # the QP's model: the full model with the locked joints fixed at the posture
        locked_cfg = self.cfg["locked_joints"]
        self.locked = np.array([n.startswith(tuple(locked_cfg["prefixes"])) for n in self.joint_names])  # (na,)
        self.active = ~self.locked  # the QP's joints
        self.qp_model = pin.buildReducedModel(
            self.model, [self.model.getJointId(n) for n, lock in zip(self.joint_names, self.locked) if lock], self.q_posture)
        self.data = self.qp_model.createData()
        joints = [self.model.joints[self.model.getJointId(n)] for n in list(self.qp_model.names)[2:]]
        self.q_map = np.concatenate((np.arange(7), [j.idx_q for j in joints]))  # QP q = full q[q_map]
        self.v_map = np.concatenate((np.arange(6), [j.idx_v for j in joints]))  # QP v = full v[v_map]
        self.nv_qp = self.qp_model.nv
        self.tau_max_qp = np.array(self.qp_model.effortLimit[6:])
        self.q_posture_qp = self.q_posture[self.q_map]
        self.sole_ids = {f: self.qp_model.getFrameId(self.model.frames[i].name) for f, i in self.talos.sole_frame_ids.items()}
        self.base_id = self.qp_model.getFrameId("base_link")
        # joint PD sent with the torques: damping on the QP's joints, a stiff hold on the locked
        # ones (stiffness scaled by each joint's effort limit: the weak wrists get soft gains)
        pd = self.cfg["joint_pd"]
        self.joint_kp = np.where(self.locked, float(locked_cfg["kp_per_effort_limit"]) * self.tau_max, float(pd["kp"]))
        self.joint_kd = np.where(self.locked, float(locked_cfg["kd_per_kp_s"]) * self.joint_kp, float(pd["kd"]))
        g = self.cfg["gains"]
        self.kp = {k: float(v) for k, v in g.items()}
        self.w = {k: float(v) for k, v in self.cfg["weights"].items()}
        self._pin = pin
        self._qps: dict = {}
        self._lower = np.tril_indices(self.nv_qp, -1)
        # bounds of one foot's 21 force rows: 4 pyramid facets and the unilateral force per
        # corner, then the foot's total normal force (its upper bound is set per tick)
        self._corner_lower = np.full(21, -1e20)
        self._corner_lower[4:20:5] = float(self.cfg["min_normal_force_n"])
        self._corner_upper = np.zeros(21)
        self._corner_upper[4:20:5] = 1e20
        self._eye4 = np.eye(4)
        # the legs move freely to place the CoM; the torso stays near the posture
        legs = np.array([name.startswith("leg_") for name in list(self.qp_model.names)[2:]])
        self.posture_weights = np.where(legs, self.w["posture_legs"], self.w["posture_upper_body"])

    # -- kinematics -----------------------------------------------------------------------
    def sole_poses(self, q: np.ndarray) -> dict:
        """{foot: (pos (3,), rot (3, 3))} world placements of the sole frames at the full q (nq,)."""
        self._pin.framesForwardKinematics(self.qp_model, self.data, q[self.q_map])
        return self._sole_placements()

    def _sole_placements(self) -> dict:
        """{foot: (pos, rot)} copies of the sole placements in ``data`` (after a kinematics pass)."""
        d = self.data
        return {f: (d.oMf[i].translation.copy(), d.oMf[i].rotation.copy()) for f, i in self.sole_ids.items()}

    def _update(self, q: np.ndarray, v: np.ndarray) -> None:
        """The QP model's terms at the full (q, v), kept with the reduced (q, v) for compute."""
        pin, m, d = self._pin, self.qp_model, self.data
        q, v = self._qr, self._vr = q[self.q_map], v[self.v_map]
        pin.computeAllTerms(m, d, q, v)  # M, nle, joint Jacobians, CoM, Jcom, centroidal map Ag
        pin.updateFramePlacements(m, d)
        pin.dccrba(m, d, q, v)  # Ag and its time derivative
        pin.forwardKinematics(m, d, q, v, np.zeros(self.nv_qp))  # accelerations with dv = 0: the drifts J_dot v

    def _frame_terms(self, frame_id: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(J (6, nv), drift J_dot v (6,), velocity (6,)) of a frame, world-aligned at its origin."""
        pin = self._pin
        rf = pin.LOCAL_WORLD_ALIGNED
        jac = pin.getFrameJacobian(self.qp_model, self.data, frame_id, rf)
        drift = pin.getFrameClassicalAcceleration(self.qp_model, self.data, frame_id, rf).vector
        vel = pin.getFrameVelocity(self.qp_model, self.data, frame_id, rf).vector
        return jac, drift, vel

    # -- the QP ---------------------------------------------------------------------------
    def _solver(self, stance: tuple, n: int, n_eq: int, n_in: int):
        if stance not in self._qps:
            self._qps[stance] = [self._new_qp(n, n_eq, n_in), False]
        return self._qps[stance]

    @staticmethod
    def _new_qp(n: int, n_eq: int, n_in: int):
        import proxsuite

        qp = proxsuite.proxqp.dense.QP(n, n_eq, n_in)
        qp.settings.eps_abs = 1e-6
        qp.settings.verbose = False
        qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        return qp

    def _solve(self, key: tuple, h, g, eq_a, eq_b, c_in, l_in, u_in):
        """(x or None, status) of one QP, warm-started from this contact mode's last solution."""
        entry = self._solver(key, h.shape[0], eq_a.shape[0], c_in.shape[0])
        qp = entry[0]
        if not entry[1]:
            qp.init(h, g, eq_a, eq_b, c_in, l_in, u_in)
            entry[1] = True
        else:
            qp.update(h, g, eq_a, eq_b, c_in, l_in, u_in)
        qp.solve()
        status = str(qp.results.info.status).split(".")[-1]
        if "SOLVED" not in status or not np.all(np.isfinite(qp.results.x)):
            # the warm-started update can end in a false infeasibility report on problems a
            # fresh solve handles (seen at contact switches): start this mode's solver over
            qp = self._qps[key][0] = self._new_qp(h.shape[0], eq_a.shape[0], c_in.shape[0])
            qp.init(h, g, eq_a, eq_b, c_in, l_in, u_in)
            qp.solve()
            status = str(qp.results.info.status).split(".")[-1]
        x = qp.results.x
        if "SOLVED" not in status or not np.all(np.isfinite(x)):
            return None, status
        return x.copy(), status

    def centroidal_state(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """x = [c, c_dot, L] (9,) of the FULL model at (q (nq,), v (nv,)): CoM, its velocity and
        the angular momentum about it, world frame (what the planner plans from; the QP's model
        has the arms locked at the posture)."""
        pin, d = self._pin, self.full_data
        pin.computeCentroidalMomentum(self.model, d, q, v)
        return np.concatenate((d.com[0], d.hg.linear / self.mass_kg, d.hg.angular))

    def update_state(self, q: np.ndarray, v: np.ndarray) -> tuple[dict, np.ndarray]:
        """Kinematics and dynamics at (q, v) for the next :meth:`compute` with ``state_updated``;
        returns the sole poses {foot: (pos, rot)} and the CoM (3,) (what a reference needs)."""
        self._update(q, v)
        return self._sole_placements(), self.data.com[0].copy()

    def compute(self, q: np.ndarray, v: np.ndarray, ref: CentroidalReference, state_updated: bool = False) -> ControlOutput:
        """Torques for state (q (nq,), v (nv,)) in Pinocchio conventions tracking ``ref``
        (``state_updated``: :meth:`update_state` was just called with the same q, v).

        The QP is assembled with block operations (no per-row Python loops): at 500 Hz the
        assembly, not the solve, is what costs time in Python.
        """
        pin = self._pin
        if not state_updated:
            self._update(q, v)
        q_full = q
        q, v = self._qr, self._vr  # the QP model's
        d, nv, na, w = self.data, self.nv_qp, self.nv_qp - 6, self.w
        stance = tuple(f for f in (LEFT, RIGHT) if ref.feet[f].in_contact)
        nf = 12 * len(stance)
        n = nv + nf
        h = np.zeros((n, n))
        g = np.zeros(n)

        # task rows weight |jac dv - target|^2, stacked and added to (h, g) in one product
        task_jacs, task_targets, task_weights = [], [], []

        def cost(jac: np.ndarray, target: np.ndarray, weight: float) -> None:
            task_jacs.append(jac)
            task_targets.append(target)
            task_weights.append(np.full(len(target), weight))

        com, com_vel = d.com[0].copy(), d.vcom[0].copy()
        ang_mom = d.Ag[3:6] @ v
        drift_h = d.dAg @ v
        kp_c = self.kp["com_kp"]
        com_acc_des = ref.com_acc_w + kp_c * (ref.com_pos_w - com) + 2 * np.sqrt(kp_c) * (ref.com_vel_w - com_vel)
        ang_rate_des = ref.ang_mom_rate_w + self.kp["angular_momentum_kp"] * (ref.ang_mom_w - ang_mom)
        cost(d.Ag[0:3], self.mass_kg * com_acc_des - drift_h[0:3], w["momentum_linear"] / self.mass_kg**2)
        cost(d.Ag[3:6], ang_rate_des - drift_h[3:6], w["momentum_angular"])

        # base orientation: upright, yaw between the feet's yaws
        soles = {f: d.oMf[i] for f, i in self.sole_ids.items()}
        heading = soles[LEFT].rotation[:2, 0] + soles[RIGHT].rotation[:2, 0]
        rot_des = pin.rpy.rpyToMatrix(0.0, 0.0, float(np.arctan2(heading[1], heading[0])))
        jb, driftb, velb = self._frame_terms(self.base_id)
        err = pin.log3(rot_des @ d.oMf[self.base_id].rotation.T)  # world-frame rotation error
        kp_b = self.kp["base_orientation_kp"]
        cost(jb[3:6], kp_b * err - 2 * np.sqrt(kp_b) * velb[3:6] - driftb[3:6], w["base_orientation"])

        # posture and regularisation: diagonal terms
        kp_p = self.kp["posture_kp"]
        q_err = pin.difference(self.qp_model, q, self.q_posture_qp)[6:]
        diag = h.reshape(-1)[:: n + 1]  # a view of h's diagonal
        diag[6:nv] += self.posture_weights
        g[6:nv] -= self.posture_weights * (kp_p * q_err - 2 * np.sqrt(kp_p) * v[6:])
        diag[:nv] += w["acceleration_regularisation"]

        eq_a = np.zeros((6 + 6 * len(stance), n))
        eq_b = np.zeros(6 + 6 * len(stance))
        c_in = np.zeros((21 * len(stance) + na, n))
        l_in = np.full(c_in.shape[0], -1e20)
        u_in = np.zeros(c_in.shape[0])
        jc_all = np.zeros((nf, nv))
        sole_pos = {}
        for foot in (LEFT, RIGHT):
            fr = ref.feet[foot]
            jac, drift, vel = self._frame_terms(self.sole_ids[foot])
            placement = soles[foot]
            rot = placement.rotation
            sole_pos[foot] = placement.translation.copy()
            if not fr.in_contact:
                kp_f = self.kp["swing_foot_kp"]
                err6 = np.concatenate((fr.pos_w - placement.translation, pin.log3(fr.rot_w @ rot.T)))
                acc_des = fr.acc_w + kp_f * err6 + 2 * np.sqrt(kp_f) * (fr.vel_w - vel)
                cost(jac, acc_des - drift, w["swing_foot"])
                continue
            i = stance.index(foot)
            eq_a[6 + 6 * i:12 + 6 * i, :nv] = jac
            eq_b[6 + 6 * i:12 + 6 * i] = -drift - self.kp["contact_kp"] * vel
            # corner point Jacobians: J_lin - [r]x J_ang with r = R c
            r = self.corners_sole @ rot.T  # (4, 3)
            skews = np.zeros((4, 3, 3))
            skews[:, 0, 1], skews[:, 0, 2], skews[:, 1, 2] = -r[:, 2], r[:, 1], -r[:, 0]
            skews[:, 1, 0], skews[:, 2, 0], skews[:, 2, 1] = r[:, 2], -r[:, 1], r[:, 0]
            jc_all[12 * i:12 * i + 12] = (jac[None, 0:3] - skews @ jac[3:6]).reshape(12, nv)
            # per corner: 4 pyramid facets (<= 0) and the unilateral normal force (>= min)
            normal, t1, t2 = rot[:, 2], rot[:, 0], rot[:, 1]
            block = np.array([t1 - self.mu * normal, -t1 - self.mu * normal, t2 - self.mu * normal,
                              -t2 - self.mu * normal, normal])
            rows = slice(21 * i, 21 * i + 21)
            cols = slice(nv + 12 * i, nv + 12 * i + 12)
            # block diagonal, one 5 x 3 block per corner: kron(I_4, block)
            c_in[21 * i:21 * i + 20, cols] = (self._eye4[:, None, :, None] * block[None, :, None, :]).reshape(20, 12)
            c_in[21 * i + 20, cols] = np.concatenate((normal, normal, normal, normal))
            l_in[rows], u_in[rows] = self._corner_lower, self._corner_upper
            u_in[21 * i + 20] = max(fr.max_normal_force_n, 0.0)  # the total normal force: the force ramp
            # forces toward the plan's
            diag[nv + 12 * i:nv + 12 * i + 12] += w["force_reference"]
            g[cols] -= w["force_reference"] * fr.corner_forces_w.reshape(12)

        jac = np.concatenate(task_jacs)
        weights = np.concatenate(task_weights)
        h[:nv, :nv] += jac.T @ (weights[:, None] * jac)
        g[:nv] -= jac.T @ (weights * np.concatenate(task_targets))

        # dynamics M dv + h = S^T tau + Jc^T f: floating-base rows equal, joint rows give tau
        m_full = d.M.copy()  # Pinocchio fills the upper triangle only
        m_full[self._lower] = m_full.T[self._lower]
        eq_a[:6, :nv] = m_full[:6]
        eq_a[:6, nv:] = -jc_all[:, :6].T
        eq_b[:6] = -d.nle[:6]
        tau_rows = slice(21 * len(stance), None)
        c_in[tau_rows, :nv] = m_full[6:]
        c_in[tau_rows, nv:] = -jc_all[:, 6:].T
        l_in[tau_rows] = -self.tau_max_qp - d.nle[6:]
        u_in[tau_rows] = self.tau_max_qp - d.nle[6:]

        x, status = self._solve(stance, h, g, eq_a, eq_b, c_in, l_in, u_in)
        if x is None:
            # No torques within the limits keep the stance feet flat with forces in their cones:
            # solve without the torque rows (the torques are clipped below) rather than give up.
            contact_rows = slice(0, 21 * len(stance))
            x, status = self._solve(stance + ("relaxed",), h, g, eq_a, eq_b, c_in[contact_rows], l_in[contact_rows],
                                    u_in[contact_rows])
            if x is None:
                raise QpInfeasible(f"inverse-dynamics QP: {status} (also without torque limits)")
            status += "_WITHOUT_TORQUE_LIMITS"
        dv, f = x[:nv], x[nv:]
        tau = m_full[6:] @ dv + d.nle[6:] - jc_all[:, 6:].T @ f
        forces = {foot: f[12 * i:12 * i + 12].reshape(4, 3) for i, foot in enumerate(stance)}
        # the whole robot: the QP's joints, and the gravity torque on the locked ones
        tau_full = self._pin.computeGeneralizedGravity(self.model, self.full_data, q_full)[6:]
        tau_full[self.active] = tau
        dv_full = np.zeros(self.nv)
        dv_full[self.v_map] = dv
        return ControlOutput(np.clip(tau_full, -self.tau_max, self.tau_max), dv_full, forces, com, ang_mom, sole_pos, status)

    def joint_targets(self, q: np.ndarray, v: np.ndarray, dv: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """(position (na,), velocity (na,)) targets of the joint PD over the next ``dt`` [s]:
        the QP's joints where their acceleration ``dv`` (nv,) takes them, the locked ones the posture."""
        position = np.where(self.locked, self.q_posture[7:], q[7:] + v[6:] * dt + 0.5 * dv[6:] * dt * dt)
        velocity = np.where(self.locked, 0.0, v[6:] + dv[6:] * dt)
        return position, velocity
