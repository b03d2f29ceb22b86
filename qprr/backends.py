"""QP backends: a uniform front over qpsolvers, with settings that make each one accurate.

:func:`get_backend` turns a solver name into a :class:`Backend`. Every backend solves

    min ½xᵀPx + qᵀx  s.t.  Ax = b,  lb ≤ x ≤ ub

and raises :class:`~qprr.errors.SolverError` rather than returning an answer it did not find.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import qpsolvers

from qprr.errors import SolverError

#: Settings that bring each backend to about 1e-9 in x on qprr's problems (see docs/solvers.md).
#: Keys are the solver's own setting names, so the same dict also serves :mod:`qprr.fastpath`
#: (qpsolvers' ProxQP interface spells ``default_rho`` as ``rho``: see :data:`QPSOLVERS_NAMES`).
#:
#: Why these values (λ_min(P) of qprr's QPs is ρ²·λ_min(W) along the null space of J, down to
#: ~1e-7, and an iterative solver's error in x is about its residual tolerance / λ_min(P)):
#:
#: * osqp: ``sigma``, the x-update's proximal term, also regularizes the P block of the reduced
#:   KKT system that polishing solves; at the default 1e-6 ≈ λ_min(P) the 3 default refinement
#:   steps left 7e-4 in x, so ``sigma=1e-10`` and ``polish_refine_iter=10``. ``check_dualgap``
#:   is off and ``eps_abs`` is 1e-10, not 1e-12: an absolute gap or residual of 1e-12 is below
#:   OSQP's rounding floor on an equality-constrained QP (multipliers up to ‖ξ‖·cond(J)²), where
#:   it ran 200000 iterations and reported "solved inaccurate" with x right to 1e-12.
#:   ``eps_abs`` is a cap: :class:`QpsolversBackend` tightens it per problem to
#:   0.1·tolerance·λ_min(P) (see :func:`osqp_tolerances`), since a point OSQP does not polish
#:   (no active bound) is only as good as that residual.
#: * proxqp: ``default_rho`` is ProxQP's primal proximal step (default 1e-6). Next to
#:   λ_min(P) ≈ 1e-6 it makes P's weakest direction converge by 1/2 per iteration and stop at
#:   an error of eps_abs/λ_min ≈ 1e-6; at 1e-12 ProxQP converges in one or two iterations.
#:   (Its false PROXQP_DUAL_INFEASIBLE on unconstrained problems is :data:`NEEDS_A_BOX`'s.)
#: * piqp: ``eps_duality_gap_rel=1e-13``: an absolute gap of 1e-13 alone is below the rounding
#:   floor of objectives of a few hundred (fat J with cond(J) ≈ 500: PIQP_MAX_ITER_REACHED with
#:   x right to 1e-12); the residual tolerances, which set the error in x, are unchanged.
#:   ``rho_init=1e-12``: PIQP's primal proximal parameter (default 1e-6), for ProxQP's reason;
#:   at 1e-6 it reported PIQP_DUAL_INFEASIBLE on an unconstrained UR5e problem with ρ = 1e-3.
ACCURATE_SETTINGS: dict[str, dict[str, Any]] = {
    "daqp": {},
    "quadprog": {},
    "osqp": {
        "eps_abs": 1e-10,
        "eps_rel": 0.0,
        "check_dualgap": False,
        "sigma": 1e-10,
        "polishing": True,
        "polish_refine_iter": 10,
        "max_iter": 50000,
    },
    "proxqp": {
        "eps_abs": 1e-12,
        "eps_rel": 0.0,
        "check_duality_gap": True,
        "eps_duality_gap_abs": 1e-12,
        "eps_duality_gap_rel": 0.0,
        "default_rho": 1e-12,
    },
    "piqp": {
        "eps_abs": 1e-13,
        "eps_rel": 0.0,
        "eps_duality_gap_abs": 1e-13,
        "eps_duality_gap_rel": 1e-13,
        "check_duality_gap": True,
        "rho_init": 1e-12,
    },
    "clarabel": {"tol_feas": 1e-12, "tol_gap_abs": 1e-14, "tol_gap_rel": 1e-14, "max_iter": 500},
}

#: Setting names that qpsolvers' interface to a backend spells differently from the solver
#: (``proxqp.dense.solve`` takes ``rho``, ``mu_eq``, ``mu_in``; ProxQP's Settings has
#: ``default_rho``, ...). :class:`QpsolversBackend` renames them on the way to qpsolvers.
QPSOLVERS_NAMES: dict[str, dict[str, str]] = {
    "proxqp": {"default_rho": "rho", "default_mu_eq": "mu_eq", "default_mu_in": "mu_in"},
}

#: Backends that are exact (active-set or direct) on these small dense QPs.
EXACT_BACKENDS = frozenset({"daqp", "quadprog"})

#: Backends that qpsolvers hands to SciPy's LSQR when a problem has no constraint at all.
NEEDS_A_CONSTRAINT = frozenset({"clarabel", "scs", "mosek", "jaxopt_osqp", "qtqp"})

#: Backends whose dual-infeasibility test can fire on an unconstrained, strictly convex problem
#: whose λ_min(P) is below their ``eps_dual_inf`` (ProxQP: 1e-4, which ``proxqp.dense.solve``
#: and so qpsolvers cannot set): a step along P's weakest direction, rounding noise included,
#: looks like a direction of unbounded descent (PROXQP_DUAL_INFEASIBLE on 4% of unconstrained
#: damped problems, even with ``default_rho=1e-12``). They get the same inactive box as
#: :data:`NEEDS_A_CONSTRAINT`: with a bounded feasible set no such certificate exists, and the
#: minimizer is unchanged.
NEEDS_A_BOX = frozenset({"proxqp"})

#: Preference order of the default backend: the fastest exact dense one first.
PREFERENCE = ("daqp", "quadprog", "piqp", "proxqp", "clarabel", "osqp")


def installed_backends() -> list[str]:
    """Names of the qpsolvers backends installed here (``qpsolvers.available_solvers``)."""
    return list(qpsolvers.available_solvers)


def default_backend() -> str:
    """The fastest exact dense backend installed (daqp), else the first installed one."""
    for name in PREFERENCE:
        if name in qpsolvers.available_solvers:
            return name
    if not qpsolvers.available_solvers:
        raise SolverError("<none>", "no QP backend is installed; pip install daqp")
    return qpsolvers.available_solvers[0]


@dataclass
class BackendResult:
    """What a backend returns: the primal solution and what the solver said about it."""

    x: np.ndarray
    status: str
    solve_time: float
    extras: dict[str, Any] = field(default_factory=dict)


class Backend:
    """A QP backend. Subclasses implement :meth:`solve`; instances may keep state between calls.

    Attributes:
        name: The qpsolvers name of the solver.
        settings: Keyword settings passed to the solver.
        exact: True when the backend solves these small dense QPs to machine precision.
        tolerance: Default cross-check tolerance on max |θ̇_QP − θ̇_closed| (relative to
            max(1, ‖θ̇‖∞)).
    """

    name: str = "backend"
    settings: dict[str, Any]

    @property
    def exact(self) -> bool:
        return self.name in EXACT_BACKENDS

    @property
    def tolerance(self) -> float:
        return 1e-8 if self.exact else 1e-6

    def solve(
        self,
        P: np.ndarray,
        q: np.ndarray,
        A: np.ndarray | None,
        b: np.ndarray | None,
        lb: np.ndarray | None,
        ub: np.ndarray | None,
        initvals: np.ndarray | None = None,
    ) -> BackendResult:
        raise NotImplementedError

    def solve_trusted(
        self,
        P: np.ndarray,
        q: np.ndarray,
        A: np.ndarray | None,
        b: np.ndarray | None,
        lb: np.ndarray | None,
        ub: np.ndarray | None,
        initvals: np.ndarray | None = None,
    ) -> BackendResult:
        """:meth:`solve` for inputs qprr has already checked: float64 arrays of consistent
        shapes, A and b both set or both None, lb and ub both set or both None, lb ≤ ub. A
        backend may skip its own input checks here (the fast path does); by default it is
        :meth:`solve`."""
        return self.solve(P, q, A, b, lb, ub, initvals)

    def reset(self) -> None:
        """Forget any state kept between calls (a new problem structure follows)."""


class QpsolversBackend(Backend):
    """Any backend through ``qpsolvers.solve_problem``, with accurate settings by default.

    Args:
        name: A name in ``qpsolvers.available_solvers``.
        settings: Solver settings; default :data:`ACCURATE_SETTINGS` for the backend.
    """

    def __init__(self, name: str, settings: dict[str, Any] | None = None) -> None:
        if name not in qpsolvers.available_solvers:
            raise SolverError(
                name,
                f"not installed (installed: {qpsolvers.available_solvers}); "
                f"pip install 'qpsolvers[{name}]'",
            )
        self.name = name
        self.settings = dict(ACCURATE_SETTINGS.get(name, {}) if settings is None else settings)
        #: True with qprr's accurate settings: tolerances that depend on the problem (OSQP's,
        #: see :func:`osqp_tolerances`) are then set per call. Settings you pass are used as is.
        self.per_problem_tolerances = settings is None

    def solve(self, P, q, A, b, lb, ub, initvals=None):  # type: ignore[override]
        """Solve through qpsolvers; raise SolverError unless the solver reports success."""
        if A is None and lb is None and self.name in NEEDS_A_CONSTRAINT | NEEDS_A_BOX:
            # qpsolvers would route an unconstrained problem to SciPy's LSQR instead of this
            # backend, or the backend could mistake it for an unbounded one: give it a box that
            # cannot be active (10× beyond the unconstrained optimum).
            lb, ub = _inactive_box(P, q)
        if lb is not None and ub is not None and np.any(lb > ub):
            bad = np.flatnonzero(lb > ub).tolist()
            raise SolverError(self.name, f"empty box: lb > ub at {bad}")
        problem = qpsolvers.Problem(P, q, A=A, b=b, lb=lb, ub=ub)
        names = QPSOLVERS_NAMES.get(self.name, {})
        settings = {names.get(k, k): v for k, v in self.settings.items()}
        if self.name == "osqp" and self.per_problem_tolerances:
            settings.update(osqp_tolerances(P, q, b, settings, self.tolerance))
        start = time.perf_counter()
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                sol = qpsolvers.solve_problem(problem, solver=self.name, initvals=initvals,
                                              **settings)
        except Exception as err:  # backends raise their own types (ValueError, OSQP errors, ...)
            raise SolverError(self.name, f"raised {type(err).__name__}: {err}") from err
        elapsed = time.perf_counter() - start
        if not sol.found or sol.x is None:
            raise SolverError(self.name, _status(sol))
        x = np.asarray(sol.x, dtype=np.float64)
        if x.shape != q.shape or not np.all(np.isfinite(x)):
            raise SolverError(self.name, f"returned a malformed solution {x!r}")
        if self.name == "osqp":
            _osqp_check(sol, settings, P, q, A, b, x)
        return BackendResult(x=x, status="solved", solve_time=elapsed,
                             extras={"z_box": sol.z_box, "y": sol.y})


def _inactive_box(P: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """−r ≤ x ≤ r with r = 10·(1 + ‖x₀‖∞), x₀ = −P⁻¹q (a least-squares minimizer if P is
    singular): a box that contains a minimizer well inside it, so it is never active."""
    try:
        x0 = np.linalg.solve(P, -q)
    except np.linalg.LinAlgError:
        x0 = np.linalg.lstsq(P, -q, rcond=None)[0]
    if not np.all(np.isfinite(x0)):
        x0 = np.linalg.lstsq(P, -q, rcond=None)[0]
    r = 10.0 * (1.0 + float(np.max(np.abs(x0))))
    return np.full(q.size, -r), np.full(q.size, r)


def osqp_tolerances(P: np.ndarray, q: np.ndarray, b: np.ndarray | None,
                    settings: dict[str, Any], tolerance: float) -> dict[str, float]:
    """OSQP's ``eps_abs`` and ``eps_rel`` for one problem, so that its answer is within
    ``tolerance``/10 in x even when OSQP does not polish it.

    OSQP polishes (solves the KKT system of the active set directly) only when some constraint
    is active; otherwise, e.g. joint limits that do not bind, it returns the ADMM point, whose
    error in x is about dual residual / λ_min(P): with ρ = 1e-3 and ``eps_abs=1e-10``, 3e-5.
    So ``eps_abs = min(cap, 0.1·tolerance·λ_min(P))`` (cap: the setting; floor 1e-14, where
    λ_min(P) ≈ 0 and the answer is only unique in task space). ``eps_rel`` is ``eps_abs`` over
    the problem's scale max(1, ‖q‖∞, ‖b‖∞): OSQP's test is eps_abs + eps_rel·max(‖Px‖,
    ‖Aᵀy‖, ‖q‖), so the tolerance grows only with the multipliers, which are large
    (‖ξ‖·cond(J)²) exactly when an equality constraint makes the residual's rounding floor
    exceed 1e-10 (a Panda configuration with cond(J) = 478 stalled at 1.4e-10).
    """
    cap = float(settings.get("eps_abs", 1e-3))
    lam = float(np.linalg.eigvalsh(P)[0])
    eps_abs = min(cap, max(0.1 * tolerance * lam, 1e-14))
    scale = max(1.0, float(np.max(np.abs(q))) if q.size else 0.0,
                float(np.max(np.abs(b))) if b is not None and b.size else 0.0)
    return {"eps_abs": eps_abs, "eps_rel": eps_abs / scale}


def _osqp_check(sol: qpsolvers.Solution, settings: dict[str, Any], P: np.ndarray,
                q: np.ndarray, A: np.ndarray | None, b: np.ndarray | None,
                x: np.ndarray) -> None:
    """Raise SolverError unless the polished point OSQP returns meets OSQP's own stopping test.

    OSQP reports "solved" when the ADMM point met eps_abs/eps_rel, then may replace it by the
    polished point. It keeps the polished point when its *primal* residual is lower and the
    ADMM dual residual was below 1e-10, even when the polished *dual* residual is larger (with
    the default ``sigma`` on a damped problem with active bounds: dual residual 5e-9, 7e-4 off
    in x). The residuals OSQP reports are those of the point it returns: test them as OSQP
    tests the ADMM point, ‖Ax − z‖ ≤ eps_abs + eps_rel·max(‖Ax‖, ‖z‖) and
    ‖Px + q + Aᵀy‖ ≤ eps_abs + eps_rel·max(‖Px‖, ‖Aᵀy‖, ‖q‖) (A here stacks Jacobian rows
    and the identity of the box).
    """
    info = (sol.extras or {}).get("info")
    if info is None or getattr(info, "status_polish", 1) != 1:
        return  # not polished: the ADMM point, which passed OSQP's own test
    eps_abs = float(settings.get("eps_abs", 1e-3))
    eps_rel = float(settings.get("eps_rel", 1e-3))
    Ax = float(np.max(np.abs(x)))
    Aty = np.zeros_like(x)
    if A is not None:
        Ax = max(Ax, float(np.max(np.abs(A @ x))))
        if sol.y is not None and np.size(sol.y):
            Aty += A.T @ np.asarray(sol.y, dtype=np.float64)
    if sol.z_box is not None and np.size(sol.z_box):
        Aty += np.asarray(sol.z_box, dtype=np.float64)
    prim_tol = eps_abs + eps_rel * Ax
    dual_tol = eps_abs + eps_rel * max(float(np.max(np.abs(P @ x))),
                                       float(np.max(np.abs(Aty))), float(np.max(np.abs(q))))
    prim, dual = float(info.prim_res), float(info.dual_res)
    # 1.01: OSQP computes the same norms in its own order of operations.
    if not (prim <= 1.01 * prim_tol and dual <= 1.01 * dual_tol):
        raise SolverError(
            "osqp",
            f"returned a point whose residuals (primal {prim:.2e}, dual {dual:.2e}) exceed "
            f"its tolerance ({prim_tol:.1e}, {dual_tol:.1e}); polish status "
            f"{getattr(info, 'status_polish', '?')}",
        )


def _status(sol: qpsolvers.Solution) -> str:
    info = (sol.extras or {}).get("info")
    status = getattr(info, "status", None) if info is not None else None
    for key in ("status", "status_val"):
        if status is None and sol.extras and key in sol.extras:
            status = sol.extras[key]
    return f"not solved (status: {status})" if status is not None else "not solved"


_CACHE: dict[str, Backend] = {}


def trajectory_backend(solver: str | Backend | None = None) -> Backend:
    """A backend for a run of related solves: a new stateful fast-path backend for a name.

    A name (or None, the default backend) gives a fresh :func:`qprr.fastpath.fast_backend`,
    which keeps the solver's model between the steps of one trajectory (daqp, proxqp, osqp,
    piqp, clarabel; the qpsolvers path for the others). A Backend instance is used as is, so
    ``solver=qprr.get_backend("osqp")`` forces the qpsolvers path.
    """
    if isinstance(solver, Backend):
        return solver
    from qprr.fastpath import fast_backend

    return fast_backend(default_backend() if solver is None else str(solver))


def get_backend(solver: str | Backend | None = None) -> Backend:
    """The backend for a name (cached), a Backend instance as is, or the default for None."""
    if isinstance(solver, Backend):
        return solver
    name = default_backend() if solver is None else str(solver)
    backend = _CACHE.get(name)
    if backend is None:
        backend = _CACHE[name] = QpsolversBackend(name)
    return backend
