"""qprr.cross_check.cross_check, the one vectorised cross-check: K answers at a time against
the checked one-problem solves of qprr.solve, row by row."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.optimize
from helpers import robot
from kernel_helpers import KINDS, Perturbing, make_variant, normalized, tight_fraction

import qprr
from qprr.cross_check import cross_check


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("boxes", ["none", "loose", "mixed"])
def test_cross_check_equals_checked_solve(kind, boxes):
    r = robot("panda")
    v = make_variant(kind, r.n)
    rng = np.random.default_rng(9)
    K = 6
    Js, xis, sols, lims = [], [], [], []
    for k in range(K):
        q = r.random_configuration(rng, margin=0.3)
        J, xi = r.jacobian(q), normalized(v, r, q, rng.standard_normal(6))
        free = np.abs(v.closed_form(J, xi))
        lim = None
        if boxes != "none":
            cap = 3.0 * free + 0.1
            if boxes == "mixed" and k % 2:
                cap[np.argmax(free)] = tight_fraction(v, r) * free.max()
            lim = qprr.JointLimits(np.full(r.n, -np.inf), np.full(r.n, np.inf), cap)
        try:
            sol = qprr.solve(J, xi, v, limits=lim, solver="daqp", cross_check="raise")
        except qprr.InfeasibleError:
            continue
        Js.append(J)
        xis.append(xi)
        sols.append(sol)
        lims.append(lim)
    assert len(sols) >= 3
    J, xi = np.array(Js), np.array(xis)
    X = np.array([s.qdot for s in sols])
    LB = None if boxes == "none" else np.array([s.lb for s in sols])
    UB = None if boxes == "none" else np.array([s.ub for s in sols])
    c = cross_check(v, J, xi, X, LB, UB, 1e-8)
    closed, dev, tol, problems, active = c.closed, c.deviation, c.tolerance, c.problems, c.active
    for k, s in enumerate(sols):
        scale = max(1.0, float(np.abs(s.closed_form).max()))
        np.testing.assert_allclose(closed[k], s.closed_form, rtol=0, atol=1e-12 * scale)
        assert abs(dev[k] - s.deviation) <= 1e-12 * scale
        assert tol[k] == pytest.approx(s.tolerance, rel=1e-12)
        np.testing.assert_array_equal(active[k], s.active)
        assert problems[k] == ""
    if boxes == "mixed":
        assert active.any(axis=1).sum() >= 1
    else:
        assert not active.any()
    # A wrong answer in one row is flagged in that row only.
    X_bad = X.copy()
    X_bad[1] += 1e-3
    c = cross_check(v, J, xi, X_bad, LB, UB, 1e-8)
    dev, tol, problems = c.deviation, c.tolerance, c.problems
    flagged = (dev > tol) | np.array([bool(p) for p in problems])
    assert np.flatnonzero(flagged).tolist() == [1]
    if boxes == "mixed":
        # A row whose answer lies inside its box although a bound is active at the optimum:
        # flagged with the problem the one-problem check names.
        k = int(np.flatnonzero(active.any(axis=1))[0])
        X_bad = X.copy()
        X_bad[k] *= 0.5
        c = cross_check(v, J, xi, X_bad, LB, UB, 1e-8)
        dev, tol, problems = c.deviation, c.tolerance, c.problems
        with pytest.raises(qprr.CrossCheckError, match="deviates from the closed form") as info:
            qprr.solve(J[k], xi[k], v, limits=lims[k], solver=Perturbing(0, 0.0, 0.5),
                       fallback=False)
        assert dev[k] == pytest.approx(info.value.deviation, rel=1e-12)
        flagged = (dev > tol) | np.array([bool(p) for p in problems])
        assert flagged.tolist() == [i == k for i in range(len(sols))]


def test_active_set_of_a_numerically_singular_qp_is_not_certified():
    """cond(P) = cond(J)² = 2.5e15 with a bound active: the multipliers that would certify the
    active set are round-off, so the check says it cannot decide, even for the exact answer."""
    d = np.array([1.0, 0.5, 0.2, 1e-7, 5e-8, 2e-8])
    J, xi = np.diag(d), 1e-6 * np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])
    cap = np.abs(xi / d)
    cap[0] *= 0.3
    x = np.clip(xi / d, -cap, cap)  # the exact minimiser (J is diagonal)
    v = qprr.MoorePenrose(rcond=1e-10)
    chk = cross_check(v, J[None], xi[None], x[None], -cap[None], cap[None], 1e-8)
    assert chk.deviation[0] <= chk.tolerance[0]
    assert chk.problems[0].startswith("the check cannot decide: a bound is active")
    lim = qprr.JointLimits(np.full(6, -np.inf), np.full(6, np.inf), cap)
    with pytest.raises(qprr.CrossCheckError, match="cannot be verified"):
        qprr.solve(J, xi, v, limits=lim)
    # the same box on a well-conditioned J: the active set is certified
    J2 = np.diag([1.0, 0.8, 0.6, 0.5, 0.4, 0.3])
    lim2 = qprr.JointLimits(np.full(6, -np.inf), np.full(6, np.inf),
                            0.5 * np.abs(np.linalg.solve(J2, xi)))
    sol = qprr.solve(J2, xi, v, limits=lim2)
    assert sol.active.all() and sol.fallback is None


def test_rows_sharing_an_active_set_are_checked_together_as_one_at_a_time():
    """Twelve Damped problems, most with joints 0 and 3 capped below their free rates: the rows
    of one active set get one batched free-joint closed form, equal to the one-row checks (to
    round-off) and to SciPy's bounded least squares min ‖[J; ρI]θ̇ − [ξ; 0]‖ (lsq_linear)."""
    rng = np.random.default_rng(12)
    r = robot("panda")
    v = qprr.Damped(rho=0.05)
    J = np.array([r.jacobian(r.random_configuration(rng, margin=0.3)) for _ in range(12)])
    xi = 0.2 * rng.standard_normal((12, 6))
    free = v.closed_form_batch(J, xi)
    UB = 3.0 * np.abs(free) + 0.1
    UB[:, [0, 3]] = 0.5 * np.abs(free[:, [0, 3]])
    LB = -UB
    X = np.array([scipy.optimize.lsq_linear(
        np.vstack([J[k], v.rho * np.eye(r.n)]), np.concatenate([xi[k], np.zeros(r.n)]),
        bounds=(LB[k], UB[k]), method="bvls", tol=1e-15).x for k in range(12)])
    c = cross_check(v, J, xi, X, LB, UB, 1e-8)
    assert c.failed().size == 0
    patterns, counts = np.unique(c.active, axis=0, return_counts=True)
    assert any(p.any() and n >= 3 for p, n in zip(patterns, counts, strict=True))
    np.testing.assert_allclose(c.closed, X, rtol=0, atol=1e-9 * np.abs(X).max())
    for k in range(12):
        one = cross_check(v, J[k:k + 1], xi[k:k + 1], X[k:k + 1], LB[k:k + 1], UB[k:k + 1],
                          1e-8)
        np.testing.assert_array_equal(one.active[0], c.active[k])
        np.testing.assert_allclose(c.closed[k], one.closed[0], rtol=0,
                                   atol=1e-12 * np.abs(one.closed[0]).max())
