"""The controller's tick in compiled code (``native/tick*.cpp``), called through ctypes.

In the graph, the Python between Pinocchio's terms, the compiled QP function and ProxSuite's
solve (about 150 attribute reads, array copies and small calls per tick) took more time than
the three themselves. ``tick.cpp`` does the same steps as
:meth:`lgrhp_controller.tsid.WholeBodyController.compute` in C++, on Pinocchio's and ProxSuite's
headers (the versions of the installed wheels, so the same algorithms), and calls the same
compiled QP functions (:mod:`lgrhp_controller.qp_function`) through their C entry points.
Python keeps the reference, the plan schedule and the messages.

The library is built once with the system's C++ compiler into the cache (``$LGRHP_CACHE_DIR``
or ``~/.cache/lgrhp``, keyed by the sources, the flags and the library versions; ``./lgrhp setup``
builds it, about 1 min on two cores). Without a compiler, or with ``controller.tick: python``, the controller
runs the Python path (:mod:`lgrhp_controller.tsid`), which gives the same torques.
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from lgrhp_controller.qp_function import CONTACT_MODES, OUTPUTS, STANCES, CompileError, cache_dir, compile_into, params_vector
from lgrhp_controller.qp_terms import contact_rows
from lgrhp_core import LEFT, RIGHT

NATIVE = Path(__file__).resolve().parent / "native"
#: the tick's translation units, compiled in parallel (the longest first), and what they include
SOURCES = tuple(NATIVE / name for name in ("tick_qp.cpp", "tick.cpp", "tick_model_io.cpp"))
HEADERS = (NATIVE / "tick.hpp",)
#: lgrhp_tick_compute's code (and then the status) when Pinocchio or ProxSuite raised
LIBRARY_ERROR = -3
#: numbers per foot in the reference array (tick.cpp's kFootRef)
FOOT_REF = 37
#: pinocchio's boost variant of joint models has more than boost's default 20 types
DEFINES = ("-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", "-DBOOST_MPL_LIMIT_LIST_SIZE=30", "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
           "-DBOOST_FUSION_INVOKE_MAX_ARITY=12", "-DBOOST_FUSION_INVOKE_FUNCTION_OBJECT_MAX_ARITY=12")


def _prefixes() -> tuple[Path, Path]:
    """(the cmeel prefix of the pinocchio, proxsuite and boost wheels, CasADi's Eigen headers)."""
    import casadi
    import pinocchio

    prefix = Path(pinocchio.__file__).resolve()
    while prefix.name != "cmeel.prefix":
        if prefix == prefix.parent:
            raise CompileError(f"pinocchio at {pinocchio.__file__} is not a cmeel wheel: no headers to build against")
        prefix = prefix.parent
    return prefix, Path(casadi.__file__).resolve().parent / "include" / "eigen3"


def compile_flags() -> list[str]:
    """The C++ compiler's flags for every translation unit. PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION
    declares Pinocchio's algorithms for doubles as instantiated in libpinocchio_default (the
    wheel's own build of them) instead of compiling them again here (it halves the compile)."""
    prefix, eigen = _prefixes()
    return ["-O3", "-std=c++17", "-fPIC", *DEFINES, "-DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION",
            f"-I{prefix / 'include'}", f"-I{eigen}"]


def link_flags() -> list[str]:
    lib = _prefixes()[0] / "lib"
    return [f"-L{lib}", "-lpinocchio_default", "-lboost_serialization", f"-Wl,-rpath,{lib}"]


def compiler() -> str:
    return os.environ.get("CXX", "c++")


def library_path() -> Path:
    """The cached library for this source, these flags and the installed library versions."""
    import pinocchio
    import proxsuite

    # the sources' text, not their paths: an installed copy (a colcon workspace) finds the same library
    texts = [path.read_text() for path in SOURCES + HEADERS]
    key = "\n".join([*texts, " ".join(compile_flags() + link_flags()), pinocchio.__version__, proxsuite.__version__])
    return cache_dir() / f"lgrhp_tick_{hashlib.sha256(key.encode()).hexdigest()[:16]}.so"


def build_library(log=None) -> Path:
    """The library, compiled into the cache unless it is there (written whole or not at all): the
    translation units in parallel, then one link."""
    library = library_path()
    if library.exists():
        return library
    if log:
        log(f"compiling the controller's tick (once, ~1 min) into {library}")
    flags, cxx = compile_flags(), compiler()
    with tempfile.TemporaryDirectory() as tmp:
        objects = [Path(tmp) / f"{source.stem}.o" for source in SOURCES]

        def compile_unit(source: Path, obj: Path) -> None:
            compile_into(obj, lambda out: [cxx, *flags, "-c", str(source), "-o", str(out)], "C++", "CXX", source.name)

        with ThreadPoolExecutor(max_workers=len(SOURCES)) as pool:
            list(pool.map(compile_unit, SOURCES, objects))
        compile_into(library, lambda out: [cxx, "-shared", *map(str, objects), "-o", str(out), *link_flags()],
                     "C++", "CXX", "the tick's objects")
    return library


_P = ctypes.c_void_p
_D = np.ctypeslib.ndpointer(np.float64, flags="C_CONTIGUOUS")
_I = np.ctypeslib.ndpointer(np.int32, flags="C_CONTIGUOUS")


def _load(path: Path):
    lib = ctypes.CDLL(str(path))
    lib.lgrhp_tick_new.restype = _P
    lib.lgrhp_tick_new.argtypes = [ctypes.c_char_p, ctypes.c_char_p, _I, _I, _I, ctypes.c_int, ctypes.c_int, ctypes.c_int,
                                   _D, _D, _D, ctypes.c_int, ctypes.c_double, ctypes.c_int, ctypes.c_int, ctypes.c_int]
    lib.lgrhp_tick_free.argtypes = [_P]
    lib.lgrhp_tick_set_function.argtypes = [_P, ctypes.c_int, _P] + [ctypes.c_int] * 5 + [_I, ctypes.c_int, _I] \
        + [ctypes.c_int] * 3
    # the per-tick calls take raw pointers to the tick's own buffers (ndpointer's checks of ten
    # arrays cost more than the call)
    lib.lgrhp_tick_update.argtypes = [_P] * 5
    lib.lgrhp_tick_compute.restype = ctypes.c_int
    lib.lgrhp_tick_compute.argtypes = [_P, ctypes.c_int] + [_P] * 10
    return lib


def stance_code(stance: tuple) -> int:
    """Bit i set: foot i in contact (tick.cpp's contact modes)."""
    return sum(1 << foot for foot in stance)


class NativeTick:
    """The compiled tick of the controller ``wbc`` (a WholeBodyController whose QP functions are
    compiled): :meth:`update` and :meth:`compute` as the controller's ``update_state`` and
    ``compute``. Raises :class:`CompileError` when the library cannot be built or loaded."""

    def __init__(self, wbc, log=None) -> None:
        try:
            self._lib = _load(build_library(log))
        except OSError as exc:
            raise CompileError(f"the controller's tick library does not load: {exc}") from exc
        self.wbc = wbc
        cfg = wbc.cfg
        i32 = lambda a: np.ascontiguousarray(a, np.int32)  # noqa: E731
        self._keep = [i32(wbc.q_map), i32(wbc.v_map), i32(np.flatnonzero(wbc.active)),
                      np.ascontiguousarray(wbc.joint_posture_qp), np.ascontiguousarray(wbc.tau_max),
                      np.ascontiguousarray(params_vector(wbc))]
        self._handle = self._lib.lgrhp_tick_new(
            wbc.qp_model.saveToString().encode(), wbc.model.saveToString().encode(), *self._keep[:3], int(wbc.base_id),
            int(wbc.sole_ids[LEFT]), int(wbc.sole_ids[RIGHT]), *self._keep[3:], len(self._keep[5]), wbc.qp_eps_abs,
            int(cfg["qp_max_iterations"]), int(cfg["qp_max_inner_iterations"]), contact_rows(1).stop)
        if not self._handle:
            raise CompileError("the controller's tick could not read the Pinocchio models")
        self._libraries = []
        for stance in CONTACT_MODES:
            function = wbc._qp_function(stance)
            if function.mode != "compiled" or function.library is None:
                raise CompileError("the compiled tick needs the compiled QP functions")
            entry_lib = ctypes.CDLL(str(function.library))
            self._libraries.append(entry_lib)
            f = function.function
            entry = ctypes.cast(getattr(entry_lib, f.name()), _P)
            input_sizes = i32([f.nnz_in(i) for i in range(f.n_in())])
            output_sizes = i32([f.nnz_out(i) for i in range(f.n_out())])
            n, n_eq, n_in = (f.size1_out(OUTPUTS.index(o)) for o in ("h", "eq_a", "c_in"))
            self._lib.lgrhp_tick_set_function(self._handle, stance_code(stance), entry, f.sz_arg(), f.sz_res(), f.sz_iw(),
                                              f.sz_w(), f.n_in(), input_sizes, f.n_out(), output_sizes, n, n_eq, n_in)
        na, nv = wbc.na, wbc.nv
        self._q, self._v = np.zeros(wbc.model.nq), np.zeros(nv)
        self._soles = np.zeros(24)
        self._com = np.zeros(3)
        self._ref = np.zeros(15 + 2 * FOOT_REF)
        self._tau, self._dv, self._x = np.zeros(na), np.zeros(nv), np.zeros(wbc.nv_qp + 24)
        self._com_out, self._ang_mom, self._sole_pos = np.zeros(3), np.zeros(3), np.zeros(6)
        self._status, self._relaxed = ctypes.c_int(0), ctypes.c_int(0)
        address = lambda a: a.ctypes.data  # noqa: E731
        self._update_args = (self._handle, address(self._q), address(self._v), address(self._soles), address(self._com))
        self._compute_args = (address(self._ref), address(self._q), address(self._tau), address(self._dv), address(self._x),
                              address(self._com_out), address(self._ang_mom), address(self._sole_pos),
                              ctypes.addressof(self._status), ctypes.addressof(self._relaxed))

    def __del__(self) -> None:
        handle, lib = getattr(self, "_handle", None), getattr(self, "_lib", None)
        if handle and lib is not None:
            lib.lgrhp_tick_free(handle)

    def update(self, q: np.ndarray, v: np.ndarray) -> tuple[dict, np.ndarray]:
        """Kinematics and dynamics at the full (q (nq,), v (nv,)); ({foot: (pos, rot)}, CoM (3,))."""
        soles = self._soles
        self._q[:], self._v[:] = q, v  # the state compute() works on, too
        self._lib.lgrhp_tick_update(*self._update_args)
        poses = {foot: (soles[12 * foot:12 * foot + 3].copy(), soles[12 * foot + 3:12 * foot + 12].reshape(3, 3).T.copy())
                 for foot in (LEFT, RIGHT)}
        return poses, self._com.copy()

    def compute(self, ref) -> tuple:
        """(stance, x, tau_full (na,), dv_full (nv,), com, ang_mom, {foot: sole position}, status,
        relaxed) for the state of the last :meth:`update` tracking ``ref``; x None when no QP
        solved (status ``LIBRARY_ERROR`` when the libraries raised)."""
        left, right = ref.feet[LEFT], ref.feet[RIGHT]
        # one concatenation into the reference buffer (tick.cpp reads a foot's fields by contact:
        # a stance foot's velocity, a swing foot's forces are unused)
        np.concatenate((ref.com_pos_w, ref.com_vel_w, ref.com_acc_w, ref.ang_mom_w, ref.ang_mom_rate_w,
                        *(piece for f in (left, right) for piece in (
                            f.pos_w, f.rot_w.T.ravel(), f.vel_w, f.acc_w, (f.max_normal_force_n,), f.corner_forces_w.ravel()))),
                       out=self._ref)
        stance = STANCES[left.in_contact, right.in_contact]
        code = self._lib.lgrhp_tick_compute(self._handle, stance_code(stance), *self._compute_args)
        if code == -2:
            raise ValueError(f"no QP function for the stance {stance}")
        n = self.wbc.nv_qp + 12 * len(stance)
        x = self._x[:n].copy() if code == 0 else None
        if code == LIBRARY_ERROR:
            self._status.value = LIBRARY_ERROR
        sole_pos = {LEFT: self._sole_pos[:3].copy(), RIGHT: self._sole_pos[3:].copy()}
        return (stance, x, self._tau.copy(), self._dv.copy(), self._com_out.copy(), self._ang_mom.copy(), sole_pos,
                self._status.value, bool(self._relaxed.value))
