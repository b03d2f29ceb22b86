"""Secondary objectives: a preferred joint rate z(t, θ) for the null space of the task.

:func:`qprr.solve` takes a preferred rate as ``qdot_pref=z``: the damped variants minimise
‖ξ − Jθ̇‖² + ρ²‖θ̇ − z‖²_W, Moore–Penrose and Weighted min ‖θ̇ − z‖²_W s.t. Jθ̇ = ξ, so that
θ̇ = z + J^†(ξ − Jz) — for a redundant arm θ̇ = J^†ξ + (I − J^†J)z (Liégeois 1977): z moves the
arm only in the null space of J. Along a trajectory the preference is a function of time and
configuration, ``secondary=`` of :func:`qprr.resolved_rate`, :class:`qprr.Stepper`,
:func:`qprr.ik`: :class:`Posture` (z = k(q_rest − θ)), or any callable (t, θ) ↦ z.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from qprr.errors import InputError
from qprr.reprs import short_repr
from qprr.validation import check_scalar, check_vector, finite_array, frozen

#: A secondary objective: (t, θ) ↦ the preferred rate z (n,).
Secondary = Callable[[float, np.ndarray], ArrayLike]


@dataclass(frozen=True, repr=False)
class Posture:
    """A posture preference z(t, θ) = k(q_rest − θ): pull the null-space motion towards q_rest.

    Args:
        q_rest: The preferred configuration (n,), rad or m.
        gain: k ≥ 0 (1/s): the rate per unit of distance to q_rest (for :func:`qprr.ik`, whose
            Newton steps are rates over a unit step, the fraction of the distance per step).
    """

    q_rest: np.ndarray
    gain: float = 1.0

    def __post_init__(self) -> None:
        q_rest = finite_array(self.q_rest, "q_rest", ndim=1, bounded=True)
        object.__setattr__(self, "q_rest", frozen(q_rest))
        object.__setattr__(self, "gain", check_scalar(self.gain, "gain", low=0.0, unit="1/s"))

    def __repr__(self) -> str:
        return short_repr(self, ["q_rest", "gain"])

    def __call__(self, t: float, q: np.ndarray) -> np.ndarray:
        """z = k(q_rest − θ) (t is not used)."""
        z: np.ndarray = self.gain * (self.q_rest - q)
        return z


def shifted(J: np.ndarray, xi: np.ndarray, lb: np.ndarray | None, ub: np.ndarray | None,
            z: np.ndarray) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """The problem in u = θ̇ − z: (ξ − Jz, lb − z, ub − z), for one problem (J m×n) or K
    (J K×m×n, the rest K×…) (the change of variable of :mod:`qprr.kernel`)."""
    xi_u = xi - (J @ z if J.ndim == 2 else np.einsum("kij,kj->ki", J, z))
    return xi_u, None if lb is None else lb - z, None if ub is None else ub - z


def check_secondary(secondary: Any, n: int) -> Secondary | None:
    """``secondary`` as a callable (t, θ) ↦ z for n joints (None: no preference), or
    InputError (a Posture for another number of joints, or not a callable)."""
    if secondary is None:
        return None
    if isinstance(secondary, Posture):
        if secondary.q_rest.shape != (n,):
            raise InputError("secondary", f"Posture has {secondary.q_rest.size} joints but the "
                                          f"robot has {n}.")
        return secondary
    if not callable(secondary):
        raise InputError("secondary", "expected qprr.Posture(q_rest, gain=...) or a callable "
                                      f"(t, q) -> preferred rate (n,), got {secondary!r}.")
    return secondary  # type: ignore[no-any-return]  # (any callable: checked per call)


def preferred_rate(secondary: Secondary | None, t: float, q: np.ndarray,
                   n: int) -> np.ndarray | None:
    """z = secondary(t, θ), checked: a finite vector of shape (n,), or InputError (None
    without a secondary objective)."""
    if secondary is None:
        return None
    if isinstance(secondary, Posture):
        return secondary(t, q)
    return check_vector(secondary(t, q), n, "secondary(t, q)", bounded=True)


__all__ = ["Posture", "Secondary", "check_secondary", "preferred_rate", "shifted"]
