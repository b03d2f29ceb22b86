"""Shared code of the Stepper, limits, solve, cross-check and kernel tests (moved here from
test_stepper.py and test_limits_solve.py when the suite was split by module)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from helpers import pose, rot

import qprr
from qprr.fastpath import DaqpBackend
from qprr.stepper import Solutions

DT = 0.01
RHO = 0.05
KINDS = ["moore_penrose", "damped", "weighted", "damped_weighted"]



def spd(n: int, seed: int = 3) -> np.ndarray:
    """A fixed SPD joint weight with eigenvalues in [0.5, 2]."""
    rng = np.random.default_rng(seed)
    Q, R = np.linalg.qr(rng.standard_normal((n, n)))
    Q = Q * np.sign(np.diag(R))
    W = Q @ np.diag(np.exp(rng.uniform(np.log(0.5), np.log(2.0), n))) @ Q.T
    return 0.5 * (W + W.T)


def make_variant(kind: str, n: int) -> qprr.Variant:
    return {
        "moore_penrose": lambda: qprr.MoorePenrose(),
        "damped": lambda: qprr.Damped(rho=RHO),
        "weighted": lambda: qprr.Weighted(W=spd(n)),
        "damped_weighted": lambda: qprr.DampedWeighted(W=spd(n), rho=2 * RHO),
    }[kind]()




def line_twists(r: qprr.Robot, q0: np.ndarray, dp, angle: float = 0.3,
                frame: str = "body", steps: int = 100) -> np.ndarray:
    """The K = steps twists of a straight line (quintic timing) from g(q0), sampled every DT."""
    g0 = r.fk(q0)
    g1 = pose(rot((0.3, -0.5, 1.0), angle) @ g0[:3, :3], g0[:3, 3] + np.asarray(dp))
    waypoints = qprr.StraightLine(g0, g1, duration=steps * DT).sample(DT)
    xi = waypoints.twists("log", frame)
    assert xi.shape == (steps, 6)
    return xi


def assert_same(a: qprr.Solution, b: qprr.Solution, qdot_tol: float = 0.0,
                tol: float = 0.0) -> None:
    """Two Solutions agree: θ̇ within qdot_tol·max(1, ‖θ̇‖∞), the closed form, tolerance and
    residual within tol relative, the boxes bitwise, the active set exactly (tol = qdot_tol =
    0: every field bitwise but the solve time)."""
    scale = max(1.0, float(np.abs(b.qdot).max()))
    assert a.solver == b.solver
    np.testing.assert_allclose(a.qdot, b.qdot, rtol=0, atol=qdot_tol * scale)
    if b.closed_form is None:
        assert a.closed_form is None
        assert np.isnan(a.deviation) and np.isnan(b.deviation)
    else:
        cscale = max(1.0, float(np.abs(b.closed_form).max()))
        np.testing.assert_allclose(a.closed_form, b.closed_form, rtol=0, atol=tol * cscale)
        assert abs(a.deviation - b.deviation) <= qdot_tol * scale + tol * cscale
        assert a.deviation <= a.tolerance
        np.testing.assert_allclose(a.tolerance, b.tolerance, rtol=tol, atol=0)
    np.testing.assert_array_equal(a.active, b.active)
    assert a.n_active == b.n_active
    assert abs(a.residual - b.residual) <= 10 * (qdot_tol + tol) * scale
    for x, y in ((a.lb, b.lb), (a.ub, b.ub)):
        if y is None:
            assert x is None
        else:
            np.testing.assert_array_equal(x, y)


def assert_rows(sols: Solutions, refs: list[qprr.Solution], qdot_tol: float = 1e-12,
                tol: float = 1e-12) -> None:
    """Solutions row by row against a list of Solutions."""
    assert len(sols) == len(refs)
    for k, ref in enumerate(refs):
        row = sols[k]
        assert isinstance(row, qprr.Solution)
        assert_same(row, ref, qdot_tol, tol)
    np.testing.assert_array_equal(sols.n_active, [s.n_active for s in refs])


class FailingBackend(qprr.Backend):
    """A backend that always fails, to test how a solver failure is reported and mended."""

    name = "always_fails"

    def __init__(self) -> None:
        self.settings = {}

    def solve(self, P, q, A, b, lb, ub, initvals=None):  # type: ignore[override]
        raise qprr.SolverError(self.name, "failed on purpose")


class Perturbing(qprr.Backend):
    """A real DaqpBackend whose answer x to call number ``bad`` (0-based) becomes
    scale·x + shift (default x + 1e-3): a wrong QP answer the cross-check must catch. (Not a
    mock: every x comes from DAQP.)"""

    name = "daqp"

    def __init__(self, bad: int, shift: float = 1e-3, scale: float = 1.0) -> None:
        self.inner = DaqpBackend()
        self.settings = self.inner.settings
        self.bad, self.shift, self.scale = bad, shift, scale
        self.calls = 0

    def solve(self, P, q, A, b, lb, ub, initvals=None):  # type: ignore[override]
        result = self.inner.solve(P, q, A, b, lb, ub, initvals)
        if self.calls == self.bad:
            result = dataclasses.replace(result, x=self.scale * result.x + self.shift)
        self.calls += 1
        return result

    def reset(self) -> None:
        self.inner.reset()


def normalized(v: qprr.Variant, r: qprr.Robot, q: np.ndarray, xi: np.ndarray) -> np.ndarray:
    """ξ scaled so that the variant's unconstrained rates at q peak at 1 rad/s."""
    return xi / np.abs(v.closed_form(r.jacobian(q), xi)).max()


def tight_limits(r: qprr.Robot, free: np.ndarray, frac: float = 0.5) -> qprr.JointLimits:
    """The robot's position limits, and velocity limits that cap the fastest joint of each row
    of the unconstrained rates ``free`` (K×n) at ``frac`` of its rate there (so that a bound is
    active in every row), the other joints at 2·peak + 0.1."""
    a = np.abs(free)
    cap = 2.0 * a.max(axis=0) + 0.1
    for k, j in enumerate(a.argmax(axis=1)):
        cap[j] = min(cap[j], frac * a[k, j])
    return qprr.JointLimits(r.q_min, r.q_max, cap, names=list(r.joint_names))


def tight_fraction(v: qprr.Variant, r: qprr.Robot) -> float:
    """50 %, but 90 % for the equality-constrained QP of the fat Panda J (its one-dimensional
    null space cannot take more; even so some problems are infeasible)."""
    return 0.9 if v.equality_constrained and r.n > 6 else 0.5


def reference_bounds(q_min, q_max, qdot_max, gain, q, dt):
    """max(−q̇max, γ(q_min − q)/dt) ≤ θ̇ ≤ min(q̇max, γ(q_max − q)/dt)."""
    lb = np.maximum(-qdot_max, gain * (q_min - q) / dt)
    ub = np.minimum(qdot_max, gain * (q_max - q) / dt)
    return lb, ub


def raises_input(argument: str, fn, *args, **kwargs) -> qprr.InputError:
    """fn(*args, **kwargs) raises an InputError (a ValueError) naming ``argument``."""
    with pytest.raises(qprr.InputError) as info:
        fn(*args, **kwargs)
    assert isinstance(info.value, ValueError)
    assert info.value.argument == argument, info.value
    return info.value
