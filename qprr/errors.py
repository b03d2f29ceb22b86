"""The error classes of qprr.

Every error qprr raises derives from :class:`QprrError`. Errors about the caller's input also
derive from :class:`ValueError`, so ``except ValueError`` keeps working for code that expects it.
Each message says what was wrong and what to do about it.
"""

from __future__ import annotations

from typing import Any

import numpy as np


class QprrError(Exception):
    """Base class of every error raised by qprr.

    Attributes:
        partial: For an error raised part-way through a long computation (a trajectory), what
            was computed before the failure (for instance a :class:`qprr.JointTrajectory` up to
            the failing step); None otherwise.
        step: Index of the step that failed, or None.
    """

    partial: Any = None
    step: int | None = None


class InputError(QprrError, ValueError):
    """An argument is malformed: NaN/inf, wrong shape, non-SPD weight, ρ < 0, dt ≤ 0, ...

    Attributes:
        argument: Name of the offending argument.
    """

    def __init__(self, argument: str, message: str) -> None:
        self.argument = argument
        super().__init__(f"{argument}: {message}")


class NotRigidTransformError(InputError):
    """A 4×4 matrix is not a rigid transform (RᵀR ≠ I, det R ≠ 1, or last row ≠ [0 0 0 1])."""


class ModelError(QprrError):
    """A MuJoCo model cannot be used by qprr (unknown name, unsupported joints, no site)."""


class SingularJacobianError(QprrError):
    """The Jacobian lost the rank the Moore–Penrose formula needs.

    Attributes:
        sigma_min: Smallest singular value of J.
        condition: Condition number σ_max/σ_min (inf when σ_min = 0).
    """

    def __init__(self, sigma_min: float, condition: float, threshold: float) -> None:
        self.sigma_min = float(sigma_min)
        self.condition = float(condition)
        self.threshold = float(threshold)
        super().__init__(
            f"Jacobian is singular for the Moore–Penrose inverse: σ_min = {sigma_min:.3e}, "
            f"condition number = {condition:.3e} (relative threshold {threshold:.1e}). "
            "Use qprr.Damped(rho=...) near singularities, or lower MoorePenrose(rcond=...)."
        )


class InfeasibleError(QprrError):
    """The request cannot be met: q outside its limits, or bounds that leave no feasible θ̇.

    Attributes:
        joints: Names (or indices) of the joints involved.
        values: The offending values, one per joint in ``joints``.
    """

    def __init__(self, message: str, joints: list[str] | None = None, values: Any = None) -> None:
        self.joints = list(joints or [])
        self.values = values
        super().__init__(message)


class SolverError(QprrError):
    """A QP backend failed, is not installed, or reported a status other than solved.

    Attributes:
        solver: Name of the qpsolvers backend.
        status: What the backend reported.
    """

    def __init__(self, solver: str, status: str) -> None:
        self.solver = solver
        self.status = status
        super().__init__(
            f"QP solver {solver!r} failed: {status}. Try another backend (solver='daqp' or "
            "'quadprog' are exact on these problems) or check the problem's feasibility."
        )


class CrossCheckError(QprrError):
    """A QP solution disagrees with the closed form of the same pseudo-inverse.

    Attributes:
        deviation: max |θ̇_QP − θ̇_closed|.
        tolerance: The tolerance it exceeded.
    """

    def __init__(self, deviation: float, tolerance: float, solver: str, detail: str = "") -> None:
        self.deviation = float(deviation)
        self.tolerance = float(tolerance)
        self.solver = solver
        if detail.startswith("the check cannot decide"):
            super().__init__(
                f"QP solution from {solver!r} cannot be verified ({detail}). Set "
                "cross_check='warn' or 'off' to accept it unverified.")
            return
        extra = f" ({detail})" if detail else ""
        super().__init__(
            f"QP solution from {solver!r} deviates from the closed form by {deviation:.3e} > "
            f"tolerance {tolerance:.1e}{extra}. Use a more accurate backend (daqp, quadprog), "
            "or set cross_check='warn' or 'off' to accept it."
        )


class CrossCheckWarning(UserWarning):
    """Issued instead of :class:`CrossCheckError` when the cross-check policy is ``'warn'``."""


class IKError(QprrError):
    """Newton–Raphson inverse kinematics did not converge.

    Attributes:
        q: The last iterate.
        error: Final body-frame error twist log(g(θ)⁻¹ g*) (v, ω).
        iterations: Iterations made.
    """

    def __init__(self, q: Any, error: Any, iterations: int, detail: str = "") -> None:
        self.q = q
        self.error = error
        self.iterations = iterations
        v, w = float(np.linalg.norm(error[:3])), float(np.linalg.norm(error[3:]))
        extra = f" {detail}" if detail else ""
        super().__init__(
            f"inverse kinematics did not converge in {iterations} iterations: final error "
            f"{v:.3e} m, {w:.3e} rad.{extra} Try another seed q0, more max_iter, or check that "
            "the target is reachable."
        )


class QprrWarning(UserWarning):
    """A result qprr computed but doubts: e.g. a given q0 whose pose is off g*(t₀)."""


class MissingDependencyError(QprrError, ImportError):
    """An optional feature needs a package that is not installed (one of qprr's extras).

    Attributes:
        module: The missing import name.
        extra: The qprr extra that installs it.
    """

    def __init__(self, module: str, extra: str, feature: str) -> None:
        self.module = module
        self.extra = extra
        super().__init__(
            f"{feature} needs {module!r}, which is not installed; "
            f"pip install 'qprr[{extra}]'"
        )
