"""Fast path: native QP backends that keep solver state between the steps of a trajectory.

qpsolvers builds a new solver on every call (conversion to its problem form, and for OSQP and
Clarabel a sparse conversion and a full setup). Along a trajectory the QP keeps its structure
from one step to the next (same n, same number of equality rows, a box or not) and only its data
moves, so the backends here set a native model up once and afterwards only update its data:

=========  =============================================================================
backend    what is kept between calls
=========  =============================================================================
daqp       ``daqp.Model``: setup once, then ``update(H, f, A, bupper, blower)``; DAQP starts
           from the previous active set.
proxqp     ``proxqp.dense.QP(n, n_eq, 0, box_constraints)``: ``init`` once, then ``update``
           and ``solve`` warm-started from the previous result.
osqp       ``osqp.OSQP``: ``setup`` once with dense-pattern CSC matrices (structural zeros
           kept), then ``update(q, l, u, Px, Ax)`` and ``update_settings(eps_abs, eps_rel)``
           (per-problem tolerances); OSQP warm-starts from the previous x, y.
piqp       ``piqp.DenseSolver``: ``setup`` once, then ``update`` (an interior-point method: no
           warm start, but no re-allocation).
clarabel   ``clarabel.DefaultSolver`` with presolve off: built once, then
           ``update(P, q, A, b)`` (no warm start); rebuilt when the set of finite bounds moves.
=========  =============================================================================

Each is a :class:`~qprr.backends.Backend`, so ``qprr.solve(..., solver=FastBackend("daqp"))``
works as with a name, with the same accurate settings (:data:`~qprr.backends.ACCURATE_SETTINGS`,
plus the native-only :data:`NATIVE_SETTINGS`), the same per-problem OSQP tolerances and residual
check as :class:`~qprr.backends.QpsolversBackend`, and the same cross-check. The model is rebuilt
whenever the structure changes (n, number of equality rows, presence of a box), after any
failure, and on :meth:`FastBackend.reset`. Every call checks the native status and raises
:class:`~qprr.errors.SolverError` on anything but solved.

A backend instance holds one model: use one instance per trajectory (or per thread).
"""

from __future__ import annotations

import importlib
import math
import time
from ctypes import c_int
from types import SimpleNamespace
from typing import Any, ClassVar

import numpy as np

from qprr.backends import (
    ACCURATE_SETTINGS,
    QPSOLVERS_NAMES,
    Backend,
    BackendResult,
    QpsolversBackend,
    _osqp_check,
    osqp_tolerances,
)
from qprr.errors import InputError, SolverError

#: Backends with a native fast path (the others go through qpsolvers).
FAST_BACKENDS: tuple[str, ...] = ("daqp", "proxqp", "osqp", "piqp", "clarabel")

#: Settings the native path adds to (or changes in) :data:`~qprr.backends.ACCURATE_SETTINGS`
#: when a backend is built without ``settings``. Found on a sweep of 3360 problems (Panda, UR5e,
#: planar 3R and random 6×7/6×6/6×3 Jacobians; Damped with ρ ∈ [1e-3, 1], DampedWeighted,
#: MoorePenrose/Weighted on fat J; no box, inactive, active and robot position limits), on
#: which ACCURATE_SETTINGS alone failed 41 native ProxQP and 16 native PIQP calls (through
#: qpsolvers: the same 16 PIQP ones, and 3 ProxQP MAX_ITER ones) and these fail none:
#:
#: * ``eps_dual_inf=1e-14`` (ProxQP, PIQP; default 1e-4): both test dual infeasibility as a
#:   step dx with ‖P dx‖ ≤ eps_dual_inf·‖dx‖ and qᵀdx < 0, which a step along P's weakest
#:   direction passes when λ_min(P) (ρ²·λ_min(W), down to 1e-6) is below eps_dual_inf: a false
#:   PROXQP_DUAL_INFEASIBLE / PIQP_DUAL_INFEASIBLE on 38 (ProxQP) and 5 (PIQP) unconstrained
#:   damped problems, with ``default_rho``/``rho_init`` at 1e-12 as well. (qpsolvers cannot set
#:   it for ProxQP, so the qpsolvers path gives ProxQP an inactive box instead: ``NEEDS_A_BOX``.)
#:   qprr's QPs are never unbounded (P ≻ 0, or an equality-constrained W ≻ 0).
#: * ``eps_rel=1e-13`` (ProxQP, PIQP; 0 in ACCURATE_SETTINGS) and ``eps_duality_gap_rel=1e-13``
#:   (ProxQP; 0): with an absolute test alone, the residuals of a fat Panda J with cond(J) ≈
#:   1500 (multipliers ‖y‖ ≈ 3e5) or of a 1e3-wide box stall at 1e-13–1e-12, above eps_abs,
#:   while x is right to 1e-11: PROXQP_MAX_ITER_REACHED (3 problems; 9762 of 10000 iterations
#:   on a 4th) and PIQP_MAX_ITER_REACHED (11). A relative term of 1e-13 on the problem's own
#:   norms (‖Px‖, ‖q‖, ‖Aᵀy‖, ‖b‖, the bounds) grows the tolerance only where those are large;
#:   on damped problems (‖q‖ ≲ 1) it adds ~1e-13 to eps_abs.
NATIVE_SETTINGS: dict[str, dict[str, Any]] = {
    "proxqp": {"eps_dual_inf": 1e-14, "eps_rel": 1e-13, "eps_duality_gap_rel": 1e-13},
    "piqp": {"eps_dual_inf": 1e-14, "eps_rel": 1e-13},
}

#: Bounds at or beyond ±BIG count as infinite (qprr.solve passes ±inf; callers may pass ±1e20).
BIG = 1e20

#: DAQP exit flags (daqp/include/constants.h).
_DAQP_EXITFLAGS = {
    1: "optimal",
    2: "soft optimal",
    -1: "infeasible",
    -2: "cycling",
    -3: "unbounded",
    -4: "iteration limit",
    -5: "nonconvex",
    -6: "overdetermined initial active set",
}


def _import(module: str, name: str) -> Any:
    try:
        return importlib.import_module(module)
    except ImportError as err:
        raise SolverError(name, f"native module {module!r} is not installed ({err}); "
                                f"pip install {module}, or use fast_backend({name!r}), which "
                                "falls back to qpsolvers") from err


def _checked(
    P: Any, q: Any, A: Any, b: Any, lb: Any, ub: Any
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None,
           np.ndarray | None, np.ndarray | None]:
    """The problem as float64 arrays of consistent shapes (A, b None without equality rows;
    lb, ub None without a box, both set otherwise), or InputError."""
    P = np.asarray(P, dtype=np.float64)
    q = np.asarray(q, dtype=np.float64)
    n = q.shape[0] if q.ndim == 1 else -1
    if n < 1 or P.shape != (n, n):
        raise InputError("P/q", f"expected P of shape (n, n) and q of shape (n,), got {P.shape} "
                                f"and {q.shape}.")
    if (A is None) != (b is None):
        raise InputError("A/b", "give both A and b, or neither.")
    if A is not None:
        A = np.asarray(A, dtype=np.float64)
        b = np.asarray(b, dtype=np.float64)
        if A.ndim != 2 or A.shape[1] != n or b.shape != (A.shape[0],):
            raise InputError("A/b", f"expected A of shape (m, {n}) and b of shape (m,), got "
                                    f"{A.shape} and {b.shape}.")
        if A.shape[0] == 0:
            A = b = None
    if lb is None and ub is None:
        return P, q, A, b, None, None
    lb = np.full(n, -np.inf) if lb is None else np.asarray(lb, dtype=np.float64)
    ub = np.full(n, np.inf) if ub is None else np.asarray(ub, dtype=np.float64)
    if lb.shape != (n,) or ub.shape != (n,):
        raise InputError("lb/ub", f"expected two vectors of shape ({n},), got {lb.shape} and "
                                  f"{ub.shape}.")
    return P, q, A, b, lb, ub


def _as_inf(v: np.ndarray) -> np.ndarray:
    """Bounds with |v| ≥ BIG as ±inf (for backends that skip infinite bounds)."""
    return np.where(np.abs(v) >= BIG, np.copysign(np.inf, v), v)


def _triu_pattern(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows, columns (column-major order) and indptr of a full upper triangle in CSC."""
    rows = np.concatenate([np.arange(j + 1) for j in range(n)])
    cols = np.repeat(np.arange(n), np.arange(1, n + 1))
    indptr = np.concatenate([[0], np.cumsum(np.arange(1, n + 1))])
    return rows, cols, indptr


class FastBackend(Backend):
    """Base class of the native backends; ``FastBackend("daqp")`` gives a :class:`DaqpBackend`.

    Args:
        name: With ``FastBackend(name)``, one of :data:`FAST_BACKENDS`; a subclass accepts its
            own name or None.
        settings: Solver settings (the solver's own names); default
            :data:`~qprr.backends.ACCURATE_SETTINGS` for the backend updated with
            :data:`NATIVE_SETTINGS`. Settings you pass are used as is.

    Attributes:
        builds: Solved calls that set a new native model up (the first call, and those after a
            structure change, a failure or :meth:`reset`).
        updates: Solved calls served by updating the kept model. Failed calls count in neither.
        per_problem_tolerances: True with qprr's own settings (``settings`` not given): OSQP's
            ``eps_abs`` and ``eps_rel`` are then set for each problem, at setup and on every
            update (:func:`~qprr.backends.osqp_tolerances`), as on the qpsolvers path.
    """

    #: Import name of the native package.
    module: ClassVar[str] = ""
    _registry: ClassVar[dict[str, type[FastBackend]]] = {}

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if cls.__dict__.get("name"):
            FastBackend._registry[cls.name] = cls

    def __new__(cls, name: str | None = None, settings: dict[str, Any] | None = None):
        if cls is FastBackend:
            sub = FastBackend._registry.get(str(name))
            if sub is None:
                raise SolverError(str(name), f"has no native fast path (those with one: "
                                             f"{list(FAST_BACKENDS)}); use "
                                             f"qprr.fastpath.fast_backend({name!r}) to fall back "
                                             "to qpsolvers")
            cls = sub
        return super().__new__(cls)

    def __init__(self, name: str | None = None, settings: dict[str, Any] | None = None) -> None:
        if name is not None and name != self.name:
            raise SolverError(str(name), f"{type(self).__name__} is the {self.name!r} backend")
        self._native = _import(self.module, self.name)
        if settings is None:
            self.settings = {**ACCURATE_SETTINGS.get(self.name, {}),
                             **NATIVE_SETTINGS.get(self.name, {})}
        else:
            self.settings = dict(settings)
        self.per_problem_tolerances = settings is None
        self.builds = 0
        self.updates = 0
        self._key: tuple | None = None
        self._model: Any = None

    def __repr__(self) -> str:
        return f"{type(self).__name__}(settings={self.settings!r})"

    # Native models cannot be pickled or copied: a copy starts without one.
    def __getstate__(self) -> dict[str, Any]:
        return {"settings": self.settings, "per_problem_tolerances": self.per_problem_tolerances}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(settings=state["settings"])  # type: ignore[misc]
        self.per_problem_tolerances = state.get("per_problem_tolerances", False)

    def reset(self) -> None:
        """Drop the native model: the next call sets a new one up."""
        self._key = None
        self._drop()

    def solve(self, P, q, A, b, lb, ub, initvals=None):  # type: ignore[override]
        """Solve min ½xᵀPx + qᵀx s.t. Ax = b, lb ≤ x ≤ ub, updating the kept model if it fits.

        ``initvals`` replaces the previous solution as primal warm start for osqp and proxqp;
        daqp, piqp and clarabel ignore it (as through qpsolvers).

        A call served by the kept model that fails is retried once on a fresh model (counted as
        a build, ``extras["retried"]``): the kept state is only a speed-up and must not decide
        the answer. (Seen on unrelated problems of one structure in a row: ProxQP warm-started
        from the previous result reported PROXQP_PRIMAL_INFEASIBLE on feasible equality
        problems with a box, and Clarabel AlmostSolved after an update, where a fresh model
        solves both.)

        Raises:
            InputError: Inconsistent shapes.
            SolverError: An empty box (lb > ub), or the backend raised or reported anything but
                solved on a fresh model (the model is then dropped, so the next call starts
                afresh).
        """
        P, q, A, b, lb, ub = _checked(P, q, A, b, lb, ub)
        if lb is not None and (lb > ub).any():
            # ProxQP reports "solved" (x = 0, no iteration) on an empty box: refuse it up front.
            raise SolverError(self.name, "infeasible: empty box, lb > ub at indices "
                                         f"{np.flatnonzero(lb > ub).tolist()}")
        return self.solve_trusted(P, q, A, b, lb, ub, initvals)

    def solve_trusted(self, P, q, A, b, lb, ub, initvals=None):  # type: ignore[override]
        """:meth:`solve` without its input checks, for inputs qprr has checked (see
        :meth:`qprr.backends.Backend.solve_trusted`): A has at least one row, lb ≤ ub."""
        key = self._structure(q.shape[0], A, lb, ub)
        start = time.perf_counter()
        warm = key == self._key
        retried = False
        try:
            x, extras = self._attempt(key, warm, P, q, A, b, lb, ub, initvals)
        except SolverError:
            if not warm:
                raise
            warm, retried = False, True
            x, extras = self._attempt(key, False, P, q, A, b, lb, ub, initvals)
        elapsed = time.perf_counter() - start
        if warm:
            self.updates += 1
        else:
            self.builds += 1
        extras["warm"] = warm
        extras["retried"] = retried
        return BackendResult(x=x, status="solved", solve_time=elapsed, extras=extras)

    def _attempt(self, key: tuple, warm: bool, P, q, A, b, lb, ub,
                 initvals) -> tuple[np.ndarray, dict[str, Any]]:
        """Update the kept model (warm) or set a new one up, and solve; on any failure drop the
        model and raise SolverError."""
        try:
            if warm:
                self._update(P, q, A, b, lb, ub)
            else:
                self.reset()
                self._setup(P, q, A, b, lb, ub)
                self._key = key
            x, extras = self._solve(initvals)
        except SolverError:
            self.reset()
            raise
        except Exception as err:  # native errors: RuntimeError, ValueError, OSQPException, ...
            self.reset()
            raise SolverError(self.name, f"raised {type(err).__name__}: {err}") from err
        if x.shape != q.shape or not math.isfinite(x.sum()):
            self.reset()
            raise SolverError(self.name, f"returned a malformed solution {x!r}")
        return x, extras

    # --- what subclasses implement ---------------------------------------------------------

    def _structure(self, n: int, A: np.ndarray | None, lb: np.ndarray | None,
                   ub: np.ndarray | None) -> tuple:
        """What must stay equal for the kept model to be updated rather than rebuilt."""
        return (n, 0 if A is None else A.shape[0], lb is not None)

    def _setup(self, P, q, A, b, lb, ub) -> None:
        raise NotImplementedError

    def _update(self, P, q, A, b, lb, ub) -> None:
        raise NotImplementedError

    def _solve(self, initvals: np.ndarray | None) -> tuple[np.ndarray, dict[str, Any]]:
        raise NotImplementedError

    def _drop(self) -> None:
        self._model = None


class DaqpBackend(FastBackend):
    """DAQP through ``daqp.Model``: set up once, then updated; starts from the last active set.

    Constraints are DAQP's simple bounds (the box, first) followed by the rows of A with sense
    5 (equality), kept in buffers owned by the backend (DAQP's workspace points into them).
    """

    name = "daqp"
    module = "daqp"

    def _setup(self, P, q, A, b, lb, ub) -> None:
        n = q.shape[0]
        self._ms = ms = n if lb is not None else 0
        meq = 0 if A is None else A.shape[0]
        self._H = np.array(P, order="C")
        self._f = q.copy()
        self._A = np.array(A, order="C") if A is not None else np.zeros((0, n))
        self._bounds = np.empty((2, ms + meq))  # rows (lower, upper), as kept_buffers() gives
        self._bl, self._bu = self._bounds[0], self._bounds[1]
        self._fill_bounds(b, lb, ub)
        sense = np.zeros(ms + meq, dtype=c_int)
        sense[ms:] = 5
        model = self._native.Model()
        if self.settings:
            model.settings = dict(self.settings)
        exitflag, _ = model.setup(self._H, self._f, self._A, self._bu, self._bl, sense)
        if exitflag < 0:
            raise SolverError(self.name, f"setup failed (exitflag {exitflag}: "
                                         f"{_DAQP_EXITFLAGS.get(exitflag, 'unknown')})")
        self._model = model

    def _fill_bounds(self, b, lb, ub) -> None:
        ms = self._ms
        if ms:  # DAQP takes ±1e20 and ±inf alike (its own infinity is 1e30)
            self._bu[:ms] = ub
            self._bl[:ms] = lb
        if b is not None:
            self._bu[ms:] = b
            self._bl[ms:] = b

    def _update(self, P, q, A, b, lb, ub) -> None:
        self._fill(P, q, A, b, lb, ub)
        self._push()

    def _fill(self, P, q, A, b, lb, ub) -> None:
        """Copy a problem of the kept structure into the buffers the model reads."""
        self._H[...] = P
        self._f[...] = q
        self._fill_bounds(b, lb, ub)
        if A is not None:
            self._A[...] = A

    def _push(self) -> None:
        """Update the kept model from its buffers (DAQP refactors H); SolverError on failure."""
        if len(self._A):
            exitflag = self._model.update(H=self._H, f=self._f, A=self._A, bupper=self._bu,
                                          blower=self._bl)
        elif self._ms:
            exitflag = self._model.update(H=self._H, f=self._f, bupper=self._bu,
                                          blower=self._bl)
        else:  # no constraint: daqp's update indexes bupper[0] when given empty bounds
            exitflag = self._model.update(H=self._H, f=self._f)
        if exitflag is not None and exitflag < 0:
            raise SolverError(self.name, f"update failed (exitflag {exitflag}: "
                                         f"{_DAQP_EXITFLAGS.get(exitflag, 'unknown')})")

    def _solve(self, initvals):
        x, _, exitflag, info = self._model.solve()
        if exitflag != 1:
            raise SolverError(self.name, f"not solved (exitflag {exitflag}: "
                                         f"{_DAQP_EXITFLAGS.get(exitflag, 'unknown')})")
        return x, self._extras(info)

    def _extras(self, info: dict[str, Any]) -> dict[str, Any]:
        lam = info["lam"]  # DAQP returns new arrays on every solve: views are safe to keep
        ms = self._ms
        return {"z_box": lam[:ms], "y": lam[ms:], "iterations": info.get("iterations")}

    def kept_buffers(self, n: int, box: bool) -> tuple[np.ndarray, np.ndarray,
                                                         np.ndarray] | None:
        """The arrays the kept model reads, for a caller that writes its next problem in place
        (min ½xᵀHx + fᵀx s.t. lower ≤ x ≤ upper, no equality rows) and then calls
        :meth:`solve_kept`: ``(H, f, bounds)`` with bounds a 2×n array of rows (lower, upper),
        or None when no model of that structure is kept (solve once through :meth:`solve`
        first). The buffers stay valid until the model is rebuilt or reset.
        """
        if self._model is None or self._key != (n, 0, box):
            return None
        return self._H, self._f, self._bounds

    def solve_kept(self) -> BackendResult:
        """Update the kept model from the buffers of :meth:`kept_buffers` and solve it; on a
        failure, :meth:`solve_trusted` on copies of them (a fresh model, as ever)."""
        start = time.perf_counter()
        try:
            self._push()
            x, _, exitflag, info = self._model.solve()
        except SolverError:
            exitflag = None
        if exitflag == 1 and math.isfinite(x.dot(x)):  # (NaN and inf propagate)
            self.updates += 1
            return BackendResult(x, "solved", time.perf_counter() - start,
                                 {**self._extras(info), "warm": True, "retried": False})
        # The kept state is only a speed-up and must not decide the answer: retry once on a
        # fresh model (as FastBackend.solve does after a failed warm call).
        problem = (self._H.copy(), self._f.copy(), None, None,
                   *((self._bl.copy(), self._bu.copy()) if self._ms else (None, None)))
        self.reset()
        result = FastBackend.solve_trusted(self, *problem)
        result.extras["retried"] = True
        return result

    def solve_trusted(self, P, q, A, b, lb, ub, initvals=None):  # type: ignore[override]
        """The per-step path: a problem without equality rows that fits the kept model is
        copied into its buffers and solved by :meth:`solve_kept`; anything else goes through
        :meth:`FastBackend.solve_trusted` (which rebuilds the model and retries on failure, so
        answers and errors are the same)."""
        if A is not None or self.kept_buffers(q.shape[0], lb is not None) is None:
            return super().solve_trusted(P, q, A, b, lb, ub, initvals)
        self._fill(P, q, None, None, lb, ub)
        return self.solve_kept()


#: qpsolvers' spellings of ProxQP settings, back to ProxQP's own (``rho`` → ``default_rho``).
_PROXQP_NAMES = {v: k for k, v in QPSOLVERS_NAMES.get("proxqp", {}).items()}


class ProxqpBackend(FastBackend):
    """ProxQP through ``proxqp.dense.QP(n, n_eq, 0, box_constraints)``: init once, then update
    and solve warm-started from the previous result (``WARM_START_WITH_PREVIOUS_RESULT``).

    Settings are ProxQP's own ``Settings`` attributes (``default_rho``, ``eps_dual_inf``, ...;
    qpsolvers' ``rho``, ``mu_eq``, ``mu_in`` are accepted too). ``default_rho`` is also passed
    to ``init`` as ``rho``, the proximal step the solver then starts from and keeps through
    updates (``results.info.rho``).
    """

    name = "proxqp"
    module = "proxsuite"

    def _setup(self, P, q, A, b, lb, ub) -> None:
        proxqp = self._native.proxqp
        n = q.shape[0]
        meq = 0 if A is None else A.shape[0]
        self._box = lb is not None
        qp = proxqp.dense.QP(n, meq, 0, self._box)
        for key, value in self.settings.items():
            setattr(qp.settings, _PROXQP_NAMES.get(key, key), value)
        qp.settings.verbose = False
        qp.settings.initial_guess = proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        self._solved = proxqp.QPSolverOutput.PROXQP_SOLVED
        # ProxQP takes ±1e20 (its own infinity) and ±inf alike.
        qp.init(H=P, g=q, A=A, b=b, C=None, l=None, u=None, l_box=lb, u_box=ub,
                rho=qp.settings.default_rho)
        self._model = qp

    def _update(self, P, q, A, b, lb, ub) -> None:
        self._model.update(H=P, g=q, A=A, b=b, l_box=lb, u_box=ub)

    def _solve(self, initvals):
        qp = self._model
        if initvals is None:
            qp.solve()
        else:
            qp.solve(np.asarray(initvals, dtype=np.float64), None, None)
        res = qp.results
        if res.info.status != self._solved:
            raise SolverError(self.name, f"not solved (status: {res.info.status})")
        n = res.x.shape[0]
        z_box = np.array(res.z[-n:]) if self._box else np.empty(0)
        return np.array(res.x), {"z_box": z_box, "y": np.array(res.y),
                                 "iterations": res.info.iter}


class OsqpBackend(FastBackend):
    """OSQP set up once with dense-pattern CSC matrices, then updated (q, l, u, Px, Ax).

    P is passed as its full upper triangle and the constraint matrix as [A; I] with every entry
    of A kept as a structural nonzero, so later Jacobians (with zeros in other places) fit the
    pattern fixed at setup. Infinite bounds (|v| ≥ 1e20) are passed as ±inf. OSQP warm-starts
    from the previous x, y by default. Polishing is skipped on problems without constraints
    (it has nothing to do there, and OSQP prints "Polishing not needed" from C).

    As on the qpsolvers path: with qprr's own settings (:attr:`per_problem_tolerances`),
    ``eps_abs`` and ``eps_rel`` are set for each problem by
    :func:`~qprr.backends.osqp_tolerances` (``eps_abs`` of the settings is the cap), at setup
    and on every update (``update_settings``), since an unpolished ADMM point (no active bound)
    is off in x by about its residual / λ_min(P). And a polished point is returned only if the
    residuals OSQP reports for it meet those tolerances (:func:`~qprr.backends._osqp_check`),
    else SolverError.
    """

    name = "osqp"
    module = "osqp"

    def _tolerances(self, P, q, b) -> dict[str, float]:
        """eps_abs and eps_rel for this problem: per problem, or the settings' own."""
        if self.per_problem_tolerances:
            return osqp_tolerances(P, q, b, self.settings, self.tolerance)
        return {"eps_abs": float(self.settings.get("eps_abs", 1e-3)),
                "eps_rel": float(self.settings.get("eps_rel", 1e-3))}

    def _setup(self, P, q, A, b, lb, ub) -> None:
        import scipy.sparse as spa

        osqp = self._native
        n = q.shape[0]
        self._meq = meq = 0 if A is None else A.shape[0]
        box = lb is not None
        self._rows, self._cols, indptr = _triu_pattern(n)
        P_csc = spa.csc_matrix((P[self._rows, self._cols], self._rows, indptr), shape=(n, n))
        per_col = meq + int(box)
        settings = dict(self.settings)
        settings["verbose"] = False
        if per_col:
            # Column j of [A; I]: rows 0..meq-1 (A[:, j]) and row meq + j (the box).
            self._Ad = np.empty((n, per_col))
            idx = np.empty((n, per_col), dtype=np.int64)
            idx[:, :meq] = np.arange(meq)
            if box:
                self._Ad[:, meq] = 1.0
                idx[:, meq] = meq + np.arange(n)
            if A is not None:
                self._Ad[:, :meq] = A.T
            A_csc = spa.csc_matrix((self._Ad.ravel(), idx.ravel(),
                                    np.arange(0, n * per_col + 1, per_col)),
                                   shape=(meq + (n if box else 0), n))
            lo, up = self._bounds(b, lb, ub)
        else:
            A_csc = lo = up = None
            settings["polishing"] = False
            settings.pop("polish", None)
        self._eps = self._tolerances(P, q, b)
        settings.update(self._eps)
        self._SOLVED = osqp.SolverStatus.OSQP_SOLVED
        solver = osqp.OSQP()
        solver.setup(P=P_csc, q=q, A=A_csc, l=lo, u=up, **settings)
        self._model = solver
        self._m = 0 if A_csc is None else A_csc.shape[0]
        self._problem = (P, q, A, b)

    def _bounds(self, b, lb, ub) -> tuple[np.ndarray, np.ndarray]:
        parts_l, parts_u = [], []
        if b is not None:
            parts_l.append(b)
            parts_u.append(b)
        if lb is not None:
            parts_l.append(_as_inf(lb))
            parts_u.append(_as_inf(ub))
        return np.concatenate(parts_l), np.concatenate(parts_u)

    def _update(self, P, q, A, b, lb, ub) -> None:
        kwargs: dict[str, Any] = {"q": q, "Px": P[self._rows, self._cols]}
        if self._m:
            kwargs["l"], kwargs["u"] = self._bounds(b, lb, ub)
        if A is not None:
            self._Ad[:, :self._meq] = A.T
            kwargs["Ax"] = self._Ad.ravel()
        self._model.update(**kwargs)
        if self.per_problem_tolerances:
            self._eps = self._tolerances(P, q, b)
            self._model.update_settings(**self._eps)
        self._problem = (P, q, A, b)

    def _solve(self, initvals):
        if initvals is not None:
            self._model.warm_start(x=np.asarray(initvals, dtype=np.float64))
        res = self._model.solve(raise_error=False)
        if res.info.status_val != self._SOLVED:
            raise SolverError(self.name, f"not solved (status: {res.info.status})")
        x = np.array(res.x)
        y = np.array(res.y) if res.y is not None else np.empty(0)
        y_eq, z_box = y[:self._meq], y[self._meq:]
        if self._m:  # polishing is on only with constraints; the check skips unpolished points
            P, q, A, b = self._problem
            sol = SimpleNamespace(extras={"info": res.info}, y=y_eq, z_box=z_box)
            _osqp_check(sol, self._eps, P, q, A, b, x)  # type: ignore[arg-type]
        return x, {"y": y_eq, "z_box": z_box, "iterations": res.info.iter,
                   "eps_abs": self._eps["eps_abs"], "eps_rel": self._eps["eps_rel"]}


class PiqpBackend(FastBackend):
    """PIQP through ``piqp.DenseSolver``: set up once, then updated (Fortran-ordered arrays).

    Infinite bounds (|v| ≥ 1e20) are passed as ±inf: PIQP treats 1e20 as a finite bound and
    then stalls (PIQP_MAX_ITER_REACHED), while it skips ±inf.
    """

    name = "piqp"
    module = "piqp"

    def _setup(self, P, q, A, b, lb, ub) -> None:
        piqp = self._native
        solver = piqp.DenseSolver()
        for key, value in self.settings.items():
            setattr(solver.settings, key, value)
        solver.settings.verbose = False
        self._P = np.asfortranarray(P, dtype=np.float64).copy(order="F")
        self._A = None if A is None else np.array(A, order="F")
        self._box = lb is not None
        self._SOLVED = piqp.PIQP_SOLVED
        solver.setup(P=self._P, c=q, A=self._A, b=b, G=None, h_l=None, h_u=None,
                     x_l=None if lb is None else _as_inf(lb),
                     x_u=None if ub is None else _as_inf(ub))
        self._model = solver

    def _update(self, P, q, A, b, lb, ub) -> None:
        self._P[...] = P
        kwargs: dict[str, Any] = {"P": self._P, "c": q}
        if A is not None:
            self._A[...] = A  # type: ignore[index]
            kwargs["A"] = self._A
            kwargs["b"] = b
        if lb is not None:
            kwargs["x_l"] = _as_inf(lb)
            kwargs["x_u"] = _as_inf(ub)
        self._model.update(**kwargs)

    def _solve(self, initvals):
        status = self._model.solve()
        if status != self._SOLVED:
            raise SolverError(self.name, f"not solved (status: {status})")
        res = self._model.result
        z_box = np.array(res.z_bu) - np.array(res.z_bl) if self._box else np.empty(0)
        return np.array(res.x), {"y": np.array(res.y), "z_box": z_box,
                                 "iterations": res.info.iter}


class ClarabelBackend(FastBackend):
    """Clarabel built once with presolve off, then ``update(P=, q=, A=, b=)`` with data vectors.

    Constraints: [A; I_u; −I_l] x + s = [b; ub_u; −lb_l] with s in the zero cone (A rows) and
    the nonnegative cone (the finite bounds only: Clarabel without presolve fails on 1e20
    bounds). The model is rebuilt when the set of finite bounds changes, and on every call if
    Clarabel refuses data updates (``is_data_update_allowed()`` False, e.g. presolve on).
    Unconstrained problems are solved with zero constraint rows (not LSQR as in qpsolvers).
    """

    name = "clarabel"
    module = "clarabel"

    def __init__(self, name: str | None = None, settings: dict[str, Any] | None = None) -> None:
        super().__init__(name, settings)
        self._updatable = True

    def _structure(self, n, A, lb, ub) -> tuple:
        meq = 0 if A is None else A.shape[0]
        if lb is None:
            return (n, meq, None, None)
        return (n, meq, (np.abs(ub) < BIG).tobytes(), (np.abs(lb) < BIG).tobytes())

    def _setup(self, P, q, A, b, lb, ub) -> None:
        import scipy.sparse as spa

        clarabel = self._native
        n = q.shape[0]
        self._meq = meq = 0 if A is None else A.shape[0]
        self._fu = np.flatnonzero(np.abs(ub) < BIG) if lb is not None else np.zeros(0, int)
        self._fl = np.flatnonzero(np.abs(lb) < BIG) if lb is not None else np.zeros(0, int)
        nu, nl = self._fu.size, self._fl.size
        self._n = n
        self._rows, self._cols, indptr = _triu_pattern(n)
        P_csc = spa.csc_matrix((P[self._rows, self._cols], self._rows, indptr), shape=(n, n))
        # Constraint matrix in CSC, column by column: A[:, j], then +1 (row meq + k) if ub_j is
        # finite, then −1 (row meq + nu + k') if lb_j is finite.
        data, indices, indptr_a, a_pos = [], [], [0], []
        row_u = {j: meq + k for k, j in enumerate(self._fu)}
        row_l = {j: meq + nu + k for k, j in enumerate(self._fl)}
        for j in range(n):
            for i in range(meq):
                a_pos.append(len(data))
                data.append(A[i, j])  # type: ignore[index]
                indices.append(i)
            if j in row_u:
                data.append(1.0)
                indices.append(row_u[j])
            if j in row_l:
                data.append(-1.0)
                indices.append(row_l[j])
            indptr_a.append(len(data))
        self._Adata = np.array(data, dtype=np.float64)
        self._a_pos = np.array(a_pos, dtype=np.int64)  # A entries in column-major order
        A_csc = spa.csc_matrix((self._Adata.copy(), np.array(indices, dtype=np.int64),
                                np.array(indptr_a, dtype=np.int64)), shape=(meq + nu + nl, n))
        cones = []
        if meq:
            cones.append(clarabel.ZeroConeT(meq))
        if nu + nl:
            cones.append(clarabel.NonnegativeConeT(nu + nl))
        settings = clarabel.DefaultSettings()
        settings.presolve_enable = False
        for key, value in self.settings.items():
            setattr(settings, key, value)
        settings.verbose = False
        self._SOLVED = clarabel.SolverStatus.Solved
        solver = clarabel.DefaultSolver(P_csc, q, A_csc, self._rhs(b, lb, ub), cones, settings)
        self._model = solver
        self._updatable = bool(solver.is_data_update_allowed())

    def _rhs(self, b, lb, ub) -> np.ndarray:
        parts = [] if b is None else [b]
        if lb is not None:
            parts += [ub[self._fu], -lb[self._fl]]
        return np.concatenate(parts) if parts else np.zeros(0)

    def _update(self, P, q, A, b, lb, ub) -> None:
        kwargs: dict[str, Any] = {"P": P[self._rows, self._cols], "q": q}
        if A is not None:
            self._Adata[self._a_pos] = A.T.ravel()
            kwargs["A"] = self._Adata
        if A is not None or lb is not None:
            kwargs["b"] = self._rhs(b, lb, ub)
        self._model.update(**kwargs)

    def _solve(self, initvals):
        res = self._model.solve()
        if res.status != self._SOLVED:
            raise SolverError(self.name, f"not solved (status: {res.status})")
        z = np.array(res.z, dtype=np.float64)
        meq, nu = self._meq, self._fu.size
        z_box = np.zeros(self._n)
        z_box[self._fu] += z[meq:meq + nu]
        z_box[self._fl] -= z[meq + nu:]
        return np.array(res.x, dtype=np.float64), {"y": z[:meq], "z_box": z_box,
                                                   "iterations": res.iterations}

    def solve(self, P, q, A, b, lb, ub, initvals=None):  # type: ignore[override]
        result = super().solve(P, q, A, b, lb, ub, initvals)
        if not self._updatable:
            self._key = None  # Clarabel refuses data updates: rebuild on the next call
        return result


def fast_backend(name: str, settings: dict[str, Any] | None = None) -> Backend:
    """The native fast-path backend for ``name`` if it has one and its package is installed,
    else the qpsolvers path (:class:`~qprr.backends.QpsolversBackend`)."""
    if name in FastBackend._registry:
        try:
            return FastBackend(name, settings)
        except SolverError:
            pass
    return QpsolversBackend(name, settings)


__all__ = [
    "FAST_BACKENDS",
    "ClarabelBackend",
    "DaqpBackend",
    "FastBackend",
    "OsqpBackend",
    "PiqpBackend",
    "ProxqpBackend",
    "fast_backend",
]
