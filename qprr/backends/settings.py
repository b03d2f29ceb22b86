"""The one table of solver settings, and the rules that adapt it to each path and problem.

:data:`ACCURATE_SETTINGS` brings each backend to about 1e-9 in x on qprr's problems, in the
solver's own setting names; why each value is what it is, and what it was measured on, is in
docs/solvers.md ("Why these settings"). It also caps each iterative backend's iterations and
time (a solve never runs much beyond a second: ProxQP once ran 16 s on a 6×6 damped problem).
The qpsolvers path takes the same table through :func:`qpsolvers_settings`, which renames
what qpsolvers spells differently and drops what it cannot pass.
"""

from __future__ import annotations

from typing import Any

import numpy as np

#: Settings per backend, in the solver's own names (see docs/solvers.md for each value).
ACCURATE_SETTINGS: dict[str, dict[str, Any]] = {
    # primal_tol: DAQP's default 1e-6 let answers sit up to 1e-6 beyond a bound (a rate bound
    # broken by 66 % on a rank-deficient weighted problem); 1e-12 costs nothing measurable.
    "daqp": {"primal_tol": 1e-12, "time_limit": 1.0},
    "quadprog": {},
    "osqp": {
        "eps_abs": 1e-10,
        "eps_rel": 0.0,
        "check_dualgap": False,
        "sigma": 1e-10,
        "polishing": True,
        "polish_refine_iter": 10,
        "max_iter": 50000,
        "time_limit": 1.0,
    },
    "proxqp": {
        "eps_abs": 1e-12,
        "eps_rel": 1e-13,
        "check_duality_gap": True,
        "eps_duality_gap_abs": 1e-12,
        "eps_duality_gap_rel": 1e-13,
        "default_rho": 1e-12,
        "eps_dual_inf": 1e-14,
        "max_iter": 400,
        "max_iter_in": 100,
    },
    "piqp": {
        "eps_abs": 1e-13,
        "eps_rel": 1e-13,
        "eps_duality_gap_abs": 1e-13,
        "eps_duality_gap_rel": 1e-13,
        "check_duality_gap": True,
        "rho_init": 1e-12,
        "eps_dual_inf": 1e-14,
        "max_iter": 250,
    },
    "clarabel": {"tol_feas": 1e-12, "tol_gap_abs": 1e-14, "tol_gap_rel": 1e-14, "max_iter": 500,
                 "time_limit": 1.0},
}

#: Setting names that qpsolvers' interface to a backend spells differently from the solver
#: (``proxqp.dense.solve`` takes ``rho``, ``mu_eq``, ``mu_in`` for ProxQP's ``default_rho``, ...).
QPSOLVERS_NAMES: dict[str, dict[str, str]] = {
    "proxqp": {"default_rho": "rho", "default_mu_eq": "mu_eq", "default_mu_in": "mu_in"},
}

#: Settings that qpsolvers cannot pass to a backend (``proxqp.dense.solve`` has no such
#: keyword); the qpsolvers path goes without them (and gives ProxQP an inactive box instead of
#: ``eps_dual_inf``: :data:`NEEDS_A_BOX`).
QPSOLVERS_UNSUPPORTED: dict[str, frozenset[str]] = {
    "proxqp": frozenset({"eps_dual_inf", "max_iter_in"}),
    "daqp": frozenset({"time_limit"}),
}

#: Backends that are exact (active-set or direct) on these small dense QPs.
EXACT_BACKENDS = frozenset({"daqp", "quadprog"})

#: The exact backends the failure policy falls back to, in order.
FALLBACKS = ("daqp", "quadprog")

#: Backends that qpsolvers hands to SciPy's LSQR when a problem has no constraint at all.
NEEDS_A_CONSTRAINT = frozenset({"clarabel", "scs", "mosek", "jaxopt_osqp", "qtqp"})

#: Backends whose dual-infeasibility test can fire on an unconstrained, strictly convex problem
#: on the qpsolvers path, where ``eps_dual_inf`` cannot be set: they get an inactive box.
NEEDS_A_BOX = frozenset({"proxqp"})

#: Preference order of the default backend: the fastest exact dense one first.
PREFERENCE = ("daqp", "quadprog", "piqp", "proxqp", "clarabel", "osqp")


def settings_for(name: str) -> dict[str, Any]:
    """A copy of the backend's :data:`ACCURATE_SETTINGS` (empty for a backend not listed)."""
    return dict(ACCURATE_SETTINGS.get(name, {}))


def qpsolvers_settings(name: str, settings: dict[str, Any]) -> dict[str, Any]:
    """``settings`` as ``qpsolvers.solve_problem`` takes them for backend ``name``."""
    names = QPSOLVERS_NAMES.get(name, {})
    drop = QPSOLVERS_UNSUPPORTED.get(name, frozenset())
    return {names.get(k, k): v for k, v in settings.items() if k not in drop}


def osqp_tolerances(P: np.ndarray, q: np.ndarray, b: np.ndarray | None,
                    settings: dict[str, Any], tolerance: float) -> dict[str, float]:
    """OSQP's ``eps_abs`` and ``eps_rel`` for one problem, so that its answer is within
    ``tolerance``/10 in x even when OSQP does not polish it.

    An unpolished ADMM point (no active constraint) is off in x by about its dual residual /
    λ_min(P), so ``eps_abs = min(cap, 0.1·tolerance·λ_min(P))`` (cap: the setting; floor 1e-14),
    and ``eps_rel = eps_abs / max(1, ‖q‖∞, ‖b‖∞)`` so that the test grows only with the
    multipliers (large, ‖ξ‖·cond(J)², exactly when an equality constraint makes the residual's
    rounding floor exceed 1e-10).
    """
    cap = float(settings.get("eps_abs", 1e-3))
    lam = float(np.linalg.eigvalsh(P)[0])
    eps_abs = min(cap, max(0.1 * tolerance * lam, 1e-14))
    scale = max(1.0, float(np.max(np.abs(q))) if q.size else 0.0,
                float(np.max(np.abs(b))) if b is not None and b.size else 0.0)
    return {"eps_abs": eps_abs, "eps_rel": eps_abs / scale}


__all__ = [
    "ACCURATE_SETTINGS",
    "EXACT_BACKENDS",
    "FALLBACKS",
    "NEEDS_A_BOX",
    "NEEDS_A_CONSTRAINT",
    "PREFERENCE",
    "QPSOLVERS_NAMES",
    "QPSOLVERS_UNSUPPORTED",
    "osqp_tolerances",
    "qpsolvers_settings",
    "settings_for",
]
