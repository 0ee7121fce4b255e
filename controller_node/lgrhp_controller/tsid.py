"""Task-space inverse dynamics for Talos (the approach of TSID), one QP per control tick.

Decision variables x = [dv (nv), f (12 per stance foot)]: the generalised acceleration and
the 3D forces at the 4 sole corners of each stance foot (world frame), as in the centroidal
plan. The joint torques follow from the actuated rows of the dynamics and are bounded.

Equalities: the floating-base rows of  M dv + h = J_c^T f  (6), and each stance foot's sole
acceleration  J dv + J_dot v = -kd v_foot  (6 per foot: a contact that does not slide or turn).
Inequalities: per corner a friction pyramid and a unilateral force (together the centre of
pressure stays in the sole rectangle), each foot's total normal force below the force ramp's
bound, |tau| below the URDF's effort limits, and each joint's acceleration such that it stays
inside its URDF range over a short horizon (``controller.joint_limits``).
Cost (weighted least squares, weights and gains in the config's ``controller`` section):
centroidal momentum rate (CoM PD on the plan's CoM and the plan's force-implied acceleration;
angular momentum P on the plan's L), the swing sole's pose (PD on the min-jerk swing), the base
orientation (upright, yaw following the feet), a posture (the SRDF half_sitting), the corner
forces toward the plan's, and a small acceleration regularisation.

Solved with ProxSuite's dense ProxQP; one solver per contact mode (both feet, left, right), so
each keeps its dimensions and warm start.
"""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass

import numpy as np

from lgrhp_controller import native_tick, qp_function
from lgrhp_controller.qp_terms import contact_rows, torque_rows
from lgrhp_controller.reference import CentroidalReference
from lgrhp_core import LEFT, RIGHT
from lgrhp_core.config import ConfigError, load_config
from lgrhp_core.margins import contact_margins
from lgrhp_core.talos import load_talos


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


def _status_names() -> dict:
    """{ProxSuite solver status: its name} (a dict lookup per tick instead of an enum's str)."""
    import proxsuite

    return {value: name for name, value in proxsuite.proxqp.QPSolverOutput.__members__.items()}


_STATUS_NAMES = _status_names()
_STATUS_NAMES_BY_CODE = {int(value.value): name for value, name in _STATUS_NAMES.items()}  # the compiled tick's codes


class QpInfeasible(RuntimeError):
    """The inverse-dynamics QP has no solution at this state."""


def controller_friction_coefficient(controller_cfg: dict, cfg: dict, plans_mu: float) -> float:
    """The mu of the QP's 4-facet pyramids: ``controller.friction_pyramid`` ``plan`` (the plans'
    own, ``plans_mu``) or ``world``: the largest such pyramid inside the simulator's elliptic cone
    (its diagonals at ``sim.friction_coefficient``: mu_world / sqrt(2)) times
    ``contact.friction_use_max``. On the large downhill slope of CS2 the plans' 0.3 along the
    slope is at or below what standing there needs (tan 17-25 deg = 0.31-0.47)."""
    choice = controller_cfg.get("friction_pyramid", "plan")
    if choice == "plan":
        return plans_mu
    if choice != "world":
        raise ConfigError(f"controller.friction_pyramid = {choice!r} is neither 'plan' nor 'world'")
    use_max = float(cfg["contact"].get("friction_use_max", 1.0))
    return use_max * float(cfg["sim"]["friction_coefficient"]) / math.sqrt(2.0)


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
        # the plans' contact margins (lgrhp_core.margins): the same inset force points and
        # share of the friction pyramid while tracking; the plan's forces are only a reference
        margins = contact_margins(cfg)
        keep = self.cfg.get("contact_margins", "plan")
        if keep not in ("plan", "sole"):
            raise ConfigError(f"controller.contact_margins = {keep!r} is neither 'plan' nor 'sole'")
        if keep == "plan":
            self.mu = margins.planned_friction_coefficient
            self.corners_sole = margins.contact_points_sole(self.talos.foot.corners_sole)
        else:  # "sole": the whole sole and the whole pyramid
            self.mu = margins.friction_coefficient
            self.corners_sole = self.talos.foot.corners_sole.copy()
        self.mu = controller_friction_coefficient(self.cfg, cfg, self.mu)
        self.tau_max = np.array(self.model.effortLimit[6:])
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
        self._qp_functions: dict = {}
        self.log = lambda line: print(f"[wbc] {line}", file=sys.stderr, flush=True)  # a node sets its logger
        self.min_normal_force_n = float(self.cfg["min_normal_force_n"])
        # the legs move freely to place the CoM; the torso stays near the posture
        self.leg_joints = np.array([name.startswith("leg_") for name in list(self.qp_model.names)[2:]])
        self.qp_function_mode = str(self.cfg.get("qp_function", "compiled"))
        # every joint of the QP's model but the free flyer has one coordinate (revolute): the
        # posture error is a difference of angles
        if self.qp_model.nq != self.nv_qp + 1:
            raise ValueError(f"the QP's model has joints with more coordinates than velocities (nq {self.qp_model.nq}, "
                             f"nv {self.nv_qp})")
        self.joint_posture_qp = self.q_posture_qp[7:].copy()
        # the QP's joints stay this far inside their URDF range, looking this far ahead
        limits = self.cfg["joint_limits"]
        # (disabled: a margin so far outside the range that the rows never bind)
        self.joint_limit_margin_rad = float(limits["margin_rad"]) if limits.get("enabled", True) else -1.0e3
        self.joint_limit_horizon_s = float(limits["horizon_s"])
        self.q_lower_qp = np.array(self.qp_model.lowerPositionLimit[7:])
        self.q_upper_qp = np.array(self.qp_model.upperPositionLimit[7:])
        self.tick_mode = str(self.cfg.get("tick", "native"))
        if self.tick_mode not in ("native", "python"):
            raise ValueError(f"controller.tick: {self.tick_mode!r} is neither 'native' nor 'python'")
        self._native = None  # the compiled tick (lgrhp_controller.native_tick), made by prepare()
        self.qp_eps_abs = 1e-6  # ProxSuite's absolute tolerance, in both ticks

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

    def _frame_terms(self, frame_id: int, inputs: dict, prefix: str) -> None:
        """J (6, nv), drift J_dot v (6,) and velocity (6,) of a frame, world-aligned at its origin,
        into the QP function's inputs ``<prefix>_jac``, ``_drift``, ``_vel``."""
        pin = self._pin
        rf = pin.LOCAL_WORLD_ALIGNED
        inputs[prefix + "_jac"][...] = pin.getFrameJacobian(self.qp_model, self.data, frame_id, rf)
        inputs[prefix + "_drift"][...] = pin.getFrameClassicalAcceleration(self.qp_model, self.data, frame_id, rf).vector
        inputs[prefix + "_vel"][...] = pin.getFrameVelocity(self.qp_model, self.data, frame_id, rf).vector

    # -- the QP ---------------------------------------------------------------------------
    def _solver(self, stance: tuple, n: int, n_eq: int, n_in: int):
        if stance not in self._qps:
            self._qps[stance] = [self._new_qp(n, n_eq, n_in), False]
        return self._qps[stance]

    def _new_qp(self, n: int, n_eq: int, n_in: int):
        import proxsuite

        qp = proxsuite.proxqp.dense.QP(n, n_eq, n_in)
        qp.settings.eps_abs = self.qp_eps_abs
        qp.settings.max_iter = int(self.cfg["qp_max_iterations"])
        qp.settings.max_iter_in = int(self.cfg["qp_max_inner_iterations"])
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
        x, status = self._result(qp)
        if x is None:
            # the warm-started update can end in a false infeasibility report on problems a
            # fresh solve handles (seen at contact switches): start this mode's solver over
            qp = self._qps[key][0] = self._new_qp(h.shape[0], eq_a.shape[0], c_in.shape[0])
            qp.init(h, g, eq_a, eq_b, c_in, l_in, u_in)
            qp.solve()
            x, status = self._result(qp)
        return x, status

    @staticmethod
    def _result(qp) -> tuple[np.ndarray | None, str]:
        """(the solution, or None unless solved with a finite one; ProxSuite's status name)."""
        results = qp.results  # each attribute read of the binding costs: read once
        status = _STATUS_NAMES[results.info.status]
        x = np.array(results.x)
        return (x if "SOLVED" in status and math.isfinite(float(x.sum())) else None), status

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
        if self._native is not None:
            return self._native.update(q, v)
        self._update(q, v)
        return self._sole_placements(), self.data.com[0].copy()

    def compute(self, q: np.ndarray, v: np.ndarray, ref: CentroidalReference, state_updated: bool = False) -> ControlOutput:
        """Torques for state (q (nq,), v (nv,)) in Pinocchio conventions tracking ``ref``
        (``state_updated``: :meth:`update_state` was just called with the same q, v).

        Pinocchio's terms and the rotation errors are computed here; the QP's matrices come from
        the contact mode's compiled function (:mod:`.qp_function`), which composes the tasks
        (:mod:`.tasks`) and constraints (:mod:`.constraints`).
        """
        if self._native is not None:
            return self._native_compute(q, v, ref, state_updated)
        if not state_updated:
            self._update(q, v)
        q_full = q
        q, v = self._qr, self._vr  # the QP model's
        d, pin = self.data, self._pin
        stance = qp_function.STANCES[ref.feet[LEFT].in_contact, ref.feet[RIGHT].in_contact]
        function = self._qp_function(stance)
        inputs = function.inputs
        inputs["mass_matrix_upper"][...] = d.M
        inputs["nle"][...] = d.nle
        inputs["ag"][...] = d.Ag
        inputs["dag"][...] = d.dAg
        inputs["v"][...] = v
        com = d.com[0].copy()
        inputs["com_w"][...] = com
        inputs["com_vel_w"][...] = d.vcom[0]
        self._frame_terms(self.base_id, inputs, "base")
        soles = {f: d.oMf[i] for f, i in self.sole_ids.items()}
        # the base upright, its yaw between the feet's yaws
        heading = soles[LEFT].rotation[:2, 0] + soles[RIGHT].rotation[:2, 0]
        yaw = math.atan2(heading[1], heading[0])
        c, s = math.cos(yaw), math.sin(yaw)
        base_rot_des = np.array(((c, -s, 0.0), (s, c, 0.0), (0.0, 0.0, 1.0)))  # Rz(yaw)
        inputs["base_rotation_error_w"][...] = pin.log3(base_rot_des @ d.oMf[self.base_id].rotation.T)
        np.subtract(self.joint_posture_qp, q[7:], out=inputs["q_error"])
        inputs["com_pos_ref"][...] = ref.com_pos_w
        inputs["com_vel_ref"][...] = ref.com_vel_w
        inputs["com_acc_ref"][...] = ref.com_acc_w
        inputs["ang_mom_ref"][...] = ref.ang_mom_w
        inputs["ang_mom_rate_ref"][...] = ref.ang_mom_rate_w
        for foot in (LEFT, RIGHT):
            foot_ref, placement = ref.feet[foot], soles[foot]
            self._frame_terms(self.sole_ids[foot], inputs, f"sole_{foot}")
            if foot_ref.in_contact:
                inputs[f"sole_{foot}_rot"][...] = placement.rotation
                inputs[f"sole_{foot}_corner_forces"][...] = foot_ref.corner_forces_w.reshape(12)
                inputs[f"sole_{foot}_max_normal_force"][0] = foot_ref.max_normal_force_n
            else:
                error = inputs[f"swing_{foot}_pose_error"]
                error[:3] = foot_ref.pos_w - placement.translation
                error[3:] = pin.log3(foot_ref.rot_w @ placement.rotation.T)
                inputs[f"swing_{foot}_vel_ref"][...] = foot_ref.vel_w
                inputs[f"swing_{foot}_acc_ref"][...] = foot_ref.acc_w
        qp = function()

        x, status = self._solve(stance, *(qp[name] for name in qp_function.OUTPUTS))
        if x is None:
            # No torques within the limits keep the stance feet flat with forces in their cones:
            # solve without the torque rows (the torques are clipped below) rather than give up.
            rows = contact_rows(len(stance))
            x, status = self._solve(stance + ("relaxed",), qp["h"], qp["g"], qp["eq_a"], qp["eq_b"], qp["c_in"][rows],
                                    qp["l_in"][rows], qp["u_in"][rows])
            if x is None:
                raise QpInfeasible(f"inverse-dynamics QP: {status} (also without torque limits)")
            status += "_WITHOUT_TORQUE_LIMITS"
        # the actuated rows of the dynamics: tau = M_j dv + h_j - Jc_j^T f, the torque limits' rows
        tau = qp["c_in"][torque_rows(len(stance), self.nv_qp - 6)] @ x + d.nle[6:]
        return self._output(stance, x, tau, q_full, com, d.Ag[3:6] @ v, soles, status)

    def _qp_function(self, stance: tuple) -> qp_function.QpFunction:
        """The contact mode's QP function, built on its first use (~0.3 s from the cache)."""
        if stance not in self._qp_functions:
            self._qp_functions[stance] = qp_function.QpFunction(self, stance, self.qp_function_mode, self.log)
        return self._qp_functions[stance]

    def prepare(self) -> None:
        """Build the QP functions of every contact mode of a walk now (not in the first ticks),
        and, with ``controller.tick: native``, the compiled tick (without it: the Python tick)."""
        for stance in qp_function.CONTACT_MODES:
            self._qp_function(stance)
        if self.tick_mode == "native" and self._native is None:
            try:
                self._native = native_tick.NativeTick(self, self.log)
            except qp_function.CompileError as exc:
                self.log(f"{exc}: the controller's tick runs in Python (the same torques, slower)")
                self.tick_mode = "python"

    def _native_compute(self, q: np.ndarray, v: np.ndarray, ref: CentroidalReference, state_updated: bool) -> ControlOutput:
        """:meth:`compute` through the compiled tick."""
        if not state_updated:
            self._native.update(q, v)
        stance, x, tau, dv, com, ang_mom, sole_pos, status, relaxed = self._native.compute(ref)
        name = _STATUS_NAMES_BY_CODE.get(status, str(status))
        if x is None and status == native_tick.LIBRARY_ERROR:
            raise QpInfeasible("inverse-dynamics QP: the compiled tick's libraries raised an error at this state")
        if x is None:
            raise QpInfeasible(f"inverse-dynamics QP: {name} (also without torque limits)")
        nv = self.nv_qp
        forces = {foot: x[nv + 12 * i:nv + 12 * i + 12].reshape(4, 3) for i, foot in enumerate(stance)}
        return ControlOutput(tau, dv, forces, com, ang_mom, sole_pos, name + "_WITHOUT_TORQUE_LIMITS" * relaxed)

    def _output(self, stance: tuple, x: np.ndarray, tau: np.ndarray, q_full: np.ndarray, com: np.ndarray,
                ang_mom: np.ndarray, soles: dict, status: str) -> ControlOutput:
        """The whole robot's command from a QP solution: the QP's joints' torques ``tau``, and the
        gravity torque on the locked ones."""
        nv = self.nv_qp
        forces = {foot: x[nv + 12 * i:nv + 12 * i + 12].reshape(4, 3) for i, foot in enumerate(stance)}
        tau_full = self._pin.computeGeneralizedGravity(self.model, self.full_data, q_full)[6:]
        tau_full[self.active] = tau
        dv_full = np.zeros(self.nv)
        dv_full[self.v_map] = x[:nv]
        sole_pos = {f: s.translation.copy() for f, s in soles.items()}
        np.minimum(np.maximum(tau_full, -self.tau_max, out=tau_full), self.tau_max, out=tau_full)
        return ControlOutput(tau_full, dv_full, forces, com, ang_mom, sole_pos, status)

    def joint_targets(self, q: np.ndarray, v: np.ndarray, dv: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """(position (na,), velocity (na,)) targets of the joint PD over the next ``dt`` [s]:
        the QP's joints where their acceleration ``dv`` (nv,) takes them, the locked ones the posture."""
        position = np.where(self.locked, self.q_posture[7:], q[7:] + v[6:] * dt + 0.5 * dv[6:] * dt * dt)
        velocity = np.where(self.locked, 0.0, v[6:] + dv[6:] * dt)
        return position, velocity
