"""The inverse-dynamics QP of one contact mode as one compiled CasADi function of the tick's inputs.

At 500 Hz the QP's assembly, written as ~150 small numpy operations, cost more than ProxSuite's
solve (Python's overhead per operation, not the arithmetic). Here the tasks
(:mod:`lgrhp_controller.tasks`) and constraints (:mod:`lgrhp_controller.constraints`) are
composed once per contact mode into an SX function, with the structural zeros of the Jacobians
and of the mass matrix known from the kinematic tree. CasADi generates its C code, the system's
C compiler builds it once into the cache (``$LGRHP_CACHE_DIR`` or ``~/.cache/lgrhp``, keyed by
the code's hash; ``./lgrhp setup`` builds the three contact modes), and each tick evaluates it
through a function buffer that reads the inputs from and writes the matrices into preallocated
numpy arrays: one call, no conversion. Without a compiler (or with ``controller.qp_function:
interpreted``) CasADi's SX virtual machine evaluates the same function, about 10x slower.

Inputs (world frame, the QP model's joints, see :func:`input_shapes`): Pinocchio's terms at
(q, v), the frames' Jacobians, drifts and velocities, the rotation errors (log maps, computed
with Pinocchio), the reference, and the config's gains and weights (``params``, so a changed
gain needs no new build). Outputs: H, g, A, b, C, l, u of :mod:`lgrhp_controller.qp_terms`.

``python -m lgrhp_controller.build_qp_functions`` builds the cache (what ``./lgrhp setup`` runs).
"""
from __future__ import annotations

import hashlib
import os
import subprocess
import tempfile
from pathlib import Path
from types import SimpleNamespace

import casadi as ca
import numpy as np

from lgrhp_controller import constraints, tasks
from lgrhp_controller.qp_terms import QpTerms
from lgrhp_core import LEFT, RIGHT

OUTPUTS = ("h", "g", "eq_a", "eq_b", "c_in", "l_in", "u_in")
#: the contact modes of a walk: both feet, the left, the right
CONTACT_MODES = ((LEFT, RIGHT), (LEFT,), (RIGHT,))
#: the stance (feet in contact) of (left in contact, right in contact)
STANCES = {(True, True): (LEFT, RIGHT), (True, False): (LEFT,), (False, True): (RIGHT,), (False, False): ()}
#: the config's numbers the function takes as its ``params`` input, in this order
GAINS = ("com_kp", "angular_momentum_kp", "swing_foot_kp", "base_orientation_kp", "posture_kp", "contact_kp")
WEIGHTS = ("momentum_linear", "momentum_angular", "swing_foot", "base_orientation", "posture_legs",
           "posture_upper_body", "force_reference", "acceleration_regularisation")
OTHER_PARAMS = ("friction_coefficient", "min_normal_force_n", "joint_limit_margin_rad", "joint_limit_horizon_s")
PARAMS = GAINS + WEIGHTS + OTHER_PARAMS


def input_shapes(nv: int, stance: tuple) -> dict:
    """{name: shape} of the function's inputs for the stance feet ``stance``."""
    na = nv - 6
    shapes = {"mass_matrix_upper": (nv, nv), "nle": (nv,), "ag": (6, nv), "dag": (6, nv), "v": (nv,),
              "com_w": (3,), "com_vel_w": (3,), "base_jac": (6, nv), "base_drift": (6,), "base_vel": (6,),
              "base_rotation_error_w": (3,), "q_error": (na,),
              "com_pos_ref": (3,), "com_vel_ref": (3,), "com_acc_ref": (3,), "ang_mom_ref": (3,), "ang_mom_rate_ref": (3,),
              "params": (len(PARAMS),)}
    for foot in (LEFT, RIGHT):
        shapes.update({f"sole_{foot}_jac": (6, nv), f"sole_{foot}_drift": (6,), f"sole_{foot}_vel": (6,)})
        if foot in stance:
            shapes.update({f"sole_{foot}_rot": (3, 3), f"sole_{foot}_corner_forces": (12,),
                           f"sole_{foot}_max_normal_force": (1,)})
        else:
            shapes.update({f"swing_{foot}_pose_error": (6,), f"swing_{foot}_vel_ref": (6,), f"swing_{foot}_acc_ref": (6,)})
    return shapes


def supporting_columns(model, joint_id: int) -> list[int]:
    """The velocity columns of the joints from the root to ``joint_id`` (a Jacobian's nonzeros)."""
    cols = []
    while joint_id > 0:
        joint = model.joints[joint_id]
        cols += range(joint.idx_v, joint.idx_v + joint.nv)
        joint_id = model.parents[joint_id]
    return sorted(cols)


def jacobian_sparsity(model, joint_id: int, rows: int = 6) -> ca.Sparsity:
    mask = np.zeros((rows, model.nv))
    mask[:, supporting_columns(model, joint_id)] = 1.0
    return ca.sparsify(ca.DM(mask)).sparsity()  # DM keeps explicit zeros: drop them


def mass_matrix_sparsity(model) -> ca.Sparsity:
    """M[i, j] is nonzero only when the joints of columns i and j lie on one path to the root."""
    support = [set(supporting_columns(model, j)) for j in range(model.njoints)]
    column_joint = np.zeros(model.nv, int)
    for j in range(1, model.njoints):
        joint = model.joints[j]
        column_joint[joint.idx_v:joint.idx_v + joint.nv] = j
    mask = np.array([[c in support[column_joint[r]] or r in support[column_joint[c]] for c in range(model.nv)]
                     for r in range(model.nv)], float)
    return ca.sparsify(ca.DM(mask)).sparsity()  # DM keeps explicit zeros: drop them


def _symbols(shapes: dict) -> dict:
    """{name: SX symbol}; a matrix input is read column-major, as CasADi stores it."""
    return {name: ca.SX.sym(name, *(shape if len(shape) == 2 else (shape[0], 1))) for name, shape in shapes.items()}


def params_vector(wbc) -> np.ndarray:
    """The ``params`` input of the controller ``wbc``: its gains, weights, friction, min force."""
    values = {**wbc.kp, **wbc.w, "friction_coefficient": wbc.mu, "min_normal_force_n": wbc.min_normal_force_n,
              "joint_limit_margin_rad": wbc.joint_limit_margin_rad, "joint_limit_horizon_s": wbc.joint_limit_horizon_s}
    return np.array([values[name] for name in PARAMS], float)


def build(wbc, stance: tuple) -> tuple[ca.Function, dict]:
    """(the QP function of contact mode ``stance``, {input name: shape}) for the controller
    ``wbc`` (:class:`lgrhp_controller.tsid.WholeBodyController`: its model and foot geometry
    are constants of the function, the config's numbers its ``params`` input)."""
    model, nv = wbc.qp_model, wbc.nv_qp
    shapes = input_shapes(nv, stance)
    sym = _symbols(shapes)
    s = SimpleNamespace(**sym)

    def frame(frame_id: int, jac):
        return ca.project(jac, jacobian_sparsity(model, model.frames[frame_id].parentJoint))

    upper = sym["mass_matrix_upper"]  # Pinocchio fills the upper triangle only
    mass_matrix = ca.project(ca.triu(upper) + ca.triu(upper, False).T, mass_matrix_sparsity(model))
    ag = s.ag
    ref = SimpleNamespace(com_pos_w=s.com_pos_ref, com_vel_w=s.com_vel_ref, com_acc_w=s.com_acc_ref,
                          ang_mom_w=s.ang_mom_ref, ang_mom_rate_w=s.ang_mom_rate_ref)
    params = dict(zip(PARAMS, ca.vertsplit(s.params)))
    kp, w = {k: params[k] for k in GAINS}, {k: params[k] for k in WEIGHTS}
    legs = ca.DM(wbc.leg_joints.astype(float))
    posture_weights = legs * w["posture_legs"] + (1 - legs) * w["posture_upper_body"]
    qp = QpTerms.empty(nv, stance)
    tasks.centroidal_momentum(qp, ag, s.dag @ s.v, wbc.mass_kg, s.com_w, s.com_vel_w, ag[3:6, :] @ s.v, ref, kp, w)
    tasks.base_orientation(qp, s.base_rotation_error_w, (frame(wbc.base_id, s.base_jac), s.base_drift, s.base_vel),
                           kp, w)
    tasks.posture(qp, s.q_error, s.v[6:], posture_weights, kp)
    tasks.acceleration_regularisation(qp, w)
    for foot in (LEFT, RIGHT):
        sole_terms = (frame(wbc.sole_ids[foot], sym[f"sole_{foot}_jac"]), sym[f"sole_{foot}_drift"],
                      sym[f"sole_{foot}_vel"])
        if foot not in stance:
            tasks.swing_foot(qp, sym[f"swing_{foot}_pose_error"], sym[f"swing_{foot}_vel_ref"],
                             sym[f"swing_{foot}_acc_ref"], sole_terms, kp, w)
            continue
        i = stance.index(foot)
        rot = sym[f"sole_{foot}_rot"]
        constraints.rigid_contact(qp, i, sole_terms, kp["contact_kp"])
        constraints.corner_jacobians(qp, i, wbc.corners_sole, rot, sole_terms[0])
        constraints.friction_cones(qp, i, rot, params["friction_coefficient"], params["min_normal_force_n"],
                                   sym[f"sole_{foot}_max_normal_force"])
        tasks.force_reference(qp, i, sym[f"sole_{foot}_corner_forces"], w)
    qp.add_tasks()
    constraints.floating_base_dynamics(qp, mass_matrix, s.nle)
    constraints.torque_limits(qp, mass_matrix, s.nle, wbc.tau_max_qp)
    # the QP's joints: q = posture - q_error (the posture is a constant of the function)
    q_joints = ca.DM(wbc.q_posture_qp[7:]) - s.q_error
    constraints.joint_position_limits(qp, q_joints, s.v[6:], wbc.q_lower_qp, wbc.q_upper_qp,
                                      params["joint_limit_margin_rad"], params["joint_limit_horizon_s"])
    name = "wbc_qp_" + ("_".join(("left", "right")[f] for f in stance) or "flight")
    function = ca.Function(name, list(sym.values()), [ca.densify(getattr(qp, o)) for o in OUTPUTS],
                           list(sym), list(OUTPUTS), {"cse": True})
    return function, shapes


def cache_dir() -> Path:
    return Path(os.environ.get("LGRHP_CACHE_DIR") or Path.home() / ".cache" / "lgrhp") / "wbc_qp"


class CompileError(RuntimeError):
    """No C compiler, or it failed on the generated code."""


def generate(function: ca.Function, directory: Path) -> tuple[Path, Path]:
    """(the C source of ``function`` written into ``directory``, its library's path in the cache)."""
    generator = ca.CodeGenerator(f"{function.name()}.c", {"with_header": False})
    generator.add(function)
    source = Path(generator.generate(str(directory) + os.sep))
    digest = hashlib.sha256(source.read_bytes()).hexdigest()[:16]
    return source, cache_dir() / f"{function.name()}_{digest}.so"


def compile_into(library: Path, command, language: str, variable: str, source_name: str) -> None:
    """Run the compiler ``command(output)`` (a list) and move its output to ``library``, written
    whole or not at all (concurrent builds: the last rename wins); ``language`` ("C", "C++") and
    the environment ``variable`` that names the compiler are for the error message."""
    library.parent.mkdir(parents=True, exist_ok=True)
    part = library.with_suffix(f".{os.getpid()}.part")
    args = command(part)
    try:
        subprocess.run(args, check=True, capture_output=True, text=True)
    except FileNotFoundError as exc:
        raise CompileError(f"no {language} compiler {args[0]!r} (set {variable})") from exc
    except subprocess.CalledProcessError as exc:
        part.unlink(missing_ok=True)
        raise CompileError(f"{args[0]} failed on {source_name}: {exc.stderr.strip()[-800:]}") from exc
    os.replace(part, library)


def compile_library(source: Path, library: Path) -> None:
    """Build the C ``source`` into the shared library ``library``."""
    compiler = os.environ.get("CC", "cc")
    compile_into(library, lambda out: [compiler, "-O2", "-fPIC", "-shared", str(source), "-o", str(out)], "C", "CC",
                 source.name)


def compiled(function: ca.Function, log=None) -> tuple[ca.Function, Path]:
    """(``function`` built as C into the cache (once per generated code) and loaded from there,
    its library); a cached library that does not load (damaged outside this code, which writes it
    whole) is set aside as ``*.broken`` and built again."""
    with tempfile.TemporaryDirectory() as tmp:
        source, library = generate(function, Path(tmp))
        for attempt in range(2):
            if not library.exists():
                if log:
                    log(f"compiling the QP function {function.name()} (once, ~15 s) into {library}")
                compile_library(source, library)
            try:
                return ca.external(function.name(), str(library)), library
            except RuntimeError as exc:
                if attempt:
                    raise CompileError(f"the built {library} does not load: {exc}") from exc
                broken = library.with_suffix(".broken")
                os.replace(library, broken)
                if log:
                    log(f"the cached QP function {library} does not load; set aside as {broken.name}, building it again")


class QpFunction:
    """One contact mode's QP function with its numpy buffers: fill :attr:`inputs` in place, call,
    read :attr:`outputs` (Fortran-ordered arrays, which ProxSuite takes without a copy).
    ``mode``: ``compiled`` (C, cached) or ``interpreted`` (CasADi's SX virtual machine)."""

    def __init__(self, wbc, stance: tuple, mode: str = "compiled", log=None) -> None:
        function, shapes = build(wbc, stance)
        self.library = None  # the compiled function's shared library (its C entry point: the function's name)
        if mode == "compiled":
            try:
                function, self.library = compiled(function, log)
            except CompileError as exc:
                if log:
                    log(f"{exc}: the QP function runs interpreted (about 10x slower)")
                mode = "interpreted"
        elif mode != "interpreted":
            raise ValueError(f"controller.qp_function: {mode!r} is neither 'compiled' nor 'interpreted'")
        self.function, self.mode, self.stance = function, mode, stance
        self.inputs = {name: np.zeros(shape, order="F") for name, shape in shapes.items()}
        self.outputs = {name: np.zeros(self.function.size_out(i), order="F") for i, name in enumerate(OUTPUTS)}
        for name, array in self.outputs.items():  # vectors as 1-D arrays
            if array.shape[1] == 1:
                self.outputs[name] = array.reshape(-1)
        self._buffer, self._evaluate = self.function.buffer()
        # a Fortran array's transpose is C-contiguous over the same memory: CasADi's column-major order
        for i, array in enumerate(self.inputs.values()):
            self._buffer.set_arg(i, memoryview(array.T))
        for i, array in enumerate(self.outputs.values()):
            self._buffer.set_res(i, memoryview(array.T))
        self.inputs["params"][...] = params_vector(wbc)

    def __call__(self) -> dict:
        self._evaluate()
        return self.outputs

