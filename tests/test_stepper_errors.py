"""qprr.Stepper when things go wrong: a failure mid-run keeps what was computed, a wrong QP
answer is caught by the batched cross-check (chunk by chunk), and bad input gets typed errors.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from helpers import robot
from kernel_helpers import (
    DT,
    RHO,
    Perturbing,
    assert_rows,
    assert_same,
    line_twists,
    raises_input,
)

import qprr
from qprr.stepper import Solutions, Stepper

# --- 5. a failure mid-run keeps what was computed -------------------------------------------


def _assert_partial(err: qprr.QprrError, k: int, clean: tuple[np.ndarray, Solutions]) -> None:
    """err.partial == (q[:k+1], k solutions), equal to a run that stopped before step k."""
    assert err.step == k
    Qp, solp = err.partial
    Qc, solc = clean
    assert Qp.shape == Qc.shape == (k + 1, Qc.shape[1])
    assert isinstance(solp, Solutions) and len(solp) == k
    np.testing.assert_allclose(Qp, Qc, rtol=0, atol=1e-13)
    assert_rows(solp, [solc[i] for i in range(k)])


def test_moore_penrose_through_a_singularity():
    r = robot("ur5e")
    q_a = np.array([0.0, -1.3, 1.6, -1.8, -0.3, 0.4])  # docs/examples/singularity.py
    q_b = q_a + np.array([0.0, 0.0, 0.0, 0.0, 0.6, 0.0])  # only θ5 moves: −0.3 → 0.3
    xis = qprr.StraightLine(r.fk(q_a), r.fk(q_b), duration=1.0).sample(DT).twists("log", "body")
    with pytest.raises(qprr.SingularJacobianError) as info:
        Stepper(r, qprr.MoorePenrose(), DT).run(q_a, xis)
    err = info.value
    k = err.step
    assert k == 50  # θ5 = 0 at t = 0.5 s
    assert abs(err.partial[0][-1, 4]) < 1e-9 and err.sigma_min < 1e-6
    _assert_partial(err, k, Stepper(r, qprr.MoorePenrose(), DT).run(q_a, xis[:k]))
    # rates_at at those configurations stops at the same row.
    Qc, _ = Stepper(r, qprr.MoorePenrose(), DT).run(q_a, xis[:k])
    qs = np.vstack([Qc, Qc[-1:]])
    with pytest.raises(qprr.SingularJacobianError) as info:
        Stepper(r, qprr.MoorePenrose(), DT).rates_at(qs, xis[:k + 2])
    assert info.value.step == k and len(info.value.partial) == k
    # Damped goes through.
    Q, sols = Stepper(r, qprr.Damped(rho=RHO), DT).run(q_a, xis)
    assert len(sols) == len(xis) and np.isfinite(Q).all()


def test_infeasible_velocity_limits_mid_run():
    r = robot("panda")
    xis = line_twists(r, r.home, (0.1, 0.05, -0.08))
    _, free = Stepper(r, qprr.Damped(rho=RHO), DT).run(r.home, xis)
    lim = qprr.JointLimits(r.q_min, r.q_max, 0.2 * np.abs(free.qdot).max(),
                           names=list(r.joint_names))
    with pytest.raises(qprr.InfeasibleError) as info:
        Stepper(r, qprr.MoorePenrose(), DT, limits=lim).run(r.home, xis)
    err = info.value
    assert 0 < err.step < len(xis) and err.joints
    assert "Damped" in str(err)
    _assert_partial(err, err.step,
                    Stepper(r, qprr.MoorePenrose(), DT, limits=lim).run(r.home, xis[:err.step]))


def test_failure_at_the_first_step_keeps_its_type():
    r = robot("panda")
    q0 = r.home.copy()
    q0[3] = 0.5  # joint4 ∈ [−3.07, −0.07]
    s = Stepper(r, qprr.Damped(rho=RHO), DT, limits=qprr.JointLimits.from_robot(r))
    with pytest.raises(qprr.InfeasibleError) as info:
        s.run(q0, np.full((3, 6), 0.01))
    assert info.value.step == 0
    np.testing.assert_array_equal(info.value.partial[0], q0[None])
    assert len(info.value.partial[1]) == 0
    with pytest.raises(qprr.InfeasibleError):
        s.rates_at(q0[None], np.full((1, 6), 0.01))


# --- 6. a wrong QP answer is caught by the batched cross-check -------------------------------


BAD = 7


def _perturbed_run(policy: str, limits: qprr.JointLimits | None = None):
    r = robot("panda")
    xis = line_twists(r, r.home, (0.1, 0.05, -0.08), steps=20)
    s = Stepper(r, qprr.Damped(rho=RHO), DT, limits=limits, solver=Perturbing(BAD), fallback=False,
                cross_check=policy)
    clean = Stepper(r, qprr.Damped(rho=RHO), DT, limits=limits).run(r.home, xis)
    return s, xis, clean


@pytest.mark.parametrize("with_limits", [False, True])
def test_run_cross_check_raise(with_limits):
    lim = qprr.JointLimits.from_robot(robot("panda")) if with_limits else None
    s, xis, clean = _perturbed_run("raise", lim)
    # A wrong answer fails its check, or (pushed beyond an active bound) the bound check.
    with pytest.raises((qprr.CrossCheckError, qprr.SolverError)) as info:
        s.run(robot("panda").home, xis)
    if isinstance(info.value, qprr.CrossCheckError):
        assert info.value.deviation > info.value.tolerance
    else:
        assert "beyond its bounds" in str(info.value)
    _assert_partial(info.value, BAD, (clean[0][:BAD + 1], clean[1].head(BAD)))


def test_run_cross_check_warn_and_off():
    s, xis, clean = _perturbed_run("warn")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        Q, sols = s.run(robot("panda").home, xis)
    assert [w.category for w in caught] == [qprr.CrossCheckWarning]
    assert caught[0].filename == __file__  # the warning points at the caller, not at qprr
    assert len(sols) == len(xis) and Q.shape == (len(xis) + 1, 7)
    bad = sols.deviation > sols.tolerance
    assert np.flatnonzero(bad).tolist() == [BAD]
    np.testing.assert_allclose(sols.qdot[BAD], sols.closed_form[BAD] + 1e-3, atol=1e-9)
    np.testing.assert_allclose(Q[:BAD + 1], clean[0][:BAD + 1], atol=1e-13)

    s, xis, _ = _perturbed_run("off")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        Q, sols = s.run(robot("panda").home, xis)
    assert len(sols) == len(xis) and sols.closed_form is None
    assert np.isnan(sols.deviation).all() and sols[BAD].closed_form is None


def test_rates_at_cross_check():
    r = robot("panda")
    rng = np.random.default_rng(8)
    qs = np.array([r.random_configuration(rng, margin=0.3) for _ in range(5)])
    xis = 0.3 * rng.standard_normal((5, 6))
    with pytest.raises(qprr.CrossCheckError) as info:
        Stepper(r, qprr.Damped(rho=RHO), DT, solver=Perturbing(3), fallback=False).rates_at(qs, xis)
    assert info.value.step == 3
    assert_rows(info.value.partial,
                [Stepper(r, qprr.Damped(rho=RHO), DT).solve(r.jacobian(q), xi)
                 for q, xi in zip(qs[:3], xis[:3], strict=True)])


def test_single_step_cross_check():
    r = robot("ur5e")
    J, xi = r.jacobian(r.home + 0.2), np.array([0.1, 0.0, -0.1, 0.2, 0.3, 0.0])
    s = Stepper(r, qprr.Damped(rho=RHO), DT, solver=Perturbing(1), fallback=False)
    s.solve(J, xi)
    with pytest.raises(qprr.CrossCheckError):
        s.solve(J, xi)
    s.solve(J, xi)  # a good answer again

    s = Stepper(r, qprr.Damped(rho=RHO), DT, solver=Perturbing(0), fallback=False,
                cross_check="warn")
    with pytest.warns(qprr.CrossCheckWarning) as record:
        sol = s.solve(J, xi)
    assert len(record) == 1 and sol.deviation > sol.tolerance
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        s.solve(J, xi)

    s = Stepper(r, qprr.Damped(rho=RHO), DT, solver=Perturbing(0), fallback=False,
                cross_check="off")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _, sol = s.step(r.home + 0.2, xi)
    assert sol.closed_form is None and np.isnan(sol.deviation)


# --- 7. bad input gets typed errors ---------------------------------------------------------



def test_constructor_errors():
    r = robot("panda")
    v = qprr.Damped(rho=RHO)
    raises_input("variant", Stepper, r, "damped", DT)
    raises_input("frame", Stepper, r, v, DT, frame="world")
    raises_input("cross_check", Stepper, r, v, DT, cross_check="maybe")
    raises_input("limits", Stepper, r, v, DT, limits=qprr.JointLimits.from_robot(robot("ur5e")))
    for dt in (0.0, -0.01, np.nan, np.inf, "fast"):
        raises_input("dt", Stepper, r, v, dt)
    raises_input("W", Stepper, r, qprr.DampedWeighted(W=np.eye(5)), DT)
    raises_input("Wx", Stepper, r, qprr.Damped(rho=RHO, Wx=np.eye(3)), DT)
    raises_input("W", Stepper, r, qprr.Weighted(W=np.eye(5)), DT)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_nonfinite_inputs(bad):
    r = robot("panda")
    s = Stepper(r, qprr.Damped(rho=RHO), DT, limits=qprr.JointLimits.from_robot(r))
    q, xi, J = r.home, np.full(6, 0.1), r.jacobian(r.home)
    q_bad, xi_bad, J_bad = q.copy(), xi.copy(), J.copy()
    q_bad[2], xi_bad[4], J_bad[3, 1] = bad, bad, bad
    for method in (s.rates, s.step):
        raises_input("q", method, q_bad, xi)
        raises_input("xi", method, q, xi_bad)
    raises_input("q", s.jacobian, q_bad)
    raises_input("q", s.solve, J, xi, q_bad)
    raises_input("xi", s.solve, J, xi_bad, q)
    raises_input("J", s.solve, J_bad, xi, q)
    xis = np.full((4, 6), 0.01)
    xis_bad = xis.copy()
    xis_bad[2, 1] = bad
    raises_input("q0", s.run, q_bad, xis)
    raises_input("xi", s.run, q, xis_bad)
    qs = np.tile(q, (4, 1))
    qs_bad = qs.copy()
    qs_bad[1, 0] = bad
    raises_input("q", s.rates_at, qs_bad, xis)
    raises_input("xi", s.rates_at, qs, xis_bad)


def test_wrong_shapes():
    r = robot("panda")
    s = Stepper(r, qprr.Damped(rho=RHO), DT)
    q, xi, J = r.home, np.full(6, 0.1), r.jacobian(r.home)
    for q_bad in (np.zeros(6), np.zeros(8), np.zeros((1, 7)), 0.0):
        raises_input("q", s.rates, q_bad, xi)
        raises_input("q", s.step, q_bad, xi)
        raises_input("q0", s.run, q_bad, np.zeros((2, 6)))
    for xi_bad in (np.zeros(5), np.zeros(7), np.zeros((6, 1)), np.zeros((1, 6))):
        raises_input("xi", s.rates, q, xi_bad)
        raises_input("xi", s.solve, J, xi_bad)
    for J_bad in (np.zeros((6, 6)), np.zeros((5, 7)), J.T, J[None]):
        raises_input("J", s.solve, J_bad, xi)
    for xis_bad in (np.zeros(6), np.zeros((3, 5)), np.zeros((3, 6, 1))):
        raises_input("xi", s.run, q, xis_bad)
    raises_input("q", s.rates_at, np.zeros((3, 7)), np.zeros((2, 6)))
    raises_input("q", s.rates_at, np.zeros((2, 6)), np.zeros((2, 6)))
    raises_input("q", s.rates_at, np.zeros(7), np.zeros((1, 6)))


def test_dt_errors():
    r = robot("panda")
    lim = qprr.JointLimits.from_robot(r)
    q, xi = r.home, np.full(6, 0.1)
    s = Stepper(r, qprr.Damped(rho=RHO), DT, limits=lim)
    for dt in (0.0, -0.01, np.nan, -np.inf, "x"):
        raises_input("dt", s.step, q, xi, dt)
        raises_input("dt", s.rates, q, xi, dt)
        raises_input("dt", s.run, q, np.zeros((2, 6)), dt)
        raises_input("dt", s.solve, r.jacobian(q), xi, q, dt)
    qs, xis = np.tile(q, (2, 1)), np.zeros((2, 6))
    for steps in ([0.01, 0.0], [0.01, -0.01], [0.01, np.nan], [0.01, np.inf], [0.01],
                  [0.01, 0.01, 0.01]):
        raises_input("dt", s.rates_at, qs, xis, np.array(steps))
    no_dt = Stepper(r, qprr.Damped(rho=RHO), limits=lim)
    raises_input("dt", no_dt.step, q, xi)
    raises_input("dt", no_dt.run, q, np.zeros((2, 6)))
    raises_input("q/dt", no_dt.rates, q, xi)  # position limits need dt
    raises_input("q/dt", s.solve, r.jacobian(q), xi)  # ... and q
    # Without position limits neither is needed.
    vel = qprr.JointLimits(np.full(7, -np.inf), np.full(7, np.inf), 1.0)
    free = Stepper(r, qprr.Damped(rho=RHO), limits=vel)
    assert free.rates(q, xi).ub.tolist() == [1.0] * 7
    assert free.solve(r.jacobian(q), xi).lb.tolist() == [-1.0] * 7
    Stepper(r, qprr.Damped(rho=RHO)).rates(q, xi)


def test_infinite_dt_per_call():
    r = robot("panda")
    s = Stepper(r, qprr.Damped(rho=RHO), DT, limits=qprr.JointLimits.from_robot(r))
    raises_input("dt", s.step, r.home, np.full(6, 0.1), float("inf"))


def test_configuration_outside_the_limits():
    r = robot("panda")
    lim = qprr.JointLimits.from_robot(r)
    s = Stepper(r, qprr.Damped(rho=RHO), DT, limits=lim)
    xi = np.full(6, 0.1)
    q = r.home.copy()
    q[3], q[5] = 0.5, -1.0  # joint4 ∈ [−3.07, −0.07], joint6 ∈ [−0.02, 3.75]
    for call in (lambda: s.rates(q, xi), lambda: s.step(q, xi),
                 lambda: s.solve(r.jacobian(r.home), xi, q)):
        with pytest.raises(qprr.InfeasibleError) as info:
            call()
        assert info.value.joints == ["joint4", "joint6"]
        np.testing.assert_array_equal(info.value.values, [0.5, -1.0])
    # Beyond a limit by round-off: clipped, as JointLimits.bounds does.
    for j, side in ((0, 1), (4, -1)):
        q = r.home.copy()
        q[j] = (r.q_max[j] + 1e-12) if side > 0 else (r.q_min[j] - 1e-12)
        lb, ub = lim.bounds(q, DT)
        assert (ub[j] if side > 0 else lb[j]) == 0.0
        sol = s.rates(q, xi)
        np.testing.assert_array_equal(sol.lb, lb)
        np.testing.assert_array_equal(sol.ub, ub)
        ref = qprr.solve(r.jacobian(q), xi, qprr.Damped(rho=RHO), limits=lim, q=q, dt=DT,
                         solver=qprr.fast_backend("daqp"))
        assert_same(sol, ref)
        # In a run too: the first step from there is that one.
        _, sols = Stepper(r, qprr.Damped(rho=RHO), DT, limits=lim).run(q, xi[None])
        assert_same(sols[0], ref, qdot_tol=1e-13, tol=1e-12)



@pytest.mark.parametrize("chunk", [3, 5, 7, 8, 64])
def test_runs_are_checked_chunk_by_chunk(monkeypatch: pytest.MonkeyPatch, chunk: int):
    """With the checks done every `chunk` steps, a run equals the one-chunk run, and a wrong
    answer in a later chunk (step BAD = 7) still ends the run at that step."""
    import qprr.stepper

    lim = qprr.JointLimits.from_robot(robot("panda"))
    _, xis, clean = _perturbed_run("raise", lim)
    monkeypatch.setattr(qprr.stepper, "CHECK_CHUNK", chunk)
    r = robot("panda")
    Q, sols = Stepper(r, qprr.Damped(rho=RHO), DT, limits=lim).run(r.home, xis)
    np.testing.assert_array_equal(Q, clean[0])
    assert_rows(sols, [clean[1][i] for i in range(len(xis))])
    rates = Stepper(r, qprr.Damped(rho=RHO), DT, limits=lim).rates_at(clean[0][:-1], xis)
    np.testing.assert_array_equal(rates.qdot, clean[1].qdot)
    s = Stepper(r, qprr.Damped(rho=RHO), DT, limits=lim, solver=Perturbing(BAD), fallback=False)
    with pytest.raises((qprr.CrossCheckError, qprr.SolverError)) as info:
        s.run(r.home, xis)
    _assert_partial(info.value, BAD, (clean[0][:BAD + 1], clean[1].head(BAD)))
