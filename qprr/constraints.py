"""The constraint contract: a limit on the joint rates, as the box it puts on θ̇ at (q, Δt).

The step kernel (:class:`qprr.kernel.Kernel`) intersects the boxes of every constraint it is
given — ``limits=[qprr.JointLimits.from_robot(robot), MyLimit(...)]`` — and hands the one box to
the backend; the cross-check then certifies the answer against it. A new constraint is one
subclass of :class:`Constraint` that defines :attr:`~Constraint.n` and
:meth:`~Constraint.rate_bounds` (the equation of its bounds); it works in :func:`qprr.solve`,
:class:`qprr.Stepper`, :func:`qprr.resolved_rate` (every integrator) and :func:`qprr.ik`
unchanged. :class:`qprr.JointLimits` (position, velocity and acceleration limits) is the shipped
one; the guide page "Extending qprr" works a new one through.

A constraint that bounds the change of θ̇ from one step to the next (an acceleration limit
such as ``JointLimits(qddot_max=...)``, a jerk-free ramp, a rate filter) sets
:attr:`Constraint.uses_qdot_prev`; the kernel then passes the previous step's rate
``qdot_prev`` to :meth:`~Constraint.rate_bounds` (None when the caller has none: no such bound
that step). :func:`qprr.solve` takes it as ``qdot_prev=``; :class:`qprr.Stepper`,
:func:`qprr.resolved_rate` and :func:`qprr.waypoint_ik` carry it from step to step themselves,
starting from ``qdot0=``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from qprr.errors import InputError
from qprr.validation import check_positive, check_vector


class Constraint(ABC):
    """A box lb(q, Δt) ≤ θ̇ ≤ ub(q, Δt) on the joint rates (see the module docstring).

    Attributes:
        names: Joint names for error messages (None: "joint i").
        bounded: False when no bound can ever be finite (the kernel then passes no box).
        uses_qdot_prev: True when :meth:`rate_bounds` reads ``qdot_prev`` (the kernel passes
            it only then, so a constraint written before it existed keeps working).
    """

    names: Sequence[str] | None = None
    bounded: bool = True
    uses_qdot_prev: bool = False

    @property
    @abstractmethod
    def n(self) -> int:
        """Number of joints."""

    @abstractmethod
    def rate_bounds(self, q: np.ndarray, dt: float, out: np.ndarray | None = None, *,
                    qdot_prev: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The box at a checked q (finite float64, shape (n,)) and step dt > 0: (lb, ub), as
        the rows of ``out`` (2×n) when given. ±inf where there is no bound.

        ``qdot_prev`` (finite, shape (n,), or None) is the rate of the step before, passed only
        when :attr:`uses_qdot_prev` is set; an empty box is an
        :class:`~qprr.errors.InfeasibleError` naming the joints."""

    def bounds(self, q: ArrayLike | None = None, dt: float | None = None,
               qdot_prev: ArrayLike | None = None) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`rate_bounds` after checking q, dt (both required here) and qdot_prev."""
        if q is None or dt is None:
            raise InputError("q/dt", f"{type(self).__name__} needs the configuration q and the "
                                     "step dt; pass both to solve().")
        q, dt = check_vector(q, self.n, "q"), check_positive(dt, "dt", "s")
        if not self.uses_qdot_prev:
            return self.rate_bounds(q, dt)
        prev = None if qdot_prev is None else check_vector(qdot_prev, self.n, "qdot_prev",
                                                           bounded=True)
        return self.rate_bounds(q, dt, qdot_prev=prev)

    def position_limits(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The configuration box q_min ≤ θ ≤ q_max the constraint keeps (None: it keeps none);
        the planners clip their integration stages to it and check θ_0 against it."""
        return None

    def check_configuration(self, q: np.ndarray) -> np.ndarray:
        """q, checked against what the constraint requires of a configuration (nothing here)."""
        return q

    def joint_name(self, i: int | np.integer[Any]) -> str:
        """Name of joint i (its index when no names were given)."""
        # (i may be an np.intp from np.flatnonzero: it indexes a sequence as an int does)
        return str(self.names[i]) if self.names is not None else f"joint {i}"  # type: ignore[index]


def configuration_box(constraints: Sequence[Constraint]
                      ) -> tuple[np.ndarray, np.ndarray] | None:
    """The intersection of the constraints' :meth:`~Constraint.position_limits`, or None."""
    boxes = [b for b in (c.position_limits() for c in constraints) if b is not None]
    if not boxes:
        return None
    lo = np.max([b[0] for b in boxes], axis=0)
    hi = np.min([b[1] for b in boxes], axis=0)
    return lo, hi


__all__ = ["Constraint", "configuration_box"]
