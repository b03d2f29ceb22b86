"""The initial condition of resolved rate: θ(t₀) = IK(g*(t₀)).

Resolved rate integrates θ̇ = J^†(θ) ξ*(t) from θ(t₀); the lecture notes
(``resolved-rate-lecture-notes.txt``, the initial condition of the rate ODE) start it at the
inverse kinematics of the first desired pose. An open-loop plan keeps any initial offset
forever (a q0 0.2 rad off gives a plan ≈ 0.2 m off the path), so :func:`initial_configuration`
either solves that IK (q0 None) or checks that a given q0 reaches g*(t₀).
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from qprr.errors import IKError, InputError, QprrWarning
from qprr.lie import check_pose, pose_error

#: A given q0 whose pose is farther than this from g*(t₀) is reported (m, rad).
POSITION_TOL = 1e-3
ROTATION_TOL = 1e-3


def initial_configuration(
    robot: Any,
    g0: Any,
    q0: ArrayLike | None = None,
    *,
    strict: bool = False,
    limits: Any = None,
    solver: Any = None,
    position_tol: float = POSITION_TOL,
    rotation_tol: float = ROTATION_TOL,
    tol: float = 1e-10,
    max_iter: int = 100,
) -> NDArray[np.float64]:
    """θ(t₀) for a plan that starts at the desired pose g*(t₀).

    Args:
        robot: The :class:`qprr.Robot`.
        g0: The desired pose at the start, g*(t₀) (4×4 or pose-like, see :func:`qprr.pose`).
        q0: None → solve the IK of ``g0`` by Newton–Raphson (:func:`qprr.ik`) from
            ``robot.home``. A configuration → returned as is after checking that its pose is
            within ``position_tol`` and ``rotation_tol`` of ``g0``.
        strict: With a q0 off ``g0``: raise instead of warning.
        limits: Joint limits for the IK (and the check of q0 against them is the planner's).
        solver: QP backend of the IK steps.
        position_tol: Largest accepted ‖p(q0) − p*(t₀)‖, m (default 1 mm).
        rotation_tol: Largest accepted rotation angle of R(q0)ᵀR*(t₀), rad (default 1 mrad).
        tol: IK convergence threshold (m and rad).
        max_iter: IK iteration cap.

    Returns:
        The initial configuration (n,), float64.

    Raises:
        IKError: q0 is None and the IK from ``robot.home`` does not converge.
        InputError: q0 is off g*(t₀) and ``strict`` (also a ValueError); or a malformed q0.

    Warns:
        QprrWarning: q0 is off g*(t₀) and not ``strict``.
    """
    g_star = check_pose(g0, "g0")
    if q0 is None:
        from qprr.ik import ik

        try:
            return ik(robot, g_star, robot.home, limits=limits, solver=solver, tol=tol,
                      max_iter=max_iter)
        except IKError as err:
            raise IKError(err.q, err.error, err.iterations,
                          detail=f"(the initial configuration θ(t₀) = IK(g*(t₀)), solved from "
                                 f"{robot.name}.home; pass q0 near the start pose)") from err
    q = np.array(robot.check_q(q0, "q0"), dtype=np.float64)
    dp, dr = pose_error(robot.fk(q), g_star)
    if dp > position_tol or dr > rotation_tol:
        message = (f"g(q0) is {1e3 * dp:.3g} mm and {1e3 * dr:.3g} mrad from the start of "
                   f"the path g*(t₀) (tolerance {1e3 * position_tol:g} mm, "
                   f"{1e3 * rotation_tol:g} mrad); the plan keeps this offset. Pass q0=None "
                   "to start at IK(g*(t₀)), or a q0 with fk(q0) = g*(t₀).")
        if strict:
            raise InputError("q0", message)
        warnings.warn(f"q0: {message}", QprrWarning, stacklevel=2)
    return q


__all__ = ["POSITION_TOL", "ROTATION_TOL", "initial_configuration"]
